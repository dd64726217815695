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
#include "raycurve/sim/error.hpp"

int main(int argc, char** argv) {
  using namespace raycurve;
  CLI::App app{
      "raycurve: how space-filling-curve storage (scanline, Morton/Z-order, Hilbert, bricked) changes the\n"
      "cache behaviour of volume raycasting, simulated and measured.\n\n"
      "Run 'raycurve SUBCOMMAND --help' for the options of each subcommand.",
      "raycurve"};
  app.require_subcommand(1);
  app.set_help_all_flag("--help-all", "Print help for every subcommand");
  cli::Action action;
  cli::add_all(app, action);
  std::string known;
  bool is_known = false;
  for (const CLI::App* sub : app.get_subcommands({})) {
    known += (known.empty() ? "" : ", ") + sub->get_name();
    is_known |= argc > 1 && sub->get_name() == argv[1];
  }
  if (argc > 1 && argv[1][0] != '-' && !is_known) {
    std::fprintf(stderr, "raycurve: unknown subcommand '%s' (expected one of: %s)\n", argv[1], known.c_str());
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
    std::fprintf(stderr, "raycurve: %s (see raycurve --help)\n", e.what());
    return 2;
  } catch (const UsageError& e) {
    std::fprintf(stderr, "raycurve: %s\n", e.what());
    return 2;
  }
  try {
    return action ? action() : 0;
  } catch (const UsageError& e) {
    std::fprintf(stderr, "raycurve: %s\n", e.what());
    return 2;
  } catch (const sim::SpecError& e) {
    std::fprintf(stderr, "raycurve: %s\n", e.what());
    return 2;
  } catch (const InputError& e) {
    std::fprintf(stderr, "raycurve: %s\n", e.what());
    return 1;
  } catch (const sim::TraceError& e) {
    std::fprintf(stderr, "raycurve: %s\n", e.what());
    return 1;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "raycurve: out of memory\n");
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "raycurve: %s\n", e.what());
    return 1;
  }
}
