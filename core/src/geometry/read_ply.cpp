#include "perfuse/geometry/read_mesh.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <vector>

#include <fmt/format.h>

#include "mesh_text.h"
#include "perfuse/base/error.h"

namespace fs = std::filesystem;

namespace perfuse::geometry {

using namespace detail;

namespace {

enum class PlyType { kInt8, kUInt8, kInt16, kUInt16, kInt32, kUInt32, kFloat32, kFloat64 };

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::kFloat32;
  bool is_list = false;
  PlyType count_type = PlyType::kUInt8;
};

struct PlyElement {
  std::string name;
  long long count = 0;
  std::vector<PlyProperty> properties;
};

bool parse_ply_type(std::string_view name, PlyType& type) {
  static const std::pair<const char*, PlyType> kNames[] = {
      {"char", PlyType::kInt8},      {"int8", PlyType::kInt8},       {"uchar", PlyType::kUInt8},
      {"uint8", PlyType::kUInt8},    {"short", PlyType::kInt16},     {"int16", PlyType::kInt16},
      {"ushort", PlyType::kUInt16},  {"uint16", PlyType::kUInt16},   {"int", PlyType::kInt32},
      {"int32", PlyType::kInt32},    {"uint", PlyType::kUInt32},     {"uint32", PlyType::kUInt32},
      {"float", PlyType::kFloat32},  {"float32", PlyType::kFloat32}, {"double", PlyType::kFloat64},
      {"float64", PlyType::kFloat64}};
  for (const auto& [n, t] : kNames) {
    if (name == n) {
      type = t;
      return true;
    }
  }
  return false;
}

int ply_type_size(PlyType type) {
  switch (type) {
    case PlyType::kInt8:
    case PlyType::kUInt8:
      return 1;
    case PlyType::kInt16:
    case PlyType::kUInt16:
      return 2;
    case PlyType::kInt32:
    case PlyType::kUInt32:
    case PlyType::kFloat32:
      return 4;
    case PlyType::kFloat64:
      return 8;
  }
  return 4;
}

// Reads values from an ASCII body (line by line) or a little-endian binary body.
class PlyReader {
 public:
  PlyReader(const std::string& text, std::size_t body, bool binary, const fs::path& path)
      : text_(text), pos_(body), binary_(binary), path_(path.string()) {}

  [[noreturn]] void fail(const std::string& message) const {
    if (binary_) throw Error(ErrorCode::kFileRead, fmt::format("{}: {}", path_, message));
    throw Error(ErrorCode::kFileRead, fmt::format("{}:{}: {}", path_, line_, message));
  }

  // Starts a new element instance: for ASCII, the next non-empty line.
  void begin_instance(const std::string& what) {
    if (binary_) return;
    for (;;) {
      if (pos_ >= text_.size()) fail(fmt::format("the file ends before {}", what));
      std::size_t end = text_.find('\n', pos_);
      if (end == std::string::npos) end = text_.size();
      split(std::string_view(text_.data() + pos_, end - pos_), tokens_);
      pos_ = end + 1;
      ++line_;
      token_ = 0;
      if (!tokens_.empty()) return;
    }
  }
  void end_instance(const std::string& what) {
    if (!binary_ && token_ != tokens_.size()) {
      fail(fmt::format("{} has {} values, expected {}", what, tokens_.size(), token_));
    }
  }

