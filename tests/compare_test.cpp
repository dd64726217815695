#include "raycurve/compare.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <set>

#include "raycurve/analysis.hpp"
#include "raycurve/error.hpp"
#include "raycurve/latency.hpp"
#include "raycurve/report.hpp"
#include "raycurve/sim/spec.hpp"
#include "raycurve/statistics.hpp"
#include "raycurve/suite.hpp"
#include "raycurve/thesis.hpp"

using namespace raycurve;

namespace {

nlohmann::json result(const char* layout, double median, double min, double max, uint64_t l1) {
  return {{"scene", "engine"},
          {"layout", layout},
          {"voxel", "f32"},
          {"filter", "trilinear"},
          {"gradient", "central"},
          {"rays", "straight"},
          {"cameras", {0, 6}},
          {"image", {16, 16}},
          {"step", 1.0},
          {"time", {{"median_s", median}, {"min_s", min}, {"max_s", max}, {"repetitions", 3}}},
          {"simulated", {{"lru", {{"L1", {{"misses", l1}}}}}}}};
}

nlohmann::json report(nlohmann::json results, const std::string& shard = "0/1") {
  return {{"schema", kReportSchema},
          {"context", {{"suite", {{"shard", shard}}}}},
          {"partial", false},
          {"results", results}};
}

// A real run small enough for a test: the engine, 4x4 rays from one camera, two repetitions, without the
// load-latency chases (most of a short run's time; these tests read no miss costs).
SuiteOptions tiny_suite(std::vector<LayoutKind> layouts) {
  SuiteOptions o;
  o.scenes = {"engine"};
  o.layouts = std::move(layouts);
  o.filters = {Filter::trilinear};
  o.rays = {RayModel::straight};
  o.cameras = {0};
  o.width = o.height = 4;
  o.repetitions = 2;
  o.analysis = false;
  o.chases = false;
  return o;
}

std::string write_temp(const std::string& name, const std::string& text) {
  const auto p = std::filesystem::temp_directory_path() / ("raycurve-compare-" + name);
  std::ofstream(p) << text;
  return p.string();
}

}  // namespace

TEST_CASE("Compare flags time changes beyond noise and threshold, and any miss change", "[compare]") {
  const auto a = report({result("scanline", 1.0, 0.98, 1.02, 100), result("hilbert", 1.0, 0.7, 1.3, 100),
                         result("morton", 1.0, 1.0, 1.0, 100), result("bricked", 1.0, 1.0, 1.0, 100)});
  const auto b = report({result("scanline", 1.2, 1.19, 1.21, 100),  // 20% slower, 2% noise: slower
                         result("hilbert", 1.2, 1.1, 1.3, 100),     // 20% slower, 60% noise: not flagged
                         result("morton", 0.5, 0.5, 0.5, 90),       // faster, fewer misses
                         result("vessels-only", 1.0, 1.0, 1.0, 1)});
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
  const Comparison m =
      compare_reports(report({result("morton", 1, 1, 1, 100)}), report({result("morton", 1, 1, 1, 120)}));
  CHECK(m.rows[0].misses_worse);
  CHECK(m.worse());
  CHECK(to_json(m).at("worse") == true);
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
  nlohmann::json a = report({result("morton", 1, 1, 1, 100)}), b = a;
  CHECK(compare_reports(a, b).context.empty());
  a["context"]["host"] = "box-a";
  b["context"]["host"] = "box-b";
  a["context"]["suite"]["repetition_order"] = "round_robin";  // b's predates the field: back to back
  b["context"]["simulated_hierarchy"] = {{"lru", {{"levels", {"L1=32K:8:64:lru"}}}}};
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
  const nlohmann::json j = to_json(c);
  REQUIRE(j.at("context_differences").size() == 3);
  CHECK(j["context_differences"][0] == nlohmann::json({{"field", "host"}, {"a", "box-a"}, {"b", "box-b"}}));
  // Differences in context alone are not a regression.
  CHECK_FALSE(c.worse());
}

