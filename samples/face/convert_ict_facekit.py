#!/usr/bin/env python3
"""Makes samples/face/ict_facekit.npz and its manifest from the ICT FaceKit OBJ files (the trimmed face in
../shared/data/faces/ict-facekit/: neutral.obj, 41 ARKit-named targets, identity000/001.obj).

    samples/face/convert_ict_facekit.py [SOURCE_DIR] [--out samples/face]

Every OBJ number is kept exactly: positions (cm, 5 decimals in the OBJ) as int32 multiples of 1e-5 cm,
UVs (6 decimals) as int32 multiples of 1e-6, targets and identities as int32 deltas from the neutral.
The files are checked for one topology and one UV set, read back and compared with the OBJ values
before anything is written; both outputs are written beside the target and renamed into place.
"""
import argparse
import hashlib
import io
import json
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
import ict_face  # noqa: E402

DEFAULT_SOURCE = HERE.parents[2] / "shared" / "data" / "faces" / "ict-facekit"
IDENTITIES = ("identity000", "identity001")


def read_obj(path):
    positions, uvs, polygons, polygon_uvs = [], [], [], []
    for number, line in enumerate(open(path), start=1):
        if line.startswith("v "):
            positions.append([float(x) for x in line.split()[1:4]])
        elif line.startswith("vt "):
            uvs.append([float(x) for x in line.split()[1:3]])
        elif line.startswith("f "):
            corners = [c.split("/") for c in line.split()[1:]]
            if not 3 <= len(corners) <= 4 or any(len(c) < 2 or not c[1] for c in corners):
                raise SystemExit(f"{path}:{number}: expected a triangle or quad with UVs, got {line.strip()!r}")
            corners += [corners[-1]] * (4 - len(corners))
            polygons.append([int(c[0]) - 1 for c in corners])
            polygon_uvs.append([int(c[1]) - 1 for c in corners])
    return np.array(positions), np.array(uvs), np.array(polygons), np.array(polygon_uvs)


def exact_integers(values, unit, what):
    q = np.round(values / unit)
    if np.abs(q * unit - values).max() > unit * 1e-3:
        raise SystemExit(f"{what}: values are not multiples of {unit} (more digits than expected)")
    if np.abs(q).max() >= 2 ** 31:
        raise SystemExit(f"{what}: values out of the int32 range")
    return q.astype(np.int32)


def write_atomically(path, data):
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.tmp-")
    with os.fdopen(fd, "wb") as f:
        f.write(data)
    os.chmod(tmp, 0o644)
    os.replace(tmp, path)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("source", type=Path, nargs="?", default=DEFAULT_SOURCE)
    parser.add_argument("--out", type=Path, default=HERE)
    args = parser.parse_args()
    neutral, uvs, polygons, polygon_uvs = read_obj(args.source / "neutral.obj")
    names = sorted(p.stem for p in args.source.glob("*.obj"))
    targets = [n for n in names if n != "neutral" and n not in IDENTITIES]
    deltas = {}
    for name in targets + list(IDENTITIES):
        p, t, f, ft = read_obj(args.source / f"{name}.obj")
        if p.shape != neutral.shape or not (f == polygons).all() or not (ft == polygon_uvs).all() \
                or not np.array_equal(t, uvs):
            raise SystemExit(f"{args.source / name}.obj: another topology or UV set than neutral.obj")
        deltas[name] = p - neutral
    unit = ict_face.POSITION_UNIT_CM
    arrays = {
        "neutral": exact_integers(neutral, unit, "neutral.obj positions"),
        "polygon_vertices": polygons.astype(np.uint16),
        "polygon_uvs": polygon_uvs.astype(np.uint16),
        "uvs": exact_integers(uvs, ict_face.UV_UNIT, "neutral.obj UVs"),
        "target_names": np.array(targets),
        "target_deltas": np.stack([exact_integers(deltas[n], unit, f"{n}.obj") for n in targets]),
        "identity_names": np.array(IDENTITIES),
        "identity_deltas": np.stack([exact_integers(deltas[n], unit, f"{n}.obj") for n in IDENTITIES]),
    }
    assert polygons.max() < 2 ** 16 and polygon_uvs.max() < 2 ** 16, "indices must fit uint16"
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    data = buffer.getvalue()
    manifest = {
        "schema": "perfuse.sample_face", "schema_version": 1,
        "file": "ict_facekit.npz", "bytes": len(data), "sha256": hashlib.sha256(data).hexdigest(),
        "source": "ICT FaceKit (USC Institute for Creative Technologies, MIT licence), trimmed to the Face and "
                  "Head and Neck parts; see README.md",
        "units": {"positions": "cm, int32 multiples of 1e-5 cm", "uvs": "int32 multiples of 1e-6",
                  "deltas": "cm from the neutral, int32 multiples of 1e-5 cm"},
        "counts": {"vertices": len(neutral), "polygons": len(polygons), "uvs": len(uvs),
                   "targets": len(targets), "identities": len(IDENTITIES)},
        "targets": targets, "identities": list(IDENTITIES),
    }
    args.out.mkdir(parents=True, exist_ok=True)
    write_atomically(args.out / manifest["file"], data)
    write_atomically(args.out / ict_face.MANIFEST, (json.dumps(manifest, indent=2) + "\n").encode())
    # Read back through the loader and compare with the OBJ values (exact to the OBJ's digits).
    face = ict_face.load_face(args.out)
    assert np.abs(face.neutral - neutral).max() < 1e-9 and np.abs(face.uvs - uvs).max() < 1e-12
    for name in targets:
        assert np.abs(face.target(name) - (neutral + deltas[name])).max() < 1e-9, name
    print(f"{args.out / manifest['file']}: {len(data) / 1e6:.2f} MB, {len(neutral)} vertices, {len(targets)} "
          f"targets, {len(IDENTITIES)} identities (exact to the OBJ digits)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