  double read(PlyType type, const std::string& what) {
    if (!binary_) {
      if (token_ >= tokens_.size()) fail(fmt::format("{}: too few values on the line", what));
      double value = 0;
      if (!parse_double(tokens_[token_], value)) {
        fail(fmt::format("{}: \"{}\" is not a number", what, tokens_[token_]));
      }
      ++token_;
      return value;
    }
    const int size = ply_type_size(type);
    if (pos_ + size > text_.size()) fail(fmt::format("the file ends inside {}", what));
    const char* p = text_.data() + pos_;
    pos_ += size;
    switch (type) {
      case PlyType::kInt8:
        return static_cast<std::int8_t>(*p);
      case PlyType::kUInt8:
        return static_cast<std::uint8_t>(*p);
      case PlyType::kInt16: {
        std::int16_t v;
        std::memcpy(&v, p, 2);
        return v;
      }
      case PlyType::kUInt16: {
        std::uint16_t v;
        std::memcpy(&v, p, 2);
        return v;
      }
      case PlyType::kInt32: {
        std::int32_t v;
        std::memcpy(&v, p, 4);
        return v;
      }
      case PlyType::kUInt32: {
        std::uint32_t v;
        std::memcpy(&v, p, 4);
        return v;
      }
      case PlyType::kFloat32: {
        float v;
        std::memcpy(&v, p, 4);
        return v;
      }
      case PlyType::kFloat64: {
        double v;
        std::memcpy(&v, p, 8);
        return v;
      }
    }
    return 0;
  }

 private:
  const std::string& text_;
  std::size_t pos_;
  bool binary_;
  std::string path_;
  std::size_t line_ = 0;
  std::vector<std::string_view> tokens_;
  std::size_t token_ = 0;

 public:
  void set_line(std::size_t line) { line_ = line; }
};

struct PlyHeader {
  std::vector<PlyElement> elements;
  bool binary = false;
  std::size_t body = 0;         // where the body starts
  std::size_t line_number = 0;  // of end_header
};

PlyProperty parse_property(const std::vector<std::string_view>& tokens, const LineError& error,
                           std::size_t line_number) {
  PlyProperty property;
  if (tokens.size() == 5 && tokens[1] == "list") {
    property.is_list = true;
    if (!parse_ply_type(tokens[2], property.count_type) || !parse_ply_type(tokens[3], property.type)) {
      error.fail(line_number, "unknown list property types");
    }
    property.name = tokens[4];
  } else if (tokens.size() == 3) {
    if (!parse_ply_type(tokens[1], property.type)) {
      error.fail(line_number, fmt::format("unknown property type \"{}\"", tokens[1]));
    }
    property.name = tokens[2];
  } else {
    error.fail(line_number, "expected \"property TYPE NAME\" or \"property list COUNT_TYPE TYPE NAME\"");
  }
  return property;
}

PlyHeader parse_header(const std::string& text, const LineError& error) {
  PlyHeader header;
  std::vector<std::string_view> tokens;
  std::size_t pos = 0, line_number = 0;
  bool saw_format = false, saw_end = false;
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string::npos) end = text.size();
    const std::string_view line(text.data() + pos, end - pos);
    pos = end + 1;
    ++line_number;
    split(line, tokens);
    if (line_number == 1) {
      if (tokens.size() != 1 || tokens[0] != "ply") error.fail(1, "not a PLY file (expected \"ply\")");
      continue;
    }
    if (tokens.empty() || tokens[0] == "comment" || tokens[0] == "obj_info") continue;
    if (tokens[0] == "format") {
      if (tokens.size() < 2) error.fail(line_number, "format needs a name");
      if (tokens[1] == "ascii") {
        header.binary = false;
      } else if (tokens[1] == "binary_little_endian") {
        header.binary = true;
      } else {
        error.fail(line_number,
                   fmt::format("format \"{}\" is not supported (ascii or binary_little_endian)", tokens[1]));
      }
      saw_format = true;
    } else if (tokens[0] == "element") {
      long long count = 0;
      if (tokens.size() != 3 || !parse_int(tokens[2], count) || count < 0) {
        error.fail(line_number, "expected \"element NAME COUNT\"");
      }
      header.elements.push_back({std::string(tokens[1]), count, {}});
    } else if (tokens[0] == "property") {
      if (header.elements.empty()) error.fail(line_number, "a property before any element");
      header.elements.back().properties.push_back(parse_property(tokens, error, line_number));
    } else if (tokens[0] == "end_header") {
      saw_end = true;
      break;
    } else {
      error.fail(line_number, fmt::format("unknown header keyword \"{}\"", tokens[0]));
    }
  }
  if (!saw_format || !saw_end) error.fail(line_number, "the header has no format line or no end_header");
  header.body = pos;
  header.line_number = line_number;
  return header;
}