namespace {

nlohmann::json chase(uint64_t bytes, double ns) {
  return {{"bytes", bytes}, {"loads", 1 << 20}, {"ns_per_load", ns}, {"ns_min", ns}, {"ns_max", ns}};
}

// A context's miss costs as run writes them: two levels' chases, and past the last level at two volume
// sizes, each before and after; the larger is also `beyond`.
nlohmann::json miss_costs(double l1, double l2, double past_4m_before, double past_4m, double past_8m_before,
                          double past_8m) {
  return {{"levels",
           {{{"level", "L1"}, {"chase", chase(24 << 10, l1)}},
            {{"level", "L2"}, {"chase", chase(220 << 10, l2)}}}},
          {"beyond", chase(8 << 20, past_8m)},
          {"last_level_by_data",
           {{{"data_bytes", uint64_t{4} << 20},
             {"chase", chase(4 << 20, past_4m)},
             {"before", chase(4 << 20, past_4m_before)}},
            {{"data_bytes", 8 << 20},
             {"chase", chase(8 << 20, past_8m)},
             {"before", chase(8 << 20, past_8m_before)}}}}};
}

nlohmann::json on_volume(nlohmann::json r, uint64_t bytes) {
  r["volume_memory"] = {{"bytes", bytes}, {"huge_page_bytes", bytes}};
  return r;
}

}  // namespace

TEST_CASE("Compare matches the two reports' memory latencies by chase size and marks the rows they moved",
          "[compare]") {
  nlohmann::json a = report({on_volume(result("scanline", 1.0, 1.0, 1.0, 100), 4 << 20),
                             on_volume(result("hilbert", 1.0, 1.0, 1.0, 100), 8 << 20),
                             result("morton", 1.0, 1.0, 1.0, 100)});  // from before volume sizes were kept
  nlohmann::json b = report({on_volume(result("scanline", 1.0, 1.0, 1.0, 100), 4 << 20),
                             on_volume(result("hilbert", 1.8, 1.8, 1.8, 100), 8 << 20),
                             result("morton", 1.0, 1.0, 1.0, 100)});
  // A in an hour when the host's L3 held 8 MB (28 ns before, 20 after: that run moved too); B when not.
  a["context"]["miss_costs"] = miss_costs(1.3, 4.2, 16.5, 17.4, 28.3, 20.0);
  b["context"]["miss_costs"] = miss_costs(1.3, 4.4, 17.0, 18.0, 110.0, 130.0);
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
  const nlohmann::json j = to_json(c);
  CHECK(j.at("memory_differs") == true);
  REQUIRE(j.at("memory").size() == 4);
  CHECK(j["memory"][3].at("bytes") == 8 << 20);
  CHECK(j["memory"][3].at("differs") == true);
  CHECK(j["memory"][3].at("dependent").at("b_ns_max") == 130.0);
  CHECK(j["memory"][3].at("floor").is_null());  // neither report has overlapped chases
  CHECK_FALSE(c.memory[3].floor.present);
  CHECK(c.rows[1].memory_floor_ratio == 0);
  CHECK(j["rows"][1].at("memory_differs") == true);
  CHECK(j["rows"][2].at("memory_ratio").is_null());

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
  CHECK(to_json(f)["memory"][3]["floor"].at("ratio") == Approx(1.1));
  // The floor alone moving is a difference too.
  b["context"]["miss_costs"] = with_floor(miss_costs(1.3, 4.2, 16.5, 17.4, 28.3, 20.0), 2.0);
  const Comparison g = compare_reports(a, b);
  CHECK_FALSE(g.memory[3].dependent.differs);
  CHECK(g.memory[3].floor.differs);
  CHECK(g.rows[1].memory_differs);
  // A floor that is not a positive number is refused, naming the field.
  b["context"]["miss_costs"]["beyond"]["overlapped"]["ns_per_load"] = "fast";
  const std::string path = write_temp("floor.json", b.dump());
  CHECK_THROWS_WITH(read_report(path),
                    Catch::Contains("context.miss_costs.beyond.overlapped is not a floor"));
}

