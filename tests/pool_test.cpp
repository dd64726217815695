#include "raycurve/pool.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <string>
#include <vector>

#include "raycurve/analysis.hpp"
#include "raycurve/compare.hpp"
#include "raycurve/error.hpp"
#include "raycurve/report.hpp"
#include "raycurve/report_read.hpp"
#include "raycurve/sim/spec.hpp"
#include "raycurve/statistics.hpp"
#include "raycurve/suite.hpp"
#include "report_fixtures.hpp"
#include "support.hpp"

using namespace raycurve;
using namespace raycurve::test;

TEST_CASE("Pooled runs keep every repetition and take their spreads between the runs", "[compare][pool]") {
  const std::vector<nlohmann::json> runs = {
      run_report({run_result("hilbert", {1.0, 1.1, 1.2}, 100, 98, 102),
                  run_result("morton", {2.0, 2.0, 2.0}, 50, 50, 50, 60)},
                 "2026-01-01T00:00:00Z"),
      run_report({run_result("morton", {2.2, 2.4, 2.6}, 80, 70, 90, 60),
                  run_result("hilbert", {1.5, 1.6, 1.7}, 400, 390, 410)},
                 "2026-01-01T01:00:00Z"),
      run_report({run_result("hilbert", {0.9, 1.3, 1.4}, 300, 290, 320),
                  run_result("morton", {1.8, 1.9, 2.0}, 60, 55, 65, 60)},
                 "2026-01-01T02:00:00Z")};
  const nlohmann::json p = pool_reports(runs, {"r1.json", "r2.json", "r3.json"});
  REQUIRE(p["results"].size() == 2);
  // The first run's experiment order, each matched by what defines it, not by its place.
  const nlohmann::json& h = p["results"][0];
  REQUIRE(h["layout"] == "hilbert");
  // Every repetition of every run, in run order; the median and bounds over all nine.
  CHECK(h["time"]["seconds"] == nlohmann::json({1.0, 1.1, 1.2, 1.5, 1.6, 1.7, 0.9, 1.3, 1.4}));
  CHECK(h["time"]["repetitions"] == 9);
  CHECK(h["time"]["median_s"].get<double>() == Approx(1.3));
  CHECK(h["time"]["min_s"].get<double>() == Approx(0.9));
  CHECK(h["time"]["max_s"].get<double>() == Approx(1.7));
  CHECK(h["time"]["runs"] == nlohmann::json({1.1, 1.6, 1.3}));
  CHECK(h["ns_per_sample"].get<double>() == Approx(1.3e6));
  // The counter: the runs' median value, the bounds over every run's, each run's value; times summed.
  const nlohmann::json& f = h["measured"]["l1d_fills"];
  CHECK(f["value"].get<double>() == Approx(300));
  CHECK(f["min"].get<double>() == Approx(98));
  CHECK(f["max"].get<double>() == Approx(410));
  CHECK(f["runs"] == nlohmann::json({100.0, 400.0, 300.0}));
  CHECK(f["time_enabled"] == 30);
  CHECK(f["empty_region"] == 3);
  // A software count (the last repetition's, no bounds) pooled the same way.
  const nlohmann::json& sw = h["software"]["task-clock"];
  CHECK(sw["value"].get<double>() == Approx(1.4e9));
  CHECK(sw["min"].get<double>() == Approx(1.2e9));
  CHECK(sw["max"].get<double>() == Approx(1.7e9));
  // The relative error recomputed against the pooled fills: (100 - 300) / 300.
  CHECK(h["relative_error"]["lru"]["L1_vs_l1d_fills"].get<double>() == Approx(-2.0 / 3));
  // compare reads the runs' spread as the noise: run 2's 400 fills against run 1's 100 moved beyond
  // either run's own spread (2-5%); against the pool, whose spread is (410 - 98) / 300, it did not.
  const auto hilbert_fills = [](const Comparison& c) {
    for (const ComparisonRow& row : c.rows)
      if (row.key.find(" hilbert ") != std::string::npos) {
        REQUIRE(row.measured.size() == 1);
        return row.measured[0];
      }
    FAIL("no hilbert row");
    return ComparisonRow::Measured{};
  };
  CHECK(hilbert_fills(compare_reports(runs[0], runs[1])).moved);
  const ComparisonRow::Measured m = hilbert_fills(compare_reports(runs[1], p));
  CHECK(m.ratio == Approx(0.75));
  CHECK(m.noise == Approx(312.0 / 300));
  CHECK_FALSE(m.moved);
  // The context: the runs named and dated, every run's round robin marked with its run.
  const nlohmann::json& pooled = p["context"]["pooled"];
  CHECK(pooled["runs"] == 3);
  CHECK(pooled["reports"] == nlohmann::json({"r1.json", "r2.json", "r3.json"}));
  CHECK(pooled["dates"][2] == "2026-01-01T02:00:00Z");
  CHECK(pooled["simulated_differs"].empty());
  REQUIRE(p["context"]["suite"]["passes"].size() == 3);
  CHECK(p["context"]["suite"]["passes"][1]["run"] == 1);

  // Simulated counts that differ between runs: the first run's kept, the experiment listed.
  std::vector<nlohmann::json> moved = runs;
  moved[2]["results"][1]["simulated"]["lru"]["L1"]["misses"] = 61;
  const nlohmann::json pm = pool_reports(moved, {"a", "b", "c"});
  CHECK(pm["context"]["pooled"]["simulated_differs"].size() == 1);
  CHECK(pm["results"][1]["simulated"]["lru"]["L1"]["misses"] == 60);

  // A run without hardware counts: pooled over the runs that have them; none at all: null with a reason.
  std::vector<nlohmann::json> some = runs;
  some[1]["results"][1]["measured"] = nullptr;
  some[1]["results"][1]["measured_reason"] = "no PMU";
  CHECK(pool_reports(some, {"a", "b", "c"})["results"][0]["measured"]["l1d_fills"]["runs"] ==
        nlohmann::json({100.0, 300.0}));
  for (auto& r : some)
    for (auto& x : r["results"]) {
      x["measured"] = nullptr;
      x["measured_reason"] = "no PMU";
    }
  const nlohmann::json none = pool_reports(some, {"a", "b", "c"});
  CHECK(none["results"][0]["measured"].is_null());
  CHECK(none["results"][0]["measured_reason"] == "no PMU");
  CHECK(none["results"][0]["relative_error"].is_null());
}

