// perfuse — the command line of the Perfuse core. Exit codes: 0 ok, 1 failed, 2 bad usage.
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <map>
#include <new>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "perfuse/base/atomic_file.h"
#include "perfuse/base/error.h"
#include "perfuse/base/progress.h"
#include "perfuse/base/text.h"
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

// SIGINT / SIGTERM end a run with exit 1 and a message, after removing the temporary of every write in
// progress: outputs already renamed into place are complete, the rest are absent (a rerun with
// --skip-existing finishes a sequence). Only async-signal-safe calls. (`perfuse capture record` puts its
// own handler in place while it records, to write what is in RAM first.)
extern "C" void on_interrupt(int signal_number) {
  perfuse::remove_pending_temporaries();
  const char* message =
      signal_number == SIGINT
          ? "\nperfuse: error: interrupted (SIGINT): outputs already written are complete, the one being "
            "written was removed\n"
          : "\nperfuse: error: terminated (SIGTERM): outputs already written are complete, the one being "
            "written was removed\n";
  const ssize_t ignored = ::write(STDERR_FILENO, message, std::strlen(message));
  (void)ignored;
  ::_exit(kExitFailed);
}

void install_interrupt_handlers() {
  struct sigaction action {};
  action.sa_handler = on_interrupt;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

// The verbs the command line chose, outermost first ("perfuse", "rig", "eval").
std::vector<CLI::App*> chosen_verbs(CLI::App& app) {
  std::vector<CLI::App*> chain = {&app};
  for (std::vector<CLI::App*> chosen = app.get_subcommands(); !chosen.empty();
       chosen = chain.back()->get_subcommands())
    chain.push_back(chosen.front());
  return chain;
}

// A usage error that helps: an unknown option or verb named with the nearest valid one ("unknown option
// --melanine; did you mean --melanin?"). Empty when every argument was understood (the parser's own
// message then says what is wrong).
std::string unknown_argument_message(CLI::App& app) {
  const std::vector<CLI::App*> chain = chosen_verbs(app);
  std::vector<std::string> extras;
  for (CLI::App* verb : chain)
    for (const std::string& extra : verb->remaining(false))
      extras.push_back(extra);
  if (extras.empty()) return {};
  std::string where;
  for (CLI::App* verb : chain)
    where += (where.empty() ? "" : " ") + verb->get_name();
  for (const std::string& extra : extras) {
    if (extra.size() < 2 || extra[0] != '-' || extra == "--") continue;
    const std::string option = extra.substr(0, extra.find('='));
    std::vector<std::string> names;  // the verb's options and, falling through, its parents'
    for (CLI::App* verb : chain)
      for (const CLI::Option* o : verb->get_options()) {
        for (const std::string& name : o->get_lnames())
          names.push_back("--" + name);
        for (const std::string& name : o->get_snames())
          names.push_back("-" + name);
      }
    const std::string guess = perfuse::nearest_name(option, names);
    return fmt::format("{}: unknown option {}{}", where, option,
                       guess.empty() ? "" : fmt::format("; did you mean {}?", guess));
  }
  // No unknown option: an unknown verb where one was expected, or an argument too many.
  CLI::App* last = chain.back();
  std::vector<std::string> verbs;
  for (const CLI::App* sub : last->get_subcommands([](CLI::App*) { return true; }))
    verbs.push_back(sub->get_name());
  if (!verbs.empty()) {
    const std::string guess = perfuse::nearest_name(extras.front(), verbs);
    return fmt::format("{}: unknown verb \"{}\"{}", where, extras.front(),
                       guess.empty() ? fmt::format(" (one of: {})", fmt::join(verbs, ", "))
                                     : fmt::format("; did you mean {}?", guess));
  }
  return fmt::format("{}: unexpected argument \"{}\"", where, extras.front());
}

// Parses the command line: -1 when a verb is to run, else the exit code (help, version, a usage error).
int parse_command_line(CLI::App& app, int argc, char** argv) {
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
    const std::string unknown = unknown_argument_message(app);
    std::fprintf(stderr, "perfuse: usage error: %s\n", unknown.empty() ? e.what() : unknown.c_str());
    std::fprintf(stderr, "Run with --help for more information.\n");
    return kExitUsage;
  }
  return -1;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Perfuse: dynamic facial blood flow — capture, rigs and tools for digital skin colour.",
               "perfuse"};
  app.set_version_flag("--version", std::string("perfuse ") + perfuse::version_string());
  app.require_subcommand(1);
  // Global options anywhere on the line (`perfuse mc run … --threads 1`): a verb passes what it does not
  // know to its parent. Set before the verbs are added, which inherit it.
  app.fallthrough();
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

  if (const int exit_code = parse_command_line(app, argc, argv); exit_code >= 0) return exit_code;

  try {
    perfuse::Progress::set_quiet(quiet);
    perfuse::set_default_threads(threads);
    install_interrupt_handlers();
    for (auto& [subcommand, run] : verbs) {
      if (subcommand->parsed()) run();
    }
  } catch (const perfuse::Error& error) {
    std::fprintf(stderr, "perfuse: error: %s\n", error.what());
    return kExitFailed;
  } catch (const std::bad_alloc&) {
    // Every reader bounds what its file declares (perfuse/base/input_limits.h); what is left is a run whose
    // options ask for more memory than the machine has.
    std::fprintf(stderr,
                 "perfuse: error: out of memory: the run needs more memory than is free (the input "
                 "limits are in docs/input_formats.md; smaller options or inputs need less)\n");
    return kExitFailed;
  } catch (const std::exception& error) {
    std::fprintf(stderr, "perfuse: error: internal error: %s\n", error.what());
    return kExitFailed;
  }
  return kExitOk;
}
