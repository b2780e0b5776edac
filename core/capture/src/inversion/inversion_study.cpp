// The thesis' §3.4.2 and §3.5 experiments on a skin table (perfuse/capture/inversion_study.h).
#include "perfuse/capture/inversion_study.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "perfuse/base/atomic_file.h"
#include "perfuse/base/error.h"
#include "perfuse/capture/inversion_plots.h"
#include "perfuse/capture/spectral_calibration.h"
#include "perfuse/image/image_kind.h"
#include "perfuse/image/io.h"
#include "perfuse/spectral/light_spectrum.h"
#include "perfuse/spectral/skin_lut.h"
#include "perfuse/spectral/skin_presets.h"

namespace perfuse::capture {

namespace {

namespace fs = std::filesystem;

std::string lut_metadata(const image::Map& lut, const char* key, const std::string& path) {
  const auto it = lut.metadata().find(key);
  if (it == lut.metadata().end())
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{}: no {} metadata (not from `perfuse lut build`)", path, key));
  return it->second.to_string();
}

// "eumelanin_share=0.7 oxygen_saturation=0.75 ..." (SkinParameters::to_string) over the thesis values.
spectral::SkinParameters parse_skin_parameters(const std::string& text, const std::string& path) {
  spectral::SkinParameters skin = spectral::SkinParameters::thesis();
  std::istringstream words(text);
  std::string word;
  while (words >> word) {
    const auto equals = word.find('=');
    if (equals == std::string::npos) continue;
    const std::string key = word.substr(0, equals);
    const double value = std::stod(word.substr(equals + 1));
    if (key == "eumelanin_share")
      skin.eumelanin_share = value;
    else if (key == "oxygen_saturation")
      skin.oxygen_saturation = value;
    else if (key == "epidermis_thickness_mm")
      skin.epidermis_thickness_mm = value;
    else if (key == "refractive_index")
      skin.refractive_index = value;
    else if (key == "anisotropy")
      skin.anisotropy = value;
    else if (key == "dermis_scattering_scale")
      skin.dermis_scattering_scale = value;
    else if (key == "km_scattering_factor")
      skin.km_scattering_factor = value;
    else
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("{}: unknown skin parameter '{}' in perfuse:SkinParameters", path, key));
  }
  skin.validate();
  return skin;
}

void write_png(const image::Map& rgb, const std::filesystem::path& path) {
  image::WriteOptions options;
  options.pixel_type = image::PixelType::kUInt8;
  image::write_map(rgb, path, options);
}

std::vector<CameraEffect> inversion_effects() {
  std::vector<CameraEffect> effects;
  effects.push_back({"ideal"});
  effects.push_back({"bits16", 16});
  effects.push_back({"bits8", 8});
  for (int q = 50; q <= 100; q += 10) {
    CameraEffect e{fmt::format("jpeg{}", q)};
    e.jpeg_quality = q;
    effects.push_back(e);
  }
  for (int d : {-10, -5, 5, 10}) {
    CameraEffect e{fmt::format("gamma{:+.2f}", d / 100.0)};
    e.gamma = true, e.gamma_delta = d / 100.0;
    effects.push_back(e);
  }
  for (int k = 0; k < 8; ++k) {  // thesis §3.5.4: σp 0 … 0.01 in 8 steps, σt = 0.0003
    CameraEffect e{fmt::format("noise{:.4f}", 0.01 * k / 7)};
    e.noise_photon = 0.01 * k / 7, e.noise_thermal = 0.0003, e.bits = 16;
    effects.push_back(e);
  }
  return effects;
}

// The normalisation × method pairs of the thesis' §3.4.2 comparison (bilinear works in cotton space only).
struct Combination {
  Normalisation normalisation;
  InversionMethod method;
};

std::vector<Combination> inversion_combinations() {
  std::vector<Combination> combinations;
  for (auto n : {Normalisation::kSpherical, Normalisation::kCotton})
    for (auto m : {InversionMethod::kMesh, InversionMethod::kNatural, InversionMethod::kNearest,
                   InversionMethod::kBilinear})
      if (m != InversionMethod::kBilinear || n == Normalisation::kCotton) combinations.push_back({n, m});
  return combinations;
}

}  // namespace

