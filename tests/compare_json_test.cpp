#include "raycurve/compare_json.hpp"

#include <catch2/catch.hpp>

#include "raycurve/compare.hpp"
#include "report_fixtures.hpp"

using namespace raycurve;
using namespace raycurve::test;

namespace {

nlohmann::json compared(const std::string& pair) {
  const auto [a, b] = report_pair(pair);
  return to_json(compare_reports(a, b));
}

}  // namespace

TEST_CASE("Compare's JSON says worse where the comparison is, and names the contexts' differences",
          "[compare]") {
  CHECK(compared("more-misses").at("worse") == true);
  const nlohmann::json j = compared("context");
  REQUIRE(j.at("context_differences").size() == 3);
  CHECK(j["context_differences"][0] == nlohmann::json({{"field", "host"}, {"a", "box-a"}, {"b", "box-b"}}));
  CHECK(j.at("worse") == false);
}

TEST_CASE("Compare's JSON holds each chase size both took, its pause tests, and each row's memory",
          "[compare]") {
  const nlohmann::json j = compared("memory");
  CHECK(j.at("memory_differs") == true);
  REQUIRE(j.at("memory").size() == 4);
  CHECK(j["memory"][3].at("bytes") == 8 << 20);
  CHECK(j["memory"][3].at("differs") == true);
  CHECK(j["memory"][3].at("dependent").at("b_ns_max") == 130.0);
  CHECK(j["memory"][3].at("floor").is_null());  // neither report has overlapped chases
  CHECK(j["rows"][1].at("memory_differs") == true);
  CHECK(j["rows"][2].at("memory_ratio").is_null());
  CHECK(compared("memory-floor")["memory"][3]["floor"].at("ratio") == Approx(1.1));
  const nlohmann::json p = compared("paused");
  CHECK(p["memory"][3].at("paused").at("b").at("lost_in_time") == true);
  CHECK(p["memory"][3]["paused"].at("a").at("ratio") == Approx(1.05));
  CHECK(p["memory"][2]["paused"].at("b").is_null());
  CHECK(p["memory"][0]["paused"].at("a").is_null());
}

TEST_CASE("Compare's JSON holds the hardware counts both reports measured", "[compare]") {
  const nlohmann::json j = compared("measured");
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

TEST_CASE("Compare's JSON holds the speed against error studies' rows, or why they were not compared",
          "[compare]") {
  const nlohmann::json j = compared("study");
  CHECK(j["speed_vs_error"]["simulator"] == "compared");
  CHECK(j["speed_vs_error"]["rows"].size() == 7);
  CHECK(j["speed_vs_error"]["rows"][0]["noise"].is_null());
  CHECK(j["speed_vs_error"]["rows"][0]["reading"] == "seconds");
  CHECK(j["worse"] == false);
  const auto [a, b] = report_pair("study");
  nlohmann::json none = b;
  none.erase("speed_vs_error");
  CHECK(to_json(compare_reports(none, a))["speed_vs_error"]["renderer"] == "not compared: A has none");
}

TEST_CASE("Compare's JSON holds the thesis sweeps' comparison, or why there is none", "[compare]") {
  const nlohmann::json j = compared("thesis");
  CHECK(j["thesis"]["compared"] == "compared");
  CHECK(j["thesis"]["more_misses"] == 1);
  CHECK(j["thesis"]["changed"].size() == 2);
  CHECK(j["thesis"]["by_layout_and_size"].size() == 6);
  CHECK(j["worse"] == true);
  const auto [a, b] = report_pair("thesis");
  const nlohmann::json suite = report(nlohmann::json::array({result("hilbert", 1.0, 0.9, 1.1, 10)}));
  CHECK(to_json(compare_reports(suite, suite))["thesis"].is_null());
  CHECK(to_json(compare_reports(suite, a))["thesis"]["compared"] == "not compared: A has none");
}

TEST_CASE("Compare's JSON holds the cost models' costs with their verdicts, or nothing where neither has one",
          "[compare]") {
  auto [a, b] = report_pair("cost-model");
  const CostModelComparison m = compare_reports(a, b).cost_model;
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
  a.erase("cost_model");
  CHECK(to_json(compare_reports(a, a)).at("cost_model").is_null());
}
