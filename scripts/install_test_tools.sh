#!/usr/bin/env bash
# Makes .venv/tools (ignored by git), a virtual environment of Debian's python3 holding the tests' code
# tools pinned by scripts/requirements/tools.txt (lizard: function lengths). Idempotent: a venv that holds
# exactly the pinned set is only checked, without the network; anything else is made anew from PyPI
# (about 2 MB). A failed download is an error (exit 1).
set -euo pipefail

repo=$(cd "$(dirname "$0")/.." && pwd)
requirements="$repo/scripts/requirements/tools.txt"
venv="$repo/.venv/tools"
python=${PERFUSE_TOOLS_PYTHON:-/usr/bin/python3}
source "$(dirname "$0")/venv_common.sh"

say() { echo "install_test_tools: $*"; }
fail() { echo "install_test_tools: error: $*" >&2; exit 1; }

want=$(pinned "$requirements")
if venv_current "$venv" "$want"; then
  say "$venv: the $(echo "$want" | wc -l) pinned packages present"
  exit 0
fi
rm -rf "$venv"
mkdir -p "$repo/.venv"
"$python" -m venv "$venv" || fail "$python -m venv $venv failed (Debian: apt-get install python3-venv)"
if ! "$venv/bin/python" -m pip install --no-input --progress-bar off -q -r "$requirements"; then
  rm -rf "$venv"
  fail "pip could not install $requirements (messages above): is PyPI reachable?"
fi
got=$(installed "$venv/bin/python")
if [[ "$got" != "$want" ]]; then
  rm -rf "$venv"
  fail "$venv got other packages than $requirements pins:"$'\n'"$(diff <(echo "$want") <(echo "$got") || true)"
fi
echo "$want" >"$venv/.perfuse-requirements"  # written last: a venv without it is an unfinished install
say "$venv: ready (lizard $("$venv/bin/python" -m lizard --version 2>&1))"
