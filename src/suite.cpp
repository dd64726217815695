#include "raycurve/suite.hpp"

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <map>
#include <memory>

#include "raycurve/analysis.hpp"
#include "raycurve/counters.hpp"
#include "raycurve/latency.hpp"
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

namespace {

template <class L>
nlohmann::json run_one(const Experiment& e, const Volume<float, L>& vol, const TransferFunction& tf,
                       const Topology& topo, const SuiteOptions& so, const CounterSupport& counters,
                       const EventList& hw_events, bool cache_events_trusted) {
  RenderStats stats;
  auto render_all = [&](sim::AccessSink* sink) {
    RenderStats total;
    for (int c : e.cameras) {
      total += render_volume(vol, render_options(e, c), tf, sink).stats;
    }
    return total;
  };
  // Native: one warm-up, then the timed repetitions, each inside the counter groups.
  stats = render_all(nullptr);
  CounterGroup software(software_events());
  CounterGroup hardware(hw_events.empty() ? EventList{} : hw_events,
                        size_t(counters.pmu ? counters.pmu->counters : 0));
  const bool hw_ok = !hw_events.empty() && hardware.ok();
  // What starting and stopping the groups counts by itself, subtracted from every repetition.
  const std::vector<CounterValue> sw_empty =
      software.ok() ? software.measure_empty() : std::vector<CounterValue>{};
  const std::vector<CounterValue> hw_empty = hw_ok ? hardware.measure_empty() : std::vector<CounterValue>{};
  std::vector<double> seconds;
  std::vector<std::vector<CounterValue>> hw_reps;
  std::vector<CounterValue> last_sw;
  for (int r = 0; r < so.repetitions; ++r) {
    if (software.ok()) software.start();
    bool hw_started = hw_ok && hardware.start();
    const auto t0 = std::chrono::steady_clock::now();
    render_all(nullptr);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (hw_ok) hw_started = hardware.stop() && hw_started;
    if (software.ok()) software.stop();
    seconds.push_back(s);
    if (hw_ok) {
      std::vector<CounterValue> v = subtract_empty(hardware.read(), hw_empty);
      if (!hw_started)  // a start or stop the kernel refused: this repetition did not count
        for (CounterValue& c : v) c.flags.push_back("not_counted");
      hw_reps.push_back(std::move(v));
    }
    if (software.ok()) last_sw = subtract_empty(software.read(), sw_empty);
  }
  nlohmann::json j = {{"scene", e.scene},
                      {"layout", layout_name(e.layout)},
                      {"voxel", voxel_format_name(e.voxel)},
                      {"filter", filter_name(e.filter)},
                      {"gradient", gradient_name(e.gradient)},
                      {"rays", ray_model_name(e.rays)},
                      {"cameras", e.cameras},
                      {"image", {e.width, e.height}},
                      {"step", e.step},
                      {"samples", stats.samples},
                      {"filter_applications", stats.filter_applications},
                      {"voxel_fetches", stats.voxel_fetches}};
  const double med = median(seconds);
  j["time"] = {{"median_s", med},
               {"min_s", *std::min_element(seconds.begin(), seconds.end())},
               {"max_s", *std::max_element(seconds.begin(), seconds.end())},
               {"repetitions", so.repetitions}};
  j["ns_per_sample"] = stats.samples ? med * 1e9 / double(stats.samples) : 0.0;
  nlohmann::json sw_json = nlohmann::json::object();
  for (const CounterValue& v : last_sw) sw_json[v.key] = to_json(v);
  j["software"] = sw_json;
  std::map<std::string, double> measured_median;
  const MeasuredSummary summary = hw_ok ? summarize_repetitions(hw_reps) : MeasuredSummary{};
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
                               : hardware.reason();
  }
  // Simulated: the same rays, traced once into this machine's hierarchy under every policy.
  nlohmann::json sim_json = nlohmann::json::object(), mpfa = nlohmann::json::object(),
                 err = nlohmann::json::object();
  std::vector<SimulatedHierarchy> hierarchies;
  std::vector<std::unique_ptr<sim::Hierarchy>> sinks;
  // The counted levels' distinct lines, by line size, for every policy's levels.
  std::map<uint32_t, std::unique_ptr<sim::DistinctLines>> distinct;
  std::vector<sim::AccessSink*> feeds;
  sim::HierarchyOptions unclassified;
  unclassified.classify_misses = false;
  for (sim::Policy p : so.policies) {
    hierarchies.push_back(to_simulated(topo, p, vol.bytes()));
    const SimulatedHierarchy& h = hierarchies.back();
    // Where every level holds the volume there is nothing to simulate, but the lines are still counted.
    sinks.push_back(h.levels.empty() ? nullptr : std::make_unique<sim::Hierarchy>(h.levels, unclassified));
    if (sinks.back()) feeds.push_back(sinks.back().get());
    for (uint32_t line : h.counted_line)
      if (!distinct.count(line)) {
        distinct[line] =
            std::make_unique<sim::DistinctLines>(reinterpret_cast<uint64_t>(vol.voxels()), vol.bytes(), line);
        feeds.push_back(distinct[line].get());
      }
  }
  if (!feeds.empty()) {
    sim::TeeSink tee(feeds);
    render_all(&tee);
  }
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
    mpfa[sim::policy_name(p)] = per;
    if (levels.contains("L1") && measured_median.count("l1d_fills") && measured_median["l1d_fills"] > 0) {
      const double sim_l1 = double(levels["L1"]["misses"].get<uint64_t>());
      err[sim::policy_name(p)] = {
          {"L1_vs_l1d_fills", (sim_l1 - measured_median["l1d_fills"]) / measured_median["l1d_fills"]}};
    }
  }
  j["simulated"] = sim_json;
  j["misses_per_filter_application"] = mpfa;
  j["relative_error"] = measured_median.empty() ? nlohmann::json(nullptr) : err;
  return j;
}

}  // namespace

