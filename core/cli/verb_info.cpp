// perfuse info FILE [--json] — what a file holds: size, channels, colour space, per-channel statistics.
#include <cmath>
#include <iostream>
#include <memory>
#include <string>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#include "perfuse/base/progress.h"
#include "perfuse/image/io.h"
#include "perfuse/image/map_algo.h"
#include "verbs.h"

namespace perfuse::cli {

namespace {

struct InfoOptions {
  std::string file;
  bool json = false;
  bool stats = true;
};

nlohmann::json number_or_null(double value, std::int64_t finite_count) {
  return finite_count > 0 ? nlohmann::json(value) : nlohmann::json(nullptr);
}

// The file's header (and with --stats each channel's statistics) as JSON.
void print_info_json(const InfoOptions& options, const image::FileInfo& info,
                     const std::vector<image::ChannelStats>& stats) {
  nlohmann::json out;
  out["file"] = options.file;
  out["format"] = info.format;
  out["width"] = info.width;
  out["height"] = info.height;
  out["color_space"] = info.color_space;
  out["unit"] = info.unit;
  out["channels"] = nlohmann::json::array();
  for (std::size_t c = 0; c < info.channel_names.size(); ++c) {
    nlohmann::json channel = {{"name", info.channel_names[c]},
                              {"pixel_type", image::pixel_type_name(info.pixel_types[c])}};
    if (options.stats) {
      const image::ChannelStats& s = stats[c];
      channel["min"] = number_or_null(s.min, s.finite_count);
      channel["max"] = number_or_null(s.max, s.finite_count);
      channel["mean"] = number_or_null(s.mean, s.finite_count);
      channel["stddev"] = number_or_null(s.stddev, s.finite_count);
      channel["finite_count"] = s.finite_count;
      channel["nan_count"] = s.nan_count;
      channel["inf_count"] = s.inf_count;
    }
    out["channels"].push_back(channel);
  }
  nlohmann::json metadata = nlohmann::json::object();
  for (const auto& [name, value] : info.metadata)
    metadata[name] = value.to_string();
  out["metadata"] = metadata;
  std::cout << out.dump(2) << "\n";
}

// The same as text.
void print_info_text(const InfoOptions& options, const image::FileInfo& info,
                     const std::vector<image::ChannelStats>& stats) {
  std::cout << fmt::format("{}: {} x {}, {} channel{} ({}), {}\n", options.file, info.width, info.height,
                           info.channel_names.size(), info.channel_names.size() == 1 ? "" : "s",
                           fmt::join(info.channel_names, ", "), info.format);
  std::cout << fmt::format("  colour space: {}\n", info.color_space);
  if (!info.unit.empty()) std::cout << fmt::format("  unit: {}\n", info.unit);
  for (std::size_t c = 0; c < info.channel_names.size(); ++c) {
    std::cout << fmt::format("  {:<12} {:<6}", info.channel_names[c],
                             image::pixel_type_name(info.pixel_types[c]));
    if (options.stats) {
      const image::ChannelStats& s = stats[c];
      std::cout << fmt::format(" min {:<12.7g} max {:<12.7g} mean {:<12.7g} stddev {:<12.7g}", s.min, s.max,
                               s.mean, s.stddev);
      if (s.nan_count || s.inf_count) std::cout << fmt::format(" NaN {} Inf {}", s.nan_count, s.inf_count);
    }
    std::cout << "\n";
  }
  for (const auto& [name, value] : info.metadata) {
    std::cout << fmt::format("  {}: {}\n", name, value.to_string());
  }
}

void run_info(const InfoOptions& options) {
  Progress progress("reading " + options.file, 2);
  const image::FileInfo info = image::read_file_info(options.file);
  std::vector<image::ChannelStats> stats;
  if (options.stats) {
    const image::Map map = image::read_map(options.file);
    progress.advance();
    stats = image::channel_stats(map);
  }
  progress.advance();
  progress.finish();
  if (options.json)
    print_info_json(options, info, stats);
  else
    print_info_text(options, info, stats);
}

}  // namespace

namespace {

Run add_info(CLI::App& app) {
  auto options = std::make_shared<InfoOptions>();
  CLI::App* verb =
      app.add_subcommand("info", "Size, channels, colour space and per-channel statistics of an image");
  verb->add_option("file", options->file, "Image file (EXR, TIFF, PNG, JPEG, ...)")->required();
  verb->add_flag("--json", options->json, "Machine-readable output");
  verb->add_flag("!--no-stats", options->stats, "Header only: do not read the pixels");
  return [options] { run_info(*options); };
}

const VerbRegistration registration("info", 10, add_info);

}  // namespace

}  // namespace perfuse::cli
