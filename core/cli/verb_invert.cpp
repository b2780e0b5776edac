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
#include <algorithm>
#include <array>
#include <cctype>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <future>
#include <iostream>
#include <iterator>
#include <memory>
#include <optional>
#include <string>
#include <tuple>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "checked_inputs.h"
#include "output_flags.h"
#include "perfuse/base/atomic_file.h"
#include "perfuse/base/error.h"
#include "perfuse/base/frame_list.h"
#include "perfuse/base/parallel.h"
#include "perfuse/base/progress.h"
#include "perfuse/base/quantile.h"
#include "perfuse/base/sequence.h"
#include "perfuse/base/text.h"
#include "perfuse/capture/inversion_outputs.h"
#include "perfuse/capture/inversion_plots.h"
#include "perfuse/capture/skin_inversion.h"
#include "perfuse/capture/spectral_calibration.h"
#include "perfuse/image/io.h"
#include "verbs.h"

namespace perfuse::cli {

namespace {

namespace fs = std::filesystem;

struct InvertOptions {
  std::string photo, lut, method = "mesh", normalise = "spherical", mask, out_dir, frames, camera, light;
  std::string shading, compression;
  bool assume_linear = false, previews = false, no_previews = false, json = false, no_fold_continuity = false;
  OutputFlags output;
  int grid = 1024;
  double dark = 0.002;
  CLI::Option* saturation_option = nullptr;
  double saturation = 0.998;
};

// Whether two descriptions of a camera or light name the same one: equal text (built-in lights compare
// case-insensitively), one file by path, two files with the same contents, or (cameras) two files with
// the same curves up to scale.
bool same_source(const std::string& a, const std::string& b, bool camera) {
  if (a == b || lowercase(a) == lowercase(b)) return true;
  std::error_code ec;
  if (fs::is_regular_file(a, ec) && fs::is_regular_file(b, ec)) {
    if (fs::equivalent(a, b, ec)) return true;
    {
      std::ifstream fa(a, std::ios::binary), fb(b, std::ios::binary);
      if (std::equal(std::istreambuf_iterator<char>(fa), {}, std::istreambuf_iterator<char>(fb), {}))
        return true;
    }
    if (camera) {
      // The same curves in two files (camera.json and its CSV export): equal to 1e-6 of each one's peak.
      try {
        const spectral::WavelengthGrid grid;
        const auto ca = capture::read_camera(a, grid), cb = capture::read_camera(b, grid);
        for (int c = 0; c < 3; ++c) {
          const double pa = ca.curves[c].max_value(), pb = cb.curves[c].max_value();
          for (int k = 0; k < grid.size(); ++k)
            if (std::abs(ca.curves[c][k] / pa - cb.curves[c][k] / pb) > 1e-6) return false;
        }
        return true;
      } catch (const Error&) {
        return false;
      }
    }
  }
  return false;
}

void check_calibration(const std::string& what, const std::string& photo_value, const std::string& origin,
                       const std::string& lut_value, const std::string& lut_path) {
  if (photo_value.empty()) return;
  if (lut_value.empty()) {
    std::cerr << fmt::format("perfuse: warning: {} records no {}: cannot check it against {} ({})\n",
                             lut_path, what, photo_value, origin);
    return;
  }
  if (!same_source(photo_value, lut_value, what == "camera")) {
    throw Error(
        ErrorCode::kInvalidArgument,
        fmt::format("{}: built for {} {} but the photo's calibration ({}) is {} {}: rebuild the LUT with "
                    "`perfuse lut build` for this calibration",
                    lut_path, what, lut_value, origin, what, photo_value));
  }
}

// sRGB decoding (IEC 61966-2-1), for 8-bit photos that are gamma-encoded.
void decode_srgb(image::Map& photo) {
  float* v = photo.data();
  for (std::size_t i = 0, n = photo.pixel_count() * photo.channels(); i < n; ++i)
    v[i] = v[i] <= 0.04045f ? v[i] / 12.92f : std::pow((v[i] + 0.055f) / 1.055f, 2.4f);
}

struct FrameJob {
  std::string photo;
  std::string suffix;  // "" or ".0001"
};

std::vector<fs::path> outputs(const fs::path& out_dir, const std::string& suffix, bool previews) {
  std::vector<fs::path> paths;
  for (const char* name : {"melanin", "haemoglobin", "shading", "confidence"}) {
    paths.push_back(out_dir / (name + suffix + ".exr"));
    if (previews) paths.push_back(out_dir / (name + suffix + ".png"));
  }
  return paths;
}

void write_png(const image::Map& rgb, const fs::path& path) {
  image::WriteOptions options;
  options.pixel_type = image::PixelType::kUInt8;
  options.png_compression_level = capture::kPreviewPngLevel;
  image::write_map(rgb, path, options);
}

// A grey ramp for keys: black (t = 0) to white.
std::array<float, 3> grey(double t) {
  const float v = static_cast<float>(std::clamp(t, 0.0, 1.0));
  return {v, v, v};
}

std::string tick(double value) {
  return fmt::format("{:.3g}", value);
}

// The four PNG previews, each a job (run_invert writes them beside the EXRs, in parallel). Each has a key
// below the picture: what the colours mean, with values and the unit.
std::vector<std::function<void()>> preview_jobs(const capture::InversionMaps& maps,
                                                const capture::NormalisedSkinTable& table,
                                                const fs::path& out_dir, const std::string& suffix) {
  const auto& axes = table.axes();
  std::vector<std::function<void()>> jobs;
  // The chromophores in false colour over their LUT axis.
  const std::tuple<const image::Map*, const spectral::LutAxis*, const char*> chromophores[] = {
      {&maps.melanin, &axes.melanin, "melanin"}, {&maps.haemoglobin, &axes.haemoglobin, "haemoglobin"}};
  for (const auto& [map, axis, name] : chromophores)
    jobs.push_back([map = map, axis = axis, path = out_dir / (name + suffix + ".png")] {
      const bool log = axis->spacing == spectral::AxisSpacing::kLog;
      const double middle = log ? std::sqrt(axis->first * axis->last) : (axis->first + axis->last) / 2;
      capture::ColourKey key{capture::viridis,
                             {{0.0, tick(axis->first)}, {0.5, tick(middle)}, {1.0, tick(axis->last)}},
                             map->unit() + (log ? " (log scale)" : ""),
                             {{{0, 0, 0}, "no value"}}};
      write_png(capture::with_key(capture::false_colour(*map, 0, axis->first, axis->last, log), key), path);
    });
  jobs.push_back([&maps, out_dir, suffix] {
    // Shading in grey up to its 99th percentile.
    std::vector<float> finite;
    for (std::size_t i = 0; i < maps.shading.pixel_count(); ++i)
      if (std::isfinite(maps.shading.data()[i])) finite.push_back(maps.shading.data()[i]);
    const float top = finite.empty() ? 1.0f : std::max(quantile(std::move(finite), 0.99), 1e-12f);
    image::Map shading(maps.shading.width(), maps.shading.height(), {"R", "G", "B"});
    for (int y = 0; y < shading.height(); ++y)
      for (int x = 0; x < shading.width(); ++x) {
        const float d = maps.shading.at(x, y, 0);
        for (int k = 0; k < 3; ++k)
          shading.at(x, y, k) = std::isfinite(d) ? std::min(d / top, 1.0f) : 0.0f;
      }
    const capture::ColourKey key{grey,
                                 {{0.0, "0"}, {1.0, tick(top)}},
                                 "shading d, photo over table, to its 99th percentile",
                                 {{{0, 0, 0}, "no value"}}};
    write_png(capture::with_key(shading, key), out_dir / ("shading" + suffix + ".png"));
  });
  jobs.push_back([&maps, out_dir, suffix] {
    image::Map confidence(maps.confidence.width(), maps.confidence.height(), {"R", "G", "B"});
    for (int y = 0; y < confidence.height(); ++y)
      for (int x = 0; x < confidence.width(); ++x) {
        const float c = maps.confidence.at(x, y, 0);
        const int flags = static_cast<int>(maps.confidence.at(x, y, 1));
        for (int k = 0; k < 3; ++k)
          confidence.at(x, y, k) = c;
        // Folds tinted: magenta where unresolved, yellow where a solution was chosen (neighbours or
        // shading). The tint keeps the grey level in the channels it leaves.
        const bool chosen = flags & (capture::kFlagFoldByContinuity | capture::kFlagFoldByShading);
        if (flags & capture::kFlagFold) confidence.at(x, y, chosen ? 2 : 1) = 0;
      }
    const capture::ColourKey key{grey,
                                 {{0.0, "0"}, {0.5, "0.5"}, {1.0, "1"}},
                                 "confidence (0: not to be trusted; from the table's conditioning)",
                                 {{{1, 0, 1}, "fold: two skins look alike, unresolved"},
                                  {{1, 1, 0}, "fold: chosen by its neighbours or the shading"}}};
    write_png(capture::with_key(confidence, key), out_dir / ("confidence" + suffix + ".png"));
  });
  return jobs;
}

void run_invert(const InvertOptions& options) {
  const fs::path out_dir(options.out_dir);
  std::error_code ec;
  if (!fs::exists(out_dir, ec)) fs::create_directories(out_dir, ec);  // a fresh folder per take is common
  if (!fs::is_directory(out_dir))
    throw Error(ErrorCode::kFileWrite, fmt::format("--out-dir '{}': not a folder and cannot be made ({})",
                                                   options.out_dir, ec ? ec.message() : "a file is there"));
  const capture::Normalisation normalisation = capture::parse_normalisation(options.normalise);
  capture::InverseOptions inverse_options;
  inverse_options.method = capture::parse_inversion_method(options.method);
  inverse_options.grid_resolution = options.grid;

  if (!options.compression.empty()) image::check_exr_compression(options.compression, "--compression", true);

  // Frames: the photo of each and the files it writes, planned under the output policy. Previews: for one
  // photo unless --no-previews; in a sequence only with --previews (a batch's outputs are its maps).
  std::vector<FrameJob> jobs;
  std::vector<FrameOutputs> frames;
  const FramePattern pattern = parse_frame_pattern(options.photo, "PHOTO");
  const bool previews = pattern.has_frame() ? options.previews : !options.no_previews;
  if (pattern.has_frame()) {
    if (options.frames.empty()) {
      throw Error(
          ErrorCode::kInvalidArgument,
          fmt::format("PHOTO '{}' has a frame pattern: give --frames (for example 1-150)", options.photo));
    }
    for (int frame : parse_frame_list(options.frames)) {
      jobs.push_back({pattern.path(frame), "." + padded_frame(frame, std::max(pattern.digits(), 4))});
      frames.push_back({frame, outputs(out_dir, jobs.back().suffix, previews)});
    }
  } else {
    if (!options.frames.empty()) {
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("--frames needs a frame pattern in PHOTO ('####', '%04d' or '$F4'), got '{}'",
                              options.photo));
    }
    if (!fs::exists(options.photo))
      throw Error(ErrorCode::kFileNotFound, fmt::format("{}: no such photo", options.photo));
    jobs.push_back({options.photo, ""});
    frames.push_back({0, outputs(out_dir, "", previews)});
  }
  const std::vector<FrameAction> plan = plan_frames(frames, options.output.policy());
  const bool nothing_to_do =
      std::all_of(plan.begin(), plan.end(), [](FrameAction a) { return a == FrameAction::kSkip; });

