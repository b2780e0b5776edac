#include "perfuse/rig/rig_folder.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "perfuse/base/atomic_file.h"
#include "perfuse/base/error.h"
#include "perfuse/base/input_limits.h"
#include "perfuse/image/io.h"
#include "perfuse/rig/rig_graph.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace perfuse::rig {

namespace {

constexpr const char* kSchemaName = "perfuse.rig";
constexpr const char* kManifest = "rig.json";

[[noreturn]] void bad(const std::string& origin, const std::string& what) {
  throw Error(ErrorCode::kFileRead, fmt::format("{}: {}", origin, what));
}

// Typed field access that names the field on failure.
const json& field(const json& object, const char* key, const std::string& where, const std::string& origin) {
  if (!object.is_object()) bad(origin, fmt::format("{} must be an object", where));
  const auto it = object.find(key);
  if (it == object.end()) bad(origin, fmt::format("{}: missing field \"{}\"", where, key));
  return *it;
}
std::string string_field(const json& object, const char* key, const std::string& where,
                         const std::string& origin) {
  const json& v = field(object, key, where, origin);
  if (!v.is_string()) bad(origin, fmt::format("{}.{} must be a string", where, key));
  return v.get<std::string>();
}
double number_field(const json& object, const char* key, const std::string& where,
                    const std::string& origin) {
  const json& v = field(object, key, where, origin);
  if (!v.is_number()) bad(origin, fmt::format("{}.{} must be a number", where, key));
  const double d = v.get<double>();
  if (!std::isfinite(d)) bad(origin, fmt::format("{}.{} must be finite", where, key));
  return d;
}
int int_field(const json& object, const char* key, const std::string& where, const std::string& origin,
              int min, int max) {
  const json& v = field(object, key, where, origin);
  if (!v.is_number_integer()) bad(origin, fmt::format("{}.{} must be an integer", where, key));
  const auto i = v.get<std::int64_t>();
  if (i < min || i > max) bad(origin, fmt::format("{}.{} is {}, expected {} … {}", where, key, i, min, max));
  return static_cast<int>(i);
}
RigFile file_field(const json& object, const char* key, const std::string& where, const std::string& origin) {
  const std::string inner = fmt::format("{}.{}", where, key);
  const json& v = field(object, key, where, origin);
  RigFile file{string_field(v, "file", inner, origin), string_field(v, "channel", inner, origin)};
  if (!confined_file_name(file.file)) {
    bad(origin, fmt::format("{}.file \"{}\" leaves the rig folder (expected a relative name without \"..\")",
                            inner, file.file));
  }
  if (file.channel.empty()) bad(origin, fmt::format("{}.channel is empty", inner));
  return file;
}

json file_json(const RigFile& f) {
  return {{"file", f.file}, {"channel", f.channel}};
}

json graph_json(const RigGraph& graph) {
  json ops = json::array();
  for (const GraphOp& op : graph.ops) {
    json o = {{"op", graph_op_kind_name(op.kind)}};
    switch (op.kind) {
      case GraphOpKind::kTextureFetch:
        o["texture"] = op.texture;
        o["file"] = op.file.file;
        o["channel"] = op.file.channel;
        break;
      case GraphOpKind::kTextureFetch2D:
        o["texture"] = op.texture;
        o["file"] = op.file.file;
        o["channels"] = {"R", "G", "B"};
        o["a"] = op.a;
        o["b"] = op.b;
        break;
      case GraphOpKind::kWeightInput:
        o["weight"] = op.weight;
        break;
      case GraphOpKind::kStateInput:
        o["state"] = op.state;
        break;
      case GraphOpKind::kAttributeInput:
        o["attribute"] = op.attribute;
        break;
      case GraphOpKind::kConstant:
        o["value"] = op.value;
        break;
      case GraphOpKind::kLog:
        o["a"] = op.a;
        break;
      default:
        o["a"] = op.a;
        o["b"] = op.b;
    }
    ops.push_back(o);
  }
  json outputs = json::object();
  for (const auto& [name, index] : graph.outputs)
    outputs[name] = index;
  return {{"ops", ops}, {"outputs", outputs}, {"output", graph.output}};
}

json axis_json(const RigLutAxis& axis) {
  return {{"first", axis.first},
          {"last", axis.last},
          {"count", axis.count},
          {"spacing", axis.log ? "log" : "linear"}};
}

RigLutAxis axis_field(const json& object, const char* key, const std::string& where,
                      const std::string& origin) {
  const std::string inner = fmt::format("{}.{}", where, key);
  const json& v = field(object, key, where, origin);
  RigLutAxis axis;
  axis.first = number_field(v, "first", inner, origin);
  axis.last = number_field(v, "last", inner, origin);
  axis.count = int_field(v, "count", inner, origin, 2, 65536);
  const std::string spacing = string_field(v, "spacing", inner, origin);
  if (spacing != "log" && spacing != "linear") {
    bad(origin, fmt::format("{}.spacing is \"{}\", expected \"log\" or \"linear\"", inner, spacing));
  }
  axis.log = spacing == "log";
  if (!(axis.first < axis.last) || (axis.log && !(axis.first > 0))) {
    bad(origin, fmt::format("{}: expected first < last (and first > 0 for a log axis), got {} … {}", inner,
                            axis.first, axis.last));
  }
  return axis;
}

// Reads one map of the rig and checks its size.
image::Map read_rig_map(const fs::path& folder, const RigFile& file, int width, int height) {
  const fs::path path = folder / file.file;
  const image::FileInfo info = image::read_file_info(path);
  if (std::find(info.channel_names.begin(), info.channel_names.end(), file.channel) ==
      info.channel_names.end()) {
    throw Error(ErrorCode::kChannelNotFound,
                fmt::format("{}: no channel \"{}\" (rig.json names it)", path.string(), file.channel));
  }
  if (info.width != width || info.height != height) {
    throw Error(ErrorCode::kFileRead, fmt::format("{}: {} x {}, expected {} x {} (rig.json)", path.string(),
                                                  info.width, info.height, width, height));
  }
  image::ReadOptions options;
  options.channels = {file.channel};
  return image::read_map(path, options);
}

}  // namespace

