// perfuse/rig/rig.h — the appearance rig (docs/science.md §4, Eq 4.15 = Eq 5.2; DESIGN "The appearance rig on
// disk").
//
// From a neutral haemoglobin map Hn and per-expression maps Hi (aligned to the neutral's UV), with μ, σ
// the disc statistics of radius r (perfuse/blend/disc_statistics.h):
//
//   bias0 = μn, scale0 = 1;   biasi = μi, scalei = σi / σn   (stored downsampled by f, box filter)
//   H0 = Hn − up(bias0)                                      (full resolution)
//   H  = up(Σ wi gi biasi) + H0 · up(Σ wi gi scalei)         (Σ wi = 1, g0 = 1; up = bilinear)
//
// H0 is taken against the *upsampled* stored bias0, so that the neutral's weight alone gives back Hn
// exactly (to float rounding) at any f; with f = 1 it is the mean-free neutral Hn − μn of Eq 4.13.
// gi is the expression's global gain (anger 1.27, fear 0.81 by default, docs/science.md §4.1): it multiplies
// that expression's whole contribution, bias and scale, and is applied at evaluation, so it can be changed
// without rebuilding (set it to 1 to get the captured map back).
//
// States (exercise, alcohol, …; docs/rig.md "States"): a state s is a per-texel gain map Gs, stored
// downsampled by f like the bias and scale maps, with an intensity ws in [0, 1] (like a shape-key value):
//
//   H' = H · max(0, 1 + Σs ws (up(Gs) − 1))
//
// so a state at intensity 1 multiplies each texel's haemoglobin by its gain, and at 0 leaves it alone.
// The factor applies to every haemoglobin output (the captured rig's and the geometric model's).
//
// Blending (rig.json "blending"; docs/science.md §4.1): how raw blend-shape weights ri ≥ 0 become the wi
// above. "normalised" (Eq 5.1, the default): w0 = max(0, 1 − Σ ri), all divided by max(1, Σ ri), so
// joy = 1, anger = 1 gives ½ each — for emotions, which are alternatives. "additive" (a FACS rig's shape
// keys, which are parts of one expression: mouthSmileLeft + mouthSmileRight + cheekSquintLeft …):
// wi = ri, w0 = 1 − Σ ri (negative past Σ ri = 1), and H clamped at 0, so each key adds its own change
// H = max(0, Hn + Σ ri (Hi − Hn)) instead of being diluted by the others. The two agree whenever
// Σ ri ≤ 1 (a wheel position, a normalised weights curve).
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "perfuse/image/map.h"

namespace perfuse::rig {

constexpr int kRigSchemaVersion = 1;

// A map of the rig: its file name inside the rig folder and its channel there.
struct RigFile {
  std::string file;
  std::string channel;
};

struct RigExpression {
  std::string name;  // [A-Za-z0-9_-]+, not "neutral"
  // Angle on the wheel (degrees, counter-clockwise from +x); none for an extra state (exercise,
  // alcohol, …) that is blended by weight only.
  std::optional<double> wheel_angle_degrees;
  double gain = 1.0;  // global gain g (finite, > 0)
  image::Map bias;    // w × h × 1 ("bias"): μi, downsampled
  image::Map scale;   // w × h × 1 ("scale"): σi / σn, downsampled
  // Largest |up(stored) − full-resolution| over the map, measured when the rig was built.
  double bias_error = 0, scale_error = 0;
  std::string source;  // what it was built from (provenance; may be empty)
  RigFile bias_file, scale_file;
};

// A physiological state: a gain map on the haemoglobin (the equation is at the top of this header).
struct RigState {
  std::string name;       // [A-Za-z0-9_-]+, not "neutral", no expression's name
  image::Map gain;        // w × h × 1 ("gain"): Gs, downsampled like bias and scale; finite, >= 0
  double gain_error = 0;  // largest |up(stored) − full-resolution gain| (measured at build)
  std::string source;     // what it was built from (provenance; may be empty)
  RigFile gain_file;
};

// An axis of the albedo LUT: `count` samples from `first` to `last` (both included), linear or logarithmic
// (the spectral LUT's axes, perfuse/spectral/skin_lut.h, restated here so the rig needs no spectral code).
struct RigLutAxis {
  double first = 0.001, last = 0.5;
  int count = 256;
  bool log = true;
  // The texture coordinate of `value` (clamped to the axis) with pixel centres aligned:
  // (index + 0.5) / count, index = (f(v) − f(first)) / (f(last) − f(first)) · (count − 1), f = ln or id.
  double coordinate(double value) const;
};

// The forward colour LUT (DESIGN "(M, H) → albedo via LUT"): melanin-count × haemoglobin-count texels,
// channels R, G, B (linear, in `working_space`), x = melanin, y = haemoglobin (perfuse/spectral/albedo.h).
struct RigAlbedoLut {
  image::Map lut;
  RigLutAxis melanin, haemoglobin;
  std::string working_space = "Linear Rec.709";
  std::string file = "albedo_lut.exr";
  std::string source;  // what it was computed from (the LUT's own provenance)
};

enum class Blending { kNormalised, kAdditive };
const char* blending_name(Blending blending);  // "normalised", "additive"

struct Rig {
  std::string subject;
  Blending blending = Blending::kNormalised;  // rig.json "blending" (absent: normalised)
  int width = 0, height = 0;                  // UV resolution W × H of the neutral maps and H0
  int radius = 0;                             // disc radius r the statistics used
  int downsample_factor = 1;                  // f: bias and scale maps are ceil(W/f) × ceil(H/f)
  double sigma_floor = 0;  // the σn guard used (absolute; see perfuse/blend/gaussian_match.h)
  std::string color_space = "Raw";
  std::string haemoglobin_unit = "volume fraction", melanin_unit = "volume fraction";
  image::Map neutral_haemoglobin;  // W × H × 1 ("haemoglobin")
  image::Map neutral_melanin;      // W × H × 1 ("melanin")
  image::Map h0;                   // W × H × 1 ("h0")
  image::Map neutral_bias;         // w × h × 1 ("bias"): μn, downsampled
  std::vector<RigExpression> expressions;
  std::vector<RigState> states;  // optional (rig.json "states"; rigs without it have none)
  // Optional: the albedo LUT, and the geometric model's per-texel coefficient β (docs/science.md §6,
  // H = H_neutral + β · div; W × H × 1 "beta", finite: the build writes 0 where β was not fitted).
  std::optional<RigAlbedoLut> albedo_lut;
  std::optional<image::Map> beta;
  RigFile beta_file;
  std::map<std::string, std::string> provenance;  // tool, created, inputs, calibration, skin model, …
  RigFile neutral_haemoglobin_file, neutral_melanin_file, h0_file, neutral_bias_file;

  int low_width() const { return (width + downsample_factor - 1) / downsample_factor; }
  int low_height() const { return (height + downsample_factor - 1) / downsample_factor; }
  // The index of an expression, or -1.
  int find_expression(const std::string& name) const;
  // The index of a state, or -1.
  int find_state(const std::string& name) const;
};

// Whether `name` may name an expression: [A-Za-z0-9_-]+, at most 64 characters, not "neutral".
bool valid_expression_name(const std::string& name);

}  // namespace perfuse::rig
