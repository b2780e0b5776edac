#!/usr/bin/env bash
# Installs every Debian package Perfuse builds, tests and runs with (--bench: and the benchmarks' peers),
# then the Blender Python modules the add-on is tested in (scripts/install_blender_wheels.sh: one venv per
# Blender under .venv/, pinned by scripts/requirements/; --no-blender-wheels: not those nor the tests' code tools (scripts/install_test_tools.sh), for `make demo`,
# whose renders use Debian's Blender — they are only for the tests, and about 1 GB of downloads each). Idempotent: when everything is present it only
# checks and returns; otherwise it runs apt-get (as root, or through sudo) and pip.
set -euo pipefail

packages=(
  cmake g++ make pkg-config git
  libopenimageio-dev openimageio-tools libopenexr-dev libopencolorio-dev
  libeigen3-dev libembree-dev libosd-dev libtbb-dev libopencv-dev libnanoflann-dev
  nlohmann-json3-dev libcli11-dev libfmt-dev libtinyexr-dev zlib1g-dev binutils
  libaravis-dev aravis-tools libusb-1.0-0-dev
  libgtest-dev libgmock-dev googletest libbenchmark-dev
  python3 python3-numpy python3-pytest python3-dask python3-distributed python3-venv
  clang-format clang libclang-rt-14-dev
  blender xvfb xauth
)

# Peers that benchmarks compare against (make bench), and matplotlib for the docs' degradation plots
# (scripts/calibration_degradation.py): never dependencies of the product.
bench_packages=(python3-matplotlib python3-scipy python3-opencv python3-vtk9 python3-skimage hyperfine libcgal-dev)
blender_wheels=1
for option in "$@"; do
  case "$option" in
    --bench) packages+=("${bench_packages[@]}") ;;
    --no-blender-wheels) blender_wheels=0 ;;
    *) echo "install_deps: unknown option $option (expected --bench or --no-blender-wheels)" >&2; exit 1 ;;
  esac
done

missing=()
for package in "${packages[@]}"; do
  status=$(dpkg-query -W -f='${Status}' "$package" 2>/dev/null || true)
  [[ "$status" == "install ok installed" ]] || missing+=("$package")
done

if [[ ${#missing[@]} -eq 0 ]]; then
  echo "install_deps: all ${#packages[@]} packages present"
else
  echo "install_deps: installing ${missing[*]}"
  if [[ $(id -u) -eq 0 ]]; then
    run_as_root=()
  elif command -v sudo >/dev/null; then
    run_as_root=(sudo)
  else
    echo "install_deps: need root or sudo to install: ${missing[*]}" >&2
    exit 1
  fi
  export DEBIAN_FRONTEND=noninteractive
  "${run_as_root[@]}" apt-get update -q
  "${run_as_root[@]}" apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

# Blender 4.5 and 5.0 as Python modules (PyPI's bpy), for tests/blender, and the tests' code tools
# (.venv/tools: lizard): fail (exit 1) if PyPI cannot be reached.
if [[ $blender_wheels -eq 1 ]]; then
  bash "$(dirname "$0")/install_blender_wheels.sh"
  bash "$(dirname "$0")/install_test_tools.sh"
fi
