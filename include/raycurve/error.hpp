// Typed errors. Library code throws them with the file, line, option or field that was wrong; the CLI turns
// InputError into exit status 1 (bad input: files, traces, numbers in files) and UsageError into exit
// status 2 (bad usage: options and their values), each as one line on stderr.
#pragma once

#include <stdexcept>
#include <string>

namespace raycurve {

struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace raycurve
