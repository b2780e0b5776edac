// The CLI's NAME=VALUE items of repeatable options (`rig build --expression joy=H.exr`, `session
// from-take --camera REC=RIG`): one parser, a malformed item a usage error (exit 2) naming the option.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <CLI/CLI.hpp>

namespace perfuse::cli {

// Each item split at its first '='; both sides non-empty. `form` (optional) says what was expected,
// e.g. "REC=RIG (a recorder camera = a rig camera)".
inline std::vector<std::pair<std::string, std::string>> name_values(const std::vector<std::string>& items,
                                                                    const std::string& option,
                                                                    const std::string& form = "NAME=VALUE") {
  std::vector<std::pair<std::string, std::string>> pairs;
  for (const auto& item : items) {
    const auto eq = item.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == item.size())
      throw CLI::ValidationError(option, fmt::format("\"{}\" is not {}", item, form));
    pairs.emplace_back(item.substr(0, eq), item.substr(eq + 1));
  }
  return pairs;
}

}  // namespace perfuse::cli
