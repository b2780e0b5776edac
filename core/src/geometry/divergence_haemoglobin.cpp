// The geometric model at run time (perfuse/geometry/divergence_haemoglobin.h): in the host runtime too.
#include "perfuse/geometry/divergence_haemoglobin.h"

#include <cmath>

#include <fmt/format.h>

#include "perfuse/base/error.h"
#include "triangles.h"

namespace perfuse::geometry {

image::Map divergence_haemoglobin(const image::Map& neutral, const image::Map& beta,
                                  const image::Map& divergence, int nthreads) {
  auto check = [&](const image::Map& map, const char* what) {
    if (map.empty() || map.width() != neutral.width() || map.height() != neutral.height() ||
        map.channels() != 1) {
      throw Error(
          ErrorCode::kInvalidArgument,
          fmt::format("divergence haemoglobin: {} is {} x {} x {}, expected {} x {} x 1 (the neutral's size)",
                      what, map.width(), map.height(), map.channels(), neutral.width(), neutral.height()));
    }
  };
  if (neutral.empty() || neutral.channels() != 1) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("divergence haemoglobin: the neutral map must have one channel, got {}",
                            neutral.channels()));
  }
  check(beta, "beta");
  check(divergence, "divergence");
  image::Map out = neutral;
  out.set_channel_name(0, "haemoglobin");
  const int width = neutral.width();
  detail::parallel_ranges(neutral.height(), nthreads, 8, [&](int y_begin, int y_end) {
    for (int y = y_begin; y < y_end; ++y) {
      for (int x = 0; x < width; ++x) {
        const float b = beta.at(x, y, 0), d = divergence.at(x, y, 0);
        if (std::isfinite(b) && std::isfinite(d)) out.at(x, y, 0) = neutral.at(x, y, 0) + b * d;
      }
    }
  });
  return out;
}

std::vector<double> divergence_haemoglobin(const std::vector<double>& neutral,
                                           const std::vector<double>& beta,
                                           const std::vector<double>& divergence) {
  if (beta.size() != neutral.size() || divergence.size() != neutral.size()) {
    throw Error(
        ErrorCode::kInvalidArgument,
        fmt::format("divergence haemoglobin: {} neutral, {} beta and {} divergence values, expected the same",
                    neutral.size(), beta.size(), divergence.size()));
  }
  std::vector<double> out(neutral.size());
  for (std::size_t i = 0; i < out.size(); ++i)
    out[i] = std::isfinite(beta[i]) && std::isfinite(divergence[i]) ? neutral[i] + beta[i] * divergence[i]
                                                                    : neutral[i];
  return out;
}

}  // namespace perfuse::geometry
