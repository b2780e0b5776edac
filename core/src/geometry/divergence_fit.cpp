#include "perfuse/geometry/divergence_fit.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include <fmt/format.h>

#include "perfuse/base/error.h"
#include "triangles.h"

namespace perfuse::geometry {

// frame < 0: a frame of the error pass.
void DivergenceFitAccumulator::check(const image::Map& predictor, const image::Map& haemoglobin,
                                     int frame) const {
  const std::string which = frame >= 0 ? fmt::format("frame {}", frame) : std::string("a frame");
  for (const auto& [map, what] :
       {std::pair{&predictor, "predictor"}, std::pair{&haemoglobin, "haemoglobin"}}) {
    if (map->empty() || map->width() != width_ || map->height() != height_ || map->channels() != 1) {
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("divergence fit: {} {} is {} x {} x {}, expected {} x {} x 1", what, which,
                              map->width(), map->height(), map->channels(), width_, height_));
    }
  }
}

void DivergenceFitAccumulator::add(const image::Map& predictor, const image::Map& haemoglobin, int nthreads) {
  if (frames_ == 0) {
    width_ = predictor.width();
    height_ = predictor.height();
    check(predictor, haemoglobin, 0);
    const std::size_t texels = std::size_t(width_) * height_;
    x0_.assign(texels, 0.0f);
    y0_.assign(texels, 0.0f);
    if (options_.relative_to_first_frame) {
      x0_.assign(predictor.plane(0), predictor.plane(0) + texels);
      y0_.assign(haemoglobin.plane(0), haemoglobin.plane(0) + texels);
    }
    sums_.assign(texels, {0, 0, 0, 0, 0});
    finite_.assign(texels, 1);
  }
  check(predictor, haemoglobin, frames_);
  const float* xs = predictor.plane(0);
  const float* ys = haemoglobin.plane(0);
  detail::parallel_ranges(height_, nthreads, 8, [&](int y_begin, int y_end) {
    for (std::size_t i = std::size_t(y_begin) * width_; i < std::size_t(y_end) * width_; ++i) {
      const double x = double(xs[i]) - x0_[i], y = double(ys[i]) - y0_[i];
      if (!std::isfinite(x) || !std::isfinite(y)) {
        finite_[i] = 0;
        continue;
      }
      auto& sum = sums_[i];
      sum[0] += x;
      sum[1] += y;
      sum[2] += x * x;
      sum[3] += y * y;
      sum[4] += x * y;
    }
  });
  ++frames_;
}

DivergenceFit DivergenceFitAccumulator::finish(int nthreads) const {
  if (frames_ < 2) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("divergence fit: {} frames added, the fit needs at least 2", frames_));
  }
  const float nan = std::numeric_limits<float>::quiet_NaN();
  DivergenceFit fit;
  fit.beta = image::Map(width_, height_, {"beta"}, nan);
  fit.pearson = image::Map(width_, height_, {"pearson"}, nan);
  float* beta = fit.beta.plane(0);
  float* pearson = fit.pearson.plane(0);
  const double n = frames_;
  detail::parallel_ranges(height_, nthreads, 8, [&](int y_begin, int y_end) {
    for (std::size_t i = std::size_t(y_begin) * width_; i < std::size_t(y_end) * width_; ++i) {
      if (!finite_[i]) continue;
      const auto& [sx, sy, sxx, syy, sxy] = sums_[i];
      if (sxx <= options_.min_sum_x2) {
        beta[i] = 0;
        continue;
      }
      beta[i] = float(sxy / sxx);
      const double cov = sxy - sx * sy / n, var_x = sxx - sx * sx / n, var_y = syy - sy * sy / n;
      if (var_x > 0 && var_y > 0) pearson[i] = float(cov / std::sqrt(var_x * var_y));
    }
  });
  for (std::size_t i = 0; i < sums_.size(); ++i)
    fit.fitted_texels += finite_[i] && sums_[i][2] > options_.min_sum_x2;
  return fit;
}

std::array<double, 2> DivergenceFitAccumulator::frame_rms_error(const DivergenceFit& fit,
                                                                const image::Map& predictor,
                                                                const image::Map& haemoglobin) const {
  check(predictor, haemoglobin, -1);
  const float* xs = predictor.plane(0);
  const float* ys = haemoglobin.plane(0);
  const float* beta = fit.beta.plane(0);
  double error2 = 0, change2 = 0;
  for (std::size_t i = 0; i < sums_.size(); ++i) {
    if (!finite_[i] || !(sums_[i][2] > options_.min_sum_x2)) continue;
    const double x = double(xs[i]) - x0_[i], y = double(ys[i]) - y0_[i];
    const double r = y - beta[i] * x;
    error2 += r * r;
    change2 += y * y;
  }
  const double count = double(std::max<std::int64_t>(fit.fitted_texels, 1));
  return {std::sqrt(error2 / count), std::sqrt(change2 / count)};
}

DivergenceFit divergence_fit(const std::vector<image::Map>& predictor,
                             const std::vector<image::Map>& haemoglobin, const DivergenceFitOptions& options,
                             int nthreads) {
  if (predictor.size() != haemoglobin.size() || predictor.size() < 2) {
    throw Error(
        ErrorCode::kInvalidArgument,
        fmt::format("divergence fit: {} predictor and {} haemoglobin frames, expected the same number (at "
                    "least 2)",
                    predictor.size(), haemoglobin.size()));
  }
  DivergenceFitAccumulator accumulator(options);
  for (std::size_t f = 0; f < predictor.size(); ++f)
    accumulator.add(predictor[f], haemoglobin[f], nthreads);
  DivergenceFit fit = accumulator.finish(nthreads);
  for (std::size_t f = 0; f < predictor.size(); ++f) {
    const auto [error, change] = accumulator.frame_rms_error(fit, predictor[f], haemoglobin[f]);
    fit.frame_rms_error.push_back(error);
    fit.frame_rms_change.push_back(change);
  }
  return fit;
}

}  // namespace perfuse::geometry
