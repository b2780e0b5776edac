// path_length_histogram.cpp — white Monte Carlo and Beer–Lambert reweighting; the contract is in
// perfuse/spectral/path_length_histogram.h.
#include "perfuse/spectral/path_length_histogram.h"

#include <fmt/format.h>
#include <Eigen/Core>

#include <cmath>

#include "perfuse/base/error.h"
#include "perfuse/base/progress.h"
#include "photon_transport.h"

namespace perfuse::spectral {

namespace {

// Bins uniform in u = ln(1 + L / kBinScale) for L in [0, kMaxPath].
constexpr double kBinScale_mm = 0.05;
constexpr double kMaxPath_mm = 1000.0;

struct Detection {
  float top_mm, bottom_mm;
  double weight;
};

struct ChunkRecords {
  std::vector<Detection> detections;
  void absorb(double) {}
  void reflect(double w, const double* paths) {
    detections.push_back({static_cast<float>(paths[0]), static_cast<float>(paths[1]), w});
  }
  void transmit(double) {}
};

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

}  // namespace

PathLengthHistogram path_length_histogram(const LayeredSlab& slab, const MonteCarloOptions& options, int bins,
                                          double roulette_weight) {
  if (slab.layers.size() != 2) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("white Monte Carlo needs exactly two layers, got {}", slab.layers.size()));
  }
  if (options.photons <= 0) {
    throw Error(ErrorCode::kInvalidArgument, fmt::format("photons must be > 0, got {}", options.photons));
  }
  if (bins < 2) throw Error(ErrorCode::kInvalidArgument, fmt::format("bins must be >= 2, got {}", bins));
  if (!(roulette_weight > 0 && roulette_weight < 1)) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("roulette weight must be in (0, 1), got {}", roulette_weight));
  }
  const detail::Geometry geometry = detail::make_geometry(slab);
  const std::int64_t chunks = monte_carlo_chunks(options.photons);
  std::vector<ChunkRecords> records(chunks);
  detail::for_each_chunk(chunks, options.nthreads, [&](std::int64_t c) {
    const std::int64_t first = c * kMonteCarloChunkPhotons;
    const std::int64_t count = std::min(kMonteCarloChunkPhotons, options.photons - first);
    detail::trace_chunk<true>(geometry, options.seed, static_cast<std::uint64_t>(c), count, records[c],
                              roulette_weight);
    if (options.progress) options.progress->advance();
  });

  // Bin in chunk order (deterministic whatever the thread count).
  const double du = std::log1p(kMaxPath_mm / kBinScale_mm) / bins;
  const auto bin_of = [&](double path_mm) {
    const int b = static_cast<int>(std::log1p(path_mm / kBinScale_mm) / du);
    return b < 0 ? 0 : (b >= bins ? bins - 1 : b);
  };
  PathLengthHistogram h;
  h.weight.assign(std::size_t(bins) * bins, 0.0);
  h.weight_squared.assign(std::size_t(bins) * bins, 0.0);
  std::vector<double> top_w(bins, 0.0), top_wl(bins, 0.0), bottom_w(bins, 0.0), bottom_wl(bins, 0.0);
  for (const ChunkRecords& chunk : records) {
    for (const Detection& d : chunk.detections) {
      const int i = bin_of(d.top_mm), j = bin_of(d.bottom_mm);
      h.weight[std::size_t(i) * bins + j] += d.weight;
      h.weight_squared[std::size_t(i) * bins + j] += d.weight * d.weight;
      top_w[i] += d.weight;
      top_wl[i] += d.weight * d.top_mm;
      bottom_w[j] += d.weight;
      bottom_wl[j] += d.weight * d.bottom_mm;
    }
  }
  // Each bin's path length: the weighted mean of its packets (the bin centre when empty).
  h.top_path_mm.resize(bins);
  h.bottom_path_mm.resize(bins);
  for (int b = 0; b < bins; ++b) {
    const double centre = kBinScale_mm * std::expm1((b + 0.5) * du);
    h.top_path_mm[b] = top_w[b] > 0 ? top_wl[b] / top_w[b] : centre;
    h.bottom_path_mm[b] = bottom_w[b] > 0 ? bottom_wl[b] / bottom_w[b] : centre;
  }
  const double n = static_cast<double>(options.photons);
  for (std::size_t k = 0; k < h.weight.size(); ++k) {
    h.weight[k] /= n;
    h.weight_squared[k] /= n;
  }
  h.top_absorption_mm_inv = slab.layers[0].absorption_mm_inv;
  h.bottom_absorption_mm_inv = slab.layers[1].absorption_mm_inv;
  h.specular_reflectance = geometry.specular_reflectance;
  h.photons = options.photons;
  return h;
}

