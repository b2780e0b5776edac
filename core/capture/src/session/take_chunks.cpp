// The chunk records of `session from-take` (take_chunks.h).
#include "take_chunks.h"

#include <algorithm>
#include <cassert>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "manifest_json.h"
#include "perfuse/base/atomic_file.h"
#include "perfuse/base/error.h"
#include "perfuse/capture/take_session.h"

namespace perfuse::capture::detail {

namespace fs = std::filesystem;

constexpr int kChunkSchemaVersion = 1;

fs::path chunk_record_path(const fs::path& out, const std::vector<int>& ids) {
  assert(!ids.empty() && "a chunk has frames");
  return out / kTakeChunkFolder / fmt::format("from_take_{:04d}-{:04d}.json", ids.front(), ids.back());
}

void write_chunk_record(const ChunkRecord& record) {
  nlohmann::ordered_json doc;
  doc["schema"] = kTakeChunkSchema;
  doc["schema_version"] = kChunkSchemaVersion;
  doc["take"] = record.take.string();
  doc["cameras"] = record.camera_names;
  doc["frames"] = nlohmann::ordered_json::array();
  for (const ChunkFrame& frame : record.frames) {
    nlohmann::ordered_json failed = nlohmann::ordered_json::array();
    for (const auto& [camera, error] : frame.failed_cameras)
      failed.push_back({{"camera", camera}, {"error", error}});
    doc["frames"].push_back(
        {{"id", frame.id}, {"written", frame.written}, {"failed", failed}, {"seconds", frame.seconds}});
  }
  fs::create_directories(record.path.parent_path());
  write_text_atomically(record.path, doc.dump(2) + "\n");
}

namespace {

ChunkRecord parse_chunk_record(const fs::path& path) {
  const json doc = read_manifest_json(path);
  if (!doc.is_object() || string_at(doc, "schema", "", path) != kTakeChunkSchema)
    bad(path, fmt::format("not a from-take chunk record (expected schema \"{}\")", kTakeChunkSchema));
  if (integer_at(doc, "schema_version", "", path, 1, 1000) != kChunkSchemaVersion)
    bad(path, fmt::format("schema_version: expected {}", kChunkSchemaVersion));
  ChunkRecord record;
  record.path = path;
  record.take = string_at(doc, "take", "", path);
  const json& cameras = required(doc, "cameras", "", path);
  if (!cameras.is_object()) bad(path, "cameras: expected an object of recorder camera → rig camera");
  for (const auto& [take_name, rig_name] : cameras.items())
    record.camera_names[take_name] = string_value(rig_name, "cameras." + take_name, path);
  const json& frames = required(doc, "frames", "", path);
  if (!frames.is_array()) bad(path, "frames: expected an array");
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const std::string where = fmt::format("frames[{}]", i);
    ChunkFrame frame;
    frame.id = static_cast<int>(integer_at(frames[i], "id", where, path, 0, 1 << 30));
    const json& written = required(frames[i], "written", where, path);
    if (!written.is_array()) bad(path, where + ".written: expected an array of rig cameras");
    for (std::size_t c = 0; c < written.size(); ++c)
      frame.written.push_back(string_value(written[c], fmt::format("{}.written[{}]", where, c), path));
    const json& failed = required(frames[i], "failed", where, path);
    if (!failed.is_array()) bad(path, where + ".failed: expected an array");
    for (std::size_t c = 0; c < failed.size(); ++c) {
      const std::string at = fmt::format("{}.failed[{}]", where, c);
      frame.failed_cameras.emplace_back(string_at(failed[c], "camera", at, path),
                                        string_at(failed[c], "error", at, path));
    }
    frame.seconds = number_at(frames[i], "seconds", where, path);
    record.frames.push_back(std::move(frame));
  }
  return record;
}

}  // namespace

std::vector<ChunkRecord> read_chunk_records(const fs::path& out) {
  std::vector<fs::path> paths;
  std::error_code error;
  for (const fs::directory_entry& entry : fs::directory_iterator(out / kTakeChunkFolder, error))
    if (entry.is_regular_file() && entry.path().extension() == ".json" &&
        entry.path().filename().string().front() != '.')
      paths.push_back(entry.path());
  std::sort(paths.begin(), paths.end());
  std::vector<ChunkRecord> records;
  for (const fs::path& path : paths) {
    try {
      records.push_back(parse_chunk_record(path));
    } catch (const json::exception& e) {
      bad(path, fmt::format("unexpected content: {}", e.what()));
    }
  }
  return records;
}

}  // namespace perfuse::capture::detail
