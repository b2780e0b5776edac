// A recorder take (session.json, raw TIFF frames) into a session manifest with developed images.
#include "perfuse/capture/take_session.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <ctime>
#include <exception>
#include <fstream>
#include <iterator>
#include <mutex>
#include <optional>
#include <tuple>

#include <sys/stat.h>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "perfuse/base/atomic_file.h"
#include "perfuse/base/error.h"
#include "perfuse/base/parallel.h"
#include "perfuse/base/quantile.h"
#include "perfuse/base/sequence.h"
#include "perfuse/base/threads.h"
#include "perfuse/capture/curve_plot.h"
#include "perfuse/capture/raw_development.h"
#include "perfuse/color/color_config.h"
#include "perfuse/image/io.h"
#include "perfuse/image/map_algo.h"
#include "take_chunks.h"

namespace perfuse::capture {

namespace {

namespace fs = std::filesystem;
std::string join(const std::vector<std::string>& names) {
  return names.empty() ? "none" : fmt::format("{}", fmt::join(names, ", "));
}

// Copies `source` to `target` atomically, unless they are the same file.
void copy_atomically(const fs::path& source, const fs::path& target) {
  std::error_code error;
  if (fs::exists(target) && fs::equivalent(source, target, error)) return;
  fs::create_directories(target.parent_path());
  write_atomically(target, [&](const fs::path& temporary) {
    if (!fs::copy_file(source, temporary, fs::copy_options::overwrite_existing, error) || error)
      throw Error(ErrorCode::kFileWrite,
                  fmt::format("{}: cannot copy {} ({})", target.string(), source.string(), error.message()));
  });
}

bool same_file(const fs::path& a, const fs::path& b) {
  std::error_code error;
  return fs::exists(a) && fs::exists(b) && fs::equivalent(a, b, error);
}

// Whether both files exist and hold the same bytes.
bool same_bytes(const fs::path& a, const fs::path& b) {
  std::error_code error;
  if (!fs::is_regular_file(a) || !fs::is_regular_file(b) ||
      fs::file_size(a, error) != fs::file_size(b, error))
    return false;
  std::ifstream in_a(a, std::ios::binary), in_b(b, std::ios::binary);
  return std::equal(std::istreambuf_iterator<char>(in_a), std::istreambuf_iterator<char>(),
                    std::istreambuf_iterator<char>(in_b), std::istreambuf_iterator<char>());
}

}  // namespace

std::string expand_frame_pattern(const std::string& pattern, int id, const std::string& option) {
  const FramePattern frames = parse_frame_pattern(pattern, option);  // perfuse/base/sequence.h
  if (!frames.has_frame()) {
    throw Error(
        ErrorCode::kInvalidArgument,
        fmt::format("{} \"{}\" has no place for the frame id (expected ####, %04d or $F4)", option, pattern));
  }
  return frames.path(id);
}

std::map<std::string, std::string> match_take_cameras(
    const std::vector<TakeCamera>& take, const std::vector<Camera>& rig,
    const std::map<std::string, std::string>& explicit_names) {
  std::vector<std::string> take_names, rig_names;
  for (const TakeCamera& camera : take)
    take_names.push_back(camera.name);
  for (const Camera& camera : rig)
    rig_names.push_back(camera.name);
  const std::string sets =
      fmt::format("the take's cameras: {}; the rig's: {}", join(take_names), join(rig_names));
  std::map<std::string, std::string> names;  // take → rig
  std::set<std::string> used;
  auto assign = [&](const std::string& take_name, const std::string& rig_name, const char* how) {
    if (used.count(rig_name)) {
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("camera {}: rig camera {} ({}) is already taken by another camera ({})",
                              take_name, rig_name, how, sets));
    }
    names[take_name] = rig_name, used.insert(rig_name);
  };
  for (const auto& [take_name, rig_name] : explicit_names) {
    if (std::find(take_names.begin(), take_names.end(), take_name) == take_names.end())
      throw Error(ErrorCode::kInvalidArgument, fmt::format("--camera {}={}: the take has no camera {} ({})",
                                                           take_name, rig_name, take_name, sets));
    if (std::find(rig_names.begin(), rig_names.end(), rig_name) == rig_names.end())
      throw Error(ErrorCode::kInvalidArgument, fmt::format("--camera {}={}: the rig has no camera {} ({})",
                                                           take_name, rig_name, rig_name, sets));
    assign(take_name, rig_name, "--camera");
  }
  for (const TakeCamera& camera : take) {  // equal names
    if (names.count(camera.name)) continue;
    if (std::find(rig_names.begin(), rig_names.end(), camera.name) != rig_names.end() &&
        !used.count(camera.name))
      assign(camera.name, camera.name, "equal name");
  }
  for (const TakeCamera& camera : take) {  // a rig name containing the serial
    if (names.count(camera.name) || camera.serial.empty()) continue;
    std::vector<std::string> candidates;
    for (const std::string& rig_name : rig_names)
      if (!used.count(rig_name) && rig_name.find(camera.serial) != std::string::npos)
        candidates.push_back(rig_name);
    if (candidates.size() > 1) {
      throw Error(
          ErrorCode::kInvalidArgument,
          fmt::format("camera {} (serial {}): several rig cameras contain the serial: {} (name one with "
                      "--camera {}=RIG; {})",
                      camera.name, camera.serial, join(candidates), camera.name, sets));
    }
    if (candidates.size() == 1) assign(camera.name, candidates.front(), "serial");
  }
  std::vector<std::string> unmatched_take, unmatched_rig;
  for (const std::string& name : take_names)
    if (!names.count(name)) unmatched_take.push_back(name);
  for (const std::string& name : rig_names)
    if (!used.count(name)) unmatched_rig.push_back(name);
  if (!unmatched_take.empty() || !unmatched_rig.empty()) {
    throw Error(
        ErrorCode::kInvalidArgument,
        fmt::format("cameras not matched: of the take {}, of the rig {} ({}; match them with --camera "
                    "REC=RIG, or name the rig's cameras after the recorder's or their serials)",
                    join(unmatched_take), join(unmatched_rig), sets));
  }
  return names;
}

