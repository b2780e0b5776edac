#!/usr/bin/env bash
# Makes one Python virtual environment per Blender the add-on is tested in as a Python module (the bpy
# wheels on PyPI), pinned by the requirement files scripts/requirements/blender-VERSION.txt:
#
#     .venv/blender-4.5.18   .venv/blender-5.0.1      (in the repository; ignored by git)
#
# Idempotent: a venv that holds exactly the pinned versions (and its completion stamp) is only checked,
# without the network. Anything else is removed and made anew from PyPI (about 1 GB per Blender; pip's
# cache makes a second install fast). A failed download is an error (exit 1), never a skip: the tests
# tests/blender/ registers for these Blenders would fail anyway.
#
#     bash scripts/install_blender_wheels.sh [VERSION...]      (default: every requirement file)
#
# Python: the bpy wheels are CPython 3.11 only; $PERFUSE_BPY_PYTHON, else the first 3.11 among python3.11,
# python3 (PATH) and /usr/bin/python3.11 that can make a venv (Debian's needs python3-venv).
set -euo pipefail

repo=$(cd "$(dirname "$0")/.." && pwd)
requirements_dir="$repo/scripts/requirements"
venv_root="$repo/.venv"
stamp_name=".perfuse-requirements"

say() { echo "install_blender_wheels: $*"; }
fail() { echo "install_blender_wheels: error: $*" >&2; exit 1; }

# pinned, installed, venv_current
source "$(dirname "$0")/venv_common.sh"

find_python() {
  local candidate
  for candidate in ${PERFUSE_BPY_PYTHON:-} python3.11 python3 /usr/bin/python3.11; do
    command -v "$candidate" >/dev/null 2>&1 || continue
    "$candidate" -c 'import sys, ensurepip, venv; sys.exit(sys.version_info[:2] != (3, 11))' 2>/dev/null || continue
    command -v "$candidate"
    return 0
  done
  return 1
}

versions=("$@")
if [[ ${#versions[@]} -eq 0 ]]; then
  for file in "$requirements_dir"/blender-*.txt; do
    name=$(basename "$file" .txt)
    versions+=("${name#blender-}")
  done
fi
[[ ${#versions[@]} -gt 0 ]] || fail "no requirement files scripts/requirements/blender-*.txt"

python=""
for version in "${versions[@]}"; do
  requirements="$requirements_dir/blender-$version.txt"
  [[ -f "$requirements" ]] || fail "$requirements: no such requirement file (known: $(ls "$requirements_dir"))"
  venv="$venv_root/blender-$version"
  want=$(pinned "$requirements")
  if venv_current "$venv" "$want"; then
    say "$venv: bpy $version and its $(echo "$want" | wc -l) pinned packages present"
    continue
  fi
  if [[ -z "$python" ]]; then
    python=$(find_python) || fail "no CPython 3.11 that can make a venv (the bpy wheels are cp311): install Debian's python3.11 and python3.11-venv, or set PERFUSE_BPY_PYTHON"
    say "using $python ($("$python" --version 2>&1))"
  fi
  if [[ -e "$venv" ]]; then
    say "$venv: not the pinned set of $requirements (or an unfinished install): removing it"
    rm -rf "$venv"
  fi
  say "creating $venv"
  mkdir -p "$venv_root"
  "$python" -m venv "$venv" || fail "$python -m venv $venv failed (Debian: apt-get install python3.11-venv)"
  say "installing $requirements into $venv (bpy $version is about 1 GB from PyPI)"
  if ! "$venv/bin/python" -m pip install --no-input --progress-bar off -r "$requirements"; then
    rm -rf "$venv"
    fail "pip could not install $requirements (messages above): is PyPI reachable? The test blender_addon_${version%.*} needs it; rerun: bash scripts/install_blender_wheels.sh $version"
  fi
  got=$(installed "$venv/bin/python")
  if [[ "$got" != "$want" ]]; then
    rm -rf "$venv"
    fail "$venv got other packages than $requirements pins (< pinned, > installed):"$'\n'"$(diff <(echo "$want") <(echo "$got") || true)"$'\n'"update the requirement file to the full, pinned set"
  fi
  echo "$want" >"$venv/$stamp_name"  # written last: a venv without it is an unfinished install
  say "$venv: ready ($("$venv/bin/python" -c 'import bpy; print("Blender", bpy.app.version_string)' 2>/dev/null | tail -1))"
done