// Counts that the file cannot hold (each value takes at least one byte, or two characters in ASCII)
// are refused before anything is allocated for them.
void check_counts_fit(const PlyHeader& header, std::size_t body_bytes, const LineError& error) {
  for (const PlyElement& element : header.elements) {
    const double least =
        double(element.count) * std::max<std::size_t>(element.properties.size(), 1) * (header.binary ? 1 : 2);
    if (element.count > 0 && least > double(body_bytes) + 1) {
      error.fail(header.line_number,
                 fmt::format("element {} claims {} items, more than the {} bytes after the header hold",
                             element.name, element.count, body_bytes));
    }
  }
}

bool is_index_list(const std::string& name) {
  return name == "vertex_indices" || name == "vertex_index";
}

// The body read into a mesh: positions, faces, fields, and the UVs (per vertex, or per corner from the
// faces' texcoord lists) gathered until the end.
class PlyBody {
 public:
  PlyBody(Mesh& mesh, PlyReader& reader, const LineError& error, std::size_t line_number)
      : mesh_(mesh), reader_(reader), error_(error), line_number_(line_number) {}

  void read_element(const PlyElement& element) {
    const bool is_vertex = element.name == "vertex", is_face = element.name == "face";
    if (is_vertex) start_vertices(element);
    if (is_face && std::none_of(element.properties.begin(), element.properties.end(),
                                [](const auto& p) { return p.is_list && is_index_list(p.name); }))
      error_.fail(line_number_, "the face element has no vertex_indices list");
    for (long long i = 0; i < element.count; ++i) {
      const std::string what = fmt::format("{} {}", element.name, i);
      reader_.begin_instance(what);
      for (const PlyProperty& property : element.properties) {
        if (property.is_list) {
          read_list(property, is_face, what);
          continue;
        }
        const double value = reader_.read(property.type, what + " " + property.name);
        if (is_vertex) {
          vertex_value(property.name, element.count, i, value);
        } else if (is_face) {
          auto& field = mesh_.face_fields[property.name];
          field.resize(element.count);
          field[i] = value;
        }
      }
      reader_.end_instance(what);
      if (is_face && corner_uvs_) face_uvs(what);
    }
  }

  // The UVs, once every element is read.
  void finish() {
    if (corner_uvs_) {
      // A face without a texcoord list (or a shorter one) leaves its corners without UVs.
      if (static_cast<int>(corner_uv_list_.size()) != mesh_.corner_count()) {
        error_.fail(line_number_, fmt::format("the face texcoord lists hold {} UVs for {} corners",
                                              corner_uv_list_.size(), mesh_.corner_count()));
      }
      mesh_.face_uvs = corner_uv_list_;
    } else if (vertex_uvs_) {
      if (vertex_u_.size() != mesh_.positions.size() || vertex_v_.size() != mesh_.positions.size()) {
        error_.fail(line_number_, "the vertex element has u without v (or v without u)");
      }
      mesh_.uvs.resize(mesh_.positions.size());
      for (std::size_t i = 0; i < mesh_.positions.size(); ++i)
        mesh_.uvs[i] = {vertex_u_[i], vertex_v_[i]};
      mesh_.face_uvs = mesh_.face_vertices;
    }
  }

 private:
  void start_vertices(const PlyElement& element) {
    mesh_.positions.assign(static_cast<std::size_t>(element.count), Vec3{0, 0, 0});
    int xyz = 0;
    for (const auto& p : element.properties)
      xyz += (p.name == "x" || p.name == "y" || p.name == "z") && !p.is_list;
    if (xyz != 3) error_.fail(line_number_, "the vertex element has no x, y and z properties");
  }