namespace {

// The rig of --rig (a COLMAP text folder or an OpenCV file) and the copies that put it under out/rig/.
struct RigCopy {
  std::vector<Camera> cameras;
  bool colmap = false;
  fs::path target;
  std::vector<std::pair<fs::path, fs::path>> copies;  // source → target
};

RigCopy read_rig(const fs::path& rig, const fs::path& out) {
  if (!fs::exists(rig))
    throw Error(ErrorCode::kFileNotFound,
                fmt::format("--rig {}: no such file or folder (expected a COLMAP text folder or an OpenCV "
                            "calibration YAML file)",
                            rig.string()));
  RigCopy copy;
  copy.colmap = fs::is_directory(rig);
  if (copy.colmap && !(fs::is_regular_file(rig / "cameras.txt") && fs::is_regular_file(rig / "images.txt")))
    throw Error(
        ErrorCode::kFileNotFound,
        fmt::format("--rig {}: a folder without cameras.txt and images.txt (expected a COLMAP text model "
                    "folder, or an OpenCV calibration YAML file)",
                    rig.string()));
  copy.cameras =
      copy.colmap ? read_colmap_cameras(rig / "cameras.txt", rig / "images.txt") : read_opencv_cameras(rig);
  copy.target = copy.colmap ? out / "rig" : out / "rig" / rig.filename();
  if (copy.colmap) {
    for (const char* name : {"cameras.txt", "images.txt", "points3D.txt"})
      if (fs::exists(rig / name)) copy.copies.emplace_back(rig / name, copy.target / name);
  } else {
    copy.copies.emplace_back(rig, copy.target);
  }
  return copy;
}

void check_sizes(const RecordedTake& take, const std::vector<Camera>& rig,
                 const std::map<std::string, std::string>& names, const fs::path& rig_path) {
  for (const TakeCamera& camera : take.cameras) {
    const Camera& rig_camera = *std::find_if(
        rig.begin(), rig.end(), [&](const Camera& c) { return c.name == names.at(camera.name); });
    if (camera.width != rig_camera.width || camera.height != rig_camera.height) {
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("camera {} records {} x {} frames ({}), but rig camera {} is {} x {} ({})",
                              camera.name, camera.width, camera.height, take.manifest.string(),
                              rig_camera.name, rig_camera.width, rig_camera.height, rig_path.string()));
    }
  }
}

// --dark models, per recorder camera, each the size of its camera's frames.
std::map<std::string, image::Map> read_dark_models(const RecordedTake& take,
                                                   const std::map<std::string, fs::path>& paths) {
  std::map<std::string, image::Map> darks;
  for (const auto& [name, path] : paths) {
    const TakeCamera* camera = take.find_camera(name);
    if (!camera) {
      std::vector<std::string> take_names;
      for (const TakeCamera& c : take.cameras)
        take_names.push_back(c.name);
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("--dark {}={}: the take has no camera {} (it has {})", name, path.string(),
                              name, join(take_names)));
    }
    image::Map dark = image::read_map(path);
    if (dark.width() != camera->width || dark.height() != camera->height)
      throw Error(
          ErrorCode::kInvalidArgument,
          fmt::format("--dark {}={}: the model is {} x {}, camera {} records {} x {}", name, path.string(),
                      dark.width(), dark.height(), name, camera->width, camera->height));
    darks.emplace(name, std::move(dark));
  }
  return darks;
}