  check_image_kind(options.lut, {"skin_table"}, "invert --lut");
  const image::Map lut = image::read_map(options.lut);
  capture::NormalisedSkinTable table(lut, normalisation, options.lut);
  check_calibration("camera", options.camera, "--camera", table.camera(), options.lut);
  check_calibration("light", options.light, "--light", table.light(), options.lut);
  std::optional<image::Map> mask;
  if (!options.mask.empty()) mask = image::read_map(options.mask);
  std::optional<image::Map> known_shading;
  if (!options.shading.empty()) {
    if (!fs::exists(options.shading))
      throw Error(ErrorCode::kFileNotFound, fmt::format("--shading {}: no such file", options.shading));
    known_shading = image::read_map(options.shading);
  }

  nlohmann::json report = nlohmann::json::array();
  if (nothing_to_do) {
    if (options.json)
      std::cout << report.dump(2) << "\n";
    else
      std::cout << "perfuse invert: every frame's outputs exist (--skip-existing): nothing to do\n";
    return;
  }
  Progress build_progress(fmt::format("building the {} inverse ({}² grid)", options.method, options.grid),
                          std::max(1, options.grid));
  inverse_options.progress = &build_progress;
  const auto started = std::chrono::steady_clock::now();
  const auto seconds_since = [](std::chrono::steady_clock::time_point start) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  const capture::SkinInverse inverse(std::move(table), inverse_options);
  build_progress.finish();
  const double inverse_seconds = seconds_since(started);

