// Fuzzes the cache specification, sweep and inclusion parsers: anything not a valid specification
// raises SpecError; a valid one builds a cache that takes an access.
#include <cstdint>
#include <string>

#include "raycurve/sim/error.hpp"
#include "raycurve/sim/hierarchy.hpp"
#include "raycurve/sim/sweep.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace raycurve::sim;
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const LevelSpec s = parse_level_spec(text);
    if (s.size / s.line <= (uint64_t{1} << 16)) {  // small enough to build in a fuzzing loop
      Hierarchy h({s});
      h.read(0x1234, 8);
      if (to_string(s).empty()) __builtin_trap();
    }
  } catch (const SpecError&) {
  }
  try {
    const SweepSpec sw = parse_sweep(text);
    uint64_t lines = 0;
    for (uint64_t b : sw.sizes) lines += b / sw.line;
    if (lines <= (uint64_t{1} << 16)) {
      LruSweep sweep(sw);
      sweep.access(0x40, 4, false);
      (void)sweep.results();
    }
  } catch (const SpecError&) {
  }
  try {
    (void)parse_inclusion(text);
  } catch (const SpecError&) {
  }
  return 0;
}