TEST_CASE("Compare says each report's pause test beside its memory latencies", "[compare]") {
  const auto paused = [](uint64_t bytes, double no_pause, double after) {
    PauseTest t;
    t.bytes = bytes, t.lines = bytes / 64, t.loads = 2 * t.lines;
    PausedReading r0, r1;
    r0.ns_per_load = no_pause;
    r1.requested_ns = r1.pause_ns = 100, r1.steps = 200, r1.ns_per_load = after;
    t.readings = {r0, r1};
    judge(t);
    return to_json(t);
  };
  nlohmann::json a = report({on_volume(result("hilbert", 1.0, 1.0, 1.0, 100), 8 << 20)});
  nlohmann::json b = report({on_volume(result("hilbert", 1.0, 1.0, 1.0, 100), 8 << 20)});
  a["context"]["miss_costs"] = miss_costs(1.3, 4.2, 16.5, 17.4, 20.0, 21.0);
  b["context"]["miss_costs"] = miss_costs(1.3, 4.2, 16.5, 17.4, 110.0, 125.0);
  a["context"]["miss_costs"]["last_level_by_data"][0]["paused"] = paused(4 << 20, 17.0, 17.5);   // A only
  a["context"]["miss_costs"]["last_level_by_data"][1]["paused"] = paused(8 << 20, 20.0, 21.0);   // held
  b["context"]["miss_costs"]["last_level_by_data"][1]["paused"] = paused(8 << 20, 30.0, 126.0);  // lost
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
  const nlohmann::json j = to_json(c);
  CHECK(j["memory"][3].at("paused").at("b").at("lost_in_time") == true);
  CHECK(j["memory"][3]["paused"].at("a").at("ratio") == Approx(1.05));
  CHECK(j["memory"][2]["paused"].at("b").is_null());
  CHECK(j["memory"][0]["paused"].at("a").is_null());
  // A pause test that is not one, or not of its chase's size, is refused naming the field.
  nlohmann::json bad = b;
  bad["context"]["miss_costs"]["last_level_by_data"][1]["paused"]["ratio"] = "slow";
  CHECK_THROWS_WITH(read_report(write_temp("paused.json", bad.dump())),
                    Catch::Contains("context.miss_costs.last_level_by_data[1].paused is not a pause test"));
  bad = b;
  bad["context"]["miss_costs"]["last_level_by_data"][1]["paused"]["bytes"] = 4 << 20;
  CHECK_THROWS_WITH(read_report(write_temp("paused.json", bad.dump())),
                    Catch::Contains("last_level_by_data[1].paused is not of the chase's size"));
  bad["context"]["miss_costs"]["last_level_by_data"][1]["paused"] = 3;
  CHECK_THROWS_WITH(read_report(write_temp("paused.json", bad.dump())),
                    Catch::Contains("last_level_by_data[1].paused is not a pause test"));
}