bool confined_file_name(const std::string& name) {
  if (name.empty() || name.find('\0') != std::string::npos || name.find('\\') != std::string::npos)
    return false;
  const fs::path path(name);
  if (path.is_absolute() || path.has_root_path()) return false;
  for (const auto& part : path)
    if (part == ".." || part == ".") return false;
  return path.has_filename();
}

std::string rig_json(const Rig& rig) {
  json expressions = json::array();
  for (const RigExpression& e : rig.expressions) {
    expressions.push_back(
        {{"name", e.name},
         {"wheel_angle_degrees", e.wheel_angle_degrees ? json(*e.wheel_angle_degrees) : json()},
         {"gain", e.gain},
         {"bias", file_json(e.bias_file)},
         {"scale", file_json(e.scale_file)},
         {"downsample_error", {{"bias", e.bias_error}, {"scale", e.scale_error}}},
         {"source", e.source}});
  }
  json states = json::array();
  for (const RigState& state : rig.states) {
    states.push_back({{"name", state.name},
                      {"gain", file_json(state.gain_file)},
                      {"downsample_error", state.gain_error},
                      {"source", state.source}});
  }
  json provenance = json::object();
  for (const auto& [k, v] : rig.provenance)
    provenance[k] = v;
  json doc = {{"schema", kSchemaName},
              {"schema_version", kRigSchemaVersion},
              {"subject", rig.subject},
              {"uv_resolution", {rig.width, rig.height}},
              {"units", {{"haemoglobin", rig.haemoglobin_unit}, {"melanin", rig.melanin_unit}}},
              {"color_space", rig.color_space},
              {"radius", rig.radius},
              {"downsample_factor", rig.downsample_factor},
              {"sigma_floor", rig.sigma_floor},
              {"maps",
               {{"neutral_haemoglobin", file_json(rig.neutral_haemoglobin_file)},
                {"neutral_melanin", file_json(rig.neutral_melanin_file)},
                {"h0", file_json(rig.h0_file)},
                {"neutral_bias", file_json(rig.neutral_bias_file)}}},
              {"expressions", expressions},
              {"provenance", provenance},
              {"graph", graph_json(rig_graph(rig))}};
  if (rig.beta) doc["maps"]["beta"] = file_json(rig.beta_file);
  if (!rig.states.empty()) doc["states"] = states;  // optional: a rig without states reads as before
  // Optional: a normalised rig writes no "blending" and reads as before.
  if (rig.blending != Blending::kNormalised) doc["blending"] = blending_name(rig.blending);
  if (rig.albedo_lut) {
    doc["albedo_lut"] = {{"file", rig.albedo_lut->file},
                         {"channels", {"R", "G", "B"}},
                         {"working_space", rig.albedo_lut->working_space},
                         {"melanin_axis", axis_json(rig.albedo_lut->melanin)},
                         {"haemoglobin_axis", axis_json(rig.albedo_lut->haemoglobin)},
                         {"source", rig.albedo_lut->source}};
  }
  return doc.dump(2) + "\n";
}

