// perfuse/base/input_limits.h — what an input file may declare before Perfuse allocates for it.
//
// A file from a camera, a vendor or another studio's pipeline can declare anything in a few bytes: a
// 20-byte PPM header asks for 99999 × 99999 pixels. Every reader checks what its file declares against
// these limits before allocating for it, and fails with perfuse::Error(kFileRead) naming the file, what it
// declares and the limit (and the variable that sets it), so std::bad_alloc never reaches a user.
//
// The defaults fit a 24 GiB workstation with headroom (docs/input_formats.md): reading an image holds its
// decoded floats about twice (the file's interleaved pixels, then the map's planes), so the image limit
// of 4 GiB costs at most ~8 GiB; a text file read whole turns into at most a few times its size.
// Each limit is read from its environment variable at every check (a byte count, optionally with the
// suffix K, M, G or T, binary multiples: PERFUSE_MAX_IMAGE_BYTES=16G); a malformed value is an error
// naming the variable.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

namespace perfuse {

struct InputLimits {
  // PERFUSE_MAX_IMAGE_BYTES: one image decoded as float, width × height × channels × 4 bytes.
  std::uint64_t image_bytes = std::uint64_t(4) << 30;
  // PERFUSE_MAX_TEXT_BYTES: a text input read whole: a mesh (OBJ, PLY), a CSV table, spectrum or curve, a
  // CGATS chart, a camera rig (COLMAP text, OpenCV YAML).
  std::uint64_t text_bytes = std::uint64_t(2) << 30;
  // PERFUSE_MAX_JSON_BYTES: a JSON document: a session or take manifest, rig.json, camera.json, chart
  // samples, skin parameters (a parsed JSON value takes several times its text).
  std::uint64_t json_bytes = std::uint64_t(256) << 20;
  // PERFUSE_MAX_COLUMNS: the columns of one table or curve (a CSV header row).
  std::uint64_t columns = std::uint64_t(1) << 16;
  // PERFUSE_MAX_TABLE_BYTES: the values of one table or curve, rows × columns × 8 bytes (a JSON curve
  // whose rows name different expressions has as many columns as names, and every row gets each).
  std::uint64_t table_bytes = std::uint64_t(4) << 30;
};

// The limits now in force: the defaults above, each replaced by its variable when set.
InputLimits input_limits();

// Each throws Error(kFileRead) naming `origin` (a file name, or what the text came from), what it
// declares and the limit when the declaration is over it.
void check_image_size(std::string_view origin, std::int64_t width, std::int64_t height,
                      std::int64_t channels);
void check_column_count(std::string_view origin, std::uint64_t columns);
void check_table_size(std::string_view origin, std::uint64_t rows, std::uint64_t columns);
// The size of the file at `path` (as the file system reports it) against the text or the JSON limit.
// A path that does not exist or cannot be measured passes: the reader reports that in its own words.
void check_text_file_size(const std::filesystem::path& path);
void check_json_file_size(const std::filesystem::path& path);

// "1.5 GiB", "512 MiB", "20 bytes": a byte count for a message.
std::string byte_size_text(std::uint64_t bytes);

}  // namespace perfuse
