// The raycurve binary as users run it, for the tests of the command line: its stdout, stderr and exit
// status, in a scratch directory of the test program's own.
#pragma once

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace raycurve::test {

struct Result {
  int status;
  std::string out, err;
};

inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline std::filesystem::path scratch() {
  static const std::filesystem::path dir = [] {
    std::filesystem::path d =
        std::filesystem::temp_directory_path() / ("raycurve-test-" + std::to_string(getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

// `program` with `args` through the shell; env: NAME=VALUE assignments for it, or empty; input: the file
// on its standard input.
inline Result run_program(const std::string& program, const std::string& args, const std::string& env = "",
                          const std::string& input = "/dev/null") {
  const std::filesystem::path out = scratch() / "stdout", err = scratch() / "stderr";
  const std::string cmd =
      env + " " + program + " " + args + " >" + out.string() + " 2>" + err.string() + " <" + input;
  const int raw = std::system(cmd.c_str());
  return {WIFEXITED(raw) ? WEXITSTATUS(raw) : 128, slurp(out), slurp(err)};
}

// The raycurve binary.
inline Result run(const std::string& args, const std::string& env = "",
                  const std::string& input = "/dev/null") {
  return run_program(RAYCURVE_BINARY, args, env, input);
}

// reports/validate.py on a report (against reports/schema.json, or crosscheck.schema.json for a
// cross-check's): "" when valid, else what it said.
inline std::string schema_violation(const std::filesystem::path& report) {
  const std::filesystem::path out = scratch() / "validate.out";
  const std::string cmd = "/usr/bin/python3 " + std::string(RAYCURVE_TEST_DIR) + "/../reports/validate.py " +
                          report.string() + " >" + out.string() + " 2>&1";
  const int raw = std::system(cmd.c_str());
  return WIFEXITED(raw) && WEXITSTATUS(raw) == 0 ? "" : slurp(out);
}

}  // namespace raycurve::test