TEST_CASE("Pooled runs pool their pointer chases where every run chased the same sizes", "[compare][pool]") {
  // Three runs whose 8 MB chase (past the last level) moved between them, as on a shared host.
  const double l1[] = {1.4, 1.3, 1.2}, l2[] = {4.4, 4.0, 4.2}, b8[] = {28.3, 110.0, 30.0},
               p8[] = {20.0, 130.0, 25.0}, floor8[] = {1.0, 1.5, 1.2}, l2_cost[] = {3.2, 2.6, 2.9},
               pause_ratio[] = {1.05, 1.3, 1.1};
  std::vector<nlohmann::json> runs;
  for (int i = 0; i < 3; ++i) {
    const std::string date = "2026-01-01T0" + std::to_string(i) + ":00:00Z";  // three runs, one an hour
    nlohmann::json r =
        run_report({on_volume(run_result("hilbert", {1.0, 1.1}, 100, 98, 102), 8 << 20)}, date.c_str());
    nlohmann::json m = miss_costs(l1[i], l2[i], 16.5, 17.4, b8[i], p8[i]);
    m["levels"][0]["ns_per_miss"] = l1[i];
    m["levels"][1]["ns_per_miss"] = l2_cost[i];
    // Each run's floor where doubling the chains stopped gaining: run 1 went on to 8 chains.
    nlohmann::json by = {{{"chains", 2}, {"ns_per_load", 2.0 + i}},
                         {{"chains", 4}, {"ns_per_load", 1.0 + 0.1 * i}}};
    if (i == 1) by.push_back({{"chains", 8}, {"ns_per_load", 1.5}});
    m["beyond"]["overlapped"] = {{"ns_per_load", floor8[i]}, {"chains", i == 1 ? 8 : 4}, {"by_chains", by}};
    m["last_level_by_data"][1]["chase"]["overlapped"] = m["beyond"]["overlapped"];
    m["last_level_by_data"][1]["paused"] = {{"bytes", 8 << 20},
                                            {"lost_in_time", i == 1},
                                            {"ratio", pause_ratio[i]},
                                            {"verdict", "run " + std::to_string(i)}};
    m["flags"] = i == 1 ? nlohmann::json({"memory_changed"}) : nlohmann::json::array();
    m["levels"][0]["flags"] = {"seen by all"};
    m["levels"][1]["flags"] = i == 0 ? nlohmann::json({"seen by all"})
                                     : nlohmann::json({"seen by all", "not_held " + std::to_string(i)});
    r["context"]["miss_costs"] = m;
    runs.push_back(std::move(r));
  }
  const nlohmann::json p = pool_reports(runs, {"a", "b", "c"});
  CHECK(p["context"]["pooled"]["miss_costs"] == "pooled");
  const nlohmann::json& m = p["context"]["miss_costs"];
  // Each chase: the median of the runs', their bounds, each run's.
  const nlohmann::json& c1 = m["levels"][0]["chase"];
  CHECK(c1["ns_per_load"].get<double>() == Approx(1.3));
  CHECK(c1["runs"] == nlohmann::json({1.4, 1.3, 1.2}));
  CHECK(c1["ns_min"].get<double>() == Approx(1.2));
  CHECK(c1["ns_max"].get<double>() == Approx(1.4));
  CHECK(m["levels"][1]["chase"]["ns_per_load"].get<double>() == Approx(4.2));
  CHECK(m["levels"][1]["ns_per_miss"].get<double>() == Approx(2.9));
  CHECK(m["beyond"]["ns_per_load"].get<double>() == Approx(25.0));
  CHECK(m["beyond"]["runs"] == nlohmann::json({20.0, 130.0, 25.0}));
  CHECK(m["beyond"]["overlapped"]["ns_per_load"].get<double>() == Approx(1.2));
  CHECK(m["beyond"]["overlapped"]["runs"] == nlohmann::json({1.0, 1.5, 1.2}));
  // Its readings by chain count: each count's median over the runs that chased it, each run's (null where
  // it stopped before); the floor's chains where most runs found it, with each run's.
  CHECK(m["beyond"]["overlapped"]["chains"] == 4);
  CHECK(m["beyond"]["overlapped"]["chains_runs"] == nlohmann::json({4, 8, 4}));
  const nlohmann::json& by = m["beyond"]["overlapped"]["by_chains"];
  REQUIRE(by.size() == 3);
  CHECK(by[0]["chains"] == 2);
  CHECK(by[0]["ns_per_load"].get<double>() == Approx(3.0));
  CHECK(by[0]["runs"] == nlohmann::json({2.0, 3.0, 4.0}));
  CHECK(by[1]["ns_per_load"].get<double>() == Approx(1.1));
  CHECK(by[2]["chains"] == 8);
  CHECK(by[2]["ns_per_load"].get<double>() == Approx(1.5));
  CHECK(by[2]["runs"] == nlohmann::json({nullptr, 1.5, nullptr}));
  CHECK(m["last_level_by_data"][1]["before"]["ns_per_load"].get<double>() == Approx(30.0));
  CHECK(m["last_level_by_data"][0]["chase"]["runs"] == nlohmann::json({17.4, 17.4, 17.4}));
  // A pause test: the first run's verdict, with every run's ratio and whether it lost its lines.
  const nlohmann::json& t = m["last_level_by_data"][1]["paused"];
  CHECK(t["verdict"] == "run 0");
  REQUIRE(t["runs"].size() == 3);
  CHECK(t["runs"][1]["lost_in_time"] == true);
  CHECK(t["runs"][2]["ratio"].get<double>() == Approx(1.1));
  // The top-level flags, like a level's, marked with the run that raised them.
  CHECK(m["flags"] == nlohmann::json({"b: memory_changed"}));
  // A level's flags: one every run raised once, the others marked with their run.
  CHECK(m["levels"][0]["flags"] == nlohmann::json({"every run: seen by all"}));
  CHECK(m["levels"][1]["flags"] ==
        nlohmann::json({"every run: seen by all", "b: not_held 1", "c: not_held 2"}));
  CHECK(p["cost_model"]["calibrated"]["levels_not_held"].empty());
  // The pooled readings' own flags come first, unmarked: here L2's chase at its runs' middle (15 ns)
  // took 60% of a load past the last level's middle (25 ns), so L2 did not hold it.
  std::vector<nlohmann::json> slow_l2 = runs;
  for (auto& r : slow_l2) r["context"]["miss_costs"]["levels"][1]["chase"]["ns_per_load"] = 15.0;
  const nlohmann::json ps = pool_reports(slow_l2, {"a", "b", "c"});
  const nlohmann::json& l2_flags = ps["context"]["miss_costs"]["levels"][1]["flags"];
  REQUIRE(l2_flags.size() == 4);
  CHECK(
      l2_flags[0].get<std::string>().starts_with("not_held: the 220K chase that L2 should hold took 15.0 ns "
                                                 "a load, 60% of the 25.0 ns past the last level"));
  CHECK(l2_flags[1] == "every run: seen by all");
  CHECK(ps["cost_model"]["calibrated"]["levels_not_held"] == nlohmann::json({"L2"}));
  CHECK(ps["context"]["miss_costs"]["levels"][0]["flags"] == nlohmann::json({"every run: seen by all"}));

  // Compare sees the spread between the runs: against one later run at 140 ns the first run alone
  // (20-28.3 ns) differs, the pooled runs (20-130 ns) do not.
  nlohmann::json later = runs[0];
  later["context"]["miss_costs"] = miss_costs(1.4, 4.4, 16.5, 17.4, 140.0, 140.0);
  const auto at_8m = [](const Comparison& c) {
    for (const MemoryReading& r : c.memory)
      if (r.bytes == 8 << 20) return r;
    FAIL("no 8 MB chase");
    return MemoryReading{};
  };
  CHECK(at_8m(compare_reports(runs[0], later)).dependent.differs);
  const MemoryReading pooled_8m = at_8m(compare_reports(p, later));
  CHECK_FALSE(pooled_8m.dependent.differs);
  CHECK(pooled_8m.dependent.a_min == Approx(20.0));
  CHECK(pooled_8m.dependent.a_max == Approx(130.0));
  // The pooled report reads back; a chase's runs that are not latencies are refused naming the field.
  CHECK_NOTHROW(read_report(scratch_file("pooled-chases.json", p.dump())));
  nlohmann::json bad = p;
  bad["context"]["miss_costs"]["beyond"]["runs"] = {20.0, "slow"};
  CHECK_THROWS_WITH(read_report(scratch_file("pooled-chases.json", bad.dump())),
                    Catch::Contains("context.miss_costs.beyond.runs is not a list of latencies > 0"));
  bad = p;
  bad["context"]["miss_costs"]["beyond"]["overlapped"]["runs"] = nlohmann::json::array();
  CHECK_THROWS_WITH(read_report(scratch_file("pooled-chases.json", bad.dump())),
                    Catch::Contains("context.miss_costs.beyond.overlapped.runs is not a list"));

  // Runs that chased other sizes, or one without miss costs: the first run's kept, and why.
  std::vector<nlohmann::json> unlike = runs;
  unlike[2]["context"]["miss_costs"]["levels"][1]["chase"]["bytes"] = 100 << 10;
  const nlohmann::json pu = pool_reports(unlike, {"a", "b", "c"});
  CHECK(pu["context"]["miss_costs"] == runs[0]["context"]["miss_costs"]);
  CHECK(pu["context"]["pooled"]["miss_costs"] ==
        "the first run's: c's are not alike (levels[1].chase differs in size or floor)");
  unlike = runs;
  unlike[1]["context"]["miss_costs"]["last_level_by_data"][1].erase("paused");
  CHECK(pool_reports(unlike, {"a", "b", "c"})["context"]["pooled"]["miss_costs"] ==
        "the first run's: b's are not alike (last_level_by_data[1].paused in one run only)");
  unlike = runs;
  unlike[1]["context"].erase("miss_costs");
  CHECK(pool_reports(unlike, {"a", "b", "c"})["context"]["pooled"]["miss_costs"] ==
        "the first run's: b's are not alike (miss costs missing)");
  unlike = runs;
  unlike[1]["context"]["miss_costs"]["beyond"].erase("overlapped");
  CHECK(pool_reports(unlike, {"a", "b", "c"})["context"]["pooled"]["miss_costs"] ==
        "the first run's: b's are not alike (beyond differs in size or floor)");
  // Runs that took no chases (run --no-chases): nothing to pool, and the reason kept.
  const nlohmann::json none = {{"reason", "skipped by --no-chases"},
                               {"levels", nlohmann::json::array()},
                               {"usable", false},
                               {"beyond", nullptr},
                               {"flags", nlohmann::json::array()}};
  unlike = runs;
  for (auto& r : unlike) r["context"]["miss_costs"] = none;
  const nlohmann::json pn = pool_reports(unlike, {"a", "b", "c"});
  CHECK(pn["context"]["miss_costs"] == none);
  CHECK(pn["context"]["pooled"]["miss_costs"] ==
        "none: the first run chased nothing (skipped by --no-chases)");
  // Only a later run without chases: the first run's kept, and which run had none.
  unlike = runs;
  unlike[2]["context"]["miss_costs"] = none;
  const nlohmann::json pl = pool_reports(unlike, {"a", "b", "c"});
  CHECK(pl["context"]["miss_costs"] == runs[0]["context"]["miss_costs"]);
  CHECK_THAT(pl["context"]["pooled"]["miss_costs"].get<std::string>(),
             Catch::StartsWith("the first run's: c's are not alike ("));
}

