#include "raycurve/latency.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <vector>

#include "raycurve/error.hpp"
#include "raycurve/sim/spec.hpp"

using namespace raycurve;

namespace {

ChaseOptions small_chase() {
  ChaseOptions o;
  o.min_loads = 1 << 16;
  o.repetitions = 3;
  return o;
}

}  // namespace

TEST_CASE("A chase's ring is one cycle through every line", "[latency]") {
  for (uint64_t n : {1u, 2u, 3u, 7u, 64u, 1000u, 4097u}) {
    INFO("lines " << n);
    const std::vector<uint32_t> next = chase_cycle(n, 42);
    REQUIRE(next.size() == n);
    std::vector<bool> seen(n, false);
    uint64_t at = 0, steps = 0;
    do {
      REQUIRE(next[at] < n);
      CHECK(!seen[at]);
      seen[at] = true;
      if (n >= 2) CHECK(next[at] != at);  // no line follows itself
      at = next[at];
      ++steps;
    } while (at != 0 && steps <= n);
    CHECK(steps == n);  // back at the start after exactly n loads: every line once
  }
  // The same for a seed everywhere, another order for another seed.
  CHECK(chase_cycle(1000, 7) == chase_cycle(1000, 7));
  CHECK(chase_cycle(1000, 7) != chase_cycle(1000, 8));
  CHECK_THROWS_AS(chase_cycle(0, 1), UsageError);
  CHECK_THROWS_AS(chase_cycle((uint64_t{1} << 32) + 1, 1), UsageError);
}

TEST_CASE("A chase times whole lines and refuses what it cannot chase", "[latency]") {
  const ChaseResult r = chase_latency(64 * 1024 + 40, small_chase());
  CHECK(r.bytes == 64 * 1024);  // rounded down to whole lines
  CHECK(r.loads >= 2 * 1024);
  CHECK(r.ns_per_load > 0);
  CHECK(r.ns_min <= r.ns_per_load);
  CHECK(r.ns_per_load <= r.ns_max);
  CHECK(r.huge_page_bytes == 0);  // under 2 MB: small pages
  // From 2 MB up the buffer is allocated as a volume is, and says how much of it is on 2 MB pages.
  const ChaseResult large = chase_latency(uint64_t{4} << 20, small_chase());
  CHECK(large.huge_page_bytes <= int64_t{4} << 20);
  CHECK(large.huge_page_bytes >= (std::ifstream("/proc/self/smaps") ? 0 : -1));
  ChaseOptions bad = small_chase();
  for (uint32_t line : {0u, 4u, 48u}) {
    bad.line = line;
    CHECK_THROWS_AS(chase_latency(1 << 20, bad), UsageError);
  }
  CHECK_THROWS_AS(chase_latency(100, small_chase()), UsageError);  // one line of 64
}

TEST_CASE("A chase is also taken as independent chains at once until more stop helping", "[latency]") {
  const ChaseResult r = chase_latency(uint64_t{4} << 20, small_chase());
  REQUIRE(!r.overlap.empty());
  // 2, 4, 8 ... chains; each reading but the last gained more than a tenth on the one before (the first
  // on the dependent chase), the last did not or reached the most chains.
  double before = r.ns_per_load;
  for (size_t i = 0; i < r.overlap.size(); ++i) {
    INFO("reading " << i);
    CHECK(r.overlap[i].first == 2 << i);
    CHECK(r.overlap[i].second > 0);
    if (i + 1 < r.overlap.size()) CHECK(r.overlap[i].second <= 0.9 * before);
    before = r.overlap[i].second;
  }
  const double before_last = r.overlap.size() > 1 ? r.overlap.end()[-2].second : r.ns_per_load;
  CHECK((r.overlap.back().first == kMaxChains || r.overlap.back().second > 0.9 * before_last));
  // The floor is the lowest reading, with its chains.
  const auto lowest = std::min_element(r.overlap.begin(), r.overlap.end(),
                                       [](const auto& a, const auto& b) { return a.second < b.second; });
  CHECK(r.overlapped_ns_per_load == lowest->second);
  CHECK(r.overlapped_chains == lowest->first);
  // (Whether independent loads went faster than dependent ones is this machine's timing, not the code's:
  // a reading that another tenant interrupted made the first overlapped one slower here once, 109 against
  // 34 ns. The readings' order and the stopping rule above hold whatever the times.)
  const nlohmann::json j = to_json(r);
  CHECK(j.at("overlapped").at("chains") == r.overlapped_chains);
  CHECK(j["overlapped"].at("by_chains").size() == r.overlap.size());
  // A ring too small for two chains of four lines each: no overlapped reading.
  const ChaseResult tiny = chase_latency(7 * 64, small_chase());
  CHECK(tiny.overlap.empty());
  CHECK(tiny.overlapped_chains == 0);
  CHECK(to_json(tiny).at("overlapped").is_null());
}

