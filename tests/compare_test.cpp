#include "raycurve/compare.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <map>
#include <set>

#include "raycurve/analysis.hpp"
#include "raycurve/report.hpp"
#include "raycurve/sim/spec.hpp"
#include "raycurve/thesis.hpp"
#include "report_fixtures.hpp"

using namespace raycurve;
using namespace raycurve::test;

TEST_CASE("Compare flags time changes beyond noise and threshold, and any miss change", "[compare]") {
  // B: scanline 20% slower with 2% noise (slower), hilbert 20% slower with 60% noise (not flagged),
  // morton faster with fewer misses, and an experiment of its own; A has one of its own too (bricked).
  const auto [a, b] = report_pair("times");
  const Comparison c = compare_reports(a, b);
  REQUIRE(c.rows.size() == 3);
  CHECK(c.rows[0].slower);
  CHECK(c.rows[0].ratio == Approx(1.2));
  CHECK(c.rows[0].noise == Approx(0.04));
  CHECK_FALSE(c.rows[1].slower);
  CHECK(c.rows[1].noise == Approx(0.6));
  CHECK(c.rows[2].faster);
  CHECK(c.rows[2].misses_better);
  CHECK_FALSE(c.rows[2].misses_worse);
  CHECK(c.only_a.size() == 1);
  CHECK_THAT(c.only_a[0], Catch::Contains("bricked"));
  CHECK(c.only_b.size() == 1);
  CHECK(c.worse());
  // Against itself: nothing changes.
  const Comparison same = compare_reports(a, a);
  CHECK_FALSE(same.worse());
  for (const auto& r : same.rows) CHECK(r.ratio == 1.0);
  // More misses alone is worse.
  const auto [fewer, more] = report_pair("more-misses");  // morton's misses 100, then 120
  const Comparison m = compare_reports(fewer, more);
  CHECK(m.rows[0].misses_worse);
  CHECK(m.worse());
}

TEST_CASE("Compare holds like traced streams against each other: the voxels' where one traced them alone",
          "[compare]") {
  // An older report traced the voxels alone (no context.traced_loads); a newer one every load, with the
  // voxels' counts beside them.
  const auto old = report({result("hilbert", 1, 1, 1, 100)});
  auto newer = report({result("hilbert", 1, 1, 1, 140)});
  newer["context"]["traced_loads"] = "all";
  newer["results"][0]["simulated_voxels"] = {{"lru", {{"L1", {{"misses", 100}}}}}};
  for (bool old_first : {true, false}) {
    INFO((old_first ? "old, new" : "new, old"));
    const Comparison c = old_first ? compare_reports(old, newer) : compare_reports(newer, old);
    REQUIRE(c.rows.size() == 1);
    REQUIRE(c.rows[0].misses.size() == 1);
    CHECK(std::get<1>(c.rows[0].misses[0]) == 100);
    CHECK(std::get<2>(c.rows[0].misses[0]) == 100);
    CHECK_FALSE(c.rows[0].misses_worse);
    bool named = false;
    for (const ContextDifference& d : c.context) named |= d.field == "traced_loads";
    CHECK(named);
  }
  // Two reports of every load compare their full counts.
  const Comparison both = compare_reports(newer, newer);
  CHECK(std::get<1>(both.rows[0].misses[0]) == 140);
  // A newer report without the voxels' counts leaves nothing to hold against the older one's.
  auto bare = newer;
  bare["results"][0].erase("simulated_voxels");
  CHECK(compare_reports(old, bare).rows[0].misses.empty());
}

TEST_CASE("Compare names the machine, build and protocol fields in which two reports differ", "[compare]") {
  // Hosts box-a and box-b; A's repetition order round_robin, B's from before the field (back to back);
  // B's simulated hierarchy recorded, A's not.
  const auto [a, b] = report_pair("context");
  CHECK(compare_reports(a, a).context.empty());
  CHECK(compare_reports(b, b).context.empty());
  const Comparison c = compare_reports(a, b);
  REQUIRE(c.context.size() == 3);
  CHECK(c.context[0].field == "host");
  CHECK(c.context[0].a == "box-a");
  CHECK(c.context[0].b == "box-b");
  CHECK(c.context[1].field == "suite.repetition_order");
  CHECK(c.context[1].b == "back_to_back (not recorded)");
  CHECK(c.context[2].field == "simulated_hierarchy.lru.levels");
  CHECK(c.context[2].a == "-");
  CHECK(c.context[2].b == "[\"L1=32K:8:64:lru\"]");
  // Differences in context alone are not a regression.
  CHECK_FALSE(c.worse());
}

