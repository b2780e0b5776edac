// perfuse session multiplex IN_DIR --capture-period P --expression-period T --out-dir D: captures
// reordered by their phase (docs/science.md §7).
// The verb family's overview: verb_session.cpp.
#include <cstdio>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "perfuse/base/atomic_file.h"
#include "perfuse/capture/time_multiplex.h"
#include "perfuse/image/io.h"
#include "session_verbs.h"

namespace perfuse::cli {

namespace {

namespace fs = std::filesystem;
using namespace perfuse::capture;

// The frame ids of a folder's frame_NNNN.exr, ascending.
std::vector<int> frame_files(const fs::path& folder) {
  std::set<int> ids;
  if (fs::is_directory(folder)) {
    for (const auto& entry : fs::directory_iterator(folder)) {
      int id = 0;
      char extra = 0;
      if (std::sscanf(entry.path().filename().c_str(), "frame_%d.ex%c", &id, &extra) == 2) ids.insert(id);
    }
  }
  if (ids.empty()) {
    throw Error(ErrorCode::kFileNotFound,
                fmt::format("{}: no frame_NNNN.exr (the output of session project)", folder.string()));
  }
  return {ids.begin(), ids.end()};
}

void run_multiplex(const SessionOptions& options) {
  const fs::path in_dir(options.session), out_dir(options.out_dir);
  const std::vector<int> ids = frame_files(in_dir);
  const auto order =
      time_multiplex_order(static_cast<int>(ids.size()), options.capture_period, options.expression_period);
  if (!fs::is_directory(out_dir)) fs::create_directories(out_dir);
  std::vector<fs::path> outputs = {out_dir / "multiplex.json"};
  for (std::size_t k = 0; k < order.size(); ++k)
    outputs.push_back(out_dir / fmt::format("phase_{:04d}.exr", k));
  check_outputs(outputs, options.output.policy());
  nlohmann::ordered_json doc;
  doc["capture_period_s"] = options.capture_period;
  doc["expression_period_s"] = options.expression_period;
  doc["step_s"] = time_multiplex_step(options.capture_period, options.expression_period);
  doc["samples"] = nlohmann::ordered_json::array();
  for (std::size_t k = 0; k < order.size(); ++k) {
    const int id = ids[order[k].capture];
    const fs::path target = out_dir / fmt::format("phase_{:04d}.exr", k);
    image::Map frame = image::read_map(in_dir / fmt::format("frame_{:04d}.exr", id));
    frame.metadata()["perfuse:Phase"] = image::MetadataValue::from_float(static_cast<float>(order[k].phase));
    frame.metadata()["perfuse:Frame"] = image::MetadataValue::from_int(id);
    image::write_map(frame, target);
    doc["samples"].push_back(
        {{"sample", k}, {"frame", id}, {"phase_s", order[k].phase}, {"file", target.filename().string()}});
    std::fprintf(stdout, "progress: %zu/%zu frame %d written phase %.4f s\n", k + 1, order.size(), id,
                 order[k].phase);
  }
  const std::string text = doc.dump(2) + "\n";
  write_text_atomically(out_dir / "multiplex.json", text);
}

}  // namespace

Run add_session_multiplex(CLI::App* session) {
  auto options = std::make_shared<SessionOptions>();
  CLI::App* multiplex = session->add_subcommand(
      "multiplex", "Reorder time-multiplexed captures by their phase (docs/science.md §7)");
  multiplex->add_option("IN_DIR", options->session, "Folder of frame_NNNN.exr, one per capture")->required();
  multiplex->add_option("--capture-period", options->capture_period, "Seconds between captures")->required();
  multiplex
      ->add_option("--expression-period", options->expression_period,
                   "Seconds between repeats of the expression")
      ->required();
  multiplex->add_option("--out-dir", options->out_dir, "Folder for phase_KKKK.exr and multiplex.json")
      ->required();
  add_output_flags(multiplex, options->output);
  return [multiplex, options] {
    if (multiplex->parsed()) run_multiplex(*options);
  };
}

}  // namespace perfuse::cli