TEST_CASE("Reports are checked when read: each problem named with the file", "[compare]") {
  CHECK_THROWS_WITH(read_report("/nonexistent/r.json"), Catch::Contains("cannot open"));
  CHECK_THROWS_WITH(read_report(write_temp("a.json", "{not json")), Catch::Contains("not JSON"));
  CHECK_THROWS_WITH(read_report(write_temp("b.json", "{}")), Catch::Contains("no \"schema\""));
  CHECK_THROWS_WITH(read_report(write_temp("c.json", R"({"schema":"other/2","results":[]})")),
                    Catch::Contains("expected a raycurve report ('raycurve-report/1')"));
  CHECK_THROWS_WITH(read_report(write_temp("n.json", R"({"schema":"raycurve-report/2","results":[]})")),
                    Catch::Contains("n.json: schema 'raycurve-report/2' is of a newer raycurve"));
  CHECK_THROWS_WITH(read_report(write_temp("o.json", R"({"schema":"raycurve-report/0","results":[]})")),
                    Catch::Contains("expected a raycurve report"));
  CHECK_THROWS_WITH(
      read_report(write_temp("d.json", R"({"schema":"raycurve-report/1","context":{},"results":[{}]})")),
      Catch::Contains("results[0]"));
  const struct {
    const char* text;
    const char* named;
  } bad[] = {
      {R"({"schema":"raycurve-report/1","results":[]})", "\"context\" is missing"},
      {R"({"schema":"raycurve-report/1","context":[],"results":[]})",
       "\"context\" is missing or not an object"},
      {R"({"schema":"raycurve-report/1","context":{},"partial":"no","results":[]})",
       "\"partial\" is not true"},
      {R"({"schema":"raycurve-report/1","context":{"suite":{"shard":1}},"results":[]})",
       "context.suite.shard is not a string"},
      {R"({"schema":"raycurve-report/1","context":{},"thesis":{"shard":"0/2"},"results":[]})",
       "thesis.rows is missing"},
      {R"({"schema":"raycurve-report/1","context":{},"thesis":{"shard":0,"rows":[]},"results":[]})",
       "thesis.shard is not a string"},
      {R"({"schema":"raycurve-report/1","context":{"miss_costs":[]},"results":[]})",
       "context.miss_costs is not an object"},
      {R"({"schema":"raycurve-report/1","context":{"miss_costs":{"levels":{}}},"results":[]})",
       "context.miss_costs.levels is not a list"},
      {R"({"schema":"raycurve-report/1","context":{"miss_costs":{"levels":[{"level":"L1"}]}},"results":[]})",
       "context.miss_costs.levels[0] has no chase"},
      {R"({"schema":"raycurve-report/1","context":{"miss_costs":{"levels":[{"chase":{"bytes":-1,"ns_per_load":1}}]}},"results":[]})",
       "context.miss_costs.levels[0].chase is not a chase"},
      {R"({"schema":"raycurve-report/1","context":{"miss_costs":{"beyond":{"bytes":64,"ns_per_load":0}}},"results":[]})",
       "context.miss_costs.beyond is not a chase"},
      {R"({"schema":"raycurve-report/1","context":{"miss_costs":{"last_level_by_data":[{"chase":{"bytes":64,"ns_per_load":2}}]}},"results":[]})",
       "context.miss_costs.last_level_by_data[0] lacks data_bytes"},
      {R"({"schema":"raycurve-report/1","context":{"miss_costs":{"last_level_by_data":[{"data_bytes":8,"chase":{"bytes":64,"ns_per_load":2},"before":{"bytes":128,"ns_per_load":2}}]}},"results":[]})",
       "context.miss_costs.last_level_by_data[0].before is not of the chase's size"},
      {R"({"schema":"raycurve-report/1","context":{"miss_costs":{"last_level_by_data":[{"data_bytes":8,"chase":{"bytes":64,"ns_per_load":"slow"}}]}},"results":[]})",
       "context.miss_costs.last_level_by_data[0].chase is not a chase"},
  };
  for (const auto& b : bad) {
    INFO(b.text);
    const std::string path = write_temp("top.json", b.text);
    CHECK_THROWS_WITH(read_report(path), Catch::Contains(path) && Catch::Contains(b.named));
  }
  const std::string ok = write_temp("e.json", report({result("morton", 1, 1, 1, 1)}).dump());
  CHECK(read_report(ok).at("results").size() == 1);
}