SuiteOutcome run_suite(const SuiteOptions& o, const SuiteProgress& progress) {
  SuiteOutcome out;
  const int cpu = pin_to_current_cpu();
  Topology topo = discover_topology(cpu);
  if (!o.cache_overrides.empty()) apply_overrides(topo, o.cache_overrides);
  const CounterSupport counters = counter_support();
  const EventList hw = hardware_events(
      counters, {"l1d_fills", "l1d_demand_misses", "l2_demand_misses", "l2_fills", "instructions", "cycles"});
  nlohmann::json hierarchies = nlohmann::json::object();
  uint64_t state_bytes = 0;  // every policy's hierarchy is fed at once, from one traced render
  std::string simulated;
  for (sim::Policy p : o.policies) {
    const SimulatedHierarchy h = to_simulated(topo, p);
    nlohmann::json levels = nlohmann::json::array();
    for (const auto& l : h.levels) levels.push_back(sim::to_string(l));
    hierarchies[sim::policy_name(p)] = {{"levels", levels}, {"notes", h.notes}};
    state_bytes += sim::Hierarchy::state_bytes(h.levels);
    simulated += std::string(simulated.empty() ? "" : " and ") + sim::policy_name(p);
  }
  std::string overrides;
  for (const sim::LevelSpec& c : o.cache_overrides) overrides += " --cache " + sim::to_string(c);
  sim::check_memory(state_bytes, "the " + simulated + " hierarchies of this machine's caches" +
                                     (overrides.empty() ? "" : " with" + overrides));
  // The known-answer self-check, on the hierarchy's L1, before any hardware cache count is reported.
  const SimulatedHierarchy lru = to_simulated(topo, sim::Policy::lru);
  const SelfCheck check = run_self_check(lru.levels, counters);
  out.context_additions = {{"caches", to_json(topo).at("caches")},
                           {"topology_flags", topo.flags},
                           {"simulated_hierarchy", hierarchies},
                           {"counters", to_json(counters)},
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
  out.context_additions["counters"]["self_check"] = to_json(check);
  for (const auto& [k, r] : hw)
    out.context_additions["measured_events"].push_back({{"key", k}, {"request", r}});

  const std::vector<Experiment> experiments = build_experiments(o);
  std::map<std::string, ScalarField> fields;
  // Experiments come ordered by scene and layout: each run of one (scene, layout) shares one volume.
  for (size_t first = 0; first < experiments.size() && !out.partial;) {
    const Experiment& head = experiments[first];
    size_t last = first;
    while (last + 1 < experiments.size() && experiments[last + 1].scene == head.scene &&
           experiments[last + 1].layout == head.layout)
      ++last;
    if (!fields.count(head.scene)) fields.emplace(head.scene, load_scene_or_volume(head.scene));
    const ScalarField& f = fields.at(head.scene);
    out.scene_dims[head.scene] = f.dims;
    const TransferFunction tf = TransferFunction::for_scene(head.scene);
    Layout::make(head.layout, f.dims).visit([&](const auto& l) {
      using L = std::decay_t<decltype(l)>;
      const Volume<float, L> vol(f, l);
      for (size_t i = first; i <= last; ++i) {
        if (progress.interrupted && progress.interrupted->load()) {
          out.partial = true;
          return;
        }
        out.results.push_back(run_one(experiments[i], vol, tf, topo, o, counters, hw, check.passed()));
        if (progress.update) progress.update(i + 1, experiments.size());
      }
    });
    first = last + 1;
  }
  // What a miss costs here, chased through the simulated levels and past them at the largest volume's
  // size (where its misses go), after the experiments so that their timings came first.
  uint64_t data_bytes = 0;
  for (const auto& [scene, dims] : out.scene_dims)
    data_bytes = std::max(data_bytes, dims.voxels() * sizeof(float));
  if (!out.partial) out.context_additions["miss_costs"] = to_json(measure_miss_costs(lru.levels, data_bytes));
  if (o.analysis && !out.partial && !o.scenes.empty()) {
    SpeedVsErrorOptions se;
    se.scene = o.scenes.front();
    se.width = o.width;
    se.height = o.height;
    se.levels = lru.levels;
    if (o.repetitions <= 1) {  // quick: fewer variants
      se.steps = {0.5f, 1.0f, 2.0f};
      se.filters = {Filter::trilinear, Filter::tricubic};
    }
    if (o.shard == 0) out.speed_vs_error = speed_vs_error(se);
    out.cost_model = cost_model(out.results, out.context_additions["miss_costs"]);
  }
  return out;
}

}  // namespace raycurve