std::vector<const TakeGroup*> select_groups(const RecordedTake& take,
                                            const std::optional<std::set<int>>& frames) {
  std::vector<const TakeGroup*> groups;
  if (!frames) {
    for (const TakeGroup& group : take.frames)
      groups.push_back(&group);
    return groups;
  }
  std::vector<int> absent;
  for (int id : *frames)
    id >= 0 && id < static_cast<int>(take.frames.size()) ? groups.push_back(&take.frames[id])
                                                         : absent.push_back(id);
  if (!absent.empty()) {
    std::string list;
    for (std::size_t i = 0; i < absent.size() && i < 20; ++i)
      list += (i ? ", " : "") + std::to_string(absent[i]);
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("--frames: the take has frame groups 0 … {}, not {} ({})",
                            static_cast<int>(take.frames.size()) - 1, list, take.manifest.string()));
  }
  return groups;
}

// The contact sheet (see TakeSessionReport::contact_sheet): each rig camera's first developed frame
// (`thumbnails`, kept from the development), side by side in the rig's order with a 4-pixel dark gap,
// under one exposure — the 99.5th percentile of every value shown maps to white, so the cameras'
// exposures compare — then encoded to sRGB through the colour module (the camera's linear RGB shown as
// linear Rec.709). Mono cameras show grey. Under each view, on a band of the gap's grey, the camera's name.
constexpr int kSheetHeight = 240;
constexpr int kLabelBand = 18;  // the plots' font is 10 px high at 2×: 4 px above it, 4 below

image::Map contact_thumbnail(const image::Map& developed) {
  const int width = std::max(
      1, int(std::lround(double(developed.width()) * kSheetHeight / std::max(1, developed.height()))));
  return image::resample_bilinear(developed, width, kSheetHeight);
}

void write_contact_sheet(const std::vector<Camera>& cameras,
                         const std::map<std::string, image::Map>& thumbnails, const fs::path& target) {
  std::vector<const image::Map*> views;
  std::vector<std::string> names;
  for (const Camera& camera : cameras)
    if (const auto view = thumbnails.find(camera.name); view != thumbnails.end()) {
      views.push_back(&view->second);
      names.push_back(camera.name);
    }
  if (views.empty()) return;
  std::vector<float> values;
  for (const image::Map* view : views)
    for (std::size_t i = 0; i < view->pixel_count() * std::size_t(view->channels()); ++i)
      if (std::isfinite(view->data()[i])) values.push_back(view->data()[i]);
  const float top = values.empty() ? 0.0f : quantile(std::move(values), 0.995);
  const float white = top > 0 ? top : 1.0f;
  constexpr int kGap = 4;
  constexpr float kGapGrey = 0.1f;  // sRGB-encoded
  int width = -kGap;
  for (const image::Map* view : views)
    width += view->width() + kGap;
  image::Map sheet(width, kSheetHeight + kLabelBand, {"R", "G", "B"});
  sheet.set_color_space("Linear Rec.709");  // black where no view is drawn (a new map is zero)
  int x0 = 0;
  for (const image::Map* view : views) {
    for (int c = 0; c < 3; ++c) {
      const float* in = view->plane(std::min(c, view->channels() - 1));
      float* out = sheet.plane(c);
      for (int y = 0; y < kSheetHeight; ++y)
        for (int x = 0; x < view->width(); ++x) {
          const float v = in[std::size_t(y) * view->width() + x] / white;
          out[std::size_t(y) * width + x0 + x] = std::isfinite(v) ? std::clamp(v, 0.0f, 1.0f) : 0.0f;
        }
    }
    x0 += view->width() + kGap;
  }
  color::transform(sheet, "", "sRGB", color::Config::builtin());
  x0 = 0;
  for (std::size_t v = 0; v + 1 < views.size(); ++v) {  // the gaps, painted after the encoding
    x0 += views[v]->width();
    for (int c = 0; c < 3; ++c)
      for (int y = 0; y < kSheetHeight; ++y)
        std::fill_n(sheet.plane(c) + std::size_t(y) * width + x0, kGap, kGapGrey);
    x0 += kGap;
  }
  for (int c = 0; c < 3; ++c)  // the label band
    std::fill_n(sheet.plane(c) + std::size_t(kSheetHeight) * width, std::size_t(kLabelBand) * width,
                kGapGrey);
  constexpr float kLabelGrey = 0.9f;
  x0 = 0;
  for (std::size_t v = 0; v < views.size(); ++v) {
    std::string name = names[v];
    while (!name.empty() && text_width(name) > views[v]->width())
      name.pop_back();
    draw_text(sheet, x0 + (views[v]->width() - text_width(name)) / 2, kSheetHeight + 4, name,
              {kLabelGrey, kLabelGrey, kLabelGrey});
    x0 += views[v]->width() + kGap;
  }
  fs::create_directories(target.parent_path());
  image::WriteOptions png;
  png.pixel_type = image::PixelType::kUInt8;
  image::write_map(sheet, target, png);
}

