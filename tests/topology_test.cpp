#include "raycurve/topology.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <cstdlib>

#include "raycurve/error.hpp"
#include "raycurve/sim/hierarchy.hpp"

using namespace raycurve;

namespace {

bool has(const std::vector<std::string>& v, const std::string& s) {
  return std::find(v.begin(), v.end(), s) != v.end();
}

CacheInfo cache(unsigned level, CacheType type, uint64_t size, uint32_t line, int ways, uint32_t shared = 1) {
  CacheInfo c;
  c.level = level;
  c.type = type;
  c.size = size;
  c.line = line;
  c.ways = ways;
  c.shared_by = shared;
  c.source = "hwloc";
  return c;
}

}  // namespace

TEST_CASE("hwloc discovers this machine's caches, nearest first, with their source", "[topology]") {
  const Topology t = discover_topology();
  REQUIRE_FALSE(t.caches.empty());
  CHECK(t.source.rfind("hwloc ", 0) == 0);
  CHECK(t.pu >= 0);
  unsigned last_level = 0;
  for (const CacheInfo& c : t.caches) {
    CHECK(c.level >= last_level);
    last_level = c.level;
    CHECK(c.size > 0);
    CHECK(c.source == "hwloc");
    if (c.size / c.shared_by > kImplausibleBytesPerPu) CHECK(has(c.flags, "size_implausible"));
    if (c.ways == 0) CHECK(has(c.flags, "ways_unknown"));
  }
  const auto l1 = std::find_if(t.caches.begin(), t.caches.end(), [](const CacheInfo& c) {
    return c.level == 1 && c.type != CacheType::instruction;
  });
  REQUIRE(l1 != t.caches.end());
  CHECK(l1->line >= 16);
  const auto j = to_json(t);
  CHECK(j.at("caches").size() == t.caches.size());
  CHECK(j.at("caches")[0].contains("inclusive"));
  CHECK(j.at("attempts") == t.attempts);
  CHECK(t.attempts >= 1);
  CHECK(has(t.flags, "caches_found_on_retry") == (t.attempts > 1));
}

TEST_CASE("Where hwloc finds no cache discovery tries again and says so", "[topology]") {
  // Without hwloc's x86 backend, a machine whose kernel does not list its caches (this VM) has none to
  // find; one whose kernel lists them still finds them at once.
  setenv("HWLOC_COMPONENTS", "-x86", 1);
  const Topology t = discover_topology();
  unsetenv("HWLOC_COMPONENTS");
  const bool found = std::any_of(t.caches.begin(), t.caches.end(),
                                 [](const CacheInfo& c) { return c.type != CacheType::instruction; });
  const SimulatedHierarchy h = to_simulated(t, sim::Policy::lru);
  if (found) {
    CHECK(t.attempts == 1);
    CHECK_FALSE(has(t.flags, "no_caches_found"));
    CHECK_FALSE(h.levels.empty());
  } else {
    CHECK(t.attempts == kTopologyAttempts);
    CHECK(has(t.flags, "no_caches_found"));
    CHECK(has(t.flags, "no_L1_data_cache"));
    CHECK_FALSE(has(t.flags, "caches_found_on_retry"));
    CHECK(to_json(t).at("attempts") == kTopologyAttempts);
    CHECK(h.levels.empty());
    REQUIRE_FALSE(h.notes.empty());
    CHECK(h.notes[0].rfind("no caches: hwloc found no data or unified cache above processing unit " +
                               std::to_string(t.pu) + " in 4 attempts (",
                           0) == 0);
  }
}

TEST_CASE("A topology without data caches simulates nothing and says how to give the levels", "[topology]") {
  Topology none;
  none.pu = 3;
  check_plausibility(none);
  CHECK(has(none.flags, "no_L1_data_cache"));
  const SimulatedHierarchy h = to_simulated(none, sim::Policy::lru);
  CHECK(h.levels.empty());
  REQUIRE(h.notes.size() == 1);
  CHECK(h.notes[0].rfind("no caches: hwloc found no data or unified cache above processing unit 3 (", 0) ==
        0);
  CHECK(h.notes[0].find("--cache L1=SIZE:WAYS:LINE") != std::string::npos);
  // An instruction cache alone is no data cache either; one data level is enough to say nothing.
  Topology icache;
  icache.caches = {cache(1, CacheType::instruction, 32 << 10, 64, 8)};
  CHECK(to_simulated(icache, sim::Policy::lru).notes.size() == 1);
  Topology l1;
  l1.caches = {cache(1, CacheType::data, 32 << 10, 64, 8)};
  CHECK(to_simulated(l1, sim::Policy::lru).notes.empty());
}

TEST_CASE("Implausible and unknown values are flagged, missing levels noted", "[topology]") {
  Topology t;
  t.caches = {cache(1, CacheType::data, 48 << 10, 64, 12), cache(1, CacheType::instruction, 32 << 10, 64, 8),
              cache(3, CacheType::unified, uint64_t{508} << 20, 64, 0)};
  check_plausibility(t);
  CHECK(t.caches[0].flags.empty());
  CHECK(has(t.caches[2].flags, "size_implausible"));
  CHECK(has(t.caches[2].flags, "ways_unknown"));
  CHECK(has(t.flags, "no_L2_cache"));
  CHECK_FALSE(has(t.flags, "no_L1_data_cache"));
  // A large L3 shared by many cores is plausible.
  Topology shared;
  shared.caches = {cache(1, CacheType::data, 32 << 10, 64, 8), cache(2, CacheType::unified, 1 << 20, 64, 16),
                   cache(3, CacheType::unified, uint64_t{1} << 30, 64, 16, 64)};
  check_plausibility(shared);
  CHECK(shared.caches[2].flags.empty());
  CHECK(shared.flags.empty());
  check_plausibility(shared);  // idempotent
  CHECK(shared.caches[2].flags.empty());
}