TEST_CASE("Pooled runs pool their speed against error study where every run made the same one",
          "[compare][pool]") {
  // Three real studies: the engine's 8x8 rays, set sampling 1/1 and 1/4 of a 48K L1, two steps.
  SpeedVsErrorOptions o;
  o.width = o.height = 8;
  o.sample_every = {1, 4};
  o.steps = {0.5f, 1.0f};
  o.filters = {Filter::trilinear};
  o.levels = {sim::parse_level_spec("L1=48K:12:64")};
  std::vector<nlohmann::json> runs;
  for (int i = 0; i < 3; ++i) {
    const std::string date = "2026-01-01T0" + std::to_string(i) + ":00:00Z";
    nlohmann::json r = run_report({run_result("hilbert", {1.0}, 100, 98, 102)}, date.c_str());
    r["speed_vs_error"] = speed_vs_error(o);
    r["coherence"] = nlohmann::json::array({{{"layout", "hilbert"}, {"mean_abs_offset_difference", 5.5}}});
    runs.push_back(std::move(r));
  }
  // Set the seconds apart by hand, so that the median is known: run 1 the slowest, run 2 the fastest.
  const double scale[] = {1.0, 3.0, 0.5};
  for (int i = 0; i < 3; ++i)
    for (const char* part : {"simulator", "renderer"})
      for (auto& row : runs[i]["speed_vs_error"][part]["rows"])
        row["seconds"] = 0.01 * scale[i] * (1 + row.value("sample_every", 0u) + row.value("step", 0.0));
  runs[1]["speed_vs_error"]["simulator"]["rows"][1]["speedup"] = 9.0;
  const nlohmann::json p = pool_reports(runs, {"a", "b", "c"});
  CHECK(p["context"]["pooled"]["speed_vs_error"] == "pooled");
  CHECK(p["context"]["pooled"]["coherence"] == "the same in every run");
  CHECK(p["coherence"] == runs[0]["coherence"]);
  for (const char* part : {"simulator", "renderer"}) {
    const nlohmann::json& rows = p["speed_vs_error"][part]["rows"];
    REQUIRE(rows.size() == 2);
    for (size_t i = 0; i < rows.size(); ++i) {
      const nlohmann::json& row = rows[i];
      INFO(part << " row " << i << ": " << row.dump());
      const double a = runs[0]["speed_vs_error"][part]["rows"][i]["seconds"],
                   b = runs[1]["speed_vs_error"][part]["rows"][i]["seconds"],
                   c = runs[2]["speed_vs_error"][part]["rows"][i]["seconds"];
      CHECK(row["runs"] == nlohmann::json({a, b, c}));
      CHECK(row["seconds"].get<double>() == Approx(a));  // the middle of the three
      // What the runs measured the same stays as it was: the misses, errors and RMSE are deterministic.
      for (const char* k : {"misses", "relative_error", "rmse", "samples", "accesses"})
        CHECK(row.value(k, nlohmann::json()) ==
              runs[0]["speed_vs_error"][part]["rows"][i].value(k, nlohmann::json()));
    }
  }
  // A sampled row's speed-up: the median of each run's own, not the ratio of the pooled seconds.
  const nlohmann::json& sampled = p["speed_vs_error"]["simulator"]["rows"][1];
  const double s0 = runs[0]["speed_vs_error"]["simulator"]["rows"][1]["speedup"],
               s2 = runs[2]["speed_vs_error"]["simulator"]["rows"][1]["speedup"];
  CHECK(sampled["speedup_runs"] == nlohmann::json({s0, 9.0, s2}));
  CHECK(sampled["speedup"].get<double>() == Approx(std::max(s0, s2)));
  // The pooled report reads back.
  CHECK_NOTHROW(read_report(scratch_file("pooled-speed.json", p.dump())));

  // Misses that differ in one run (set indices past the volume's alignment): the first run's kept, named.
  std::vector<nlohmann::json> differ = runs;
  differ[2]["speed_vs_error"]["simulator"]["rows"][1]["misses"]["L1"] = 1;
  const nlohmann::json pd = pool_reports(differ, {"a", "b", "c"});
  CHECK(pd["context"]["pooled"]["speed_vs_error"] ==
        "pooled (the first run's misses, errors and RMSE kept; they differed between the runs at 1/4)");
  CHECK(pd["speed_vs_error"]["simulator"]["rows"][1]["misses"] ==
        runs[0]["speed_vs_error"]["simulator"]["rows"][1]["misses"]);

  // Studies that are not the same experiments, or missing: the first run's kept unchanged, and why.
  std::vector<nlohmann::json> unlike = runs;
  unlike[1]["speed_vs_error"]["renderer"]["rows"][1]["step"] = 2.0;
  nlohmann::json pu = pool_reports(unlike, {"a", "b", "c"});
  CHECK(pu["speed_vs_error"] == runs[0]["speed_vs_error"]);
  CHECK(pu["context"]["pooled"]["speed_vs_error"] ==
        "the first run's: b's is not alike (renderer.rows[1].step differs)");
  unlike = runs;
  unlike[2]["speed_vs_error"]["simulator"]["rows"].erase(1);
  CHECK(pool_reports(unlike, {"a", "b", "c"})["context"]["pooled"]["speed_vs_error"] ==
        "the first run's: c's is not alike (simulator.rows: another number of rows)");
  unlike = runs;
  unlike[1]["speed_vs_error"]["simulator"]["scene"] = "brain";
  CHECK(pool_reports(unlike, {"a", "b", "c"})["context"]["pooled"]["speed_vs_error"] ==
        "the first run's: b's is not alike (simulator: another scene, camera or reference)");
  unlike = runs;
  unlike[2]["speed_vs_error"] = nullptr;
  CHECK(pool_reports(unlike, {"a", "b", "c"})["context"]["pooled"]["speed_vs_error"] ==
        "the first run's: c's is not alike (it has none)");
  unlike = runs;
  unlike[0]["speed_vs_error"] = nullptr;
  pu = pool_reports(unlike, {"a", "b", "c"});
  CHECK(pu["speed_vs_error"].is_null());
  CHECK(pu["context"]["pooled"]["speed_vs_error"] == "none: the first run has none");
  // A coherence study that differs in some run: the first run's, and which run's differs.
  unlike = runs;
  unlike[1]["coherence"][0]["mean_abs_offset_difference"] = 6.0;
  pu = pool_reports(unlike, {"a", "b", "c"});
  CHECK(pu["coherence"] == runs[0]["coherence"]);
  CHECK(pu["context"]["pooled"]["coherence"] == "the first run's: b's differs");
}

