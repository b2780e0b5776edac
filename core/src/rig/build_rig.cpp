#include "perfuse/rig/build_rig.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <set>

#include <fmt/format.h>

#include "perfuse/base/error.h"
#include "perfuse/base/progress.h"
#include "perfuse/base/version.h"
#include "perfuse/blend/disc_statistics.h"
#include "perfuse/blend/gaussian_match.h"
#include "perfuse/image/map_algo.h"
#include "perfuse/rig/wheel_weights.h"

namespace perfuse::rig {

namespace {

using image::Map;

void check_input(const Map& map, const std::string& what, const Map& neutral) {
  if (map.empty()) throw Error(ErrorCode::kInvalidArgument, fmt::format("{}: the map is empty", what));
  if (map.channels() != 1) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{}: {} channels, expected one (haemoglobin or melanin)", what, map.channels()));
  }
  if (map.width() != neutral.width() || map.height() != neutral.height()) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{}: {} x {}, expected {} x {} like the neutral haemoglobin", what, map.width(),
                            map.height(), neutral.width(), neutral.height()));
  }
}

std::int64_t count_non_finite(const Map& map, const std::string& what) {
  std::int64_t count = 0;
  for (std::size_t i = 0; i < map.pixel_count(); ++i)
    count += !std::isfinite(map.data()[i]);
  if (count == std::int64_t(map.pixel_count())) {
    throw Error(ErrorCode::kInvalidArgument, fmt::format("{}: every value is NaN or Inf", what));
  }
  return count;
}

Map single(int width, int height, const std::string& channel) {
  return Map(width, height, {channel});
}

// Downsamples `full` by f into a one-channel map named `channel`; returns max |up(low) − full|.
double downsample(const Map& full, int factor, const std::string& channel, Map& low, int nthreads) {
  low = image::downsample_box(full, factor, nthreads);
  low.set_channel_name(0, channel);
  const Map up = image::resample_bilinear(low, full.width(), full.height(), nthreads);
  double error = 0;
  for (std::size_t i = 0; i < full.pixel_count(); ++i)
    error = std::max(error, double(std::abs(up.data()[i] - full.data()[i])));
  return error;
}

std::string now_utc() {
  const std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&t, &tm);
  char text[32];
  std::strftime(text, sizeof(text), "%Y-%m-%dT%H:%M:%SZ", &tm);
  return text;
}

// Every check of build_rig's inputs, before any work: sizes, channels, names, options.
void validate_build_inputs(const Map& hn, const Map& neutral_melanin,
                           const std::vector<NamedMap>& expressions, const RigBuildOptions& options) {
  if (hn.empty()) throw Error(ErrorCode::kInvalidArgument, "neutral haemoglobin: the map is empty");
  check_input(hn, "neutral haemoglobin", hn);
  check_input(neutral_melanin, "neutral melanin", hn);
  if (options.radius < 1) {
    throw Error(ErrorCode::kInvalidArgument, fmt::format("radius must be >= 1, got {}", options.radius));
  }
  if (options.downsample_factor < 1 || options.downsample_factor > std::min(hn.width(), hn.height())) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("downsample factor must be in 1 … {}, got {}", std::min(hn.width(), hn.height()),
                            options.downsample_factor));
  }
  if (expressions.empty())
    throw Error(ErrorCode::kInvalidArgument, "a rig needs at least one expression map");
  std::set<std::string> names;
  for (const auto& e : expressions) {
    const std::string what =
        fmt::format("expression \"{}\"{}", e.name, e.source.empty() ? "" : " (" + e.source + ")");
    if (!valid_expression_name(e.name)) {
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("{}: expected a name of letters, digits, '_' or '-' (not \"neutral\")", what));
    }
    if (!names.insert(e.name).second)
      throw Error(ErrorCode::kInvalidArgument, fmt::format("{}: given twice", what));
    check_input(e.map, what, hn);
  }
  const auto known = [&names] {
    std::string list;
    for (const std::string& n : names)
      list += (list.empty() ? "" : ", ") + n;
    return list;
  };
  for (const auto& [name, gain] : options.gains) {
    if (!names.count(name)) {
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("gain for \"{}\": the rig has no expression of that name (it has: {}); add "
                              "--expression {}=FILE or leave the gain out",
                              name, known(), name));
    }
    if (!std::isfinite(gain) || gain <= 0) {
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("gain for \"{}\" is {}, expected > 0", name, gain));
    }
  }
  for (const auto& [name, angle] : options.angles) {
    if (!names.count(name)) {
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("angle for \"{}\": the rig has no expression of that name (it has: {})", name,
                              known()));
    }
    if (!std::isfinite(angle)) {
      throw Error(ErrorCode::kInvalidArgument, fmt::format("angle for \"{}\" is not finite", name));
    }
  }
}

