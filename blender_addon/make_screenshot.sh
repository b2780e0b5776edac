#!/usr/bin/env bash
# The picture in docs/blender.md: the bundled sample face (samples/make_sample.py) with its joy and anger
# blend shapes as shape keys, its rig (albedo LUT, β) imported by the add-on (installed from the zip into
# a temporary user-scripts folder), three copies — neutral, joy = 1, anger = 1 — rendered headless by
# Cycles.   blender_addon/make_screenshot.sh [BUILD] [OUT.png]
set -euo pipefail
build=${1:-build}
png=$(realpath -m "${2:-$(dirname "$0")/../docs/blender_shape_keys.png}")
cd "$(dirname "$0")/.."
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
perfuse="$PWD/$build/bin/perfuse"
export PERFUSE_LIBRARY="$PWD/$build/lib/libperfuse.so" PYTHONPATH="$PWD/core/python"
/usr/bin/python3 samples/make_sample.py "$tmp/sample" --perfuse "$perfuse" --size 256 >/dev/null
truth="$tmp/sample/truth"
"$perfuse" -q albedo --melanin "$truth/melanin.exr" --haemoglobin "$truth/haemoglobin_neutral.exr" \
  --space "Linear Rec.709" --out "$tmp/albedo.exr" --lut-out "$tmp/lut.exr" --grid 64
"$perfuse" -q rig build --neutral "$truth/haemoglobin_neutral.exr" --melanin "$truth/melanin.exr" \
  $(for e in joy fear surprise sadness disgust anger; do echo --expression "$e=$truth/haemoglobin_$e.exr"; done) \
  --radius 8 --subject sample --albedo-lut "$tmp/lut.exr" --beta "$truth/beta.exr" --out "$tmp/sample.perfuse"
mkdir -p "$tmp/scripts/addons"
/usr/bin/python3 -m zipfile -e "$(ls "$build"/blender_addon/perfuse_blender-*.zip | head -1)" "$tmp/scripts/addons"
printf '{"rig": "%s", "sample": "%s", "png": "%s", "size": 220}\n' "$tmp/sample.perfuse" "$tmp/sample" \
  "$png" > "$tmp/args.json"
env -u PYTHONPATH BLENDER_USER_SCRIPTS="$tmp/scripts" blender -b --factory-startup --python-exit-code 1 \
  -P scripts/blender_render.py -- poses "$tmp/args.json" | grep -E "rendered|Error" || true
test -s "$png"
