#include "raycurve/counters.hpp"

#include <catch2/catch.hpp>

#include <sched.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <vector>

using namespace raycurve;

namespace {

const CounterValue& find(const std::vector<CounterValue>& v, const std::string& key) {
  for (const CounterValue& c : v)
    if (c.key == key) return c;
  FAIL("no " << key);
  return v.front();
}

// Work the counters can see: new pages touched (page faults) and time spent (task clock).
uint64_t work(size_t pages) {
  std::vector<char> mem(pages * 4096);
  for (size_t i = 0; i < mem.size(); i += 4096) mem[i] = char(i);
  uint64_t acc = 0;
  for (int r = 0; r < 20; ++r)
    for (size_t i = 0; i < mem.size(); i += 64) acc += uint64_t(mem[i]) * (i + 1);
  return acc;
}

}  // namespace

TEST_CASE("Software events count real work through the perf_event group path", "[counters]") {
  CounterGroup g(software_events());
  REQUIRE(g.ok());
  g.start();
  const uint64_t sink = work(256);
  g.stop();
  CHECK(sink != 1);
  const auto v = g.read();
  REQUIRE(v.size() == 4);
  const CounterValue& clock = find(v, "task-clock");
  CHECK(clock.value > 100000);  // nanoseconds
  CHECK(clock.event.find("PERF_COUNT_SW_TASK_CLOCK") != std::string::npos);
  CHECK(find(v, "page-faults").value >= 128);
  for (const CounterValue& c : v) {
    INFO(c.key);
    CHECK(c.time_enabled > 0);
    CHECK(c.time_running == c.time_enabled);
    CHECK(c.flags.empty());
  }
  // start() resets: a second, shorter measurement reads less task clock than the first.
  g.start();
  g.stop();
  CHECK(find(g.read(), "task-clock").value < clock.value);
}

TEST_CASE("Counter failures say why, distinctly", "[counters]") {
  const CounterGroup unknown(EventList{{"x", "NO_SUCH_EVENT_ANYWHERE"}});
  CHECK_FALSE(unknown.ok());
  CHECK_THAT(unknown.reason(), Catch::Contains("unknown to libpfm"));
  const CounterGroup big(software_events(), 2);
  CHECK_FALSE(big.ok());
  CHECK_THAT(big.reason(), Catch::Contains("group too large"));
  CHECK_THAT(explain_open_error(ENOENT, "e"), Catch::Contains("no PMU"));
  CHECK_THAT(explain_open_error(EOPNOTSUPP, "e"), Catch::Contains("no PMU"));
  CHECK_THAT(explain_open_error(EACCES, "e"), Catch::Contains("perf_event_paranoid"));
  CHECK_THAT(explain_open_error(EPERM, "e"), Catch::Contains("not permitted"));
  CHECK_THAT(explain_open_error(ENOSYS, "e"), Catch::Contains("not available"));
}

TEST_CASE("Hardware counters either count or say why not", "[counters]") {
  const CounterSupport s = counter_support();
  CHECK_FALSE(s.libpfm_version.empty());
  CHECK_FALSE(s.hardware.empty());
  const auto j = to_json(s);
  CHECK(j.at("available") == s.reason.empty());
  if (!s.reason.empty()) {
    // On machines without a PMU (this project's VMs) the reason is the kernel's, in words.
    const bool known = s.reason.find("no PMU") != std::string::npos ||
                       s.reason.find("not permitted") != std::string::npos ||
                       s.reason.find("unknown to libpfm") != std::string::npos ||
                       s.reason.find("no core PMU") != std::string::npos ||
                       s.reason.find("not available") != std::string::npos;
    INFO(s.reason);
    CHECK(known);
    return;
  }
  EventList events;
  for (const EventChoice& e : s.hardware)
    if (!e.encoded.empty() && (e.key == "instructions" || e.key == "cycles"))
      events.push_back({e.key, e.request});
  CounterGroup g(events, size_t(s.pmu ? s.pmu->counters : 0));
  REQUIRE(g.ok());
  g.start();
  work(64);
  g.stop();
  for (const CounterValue& v : g.read()) CHECK(v.value > 0);
}

TEST_CASE("Every event table names real events (checked by cli_test with each PMU forced)", "[counters]") {
  for (const EventTableInfo& t : event_tables()) {
    CHECK_FALSE(t.events.empty());
    for (const auto& [key, candidates] : t.events) CHECK_FALSE(candidates.empty());
  }
  CHECK(event_tables().back().family == "generic");
}

TEST_CASE("Protocol facts are read from the system, pinning is recorded", "[counters]") {
  cpu_set_t old;
  REQUIRE(sched_getaffinity(0, sizeof old, &old) == 0);
  const int cpu = pin_to_current_cpu();
  CHECK(cpu >= 0);
  const ProtocolFacts p = protocol_facts();
  CHECK(p.pinned_cpu == cpu);
  CHECK(p.kernel.rfind("Linux", 0) == 0);
  CHECK_FALSE(p.transparent_hugepages.empty());
  CHECK(to_json(p).contains("perf_event_paranoid"));
  // Address randomization as the personality and the system say; this test runs it randomized or not.
  CHECK(p.address_randomization.starts_with("off for this process") == !addresses_randomized());
  CHECK_FALSE(p.address_randomization.empty());
  CHECK(to_json(p).at("address_randomization") == p.address_randomization);
  sched_setaffinity(0, sizeof old, &old);
}