TEST_CASE("Overlapped chains each follow their own part of one ring", "[latency]") {
  // A ring of 64 slots, each pointing at the next: k chains started k * 8 apart end `steps` further on.
  std::vector<void*> ring(64);
  for (size_t i = 0; i < ring.size(); ++i) ring[i] = &ring[(i + 1) % ring.size()];
  for (int k : {2, 4, 8}) {
    INFO(k << " chains");
    std::vector<void*> chains(static_cast<size_t>(k));
    for (int c = 0; c < k; ++c) chains[size_t(c)] = &ring[size_t(c * 8)];
    follow_pointers_overlapped(chains.data(), k, 5);
    for (int c = 0; c < k; ++c) CHECK(chains[size_t(c)] == &ring[size_t(c * 8 + 5)]);
  }
  void* one[1] = {&ring[0]};
  CHECK_THROWS_AS(follow_pointers_overlapped(one, 3, 1), UsageError);
  CHECK_THROWS_AS(follow_pointers_overlapped(one, 128, 1), UsageError);
}

TEST_CASE("A paused chase follows the ring as a plain one does and the pause changes nothing", "[latency]") {
  std::vector<void*> ring(64);
  for (size_t i = 0; i < ring.size(); ++i) ring[i] = &ring[(i * 5 + 3) % ring.size()];
  for (uint64_t steps : {0u, 1u, 7u, 100u}) {
    INFO(steps << " pause steps");
    for (uint64_t loads : {0u, 1u, 13u, 64u, 1000u})
      CHECK(follow_pointers_paused(&ring[9], loads, steps) == follow_pointers(&ring[9], loads));
    CHECK(pause_only(0x1234567, 50, steps) == 0x1234567);
  }
}

