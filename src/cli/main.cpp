// raycurve: measures how the storage order of a volume (scanline, Morton, Hilbert, bricked) changes the
// cache behaviour of ray-driven volume rendering. This file only dispatches to the subcommands and turns
// errors into exit statuses: 0 success, 1 bad input (files, data, I/O), 2 bad usage (options, values).
#include <cstdio>
#include <exception>
#include <new>
#include <string>

#include <CLI/CLI.hpp>

#include "cli.hpp"
#include "raycurve/error.hpp"
#include "raycurve/report.hpp"
#include "raycurve/sim/error.hpp"
#include "raycurve/text.hpp"

namespace {

// An error as one line on stderr (text.hpp's one_line).
void say(const char* text, const char* tail = "") {
  std::fprintf(stderr, "%s%s\n", raycurve::one_line(std::string("raycurve: ") + text).c_str(), tail);
}

}  // namespace

int main(int argc, char** argv) {
  using namespace raycurve;
  CLI::App app{
      "raycurve: how space-filling-curve storage (scanline, Morton/Z-order, Hilbert, bricked) changes the\n"
      "cache behaviour of volume raycasting, simulated and measured.\n\n"
      "Run 'raycurve SUBCOMMAND --help' for the options of each subcommand.",
      "raycurve"};
  app.require_subcommand(1);
  app.formatter(std::make_shared<cli::HelpFormatter>(cli::help_width()));
  app.set_help_all_flag("--help-all", "Print help for every subcommand");
  app.set_version_flag("--version",
                       std::string("raycurve ") + raycurve_version() + " (commit " + build_commit() + ")",
                       "Print the version and the commit this build compiled, and exit");
  cli::Action action;
  cli::add_all(app, action);
  std::string known;
  bool is_known = false;
  for (const CLI::App* sub : app.get_subcommands({})) {
    if (!sub->get_group().empty()) known += (known.empty() ? "" : ", ") + sub->get_name();
    is_known |= argc > 1 && sub->get_name() == argv[1];
  }
  // Bad usage points to the help of the subcommand it was given to.
  const std::string see =
      is_known ? std::string(" (see raycurve ") + argv[1] + " --help)" : " (see raycurve --help)";
  if (argc > 1 && argv[1][0] != '-' && !is_known) {
    say(("unknown subcommand '" + std::string(argv[1]) + "' (expected one of: " + known + ")").c_str());
    return 2;
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    say(e.what(), see.c_str());
    return 2;
  } catch (const UsageError& e) {
    say(e.what(), see.c_str());
    return 2;
  }
  try {
    return action ? action() : 0;
  } catch (const UsageError& e) {
    say(e.what(), see.c_str());
    return 2;
  } catch (const sim::SpecError& e) {
    say(e.what(), see.c_str());
    return 2;
  } catch (const InputError& e) {
    say(e.what());
    return 1;
  } catch (const sim::TraceError& e) {
    say(e.what());
    return 1;
  } catch (const std::bad_alloc&) {
    say("out of memory");
    return 1;
  } catch (const std::exception& e) {
    say(e.what());
    return 1;
  }
}
