// Internal to core/capture/src/session: what the two strict manifest readers share — the session
// manifest (session_manifest.cpp) and the recorder's take manifest (recorded_take.cpp). Every error is
// Error(kInvalidArgument) "MANIFEST: MESSAGE", naming the key as a path ("frames[2].images.cam1").
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

namespace perfuse::capture::detail {

using json = nlohmann::json;

// Error(kInvalidArgument) "MANIFEST: MESSAGE".
[[noreturn]] void bad(const std::filesystem::path& manifest, const std::string& message);

// The JSON document in `manifest`; an unreadable file or invalid JSON is an error naming it.
json read_manifest_json(const std::filesystem::path& manifest);

// The manifest file of `path`: path / name where `path` is a folder, else `path` itself; absolute and
// normalised. A missing one is Error(kFileNotFound) "MANIFEST: no such file WHY", `why` saying in
// parentheses what should be there.
std::filesystem::path find_manifest(const std::filesystem::path& path, const std::string& name,
                                    const std::function<std::string()>& why);

// parse(doc, folder, manifest) of the document in `manifest` (read_manifest_json): content of a shape the
// parser did not expect (the JSON library's exceptions) is "MANIFEST: unexpected content: …".
template <class Parse>
auto parse_manifest(const std::filesystem::path& manifest, Parse parse) {
  const json doc = read_manifest_json(manifest);
  try {
    return parse(doc, manifest.parent_path(), manifest);
  } catch (const json::exception& e) {
    bad(manifest, fmt::format("unexpected content: {}", e.what()));
  }
}

// The document's "schema" is `schema` (else "schema is \"FOUND\", expected \"SCHEMA\"" and note(FOUND))
// and its "schema_version" at most `version` (else "… is newer than this Perfuse reads (VERSION)").
void check_schema(const json& doc, const std::filesystem::path& manifest, const std::string& schema,
                  int version, const std::function<std::string(const std::string& found)>& note);

// "where.key", or "key" at the top level (where empty).
std::string key_name(const std::string& where, const std::string& key);

// object[key]; `object` must be an object and hold the key.
const json& required(const json& object, const std::string& key, const std::string& where,
                     const std::filesystem::path& manifest);

// The value as a string / a number / an integer in [low, high]; `key` names it in the error.
std::string string_value(const json& value, const std::string& key, const std::filesystem::path& manifest);
double number_value(const json& value, const std::string& key, const std::filesystem::path& manifest);
std::int64_t integer_value(const json& value, const std::string& key, std::int64_t low, std::int64_t high,
                           const std::filesystem::path& manifest);

// object[key] (required) as a string / a number / an integer in [low, high], the key named as
// "where.key" in errors.
std::string string_at(const json& object, const std::string& key, const std::string& where,
                      const std::filesystem::path& manifest);
double number_at(const json& object, const std::string& key, const std::string& where,
                 const std::filesystem::path& manifest);
std::int64_t integer_at(const json& object, const std::string& key, const std::string& where,
                        const std::filesystem::path& manifest, std::int64_t low, std::int64_t high);

// A path string relative to `folder` and inside it: not empty, not absolute, no "..", and (where it
// exists) its real path inside the folder's real path, so a symlink out is caught too. `folder_word`
// names the folder in messages ("session folder", "take folder"). Returns folder / path.
std::filesystem::path confined_path(const json& value, const std::string& key,
                                    const std::filesystem::path& folder, const std::string& folder_word,
                                    const std::filesystem::path& manifest);

}  // namespace perfuse::capture::detail