TEST_CASE("Every field that compare and merge read is checked for its type, and named", "[compare]") {
  const nlohmann::json good = result("morton", 1, 0.5, 2, 100);
  const struct {
    const char* pointer;  // JSON pointer into the result
    nlohmann::json value;
    const char* named;
  } bad[] = {
      {"/simulated/lru/L1/misses", -5, "results[1].simulated.lru.L1.misses is not a count"},
      {"/simulated/lru/L1/misses", 1.5, "simulated.lru.L1.misses is not a count"},
      {"/simulated/lru/L1/misses", "many", "simulated.lru.L1.misses is not a count"},
      {"/simulated/lru", 3, "simulated.lru is not an object of cache levels"},
      {"/time/min_s", "fast", "time.min_s is not a time"},
      {"/time/max_s", -1.0, "time.max_s is not a time"},
      {"/image", nlohmann::json::array({16, "x"}), "image is not [width, height]"},
      {"/image", nlohmann::json::array({16}), "image is not [width, height]"},
      {"/cameras", nlohmann::json::array({0, -1}), "cameras is not a list"},
      {"/cameras", 4, "cameras is not a list"},
      {"/step", "one", "step is not a number"},
      {"/layout", 7, "layout is not a string"},
      {"/volume_memory", 5, "volume_memory.bytes is not a count"},
      {"/volume_memory", {{"bytes", -5}}, "volume_memory.bytes is not a count"},
      {"/measured", 5, "measured is not an object of counter values"},
      {"/measured/l1d_fills", 3, "measured.l1d_fills is not a counter value"},
      {"/measured/l1d_fills/value", -1, "measured.l1d_fills.value is not a count"},
      {"/measured/l1d_fills/max", "lots", "measured.l1d_fills.max is not a count"},
  };
  for (const auto& b : bad) {
    nlohmann::json r = good;
    r[nlohmann::json::json_pointer(b.pointer)] = b.value;
    INFO(b.pointer << " = " << b.value.dump());
    const std::string path = write_temp("typed.json", report({good, r}).dump());
    CHECK_THROWS_AS(read_report(path), InputError);
    CHECK_THROWS_WITH(read_report(path), Catch::Contains(path) && Catch::Contains(b.named));
  }
  // What a run writes where it could not simulate or measure, and notes beside the counts, are not errors.
  nlohmann::json r = good;
  r["measured"] = nullptr;
  r["simulated"]["plru"] = nullptr;
  r["simulated"]["lru"]["notes"] = "L3 not simulated";
  CHECK(read_report(write_temp("typed.json", report({good, r}).dump())).at("results").size() == 2);
}

TEST_CASE("Merged shards equal the whole run, in its order", "[compare]") {
  const SuiteOptions o = tiny_suite({LayoutKind::scanline, LayoutKind::morton, LayoutKind::hilbert});
  auto as_report = [](const SuiteOutcome& out, const std::string& shard) {
    nlohmann::json r = report(out.results, shard);
    r["context"]["suite"]["passes"] = out.context_additions.at("suite").at("passes");
    return r;
  };
  const SuiteOutcome whole = run_suite(o);
  std::vector<nlohmann::json> shards;
  for (uint32_t i = 0; i < 2; ++i) {
    SuiteOptions s = o;
    s.shard = i;
    s.shards = 2;
    shards.push_back(as_report(run_suite(s), std::to_string(i) + "/2"));
  }
  const auto merged = merge_reports({shards[1], shards[0]}, {"s1", "s0"});
  REQUIRE(merged["results"].size() == whole.results.size());
  for (size_t i = 0; i < whole.results.size(); ++i) {
    CHECK(merged["results"][i]["layout"] == whole.results[i]["layout"]);
    CHECK(merged["results"][i]["simulated"] == whole.results[i]["simulated"]);  // deterministic
  }
  CHECK(merged["partial"] == false);
  CHECK(merged["context"]["merged"]["present"] == 2);
  // Each shard's round robin (shard 0: scanline and hilbert, shard 1: morton alone, which has none),
  // marked with its shard.
  const auto& passes = merged["context"]["suite"]["passes"];
  REQUIRE(passes.size() == 1);
  CHECK(passes[0]["shard"] == "0/2");
  CHECK(passes[0]["layouts"] == nlohmann::json({"scanline", "hilbert"}));
  CHECK(passes[0]["factors"].size() == 2);
  // A missing shard: partial, and named.
  const auto half = merge_reports({shards[0]}, {"s0"});
  CHECK(half["partial"] == true);
  CHECK(half["context"]["merged"]["missing"] == nlohmann::json::array({"1"}));
  // Refused: the same shard twice; shards of different counts; a bad shard string.
  CHECK_THROWS_WITH(merge_reports({shards[0], shards[0]}, {"x", "y"}), Catch::Contains("given twice"));
  CHECK_THROWS_WITH(merge_reports({shards[0], report({}, "0/3")}, {"x", "y"}), Catch::Contains("shard of 3"));
  CHECK_THROWS_WITH(merge_reports({report({}, "5/2")}, {"z"}), Catch::Contains("is not I/N"));
  CHECK_THROWS_AS(merge_reports({}, {}), InputError);
}