TEST_CASE("Compare matches the two reports' memory latencies by chase size and marks the rows they moved",
          "[compare]") {
  // Scanline on a 4M volume, Hilbert on an 8M one (1.8x slower in B), morton from before volume sizes
  // were kept. A in an hour when the host's L3 held 8 MB (28.3 ns before, 20 after: that run moved
  // too); B when not (110 and 130): miss_costs(1.3, 4.2, 16.5, 17.4, 28.3, 20.0) and
  // miss_costs(1.3, 4.4, 17.0, 18.0, 110.0, 130.0).
  auto [a, b] = report_pair("memory");
  const Comparison c = compare_reports(a, b);
  REQUIRE(c.memory.size() == 4);  // 24K, 220K, 4M, 8M: each size once, smallest first
  CHECK(c.memory[0].bytes == 24 << 10);
  CHECK(c.memory[0].dependent.ratio == Approx(1.0));
  CHECK_FALSE(c.memory[0].differs());
  CHECK(c.memory[1].dependent.ratio == Approx(4.4 / 4.2));
  CHECK_FALSE(c.memory[1].differs());
  // 4M: 16.5-17.4 against 17.0-18.0, the same memory.
  CHECK(c.memory[2].dependent.a_min == 16.5);
  CHECK(c.memory[2].dependent.a_max == 17.4);
  CHECK_FALSE(c.memory[2].differs());
  // 8M: beyond is the same reading as the volume's chase, so A has two readings, not three.
  CHECK(c.memory[3].dependent.a_min == 20.0);
  CHECK(c.memory[3].dependent.a_max == 28.3);
  CHECK(c.memory[3].dependent.b_min == 110.0);
  CHECK(c.memory[3].dependent.b_max == 130.0);
  CHECK(c.memory[3].dependent.ratio == Approx(120.0 / 24.15));
  CHECK(c.memory[3].differs());
  CHECK(c.memory_differs());
  REQUIRE(c.rows.size() == 3);
  CHECK(c.rows[0].memory_ratio == Approx(c.memory[2].dependent.ratio));
  CHECK_FALSE(c.rows[0].memory_differs);
  CHECK(c.rows[1].slower);
  CHECK(c.rows[1].memory_differs);
  CHECK(c.rows[1].memory_ratio == Approx(c.memory[3].dependent.ratio));
  CHECK(c.rows[2].memory_ratio == 0);  // no volume size: nothing to match
  CHECK_FALSE(c.rows[2].memory_differs);
  // A slower row stays slower: the memory explains it, it does not hide it.
  CHECK(c.worse());
  CHECK_FALSE(c.memory[3].floor.present);
  CHECK(c.rows[1].memory_floor_ratio == 0);

  // Ranges that overlap or lie within a quarter of each other do not differ; past that they do.
  b["context"]["miss_costs"] = miss_costs(1.3, 4.2, 16.5, 17.4, 24.0, 34.0);  // 34 / 28.3 = 1.2
  CHECK_FALSE(compare_reports(a, b).memory_differs());
  b["context"]["miss_costs"] = miss_costs(1.3, 4.2, 16.5, 17.4, 36.0, 37.0);  // 36 / 28.3 = 1.27
  CHECK(compare_reports(a, b).memory_differs());
  b["context"]["miss_costs"] = miss_costs(1.0, 4.2, 16.5, 17.4, 20.0, 28.3);  // 1.3 / 1.0: faster differs too
  CHECK(compare_reports(a, b).memory[0].differs());
  // A size only one report chased is not compared; a report without miss costs has none.
  b["context"]["miss_costs"]["levels"][1]["chase"]["bytes"] = 100 << 10;
  CHECK(compare_reports(a, b).memory.size() == 3);
  b["context"].erase("miss_costs");
  const Comparison none = compare_reports(a, b);
  CHECK(none.memory.empty());
  CHECK_FALSE(none.memory_differs());
  CHECK(none.rows[1].memory_ratio == 0);

  // With the overlapped floors: B's one chain five times as slow at 8 MB, its floor the same (the data
  // in the same cache, only a single chain slowed): the size differs, the row says both ratios.
  b["context"]["miss_costs"] = miss_costs(1.3, 4.2, 16.5, 17.4, 110.0, 130.0);
  const auto with_floor = [](nlohmann::json costs, double at_8m) {
    for (auto& l : costs["levels"]) l["chase"]["overlapped"] = {{"ns_per_load", 0.3}, {"chains", 8}};
    costs["beyond"]["overlapped"] = {{"ns_per_load", at_8m}, {"chains", 64}};
    for (auto& d : costs["last_level_by_data"])
      for (const char* k : {"chase", "before"})
        d[k]["overlapped"] = {{"ns_per_load", d["data_bytes"] == 8 << 20 ? at_8m : 0.9}, {"chains", 64}};
    return costs;
  };
  a["context"]["miss_costs"] = with_floor(a["context"]["miss_costs"], 1.0);
  b["context"]["miss_costs"] = with_floor(b["context"]["miss_costs"], 1.1);
  const Comparison f = compare_reports(a, b);
  REQUIRE(f.memory.size() == 4);
  CHECK(f.memory[3].floor.present);
  CHECK(f.memory[3].floor.ratio == Approx(1.1));
  CHECK_FALSE(f.memory[3].floor.differs);
  CHECK(f.memory[3].dependent.differs);
  CHECK(f.memory[3].differs());
  CHECK(f.rows[1].memory_differs);
  CHECK(f.rows[1].memory_floor_ratio == Approx(1.1));
  // The floor alone moving is a difference too.
  b["context"]["miss_costs"] = with_floor(miss_costs(1.3, 4.2, 16.5, 17.4, 28.3, 20.0), 2.0);
  const Comparison g = compare_reports(a, b);
  CHECK_FALSE(g.memory[3].dependent.differs);
  CHECK(g.memory[3].floor.differs);
  CHECK(g.rows[1].memory_differs);
}

