// Counter overhead: what starting, stopping and reading a perf_event group costs, through the same code
// the suite measures with. Software events everywhere; the hardware group as well where the machine has a
// PMU (otherwise that benchmark reports why it was skipped). Target: a group read well under a microsecond.
#include <benchmark/benchmark.h>

#include "raycurve/counters.hpp"

namespace {

using namespace raycurve;

void read_software_group(benchmark::State& state) {
  CounterGroup g(software_events());
  if (!g.ok()) {
    state.SkipWithError(g.reason().c_str());
    return;
  }
  g.start();
  for (auto _ : state) benchmark::DoNotOptimize(g.read());
  g.stop();
}

void start_stop_software_group(benchmark::State& state) {
  CounterGroup g(software_events());
  if (!g.ok()) {
    state.SkipWithError(g.reason().c_str());
    return;
  }
  for (auto _ : state) {
    g.start();
    g.stop();
  }
}

void read_hardware_group(benchmark::State& state) {
  const CounterSupport s = counter_support();
  if (!s.reason.empty()) {
    state.SkipWithError(("no hardware counters: " + s.reason).c_str());
    return;
  }
  EventList events;
  for (const EventChoice& e : s.hardware)
    if (!e.encoded.empty() && events.size() < size_t(s.pmu ? s.pmu->counters : 4))
      events.push_back({e.key, e.request});
  CounterGroup g(events, size_t(s.pmu ? s.pmu->counters : 0));
  if (!g.ok()) {
    state.SkipWithError(g.reason().c_str());
    return;
  }
  g.start();
  for (auto _ : state) benchmark::DoNotOptimize(g.read());
  g.stop();
}

}  // namespace

BENCHMARK(read_software_group)->Name("read/software_group");
BENCHMARK(start_stop_software_group)->Name("start_stop/software_group");
BENCHMARK(read_hardware_group)->Name("read/hardware_group");

BENCHMARK_MAIN();