  // Two sets of maps, reused frame to frame: one being written while the next frame is inverted into the
  // other.
  capture::InversionMaps buffers[2];
  struct Inverted {
    capture::InversionMaps* maps = nullptr;
    int width = 0, height = 0;
    double read_seconds = 0, invert_seconds = 0;
  };
  // Reads frame `index`'s photo and inverts it into `maps`.
  const auto invert_frame = [&](std::size_t index, capture::InversionMaps& maps) {
    const FrameJob& job = jobs[index];
    if (!fs::exists(job.photo))
      throw Error(ErrorCode::kFileNotFound, fmt::format("{}: no such photo", job.photo));
    auto step = std::chrono::steady_clock::now();
    image::Map photo = image::read_map(job.photo);
    const image::FileInfo info = image::read_file_info(job.photo);
    const bool eight_bit = std::all_of(info.pixel_types.begin(), info.pixel_types.end(),
                                       [](image::PixelType t) { return t == image::PixelType::kUInt8; });
    if (eight_bit && !options.assume_linear) {
      const bool encoded = lowercase(photo.color_space()).find("srgb") != std::string::npos ||
                           (lowercase(photo.color_space()) != "raw" &&
                            lowercase(photo.color_space()).find("linear") == std::string::npos);
      if (encoded) {
        std::cerr << fmt::format(
            "perfuse: warning: {}: 8-bit {} input is gamma-encoded, but the inversion needs linear camera "
            "RGB "
            "(any gamma error gives large haemoglobin errors, thesis §3.5.3): decoded with the sRGB curve; "
            "pass --assume-linear if it is linear, and prefer 16-bit linear RAW\n",
            job.photo, photo.color_space().empty() ? "" : photo.color_space());
        decode_srgb(photo);
      } else {
        std::cerr << fmt::format(
            "perfuse: warning: {}: 8-bit input: quantisation alone costs accuracy (thesis §3.5.1); prefer "
            "16-bit linear RAW\n",
            job.photo);
      }
    }
    Inverted inverted{&maps, photo.width(), photo.height(), seconds_since(step), 0};
    step = std::chrono::steady_clock::now();
    capture::InversionOptions invert_options;
    invert_options.dark_level = options.dark;
    invert_options.resolve_folds = !options.no_fold_continuity;
    if (known_shading)
      invert_options.shading = &*known_shading, invert_options.shading_source = options.shading;
    if (options.saturation_option && options.saturation_option->count())
      invert_options.saturation_level = options.saturation;
    Progress progress("inverting " + job.photo, photo.height());
    invert_options.progress = &progress;
    capture::invert_photo(maps, photo, inverse, mask ? &*mask : nullptr, invert_options, job.photo,
                          options.mask);
    progress.finish();
    inverted.invert_seconds = seconds_since(step);
    return inverted;
  };
  // Writes frame `index`'s maps (and previews) and reports it.
  const auto write_frame = [&](std::size_t index, const Inverted& inverted) {
    const FrameJob& job = jobs[index];
    capture::InversionMaps& maps = *inverted.maps;
    const auto step = std::chrono::steady_clock::now();
    for (image::Map* map : {&maps.melanin, &maps.haemoglobin, &maps.shading, &maps.confidence}) {
      image::Metadata& meta = map->metadata();
      // "melanin_map", … (perfuse/base/file_kind.h): what each file is, by the channel it holds.
      meta["perfuse:Kind"] = image::MetadataValue::from_string(map_kind(map->channel_names().front()));
      meta["perfuse:Photo"] = image::MetadataValue::from_string(job.photo);
      meta["perfuse:Lut"] = image::MetadataValue::from_string(options.lut);
      meta["perfuse:Method"] = image::MetadataValue::from_string(options.method);
      meta["perfuse:Normalisation"] = image::MetadataValue::from_string(options.normalise);
      meta["perfuse:GridResolution"] = image::MetadataValue::from_int(options.grid);
      meta["perfuse:FoldChoice"] = image::MetadataValue::from_string(
          std::string(options.no_fold_continuity ? "dominant sheet" : "continuity") +
          (options.shading.empty() ? "" : ", shading " + options.shading));
      if (!options.mask.empty()) meta["perfuse:Mask"] = image::MetadataValue::from_string(options.mask);
    }
    // The files are written side by side (OpenEXR's pool compresses within each; PNG deflate is one thread
    // a file); each is written beside its final name and renamed, so a failure leaves no half-written
    // output.
    std::vector<std::function<void()>> writes;
    const std::pair<const image::Map*, const char*> outputs[] = {{&maps.melanin, "melanin"},
                                                                 {&maps.haemoglobin, "haemoglobin"},
                                                                 {&maps.shading, "shading"},
                                                                 {&maps.confidence, "confidence"}};
    for (const auto& [map, name] : outputs) {
      const fs::path path = out_dir / (name + job.suffix + ".exr");
      writes.push_back([map = map, name = name, path, &options] {
        image::write_map(*map, path, capture::inversion_write_options(name, options.compression));
      });
    }
    if (previews)
      for (auto& preview : preview_jobs(maps, inverse.table(), out_dir, job.suffix))
        writes.push_back(std::move(preview));
    parallel_chunks(static_cast<int>(writes.size()), 1, 0, [&](int begin, int end) {
      for (int i = begin; i < end; ++i)
        writes[i]();
    });
    const double write_seconds = seconds_since(step);
    const auto& n = maps.counts;
    const std::int64_t considered = std::max<std::int64_t>(1, n.pixels - n.masked);
    report.push_back({{"photo", job.photo},
                      {"outputs", (out_dir / ("melanin" + job.suffix + ".exr")).string()},
                      {"width", inverted.width},
                      {"height", inverted.height},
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
                      // Wall time of each step; `inverse` is built once for the whole sequence; `write` is
                      // the EXRs and the previews, written side by side. In a sequence a frame's read and
                      // invert run while the frame before it is written.
                      {"seconds",
                       {{"inverse", inverse_seconds},
                        {"read", inverted.read_seconds},
                        {"invert", inverted.invert_seconds},
                        {"write", write_seconds}}}});
    if (!options.json) {
      std::cout << fmt::format(
          "{} -> {}: {} x {}; of {} skin pixels: fold {:.2f} % (unresolved {:.2f} %), out of gamut {:.2f} %, "
          "dark {:.2f} %, saturated {:.2f} %, invalid {}\n",
          job.photo, out_dir.string(), inverted.width, inverted.height, n.pixels - n.masked,
          100.0 * n.fold / considered, 100.0 * n.fold_unresolved / considered,
          100.0 * n.out_of_gamut / considered, 100.0 * n.dark / considered, 100.0 * n.saturated / considered,
          n.invalid);
    }
  };
  // Frame by frame: take this frame's inversion (done ahead, or now), start the next written frame's read
  // and inversion on another thread, write this one. A frame's read or inversion error surfaces when its
  // own turn comes, so it fails that frame only; the maps being written are never the ones being filled.
  std::future<Inverted> ahead;
  std::size_t ahead_index = 0;
  int next_buffer = 0;
  const auto next_written = [&](std::size_t index) {
    for (std::size_t i = index + 1; i < plan.size(); ++i)
      if (plan[i] == FrameAction::kWrite) return i;
    return plan.size();
  };
  const auto run_frame = [&](std::size_t index) {
    Inverted inverted;
    if (ahead.valid() && ahead_index == index) {
      inverted = ahead.get();
    } else {
      if (ahead.valid()) ahead.wait();  // not this frame's (cannot happen in order): let it finish
      inverted = invert_frame(index, buffers[next_buffer]);
      next_buffer ^= 1;
    }
    if (const std::size_t next = next_written(index); next < plan.size()) {
      capture::InversionMaps& into = buffers[next_buffer];
      next_buffer ^= 1;
      ahead_index = next;
      ahead =
          std::async(std::launch::async, [&invert_frame, next, &into] { return invert_frame(next, into); });
    }
    write_frame(index, inverted);
  };
  const SequenceReport sequence =
      run_frames(frames, plan, run_frame, [&](const FrameResult& result, std::size_t done, std::size_t) {
        if (result.status != FrameStatus::kFailed) return;
        if (pattern.has_frame())
          std::cerr << fmt::format("perfuse: error: frame {}: {}\n", result.frame, result.message);
        report.push_back(
            {{"photo", jobs[done - 1].photo}, {"frame", result.frame}, {"error", result.message}});
      });
  if (options.json) std::cout << report.dump(2) << "\n";
  if (!pattern.has_frame() && sequence.count(FrameStatus::kFailed)) {
    // One photo: its own error, as it was, not a list of one.
    const FrameResult failed = sequence.failures().front();
    throw Error(failed.code, failed.message);
  }
  sequence.throw_if_failed();
}

Run add_invert(CLI::App& app) {
  auto options = std::make_shared<InvertOptions>();
  CLI::App* verb = app.add_subcommand(
      "invert",
      "Chromophore inversion: photo -> melanin, haemoglobin, shading, confidence (docs/science.md §3)");
  verb->add_option("PHOTO", options->photo,
                   "Linear camera RGB photo (TIFF, EXR, ...); '####' or '%04d' for a sequence with --frames")
      ->required();
  verb->add_option("--lut", options->lut, "Skin LUT EXR from `perfuse lut build` for this camera and light")
      ->required();
  verb->add_option("--out-dir", options->out_dir, "Folder for the maps and previews (made if missing)")
      ->required();
  verb->add_option("--method", options->method, "mesh, natural, nearest or bilinear (cotton only)")
      ->capture_default_str();
  verb->add_option("--normalise", options->normalise, "spherical or cotton")->capture_default_str();
  verb->add_option("--mask", options->mask, "Skin mask (one channel, skin > 0.5), the photo's size");
  verb->add_option("--frames", options->frames, "Frames for a PHOTO pattern: 1-150, 1-150x2, 1,3,5-9");
  add_output_flags(verb, options->output, true);
  verb->add_flag("--assume-linear", options->assume_linear, "Take 8-bit input as linear (no sRGB decoding)");
  verb->add_option("--camera", options->camera,
                   "The photo's camera calibration (checked against the LUT's, which must match)");
  verb->add_option("--light", options->light, "The photo's light (checked against the LUT's)");
  verb->add_option("--grid", options->grid, "Dense inverse grid nodes per side (0: solve every pixel)")
      ->capture_default_str();
  verb->add_option("--dark", options->dark, "Brightest channel below this is flagged dark (full scale 1)")
      ->capture_default_str();
  options->saturation_option =
      verb->add_option("--saturation", options->saturation,
                       "A channel at or above this is flagged saturated (default 0.998 for integer photos)");
  verb->add_option("--shading", options->shading,
                   "Known shading map (one channel, the photo's size, any scale): picks among a fold's "
                   "solutions where it can");
  verb->add_flag("--no-fold-continuity", options->no_fold_continuity,
                 "At a fold, keep the dominant sheet's answer instead of choosing by continuity with the "
                 "pixels around it");
  verb->add_option("--compression", options->compression,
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
