// A session's frames into UV space (perfuse/capture/project_session.h): the frames checked against the
// session, the optional per-texel inversion step, and the per-frame batch.
#include "perfuse/capture/project_session.h"

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "perfuse/base/error.h"
#include "perfuse/capture/skin_inversion.h"
#include "perfuse/image/image_kind.h"
#include "perfuse/image/io.h"

namespace perfuse::capture {

namespace {

namespace fs = std::filesystem;

// The session's frames among `wanted` (empty: all); ids it lacks fail the run unless allowed.
std::vector<const SessionFrame*> session_frames(const Session& session,
                                                const ProjectSessionOptions& options) {
  std::set<int> wanted = options.frames;
  if (wanted.empty())
    for (const SessionFrame& frame : session.frames)
      wanted.insert(frame.id);
  std::vector<const SessionFrame*> frames;
  std::vector<int> missing;
  for (int id : wanted) {
    const SessionFrame* frame = session.find_frame(id);
    frame ? frames.push_back(frame) : missing.push_back(id);
  }
  if (missing.empty()) return frames;
  std::string list;
  for (std::size_t i = 0; i < missing.size() && i < 20; ++i)
    list += (i ? ", " : "") + std::to_string(missing[i]);
  if (missing.size() > 20) list += fmt::format(", … ({} in all)", missing.size());
  if (!options.allow_missing_frames) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{}: frames not in the session: {} (--allow-missing-frames skips them)",
                            session.manifest.string(), list));
  }
  if (options.warn) options.warn("skipping frames not in the session: " + list);
  return frames;
}

// The per-texel chromophore inversion (docs/science.md §3) of the projected colour: haemoglobin, melanin,
// the inversion's shading as the irradiance, confidence. Empty without a lookup table.
ProjectedFrameStep inversion_step(const Session& session, const ProjectSessionOptions& options,
                                  std::optional<SkinInverse>& inverse) {
  const fs::path lut = !options.lookup_table.empty() ? options.lookup_table
                       : session.lookup_table        ? *session.lookup_table
                                                     : fs::path();
  if (!options.invert || lut.empty()) return {};
  const bool from_manifest = options.lookup_table.empty();
  if (!fs::exists(lut)) {
    throw Error(ErrorCode::kFileNotFound,
                fmt::format("{}: no such lookup table ({})", lut.string(),
                            from_manifest ? "the manifest's lookup_table" : "--lut"));
  }
  image::check_image_kind(lut.string(), {"skin_table"},
                          from_manifest ? "the manifest's lookup_table" : "session project --lut");
  NormalisedSkinTable table(image::read_map(lut), Normalisation::kSpherical, lut.string());
  inverse.emplace(std::move(table), InverseOptions{});
  return [&inverse, resolve_folds = options.resolve_folds](const ProjectedFrame& projected) {
    InversionOptions inversion;
    inversion.resolve_folds = resolve_folds;
    InversionMaps maps = invert_photo(projected.colour, *inverse, nullptr, inversion, "the projected frame");
    maps.shading.set_channel_name(0, "irradiance");
    image::Map confidence = maps.confidence.select_channels({"confidence"});
    return std::vector<image::Map>{std::move(maps.haemoglobin), std::move(maps.melanin),
                                   std::move(maps.shading), std::move(confidence)};
  };
}

}  // namespace

ProjectSessionResult project_session(const Session& session, const ProjectSessionOptions& options,
                                     const ProjectedSessionFrameCallback& on_frame) {
  const std::vector<const SessionFrame*> frames = session_frames(session, options);
  if (!fs::is_directory(options.out_dir)) fs::create_directories(options.out_dir);
  SessionProjectionOptions projection = options.projection;
  if (projection.projection.width == 0 || projection.projection.height == 0)
    projection.projection.width = session.uv_width, projection.projection.height = session.uv_height;
  std::optional<SkinInverse> inverse;
  const ProjectedFrameStep invert = inversion_step(session, options, inverse);

  std::vector<FrameOutputs> outputs;
  for (const SessionFrame* frame : frames)
    outputs.push_back({frame->id, {options.out_dir / fmt::format("frame_{:04d}.exr", frame->id)}});
  const std::vector<FrameAction> plan = plan_frames(outputs, options.output);
  ProjectionCache cache;  // frames sharing their UV layout reuse one raster
  ProjectSessionResult result;
  std::vector<ProjectionStats> stats(frames.size());
  const auto project = [&](std::size_t f) {
    const SessionFrame* frame = frames[f];
    stats[f] = project_session_frame(session, *frame, projection, invert, outputs[f].outputs.front(), &cache);
    for (std::size_t c = 0; c < stats[f].camera_texels.size(); ++c) {
      if (stats[f].camera_texels[c] == 0 && frame->images.count(session.cameras[c].name) && options.warn)
        options.warn(
            fmt::format("frame {}: camera {} sees no texel of the mesh", frame->id, session.cameras[c].name));
    }
  };
  result.report =
      run_frames(outputs, plan, project, [&](const FrameResult& frame, std::size_t done, std::size_t total) {
        result.frames.push_back({frame.frame, frame.status, outputs[done - 1].outputs.front(), frame.seconds,
                                 frame.message, stats[done - 1]});
        if (on_frame) on_frame(result.frames.back(), done, total);
      });
  return result;
}

}  // namespace perfuse::capture
