// perfuse chart sample PHOTO --points ... --chart C --out samples.json [--overlay o.png] [--overwrite] —
// patch observations from a chart photo (docs/science.md §2.1, patch localisation).
#include <fstream>
#include <iostream>
#include <memory>
#include <string>

#include <fmt/format.h>

#include "output_flags.h"
#include "perfuse/base/atomic_file.h"
#include "perfuse/base/error.h"
#include "perfuse/base/progress.h"
#include "perfuse/capture/chart_sampling.h"
#include "perfuse/image/io.h"
#include "verbs.h"

namespace perfuse::cli {

namespace {

struct ChartSampleOptions {
  std::string photo, points, chart = "colorchecker24", out, overlay, wavelengths = "400:700:10";
  capture::ChartSamplingOptions sampling;
  bool json = false;
  OutputFlags output;
};

void run_chart_sample(const ChartSampleOptions& options) {
  std::vector<std::filesystem::path> outputs = {options.out};
  if (!options.overlay.empty()) outputs.push_back(options.overlay);
  check_outputs(outputs, options.output.policy());
  Progress progress("sampling " + options.photo, 3);
  const capture::Chart chart = capture::read_chart(
      options.chart, spectral::WavelengthGrid::parse(options.wavelengths, "--wavelengths"));
  const image::Map photo = image::read_map(options.photo);
  progress.advance();
  capture::ChartSamples samples =
      capture::sample_chart(photo, chart, capture::parse_points(options.points), options.sampling);
  samples.photo = options.photo;
  progress.advance();
  const std::string json = capture::samples_json(samples);
  write_text_atomically(options.out, json);
  if (!options.overlay.empty()) {
    image::WriteOptions write_options;
    write_options.pixel_type = image::PixelType::kUInt8;
    image::write_map(capture::sampling_overlay(photo, chart, samples), options.overlay, write_options);
  }
  progress.advance();
  progress.finish();
  int saturated = 0;
  for (const auto& patch : samples.patches)
    if (patch.saturated_pixels > 0) {
      ++saturated;
      std::cerr << fmt::format("perfuse: warning: patch {} ({}): {} of {} pixels saturated\n",
                               patch.patch + 1, patch.name, patch.saturated_pixels, patch.pixels);
    }
  if (options.json)
    std::cout << json;
  else
    std::cout << fmt::format("{}: {} patches sampled ({} saturated) -> {}\n", options.photo,
                             samples.patches.size(), saturated, options.out);
}

Run add_chart(CLI::App& app) {
  CLI::App* verb = app.add_subcommand("chart", "Colour charts: patch sampling from a photo");
  verb->require_subcommand(1);
  auto options = std::make_shared<ChartSampleOptions>();
  CLI::App* sample = verb->add_subcommand("sample", "Mean RGB of every patch from four corner-patch centres");
  sample->add_option("photo", options->photo, "Chart photo (linear RGB: TIFF, EXR, PNG)")->required();
  sample
      ->add_option("--points", options->points,
                   "x1,y1,...,x4,y4: centres of the top-left, top-right, bottom-right, bottom-left patches")
      ->required();
  sample->add_option("--chart", options->chart, "colorchecker24, or a chart CSV / CGATS file")
      ->capture_default_str();
  sample->add_option("--out", options->out, "Output samples.json")->required();
  sample->add_option("--overlay", options->overlay, "PNG showing where it sampled");
  sample->add_option("--mask-fraction", options->sampling.mask_fraction, "Mask side / patch pitch")
      ->capture_default_str();
  sample->add_option("--saturation", options->sampling.saturation_level, "Saturation level (of full scale)")
      ->capture_default_str();
  sample->add_option("--wavelengths", options->wavelengths, "FIRST:LAST:STEP in nm")->capture_default_str();
  sample->add_flag("--json", options->json, "Print samples.json on stdout too");
  add_output_flags(sample, options->output);
  return [options, sample] {
    if (sample->parsed()) run_chart_sample(*options);
  };
}

const VerbRegistration registration("chart", 61, add_chart);

}  // namespace

}  // namespace perfuse::cli
