// What a recording reports: its summary, the live status line, and the small parsers the CLI shares.
#include <algorithm>
#include <cctype>
#include <map>

#include <fmt/format.h>

#include "perfuse/base/error.h"
#include "perfuse/capture/recorder.h"

namespace perfuse::capture {

bool RecordingResult::complete() const {
  for (const CameraReport& camera : cameras) {
    if (camera.lost > 0 || !camera.error.empty()) return false;
  }
  return write_error.empty();
}

std::string RecordingResult::summary() const {
  std::string out = fmt::format(
      "recorded {:.1f} s (+{:.1f} s writing what was in RAM), stop: {}, {} frame "
      "groups, {:.1f} MB written\n",
      seconds, drain_seconds, stop_reason, groups.size(), double(bytes_written) / 1e6);
  for (const CameraReport& camera : cameras) {
    std::map<std::string, std::uint64_t> by_reason;
    for (const FrameRecord& frame : camera.frames) {
      if (frame.loss) by_reason[loss_reason_name(*frame.loss)] += 1;
    }
    std::string reasons;
    for (const auto& [reason, count] : by_reason)
      reasons += fmt::format(" {} {}", reason, count);
    out += fmt::format("  camera {}: {} written, {} lost{}{}\n", camera.name, camera.written, camera.lost,
                       reasons.empty() ? "" : " (" + reasons.substr(1) + ")",
                       camera.error.empty() ? "" : "; failed: " + camera.error);
  }
  std::uint64_t max_skew = 0;
  for (const FrameGroup& group : groups)
    max_skew = std::max(max_skew, group.skew_ns);
  out += fmt::format("  largest skew within a group {:.3f} ms; ring buffer peak {} of {} frames\n",
                     max_skew / 1e6, max_buffer_slots_used, buffer_slots);
  if (!write_error.empty()) out += "  write failure: " + write_error + "\n";
  return out;
}

std::string format_status_line(const RecorderStatus& status) {
  std::string out = fmt::format("{:6.1f} s", status.elapsed_s);
  for (std::size_t c = 0; c < status.cameras.size(); ++c) {
    out += fmt::format(" | {} {:.1f} fps", status.cameras[c], status.fps[c]);
  }
  const double fill =
      status.buffer_slots ? 100.0 * double(status.buffer_used_slots) / double(status.buffer_slots) : 0.0;
  out += fmt::format(" | buffer {:.0f}% | write {:.0f} MB/s | lost {}", fill, status.write_mb_s, status.lost);
  return out;
}

std::string camera_folder_name(const std::string& id) {
  std::string out;
  for (char ch : id) {
    const bool keep = std::isalnum(static_cast<unsigned char>(ch)) || ch == '.' || ch == '-' || ch == '_';
    out += keep ? ch : '_';
  }
  return out.empty() ? "camera" : out;
}

std::uint64_t parse_byte_size(const std::string& text, const std::string& what) {
  std::size_t used = 0;
  double value = 0;
  try {
    value = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  std::string suffix = text.substr(used);
  if (!suffix.empty() && (suffix.back() == 'B' || suffix.back() == 'b')) suffix.pop_back();
  if (!suffix.empty() && (suffix.back() == 'i')) suffix.pop_back();
  double scale = 0;
  if (suffix.empty())
    scale = 1;
  else if (suffix == "k" || suffix == "K")
    scale = 1024.0;
  else if (suffix == "m" || suffix == "M")
    scale = 1024.0 * 1024;
  else if (suffix == "g" || suffix == "G")
    scale = 1024.0 * 1024 * 1024;
  else if (suffix == "t" || suffix == "T")
    scale = 1024.0 * 1024 * 1024 * 1024;
  if (used == 0 || scale == 0 || !(value > 0)) {
    throw Error(ErrorCode::kInvalidArgument,
                what + " " + text + ": expected a size in bytes such as 8G, 512M, 64k or 1000000");
  }
  return std::uint64_t(value * scale);
}

}  // namespace perfuse::capture
