#include "raycurve/suite.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <set>

#include "raycurve/analysis.hpp"
#include "raycurve/sim/hierarchy.hpp"
#include "raycurve/sim/spec.hpp"
#include "raycurve/statistics.hpp"
#include "raycurve/volume_io.hpp"

using namespace raycurve;

namespace {

// One experiment, timed once, without the run's studies and without the load-latency chases, which take
// most of a short run's time (the first run below takes them).
SuiteOptions one_experiment(const std::string& scene, LayoutKind layout, Filter filter, RayModel rays,
                            int camera, int side) {
  SuiteOptions o;
  o.scenes = {scene};
  o.layouts = {layout};
  o.filters = {filter};
  o.rays = {rays};
  o.cameras = {camera};
  o.width = o.height = side;
  o.repetitions = 1;
  o.analysis = false;
  o.chases = false;
  return o;
}

// The engine's straight and bent rays through one camera, trilinear, 6x6, in these layouts.
SuiteOptions engine_straight_and_bent(std::vector<LayoutKind> layouts, int camera, int repetitions) {
  SuiteOptions o =
      one_experiment("engine", layouts.front(), Filter::trilinear, RayModel::straight, camera, 6);
  o.layouts = std::move(layouts);
  o.rays = {RayModel::straight, RayModel::bent};
  o.repetitions = repetitions;
  return o;
}

}  // namespace

TEST_CASE("The default experiments cover the thesis's matrix, shards partition them", "[suite]") {
  const SuiteOptions o;
  const auto all = build_experiments(o);
  CHECK(all.size() == 3 * 4 * 2 * 3);
  CHECK(all.front().cameras.size() == 17);
  std::set<std::string> seen;
  size_t total = 0;
  for (uint32_t s = 0; s < 5; ++s) {
    SuiteOptions shard = o;
    shard.shard = s;
    shard.shards = 5;
    for (const Experiment& e : build_experiments(shard)) {
      ++total;
      seen.insert(e.scene + layout_name(e.layout) + filter_name(e.filter) + ray_model_name(e.rays));
    }
  }
  CHECK(total == all.size());
  CHECK(seen.size() == all.size());
  CHECK(build_experiments(SuiteOptions::quick()).size() == 16);
  // --quick's shorter studies follow --quick, not the number of repetitions.
  CHECK(SuiteOptions::quick().quick_analysis);
  CHECK_FALSE(o.quick_analysis);
}

TEST_CASE("A suite run measures, simulates under both policies, and stops when interrupted", "[suite]") {
  SuiteOptions o;
  o.scenes = {"vessels"};
  o.layouts = {LayoutKind::morton, LayoutKind::scanline};
  o.filters = {Filter::trilinear};
  o.rays = {RayModel::straight};
  o.cameras = {3};
  o.width = o.height = 8;
  o.repetitions = 2;
  std::vector<std::string> stages;
  const SuiteOutcome out = run_suite(o, {{}, nullptr, [&](const std::string& s) { stages.push_back(s); }});
  CHECK_FALSE(out.partial);
  REQUIRE(out.results.size() == 2);
  // The studies after the experiments, named for a progress line as each starts.
  const bool chased = !out.context_additions.at("miss_costs").contains("reason");  // else no pause tests
  CHECK(stages == (chased
                       ? std::vector<std::string>{"(chases through each level and past it)", "(pause tests)",
                                                  "(speed against error of the approximations)"}
                       : std::vector<std::string>{"(chases through each level and past it)",
                                                  "(speed against error of the approximations)"}));
  for (const auto& r : out.results) {
    CHECK(r.at("time").at("repetitions") == 2);
    CHECK(r.at("time").at("min_s").get<double>() <= r.at("time").at("median_s").get<double>());
    CHECK(r.at("simulated").contains("lru"));
    CHECK(r.at("simulated").contains("plru"));
    // vessels, 128^3 f32: 8 MB, of which the kernel put some or all on 2 MB pages (or cannot say).
    const auto& mem = r.at("volume_memory");
    CHECK(mem.at("bytes") == uint64_t(128) * 128 * 128 * 4);
    if (!mem.at("huge_page_bytes").is_null())
      CHECK(mem.at("huge_page_bytes").get<int64_t>() <= mem.at("bytes").get<int64_t>());
  }
  CHECK(out.results[0].at("voxel_fetches") == out.results[1].at("voxel_fetches"));
  CHECK(out.context_additions.at("simulated_hierarchy").at("lru").at("levels").size() >= 1);
  // The chase past the last level at the volume's size, before its experiments and after the run's:
  // flagged where the two differ by more than a quarter.
  const auto& costs = out.context_additions.at("miss_costs");
  REQUIRE(costs.at("flags").is_array());
  if (costs.contains("last_level_by_data")) {
    REQUIRE(costs["last_level_by_data"].size() == 1);
    const auto& d = costs["last_level_by_data"][0];
    CHECK(d.at("data_bytes") == uint64_t(128) * 128 * 128 * 4);
    CHECK(d.at("before").at("bytes") == d.at("chase").at("bytes"));
    const double b = d["before"]["ns_per_load"].get<double>(), a = d["chase"]["ns_per_load"].get<double>();
    CHECK(b > 0);
    // One chain or the floor of independent chains, whichever moved (latency_test has the cases).
    const double fb = d["before"]["overlapped"]["ns_per_load"].get<double>(),
                 fa = d["chase"]["overlapped"]["ns_per_load"].get<double>();
    CHECK(costs["flags"].size() == (std::abs(a / b - 1) > 0.25 || std::abs(fa / fb - 1) > 0.25 ? 1u : 0u));
    // The pause test at that size: no pause and 100 ns pauses, judged.
    const auto& p = d.at("paused");
    CHECK(p.at("bytes") == d["chase"]["bytes"]);
    REQUIRE(p.at("readings").size() == 2);
    CHECK(p["readings"][0].at("requested_ns") == 0);
    CHECK(p["readings"][1].at("requested_ns") == 100);
    CHECK(p["readings"][1].at("pause_ns").get<double>() > 0);
    CHECK_FALSE(p.at("verdict").get<std::string>().empty());
    CHECK(p.at("lost_in_time") == (p.at("ratio").get<double>() > 1.25));
  }
  std::atomic<bool> stop{true};
  const SuiteOutcome cut = run_suite(o, {{}, &stop, {}});
  CHECK(cut.partial);
  CHECK(cut.results.empty());
}

