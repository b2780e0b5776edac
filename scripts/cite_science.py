#!/usr/bin/env python3
"""Rewrites citations of SPEC.md (the restatement that lived outside the repository) to docs/science.md.

    scripts/cite_science.py            # rewrite in place, print what changed per file
    scripts/cite_science.py --check    # exit 1 if anything would change

Mechanical and idempotent, so it can be re-run after a merge brings in new `SPEC …` citations:

    SPEC §3.1 / SPEC 3 / `../shared/SPEC.md` §4    → docs/science.md §3.1 (its own section numbers)
    SPEC §8.2.2 (not a section of the page)       → thesis §8.2.2 (the thesis index lists it)
    SPEC §5, §8.2.2                               → docs/science.md §5, thesis §8.2.2
    SPEC Eq 3.6                                   → docs/science.md Eq 3.6
    thesis 3.3 / thesis 3.4-3.5                   → thesis §3.3 / thesis §3.4–3.5

What it cannot decide (a bare `SPEC`, `SPEC's`, `SPEC Choice`) it leaves for a person; then
`scripts/check_citations.py` names the file and line. C and C++ files it changed are run through
clang-format afterwards (a longer citation can push a comment past the column limit).
"""
import argparse
import re
import shutil
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import check_citations as cc  # noqa: E402

ROOT = cc.ROOT
NUM = r"\d+(?:\.\d+)*"
LIST_TAIL = rf"(?:\s*(?:,|and)\s*§\s*{NUM}(?:\s*[–-]\s*{NUM})?)*"
SPEC_SECTIONS = re.compile(rf"(?:`?(?:\.\./shared/)?SPEC\.md`?|\bSPEC\b)\s*(?:section\s+)?"
                           rf"(?P<list>§?\s*{NUM}(?:\s*[–-]\s*{NUM})?{LIST_TAIL})")
SPEC_EQ = re.compile(r"\bSPEC\s+(?=Eq\b)")
# "thesis 3.3" in a help line: a section number (not a value such as "the thesis' 0.25 mm" or "thesis 0.97").
THESIS_BARE = re.compile(r"\bthesis\s+(?P<a>[1-9]\.[1-9](?:\.\d+)?)(?:\s*-\s*(?P<b>[1-9]\.[1-9](?:\.\d+)?))?(?=[)\s,;:])")
ITEM = re.compile(rf"§?\s*(?P<a>{NUM})(?:\s*[–-]\s*(?P<b>{NUM}))?")


def rewrite_list(text, sections):
    """'§5, §8.2.2' (after SPEC) → 'docs/science.md §5, thesis §8.2.2'."""
    out, kind = [], None
    for item in re.split(r"(\s*(?:,|and)\s*)", text):
        match = ITEM.fullmatch(item.strip()) if item.strip() not in (",", "and") else None
        if not match:
            out.append(item)
            continue
        numbers = [n for n in (match.group("a"), match.group("b")) if n]
        here = "science" if all(n in sections for n in numbers) else "thesis"
        span = match.group("a") + (f"–{match.group('b')}" if match.group("b") else "")
        if here != kind:
            out.append(("docs/science.md §" if here == "science" else "thesis §") + span)
        else:
            out.append("§" + span)
        kind = here
    return "".join(out)


def rewrite(text, sections):
    return "".join(line if cc.NOT_A_CITATION in line else rewrite_line(line, sections)
                   for line in text.splitlines(keepends=True))


def rewrite_line(text, sections):
    text = SPEC_SECTIONS.sub(lambda m: rewrite_list(m.group("list"), sections), text)
    text = SPEC_EQ.sub("docs/science.md ", text)
    text = THESIS_BARE.sub(lambda m: f"thesis §{m.group('a')}"
                                     + (f"–{m.group('b')}" if m.group("b") else ""), text)
    return text


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--check", action="store_true")
    args = parser.parse_args()
    science = cc.Science.load()
    changed = []
    for name, text in cc.scanned_files():
        if name == cc.SCIENCE:
            continue
        new = rewrite(text, science.sections)
        if new != text:
            changed.append(name)
            if not args.check:
                (ROOT / name).write_text(new, encoding="utf-8")
    for name in changed:
        print(name)
    if args.check:
        return 1 if changed else 0
    sources = [n for n in changed if n.endswith((".h", ".cpp", ".hpp", ".c", ".cc"))]
    if sources and shutil.which("clang-format"):
        subprocess.run(["clang-format", "-i", "--style=file", *sources], cwd=ROOT, check=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