TEST_CASE("Compare says each report's pause test beside its memory latencies", "[compare]") {
  // Hilbert on an 8M volume, the chase past the last level 20-21 ns in A and 110-125 in B; pause tests
  // at 4M in A alone (17 ns, 17.5 after a pause), and at 8M in both: A's held (20, 21), B's lost in
  // time (30, then 126 after a pause).
  const auto [a, b] = report_pair("paused");
  const Comparison c = compare_reports(a, b);
  REQUIRE(c.memory.size() == 4);
  CHECK_FALSE(c.memory[1].paused_a.present);  // no pause test inside a level
  CHECK(c.memory[2].paused_a.present);
  CHECK_FALSE(c.memory[2].paused_a.lost_in_time);
  CHECK_FALSE(c.memory[2].paused_b.present);
  CHECK(c.memory[3].paused_a.present);
  CHECK_FALSE(c.memory[3].paused_a.lost_in_time);
  CHECK(c.memory[3].paused_a.ratio == Approx(1.05));
  CHECK(c.memory[3].paused_b.lost_in_time);
  CHECK(c.memory[3].paused_b.ratio == Approx(4.2));
}

TEST_CASE("Compare shows the hardware counts both reports measured, marked where they moved", "[compare]") {
  // B's L1 demand misses: hilbert's 3x (moved), morton's within its 30% spread, scanline's under 5%,
  // and bricked's where A measured none.
  const auto [a, b] = report_pair("measured");
  const Comparison c = compare_reports(a, b);
  REQUIRE(c.rows.size() == 4);
  std::map<std::string, const ComparisonRow*> by_layout;
  for (const ComparisonRow& r : c.rows) by_layout[r.key.substr(7, r.key.find(' ', 7) - 7)] = &r;
  const ComparisonRow& h = *by_layout.at("hilbert");
  REQUIRE(h.measured.size() == 2);
  CHECK(h.measured[0].key == "l1d_demand_misses");
  CHECK(h.measured[0].ratio == Approx(3.0));
  CHECK(h.measured[0].noise == Approx(0.02));
  CHECK(h.measured[0].moved);
  CHECK(h.measured[1].key == "l2_demand_misses");
  CHECK(h.measured[1].ratio == Approx(1.02));
  CHECK_FALSE(h.measured[1].moved);
  CHECK_FALSE(by_layout.at("morton")->measured[0].moved);  // 1.2x within a 60% spread
  CHECK(by_layout.at("morton")->measured[0].noise == Approx(0.6));
  CHECK_FALSE(by_layout.at("scanline")->measured[0].moved);  // 3%, under the threshold
  CHECK(by_layout.at("bricked")->measured.empty());
  // A moved count is shown, not a reason for the exit status: nothing here is slower or missing more.
  CHECK_FALSE(c.worse());
}

