// The chromophore inversion of a photo or a sequence into files (perfuse/capture/invert_sequence.h):
// planning the frames under the output policy, building the inverse once, inverting frame by frame while
// the frame before is written, and the PNG previews with their keys.
#include "perfuse/capture/invert_sequence.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <future>
#include <iterator>
#include <optional>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "perfuse/base/error.h"
#include "perfuse/base/file_kind.h"
#include "perfuse/base/frame_list.h"
#include "perfuse/base/parallel.h"
#include "perfuse/base/quantile.h"
#include "perfuse/base/text.h"
#include "perfuse/capture/inversion_outputs.h"
#include "perfuse/capture/inversion_plots.h"
#include "perfuse/capture/spectral_calibration.h"
#include "perfuse/image/image_kind.h"
#include "perfuse/image/io.h"

namespace perfuse::capture {

namespace {

namespace fs = std::filesystem;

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
                       const std::string& lut_value, const std::string& lut_path,
                       const std::function<void(const std::string&)>& warn) {
  if (photo_value.empty()) return;
  if (lut_value.empty()) {
    if (warn)
      warn(fmt::format("{} records no {}: cannot check it against {} ({})", lut_path, what, photo_value,
                       origin));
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
  options.compression = capture::kPreviewPngStrategy;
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

// The four PNG previews, each a job (write_frame writes them beside the EXRs, in parallel). Each has a key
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

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

void make_out_dir(const InvertSequenceOptions& options) {
  std::error_code ec;
  if (!fs::exists(options.out_dir, ec))
    fs::create_directories(options.out_dir, ec);  // a fresh folder per take is common
  if (!fs::is_directory(options.out_dir))
    throw Error(ErrorCode::kFileWrite,
                fmt::format("--out-dir '{}': not a folder and cannot be made ({})", options.out_dir.string(),
                            ec ? ec.message() : "a file is there"));
}

// The frames: the photo of each and the files it writes, planned under the output policy.
struct SequencePlan {
  bool sequence = false, previews = false;
  std::vector<FrameJob> jobs;
  std::vector<FrameOutputs> frames;
  std::vector<FrameAction> actions;
};

SequencePlan plan_sequence(const InvertSequenceOptions& options) {
  SequencePlan plan;
  const FramePattern pattern = parse_frame_pattern(options.photo, "PHOTO");
  plan.sequence = pattern.has_frame();
  // Previews: for one photo unless refused; in a sequence only when asked (a batch's outputs are its maps).
  plan.previews = options.previews.value_or(!plan.sequence);
  if (plan.sequence) {
    if (options.frames.empty()) {
      throw Error(
          ErrorCode::kInvalidArgument,
          fmt::format("PHOTO '{}' has a frame pattern: give --frames (for example 1-150)", options.photo));
    }
    for (int frame : parse_frame_list(options.frames)) {
      plan.jobs.push_back({pattern.path(frame), "." + padded_frame(frame, std::max(pattern.digits(), 4))});
      plan.frames.push_back({frame, outputs(options.out_dir, plan.jobs.back().suffix, plan.previews)});
    }
  } else {
    if (!options.frames.empty()) {
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("--frames needs a frame pattern in PHOTO ('####', '%04d' or '$F4'), got '{}'",
                              options.photo));
    }
    if (!fs::exists(options.photo))
      throw Error(ErrorCode::kFileNotFound, fmt::format("{}: no such photo", options.photo));
    plan.jobs.push_back({options.photo, ""});
    plan.frames.push_back({0, outputs(options.out_dir, "", plan.previews)});
  }
  plan.actions = plan_frames(plan.frames, options.output);
  return plan;
}

// A photo as linear camera RGB: 8-bit photos that are gamma-encoded are decoded (with a warning), unless
// taken as linear.
image::Map read_linear_photo(const std::string& path, const InvertSequenceOptions& options) {
  image::Map photo = image::read_map(path);
  const image::FileInfo info = image::read_file_info(path);
  const bool eight_bit = std::all_of(info.pixel_types.begin(), info.pixel_types.end(),
                                     [](image::PixelType t) { return t == image::PixelType::kUInt8; });
  if (!eight_bit || options.assume_linear) return photo;
  const std::string space = lowercase(photo.color_space());
  const bool encoded = space.find("srgb") != std::string::npos ||
                       (space != "raw" && space.find("linear") == std::string::npos);
  if (encoded) {
    if (options.warn)
      options.warn(fmt::format(
          "{}: 8-bit {} input is gamma-encoded, but the inversion needs linear camera RGB (any gamma error "
          "gives large haemoglobin errors, thesis §3.5.3): decoded with the sRGB curve; pass --assume-linear "
          "if it is linear, and prefer 16-bit linear RAW",
          path, photo.color_space().empty() ? "" : photo.color_space()));
    decode_srgb(photo);
  } else if (options.warn) {
    options.warn(fmt::format(
        "{}: 8-bit input: quantisation alone costs accuracy (thesis §3.5.1); prefer 16-bit linear RAW",
        path));
  }
  return photo;
}

// A frame read and inverted, waiting to be written.
struct Inverted {
  InversionMaps* maps = nullptr;
  int width = 0, height = 0;
  double read_seconds = 0, invert_seconds = 0;
};

// One run: the inputs every frame shares (the inverse, mask, known shading) and the two sets of maps
// reused frame to frame, one being written while the next frame is inverted into the other.
class SequenceInversion {
 public:
  SequenceInversion(const InvertSequenceOptions& options, const SequencePlan& plan,
                    std::optional<image::Map> mask, std::optional<image::Map> known_shading)
      : options_(options), plan_(plan), mask_(std::move(mask)), known_shading_(std::move(known_shading)) {}

  void build_inverse(NormalisedSkinTable table);
  // Reads frame `index`'s photo and inverts it into `maps`.
  Inverted invert_frame(std::size_t index, InversionMaps& maps) const;
  // Writes frame `index`'s maps (and previews).
  InvertedFrame write_frame(std::size_t index, const Inverted& inverted) const;
  InvertSequenceResult run(const InvertedFrameCallback& on_frame);

 private:
  std::unique_ptr<Progress> progress(const std::string& label, std::int64_t total) const {
    return options_.progress ? options_.progress(label, total) : nullptr;
  }
  InvertedFrame frame_entry(std::size_t index) const {
    InvertedFrame entry;
    entry.frame = plan_.frames[index].frame;
    entry.photo = plan_.jobs[index].photo;
    entry.melanin = options_.out_dir / ("melanin" + plan_.jobs[index].suffix + ".exr");
    entry.inverse_seconds = inverse_seconds_;
    return entry;
  }

  const InvertSequenceOptions& options_;
  const SequencePlan& plan_;
  std::optional<image::Map> mask_, known_shading_;
  std::optional<SkinInverse> inverse_;
  double inverse_seconds_ = 0;
  InversionMaps buffers_[2];
};

void SequenceInversion::build_inverse(NormalisedSkinTable table) {
  InverseOptions inverse_options;
  inverse_options.method = parse_inversion_method(options_.method);
  inverse_options.grid_resolution = options_.grid;
  const auto bar = progress(fmt::format("building the {} inverse ({}² grid)", options_.method, options_.grid),
                            std::max(1, options_.grid));
  inverse_options.progress = bar.get();
  const auto started = std::chrono::steady_clock::now();
  inverse_.emplace(std::move(table), inverse_options);
  if (bar) bar->finish();
  inverse_seconds_ = seconds_since(started);
}

Inverted SequenceInversion::invert_frame(std::size_t index, InversionMaps& maps) const {
  const FrameJob& job = plan_.jobs[index];
  if (!fs::exists(job.photo))
    throw Error(ErrorCode::kFileNotFound, fmt::format("{}: no such photo", job.photo));
  auto step = std::chrono::steady_clock::now();
  const image::Map photo = read_linear_photo(job.photo, options_);
  Inverted inverted{&maps, photo.width(), photo.height(), seconds_since(step), 0};
  step = std::chrono::steady_clock::now();
  InversionOptions invert_options;
  invert_options.dark_level = options_.dark_level;
  invert_options.resolve_folds = options_.resolve_folds;
  if (known_shading_)
    invert_options.shading = &*known_shading_, invert_options.shading_source = options_.shading;
  invert_options.saturation_level = options_.saturation_level;
  const auto bar = progress("inverting " + job.photo, photo.height());
  invert_options.progress = bar.get();
  invert_photo(maps, photo, *inverse_, mask_ ? &*mask_ : nullptr, invert_options, job.photo, options_.mask);
  if (bar) bar->finish();
  inverted.invert_seconds = seconds_since(step);
  return inverted;
}

InvertedFrame SequenceInversion::write_frame(std::size_t index, const Inverted& inverted) const {
  const FrameJob& job = plan_.jobs[index];
  InversionMaps& maps = *inverted.maps;
  const auto step = std::chrono::steady_clock::now();
  for (image::Map* map : {&maps.melanin, &maps.haemoglobin, &maps.shading, &maps.confidence}) {
    image::Metadata& meta = map->metadata();
    // "melanin_map", … (perfuse/base/file_kind.h): what each file is, by the channel it holds.
    meta["perfuse:Kind"] = image::MetadataValue::from_string(map_kind(map->channel_names().front()));
    meta["perfuse:Photo"] = image::MetadataValue::from_string(job.photo);
    meta["perfuse:Lut"] = image::MetadataValue::from_string(options_.lut);
    meta["perfuse:Method"] = image::MetadataValue::from_string(options_.method);
    meta["perfuse:Normalisation"] = image::MetadataValue::from_string(options_.normalise);
    meta["perfuse:GridResolution"] = image::MetadataValue::from_int(options_.grid);
    meta["perfuse:FoldChoice"] = image::MetadataValue::from_string(
        std::string(options_.resolve_folds ? "continuity" : "dominant sheet") +
        (options_.shading.empty() ? "" : ", shading " + options_.shading));
    if (!options_.mask.empty()) meta["perfuse:Mask"] = image::MetadataValue::from_string(options_.mask);
  }
  // The files are written side by side (OpenEXR's pool compresses within each; PNG deflate is one thread a
  // file); each is written beside its final name and renamed, so a failure leaves no half-written output.
  std::vector<std::function<void()>> writes;
  const std::pair<const image::Map*, const char*> outputs[] = {{&maps.melanin, "melanin"},
                                                               {&maps.haemoglobin, "haemoglobin"},
                                                               {&maps.shading, "shading"},
                                                               {&maps.confidence, "confidence"}};
  for (const auto& [map, name] : outputs) {
    const fs::path path = options_.out_dir / (name + job.suffix + ".exr");
    writes.push_back([map = map, name = name, path, this] {
      image::write_map(*map, path, inversion_write_options(name, options_.compression));
    });
  }
  if (plan_.previews)
    for (auto& preview : preview_jobs(maps, inverse_->table(), options_.out_dir, job.suffix))
      writes.push_back(std::move(preview));
  parallel_chunks(static_cast<int>(writes.size()), 1, 0, [&](int begin, int end) {
    for (int i = begin; i < end; ++i)
      writes[i]();
  });
  InvertedFrame entry = frame_entry(index);
  entry.width = inverted.width, entry.height = inverted.height;
  entry.counts = maps.counts;
  entry.read_seconds = inverted.read_seconds, entry.invert_seconds = inverted.invert_seconds;
  entry.write_seconds = seconds_since(step);
  return entry;
}

InvertSequenceResult SequenceInversion::run(const InvertedFrameCallback& on_frame) {
  InvertSequenceResult result;
  result.sequence = plan_.sequence;
  const std::vector<FrameAction>& plan = plan_.actions;
  std::vector<std::optional<InvertedFrame>> written(plan.size());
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
      inverted = invert_frame(index, buffers_[next_buffer]);
      next_buffer ^= 1;
    }
    if (const std::size_t next = next_written(index); next < plan.size()) {
      InversionMaps& into = buffers_[next_buffer];
      next_buffer ^= 1;
      ahead_index = next;
      ahead = std::async(std::launch::async, [this, next, &into] { return invert_frame(next, into); });
    }
    written[index] = write_frame(index, inverted);
  };
  result.report = run_frames(
      plan_.frames, plan, run_frame, [&](const FrameResult& frame, std::size_t done, std::size_t total) {
        InvertedFrame entry = written[done - 1] ? *written[done - 1] : frame_entry(done - 1);
        entry.status = frame.status;
        entry.message = frame.message;
        result.frames.push_back(entry);
        if (on_frame) on_frame(result.frames.back(), done, total);
      });
  return result;
}

}  // namespace

