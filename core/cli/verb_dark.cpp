// perfuse dark fit FRAMES... --temperatures T... --out dark.exr; perfuse dark subtract RAW --dark dark.exr
// --temperature T --out OUT — the sensor's dark signal against temperature (SPEC §2.3), subtracted from
// raw frames before demosaicing.
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "checked_inputs.h"
#include "output_flags.h"
#include "perfuse/base/error.h"
#include "perfuse/base/progress.h"
#include "perfuse/capture/dark_current.h"
#include "perfuse/image/io.h"
#include "verbs.h"

namespace perfuse::cli {

namespace {

struct DarkOptions {
  std::vector<std::string> frames;
  std::string temperatures, out, raw, dark;
  double temperature = 0;
  OutputFlags output;
};

std::vector<double> parse_temperatures(const std::string& text) {
  std::vector<double> values;
  std::stringstream stream(text);
  std::string item;
  while (std::getline(stream, item, ',')) {
    char* end = nullptr;
    const double value = std::strtod(item.c_str(), &end);
    if (item.empty() || end != item.c_str() + item.size())
      throw Error(ErrorCode::kInvalidArgument, fmt::format("--temperatures: '{}' is not a number", item));
    values.push_back(value);
  }
  return values;
}

void run_dark_fit(const DarkOptions& options) {
  const std::vector<double> temperatures = parse_temperatures(options.temperatures);
  check_output(options.out, options.output.policy());
  Progress progress("fitting " + options.out, static_cast<std::int64_t>(options.frames.size()) + 1);
  std::vector<image::Map> frames;
  for (const std::string& frame : options.frames) {
    frames.push_back(image::read_map(frame));
    progress.advance();
  }
  image::Map dark = capture::fit_dark_current(frames, temperatures);
  dark.metadata()["perfuse:Kind"] = image::MetadataValue::from_string("dark_model");  // base/file_kind.h
  image::WriteOptions write_options;
  write_options.pixel_type = image::PixelType::kFloat;
  image::write_map(dark, options.out, write_options);
  progress.advance();
  progress.finish();
  std::cout << fmt::format("{}: dark model from {} frames ({} x {})\n", options.out, frames.size(),
                           dark.width(), dark.height());
}

void run_dark_subtract(const DarkOptions& options) {
  check_output(options.out, options.output.policy());
  Progress progress("subtracting dark from " + options.raw, 2);
  const image::Map raw = image::read_map(options.raw);
  check_image_kind(options.dark, {"dark_model"}, "dark subtract --dark");
  const image::Map dark = image::read_map(options.dark);
  progress.advance();
  image::write_map(capture::subtract_dark_current(raw, dark, options.temperature), options.out);
  progress.advance();
  progress.finish();
}

Run add_dark(CLI::App& app) {
  CLI::App* verb = app.add_subcommand("dark", "Dark current against sensor temperature (SPEC 2.3)");
  verb->require_subcommand(1);
  auto options = std::make_shared<DarkOptions>();
  CLI::App* fit = verb->add_subcommand("fit", "Per-pixel N = S T + B from lens-cap frames");
  fit->add_option("frames", options->frames, "Lens-cap raw frames (one size)")->required();
  fit->add_option("--temperatures", options->temperatures, "T1,T2,... one per frame")->required();
  fit->add_option("--out", options->out, "Dark model (EXR: NAME.scale, NAME.bias)")->required();
  add_output_flags(fit, options->output);
  CLI::App* subtract = verb->add_subcommand("subtract", "RAW - (S T + B), before demosaicing");
  subtract->add_option("raw", options->raw, "Raw frame")->required();
  subtract->add_option("--dark", options->dark, "Dark model from 'perfuse dark fit'")->required();
  subtract->add_option("--temperature", options->temperature, "Sensor temperature of the frame")->required();
  subtract->add_option("--out", options->out, "Output frame")->required();
  add_output_flags(subtract, options->output);
  return [options, fit, subtract] {
    if (fit->parsed()) run_dark_fit(*options);
    if (subtract->parsed()) run_dark_subtract(*options);
  };
}

const VerbRegistration registration("dark", 63, add_dark);

}  // namespace

}  // namespace perfuse::cli
