#!/usr/bin/env python3
"""Checks that every equation and section citation in the project resolves to docs/science.md.

    scripts/check_citations.py [--perfuse build/bin/perfuse]    # exit 1, naming file:line, for any that does not

What it reads: every tracked text file under core/, blender_addon/, maya_plugin/, houdini_hda/, farm/,
scripts/, samples/, docs/, tests/ and README.md, and (with --perfuse) the `--help` of every verb. What it checks
(docs/science.md, "How the code cites this page"):

- `Eq X.Y` (and lists or ranges: `Eq 4.12, 4.15`, `Eq 8.16–8.24`) has an anchor `eq-X.Y` in
  docs/science.md; an equation of another publication says whose first (`Meyer et al. Eq 8`,
  `CIE 015:2018 Eq 8.1`), and that publication is in the page's references;
- `science.md §N.M` names a section of docs/science.md (anchor `sN.M`);
- `thesis §X.Y` / `thesis App. B` names a thesis section the page's thesis index lists (`thesis-X.Y`);
- a `§` with neither (outside docs/science.md itself, where a bare § is the page's own) is ambiguous;
- `SPEC` (the restatement outside the repository that the code used to cite) is not cited any more.

A line that quotes text Perfuse once wrote (a legacy file kind it still reads) carries the words
"not a citation" and is skipped.

The test `docs_citations` (tests/docs/test_citations.py) runs these checks.
"""
import argparse
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCIENCE = "docs/science.md"
SCANNED = ("core", "blender_addon", "maya_plugin", "houdini_hda", "farm", "scripts", "samples", "docs", "tests",
           "README.md")
# Data that quotes old text (a fuzz corpus), not prose that cites.
SKIPPED = ("tests/core/rig/fuzz_corpus/",)
# A line that quotes text Perfuse once wrote (a legacy kind it still reads) says so, and is not read.
NOT_A_CITATION = "not a citation"
BINARY = {".png", ".npz", ".exr", ".tif", ".tiff", ".jpg", ".zip", ".hdalibrary"}

NUM = r"\d+(?:\.\d+)*"
RANGE = rf"{NUM}(?:\s*[–-]\s*{NUM})?"
APPENDIX = r"App\.\s*[A-Z]"
SECTION_ITEM = rf"(?:§\s*{RANGE}|{APPENDIX})"
EQ_ITEM = rf"Eq\.?\s*{RANGE}"
# A qualifier and the list of sections that follows it ("thesis §3.4.2 and §3.5", "science.md §2.1, Eq 3.7").
QUALIFIED = re.compile(rf"(?P<q>\[(?:docs/)?science\.md\]\([\w./]*science\.md\)|science\.md|[Tt]hesis'?|<a id=\"thesis-[^\"]+\"></a>)\s*(?P<body>{SECTION_ITEM}"
                       rf"(?:\s*(?:,|and|or|/|;)\s*(?:{SECTION_ITEM}|{EQ_ITEM}))*)")
SECTION = re.compile(rf"§\s*(?P<a>{NUM})(?:\s*[–-]\s*(?P<b>{NUM}))?")
APP = re.compile(r"App\.\s*(?P<a>[A-Z])\b")
EQ_NUM = r"(?:[A-C]\.\d+|\d+\.\d+)"
EQ = re.compile(rf"\bEq\.?\s+(?P<first>{EQ_NUM}|\d+)(?:\s*[–-]\s*(?P<last>{EQ_NUM}))?"
                rf"(?P<more>(?:\s*(?:,|and|=|or)\s*(?:Eq\.?\s*)?{EQ_NUM}(?:\s*[–-]\s*{EQ_NUM})?)*)")
EQ_MORE = re.compile(rf"(?P<a>{EQ_NUM})(?:\s*[–-]\s*(?P<b>{EQ_NUM}))?")
# Whose equation, when it is not the thesis': "Meyer et al. Eq 8", "CIE 015:2018 Eq 8.1".
EXTERNAL = re.compile(r"([A-Z][\w'-]+ et al\.|CIE \d{3}:\d{4}|Real-Time Collision Detection)\s*$")
SPEC = re.compile(r"\bSPEC\b")
ANCHOR = re.compile(r'<a id="([^"]+)"></a>')
# The scripts that read and rewrite citations quote the forms they look for.
OWN_SCRIPTS = {"scripts/check_citations.py", "scripts/cite_science.py", "tests/docs/test_citations.py"}
COMMENT_LEADER = re.compile(r"^\s*(?://+|#+|\*|--)\s?")


class Science:
    """The anchors of docs/science.md: sections, equations, thesis sections, and its references' text."""

    def __init__(self, text):
        self.text = text
        ids = ANCHOR.findall(text)
        self.sections = {i[1:] for i in ids if re.fullmatch(r"s\d+(\.\d+)*", i)}
        self.equations = {i[3:] for i in ids if i.startswith("eq-")}
        self.thesis = {i[7:] for i in ids if i.startswith("thesis-")}
        start = text.find('<a id="references"></a>')
        self.references = text[start:] if start >= 0 else ""

    @classmethod
    def load(cls, root=ROOT):
        return cls((root / SCIENCE).read_text(encoding="utf-8"))


def _joined(text):
    """The text with each line's comment leader removed and lines joined by spaces (so a citation may
    wrap), and the offset at which each line starts."""
    parts, starts, offset = [], [], 0
    for line in text.splitlines():
        stripped = "" if NOT_A_CITATION in line else COMMENT_LEADER.sub("", line)
        starts.append(offset)
        parts.append(stripped)
        offset += len(stripped) + 1
    return " ".join(parts), starts