// One camera's raw frame developed and written to `target` with its provenance; returns it.
image::Map develop_frame(const RecordedTake& take, const TakeCamera& camera, const TakeFrame& raw_frame,
                         int frame_id, const image::Map* dark, const fs::path& dark_path, int nthreads,
                         const fs::path& target) {
  const fs::path& source = *raw_frame.image;
  const std::string what = fmt::format("frame {} camera {} ({})", frame_id, camera.name, source.string());
  if (!fs::is_regular_file(source))
    throw Error(ErrorCode::kFileNotFound,
                fmt::format("{}: no such file (the take's manifest lists it as written)", what));
  const image::Map raw = image::read_map(source);
  if (raw.width() != camera.width || raw.height() != camera.height)
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{} is {} x {}, the manifest's region {} x {}", what, raw.width(), raw.height(),
                            camera.width, camera.height));
  RawDevelopment development;
  development.pixel_format = camera.pixel_format;
  development.significant_bits = camera.significant_bits;
  development.dark = dark;
  development.temperature_c = raw_frame.temperature_c;
  development.nthreads = nthreads;
  image::Map developed;
  try {
    developed = develop_raw_frame(raw, development, what);
  } catch (const Error& error) {
    throw Error(error.code(), dark ? fmt::format("{} (dark model {})", error.what(), dark_path.string())
                                   : std::string(error.what()));
  }
  image::Metadata& metadata = developed.metadata();
  metadata["perfuse:RawFrame"] =
      image::MetadataValue::from_string(source.lexically_relative(take.folder).generic_string());
  metadata["perfuse:Take"] = image::MetadataValue::from_string(take.folder.string());
  metadata["perfuse:Camera"] = image::MetadataValue::from_string(camera.name);
  metadata["perfuse:PixelFormat"] = image::MetadataValue::from_string(camera.pixel_format);
  metadata["perfuse:SignificantBits"] = image::MetadataValue::from_int(camera.significant_bits);
  metadata["perfuse:Frame"] = image::MetadataValue::from_int(frame_id);
  metadata["perfuse:ExposureUs"] =
      image::MetadataValue::from_float(static_cast<float>(raw_frame.exposure_us));
  metadata["perfuse:Gain"] = image::MetadataValue::from_float(static_cast<float>(raw_frame.gain));
  if (raw_frame.temperature_c)
    metadata["perfuse:TemperatureC"] =
        image::MetadataValue::from_float(static_cast<float>(*raw_frame.temperature_c));
  if (dark)
    metadata["perfuse:DarkModel"] = image::MetadataValue::from_string(fs::absolute(dark_path).string());
  // DateTime: when the raw frame was written, not when it was developed, so a rerun or a farm chunk writes
  // the same bytes (as session_projection.cpp stamps the manifest's time).
  struct stat status {};
  const std::time_t seconds = ::stat(source.c_str(), &status) == 0 ? status.st_mtime : 0;
  std::tm utc{};
  gmtime_r(&seconds, &utc);
  char date[32];
  std::strftime(date, sizeof date, "%Y:%m:%d %H:%M:%S", &utc);
  metadata["DateTime"] = image::MetadataValue::from_string(date);
  image::WriteOptions write_options;
  write_options.pixel_type = image::PixelType::kFloat;
  fs::create_directories(target.parent_path());
  image::write_map(developed, target, write_options);
  return developed;
}

}  // namespace

