// The session manifest, session.json (docs/capture_recorder.md): what `perfuse session …` reads.
#include <chrono>
#include <ctime>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "perfuse/base/atomic_file.h"
#include "perfuse/base/error.h"
#include "perfuse/capture/recorder.h"

namespace perfuse::capture {

namespace {

constexpr const char* kSchema = "perfuse.capture.session";
constexpr int kSchemaVersion = 1;

nlohmann::ordered_json optional_number(const std::optional<double>& value) {
  return value ? nlohmann::ordered_json(*value) : nlohmann::ordered_json(nullptr);
}

std::string utc_now() {
  const std::time_t now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm utc{};
  gmtime_r(&now, &utc);
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%SZ", &utc);
  return text;
}

nlohmann::ordered_json camera_json(const CameraReport& camera) {
  const FrameFormat& format = camera.state.format;
  std::map<std::string, std::uint64_t> lost_by_reason;
  for (const FrameRecord& frame : camera.frames) {
    if (frame.loss) lost_by_reason[loss_reason_name(*frame.loss)] += 1;
  }
  return {
      {"name", camera.name},
      {"id", camera.info.id},
      {"vendor", camera.info.vendor},
      {"model", camera.info.model},
      {"serial", camera.info.serial},
      {"address", camera.info.address},
      {"protocol", camera.info.protocol},
      {"region", {format.region.x, format.region.y, format.region.width, format.region.height}},
      {"pixel_format", format.pixel_format},
      {"significant_bits", format.significant_bits},
      {"storage", "tiff-uint16-raw"},
      {"exposure_us", camera.state.exposure_us},
      {"gain", camera.state.gain},
      {"frame_rate_hz", camera.state.frame_rate_hz},
      {"trigger", trigger_mode_name(camera.state.trigger)},
      {"trigger_source", camera.state.trigger_source},
      {"index", camera.name + "/index.csv"},
      {"frames_produced", camera.frames.size()},
      {"frames_written", camera.written},
      {"frames_lost", camera.lost},
      {"lost_by_reason", lost_by_reason},
      {"transport",
       {{"completed", camera.counters.completed},
        {"failed", camera.counters.failed},
        {"underruns", camera.counters.underruns},
        {"duplicates_ignored", camera.duplicates_ignored}}},
      {"error",
       camera.error.empty() ? nlohmann::ordered_json(nullptr) : nlohmann::ordered_json(camera.error)},
  };
}

nlohmann::ordered_json frame_json(const FrameRecord& frame) {
  nlohmann::ordered_json out = {
      {"frame_id",
       frame.frame_id_known ? nlohmann::ordered_json(frame.frame_id) : nlohmann::ordered_json(nullptr)},
      {"device_timestamp_ns", frame.device_timestamp_ns ? nlohmann::ordered_json(frame.device_timestamp_ns)
                                                        : nlohmann::ordered_json(nullptr)},
      {"system_timestamp_ns", frame.system_timestamp_ns ? nlohmann::ordered_json(frame.system_timestamp_ns)
                                                        : nlohmann::ordered_json(nullptr)},
      {"exposure_us", frame.exposure_us},
      {"gain", frame.gain},
      {"temperature_c", optional_number(frame.temperature_c)},
  };
  if (frame.written) {
    out["image"] = frame.image;
  } else {
    out["image"] = nullptr;
    out["lost"] = loss_reason_name(*frame.loss);
    out["detail"] = frame.detail;
  }
  return out;
}

}  // namespace

std::string session_manifest_json(const RecordingResult& result, const RecorderOptions& options) {
  nlohmann::ordered_json manifest;
  manifest["schema"] = kSchema;
  manifest["schema_version"] = kSchemaVersion;
  manifest["kind"] = options.kind;
  manifest["created_utc"] = utc_now();
  manifest["tool"] = options.tool_version.empty() ? "perfuse" : options.tool_version;
  manifest["request"] = {
      {"fps", options.fps},
      {"frames", options.frames ? nlohmann::ordered_json(*options.frames) : nlohmann::ordered_json(nullptr)},
      {"seconds",
       options.seconds ? nlohmann::ordered_json(*options.seconds) : nlohmann::ordered_json(nullptr)},
      {"buffer_bytes", options.buffer_bytes},
  };
  std::uint64_t written = 0, lost = 0, max_skew = 0;
  manifest["cameras"] = nlohmann::ordered_json::array();
  for (const CameraReport& camera : result.cameras) {
    manifest["cameras"].push_back(camera_json(camera));
    written += camera.written;
    lost += camera.lost;
  }
  manifest["frames"] = nlohmann::ordered_json::array();
  for (std::size_t g = 0; g < result.groups.size(); ++g) {
    const FrameGroup& group = result.groups[g];
    max_skew = std::max(max_skew, group.skew_ns);
    nlohmann::ordered_json cameras = nlohmann::ordered_json::object();
    for (std::size_t c = 0; c < result.cameras.size(); ++c) {
      const std::int64_t index = group.frames[c];
      cameras[result.cameras[c].name] = index < 0 ? nlohmann::ordered_json(nullptr)
                                                  : frame_json(result.cameras[c].frames[std::size_t(index)]);
    }
    manifest["frames"].push_back(
        {{"index", g}, {"time_ns", group.time_ns}, {"skew_ns", group.skew_ns}, {"cameras", cameras}});
  }
  // Lost frames that belong to no group (no timestamp: never arrived, underruns, owed by a failed camera).
  manifest["lost_ungrouped"] = nlohmann::ordered_json::array();
  for (const CameraReport& camera : result.cameras) {
    for (const FrameRecord& frame : camera.frames) {
      if (!frame.written && frame.group < 0) {
        nlohmann::ordered_json entry = frame_json(frame);
        entry["camera"] = camera.name;
        manifest["lost_ungrouped"].push_back(entry);
      }
    }
  }
  manifest["summary"] = {
      {"stop_reason", result.stop_reason},
      {"complete", result.complete()},
      {"seconds", result.seconds},
      {"drain_seconds", result.drain_seconds},
      {"groups", result.groups.size()},
      {"frames_written", written},
      {"frames_lost", lost},
      {"bytes_written", result.bytes_written},
      {"max_skew_ns", max_skew},
      {"buffer_slots", result.buffer_slots},
      {"buffer_peak_slots", result.max_buffer_slots_used},
      {"write_error", result.write_error.empty() ? nlohmann::ordered_json(nullptr)
                                                 : nlohmann::ordered_json(result.write_error)},
  };
  return manifest.dump(2) + "\n";
}

std::filesystem::path write_session_manifest(const RecordingResult& result, const RecorderOptions& options) {
  const std::filesystem::path path = options.out_dir / "session.json";
  const std::string text = session_manifest_json(result, options);
  write_atomically(path, [&](const std::filesystem::path& temporary) {
    std::FILE* file = std::fopen(temporary.c_str(), "wb");
    if (!file) throw Error(ErrorCode::kFileWrite, "cannot create session manifest " + path.string());
    const bool ok = std::fwrite(text.data(), 1, text.size(), file) == text.size();
    if (std::fclose(file) != 0 || !ok) {
      throw Error(ErrorCode::kFileWrite, "cannot write session manifest " + path.string() + " (disk full?)");
    }
  });
  return path;
}

}  // namespace perfuse::capture
