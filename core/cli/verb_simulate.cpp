// perfuse simulate chart — a synthetic colour-chart photo (known layout, perspective, uneven light,
// n bits, Eq 3.12 noise) for evaluating a calibration (SPEC §2.1, §2.2).
#include <cmath>
#include <iostream>
#include <memory>
#include <string>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "perfuse/base/error.h"
#include "perfuse/base/progress.h"
#include "perfuse/capture/chart_simulation.h"
#include "perfuse/capture/spectral_calibration.h"
#include "perfuse/image/io.h"
#include "perfuse/spectral/light_spectrum.h"
#include "verbs.h"

namespace perfuse::cli {

namespace {

struct SimulateChartOptions {
  std::string chart = "colorchecker24", camera, light = "A", out, wavelengths = "400:700:10", noise;
  capture::ChartPhotoOptions photo;
  bool json = false;
};

void run_simulate_chart(const SimulateChartOptions& options) {
  Progress progress("simulating " + options.out, 3);
  const spectral::WavelengthGrid grid = spectral::WavelengthGrid::parse(options.wavelengths, "--wavelengths");
  const capture::Chart chart = capture::read_chart(options.chart, grid);
  std::string light_note;
  const spectral::Spectrum light = spectral::light_spectrum(options.light, grid, &light_note);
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
  return [options, chart] {
    if (chart->parsed()) run_simulate_chart(*options);
  };
}

const VerbRegistration registration("simulate", 60, add_simulate);

}  // namespace

}  // namespace perfuse::cli