namespace {

// A take's camera whose raw folder would be overwritten by a session folder made in place.
void check_raw_folders(const RecordedTake& take, const fs::path& out) {
  if (out != take.folder) return;
  for (const TakeCamera& camera : take.cameras)
    for (const char* folder : {"images", "meshes", "rig", "calibration", "lookup_table"})
      if (camera.name == folder)
        throw Error(ErrorCode::kInvalidArgument,
                    fmt::format("camera {}'s raw folder is where the session's {}/ would go: give --out-dir",
                                camera.name, folder));
}

// The session, every file it names, and the copies (source → target) that put them there; a report
// entry per frame group (skipped where no camera wrote a frame).
struct TakePlan {
  Session session;
  std::vector<std::pair<fs::path, fs::path>> copies;
  std::size_t shared_copies = 0;  // the first copies: rig, calibration, LUT (then the meshes)
  TakeSessionReport report;
};

TakePlan plan_session(const RecordedTake& take, const TakeSessionOptions& options, const RigCopy& rig,
                      const std::map<std::string, std::string>& names,
                      const std::vector<const TakeGroup*>& groups, const fs::path& out) {
  TakePlan plan;
  plan.copies = rig.copies;
  Session& session = plan.session;
  session.folder = out;
  session.manifest = out / kSessionManifestName;
  session.subject = options.subject.empty() ? take.folder.filename().string() : options.subject;
  session.uv_width = options.uv_width, session.uv_height = options.uv_height;
  session.rig_format = rig.colmap ? "colmap" : "opencv";
  session.rig_path = rig.target;
  session.cameras = rig.cameras;
  for (const auto& [source, key, option] : {std::tuple{options.calibration, "calibration", "--calibration"},
                                            std::tuple{options.lookup_table, "lookup_table", "--lut"}}) {
    if (!source) continue;
    if (!fs::is_regular_file(*source))
      throw Error(ErrorCode::kFileNotFound, fmt::format("{} {}: no such file", option, source->string()));
    const fs::path target = out / key / source->filename();
    plan.copies.emplace_back(*source, target);
    (std::string(key) == "calibration" ? session.calibration : session.lookup_table) = target;
  }
  plan.shared_copies = plan.copies.size();
  for (const TakeGroup* group : groups) {
    TakeFrameReport frame_report;
    frame_report.id = group->index;
    SessionFrame frame;
    frame.id = group->index;
    for (const TakeCamera& camera : take.cameras) {
      const auto member = group->cameras.find(camera.name);
      if (member == group->cameras.end() || !member->second.image) {
        frame_report.missing_cameras.push_back(camera.name);
        continue;
      }
      const std::string& rig_name = names.at(camera.name);
      frame.images[rig_name] = out / "images" / rig_name / fmt::format("{:04d}.exr", group->index);
    }
    frame_report.skipped = frame.images.empty();
    plan.report.frames.push_back(frame_report);
    if (frame_report.skipped) continue;
    const fs::path mesh(expand_frame_pattern(options.meshes, group->index));
    if (!fs::is_regular_file(mesh))
      throw Error(ErrorCode::kFileNotFound, fmt::format("--meshes {}: frame {}: {}: no such file",
                                                        options.meshes, group->index, mesh.string()));
    frame.mesh = out / "meshes" / (fmt::format("{:04d}", group->index) + mesh.extension().string());
    plan.copies.emplace_back(mesh, frame.mesh);
    session.frames.push_back(std::move(frame));
  }
  if (session.frames.empty())
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{}: no frame group of the range has a frame written by any camera",
                            take.manifest.string()));
  return plan;
}

// One camera's raw frame of a planned frame, and what became of it.
struct View {
  std::size_t group = 0;  // index into report.frames
  SessionFrame* frame = nullptr;
  const TakeCamera* camera = nullptr;
  const TakeFrame* raw = nullptr;
  std::string error;  // set when the raw frame could not be read or developed
};

using Progress = std::function<void(const TakeFrameReport&, std::size_t, std::size_t)>;

// Develops every planned view into its session image, options.frames_in_flight at a time, each view read,
// demosaiced and written by one worker (a bounded pool: at most that many raw and developed frames in
// memory). A raw frame that cannot be read or developed is bad input, not the end of the take: the view is
// left out of its frame, like a lost one, and reported. Failing to write (a full disk) ends it. The
// progress calls are made in frame order, under a lock, by whichever worker completes the next group;
// thumbnails get each rig camera's first developed frame in id order, whatever order the workers ran.
struct ViewPool {
  using Clock = std::chrono::steady_clock;
  const RecordedTake& take;
  const TakeSessionOptions& options;
  const std::map<std::string, std::string>& names;
  const std::map<std::string, image::Map>& darks;
  TakeSessionReport& report;
  std::map<std::string, image::Map>& thumbnails;
  const Progress& progress;
  std::vector<View> views;
  std::vector<std::size_t> first_view;  // per group, its first view; one past the last at the end
  int threads_per_view = 0;
  std::mutex mutex;  // guards everything below it, and the progress calls
  std::vector<std::size_t> views_left;
  std::vector<Clock::time_point> started;
  std::vector<bool> has_started;
  std::map<std::string, int> thumbnail_frame;  // rig camera → the frame id of its thumbnail
  std::size_t reported = 0;
  std::exception_ptr failure;
  std::atomic<std::size_t> next_view{0};
  std::atomic<bool> stop{false};

