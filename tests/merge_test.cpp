#include "raycurve/merge.hpp"

#include <catch2/catch.hpp>

#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "raycurve/error.hpp"
#include "raycurve/suite.hpp"
#include "report_fixtures.hpp"

using namespace raycurve;
using namespace raycurve::test;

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
