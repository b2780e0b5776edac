// perfuse convert IN OUT [--to-space S] [--from-space S] [--config FILE] — change format, pixel type,
// channels or colour space. Never overwrites an existing OUT unless --overwrite is given.
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "output_flags.h"
#include "perfuse/base/error.h"
#include "perfuse/base/progress.h"
#include "perfuse/color/color_config.h"
#include "perfuse/image/io.h"
#include "verbs.h"

namespace perfuse::cli {

namespace {

struct ConvertOptions {
  std::string input, output;
  std::string to_space, from_space, config;
  std::string pixel_type;
  std::vector<std::string> channels;
  OutputFlags output_policy;
};

std::optional<image::PixelType> parse_pixel_type(const std::string& name) {
  if (name.empty()) return std::nullopt;
  for (auto type : {image::PixelType::kFloat, image::PixelType::kHalf, image::PixelType::kUInt16,
                    image::PixelType::kUInt8}) {
    if (name == image::pixel_type_name(type)) return type;
  }
  throw Error(ErrorCode::kInvalidArgument,
              fmt::format("--pixel-type \"{}\" is not one of float, half, uint16, uint8", name));
}

void run_convert(const ConvertOptions& options) {
  const auto pixel_type = parse_pixel_type(options.pixel_type);
  check_output(options.output, options.output_policy.policy());
  // Resolve the colour config and spaces before reading, so a typo fails fast.
  std::optional<color::Config> config;
  if (!options.to_space.empty() || !options.from_space.empty()) {
    config = color::Config::load(options.config);
    if (!options.to_space.empty()) config->resolve(options.to_space);
    if (!options.from_space.empty()) config->resolve(options.from_space);
  }

  // Progress in thousandths: reading 0-400, the colour transform 400-500, writing 500-1000.
  Progress progress("converting " + options.input, 1000);
  image::ReadOptions read_options;
  read_options.channels = options.channels;
  read_options.progress = {&progress, 0, 400};
  image::Map map = image::read_map(options.input, read_options);
  if (!options.from_space.empty()) map.set_color_space(config->resolve(options.from_space));
  if (!options.to_space.empty()) color::transform(map, "", options.to_space, *config);
  progress.set_done(500);
  image::WriteOptions write_options;
  write_options.pixel_type = pixel_type;
  write_options.progress = {&progress, 500, 1000};
  image::write_map(map, options.output, write_options);
  progress.finish();
}

}  // namespace

namespace {

Run add_convert(CLI::App& app) {
  auto options = std::make_shared<ConvertOptions>();
  CLI::App* verb =
      app.add_subcommand("convert", "Convert an image's format, pixel type, channels or colour space");
  verb->add_option("input", options->input, "Image to read")->required();
  verb->add_option("output", options->output, "Image to write (format from the extension)")->required();
  verb->add_option("--to-space", options->to_space, "Colour space to convert to (an OpenColorIO name)");
  verb->add_option("--from-space", options->from_space, "Colour space of the input (default: its tag)");
  verb->add_option("--config", options->config,
                   "OpenColorIO config file (default: $OCIO, else Perfuse's own)");
  verb->add_option("--pixel-type", options->pixel_type, "float, half, uint16 or uint8 (default: as read)");
  verb->add_option("--channels", options->channels, "Channels to keep, in order")->delimiter(',');
  add_output_flags(verb, options->output_policy);
  return [options] { run_convert(*options); };
}

const VerbRegistration registration("convert", 20, add_convert);

}  // namespace

}  // namespace perfuse::cli
