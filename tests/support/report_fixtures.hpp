// The reports that the tests of report reading, compare, its JSON, merge and pool start from, made from
// the fixtures of tests/data/: reports/ holds the shapes (a result, a report, a chase, a run's counters,
// a priced context), compare/ pairs of reports ({"a": ..., "b": ...}) that compare_test and
// compare_json_test both read.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "raycurve/suite.hpp"

namespace raycurve::test {

// A fixture of tests/data/ as JSON (throws where it is missing or not JSON).
nlohmann::json fixture(const std::string& name);
// The two reports of tests/data/compare/NAME.json.
std::pair<nlohmann::json, nlohmann::json> report_pair(const std::string& name);

// One engine experiment (reports/result.json) of `layout` with these times and simulated L1 misses.
nlohmann::json result(const char* layout, double median, double min, double max, uint64_t l1);
// A report (reports/report.json) of these results, of shard `shard`.
nlohmann::json report(nlohmann::json results, const std::string& shard = "0/1");
// A pointer chase (reports/chase.json) of `bytes` at `ns` a load.
nlohmann::json chase(uint64_t bytes, double ns);
// A context's miss costs as run writes them: two levels' chases (24K, 220K), and past the last level at
// two volume sizes (4M, 8M), each before and after; the larger is also `beyond`.
nlohmann::json miss_costs(double l1, double l2, double past_4m_before, double past_4m, double past_8m_before,
                          double past_8m);
// `r` on a volume of `bytes`.
nlohmann::json on_volume(nlohmann::json r, uint64_t bytes);
// `r` with measured L1 (its value, min and max) and L2 demand misses.
nlohmann::json measured(nlohmann::json r, double l1, double l1_min, double l1_max, double l2);

// One run's result of an experiment: its repetitions' times, an L1 fill count with its spread, a software
// count (reports/run-counters.json), and simulated L1 misses.
nlohmann::json run_result(const char* layout, std::vector<double> seconds, double fills, double fills_min,
                          double fills_max, uint64_t sim_l1 = 100);
// A report of such results from one host and commit, started at `date`.
nlohmann::json run_report(nlohmann::json results, const char* date);

// A real run small enough for a test: the engine, 4x4 rays from one camera, two repetitions, without
// the load-latency chases (most of a short run's time).
SuiteOptions tiny_suite(std::vector<LayoutKind> layouts);

}  // namespace raycurve::test
