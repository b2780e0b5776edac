// monte_carlo.cpp — MCML-equivalent photon transport; the contract is in perfuse/spectral/monte_carlo.h.
#include "perfuse/spectral/monte_carlo.h"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <string>

#include "perfuse/base/error.h"
#include "perfuse/base/progress.h"
#include "perfuse/base/simd.h"
#include "photon_lanes.h"
#include "photon_transport.h"

namespace perfuse::spectral {

namespace detail {

Geometry make_geometry(const LayeredSlab& slab) {
  slab.validate();
  Geometry geometry;
  double z = 0;
  const int count = static_cast<int>(slab.layers.size());
  for (int i = 0; i < count; ++i) {
    const MonteCarloLayer& in = slab.layers[i];
    TransportLayer layer;
    layer.z_top = z;
    z += in.thickness_mm;
    layer.z_bottom = z;
    layer.mua = in.absorption_mm_inv;
    layer.mus = in.scattering_mm_inv;
    layer.mut = layer.mua + layer.mus;
    constexpr double kInfinity = std::numeric_limits<double>::infinity();
    layer.inv_mut = layer.mut > 0 ? 1 / layer.mut : kInfinity;
    layer.inv_mus = layer.mus > 0 ? 1 / layer.mus : kInfinity;
    layer.absorbed_fraction = layer.mut > 0 ? layer.mua / layer.mut : 0.0;
    layer.g = in.anisotropy;
    layer.hg_one_minus_g2 = 1 - layer.g * layer.g;
    layer.hg_one_plus_g2 = 1 + layer.g * layer.g;
    layer.hg_inv_2g = layer.g != 0 ? 1 / (2 * layer.g) : 0.0;
    layer.n = in.refractive_index;
    layer.n_above = i == 0 ? slab.refractive_index_above : slab.layers[i - 1].refractive_index;
    layer.n_below = i == count - 1 ? slab.refractive_index_below : slab.layers[i + 1].refractive_index;
    const auto critical = [&](double n_out) {
      return layer.n > n_out ? std::sqrt(1 - (n_out / layer.n) * (n_out / layer.n)) : 0.0;
    };
    layer.cos_critical_up = critical(layer.n_above);
    layer.cos_critical_down = critical(layer.n_below);
    geometry.layers.push_back(layer);
  }
  // Specular reflection at the top surface; with a clear (glass) top layer, its multiple reflections
  // too, as MCML's Rspecular.
  const auto normal_reflectance = [](double n1, double n2) {
    const double r = (n1 - n2) / (n1 + n2);
    return r * r;
  };
  double r1 = normal_reflectance(slab.refractive_index_above, slab.layers[0].refractive_index);
  const MonteCarloLayer& top = slab.layers[0];
  if (top.absorption_mm_inv == 0 && top.scattering_mm_inv == 0 && count > 1) {
    const double r2 = normal_reflectance(top.refractive_index, slab.layers[1].refractive_index);
    r1 = r1 + (1 - r1) * (1 - r1) * r2 / (1 - r1 * r2);
  }
  geometry.specular_reflectance = r1;
  return geometry;
}

}  // namespace detail

namespace {

using ChunkTally = detail::SlabTally;

// The kernel `requested` resolves to for `geometry` on this CPU.
MonteCarloKernel resolve_kernel(MonteCarloKernel requested, const detail::Geometry& geometry) {
  if (requested == MonteCarloKernel::kScalar) return MonteCarloKernel::kScalar;
  const bool lanes = detail::photon_lanes_available(geometry);
  if (requested == MonteCarloKernel::kLanes && !lanes) {
    if (!cpu_has_avx2_fma()) {
      throw Error(ErrorCode::kInvalidArgument,
                  "Monte Carlo kernel \"lanes\" needs a CPU with AVX2 and FMA (this one has not, or "
                  "PERFUSE_SIMD is \"sse\")");
    }
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("Monte Carlo kernel \"lanes\" traces at most {} layers, got {} layers",
                            detail::kMaxLaneLayers, geometry.layers.size()));
  }
  return lanes ? MonteCarloKernel::kLanes : MonteCarloKernel::kScalar;
}

double parse_field(const std::string& text, int layer, const char* name) {
  char* end = nullptr;
  const std::string trimmed = [&] {
    std::size_t b = text.find_first_not_of(" \t"), e = text.find_last_not_of(" \t");
    return b == std::string::npos ? std::string() : text.substr(b, e - b + 1);
  }();
  if (trimmed == "inf" || trimmed == "infinity") return std::numeric_limits<double>::infinity();
  const double value = std::strtod(trimmed.c_str(), &end);
  if (trimmed.empty() || end != trimmed.c_str() + trimmed.size() || std::isnan(value)) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("--layers: layer {} {} must be a number, got \"{}\"", layer, name, trimmed));
  }
  return value;
}

}  // namespace

