// perfuse session track IN_DIR [--frames 1-150] --out-dir D [--channel G]: DIS optical flow between
// consecutive frame_NNNN.exr, composed to the first frame, written as D/tracked_NNNN.exr.
// The verb family's overview: verb_session.cpp.
#include <algorithm>
#include <chrono>
#include <cstdio>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "perfuse/capture/uv_flow.h"
#include "perfuse/image/io.h"
#include "session_verbs.h"

namespace perfuse::cli {

namespace {

namespace fs = std::filesystem;
using namespace perfuse::capture;

// The frame ids to track: --frames, or every frame_NNNN.exr in the folder.
std::set<int> tracked_frame_ids(const SessionOptions& options, const fs::path& in_dir) {
  std::set<int> wanted;
  if (options.frames.empty()) {
    for (const auto& entry : fs::directory_iterator(in_dir)) {
      int id = 0;
      char extra = 0;
      if (std::sscanf(entry.path().filename().c_str(), "frame_%d.ex%c", &id, &extra) == 2) wanted.insert(id);
    }
  } else {
    Session none;
    wanted = parse_frames(options.frames, none);
  }
  if (wanted.empty()) {
    throw Error(ErrorCode::kFileNotFound,
                fmt::format("{}: no frame_NNNN.exr (the output of session project)", in_dir.string()));
  }
  return wanted;
}

// The flow from the first frame to this one, composed frame to frame; `previous` becomes this frame's
// tracked channels.
image::Map composed_flow(const image::Map& frame, const FlowOptions& flow_options, image::Map& previous,
                         const image::Map& accumulated) {
  image::Map result;
  if (flow_options.channel.empty()) {
    // Track the colour channels (R, G, B where present), not the geometry or bookkeeping ones.
    image::Map colour =
        frame.find_channel("R") >= 0 && frame.find_channel("G") >= 0 && frame.find_channel("B") >= 0
            ? frame.select_channels({"R", "G", "B"})
            : frame;
    result = previous.empty() ? image::Map(frame.width(), frame.height(), {"flow_x", "flow_y"}, 0.0f)
                              : compose_flow(accumulated, optical_flow(previous, colour, flow_options));
    previous = std::move(colour);
  } else {
    result = previous.empty() ? image::Map(frame.width(), frame.height(), {"flow_x", "flow_y"}, 0.0f)
                              : compose_flow(accumulated, optical_flow(previous, frame, flow_options));
    previous = frame;
  }
  return result;
}

// Every channel warped onto the first frame's texels, plus flow_x, flow_y.
void write_tracked(const image::Map& frame, const image::Map& accumulated, int first,
                   const fs::path& target) {
  image::Map warped = warp_by_flow(frame, accumulated);
  std::vector<std::string> names = warped.channel_names();
  names.push_back("flow_x"), names.push_back("flow_y");
  image::Map out(frame.width(), frame.height(), names);
  out.set_color_space(frame.color_space());
  const std::size_t plane = out.pixel_count();
  std::copy(warped.data(), warped.data() + plane * warped.channels(), out.data());
  std::copy(accumulated.data(), accumulated.data() + 2 * plane, out.data() + plane * warped.channels());
  out.metadata() = frame.metadata();
  out.metadata()["perfuse:TrackedTo"] = image::MetadataValue::from_int(first);
  image::write_map(out, target);
}

void run_track(const SessionOptions& options) {
  const fs::path in_dir(options.session);
  const std::set<int> wanted = tracked_frame_ids(options, in_dir);
  const fs::path out_dir(options.out_dir);
  if (!fs::is_directory(out_dir)) fs::create_directories(out_dir);
  // Tracking composes the flow frame to frame, so every frame is read; the policy decides what is written.
  std::vector<FrameOutputs> outputs;
  for (int id : wanted)
    outputs.push_back({id, {out_dir / fmt::format("tracked_{:04d}.exr", id)}});
  const std::vector<FrameAction> plan = plan_frames(outputs, options.output.policy());
  FlowOptions flow_options;
  flow_options.channel = options.channel;
  image::Map previous, accumulated;
  std::size_t done = 0;
  for (int id : wanted) {
    const auto start = std::chrono::steady_clock::now();
    const fs::path source = in_dir / fmt::format("frame_{:04d}.exr", id);
    if (!fs::exists(source)) {
      throw Error(ErrorCode::kFileNotFound,
                  fmt::format("{}: no such file (tracking needs every frame of the range, in order)",
                              source.string()));
    }
    const image::Map frame = image::read_map(source);
    accumulated = composed_flow(frame, flow_options, previous, accumulated);
    const bool skip = plan[done] == FrameAction::kSkip;
    if (!skip) write_tracked(frame, accumulated, *wanted.begin(), outputs[done].outputs.front());
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::fprintf(stdout, "progress: %zu/%zu frame %d %s %.3f s\n", ++done, wanted.size(), id,
                 skip ? "skipped" : "written", seconds);
    std::fflush(stdout);
  }
}

}  // namespace

Run add_session_track(CLI::App* session) {
  auto options = std::make_shared<SessionOptions>();
  CLI::App* track =
      session->add_subcommand("track", "Optical-flow tracking of projected frames to the first one");
  track->add_option("IN_DIR", options->session, "Folder of frame_NNNN.exr from 'session project'")
      ->required();
  track->add_option("--frames", options->frames, "Frame ids, in order (default: every frame_NNNN.exr)");
  track->add_option("--out-dir", options->out_dir, "Folder for tracked_NNNN.exr")->required();
  track->add_option("--channel", options->channel, "Channel to track (default: the mean of R, G, B)");
  add_output_flags(track, options->output, true);
  return [track, options] {
    if (track->parsed()) run_track(*options);
  };
}

}  // namespace perfuse::cli