TEST_CASE("Pool refuses what are not runs of the same experiments on one machine and build",
          "[compare][pool]") {
  const auto one = [](const char* date) {
    return run_report(
        {run_result("hilbert", {1.0, 1.1}, 100, 98, 102), run_result("morton", {2.0}, 50, 50, 50)}, date);
  };
  const nlohmann::json a = one("2026-01-01T00:00:00Z"), b = one("2026-01-01T01:00:00Z");
  CHECK_NOTHROW(pool_reports({a, b}, {"a", "b"}));
  CHECK_THROWS_WITH(pool_reports({a}, {"a"}), Catch::Contains("at least two"));
  auto other = b;
  other["context"]["host"] = "elsewhere";
  CHECK_THROWS_WITH(pool_reports({a, other}, {"a", "b"}),
                    Catch::Contains("b: context.host 'elsewhere' differs from a's 'h'"));
  other = b;
  other["context"]["git_commit"] = "d";
  CHECK_THROWS_WITH(pool_reports({a, other}, {"a", "b"}), Catch::Contains("context.git_commit"));
  other = b;
  other["context"]["suite"]["shard"] = "1/2";
  CHECK_THROWS_WITH(pool_reports({a, other}, {"a", "b"}), Catch::Contains("context.suite.shard"));
  other = b;
  other["results"].erase(1);
  CHECK_THROWS_WITH(pool_reports({a, other}, {"a", "b"}), Catch::Contains("b: lacks experiment"));
  CHECK_THROWS_WITH(pool_reports({other, a}, {"b", "a"}), Catch::Contains("is not in b"));
  other = b;
  other["results"][1]["layout"] = "hilbert";
  CHECK_THROWS_WITH(pool_reports({a, other}, {"a", "b"}), Catch::Contains("twice"));
  other = b;
  other["results"][0]["samples"] = 999;
  CHECK_THROWS_WITH(pool_reports({a, other}, {"a", "b"}), Catch::Contains("samples differs"));
  other = b;
  other["results"][0]["measured"]["l1d_fills"]["event"] = "EV_OTHER";
  CHECK_THROWS_WITH(pool_reports({a, other}, {"a", "b"}), Catch::Contains("counted 'EV_OTHER'"));
  other = b;
  other["partial"] = true;
  CHECK_THROWS_WITH(pool_reports({a, other}, {"a", "b"}), Catch::Contains("partial"));
  other = b;
  other["thesis"] = {{"rows", nlohmann::json::array()}};
  CHECK_THROWS_WITH(pool_reports({a, other}, {"a", "b"}), Catch::Contains("thesis"));
  const nlohmann::json p = pool_reports({a, b}, {"a", "b"});
  CHECK_THROWS_WITH(pool_reports({p, a}, {"p", "a"}), Catch::Contains("already pooled"));
  // One run given twice: a copy under another name too; a third run does not hide it.
  CHECK_THROWS_WITH(pool_reports({a, b, a}, {"a", "b", "copy"}), Catch::Contains("copy: the same run as a"));
  CHECK_THROWS_WITH(pool_reports({a, a}, {"a", "a"}), Catch::Contains("the same run"));
  // The same start with other times is another run (two machines' clocks, or runs started together).
  other = b;
  other["context"]["date"] = a["context"]["date"];
  other["results"][0]["time"]["seconds"][1] = 1.2;
  CHECK_NOTHROW(pool_reports({a, other}, {"a", "b"}));
  other["results"] = a["results"];
  CHECK_THROWS_WITH(pool_reports({a, other}, {"a", "b"}), Catch::Contains("b: the same run as a"));
}