TEST_CASE("Compare sets the two reports' speed against error studies side by side row by row", "[compare]") {
  // A real study (the engine's 8x8 rays, set sampling 1/1, 1/4 and 1/16 of a 48K L1 and a 1M L2, two
  // steps of two filters), given to two reports with seconds and speed-ups set by hand.
  SpeedVsErrorOptions o;
  o.width = o.height = 8;
  o.sample_every = {1, 4, 16};
  o.steps = {0.5f, 1.0f};
  o.filters = {Filter::nearest, Filter::trilinear};
  o.levels = {sim::parse_level_spec("L1=48K:12:64"), sim::parse_level_spec("L2=1M:8:64")};
  nlohmann::json a = run_report({run_result("hilbert", {1.0}, 100, 98, 102)}, "2026-01-01T00:00:00Z");
  a["speed_vs_error"] = speed_vs_error(o);
  for (auto& row : a["speed_vs_error"]["simulator"]["rows"])
    row["speedup"] = row["sample_every"].get<double>();
  for (auto& row : a["speed_vs_error"]["renderer"]["rows"]) row["seconds"] = 0.01;
  a["speed_vs_error"]["simulator"]["rows"][0]["seconds"] = 0.02;
  // B: the full simulation 1.5x slower, the 1/4 speed-up 1.02x (within the threshold), the 1/16 one 0.5x,
  // the first renderer row 3x slower, the last faster, one RMSE different.
  nlohmann::json b = a;
  auto& sim_b = b["speed_vs_error"]["simulator"]["rows"];
  auto& ren_b = b["speed_vs_error"]["renderer"]["rows"];
  sim_b[0]["seconds"] = 0.03;
  sim_b[1]["speedup"] = 4.08;
  sim_b[2]["speedup"] = 8.0;
  ren_b[0]["seconds"] = 0.03;
  ren_b[3]["seconds"] = 0.005;
  ren_b[2]["rmse"] = ren_b[2]["rmse"].get<double>() + 0.5;
  const Comparison c = compare_reports(a, b);
  CHECK(c.study.simulator.empty());
  CHECK(c.study.renderer.empty());
  CHECK(c.study.only_a.empty());
  CHECK(c.study.only_b.empty());
  REQUIRE(c.study.rows.size() == 7);
  const auto row = [&](const std::string& key) {
    const auto it = std::find_if(c.study.rows.begin(), c.study.rows.end(),
                                 [&](const StudyRow& r) { return r.part + " " + r.key == key; });
    REQUIRE(it != c.study.rows.end());
    return *it;
  };
  const StudyRow full = row("simulator 1/1");
  CHECK(full.reading == "seconds");
  CHECK(full.ratio == Approx(1.5));
  CHECK(full.moved);
  CHECK_FALSE(full.noise);  // one run each: no spread between runs
  CHECK(full.error_a == 0);
  const StudyRow quarter = row("simulator 1/4");
  CHECK(quarter.reading == "speedup");
  CHECK(quarter.a == 4.0);
  CHECK(quarter.ratio == Approx(1.02));
  CHECK_FALSE(quarter.moved);
  const StudyRow sixteenth = row("simulator 1/16");
  CHECK(sixteenth.ratio == Approx(0.5));
  CHECK(sixteenth.moved);
  // The largest relative error of the two levels, the same in both (the same trace and hierarchy).
  const double l1 = a["speed_vs_error"]["simulator"]["rows"][2]["relative_error"]["L1"],
               l2 = a["speed_vs_error"]["simulator"]["rows"][2]["relative_error"]["L2"];
  CHECK(sixteenth.error_a == std::max(l1, l2));
  CHECK(sixteenth.error_b == sixteenth.error_a);
  CHECK_FALSE(sixteenth.error_differs);
  CHECK(sixteenth.same_levels);
  CHECK(sixteenth.same_work);
  CHECK(row("renderer nearest step 0.5").ratio == Approx(3.0));
  CHECK(row("renderer nearest step 0.5").moved);
  CHECK_FALSE(row("renderer nearest step 1").moved);
  CHECK(row("renderer trilinear step 0.5").error_differs);
  CHECK(row("renderer trilinear step 0.5").error_b ==
        Approx(row("renderer trilinear step 0.5").error_a + 0.5));
  CHECK_FALSE(row("renderer trilinear step 0.5").moved);
  CHECK(row("renderer trilinear step 1").ratio == Approx(0.5));
  CHECK(row("renderer trilinear step 1").moved);
  // Shown, not counted: the experiments themselves are the same.
  CHECK_FALSE(c.worse());

  // Pooled on both sides: each row judged against the larger spread of the two reports' runs.
  nlohmann::json pa = a, pb = b;
  pa["speed_vs_error"]["simulator"]["rows"][0]["runs"] = {0.018, 0.02, 0.022};  // 20%
  pb["speed_vs_error"]["simulator"]["rows"][0]["runs"] = {0.015, 0.03, 0.045};  // 100%: 1.5x within it
  pa["speed_vs_error"]["simulator"]["rows"][2]["speedup_runs"] = {15.0, 16.0, 17.0};
  pb["speed_vs_error"]["simulator"]["rows"][2]["speedup_runs"] = {7.0, 8.0, 9.0};  // 25%: 0.5x beyond
  const Comparison p = compare_reports(pa, pb);
  const auto pooled_row = [&](const std::string& key) {
    return *std::find_if(p.study.rows.begin(), p.study.rows.end(),
                         [&](const StudyRow& r) { return r.key == key; });
  };
  REQUIRE(pooled_row("1/1").noise);
  CHECK(*pooled_row("1/1").noise == Approx(1.0));
  CHECK_FALSE(pooled_row("1/1").moved);
  REQUIRE(pooled_row("1/16").noise);
  CHECK(*pooled_row("1/16").noise == Approx(0.25));
  CHECK(pooled_row("1/16").moved);
  CHECK_FALSE(pooled_row("1/4").noise);  // neither pooled that row
  // A's runs alone are not a spread of both: the row stays judged against the threshold.
  nlohmann::json half = b;
  CHECK_FALSE(compare_reports(pa, half).study.rows[0].noise);

  // Another hierarchy in B (an L3 too, the L2's errors other): the levels both have are compared.
  nlohmann::json h = b;
  for (auto& r : h["speed_vs_error"]["simulator"]["rows"]) r["relative_error"]["L3"] = 0.0;
  h["speed_vs_error"]["simulator"]["rows"][2]["relative_error"]["L2"] = 0.9;
  const Comparison ch = compare_reports(a, h);
  CHECK_FALSE(ch.study.rows[0].same_levels);
  CHECK_FALSE(ch.study.rows[0].error_differs);
  CHECK(ch.study.rows[2].error_differs);
  CHECK(ch.study.rows[2].error_b == 0.9);
  // Another trace (more accesses), rows one report made alone, another scene, none at all.
  nlohmann::json w = b;
  w["speed_vs_error"]["simulator"]["rows"][1]["accesses"] = 1;
  w["speed_vs_error"]["simulator"]["rows"].erase(2);
  w["speed_vs_error"]["renderer"]["rows"][0]["step"] = 4.0;
  const Comparison cw = compare_reports(a, w);
  CHECK_FALSE(cw.study.rows[1].same_work);
  CHECK(cw.study.only_a == std::vector<std::string>{"simulator 1/16", "renderer nearest step 0.5"});
  CHECK(cw.study.only_b == std::vector<std::string>{"renderer nearest step 4"});
  nlohmann::json other = b;
  other["speed_vs_error"]["renderer"]["scene"] = "brain";
  const Comparison co = compare_reports(a, other);
  CHECK(co.study.simulator.empty());
  CHECK_THAT(co.study.renderer,
             Catch::StartsWith("another scene, layout, filter, camera, image or reference"));
  CHECK(co.study.rows.size() == 3);
  nlohmann::json none = b;
  none.erase("speed_vs_error");
  CHECK(compare_reports(a, none).study.simulator == "B has none");
  CHECK(compare_reports(none, a).study.renderer == "A has none");
  CHECK(compare_reports(none, none).study.simulator == "neither report has it");
  // Fields of other types (a report edited by hand): those rows are left out, nothing throws.
  nlohmann::json bad = b;
  bad["speed_vs_error"]["simulator"]["rows"][0]["seconds"] = "fast";
  bad["speed_vs_error"]["simulator"]["rows"][1]["sample_every"] = -4;
  bad["speed_vs_error"]["renderer"]["rows"] = 7;
  const Comparison cb = compare_reports(a, bad);
  CHECK(cb.study.rows.size() == 1);
  CHECK(cb.study.renderer == "B's rows are not a list");
}

