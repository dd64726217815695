// What a miss costs on this machine, measured: the load latency of each cache level and of what lies
// beyond the last one, from dependent pointer chases.
//
// A chase is a ring of pointers, one at the start of each line of a buffer (allocated as volumes are,
// with 2 MB pages advised from 2 MB up, so that it meets the TLB as the renderer does), that visits every
// line once in a random order (a single cycle, Sattolo's shuffle): each load's address is the previous load's
// value, so no two loads overlap and no prefetcher can guess the next line. Its time per load is the
// latency of wherever a buffer of that size lives. For a simulated hierarchy, level i is chased at a
// size it holds with room to spare (half of L1; for a lower level the geometric mean of its size and the
// size of the level above, down to whole 4K pages: 220K between 48K and 1M), and what lies below the last
// level at max(4 x its size, the data's size), capped at kMaxBeyondBytes: where the scene's misses go. A miss
// at level i then costs the latency of the next chase less its own: an L1 miss is served by L2, an L2 miss by
// whatever holds the volume.
//
// These are latencies of loads that wait on each other. A renderer overlaps independent misses, so the
// time its misses take is at most (misses x cost); analysis.hpp's calibrated cost model uses them as such.
// Each chase is therefore also taken as independent chains at once, 2, 4, 8 ... up to kMaxChains
// (starting at points spread evenly along the same cycle, so that no two meet within a pass), until
// doubling them gains under a tenth: the time per load with that many misses in flight, whose lowest is
// the floor that overlap reaches on this machine (`overlapped`; measured ones: docs/measurements.md). A
// miss costs a renderer at least about that floor (less only where the prefetchers bring lines faster
// than random misses arrive) and at most the dependent latency; the two readings bracket it.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "raycurve/sim/spec.hpp"