static Rig parse_rig_document(const json& doc, const std::string& origin);

Rig parse_rig_json(const std::string& text, const std::string& origin) {
  json doc;
  try {
    doc = json::parse(text);
  } catch (const json::parse_error& e) {
    bad(origin, fmt::format("not valid JSON (corrupt or truncated) at byte {}", e.byte));
  } catch (const json::exception& e) {  // e.g. out_of_range 406: a number too large for a double
    bad(origin, fmt::format("not valid JSON: {}", e.what()));
  }
  try {
    return parse_rig_document(doc, origin);
  } catch (const json::exception& e) {  // a check above missed a type: still a clear error
    bad(origin, fmt::format("unexpected content: {}", e.what()));
  }
}

// rig.json's top-level fields: the schema, the size, units, statistics and the neutral's maps.
static void parse_rig_header(const json& doc, const std::string& origin, Rig& rig) {
  if (!doc.is_object()) bad(origin, "expected a JSON object");
  if (string_field(doc, "schema", "rig", origin) != kSchemaName) {
    bad(origin, fmt::format("schema is not \"{}\"", kSchemaName));
  }
  const int version = int_field(doc, "schema_version", "rig", origin, 1, 1 << 30);
  if (version > kRigSchemaVersion) {
    bad(origin,
        fmt::format("schema_version {} is newer than this Perfuse reads ({})", version, kRigSchemaVersion));
  }
  rig.subject = string_field(doc, "subject", "rig", origin);
  const json& resolution = field(doc, "uv_resolution", "rig", origin);
  if (!resolution.is_array() || resolution.size() != 2 || !resolution[0].is_number_integer() ||
      !resolution[1].is_number_integer() || resolution[0].get<std::int64_t>() < 1 ||
      resolution[1].get<std::int64_t>() < 1 || resolution[0].get<std::int64_t>() > 65536 ||
      resolution[1].get<std::int64_t>() > 65536) {
    bad(origin, "rig.uv_resolution must be [width, height], each 1 … 65536");
  }
  rig.width = resolution[0].get<int>();
  rig.height = resolution[1].get<int>();
  const json& units = field(doc, "units", "rig", origin);
  rig.haemoglobin_unit = string_field(units, "haemoglobin", "rig.units", origin);
  rig.melanin_unit = string_field(units, "melanin", "rig.units", origin);
  rig.color_space = string_field(doc, "color_space", "rig", origin);
  rig.radius = int_field(doc, "radius", "rig", origin, 1, 1 << 20);
  rig.downsample_factor =
      int_field(doc, "downsample_factor", "rig", origin, 1, std::min(rig.width, rig.height));
  rig.sigma_floor = number_field(doc, "sigma_floor", "rig", origin);
  if (rig.sigma_floor < 0) bad(origin, "rig.sigma_floor must be >= 0");
  const json& maps = field(doc, "maps", "rig", origin);
  rig.neutral_haemoglobin_file = file_field(maps, "neutral_haemoglobin", "rig.maps", origin);
  rig.neutral_melanin_file = file_field(maps, "neutral_melanin", "rig.maps", origin);
  rig.h0_file = file_field(maps, "h0", "rig.maps", origin);
  rig.neutral_bias_file = file_field(maps, "neutral_bias", "rig.maps", origin);
  if (maps.contains("beta")) {
    rig.beta_file = file_field(maps, "beta", "rig.maps", origin);
    rig.beta = image::Map();  // read with the maps
  }
  if (doc.contains("blending")) {
    const std::string blending = string_field(doc, "blending", "rig", origin);
    if (blending == "additive") {
      rig.blending = Blending::kAdditive;
    } else if (blending != "normalised") {
      bad(origin, fmt::format("rig.blending is \"{}\", expected \"normalised\" or \"additive\"", blending));
    }
  }
}

