#!/usr/bin/env bash
# The main job on the bundled sample. Until the sample subject of issue 11 (photos, calibration,
# inversion) exists, this runs the longest real pipeline there is: a synthetic subject made through the
# Python binding → perfuse rig build → perfuse rig eval over a weights curve → perfuse albedo per frame
# (Kubelka–Munk skin LUT, ACEScg) → sRGB previews and a contact sheet.
set -euo pipefail
build=${1:-build}
cd "$(dirname "$0")/.."
out="$build/demo"
rm -rf "$out"
mkdir -p "$out/frames" "$out/previews"
perfuse="$build/bin/perfuse"
export PERFUSE_LIBRARY="$PWD/$build/lib/libperfuse.so" PYTHONPATH="$PWD/core/python${PYTHONPATH:+:$PYTHONPATH}"

/usr/bin/python3 scripts/demo_subject.py "$out/subject"
"$perfuse" rig build --neutral "$out/subject/neutral_haemoglobin.exr" --melanin "$out/subject/neutral_melanin.exr" \
  $(for e in joy anger fear sadness surprise disgust; do echo --expression "$e=$out/subject/$e.exr"; done) \
  --radius 16 --subject demo --out "$out/demo.perfuse"
"$perfuse" rig info "$out/demo.perfuse"
"$perfuse" rig eval "$out/demo.perfuse" --curve "$out/subject/weights.csv" --out "$out/frames/H.%04d.exr"

# Top row: haemoglobin (0 → black, 0.1 → white); bottom row: the albedo a renderer gets, as sRGB.
haemoglobin_row=() albedo_row=()
for frame in 0000 0006 0012 0018; do
  "$perfuse" -q albedo --melanin "$out/subject/neutral_melanin.exr" --haemoglobin "$out/frames/H.$frame.exr" \
    --space ACEScg --out "$out/frames/albedo.$frame.exr"
  "$perfuse" -q convert "$out/frames/albedo.$frame.exr" "$out/previews/albedo.$frame.png" --to-space sRGB
  oiiotool "$out/frames/H.$frame.exr" --mulc 10 --ch 0,0,0 -d uint8 -o "$out/previews/haemoglobin.$frame.png"
  haemoglobin_row+=("$out/previews/haemoglobin.$frame.png")
  albedo_row+=("$out/previews/albedo.$frame.png")
done
oiiotool "${haemoglobin_row[@]}" "${albedo_row[@]}" --mosaic:pad=4 4x2 -o "$out/contact_sheet.png"

echo
echo "demo: results in $out/"
echo "  demo.perfuse/               the appearance rig (rig.json + EXR maps)"
echo "  frames/H.####.exr           haemoglobin per frame of the weights curve (neutral → joy → anger → fear)"
echo "  frames/albedo.####.exr      ACEScg albedo of frames 0, 6, 12, 18"
echo "  contact_sheet.png           those four frames: haemoglobin (top) and albedo (bottom, sRGB)"
