"""The perfuse command end to end, as a user runs it: real files made by oiiotool, exit codes, messages.

Environment (set by ctest): PERFUSE_CLI (the built command), PERFUSE_OIIOTOOL (Debian's oiiotool).
"""
import json
import os
import re
import subprocess
from pathlib import Path

import pytest

from cli_helpers import CLI, OIIOTOOL, oiiotool, perfuse  # noqa: F401



def oiiotool_stats(path):
    """Parses `oiiotool --stats` into {stat name: [value per channel]} — the independent reference."""
    stats = {}
    for line in oiiotool("--stats", path).splitlines():
        match = re.match(r"\s*Stats (\w+):\s*(.*?)\s*(\(float\))?\s*$", line)
        if match:
            stats[match.group(1)] = [float(v) for v in match.group(2).split()]
    return stats


@pytest.fixture
def noise_exr(tmp_path):
    """A 4-channel EXR with named channels, noise, a NaN and an Inf, made by oiiotool alone."""
    path = tmp_path / "noise.exr"
    oiiotool("--pattern", "constant:color=nan,inf,0,0", "1x1", "4",
             "--pattern", "noise:type=gaussian:mean=0.4:stddev=0.3:seed=3", "97x61", "4", "--paste", "+5+7",
             "--chnames", "melanin,haemoglobin,shading,confidence", "-d", "half", "-o", path)
    return path


def test_version_and_help():
    assert re.fullmatch(r"perfuse \d+\.\d+\.\d+\n", perfuse("--version", check_rc=0).stdout)
    assert "info" in perfuse("--help", check_rc=0).stdout


def test_info_json_matches_oiiotool_stats(noise_exr):
    report = json.loads(perfuse("info", "--json", noise_exr, check_rc=0).stdout)
    reference = oiiotool_stats(noise_exr)
    header = oiiotool("--info", "-v", noise_exr)
    # OpenEXR stores channels sorted by name; both tools report the file's order.
    listed = re.search(r"channel list: (.*)", header).group(1).split(", ")
    assert listed == ["confidence", "haemoglobin", "melanin", "shading"]
    assert [c["name"] for c in report["channels"]] == listed
    assert (report["width"], report["height"]) == (97, 61)
    for c, channel in enumerate(report["channels"]):
        assert channel["pixel_type"] == "half"
        # oiiotool prints six decimals: agree to its rounding.
        assert channel["min"] == pytest.approx(reference["Min"][c], abs=1e-6)
        assert channel["max"] == pytest.approx(reference["Max"][c], abs=1e-6)
        assert channel["mean"] == pytest.approx(reference["Avg"][c], abs=1e-6)
        assert channel["stddev"] == pytest.approx(reference["StdDev"][c], abs=1e-6)
        assert channel["nan_count"] == reference["NanCount"][c]
        assert channel["inf_count"] == reference["InfCount"][c]
        assert channel["finite_count"] == reference["FiniteCount"][c]
    by_name = {c["name"]: c for c in report["channels"]}
    assert by_name["melanin"]["nan_count"] == 1 and by_name["haemoglobin"]["inf_count"] == 1


@pytest.mark.parametrize("pixel_type", ["float", "half"])
def test_exr_round_trip_is_bit_exact(tmp_path, pixel_type):
    source = tmp_path / "source.exr"
    oiiotool("--pattern", "noise:type=uniform:min=-3:max=7:seed=11", "64x40", "3", "-d", pixel_type, "-o", source)
    copy = tmp_path / "copy.exr"
    perfuse("convert", source, copy, check_rc=0)
    # oiiotool --diff with zero thresholds: any differing bit fails.
    diff = subprocess.run([OIIOTOOL, "--fail", "0", "--warn", "0", "--diff", source, copy],
                          capture_output=True, text=True)
    assert diff.returncode == 0, diff.stdout
    assert "PASS" in diff.stdout
    assert json.loads(perfuse("info", "--json", copy, check_rc=0).stdout)["channels"][0]["pixel_type"] == pixel_type


