"""Bake the Perfuse Divergence SOP's inputs to per-frame texel-space maps, for renderers and the farm.

For each frame: the SOP's first input (the animated face) at that frame and its second input (the rest
face, with UVs) are written as OBJ (hou.Geometry.saveToFile), and the perfuse command computes the
texel-space divergence map (`perfuse geo divergence --per texel`) and, with a β (the rig's own fitted
one, or a given map used with the rig's neutral haemoglobin), the geometric haemoglobin (`perfuse geo
eval`). The command writes each
map atomically; maps already there are left alone unless overwrite is asked.

    hython -m perfuse_houdini.bake --hip shot.hip --node /obj/face/perfuse_divergence1 \\
        --frames 1001-1100 --out '$HIP/perfuse/divergence.$F4.exr'

(a TOP Python Script / Generic Generator or a ROP Shell can run exactly this line), or the node's Bake
button, which uses its Divergence Maps, Frame Range, Rig Folder and Beta Map parameters.
The perfuse command is $PERFUSE_CLI, else the package's bin/perfuse, else `perfuse` on PATH.
"""

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import hou

PACKAGE = Path(__file__).resolve().parents[2]  # <package>/python/perfuse_houdini/bake.py


class BakeError(RuntimeError):
    pass


def perfuse_command():
    candidates = [os.environ.get("PERFUSE_CLI"), str(PACKAGE / "bin" / "perfuse"), shutil.which("perfuse")]
    for candidate in candidates:
        if candidate and os.path.isfile(candidate) and os.access(candidate, os.X_OK):
            return candidate
    raise BakeError("cannot find the perfuse command: set PERFUSE_CLI, or install it in the package's bin/ "
                    "or on PATH")


def frame_path(pattern, frame):
    """`pattern` with its variables ($HIP, $F, $F4, ...) expanded at `frame` (hou.expandStringAtFrame)."""
    return hou.expandStringAtFrame(pattern, float(frame))


def _run(command, what):
    result = subprocess.run([str(c) for c in command], capture_output=True, text=True)
    if result.returncode != 0:
        raise BakeError(f"{what}: {result.stderr.strip() or result.stdout.strip()}")


def bake(node_path, frames, pattern, size=None, rig=None, beta=None, geometric_pattern=None, overwrite=False,
         progress=None):
    """Writes the divergence map of every frame (and the geometric haemoglobin when beta is given).
    Returns (written, skipped) lists of paths."""
    node = hou.node(node_path)
    if node is None:
        raise BakeError(f"no node {node_path}")
    deformed, rest = node.input(0), node.input(1)
    if deformed is None or rest is None:
        raise BakeError(f"{node_path}: both inputs must be connected (animated face, rest face)")
    rig_beta = False
    if rig:
        import perfuse
        try:
            loaded = perfuse.Rig.load(rig)
        except (perfuse.PerfuseError, OSError) as error:
            raise BakeError(f"rig {rig}: {error}") from None
        size = size or loaded.width
        rig_beta = "beta" in loaded.manifest.get("maps", {})
    if beta and not rig:
        raise BakeError("a β map needs the rig folder too (its neutral haemoglobin)")
    geometric = bool(geometric_pattern) and (bool(beta) or rig_beta)
    if beta and not geometric_pattern:
        raise BakeError("a β map needs a pattern for the geometric haemoglobin maps")
    command = perfuse_command()
    written, skipped = [], []
    with tempfile.TemporaryDirectory(prefix="perfuse_bake_") as scratch:
        scratch = Path(scratch)
        rest_obj = scratch / "rest.obj"
        rest.geometry().saveToFile(str(rest_obj))
        if beta:  # an explicit β map: the rig's neutral haemoglobin beside it
            neutral = scratch / "neutral.exr"
            loaded.evaluate({}).save(str(neutral))
            model = ["--neutral", neutral, "--beta", beta]
        else:  # the rig's own fitted β
            model = ["--rig", rig]
        frames = list(frames)
        for done, frame in enumerate(frames, 1):
            out = Path(frame_path(pattern, frame))
            targets = [out] + ([Path(frame_path(geometric_pattern, frame))] if geometric else [])
            if not overwrite and all(t.exists() for t in targets):
                skipped += targets
                continue
            mesh_obj = scratch / "frame.obj"
            deformed.geometryAtFrame(float(frame)).saveToFile(str(mesh_obj))
            out.parent.mkdir(parents=True, exist_ok=True)
            divergence = ["--rest", rest_obj, "--mesh", mesh_obj]
            if overwrite or not out.exists():
                _run([command, "-q", "geo", "divergence", *divergence, "--per", "texel", "--out", out,
                      "--overwrite", *(["--size", size] if size else [])], f"frame {frame}")
                written.append(out)
            else:
                skipped.append(out)
            if geometric and (overwrite or not targets[1].exists()):
                targets[1].parent.mkdir(parents=True, exist_ok=True)
                _run([command, "-q", "geo", "eval", *model, *divergence, "--out", targets[1], "--overwrite"],
                     f"frame {frame} (geometric haemoglobin)")
                written.append(targets[1])
            if progress is not None and progress(done, len(frames)) is False:
                break
    return written, skipped


