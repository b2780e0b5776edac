// Internal to core/capture/src/session: the chunk records of `session from-take` (take_session.h). A
// farm task develops one frame range of a take (TakeSessionStep::kChunk) and writes what happened to each
// of its frame groups to OUT/chunks/from_take_FIRST-LAST.json; the merge step (kMerge) reads them all and
// writes the one manifest, so no two tasks ever write the same manifest.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace perfuse::capture::detail {

// One frame group of a chunk.
struct ChunkFrame {
  int id = 0;
  std::vector<std::string> written;  // rig cameras whose developed image was written
  // Recorder camera and error of each raw frame that could not be developed (TakeFrameReport).
  std::vector<std::pair<std::string, std::string>> failed_cameras;
  double seconds = 0;
};

struct ChunkRecord {
  std::filesystem::path path;                       // the record's file
  std::filesystem::path take;                       // the take's session.json, absolute
  std::map<std::string, std::string> camera_names;  // recorder → rig
  std::vector<ChunkFrame> frames;                   // in id order
};

// OUT/chunks/from_take_FIRST-LAST.json (ids zero-padded to 4) for a chunk of `ids` (not empty, sorted).
std::filesystem::path chunk_record_path(const std::filesystem::path& out, const std::vector<int>& ids);

// Writes record.path atomically (schema "perfuse.take_chunk", version 1).
void write_chunk_record(const ChunkRecord& record);

// Every OUT/chunks/*.json, in name order, read strictly: Error(kInvalidArgument) naming the file and key.
std::vector<ChunkRecord> read_chunk_records(const std::filesystem::path& out);

}  // namespace perfuse::capture::detail
