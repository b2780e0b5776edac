// The recorder's take manifest, session.json (schema perfuse.capture.session, docs/capture_recorder.md),
// read strictly for `perfuse session from-take`.
#include <algorithm>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "manifest_json.h"
#include "perfuse/base/error.h"
#include "perfuse/capture/raw_development.h"
#include "perfuse/capture/take_session.h"

namespace perfuse::capture {

namespace {

using json = nlohmann::json;
namespace fs = std::filesystem;

using detail::bad;
using detail::integer_at;
using detail::number_at;
using detail::required;

TakeCamera parse_camera(const json& entry, const std::string& where, const fs::path& manifest) {
  TakeCamera camera;
  camera.name = detail::string_at(entry, "name", where, manifest);
  if (camera.name.empty() || camera.name.find('/') != std::string::npos || camera.name == "." ||
      camera.name == "..")
    bad(manifest, fmt::format("{}.name \"{}\": expected a folder name", where, camera.name));
  camera.serial = detail::string_at(entry, "serial", where, manifest);
  camera.pixel_format = detail::string_at(entry, "pixel_format", where, manifest);
  camera.significant_bits = static_cast<int>(integer_at(entry, "significant_bits", where, manifest, 1, 16));
  const std::string storage = detail::string_at(entry, "storage", where, manifest);
  if (storage != "tiff-uint16-raw")
    bad(manifest, fmt::format("{}.storage is \"{}\", expected \"tiff-uint16-raw\"", where, storage));
  const json& region = required(entry, "region", where, manifest);
  if (!region.is_array() || region.size() != 4 ||
      !std::all_of(region.begin(), region.end(), [](const json& v) { return v.is_number_integer(); }))
    bad(manifest, fmt::format("{}.region must be [x, y, width, height] (integers)", where));
  camera.width = region[2].get<int>(), camera.height = region[3].get<int>();
  if (camera.width < 1 || camera.height < 1)
    bad(manifest,
        fmt::format("{}.region is {} x {}, expected a positive size", where, camera.width, camera.height));
  camera.exposure_us = number_at(entry, "exposure_us", where, manifest);
  camera.gain = number_at(entry, "gain", where, manifest);
  try {
    bayer_pattern(camera.pixel_format);
  } catch (const Error& error) {
    bad(manifest, fmt::format("{}.pixel_format: {}", where, error.what()));
  }
  return camera;
}

TakeFrame parse_frame(const json& entry, const std::string& where, const fs::path& folder,
                      const fs::path& manifest) {
  TakeFrame frame;
  const json& image = required(entry, "image", where, manifest);
  if (image.is_string()) {
    frame.image = detail::confined_path(image, where + ".image", folder, "take folder", manifest);
  } else if (image.is_null()) {
    if (entry.contains("lost") && entry["lost"].is_string()) frame.lost = entry["lost"].get<std::string>();
  } else {
    bad(manifest, fmt::format("{}.image must be a string or null, got {}", where, image.type_name()));
  }
  frame.exposure_us = number_at(entry, "exposure_us", where, manifest);
  frame.gain = number_at(entry, "gain", where, manifest);
  const json& temperature = required(entry, "temperature_c", where, manifest);
  if (temperature.is_number()) {
    frame.temperature_c = temperature.get<double>();
  } else if (!temperature.is_null()) {
    bad(manifest,
        fmt::format("{}.temperature_c must be a number or null, got {}", where, temperature.type_name()));
  }
  if (entry.contains("frame_id") && entry["frame_id"].is_number_integer())
    frame.frame_id = entry["frame_id"].get<std::int64_t>();
  return frame;
}

RecordedTake parse_take(const json& doc, const fs::path& folder, const fs::path& manifest) {
  if (!doc.is_object()) bad(manifest, "expected a JSON object");
  detail::check_schema(doc, manifest, kTakeSchema, 1, [](const std::string& found) {
    return std::string(" (a take written by perfuse capture record)") +
           (found == kSessionSchema ? ": this is already a session manifest" : "");
  });
  RecordedTake take;
  take.folder = folder, take.manifest = manifest;
  take.kind = detail::string_at(doc, "kind", "", manifest);
  if (take.kind == "dark") {
    bad(manifest,
        "kind is \"dark\": this is a dark series (lens-cap frames), not a take of a subject; fit the dark "
        "model from it with `perfuse dark fit` (its dark_series.csv lists the frames and temperatures) and "
        "pass that to from-take with --dark");
  }
  if (take.kind != "record") bad(manifest, fmt::format("kind is \"{}\", expected \"record\"", take.kind));
  const json& cameras = required(doc, "cameras", "", manifest);
  if (!cameras.is_array() || cameras.empty()) bad(manifest, "cameras must be a non-empty array");
  for (std::size_t i = 0; i < cameras.size(); ++i) {
    TakeCamera camera = parse_camera(cameras[i], fmt::format("cameras[{}]", i), manifest);
    if (take.find_camera(camera.name))
      bad(manifest, fmt::format("cameras[{}].name \"{}\" is given twice", i, camera.name));
    take.cameras.push_back(std::move(camera));
  }
  const json& frames = required(doc, "frames", "", manifest);
  if (!frames.is_array()) bad(manifest, fmt::format("frames must be an array, got {}", frames.type_name()));
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const std::string where = fmt::format("frames[{}]", i);
    TakeGroup group;
    group.index = static_cast<int>(integer_at(frames[i], "index", where, manifest, 0, 1 << 30));
    if (group.index != static_cast<int>(i))
      bad(manifest, fmt::format("{}.index is {}, expected {} (groups in order)", where, group.index, i));
    const json& members = required(frames[i], "cameras", where, manifest);
    if (!members.is_object())
      bad(manifest, fmt::format("{}.cameras must be an object, got {}", where, members.type_name()));
    for (const auto& item : members.items()) {
      const std::string key = where + ".cameras." + item.key();
      if (!take.find_camera(item.key()))
        bad(manifest, fmt::format("{}: no camera \"{}\" in cameras", key, item.key()));
      if (item.value().is_null()) continue;
      if (!item.value().is_object())
        bad(manifest, fmt::format("{} must be an object or null, got {}", key, item.value().type_name()));
      group.cameras[item.key()] = parse_frame(item.value(), key, folder, manifest);
    }
    take.frames.push_back(std::move(group));
  }
  return take;
}

}  // namespace

const TakeCamera* RecordedTake::find_camera(const std::string& name) const {
  for (const TakeCamera& camera : cameras)
    if (camera.name == name) return &camera;
  return nullptr;
}

RecordedTake read_recorded_take(const fs::path& path) {
  const fs::path manifest = detail::find_manifest(path, kTakeManifestName, [&] {
    const bool session = fs::is_directory(path) && fs::exists(path / kSessionManifestName);
    return fmt::format(
        "(a take is the folder perfuse capture record wrote, with {}){}", kTakeManifestName,
        session ? fmt::format("; {} holds a {}: it is a session already", path.string(), kSessionManifestName)
                : "");
  });
  return detail::parse_manifest(manifest, parse_take);
}

}  // namespace perfuse::capture