def bake_node(node):
    """The Bake button: the node's own parameters; errors shown to the artist."""
    start, end = node.evalParmTuple("framerange")
    rig, beta = node.evalParm("rig").strip(), node.evalParm("beta").strip()
    pattern = node.parm("bakefile").unexpandedString()  # $F4 is expanded per frame, not at the button's
    geometric = pattern.replace("divergence", "geometric_haemoglobin")  # written when there is a β
    try:
        written, skipped = bake(node.path(), range(int(start), int(end) + 1), pattern, rig=rig or None,
                                beta=beta or None, geometric_pattern=geometric)
    except BakeError as error:
        if hou.isUIAvailable():
            hou.ui.displayMessage(f"Perfuse bake: {error}", severity=hou.severityType.Error)
        raise hou.NodeError(f"bake: {error}") from None
    if hou.isUIAvailable():
        hou.ui.displayMessage(f"Perfuse bake: {len(written)} maps written, {len(skipped)} already there")
    return written, skipped


def parse_frames(text):
    match = re.fullmatch(r"(-?\d+)(?:-(-?\d+))?", text.strip())
    if not match:
        raise argparse.ArgumentTypeError(f"--frames takes START-END or one frame, not {text!r}")
    start = int(match.group(1))
    end = int(match.group(2)) if match.group(2) else start
    if end < start:
        raise argparse.ArgumentTypeError(f"--frames {text}: the end is before the start")
    return range(start, end + 1)


def main(argv=None):
    parser = argparse.ArgumentParser(prog="hython -m perfuse_houdini.bake", description=__doc__.split("\n\n")[0])
    parser.add_argument("--hip", help="scene to load first")
    parser.add_argument("--node", required=True, help="the Perfuse Divergence SOP, e.g. /obj/face/perfuse1")
    parser.add_argument("--frames", required=True, type=parse_frames, help="START-END")
    parser.add_argument("--out", required=True, help="divergence maps, with $F4 (e.g. $HIP/div.$F4.exr)")
    parser.add_argument("--size", type=int, help="map size (default: the rig's width)")
    parser.add_argument("--rig", help="rig folder (map size; the neutral for --beta)")
    parser.add_argument("--beta", help="β map: also write the geometric haemoglobin")
    parser.add_argument("--geometric-out", help="geometric haemoglobin maps, with $F4 (with --beta or a rig "
                                                "holding β)")
    parser.add_argument("--overwrite", action="store_true", help="replace maps that exist")
    args = parser.parse_args(argv)
    try:
        if args.hip:
            hou.hipFile.load(args.hip, suppress_save_prompt=True, ignore_load_warnings=True)
        written, skipped = bake(args.node, args.frames, args.out, args.size, args.rig, args.beta,
                                args.geometric_out, args.overwrite,
                                progress=lambda done, total: print(f"frame {done}/{total}", file=sys.stderr))
    except (BakeError, hou.Error) as error:
        print(f"perfuse_houdini.bake: error: {error}", file=sys.stderr)
        return 1
    print(f"{len(written)} maps written, {len(skipped)} already there")
    return 0


if __name__ == "__main__":
    sys.exit(main())