TEST_CASE("Compare matches two thesis sweeps row by row and counts more misses only where alike",
          "[compare]") {
  // A real sweep: the engine, scanline and Hilbert, straight and scattered rays, 1K..4K 1- and 2-way.
  ThesisOptions o;
  o.scenes = {"engine"};
  o.layouts = {LayoutKind::scanline, LayoutKind::hilbert};
  o.filters = {Filter::trilinear};
  o.rays = {RayModel::straight, RayModel::scatter};
  o.cameras = {3};
  o.width = o.height = 6;
  o.sweep = "sizes=1K..4K,ways=1,2,line=16";
  o.threads = 2;
  nlohmann::json a = report(nlohmann::json::array());
  a["thesis"] = run_thesis(o).thesis;
  REQUIRE(a["thesis"]["rows"].size() == 24);
  // The same sweep again: nothing changed, every row matched, the claims the same.
  const Comparison same = compare_reports(a, a);
  CHECK(same.thesis.why.empty());
  CHECK(same.thesis.settings.empty());
  CHECK(same.thesis.matched == 24);
  CHECK(same.thesis.changed.empty());
  CHECK(same.thesis.more_misses + same.thesis.fewer_misses == 0);
  REQUIRE(same.thesis.cells.size() == 2 * 3);  // two layouts at three sizes
  CHECK(same.thesis.cells[0].layout == "scanline");
  CHECK(same.thesis.cells[0].cache_bytes == 1024);
  CHECK(same.thesis.cells[0].rows == 4);  // two ray models x two associativities
  CHECK(same.thesis.cells[5].layout == "hilbert");
  CHECK(same.thesis.cells[5].cache_bytes == 4096);
  for (const auto& c : same.thesis.cells) CHECK(c.median == 1.0);
  REQUIRE_FALSE(same.thesis.claims.empty());
  for (const auto& c : same.thesis.claims) CHECK(c.a == c.b);
  CHECK_FALSE(same.worse());
  // B: one Hilbert row with twice the misses, one scanline row with half: the same settings, so the
  // first is a change of the code, counted as worse; each is listed.
  nlohmann::json b = a;
  size_t hilbert = 0, scanline = 0;
  for (size_t i = 0; i < b["thesis"]["rows"].size(); ++i) {
    const auto& r = b["thesis"]["rows"][i];
    if (r["layout"] == "hilbert" && r["cache_bytes"] == 2048 && r["misses"].get<uint64_t>() > 0) hilbert = i;
    if (r["layout"] == "scanline" && r["cache_bytes"] == 4096 && r["misses"].get<uint64_t>() > 1)
      scanline = i;
  }
  auto& rh = b["thesis"]["rows"][hilbert];
  rh["misses"] = 2 * rh["misses"].get<uint64_t>();
  rh["misses_per_filter_application"] = 2 * rh["misses_per_filter_application"].get<double>();
  auto& rs = b["thesis"]["rows"][scanline];
  rs["misses"] = rs["misses"].get<uint64_t>() / 2;
  rs["misses_per_filter_application"] = rs["misses"].get<double>() / rs["filter_applications"].get<double>();
  b["thesis"]["claims"][0]["holds"] =
      !a["thesis"]["claims"][0]["holds"].is_boolean() || !a["thesis"]["claims"][0]["holds"].get<bool>();
  const Comparison c = compare_reports(a, b);
  CHECK(c.thesis.more_misses == 1);
  CHECK(c.thesis.fewer_misses == 1);
  REQUIRE(c.thesis.changed.size() == 2);
  CHECK_THAT(c.thesis.changed[0].key + " | " + c.thesis.changed[1].key,
             Catch::Contains("engine hilbert trilinear") && Catch::Contains(" 2K ") &&
                 Catch::Contains("engine scanline trilinear") && Catch::Contains(" 4K "));
  const auto cell = [&](const char* layout, uint64_t bytes) {
    return *std::find_if(c.thesis.cells.begin(), c.thesis.cells.end(), [&](const ThesisComparison::Cell& x) {
      return x.layout == layout && x.cache_bytes == bytes;
    });
  };
  CHECK(cell("hilbert", 2048).max == Approx(2.0));
  CHECK(cell("hilbert", 2048).min == 1.0);
  CHECK(cell("hilbert", 1024).max == 1.0);
  CHECK(cell("scanline", 4096).min < 0.75);
  CHECK(c.thesis.claims[0].a != c.thesis.claims[0].b);
  CHECK(c.thesis.worse());
  CHECK(c.worse());
  // Other settings (denser rays): other experiments, shown and not counted; nothing listed as changed.
  nlohmann::json denser = b;
  denser["thesis"]["images"]["engine"] = {96, 96};
  const Comparison d = compare_reports(a, denser);
  REQUIRE(d.thesis.settings.size() == 1);
  CHECK(d.thesis.settings[0].field == "thesis.images");
  CHECK(d.thesis.settings[0].a == R"({"engine":[6,6]})");
  CHECK(d.thesis.more_misses == 1);
  CHECK(d.thesis.changed.empty());
  CHECK_FALSE(d.worse());
  // Rows one sweep has alone; none at all; a suite run against a sweep.
  nlohmann::json fewer = a;
  fewer["thesis"]["rows"].erase(0);
  fewer["thesis"]["rows"].erase(0);
  CHECK(compare_reports(a, fewer).thesis.only_a == 2);
  CHECK(compare_reports(fewer, a).thesis.only_b == 2);
  CHECK(compare_reports(fewer, a).thesis.matched == 22);
  const nlohmann::json suite = report(nlohmann::json::array({result("hilbert", 1.0, 0.9, 1.1, 10)}));
  CHECK(compare_reports(a, suite).thesis.why == "B has none");
  CHECK(compare_reports(suite, a).thesis.why == "A has none");
  CHECK(compare_reports(suite, suite).thesis.why == "neither report has one");
  // Rows of other types (a report edited by hand) are left out; nothing throws.
  nlohmann::json bad = a;
  bad["thesis"]["rows"][0]["cache_bytes"] = "big";
  bad["thesis"]["rows"][1]["misses_per_filter_application"] = "many";
  bad["thesis"]["rows"][1].erase("misses");
  bad["thesis"]["claims"] = 3;
  const Comparison cb = compare_reports(a, bad);
  CHECK(cb.thesis.matched == 22);
  CHECK(cb.thesis.only_a == 1);
  for (const auto& x : cb.thesis.claims) CHECK(x.b == "-");
  bad["thesis"]["rows"] = "none";
  CHECK(compare_reports(a, bad).thesis.why == "B's thesis.rows is not a list");
}

