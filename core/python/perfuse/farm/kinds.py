"""The batch kinds the farm knows: each turns a contiguous frame range into `perfuse` command lines.

A kind is a CLI verb that takes a frame range and writes one output per frame. Its `steps(params, first,
last)` gives the invocations for one task (each: the frames it covers, the argv after `perfuse -q`, and
the per-frame outputs when their names are known), so the farm never needs to know what the verb does.

    rig-eval          perfuse rig eval RIG --curve C --frames A-B --out H.%04d.exr --skip-existing
    invert            perfuse invert PHOTO --lut L --frames A-B --out-dir D --skip-existing   (issue 5)
    session-project   perfuse session project SESSION --frames A-B --out-dir D --skip-existing (issue 8)
    from-take         perfuse session from-take TAKE --rig R --meshes M --out-dir D --chunk --frames A-B
                      --overwrite per chunk, then one task after all of them: ... --merge --frames ALL
                      --overwrite (issue 25; a chunk whose record is there and lists no failed raw frame
                      is skipped by the farm, so --overwrite only replaces an interrupted attempt's files)
    each              any per-frame verb, once per frame, the frame tokens in its arguments replaced by the
                      frame (geo divergence, convert, ...); the farm skips frames whose --output exists and
                      passes --overwrite for the others (a retry of a frame that wrote only part of its
                      outputs replaces that part; a finished frame is never run again)

Frame tokens are the CLI's, read by the core itself (perfuse.sequence over perfuse/base/sequence.h): %d,
%0Nd (zero-padded to N), a run of N '#' (zero-padded to N; a single # as %d), $F / $FN (Houdini); %% is a
literal %.

A kind with `merge` has one more task, after every chunk task and depending on all of them (Dask runs it
only when every chunk succeeded): `merge(params, frames)` gives its steps. Such a kind is not rerun frame by
frame after a failure (`splits`: a split chunk's records would overlap the failed one's).

`verb` names the CLI subcommand path; a kind whose verb the built `perfuse` lacks is refused before
anything is submitted (see `verb_available`). New kinds: `register(BatchKind(...))`.
"""

import re
import subprocess
from dataclasses import dataclass, field
from typing import Callable, Dict, List, Optional, Sequence, Tuple

from .. import sequence

has_frame_token = sequence.has_frame_token  # whether a path holds a frame token (the CLI's)


def frame_path(pattern, frame):
    """`pattern` with every frame token replaced by `frame`, as the CLI does (a path without a token is
    used as written; in one with a token, %% is a literal %): perfuse.sequence.frame_path."""
    return sequence.frame_path(pattern, frame)


def substitute_frame(argument, frame):
    """One argument of the `each` kind at `frame`: its frame tokens replaced; an argument without one (or
    with a spelling the CLI does not read, which the verb then names) as written."""
    return frame_path(argument, frame) if has_frame_token(argument) else argument


@dataclass
class Step:
    """One `perfuse` invocation of a task: the frames it covers, its argv after `perfuse -q`, and the
    output files of each frame (None where the verb names them itself). `farm_skips`: the farm, not the
    verb, skips the step when every output already exists (verbs without --skip-existing)."""
    frames: List[int]
    argv: List[str]
    outputs: Optional[List[List[str]]] = None
    farm_skips: bool = False
    # With farm_skips: the outputs are from-take chunk records (JSON, schema "perfuse.take_chunk"), and the
    # step is skipped only when each lists no raw frame that failed (a failed chunk must fail again).
    clean_records: bool = False

    def as_dict(self):
        return {"frames": list(self.frames), "argv": list(self.argv), "outputs": self.outputs,
                "farm_skips": self.farm_skips, "clean_records": self.clean_records}


@dataclass(frozen=True)
class Option:
    """One parameter of a kind: its command-line flag, help, and whether it is required."""
    flag: str
    help: str
    required: bool = True
    positional: bool = False

    @property
    def name(self):
        return self.flag.lstrip("-").replace("-", "_")


@dataclass(frozen=True)
class BatchKind:
    name: str
    help: str
    verb: Tuple[str, ...]                 # the CLI subcommand path, e.g. ("rig", "eval")
    options: Tuple[Option, ...]
    steps: Callable[[Dict, int, int], List[Step]]
    origin: str = ""                      # where the verb's command line is specified
    accepts_extra: bool = True            # extra arguments after `--` go to the verb as they are
    validate: Optional[Callable[[Dict], None]] = field(default=None, compare=False)
    # The steps of one final task after every chunk task, (params, all frames) -> steps; None: no such task.
    merge: Optional[Callable[[Dict, List[int]], List[Step]]] = field(default=None, compare=False)
    splits: bool = True                   # a failed chunk is rerun frame by frame (unless --no-split)


KINDS: Dict[str, BatchKind] = {}