TEST_CASE("The allocation-free read gives what read() gives, in the order of the events", "[counters]") {
  CounterGroup g(software_events());
  REQUIRE(g.ok());
  REQUIRE(g.size() == 4);
  g.start();
  CHECK(work(64) != 1);
  g.stop();
  std::vector<uint64_t> raw(g.size(), 0);
  uint64_t enabled = 0, running = 0;
  REQUIRE(g.read_raw(raw.data(), enabled, running));
  const auto v = g.read();  // stopped: nothing changes between the two reads
  for (size_t i = 0; i < v.size(); ++i) {
    INFO(v[i].key);
    CHECK(raw[i] == v[i].value);
  }
  CHECK(enabled == v[0].time_enabled);
  CHECK(running == v[0].time_running);
  // Software events are not on a hardware counter: no user-space read, and read_user says so.
  CHECK_FALSE(g.user_readable());
  CHECK_FALSE(g.read_user(raw.data()));
  // A group that failed to open reads nothing.
  const CounterGroup bad(EventList{{"x", "NO_SUCH_EVENT_ANYWHERE"}});
  CHECK_FALSE(bad.read_raw(raw.data(), enabled, running));
}

TEST_CASE("An empty region's counts are measured and subtracted, never below zero", "[counters]") {
  CounterGroup g(software_events());
  REQUIRE(g.ok());
  const auto empty = g.measure_empty(5);
  REQUIRE(empty.size() == 4);
  const uint64_t empty_clock = find(empty, "task-clock").value;
  g.start();
  CHECK(work(256) != 1);
  g.stop();
  const auto raw = g.read();
  const uint64_t raw_clock = find(raw, "task-clock").value;
  CHECK(empty_clock < raw_clock);  // starting and stopping costs less than real work
  const auto net = subtract_empty(raw, empty);
  CHECK(find(net, "task-clock").value == raw_clock - empty_clock);
  CHECK(find(net, "task-clock").empty_region == empty_clock);
  CHECK(find(net, "task-clock").flags.empty());
  CHECK(to_json(find(net, "task-clock")).at("empty_region") == empty_clock);

  // Hand-made counts: a value below the empty region's becomes 0 and is flagged; keys match by name.
  const std::vector<CounterValue> m{CounterValue{"a", "ev-a", 3, 1, 1, 0, {}, false},
                                    CounterValue{"b", "ev-b", 10, 1, 1, 0, {}, false}},
      e{CounterValue{"a", "ev-a", 5, 1, 1, 0, {}, false}};
  const auto r = subtract_empty(m, e);
  CHECK(r[0].value == 0);
  CHECK(r[0].flags == std::vector<std::string>{"below_empty_region"});
  CHECK(r[1].value == 10);
  CHECK(r[1].empty_region == 0);
}

TEST_CASE("Repetitions summarise to medians, a group that stops counting gives no measurement",
          "[counters]") {
  CounterGroup g(software_events());
  REQUIRE(g.ok());
  std::vector<std::vector<CounterValue>> reps;
  for (size_t pages : {16u, 64u, 32u}) {
    REQUIRE(g.start());
    CHECK(work(pages) != 1);
    REQUIRE(g.stop());
    reps.push_back(g.read());
  }
  const MeasuredSummary s = summarize_repetitions(reps);
  REQUIRE_FALSE(s.measured.is_null());
  CHECK(s.reason.empty());
  const auto& clock = s.measured.at("task-clock");
  CHECK(clock.at("min").get<double>() <= clock.at("value").get<double>());
  CHECK(clock.at("value").get<double>() <= clock.at("max").get<double>());
  std::vector<uint64_t> clocks;
  for (const auto& r : reps) clocks.push_back(find(r, "task-clock").value);
  std::sort(clocks.begin(), clocks.end());
  CHECK(clock.at("value").get<double>() == double(clocks[1]));  // the median of three
  // A multiplexed repetition is kept, flagged; a repetition that did not count voids the measurement.
  auto flagged = reps;
  flagged[0][0].flags.push_back("multiplexed");
  const MeasuredSummary m = summarize_repetitions(flagged);
  REQUIRE_FALSE(m.measured.is_null());
  CHECK(m.measured.at(flagged[0][0].key).at("flags") == nlohmann::json::array({"multiplexed"}));
  flagged[1][2].flags.push_back("not_counted");
  const MeasuredSummary lost = summarize_repetitions(flagged);
  CHECK(lost.measured.is_null());
  CHECK_THAT(lost.reason, Catch::Contains("stopped counting in repetition 2 of 3"));
  CHECK_THAT(lost.reason, Catch::Contains(flagged[1][2].key));
  // Repetitions that disagree on their events, or none at all.
  auto uneven = reps;
  uneven[2].pop_back();
  CHECK_THAT(summarize_repetitions(uneven).reason, Catch::Contains("repetition 3 read 3 events"));
  CHECK_THAT(summarize_repetitions({}).reason, Catch::Contains("no repetition"));
  // A group that never opened cannot start, stop or read.
  CounterGroup bad(EventList{{"x", "NO_SUCH_EVENT_ANYWHERE"}});
  CHECK_FALSE(bad.start());
  CHECK_FALSE(bad.stop());
  CHECK(bad.read().empty());
}

TEST_CASE("What reading a group costs is timed through the same reads the measuring loops use",
          "[counters]") {
  CounterGroup g(software_events());
  REQUIRE(g.ok());
  const CounterGroup::ReadCost c = g.measure_read_cost(9);
  CHECK(c.reads == 9);
  CHECK(c.read_us > 0);
  CHECK(c.read_us < 1e5);  // a read is a system call, not a tenth of a second
  CHECK_FALSE(c.user_us);  // rdpmc never serves software events
  std::vector<uint64_t> v(g.size());
  uint64_t enabled = 0, running = 0;
  CHECK(g.read_raw(v.data(), enabled, running));  // left counting
  CHECK(v[0] > 0);
  g.stop();
  // A group that could not open costs nothing and says so by its zero reads.
  CounterGroup none(EventList{});
  CHECK(none.measure_read_cost().reads == 0);
}
