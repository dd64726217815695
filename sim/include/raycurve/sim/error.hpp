// The simulator's errors. SpecError: a cache specification is wrong (bad usage, exit status 2 in the CLI).
// TraceError: trace content is malformed (bad input, exit status 1), with the file and line in the text.
#pragma once

#include <stdexcept>

namespace raycurve::sim {

struct SpecError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct TraceError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace raycurve::sim
