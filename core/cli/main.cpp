// perfuse — the command line of the Perfuse core. Exit codes: 0 ok, 1 failed, 2 bad usage.
#include <algorithm>
#include <cstdio>
#include <map>
#include <string>

#include "perfuse/base/error.h"
#include "perfuse/base/progress.h"
#include "perfuse/base/threads.h"
#include "perfuse/base/version.h"
#include "verbs.h"

namespace perfuse::cli {

std::vector<RegisteredVerb>& registered_verbs() {
  static std::vector<RegisteredVerb> verbs;
  return verbs;
}

VerbRegistration::VerbRegistration(const char* name, int order, AddVerb add) {
  registered_verbs().push_back({name, order, add});
}

}  // namespace perfuse::cli

namespace {
constexpr int kExitOk = 0, kExitFailed = 1, kExitUsage = 2;
}

int main(int argc, char** argv) {
  CLI::App app{"Perfuse: dynamic facial blood flow — capture, rigs and tools for digital skin colour.",
               "perfuse"};
  app.set_version_flag("--version", std::string("perfuse ") + perfuse::version_string());
  app.require_subcommand(1);
  int threads = 0;
  bool quiet = false;
  app.add_option("--threads", threads, "Worker threads (0: all cores)")->check(CLI::NonNegativeNumber);
  app.add_flag("-q,--quiet", quiet, "No progress bars");

  auto registered = perfuse::cli::registered_verbs();
  std::sort(registered.begin(), registered.end(),
            [](const auto& a, const auto& b) { return a.order < b.order; });
  std::map<CLI::App*, perfuse::cli::Run> verbs;
  for (const auto& verb : registered) {
    perfuse::cli::Run run = verb.add(app);
    verbs[app.get_subcommand(verb.name)] = std::move(run);
  }

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e) == 0 ? kExitOk : kExitUsage;
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e) == 0 ? kExitOk : kExitUsage;
  } catch (const CLI::CallForVersion& e) {
    app.exit(e);
    return kExitOk;
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "perfuse: usage error: %s\n", e.what());
    std::fprintf(stderr, "Run with --help for more information.\n");
    return kExitUsage;
  }

  try {
    perfuse::Progress::set_quiet(quiet);
    perfuse::set_default_threads(threads);
    for (auto& [subcommand, run] : verbs) {
      if (subcommand->parsed()) run();
    }
  } catch (const perfuse::Error& error) {
    std::fprintf(stderr, "perfuse: error: %s\n", error.what());
    return kExitFailed;
  } catch (const std::exception& error) {
    std::fprintf(stderr, "perfuse: error: internal error: %s\n", error.what());
    return kExitFailed;
  }
  return kExitOk;
}
