# Shared by the scripts that make pinned virtual environments under .venv/ (install_blender_wheels.sh,
# install_test_tools.sh): sourced, not run.

# The pinned lines of a requirement file (comments and blanks dropped), as pip freeze spells them, sorted.
pinned() { sed -e 's/#.*//' -e 's/[[:space:]]//g' "$1" | grep -v '^$' | tr 'A-Z_' 'a-z-' | sort; }

# What a venv's python has installed (pip, setuptools, wheel aside), without pip (no network, ~0.1 s).
installed() {
  "$1" - <<'PY' | tr 'A-Z_' 'a-z-' | sort
import importlib.metadata as metadata
skip = {"pip", "setuptools", "wheel"}
for dist in metadata.distributions():
    name = dist.metadata["Name"]
    if name and name.lower() not in skip:
        print(f"{name}=={dist.version}")
PY
}

# Whether `venv` holds exactly the pinned set `want` and its completion stamp.
venv_current() {
  local venv=$1 want=$2
  [[ -x "$venv/bin/python" && -f "$venv/.perfuse-requirements" ]] &&
    [[ "$(cat "$venv/.perfuse-requirements")" == "$want" ]] &&
    [[ "$(installed "$venv/bin/python" 2>/dev/null)" == "$want" ]]
}
