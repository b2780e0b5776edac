// perfuse/color/color_config.h — colour spaces through OpenColorIO.
//
// Debian's OpenColorIO 2.1 ships no built-in configs, so Perfuse carries its own small config
// (core/data/ocio/perfuse.ocio, compiled into the library): Linear Rec.709 (scene linear), sRGB
// (the sRGB encoding of Rec.709 primaries), ACES2065-1, ACEScg, CIE XYZ D65 and Raw (data, never
// transformed). Any user config can be used instead: an explicit path, else $OCIO.
//
// Failures throw perfuse::Error naming the space or config and what was expected: kColorSpace for an
// unknown space or a bad config, kFileNotFound / kFileRead for a config file that is missing or unreadable,
// kInvalidArgument for a map without three colour channels.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "perfuse/image/map.h"

namespace perfuse::color {

class Config {
 public:
  // An explicit config file when `path` is not empty, else $OCIO when it is set, else the built-in one.
  static Config load(const std::filesystem::path& path = {});
  static Config builtin();
  static Config from_file(const std::filesystem::path& path);
  // The text of the built-in config (what `perfuse color config` would print).
  static const char* builtin_text();

  // "built-in" or the config file's path.
  const std::string& source() const { return source_; }
  std::vector<std::string> color_space_names() const;
  // The config's own name for a colour space given by name, alias or role (case-insensitive).
  // Throws Error(kColorSpace) naming `name` and listing the config's spaces.
  std::string resolve(std::string_view name) const;
  bool is_data(std::string_view name) const;

  // The OpenColorIO config (an OCIO::ConstConfigRcPtr), for code inside the core.
  const std::shared_ptr<const void>& native() const { return native_; }

 private:
  std::shared_ptr<const void> native_;
  std::string source_;
};

// Transforms the map's colour channels in place from `from` to `to` and sets its colour-space tag
// to `to`. The colour channels are R, G, B by name, or the first three when none is so named (an
// alpha channel named A is left alone); fewer than three throws Error(kInvalidArgument) naming the
// channels. An empty `from` means the map's own tag. From or to a data space (Raw) is an error unless
// both are the same space.
void transform(image::Map& map, std::string_view from, std::string_view to, const Config& config,
               int nthreads = 0);
image::Map transformed(const image::Map& map, std::string_view from, std::string_view to,
                       const Config& config, int nthreads = 0);

}  // namespace perfuse::color