  void read_list(const PlyProperty& property, bool is_face, const std::string& what) {
    const double n = reader_.read(property.count_type, what + " " + property.name + " count");
    // !(n >= 0): a float count may be NaN, which the cast below cannot take (UBSan, tests/fuzz/ply).
    if (!(n >= 0) || n > 1e6 || n != std::floor(n))
      reader_.fail(
          fmt::format("{}: list {} has {} items, expected a whole number 0 … 1e6", what, property.name, n));
    const int count = static_cast<int>(n);
    const bool indices = is_face && is_index_list(property.name);
    const bool texcoord = is_face && property.name == "texcoord";
    if (indices && count < 3)
      reader_.fail(fmt::format("{} has {} corners, expected at least 3", what, count));
    for (int k = 0; k < count; ++k) {
      const double value = reader_.read(property.type, what + " " + property.name);
      if (indices) {
        if (!(value >= 0 && value < static_cast<double>(mesh_.positions.size()))) {
          reader_.fail(fmt::format("{} names vertex {}, expected 0..{}", what, value,
                                   static_cast<long long>(mesh_.positions.size()) - 1));
        }
        mesh_.face_vertices.push_back(static_cast<int>(value));
      } else if (texcoord) {
        face_texcoords_.push_back(value);
      }
    }
    if (indices) mesh_.face_offsets.push_back(static_cast<int>(mesh_.face_vertices.size()));
    if (texcoord) corner_uvs_ = true;
  }

  void vertex_value(const std::string& n, long long count, long long i, double value) {
    if (n == "x") {
      mesh_.positions[i][0] = value;
    } else if (n == "y") {
      mesh_.positions[i][1] = value;
    } else if (n == "z") {
      mesh_.positions[i][2] = value;
    } else if (n == "u" || n == "s" || n == "texture_u") {
      vertex_uvs_ = true;
      vertex_u_.resize(count);
      vertex_u_[i] = value;
    } else if (n == "v" || n == "t" || n == "texture_v") {
      vertex_uvs_ = true;
      vertex_v_.resize(count);
      vertex_v_[i] = value;
    } else if (n != "nx" && n != "ny" && n != "nz") {
      auto& field = mesh_.vertex_fields[n];
      field.resize(count);
      field[i] = value;
    }
  }

  // A face's texcoord list holds (u, v) per corner, or nothing: that face has no UVs.
  void face_uvs(const std::string& what) {
    const int corners = mesh_.face_size(mesh_.face_count() - 1);
    if (face_texcoords_.empty()) {
      corner_uv_list_.insert(corner_uv_list_.end(), corners, -1);
    } else if (static_cast<int>(face_texcoords_.size()) == 2 * corners) {
      for (int k = 0; k < corners; ++k) {
        mesh_.uvs.push_back({face_texcoords_[2 * k], face_texcoords_[2 * k + 1]});
        corner_uv_list_.push_back(static_cast<int>(mesh_.uvs.size()) - 1);
      }
    } else {
      reader_.fail(fmt::format("{}: texcoord holds {} values for {} corners, expected {}", what,
                               face_texcoords_.size(), corners, 2 * corners));
    }
    face_texcoords_.clear();
  }

  Mesh& mesh_;
  PlyReader& reader_;
  const LineError& error_;
  const std::size_t line_number_;
  std::vector<double> vertex_u_, vertex_v_, face_texcoords_;
  bool vertex_uvs_ = false, corner_uvs_ = false;
  std::vector<int> corner_uv_list_;
};

}  // namespace

Mesh read_ply(const fs::path& path) {
  const std::string text = read_whole_file(path);
  const LineError error(path);
  const PlyHeader header = parse_header(text, error);
  check_counts_fit(header, text.size() - header.body, error);
  Mesh mesh;
  PlyReader reader(text, header.body, header.binary, path);
  reader.set_line(header.line_number);
  PlyBody body(mesh, reader, error, header.line_number);
  for (const PlyElement& element : header.elements)
    body.read_element(element);
  body.finish();
  check_mesh(mesh, path.string());
  return mesh;
}

}  // namespace perfuse::geometry