void LayeredSlab::validate() const {
  if (layers.empty()) throw Error(ErrorCode::kInvalidArgument, "layered slab has no layers");
  const auto index_ok = [](double n) { return n >= 1 && std::isfinite(n); };
  if (!index_ok(refractive_index_above)) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("refractive index above the slab must be >= 1, got {}", refractive_index_above));
  }
  if (!index_ok(refractive_index_below)) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("refractive index below the slab must be >= 1, got {}", refractive_index_below));
  }
  for (std::size_t i = 0; i < layers.size(); ++i) {
    const MonteCarloLayer& layer = layers[i];
    const std::size_t number = i + 1;
    if (!index_ok(layer.refractive_index)) {
      throw Error(ErrorCode::kInvalidArgument, fmt::format("layer {} refractive index must be >= 1, got {}",
                                                           number, layer.refractive_index));
    }
    if (!(layer.absorption_mm_inv >= 0) || !std::isfinite(layer.absorption_mm_inv)) {
      throw Error(ErrorCode::kInvalidArgument, fmt::format("layer {} absorption must be >= 0 mm^-1, got {}",
                                                           number, layer.absorption_mm_inv));
    }
    if (!(layer.scattering_mm_inv >= 0) || !std::isfinite(layer.scattering_mm_inv)) {
      throw Error(ErrorCode::kInvalidArgument, fmt::format("layer {} scattering must be >= 0 mm^-1, got {}",
                                                           number, layer.scattering_mm_inv));
    }
    if (!(layer.anisotropy > -1 && layer.anisotropy < 1)) {
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("layer {} anisotropy g must be in (-1, 1), got {}", number, layer.anisotropy));
    }
    if (!(layer.thickness_mm > 0)) {
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("layer {} thickness must be > 0 mm, got {}", number, layer.thickness_mm));
    }
    if (std::isinf(layer.thickness_mm) && number != layers.size()) {
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("layer {} is semi-infinite but is not the last layer", number));
    }
    if (std::isinf(layer.thickness_mm) && layer.absorption_mm_inv == 0) {
      throw Error(
          ErrorCode::kInvalidArgument,
          fmt::format("layer {} is semi-infinite without absorption: a packet could wander forever", number));
    }
    if (layer.absorption_mm_inv + layer.scattering_mm_inv == 0 && std::isinf(layer.thickness_mm)) {
      throw Error(ErrorCode::kInvalidArgument, fmt::format("layer {} is semi-infinite and clear", number));
    }
  }
}

LayeredSlab LayeredSlab::parse(std::string_view text, double refractive_index_above,
                               double refractive_index_below) {
  LayeredSlab slab;
  slab.refractive_index_above = refractive_index_above;
  slab.refractive_index_below = refractive_index_below;
  std::string rest(text);
  int number = 0;
  while (true) {
    const auto bar = rest.find('|');
    const std::string layer_text = rest.substr(0, bar);
    ++number;
    std::vector<std::string> fields;
    std::size_t start = 0;
    while (true) {
      const auto semi = layer_text.find(';', start);
      fields.push_back(
          layer_text.substr(start, semi == std::string::npos ? std::string::npos : semi - start));
      if (semi == std::string::npos) break;
      start = semi + 1;
    }
    if (fields.size() != 5) {
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("--layers: layer {} must be \"n;mua;mus;g;d\" (5 fields), got \"{}\"", number,
                              layer_text));
    }
    MonteCarloLayer layer;
    layer.refractive_index = parse_field(fields[0], number, "n");
    layer.absorption_mm_inv = parse_field(fields[1], number, "mua");
    layer.scattering_mm_inv = parse_field(fields[2], number, "mus");
    layer.anisotropy = parse_field(fields[3], number, "g");
    layer.thickness_mm = parse_field(fields[4], number, "d");
    slab.layers.push_back(layer);
    if (bar == std::string::npos) break;
    rest = rest.substr(bar + 1);
  }
  slab.validate();
  return slab;
}

std::int64_t monte_carlo_chunks(std::int64_t photons) {
  return (photons + kMonteCarloChunkPhotons - 1) / kMonteCarloChunkPhotons;
}

MonteCarloResult monte_carlo(const LayeredSlab& slab, const MonteCarloOptions& options) {
  if (options.photons <= 0) {
    throw Error(ErrorCode::kInvalidArgument, fmt::format("photons must be > 0, got {}", options.photons));
  }
  if (options.nthreads < 0) {
    throw Error(ErrorCode::kInvalidArgument, fmt::format("nthreads must be >= 0, got {}", options.nthreads));
  }
  const detail::Geometry geometry = detail::make_geometry(slab);
  const MonteCarloKernel kernel = resolve_kernel(options.kernel, geometry);
  const auto start = std::chrono::steady_clock::now();
  const std::int64_t chunks = monte_carlo_chunks(options.photons);
  std::vector<ChunkTally> tallies(chunks);
  detail::for_each_chunk(chunks, options.nthreads, [&](std::int64_t c) {
    const std::int64_t first = c * kMonteCarloChunkPhotons;
    const std::int64_t count = std::min(kMonteCarloChunkPhotons, options.photons - first);
    const auto chunk = static_cast<std::uint64_t>(c);
    if (kernel == MonteCarloKernel::kLanes) {
      detail::trace_chunk_lanes(geometry, options.seed, chunk, count, tallies[c]);
    } else {
      detail::trace_chunk<false>(geometry, options.seed, chunk, count, tallies[c]);
    }
    if (options.progress) options.progress->advance();
  });
  // Sum in chunk order: the result does not depend on which thread ran which chunk.
  ChunkTally total;
  for (const ChunkTally& t : tallies) {
    total.reflected += t.reflected;
    total.reflected_squared += t.reflected_squared;
    total.absorbed += t.absorbed;
    total.transmitted += t.transmitted;
  }
  const double n = static_cast<double>(options.photons);
  MonteCarloResult result;
  result.specular_reflectance = geometry.specular_reflectance;
  result.diffuse_reflectance = total.reflected / n;
  const double variance =
      std::max(0.0, total.reflected_squared / n - result.diffuse_reflectance * result.diffuse_reflectance);
  result.diffuse_reflectance_stderr = n > 1 ? std::sqrt(variance / (n - 1)) : 0.0;
  result.absorbed_fraction = total.absorbed / n;
  result.transmittance = total.transmitted / n;
  result.photons = options.photons;
  result.kernel = kernel;
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace perfuse::spectral
