// perfuse invert PHOTO --lut lut.exr [--method mesh|natural|nearest|bilinear] [--normalise spherical|cotton]
// [--mask M] --out-dir D [--frames 1-150] [--skip-existing | --overwrite] [--assume-linear] [--camera FILE]
// [--light L] [--grid N] [--dark L] [--saturation S] [--compression C] [--previews | --no-previews] [--json]
// — chromophore inversion (docs/science.md §3): a calibrated cross-polarised photo (TIFF, EXR, …) →
// melanin.exr, haemoglobin.exr, shading.exr, confidence.exr and PNG previews. PHOTO may hold a frame pattern
// (`####`, `%04d`, `$F4`: perfuse/base/sequence.h) with --frames: one set of outputs per frame, named
// melanin.0001.exr and so on; a frame that fails is listed and the others are still written (exit 1).
// Existing outputs are refused unless --overwrite (or kept, frame by frame, with --skip-existing).
// Outputs (docs/inversion.md, "Outputs"): each map's pixel type and compression are
// perfuse/capture/inversion_outputs.h's; previews are written for one photo and, in a sequence, only with
// --previews. In a sequence the next frame is read and inverted while this frame's files are written.
// The verb parses its options into capture::invert_sequence (perfuse/capture/invert_sequence.h), which
// does the work, and prints what it reports.
#include <algorithm>
#include <cstdint>
#include <iostream>
#include <memory>
#include <string>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "output_flags.h"
#include "perfuse/base/progress.h"
#include "perfuse/capture/invert_sequence.h"
#include "verbs.h"