static RigAlbedoLut parse_albedo_lut(const json& lut, const std::string& origin) {
  RigAlbedoLut albedo;
  albedo.file = string_field(lut, "file", "rig.albedo_lut", origin);
  if (!confined_file_name(albedo.file)) {
    bad(origin, fmt::format("rig.albedo_lut.file \"{}\" leaves the rig folder", albedo.file));
  }
  albedo.working_space = string_field(lut, "working_space", "rig.albedo_lut", origin);
  albedo.melanin = axis_field(lut, "melanin_axis", "rig.albedo_lut", origin);
  albedo.haemoglobin = axis_field(lut, "haemoglobin_axis", "rig.albedo_lut", origin);
  if (lut.contains("source") && lut["source"].is_string()) albedo.source = lut["source"].get<std::string>();
  return albedo;
}

// rig.expressions[i]; `names` collects the names (unique across expressions and states).
static RigExpression parse_expression(const json& e, const std::string& where, const std::string& origin,
                                      std::set<std::string>& names) {
  RigExpression expression;
  expression.name = string_field(e, "name", where, origin);
  if (!valid_expression_name(expression.name)) {
    bad(origin, fmt::format("{}.name \"{}\" is not a valid expression name", where, expression.name));
  }
  if (!names.insert(expression.name).second) {
    bad(origin, fmt::format("{}.name \"{}\" is repeated", where, expression.name));
  }
  const json& angle = field(e, "wheel_angle_degrees", where, origin);
  if (!angle.is_null())
    expression.wheel_angle_degrees = number_field(e, "wheel_angle_degrees", where, origin);
  expression.gain = number_field(e, "gain", where, origin);
  if (expression.gain <= 0) bad(origin, fmt::format("{}.gain is {}, expected > 0", where, expression.gain));
  expression.bias_file = file_field(e, "bias", where, origin);
  expression.scale_file = file_field(e, "scale", where, origin);
  if (e.contains("downsample_error") && e["downsample_error"].is_object()) {
    const json& err = e["downsample_error"];
    if (err.contains("bias") && err["bias"].is_number()) expression.bias_error = err["bias"].get<double>();
    if (err.contains("scale") && err["scale"].is_number())
      expression.scale_error = err["scale"].get<double>();
  }
  if (e.contains("source") && e["source"].is_string()) expression.source = e["source"].get<std::string>();
  return expression;
}

// rig.states[i] (optional states: names unique across expressions and states, they share the graph's
// inputs).
static RigState parse_state(const json& entry, const std::string& where, const std::string& origin,
                            std::set<std::string>& names) {
  RigState state;
  state.name = string_field(entry, "name", where, origin);
  if (!valid_expression_name(state.name)) {
    bad(origin, fmt::format("{}.name \"{}\" is not a valid state name ([A-Za-z0-9_-], not \"neutral\")",
                            where, state.name));
  }
  if (!names.insert(state.name).second) {
    bad(origin,
        fmt::format("{}.name \"{}\" is repeated (expression and state names are unique)", where, state.name));
  }
  state.gain_file = file_field(entry, "gain", where, origin);
  if (entry.contains("downsample_error") && entry["downsample_error"].is_number())
    state.gain_error = entry["downsample_error"].get<double>();
  if (entry.contains("source") && entry["source"].is_string())
    state.source = entry["source"].get<std::string>();
  return state;
}