std::vector<std::filesystem::path> inversion_study_outputs(const std::filesystem::path& out_dir) {
  std::vector<std::filesystem::path> outputs = {out_dir / "inversion_summary.csv",
                                                out_dir / "haemoglobin_errors.png"};
  for (const Combination& c : inversion_combinations()) {
    outputs.push_back(out_dir / fmt::format("errors_{}_{}.png", normalisation_name(c.normalisation),
                                            inversion_method_name(c.method)));
    if (c.method == InversionMethod::kMesh)
      outputs.push_back(out_dir / fmt::format("metamerism_{}.png", normalisation_name(c.normalisation)));
  }
  const std::vector<CameraEffect> effects = inversion_effects();
  for (const CameraEffect& effect : effects)
    if (effect.jpeg_quality > 0) outputs.push_back(out_dir / fmt::format("skin_{}.jpg", effect.name));
  for (std::size_t row = 0; row * 6 < effects.size(); ++row)
    outputs.push_back(out_dir / fmt::format("camera_effects_{}.png", row + 1));
  return outputs;
}

namespace {

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// What the study needs from the table: the table, its model, skin parameters and camera × light.
struct StudyInputs {
  image::Map lut;
  spectral::SkinLutAxes axes;
  spectral::SkinModel model;
  spectral::SkinParameters skin;
  spectral::CameraResponse filters;
};

StudyInputs study_inputs(const InversionStudyOptions& options) {
  image::Map lut = image::read_map(options.lut);
  const spectral::SkinLutAxes axes = spectral::skin_lut_axes(lut, options.lut);
  const std::string model_text = lut_metadata(lut, "perfuse:Model", options.lut);
  const spectral::SkinModel model = spectral::parse_skin_model(model_text.substr(0, 2));
  const spectral::SkinParameters skin =
      parse_skin_parameters(lut_metadata(lut, "perfuse:SkinParameters", options.lut), options.lut);
  std::string wavelengths = lut_metadata(lut, "perfuse:Wavelengths", options.lut);
  wavelengths = wavelengths.substr(0, wavelengths.find(' '));
  const spectral::WavelengthGrid grid =
      spectral::WavelengthGrid::parse(wavelengths, options.lut + ": perfuse:Wavelengths");
  const std::string camera_path =
      options.camera.empty() ? lut_metadata(lut, "perfuse:Camera", options.lut) : options.camera;
  const std::string light_name =
      options.light.empty() ? lut_metadata(lut, "perfuse:Light", options.lut) : options.light;
  // `lut build` records a calibrated camera.json's light as "none (in the calibrated camera curves)":
  // its curves hold the light already, so it is flat here too.
  const bool flat = light_name.rfind("none", 0) == 0;
  spectral::CameraResponse filters = spectral::combined_with_light(
      read_camera(camera_path, grid),
      flat ? spectral::Spectrum(grid, 1.0) : spectral::light_spectrum(light_name, grid));
  return {std::move(lut), axes, model, skin, std::move(filters)};
}

// A row of the study, its errors without their per-pixel maps.
InversionStudyRow study_row(std::string experiment, Normalisation n, InversionMethod m, std::string condition,
                            const InversionErrors& e, double seconds) {
  return {std::move(experiment),
          n,
          m,
          std::move(condition),
          InversionErrors{{},
                          {},
                          e.melanin_median,
                          e.melanin_p95,
                          e.haemoglobin_median,
                          e.haemoglobin_p95,
                          e.flagged_fraction},
          seconds};
}

// thesis §3.4.2: every normalisation × method on the ideal photo, with heatmaps and metamerism pictures.
void methods_experiment(const InversionStudyOptions& options, const image::Map& lut,
                        const SupersampledSkinImage& truth, const image::Map& photo, Progress* progress,
                        InversionStudy& study) {
  std::vector<image::Map> haemoglobin_panels;
  for (const Combination& c : inversion_combinations()) {
    const auto start = std::chrono::steady_clock::now();
    InverseOptions inverse_options;
    inverse_options.method = c.method;
    inverse_options.grid_resolution = options.grid;
    const SkinInverse inverse(NormalisedSkinTable(lut, c.normalisation, options.lut), inverse_options);
    const InversionMaps maps = invert_photo(photo, inverse, nullptr, {});
    const double seconds = seconds_since(start);
    const InversionErrors e = inversion_errors(maps, truth.melanin, truth.haemoglobin);
    study.rows.push_back(study_row("methods", c.normalisation, c.method, "ideal", e, seconds));
    const std::string name =
        fmt::format("{} {}", normalisation_name(c.normalisation), inversion_method_name(c.method));
    write_png(side_by_side({error_heatmap(e.melanin, options.heatmap_top, "MELANIN " + name),
                            error_heatmap(e.haemoglobin, options.heatmap_top, "HAEMOGLOBIN " + name)}),
              options.out_dir / fmt::format("errors_{}_{}.png", normalisation_name(c.normalisation),
                                            inversion_method_name(c.method)));
    haemoglobin_panels.push_back(error_heatmap(e.haemoglobin, options.heatmap_top, name));
    if (c.method == InversionMethod::kMesh)
      write_png(metamerism_picture(inverse),
                options.out_dir / fmt::format("metamerism_{}.png", normalisation_name(c.normalisation)));
    if (progress) progress->advance();
  }
  write_png(side_by_side(haemoglobin_panels), options.out_dir / "haemoglobin_errors.png");
}

// The dense inverse grid's resolution: errors against the truth per resolution (0: every pixel exact),
// with the build and lookup time, for mesh and natural neighbour in spherical space.
void grid_experiment(const InversionStudyOptions& options, const image::Map& lut,
                     const SupersampledSkinImage& truth, const image::Map& photo, InversionStudy& study) {
  for (auto method : {InversionMethod::kMesh, InversionMethod::kNatural})
    for (int resolution : {0, 256, 512, 1024, 2048}) {
      const auto start = std::chrono::steady_clock::now();
      const SkinInverse inverse(NormalisedSkinTable(lut, Normalisation::kSpherical, options.lut),
                                InverseOptions{method, resolution});
      const InversionMaps maps = invert_photo(photo, inverse, nullptr, {});
      const double seconds = seconds_since(start);
      study.rows.push_back(study_row("grid", Normalisation::kSpherical, method,
                                     fmt::format("grid{}", resolution),
                                     inversion_errors(maps, truth.melanin, truth.haemoglobin), seconds));
    }
}

// thesis §3.5: camera effects on the same image, through the chosen normalisation and method.
void camera_experiment(const InversionStudyOptions& options, const image::Map& lut,
                       const SupersampledSkinImage& truth, Progress* progress, InversionStudy& study) {
  InverseOptions inverse_options;
  inverse_options.method = parse_inversion_method(options.method);
  inverse_options.grid_resolution = options.grid;
  const Normalisation normalisation = parse_normalisation(options.normalise);
  const SkinInverse inverse(NormalisedSkinTable(lut, normalisation, options.lut), inverse_options);
  double brightest = 0;
  for (std::size_t i = 0; i < truth.photo.pixel_count() * truth.photo.channels(); ++i)
    brightest = std::max<double>(brightest, truth.photo.data()[i]);
  const double exposure = 0.9 / std::max(brightest, 1e-12);
  std::vector<image::Map> effect_panels;
  for (const CameraEffect& effect : inversion_effects()) {
    const auto start = std::chrono::steady_clock::now();
    const image::Map seen = apply_camera_effect(
        truth.photo, effect, exposure, (options.out_dir / fmt::format("skin_{}.jpg", effect.name)).string());
    const InversionMaps maps = invert_photo(seen, inverse, nullptr, {});
    const double seconds = seconds_since(start);
    const InversionErrors e = inversion_errors(maps, truth.melanin, truth.haemoglobin);
    study.rows.push_back(study_row("camera", normalisation, inverse_options.method, effect.name, e, seconds));
    study.camera_effects.emplace_back(effect.name, study.rows.back().errors);
    effect_panels.push_back(error_heatmap(e.haemoglobin, options.heatmap_top_camera, effect.name));
    if (progress) progress->advance();
  }
  // Rows of six panels.
  for (std::size_t row = 0; row * 6 < effect_panels.size(); ++row) {
    std::vector<image::Map> panels(effect_panels.begin() + row * 6,
                                   effect_panels.begin() + std::min(effect_panels.size(), row * 6 + 6));
    write_png(side_by_side(panels), options.out_dir / fmt::format("camera_effects_{}.png", row + 1));
  }
}

std::string study_csv(const std::vector<InversionStudyRow>& rows) {
  std::string csv =
      "experiment,normalisation,method,condition,melanin_median,melanin_p95,haemoglobin_median,"
      "haemoglobin_p95,flagged_fraction,seconds\n";
  for (const InversionStudyRow& row : rows) {
    const InversionErrors& e = row.errors;
    csv += fmt::format("{},{},{},{},{:.6f},{:.6f},{:.6f},{:.6f},{:.6f},{:.2f}\n", row.experiment,
                       normalisation_name(row.normalisation), inversion_method_name(row.method),
                       row.condition, e.melanin_median, e.melanin_p95, e.haemoglobin_median,
                       e.haemoglobin_p95, e.flagged_fraction, row.seconds);
  }
  return csv;
}

}  // namespace

