#include "raycurve/counters.hpp"

#include <catch2/catch.hpp>

#include <sched.h>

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

TEST_CASE("Protocol facts are read from the system; pinning is recorded", "[counters]") {
  cpu_set_t old;
  REQUIRE(sched_getaffinity(0, sizeof old, &old) == 0);
  const int cpu = pin_to_current_cpu();
  CHECK(cpu >= 0);
  const ProtocolFacts p = protocol_facts();
  CHECK(p.pinned_cpu == cpu);
  CHECK(p.kernel.rfind("Linux", 0) == 0);
  CHECK_FALSE(p.transparent_hugepages.empty());
  CHECK(to_json(p).contains("perf_event_paranoid"));
  sched_setaffinity(0, sizeof old, &old);
}
