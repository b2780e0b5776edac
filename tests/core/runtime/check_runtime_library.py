#!/usr/bin/env python3
"""What a host's loader sees of the host runtime: the libraries it needs and the symbols it exports.

    check_runtime_library.py LIBRARY_OR_ZIP [...]

For a .so: its NEEDED entries (readelf -d) must be only the C library, libm, libpthread, libdl and the
loader (no OpenImageIO, OpenColorIO, oneTBB, OpenEXR, zlib, fmt, libstdc++ or libgcc_s), and every symbol
it defines for others (nm -D --defined-only) must be a perfuse_ function of perfuse.h. For a .zip (the
Blender add-on's), the same for every .so inside it. Prints what it found, and the newest glibc symbol
version needed (which says how old a Linux can load it). Exit 1 on any breach, naming it.
"""
import re
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

ALLOWED = {"libc.so.6", "libm.so.6", "libpthread.so.0", "libdl.so.2", "ld-linux-x86-64.so.2"}
HEADER = Path(__file__).resolve().parents[3] / "core" / "c_api" / "perfuse.h"


def run(*command):
    return subprocess.run(command, check=True, capture_output=True, text=True).stdout


def check_library(path, where):
    problems = []
    needed = re.findall(r"\(NEEDED\)\s+Shared library: \[([^\]]+)\]", run("readelf", "-d", str(path)))
    for name in needed:
        if name not in ALLOWED:
            problems.append(f"{where}: needs {name} (allowed: {', '.join(sorted(ALLOWED))})")
    defined = [line.split()[-1] for line in run("nm", "-D", "--defined-only", str(path)).splitlines() if line.strip()]
    declared = set(re.findall(r"PERFUSE_API [^;]*?\b(perfuse_\w+)\s*\(", HEADER.read_text(), re.S))
    for symbol in defined:
        if not symbol.startswith("perfuse_"):
            problems.append(f"{where}: exports {symbol}, which is not perfuse_*")
        elif symbol not in declared:
            problems.append(f"{where}: exports {symbol}, which perfuse.h does not declare")
    versions = sorted(set(re.findall(r"GLIBC_(\d+(?:\.\d+)*)", run("objdump", "-T", str(path)))),
                      key=lambda v: tuple(int(p) for p in v.split(".")))
    print(f"{where}: NEEDED {', '.join(needed)}; {len(defined)} symbols exported, all perfuse_*"
          f"{'' if problems else ''}; newest glibc symbol GLIBC_{versions[-1] if versions else '?'}")
    if len(defined) < 30:
        problems.append(f"{where}: only {len(defined)} perfuse_ symbols exported; expected the C ABI of perfuse.h")
    return problems


def main(paths):
    problems = []
    for arg in paths:
        path = Path(arg)
        if not path.is_file():
            problems.append(f"{path}: no such file")
        elif path.suffix == ".zip":
            with zipfile.ZipFile(path) as archive, tempfile.TemporaryDirectory() as scratch:
                libraries = [name for name in archive.namelist() if name.endswith(".so")]
                if not libraries:
                    problems.append(f"{path}: holds no native library")
                for name in libraries:
                    problems += check_library(archive.extract(name, scratch), f"{path.name}:{name}")
        else:
            problems += check_library(path, str(path))
    for problem in problems:
        print("FAIL " + problem, file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    sys.exit(main(sys.argv[1:]))