InversionStudy evaluate_inversion_study(const InversionStudyOptions& options) {
  const StudyInputs inputs = study_inputs(options);
  const auto progress = options.progress
                            ? options.progress("evaluating inversion with " + options.lut,
                                               static_cast<std::int64_t>(3 + inversion_combinations().size() +
                                                                         inversion_effects().size()))
                            : nullptr;
  // thesis §3.4.2: the supersampled synthetic image, at half exposure (the normalisation must remove it).
  const SupersampledSkinImage truth =
      supersampled_skin_image(inputs.axes, inputs.model, inputs.skin, inputs.filters, options.supersample);
  image::Map photo = truth.photo;
  for (std::size_t i = 0; i < photo.pixel_count() * photo.channels(); ++i)
    photo.data()[i] *= 0.5f;
  if (progress) progress->advance();
  InversionStudy study;
  methods_experiment(options, inputs.lut, truth, photo, progress.get(), study);
  grid_experiment(options, inputs.lut, truth, photo, study);
  if (progress) progress->advance();
  camera_experiment(options, inputs.lut, truth, progress.get(), study);
  if (progress) progress->advance(), progress->finish();
  study.csv = study_csv(study.rows);
  write_text_atomically(options.out_dir / "inversion_summary.csv", study.csv);
  return study;
}