TEST_CASE("A pause test chases one ring with growing pauses and says what it found", "[latency]") {
  const PauseTest t = pause_test(64 * 1024 + 40, {0, 20, 80}, small_chase());
  CHECK(t.bytes == 64 * 1024);  // rounded down to whole lines
  CHECK(t.lines == 1024);
  CHECK(t.loads >= 2 * t.lines);
  REQUIRE(t.readings.size() == 3);
  CHECK(t.readings[0].requested_ns == 0);
  CHECK(t.readings[0].steps == 0);
  CHECK(t.readings[0].pause_ns == 0);  // no pause is not timed
  CHECK(t.readings[1].requested_ns == 20);
  CHECK(t.readings[2].requested_ns == 80);
  // Four times the pause is more steps and takes longer (each step waits on the one before).
  CHECK(t.readings[1].steps >= 1);
  CHECK(t.readings[2].steps > 2 * t.readings[1].steps);
  CHECK(t.readings[1].pause_ns > 0);
  CHECK(t.readings[2].pause_ns > t.readings[1].pause_ns);
  CHECK(t.readings[0].ns_per_load > 0);
  for (const PausedReading& r : t.readings)
    CHECK(r.lap_ms == Approx(double(t.lines) * (r.ns_per_load + r.pause_ns) * 1e-6));
  // Judged from its own readings, the same way judge() does it alone.
  PauseTest again = t;
  judge(again);
  CHECK(again.verdict == t.verdict);
  CHECK(again.lost_in_time == t.lost_in_time);
  CHECK_FALSE(t.verdict.empty());
  const nlohmann::json j = to_json(t);
  CHECK(j.at("bytes") == t.bytes);
  CHECK(j.at("readings").size() == 3);
  CHECK(j["readings"][2].at("steps") == t.readings[2].steps);
  CHECK(j.at("lost_in_time") == t.lost_in_time);
  CHECK(j.at("verdict") == t.verdict);
  // Pauses that do not start at 0 or do not ascend, or a pause of more than 10 us, are refused; so is a
  // ring chase_latency() refuses.
  for (const std::vector<double>& bad :
       std::vector<std::vector<double>>{{}, {0}, {5, 10}, {0, 0}, {0, 50, 20}, {0, 20000}, {0, std::nan("")}})
    CHECK_THROWS_AS(pause_test(64 * 1024, bad, small_chase()), UsageError);
  // check_pauses() alone, its message after the caller's prefix.
  CHECK_NOTHROW(check_pauses({0, 1, 10000}));
  CHECK_THROWS_WITH(check_pauses({0, 30, 30}, "--pauses: "),
                    "--pauses: a pause test's pauses must ascend and stay within 10 us, not 30 ns after 30");
  CHECK_THROWS_WITH(check_pauses({1, 2}, "--pauses: "),
                    "--pauses: a pause test needs at least two pauses, the first of 0 ns");
  CHECK_THROWS_AS(pause_test(100, {0, 10}, small_chase()), UsageError);
  ChaseOptions odd = small_chase();
  odd.line = 48;
  CHECK_THROWS_AS(pause_test(1 << 20, {0, 10}, odd), UsageError);
}

TEST_CASE("A pause test's verdict on known readings", "[latency]") {
  const auto test = [](std::vector<std::pair<double, double>> pause_and_load) {
    PauseTest t;
    t.bytes = 4 << 20, t.lines = t.bytes / 64, t.loads = 2 * t.lines;
    for (const auto& [pause, load] : pause_and_load) {
      PausedReading r;
      r.requested_ns = r.pause_ns = pause, r.ns_per_load = load;
      t.readings.push_back(r);
    }
    judge(t);
    return t;
  };
  // The development VM's reading: 16.5 ns with no pause, 85 ns after 108 ns pauses.
  const PauseTest lost = test({{0, 16.5}, {25, 30}, {108, 85}});
  CHECK(lost.lost_in_time);
  CHECK(lost.ratio == Approx(85 / 16.5));
  CHECK_THAT(lost.verdict, Catch::StartsWith("lost_in_time: at 4M a load took 16.5 ns with no pause and "
                                             "85.0 ns after 108 ns pauses (5.15x; over 1.25x counts)"));
  // Judged by the longest pause: a middle reading that moved does not decide it.
  const PauseTest held = test({{0, 80}, {50, 120}, {200, 84}});
  CHECK_FALSE(held.lost_in_time);
  CHECK_THAT(held.verdict, Catch::StartsWith("held: at 4M a load took 80.0 ns") &&
                               Catch::Contains("(1.05x; over 1.25x counts)"));
  // At the threshold, a quarter slower, still held; just past it, lost.
  CHECK_FALSE(test({{0, 40}, {100, 50}}).lost_in_time);
  CHECK(test({{0, 40}, {100, 50.5}}).lost_in_time);
  // An L1 load, 1.1 ns, reading 2.3 ns after 408 ns pauses: twice as slow, but 1.2 ns is within a
  // hundredth of the pause, the error of timing it alone: held. 5 ns more would not be.
  const PauseTest fast = test({{0, 1.1}, {408, 2.3}});
  CHECK_FALSE(fast.lost_in_time);
  CHECK(fast.ratio == Approx(2.3 / 1.1));
  CHECK_THAT(fast.verdict, Catch::StartsWith("held: at 4M a load took 1.1 ns with no pause and 2.3 ns after "
                                             "408 ns pauses (2.09x, but the 1.2 ns it rose is within"));
  CHECK(test({{0, 1.1}, {408, 6.2}}).lost_in_time);
  // A reading that is not positive (the pause's own time not steady) is not judged.
  const PauseTest noisy = test({{0, 20}, {200, -3}});
  CHECK_FALSE(noisy.lost_in_time);
  CHECK(noisy.ratio == 0);
  CHECK_THAT(noisy.verdict, Catch::StartsWith("not judged: at 4M"));
  CHECK_THAT(test({{0, 20}}).verdict, Catch::StartsWith("not judged: fewer than two readings"));
}