TEST_CASE("Round robin and back to back time the same experiments with the same counts", "[suite]") {
  SuiteOptions o = engine_straight_and_bent({LayoutKind::scanline, LayoutKind::hilbert}, 1, 3);
  SuiteOptions sequential = o;
  sequential.order = RepetitionOrder::back_to_back;
  size_t last_done = 0, last_total = 0, calls = 0;
  bool increasing = true;
  const SuiteOutcome rr = run_suite(o, {[&](size_t d, size_t n) {
                                          increasing = increasing && d == last_done + 1;
                                          last_done = d;
                                          last_total = n;
                                          ++calls;
                                        },
                                        nullptr,
                                        {}});
  const SuiteOutcome bb = run_suite(sequential);
  // Every experiment's warm-up, three repetitions and traced render, one step each.
  CHECK(increasing);
  CHECK(calls == 4 * 5);
  CHECK(last_done == last_total);
  REQUIRE(rr.results.size() == 4);
  REQUIRE(bb.results.size() == 4);
  for (size_t i = 0; i < 4; ++i) {
    INFO(i);
    for (const char* key : {"layout", "rays", "samples", "voxel_fetches", "simulated"})
      CHECK(rr.results[i].at(key) == bb.results[i].at(key));
    for (const auto* r : {&rr.results[i], &bb.results[i]}) {
      const auto& t = r->at("time");
      REQUIRE(t.at("seconds").size() == 3);
      std::vector<double> s = t.at("seconds").get<std::vector<double>>();
      CHECK(*std::min_element(s.begin(), s.end()) == t.at("min_s").get<double>());
      CHECK(median(s) == t.at("median_s").get<double>());
    }
  }
  const auto& suite = rr.context_additions.at("suite");
  CHECK(suite.at("repetition_order") == "round_robin");
  CHECK(suite.at("sequential_read_before_each_pass") == true);
  // Both layouts' volumes fit the default limit: one round robin over the scene's four experiments.
  REQUIRE(suite.at("passes").size() == 1);
  const auto& p = suite.at("passes")[0];
  CHECK(p.at("scene") == "engine");
  CHECK(p.at("layouts") == nlohmann::json({"scanline", "hilbert"}));
  CHECK(p.at("experiments") == 4);
  REQUIRE(p.at("factors").size() == 3);
  for (const auto& f : p.at("factors")) CHECK(f.get<double>() > 0);
  const auto& seq = bb.context_additions.at("suite");
  CHECK(seq.at("repetition_order") == "back_to_back");
  CHECK(seq.at("passes").empty());
  CHECK_FALSE(seq.contains("sequential_read_before_each_pass"));

  // Volumes that do not fit together: a round robin per layout.
  o.round_robin_bytes = 1;
  const SuiteOutcome split = run_suite(o);
  REQUIRE(split.results.size() == 4);
  const auto& passes = split.context_additions.at("suite").at("passes");
  REQUIRE(passes.size() == 2);
  CHECK(passes[0].at("layouts") == nlohmann::json({"scanline"}));
  CHECK(passes[1].at("layouts") == nlohmann::json({"hilbert"}));
  CHECK(passes[0].at("experiments") == 2);
  for (size_t i = 0; i < 4; ++i) CHECK(split.results[i].at("simulated") == rr.results[i].at("simulated"));
}

