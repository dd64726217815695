// The known-answer self-check that runs before hardware cache events are trusted.
//
// Three pointer chases whose L1 behaviour is certain, each measured with the PMU's L1 event and held
// against the simulator's prediction for the very same addresses:
//   stream     a sequential ring over 4x the L1's lines, one load per line: every load misses (LRU on a
//              cyclic sweep larger than the cache), so about N fills for N loads. Prefetchers turn demand
//              misses into fills here, so the fills event (l1d_fills) is compared.
//   set_thrash a ring of 2 x ways lines that all map to one L1 set (a stride of sets x line bytes),
//              visited in a shuffled order that stride prefetchers cannot follow: under LRU every load
//              misses. Demand misses (l1d_demand_misses) are compared, fills where the table has none.
//   set_fit    the same over ways / 2 lines of one set: they stay resident and next to nothing misses.
// One warm-up pass precedes the measured rounds; the empty region's count is subtracted. A case passes
// when |measured - predicted| <= tolerance x loads. The outcome goes into every report; a failed check
// marks hardware cache counts as untrusted.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "raycurve/counters.hpp"
#include "raycurve/sim/spec.hpp"

namespace raycurve {

struct KnownAnswerKernel {
  std::string name;
  std::vector<std::string> keys;  // counter keys that may be compared, preferred first
  std::vector<uint64_t> ring;     // byte offsets in the buffer, visited cyclically in this order
  uint64_t buffer_bytes = 0;
  int rounds = 1;  // measured passes over the ring, after one warm-up pass
  double tolerance = 0.2;
  uint64_t loads() const { return ring.size() * uint64_t(rounds); }
};

// The three kernels for an L1 of this shape. Throws sim::SpecError for a level the kernels cannot
// target (fewer than 2 ways).
std::vector<KnownAnswerKernel> known_answer_kernels(const sim::LevelSpec& l1);

// The simulator's misses in the measured rounds (the warm-up pass excluded) for the kernel's addresses
// in a buffer at `base`, through that L1 alone.
uint64_t predicted_misses(const KnownAnswerKernel& k, const sim::LevelSpec& l1, uint64_t base = 0);

bool within_tolerance(uint64_t measured, uint64_t predicted, uint64_t loads, double tolerance);

struct SelfCheckCase {
  std::string name, key, event;  // key and full event string of what was compared
  uint64_t loads = 0, predicted = 0;
  std::optional<uint64_t> measured;
  std::string reason;  // why there is no measurement
  bool pass = false;
};

struct SelfCheck {
  bool ran = false;
  std::string reason;  // why it did not run
  std::string l1;      // the spec the kernels and predictions were made for
  std::vector<SelfCheckCase> cases;
  bool passed() const;  // ran, and every case passed
};

// Runs the kernels with the hardware events of `support` (when it has none, ran = false with its reason).
SelfCheck run_self_check(const sim::LevelSpec& l1, const CounterSupport& support);
// The same on the top level of a simulated hierarchy (none: ran = false, saying so).
SelfCheck run_self_check(const std::vector<sim::LevelSpec>& levels, const CounterSupport& support);
// Runs them measuring the given events (key -> libpfm string), whatever they count: what the tests use to
// drive the same path with software events.
SelfCheck run_self_check(const sim::LevelSpec& l1, const EventList& events);

nlohmann::json to_json(const SelfCheck& c);

}  // namespace raycurve