def test_convert_colour_space_matches_oiiotool_matrix(tmp_path):
    """Linear Rec.709 → CIE XYZ D65 against oiiotool applying the IEC 61966-2-1 matrix itself."""
    source = tmp_path / "rgb.exr"
    oiiotool("--pattern", "noise:type=uniform:min=0:max=1:seed=5", "16x16", "3", "-d", "float", "-o", source)
    ours = tmp_path / "xyz.exr"
    perfuse("convert", source, ours, "--to-space", "CIE XYZ D65", check_rc=0)
    theirs = tmp_path / "xyz_reference.exr"
    oiiotool(source, "--ccmatrix:transpose=1", "0.4124,0.3576,0.1805,0.2126,0.7152,0.0722,0.0193,0.1192,0.9505",
             "-o", theirs)
    diff = subprocess.run([OIIOTOOL, "--fail", "3e-4", "--diff", ours, theirs], capture_output=True, text=True)
    assert diff.returncode == 0, diff.stdout
    assert json.loads(perfuse("info", "--json", ours, check_rc=0).stdout)["color_space"] == "CIE XYZ D65"


def test_missing_file(tmp_path):
    result = perfuse("info", tmp_path / "absent.exr", check_rc=1)
    assert result.stderr.count("\n") == 1 and "absent.exr: no such file" in result.stderr


def test_directory_where_a_file_is_expected(tmp_path):
    result = perfuse("info", tmp_path, check_rc=1)
    assert "is a directory" in result.stderr


def test_corrupt_exr(tmp_path):
    corrupt = tmp_path / "corrupt.exr"
    corrupt.write_bytes(b"\x76\x2f\x31\x01" + b"\x00garbage" * 40)  # the EXR magic, then nonsense
    result = perfuse("info", corrupt, check_rc=1)
    assert "corrupt.exr" in result.stderr and result.stderr.count("\n") == 1


def test_truncated_exr_leaves_no_output(tmp_path):
    whole = tmp_path / "whole.exr"
    oiiotool("--pattern", "noise", "128x128", "3", "-d", "float", "--compression", "none", "-o", whole)
    cut = tmp_path / "cut.exr"
    cut.write_bytes(whole.read_bytes()[: whole.stat().st_size // 2])
    result = perfuse("convert", cut, tmp_path / "out.exr", check_rc=1)
    assert "cut.exr" in result.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cut.exr", "whole.exr"]


def test_unknown_channel_and_colour_space(noise_exr, tmp_path):
    result = perfuse("convert", noise_exr, tmp_path / "x.exr", "--channels", "melanin,oxygen", check_rc=1)
    assert '"oxygen"' in result.stderr and "confidence, haemoglobin, melanin, shading" in result.stderr
    rgb = tmp_path / "rgb.exr"
    oiiotool("--pattern", "constant:color=0.2,0.4,0.6", "4x4", "3", "-o", rgb)
    result = perfuse("convert", rgb, tmp_path / "y.exr", "--to-space", "Rec.2020 Linear", check_rc=1)
    assert '"Rec.2020 Linear"' in result.stderr
    assert not (tmp_path / "x.exr").exists() and not (tmp_path / "y.exr").exists()


def test_unwritable_output_folder_leaves_nothing(noise_exr, tmp_path):
    result = perfuse("convert", noise_exr, tmp_path / "no" / "such" / "out.exr", check_rc=1)
    assert "does not exist" in result.stderr and str(tmp_path / "no" / "such") in result.stderr
    read_only = tmp_path / "read_only"
    read_only.mkdir()
    (read_only / "out.exr").mkdir()  # a directory where the output file should go
    result = perfuse("convert", noise_exr, read_only / "out.exr", "--overwrite", check_rc=1)
    assert "is a directory" in result.stderr
    assert [p.name for p in read_only.iterdir()] == ["out.exr"]


def test_existing_output_is_not_overwritten_unless_asked(noise_exr, tmp_path):
    target = tmp_path / "precious.exr"
    target.write_bytes(b"user data")
    result = perfuse("convert", noise_exr, target, check_rc=1)
    assert "--overwrite" in result.stderr and target.read_bytes() == b"user data"
    perfuse("convert", noise_exr, target, "--overwrite", check_rc=0)
    assert target.read_bytes()[:4] == b"\x76\x2f\x31\x01"


def test_bad_usage_exits_2(noise_exr):
    assert perfuse("info", check_rc=2).stderr.startswith("perfuse: usage error:")
    assert perfuse("frobnicate", check_rc=2).returncode == 2
    assert perfuse("--threads", "-4", "info", noise_exr, check_rc=2).returncode == 2
    result = perfuse("convert", noise_exr, "out.exr", "--pixel-type", "double", check_rc=1)
    assert "--pixel-type" in result.stderr


def test_threads_and_quiet_do_not_change_results(noise_exr):
    one = json.loads(perfuse("--threads", "1", "--quiet", "info", "--json", noise_exr, check_rc=0).stdout)
    many = json.loads(perfuse("--threads", "2", "info", "--json", noise_exr, check_rc=0).stdout)
    assert one == many
