"""One sequence layer (issue 24): frame-path patterns (%04d, ####, $F4), frame lists ("1-150x2") and the
skip / overwrite decision are read in one place — perfuse/base/sequence.h and frame_list.h in C++,
perfuse.sequence (over the C API) and its numpy-backend twin in Python — and nowhere else. This test greps
the product code (core/, the Blender add-on, the Maya plugin, the Houdini asset) for the shapes such logic
takes: a regex of frame tokens or of ranges, a frame put into a path by a Python format field or printf,
a split on '-', Houdini's own $F expansion of a pattern the core has not read. Each rule is first shown to
catch the code it replaced (the snippets below are what farm/kinds.py, farm/engine.py, host.py, the Maya
and the Houdini bakes held before), so the test can fail."""
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PYTHON_TREES = ("core/python", "blender_addon", "maya_plugin", "houdini_hda")
CPP_TREES = ("core",)
# The sequence layer itself.
ALLOWED = {
    "core/include/perfuse/base/sequence.h", "core/include/perfuse/base/frame_list.h",
    "core/src/base/sequence.cpp", "core/src/base/frame_list.cpp",
    "core/c_api/perfuse_c_sequence.cpp", "core/c_api/perfuse.h",
    "core/python/perfuse/sequence.py", "core/python/perfuse/_numpy/sequence.py",
}

PYTHON_RULES = {
    "a frame zero-padded by a format field (use sequence.frame_path or sequence.padded_frame)":
        re.compile(r"\{\s*(?:\w*frame\w*|f)\s*:\s*0"),
    "a frame put into a path by str.format (use sequence.frame_path)": re.compile(r"\.format\(\s*frame\s*="),
    "a frame put into a path by printf (use sequence.frame_path)":
        re.compile(r"%0?\d*d[^\"']*[\"']\s*%\s*\(?\s*\w*frame"),
    "a regex of frame tokens (use sequence.frame_pattern / has_frame_token)":
        re.compile(r"re\.\w+\(\s*r?[\"'][^\"']*(?:\\\$F|#\+|%\(\?:0|%0\[|%0\\d)"),
    "a regex of frame ranges (use sequence.parse_frame_list)":
        re.compile(r"re\.\w+\(\s*r?[\"'][^\"']*\\d[^\"']*-[^\"']*\\d"),
    "a split on '-' (use sequence.parse_frame_list)": re.compile(r"\.(?:r?split|r?partition)\(\s*[\"']-[\"']"),
    "Houdini's $F expansion of a pattern the core has not read (expand sequence.frame_path's result)":
        re.compile(r"expandStringAtFrame\((?!\s*sequence\.frame_path\()"),
}
CPP_RULES = {
    "a '$' scanned for (Houdini's $F: perfuse::parse_frame_pattern)": re.compile(r"'\\?\$'"),
    "a regex of frame ranges (perfuse::parse_frame_list)": re.compile(r"regex[^;]*\\{1,2}d[^;]*-"),
    "a frame printf'ed into a path (perfuse::FramePattern::path, perfuse::padded_frame)":
        re.compile(r"printf\([^;]*%0\d*d"),
}

# What the rules must catch: code the sequence layer replaced.
OLD_PYTHON = [
    'FRAME_PATTERN = re.compile(r"%%|%(?:0([1-9]))?d|(#+)|\\$F([1-9])?(?![A-Za-z_0-9])")',
    'return "%" if digits is None else (f"{frame:0{digits}d}" if digits else str(frame))',
    'suffix = f".{frame:0{max(_photo_digits(params[\'photo\']), 4)}d}"',
    'return [Step(frames, argv, [[f"{params[\'out_dir\']}/frame_{f:04d}.exr"] for f in frames])]',
    'match = re.fullmatch(r"\\s*(-?\\d+)(?:\\s*-\\s*(-?\\d+))?\\s*", part)',
    'match = re.fullmatch(r"(-?\\d+)(?:-(-?\\d+))?", text.strip())',
    'BAKE_PATTERN = "{output}.{frame:04d}.exr"',
    'mesh_arrays(rest), frames, positions_at, lambda frame: pattern.format(frame=frame), size=size,',
    'return hou.expandStringAtFrame(pattern, float(frame))',
    'first, last = text.split("-")',
    'path = "H.%04d.exr" % frame',
]
OLD_CPP = [
    "if (c == '$' && path[i + 1] == 'F') {",
    'static const std::regex range(R"((\\d+)-(\\d+))");',
    'std::snprintf(buffer, sizeof buffer, "H.%04d.exr", frame);',
]
# And what they must leave alone: code that only looks alike.
INNOCENT_PYTHON = [
    'name=f"{self.prefix}_{index:03d}_{role}"',
    'text = re.sub(r"\\.\\d{3}$", "", text)',
    'return hou.expandStringAtFrame(sequence.frame_path(pattern, int(frame), option), float(frame))',
    'raise FarmError(f"frame {frame}: {error}")',
]


def _strip_cpp_comments(text):
    return re.sub(r"//[^\n]*|/\*.*?\*/", "", text, flags=re.S)


def _violations(trees, suffixes, rules, prepare=lambda text: text):
    found = []
    for tree in trees:
        for path in sorted((ROOT / tree).rglob("*")):
            relative = path.relative_to(ROOT).as_posix()
            if path.suffix not in suffixes or relative in ALLOWED or not path.is_file():
                continue
            for number, line in enumerate(prepare(path.read_text(errors="replace")).splitlines(), 1):
                for why, rule in rules.items():
                    if rule.search(line):
                        found.append(f"{relative}:{number}: {why}: {line.strip()}")
    return found


@pytest.mark.parametrize("line", OLD_PYTHON)
def test_the_python_rules_catch_the_code_they_replaced(line):
    assert any(rule.search(line) for rule in PYTHON_RULES.values()), line


@pytest.mark.parametrize("line", OLD_CPP)
def test_the_cpp_rules_catch_frame_parsing(line):
    assert any(rule.search(line) for rule in CPP_RULES.values()), line


@pytest.mark.parametrize("line", INNOCENT_PYTHON)
def test_the_rules_leave_lookalikes_alone(line):
    assert not [why for why, rule in PYTHON_RULES.items() if rule.search(line)], line


def test_no_frame_logic_outside_the_sequence_layer():
    found = _violations(PYTHON_TREES, {".py"}, PYTHON_RULES)
    found += _violations(CPP_TREES, {".cpp", ".h"}, CPP_RULES, _strip_cpp_comments)
    assert not found, "frame-path or frame-list logic outside the sequence layer:\n" + "\n".join(found)


def test_the_layer_is_where_the_allow_list_says():
    missing = [path for path in ALLOWED if not (ROOT / path).is_file()]
    assert not missing, f"the allow-list names files that are not there: {missing}"