TEST_CASE("An interrupted run keeps only the experiments it finished", "[suite]") {
  SuiteOptions o = engine_straight_and_bent({LayoutKind::morton}, 2, 2);
  for (const RepetitionOrder order : {RepetitionOrder::back_to_back, RepetitionOrder::round_robin}) {
    INFO(repetition_order_name(order));
    o.order = order;
    std::atomic<bool> stop{false};
    // Stopped once the first experiment's four steps are done (warm-up, two repetitions, traced render):
    // back to back it is finished, in a round robin it is not (its render comes after every pass).
    const SuiteOutcome out = run_suite(o, {[&](size_t d, size_t) {
                                             if (d == 4) stop = true;
                                           },
                                           &stop,
                                           {}});
    CHECK(out.partial);
    CHECK(out.results.size() == (order == RepetitionOrder::back_to_back ? 1u : 0u));
  }
}

TEST_CASE("A run without chases says why it has no miss costs and its cost model no prices", "[suite]") {
  const SuiteOptions o =
      one_experiment("engine", LayoutKind::morton, Filter::trilinear, RayModel::straight, 0, 4);
  std::vector<std::string> stages;
  const SuiteOutcome out = run_suite(o, {{}, nullptr, [&](const std::string& s) { stages.push_back(s); }});
  REQUIRE(out.results.size() == 1);
  CHECK(stages.empty());  // no chases, and no studies after the experiments (one_experiment)
  const auto& costs = out.context_additions.at("miss_costs");
  CHECK(costs.at("reason") == "skipped by --no-chases");
  CHECK(costs.at("levels").empty());
  CHECK(costs.at("usable") == false);
  CHECK(costs.at("beyond").is_null());
  CHECK_FALSE(costs.contains("last_level_by_data"));
  CHECK(costs.at("flags").empty());  // no chase before the experiments either: nothing to compare
  const auto model = cost_model(out.results, costs);
  CHECK(model.at("calibrated").at("reason") == "no miss costs: skipped by --no-chases");
}

TEST_CASE("Suite runs are deterministic: the same simulated counts on every run", "[suite][determinism]") {
  const SuiteOptions o =
      one_experiment("brain", LayoutKind::hilbert, Filter::tricubic, RayModel::scatter, 5, 6);
  const SuiteOutcome a = run_suite(o), b = run_suite(o);
  REQUIRE(a.results.size() == 1);
  for (const char* key :
       {"samples", "filter_applications", "voxel_fetches", "simulated", "misses_per_filter_application"}) {
    INFO(key);
    CHECK(a.results[0].at(key) == b.results[0].at(key));
  }
}

TEST_CASE("A run simulates every load of the render and the voxels alone beside them", "[suite]") {
  for (LayoutKind l : kAllLayouts) {
    INFO(layout_name(l));
    SuiteOptions o = one_experiment("engine", l, Filter::trilinear, RayModel::straight, 5, 12);
    o.cache_overrides = {sim::parse_level_spec("L1=4K:4:64"), sim::parse_level_spec("L2=64K:8:64")};
    const SuiteOutcome out = run_suite(o);
    CHECK(out.context_additions.at("traced_loads") == "all");
    REQUIRE(out.results.size() == 1);
    const auto& r = out.results[0];
    for (const char* policy : {"lru", "plru"}) {
      INFO(policy);
      const auto& all = r.at("simulated").at(policy).at("L1");
      const auto& voxels = r.at("simulated_voxels").at(policy).at("L1");
      // The voxels' accesses are the voxel fetches; every load adds the lookups (two transfer function
      // entries a sample at least), and misses no fewer lines.
      CHECK(voxels.at("accesses") == r.at("voxel_fetches"));
      CHECK(all.at("accesses").get<uint64_t>() >=
            r.at("voxel_fetches").get<uint64_t>() + 2 * r.at("samples").get<uint64_t>());
      // Under LRU a line's reuse can only lie deeper for loads added between (a stack algorithm): every
      // voxel miss stays a miss.
      if (std::string(policy) == "lru")
        CHECK(all.at("misses").get<uint64_t>() >= voxels.at("misses").get<uint64_t>());
      CHECK(all.at("misses").get<uint64_t>() > 0);
    }
  }
}

