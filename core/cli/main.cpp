// perfuse — the command line of the Perfuse core. Exit codes: 0 ok, 1 failed, 2 bad usage.
#include <cstdio>
#include <map>
#include <string>

#include "perfuse/base/error.h"
#include "perfuse/base/progress.h"
#include "perfuse/base/threads.h"
#include "perfuse/base/version.h"
#include "verbs.h"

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

  std::map<CLI::App*, perfuse::cli::Run> verbs;
  auto add = [&](const char* name, perfuse::cli::Run (*add_verb)(CLI::App&)) {
    perfuse::cli::Run run = add_verb(app);
    verbs[app.get_subcommand(name)] = std::move(run);
  };
  add("info", perfuse::cli::add_info);
  add("convert", perfuse::cli::add_convert);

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
