// Fuzzes the command line: the input, split at newlines, is argv after "raycurve". It is parsed by the
// very subcommand definitions the program uses (src/cli), and each line is also given to the strict value
// parsers those subcommands call (numbers, lists, dims, coordinates, layouts). Bad usage must raise
// CLI11's ParseError or UsageError; nothing else may escape. Actions are not run (they would render).
#include <cstdint>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "cli.hpp"
#include "raycurve/error.hpp"
#include "raycurve/sim/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace raycurve;
  std::vector<std::string> args{"raycurve"};
  std::string cur;
  for (size_t i = 0; i < size && args.size() < 64; ++i) {
    if (data[i] == '\n') {
      args.push_back(cur);
      cur.clear();
    } else {
      cur += char(data[i]);
    }
  }
  args.push_back(cur);
  {
    CLI::App app{"raycurve", "raycurve"};
    app.require_subcommand(1);
    cli::Action action;
    cli::add_all(app, action);
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    try {
      app.parse(int(argv.size()), argv.data());
    } catch (const CLI::ParseError&) {
    } catch (const UsageError&) {
    }
  }
  for (size_t i = 1; i < args.size(); ++i) {
    const std::string& v = args[i];
    auto guard = [](auto&& f) {
      try {
        f();
      } catch (const UsageError&) {
      }
    };
    guard([&] { (void)cli::parse_uint(v, "--n", 0, 1000); });
    guard([&] { (void)cli::parse_uint_list(v, "--list", 1, 4096); });
    guard([&] { (void)cli::parse_dims(v, "--dims"); });
    guard([&] { (void)cli::parse_coord3(v, "--encode", (1u << 21) - 1); });
    guard([&] { (void)cli::parse_layouts(v, "--layout"); });
  }
  return 0;
}