def register(kind):
    """Adds a kind to the registry (a name used twice is an error)."""
    if kind.name in KINDS:
        raise ValueError(f"batch kind {kind.name!r} is registered twice")
    KINDS[kind.name] = kind
    return kind


def kind(name):
    """The registered kind called `name`; a KeyError lists the known ones."""
    try:
        return KINDS[name]
    except KeyError:
        raise KeyError(f"no batch kind {name!r} (known: {', '.join(sorted(KINDS))})") from None


def _range(first, last):
    return f"{first}-{last}"


# ---- rig eval over a shot -----------------------------------------------------------------------------

def _rig_eval_validate(params):
    if not has_frame_token(params["out"]):
        raise ValueError(f"rig-eval --out {params['out']!r}: expected a frame pattern such as H.%04d.exr")


def _rig_eval_steps(params, first, last):
    frames = list(range(first, last + 1))
    argv = ["rig", "eval", params["rig"], "--curve", params["curve"], "--frames", _range(first, last),
            "--out", params["out"], "--skip-existing", *params.get("extra", [])]
    return [Step(frames, argv, [[frame_path(params["out"], f)] for f in frames])]


register(BatchKind(
    name="rig-eval", help="perfuse rig eval RIG --curve C over a shot: one map per frame",
    verb=("rig", "eval"),
    options=(Option("rig", "Rig folder (NAME.perfuse)", positional=True),
             Option("--curve", "Weights curve, CSV or JSON"),
             Option("--out", "Output pattern, e.g. H.%04d.exr")),
    steps=_rig_eval_steps, origin="docs/rig.md", validate=_rig_eval_validate))


# ---- chromophore inversion of a photo sequence (issue 5, item 7) ---------------------------------------

INVERT_MAPS = ("melanin", "haemoglobin", "shading", "confidence")


def _invert_outputs(params, frame):
    """The files `perfuse invert` writes for one frame of a sequence (core/cli/verb_invert.cpp): NAME.0001.exr
    and, with --previews (a sequence writes none unless asked), NAME.0001.png, the frame zero-padded to
    PHOTO's first token's digits (at least 4)."""
    suffix = "." + sequence.padded_frame(frame, max(sequence.frame_pattern(params["photo"], "PHOTO").digits, 4))
    kinds = (".exr", ".png") if "--previews" in params.get("extra", []) else (".exr",)
    return [f"{params['out_dir']}/{name}{suffix}{ext}" for name in INVERT_MAPS for ext in kinds]


def _invert_validate(params):
    if not has_frame_token(params["photo"]):
        raise ValueError(f"invert {params['photo']!r}: expected a frame pattern such as photo.%04d.tif or "
                         f"photo.####.tif")


def _invert_steps(params, first, last):
    frames = list(range(first, last + 1))
    argv = ["invert", params["photo"], "--lut", params["lut"], "--frames", _range(first, last),
            "--out-dir", params["out_dir"], "--skip-existing", *params.get("extra", [])]
    return [Step(frames, argv, [_invert_outputs(params, f) for f in frames])]


register(BatchKind(
    name="invert", help="perfuse invert PHOTO --lut L over a photo sequence (issue 5)",
    verb=("invert",),
    options=(Option("photo", "Photo pattern, e.g. photo.%04d.tif", positional=True),
             Option("--lut", "Skin LUT EXR"),
             Option("--out-dir", "Output folder")),
    steps=_invert_steps, origin="issue 5, item 7", validate=_invert_validate))


# ---- capture session projection (issue 8, item 8) -------------------------------------------------------

def _session_project_steps(params, first, last):
    frames = list(range(first, last + 1))
    argv = ["session", "project", params["session"], "--frames", _range(first, last),
            "--out-dir", params["out_dir"], "--skip-existing", *params.get("extra", [])]
    # One EXR per frame id (core/cli/verb_session.cpp): frame_0001.exr.
    return [Step(frames, argv, [[f"{params['out_dir']}/frame_{sequence.padded_frame(f, 4)}.exr"] for f in frames])]


register(BatchKind(
    name="session-project", help="perfuse session project SESSION over its frames (issue 8)",
    verb=("session", "project"),
    options=(Option("session", "Session folder", positional=True),
             Option("--out-dir", "Output folder")),
    steps=_session_project_steps, origin="issue 8, item 8"))


# ---- a recorder take made a session, over a farm (issue 25) -----------------------------------------------

def frame_list_text(frames):
    """The core's frame-list text for sorted, unique `frames`: "0-9,20,22-23"."""
    ranges = []
    for frame in frames:
        if ranges and frame == ranges[-1][1] + 1:
            ranges[-1][1] = frame
        else:
            ranges.append([frame, frame])
    return ",".join(str(a) if a == b else f"{a}-{b}" for a, b in ranges)