// bias_i = μi and scale_i = σi / max(σn, floor) at full resolution, downsampled with their measured
// error; where the expression's disc holds no finite value, the neutral's (bias μn, scale 1).
RigExpression expression_from_map(const NamedMap& e, const Map& sigma_n, const Map& mu_n, double sigma_floor,
                                  const std::map<std::string, double>& wheel,
                                  const RigBuildOptions& options) {
  const int nthreads = options.nthreads, f = options.downsample_factor;
  const int width = mu_n.width(), height = mu_n.height();
  const std::size_t pixels = mu_n.pixel_count();
  blend::DiscStatisticsOptions stats_options;
  stats_options.radius = options.radius;
  const blend::DiscStatistics stats = blend::disc_statistics(e.map, stats_options, nthreads);
  Map bias = single(width, height, "bias"), scale = single(width, height, "scale");
  for (std::size_t i = 0; i < pixels; ++i) {
    const float mu = stats.mean.data()[i], sigma = stats.stddev.data()[i];
    if (!std::isfinite(mu)) {  // no finite value in the disc: fall back to the neutral
      bias.data()[i] = mu_n.data()[i];
      scale.data()[i] = 1.0f;
      continue;
    }
    bias.data()[i] = mu;
    scale.data()[i] = float(blend::local_scale(sigma, sigma_n.data()[i], sigma_floor));
  }
  RigExpression expression;
  expression.name = e.name;
  expression.source = e.source;
  const auto gain = options.gains.find(e.name);
  expression.gain = gain != options.gains.end() ? gain->second : default_gain(e.name);
  const auto angle = options.angles.find(e.name);
  if (angle != options.angles.end()) {
    expression.wheel_angle_degrees = angle->second;
  } else if (wheel.count(e.name)) {
    expression.wheel_angle_degrees = wheel.at(e.name);
  }
  expression.bias_error = downsample(bias, f, "bias", expression.bias, nthreads);
  expression.scale_error = downsample(scale, f, "scale", expression.scale, nthreads);
  return expression;
}

}  // namespace

RigState state_from_map(const Rig& rig, const NamedMap& gain, int nthreads, std::int64_t* non_finite) {
  const std::string what =
      fmt::format("state \"{}\"{}", gain.name, gain.source.empty() ? "" : " (" + gain.source + ")");
  if (!valid_expression_name(gain.name)) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{}: expected a name of letters, digits, '_' or '-' (not \"neutral\")", what));
  }
  if (rig.find_expression(gain.name) >= 0 || rig.find_state(gain.name) >= 0) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{}: the rig already has an expression or state of that name", what));
  }
  if (gain.map.empty() || gain.map.channels() != 1 || gain.map.width() != rig.width ||
      gain.map.height() != rig.height) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{}: {} x {} x {}, expected a gain map of {} x {} x 1 like the neutral", what,
                            gain.map.width(), gain.map.height(), gain.map.channels(), rig.width, rig.height));
  }
  Map full = gain.map;
  std::int64_t masked = 0;
  for (std::size_t i = 0; i < full.pixel_count(); ++i) {
    float& g = full.data()[i];
    if (!std::isfinite(g)) {  // outside the painted area: no change
      g = 1.0f;
      ++masked;
      continue;
    }
    if (g < 0) {
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("{}: gain {} at pixel {}, {}, expected >= 0 (a factor on the haemoglobin)",
                              what, g, i % full.width(), i / full.width()));
    }
  }
  if (non_finite) *non_finite = masked;
  RigState state;
  state.name = gain.name;
  state.source = gain.source;
  state.gain_error = downsample(full, rig.downsample_factor, "gain", state.gain, nthreads);
  return state;
}

