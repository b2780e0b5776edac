// perfuse simulate chart — a synthetic colour-chart photo (known layout, perspective, uneven light,
// n bits, Eq 3.12 noise) for evaluating a calibration (docs/science.md §2.1, §2.2).
// perfuse simulate skin — a synthetic cross-polarised skin photo from melanin and haemoglobin maps
// (exact Kubelka–Munk per pixel, docs/science.md §3 run forwards), the ground truth of the inversion.
#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <tuple>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "checked_inputs.h"
#include "output_flags.h"
#include "perfuse/base/atomic_file.h"
#include "perfuse/base/error.h"
#include "perfuse/base/progress.h"
#include "perfuse/capture/chart_simulation.h"
#include "perfuse/capture/skin_photo_simulation.h"
#include "perfuse/capture/spectral_calibration.h"
#include "perfuse/image/io.h"
#include "perfuse/spectral/light_spectrum.h"
#include "perfuse/spectral/skin_presets.h"
#include "verbs.h"

namespace perfuse::cli {

namespace {

struct SimulateChartOptions {
  std::string chart = "colorchecker24", camera, light = "A", out, wavelengths = "400:700:10", noise;
  capture::ChartPhotoOptions photo;
  bool json = false;
  OutputFlags output;
};

void run_simulate_chart(const SimulateChartOptions& options) {
  check_output(options.out, options.output.policy());
  Progress progress("simulating " + options.out, 3);
  const spectral::WavelengthGrid grid = spectral::WavelengthGrid::parse(options.wavelengths, "--wavelengths");
  const capture::Chart chart = capture::read_chart(options.chart, grid);
  std::string light_note;
  const spectral::Spectrum light = spectral::light_spectrum(options.light, grid, &light_note);
  check_json_kind(options.camera, {"camera_calibration"}, "simulate chart --camera");
  const spectral::CameraResponse camera = capture::read_camera(options.camera, grid);
  capture::ChartPhotoOptions photo_options = options.photo;
  if (!options.noise.empty()) {
    // --noise SIGMA_P,SIGMA_T (Eq 3.12)
    const std::size_t comma = options.noise.find(',');
    try {
      photo_options.noise_photon = std::stod(options.noise.substr(0, comma));
      photo_options.noise_thermal =
          comma == std::string::npos ? 0.0 : std::stod(options.noise.substr(comma + 1));
    } catch (const std::exception&) {
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("--noise: expected SIGMA_P,SIGMA_T (Eq 3.12), got '{}'", options.noise));
    }
  }
  progress.advance();
  const capture::ChartPhoto photo =
      capture::simulate_chart_photo(chart, spectral::combined_with_light(camera, light), photo_options);
  progress.advance();
  image::Map out = photo.image;
  out.metadata()["perfuse:Kind"] = image::MetadataValue::from_string("chart_photo");  // base/file_kind.h
  out.metadata()["perfuse:Chart"] = image::MetadataValue::from_string(chart.origin);
  out.metadata()["perfuse:Camera"] = image::MetadataValue::from_string(options.camera);
  out.metadata()["perfuse:Light"] = image::MetadataValue::from_string(options.light);
  image::WriteOptions write_options;
  write_options.pixel_type = image::PixelType::kUInt16;
  image::write_map(out, options.out, write_options);
  progress.advance();
  progress.finish();
  std::string points;
  for (const auto& p : photo.corner_centres)
    points += fmt::format("{}{:.3f},{:.3f}", points.empty() ? "" : ",", p.x, p.y);
  for (const std::string& note : {chart.resampling_note, camera.resampling_note, light_note})
    if (!note.empty()) std::cerr << "perfuse: note: " << note << "\n";
  if (options.json) {
    nlohmann::json summary = {{"out", options.out},
                              {"width", out.width()},
                              {"height", out.height()},
                              {"points", points},
                              {"irradiance", photo.irradiance}};
    if (std::isfinite(photo.snr_db)) summary["snr_db"] = photo.snr_db;
    std::cout << summary.dump(2) << "\n";
  } else {
    std::cout << fmt::format("{}: {} x {} chart photo; corner patch centres (for --points): {}\n",
                             options.out, out.width(), out.height(), points);
  }
}

// SIGMA_P,SIGMA_T (Eq 3.12).
std::pair<double, double> parse_noise(const std::string& text) {
  const std::size_t comma = text.find(',');
  try {
    return {std::stod(text.substr(0, comma)),
            comma == std::string::npos ? 0.0 : std::stod(text.substr(comma + 1))};
  } catch (const std::exception&) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("--noise: expected SIGMA_P,SIGMA_T (Eq 3.12), got '{}'", text));
  }
}

