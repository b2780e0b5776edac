// perfuse geo fit — per-texel β (haemoglobin per unit divergence) from frame sequences.
// The family's overview: verb_geo.cpp.
#include <iostream>

#include "geo_verbs.h"
#include "perfuse/base/frame_list.h"
#include "perfuse/geometry/divergence_fit.h"

namespace perfuse::cli {

namespace {

// An input sequence: a path with one frame token (perfuse/base/sequence.h).
FramePattern input_sequence(const std::string& path, const char* option) {
  FramePattern pattern = parse_frame_pattern(path, option);
  if (!pattern.has_frame()) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{} \"{}\" must hold a frame token such as %04d, #### or $F4", option, path));
  }
  return pattern;
}

struct FitOptions {
  std::string divergence, haemoglobin, frames, out, pcc, errors, channel = "divergence";
  bool json = false;
  OutputFlags output;
};

// The fit's summary as JSON (--json).
void print_fit(const FitOptions& options, const std::vector<int>& frames, const image::Map& beta,
               const geo::DivergenceFit& fit) {
  nlohmann::json out = {{"out", options.out},
                        {"frames", frames.size()},
                        {"width", beta.width()},
                        {"height", beta.height()},
                        {"fitted_texels", fit.fitted_texels},
                        {"beta", summary(map_values(fit.beta, 0))},
                        {"pearson", summary(map_values(fit.pearson, 0))},
                        {"frame_rms_error", fit.frame_rms_error},
                        {"frame_rms_change", fit.frame_rms_change}};
  std::cout << out.dump(2) << "\n";
}

void run_fit(const FitOptions& options) {
  require_float_image(options.out, "--out");
  if (!options.pcc.empty()) require_float_image(options.pcc, "--pcc");
  const FramePattern divergence = input_sequence(options.divergence, "--divergence");
  const FramePattern haemoglobin = input_sequence(options.haemoglobin, "--haemoglobin");
  std::vector<std::filesystem::path> outputs = {options.out};
  for (const std::string& optional : {options.pcc, options.errors})
    if (!optional.empty()) outputs.push_back(optional);
  check_outputs(outputs, options.output.policy());
  const std::vector<int> frames = parse_frame_list(options.frames, {"--frames", true});
  if (frames.size() < 2) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("--frames \"{}\": the fit needs at least 2 frames", options.frames));
  }
  // Streaming: frames are read one at a time (a sequence of 2048² maps does not fit in memory), and read
  // again for the per-frame reconstruction error when it is asked for.
  const bool errors_wanted = !options.errors.empty() || options.json;
  Progress progress("fitting " + options.out, std::int64_t(frames.size()) * (errors_wanted ? 2 : 1) + 1);
  auto read_frame = [&](int frame) {
    return std::pair{read_checked_quantity(divergence.path(frame), options.channel, "geo fit --divergence"),
                     read_checked_quantity(haemoglobin.path(frame), "haemoglobin", "geo fit --haemoglobin")};
  };
  geo::DivergenceFitAccumulator accumulator;
  std::string unit;
  for (int frame : frames) {
    const auto [x, y] = read_frame(frame);
    if (unit.empty()) unit = y.unit();
    accumulator.add(x, y);
    progress.advance();
  }
  geo::DivergenceFit fit = accumulator.finish();
  if (errors_wanted) {
    for (int frame : frames) {
      const auto [x, y] = read_frame(frame);
      const auto [error, change] = accumulator.frame_rms_error(fit, x, y);
      fit.frame_rms_error.push_back(error);
      fit.frame_rms_change.push_back(change);
      progress.advance();
    }
  }
  image::Map beta = fit.beta;
  beta.set_unit(unit);
  image::write_map(beta, options.out);
  if (!options.pcc.empty()) image::write_map(fit.pearson, options.pcc);
  if (!options.errors.empty()) {
    std::vector<double> frame_numbers(frames.begin(), frames.end());
    write_csv(options.errors, {"frame", "rms_error", "rms_change"},
              {frame_numbers, fit.frame_rms_error, fit.frame_rms_change});
  }
  progress.advance();
  progress.finish();
  if (options.json) print_fit(options, frames, beta, fit);
}

}  // namespace

// `geo fit`: its options.
Run add_geo_fit(CLI::App* geo_verb) {
  auto fit = std::make_shared<FitOptions>();
  CLI::App* f =
      geo_verb->add_subcommand("fit", "Per-texel β (haemoglobin per unit divergence) from frame sequences");
  f->add_option("--divergence", fit->divergence, "Divergence maps, a pattern such as 'div.%04d.exr'")
      ->required();
  f->add_option("--haemoglobin", fit->haemoglobin, "Haemoglobin maps, a pattern such as 'H.%04d.exr'")
      ->required();
  f->add_option("--frames", fit->frames,
                "Frames: N, A-B, A-BxSTEP (or A-B:STEP), comma-separated; the first is the reference")
      ->required();
  f->add_option(
      "--channel", fit->channel,
      "Predictor channel of multi-channel maps (divergence; gaussian or mean to fit curvature instead)");
  f->add_option("--out", fit->out, "β map to write")->required();
  f->add_option("--pcc", fit->pcc, "Per-texel Pearson correlation map to write");
  f->add_option("--errors", fit->errors, "Per-frame reconstruction error CSV to write");
  f->add_flag("--json", fit->json, "Machine-readable summary on stdout");
  add_output_flags(f, fit->output);
  return [f, fit] {
    if (f->parsed()) run_fit(*fit);
  };
}

}  // namespace perfuse::cli
