"""Usage errors that help (core/cli/main.cpp): a misspelt option or verb is named with the nearest valid
one, exit 2; the global options (--threads, -q/--quiet) work anywhere on the line."""
import pytest

from cli_helpers import perfuse

LAYERS = "1.4;1;100;0.9;1"


@pytest.mark.parametrize("argv, message", [
    (["albedo", "--melanine", "M.exr", "--haemoglobin", "H.exr", "--out", "a.exr"],
     "perfuse albedo: unknown option --melanine; did you mean --melanin?"),
    (["rig", "eval", "face.perfuse", "--weight", "joy=1", "--out", "x.exr"],
     "perfuse rig eval: unknown option --weight; did you mean --weights?"),
    (["albedo", "--melanin=M.exr", "--haemoglobni=H.exr", "--out", "a.exr"],
     "perfuse albedo: unknown option --haemoglobni; did you mean --haemoglobin?"),
    (["info", "x.exr", "--jsn"], "perfuse info: unknown option --jsn; did you mean --json?"),
    (["mc", "run", "--layers", LAYERS, "--photons", "10", "--thread", "1"],
     "perfuse mc run: unknown option --thread; did you mean --threads?"),
    (["invrt", "photo.tif"], 'perfuse: unknown verb "invrt"; did you mean invert?'),
    (["rig", "evl"], 'perfuse rig: unknown verb "evl"; did you mean eval?'),
    (["lut", "xyzzy"], 'perfuse lut: unknown verb "xyzzy" (one of: build, folds)'),
    (["info", "x.exr", "--frobnicate-everything"], "perfuse info: unknown option --frobnicate-everything\n"),
    (["convert", "a.exr", "b.exr", "c.exr"], 'perfuse convert: unexpected argument "c.exr"'),
])
def test_a_slip_is_named_with_the_nearest_valid_name(argv, message):
    result = perfuse(*argv, check_rc=2)
    assert f"perfuse: usage error: {message}" in result.stderr, result.stderr


def test_the_parsers_own_message_when_every_argument_was_understood():
    result = perfuse("albedo", "--melanin", "M.exr", "--out", "a.exr", check_rc=2)
    assert "--haemoglobin is required" in result.stderr, result.stderr


@pytest.mark.parametrize("argv", [
    ["mc", "run", "--layers", LAYERS, "--photons", "10", "--threads", "1"],
    ["--threads", "1", "mc", "run", "--layers", LAYERS, "--photons", "10"],
    ["mc", "run", "--threads", "1", "--layers", LAYERS, "--photons", "10", "-q"],
    ["mc", "run", "--layers", LAYERS, "--photons", "10", "--quiet", "--json"],
])
def test_global_options_work_anywhere(argv):
    result = perfuse(*argv, check_rc=0)
    assert "Rd" in result.stdout or '"Rd"' in result.stdout, result.stdout
