#include "perfuse/base/input_limits.h"

#include <cstdint>
#include <cstdlib>
#include <system_error>

#include <fmt/format.h>

#include "perfuse/base/error.h"

namespace perfuse {

namespace {

constexpr const char* kImageVariable = "PERFUSE_MAX_IMAGE_BYTES";
constexpr const char* kTextVariable = "PERFUSE_MAX_TEXT_BYTES";
constexpr const char* kJsonVariable = "PERFUSE_MAX_JSON_BYTES";
constexpr const char* kColumnsVariable = "PERFUSE_MAX_COLUMNS";
constexpr const char* kTableVariable = "PERFUSE_MAX_TABLE_BYTES";

// The value of `variable` (digits, then an optional K, M, G or T: binary multiples), or `fallback`.
std::uint64_t limit_from_environment(const char* variable, std::uint64_t fallback, bool bytes) {
  const char* text = std::getenv(variable);
  if (!text || !*text) return fallback;
  const std::string_view value(text);
  std::uint64_t number = 0;
  std::size_t i = 0;
  for (; i < value.size() && value[i] >= '0' && value[i] <= '9'; ++i) {
    const std::uint64_t digit = std::uint64_t(value[i] - '0');
    if (number > (UINT64_MAX - digit) / 10) break;
    number = number * 10 + digit;
  }
  int shift = -1;
  if (i > 0 && i == value.size()) {
    shift = 0;
  } else if (bytes && i > 0 && i + 1 == value.size()) {
    const std::string_view suffixes = "KMGT";
    const std::size_t k = suffixes.find(char(value[i] & ~0x20));  // either case
    if (k != std::string_view::npos) shift = 10 * int(k + 1);
  }
  if (shift < 0 || number == 0 || (shift > 0 && number > (UINT64_MAX >> shift))) {
    throw Error(
        ErrorCode::kInvalidArgument,
        fmt::format("{} is \"{}\", expected a positive {}", variable, value,
                    bytes ? "byte count (digits, optionally followed by K, M, G or T)" : "whole number"));
  }
  return number << shift;
}

void check_file_size(const std::filesystem::path& path, std::uint64_t limit, const char* variable,
                     const char* kind) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return;
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec || size <= limit) return;
  throw Error(
      ErrorCode::kFileRead,
      fmt::format("{}: the file is {} ({} bytes), more than the limit of {} for a {} input read whole "
                  "(set {} to raise it)",
                  path.string(), byte_size_text(size), size, byte_size_text(limit), kind, variable));
}

}  // namespace

InputLimits input_limits() {
  const InputLimits defaults;
  InputLimits limits;
  limits.image_bytes = limit_from_environment(kImageVariable, defaults.image_bytes, true);
  limits.text_bytes = limit_from_environment(kTextVariable, defaults.text_bytes, true);
  limits.json_bytes = limit_from_environment(kJsonVariable, defaults.json_bytes, true);
  limits.columns = limit_from_environment(kColumnsVariable, defaults.columns, false);
  limits.table_bytes = limit_from_environment(kTableVariable, defaults.table_bytes, true);
  return limits;
}

std::string byte_size_text(std::uint64_t bytes) {
  static const char* const kUnits[] = {"KiB", "MiB", "GiB", "TiB", "PiB", "EiB"};
  if (bytes < 1024) return fmt::format("{} bytes", bytes);
  double value = double(bytes) / 1024;
  int unit = 0;
  while (value >= 1024 && unit < 5) {
    value /= 1024;
    ++unit;
  }
  return value == double(std::uint64_t(value)) ? fmt::format("{} {}", std::uint64_t(value), kUnits[unit])
                                               : fmt::format("{:.1f} {}", value, kUnits[unit]);
}

void check_image_size(std::string_view origin, std::int64_t width, std::int64_t height,
                      std::int64_t channels) {
  const std::uint64_t limit = input_limits().image_bytes;
  // In floating point: width × height × channels × 4 cannot overflow there, and the limit is far below 2^53.
  const double bytes = double(width) * double(height) * double(channels) * 4.0;
  if (width > 0 && height > 0 && channels > 0 && bytes <= double(limit)) return;
  if (width <= 0 || height <= 0 || channels <= 0) {
    throw Error(ErrorCode::kFileRead, fmt::format("{}: declares {} x {} pixels of {} channels, expected at "
                                                  "least one pixel and one channel",
                                                  origin, width, height, channels));
  }
  throw Error(
      ErrorCode::kFileRead,
      fmt::format("{}: declares {} x {} pixels of {} channel{} ({} as float), more than the limit of {} "
                  "for one image (set {} to raise it)",
                  origin, width, height, channels, channels == 1 ? "" : "s",
                  byte_size_text(bytes >= 1.8e19 ? UINT64_MAX : std::uint64_t(bytes)), byte_size_text(limit),
                  kImageVariable));
}

void check_column_count(std::string_view origin, std::uint64_t columns) {
  const std::uint64_t limit = input_limits().columns;
  if (columns <= limit) return;
  throw Error(ErrorCode::kFileRead,
              fmt::format("{}: declares {} columns, more than the limit of {} (set {} to raise it)", origin,
                          columns, limit, kColumnsVariable));
}

void check_table_size(std::string_view origin, std::uint64_t rows, std::uint64_t columns) {
  const std::uint64_t limit = input_limits().table_bytes;
  const double bytes = double(rows) * double(columns) * 8.0;
  if (bytes <= double(limit)) return;
  throw Error(
      ErrorCode::kFileRead,
      fmt::format("{}: declares {} rows of {} columns ({} as double), more than the limit of {} for one "
                  "table (set {} to raise it)",
                  origin, rows, columns, byte_size_text(bytes >= 1.8e19 ? UINT64_MAX : std::uint64_t(bytes)),
                  byte_size_text(limit), kTableVariable));
}

void check_text_file_size(const std::filesystem::path& path) {
  check_file_size(path, input_limits().text_bytes, kTextVariable, "text");
}

void check_json_file_size(const std::filesystem::path& path) {
  check_file_size(path, input_limits().json_bytes, kJsonVariable, "JSON");
}

}  // namespace perfuse