void InvertSequenceResult::throw_if_failed() const {
  if (!sequence && report.count(FrameStatus::kFailed)) {
    // One photo: its own error, as it was, not a list of one.
    const FrameResult failed = report.failures().front();
    throw Error(failed.code, failed.message);
  }
  report.throw_if_failed();
}

InvertSequenceResult invert_sequence(const InvertSequenceOptions& options,
                                     const InvertedFrameCallback& on_frame) {
  make_out_dir(options);
  const Normalisation normalisation = parse_normalisation(options.normalise);
  parse_inversion_method(options.method);
  if (!options.compression.empty()) image::check_exr_compression(options.compression, "--compression", true);
  const SequencePlan plan = plan_sequence(options);

  image::check_image_kind(options.lut, {"skin_table"}, "invert --lut");
  NormalisedSkinTable table(image::read_map(options.lut), normalisation, options.lut);
  check_calibration("camera", options.camera, "--camera", table.camera(), options.lut, options.warn);
  check_calibration("light", options.light, "--light", table.light(), options.lut, options.warn);
  std::optional<image::Map> mask, known_shading;
  if (!options.mask.empty()) mask = image::read_map(options.mask);
  if (!options.shading.empty()) {
    if (!fs::exists(options.shading))
      throw Error(ErrorCode::kFileNotFound, fmt::format("--shading {}: no such file", options.shading));
    known_shading = image::read_map(options.shading);
  }
  if (std::all_of(plan.actions.begin(), plan.actions.end(),
                  [](FrameAction a) { return a == FrameAction::kSkip; })) {
    InvertSequenceResult result;
    result.sequence = plan.sequence;
    result.nothing_to_do = true;
    return result;
  }
  SequenceInversion inversion(options, plan, std::move(mask), std::move(known_shading));
  inversion.build_inverse(std::move(table));
  return inversion.run(on_frame);
}

}  // namespace perfuse::capture
