"""Every "Eq X.Y" and "§N.M" in the code, the hosts, the farm, the scripts, the docs and the CLI's --help
resolves to docs/science.md (scripts/check_citations.py does the reading; these tests run it, and first
check that it catches what it must on text made here)."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))
import check_citations as cc  # noqa: E402
import cite_science  # noqa: E402

SCIENCE = cc.Science.load(ROOT)


def problems(text, own_page=False):
    return cc.check_text(text, "snippet", SCIENCE, own_page=own_page)


def test_the_page_has_the_sections_and_equations_the_code_relies_on():
    # A sample of what the code cites, each with the anchor the page must give it.
    assert {"1.1", "1.3", "2.1", "2.3", "3", "4", "5", "6", "7"} <= SCIENCE.sections
    assert {"2.15", "2.27", "3.6", "3.10", "3.12", "4.1", "4.2", "4.12", "4.15", "5.1", "5.2", "7.2", "7.5",
            "8.6", "8.15", "8.16", "8.24", "2.54", "2.57", "C.1"} <= SCIENCE.equations
    assert {"3.4.2", "3.5", "8.2.2", "8.3.1", "app-b", "app-c"} <= SCIENCE.thesis


def test_section_anchors_sit_on_their_headings():
    assert cc.section_headings(SCIENCE.text) == []
    # And the check notices an anchor whose heading says another number.
    assert len(cc.section_headings('<a id="s2.1"></a>\n### 2.2 Camera effects\n')) == 1


def test_the_checker_accepts_resolving_citations():
    good = ("// docs/science.md §2.1, Eq 3.7 and 3.10 with the thesis §3.2.5 correction\n"
            "// thesis §3.4.2 and §3.5; Eq 8.16–8.24; Eq 4.15 = Eq 5.2; thesis App. C\n"
            "# docs/science.md §5.3 (thesis §8.2.2), Eq 4.12, 4.15\n"
            "// Meyer et al. Eq 8 and CIE 015:2018 Eq 8.1–8.4 are other publications' numbers\n"
            "// (Ericson, Real-Time Collision Detection §5.1.5) too\n"
            "a guide's [science.md](science.md) §4.4 and [docs/science.md](../docs/science.md) §1.1, §2\n"
            "// a thesis that spans\n// lines: thesis\n// §3.3\n")
    assert problems(good) == []


@pytest.mark.parametrize("text, line, words", [
    ("ok\n// as the SPEC says\n", 2, "cites SPEC"),
    ("// docs/science.md §9.9\n", 1, "no section 9.9"),
    ("// thesis §3.9.9\n", 1, "thesis §3.9.9 is not in"),
    ("\n\n// Eq 9.99 here\n", 3, "Eq 9.99 has no anchor"),
    ("// Eq 4.12, 4.99\n", 1, "Eq 4.99 has no anchor"),
    ("// Eq 2.54–2.59\n", 1, "Eq 2.59 has no anchor"),
    ("// as §4 says\n", 1, "says neither"),
    ("// docs/science.md §5, §8.2.2\n", 1, "no section 8.2.2"),
    ("// Smith et al. Eq 3\n", 1, "Smith et al. is not in"),
    ("// thesis App. D\n", 1, "App. D"),
])
def test_the_checker_names_the_line_of_a_citation_that_does_not_resolve(text, line, words):
    found = problems(text)
    assert len(found) == 1, found
    assert found[0].startswith(f"snippet:{line}: ") and words in found[0], found


def test_a_line_quoting_old_prose_says_so_and_is_neither_read_nor_rewritten():
    line = '{"skin RGB lookup table (SPEC 3)", "skin_table"},  // old prose: not a citation\n'
    assert problems(line) == []
    assert len(problems(line.replace("not a citation", "old prose"))) == 1
    assert cite_science.rewrite(line, SCIENCE.sections) == line


def test_on_the_page_itself_a_bare_section_is_its_own():
    assert problems("see §4.4 and §5.9\n", own_page=True) == []
    assert len(problems("see §4.9\n", own_page=True)) == 1


def test_the_rewrite_maps_spec_citations_onto_the_page_and_the_thesis():
    rewrite = lambda text: cite_science.rewrite(text, SCIENCE.sections)  # noqa: E731
    assert rewrite("// SPEC §5, §8.2.2") == "// docs/science.md §5, thesis §8.2.2"
    assert rewrite("(SPEC 3)") == "(docs/science.md §3)"
    assert rewrite("SPEC Eq 3.12.") == "docs/science.md Eq 3.12."
    assert rewrite("`../shared/SPEC.md` §4") == "docs/science.md §4"
    assert rewrite("evaluate (thesis 3.4-3.5)") == "evaluate (thesis §3.4–3.5)"
    once = rewrite("SPEC §2.1, §2.2 and thesis 3.3")
    assert rewrite(once) == once and problems(once) == []


def test_every_citation_in_the_repository_resolves():
    found = cc.section_headings(SCIENCE.text) + cc.check_files(SCIENCE, ROOT)
    assert found == [], "\n" + "\n".join(found)


def test_every_citation_in_the_help_resolves():
    # docs/cli.md is every verb's --help, generated (the test cli_reference fails when the two differ, and
    # walking the ~50 verbs again here would cost most of a minute); the top-level help is read live.
    found = cc.check_text((ROOT / "docs" / "cli.md").read_text(encoding="utf-8"), "docs/cli.md", SCIENCE)
    perfuse = os.environ.get("PERFUSE_CLI")
    if perfuse and Path(perfuse).exists():
        top = subprocess.run([perfuse, "--help"], capture_output=True, text=True, check=True).stdout
        assert "docs/science.md §" in top  # the verbs' one-line summaries cite it
        found += cc.check_text(top, "perfuse --help", SCIENCE)
    assert found == [], "\n" + "\n".join(found)
