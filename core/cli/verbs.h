// The CLI's verbs and the conventions every verb follows:
// - `--json` prints machine-readable output on stdout (and nothing else there);
// - `--threads N` and `--quiet` are global (set before any verb runs);
// - a progress bar on stderr for anything longer than a second (perfuse::Progress);
// - failures throw perfuse::Error; main() prints "perfuse: error: <message>" on one line and exits 1.
//   Bad usage (unknown option, missing argument) exits 2.
#pragma once

#include <CLI/CLI.hpp>

#include <functional>
#include <utility>
#include <vector>

namespace perfuse::cli {

// A verb adds its subcommand to the app and returns the function to run when it was chosen.
using Run = std::function<void()>;
using AddVerb = Run (*)(CLI::App& app);

// A verb family's run (rig, geo, session, …): every subcommand's run in turn, each of which works only when
// its own subcommand was chosen. `runs` in --help's order (braced lists are evaluated left to right).
inline Run run_chosen(std::vector<Run> runs) {
  return [runs = std::move(runs)] {
    for (const Run& run : runs)
      run();
  };
}

// Verbs register themselves from their own file (verb_<name>.cpp), so a new verb touches nothing else:
//   static const perfuse::cli::VerbRegistration registration("info", 10, add_info);
// `order` sets where the verb appears in --help.
struct VerbRegistration {
  VerbRegistration(const char* name, int order, AddVerb add);
};

struct RegisteredVerb {
  const char* name;
  int order;
  AddVerb add;
};
std::vector<RegisteredVerb>& registered_verbs();

}  // namespace perfuse::cli