std::vector<double> reweighted_reflectance(const PathLengthHistogram& histogram,
                                           const std::vector<double>& top_absorption_mm_inv,
                                           const std::vector<double>& bottom_absorption_mm_inv,
                                           std::vector<double>* stderr_out) {
  const int n1 = static_cast<int>(histogram.top_path_mm.size());
  const int n2 = static_cast<int>(histogram.bottom_path_mm.size());
  const int A = static_cast<int>(top_absorption_mm_inv.size());
  const int B = static_cast<int>(bottom_absorption_mm_inv.size());
  // Excess absorption over the run's, per layer: E1[a][i] = exp(−Δμa1[a] L1_i), E2[b][j] likewise.
  const auto attenuation = [](const std::vector<double>& mua, double base, const std::vector<double>& path,
                              const char* layer, double power) {
    RowMatrix E(mua.size(), path.size());
    for (std::size_t a = 0; a < mua.size(); ++a) {
      const double excess = mua[a] - base;
      if (!(excess >= -1e-12 * std::max(1.0, base))) {
        throw Error(ErrorCode::kInvalidArgument,
                    fmt::format("{} absorption {} mm^-1 is below the white run's base {} mm^-1", layer,
                                mua[a], base));
      }
      for (std::size_t i = 0; i < path.size(); ++i)
        E(a, i) = std::exp(-power * std::max(0.0, excess) * path[i]);
    }
    return E;
  };
  // R (A × B) = E1 · W · E2ᵀ, with the attenuations at `power`: 1 and the weights give the reflectance; 2
  // and the squared weights its second moment, for the standard error.
  const auto reweighted = [&](const std::vector<double>& weights, double power) -> RowMatrix {
    const Eigen::Map<const RowMatrix> W(weights.data(), n1, n2);
    const RowMatrix E1 = attenuation(top_absorption_mm_inv, histogram.top_absorption_mm_inv,
                                     histogram.top_path_mm, "top-layer", power);
    const RowMatrix E2 = attenuation(bottom_absorption_mm_inv, histogram.bottom_absorption_mm_inv,
                                     histogram.bottom_path_mm, "bottom-layer", power);
    return (E1 * W) * E2.transpose();
  };
  const RowMatrix R = reweighted(histogram.weight, 1.0);  // stored transposed (b major)
  std::vector<double> out(std::size_t(A) * B);
  for (int b = 0; b < B; ++b)
    for (int a = 0; a < A; ++a)
      out[std::size_t(b) * A + a] = R(a, b);
  if (stderr_out) {
    const RowMatrix R2 = reweighted(histogram.weight_squared, 2.0);
    const double n = static_cast<double>(histogram.photons);
    stderr_out->resize(out.size());
    for (int b = 0; b < B; ++b)
      for (int a = 0; a < A; ++a)
        (*stderr_out)[std::size_t(b) * A + a] =
            n > 1 ? std::sqrt(std::max(0.0, R2(a, b) - R(a, b) * R(a, b)) / (n - 1)) : 0.0;
  }
  return out;
}

}  // namespace perfuse::spectral
