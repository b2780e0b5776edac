// The output policy's flags on a verb (perfuse/base/sequence.h): every verb that writes has --overwrite;
// per-frame batches also --skip-existing. Given both is a usage error (exit 2).
#pragma once

#include <CLI/CLI.hpp>

#include "perfuse/base/sequence.h"

namespace perfuse::cli {

struct OutputFlags {
  bool overwrite = false, skip_existing = false, batch = false;

  OutputPolicy policy() const { return OutputPolicy::from_flags(overwrite, skip_existing, batch); }
};

// Adds --overwrite (and, for a batch, --skip-existing) to `verb`.
inline void add_output_flags(CLI::App* verb, OutputFlags& flags, bool batch = false) {
  flags.batch = batch;
  CLI::Option* overwrite = verb->add_flag("--overwrite", flags.overwrite,
                                          batch ? "Replace existing outputs (default: refuse them)"
                                                : "Replace existing outputs (default: refuse)");
  if (batch) {
    CLI::Option* skip = verb->add_flag("--skip-existing", flags.skip_existing,
                                       "Keep frames whose outputs all exist, write the others");
    overwrite->excludes(skip);
  }
}

}  // namespace perfuse::cli
