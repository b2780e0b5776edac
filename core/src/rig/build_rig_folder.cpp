// A rig folder from map files (perfuse/rig/build_rig_folder.h).
#include "perfuse/rig/build_rig_folder.h"

#include <cmath>

#include <fmt/format.h>

#include "perfuse/base/error.h"
#include "perfuse/base/file_kind.h"
#include "perfuse/image/image_kind.h"
#include "perfuse/image/io.h"
#include "perfuse/rig/rig_folder.h"

namespace perfuse::rig {

namespace {

void advance(Progress* progress) {
  if (progress) progress->advance();
}

// One quantity's map, after checking that the file is not another quantity's map.
image::Map read_quantity_map(const std::string& path, const std::string& quantity,
                             const std::string& consumer) {
  const std::string wanted = map_kind(quantity);
  if (!wanted.empty()) image::check_image_kind(path, {wanted}, consumer);
  return image::read_quantity(path, quantity);
}

// The fitted β: the rig's size, one channel; where it was not fitted (NaN) the deformation changes nothing,
// so it is stored as 0 and hosts never see NaN.
image::Map read_beta(const RigFolderOptions& options, const Rig& rig) {
  image::Map beta = read_quantity_map(options.beta, "beta", "rig build --beta");
  if (beta.width() != rig.width || beta.height() != rig.height || beta.channels() != 1) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("--beta {} is {} x {} x {}, expected the neutral's {} x {} x 1", options.beta,
                            beta.width(), beta.height(), beta.channels(), rig.width, rig.height));
  }
  std::int64_t unfitted = 0;
  for (std::size_t p = 0; p < beta.pixel_count(); ++p) {
    if (!std::isfinite(beta.data()[p])) {
      beta.data()[p] = 0.0f;
      ++unfitted;
    }
  }
  if (unfitted > 0 && options.note)
    options.note(fmt::format("{}: {} texels without a fitted β stored as 0", options.beta, unfitted));
  beta.set_channel_name(0, "beta");
  return beta;
}

void add_states(const RigFolderOptions& options, Rig& rig) {
  for (const auto& [name, path] : options.states) {
    image::check_image_kind(path, {"gain_map"}, "rig build --state " + name);
    const NamedMap gain{name, image::read_quantity(path, "gain"), path};
    std::int64_t masked = 0;
    rig.states.push_back(state_from_map(rig, gain, 0, &masked));
    if (masked > 0 && options.note)
      options.note(fmt::format("{}: {} NaN or Inf texels stored as gain 1 (no change)", path, masked));
    rig.provenance["state_" + name] = path;
    advance(options.progress);
  }
}

}  // namespace

RigFolder build_rig_folder(const RigFolderOptions& options) {
  const image::Map neutral = read_quantity_map(options.neutral, "haemoglobin", "rig build --neutral");
  advance(options.progress);
  const image::Map melanin = read_quantity_map(options.melanin, "melanin", "rig build --melanin");
  advance(options.progress);
  std::vector<NamedMap> maps;
  for (const auto& [name, path] : options.expressions) {
    maps.push_back({name, read_quantity_map(path, "haemoglobin", "rig build --expression " + name), path});
    advance(options.progress);
  }
  RigBuildOptions build = options.build;
  build.progress = options.progress;
  RigFolder folder;
  folder.rig = build_rig(neutral, melanin, maps, build, &folder.report);
  Rig& rig = folder.rig;
  rig.provenance["neutral_haemoglobin"] = options.neutral;
  rig.provenance["neutral_melanin"] = options.melanin;
  if (options.albedo_lut) {
    rig.albedo_lut = *options.albedo_lut;
    rig.provenance["albedo_lut"] = options.albedo_lut_path;
    advance(options.progress);
  }
  if (!options.beta.empty()) {
    rig.beta = read_beta(options, rig);
    rig.provenance["beta"] = options.beta;
    advance(options.progress);
  }
  add_states(options, rig);
  write_rig(rig, options.out, options.overwrite);
  return folder;
}

}  // namespace perfuse::rig