namespace {

// Results of two layouts whose times are made of known costs (ns per sample by layout, 4 ns per L1 miss,
// 60 per L2 miss) with a varied part of a few percent, so that the free fit has standard errors; one per
// step, on a 4M volume.
nlohmann::json priced_results(double scanline_ns, double hilbert_ns, const char* filter = "trilinear") {
  nlohmann::json results = nlohmann::json::array();
  for (int i = 0; i < 8; ++i)
    for (const char* layout : {"scanline", "hilbert"}) {
      const bool h = std::string(layout) == "hilbert";
      const double samples = 2e4 * (i + 1), l1 = 400.0 * ((i * 7 + h) % 6 + 1),
                   l2 = 30.0 * ((i * 5 + 3 * h) % 7 + 1), wobble = 1 + 0.03 * ((i * 3 + h) % 5 - 2);
      const double t = 1e-9 * wobble * ((h ? hilbert_ns : scanline_ns) * samples + 4 * l1 + 60 * l2);
      nlohmann::json r = result(layout, t, t, t, uint64_t(l1));
      r["filter"] = filter;
      r["step"] = 0.25 * (i + 1);
      r["samples"] = samples;
      r["simulated"]["lru"]["L2"] = {{"misses", uint64_t(l2)}};
      results.push_back(on_volume(r, 4 << 20));
    }
  return results;
}

// A report of such results with the cost model run computes from them and the prices of its context
// (with overlapped floors, so that every calibrated model is there).
nlohmann::json priced_report(nlohmann::json results) {
  nlohmann::json r = report(results);
  // The prices as latency.hpp writes them: each level's dependent and overlapped cost of a miss, and
  // the last level's at the volume's size.
  r["context"]["miss_costs"] = fixture("reports/priced-miss-costs.json");
  r["cost_model"] = cost_model(r["results"], r["context"]["miss_costs"]);
  return r;
}

const CostModelComparison::Cost* find_cost(const CostModelComparison& m, const std::string& model,
                                           const std::string& what) {
  for (const auto& c : m.costs)
    if (c.model == model && c.what == what) return &c;
  return nullptr;
}

}  // namespace

