#include "perfuse/geometry/read_mesh.h"

#include <algorithm>
#include <cctype>
#include <string>

#include <fmt/format.h>

#include "perfuse/base/error.h"

namespace fs = std::filesystem;

namespace perfuse::geometry {

Mesh read_mesh(const fs::path& path) {
  std::string extension = path.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  if (extension == ".obj") return read_obj(path);
  if (extension == ".ply") return read_ply(path);
  throw Error(ErrorCode::kInvalidArgument,
              fmt::format("{}: unknown mesh format \"{}\", expected .obj or .ply", path.string(), extension));
}

}  // namespace perfuse::geometry
