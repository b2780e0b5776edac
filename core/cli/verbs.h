// The CLI's verbs and the conventions every verb follows:
// - `--json` prints machine-readable output on stdout (and nothing else there);
// - `--threads N` and `--quiet` are global (set before any verb runs);
// - a progress bar on stderr for anything longer than a second (perfuse::Progress);
// - failures throw perfuse::Error; main() prints "perfuse: error: <message>" on one line and exits 1.
//   Bad usage (unknown option, missing argument) exits 2.
#pragma once

#include <CLI/CLI.hpp>

#include <functional>

namespace perfuse::cli {

// Each add_* registers a subcommand and returns the function to run when it was chosen.
using Run = std::function<void()>;
Run add_info(CLI::App& app);
Run add_convert(CLI::App& app);

}  // namespace perfuse::cli