TEST_CASE("Compare sets the two cost models side by side and judges the costs with standard errors",
          "[compare]") {
  const nlohmann::json a = priced_report(priced_results(30, 45));
  REQUIRE(a["cost_model"]["fits"][0]["fit"].is_object());
  REQUIRE(a["cost_model"]["calibrated"].contains("fits"));
  REQUIRE(a["cost_model"]["calibrated"].contains("bounded"));

  // Against itself: every model and price matched, every ratio 1, nothing differs.
  const CostModelComparison same = compare_reports(a, a).cost_model;
  CHECK(same.why.empty());
  CHECK(same.settings.empty());
  CHECK(same.only_a.empty());
  CHECK(same.only_b.empty());
  std::set<std::string> models;
  for (const auto& f : same.fits) models.insert(f.model + (f.filter.empty() ? "" : " " + f.filter));
  CHECK(models == std::set<std::string>{"fitted trilinear", "calibrated", "calibrated trilinear",
                                        "overlapped", "overlapped trilinear", "bounded trilinear",
                                        "by volume size"});
  // The run's volumes were all priced by the one chase past the last level: those fits repeat calibrated's.
  for (const auto& f : same.fits)
    if (f.model == "by volume size") CHECK_THAT(f.note, Catch::Contains("repeat calibrated"));
  CHECK(same.judged() == 4);  // the free fit's two layouts and two prices
  CHECK(same.differing() == 0);
  for (const auto& c : same.costs) {
    CHECK(c.a == c.b);
    if (c.a > 0) CHECK(c.ratio == Approx(1.0));
  }
  const auto* scan = find_cost(same, "fitted", "scanline ns per sample");
  REQUIRE(scan);
  CHECK(scan->a == Approx(30).epsilon(0.1));
  CHECK(scan->se_a);
  CHECK(scan->share_a);
  const auto* l1 = find_cost(same, "calibrated", "L1 ns per miss");
  REQUIRE(l1);
  CHECK_FALSE(l1->se_a);
  CHECK(l1->a == 4.0);
  const auto* last = find_cost(same, "by volume size", "last level at 4M");
  REQUIRE(last);

  // B: Hilbert's samples twice as dear. Its free fit's cost differs beyond two standard errors; the
  // calibrated fits show it (about 2x) and judge nothing; scanline does not move.
  const nlohmann::json b = priced_report(priced_results(30, 90));
  const CostModelComparison m = compare_reports(a, b).cost_model;
  const auto* hilbert = find_cost(m, "fitted", "hilbert ns per sample");
  REQUIRE(hilbert);
  CHECK(hilbert->ratio);
  CHECK(*hilbert->ratio == Approx(2).epsilon(0.15));
  CHECK(hilbert->differs);
  CHECK_FALSE(find_cost(m, "fitted", "scanline ns per sample")->differs);
  const auto* calibrated = find_cost(m, "calibrated", "hilbert ns per sample");
  REQUIRE(calibrated);
  CHECK(*calibrated->ratio == Approx(2).epsilon(0.15));
  CHECK_FALSE(calibrated->differs);
  CHECK(m.differing() >= 1);
  // Shown, not counted: with A's times and B's cost model, nothing is worse.
  nlohmann::json model_only = a;
  model_only["cost_model"] = b["cost_model"];
  CHECK(compare_reports(a, model_only).cost_model.differing() == m.differing());
  CHECK_FALSE(compare_reports(a, model_only).worse());

  // Misses measured on one side, simulated on the other: the free fits price other misses, not judged.
  nlohmann::json measured = b;
  measured["cost_model"]["misses"] = "measured";
  const CostModelComparison other = compare_reports(a, measured).cost_model;
  REQUIRE(other.settings.size() == 1);
  CHECK(other.settings[0].field == "cost_model.misses");
  CHECK(other.differing() == 0);

  // A filter one side lacks; a model one side lacks; a fit that could not fit.
  nlohmann::json more = a;
  more["results"] = priced_results(30, 45);
  for (const auto& r : priced_results(20, 25, "nearest")) more["results"].push_back(r);
  more["cost_model"] = cost_model(more["results"], more["context"]["miss_costs"]);
  more["cost_model"]["calibrated"].erase("bounded");
  const CostModelComparison wider = compare_reports(a, more).cost_model;
  CHECK(std::count(wider.only_b.begin(), wider.only_b.end(), "fitted nearest") == 1);
  CHECK(std::count(wider.only_b.begin(), wider.only_b.end(), "calibrated nearest") == 1);
  CHECK(std::count(wider.only_a.begin(), wider.only_a.end(), "bounded") == 1);
  nlohmann::json unfit = a;
  unfit["cost_model"]["fits"][0]["fit"] = nullptr;
  unfit["cost_model"]["fits"][0]["reason"] = "no more results than coefficients (4)";
  const CostModelComparison none = compare_reports(a, unfit).cost_model;
  for (const auto& f : none.fits)
    if (f.model == "fitted") {
      CHECK(f.r2_a);
      CHECK_FALSE(f.r2_b);
      CHECK(f.reason_b == "no more results than coefficients (4)");
    }
  CHECK_FALSE(find_cost(none, "fitted", "ns per L1 miss"));

  // Levels that did not hold their own chase are named beside the shared prices; none named, no note.
  for (const auto& f : same.fits)
    if (f.model == "calibrated") CHECK(f.note.empty());
  nlohmann::json lost = a;
  lost["cost_model"]["calibrated"]["levels_not_held"] = {"L2"};
  for (const auto& f : compare_reports(a, lost).cost_model.fits)
    if (f.model == "calibrated" && f.filter.empty()) CHECK(f.note == "levels not held: A -, B [\"L2\"]");
  // Prices by volume size in ascending order of size, a key that is not a size skipped.
  nlohmann::json sizes = a;
  auto& by = sizes["cost_model"]["calibrated"]["by_volume_size"]["last_level_ns_per_miss_by_data_bytes"];
  by = {{"8388608", 30.0}, {"4194304", 20.0}, {"x", 1.0}};
  const CostModelComparison ordered = compare_reports(sizes, sizes).cost_model;
  std::vector<std::string> order;
  for (const auto& c : ordered.costs)
    if (c.model == "by volume size" && c.filter.empty()) order.push_back(c.what);
  CHECK(order == std::vector<std::string>{"last level at 4M", "last level at 8M"});

  // Neither, one side, and fields of the wrong type: said, never a throw.
  nlohmann::json bare = a;
  bare.erase("cost_model");
  CHECK(compare_reports(bare, bare).cost_model.why == "neither report has one");
  CHECK(compare_reports(bare, a).cost_model.why == "A has none");
  CHECK(compare_reports(a, bare).cost_model.why == "B has none");
  nlohmann::json odd = a;
  odd["cost_model"]["fits"] = "many";
  odd["cost_model"]["calibrated"]["fits"][0]["layouts"]["hilbert"] = 3;
  odd["cost_model"]["calibrated"]["fits"][0]["layouts"]["scanline"]["ns_per_sample"] = "fast";
  odd["cost_model"]["calibrated"]["ns_per_miss"] = {{"L1", "x"}, {"L2", 1.0}};
  odd["cost_model"]["calibrated"]["overlapped"] = 7;
  const CostModelComparison bad = compare_reports(a, odd).cost_model;
  CHECK(std::count(bad.only_a.begin(), bad.only_a.end(), "fitted") == 1);
  CHECK(std::count(bad.only_a.begin(), bad.only_a.end(), "overlapped") == 1);
  CHECK_FALSE(find_cost(bad, "calibrated", "hilbert ns per sample"));
  CHECK_FALSE(find_cost(bad, "calibrated", "scanline ns per sample"));
  CHECK_FALSE(find_cost(bad, "calibrated", "L1 ns per miss"));
  CHECK(find_cost(bad, "calibrated", "L2 ns per miss"));
  odd["cost_model"] = "none";
  CHECK(compare_reports(a, odd).cost_model.why == "B has none");
}
