#include "raycurve/selfcheck.hpp"

#include <catch2/catch.hpp>

#include <set>

#include "raycurve/sim/error.hpp"
#include "raycurve/topology.hpp"

using namespace raycurve;

namespace {

const KnownAnswerKernel& kernel(const std::vector<KnownAnswerKernel>& ks, const std::string& name) {
  for (const KnownAnswerKernel& k : ks)
    if (k.name == name) return k;
  FAIL("no kernel " << name);
  return ks.front();
}

}  // namespace

TEST_CASE("The known-answer kernels have the shapes their answers rely on", "[selfcheck]") {
  const sim::LevelSpec l1 = sim::parse_level_spec("L1=48K:12:64");  // 64 sets
  const auto ks = known_answer_kernels(l1);
  REQUIRE(ks.size() == 3);
  const KnownAnswerKernel& stream = kernel(ks, "stream");
  CHECK(stream.ring.size() == 4 * 768);
  for (size_t i = 0; i < stream.ring.size(); ++i) CHECK(stream.ring[i] == i * 64);
  for (const char* name : {"set_thrash", "set_fit"}) {
    INFO(name);
    const KnownAnswerKernel& k = kernel(ks, name);
    CHECK(k.ring.size() == (std::string(name) == "set_thrash" ? 24u : 6u));
    std::set<uint64_t> distinct, sets;
    for (uint64_t off : k.ring) {
      distinct.insert(off);
      sets.insert((off / 64) % 64);
      CHECK(off + 8 <= k.buffer_bytes);
    }
    CHECK(distinct.size() == k.ring.size());  // a ring: each line once
    CHECK(sets.size() == 1);                  // all in one set
  }
  // Shuffled: the thrashing ring is not in address order, so a stride prefetcher cannot follow it.
  const auto& thrash = kernel(ks, "set_thrash").ring;
  CHECK_FALSE(std::is_sorted(thrash.begin(), thrash.end()));
  CHECK_THROWS_AS(known_answer_kernels(sim::parse_level_spec("L1=32K:1:64")), sim::SpecError);
}

TEST_CASE("The simulator's predictions are the known answers", "[selfcheck]") {
  for (const char* spec : {"L1=48K:12:64", "L1=32K:8:64", "L1=64K:4:64", "L1=40K:10:64"}) {
    INFO(spec);
    const sim::LevelSpec l1 = sim::parse_level_spec(spec);
    const auto ks = known_answer_kernels(l1);
    for (uint64_t base : {uint64_t{0}, uint64_t{1} << 32}) {
      CHECK(predicted_misses(kernel(ks, "stream"), l1, base) == kernel(ks, "stream").loads());
      CHECK(predicted_misses(kernel(ks, "set_thrash"), l1, base) == kernel(ks, "set_thrash").loads());
      CHECK(predicted_misses(kernel(ks, "set_fit"), l1, base) == 0);
    }
  }
}

TEST_CASE("Tolerance is relative to the loads, on both sides", "[selfcheck]") {
  CHECK(within_tolerance(100, 100, 100, 0.0));
  CHECK(within_tolerance(80, 100, 100, 0.2));
  CHECK(within_tolerance(120, 100, 100, 0.2));
  CHECK_FALSE(within_tolerance(79, 100, 100, 0.2));
  CHECK_FALSE(within_tolerance(121, 100, 100, 0.2));
  CHECK(within_tolerance(5, 0, 100, 0.05));
  CHECK_FALSE(within_tolerance(6, 0, 100, 0.05));
}

TEST_CASE("The self-check says why it did not run where there are no hardware counters", "[selfcheck]") {
  const sim::LevelSpec l1 = sim::parse_level_spec("L1=48K:12:64");
  const CounterSupport s = counter_support();
  const SelfCheck c = run_self_check(l1, s);
  const auto j = to_json(c);
  CHECK(j.at("l1") == "L1=48K:12:64:lru");
  if (!s.reason.empty()) {
    CHECK_FALSE(c.ran);
    CHECK_FALSE(c.passed());
    CHECK_THAT(c.reason, Catch::Contains(s.reason));
    CHECK(j.at("ran") == false);
    CHECK(j.at("cases").empty());
  } else {
    CHECK(c.ran);
    CHECK(c.cases.size() == 3);
  }
}

TEST_CASE("The kernels run and are measured through the counter path (software events)", "[selfcheck]") {
  // task-clock stands in for the L1 events: the chases, the group, the empty region and the verdicts
  // all run for real; only what is counted differs.
  const sim::LevelSpec l1 = sim::parse_level_spec("L1=48K:12:64");
  const SelfCheck c = run_self_check(l1, EventList{{"l1d_fills", "task-clock"}});
  REQUIRE(c.ran);
  REQUIRE(c.cases.size() == 3);
  for (const SelfCheckCase& k : c.cases) {
    INFO(k.name);
    CHECK(k.key == "l1d_fills");  // the chases fall back to fills when no demand-miss event is given
    CHECK_THAT(k.event, Catch::Contains("TASK_CLOCK"));
    REQUIRE(k.measured.has_value());
    CHECK(*k.measured > 0);  // nanoseconds of chasing
    CHECK(k.pass == within_tolerance(*k.measured, k.predicted, k.loads, k.name == "set_fit" ? 0.05 : 0.2));
  }
  const auto j = to_json(c);
  CHECK(j.at("cases").size() == 3);
  CHECK(j.at("cases")[0].at("predicted_misses") == 2 * 4 * 768);
  // An event list without any L1 key: each case says what it lacked.
  const SelfCheck none = run_self_check(l1, EventList{{"cycles", "task-clock"}});
  REQUIRE(none.cases.size() == 3);
  for (const SelfCheckCase& k : none.cases) {
    CHECK_FALSE(k.measured.has_value());
    CHECK_THAT(k.reason, Catch::Contains("no event for"));
  }
  CHECK_FALSE(none.passed());
}

TEST_CASE("Without a level to model, the self-check says so", "[selfcheck]") {
  const SelfCheck c = run_self_check(std::vector<sim::LevelSpec>{}, counter_support());
  CHECK_FALSE(c.ran);
  CHECK(c.reason == "not run: no L1 to model");
}
