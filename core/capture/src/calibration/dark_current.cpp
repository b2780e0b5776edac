// Dark current: per-pixel straight-line fit against temperature (docs/science.md §2.3).
#include "perfuse/capture/dark_current.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "perfuse/base/error.h"

namespace perfuse::capture {

image::Map fit_dark_current(const std::vector<image::Map>& frames,
                            const std::vector<double>& temperatures_c) {
  if (frames.empty())
    throw Error(ErrorCode::kInvalidArgument, "dark fit: no frames (expected lens-cap frames)");
  if (frames.size() != temperatures_c.size())
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("dark fit: {} frames but {} temperatures (expected one per frame)", frames.size(),
                            temperatures_c.size()));
  const image::Map& first = frames.front();
  for (std::size_t f = 0; f < frames.size(); ++f) {
    if (frames[f].width() != first.width() || frames[f].height() != first.height() ||
        frames[f].channel_names() != first.channel_names())
      throw Error(
          ErrorCode::kInvalidArgument,
          fmt::format("dark fit: frame {} is {} x {} with {} channel(s), but frame 1 is {} x {} with {} "
                      "(expected frames of one size)",
                      f + 1, frames[f].width(), frames[f].height(), frames[f].channels(), first.width(),
                      first.height(), first.channels()));
    if (!std::isfinite(temperatures_c[f]))
      throw Error(ErrorCode::kInvalidArgument, fmt::format("dark fit: temperature {} is not finite", f + 1));
  }
  // Least squares of N = S T + B: S = cov(T, N) / var(T), B = mean(N) − S mean(T).
  const double count = static_cast<double>(frames.size());
  double mean_t = 0;
  for (double t : temperatures_c)
    mean_t += t / count;
  double var_t = 0;
  for (double t : temperatures_c)
    var_t += (t - mean_t) * (t - mean_t);
  const bool constant = var_t <= 1e-12 * std::max(1.0, mean_t * mean_t);
  std::vector<std::string> names;
  for (const std::string& name : first.channel_names()) {
    names.push_back(name + ".scale");
    names.push_back(name + ".bias");
  }
  image::Map dark(first.width(), first.height(), names);
  dark.set_color_space("Raw");
  const std::size_t pixels = first.pixel_count();
  for (int c = 0; c < first.channels(); ++c) {
    float* scale = dark.plane(2 * c);
    float* bias = dark.plane(2 * c + 1);
    for (std::size_t i = 0; i < pixels; ++i) {
      double mean_n = 0, cov = 0;
      for (const image::Map& frame : frames)
        mean_n += frame.plane(c)[i] / count;
      if (!constant)
        for (std::size_t f = 0; f < frames.size(); ++f)
          cov += (temperatures_c[f] - mean_t) * (frames[f].plane(c)[i] - mean_n);
      const double s = constant ? 0.0 : cov / var_t;
      scale[i] = static_cast<float>(s);
      bias[i] = static_cast<float>(mean_n - s * mean_t);
    }
  }
  return dark;
}

image::Map subtract_dark_current(const image::Map& raw, const image::Map& dark, double temperature_c) {
  if (raw.width() != dark.width() || raw.height() != dark.height())
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("dark subtract: the frame is {} x {} but the dark model {} x {}", raw.width(),
                            raw.height(), dark.width(), dark.height()));
  if (!std::isfinite(temperature_c))
    throw Error(ErrorCode::kInvalidArgument, "dark subtract: --temperature must be finite");
  image::Map out = raw;
  for (int c = 0; c < raw.channels(); ++c) {
    const std::string& name = raw.channel_names()[c];
    int scale = dark.find_channel(name + ".scale"), bias = dark.find_channel(name + ".bias");
    if ((scale < 0 || bias < 0) && dark.channels() == 2) scale = 0, bias = 1;  // one-channel model, any name
    if (scale < 0 || bias < 0)
      throw Error(
          ErrorCode::kChannelNotFound,
          fmt::format("dark subtract: the dark model has no '{0}.scale' / '{0}.bias' for channel '{0}'",
                      name));
    const float* s = dark.plane(scale);
    const float* b = dark.plane(bias);
    float* values = out.plane(c);
    for (std::size_t i = 0; i < raw.pixel_count(); ++i)
      values[i] = std::max(0.0f, static_cast<float>(values[i] - (s[i] * temperature_c + b[i])));
  }
  return out;
}

}  // namespace perfuse::capture
