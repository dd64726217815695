// The caches of the machine, as hwloc discovers them, checked for plausibility, and turned into the
// simulator hierarchy that models them.
//
// Discovery reads every cache object above the processing unit that the measuring thread runs on (or a
// given one): level, type, size, line size, associativity (hwloc's -1 fully associative and 0 unknown
// kept as such), inclusiveness where hwloc reports it, how many processing units share it, and where the
// numbers came from. Values that cannot be right are flagged rather than trusted: a cache over 256 MB per
// processing unit sharing it (virtual machines invent such L3s), unknown associativity or line size, a
// size that does not divide into its sets, missing levels. to_simulated() then says, level by level,
// what it models and what it assumed.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "raycurve/sim/spec.hpp"

namespace raycurve {

enum class CacheType { data, unified, instruction };
const char* cache_type_name(CacheType t) noexcept;

struct CacheInfo {
  unsigned level = 0;
  CacheType type = CacheType::unified;
  uint64_t size = 0;  // bytes
  uint32_t line = 0;  // bytes, 0 unknown
  int ways = 0;       // -1 fully associative, 0 unknown
  std::optional<bool> inclusive;
  uint32_t shared_by = 1;  // processing units sharing it
  std::string source;      // "hwloc" or "override"
  std::vector<std::string> flags;
};

struct Topology {
  std::vector<CacheInfo> caches;   // nearest the core first
  std::vector<std::string> flags;  // about the whole: missing levels
  std::string source;              // e.g. "hwloc 2.9.0, Linux backend"
  int pu = -1;                     // OS index of the processing unit described
  int attempts = 1;                // topologies hwloc loaded until one had caches (kTopologyAttempts at most)
};

// Where hwloc finds no data or unified cache above the processing unit, discovery loads the topology
// again, up to this many times in all, a pause before each (50, 200 and 750 ms). Where the kernel does
// not list the caches (no /sys/devices/system/cpu/cpu*/cache, as in many virtual machines) hwloc reads
// them by cpuid on each processing unit, which can come back empty for a while and then work again
// (docs/measurements.md). A topology found on a later attempt is flagged caches_found_on_retry; one with
// none after them all, no_caches_found.
inline constexpr int kTopologyAttempts = 4;

inline constexpr uint64_t kImplausibleBytesPerPu = uint64_t{256} << 20;

// Discovers the caches above processing unit `pu` (-1: the one this thread runs on now). Throws
// InputError when hwloc cannot build a topology.
Topology discover_topology(int pu = -1);

// Sets the flags of every cache and of the whole (idempotent); discover_topology() calls it.
void check_plausibility(Topology& t);

// Replaces (by name, "L1".."L9") or adds levels from simulator specs given on the command line, recorded
// with source "override". Throws InputError for a name that is not L<digit>.
void apply_overrides(Topology& t, const std::vector<sim::LevelSpec>& overrides);

struct SimulatedHierarchy {
  std::vector<sim::LevelSpec> levels;     // what the simulator models, from the top
  std::vector<std::string> counted_only;  // levels holding the whole footprint: distinct lines counted
  std::vector<uint32_t> counted_line;     // the line size each is counted in (64 bytes where unknown)
  std::vector<std::string> notes;         // every assumption and omission, one sentence each
};

// The data/unified caches as simulator levels named L1, L2, ... with `policy`. Implausible levels are
// left out; unknown ways are taken as 8, unknown lines as 64 bytes; fully associative caches above 2^20
// lines as 16-way. With footprint_bytes > 0, a level at least that large (and every level below it) holds
// the whole footprint, misses only compulsorily, and is counted instead of simulated.
SimulatedHierarchy to_simulated(const Topology& t, sim::Policy policy, uint64_t footprint_bytes = 0);

nlohmann::json to_json(const Topology& t);

}  // namespace raycurve