  // Under the lock: every group from `reported` on whose views are all done, reported in order.
  void report_done_groups() {
    while (reported < report.frames.size() && views_left[reported] == 0) {
      TakeFrameReport& frame_report = report.frames[reported];
      if (!frame_report.skipped) {
        for (std::size_t v = first_view[reported]; v < first_view[reported + 1]; ++v) {
          if (views[v].error.empty()) continue;
          frame_report.failed_cameras.emplace_back(views[v].camera->name, views[v].error);
          views[v].frame->images.erase(names.at(views[v].camera->name));
        }
        if (views[first_view[reported]].frame->images.empty()) frame_report.skipped = true;
        frame_report.seconds = has_started[reported]
                                   ? std::chrono::duration<double>(Clock::now() - started[reported]).count()
                                   : 0;
      }
      ++reported;
      if (progress) progress(frame_report, reported, report.frames.size());
    }
  }

  // One view read, developed and written; its thumbnail kept when it is its camera's first so far.
  void develop(View& view) {
    const auto dark = darks.find(view.camera->name);
    const std::string& rig_name = names.at(view.camera->name);
    std::optional<image::Map> developed;
    try {
      developed = develop_frame(take, *view.camera, *view.raw, view.frame->id,
                                dark == darks.end() ? nullptr : &dark->second,
                                dark == darks.end() ? fs::path() : options.dark.at(view.camera->name),
                                threads_per_view, view.frame->images.at(rig_name));
    } catch (const Error& error) {
      if (error.code() == ErrorCode::kFileWrite) throw;
      view.error = error.what();
    }
    const auto is_first = [&] {
      const auto best = thumbnail_frame.find(rig_name);
      return best == thumbnail_frame.end() || view.frame->id < best->second;
    };
    bool wants_thumbnail = false;
    if (developed) {
      const std::lock_guard<std::mutex> lock(mutex);
      wants_thumbnail = is_first();
    }
    std::optional<image::Map> thumbnail;
    if (wants_thumbnail) thumbnail = contact_thumbnail(*developed);
    const std::lock_guard<std::mutex> lock(mutex);
    if (developed) ++report.images_written;
    if (thumbnail && is_first()) {
      thumbnail_frame[rig_name] = view.frame->id;
      thumbnails.insert_or_assign(rig_name, std::move(*thumbnail));
    }
    --views_left[view.group];
    report_done_groups();
  }

  // A worker: the next view until none is left or another worker failed.
  void work() {
    while (!stop) {
      const std::size_t v = next_view++;
      if (v >= views.size()) return;
      {
        const std::lock_guard<std::mutex> lock(mutex);
        if (!has_started[views[v].group])
          has_started[views[v].group] = true, started[views[v].group] = Clock::now();
      }
      try {
        develop(views[v]);
      } catch (...) {
        const std::lock_guard<std::mutex> lock(mutex);
        if (!failure) failure = std::current_exception();
        stop = true;
        return;
      }
    }
  }
};

void develop_views(const RecordedTake& take, const TakeSessionOptions& options,
                   const std::map<std::string, std::string>& names,
                   const std::map<std::string, image::Map>& darks, Session& session,
                   TakeSessionReport& report, std::map<std::string, image::Map>& thumbnails,
                   const Progress& progress) {
  ViewPool pool{take, options, names, darks, report, thumbnails, progress};
  const std::size_t groups = report.frames.size();
  pool.first_view.resize(groups + 1);
  auto next_frame = session.frames.begin();
  for (std::size_t g = 0; g < groups; ++g) {
    pool.first_view[g] = pool.views.size();
    if (report.frames[g].skipped) continue;
    SessionFrame& frame = *next_frame++;
    for (const TakeCamera& camera : take.cameras) {
      const auto member = take.frames[frame.id].cameras.find(camera.name);
      if (member != take.frames[frame.id].cameras.end() && member->second.image)
        pool.views.push_back({g, &frame, &camera, &member->second, {}});
    }
  }
  pool.first_view.back() = pool.views.size();
  pool.views_left.resize(groups);
  for (std::size_t g = 0; g < groups; ++g)
    pool.views_left[g] = pool.first_view[g + 1] - pool.first_view[g];
  pool.started.resize(groups);
  pool.has_started.assign(groups, false);
  const int threads = options.nthreads > 0 ? options.nthreads : default_threads();
  const int workers =
      std::max(1, std::min<int>(options.frames_in_flight > 0 ? options.frames_in_flight : threads,
                                static_cast<int>(pool.views.size())));
  pool.threads_per_view = workers == 1 ? options.nthreads : 1;
  {
    const std::lock_guard<std::mutex> lock(pool.mutex);
    pool.report_done_groups();  // skipped groups before the first view
  }
  parallel_chunks(workers, 1, workers, [&](int, int) { pool.work(); });
  if (pool.failure) std::rethrow_exception(pool.failure);
}

