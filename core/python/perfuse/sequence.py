"""The sequence layer for Python: the frame lists, frame-path patterns and output policy of every
per-frame tool (perfuse/base/frame_list.h and perfuse/base/sequence.h, through the C ABI's
perfuse_frame_list, perfuse_frame_pattern, perfuse_frame_path, perfuse_padded_frame and
perfuse_sequence_plan), so that a host's bake, the farm and the CLI read them alike:

    frame lists   "7", "1-150", "1-150x2" (also "1-150:2"), "1,3,5-9"              parse_frame_list
    patterns      %d, %0Nd (zero-padded to N), #### (one # per digit; # as %d),     frame_path, frame_pattern,
                  $F / $FN (Houdini); %% a literal % (in a path with a token)      has_frame_token, frame_paths
    the policy    an existing output is refused, overwritten, or its frame skipped  plan
                  when all of the frame's outputs exist (an interrupted frame is
                  written again, whole)

They run on the backend the binding chose (perfuse.backend()): the C library, or on the numpy backend (no
C library: docs/python_fallback.md) perfuse._numpy's twin of the core's code, tested equal to it. Where
the package was entered without its __init__, so that no library loads (the perfuse-farm client, which
runs the `perfuse` binary and never the library: core/python/scripts/perfuse-farm), the twin too. Errors: perfuse.InvalidArgumentError (a ValueError) naming the
option, the text and what was expected; perfuse.FileWriteError (an OSError) for outputs, and
OutputExistsError (also a FileExistsError) when `plan` refuses an output that exists.

    frames = sequence.parse_frame_list("1001-1100x2")
    paths = sequence.frame_paths("$HIP/div.$F4.exr", frames, option="--out")
    actions = sequence.plan(zip(frames, ([p] for p in paths)), "skip")     # ["skip", "write", ...]
"""

import ctypes
import os
import sys
from collections import namedtuple

from ._convert import check, int_in, optional_text_in, path_in, text_in, text_out
from .errors import FileWriteError

EXISTING = ("refuse", "overwrite", "skip")  # PerfuseExistingOutput, in its order
ACTIONS = ("write", "skip")  # PerfuseFrameAction, in its order

FramePattern = namedtuple("FramePattern", "tokens digits")  # how many frame tokens; the first's padding


class OutputExistsError(FileWriteError, FileExistsError):
    """plan refused an output that exists (under "refuse"): the core's message names it and the ways out."""


def _twin():
    from ._numpy import sequence

    return sequence


def _native():
    """The binding's _native module when its backend is the C library; None on the numpy backend, and where
    the package's __init__ (which chooses the backend) did not run."""
    backend = sys.modules.get(f"{__package__}._backend")
    return getattr(backend, "native", None)


def parse_frame_list(text, option="--frames", allow_negative=False):
    """The frames of a frame list, in the order written (a frame listed twice is there twice): "7",
    "1-150", "1-150x2", "1-150:2", "1,3,5-9", white space around items allowed; negative frames only with
    allow_negative. InvalidArgumentError names `option`, the text and the item at fault."""
    text_bytes, option_bytes = text_in(str(text), "text"), text_in(option, "option")
    native = _native()
    if native is None:
        return _twin().parse_frame_list(str(text), option, bool(allow_negative))
    frames, count = ctypes.POINTER(ctypes.c_int)(), ctypes.c_int()
    check(native.lib.perfuse_frame_list(text_bytes, option_bytes, 1 if allow_negative else 0, ctypes.byref(frames),
                                        ctypes.byref(count)))
    return frames[:count.value]


def frame_pattern(pattern, option="path"):
    """FramePattern(tokens, digits) of a path: how many frame tokens it holds (0: one file, used as written)
    and the first one's zero padding (0: none). A token Perfuse does not read (%4d, %00d, $F0, $F12) is an
    InvalidArgumentError naming `option`, the path and what to write."""
    pattern = os.fspath(pattern)
    native = _native()
    if native is None:
        return FramePattern(*_twin().frame_pattern(pattern, option))
    tokens, digits = ctypes.c_int(), ctypes.c_int()
    check(native.lib.perfuse_frame_pattern(path_in(pattern, "pattern"), text_in(option, "option"),
                                           ctypes.byref(tokens), ctypes.byref(digits)))
    return FramePattern(tokens.value, digits.value)


