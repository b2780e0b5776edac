"""Bakes for renderers and the farm (renderers read file nodes, not custom nodes): EXR sequences.

bake_outputs(network, frames, folder): the rig's outputs (haemoglobin, melanin, ...) for every frame,
    from the weights the network is driven by at that frame (cmds.getAttr(plug, time=frame): the blend
    shape's or wheel's animation), through perfuse.host.bake_sequence (the core evaluates; each file is
    written atomically; files already there are left alone unless existing="overwrite").
bake_divergence(mesh, rest, frames, pattern): the texel-space divergence of a mesh against its rest
    mesh for every frame (the map the network's attribute_input file node reads; pattern: "div.####.exr",
    the frame tokens of perfuse.sequence, as the CLI and the farm read them), and with a β (the
    rig's own, or a given map) the geometric haemoglobin: the mesh at each frame (MFnMesh: points, faces,
    UVs) goes to the binding in Maya's own process (perfuse.texel_bake, on the host runtime), no command.
Progress shows in Maya's progress window and can be cancelled there. Errors: MGlobal.displayError.
"""

import numpy
from maya import cmds
from maya.api import OpenMaya as om

from perfuse import host, sequence, texel_bake
from perfuse.texel_bake import HostMesh

from .errors import fail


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


def mesh_arrays(mesh_name, need_uvs=True):
    """The mesh shape `mesh_name` as it is now (MFnMesh: object-space points, faces, the current UV set)
    as a perfuse.texel_bake.HostMesh."""
    selection = om.MSelectionList()
    selection.add(mesh_name)
    mesh = om.MFnMesh(selection.getDagPath(0))
    points = numpy.array([(p.x, p.y, p.z) for p in mesh.getPoints(om.MSpace.kObject)], dtype=numpy.float32)
    counts, vertices = mesh.getVertices()
    if not need_uvs:
        return HostMesh(points, list(counts), list(vertices))
    us, vs = mesh.getUVs()
    uv_counts, uv_ids = mesh.getAssignedUVs()
    if len(uv_ids) != len(vertices) or list(uv_counts) != list(counts):
        fail(f"{mesh_name}: every face needs UVs in the current UV set for a texel-space bake")
    return HostMesh(points, list(counts), list(vertices), numpy.column_stack([us, vs]), list(uv_ids))


def bake_divergence(mesh, rest, frames, pattern, size=None, rig=None, beta=None, geometric_pattern=None,
                    overwrite=False):
    """pattern, geometric_pattern: frame-path patterns as every Perfuse tool reads them (perfuse.sequence:
    "div.####.exr", "div.%04d.exr", "div.$F4.exr"). Returns (written, skipped). The divergence and the
    geometric haemoglobin are computed in Maya's process by the binding (perfuse.texel_bake: the host
    runtime, or its numpy path), from MFnMesh's arrays."""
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
    # The geometric haemoglobin: with a given β map, or the rig's own fitted β.
    geometric = bool(geometric_pattern) and (bool(beta) or (rig_object is not None and
                                                             "beta" in rig_object.manifest.get("maps", {})))
    now = cmds.currentTime(query=True)

    def positions_at(frame):
        cmds.currentTime(float(frame), edit=True)
        return mesh_arrays(mesh, need_uvs=False).positions

    frames = list(frames)
    try:  # the patterns' tokens, checked before the progress window opens
        paths = dict(zip(frames, sequence.frame_paths(pattern, frames, "pattern")))
        geometric_paths = dict(zip(frames, sequence.frame_paths(geometric_pattern, frames, "geometric_pattern"))) \
            if geometric else None
    except ValueError as error:
        fail(f"bake of {mesh}: {error}")
    progress = _Progress("Perfuse: baking the divergence", len(frames))
    try:
        return texel_bake.bake_divergence(
            mesh_arrays(rest), frames, positions_at, paths.__getitem__, size=size,
            rig=rig_object if geometric or size is None else None, beta=beta,
            geometric_path=geometric_paths.__getitem__ if geometric else None,
            overwrite=overwrite, progress=lambda done, total: progress(done))
    except (perfuse.PerfuseError, ValueError, OSError) as error:
        fail(f"bake of {mesh}: {error}")
    finally:
        progress.close()
        cmds.currentTime(now, edit=True)
