#include "raycurve/suite.hpp"

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>

#include "raycurve/analysis.hpp"
#include "raycurve/counters.hpp"
#include "raycurve/latency.hpp"
#include "raycurve/report.hpp"
#include "raycurve/selfcheck.hpp"
#include "raycurve/sim/distinct.hpp"
#include "raycurve/sim/hierarchy.hpp"
#include "raycurve/sim/spec.hpp"
#include "raycurve/statistics.hpp"
#include "raycurve/topology.hpp"
#include "raycurve/volume_io.hpp"

namespace raycurve {

SuiteOptions SuiteOptions::quick() {
  SuiteOptions o;
  o.scenes = {"engine"};
  o.rays = {RayModel::straight, RayModel::bent};
  o.cameras = {0, 6, 14};
  o.width = o.height = 16;
  o.repetitions = 1;
  o.quick_analysis = true;
  return o;
}

RenderOptions render_options(const Experiment& e, int camera) {
  RenderOptions o;
  o.filter = e.filter;
  o.gradient = e.gradient;
  o.rays = e.rays;
  o.camera = camera;
  o.width = e.width;
  o.height = e.height;
  o.step = e.step;
  o.threads = 1;
  return o;
}

nlohmann::json experiment_json(const Experiment& e) {
  return {{"scene", e.scene},
          {"layout", layout_name(e.layout)},
          {"voxel", voxel_format_name(e.voxel)},
          {"filter", filter_name(e.filter)},
          {"gradient", gradient_name(e.gradient)},
          {"rays", ray_model_name(e.rays)},
          {"cameras", e.cameras},
          {"image", {e.width, e.height}},
          {"step", e.step}};
}

std::vector<Experiment> build_experiments(const SuiteOptions& o) {
  std::vector<Experiment> all;
  std::vector<int> cameras = o.cameras;
  if (cameras.empty())
    for (int c = 0; c < kCameraCount; ++c) cameras.push_back(c);
  for (const std::string& scene : o.scenes)
    for (LayoutKind layout : o.layouts)
      for (Filter filter : o.filters)
        for (RayModel rays : o.rays)
          all.push_back({scene, layout, VoxelFormat::f32, filter, GradientMode::central, rays, cameras,
                         o.width, o.height, o.step});
  std::vector<Experiment> mine;
  for (size_t i = 0; i < all.size(); ++i)
    if (i % o.shards == o.shard) mine.push_back(all[i]);
  return mine;
}

const char* repetition_order_name(RepetitionOrder o) {
  return o == RepetitionOrder::round_robin ? "round_robin" : "back_to_back";
}

bool parse_repetition_order(const std::string& s, RepetitionOrder& out) {
  if (s == "round-robin" || s == "round_robin") {
    out = RepetitionOrder::round_robin;
    return true;
  }
  if (s == "back-to-back" || s == "back_to_back") {
    out = RepetitionOrder::back_to_back;
    return true;
  }
  return false;
}

namespace {

// One layout's volume of a scene, built once for every experiment that runs on it.
class BoundVolume {
 public:
  virtual ~BoundVolume() = default;
  // Every camera of the experiment, rendered one after another into the sink (none: native).
  virtual RenderStats render(const Experiment& e, const TransferFunction& tf, TraceSinks sinks) const = 0;
  // One sequential read of every line of the voxels, so that a timed pass starts with the volume as
  // resident in the caches as they can hold it, whichever volume ran before.
  virtual void touch() const = 0;
  virtual uint64_t base() const = 0;
  virtual size_t bytes() const = 0;
  virtual size_t index_bytes() const = 0;  // the layout's own tables
  virtual int64_t huge_page_bytes() const = 0;
};

template <class L>
class TypedVolume final : public BoundVolume {
 public:
  TypedVolume(const ScalarField& f, const L& l) : vol_(f, l) {}
  RenderStats render(const Experiment& e, const TransferFunction& tf, TraceSinks sinks) const override {
    RenderStats total;
    for (int c : e.cameras) total += render_volume(vol_, render_options(e, c), tf, sinks).stats;
    return total;
  }
  void touch() const override {
    const auto* p = reinterpret_cast<const unsigned char*>(vol_.voxels());
    uint64_t acc = 0;
    for (size_t i = 0; i < vol_.bytes(); i += 64) acc += p[i];
    asm volatile("" : : "r"(acc));  // the loads happen: their sum is used
  }
  uint64_t base() const override { return reinterpret_cast<uint64_t>(vol_.voxels()); }
  size_t bytes() const override { return vol_.bytes(); }
  size_t index_bytes() const override { return vol_.layout().index_bytes(); }
  int64_t huge_page_bytes() const override { return vol_.huge_page_bytes(); }