// The graph is derived (rig_graph() rebuilds it), but hosts read it: its file names are checked too.
static void check_graph_files(const json& doc, const std::string& origin) {
  if (doc.contains("graph")) {
    const json& graph = doc["graph"];
    if (!graph.is_object() || !graph.contains("ops") || !graph["ops"].is_array())
      bad(origin, "rig.graph.ops must be an array");
    for (const json& op : graph["ops"]) {
      if (op.is_object() && op.contains("file") &&
          (!op["file"].is_string() || !confined_file_name(op["file"].get<std::string>()))) {
        bad(origin,
            fmt::format("rig.graph: a texture file name leaves the rig folder ({})", op["file"].dump()));
      }
    }
  }
}

static Rig parse_rig_document(const json& doc, const std::string& origin) {
  Rig rig;
  parse_rig_header(doc, origin, rig);
  if (doc.contains("albedo_lut")) rig.albedo_lut = parse_albedo_lut(doc["albedo_lut"], origin);
  const json& expressions = field(doc, "expressions", "rig", origin);
  if (!expressions.is_array() || expressions.empty())
    bad(origin, "rig.expressions must be a non-empty array");
  std::set<std::string> names;
  for (std::size_t i = 0; i < expressions.size(); ++i)
    rig.expressions.push_back(
        parse_expression(expressions[i], fmt::format("rig.expressions[{}]", i), origin, names));
  if (doc.contains("states")) {
    const json& states = doc["states"];
    if (!states.is_array()) bad(origin, "rig.states must be an array");
    for (std::size_t i = 0; i < states.size(); ++i)
      rig.states.push_back(parse_state(states[i], fmt::format("rig.states[{}]", i), origin, names));
  }
  check_graph_files(doc, origin);
  if (doc.contains("provenance") && doc["provenance"].is_object()) {
    for (const auto& [k, v] : doc["provenance"].items())
      rig.provenance[k] = v.is_string() ? v.get<std::string>() : v.dump();
  }
  return rig;
}