TEST_CASE("A level that holds the whole volume gets its distinct lines counted", "[suite]") {
  SuiteOptions o =
      one_experiment("vessels", LayoutKind::hilbert, Filter::trilinear, RayModel::straight, 2, 12);
  o.cache_overrides = {sim::parse_level_spec("L1=16K:4:64"), sim::parse_level_spec("L2=1G:16:64")};
  const SuiteOutcome out = run_suite(o);
  REQUIRE(out.results.size() == 1);
  const auto& sim = out.results[0].at("simulated");
  const auto& l2 = sim.at("lru").at("L2");
  CHECK(l2.at("counted") == true);
  const uint64_t distinct = l2.at("misses").get<uint64_t>();
  // Every distinct line misses L1 at least once; the policy changes nothing of the count.
  CHECK(distinct > 0);
  CHECK(distinct <= sim.at("lru").at("L1").at("misses").get<uint64_t>());
  CHECK(distinct <= sim.at("plru").at("L1").at("misses").get<uint64_t>());
  CHECK(sim.at("plru").at("L2").at("misses") == distinct);
}

TEST_CASE("Where every level holds the volume each policy still reports the counted lines", "[suite]") {
  SuiteOptions o =
      one_experiment("vessels", LayoutKind::hilbert, Filter::trilinear, RayModel::straight, 2, 12);
  SuiteOptions below = o;
  o.cache_overrides = {sim::parse_level_spec("L1=16M:16:64")};  // the levels below it hold the volume too
  below.cache_overrides = {sim::parse_level_spec("L1=16K:4:64"), sim::parse_level_spec("L2=1G:16:64")};
  const SuiteOutcome all = run_suite(o), one = run_suite(below);
  REQUIRE(all.results.size() == 1);
  REQUIRE(one.results.size() == 1);
  const uint64_t distinct = one.results[0].at("simulated").at("lru").at("L2").at("misses").get<uint64_t>();
  CHECK(distinct > 0);
  for (const char* policy : {"lru", "plru"}) {
    INFO(policy);
    const auto& levels = all.results[0].at("simulated").at(policy);
    REQUIRE(levels.is_object());
    REQUIRE(levels.contains("L1"));
    for (const auto& [name, level] : levels.items()) {
      INFO(name);
      CHECK(level.at("counted") == true);
      CHECK(level.at("misses").get<uint64_t>() == distinct);
    }
    const auto& per = all.results[0].at("misses_per_filter_application").at(policy).at("L1");
    CHECK(per.get<double>() ==
          Approx(double(distinct) / all.results[0].at("filter_applications").get<double>()));
  }
}

TEST_CASE("A counted level's misses are the distinct lines of its own line size", "[suite]") {
  for (const uint32_t line : {64u, 128u}) {
    INFO("line " << line);
    SuiteOptions o = one_experiment("vessels", LayoutKind::morton, Filter::tricubic, RayModel::bent, 4, 10);
    const std::string l = std::to_string(line);
    o.cache_overrides = {sim::parse_level_spec("L1=8K:4:" + l), sim::parse_level_spec("L2=1G:16:" + l)};
    const SuiteOutcome out = run_suite(o);
    REQUIRE(out.results.size() == 1);
    const auto& l2 = out.results[0].at("simulated").at("lru").at("L2");
    CHECK(l2.at("line_bytes") == line);
    // The same rays traced into one classified level of that line size: its compulsory misses are the
    // distinct lines, counted here by the simulator's own means.
    const std::vector<Experiment> experiments = build_experiments(o);
    REQUIRE(experiments.size() == 1);
    const Experiment& e = experiments.front();
    const ScalarField field = load_scene_or_volume(e.scene);
    const TransferFunction tf = TransferFunction::for_scene(e.scene);
    uint64_t compulsory = 0;
    Layout::make(e.layout, field.dims).visit([&](const auto& layout) {
      using L = std::decay_t<decltype(layout)>;
      const Volume<float, L> vol(field, layout);
      sim::Hierarchy h({sim::parse_level_spec("L1=8K:4:" + l)});
      for (int c : e.cameras) render_volume(vol, render_options(e, c), tf, trace_into(&h));
      compulsory = h.stats(0).compulsory;
    });
    CHECK(compulsory > 0);
    CHECK(l2.at("misses").get<uint64_t>() == compulsory);
  }
}