// Nothing that exists is replaced without --overwrite: every target is checked before anything is written.
// A chunk (`record`: its chunk record) writes no manifest and no contact sheet, and keeps the shared copies
// (the first `shared_copies`: rig, calibration, LUT) that another chunk wrote with the same bytes.
void check_nothing_exists(const TakePlan& plan, const fs::path& contact_sheet, const fs::path& record) {
  std::vector<fs::path> existing;
  const Session& session = plan.session;
  for (const fs::path& path :
       record.empty() ? std::vector{session.manifest, contact_sheet} : std::vector{record})
    if (fs::exists(path)) existing.push_back(path);
  for (std::size_t c = 0; c < plan.copies.size(); ++c) {
    const auto& [source, target] = plan.copies[c];
    if (fs::exists(target) && !same_file(source, target) &&
        !(!record.empty() && c < plan.shared_copies && same_bytes(source, target)))
      existing.push_back(target);
  }
  for (const SessionFrame& frame : session.frames)
    for (const auto& [camera, image] : frame.images)
      if (fs::exists(image)) existing.push_back(image);
  if (!existing.empty()) {
    throw Error(ErrorCode::kFileWrite,
                fmt::format("{} exists{} (--overwrite replaces)", existing.front().string(),
                            existing.size() > 1
                                ? fmt::format(", and {} more of the files to write", existing.size() - 1)
                                : std::string()));
  }
}

// kChunk: what happened to each group the chunk developed (not those no camera wrote a frame of), for
// the merge.
void write_chunk(const RecordedTake& take, const TakePlan& plan,
                 const std::map<std::string, std::string>& names, const fs::path& record_path) {
  detail::ChunkRecord record;
  record.path = record_path;
  record.take = take.manifest;
  record.camera_names = names;
  for (const TakeFrameReport& frame_report : plan.report.frames) {
    if (frame_report.skipped && frame_report.failed_cameras.empty()) continue;  // nothing to develop
    detail::ChunkFrame chunk_frame{frame_report.id, {}, frame_report.failed_cameras, frame_report.seconds};
    for (const SessionFrame& frame : plan.session.frames)
      if (frame.id == frame_report.id)
        for (const auto& [camera, image] : frame.images)
          chunk_frame.written.push_back(camera);
    record.frames.push_back(std::move(chunk_frame));
  }
  detail::write_chunk_record(record);
}

// kMerge: the planned session's frames as the chunk records say they were developed; the thumbnails read
// back from each rig camera's first developed image (a float EXR: the same values the whole run kept).
void merge_chunks(const RecordedTake& take, const std::map<std::string, std::string>& names, TakePlan& plan,
                  const fs::path& out, std::map<std::string, image::Map>& thumbnails,
                  const Progress& progress) {
  const std::vector<detail::ChunkRecord> records = detail::read_chunk_records(out);
  std::map<int, std::pair<const detail::ChunkFrame*, const detail::ChunkRecord*>> developed;
  for (const detail::ChunkRecord& record : records) {
    if (fs::path(record.take) != take.manifest)
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("{}: a chunk of take {}, not of {}", record.path.string(), record.take.string(),
                              take.manifest.string()));
    if (record.camera_names != names)
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("{}: its cameras were matched otherwise than this merge's (--camera, --rig)",
                              record.path.string()));
    for (const detail::ChunkFrame& frame : record.frames) {
      const auto [at, inserted] = developed.emplace(frame.id, std::pair{&frame, &record});
      if (!inserted)
        throw Error(ErrorCode::kInvalidArgument,
                    fmt::format("frame {} is in two chunk records: {} and {} (remove the stale one)",
                                frame.id, at->second.second->path.string(), record.path.string()));
    }
  }
  std::vector<int> uncovered;
  auto frame = plan.session.frames.begin();
  std::size_t done = 0;
  for (TakeFrameReport& frame_report : plan.report.frames) {
    if (!frame_report.skipped) {
      SessionFrame& session_frame = *frame++;
      const auto chunk = developed.find(frame_report.id);
      if (chunk == developed.end()) {
        uncovered.push_back(frame_report.id);
        continue;
      }
      const auto& [chunk_frame, record] = chunk->second;
      frame_report.failed_cameras = chunk_frame->failed_cameras;
      frame_report.seconds = chunk_frame->seconds;
      std::map<std::string, fs::path> images;
      for (const std::string& camera : chunk_frame->written) {
        const auto image = session_frame.images.find(camera);
        if (image == session_frame.images.end() || !fs::is_regular_file(image->second))
          throw Error(
              ErrorCode::kFileNotFound,
              fmt::format("{}: frame {} camera {}: {} is not there", record->path.string(), frame_report.id,
                          camera,
                          image == session_frame.images.end() ? "its image" : image->second.string()));
        images.insert(*image);
        ++plan.report.images_written;
        if (!thumbnails.count(camera))
          thumbnails.emplace(camera, contact_thumbnail(image::read_map(image->second)));
      }
      session_frame.images = std::move(images);
      if (session_frame.images.empty()) frame_report.skipped = true;
    }
    if (progress) progress(frame_report, ++done, plan.report.frames.size());
  }
  if (!uncovered.empty()) {
    std::string list;
    for (std::size_t i = 0; i < uncovered.size() && i < 20; ++i)
      list += (i ? ", " : "") + std::to_string(uncovered[i]);
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{}: no chunk record covers frame(s) {}{} (run from-take --chunk on them first)",
                            (out / kTakeChunkFolder).string(), list, uncovered.size() > 20 ? ", …" : ""));
  }
  for (const detail::ChunkRecord& record : records)
    plan.report.chunks_merged.push_back(record.path);
}

}  // namespace