TEST_CASE("Pooled real runs keep their simulated counts and every repetition of their software counts",
          "[compare][pool]") {
  const SuiteOptions o = tiny_suite({LayoutKind::scanline, LayoutKind::hilbert});
  std::vector<nlohmann::json> runs;
  for (int i = 0; i < 3; ++i) {
    const SuiteOutcome out = run_suite(o);
    nlohmann::json r = report(out.results);
    r["context"]["suite"]["passes"] = out.context_additions.at("suite").at("passes");
    runs.push_back(std::move(r));
  }
  const nlohmann::json p = pool_reports(runs, {"1", "2", "3"});
  REQUIRE(p["results"].size() == 2);
  CHECK(p["context"]["pooled"]["simulated_differs"].empty());  // the same rays, the same misses
  for (size_t e = 0; e < 2; ++e) {
    const nlohmann::json& r = p["results"][e];
    CHECK(r["simulated"] == runs[0]["results"][e]["simulated"]);
    CHECK(r["time"]["repetitions"] == 6);
    CHECK(r["time"]["seconds"].size() == 6);
    const double lo = r["time"]["min_s"], hi = r["time"]["max_s"], med = r["time"]["median_s"];
    CHECK(lo <= med);
    CHECK(med <= hi);
    for (const auto& run : runs) {
      CHECK(run["results"][e]["time"]["min_s"].get<double>() >= lo);
      CHECK(run["results"][e]["time"]["max_s"].get<double>() <= hi);
    }
    // task-clock, counted on this machine: each run's value kept, the pooled value their median.
    const nlohmann::json& tc = r.at("software").at("task-clock");
    REQUIRE(tc["runs"].size() == 3);
    std::vector<double> v = tc["runs"];
    for (size_t i = 0; i < 3; ++i)
      CHECK(v[i] == runs[i]["results"][e]["software"]["task-clock"]["value"].get<double>());
    CHECK(tc["value"].get<double>() == Approx(median(v)));
    CHECK(tc["time_enabled"].get<uint64_t>() > 0);
  }
}
