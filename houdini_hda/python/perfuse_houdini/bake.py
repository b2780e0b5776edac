"""Bake the Perfuse Divergence SOP's inputs to per-frame texel-space maps, for renderers and the farm.

For each frame: the SOP's first input (the animated face) at that frame against its second input (the
rest face, with UVs), read as arrays (hou.Geometry: P, polygons, uv), give the texel-space divergence
map and, with a β (the rig's own fitted one, or a given map used with the rig's neutral haemoglobin),
the geometric haemoglobin — computed in Houdini's process by the binding (perfuse.texel_bake, on the
host runtime), as `perfuse geo divergence --per texel` and `perfuse geo eval` would. Each map is written
atomically; maps already there are left alone unless overwrite is asked.

    hython -m perfuse_houdini.bake --hip shot.hip --node /obj/face/perfuse_divergence1 \\
        --frames 1001-1100 --out '$HIP/perfuse/divergence.$F4.exr'

(--frames is a frame list as every Perfuse tool reads it, "1001-1100x2,1200" too; $F4, #### and %04d in
--out mean what they mean to the CLI and the farm: perfuse.sequence)

(a TOP Python Script / Generic Generator or a ROP Shell can run exactly this line), or the node's Bake
button, which uses its Divergence Maps, Frame Range, Rig Folder and Beta Map parameters.
"""

import argparse
import sys

import hou
import numpy

from perfuse import sequence, texel_bake
from perfuse.texel_bake import HostMesh


class BakeError(RuntimeError):
    pass


def frame_path(pattern, frame, option="--out"):
    """`pattern` at `frame`: its frame tokens ($F, $F4, and also ####, %04d) put in by the core's sequence
    layer (perfuse.sequence.frame_path: one meaning each, as the CLI and the farm read them), then Houdini's
    other variables ($HIP, $JOB, ${F}, $FF, ...) expanded at that frame (hou.expandStringAtFrame)."""
    return hou.expandStringAtFrame(sequence.frame_path(pattern, int(frame), option), float(frame))


def positions_of(geometry):
    """The points' positions, (#points, 3) float32 (hou.Geometry.pointFloatAttribValues("P"))."""
    return numpy.asarray(geometry.pointFloatAttribValues("P"), dtype=numpy.float32).reshape(-1, 3)


def mesh_arrays(geometry, what):
    """A SOP's geometry as a perfuse.texel_bake.HostMesh: polygons with their point numbers and the uv
    attribute, a point attribute (one UV per point) or a vertex attribute (one per polygon corner)."""
    sizes, corners, vertex_uvs = [], [], []
    uv_on_vertices = geometry.findPointAttrib("uv") is None and geometry.findVertexAttrib("uv") is not None
    for prim in geometry.prims():
        if prim.type() != hou.primType.Polygon:
            raise BakeError(f"{what}: primitive {prim.number()} is a {prim.type().name()}, expected polygons only")
        points = [point.number() for point in prim.points()]
        sizes.append(len(points))
        corners += points
        if uv_on_vertices:
            vertex_uvs += [vertex.attribValue("uv")[:2] for vertex in prim.vertices()]
    if not sizes:
        raise BakeError(f"{what}: no polygons")
    if uv_on_vertices:
        uvs, face_uvs = numpy.asarray(vertex_uvs, dtype=numpy.float32), numpy.arange(len(corners))
    elif geometry.findPointAttrib("uv") is not None:
        uvs = numpy.asarray(geometry.pointFloatAttribValues("uv"), dtype=numpy.float32).reshape(len(positions_of(geometry)), -1)[:, :2]
        face_uvs = corners
    else:
        raise BakeError(f"{what}: no uv attribute (point or vertex); a texel-space bake needs UVs")
    return HostMesh(positions_of(geometry), sizes, corners, uvs, face_uvs)


def bake(node_path, frames, pattern, size=None, rig=None, beta=None, geometric_pattern=None, overwrite=False,
         progress=None):
    """Writes the divergence map of every frame (and the geometric haemoglobin when there is a β), in
    Houdini's own process through the binding (perfuse.texel_bake on the host runtime): the SOP's first
    input (the animated face) at each frame against its second (the rest face, with UVs). Returns
    (written, skipped) lists of paths."""
    import perfuse

    node = hou.node(node_path)
    if node is None:
        raise BakeError(f"no node {node_path}")
    deformed, rest = node.input(0), node.input(1)
    if deformed is None or rest is None:
        raise BakeError(f"{node_path}: both inputs must be connected (animated face, rest face)")
    loaded = None
    if rig:
        try:
            loaded = perfuse.Rig.load(rig)
        except (perfuse.PerfuseError, OSError) as error:
            raise BakeError(f"rig {rig}: {error}") from None
    if beta and not rig:
        raise BakeError("a β map needs the rig folder too (its neutral haemoglobin)")
    if beta and not geometric_pattern:
        raise BakeError("a β map needs a pattern for the geometric haemoglobin maps")
    geometric = bool(geometric_pattern) and (bool(beta) or (loaded is not None and
                                                             "beta" in loaded.manifest.get("maps", {})))
    frames = list(frames)
    try:
        for option, text in (("--out", pattern), ("--geometric-out", geometric_pattern if geometric else None)):
            if text is not None:
                sequence.frame_paths(text, frames, option)  # a token Perfuse does not read, or none for frames
        return texel_bake.bake_divergence(
            mesh_arrays(rest.geometry(), f"{rest.path()} (the rest face)"), frames,
            lambda frame: positions_of(deformed.geometryAtFrame(float(frame))),
            lambda frame: frame_path(pattern, frame), size=size, rig=loaded, beta=beta,
            geometric_path=(lambda frame: frame_path(geometric_pattern, frame, "--geometric-out")) if geometric
            else None, overwrite=overwrite, progress=progress)
    except (perfuse.PerfuseError, ValueError, OSError) as error:
        raise BakeError(str(error)) from None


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
    """--frames: a frame list as every Perfuse tool reads it (perfuse.sequence.parse_frame_list: "1001-1100",
    "1-10x2,20", "7"; negative frames allowed, as Houdini's timeline has them)."""
    try:
        return sequence.parse_frame_list(text, "--frames", allow_negative=True)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def main(argv=None):
    parser = argparse.ArgumentParser(prog="hython -m perfuse_houdini.bake", description=__doc__.split("\n\n")[0])
    parser.add_argument("--hip", help="scene to load first")
    parser.add_argument("--node", required=True, help="the Perfuse Divergence SOP, e.g. /obj/face/perfuse1")
    parser.add_argument("--frames", required=True, type=parse_frames,
                        help="frame list: START-END, START-ENDxSTEP, or a comma list of those and frames")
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
