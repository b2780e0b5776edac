#!/usr/bin/env bash
# The main job on the bundled sample. Until the sample subject and the capture-to-rig pipeline exist,
# this runs the longest real pipeline there is: a synthetic skin texture made through the Python
# binding → perfuse info → an ACEScg EXR for lookdev → an sRGB PNG preview.
set -euo pipefail
build=${1:-build}
cd "$(dirname "$0")/.."
out="$build/demo"
mkdir -p "$out"
perfuse="$build/bin/perfuse"
export PERFUSE_LIBRARY="$PWD/$build/lib/libperfuse.so" PYTHONPATH="$PWD/core/python${PYTHONPATH:+:$PYTHONPATH}"

/usr/bin/python3 scripts/demo_texture.py "$out/skin_albedo.exr"
"$perfuse" info "$out/skin_albedo.exr"
"$perfuse" convert --overwrite "$out/skin_albedo.exr" "$out/skin_albedo_acescg.exr" --to-space ACEScg
"$perfuse" convert --overwrite "$out/skin_albedo.exr" "$out/skin_albedo_preview.png" --to-space sRGB
"$perfuse" info --json "$out/skin_albedo_acescg.exr" > "$out/skin_albedo_acescg.json"
echo
echo "demo: results in $out/"
echo "  skin_albedo.exr           linear Rec.709 albedo (half)"
echo "  skin_albedo_acescg.exr    the same in ACEScg, for lookdev"
echo "  skin_albedo_preview.png   sRGB preview"
echo "  skin_albedo_acescg.json   perfuse info --json of the ACEScg map"
