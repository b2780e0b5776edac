"""perfuse.sequence, the sequence layer for Python: through the C library (perfuse_frame_list,
perfuse_frame_pattern, perfuse_frame_path, perfuse_padded_frame, perfuse_sequence_plan) it is the core's;
its twin for the numpy backend (perfuse._numpy.sequence) must give the same frames, paths, plans, error
classes and messages over many inputs; and a few answers are written out by hand, so that the two cannot
agree on a wrong one."""
import random

import pytest

import perfuse
from perfuse import _backend, sequence
from perfuse._numpy import sequence as twin

pytestmark = pytest.mark.skipif(_backend.native is None, reason="compares the twin with the C library")


def test_it_runs_on_the_library_the_binding_loaded():
    assert sequence._native() is _backend.native


def outcome(call):
    """(value, None) or (None, (exception class, message))."""
    try:
        return call(), None
    except perfuse.PerfuseError as error:
        return None, (type(error), str(error))


FRAME_LISTS = [
    "7", "0", "1-150", "1-150x2", "1-150:2", "1-10x3", "5-5", "1,3,5-9", "1-10,20,30-40x5", " 1 , 2 ,3 ",
    "3,3,1", "1001-1100", "2147483640-2147483647", "-5--1", "-10-10", "-7", "-3-3x2", "\t4\n",
    "", " ", "a", "1-", "-", "1-x2", "5-2", "1-10x0", "1-10x-1", "1-10x", "1,,2", "1,", ",1", "1 - 3", "1-3y2",
    "0x10", "99999999999", "1-99999999999", "99999999999999999999", "0-20000000", "1.5", "1e3", "+3", "1-3x2x2",
    "１-3",
]


def random_lists(count, seed=24):
    rng = random.Random(seed)
    texts = []
    for _ in range(count):
        items = []
        for _ in range(rng.randint(1, 4)):
            first = rng.randint(-20, 300)
            last = first + rng.randint(-20, 300) // 3
            items.append(rng.choice([f"{first}", f"{first}-{last}", f"{first}-{last}x{rng.randint(-1, 6)}",
                                     f"{first}-{last}:{rng.randint(-1, 6)}"]))
        texts.append(rng.choice([",", " , "]).join(items))
    return texts


def test_frame_lists_are_the_cores_on_both_backends():
    compared = 0
    for text in FRAME_LISTS + random_lists(400):
        for negative in (False, True):
            native = outcome(lambda: sequence.parse_frame_list(text, "--frames", negative))
            numpy_twin = outcome(lambda: twin.parse_frame_list(text, "--frames", negative))
            assert numpy_twin == native, (text, negative)
            compared += 1
    assert compared == 2 * (len(FRAME_LISTS) + 400)
    assert sequence.parse_frame_list("1-9x4,20") == [1, 5, 9, 20]
    assert sequence.parse_frame_list("-2-1", allow_negative=True) == [-2, -1, 0, 1]
    with pytest.raises(perfuse.InvalidArgumentError, match=r'--range "5-2": "5-2" is an empty range'):
        sequence.parse_frame_list("5-2", "--range")
    with pytest.raises(ValueError, match="negative"):
        sequence.parse_frame_list("-1")


PATTERNS = [
    "H.%04d.exr", "H.%d.exr", "H.%01d.exr", "H.%09d.exr", "photo.####.tif", "photo.#.tif", "photo.##.tif",
    "geo.$F4.bgeo", "geo.$F.bgeo", "$F3_H.exr", "f####/mesh_####.obj", "f##/m#.ply", "a/%04d_$F2_###.exr",
    "100%%/H.%04d.exr", "50%%.exr", "plain.exr", "", "$FOO/H.exr", "$F_x.exr", "$Fé.exr", "a%b.exr", "%", "x%",
    "%%", "$HIP/div.$F4.exr", "H.%04d", "#", "##########", "%03d%03d", "$F9$F1", "déjà/####.exr", "%5x#",
    "H.%4d.exr", "H.%00d.exr", "H.%010d.exr", "H.%5d.exr", "geo.$F0.bgeo", "geo.$F12.bgeo", "a/%4d/####.exr",
    "H.%0d.exr",
]
FRAMES = [0, 1, 7, 42, 1001, 12345, 1234567890, 2**31 - 1, -1, -7, -12345, -2**31]


def test_frame_paths_are_the_cores_on_both_backends():
    for pattern in PATTERNS:
        assert outcome(lambda: twin.frame_pattern(pattern, "--out")) == \
            outcome(lambda: tuple(sequence.frame_pattern(pattern, "--out"))), pattern
        for frame in FRAMES:
            assert outcome(lambda: twin.frame_path(pattern, frame, "--out")) == \
                outcome(lambda: sequence.frame_path(pattern, frame, "--out")), (pattern, frame)
    for frame in FRAMES:
        for digits in range(-1, 11):
            assert outcome(lambda: twin.padded_frame(frame, digits)) == \
                outcome(lambda: sequence.padded_frame(frame, digits)), (frame, digits)