namespace perfuse::cli {

namespace {

struct InvertOptions {
  capture::InvertSequenceOptions run;
  bool previews = false, no_previews = false, json = false, no_fold_continuity = false;
  std::string out_dir;
  OutputFlags output;
  CLI::Option* saturation_option = nullptr;
  double saturation = 0.998;
};

nlohmann::json frame_json(const capture::InvertedFrame& frame) {
  if (frame.status == FrameStatus::kFailed)
    return {{"photo", frame.photo}, {"frame", frame.frame}, {"error", frame.message}};
  const auto& n = frame.counts;
  return {{"photo", frame.photo},
          {"outputs", frame.melanin.string()},
          {"width", frame.width},
          {"height", frame.height},
          {"pixels", n.pixels},
          {"masked", n.masked},
          {"invalid", n.invalid},
          {"dark", n.dark},
          {"saturated", n.saturated},
          {"fold", n.fold},
          {"out_of_gamut", n.out_of_gamut},
          {"solved_exactly", n.exact},
          {"fold_by_continuity", n.fold_by_continuity},
          {"fold_by_shading", n.fold_by_shading},
          {"fold_unresolved", n.fold_unresolved},
          // Wall time of each step; `inverse` is built once for the whole sequence; `write` is the EXRs
          // and the previews, written side by side. In a sequence a frame's read and invert run while the
          // frame before it is written.
          {"seconds",
           {{"inverse", frame.inverse_seconds},
            {"read", frame.read_seconds},
            {"invert", frame.invert_seconds},
            {"write", frame.write_seconds}}}};
}

// One line per written frame on stdout; a failed frame of a sequence on stderr.
void print_frame(const capture::InvertedFrame& frame, bool sequence, const std::string& out_dir) {
  if (frame.status == FrameStatus::kFailed) {
    if (sequence) std::cerr << fmt::format("perfuse: error: frame {}: {}\n", frame.frame, frame.message);
    return;
  }
  if (frame.status != FrameStatus::kWritten) return;
  const auto& n = frame.counts;
  const double considered = static_cast<double>(std::max<std::int64_t>(1, n.pixels - n.masked));
  std::cout << fmt::format(
      "{} -> {}: {} x {}; of {} skin pixels: fold {:.2f} % (unresolved {:.2f} %), out of gamut {:.2f} %, "
      "dark {:.2f} %, saturated {:.2f} %, invalid {}\n",
      frame.photo, out_dir, frame.width, frame.height, n.pixels - n.masked, 100.0 * n.fold / considered,
      100.0 * n.fold_unresolved / considered, 100.0 * n.out_of_gamut / considered,
      100.0 * n.dark / considered, 100.0 * n.saturated / considered, n.invalid);
}

void run_invert(InvertOptions& options) {
  capture::InvertSequenceOptions& run = options.run;
  run.out_dir = options.out_dir;
  run.resolve_folds = !options.no_fold_continuity;
  if (options.saturation_option && options.saturation_option->count())
    run.saturation_level = options.saturation;
  if (options.previews) run.previews = true;
  if (options.no_previews) run.previews = false;
  run.output = options.output.policy();
  run.progress = [](const std::string& label, std::int64_t total) {
    return std::make_unique<Progress>(label, total);
  };
  run.warn = [](const std::string& warning) { std::cerr << "perfuse: warning: " << warning << "\n"; };
  const bool sequence = has_frame_token(run.photo);
  nlohmann::json report = nlohmann::json::array();
  const capture::InvertSequenceResult result =
      capture::invert_sequence(run, [&](const capture::InvertedFrame& frame, std::size_t, std::size_t) {
        if (!options.json) print_frame(frame, sequence, options.out_dir);
        if (frame.status != FrameStatus::kSkipped) report.push_back(frame_json(frame));
      });
  if (result.nothing_to_do && !options.json) {
    std::cout << "perfuse invert: every frame's outputs exist (--skip-existing): nothing to do\n";
    return;
  }
  if (options.json) std::cout << report.dump(2) << "\n";
  result.throw_if_failed();
}

Run add_invert(CLI::App& app) {
  auto options = std::make_shared<InvertOptions>();
  CLI::App* verb = app.add_subcommand(
      "invert",
      "Chromophore inversion: photo -> melanin, haemoglobin, shading, confidence (docs/science.md §3)");
  verb->add_option("PHOTO", options->run.photo,
                   "Linear camera RGB photo (TIFF, EXR, ...); '####' or '%04d' for a sequence with --frames")
      ->required();
  verb->add_option("--lut", options->run.lut,
                   "Skin LUT EXR from `perfuse lut build` for this camera and light")
      ->required();
  verb->add_option("--out-dir", options->out_dir, "Folder for the maps and previews (made if missing)")
      ->required();
  verb->add_option("--method", options->run.method, "mesh, natural, nearest or bilinear (cotton only)")
      ->capture_default_str();
  verb->add_option("--normalise", options->run.normalise, "spherical or cotton")->capture_default_str();
  verb->add_option("--mask", options->run.mask, "Skin mask (one channel, skin > 0.5), the photo's size");
  verb->add_option("--frames", options->run.frames, "Frames for a PHOTO pattern: 1-150, 1-150x2, 1,3,5-9");
  add_output_flags(verb, options->output, true);
  verb->add_flag("--assume-linear", options->run.assume_linear,
                 "Take 8-bit input as linear (no sRGB decoding)");
  verb->add_option("--camera", options->run.camera,
                   "The photo's camera calibration (checked against the LUT's, which must match)");
  verb->add_option("--light", options->run.light, "The photo's light (checked against the LUT's)");
  verb->add_option("--grid", options->run.grid, "Dense inverse grid nodes per side (0: solve every pixel)")
      ->capture_default_str();
  verb->add_option("--dark", options->run.dark_level,
                   "Brightest channel below this is flagged dark (full scale 1)")
      ->capture_default_str();
  options->saturation_option =
      verb->add_option("--saturation", options->saturation,
                       "A channel at or above this is flagged saturated (default 0.998 for integer photos)");
  verb->add_option("--shading", options->run.shading,
                   "Known shading map (one channel, the photo's size, any scale): picks among a fold's "
                   "solutions where it can");
  verb->add_flag("--no-fold-continuity", options->no_fold_continuity,
                 "At a fold, keep the dominant sheet's answer instead of choosing by continuity with the "
                 "pixels around it");
  verb->add_option("--compression", options->run.compression,
                   "EXR compression of every map, lossless: none, rle, zips, zip, piz (zip:1..9, zips:1..9); "
                   "default per map: none for melanin, haemoglobin, shading, zips for confidence");
  CLI::Option* with_previews =
      verb->add_flag("--previews", options->previews, "PNG previews for every frame of a sequence too");
  verb->add_flag("--no-previews", options->no_previews, "No PNG previews (default for one photo: written)")
      ->excludes(with_previews);
  verb->add_flag("--json", options->json, "Per-frame counts and the time of each step as JSON");
  return [options] { run_invert(*options); };
}

const VerbRegistration registration("invert", 44, add_invert);

}  // namespace

}  // namespace perfuse::cli
