#!/usr/bin/env python3
"""Builds the installable Blender add-on zips (the CMake target blender_addon_zip runs it).

    build_zip.py --library build/lib/libperfuse_runtime.so --out build/blender_addon

Writes two zips of the same files, atomically (beside, then renamed):
  perfuse_blender-VERSION.zip            Blender 3.x (Edit > Preferences > Add-ons > Install): one folder
                                          perfuse_blender/ with bl_info in __init__.py
  perfuse-VERSION-extension.zip          Blender 4.2+ (Install from Disk): blender_manifest.toml at the root
Both bundle the core: vendor/perfuse (the ctypes binding, core/python/perfuse) and the host runtime
vendor/perfuse/lib/libperfuse_runtime.so, where the binding looks for a bundled library inside Blender
(docs/host_runtime.md: it needs only libc, libm and the loader, so it cannot clash with Blender's own
OpenImageIO, OpenColorIO or oneTBB). Where it cannot load (another OS or CPU) the binding's numpy path
runs instead.
"""
import argparse
import os
import re
import sys
import zipfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
PACKAGE = HERE / "perfuse_blender"
BINDING = REPO / "core" / "python" / "perfuse"


def files():
    """(source, path inside the package) pairs, sorted (the zip is deterministic)."""
    result = []
    for source in sorted(PACKAGE.rglob("*")):
        if source.is_file() and "__pycache__" not in source.parts and "vendor" not in source.relative_to(PACKAGE).parts:
            result.append((source, source.relative_to(PACKAGE).as_posix()))
    for source in sorted(BINDING.rglob("*.py")):
        if "__pycache__" not in source.parts:
            result.append((source, "vendor/perfuse/" + source.relative_to(BINDING).as_posix()))
    return result


def write_zip(target, entries):
    partial = target.with_name(target.name + ".partial")
    with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as archive:
        for source, name in entries:
            info = zipfile.ZipInfo(name, date_time=(2020, 1, 1, 0, 0, 0))
            info.external_attr = (0o755 if name.endswith(".so") else 0o644) << 16
            info.compress_type = zipfile.ZIP_DEFLATED
            archive.writestr(info, Path(source).read_bytes())
    os.replace(partial, target)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--library", required=True, help="the host runtime, libperfuse_runtime.so, to bundle")
    parser.add_argument("--out", required=True, help="output folder")
    args = parser.parse_args()
    library = Path(args.library).resolve()
    if not library.is_file():
        sys.exit(f"build_zip.py: {library}: no such file (build the perfuse target first)")
    init = (PACKAGE / "__init__.py").read_text()
    match = re.search(r'"version":\s*\((\d+),\s*(\d+),\s*(\d+)\)', init)
    version = ".".join(match.groups())
    manifest = (PACKAGE / "blender_manifest.toml").read_text()
    if f'version = "{version}"' not in manifest:
        sys.exit(f"build_zip.py: bl_info version {version} and blender_manifest.toml disagree")
    if not library.name.startswith("libperfuse_runtime.so"):
        sys.exit(f"build_zip.py: {library}: expected the host runtime libperfuse_runtime.so (a host must not "
                 "load libperfuse.so, which brings OpenImageIO, OpenColorIO and oneTBB)")
    entries = files() + [(library, "vendor/perfuse/lib/libperfuse_runtime.so")]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_zip(out / f"perfuse_blender-{version}.zip", [(s, "perfuse_blender/" + n) for s, n in entries])
    write_zip(out / f"perfuse-{version}-extension.zip", entries)
    print(f"built {out}/perfuse_blender-{version}.zip and perfuse-{version}-extension.zip ({len(entries)} files)")


if __name__ == "__main__":
    main()
