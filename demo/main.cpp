// tilerast: render (to PNG), demo (in the terminal), check (every backend against the scalar
// reference), info (CPU and backend).
#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>
#include <vector>

#include "commands.h"
#include "options.h"

namespace {

// An exception that nothing catches, on any thread (say, a library thread that could not start
// another): one error line in place of the runtime's "terminate called after throwing ..." lines,
// then the abort, on which a demo's terminal is restored (Terminal's SIGABRT handler).
[[noreturn]] void on_terminate() {
  static std::atomic<bool> said{false};
  if (!said.exchange(true)) {
    try {
      if (std::exception_ptr e = std::current_exception()) std::rethrow_exception(e);
      std::fprintf(stderr, "tilerast: error: terminated\n");
    } catch (const std::exception& e) {
      std::fprintf(stderr, "tilerast: error: %s\n", tr::cli::error_text(e).c_str());
    } catch (...) {
      std::fprintf(stderr, "tilerast: error: an exception of unknown type\n");
    }
  }
  std::abort();
}

}  // namespace

int main(int argc, char** argv) {
  std::set_terminate(on_terminate);
  // A file size limit (ulimit -f) is then an error from write() (EFBIG), reported with the file kept
  // as it was, instead of the signal killing the program with its temporary file left behind.
  std::signal(SIGXFSZ, SIG_IGN);
  CLI::App app{"tilerast: a tiled SIMD CPU rasterizer for OBJ models, to PNG or the terminal"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "tilerast " TILERAST_VERSION);
  std::vector<std::pair<CLI::App*, tr::cli::Command>> commands;
  auto add = [&](tr::cli::Command (*f)(CLI::App&)) {
    const std::size_t before = app.get_subcommands({}).size();
    tr::cli::Command c = f(app);
    commands.emplace_back(app.get_subcommands({}).at(before), std::move(c));
  };
  add(tr::cli::add_render_command);
  add(tr::cli::add_demo_command);
  add(tr::cli::add_check_command);
  add(tr::cli::add_info_command);
  // What was printed must have reached standard output (a full disk, a closed descriptor): a help
  // text or a check's report that cannot be read is no answer.
  const auto stdout_failed = [] {
    if (std::fflush(stdout) == 0 && !std::ferror(stdout)) return false;
    std::fprintf(stderr, "tilerast: error: writing to standard output: %s\n", std::strerror(errno));
    return true;
  };
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    const int status = app.exit(e);
    return stdout_failed() ? 1 : status;
  } catch (const CLI::CallForAllHelp& e) {
    const int status = app.exit(e);
    return stdout_failed() ? 1 : status;
  } catch (const CLI::CallForVersion& e) {
    const int status = app.exit(e);
    return stdout_failed() ? 1 : status;
  } catch (const CLI::ParseError& e) {
    // CLI11 reports a first word that is no command as a missing subcommand, without the word.
    const auto is_command = [&](const char* word) {
      for (const auto& c : commands)
        if (c.first->get_name() == word) return true;
      return false;
    };
    if (argc > 1 && argv[1][0] != '-' && argv[1][0] != '\0' && !is_command(argv[1])) {
      std::fprintf(stderr, "tilerast: error: unknown command '%s' (render, demo, check or info; --help lists them)\n", argv[1]);
    } else if (dynamic_cast<const CLI::ExtrasError*>(&e)) {
      // CLI11 lists the unexpected arguments last first ("flat --shading"): put them back in order.
      std::string what = e.what();
      const std::size_t colon = what.find(": ");
      if (colon != std::string::npos) {
        std::vector<std::string> words;
        std::size_t p = colon + 2;
        for (std::size_t sp; (sp = what.find(' ', p)) != std::string::npos; p = sp + 1) words.push_back(what.substr(p, sp - p));
        words.push_back(what.substr(p));
        what.erase(colon + 2);
        for (auto w = words.rbegin(); w != words.rend(); ++w) what += (w == words.rbegin() ? "" : " ") + *w;
      }
      std::fprintf(stderr, "tilerast: error: %s\n", what.c_str());
    } else {
      std::fprintf(stderr, "tilerast: error: %s\n", e.what());
    }
    return 2;
  }
  try {
    for (auto& [sub, run] : commands) {
      if (!sub->parsed()) continue;
      const int status = run();
      // (check's errors are 2, as cmp's.)
      if (stdout_failed() && status == 0) return sub->get_name() == "check" ? 2 : 1;
      return status;
    }
  } catch (const CLI::ParseError& e) {
    // An option's value that only the command could check (render's --size): a usage error, as
    // those the parse finds.
    std::fprintf(stderr, "tilerast: error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "tilerast: error: %s\n", tr::cli::error_text(e).c_str());
    return 1;
  }
  return 1;
}