TEST_CASE("Merge refuses shards of different runs, naming the field and both shards, unless forced",
          "[compare]") {
  const SuiteOptions o = tiny_suite({LayoutKind::scanline, LayoutKind::morton});
  const auto shard = [&](SuiteOptions s, uint32_t i) {
    s.shard = i;
    s.shards = 2;
    const SuiteOutcome out = run_suite(s);
    nlohmann::json r = report(out.results, std::to_string(i) + "/2");
    r["context"] = out.context_additions;  // the matrix, hierarchy and suite facts a run records
    r["context"]["git_commit"] = "0123456789ab";
    r["context"]["cpu"] = "AMD EPYC";
    return r;
  };
  const nlohmann::json s0 = shard(o, 0), s1 = shard(o, 1);
  REQUIRE(s0["context"]["suite"]["matrix"]["scenes"] == nlohmann::json({"engine"}));
  CHECK(merge_reports({s0, s1}, {"s0.json", "s1.json"})["results"].size() == 2);
  // A shard of a run with other images: the matrix differs.
  SuiteOptions wider = o;
  wider.width = 6;
  CHECK_THROWS_WITH(merge_reports({s0, shard(wider, 1)}, {"s0.json", "s1.json"}),
                    Catch::StartsWith("s1.json and s0.json differ in context.suite.matrix (") &&
                        Catch::Contains("not shards of one run (merge --force joins them anyway)"));
  // Each field that makes shards one run, changed in the second shard alone.
  const std::vector<std::pair<std::string, std::function<void(nlohmann::json&)>>> changes = {
      {"context.git_commit", [](nlohmann::json& r) { r["context"]["git_commit"] = "fedcba987654"; }},
      {"context.suite.matrix.scenes",
       [](nlohmann::json& r) { r["context"]["suite"]["matrix"]["scenes"] = {"brain"}; }},
      {"context.suite.repetitions", [](nlohmann::json& r) { r["context"]["suite"]["repetitions"] = 5; }},
      {"context.simulated_hierarchy",
       [](nlohmann::json& r) {
         r["context"]["simulated_hierarchy"]["lru"]["levels"][0] = "L1=32K:8:64:lru";
       }},
      {"context.cpu", [](nlohmann::json& r) { r["context"]["cpu"] = "Intel Xeon"; }}};
  for (const auto& [field, change] : changes) {
    INFO(field);
    nlohmann::json other = s1;
    change(other);
    CHECK_THROWS_WITH(merge_reports({s0, other}, {"s0.json", "s1.json"}),
                      Catch::StartsWith("s1.json and s0.json differ in " + field + " ("));
  }
  // --force: joined, every difference recorded with each shard's value, and flagged.
  nlohmann::json other = s1;
  changes[0].second(other);
  changes[4].second(other);
  const auto forced = merge_reports({s0, other}, {"s0.json", "s1.json"}, MergeOptions{true});
  CHECK(forced["results"].size() == 2);
  const auto& f = forced["context"]["merged"]["forced"];
  REQUIRE(f.size() == 2);
  CHECK(f[0]["field"] == "context.git_commit");
  CHECK(f[0]["values"]["s0.json"] == "0123456789ab");
  CHECK(f[0]["values"]["s1.json"] == "fedcba987654");
  CHECK(f[1]["field"] == "context.cpu");
  CHECK(
      forced["context"]["merged"]["flags"] ==
      nlohmann::json({"forced: merged with --force, the shards differ in context.git_commit, context.cpu"}));
  CHECK_FALSE(merge_reports({s0, s1}, {"s0.json", "s1.json"})["context"]["merged"].contains("forced"));
  // A thesis sweep's shards: its configurations.
  const auto thesis = [](const std::string& shard, const std::string& sweep) {
    nlohmann::json r = report(nlohmann::json::array(), shard);
    r["context"] = {{"git_commit", "0123456789ab"}};
    r["thesis"] = {{"shard", shard},
                   {"rows", nlohmann::json::array()},
                   {"sweep", sweep},
                   {"matrix", {{"scenes", {"engine"}}}}};
    return r;
  };
  CHECK_NOTHROW(merge_reports(
      {thesis("0/2", "sizes=1K,ways=1,line=16"), thesis("1/2", "sizes=1K,ways=1,line=16")}, {"t0", "t1"}));
  CHECK_THROWS_WITH(
      merge_reports({thesis("0/2", "sizes=1K,ways=1,line=16"), thesis("1/2", "sizes=2K,ways=1,line=16")},
                    {"t0", "t1"}),
      Catch::StartsWith("t1 and t0 differ in thesis.sweep ("));
}