TEST_CASE("Chase sizes: inside each level, then past the last at the data's size", "[latency]") {
  const std::vector<sim::LevelSpec> two = {sim::parse_level_spec("L1=48K:12:64"),
                                           sim::parse_level_spec("L2=1M:8:64")};
  // Half of L1; the geometric mean of 48K and 1M (227023) in whole pages; the 8 MB of data, above 4x
  // the L2.
  CHECK(chase_sizes(two, 8 << 20) == std::vector<uint64_t>{24576, 220 * 1024, 8 << 20});
  // Small data: still 4x the last level, so that the chase is past it.
  CHECK(chase_sizes(two, 1000).back() == 4 << 20);
  // Huge data: capped.
  CHECK(chase_sizes(two, uint64_t{1} << 40).back() == kMaxBeyondBytes);
  CHECK(chase_sizes({two[0]}, 0) == std::vector<uint64_t>{24576, 192 * 1024});
  CHECK_THROWS_AS(chase_sizes({}, 0), UsageError);
}

TEST_CASE("Miss costs of a hierarchy, measured here, and read back from a report", "[latency]") {
  const std::vector<sim::LevelSpec> levels = {sim::parse_level_spec("L1=32K:8:64"),
                                              sim::parse_level_spec("L2=512K:8:64")};
  const MissCosts m = measure_miss_costs(levels, 16 << 20, small_chase());
  REQUIRE(m.levels.size() == 2);
  CHECK(m.reason.empty());
  CHECK(m.line == 64);
  CHECK(m.levels[0].level == "L1");
  CHECK(m.levels[0].resident.bytes == 16 * 1024);
  CHECK(m.levels[1].resident.bytes == 131072);
  CHECK(m.beyond.bytes == 16 << 20);
  // Each cost is the next chase's latency less the level's own, flagged where not positive.
  CHECK(m.levels[0].ns_per_miss ==
        Approx(m.levels[1].resident.ns_per_load - m.levels[0].resident.ns_per_load));
  CHECK(m.levels[1].ns_per_miss == Approx(m.beyond.ns_per_load - m.levels[1].resident.ns_per_load));
  // The same from the overlapped floors.
  CHECK(m.levels[0].overlapped_ns_per_miss ==
        Approx(m.levels[1].resident.overlapped_ns_per_load - m.levels[0].resident.overlapped_ns_per_load));
  CHECK(m.levels[1].overlapped_ns_per_miss ==
        Approx(m.beyond.overlapped_ns_per_load - m.levels[1].resident.overlapped_ns_per_load));
  for (const LevelMissCost& l : m.levels)
    CHECK(std::count_if(l.flags.begin(), l.flags.end(), [](const std::string& f) {
            return f.starts_with("not_positive");
          }) == !(l.ns_per_miss > 0));
  CHECK(m.usable() == (m.levels[0].ns_per_miss > 0 && m.levels[1].ns_per_miss > 0));
  // 16 MB of random lines is slower to chase than 16K on any machine: the costs add up to that.
  CHECK(m.beyond.ns_per_load > m.levels[0].resident.ns_per_load);
  const nlohmann::json j = to_json(m);
  CHECK(j.at("usable") == m.usable());
  CHECK(j.at("levels").size() == 2);
  CHECK(j.at("beyond").at("bytes") == 16 << 20);
  const auto back = miss_costs_ns(j);
  if (m.usable()) {
    REQUIRE(back.size() == 2);
    CHECK(back[0].first == "L1");
    CHECK(back[0].second == Approx(m.levels[0].ns_per_miss));
    CHECK(back[1].second == Approx(m.levels[1].ns_per_miss));
  } else {
    CHECK(back.empty());
  }
  const auto floors = miss_costs_ns(j, "overlapped_ns_per_miss");
  if (m.levels[0].overlapped_ns_per_miss > 0 && m.levels[1].overlapped_ns_per_miss > 0) {
    REQUIRE(floors.size() == 2);
    CHECK(floors[1].second == Approx(m.levels[1].overlapped_ns_per_miss));
  } else {
    CHECK(floors.empty());
  }
  // Past the last level at each data size given: 1 MB and 3 MB chase at 2M (4x L2), 16 MB shares the
  // largest chase.
  const MissCosts d = measure_miss_costs(
      levels, {uint64_t{16} << 20, uint64_t{1} << 20, uint64_t{3} << 20, uint64_t{1} << 20}, small_chase());
  REQUIRE(d.by_data.size() == 3);
  CHECK(d.by_data[0].data_bytes == uint64_t{1} << 20);
  CHECK(d.by_data[0].past.bytes == uint64_t{2} << 20);
  CHECK(d.by_data[1].past.bytes == uint64_t{3} << 20);
  CHECK(d.by_data[2].past.bytes == d.beyond.bytes);
  CHECK(d.by_data[2].ns_per_miss == Approx(d.levels[1].ns_per_miss));
  for (const DataMissCost& x : d.by_data) {
    CHECK(x.ns_per_miss == Approx(x.past.ns_per_load - d.levels[1].resident.ns_per_load));
    CHECK(x.overlapped_ns_per_miss ==
          Approx(x.past.overlapped_ns_per_load - d.levels[1].resident.overlapped_ns_per_load));
  }
  const nlohmann::json dj = to_json(d);
  REQUIRE(dj.at("last_level_by_data").size() == 3);
  const auto by = last_level_costs_by_data(dj);
  if (std::all_of(d.by_data.begin(), d.by_data.end(),
                  [](const DataMissCost& x) { return x.ns_per_miss > 0; })) {
    REQUIRE(by.size() == 3);
    CHECK(by.at(uint64_t{3} << 20) == Approx(d.by_data[1].ns_per_miss));
  } else {
    CHECK(by.empty());
  }
  CHECK(last_level_costs_by_data(nlohmann::json::object()).empty());
  CHECK(last_level_costs_by_data({{"last_level_by_data", {{{"data_bytes", -4}, {"ns_per_miss", 3.0}}}}})
            .empty());
}

