// gaussian_match (Eq 4.12) and histogram_match (Eq 4.1–4.2): the two local histogram matchings.
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <fmt/format.h>

#include "parallel.h"
#include "perfuse/base/error.h"
#include "perfuse/blend/disc_statistics.h"
#include "perfuse/blend/gaussian_match.h"
#include "perfuse/blend/histogram_match.h"

namespace perfuse::blend {

namespace {

using image::Map;

void check_inputs(const Map& source, const std::vector<const Map*>& targets,
                  const std::vector<double>& weights, const MatchOptions& options, const char* op) {
  if (source.empty())
    throw Error(ErrorCode::kInvalidArgument, fmt::format("{}: the source map is empty", op));
  if (targets.empty()) throw Error(ErrorCode::kInvalidArgument, fmt::format("{}: no target maps", op));
  if (weights.size() != targets.size()) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{}: {} weights for {} targets", op, weights.size(), targets.size()));
  }
  for (std::size_t j = 0; j < targets.size(); ++j) {
    const Map* t = targets[j];
    if (!t || t->width() != source.width() || t->height() != source.height() ||
        t->channels() != source.channels()) {
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("{}: target {} is {} x {} x {}, expected {} x {} x {} like the source", op, j,
                              t ? t->width() : 0, t ? t->height() : 0, t ? t->channels() : 0, source.width(),
                              source.height(), source.channels()));
    }
    if (!std::isfinite(weights[j])) {
      throw Error(ErrorCode::kInvalidArgument, fmt::format("{}: weight {} is not finite", op, j));
    }
  }
  if (!(options.sigma_floor >= 0)) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{}: sigma_floor must be >= 0, got {}", op, options.sigma_floor));
  }
}

Map like(const Map& source) {
  Map out(source.width(), source.height(), source.channel_names());
  out.set_color_space(source.color_space());
  out.set_unit(source.unit());
  out.metadata() = source.metadata();
  return out;
}

bool excluded(const Map* mask, std::size_t index) {
  if (!mask) return false;
  const float m = mask->plane(0)[index];
  return !(m > 0.0f) || !std::isfinite(m);
}

}  // namespace

Map gaussian_match(const Map& source, const std::vector<const Map*>& targets,
                   const std::vector<double>& weights, const MatchOptions& options, int nthreads) {
  check_inputs(source, targets, weights, options, "gaussian_match");
  const DiscStatisticsOptions stats_options{options.radius, options.mask};
  const DiscStatistics neutral = disc_statistics(source, stats_options, nthreads);
  // Σ wj μj and Σ wj σj, accumulated in double.
  std::vector<double> mean_sum(source.pixel_count() * source.channels(), 0.0);
  std::vector<double> sigma_sum(mean_sum.size(), 0.0);
  for (std::size_t j = 0; j < targets.size(); ++j) {
    const DiscStatistics target = disc_statistics(*targets[j], stats_options, nthreads);
    for (std::size_t i = 0; i < mean_sum.size(); ++i) {
      mean_sum[i] += weights[j] * target.mean.data()[i];
      sigma_sum[i] += weights[j] * target.stddev.data()[i];
    }
  }
  Map out = like(source);
  const std::size_t pixels = source.pixel_count();
  for (std::size_t i = 0; i < mean_sum.size(); ++i) {
    const float value = source.data()[i];
    if (!std::isfinite(value) || excluded(options.mask, i % pixels)) {
      out.data()[i] = std::numeric_limits<float>::quiet_NaN();
      continue;
    }
    const double scale = local_scale(sigma_sum[i], neutral.stddev.data()[i], options.sigma_floor);
    out.data()[i] =
        static_cast<float>(mean_sum[i] + scale * (double(value) - neutral.mean.data()[i]));  // Eq 4.12
  }
  return out;
}

Map histogram_match(const Map& source, const std::vector<const Map*>& targets,
                    const std::vector<double>& weights, const MatchOptions& options, int nthreads) {
  check_inputs(source, targets, weights, options, "histogram_match");
  if (options.radius < 0) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("histogram_match: radius must be >= 0, got {}", options.radius));
  }
  const Map* mask = options.mask;
  if (mask &&
      (mask->width() != source.width() || mask->height() != source.height() || mask->channels() != 1)) {
    throw Error(ErrorCode::kInvalidArgument, "histogram_match: the mask must be W x H x 1 like the source");
  }
  const int r = options.radius, width = source.width(), height = source.height();
  std::vector<std::pair<int, int>> offsets;  // (dx, dy) of the discrete disc
  for (int dy = -r; dy <= r; ++dy) {
    const int h = disc_half_width(r, dy);
    for (int dx = -h; dx <= h; ++dx)
      offsets.emplace_back(dx, dy);
  }
  Map out = like(source);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int c = 0; c < source.channels(); ++c) {
    detail::parallel_chunks(height, 4, nthreads, [&](int y_begin, int y_end) {
      std::vector<float> values;
      values.reserve(offsets.size());
      for (int y = y_begin; y < y_end; ++y) {
        for (int x = 0; x < width; ++x) {
          const std::size_t centre = std::size_t(y) * width + x;
          // Collects the valid values of `map` in the disc around (x, y).
          auto gather = [&](const Map& map) {
            values.clear();
            const float* plane = map.plane(c);
            for (const auto& [dx, dy] : offsets) {
              const std::size_t index =
                  std::size_t(mirror_index(y + dy, height)) * width + mirror_index(x + dx, width);
              const float v = plane[index];
              if (std::isfinite(v) && !excluded(mask, index)) values.push_back(v);
            }
          };
          const float p = source.plane(c)[centre];
          if (!std::isfinite(p) || excluded(mask, centre)) {
            out.plane(c)[centre] = nan;
            continue;
          }
          // Eq 4.1: the source's empirical CDF at p (mid-rank).
          gather(source);
          std::size_t less = 0, equal = 0;
          for (float v : values) {
            less += v < p;
            equal += v == p;
          }
          const double u = (double(less) + 0.5 * double(equal)) / double(values.size());
          // Eq 4.2: the weighted sum of the targets' inverse CDFs at u.
          double result = 0;
          for (std::size_t j = 0; j < targets.size() && !std::isnan(result); ++j) {
            gather(*targets[j]);
            if (values.empty()) {
              result = std::numeric_limits<double>::quiet_NaN();
              break;
            }
            const double position =
                std::clamp(u * double(values.size()) - 0.5, 0.0, double(values.size() - 1));
            const std::size_t k = static_cast<std::size_t>(position);
            const double fraction = position - double(k);
            std::nth_element(values.begin(), values.begin() + k, values.end());
            double quantile = values[k];
            if (fraction > 0 && k + 1 < values.size()) {
              const float next = *std::min_element(values.begin() + k + 1, values.end());
              quantile += fraction * (double(next) - quantile);
            }
            result += weights[j] * quantile;
          }
          out.plane(c)[centre] = static_cast<float>(result);
        }
      }
    });
  }
  return out;
}

}  // namespace perfuse::blend
