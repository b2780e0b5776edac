"""Bakes for renderers and the farm (renderers read file nodes, not custom nodes): EXR sequences.

bake_outputs(network, frames, folder): the rig's outputs (haemoglobin, melanin, ...) for every frame,
    from the weights the network is driven by at that frame (cmds.getAttr(plug, time=frame): the blend
    shape's or wheel's animation), through perfuse.host.bake_sequence (the core evaluates; each file is
    written atomically; files already there are left alone unless existing="overwrite").
bake_divergence(mesh, rest, frames, pattern): the texel-space divergence of a mesh against its rest
    mesh for every frame (the map the network's attribute_input file node reads), and with a β (the
    rig's own, or a given map) the geometric haemoglobin: the mesh at each frame (MFnMesh: points, faces,
    UVs) is written as OBJ and the perfuse command does the raster (`perfuse geo divergence --per texel`, `perfuse geo eval`).
Progress shows in Maya's progress window and can be cancelled there. Errors: MGlobal.displayError.
"""

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

from maya import cmds
from maya.api import OpenMaya as om

from perfuse import host

from .errors import fail

MODULE = Path(__file__).resolve().parents[2]  # <module>/scripts/perfuse_maya/bake.py


class _Progress:
    def __init__(self, title, total):
        self.total = total
        cmds.progressWindow(title=title, progress=0, maxValue=max(1, total), status="", isInterruptable=True)

    def __call__(self, done, total=None, path=None):
        cmds.progressWindow(edit=True, progress=done, status=f"{done}/{self.total}")
        return not cmds.progressWindow(query=True, isCancelled=True)

    def close(self):
        cmds.progressWindow(endProgress=True)


def bake_outputs(network, frames, folder, outputs=("haemoglobin",), existing="skip"):
    """Returns the perfuse.host.BakeReport."""
    frames = list(frames)

    def weights_at(frame):
        return {name: float(cmds.getAttr(plug, time=float(frame))) for name, plug in network.weight_plugs.items()}

    progress = _Progress("Perfuse: baking the rig", len(frames) * len(outputs))
    try:
        return host.bake_sequence(network.rig, frames, weights_at, folder, tuple(outputs), existing=existing,
                                  progress=progress)
    except (FileExistsError, ValueError, OSError) as error:
        fail(f"bake to {folder}: {error}")
    finally:
        progress.close()


def perfuse_command():
    for candidate in (os.environ.get("PERFUSE_CLI"), str(MODULE / "bin" / "perfuse"), shutil.which("perfuse")):
        if candidate and os.path.isfile(candidate) and os.access(candidate, os.X_OK):
            return candidate
    fail("cannot find the perfuse command: set PERFUSE_CLI, or install it in the module's bin/ or on PATH")


def write_obj(path, mesh_name):
    """The mesh shape `mesh_name` as it is now (points in object space, faces, the current UV set) as OBJ."""
    selection = om.MSelectionList()
    selection.add(mesh_name)
    mesh = om.MFnMesh(selection.getDagPath(0))
    points = mesh.getPoints(om.MSpace.kObject)
    counts, vertices = mesh.getVertices()
    us, vs = mesh.getUVs()
    uv_counts, uv_ids = mesh.getAssignedUVs()
    if len(uv_ids) != len(vertices) or list(uv_counts) != list(counts):
        fail(f"{mesh_name}: every face needs UVs in the current UV set for a texel-space bake")
    lines = [f"v {p.x!r} {p.y!r} {p.z!r}" for p in points]
    lines += [f"vt {u!r} {v!r}" for u, v in zip(us, vs)]
    start = 0
    for count in counts:
        corners = range(start, start + count)
        lines.append("f " + " ".join(f"{vertices[i] + 1}/{uv_ids[i] + 1}" for i in corners))
        start += count
    Path(path).write_text("\n".join(lines) + "\n")


def _run(command, what):
    result = subprocess.run([str(c) for c in command], capture_output=True, text=True)
    if result.returncode != 0:
        fail(f"{what}: {result.stderr.strip() or result.stdout.strip()}")


def bake_divergence(mesh, rest, frames, pattern, size=None, rig=None, beta=None, geometric_pattern=None,
                    overwrite=False):
    """pattern, geometric_pattern: paths with "{frame:04d}"-style fields. Returns (written, skipped)."""
    for name in (mesh, rest):
        if not cmds.objExists(name) or cmds.nodeType(name) != "mesh":
            fail(f"{name!r} is not a mesh shape")
    if beta and (not rig or not geometric_pattern):
        fail("a β map needs the rig folder (its neutral haemoglobin) and a geometric_pattern")
    import perfuse
    rig_object = None
    if rig:
        try:
            rig_object = perfuse.Rig.load(rig)
        except (perfuse.PerfuseError, OSError) as error:
            fail(f"cannot load the rig {rig}: {error}")
    size = size or (rig_object.width if rig_object else None)
    # The geometric haemoglobin: with a given β map, or the rig's own fitted β.
    geometric = bool(geometric_pattern) and (bool(beta) or (rig_object is not None and
                                                             "beta" in rig_object.manifest.get("maps", {})))
    command = perfuse_command()
    frames = list(frames)
    written, skipped = [], []
    now = cmds.currentTime(query=True)
    progress = _Progress("Perfuse: baking the divergence", len(frames))
    try:
        with tempfile.TemporaryDirectory(prefix="perfuse_bake_") as scratch:
            scratch = Path(scratch)
            rest_obj, mesh_obj = scratch / "rest.obj", scratch / "frame.obj"
            write_obj(rest_obj, rest)
            model = ["--rig", rig]
            if beta:
                neutral = scratch / "neutral.exr"
                rig_object.evaluate({}).save(str(neutral))
                model = ["--neutral", neutral, "--beta", beta]
            for done, frame in enumerate(frames, 1):
                targets = [Path(pattern.format(frame=frame))]
                if geometric:
                    targets.append(Path(geometric_pattern.format(frame=frame)))
                todo = [t for t in targets if overwrite or not t.exists()]
                skipped += [t for t in targets if t not in todo]
                if todo:
                    cmds.currentTime(float(frame), edit=True)
                    write_obj(mesh_obj, mesh)
                    inputs = ["--rest", rest_obj, "--mesh", mesh_obj]
                    for target in todo:
                        target.parent.mkdir(parents=True, exist_ok=True)
                        if target == targets[0]:
                            _run([command, "-q", "geo", "divergence", *inputs, "--per", "texel", "--out", target,
                                  "--overwrite", *(["--size", size] if size else [])], f"frame {frame}")
                        else:
                            _run([command, "-q", "geo", "eval", *model, *inputs, "--out", target, "--overwrite"],
                                 f"frame {frame} (geometric haemoglobin)")
                        written.append(target)
                if not progress(done):
                    break
    finally:
        progress.close()
        cmds.currentTime(now, edit=True)
    return written, skipped
