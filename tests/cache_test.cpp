#include "raycurve/sim/cache.hpp"

#include <catch2/catch.hpp>

#include <malloc.h>

#include <memory>
#include <set>

using namespace raycurve::sim;

TEST_CASE("A cache level fills, hits, evicts and reports dirty victims", "[cache]") {
  CacheLevel c(parse_level_spec("c=256:2:64"));  // 2 sets of 2 ways
  CHECK(c.sets() == 2);
  CHECK_FALSE(c.lookup(0, false));
  CHECK_FALSE(c.fill(0, true).valid);
  CHECK(c.lookup(0, false));
  CHECK_FALSE(c.fill(2, false).valid);  // same set (even lines)
  CHECK(c.lookup(2, false));
  const auto v = c.fill(4, false);  // evicts the least recently used: line 0, dirty
  CHECK(v.valid);
  CHECK(v.line == 0);
  CHECK(v.dirty);
  CHECK_FALSE(c.contains(0));
  CHECK(c.contains(4));
  bool dirty = true;
  CHECK(c.remove(2, &dirty));
  CHECK_FALSE(dirty);
  CHECK_FALSE(c.remove(2, &dirty));
  CHECK(c.mark_dirty(4));
  CHECK_FALSE(c.mark_dirty(6));
  c.clear();
  CHECK_FALSE(c.contains(4));
}

TEST_CASE("Set index is the line modulo a set count that need not be a power of two", "[cache]") {
  CacheLevel c(parse_level_spec("c=3K:1:64"));  // 48 sets, direct mapped
  CHECK(c.sets() == 48);
  c.fill(5, false);
  CHECK(c.fill(5 + 48, false).line == 5);    // same set
  CHECK_FALSE(c.fill(5 + 32, false).valid);  // a mask would have put 37 in set 5; modulo does not
}

TEST_CASE("Tree PLRU with 12 ways only ever picks real ways and behaves like a pseudo-LRU", "[cache]") {
  CacheLevel c(parse_level_spec("c=768:12:64:plru"));  // one set of 12 ways (tree over 16 leaves)
  for (uint64_t l = 0; l < 12; ++l) c.fill(l, false);
  std::set<uint64_t> victims;
  for (uint64_t l = 12; l < 400; ++l) {
    const auto v = c.fill(l, false);
    REQUIRE(v.valid);
    victims.insert(v.line);
    CHECK(c.contains(l));
  }
  // The most recently filled line is never the next victim.
  for (uint64_t l = 400; l < 450; ++l) CHECK(c.fill(l, false).line != l - 1);
  CHECK(victims.size() > 12);
}

TEST_CASE("Random replacement is reproducible for a seed and differs across seeds", "[cache]") {
  auto run = [](uint64_t seed) {
    CacheLevel c(parse_level_spec("c=512:8:64:random"), seed);
    std::vector<uint64_t> v;
    for (uint64_t l = 0; l < 200; ++l) {
      const auto x = c.fill(l, false);
      if (x.valid) v.push_back(x.line);
    }
    return v;
  };
  CHECK(run(7) == run(7));
  CHECK(run(7) != run(8));
}

TEST_CASE("FIFO ignores hits, LRU does not", "[cache]") {
  for (Policy p : {Policy::lru, Policy::fifo}) {
    LevelSpec s = parse_level_spec("c=128:2:64");
    s.policy = p;
    CacheLevel c(s);
    c.fill(0, false);
    c.fill(1, false);
    c.lookup(0, false);
    CHECK(c.fill(2, false).line == (p == Policy::lru ? 1u : 0u));
  }
}

TEST_CASE("Ordered sets carry dirty bits through hits, removals and fills", "[cache]") {
  // One set of 4 ways, hand-followed. Fills 0 (dirty) 1 2 3 (dirty); a write hit on 1; 3 removed (dirty);
  // then fills 4..8 and their victims. LRU: [1 3 2 0] after the hit, [1 2 0 -] after the removal, so 4
  // takes the empty entry and 5, 6, 7, 8 evict 0 (dirty), 2, 1 (dirty), 4. FIFO: the hit moves nothing,
  // [2 1 0 -] after the removal, and 5, 6, 7, 8 evict 0 (dirty), 1 (dirty), 2, 4.
  struct Expect {
    uint64_t line;
    bool dirty;
  };
  for (Policy p : {Policy::lru, Policy::fifo}) {
    LevelSpec s = parse_level_spec("c=256:4:64");
    s.policy = p;
    CacheLevel c(s);
    INFO(policy_name(p));
    CHECK_FALSE(c.fill(0, true).valid);
    CHECK_FALSE(c.fill(1, false).valid);
    CHECK_FALSE(c.fill(2, false).valid);
    CHECK_FALSE(c.fill(3, true).valid);
    CHECK(c.lookup(1, true));
    bool dirty = false;
    CHECK(c.remove(3, &dirty));
    CHECK(dirty);
    CHECK_FALSE(c.fill(4, false).valid);
    const std::vector<Expect> lru = {{0, true}, {2, false}, {1, true}, {4, false}};
    const std::vector<Expect> fifo = {{0, true}, {1, true}, {2, false}, {4, false}};
    const std::vector<Expect>& want = p == Policy::lru ? lru : fifo;
    for (uint64_t l = 5; l <= 8; ++l) {
      const auto v = c.fill(l, false);
      REQUIRE(v.valid);
      CHECK(v.line == want[l - 5].line);
      CHECK(v.dirty == want[l - 5].dirty);
    }
    CHECK(c.mark_dirty(6));
    CHECK(c.lookup(8, false));  // lru: 8 first; fifo: unchanged
    // Filling 9..12 evicts 5, 6 (dirty), 7, 8 in both: 6 was never touched again after it was marked.
    const std::vector<Expect> last = {{5, false}, {6, true}, {7, false}, {8, false}};
    for (uint64_t l = 9; l <= 12; ++l) {
      const auto v = c.fill(l, false);
      CHECK(v.line == last[l - 9].line);
      CHECK(v.dirty == last[l - 9].dirty);
    }
  }
}

TEST_CASE("state_bytes says what a level allocates, for every policy and way layout", "[cache]") {
  // glibc's count of bytes in use (a sanitizer's allocator leaves it at zero: nothing to compare then).
  const auto in_use = [] { return uint64_t(mallinfo2().uordblks) + uint64_t(mallinfo2().hblkhd); };
  for (const char* spec : {"c=4M:4:64:lru", "c=3M:12:64:plru", "c=4M:16:64:fifo", "c=4M:32:64:lru",
                           "c=4M:32:64:fifo", "c=4M:8:64:random", "c=6M:96:64:plru", "c=3M:1:16:lru"}) {
    const LevelSpec s = parse_level_spec(spec);
    const uint64_t before = in_use();
    const auto level = std::make_unique<CacheLevel>(s);
    const uint64_t used = in_use() - before;
    if (used == 0) {
      WARN("no allocation statistics under this allocator: " << spec << " not compared");
      continue;
    }
    INFO(spec << ": state_bytes " << CacheLevel::state_bytes(s) << ", allocated " << used);
    // The state is at least 64 KB here: within 2% of what was allocated, allocator overhead included.
    CHECK(double(CacheLevel::state_bytes(s)) >= 0.98 * double(used));
    CHECK(double(CacheLevel::state_bytes(s)) <= 1.02 * double(used));
  }
}