double default_gain(const std::string& name) {
  if (name == "anger") return 1.27;
  if (name == "fear") return 0.81;
  return 1.0;
}

Rig build_rig(const Map& neutral_haemoglobin, const Map& neutral_melanin,
              const std::vector<NamedMap>& expressions, const RigBuildOptions& options,
              RigBuildReport* report) {
  const Map& hn = neutral_haemoglobin;
  validate_build_inputs(hn, neutral_melanin, expressions, options);  // everything before any work

  RigBuildReport found;
  found.non_finite["neutral"] = count_non_finite(hn, "neutral haemoglobin");
  found.non_finite["melanin"] = count_non_finite(neutral_melanin, "neutral melanin");
  for (const auto& e : expressions)
    found.non_finite[e.name] = count_non_finite(e.map, fmt::format("expression \"{}\"", e.name));

  const int nthreads = options.nthreads, f = options.downsample_factor;
  Rig rig;
  rig.subject = options.subject;
  rig.blending = options.blending;
  rig.width = hn.width();
  rig.height = hn.height();
  rig.radius = options.radius;
  rig.downsample_factor = f;
  rig.neutral_haemoglobin = hn;
  rig.neutral_haemoglobin.set_channel_name(0, "haemoglobin");
  rig.neutral_melanin = neutral_melanin;
  rig.neutral_melanin.set_channel_name(0, "melanin");
  if (!hn.unit().empty()) rig.haemoglobin_unit = hn.unit();
  if (!neutral_melanin.unit().empty()) rig.melanin_unit = neutral_melanin.unit();

  // Neutral statistics; where a disc holds no finite value, the neutral's global mean.
  blend::DiscStatisticsOptions stats_options;
  stats_options.radius = options.radius;
  const blend::DiscStatistics neutral = blend::disc_statistics(hn, stats_options, nthreads);
  const auto global = image::channel_stats(hn, {}, nthreads)[0];
  rig.sigma_floor =
      options.sigma_floor >= 0 ? options.sigma_floor : options.sigma_floor_relative * global.stddev;
  const std::size_t pixels = hn.pixel_count();
  Map mu_n = neutral.mean;
  for (std::size_t i = 0; i < pixels; ++i) {
    if (!std::isfinite(mu_n.data()[i])) mu_n.data()[i] = float(global.mean);
    found.guarded_pixels += !(neutral.stddev.data()[i] > rig.sigma_floor);
  }
  downsample(mu_n, f, "bias", rig.neutral_bias, nthreads);
  // H0 against the upsampled stored bias0 (rig.h): the neutral alone is then Hn exactly. Masked
  // (non-finite) neutral pixels get H0 = 0, i.e. the local mean.
  const Map mu_n_up = image::resample_bilinear(rig.neutral_bias, rig.width, rig.height, nthreads);
  rig.h0 = single(rig.width, rig.height, "h0");
  for (std::size_t i = 0; i < pixels; ++i) {
    const float v = hn.data()[i];
    rig.h0.data()[i] = std::isfinite(v) ? v - mu_n_up.data()[i] : 0.0f;
  }
  if (options.progress) options.progress->advance();

  std::map<std::string, double> wheel;
  for (const auto& spoke : default_wheel())
    wheel[spoke.name] = spoke.angle_degrees;
  for (const auto& e : expressions) {
    rig.expressions.push_back(expression_from_map(e, neutral.stddev, mu_n, rig.sigma_floor, wheel, options));
    if (options.progress) options.progress->advance();
  }

  rig.provenance["tool"] = std::string("perfuse ") + version_string();
  rig.provenance["created"] = now_utc();
  rig.provenance["method"] = "Gaussian local histogram matching (docs/science.md §4, Eq 4.12, 4.15)";
  if (report) *report = found;
  return rig;
}

}  // namespace perfuse::rig