TEST_CASE("A level whose own chase took about a memory access is flagged as not holding it", "[latency]") {
  const auto chase = [](uint64_t bytes, double ns) {
    ChaseResult c;
    c.bytes = bytes, c.ns_per_load = ns;
    return c;
  };
  // The Zen 4 host's readings: L3 held its chase in one run (29 ns) and not in the next (111 ns), 178 ns
  // past it.
  const auto levels = [&](double l3) {
    std::vector<LevelMissCost> l = {{"L1", chase(16 << 10, 1.3), 5.0 - 1.3, 0, {"stale"}},
                                    {"L2", chase(180 << 10, 5.0), l3 - 5.0, 0, {}},
                                    {"L3", chase(5792 << 10, l3), 178.0 - l3, 0, {}}};
    flag_level_costs(l, chase(128 << 20, 178.0));
    return l;
  };
  const auto held = levels(28.8);
  for (const LevelMissCost& l : held) CHECK(l.flags.empty());  // replaced: the stale flag is gone
  const auto lost = levels(111.0);
  CHECK(lost[0].flags.empty());
  CHECK(lost[1].flags.empty());
  REQUIRE(lost[2].flags.size() == 1);
  CHECK(
      lost[2].flags[0] ==
      "not_held: the 5792K chase that L3 should hold took 111.0 ns a load, 62% of the 178.0 ns past the last "
      "level (50% or more counts): L3 did not hold it in this run (a cache shared with other tenants, or "
      "smaller than reported), "
      "so "
      "L2's miss is priced near a memory access and L3's near nothing");
  // At the fraction exactly, flagged; just under, not.
  CHECK(levels(89.0)[2].flags.size() == 1);
  CHECK(levels(88.9)[2].flags.empty());
  // The top level not holding its chase; a level whose next chase was no faster: not_positive.
  std::vector<LevelMissCost> top = {{"L1", chase(16 << 10, 100.0), 50.0 - 100.0, 0, {}}};
  flag_level_costs(top, chase(4 << 20, 150.0));
  REQUIRE(top[0].flags.size() == 2);
  CHECK(top[0].flags[0] == "not_positive: the chase past L1 was no slower than the one it holds");
  CHECK(top[0].flags[1].starts_with("not_held: the 16K chase that L1 should hold took 100.0 ns a load, 67%"));
  CHECK(top[0].flags[1].ends_with("so L1's miss is priced near nothing"));
  // No chase past the last level (not taken): nothing to hold it against.
  flag_level_costs(top, ChaseResult{});
  CHECK(top[0].flags.size() == 1);
}

