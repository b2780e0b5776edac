"""The sequence layer's twin for the numpy backend: frame lists (core/src/base/frame_list.cpp), frame-path
patterns and the output plan (core/src/base/sequence.cpp), step for step, with the core's messages. Used by
perfuse.sequence only where the C library does not load; tests/python/test_sequence.py holds it equal to
the library over many frame lists, patterns and plans. Pure Python (no numpy needed)."""

import os

from ..errors import FileWriteError, InvalidArgumentError
from .report import error

MAX_FRAMES = 10_000_000  # FrameListOptions::max_frames
_INT_MAX = 2**31 - 1
_LONG_LONG = 2**63 - 1
_SPACE = " \t\n\v\f\r"  # std::isspace in the C locale
_DIGITS = "0123456789"


def _is_letter(c):
    return ("a" <= c <= "z") or ("A" <= c <= "Z")  # std::isalpha in the C locale


def _take_integer(text):
    """(value, rest) for an optionally signed integer at the start of `text` (std::from_chars into a long
    long), or (None, text)."""
    end = 1 if text.startswith("-") else 0
    while end < len(text) and text[end] in _DIGITS:
        end += 1
    if end == (1 if text.startswith("-") else 0):
        return None, text
    value = int(text[:end])
    if not -_LONG_LONG - 1 <= value <= _LONG_LONG:
        return None, text
    return value, text[end:]


def parse_frame_list(text, option="--frames", allow_negative=False):
    """perfuse::parse_frame_list."""
    def fail(item, why):
        return error(InvalidArgumentError, f'{option} "{text}": "{item}" {why}')

    frames = []
    for raw in text.split(","):
        item = raw.strip(_SPACE)
        first, rest = _take_integer(item)
        ok = first is not None
        last, step = first, 1
        if ok and rest.startswith("-"):
            last, rest = _take_integer(rest[1:])
            ok = last is not None
            if ok and rest[:1] in ("x", ":"):
                step, rest = _take_integer(rest[1:])
                ok = step is not None
        if not ok or rest:
            raise fail(item, "is not N, A-B or A-BxSTEP (A-B:STEP)")
        if last < first:
            raise fail(item, "is an empty range (the last frame is before the first)")
        if step < 1:
            raise fail(item, "has a step below 1")
        if not allow_negative and first < 0:
            raise fail(item, "is negative (frames count from 0)")
        if first < -_INT_MAX or last > _INT_MAX:
            raise fail(item, "is out of range")
        if (last - first) // step + 1 > MAX_FRAMES - len(frames):
            raise fail(item, f"makes more than {MAX_FRAMES} frames")
        frames.extend(range(first, last + 1, step))
    return frames


def _tokens(path, option):
    """[(begin, end, digits)] of every frame token of `path` (find_tokens in sequence.cpp)."""
    tokens = []
    i, n = 0, len(path)
    while i < n:
        c = path[i]
        if c == "%":
            if i + 1 < n and path[i + 1] == "%":
                i += 2
                continue
            k = i + 1
            while k < n and path[k] in _DIGITS:
                k += 1
            if k < n and path[k] == "d":
                spec = path[i + 1:k]
                digits = 0
                if spec:
                    if spec[0] != "0" or len(spec) != 2:
                        raise error(InvalidArgumentError,
                                    f'{option} "{path}": "%{spec}d" is not a frame token Perfuse reads: write %0Nd '
                                    f"(zero-padded to N = 1 … 9 digits), %d, #### or $F4")
                    digits = int(spec[1])
                    if digits == 0:
                        raise error(InvalidArgumentError, f'{option} "{path}": "%00d" pads to no digits: write %d')
                tokens.append((i, k + 1, digits))
                i = k + 1
                continue
            i += 1
            continue
        if c == "#":
            k = i
            while k < n and path[k] == "#":
                k += 1
            tokens.append((i, k, 0 if k - i == 1 else k - i))
            i = k
            continue
        if c == "$" and i + 1 < n and path[i + 1] == "F":
            k = i + 2
            while k < n and path[k] in _DIGITS:
                k += 1
            letter_follows = k < n and (_is_letter(path[k]) or path[k] == "_")
            if k == i + 2 and letter_follows:  # $FOO: another variable
                i = k
                continue
            spec = path[i + 2:k]
            if len(spec) > 1 or spec == "0":
                raise error(InvalidArgumentError,
                            f'{option} "{path}": "$F{spec}": expected $F or $F1 … $F9 (digits of zero padding)')
            tokens.append((i, k, int(spec) if spec else 0))
            i = k
            continue
        i += 1
    return tokens


def frame_pattern(pattern, option="path"):
    """(how many tokens, the first's digits of padding), as perfuse_frame_pattern."""
    tokens = _tokens(pattern, option)
    return len(tokens), (tokens[0][2] if tokens else 0)


def _padded(frame, digits):
    """perfuse::padded_frame: the sign before the zeros, as fmt and printf put it."""
    return f"{frame:0{digits}d}" if digits > 0 else str(frame)


def padded_frame(frame, digits):
    """perfuse_padded_frame: perfuse::padded_frame for digits 0 … 9."""
    if not 0 <= digits <= 9:
        raise error(InvalidArgumentError, f"digits {digits}: expected 0 (no padding) … 9 digits of zero padding")
    return _padded(frame, digits)


def frame_path(pattern, frame, option="path"):
    """FramePattern::path: every token replaced by the frame, %% made % (only in a path with a token)."""
    tokens = _tokens(pattern, option)
    if not tokens:
        return pattern
    out, at = [], 0
    for begin, end, digits in tokens:
        out.append(pattern[at:begin].replace("%%", "%"))
        out.append(_padded(frame, digits))  # a run of '#' may pad to more than 9
        at = end
    out.append(pattern[at:].replace("%%", "%"))
    return "".join(out)


def _check_folder(output):
    if not output:
        raise error(FileWriteError, "output path is empty")
    folder = os.path.dirname(output) or "."
    if not os.path.exists(folder):
        raise error(FileWriteError, f"cannot write {output}: folder {folder} does not exist", output)
    if not os.path.isdir(folder):
        raise error(FileWriteError, f"cannot write {output}: {folder} is not a folder", output)


def plan(frames, existing, overwrite_hint=None, skip_hint=None):
    """perfuse::plan_frames: frames [(frame, [output path str, ...])], existing "refuse" / "overwrite" /
    "skip" → ["write" | "skip"] per frame."""
    actions, first, more = [], None, 0
    for _, outputs in frames:
        present = 0
        for output in outputs:
            if not os.path.lexists(output):
                continue
            present += 1
            if existing == "refuse":
                if first is None:
                    first = output
                else:
                    more += 1
        actions.append("skip" if existing == "skip" and outputs and present == len(outputs) else "write")
    if first is not None:
        counted = "" if more == 0 else f" (and {more} more output{'' if more == 1 else 's'} of this run)"
        offer = f" or {skip_hint} to keep it" if skip_hint is not None else ""
        raise error(FileWriteError, f"{first} already exists{counted}: pass {'--overwrite' if overwrite_hint is None else overwrite_hint} to "
                                    f"replace it{offer}", first)
    for (_, outputs), action in zip(frames, actions):
        if action == "write":
            for output in outputs:
                _check_folder(output)
    return actions