 private:
  Volume<float, L> vol_;
};

std::unique_ptr<BoundVolume> bind_volume(LayoutKind kind, const ScalarField& f) {
  return Layout::make(kind, f.dims).visit([&](const auto& l) -> std::unique_ptr<BoundVolume> {
    using L = std::decay_t<decltype(l)>;
    return std::make_unique<TypedVolume<L>>(f, l);
  });
}

// The counter groups of a run, opened once: every timed repetition is counted inside them.
struct Counting {
  CounterGroup software, hardware;
  bool hw_ok = false;
  // What starting and stopping the groups counts by itself, subtracted from every repetition.
  std::vector<CounterValue> sw_empty, hw_empty;

  Counting(const CounterSupport& counters, const EventList& hw_events)
      : software(software_events()),
        hardware(hw_events.empty() ? EventList{} : hw_events,
                 size_t(counters.pmu ? counters.pmu->counters : 0)) {
    hw_ok = !hw_events.empty() && hardware.ok();
    if (software.ok()) sw_empty = software.measure_empty();
    if (hw_ok) hw_empty = hardware.measure_empty();
  }
};

// One experiment on its way through the protocol: warmed up, then timed once per pass.
struct Running {
  const Experiment* e = nullptr;
  const BoundVolume* vol = nullptr;
  RenderStats stats;  // of the warm-up render
  std::vector<double> seconds;
  std::vector<std::vector<CounterValue>> hw_reps;
  std::vector<CounterValue> last_sw;
};

void timed_repetition(Running& run, const TransferFunction& tf, Counting& c) {
  if (c.software.ok()) c.software.start();
  bool hw_started = c.hw_ok && c.hardware.start();
  const auto t0 = std::chrono::steady_clock::now();
  run.vol->render(*run.e, tf, {});
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (c.hw_ok) hw_started = c.hardware.stop() && hw_started;
  if (c.software.ok()) c.software.stop();
  run.seconds.push_back(s);
  if (c.hw_ok) {
    std::vector<CounterValue> v = subtract_empty(c.hardware.read(), c.hw_empty);
    if (!hw_started)  // a start or stop the kernel refused: this repetition did not count
      for (CounterValue& x : v) x.flags.push_back("not_counted");
    run.hw_reps.push_back(std::move(v));
  }
  if (c.software.ok()) run.last_sw = subtract_empty(c.software.read(), c.sw_empty);
}

// One traced stream's simulation: every policy's hierarchy of this machine's caches, the levels that hold
// the whole footprint counted as distinct lines (of the voxels, and with count_outside of the lookup
// tables beside them too).
struct StreamSimulation {
  std::vector<SimulatedHierarchy> hierarchies;
  std::vector<std::unique_ptr<sim::Hierarchy>> sinks;
  std::map<uint32_t, std::unique_ptr<sim::DistinctLines>> distinct;  // by line size
  std::vector<sim::AccessSink*> feeds;

