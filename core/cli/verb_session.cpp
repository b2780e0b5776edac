// perfuse session validate | project | align | refine | track | multiplex | simulate | from-take — capture
// sessions into UV space (docs/sessions.md).
//
//   perfuse session validate SESSION [--frames 1-150] [--allow-missing-views] [--json]
//   perfuse session project SESSION --frames 1-150 --out-dir D [--skip-existing | --overwrite]
//   [--allow-missing-frames]
//       [--allow-missing-views] [--views 3] [--power 4] [--uv-size W[xH]] [--uv mesh|cylindrical]
//       [--facing-camera NAME] [--json]
//   perfuse session align SESSION [--frames 1-150] --out-dir D [--skip-existing | --overwrite] [--json]
//   perfuse session track IN_DIR [--frames 1-150] --out-dir D [--channel G] [--skip-existing | --overwrite]
//   perfuse session refine SESSION [--frames 1-150] --out-dir D [--skip-existing | --overwrite]
//   perfuse session multiplex IN_DIR --capture-period P --expression-period T --out-dir D [--overwrite]
//   perfuse session simulate --out-dir D [--frames 3] [--cameras 4] [--image-size 320x256] [--uv-size 256]
//       [--k1 -0.2] [--k2 0.08] [--rig colmap|opencv] [--overwrite]
//
// Every verb that writes refuses an existing output unless --overwrite; the per-frame ones keep what is
// there with --skip-existing (perfuse/base/sequence.h).
//   perfuse session from-take TAKE --rig RIG --meshes PATTERN [--out-dir D] [--camera REC=RIG ...]
//       [--dark REC=DARK.exr ...] [--frames RANGE] [--lut LUT.exr] [--calibration camera.json]
//       [--uv-size N] [--frames-in-flight N] [--chunk | --merge] [--overwrite] [--json]
//
// `from-take` makes a recorder take (session.json, raw TIFFs) into a session: every raw frame developed
// (dark model, data numbers scaled, bilinear demosaicing) into images/RIG_CAMERA/NNNN.exr, the rig and
// meshes copied in, a contact sheet, perfuse_session.json written last (take_session.h); one progress
// line per frame group on stderr. A raw frame that cannot be developed is left out, listed, and makes
// the exit code 1. Frames are developed --frames-in-flight at a time; over a farm, each task runs
// `--chunk --frames RANGE` (no manifest: a chunk record under chunks/), then one `--merge` with the same
// options writes the contact sheet and the manifest, the same bytes as one run (take_session.h).
//
// `project` writes one EXR per frame, D/frame_NNNN.exr, atomically; frames already there are kept with
// --skip-existing (a farm task that is retried redoes only what is missing). It prints one line per frame,
//   progress: DONE/TOTAL frame ID written|skipped|failed SECONDS s
// (stdout, or stderr with --json), goes on past a failed frame and exits 1 when any frame failed.
// `align` writes D/align_NNNN.json per frame: the rigid transform (point-to-plane ICP) taking that frame's
// mesh onto the first frame's. `refine` writes D/refined_NNNN.obj: the frame's mesh after photometric
// refinement (docs/science.md §5, Eq 7.2–7.5). `track` reads `project`'s frame_NNNN.exr, computes DIS
// optical flow between consecutive frames, composes it to the first frame of the range and writes
// D/tracked_NNNN.exr: every channel warped onto the first frame's texels, plus flow_x, flow_y
// (sequential: one task per range). Each verb is in its own file, verb_session_VERB.cpp.
#include <utility>
#include <vector>

#include "session_verbs.h"

namespace perfuse::cli {

namespace {

Run add_session(CLI::App& app) {
  CLI::App* session =
      app.add_subcommand("session", "Capture sessions: multi-view frames and meshes to UV maps");
  session->require_subcommand(1);
  // In --help's order.
  std::vector<Run> runs;
  for (const AddSessionVerb add :
       {add_session_validate, add_session_project, add_session_align, add_session_track, add_session_refine,
        add_session_multiplex, add_session_simulate, add_session_from_take})
    runs.push_back(add(session));
  return run_chosen(std::move(runs));
}

const VerbRegistration registration("session", 65, add_session);

}  // namespace

}  // namespace perfuse::cli
