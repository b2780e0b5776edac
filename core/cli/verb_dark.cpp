// perfuse dark fit (FRAMES... --temperatures T,... | --series DARK/dark_series.csv [--camera NAME]) --out
// dark.exr; perfuse dark subtract RAW --dark dark.exr --temperature T --out OUT — the sensor's dark signal
// against temperature (docs/science.md §2.3), subtracted from raw frames before demosaicing. --series reads
// the frame list and temperatures `capture dark` writes.
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "checked_inputs.h"
#include "output_flags.h"
#include "perfuse/base/error.h"
#include "perfuse/base/file_kind.h"
#include "perfuse/base/progress.h"
#include "perfuse/capture/dark_current.h"
#include "perfuse/image/io.h"
#include "verbs.h"

namespace perfuse::cli {

namespace {

struct DarkOptions {
  std::vector<std::string> frames;
  std::string temperatures, out, raw, dark, series, camera;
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

// One camera's frames and temperatures from the dark_series.csv of `capture dark`
// (camera,image,temperature_c,exposure_us,gain; images relative to the CSV's folder).
void read_dark_series(const std::string& path, const std::string& camera, std::vector<std::string>* frames,
                      std::vector<double>* temperatures) {
  std::ifstream in(path);
  if (!in) throw Error(ErrorCode::kFileNotFound, fmt::format("--series {}: no such file", path));
  const std::filesystem::path folder = std::filesystem::path(path).parent_path();
  std::string line;
  std::getline(in, line);
  if (line.rfind("camera,image,temperature_c", 0) != 0) {
    std::vector<std::string> header;
    std::stringstream cells(line);
    for (std::string cell; std::getline(cells, cell, ',');)
      header.push_back(cell);
    check_file_kind(path, csv_kind_of(header), {"dark_series"}, "dark fit --series");
    throw Error(ErrorCode::kFileRead,
                fmt::format("--series {}: expected the header camera,image,temperature_c,... of the "
                            "dark_series.csv `capture dark` writes, got \"{}\"",
                            path, line));
  }
  std::map<std::string, int> per_camera;
  int row = 1;
  while (std::getline(in, line)) {
    ++row;
    if (line.empty()) continue;
    std::vector<std::string> fields;
    std::stringstream cells(line);
    for (std::string cell; std::getline(cells, cell, ',');)
      fields.push_back(cell);
    if (fields.size() < 3)
      throw Error(ErrorCode::kFileRead,
                  fmt::format("--series {}:{}: expected camera,image,temperature_c", path, row));
    ++per_camera[fields[0]];
    if (!camera.empty() && fields[0] != camera) continue;
    char* end = nullptr;
    const double t = std::strtod(fields[2].c_str(), &end);
    if (fields[2].empty() || end != fields[2].c_str() + fields[2].size()) {
      throw Error(
          ErrorCode::kInvalidArgument,
          fmt::format("--series {}:{}: {} has no sensor temperature (the camera reports none): give the "
                      "frames and --temperatures instead",
                      path, row, fields[1]));
    }
    frames->push_back((folder / fields[1]).string());
    temperatures->push_back(t);
  }
  if (camera.empty() && per_camera.size() > 1) {
    std::string names;
    for (const auto& [name, count] : per_camera)
      names += fmt::format("{}{} ({} frames)", names.empty() ? "" : ", ", name, count);
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("--series {} holds {} cameras: {}; choose one with --camera", path,
                            per_camera.size(), names));
  }
  if (frames->empty()) {
    throw Error(ErrorCode::kInvalidArgument,
                camera.empty() ? fmt::format("--series {}: no frames", path)
                               : fmt::format("--series {}: no frames of camera {}", path, camera));
  }
}

void run_dark_fit(const DarkOptions& options) {
  std::vector<std::string> paths = options.frames;
  std::vector<double> temperatures;
  if (!options.series.empty()) {
    if (!options.frames.empty() || !options.temperatures.empty())
      throw Error(ErrorCode::kInvalidArgument, "--series lists the frames and temperatures: give it alone");
    read_dark_series(options.series, options.camera, &paths, &temperatures);
  } else {
    if (paths.empty() || options.temperatures.empty())
      throw Error(ErrorCode::kInvalidArgument,
                  "dark fit: give FRAMES... --temperatures T,... or --series CSV");
    if (!options.camera.empty()) throw Error(ErrorCode::kInvalidArgument, "--camera goes with --series");
    temperatures = parse_temperatures(options.temperatures);
  }
  check_output(options.out, options.output.policy());
  Progress progress("fitting " + options.out, static_cast<std::int64_t>(paths.size()) + 1);
  std::vector<image::Map> frames;
  for (const std::string& frame : paths) {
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
  CLI::App* verb =
      app.add_subcommand("dark", "Dark current against sensor temperature (docs/science.md §2.3)");
  verb->require_subcommand(1);
  auto options = std::make_shared<DarkOptions>();
  CLI::App* fit = verb->add_subcommand("fit", "Per-pixel N = S T + B from lens-cap frames");
  fit->add_option("frames", options->frames, "Lens-cap raw frames (one size); or --series");
  fit->add_option("--temperatures", options->temperatures, "T1,T2,... one per frame");
  fit->add_option("--series", options->series,
                  "The dark_series.csv of `capture dark` (its frames and their sensor temperatures)");
  fit->add_option("--camera", options->camera, "With --series: the camera to fit (when it holds several)");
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