  StreamSimulation(const Topology& topo, const SuiteOptions& so, const BoundVolume& vol, uint64_t footprint,
                   bool count_outside) {
    sim::HierarchyOptions unclassified;
    unclassified.classify_misses = false;
    for (sim::Policy p : so.policies) {
      hierarchies.push_back(to_simulated(topo, p, footprint));
      const SimulatedHierarchy& h = hierarchies.back();
      // Where every level holds the footprint there is nothing to simulate, but the lines are still counted.
      sinks.push_back(h.levels.empty() ? nullptr : std::make_unique<sim::Hierarchy>(h.levels, unclassified));
      if (sinks.back()) feeds.push_back(sinks.back().get());
      for (uint32_t line : h.counted_line)
        if (!distinct.count(line)) {
          distinct[line] = std::make_unique<sim::DistinctLines>(vol.base(), vol.bytes(), line, count_outside);
          feeds.push_back(distinct[line].get());
        }
    }
  }

  // {policy: {level: {spec, accesses, misses, evictions} or {counted, line_bytes, misses}}}, null for a
  // policy with nothing to simulate or count; and, where asked for, the misses per filter application.
  void results(const SuiteOptions& so, const RenderStats& stats, nlohmann::json& sim_json,
               nlohmann::json* mpfa) const {
    sim_json = nlohmann::json::object();
    if (mpfa) *mpfa = nlohmann::json::object();
    for (size_t k = 0; k < so.policies.size(); ++k) {
      const sim::Policy p = so.policies[k];
      const SimulatedHierarchy& h = hierarchies[k];
      nlohmann::json levels = nlohmann::json::object(), per = nlohmann::json::object();
      if (!sinks[k] && h.counted_only.empty()) {  // no level to simulate or count
        sim_json[sim::policy_name(p)] = nullptr;
        continue;
      }
      for (size_t i = 0; i < h.levels.size(); ++i) {
        const sim::LevelStats s = sinks[k]->stats(i);
        levels[h.levels[i].name] = {{"spec", sim::to_string(h.levels[i])},
                                    {"accesses", s.accesses},
                                    {"misses", s.misses},
                                    {"evictions", s.evictions}};
        per[h.levels[i].name] =
            stats.filter_applications ? double(s.misses) / double(stats.filter_applications) : 0.0;
      }
      for (size_t c = 0; c < h.counted_only.size(); ++c) {
        const uint64_t lines = distinct.at(h.counted_line[c])->distinct();
        levels[h.counted_only[c]] = {{"counted", true}, {"line_bytes", h.counted_line[c]}, {"misses", lines}};
        per[h.counted_only[c]] =
            stats.filter_applications ? double(lines) / double(stats.filter_applications) : 0.0;
      }
      sim_json[sim::policy_name(p)] = levels;
      if (mpfa) (*mpfa)[sim::policy_name(p)] = per;
    }
  }
};

// The experiment's result: its native times and counts, then the same rays traced once into this
// machine's hierarchy under every policy.
nlohmann::json finish(const Running& run, const TransferFunction& tf, const Topology& topo,
                      const SuiteOptions& so, const CounterSupport& counters, const Counting& c,
                      const EventList& hw_events, bool cache_events_trusted) {
  const Experiment& e = *run.e;
  const RenderStats& stats = run.stats;
  const bool hw_ok = c.hw_ok;
  nlohmann::json j = experiment_json(e);
  j["samples"] = stats.samples;
  j["filter_applications"] = stats.filter_applications;
  j["voxel_fetches"] = stats.voxel_fetches;
  // What backed the volume once it had been timed: the TLB reach of its pages is part of its misses' cost.
  const int64_t huge = run.vol->huge_page_bytes();
  j["volume_memory"] = {{"bytes", run.vol->bytes()},
                        {"huge_page_bytes", huge >= 0 ? nlohmann::json(huge) : nlohmann::json()}};
  const std::vector<double>& seconds = run.seconds;
  const double med = median(seconds);
  j["time"] = {{"median_s", med},
               {"min_s", *std::min_element(seconds.begin(), seconds.end())},
               {"max_s", *std::max_element(seconds.begin(), seconds.end())},
               {"repetitions", so.repetitions},
               {"seconds", seconds}};
  j["ns_per_sample"] = stats.samples ? med * 1e9 / double(stats.samples) : 0.0;
  nlohmann::json sw_json = nlohmann::json::object();
  for (const CounterValue& v : run.last_sw) sw_json[v.key] = to_json(v);
  j["software"] = sw_json;
  std::map<std::string, double> measured_median;
  const MeasuredSummary summary = hw_ok ? summarize_repetitions(run.hw_reps) : MeasuredSummary{};
  if (hw_ok && !summary.measured.is_null()) {
    nlohmann::json m = summary.measured;
    for (auto it = m.begin(); it != m.end(); ++it) {
      const std::string& key = it.key();
      nlohmann::json& x = it.value();
      if (!cache_events_trusted && (key.rfind("l1d", 0) == 0 || key.rfind("l2", 0) == 0))
        x["flags"].push_back("self_check_failed");
      measured_median[key] = double(x["value"]);
    }
    j["measured"] = m;
  } else if (hw_ok) {
    // The group failed during this experiment: no measurement for it, the run goes on.
    j["measured"] = nullptr;
    j["measured_reason"] = summary.reason;
  } else {
    j["measured"] = nullptr;
    j["measured_reason"] = !counters.reason.empty() ? counters.reason
                           : hw_events.empty()
                               ? std::string("no hardware event of the PMU table could be encoded")
                               : c.hardware.reason();
  }
  // Simulated: the same rays, traced once into this machine's hierarchy under every policy: every load
  // of the render (what the native program reads), and beside it the voxel loads alone.
  StreamSimulation all(topo, so, *run.vol, run.vol->bytes() + run.vol->index_bytes() + kLookupTableBytes,
                       true);
  StreamSimulation voxels(topo, so, *run.vol, run.vol->bytes(), false);
  if (!all.feeds.empty() || !voxels.feeds.empty()) {
    sim::TeeSink tee_all(all.feeds), tee_voxels(voxels.feeds);
    run.vol->render(e, tf,
                    {all.feeds.empty() ? nullptr : &tee_all, voxels.feeds.empty() ? nullptr : &tee_voxels});
  }
  all.results(so, stats, j["simulated"], &j["misses_per_filter_application"]);
  voxels.results(so, stats, j["simulated_voxels"], nullptr);
  const nlohmann::json& sim_json = j["simulated"];
  const auto fills = measured_median.find("l1d_fills");
  j["relative_error"] =
      measured_median.empty()
          ? nlohmann::json(nullptr)
          : l1_relative_errors(sim_json, fills != measured_median.end() ? fills->second : 0.0);
  return j;
}

// The machine a run measures on: its caches (with the overrides), counters and hardware events, the
// hierarchies it simulates (their specs and notes in `hierarchies`, by policy), and the known-answer
// self-check on the hierarchy's L1, run before any hardware cache count is reported.
struct SuiteMachine {
  Topology topo;
  CounterSupport counters;
  EventList hw;
  SimulatedHierarchy lru;
  SelfCheck check;
  nlohmann::json hierarchies = nlohmann::json::object();
};

SuiteMachine suite_machine(const SuiteOptions& o) {
  SuiteMachine m;
  const int cpu = pin_to_current_cpu();
  m.topo = discover_topology(cpu);
  if (!o.cache_overrides.empty()) apply_overrides(m.topo, o.cache_overrides);
  m.counters = counter_support();
  m.hw = hardware_events(m.counters, {"l1d_fills", "l1d_demand_misses", "l2_demand_misses", "l2_fills",
                                      "instructions", "cycles"});
  // Every policy's hierarchy is fed at once, twice (every load, and the voxels alone), from one traced
  // render.
  uint64_t state_bytes = 0;
  std::string simulated;
  for (sim::Policy p : o.policies) {
    const SimulatedHierarchy h = to_simulated(m.topo, p);
    nlohmann::json levels = nlohmann::json::array();
    for (const auto& l : h.levels) levels.push_back(sim::to_string(l));
    m.hierarchies[sim::policy_name(p)] = {{"levels", levels}, {"notes", h.notes}};
    state_bytes += 2 * sim::Hierarchy::state_bytes(h.levels);
    simulated += std::string(simulated.empty() ? "" : " and ") + sim::policy_name(p);
  }
  std::string overrides;
  for (const sim::LevelSpec& c : o.cache_overrides) overrides += " --cache " + sim::to_string(c);
  sim::check_memory(state_bytes, "the " + simulated + " hierarchies of this machine's caches, twice," +
                                     (overrides.empty() ? "" : " with" + overrides));
  m.lru = to_simulated(m.topo, sim::Policy::lru);
  m.check = run_self_check(m.lru.levels, m.counters);
  return m;
}

// The whole run's experiments (every shard's), so that merge can tell shards of one run apart from
// shards of others.
nlohmann::json suite_matrix(const SuiteOptions& o) {
  nlohmann::json layouts = nlohmann::json::array(), filters = nlohmann::json::array(),
                 rays = nlohmann::json::array(), overrides = nlohmann::json::array();
  for (LayoutKind l : o.layouts) layouts.push_back(layout_name(l));
  for (Filter f : o.filters) filters.push_back(filter_name(f));
  for (RayModel r : o.rays) rays.push_back(ray_model_name(r));
  for (const sim::LevelSpec& c : o.cache_overrides) overrides.push_back(sim::to_string(c));
  return {{"scenes", o.scenes},
          {"layouts", layouts},
          {"filters", filters},
          {"rays", rays},
          {"cameras", o.cameras},
          {"image", {o.width, o.height}},
          {"step", o.step},
          {"chases", o.chases},
          {"quick_analysis", o.quick_analysis},
          {"cache_overrides", overrides}};
}

// What the run adds to its report's context: the machine, the simulated hierarchies, the counters, and
// how the experiments are taken.
nlohmann::json suite_context(const SuiteOptions& o, const SuiteMachine& m) {
  nlohmann::json c = {{"traced_loads", trace_scope_name(TraceScope::all)},
                      {"caches", to_json(m.topo).at("caches")},
                      {"topology_flags", m.topo.flags},
                      {"simulated_hierarchy", m.hierarchies},
                      {"counters", to_json(m.counters)},
                      {"measured_events", nlohmann::json::array()},
                      {"protocol", to_json(protocol_facts())},
                      {"suite",
                       {{"repetitions", o.repetitions},
                        {"warmup_renders", 1},
                        {"empty_region_subtracted", true},
                        {"threads", 1},
                        {"shard", std::to_string(o.shard) + "/" + std::to_string(o.shards)},
                        // speed_vs_error and the coherence study describe the whole run, not a
                        // slice of it: shard 0 runs them, the other shards leave them out.
                        {"whole_run_studies", o.shard == 0}}}};
  c["counters"]["self_check"] = to_json(m.check);
  c["counters"]["read_cost"] = read_costs(m.counters, m.hw);
  for (const auto& [k, r] : m.hw) c["measured_events"].push_back({{"key", k}, {"request", r}});
  c["suite"]["matrix"] = suite_matrix(o);
  nlohmann::json& suite = c["suite"];
  suite["repetition_order"] = repetition_order_name(o.order);
  if (o.order == RepetitionOrder::round_robin) {
    suite["round_robin_bytes"] = o.round_robin_bytes;
    suite["sequential_read_before_each_pass"] = true;
  }
  suite["passes"] = nlohmann::json::array();
  return c;
}

// The experiments' protocol as it goes: its steps counted for the progress, and whether to stop.
struct SuiteSteps {
  const SuiteProgress& progress;
  SuiteOutcome& out;
  size_t done = 0, total = 0;
  void stepped() {
    ++done;
    if (progress.update) progress.update(done, total);
  }
  bool interrupted() {
    if (progress.interrupted && progress.interrupted->load()) out.partial = true;
    return out.partial;
  }
};

// One unit of a scene, experiments [u, v): those timed in one round robin, or one experiment back to
// back. Each is warmed up (which also counts its samples), timed `repetitions` times, simulated and
// reported; a round robin's pass factors go into context.suite.passes. Stopped part-way, none of the
// unit's experiments is reported.
void run_unit(const std::vector<Experiment>& experiments, size_t u, size_t v, const ScalarField& field,
              const TransferFunction& tf, const SuiteOptions& o, const SuiteMachine& m, Counting& counting,
              SuiteSteps& steps) {
  SuiteOutcome& out = steps.out;
  const bool round_robin = o.order == RepetitionOrder::round_robin;
  const size_t reps = size_t(std::max(1, o.repetitions));
  std::map<LayoutKind, std::unique_ptr<BoundVolume>> volumes;
  std::vector<Running> runs;
  for (size_t i = u; i < v; ++i) {
    auto& vol = volumes[experiments[i].layout];
    if (!vol) vol = bind_volume(experiments[i].layout, field);
    runs.push_back({&experiments[i], vol.get(), {}, {}, {}, {}});
  }
  for (Running& r : runs) {  // the warm-ups, which also count the samples
    if (steps.interrupted()) break;
    r.stats = r.vol->render(*r.e, tf, {});
    steps.stepped();
    if (!round_robin)  // back to back: the repetitions right after the warm-up
      for (size_t k = 0; k < reps && !steps.interrupted(); ++k) {
        timed_repetition(r, tf, counting);
        steps.stepped();
      }
  }
  if (round_robin)
    for (size_t k = 0; k < reps && !out.partial; ++k)
      for (Running& r : runs) {
        if (steps.interrupted()) break;
        r.vol->touch();
        timed_repetition(r, tf, counting);
        steps.stepped();
      }
  if (out.partial) return;  // the unit's experiments are unfinished: none is reported
  std::vector<std::vector<double>> seconds;
  for (const Running& r : runs) {
    if (steps.interrupted()) break;
    out.results.push_back(finish(r, tf, m.topo, o, m.counters, counting, m.hw, m.check.passed()));
    seconds.push_back(r.seconds);
    steps.stepped();
  }
  if (round_robin && runs.size() > 1 && reps > 1 && !out.partial) {
    nlohmann::json names = nlohmann::json::array();
    for (const auto& [kind, vol] : volumes) names.push_back(layout_name(kind));
    out.context_additions["suite"]["passes"].push_back({{"scene", experiments[u].scene},
                                                        {"layouts", names},
                                                        {"experiments", runs.size()},
                                                        {"factors", pass_factors(seconds)}});
  }
}

// One scene's experiments [first, end), unit by unit. A unit is a scene's experiments (or one layout's
// of them where the scene's volumes together are larger than a round robin's bytes) in a round robin, or
// one experiment back to back. The chase past the last level at the scene's volume size is taken before
// them (`before`), to be held against the one after all of them: whether the memory system changed
// while they ran.
void run_scene(const std::vector<Experiment>& experiments, size_t first, size_t end, const SuiteOptions& o,
               const SuiteMachine& m, Counting& counting, SuiteSteps& steps,
               std::map<uint64_t, ChaseResult>& before) {
  const std::string& scene = experiments[first].scene;
  const ScalarField field = load_scene_or_volume(scene);
  steps.out.scene_dims[scene] = field.dims;
  const uint64_t data = field.dims.voxels() * sizeof(float);
  if (o.chases && !before.count(data) && !m.lru.levels.empty()) {
    const uint64_t size = chase_sizes(m.lru.levels, data).back();
    if (chase_allowed(size)) before[data] = chase_latency(size, chase_options_for(m.lru.levels));
  }
  const TransferFunction tf = TransferFunction::for_scene(scene);
  std::vector<LayoutKind> layouts;
  for (size_t i = first; i < end; ++i)
    if (std::find(layouts.begin(), layouts.end(), experiments[i].layout) == layouts.end())
      layouts.push_back(experiments[i].layout);
  const bool round_robin = o.order == RepetitionOrder::round_robin;
  const bool whole_scene = round_robin && data * layouts.size() <= o.round_robin_bytes;
  for (size_t u = first; u < end && !steps.out.partial;) {
    size_t v = u + 1;  // this unit: experiments [u, v)
    if (round_robin)
      while (v < end && (whole_scene || experiments[v].layout == experiments[u].layout)) ++v;
    run_unit(experiments, u, v, field, tf, o, m, counting, steps);
    u = v;
  }
}

// After the experiments, so that their timings came first: what a miss costs here, chased through the
// simulated levels and past them at each volume's size (where its misses go), with pause tests; and the
// speed against error study and the cost model.
void run_studies(const SuiteOptions& o, const SuiteMachine& m, const SuiteProgress& progress,
                 const std::map<uint64_t, ChaseResult>& before, SuiteOutcome& out) {
  std::vector<uint64_t> data_sizes;
  for (const auto& [scene, dims] : out.scene_dims) data_sizes.push_back(dims.voxels() * sizeof(float));
  auto stage = [&progress](const std::string& what) {
    if (progress.stage) progress.stage(what);
  };
  if (!out.partial) {
    if (o.chases) stage("(chases through each level and past it)");
    MissCosts measured =
        o.chases ? measure_miss_costs(m.lru.levels, data_sizes) : skipped_miss_costs(m.lru.levels);
    // Whether a slow chain at a volume's size is the data living farther away or lines lost in time:
    // two pauses, none and 100 ns, keep this to a few seconds.
    if (measured.reason.empty()) {
      stage("(pause tests)");
      take_pause_tests(measured, {0, 100});
    }
    nlohmann::json costs = to_json(measured);
    mark_memory_drift(costs, before);
    out.context_additions["miss_costs"] = costs;
  }
  if (o.analysis && !out.partial && !o.scenes.empty()) {
    SpeedVsErrorOptions se;
    se.scene = o.scenes.front();
    se.width = o.width;
    se.height = o.height;
    se.levels = m.lru.levels;
    if (o.quick_analysis) {
      se.steps = {0.5f, 1.0f, 2.0f};
      se.filters = {Filter::trilinear, Filter::tricubic};
    }
    if (o.shard == 0) {
      stage("(speed against error of the approximations)");
      out.speed_vs_error = speed_vs_error(se);
    }
    out.cost_model = cost_model(out.results, out.context_additions["miss_costs"]);
  }
}

}  // namespace

SuiteOutcome run_suite(const SuiteOptions& o, const SuiteProgress& progress) {
  SuiteOutcome out;
  const SuiteMachine m = suite_machine(o);
  out.context_additions = suite_context(o, m);
  const std::vector<Experiment> experiments = build_experiments(o);
  Counting counting(m.counters, m.hw);
  SuiteSteps steps{progress, out, 0, experiments.size() * (size_t(std::max(1, o.repetitions)) + 2)};
  std::map<uint64_t, ChaseResult> before;  // by volume size
  // Experiments come ordered by scene, then layout.
  for (size_t first = 0; first < experiments.size() && !out.partial;) {
    size_t end = first;
    while (end < experiments.size() && experiments[end].scene == experiments[first].scene) ++end;
    run_scene(experiments, first, end, o, m, counting, steps, before);
    first = end;
  }
  run_studies(o, m, progress, before, out);
  return out;
}
}  // namespace raycurve
