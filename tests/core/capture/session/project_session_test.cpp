// capture::project_session: a simulated session's frames into UV space as files. Independent expectations:
// project_session_frame on each frame (the per-frame path it must equal, byte for byte: the file is a pure
// function of the session), the frame ids asked for, and the output policy of perfuse/base/sequence.h.
#include "perfuse/capture/project_session.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "../../scratch_folder.h"
#include "perfuse/base/error.h"
#include "perfuse/capture/session_simulation.h"

namespace perfuse::capture {
namespace {

namespace fs = std::filesystem;

std::string bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

Session small_session(const fs::path& folder) {
  SessionSimulationOptions options;
  options.frames = 3, options.cameras = 3, options.image_width = 120, options.image_height = 96;
  options.uv_size = 32, options.mesh_segments = 24;
  return simulate_session(folder, options);
}

TEST(ProjectSession, EveryFrameAsProjectSessionFrameWritesIt) {
  testing::ScratchFolder scratch;
  const Session session = small_session(scratch / "session");
  ProjectSessionOptions options;  // the session's UV size (32²)
  options.out_dir = scratch / "out";
  std::vector<std::size_t> done;
  const ProjectSessionResult result =
      project_session(session, options, [&](const ProjectedSessionFrame&, std::size_t d, std::size_t total) {
        done.push_back(d);
        EXPECT_EQ(total, 3u);
      });
  EXPECT_EQ(done, (std::vector<std::size_t>{1, 2, 3}));
  ASSERT_EQ(result.frames.size(), session.frames.size());
  for (std::size_t f = 0; f < session.frames.size(); ++f) {
    const ProjectedSessionFrame& frame = result.frames[f];
    EXPECT_EQ(frame.frame, session.frames[f].id);
    EXPECT_EQ(frame.status, FrameStatus::kWritten) << frame.message;
    EXPECT_GT(frame.stats.texels_seen, 0);
    // The same frame through the per-frame path, at the session's UV size.
    SessionProjectionOptions one;
    one.projection.width = session.uv_width, one.projection.height = session.uv_height;
    const fs::path single = scratch / ("single_" + std::to_string(frame.frame) + ".exr");
    const ProjectionStats stats = project_session_frame(session, session.frames[f], one, {}, single);
    EXPECT_EQ(stats.texels_seen, frame.stats.texels_seen);
    EXPECT_TRUE(bytes(frame.file) == bytes(single)) << frame.file << " differs from " << single;
  }
  result.report.throw_if_failed();
}

TEST(ProjectSession, MissingFramesFailOrAreSkippedAndExistingOutputsFollowThePolicy) {
  testing::ScratchFolder scratch;
  const Session session = small_session(scratch / "session");
  ProjectSessionOptions options;
  options.out_dir = scratch / "out";
  const int first = session.frames.front().id;
  options.frames = {first, 999};
  try {
    project_session(session, options);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("frames not in the session: 999"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(options.out_dir));  // refused before anything was made
  options.allow_missing_frames = true;
  std::vector<std::string> warnings;
  options.warn = [&](const std::string& warning) { warnings.push_back(warning); };
  ASSERT_EQ(project_session(session, options).frames.size(), 1u);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_EQ(warnings[0], "skipping frames not in the session: 999");
  // The output exists now: refused by default, kept with skip-existing.
  EXPECT_THROW(project_session(session, options), Error);
  options.output = OutputPolicy::from_flags(false, true, true);
  const ProjectSessionResult kept = project_session(session, options);
  ASSERT_EQ(kept.frames.size(), 1u);
  EXPECT_EQ(kept.frames[0].status, FrameStatus::kSkipped);
}

}  // namespace
}  // namespace perfuse::capture
