"""The texel-space divergence bake every host shares (Maya's bake_divergence, Houdini's Bake button and
`hython -m perfuse_houdini.bake`): a host hands over its rest mesh and a function giving the deformed
positions at a frame, and gets one EXR per frame of the per-texel surface divergence — and, with a β,
the geometric haemoglobin H = neutral + β · divergence — computed in the host's own process by the
binding (the host runtime, or the numpy path), not by a `perfuse` command the workstation may not have.

    from perfuse.texel_bake import HostMesh, bake_divergence
    rest = HostMesh(positions, face_sizes, face_vertices, uvs, face_uvs)
    written, skipped = bake_divergence(rest, frames, positions_at,
                                       lambda f: sequence.frame_path("div.%04d.exr", f), size=2048)

Every map is written atomically (beside, then renamed); a frame whose maps are all there is left alone
unless overwrite=True, so an interrupted bake resumes where it stopped (the decision is the core's sequence
layer's, perfuse.sequence.plan: a frame with only some of its maps is written again, whole).
"""

from dataclasses import dataclass
from pathlib import Path

import numpy


DEFAULT_SIZE = 2048  # texels per side without a rig, as `perfuse geo divergence --size`


@dataclass
class HostMesh:
    """A host's mesh as arrays: positions (V, 3); face_sizes (F,) corners per face; face_vertices (the
    faces' vertex indices one after another); uvs (U, 2), u right, v up; face_uvs one UV index per
    corner, in face_vertices' order (-1: none)."""

    positions: numpy.ndarray
    face_sizes: numpy.ndarray
    face_vertices: numpy.ndarray
    uvs: numpy.ndarray = None
    face_uvs: numpy.ndarray = None

    def __post_init__(self):
        self.positions = numpy.ascontiguousarray(self.positions, dtype=numpy.float32).reshape(-1, 3)
        self.face_sizes = numpy.ascontiguousarray(self.face_sizes, dtype=numpy.intc)
        self.face_vertices = numpy.ascontiguousarray(self.face_vertices, dtype=numpy.intc)
        if self.uvs is not None:
            self.uvs = numpy.ascontiguousarray(self.uvs, dtype=numpy.float32).reshape(-1, 2)
            self.face_uvs = numpy.ascontiguousarray(self.face_uvs, dtype=numpy.intc)


def _exr(path, what):
    path = Path(path)
    if path.suffix.lower() != ".exr":
        raise ValueError(f"{what} {path}: the bake writes OpenEXR (.exr), the only format a host runtime writes")
    return path


def bake_divergence(rest, frames, positions_at, divergence_path, size=None, rig=None, beta=None,
                    geometric_path=None, overwrite=False, progress=None):
    """Per frame: the texel divergence of positions_at(frame) against `rest`, written to
    divergence_path(frame); with geometric_path, also H = neutral + β · divergence there, β being the
    map file `beta` or else the rig's own fitted β, the neutral the rig's neutral haemoglobin.

    rest: HostMesh with UVs. positions_at(frame) -> (V, 3) positions (the host evaluates its deformed mesh
    at that frame; only called for frames with something to write). size: texels per side, or (width,
    height); default the rig's size, else DEFAULT_SIZE. rig: a perfuse.Rig (needed for the geometric haemoglobin).
    overwrite: replace maps that exist; else a frame whose maps are all there is skipped (perfuse.sequence.plan).
    progress(done, total): return False to stop. Returns (written, skipped) lists of Paths. Errors
    (ValueError, perfuse.PerfuseError) name the frame and what was expected; nothing half-written stays.
    """
    import perfuse
    from perfuse import sequence

    if rest.uvs is None or rest.face_uvs is None or not len(rest.uvs):
        raise ValueError("the rest mesh has no UVs: a texel-space bake needs a UV set")
    if geometric_path is not None and rig is None:
        raise ValueError("the geometric haemoglobin needs the rig folder (its neutral haemoglobin)")
    if beta is not None and geometric_path is None:
        raise ValueError("a β map needs a path pattern for the geometric haemoglobin maps")
    neutral = beta_map = None
    if geometric_path is not None:
        neutral = rig.map("neutral_haemoglobin")
        beta_map = perfuse.load_quantity(str(beta), "beta") if beta is not None else rig.map("beta")
    if size is None:  # the rig's size, else `perfuse geo divergence`'s default
        size = (rig.width, rig.height) if rig is not None else DEFAULT_SIZE
    width, height = (int(size), int(size)) if numpy.isscalar(size) else (int(size[0]), int(size[1]))
    if geometric_path is not None and (width, height) != (neutral.width, neutral.height):
        raise ValueError(f"size {width} x {height}: the geometric haemoglobin is at the rig's size "
                         f"{neutral.width} x {neutral.height}")
    divergence = perfuse.Divergence(rest.positions, rest.face_sizes, rest.face_vertices)
    frames = list(frames)
    targets = {}
    for frame in frames:
        targets[frame] = [_exr(divergence_path(frame), "divergence map")]
        if geometric_path is not None:
            targets[frame].append(_exr(geometric_path(frame), "geometric haemoglobin map"))
    for parent in sorted({target.parent for frame in frames for target in targets[frame]}):
        parent.mkdir(parents=True, exist_ok=True)
    actions = sequence.plan([(frame, targets[frame]) for frame in frames], "overwrite" if overwrite else "skip")
    written, skipped = [], []
    for done, (frame, action) in enumerate(zip(frames, actions), 1):
        if action == "skip":
            skipped += targets[frame]
        else:
            positions = numpy.asarray(positions_at(frame), dtype=numpy.float32).reshape(-1, 3)
            if positions.shape != rest.positions.shape:
                raise ValueError(f"frame {frame}: the mesh has {len(positions)} vertices, the rest mesh "
                                 f"{len(rest.positions)}: a bake needs the rest's topology")
            try:
                texels = divergence.per_texel(positions, rest.uvs, rest.face_uvs, (width, height))
            except (perfuse.PerfuseError, ValueError) as error:
                raise type(error)(f"frame {frame}: {error}") from None
            texels.save(str(targets[frame][0]))
            written.append(targets[frame][0])
            if geometric_path is not None:
                perfuse.geometric_haemoglobin(neutral, beta_map, texels).save(str(targets[frame][1]))
                written.append(targets[frame][1])
        if progress is not None and progress(done, len(frames)) is False:
            break
    return written, skipped