TEST_CASE("Miss costs skipped without chasing give the reason and the line the chases would take",
          "[latency]") {
  const MissCosts m =
      skipped_miss_costs({sim::parse_level_spec("L1=32K:8:128"), sim::parse_level_spec("L2=1M:8:64")});
  CHECK(m.reason == "skipped by --no-chases");
  CHECK(m.line == 128);
  CHECK(m.levels.empty());
  CHECK_FALSE(m.usable());
  CHECK(skipped_miss_costs({}).line == 64);
  const nlohmann::json j = to_json(m);
  CHECK(j.at("reason") == "skipped by --no-chases");
  CHECK(j.at("beyond").is_null());
  CHECK(miss_costs_ns(j).empty());
}

TEST_CASE("Miss costs: a hierarchy too large to chase says why, bad report fields read as none",
          "[latency]") {
  sim::LevelSpec huge = sim::parse_level_spec("L1=32K:8:64");
  huge.size = uint64_t{1} << 50;  // 4x of it could never be allocated
  const MissCosts m = measure_miss_costs({huge}, 0, small_chase());
  CHECK(m.levels.empty());
  CHECK(!m.usable());
  CHECK_THAT(m.reason, Catch::Contains("a chase may take"));
  const nlohmann::json j = to_json(m);
  CHECK(j.at("beyond").is_null());
  CHECK(j.at("reason") == m.reason);
  CHECK(miss_costs_ns(j).empty());
  CHECK(measure_miss_costs({}, 0).reason == "no simulated cache level");
  // A level of a gigabyte: past it would be 4G, over the limit of one chase, refused before any is built.
  const MissCosts big = measure_miss_costs(
      {sim::parse_level_spec("L1=16K:4:64"), sim::parse_level_spec("L2=1G:16:64")}, 0, small_chase());
  CHECK(big.levels.empty());
  CHECK(!big.usable());
  CHECK_THAT(big.reason, Catch::Contains("a chase past L2 (1G) would take 4G"));
  // Just under the limit (256M, chased past at 1G) it still measures.
  CHECK(chase_sizes({sim::parse_level_spec("L1=256M:16:64")}, 0).back() == kMaxChaseBytes);

  const nlohmann::json good = {
      {"levels", {{{"level", "L1"}, {"ns_per_miss", 3.0}}, {{"level", "L2"}, {"ns_per_miss", 12.0}}}}};
  CHECK(miss_costs_ns(good).size() == 2);
  for (const nlohmann::json& bad :
       {nlohmann::json(nullptr), nlohmann::json("L1"), nlohmann::json::object(),
        nlohmann::json{{"levels", nlohmann::json::array()}}, nlohmann::json{{"levels", {{{"level", "L1"}}}}},
        nlohmann::json{{"levels", {{{"level", "L1"}, {"ns_per_miss", "3"}}}}},
        nlohmann::json{{"levels", {{{"level", 1}, {"ns_per_miss", 3.0}}}}},
        nlohmann::json{{"levels", {{{"level", "L1"}, {"ns_per_miss", 0.0}}}}},
        nlohmann::json{
            {"levels",
             {{{"level", "L1"}, {"ns_per_miss", -2.0}}, {{"level", "L2"}, {"ns_per_miss", 5.0}}}}}}) {
    INFO(bad.dump());
    CHECK(miss_costs_ns(bad).empty());
  }
}

