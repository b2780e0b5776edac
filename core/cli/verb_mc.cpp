// perfuse mc run --layers "n;mua;mus;g;d | ..." [--n-above 1] [--n-below 1] --photons N [--seed S] [--json]
// — MCML-equivalent photon transport in a layered slab (docs/science.md §1.2). Lengths in mm, coefficients in
// mm^-1.
#include <iostream>
#include <memory>
#include <string>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "perfuse/base/error.h"
#include "perfuse/base/progress.h"
#include "perfuse/spectral/monte_carlo.h"
#include "verbs.h"

namespace perfuse::cli {

namespace {

struct McRunOptions {
  std::string layers;
  double n_above = 1.0, n_below = 1.0;
  std::int64_t photons = 0;
  std::uint64_t seed = 1;
  bool json = false;
};

void run_mc(const McRunOptions& options) {
  const spectral::LayeredSlab slab =
      spectral::LayeredSlab::parse(options.layers, options.n_above, options.n_below);
  if (options.photons <= 0) {
    throw Error(ErrorCode::kInvalidArgument, fmt::format("--photons must be > 0, got {}", options.photons));
  }
  Progress progress("Monte Carlo", spectral::monte_carlo_chunks(options.photons));
  spectral::MonteCarloOptions mc;
  mc.photons = options.photons;
  mc.seed = options.seed;
  mc.progress = &progress;
  const spectral::MonteCarloResult result = spectral::monte_carlo(slab, mc);
  progress.finish();
  if (options.json) {
    nlohmann::json out;
    out["Rsp"] = result.specular_reflectance;
    out["Rd"] = result.diffuse_reflectance;
    out["Rd_stderr"] = result.diffuse_reflectance_stderr;
    out["A"] = result.absorbed_fraction;
    out["Tt"] = result.transmittance;
    out["photons"] = result.photons;
    out["seconds"] = result.seconds;
    out["kernel"] = result.kernel == spectral::MonteCarloKernel::kLanes ? "lanes" : "scalar";
    std::cout << out.dump(2) << "\n";
    return;
  }
  std::cout << fmt::format("Rsp {:.6f}\nRd  {:.6f} ± {:.6f}\nA   {:.6f}\nTt  {:.6f}\n",
                           result.specular_reflectance, result.diffuse_reflectance,
                           result.diffuse_reflectance_stderr, result.absorbed_fraction, result.transmittance);
  std::cout << fmt::format(
      "{} photons in {:.3f} s ({:.3g} photons/s, {} kernel)\n", result.photons, result.seconds,
      result.photons / std::max(result.seconds, 1e-9),
      result.kernel == spectral::MonteCarloKernel::kLanes ? "AVX2 photon-lane" : "scalar");
}

Run add_mc(CLI::App& app) {
  auto options = std::make_shared<McRunOptions>();
  CLI::App* verb =
      app.add_subcommand("mc", "Monte Carlo photon transport in layered media (MCML-equivalent)");
  verb->require_subcommand(1);
  CLI::App* run = verb->add_subcommand("run", "Rsp, Rd (± standard error), A and Tt of a layered slab");
  run->add_option("--layers", options->layers,
                  "Layers top to bottom, \"n;mua;mus;g;d | ...\" (mm^-1, mm; d may be inf for the last)")
      ->required();
  run->add_option("--n-above", options->n_above, "Refractive index above the slab")->capture_default_str();
  run->add_option("--n-below", options->n_below, "Refractive index below the slab")->capture_default_str();
  run->add_option("--photons", options->photons, "Photon packets")->required();
  run->add_option("--seed", options->seed, "Random seed (results do not depend on --threads)")
      ->capture_default_str();
  run->add_flag(
      "--json", options->json,
      "Machine-readable output: Rsp, Rd, Rd_stderr, A, Tt, photons, seconds, kernel (lanes: AVX2 photon "
      "lanes; scalar: the reference, or PERFUSE_SIMD=sse)");
  return [options, run] {
    if (run->parsed()) run_mc(*options);
  };
}

const VerbRegistration registration("mc", 41, add_mc);

}  // namespace

}  // namespace perfuse::cli