namespace {

nlohmann::json measured(nlohmann::json r, double l1, double l1_min, double l1_max, double l2) {
  r["measured"] = {{"l1d_demand_misses", {{"value", l1}, {"min", l1_min}, {"max", l1_max}}},
                   {"l2_demand_misses", {{"value", l2}, {"min", l2}, {"max", l2}}}};
  return r;
}

}  // namespace

TEST_CASE("Compare shows the hardware counts both reports measured, marked where they moved", "[compare]") {
  const auto a = report({measured(result("hilbert", 1, 1, 1, 100), 1000, 990, 1010, 500),
                         measured(result("morton", 1, 1, 1, 100), 1000, 700, 1300, 500),
                         measured(result("scanline", 1, 1, 1, 100), 1000, 1000, 1000, 500),
                         result("bricked", 1, 1, 1, 100)});
  const auto b = report({measured(result("hilbert", 1, 1, 1, 100), 3000, 2990, 3010, 510),   // L1 3x: moved
                         measured(result("morton", 1, 1, 1, 100), 1200, 1100, 1300, 500),    // within its 30%
                         measured(result("scanline", 1, 1, 1, 100), 1030, 1030, 1030, 500),  // under 5%
                         measured(result("bricked", 1, 1, 1, 100), 1000, 1000, 1000, 500)});  // A has none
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
  const nlohmann::json j = to_json(c);
  bool found = false;
  for (const auto& row : j.at("rows"))
    if (row.at("experiment").get<std::string>().find(" hilbert ") != std::string::npos) {
      found = true;
      CHECK(row.at("measured").at("l1d_demand_misses").at("moved") == true);
      CHECK(row["measured"]["l1d_demand_misses"].at("a") == 1000.0);
      CHECK(row["measured"]["l1d_demand_misses"].at("b") == 3000.0);
    }
  CHECK(found);
}

