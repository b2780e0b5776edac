// The strict JSON reading both manifest readers share; the contract is in manifest_json.h.
#include "manifest_json.h"

#include <algorithm>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "perfuse/base/error.h"
#include "perfuse/base/input_limits.h"

namespace perfuse::capture::detail {

namespace fs = std::filesystem;

void bad(const fs::path& manifest, const std::string& message) {
  throw Error(ErrorCode::kInvalidArgument, fmt::format("{}: {}", manifest.string(), message));
}

json read_manifest_json(const fs::path& manifest) {
  check_json_file_size(manifest);
  std::ifstream in(manifest);
  std::stringstream text;
  text << in.rdbuf();
  if (!in) throw Error(ErrorCode::kFileRead, manifest.string() + ": cannot be read");
  try {
    return json::parse(text.str());
  } catch (const json::exception& e) {
    bad(manifest, fmt::format("not valid JSON ({})", e.what()));
  }
}

fs::path find_manifest(const fs::path& path, const std::string& name,
                       const std::function<std::string()>& why) {
  const fs::path manifest = fs::is_directory(path) ? path / name : path;
  if (!fs::exists(manifest))
    throw Error(ErrorCode::kFileNotFound, fmt::format("{}: no such file {}", manifest.string(), why()));
  return fs::absolute(manifest).lexically_normal();
}

void check_schema(const json& doc, const fs::path& manifest, const std::string& schema, int version,
                  const std::function<std::string(const std::string& found)>& note) {
  const std::string found = string_at(doc, "schema", "", manifest);
  if (found != schema)
    bad(manifest, fmt::format("schema is \"{}\", expected \"{}\"{}", found, schema, note(found)));
  const auto found_version = integer_at(doc, "schema_version", "", manifest, 1, 1 << 30);
  if (found_version > version) {
    bad(manifest,
        fmt::format("schema_version {} is newer than this Perfuse reads ({})", found_version, version));
  }
}

std::string key_name(const std::string& where, const std::string& key) {
  return where.empty() ? key : where + "." + key;
}

const json& required(const json& object, const std::string& key, const std::string& where,
                     const fs::path& manifest) {
  if (!object.is_object())
    bad(manifest, fmt::format("{} must be an object, got {}", where.empty() ? "the document" : where,
                              object.type_name()));
  if (!object.contains(key)) bad(manifest, fmt::format("missing key {}", key_name(where, key)));
  return object.at(key);
}

std::string string_value(const json& value, const std::string& key, const fs::path& manifest) {
  if (!value.is_string()) bad(manifest, fmt::format("{} must be a string, got {}", key, value.type_name()));
  return value.get<std::string>();
}

double number_value(const json& value, const std::string& key, const fs::path& manifest) {
  if (!value.is_number()) bad(manifest, fmt::format("{} must be a number, got {}", key, value.type_name()));
  return value.get<double>();
}

std::int64_t integer_value(const json& value, const std::string& key, std::int64_t low, std::int64_t high,
                           const fs::path& manifest) {
  if (!value.is_number_integer())
    bad(manifest, fmt::format("{} must be an integer, got {}", key, value.type_name()));
  const auto number = value.get<std::int64_t>();
  if (number < low || number > high)
    bad(manifest, fmt::format("{} is {}, expected {} … {}", key, number, low, high));
  return number;
}

std::string string_at(const json& object, const std::string& key, const std::string& where,
                      const fs::path& manifest) {
  return string_value(required(object, key, where, manifest), key_name(where, key), manifest);
}

double number_at(const json& object, const std::string& key, const std::string& where,
                 const fs::path& manifest) {
  return number_value(required(object, key, where, manifest), key_name(where, key), manifest);
}

std::int64_t integer_at(const json& object, const std::string& key, const std::string& where,
                        const fs::path& manifest, std::int64_t low, std::int64_t high) {
  return integer_value(required(object, key, where, manifest), key_name(where, key), low, high, manifest);
}

fs::path confined_path(const json& value, const std::string& key, const fs::path& folder,
                       const std::string& folder_word, const fs::path& manifest) {
  const std::string text = string_value(value, key, manifest);
  const fs::path relative(text);
  if (text.empty())
    bad(manifest, fmt::format("{} is empty, expected a path inside the {}", key, folder_word));
  if (relative.is_absolute()) {
    bad(manifest,
        fmt::format("{} \"{}\" is absolute, expected a path relative to the {}", key, text, folder_word));
  }
  for (const fs::path& part : relative) {
    if (part == "..") bad(manifest, fmt::format("{} \"{}\" leaves the {}", key, text, folder_word));
  }
  const fs::path full = folder / relative;
  // weakly_canonical resolves the symlinks of the part that exists, so a link out is caught even when
  // the file itself is not there yet.
  std::error_code error;
  const fs::path real = fs::weakly_canonical(full, error);
  const fs::path root = fs::weakly_canonical(folder, error);
  const auto mismatch = std::mismatch(root.begin(), root.end(), real.begin(), real.end());
  if (mismatch.first != root.end())
    bad(manifest,
        fmt::format("{} \"{}\" leaves the {} (it resolves to {})", key, text, folder_word, real.string()));
  return full;
}

}  // namespace perfuse::capture::detail
