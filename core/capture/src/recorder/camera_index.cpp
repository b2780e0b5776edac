// The per-camera index (camera_index.h).
#include "camera_index.h"

#include <fstream>

#include <fmt/format.h>

#include "perfuse/base/atomic_file.h"
#include "perfuse/base/error.h"

namespace fs = std::filesystem;

namespace perfuse::capture {

namespace {

std::string csv_quote(const std::string& text) {
  std::string out = "\"";
  for (char ch : text)
    out += ch == '"' ? std::string("\"\"") : std::string(1, ch);
  return out + "\"";
}

}  // namespace

void write_camera_index(const CameraReport& camera, const fs::path& out_dir) {
  const fs::path path = out_dir / camera.name / "index.csv";
  write_atomically(path, [&](const fs::path& temporary) {
    std::ofstream out(temporary);
    out << "record,frame_id,device_timestamp_ns,system_timestamp_ns,exposure_us,gain,temperature_c,status,"
           "reason,group,image,bytes,detail\n";
    for (std::size_t i = 0; i < camera.frames.size(); ++i) {
      const FrameRecord& f = camera.frames[i];
      out << i << ',' << (f.frame_id_known ? std::to_string(f.frame_id) : "") << ',' << f.device_timestamp_ns
          << ',' << f.system_timestamp_ns << ',' << fmt::format("{}", f.exposure_us) << ','
          << fmt::format("{}", f.gain) << ',' << (f.temperature_c ? fmt::format("{}", *f.temperature_c) : "")
          << ',' << (f.written ? "written" : "lost") << ',' << (f.loss ? loss_reason_name(*f.loss) : "")
          << ',' << f.group << ',' << f.image << ',' << f.bytes << ',' << csv_quote(f.detail) << '\n';
    }
    out.close();
    if (!out) throw Error(ErrorCode::kFileWrite, "cannot write camera index " + path.string());
  });
}

}  // namespace perfuse::capture