namespace raycurve {

inline constexpr uint64_t kMaxBeyondBytes = uint64_t{256} << 20;
// No chase is larger: a level of a gigabyte or more (`--cache L2=1G:...`) is not chased past, since
// building and timing a ring of 4 GB takes tens of seconds; the miss costs then say why they are missing.
inline constexpr uint64_t kMaxChaseBytes = uint64_t{1} << 30;
// Two chases of one size whose latencies differ by more than this fraction say that the memory behind
// them changed: within a run (the suite's memory_changed flag) or between two reports (compare).
inline constexpr double kMemoryChange = 0.25;

// The ring order: next[i] is the line visited after line i. One cycle through all `lines` (for lines >= 2
// never a line to itself), the same for a seed on every platform. Throws UsageError for 0 lines or more
// than 2^32.
std::vector<uint32_t> chase_cycle(uint64_t lines, uint64_t seed);

// Follows a ring of pointers `steps` times from `start` (each slot holds the address of the next) and
// returns where it stopped, so that the loads cannot be optimised away.
void* follow_pointers(void* start, uint64_t steps);
// The most independent chains an overlapped reading chases at once.
inline constexpr int kMaxChains = 64;
// Follows `k` chains at once (a power of two from 2 to kMaxChains), `steps` loads each, from chains[i];
// leaves where each stopped in chains[i]. Throws UsageError for another k.
void follow_pointers_overlapped(void** chains, int k, uint64_t steps);

struct ChaseOptions {
  uint32_t line = 64;            // bytes between the ring's pointers
  uint64_t min_loads = 1 << 20;  // per timed pass; at least twice the ring's lines
  int repetitions = 5;           // timed passes after one untimed one; the median is kept
  uint64_t seed = 0x1a7e;
};

struct ChaseResult {
  uint64_t bytes = 0, loads = 0;                   // the buffer, and the loads of one timed pass
  double ns_per_load = 0, ns_min = 0, ns_max = 0;  // median, fastest and slowest pass
  int64_t huge_page_bytes = -1;                    // of the buffer on 2 MB pages; -1 unknown
  // Per load with k chains in flight (median of 3 passes each), for k = 2, 4, ... until doubling gains
  // under a tenth, and the lowest of them with its k: the floor. 0 where the ring is too small (under 8
  // lines).
  std::vector<std::pair<int, double>> overlap;
  double overlapped_ns_per_load = 0;
  int overlapped_chains = 0;
};

// One chase over `bytes` (rounded down to whole lines). Throws UsageError for a line size that is not a
// power of two from 8 up, or fewer than two lines.
ChaseResult chase_latency(uint64_t bytes, const ChaseOptions& o = {});

// How long a chase takes to come back to a line can matter as much as its size. A cache shared with
// other tenants (a VM's host) loses lines at a rate in time, not only by capacity: then one slow chain,
// which laps its ring slowly, finds fewer of its lines than a fast one would, and its latency is no
// longer that of where a buffer of its size lives. The pause test tells the two apart: the same ring
// chased with a dependent pause after each load (a chain of ALU steps on the loaded pointer, timed alone
// and taken off), at pauses of 0, 25, 50, 100 and 200 ns. Where lines live by size alone the time per
// load stays the same; where they are lost in time it grows with the pause (docs/measurements.md has a
// host where it did).
struct PausedReading {
  double requested_ns = 0;  // the pause asked for
  uint64_t steps = 0;       // its dependent steps (two ALU operations each)
  double pause_ns = 0;      // the pause timed alone, per load (the fastest of 3 passes)
  double ns_per_load = 0;   // the chase with the pause (the fastest of 3 passes), less the pause
  double lap_ms = 0;        // how long one lap of the ring took: lines x (load + pause)
};

struct PauseTest {
  uint64_t bytes = 0, lines = 0, loads = 0;  // the ring, and the loads of one timed pass
  std::vector<PausedReading> readings;       // one per pause, the first with none
  double ratio = 0;                          // the longest pause's ns_per_load over the first's
  bool lost_in_time = false;                 // ratio over 1 + kMemoryChange, and the rise over 1% of
                                             // the longest pause (the error of timing it alone)
  std::string verdict;                       // what the readings say, in a sentence
};

inline const std::vector<double> kDefaultPausesNs = {0, 25, 50, 100, 200};

// Follows a ring `loads` times with a pause of `steps` dependent steps after each load; returns where it
// stopped.
void* follow_pointers_paused(void* start, uint64_t loads, uint64_t steps);
// The pause alone, `loads` times, on v; returns v, which the pause leaves as it was.
uint64_t pause_only(uint64_t v, uint64_t loads, uint64_t steps);
// Throws UsageError, its text after `what`, for pauses that are fewer than two, do not start at 0 and
// ascend, or hold a pause over 10 us.
void check_pauses(const std::vector<double>& pauses_ns, const std::string& what = "");
// The pause test over `bytes` (rounded down to whole lines of o.line). Throws UsageError for pauses that
// check_pauses() refuses, or a ring chase_latency() refuses.
PauseTest pause_test(uint64_t bytes, const std::vector<double>& pauses_ns = kDefaultPausesNs,
                     const ChaseOptions& o = {});
// Sets ratio, lost_in_time and verdict from t.readings (at least two, the first with no pause).
void judge(PauseTest& t);
// {bytes, lines, loads, readings: [{requested_ns, steps, pause_ns, ns_per_load, lap_ms}], ratio,
//  lost_in_time, verdict}
nlohmann::json to_json(const PauseTest& t);

struct LevelMissCost {
  std::string level;                  // the simulated level's name
  ChaseResult resident;               // the chase the level holds
  double ns_per_miss = 0;             // the next chase's latency less this one's
  double overlapped_ns_per_miss = 0;  // the same from the overlapped chases
  std::vector<std::string> flags;
};

// The last level's miss cost for data of one size: a volume that fits what lies below the last level
// (an L3 the hierarchy leaves out, or this VM's share of it) has its misses there served faster than a
// larger one's.
struct DataMissCost {
  uint64_t data_bytes = 0;            // a volume's size
  ChaseResult past;                   // the chase past the last level at that size (at least 4x the level)
  double ns_per_miss = 0;             // its latency less the last level's own
  double overlapped_ns_per_miss = 0;  // the same from the overlapped chases
  PauseTest paused;                   // the pause test at that size; no readings where not taken
};

struct MissCosts {
  std::vector<LevelMissCost> levels;
  ChaseResult beyond;                 // the chase past the last level, at the largest data size
  std::vector<DataMissCost> by_data;  // for each data size given, smallest first
  uint32_t line = 64;
  std::string reason;   // why nothing was chased (then levels is empty)
  bool usable() const;  // levels present and every cost positive
};

// A level's own chase (one it should hold) that took at least this fraction of a load past the last
// level was not held by it in that run. Inside a cache a load takes a small part of a memory access (on
// the Zen 4 host 1.3, 5 and 29 ns in L1, L2 and L3 against 178 ns past them); a shared L3 that other
// tenants fill serves its chase at 111-142 ns there.
inline constexpr double kNotHeldFraction = 0.5;

// Flags each level's cost from its chases (levels from the top; `beyond` the chase past the last):
// "not_positive: ..." where the next chase was no slower than the level's own, and "not_held: ..." where
// the level's own chase took at least kNotHeldFraction of a load past the last level, saying so with
// the readings: the level above's miss is then priced near a memory access and the level's own near
// nothing. Replaces the levels' flags.
// `when` says of which readings, in the flag's words ("in this run"; pool's "at the runs' middle").
void flag_level_costs(std::vector<LevelMissCost>& levels, const ChaseResult& beyond,
                      const std::string& when = "in this run");

// The chase sizes for these levels (top first) and `data_bytes` of data: one per level, then the one
// beyond. Throws UsageError for no levels.
std::vector<uint64_t> chase_sizes(const std::vector<sim::LevelSpec>& levels, uint64_t data_bytes);

// Whether a chase of `bytes` may be taken: at most kMaxChaseBytes and a quarter of the machine's memory.
bool chase_allowed(uint64_t bytes);
// `o` with the line size the chases through these levels use: the top level's (at least a pointer).
ChaseOptions chase_options_for(const std::vector<sim::LevelSpec>& levels, ChaseOptions o = {});

// Chases every size of chase_sizes() with the top level's line size.
MissCosts measure_miss_costs(const std::vector<sim::LevelSpec>& levels, uint64_t data_bytes,
                             ChaseOptions o = {});
// The same for the largest of `data_sizes`, and past the last level at each of them (by_data; a size
// whose chase is the largest one's shares it).
MissCosts measure_miss_costs(const std::vector<sim::LevelSpec>& levels,
                             const std::vector<uint64_t>& data_sizes, ChaseOptions o = {});
// Miss costs taken without chasing (run and probe --no-chases): no levels, the line the chases through
// these levels would have used, and the reason "skipped by --no-chases".
MissCosts skipped_miss_costs(const std::vector<sim::LevelSpec>& levels);

// The pause test at each by_data entry's chase size (one test per size), with these pauses: how far
// each volume size's one-chain latency depends on the pace of the chase.
void take_pause_tests(MissCosts& m, const std::vector<double>& pauses_ns = kDefaultPausesNs,
                      ChaseOptions o = {});

// {bytes, loads, ns_per_load, ns_min, ns_max, huge_page_bytes,
//  overlapped: {ns_per_load, chains, by_chains: [{chains, ns_per_load}]} or null}
nlohmann::json to_json(const ChaseResult& c);
// Each level and data size with ns_per_miss and overlapped_ns_per_miss, and a data size's pause test
// (`paused`) where one was taken.
nlohmann::json to_json(const MissCosts& m);
// Each of `miss_costs`' last_level_by_data entries (to_json()'s form) gains the chase taken at its size
// before that volume's experiments (`before`), and `miss_costs.flags` a memory_changed flag for each
// whose dependent latency or whose overlapped floor moved by more than kMemoryChange since, saying
// both: one chain slowing while the floor holds is how a line lost to time shows (see above), both
// moving is the data elsewhere.
void mark_memory_drift(nlohmann::json& miss_costs, const std::map<uint64_t, ChaseResult>& before);
// The levels' names and costs in ns read back from to_json()'s form (a report's context.miss_costs):
// empty when `j` is not an object of that form or any cost is not a positive number. `field` picks the
// dependent costs (ns_per_miss) or the overlapped ones (overlapped_ns_per_miss).
std::vector<std::pair<std::string, double>> miss_costs_ns(const nlohmann::json& j,
                                                          const char* field = "ns_per_miss");
// The last level's cost per data size from to_json()'s by_data: empty where absent or malformed.
std::map<uint64_t, double> last_level_costs_by_data(const nlohmann::json& j,
                                                    const char* field = "ns_per_miss");

}  // namespace raycurve