def _line_of(starts, offset):
    lo, hi = 0, len(starts) - 1
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if starts[mid] <= offset:
            lo = mid
        else:
            hi = mid - 1
    return lo + 1


def _range_ends(match):
    return [v for v in (match.group("a"), match.group("b")) if v]


def check_text(text, where, science, own_page=False):
    """Problems in one text as 'WHERE:LINE: message'. own_page: the text is docs/science.md, where a bare
    § is one of its own sections."""
    joined, starts = _joined(text)
    problems = []

    def report(offset, message):
        problems.append(f"{where}:{_line_of(starts, offset)}: {message}")

    for match in SPEC.finditer(joined):
        report(match.start(), "cites SPEC, which is not in the repository: cite docs/science.md "
                              "(its section, equation or thesis index) instead")

    qualified = {}  # offset of a § or App. inside a qualified list → "science" or "thesis"
    for group in QUALIFIED.finditer(joined):
        kind = "science" if "science" in group.group("q") else "thesis"
        base = group.start("body")
        for item in SECTION.finditer(group.group("body")):
            qualified[base + item.start()] = kind
        for item in APP.finditer(group.group("body")):
            qualified[base + item.start()] = kind

    for match in SECTION.finditer(joined):
        kind = qualified.get(match.start(), "science" if own_page else None)
        cited = match.group(0)
        external = EXTERNAL.search(joined[max(0, match.start() - 40):match.start()])
        if external and kind != "thesis":
            if external.group(1) not in science.references:
                report(match.start(), f"'{external.group(1)} {cited}': {external.group(1)} is not in "
                                      f"{SCIENCE}'s references")
            continue
        if kind is None:
            report(match.start(), f"'{cited}' says neither 'docs/science.md {cited}' nor 'thesis {cited}'")
            continue
        known = science.sections if kind == "science" else science.thesis
        for number in _range_ends(match):
            if number not in known:
                target = (f"no section {number} in {SCIENCE}" if kind == "science"
                          else f"thesis §{number} is not in {SCIENCE}'s thesis index")
                report(match.start(), f"'{cited}': {target}")
    for match in APP.finditer(joined):
        if qualified.get(match.start()) == "science":
            report(match.start(), f"'{match.group(0)}': appendices are the thesis'")
        elif f"app-{match.group('a').lower()}" not in science.thesis:
            report(match.start(), f"'thesis {match.group(0)}' is not in {SCIENCE}'s thesis index")

    for match in EQ.finditer(joined):
        before = joined[max(0, match.start() - 40):match.start()]
        external = EXTERNAL.search(before)
        if external:
            if external.group(1) not in science.references:
                report(match.start(), f"'{external.group(1)} {match.group(0).strip()}': {external.group(1)} "
                                      f"is not in {SCIENCE}'s references")
            continue
        numbers = [match.group("first")] + ([match.group("last")] if match.group("last") else [])
        for more in EQ_MORE.finditer(match.group("more") or ""):
            numbers += _range_ends(more)
        for number in numbers:
            if number not in science.equations:
                report(match.start(), f"'{match.group(0).strip()}': Eq {number} has no anchor eq-{number} "
                                      f"in {SCIENCE}")
    return problems


def section_headings(science_text):
    """Problems where a section anchor <a id="sN.M"> is not followed by the heading it names."""
    problems, lines = [], science_text.splitlines()
    for index, line in enumerate(lines):
        for anchor in ANCHOR.findall(line):
            if not re.fullmatch(r"s\d+(\.\d+)*", anchor):
                continue
            heading = next((l for l in lines[index + 1:] if l.startswith("#")), "")
            if not re.match(rf"#+ {re.escape(anchor[1:])} ", heading):
                problems.append(f"{SCIENCE}:{index + 1}: anchor {anchor} is followed by '{heading}', "
                                f"expected a heading '{anchor[1:]} …'")
    return problems


def scanned_files(root=ROOT):
    listed = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard", "--", *SCANNED], cwd=root, capture_output=True, text=True)
    if listed.returncode == 0 and listed.stdout.strip():
        names = listed.stdout.split("\n")
    else:  # not a git checkout: every file
        names = [str(p.relative_to(root)) for name in SCANNED for p in sorted((root / name).rglob("*"))]
        names += ["README.md"]
    for name in names:
        path = root / name
        if name and path.is_file() and path.suffix.lower() not in BINARY and name not in OWN_SCRIPTS \
                and not name.startswith(SKIPPED):
            try:
                yield name, path.read_text(encoding="utf-8")
            except UnicodeDecodeError:
                continue


def check_files(science, root=ROOT):
    problems = []
    for name, text in scanned_files(root):
        problems += check_text(text, name, science, own_page=(name == SCIENCE))
    return problems


def check_help(science, perfuse):
    sys.path.insert(0, str(ROOT / "scripts"))
    import cli_reference

    problems = []
    for words, text in cli_reference.sections(perfuse):
        problems += check_text(text, " ".join(["perfuse", *words, "--help"]), science)
    return problems


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--perfuse", help="the built command, whose --help is checked too")
    args = parser.parse_args()
    science = Science.load()
    problems = section_headings(science.text) + check_files(science)
    if args.perfuse:
        problems += check_help(science, args.perfuse)
    for problem in problems:
        print(problem)
    if problems:
        print(f"check_citations: {len(problems)} citations do not resolve to {SCIENCE}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