TEST_CASE("The simulated hierarchy leaves out implausible levels and says what it assumed", "[topology]") {
  Topology t;
  t.caches = {cache(1, CacheType::data, 48 << 10, 64, 12), cache(1, CacheType::instruction, 32 << 10, 64, 8),
              cache(2, CacheType::unified, 1 << 20, 64, 8),
              cache(3, CacheType::unified, uint64_t{508} << 20, 64, 0)};
  check_plausibility(t);
  const SimulatedHierarchy h = to_simulated(t, sim::Policy::plru);
  REQUIRE(h.levels.size() == 2);
  CHECK(sim::to_string(h.levels[0]) == "L1=48K:12:64:plru");
  CHECK(sim::to_string(h.levels[1]) == "L2=1M:8:64:plru");
  REQUIRE(h.notes.size() == 1);
  CHECK(h.notes[0].find("L3") == 0);
  CHECK(h.notes[0].find("implausible") != std::string::npos);

  Topology odd;
  odd.caches = {cache(1, CacheType::data, 32 << 10, 0, 0), cache(2, CacheType::unified, 1000000, 64, 7)};
  check_plausibility(odd);
  const SimulatedHierarchy o = to_simulated(odd, sim::Policy::lru);
  REQUIRE(o.levels.size() == 2);
  CHECK(o.levels[0].line == 64);
  CHECK(o.levels[0].ways == 8);
  CHECK(o.levels[1].size % (7 * 64) == 0);
  CHECK(o.notes.size() == 3);

  // A 1-byte line (no cache has one; the simulator refuses it) is taken as unknown too.
  Topology one;
  one.caches = {cache(1, CacheType::data, 32 << 10, 1, 8)};
  check_plausibility(one);
  const SimulatedHierarchy b = to_simulated(one, sim::Policy::lru);
  REQUIRE(b.levels.size() == 1);
  CHECK(b.levels[0].line == 64);
  REQUIRE(b.notes.size() == 1);
  CHECK(b.notes[0] == "L1: line size 1, assumed 64 bytes");
  CHECK_NOTHROW(sim::Hierarchy(b.levels));
}

TEST_CASE("Levels that hold the whole footprint are counted, not simulated", "[topology]") {
  Topology t;
  t.caches = {cache(1, CacheType::data, 32 << 10, 64, 8), cache(2, CacheType::unified, 1 << 20, 64, 16),
              cache(3, CacheType::unified, 32 << 20, 64, 16, 16)};
  check_plausibility(t);
  const SimulatedHierarchy h = to_simulated(t, sim::Policy::lru, 2 << 20);  // a 2 MB volume
  REQUIRE(h.levels.size() == 2);
  CHECK(h.counted_only == std::vector<std::string>{"L3"});
  const SimulatedHierarchy small = to_simulated(t, sim::Policy::lru, 500 << 10);
  CHECK(small.levels.size() == 1);
  CHECK(small.counted_only == std::vector<std::string>{"L2", "L3"});
  CHECK(small.counted_line == std::vector<uint32_t>{64, 64});
  // Each counted level keeps its own line size, 64 bytes where it is unknown (with a note).
  Topology odd;
  odd.caches = {cache(1, CacheType::data, 32 << 10, 64, 8), cache(2, CacheType::unified, 1 << 20, 128, 16),
                cache(3, CacheType::unified, 32 << 20, 0, 16, 16)};
  check_plausibility(odd);
  const SimulatedHierarchy c = to_simulated(odd, sim::Policy::lru, 500 << 10);
  CHECK(c.counted_only == std::vector<std::string>{"L2", "L3"});
  CHECK(c.counted_line == std::vector<uint32_t>{128, 64});
  CHECK(std::any_of(c.notes.begin(), c.notes.end(), [](const std::string& n) {
    return n.rfind("L3: line size unknown, assumed 64", 0) == 0;
  }));
}

TEST_CASE("Command-line overrides replace levels and are recorded as such", "[topology]") {
  Topology t;
  t.caches = {cache(1, CacheType::data, 48 << 10, 64, 12),
              cache(3, CacheType::unified, uint64_t{508} << 20, 64, 0)};
  check_plausibility(t);
  apply_overrides(t, {sim::parse_level_spec("L3=8M:16:64"), sim::parse_level_spec("L2=512K:8:64")});
  REQUIRE(t.caches.size() == 3);
  CHECK(t.caches[1].level == 2);
  CHECK(t.caches[1].source == "override");
  CHECK(t.caches[2].size == 8u << 20);
  CHECK(t.caches[2].flags.empty());
  CHECK(t.flags.empty());
  CHECK(to_simulated(t, sim::Policy::lru).levels.size() == 3);
  CHECK(to_simulated(t, sim::Policy::lru).notes.empty());
  // A level no larger than the one above is simulated as given, and said to be so.
  apply_overrides(t, {sim::parse_level_spec("L9=1K:1:64")});
  const SimulatedHierarchy small = to_simulated(t, sim::Policy::lru);
  REQUIRE(small.levels.size() == 4);
  CHECK(sim::to_string(small.levels[3]) == "L9=1K:1:64:lru");
  REQUIRE(small.notes.size() == 1);
  CHECK(small.notes[0] ==
        "L9: 1K, no larger than L3 above it (8M); simulated as given, seeing only what L3 misses");
  CHECK_THROWS_AS(apply_overrides(t, {sim::parse_level_spec("LLC=8M:16:64")}), InputError);
}