namespace {

// The text of the folder's rig.json; fails when the folder or the file is missing or unreadable.
std::string read_rig_manifest(const fs::path& folder) {
  std::error_code ec;
  if (!fs::exists(folder, ec))
    throw Error(ErrorCode::kFileNotFound, fmt::format("{}: no such rig", folder.string()));
  if (!fs::is_directory(folder, ec)) {
    throw Error(ErrorCode::kFileRead, fmt::format("{}: not a rig folder (NAME.perfuse/)", folder.string()));
  }
  const fs::path manifest = folder / kManifest;
  if (!fs::exists(manifest, ec)) {
    throw Error(ErrorCode::kFileNotFound, fmt::format("{}: no such file", manifest.string()));
  }
  check_json_file_size(manifest);
  std::ifstream in(manifest, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  if (!in && !in.eof())
    throw Error(ErrorCode::kFileRead, fmt::format("{}: cannot be read", manifest.string()));
  return text.str();
}

// The albedo LUT's R, G, B (melanin count x haemoglobin count, as rig.json's axes say); fails naming the
// file when a channel is missing or the size differs.
image::Map read_albedo_lut(const fs::path& folder, const RigAlbedoLut& albedo) {
  const fs::path path = folder / albedo.file;
  const image::FileInfo info = image::read_file_info(path);
  for (const char* channel : {"R", "G", "B"}) {
    if (std::find(info.channel_names.begin(), info.channel_names.end(), channel) == info.channel_names.end())
      throw Error(
          ErrorCode::kChannelNotFound,
          fmt::format("{}: no channel \"{}\" (the albedo LUT needs R, G, B)", path.string(), channel));
  }
  if (info.width != albedo.melanin.count || info.height != albedo.haemoglobin.count) {
    throw Error(ErrorCode::kFileRead,
                fmt::format("{}: {} x {}, expected {} x {} (rig.json's albedo_lut axes)", path.string(),
                            info.width, info.height, albedo.melanin.count, albedo.haemoglobin.count));
  }
  image::ReadOptions options;
  options.channels = {"R", "G", "B"};
  return image::read_map(path, options);
}

// Every map rig.json names, from the folder: the neutral ones at full size, the expressions' and states'
// at the low resolution.
void read_rig_maps(Rig& rig, const fs::path& folder) {
  const int w = rig.width, h = rig.height, lw = rig.low_width(), lh = rig.low_height();
  rig.neutral_haemoglobin = read_rig_map(folder, rig.neutral_haemoglobin_file, w, h);
  rig.neutral_melanin = read_rig_map(folder, rig.neutral_melanin_file, w, h);
  rig.h0 = read_rig_map(folder, rig.h0_file, w, h);
  rig.neutral_bias = read_rig_map(folder, rig.neutral_bias_file, lw, lh);
  for (auto& e : rig.expressions) {
    e.bias = read_rig_map(folder, e.bias_file, lw, lh);
    e.scale = read_rig_map(folder, e.scale_file, lw, lh);
  }
  for (auto& state : rig.states)
    state.gain = read_rig_map(folder, state.gain_file, lw, lh);
  if (rig.beta) rig.beta = read_rig_map(folder, rig.beta_file, w, h);
  if (rig.albedo_lut) rig.albedo_lut->lut = read_albedo_lut(folder, *rig.albedo_lut);
}

// Fails naming the file, channel and pixel where `map` holds NaN or Inf.
void check_finite(const image::Map& map, const RigFile& file, const fs::path& folder) {
  for (std::size_t i = 0; i < map.pixel_count() * map.channels(); ++i) {
    if (!std::isfinite(map.data()[i])) {
      throw Error(ErrorCode::kFileRead, fmt::format("{}: channel \"{}\" holds NaN or Inf (pixel {}, {})",
                                                    (folder / file.file).string(), file.channel,
                                                    i % map.width(), (i / map.width()) % map.height()));
    }
  }
}

// The evaluated maps must be finite (the build masks non-finite input; the neutral maps may hold NaN) and
// a state's gain >= 0.
void check_rig_values(const Rig& rig, const fs::path& folder) {
  check_finite(rig.h0, rig.h0_file, folder);
  check_finite(rig.neutral_bias, rig.neutral_bias_file, folder);
  for (const auto& e : rig.expressions) {
    check_finite(e.bias, e.bias_file, folder);
    check_finite(e.scale, e.scale_file, folder);
  }
  for (const auto& state : rig.states) {
    check_finite(state.gain, state.gain_file, folder);
    const float* g = state.gain.plane(0);
    for (std::size_t i = 0; i < state.gain.pixel_count(); ++i) {
      if (g[i] < 0) {
        throw Error(ErrorCode::kFileRead,
                    fmt::format("{}: channel \"{}\" is {} at pixel {}, {}: a state's gain must be >= 0",
                                (folder / state.gain_file.file).string(), state.gain_file.channel, g[i],
                                i % state.gain.width(), i / state.gain.width()));
      }
    }
  }
  if (rig.beta) check_finite(*rig.beta, rig.beta_file, folder);
  if (rig.albedo_lut) check_finite(rig.albedo_lut->lut, {rig.albedo_lut->file, "R, G, B"}, folder);
}

// Where write_rig puts the rig: the folder as an absolute path, whose parent must exist; fails when it
// exists and `overwrite` is not set.
fs::path rig_target(const fs::path& folder, bool overwrite) {
  std::error_code ec;
  const fs::path target = fs::absolute(folder, ec);
  if (target.filename().empty()) {
    throw Error(ErrorCode::kFileWrite,
                fmt::format("{}: expected a folder name (NAME.perfuse)", folder.string()));
  }
  const fs::path parent = target.parent_path();
  if (!fs::is_directory(parent, ec)) {
    throw Error(ErrorCode::kFileWrite,
                fmt::format("{}: folder {} does not exist", folder.string(), parent.string()));
  }
  if (fs::exists(target, ec) && !overwrite) {
    throw Error(ErrorCode::kFileWrite,
                fmt::format("{}: already exists (pass --overwrite to replace it)", folder.string()));
  }
  return target;
}

// The rig with its canonical file names; packed: one EXR per expression holding its bias and scale.
Rig with_canonical_files(const Rig& source) {
  Rig rig = source;
  rig.neutral_haemoglobin_file = {"neutral_haemoglobin.exr", "haemoglobin"};
  rig.neutral_melanin_file = {"neutral_melanin.exr", "melanin"};
  rig.h0_file = {"h0.exr", "h0"};
  rig.neutral_bias_file = {"neutral_bias.exr", "bias"};
  for (auto& e : rig.expressions) {
    e.bias_file = {"expression_" + e.name + ".exr", "bias"};
    e.scale_file = {"expression_" + e.name + ".exr", "scale"};
  }
  for (auto& state : rig.states)
    state.gain_file = {"state_" + state.name + ".exr", "gain"};
  if (rig.beta) rig.beta_file = {"beta.exr", "beta"};
  if (rig.albedo_lut) rig.albedo_lut->file = "albedo_lut.exr";
  return rig;
}

// Every map (float: the neutral must come back exactly) and rig.json into `temporary`; `folder` names
// the rig in errors.
void write_rig_files(const Rig& rig, const fs::path& temporary, const fs::path& folder) {
  image::WriteOptions options;
  options.pixel_type = image::PixelType::kFloat;
  auto write_one = [&](image::Map map, const RigFile& file) {
    map.set_channel_name(0, file.channel);
    image::write_map(map, temporary / file.file, options);
  };
  write_one(rig.neutral_haemoglobin, rig.neutral_haemoglobin_file);
  write_one(rig.neutral_melanin, rig.neutral_melanin_file);
  write_one(rig.h0, rig.h0_file);
  write_one(rig.neutral_bias, rig.neutral_bias_file);
  for (const auto& e : rig.expressions) {
    image::Map packed(e.bias.width(), e.bias.height(), {"bias", "scale"});
    std::copy(e.bias.plane(0), e.bias.plane(0) + e.bias.pixel_count(), packed.plane(0));
    std::copy(e.scale.plane(0), e.scale.plane(0) + e.scale.pixel_count(), packed.plane(1));
    image::write_map(packed, temporary / e.bias_file.file, options);
  }
  for (const auto& state : rig.states)
    write_one(state.gain, state.gain_file);
  if (rig.beta) write_one(*rig.beta, rig.beta_file);
  if (rig.albedo_lut) {
    image::Map lut = rig.albedo_lut->lut;
    for (int c = 0; c < 3; ++c)
      lut.set_channel_name(c, std::string(1, "RGB"[c]));
    image::write_map(lut, temporary / rig.albedo_lut->file, options);
  }
  std::ofstream out(temporary / kManifest, std::ios::binary);
  out << rig_json(rig);
  out.close();
  if (!out) throw Error(ErrorCode::kFileWrite, fmt::format("{}: cannot write rig.json", folder.string()));
}

}  // namespace

Rig read_rig(const fs::path& folder) {
  Rig rig = parse_rig_json(read_rig_manifest(folder), (folder / kManifest).string());
  read_rig_maps(rig, folder);
  check_rig_values(rig, folder);
  return rig;
}

// The files go to a fresh folder beside the target, which then replaces it (the old one kept until then,
// and put back on failure).
void write_rig(const Rig& source, const fs::path& folder, bool overwrite) {
  std::error_code ec;
  const fs::path target = rig_target(folder, overwrite);
  const Rig rig = with_canonical_files(source);
  // Two fresh hidden names beside the target (perfuse/base/atomic_file.h): the new folder, then the old.
  const fs::path temporary = temporary_path_beside(target);
  const fs::path old = temporary_path_beside(target);
  try {
    if (!fs::create_directory(temporary, ec) || ec) {
      throw Error(ErrorCode::kFileWrite, fmt::format("{}: cannot create a folder in {} ({})", folder.string(),
                                                     target.parent_path().string(), ec.message()));
    }
    write_rig_files(rig, temporary, folder);
    if (fs::exists(target, ec)) fs::rename(target, old);
    fs::rename(temporary, target);
    fs::remove_all(old, ec);
  } catch (const fs::filesystem_error& e) {
    fs::remove_all(temporary, ec);
    if (fs::exists(old, ec) && !fs::exists(target, ec)) fs::rename(old, target, ec);
    throw Error(ErrorCode::kFileWrite, fmt::format("{}: {}", folder.string(), e.what()));
  } catch (...) {
    fs::remove_all(temporary, ec);
    if (fs::exists(old, ec) && !fs::exists(target, ec)) fs::rename(old, target, ec);
    throw;
  }
}

}  // namespace perfuse::rig