def has_frame_token(path):
    """Whether `path` holds a frame token (False too where frame_pattern would raise)."""
    from .errors import InvalidArgumentError

    try:
        return frame_pattern(path).tokens > 0
    except InvalidArgumentError:
        return False


def frame_path(pattern, frame, option="path"):
    """The path of `frame`: every token replaced by the frame at that token's padding, the sign before the
    zeros ("H.%04d.exr", -7: "H.-007.exr"); a path without a token as written."""
    pattern = os.fspath(pattern)
    frame = int_in(frame, "frame")
    native = _native()
    if native is None:
        return _twin().frame_path(pattern, frame, option)
    out = ctypes.c_char_p()
    check(native.lib.perfuse_frame_path(path_in(pattern, "pattern"), frame, text_in(option, "option"),
                                        ctypes.byref(out)))
    return os.fsdecode(out.value)


def frame_paths(pattern, frames, option="path"):
    """frame_path for each of `frames`; more than one frame needs a frame token (else every frame would
    write the one file): InvalidArgumentError naming `option` and the spellings to use."""
    frames = list(frames)
    if len(frames) > 1 and frame_pattern(pattern, option).tokens == 0:
        from .errors import InvalidArgumentError

        raise InvalidArgumentError(f'{option} "{os.fspath(pattern)}" has no frame token, so every frame would write '
                                   f"this one file: write the frame as %04d, #### or $F4")
    return [frame_path(pattern, frame, option) for frame in frames]


def padded_frame(frame, digits):
    """`frame` with at least `digits` (0 … 9) digits, zero-padded, the sign first (-7, 4: "-007"), for
    names a tool builds itself ("frame_0007.exr")."""
    frame, digits = int_in(frame, "frame"), int_in(digits, "digits")
    native = _native()
    if native is None:
        return _twin().padded_frame(frame, digits)
    out = ctypes.c_char_p()
    check(native.lib.perfuse_padded_frame(frame, digits, ctypes.byref(out)))
    return text_out(out.value)


def plan(frames, existing, overwrite_hint=None, skip_hint=None):
    """What to do with each frame of a batch, decided before anything is written. frames: (frame, outputs)
    pairs, outputs the paths that frame writes; existing: "refuse", "overwrite" or "skip". Returns "write"
    or "skip" per frame:
      refuse     an output that exists raises OutputExistsError naming the first (and how many more):
                 "PATH already exists: pass OVERWRITE_HINT to replace it[ or SKIP_HINT to keep it]";
      overwrite  every frame is written;
      skip       a frame whose outputs all exist is skipped; one with only some is written again, whole.
    Every output of a frame to write must go into a folder that exists (FileWriteError naming it): make
    the folders first. The hints are how the refusal names the ways out (None: "--overwrite"; no skip)."""
    if existing not in EXISTING:
        raise ValueError(f"existing must be one of {', '.join(EXISTING)}, not {existing!r}")
    frames = [(int_in(frame, "frame"), [os.fspath(output) for output in outputs]) for frame, outputs in frames]
    try:
        native = _native()
        if native is None:
            return _twin().plan(frames, existing, overwrite_hint, skip_hint)
        numbers = (ctypes.c_int * len(frames))(*(frame for frame, _ in frames))
        counts = (ctypes.c_int * len(frames))(*(len(outputs) for _, outputs in frames))
        paths = [path_in(output, "outputs") for _, outputs in frames for output in outputs]
        actions = (ctypes.c_int * len(frames))()
        check(native.lib.perfuse_sequence_plan(numbers, len(frames), counts, native.name_array(paths),
                                               EXISTING.index(existing), optional_text_in(overwrite_hint, "overwrite_hint"),
                                               optional_text_in(skip_hint, "skip_hint"), actions))
        return [ACTIONS[action] for action in actions]
    except FileWriteError as error:
        # Under "refuse" the outputs that exist are looked at before any folder: a FILE_WRITE then with one
        # of them there is the refusal.
        if existing == "refuse" and any(os.path.lexists(output) for _, outputs in frames for output in outputs):
            raise OutputExistsError(error.message) from None
        raise