def test_frame_paths_written_out_by_hand():
    for pattern in ("a/%04d.exr", "a/####.exr", "a/$F4.exr"):
        assert sequence.frame_path(pattern, 42) == "a/0042.exr"
    assert sequence.frame_path("f##/m#.ply", 7) == "f07/m7.ply"
    assert sequence.frame_path("100%%/H.%04d.exr", -7) == "100%/H.-007.exr"
    assert sequence.frame_path("50%%.exr", 3) == "50%%.exr"
    assert sequence.frame_pattern("f####/mesh_##.obj") == (2, 4)
    assert sequence.padded_frame(-7, 4) == "-007" and sequence.padded_frame(12345, 4) == "12345"
    assert sequence.has_frame_token("H.$F4.exr") and not sequence.has_frame_token("H.%4d.exr")
    assert not sequence.has_frame_token("50%%.exr") and not sequence.has_frame_token("$FOO/H.exr")
    with pytest.raises(perfuse.InvalidArgumentError, match=r'^--out "H.%4d.exr": "%4d" is not a frame token'):
        sequence.frame_path("H.%4d.exr", 1, "--out")
    assert sequence.frame_paths("d.####.exr", [1, 2]) == ["d.0001.exr", "d.0002.exr"]
    assert sequence.frame_paths("one.exr", [5]) == ["one.exr"]
    with pytest.raises(perfuse.InvalidArgumentError, match='pattern "d.{frame:04d}.exr" has no frame token'):
        sequence.frame_paths("d.{frame:04d}.exr", [1, 2], "pattern")


def test_plans_are_the_cores_on_both_backends(tmp_path):
    (tmp_path / "f0002").mkdir()
    for name in ("H.0001.exr", "A.0001.exr", "H.0003.exr", "H.0006.exr", "plain"):
        (tmp_path / name).write_text("x")
    t = str(tmp_path)
    batches = [
        [(1, [f"{t}/H.0001.exr", f"{t}/A.0001.exr"]), (2, [f"{t}/f0002/H.exr"])],
        [(1, [f"{t}/H.0002.exr"]), (2, [f"{t}/H.0003.exr", f"{t}/A.0003.exr"]), (3, [])],
        [(1, [f"{t}/H.0001.exr", f"{t}/A.0001.exr"]), (2, [f"{t}/H.0003.exr", f"{t}/A.0003.exr"]),
         (3, [f"{t}/H.0006.exr"])],
        [(1, [f"{t}/H.0006.exr"]), (2, [f"{t}/none/H.0005.exr"])],
        [(1, [f"{t}/none/H.0005.exr"])],
        [(1, [f"{t}/plain/H.exr"])],
        [(1, [""])],
        [],
    ]
    compared = 0
    for batch in batches:
        for existing in sequence.EXISTING:
            for hints in ((None, None), (None, "--skip-existing"), ('existing="overwrite"', 'existing="skip"')):
                native = outcome(lambda: sequence.plan(batch, existing, *hints))
                mine = outcome(lambda: twin.plan(batch, existing, *hints))
                if native[1] is not None and mine[1] is not None:  # the public one says FileExistsError too
                    assert issubclass(native[1][0], mine[1][0]) and native[1][1] == mine[1][1], (batch, existing)
                else:
                    assert mine == native, (batch, existing, hints)
                compared += 1
    assert compared == len(batches) * 9


def test_plans_written_out_by_hand(tmp_path):
    for name in ("H.0001.exr", "A.0001.exr", "H.0002.exr"):
        (tmp_path / name).write_text("x")
    batch = [(f, [tmp_path / f"H.{f:04d}.exr", tmp_path / f"A.{f:04d}.exr"]) for f in (1, 2, 3)]
    assert sequence.plan(batch, "skip") == ["skip", "write", "write"]
    assert sequence.plan(batch, "overwrite") == ["write", "write", "write"]
    with pytest.raises(FileExistsError) as refused:
        sequence.plan(batch, "refuse", 'existing="overwrite"', 'existing="skip"')
    assert isinstance(refused.value, perfuse.FileWriteError)
    assert str(refused.value) == (f"{tmp_path / 'H.0001.exr'} already exists (and 2 more outputs of this run): pass "
                                  f'existing="overwrite" to replace it or existing="skip" to keep it')
    with pytest.raises(perfuse.FileWriteError, match="does not exist") as missing:
        sequence.plan([(1, [tmp_path / "no" / "x.exr"])], "refuse")
    assert not isinstance(missing.value, FileExistsError)
    with pytest.raises(ValueError, match="existing must be one of"):
        sequence.plan(batch, "error")