TEST_CASE("Memory drift is flagged when one chain or the floor moved between before and after", "[latency]") {
  const auto chase = [](uint64_t bytes, double ns, double floor) {
    ChaseResult c;
    c.bytes = bytes, c.loads = 1 << 20, c.ns_per_load = c.ns_min = c.ns_max = ns;
    if (floor > 0) c.overlap = {{64, floor}}, c.overlapped_ns_per_load = floor, c.overlapped_chains = 64;
    return c;
  };
  const uint64_t m4 = 4 << 20, m5 = 5376 << 10, m8 = 8 << 20, m16 = 16 << 20, m32 = 32 << 20;
  nlohmann::json costs = {{"last_level_by_data",
                           {{{"data_bytes", m4}, {"chase", to_json(chase(m4, 17.2, 0.99))}},
                            {{"data_bytes", m5}, {"chase", to_json(chase(m5, 18.8, 0.99))}},
                            {{"data_bytes", m8}, {"chase", to_json(chase(m8, 20.0, 1.0))}},
                            {{"data_bytes", m16}, {"chase", to_json(chase(m16, 20.0, 0))}},
                            {{"data_bytes", m32}, {"chase", to_json(chase(m32, 90.0, 5.0))}}}}};
  const std::map<uint64_t, ChaseResult> before = {
      {m4, chase(m4, 16.8, 0.95)},  // both held
      {m5, chase(m5, 74.0, 1.02)},  // one chain moved, the floor held
      {m8, chase(m8, 20.5, 2.0)},   // the floor moved, one chain held
      {m16, chase(m16, 40.0, 0)}};  // no floors (as from an older build): one chain only
  costs["last_level_by_data"][3]["chase"].erase("overlapped");  // an older build wrote no such field
  mark_memory_drift(costs, before);
  const auto& flags = costs.at("flags");
  REQUIRE(flags.size() == 3);
  CHECK_THAT(flags[0].get<std::string>(),
             Catch::StartsWith("memory_changed: past the last level at 5376K one chain took 74.0 ns") &&
                 Catch::Contains("18.8 ns after the run's (-75%);") &&
                 Catch::Contains("the floor of independent chains 1.02 and 0.99 ns (-3%) (held)"));
  CHECK_THAT(flags[1].get<std::string>(),
             Catch::Contains("at 8M one chain took 20.5 ns") &&
                 Catch::Contains("after the run's (-2%) (held);") &&
                 Catch::EndsWith("floor of independent chains 2.00 and 1.00 ns (-50%); a change of more than "
                                 "25% counts"));
  CHECK_THAT(flags[2].get<std::string>(), Catch::Contains("at 16M one chain took 40.0 ns") &&
                                              !Catch::Contains("floor") &&
                                              Catch::EndsWith("; a change of more than 25% counts"));
  // Each entry chased before gains that chase; one that was not (32M) is left as it was.
  for (size_t i = 0; i < 4; ++i)
    CHECK(costs["last_level_by_data"][i].at("before").at("bytes") ==
          costs["last_level_by_data"][i]["chase"]["bytes"]);
  CHECK_FALSE(costs["last_level_by_data"][4].contains("before"));
  // A chase without a floor is read, not given one.
  CHECK_FALSE(costs["last_level_by_data"][3]["chase"].contains("overlapped"));
  CHECK(costs["last_level_by_data"][0]["before"]["overlapped"]["ns_per_load"] == 0.95);
  // Without volume sizes there is nothing to mark, and the flags are an empty list.
  nlohmann::json none = nlohmann::json::object();
  mark_memory_drift(none, before);
  CHECK(none.at("flags").empty());
}
