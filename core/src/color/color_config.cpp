// color_config.cpp — colour spaces through OpenColorIO; the contract is in perfuse/color/color_config.h.
#include "perfuse/color/color_config.h"

#include <OpenColorIO/OpenColorIO.h>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <system_error>

#include "perfuse/base/error.h"

namespace OCIO = OCIO_NAMESPACE;

namespace perfuse::color {

namespace detail {
// The text of core/data/ocio/perfuse.ocio, generated from builtin_config.cpp.in.
extern const char* const kBuiltinConfigText;
}  // namespace detail

namespace {

// Rows are handed to threads in chunks of about this many pixels.
constexpr int kPixelsPerChunk = 16384;

// OpenColorIO's messages can span lines; the CLI prints an error on one.
std::string one_line(std::string text) {
  std::replace(text.begin(), text.end(), '\n', ' ');
  return text;
}

const OCIO::Config& ocio_config(const Config& config) {
  if (!config.native()) {
    throw Error(ErrorCode::kInvalidArgument,
                "colour config is empty: make one with color::Config::load, builtin or from_file");
  }
  return *static_cast<const OCIO::Config*>(config.native().get());
}

// The planes that hold R, G and B: by name, else the first three channels not named A.
struct ColorPlanes {
  int red = -1, green = -1, blue = -1;
};

ColorPlanes color_planes(const image::Map& map) {
  const ColorPlanes named{map.find_channel("R"), map.find_channel("G"), map.find_channel("B")};
  if (named.red >= 0 && named.green >= 0 && named.blue >= 0) return named;
  if (named.red < 0 && named.green < 0 && named.blue < 0) {
    std::vector<int> colour;
    for (int c = 0; c < map.channels() && colour.size() < 3; ++c) {
      if (map.channel_names()[c] != "A") colour.push_back(c);
    }
    if (colour.size() == 3) return {colour[0], colour[1], colour[2]};
  }
  throw Error(ErrorCode::kInvalidArgument,
              fmt::format("colour transform needs channels R, G and B (or, when none is so named, three "
                          "channels other than A); the map has {} channel{}: {}",
                          map.channels(), map.channels() == 1 ? "" : "s",
                          map.channels() == 0 ? std::string("none")
                                              : fmt::format("{}", fmt::join(map.channel_names(), ", "))));
}

void apply_rows(const OCIO::CPUProcessor& processor, image::Map& map, const ColorPlanes& planes, int y_begin,
                int y_end) {
  const std::size_t offset = static_cast<std::size_t>(y_begin) * map.width();
  OCIO::PlanarImageDesc rows(map.plane(planes.red) + offset, map.plane(planes.green) + offset,
                             map.plane(planes.blue) + offset, nullptr, map.width(), y_end - y_begin);
  processor.apply(rows);
}

// Applies `processor` to the colour planes, split into row chunks across threads (a CPUProcessor is
// safe to apply from several threads at once). Every pixel goes through the same code whatever the
// split, so the result does not depend on `nthreads`.
void apply(const OCIO::CPUProcessor& processor, image::Map& map, const ColorPlanes& planes, int nthreads) {
  if (map.pixel_count() == 0) return;
  const int rows_per_chunk = std::max(1, kPixelsPerChunk / map.width());
  if (nthreads == 1 || map.height() <= rows_per_chunk) {
    apply_rows(processor, map, planes, 0, map.height());
    return;
  }
  const auto run = [&] {
    tbb::parallel_for(tbb::blocked_range<int>(0, map.height(), rows_per_chunk),
                      [&](const tbb::blocked_range<int>& rows) {
                        apply_rows(processor, map, planes, rows.begin(), rows.end());
                      });
  };
  if (nthreads == 0) {
    run();  // the default arena, which honours perfuse::set_default_threads
  } else {
    tbb::task_arena arena(nthreads);
    arena.execute(run);
  }
}

}  // namespace

Config Config::load(const std::filesystem::path& path) {
  if (!path.empty()) return from_file(path);
  const char* environment_path = std::getenv("OCIO");
  if (environment_path != nullptr && *environment_path != '\0') {
    try {
      return from_file(environment_path);
    } catch (const Error& error) {
      throw Error(error.code(), std::string(error.what()) + " (named by $OCIO)");
    }
  }
  return builtin();
}

Config Config::builtin() {
  // Parsed once: the text never changes and an OCIO config is immutable once loaded.
  static const Config cached = [] {
    std::istringstream text(detail::kBuiltinConfigText);
    Config config;
    try {
      config.native_ = OCIO::Config::CreateFromStream(text);
    } catch (const OCIO::Exception& error) {
      throw Error(ErrorCode::kInternal,
                  "the built-in OpenColorIO config (core/data/ocio/perfuse.ocio) does not load: " +
                      one_line(error.what()));
    }
    config.source_ = "built-in";
    return config;
  }();
  return cached;
}

Config Config::from_file(const std::filesystem::path& path) {
  std::error_code status_error;
  const std::filesystem::file_status status = std::filesystem::status(path, status_error);
  if (!std::filesystem::exists(status)) {
    throw Error(ErrorCode::kFileNotFound,
                fmt::format("OpenColorIO config \"{}\" does not exist", path.string()));
  }
  if (std::filesystem::is_directory(status)) {
    throw Error(ErrorCode::kFileRead,
                fmt::format("OpenColorIO config \"{}\" is a folder; expected a .ocio file", path.string()));
  }
  if (!std::ifstream(path)) {
    throw Error(ErrorCode::kFileRead, fmt::format("OpenColorIO config \"{}\" cannot be read", path.string()));
  }
  Config config;
  try {
    config.native_ = OCIO::Config::CreateFromFile(path.c_str());
  } catch (const OCIO::Exception& error) {
    throw Error(ErrorCode::kColorSpace, fmt::format("OpenColorIO config \"{}\" is not a valid config: {}",
                                                    path.string(), one_line(error.what())));
  }
  config.source_ = path.string();
  return config;
}

const char* Config::builtin_text() {
  return detail::kBuiltinConfigText;
}

std::vector<std::string> Config::color_space_names() const {
  // Active and inactive spaces alike: every name listed resolves, and every space that resolves is listed.
  const OCIO::Config& ocio = ocio_config(*this);
  const int count = ocio.getNumColorSpaces(OCIO::SEARCH_REFERENCE_SPACE_ALL, OCIO::COLORSPACE_ALL);
  std::vector<std::string> names;
  names.reserve(count);
  for (int index = 0; index < count; ++index) {
    names.emplace_back(
        ocio.getColorSpaceNameByIndex(OCIO::SEARCH_REFERENCE_SPACE_ALL, OCIO::COLORSPACE_ALL, index));
  }
  return names;
}

std::string Config::resolve(std::string_view name) const {
  // OCIO's getColorSpace matches names, aliases and roles, ignoring case.
  const OCIO::Config& ocio = ocio_config(*this);
  const std::string key(name);
  OCIO::ConstColorSpaceRcPtr space;
  if (!key.empty()) {
    try {
      space = ocio.getColorSpace(key.c_str());
    } catch (const OCIO::Exception&) {
      space = nullptr;  // reported below, with the config's spaces
    }
  }
  if (!space) {
    throw Error(ErrorCode::kColorSpace, fmt::format("unknown colour space \"{}\" (config {} has: {})", key,
                                                    source_, fmt::join(color_space_names(), ", ")));
  }
  return space->getName();
}

bool Config::is_data(std::string_view name) const {
  return ocio_config(*this).getColorSpace(resolve(name).c_str())->isData();
}

void transform(image::Map& map, std::string_view from, std::string_view to, const Config& config,
               int nthreads) {
  if (nthreads < 0) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("nthreads is {}; expected 0 (the process default) or a thread count", nthreads));
  }
  const ColorPlanes planes = color_planes(map);
  const std::string from_name = from.empty() ? map.color_space() : std::string(from);
  if (from_name.empty()) {
    throw Error(ErrorCode::kColorSpace,
                "no source colour space: none was given and the map has no colour-space tag");
  }
  if (to.empty()) throw Error(ErrorCode::kColorSpace, "no destination colour space was given");
  const std::string source = config.resolve(from_name);
  const std::string destination = config.resolve(to);

  // Data (Raw) is not colour: OCIO would pass it through unchanged, which would silently mislabel it.
  const bool source_is_data = config.is_data(source), destination_is_data = config.is_data(destination);
  if (source_is_data || destination_is_data) {
    if (source != destination) {
      throw Error(
          ErrorCode::kColorSpace,
          fmt::format("cannot transform colour space \"{}\"{} to \"{}\": \"{}\" holds data, not colour "
                      "(config {}); data can only stay in its own space",
                      source, from.empty() ? " (the map's tag)" : "", destination,
                      source_is_data ? source : destination, config.source()));
    }
    map.set_color_space(destination);
    return;
  }

  const OCIO::Config& ocio = ocio_config(config);
  try {
    // Lossless optimisation only: no fast pow/log approximations, so values are as exact as float allows.
    const OCIO::ConstCPUProcessorRcPtr processor =
        ocio.getProcessor(source.c_str(), destination.c_str())
            ->getOptimizedCPUProcessor(OCIO::BIT_DEPTH_F32, OCIO::BIT_DEPTH_F32, OCIO::OPTIMIZATION_LOSSLESS);
    if (!processor->isNoOp()) apply(*processor, map, planes, nthreads);
  } catch (const OCIO::Exception& error) {
    throw Error(ErrorCode::kColorSpace,
                fmt::format("OpenColorIO cannot transform \"{}\" to \"{}\" (config {}): {}", source,
                            destination, config.source(), one_line(error.what())));
  }
  map.set_color_space(destination);
}

image::Map transformed(const image::Map& map, std::string_view from, std::string_view to,
                       const Config& config, int nthreads) {
  image::Map result = map;
  transform(result, from, to, config, nthreads);
  return result;
}

}  // namespace perfuse::color
