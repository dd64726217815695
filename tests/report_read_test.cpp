#include "raycurve/report_read.hpp"

#include <catch2/catch.hpp>

#include <string>
#include <tuple>

#include "raycurve/error.hpp"
#include "raycurve/report.hpp"
#include "report_fixtures.hpp"
#include "support.hpp"

using namespace raycurve;
using namespace raycurve::test;

TEST_CASE("Reports are checked when read: each problem named with the file", "[compare]") {
  CHECK_THROWS_WITH(read_report("/nonexistent/r.json"), Catch::Contains("cannot open"));
  CHECK(fixture("reports/report.json").at("schema") == kReportSchema);  // the fixtures are of this schema
  // Each report of tests/data/reports/bad/, refused with its file named and what is wrong with it.
  const struct {
    const char* file;
    const char* named;
  } bad[] = {
      {"not-json.json", "not JSON"},
      {"empty-object.json", "no \"schema\""},
      {"other-schema.json", "expected a raycurve report ('raycurve-report/1')"},
      {"newer-schema.json", "newer-schema.json: schema 'raycurve-report/2' is of a newer raycurve"},
      {"older-schema.json", "expected a raycurve report"},
      {"empty-result.json", "results[0]"},
      {"no-context.json", "\"context\" is missing"},
      {"context-list.json", "\"context\" is missing or not an object"},
      {"partial-text.json", "\"partial\" is not true"},
      {"suite-shard-number.json", "context.suite.shard is not a string"},
      {"thesis-no-rows.json", "thesis.rows is missing"},
      {"thesis-shard-number.json", "thesis.shard is not a string"},
      {"miss-costs-list.json", "context.miss_costs is not an object"},
      {"miss-costs-levels-object.json", "context.miss_costs.levels is not a list"},
      {"level-no-chase.json", "context.miss_costs.levels[0] has no chase"},
      {"chase-negative-bytes.json", "context.miss_costs.levels[0].chase is not a chase"},
      {"beyond-zero-ns.json", "context.miss_costs.beyond is not a chase"},
      {"by-data-no-bytes.json", "context.miss_costs.last_level_by_data[0] lacks data_bytes"},
      {"by-data-before-other-size.json",
       "context.miss_costs.last_level_by_data[0].before is not of the chase's size"},
      {"by-data-ns-text.json", "context.miss_costs.last_level_by_data[0].chase is not a chase"},
  };
  for (const auto& b : bad) {
    INFO(b.file);
    const std::string path = data_path(std::string("reports/bad/") + b.file).string();
    CHECK_THROWS_WITH(read_report(path), Catch::Contains(path) && Catch::Contains(b.named));
  }
  const std::string ok = scratch_file("e.json", report({result("morton", 1, 1, 1, 1)}).dump());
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
    const std::string path = scratch_file("typed.json", report({good, r}).dump());
    CHECK_THROWS_AS(read_report(path), InputError);
    CHECK_THROWS_WITH(read_report(path), Catch::Contains(path) && Catch::Contains(b.named));
  }
  // What a run writes where it could not simulate or measure, and notes beside the counts, are not errors.
  nlohmann::json r = good;
  r["measured"] = nullptr;
  r["simulated"]["plru"] = nullptr;
  r["simulated"]["lru"]["notes"] = "L3 not simulated";
  CHECK(read_report(scratch_file("typed.json", report({good, r}).dump())).at("results").size() == 2);
}

TEST_CASE("A report's floors and pause tests are checked when read, each problem named", "[compare]") {
  // A floor that is not a positive number is refused, naming the field.
  auto [a, b] = report_pair("memory-floor");
  CHECK_NOTHROW(read_report(scratch_file("floor.json", b.dump())));
  b["context"]["miss_costs"]["beyond"]["overlapped"]["ns_per_load"] = "fast";
  const std::string path = scratch_file("floor.json", b.dump());
  CHECK_THROWS_WITH(read_report(path),
                    Catch::Contains("context.miss_costs.beyond.overlapped is not a floor"));
  std::tie(a, b) = report_pair("paused");
  CHECK_NOTHROW(read_report(scratch_file("paused.json", b.dump())));
  // A pause test that is not one, or not of its chase's size, is refused naming the field.
  nlohmann::json bad = b;
  bad["context"]["miss_costs"]["last_level_by_data"][1]["paused"]["ratio"] = "slow";
  CHECK_THROWS_WITH(read_report(scratch_file("paused.json", bad.dump())),
                    Catch::Contains("context.miss_costs.last_level_by_data[1].paused is not a pause test"));
  bad = b;
  bad["context"]["miss_costs"]["last_level_by_data"][1]["paused"]["bytes"] = 4 << 20;
  CHECK_THROWS_WITH(read_report(scratch_file("paused.json", bad.dump())),
                    Catch::Contains("last_level_by_data[1].paused is not of the chase's size"));
  bad["context"]["miss_costs"]["last_level_by_data"][1]["paused"] = 3;
  CHECK_THROWS_WITH(read_report(scratch_file("paused.json", bad.dump())),
                    Catch::Contains("last_level_by_data[1].paused is not a pause test"));
}
