// perfuse session simulate --out-dir D …: a synthetic session with known ground truth.
// The verb family's overview: verb_session.cpp.
#include <iostream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "perfuse/base/atomic_file.h"
#include "perfuse/capture/session_simulation.h"
#include "session_verbs.h"

namespace perfuse::cli {

namespace {

namespace fs = std::filesystem;
using namespace perfuse::capture;

void run_simulate(const SessionOptions& options) {
  SessionSimulationOptions simulation;
  simulation.frames = options.simulate_frames;
  simulation.cameras = options.cameras;
  std::tie(simulation.image_width, simulation.image_height) = parse_size(options.image_size, "--image-size");
  simulation.uv_size = options.simulate_uv;
  simulation.k1 = options.k1, simulation.k2 = options.k2;
  simulation.rig_format = options.rig;
  // A simulated session is a folder of many files: replaced whole (made beside, then swapped in) with
  // --overwrite, refused otherwise.
  const fs::path folder = fs::absolute(options.out_dir).lexically_normal();
  std::error_code ec;
  const bool occupied = fs::exists(folder, ec) && !(fs::is_directory(folder, ec) && fs::is_empty(folder, ec));
  if (occupied && !options.output.overwrite) check_output(folder, options.output.policy());
  Session session;
  if (!occupied) {
    session = simulate_session(folder, simulation);
  } else {
    const fs::path fresh = temporary_path_beside(folder), old = temporary_path_beside(folder);
    try {
      simulate_session(fresh, simulation);
      fs::rename(folder, old);
      fs::rename(fresh, folder);
    } catch (...) {
      fs::remove_all(fresh, ec);
      throw;
    }
    fs::remove_all(old, ec);
    session = read_session(folder);
  }
  if (options.json) {
    std::cout << nlohmann::ordered_json{{"session", session.manifest.string()},
                                        {"frames", session.frames.size()},
                                        {"cameras", session.cameras.size()}}
                     .dump(2)
              << "\n";
  } else {
    std::cout << fmt::format("wrote {} ({} frames × {} cameras, ground truth texture.exr and truth.json)\n",
                             session.manifest.string(), session.frames.size(), session.cameras.size());
  }
}

}  // namespace

Run add_session_simulate(CLI::App* session) {
  auto options = std::make_shared<SessionOptions>();
  CLI::App* simulate =
      session->add_subcommand("simulate", "Write a synthetic session with known ground truth");
  simulate
      ->add_option("--out-dir", options->out_dir,
                   "Session folder: absent or empty, or replaced whole with --overwrite")
      ->required();
  add_output_flags(simulate, options->output);
  simulate->add_option("--frames", options->simulate_frames, "Frames")->check(CLI::Range(1, 100000));
  simulate->add_option("--cameras", options->cameras, "Cameras around the head")->check(CLI::Range(1, 64));
  simulate->add_option("--image-size", options->image_size, "Camera image size WxH");
  simulate->add_option("--uv-size", options->simulate_uv, "Session UV resolution")
      ->check(CLI::Range(4, 65536));
  simulate->add_option("--k1", options->k1, "Radial distortion K1 of every camera");
  simulate->add_option("--k2", options->k2, "Radial distortion K2 of every camera");
  simulate->add_option("--rig", options->rig, "Calibration format written")
      ->check(CLI::IsMember({"colmap", "opencv"}));
  simulate->add_flag("--json", options->json, "Machine-readable output");
  return [simulate, options] {
    if (simulate->parsed()) run_simulate(*options);
  };
}

}  // namespace perfuse::cli