TakeSessionReport session_from_take(const RecordedTake& take, const TakeSessionOptions& options,
                                    const Progress& progress) {
  const fs::path out =
      fs::absolute(options.out_dir.empty() ? take.folder : options.out_dir).lexically_normal();
  RigCopy rig = read_rig(options.rig, out);
  const std::map<std::string, std::string> names =
      match_take_cameras(take.cameras, rig.cameras, options.camera_names);
  check_sizes(take, rig.cameras, names, options.rig);
  check_raw_folders(take, out);
  const std::map<std::string, image::Map> darks = read_dark_models(take, options.dark);
  const std::vector<const TakeGroup*> groups = select_groups(take, options.frames);
  TakePlan plan = plan_session(take, options, rig, names, groups, out);
  Session& session = plan.session;
  TakeSessionReport& report = plan.report;
  const fs::path contact_sheet = out / "previews" / "contact_sheet.png";
  std::vector<int> ids;
  for (const TakeGroup* group : groups)
    ids.push_back(group->index);
  const bool chunk = options.step == TakeSessionStep::kChunk;
  const fs::path record = chunk ? detail::chunk_record_path(out, ids) : fs::path();
  std::map<std::string, image::Map> thumbnails;  // rig camera → its first developed frame, for the sheet
  if (options.step == TakeSessionStep::kMerge) {
    if (!options.overwrite) {
      for (const fs::path& path : {session.manifest, contact_sheet})
        if (fs::exists(path))
          throw Error(ErrorCode::kFileWrite, fmt::format("{} exists (--overwrite replaces)", path.string()));
    }
    merge_chunks(take, names, plan, out, thumbnails, progress);
  } else {
    if (!options.overwrite) check_nothing_exists(plan, contact_sheet, record);
    // Write: the copies, the developed frames, the manifest (or the chunk record) last.
    fs::create_directories(out);
    for (std::size_t c = 0; c < plan.copies.size(); ++c) {
      const auto& [source, target] = plan.copies[c];
      if (!(chunk && c < plan.shared_copies && same_bytes(source, target))) copy_atomically(source, target);
    }
    develop_views(take, options, names, darks, session, report, thumbnails, progress);
  }
  session.frames.erase(std::remove_if(session.frames.begin(), session.frames.end(),
                                      [](const SessionFrame& frame) { return frame.images.empty(); }),
                       session.frames.end());
  report.camera_names = names;
  if (chunk) {
    write_chunk(take, plan, names, record);
    report.chunk_record = record;
    report.session = session;
    return report;
  }
  if (session.frames.empty())
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{}: no raw frame of the range could be developed (the first: {})",
                            take.manifest.string(), report.first_failure()));
  write_contact_sheet(session.cameras, thumbnails, contact_sheet);
  report.contact_sheet = contact_sheet;
  write_session(session);
  report.session = read_session(session.manifest);
  return report;
}

std::size_t TakeSessionReport::failures() const {
  std::size_t count = 0;
  for (const TakeFrameReport& frame : frames)
    count += frame.failed_cameras.size();
  return count;
}

std::string TakeSessionReport::first_failure() const {
  for (const TakeFrameReport& frame : frames)
    if (!frame.failed_cameras.empty()) return frame.failed_cameras.front().second;
  return {};
}

}  // namespace perfuse::capture
