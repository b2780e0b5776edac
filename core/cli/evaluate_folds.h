// evaluate_folds.h — `perfuse evaluate folds`, added to the evaluate verb (verb_evaluate.cpp) from its own
// file, verb_evaluate_folds.cpp.
#pragma once

#include "verbs.h"

namespace perfuse::cli {

// Adds the `folds` subcommand to `evaluate`; the returned function runs it when it was chosen.
Run add_evaluate_folds(CLI::App& evaluate);

}  // namespace perfuse::cli