struct SimulateSkinOptions {
  std::string melanin, haemoglobin, shading, camera, light = "D65", out, wavelengths = "400:700:10", noise;
  std::string params = spectral::kVerbDefaultSkinParameters;
  capture::SkinPhotoOptions photo;
  OutputFlags output;
};

void run_simulate_skin(const SimulateSkinOptions& options) {
  check_output(options.out, options.output.policy());
  check_writable_target(options.out);
  Progress progress("simulating " + options.out, 3);
  const spectral::WavelengthGrid grid = spectral::WavelengthGrid::parse(options.wavelengths, "--wavelengths");
  std::string light_note;
  const spectral::Spectrum light = spectral::light_spectrum(options.light, grid, &light_note);
  check_json_kind(options.camera, {"camera_calibration"}, "simulate skin --camera");
  const spectral::CameraResponse camera = capture::read_camera(options.camera, grid);
  const spectral::SkinParameters skin = spectral::skin_parameters_from(options.params, "--params");
  check_not_swapped(options.melanin, options.haemoglobin, "simulate skin");
  const image::Map melanin = read_checked_quantity(options.melanin, "melanin", "simulate skin --melanin");
  const image::Map haemoglobin =
      read_checked_quantity(options.haemoglobin, "haemoglobin", "simulate skin --haemoglobin");
  image::Map shading;
  if (!options.shading.empty())
    shading = read_checked_quantity(options.shading, "shading", "simulate skin --shading");
  capture::SkinPhotoOptions photo_options = options.photo;
  if (!options.noise.empty())
    std::tie(photo_options.noise_photon, photo_options.noise_thermal) = parse_noise(options.noise);
  progress.advance();
  image::Map photo =
      capture::simulate_skin_photo(melanin, haemoglobin, options.shading.empty() ? nullptr : &shading, skin,
                                   spectral::combined_with_light(camera, light), photo_options);
  progress.advance();
  photo.metadata()["perfuse:Camera"] = image::MetadataValue::from_string(options.camera);
  photo.metadata()["perfuse:Light"] = image::MetadataValue::from_string(options.light);
  image::WriteOptions write_options;
  const std::string extension = std::filesystem::path(options.out).extension().string();
  if (extension != ".exr") write_options.pixel_type = image::PixelType::kUInt16;
  image::write_map(photo, options.out, write_options);
  progress.advance();
  progress.finish();
  for (const std::string& note : {camera.resampling_note, light_note})
    if (!note.empty()) std::cerr << "perfuse: note: " << note << "\n";
  std::cout << fmt::format("{}: {} x {} skin photo ({} bits{})\n", options.out, photo.width(), photo.height(),
                           photo_options.bits, options.noise.empty() ? "" : ", with Eq 3.12 noise");
}