def from_take_record(params, first, last):
    """The chunk record `session from-take --chunk --frames FIRST-LAST` writes (core/capture/src/session/
    take_chunks.cpp: OUT/chunks/from_take_FIRST-LAST.json, the ids zero-padded to 4)."""
    return f"{params['out_dir']}/chunks/from_take_{first:04d}-{last:04d}.json"


def _from_take_common(params):
    policy = [] if "--overwrite" in params.get("extra", []) else ["--overwrite"]
    return ["session", "from-take", params["take"], "--rig", params["rig"], "--meshes", params["meshes"],
            "--out-dir", params["out_dir"], *policy, *params.get("extra", [])]


def _from_take_validate(params):
    refused = {"--chunk", "--merge", "--frames", "--out-dir", "--skip-existing"} & set(params.get("extra", []))
    if refused:
        raise ValueError(f"from-take: {', '.join(sorted(refused))} after -- : the farm sets --chunk, --merge, "
                         f"--frames and --out-dir itself (from-take has no --skip-existing)")


def _from_take_steps(params, first, last):
    frames = list(range(first, last + 1))
    argv = _from_take_common(params) + ["--chunk", "--frames", _range(first, last)]
    # --overwrite: the farm runs a chunk only when its record is missing (or lists a failed raw frame), so
    # what is there of its frames is the remains of an interrupted attempt, replaced with the same bytes.
    record = from_take_record(params, first, last)
    return [Step(frames, argv, [[record] for _ in frames], farm_skips=True, clean_records=True)]


def _from_take_merge(params, frames):
    # Always run (cheap: records, thumbnails, the manifest), so a rerun reports a failed raw frame again.
    argv = _from_take_common(params) + ["--merge", "--frames", frame_list_text(frames)]
    return [Step(list(frames), argv)]


register(BatchKind(
    name="from-take", help="perfuse session from-take TAKE over a farm: frame-range chunks, then one merge",
    verb=("session", "from-take"),
    options=(Option("take", "Take folder (perfuse capture record) or its session.json", positional=True),
             Option("--rig", "Camera rig: a COLMAP text folder or an OpenCV calibration YAML file"),
             Option("--meshes", "Mesh per frame: a pattern with #### or %04d"),
             Option("--out-dir", "Session folder")),
    steps=_from_take_steps, origin="issue 25, item 3", validate=_from_take_validate, merge=_from_take_merge,
    splits=False))


# ---- any per-frame verb ----------------------------------------------------------------------------------

def _each_validate(params):
    command = params.get("extra", [])
    if not command:
        raise ValueError("each: give the verb after --, e.g. -- geo divergence --rest r.obj "
                         "--mesh m.%04d.obj --out d.%04d.csv")
    if not has_frame_token(params["output"]):
        raise ValueError(f"each --output {params['output']!r}: expected a frame pattern such as d.%04d.csv")


def _each_steps(params, first, last):
    steps = []
    # The farm runs a frame only when its --output is missing; what else of that frame is there is the
    # remains of an interrupted attempt, replaced (the verbs refuse existing outputs otherwise).
    policy = [] if {"--overwrite", "--skip-existing"} & set(params["extra"]) else ["--overwrite"]
    for frame in range(first, last + 1):
        argv = [substitute_frame(argument, frame) for argument in params["extra"]] + policy
        steps.append(Step([frame], argv, [[frame_path(params["output"], frame)]], farm_skips=True))
    return steps


register(BatchKind(
    name="each", help="any per-frame verb, once per frame (%%04d in its arguments is the frame)",
    verb=(),
    options=(Option("--output", "The verb's output pattern, e.g. d.%04d.csv: frames where it exists "
                    "are skipped"),),
    steps=_each_steps, origin="generic", validate=_each_validate))


# ---- is a verb in the built CLI? ---------------------------------------------------------------------

def _subcommands(help_text):
    """The names CLI11 lists under "Subcommands:" (two spaces, the name; descriptions wrap deeper)."""
    names, inside = set(), False
    for line in help_text.splitlines():
        if line.startswith("Subcommands:"):
            inside = True
        elif inside and line and not line.startswith(" "):
            inside = False
        elif inside:
            match = re.match(r"  (\S+)", line)
            if match:
                names.add(match.group(1))
    return names


def verb_available(perfuse, verb: Sequence[str]):
    """Whether `perfuse` has the subcommand path `verb` (e.g. ("session", "project")), read from its
    --help listings (CLI11 prints the top-level help for an unknown verb with --help, exit 0)."""
    prefix = []
    for name in verb:
        result = subprocess.run([perfuse, *prefix, "--help"], capture_output=True, text=True,
                                stdin=subprocess.DEVNULL, timeout=60)
        if result.returncode != 0 or name not in _subcommands(result.stdout):
            return False
        prefix.append(name)
    return True