// ---- The fold study ------------------------------------------------------------------------------------

namespace {

const char* const kChoices[] = {"dominant", "continuity", "shading"};
const char* const kTruths[] = {"smooth", "marks"};

// A relative-error map in false colour (0 → `top`, linear) with its key.
image::Map error_picture(const image::Map& error, double top, const std::string& label) {
  const ColourKey key{viridis,
                      {{0.0, "0"}, {0.5, fmt::format("{:.3g}", top / 2)}, {1.0, fmt::format("{:.3g}", top)}},
                      label,
                      {}};
  return with_key(false_colour(error, 0, 0.0, top, false), key);
}

// The table the study inverts through: the given one, or one built with `lut build`'s defaults (256²,
// melanin 0.001–0.5, blood 0.001–0.1).
image::Map fold_study_table(const FoldStudyOptions& options) {
  if (!options.lut.empty()) {
    image::check_image_kind(options.lut, {"skin_table"}, "evaluate folds --lut");
    return image::read_map(options.lut);
  }
  spectral::SkinLutOptions lut_options;
  lut_options.grid = options.grid;
  return spectral::skin_lut(spectral::skin_reflectance_table(options.skin, lut_options), options.filters,
                            options.camera, options.light);
}

// One truth (smooth or with marks) inverted with each fold choice; its heatmaps written.
void fold_study_truth(const FoldStudyOptions& options, const SkinInverse& inverse, int t, Progress* progress,
                      FoldStudy& study) {
  const bool marks = t == 1;
  const FoldTruth truth =
      fold_truth_maps(options.width, options.height, options.melanin_range, options.haemoglobin_range, marks);
  const image::Map photo = simulate_skin_photo(truth.melanin, truth.haemoglobin, &truth.shading, options.skin,
                                               options.filters, options.photo);
  if (progress) progress->advance();
  std::vector<image::Map> pictures[2];
  for (int c = 0; c < 3; ++c) {
    InversionOptions invert;
    invert.resolve_folds = c >= 1;
    if (c == 2) invert.shading = &truth.shading, invert.shading_source = "the truth's shading";
    const auto start = std::chrono::steady_clock::now();
    const InversionMaps maps = invert_photo(photo, inverse, nullptr, invert);
    const double seconds = seconds_since(start);
    AllPixelErrors e =
        all_pixel_errors(maps, truth.melanin, truth.haemoglobin, marks ? &truth.marks : nullptr);
    const double pixels = static_cast<double>(maps.counts.pixels);
    if (c <= 1) {
      const char* when = c == 0 ? "before: dominant sheet" : "after: continuity";
      pictures[0].push_back(
          error_picture(e.melanin, options.heatmap_top, fmt::format("melanin relative error, {}", when)));
      pictures[1].push_back(error_picture(e.haemoglobin, options.heatmap_top,
                                          fmt::format("haemoglobin relative error, {}", when)));
    }
    e.melanin = image::Map(), e.haemoglobin = image::Map();
    study.rows.push_back({kTruths[t], kChoices[c], maps.counts.fold / pixels,
                          maps.counts.fold_unresolved / pixels, std::move(e), seconds});
    if (progress) progress->advance();
  }
  write_png(side_by_side(pictures[0]),
            options.out_dir / fmt::format("fold_errors_{}_melanin.png", kTruths[t]));
  write_png(side_by_side(pictures[1]),
            options.out_dir / fmt::format("fold_errors_{}_haemoglobin.png", kTruths[t]));
}

std::string fold_study_csv(const std::vector<FoldStudyRow>& rows) {
  std::string csv =
      "truth,choice,fold_fraction,unresolved_fraction,melanin_median,melanin_p95,haemoglobin_median,"
      "haemoglobin_p95,marks_melanin_median,marks_melanin_p95,invert_seconds\n";
  for (const FoldStudyRow& row : rows) {
    const AllPixelErrors& e = row.errors;
    csv += fmt::format("{},{},{:.5f},{:.5f},{:.6f},{:.6f},{:.6f},{:.6f},{:.6f},{:.6f},{:.3f}\n", row.truth,
                       row.choice, row.fold_fraction, row.unresolved_fraction, e.melanin_median,
                       e.melanin_p95, e.haemoglobin_median, e.haemoglobin_p95, e.region_melanin_median,
                       e.region_melanin_p95, row.invert_seconds);
  }
  return csv;
}

}  // namespace

std::vector<fs::path> fold_study_outputs(const fs::path& out_dir) {
  std::vector<fs::path> outputs = {out_dir / "folds_summary.csv"};
  for (const char* truth : kTruths)
    for (const char* chromophore : {"melanin", "haemoglobin"})
      outputs.push_back(out_dir / fmt::format("fold_errors_{}_{}.png", truth, chromophore));
  return outputs;
}

FoldStudy fold_study(const FoldStudyOptions& options) {
  const auto progress = options.progress ? options.progress("fold study", 9) : nullptr;
  const image::Map lut = fold_study_table(options);
  FoldStudy study;
  study.lut_name = options.lut.empty() ? "the 256² table of `lut build`'s defaults" : options.lut;
  const SkinInverse inverse(NormalisedSkinTable(lut, Normalisation::kSpherical, study.lut_name),
                            InverseOptions{});
  if (progress) progress->advance();
  for (int t = 0; t < 2; ++t)
    fold_study_truth(options, inverse, t, progress.get(), study);
  study.csv = fold_study_csv(study.rows);
  write_text_atomically(options.out_dir / "folds_summary.csv", study.csv);
  if (progress) progress->finish();
  return study;
}

}  // namespace perfuse::capture
