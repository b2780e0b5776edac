"""The bundled ICT FaceKit face (samples/face/): loading, checking, and the few mesh operations the sample
needs. Pure numpy, no perfuse and no bpy, so make_sample.py, the main job, the tests and the Blender
render script share it.

    face = load_face()                       # checks samples/face/ict_facekit.npz against its manifest
    face.neutral                             # #V by 3 vertex positions (cm; the face looks down +z, y up)
    face.target("mouthSmile_L")              # #V by 3 positions of that ARKit target (neutral + delta)
    face.sample_uvs                          # #UV by 2 texture coordinates in the unit square (u halved)

The compact form (samples/face/README.md): one compressed .npz of integers, exact to the OBJ files' own
digits (positions and deltas in units of 1e-5 cm, UVs in units of 1e-6). A missing or damaged file is a
FaceDataError naming the file and how to restore it (`git checkout samples/`).
"""
import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

FACE_DIR = Path(__file__).resolve().parent / "face"
MANIFEST = "ict_facekit.json"
RESTORE = "restore it with `git checkout samples/` (or rebuild it: samples/face/convert_ict_facekit.py)"
POSITION_UNIT_CM = 1e-5  # one integer step of positions and deltas
UV_UNIT = 1e-6  # one integer step of texture coordinates


class FaceDataError(RuntimeError):
    """The bundled face is missing or damaged; the message names the file and how to restore it."""


@dataclass
class Face:
    neutral: np.ndarray  # #V by 3 float64, cm
    polygon_vertices: np.ndarray  # #P by 4 int (quads; a triangle repeats its last corner)
    polygon_uvs: np.ndarray  # #P by 4 int, indices into uvs
    uvs: np.ndarray  # #UV by 2 float64, the FaceKit's own coordinates (u in [0, 2]: two tiles)
    target_names: list  # 41 ARKit names, in the file's order
    target_deltas: np.ndarray  # #targets by #V by 3 float64, cm
    identity_names: list
    identity_deltas: np.ndarray  # #identities by #V by 3 float64, cm

    @property
    def sample_uvs(self):
        """The sample's texture layout: the FaceKit's UVs with u halved, so its face tile (u in [0, 1])
        fills the left half of a square map and its head-and-neck tile the right half."""
        return np.stack([self.uvs[:, 0] / 2, self.uvs[:, 1]], axis=1)

    def target(self, name):
        return self.neutral + self.target_deltas[self.target_names.index(name)]

    def pose(self, weights):
        """Neutral plus Σ weight · delta over {ARKit name: weight} (Blender's relative shape keys)."""
        positions = self.neutral.copy()
        for name, weight in weights.items():
            if name not in self.target_names:
                raise KeyError(f"no ARKit target {name!r} in the face (it has {', '.join(self.target_names)})")
            positions += weight * self.target_deltas[self.target_names.index(name)]
        return positions

    def triangles(self):
        """Fan triangulation of the polygons (as the core's rasterizer does): (#T by 3 vertex indices,
        #T by 3 UV indices)."""
        v, t = self.polygon_vertices, self.polygon_uvs
        quads = v[:, 3] != v[:, 2]
        tv = np.concatenate([v[:, [0, 1, 2]], v[quads][:, [0, 2, 3]]])
        tt = np.concatenate([t[:, [0, 1, 2]], t[quads][:, [0, 2, 3]]])
        return tv, tt

    def obj_text(self, positions, header):
        """An OBJ of `positions` on the face's topology with the sample's UVs (u halved), in cm."""
        lines = [f"# {header}", "# ICT FaceKit (MIT licence, (c) 2020 USC Institute for Creative Technologies); "
                 "see samples/face/LICENSE"]
        lines += ["v %.5f %.5f %.5f" % tuple(p) for p in positions]
        lines.append(self._uv_and_face_lines())
        return "\n".join(lines) + "\n"

    def _uv_and_face_lines(self):
        if not hasattr(self, "_cached_uv_face_lines"):
            uv = ["vt %.7f %.6f" % tuple(t) for t in self.sample_uvs]
            faces = []
            for pv, pt in zip(self.polygon_vertices + 1, self.polygon_uvs + 1):
                corners = 4 if pv[3] != pv[2] else 3
                faces.append("f " + " ".join(f"{pv[k]}/{pt[k]}" for k in range(corners)))
            self._cached_uv_face_lines = "\n".join(uv + faces)
        return self._cached_uv_face_lines


def sha256_of(path):
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def load_face(folder=FACE_DIR):
    """Reads and checks the bundled face. Raises FaceDataError naming the file for a missing manifest or
    data file, a checksum or size that differs from the manifest's, or arrays of another shape."""
    folder = Path(folder)
    manifest_path = folder / MANIFEST
    try:
        manifest = json.loads(manifest_path.read_text())
        data_name = manifest["file"]
        expected_sha, expected_bytes = manifest["sha256"], int(manifest["bytes"])
        counts = manifest["counts"]
    except FileNotFoundError:
        raise FaceDataError(f"{manifest_path}: missing (the bundled face's manifest); {RESTORE}") from None
    except (ValueError, KeyError, TypeError) as e:
        raise FaceDataError(f"{manifest_path}: damaged (not the face manifest: {e}); {RESTORE}") from None
    data_path = folder / data_name
    if not data_path.is_file():
        raise FaceDataError(f"{data_path}: missing (the bundled ICT FaceKit face); {RESTORE}")
    size = data_path.stat().st_size
    if size != expected_bytes:
        raise FaceDataError(f"{data_path}: damaged ({size} bytes, expected {expected_bytes}); {RESTORE}")
    actual_sha = sha256_of(data_path)
    if actual_sha != expected_sha:
        raise FaceDataError(f"{data_path}: damaged (sha256 {actual_sha[:12]}…, expected {expected_sha[:12]}… "
                            f"from {MANIFEST}); {RESTORE}")
    try:
        with np.load(data_path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except Exception as e:  # a file that matches its checksum but does not read: made by another tool
        raise FaceDataError(f"{data_path}: unreadable ({e}); {RESTORE}") from None
    V, P, UV = counts["vertices"], counts["polygons"], counts["uvs"]
    T, I = counts["targets"], counts["identities"]
    expected = {"neutral": (V, 3), "polygon_vertices": (P, 4), "polygon_uvs": (P, 4), "uvs": (UV, 2),
                "target_names": (T,), "target_deltas": (T, V, 3), "identity_names": (I,),
                "identity_deltas": (I, V, 3)}
    for key, shape in expected.items():
        if key not in arrays or arrays[key].shape != shape:
            got = arrays[key].shape if key in arrays else "absent"
            raise FaceDataError(f"{data_path}: array {key!r} is {got}, expected {shape}; {RESTORE}")
    return Face(neutral=arrays["neutral"] * POSITION_UNIT_CM,
                polygon_vertices=arrays["polygon_vertices"].astype(np.int64),
                polygon_uvs=arrays["polygon_uvs"].astype(np.int64),
                uvs=arrays["uvs"] * UV_UNIT,
                target_names=[str(n) for n in arrays["target_names"]],
                target_deltas=arrays["target_deltas"] * POSITION_UNIT_CM,
                identity_names=[str(n) for n in arrays["identity_names"]],
                identity_deltas=arrays["identity_deltas"] * POSITION_UNIT_CM)