Run add_simulate(CLI::App& app) {
  CLI::App* verb = app.add_subcommand("simulate", "Synthetic photos for evaluation and tests");
  verb->require_subcommand(1);
  auto options = std::make_shared<SimulateChartOptions>();
  CLI::App* chart =
      verb->add_subcommand("chart", "A colour-chart photo through camera x light, as 16-bit TIFF");
  chart->add_option("--chart", options->chart, "colorchecker24, or a chart CSV / CGATS file")
      ->capture_default_str();
  chart->add_option("--camera", options->camera, "Camera curves: CSV wavelength_nm,R,G,B or camera.json")
      ->required();
  chart->add_option("--light", options->light, "A, D65, blackbody:T (K) or a CSV file")
      ->capture_default_str();
  chart->add_option("--out", options->out, "Output image (TIFF: 16-bit)")->required();
  chart->add_option("--wavelengths", options->wavelengths, "FIRST:LAST:STEP in nm")->capture_default_str();
  chart->add_option("--bits", options->photo.bits, "Quantisation bits (1-16)")->capture_default_str();
  chart->add_option("--noise", options->noise, "SIGMA_P,SIGMA_T of Eq 3.12 (relative to full scale)");
  chart
      ->add_option("--illumination-falloff", options->photo.illumination_falloff,
                   "Horizontal falloff of the light (0: even)")
      ->capture_default_str();
  chart
      ->add_option("--illumination-falloff-vertical", options->photo.illumination_falloff_vertical,
                   "Vertical falloff of the light")
      ->capture_default_str();
  chart->add_option("--perspective", options->photo.perspective, "Left edge shortening (0: frontal)")
      ->capture_default_str();
  chart->add_option("--pitch", options->photo.patch_pitch_px, "Patch pitch in pixels")->capture_default_str();
  chart->add_option("--exposure", options->photo.exposure, "Brightest channel of the brightest patch")
      ->capture_default_str();
  chart->add_option("--seed", options->photo.seed, "Noise seed")->capture_default_str();
  chart->add_flag("--bayer", options->photo.bayer, "Noise on an RGGB mosaic, then demosaiced");
  chart->add_flag("--json", options->json, "Machine-readable summary (points, irradiance)");
  add_output_flags(chart, options->output);

  auto skin = std::make_shared<SimulateSkinOptions>();
  CLI::App* s = verb->add_subcommand(
      "skin",
      "A cross-polarised skin photo from melanin and haemoglobin maps (exact Kubelka-Munk per pixel)");
  s->add_option("--melanin", skin->melanin, "Melanin volume fraction map")->required();
  s->add_option("--haemoglobin", skin->haemoglobin, "Blood volume fraction map")->required();
  s->add_option("--shading", skin->shading, "Shading factor map (irradiance x geometry; default 1)");
  s->add_option("--camera", skin->camera, "Camera curves: CSV wavelength_nm,R,G,B or camera.json")
      ->required();
  s->add_option("--light", skin->light, "A, D65, blackbody:T (K) or a CSV file")->capture_default_str();
  s->add_option("--params", skin->params, "Skin structural parameters: thesis, default or a JSON file")
      ->capture_default_str();
  s->add_option("--wavelengths", skin->wavelengths, "FIRST:LAST:STEP in nm")->capture_default_str();
  s->add_option("--exposure", skin->photo.exposure, "G of a white diffuser at shading 1, of full scale")
      ->capture_default_str();
  s->add_option("--bits", skin->photo.bits, "Quantisation bits (1-16)")->capture_default_str();
  s->add_option("--noise", skin->noise, "SIGMA_P,SIGMA_T of Eq 3.12 (relative to full scale)");
  s->add_option("--seed", skin->photo.seed, "Noise seed")->capture_default_str();
  s->add_option("--out", skin->out, "Output image (TIFF/PNG: 16-bit integer; EXR: float)")->required();
  add_output_flags(s, skin->output);
  return [options, chart, skin, s] {
    if (chart->parsed()) run_simulate_chart(*options);
    if (s->parsed()) run_simulate_skin(*skin);
  };
}

const VerbRegistration registration("simulate", 60, add_simulate);

}  // namespace

}  // namespace perfuse::cli
