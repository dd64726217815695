#include "report_fixtures.hpp"

#include <algorithm>
#include <stdexcept>

#include "raycurve/statistics.hpp"
#include "support.hpp"

namespace raycurve::test {

nlohmann::json fixture(const std::string& name) {
  const std::string text = slurp(data_path(name));
  nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (text.empty() || j.is_discarded()) throw std::runtime_error("fixture " + name + ": missing or not JSON");
  return j;
}

std::pair<nlohmann::json, nlohmann::json> report_pair(const std::string& name) {
  nlohmann::json pair = fixture("compare/" + name + ".json");
  return {std::move(pair.at("a")), std::move(pair.at("b"))};
}

nlohmann::json result(const char* layout, double median, double min, double max, uint64_t l1) {
  nlohmann::json r = fixture("reports/result.json");
  r["layout"] = layout;
  r["time"]["median_s"] = median;
  r["time"]["min_s"] = min;
  r["time"]["max_s"] = max;
  r["simulated"]["lru"]["L1"]["misses"] = l1;
  return r;
}

nlohmann::json report(nlohmann::json results, const std::string& shard) {
  nlohmann::json r = fixture("reports/report.json");
  r["context"]["suite"]["shard"] = shard;
  r["results"] = std::move(results);
  return r;
}

nlohmann::json chase(uint64_t bytes, double ns) {
  nlohmann::json c = fixture("reports/chase.json");
  c["bytes"] = bytes;
  for (const char* k : {"ns_per_load", "ns_min", "ns_max"}) c[k] = ns;
  return c;
}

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

nlohmann::json measured(nlohmann::json r, double l1, double l1_min, double l1_max, double l2) {
  r["measured"] = {{"l1d_demand_misses", {{"value", l1}, {"min", l1_min}, {"max", l1_max}}},
                   {"l2_demand_misses", {{"value", l2}, {"min", l2}, {"max", l2}}}};
  return r;
}

nlohmann::json run_result(const char* layout, std::vector<double> seconds, double fills, double fills_min,
                          double fills_max, uint64_t sim_l1) {
  nlohmann::json r = result(layout, median(seconds), *std::min_element(seconds.begin(), seconds.end()),
                            *std::max_element(seconds.begin(), seconds.end()), sim_l1);
  r["time"]["seconds"] = seconds;
  r["time"]["repetitions"] = seconds.size();
  r["samples"] = 1000;
  r["filter_applications"] = 500;
  r["voxel_fetches"] = 4000;
  r["ns_per_sample"] = median(seconds) * 1e9 / 1000;
  const nlohmann::json counters = fixture("reports/run-counters.json");
  r["measured"] = counters.at("measured");
  r["measured"]["l1d_fills"]["value"] = fills;
  r["measured"]["l1d_fills"]["min"] = fills_min;
  r["measured"]["l1d_fills"]["max"] = fills_max;
  r["software"] = counters.at("software");
  r["software"]["task-clock"]["value"] = seconds.back() * 1e9;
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

}  // namespace raycurve::test
