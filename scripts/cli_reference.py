#!/usr/bin/env python3
"""Writes docs/cli.md, the reference page of every `perfuse` verb, from the CLI's own --help.

    scripts/cli_reference.py [--perfuse build/bin/perfuse] [--out docs/cli.md]
    scripts/cli_reference.py --check      # exit 1 naming the verbs whose committed page is out of date

The page is generated so it cannot drift from the program: the test `cli_reference` runs --check.
"""
import argparse
import difflib
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

# Where each verb's concepts are explained.
GUIDES = {
    "info": "README.md", "convert": "README.md", "geo": "geometry.md", "rig": "rig.md", "skin": "spectral.md",
    "mc": "spectral.md", "lut": "spectral.md", "albedo": "spectral.md", "capture": "capture_recorder.md",
    "simulate": "calibration.md", "chart": "calibration.md", "calibrate": "calibration.md",
    "dark": "calibration.md", "evaluate": "calibration.md", "invert": "inversion.md", "session": "sessions.md",
}


def help_text(perfuse, words):
    result = subprocess.run([perfuse, *words, "--help"], capture_output=True, text=True)
    if result.returncode != 0:
        raise SystemExit(f"cli_reference: `perfuse {' '.join(words)} --help` failed: {result.stderr}")
    return result.stdout.rstrip() + "\n"


def subcommands(text):
    names, inside = [], False
    for line in text.splitlines():
        if line.startswith("Subcommands:"):
            inside = True
            continue
        if inside:
            if not line.strip():
                break
            names.append(line.split()[0])
    return names


def sections(perfuse, words=()):
    text = help_text(perfuse, list(words))
    yield list(words), text
    for name in subcommands(text):
        yield from sections(perfuse, (*words, name))


def render(perfuse):
    lines = ["# The `perfuse` command: every verb", "",
             "Generated from the program's own `--help` by `scripts/cli_reference.py` (the test `cli_reference`",
             "fails when this page and the program disagree). Conventions for every verb — `--json`, `--threads`,",
             "`--quiet`, exit codes 0 / 1 / 2, atomic outputs — are in the [README](../README.md#the-command-line).",
             "Every verb that writes refuses an existing output unless `--overwrite` (per-frame verbs keep it with",
             "`--skip-existing`); frame patterns are `%04d`, `####` or `$F4` (core/include/perfuse/base/sequence.h).",
             ""]
    for words, text in sections(perfuse):
        if not words:
            lines += ["## perfuse", "", "```", text.rstrip(), "```", ""]
            continue
        guide = GUIDES.get(words[0])
        heading = "#" * min(2 + len(words) - 1, 4) + " perfuse " + " ".join(words)
        lines += [heading, ""]
        if len(words) == 1 and guide:
            target = "../README.md" if guide == "README.md" else guide
            lines += [f"Concepts: [{guide}]({target}).", ""]
        lines += ["```", text.rstrip(), "```", ""]
    return "\n".join(lines)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--perfuse", default=str(ROOT / "build" / "bin" / "perfuse"))
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "cli.md")
    parser.add_argument("--check", action="store_true")
    args = parser.parse_args()
    page = render(args.perfuse)
    if args.check:
        committed = args.out.read_text() if args.out.exists() else ""
        if committed == page:
            return 0
        diff = difflib.unified_diff(committed.splitlines(), page.splitlines(), str(args.out), "perfuse --help",
                                    lineterm="", n=1)
        changed = sorted({line[3:] for line in page.splitlines() if line.startswith("## ") or line.startswith("### ")}
                         - {line[3:] for line in committed.splitlines() if line.startswith("## ") or line.startswith("### ")})
        sys.stderr.write(f"{args.out} is out of date with the program (run scripts/cli_reference.py)"
                         + (f"; new sections: {', '.join(changed)}" if changed else "") + "\n")
        sys.stderr.write("\n".join(list(diff)[:60]) + "\n")
        return 1
    tmp = args.out.with_suffix(".md.tmp")
    tmp.write_text(page)
    tmp.replace(args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