namespace {

// One run's result of an experiment: its repetitions' times, an L1 fill count with its spread, a software
// count, and simulated L1 misses.
nlohmann::json run_result(const char* layout, std::vector<double> seconds, double fills, double fills_min,
                          double fills_max, uint64_t sim_l1 = 100) {
  nlohmann::json r = result(layout, median(seconds), *std::min_element(seconds.begin(), seconds.end()),
                            *std::max_element(seconds.begin(), seconds.end()), sim_l1);
  r["time"]["seconds"] = seconds;
  r["time"]["repetitions"] = seconds.size();
  r["samples"] = 1000;
  r["filter_applications"] = 500;
  r["voxel_fetches"] = 4000;
  r["ns_per_sample"] = median(seconds) * 1e9 / 1000;
  r["measured"] = {{"l1d_fills",
                    {{"key", "l1d_fills"},
                     {"event", "EV_FILLS"},
                     {"value", fills},
                     {"min", fills_min},
                     {"max", fills_max},
                     {"time_enabled", 10},
                     {"time_running", 10},
                     {"empty_region", 3},
                     {"flags", nlohmann::json::array()}}}};
  r["software"] = {{"task-clock",
                    {{"key", "task-clock"},
                     {"event", "SW_TASK_CLOCK"},
                     {"value", seconds.back() * 1e9},
                     {"time_enabled", 5},
                     {"time_running", 5},
                     {"flags", nlohmann::json::array()}}}};
  r["relative_error"] = {{"lru", {{"L1_vs_l1d_fills", (double(sim_l1) - fills) / fills}}}};
  return r;
}

nlohmann::json run_report(nlohmann::json results, const char* date) {
  nlohmann::json r = report(std::move(results));
  r["context"]["host"] = "h";
  r["context"]["git_commit"] = "c";
  r["context"]["date"] = date;
  r["context"]["suite"]["passes"] = {
      {{"scene", "engine"}, {"layouts", {"hilbert", "morton"}}, {"experiments", 2}, {"factors", {1.0, 1.0}}}};
  return r;
}

}  // namespace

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
  CHECK_NOTHROW(read_report(write_temp("pooled-chases.json", p.dump())));
  nlohmann::json bad = p;
  bad["context"]["miss_costs"]["beyond"]["runs"] = {20.0, "slow"};
  CHECK_THROWS_WITH(read_report(write_temp("pooled-chases.json", bad.dump())),
                    Catch::Contains("context.miss_costs.beyond.runs is not a list of latencies > 0"));
  bad = p;
  bad["context"]["miss_costs"]["beyond"]["overlapped"]["runs"] = nlohmann::json::array();
  CHECK_THROWS_WITH(read_report(write_temp("pooled-chases.json", bad.dump())),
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
  CHECK_NOTHROW(read_report(write_temp("pooled-speed.json", p.dump())));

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
  const nlohmann::json j = to_json(c);
  CHECK(j["speed_vs_error"]["simulator"] == "compared");
  CHECK(j["speed_vs_error"]["rows"].size() == 7);
  CHECK(j["speed_vs_error"]["rows"][0]["noise"].is_null());
  CHECK(j["speed_vs_error"]["rows"][0]["reading"] == "seconds");
  CHECK(j["worse"] == false);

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
  CHECK(to_json(compare_reports(none, a))["speed_vs_error"]["renderer"] == "not compared: A has none");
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
  const nlohmann::json j = to_json(c);
  CHECK(j["thesis"]["compared"] == "compared");
  CHECK(j["thesis"]["more_misses"] == 1);
  CHECK(j["thesis"]["changed"].size() == 2);
  CHECK(j["thesis"]["by_layout_and_size"].size() == 6);
  CHECK(j["worse"] == true);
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
  CHECK(to_json(compare_reports(suite, suite))["thesis"].is_null());
  CHECK(to_json(compare_reports(suite, a))["thesis"]["compared"] == "not compared: A has none");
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
  r["context"]["miss_costs"] = {{"levels",
                                 {{{"level", "L1"},
                                   {"chase", chase(24 << 10, 1.3)},
                                   {"ns_per_miss", 4.0},
                                   {"overlapped_ns_per_miss", 0.5},
                                   {"flags", nlohmann::json::array()}},
                                  {{"level", "L2"},
                                   {"chase", chase(220 << 10, 5.3)},
                                   {"ns_per_miss", 60.0},
                                   {"overlapped_ns_per_miss", 6.0},
                                   {"flags", nlohmann::json::array()}}}},
                                {"last_level_by_data",
                                 {{{"data_bytes", uint64_t{4} << 20},
                                   {"chase", chase(4 << 20, 65.3)},
                                   {"ns_per_miss", 60.0},
                                   {"overlapped_ns_per_miss", 6.0}}}},
                                {"beyond", chase(4 << 20, 65.3)},
                                {"usable", true}};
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
  const nlohmann::json j = to_json(compare_reports(a, b)).at("cost_model");
  CHECK(j.at("compared") == "compared");
  CHECK(j.at("differing") == m.differing());
  CHECK(j.at("costs").size() == m.costs.size());
  bool found = false;
  for (const auto& c : j["costs"])
    if (c["model"] == "fitted" && c["cost"] == "hilbert ns per sample") {
      found = true;
      CHECK(c["differs"] == true);
      CHECK(c["se_a"].is_number());
      CHECK(c["filter"] == "trilinear");
    }
  CHECK(found);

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
  CHECK(to_json(compare_reports(bare, bare)).at("cost_model").is_null());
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
