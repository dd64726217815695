// Counters for the benchmarks, as Google Benchmark user counters, through raycurve's own libpfm4 +
// perf_event integration (Debian's Google Benchmark is built without libpfm).
//
// Around the timed loop, the hardware group of the PMU's table (L1/L2 misses and fills, instructions,
// cycles; as many as the PMU has counters) counts when the machine has a PMU; the software group
// (task-clock, page-faults, ...) counts everywhere. report() adds each as "<key>/sample" (divided by the
// work items the benchmark names, e.g. samples), the empty region's count subtracted; without hardware
// counters the benchmark's label says why. predict() puts the simulator's misses for the same work beside
// them as "sim_<level>/sample", from the hierarchy of this machine's caches (LRU).
#pragma once

#include <benchmark/benchmark.h>

#include <string>
#include <vector>

#include "raycurve/counters.hpp"
#include "raycurve/sim/hierarchy.hpp"
#include "raycurve/topology.hpp"

namespace raycurve::bench {

class BenchCounters {
 public:
  BenchCounters() : software_(software_events()) {
    const CounterSupport& s = support();
    if (!s.reason.empty()) {
      why_ = "no hardware counters: " + s.reason;
    } else {
      hardware_ = CounterGroup(hardware_events(s, {"l1d_demand_misses", "l1d_fills", "l2_demand_misses",
                                                   "l2_fills", "instructions", "cycles"}),
                               hardware_counter_limit(s));
      if (!hardware_.ok()) why_ = "hardware counters: " + hardware_.reason();
    }
    if (software_.ok()) software_empty_ = software_.measure_empty();
    if (hardware_.ok()) hardware_empty_ = hardware_.measure_empty();
  }
  void start() {
    if (software_.ok()) software_.start();
    if (hardware_.ok()) hardware_.start();
  }
  void stop() {
    if (hardware_.ok()) hardware_.stop();
    if (software_.ok()) software_.stop();
  }
  // Per work item; flagged counts (multiplexed, not counted) are left out and named in the label.
  void report(benchmark::State& state, double items) const {
    std::string label = why_;
    auto add = [&](const std::vector<CounterValue>& values, const char* prefix) {
      for (const CounterValue& v : values) {
        if (!v.flags.empty()) {
          label += (label.empty() ? "" : "; ") + v.key + " " + v.flags.front();
          continue;
        }
        state.counters[prefix + v.key + "/sample"] = items > 0 ? double(v.value) / items : 0.0;
      }
    };
    if (hardware_.ok()) add(subtract_empty(hardware_.read(), hardware_empty_), "hw_");
    if (software_.ok()) add(subtract_empty(software_.read(), software_empty_), "sw_");
    if (!label.empty()) state.SetLabel(label);
  }

  // The simulator's prediction for the same work: `trace` replays it into a sink once.
  template <class Trace>
  static void predict(benchmark::State& state, double items, Trace&& trace) {
    const SimulatedHierarchy h = to_simulated(topology(), sim::Policy::lru);
    if (h.levels.empty()) return;
    sim::HierarchyOptions o;
    o.classify_misses = false;
    sim::Hierarchy sink(h.levels, o);
    trace(static_cast<sim::AccessSink&>(sink));
    for (size_t i = 0; i < h.levels.size(); ++i)
      state.counters["sim_" + h.levels[i].name + "/sample"] =
          items > 0 ? double(sink.stats(i).misses) / items : 0.0;
  }

 private:
  static const CounterSupport& support() {
    static const CounterSupport s = counter_support();
    return s;
  }
  static const Topology& topology() {
    static const Topology t = discover_topology();
    return t;
  }
  CounterGroup hardware_{EventList{}}, software_;
  std::vector<CounterValue> hardware_empty_, software_empty_;
  std::string why_;
};

}  // namespace raycurve::bench
