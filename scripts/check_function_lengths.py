#!/usr/bin/env python3
"""No function over 80 lines in core/ and no CLI function (core/cli/) over 60 (issue 24), as a ratchet:
the functions still longer are listed with their lengths in tests/architecture/long_functions.txt, and
the check fails when a function not listed is over its limit, a listed one has grown, or a listed one is
now within its limit (take it off the list: --update rewrites it).

    .venv/tools/bin/python scripts/check_function_lengths.py [--update]

Lengths are lizard's (its `length`: the lines from the signature to the closing brace), per file and
function name (overloads: the longest); lambdas count in the function that holds them.
"""
import argparse
import sys
from pathlib import Path

import lizard

ROOT = Path(__file__).resolve().parents[1]
LIST = ROOT / "tests" / "architecture" / "long_functions.txt"
CORE_LIMIT, CLI_LIMIT = 80, 60


def limit_of(path):
    return CLI_LIMIT if path.startswith("core/cli/") else CORE_LIMIT


def measured():
    """{"path name": length} of every function in core/ over its limit."""
    lengths = {}
    files = sorted(p for p in (ROOT / "core").rglob("*") if p.suffix in (".cpp", ".h"))
    for path in files:
        relative = path.relative_to(ROOT).as_posix()
        for function in lizard.analyze_file(str(path)).function_list:
            key = f"{relative} {function.name}"
            lengths[key] = max(lengths.get(key, 0), function.length)
    return {key: n for key, n in lengths.items() if n > limit_of(key.split(" ", 1)[0])}


def listed():
    entries = {}
    if LIST.exists():
        for line in LIST.read_text().splitlines():
            if line.strip() and not line.startswith("#"):
                key, length = line.rsplit(" ", 1)
                entries[key] = int(length)
    return entries


def write(entries):
    lines = ["# Functions still over the limit (80 lines in core/, 60 in core/cli/): path, function, length.",
             "# Written by scripts/check_function_lengths.py --update; the list only shrinks (issue 24)."]
    lines += [f"{key} {entries[key]}" for key in sorted(entries, key=lambda k: (-entries[k], k))]
    LIST.write_text("\n".join(lines) + "\n")


def problems(now, allowed):
    found = []
    for key, length in sorted(now.items()):
        path = key.split(" ", 1)[0]
        if key not in allowed:
            found.append(f"{key}: {length} lines, over the limit of {limit_of(path)} (split it)")
        elif length > allowed[key]:
            found.append(f"{key}: {length} lines, longer than the {allowed[key]} listed (split it; the list only shrinks)")
    for key in sorted(set(allowed) - set(now)):
        found.append(f"{key}: now within its limit: take it off {LIST.relative_to(ROOT)} (--update)")
    return found


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--update", action="store_true", help="rewrite the list from what is measured now")
    args = parser.parse_args()
    now = measured()
    if args.update:
        write(now)
        print(f"wrote {LIST.relative_to(ROOT)}: {len(now)} functions over their limits")
        return 0
    found = problems(now, listed())
    for line in found:
        print(line)
    print(f"{len(now)} functions over their limits (listed: {len(listed())})")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
