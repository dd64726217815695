// export_report: real reports in each format, and the hard cases of quoting and missing fields.
#include <catch2/catch.hpp>

#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "raycurve/compare.hpp"
#include "raycurve/error.hpp"
#include "raycurve/export.hpp"

using namespace raycurve;

namespace {

std::string published(const std::string& name) {
  return std::string(RAYCURVE_TEST_DIR) + "/../reports/published/" + name;
}

// RFC 4180 records: quoted fields may hold commas, doubled quotes and line breaks.
std::vector<std::vector<std::string>> parse_csv(const std::string& text) {
  std::vector<std::vector<std::string>> rows(1);
  std::string field;
  bool quoted = false, was_quoted = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (quoted) {
      if (c == '"' && i + 1 < text.size() && text[i + 1] == '"')
        field += '"', ++i;
      else if (c == '"')
        quoted = false;
      else
        field += c;
    } else if (c == '"') {
      quoted = was_quoted = true;
    } else if (c == ',') {
      rows.back().push_back(field), field.clear(), was_quoted = false;
    } else if (c == '\r' && i + 1 < text.size() && text[i + 1] == '\n') {
      rows.back().push_back(field), field.clear(), was_quoted = false;
      rows.emplace_back();
      ++i;
    } else {
      field += c;
    }
  }
  (void)was_quoted;
  if (rows.back().empty()) rows.pop_back();
  return rows;
}

}  // namespace

TEST_CASE("Export formats parse by name and nothing else", "[export]") {
  ExportFormat f;
  CHECK((parse_export_format("gbench", f) && f == ExportFormat::gbench));
  CHECK((parse_export_format("csv", f) && f == ExportFormat::csv));
  CHECK((parse_export_format("markdown", f) && f == ExportFormat::markdown));
  for (const char* bad : {"", "CSV", "json", "gbench ", "md"}) CHECK_FALSE(parse_export_format(bad, f));
}

TEST_CASE("A run's report as Google Benchmark JSON: one entry per result, named stably", "[export]") {
  const auto report = read_report(published("dev-vm-epyc-zen4-pmu-run.json"));
  const auto gb = nlohmann::json::parse(export_report(report, ExportFormat::gbench, "r.json"));
  const auto& results = report["results"];
  REQUIRE(gb.at("benchmarks").size() == results.size());
  CHECK(gb.at("context").at("host_name") == report["context"]["host"]);
  CHECK(gb.at("context").at("caches").size() == report["context"]["caches"].size());
  std::set<std::string> names;
  for (size_t i = 0; i < results.size(); ++i) {
    const auto& b = gb["benchmarks"][i];
    const auto& r = results[i];
    // What Google Benchmark's compare.py reads of each entry.
    CHECK(b.at("name") == benchmark_name(r));
    CHECK(b.at("run_name") == b.at("name"));
    CHECK(b.at("run_type") == "iteration");
    CHECK(b.at("time_unit") == "ns");
    CHECK(b.at("family_index") == i);
    CHECK(b.at("repetitions") == r["time"]["repetitions"]);
    CHECK(b.at("real_time").get<double>() == Approx(r["time"]["median_s"].get<double>() * 1e9));
    CHECK(b.at("cpu_time").get<double>() == Approx(r["software"]["task-clock"]["value"].get<double>()));
    CHECK(b.at("L1_misses_lru") == r["simulated"]["lru"]["L1"]["misses"]);
    CHECK(b.at("measured_l1d_demand_misses") == r["measured"]["l1d_demand_misses"]["value"]);
    CHECK(b.at("samples") == r["samples"]);
    names.insert(b["name"].get<std::string>());
  }
  CHECK(names.size() == results.size());  // the name tells every experiment apart
  CHECK(*names.begin() == "render/brain/bricked/f32/tricubic/central/bent/image:24x24/step:1/cameras:all");
  // The same experiment is named the same in another report (another machine's run).
  const auto other = read_report(published("dev-vm-epyc-2core-run.json"));
  std::set<std::string> other_names;
  for (const auto& r : other["results"]) other_names.insert(benchmark_name(r));
  CHECK(other_names == names);
}

TEST_CASE("A run's report as CSV: a header and a row per result, every field quoted where it must be",
          "[export]") {
  const auto report = read_report(published("dev-vm-epyc-zen4-pmu-run.json"));
  const auto rows = parse_csv(export_report(report, ExportFormat::csv, "r.json"));
  REQUIRE(rows.size() == report["results"].size() + 1);
  for (const auto& row : rows) CHECK(row.size() == rows[0].size());
  const auto col = [&](const std::string& name) {
    const auto it = std::find(rows[0].begin(), rows[0].end(), name);
    REQUIRE(it != rows[0].end());
    return size_t(it - rows[0].begin());
  };
  const auto& r0 = report["results"][0];
  CHECK(rows[1][col("layout")] == r0["layout"]);
  CHECK(rows[1][col("cameras")] == "all");
  CHECK(std::stod(rows[1][col("median_s")]) == Approx(r0["time"]["median_s"].get<double>()));
  CHECK(rows[1][col("L2_misses_plru")] == r0["simulated"]["plru"]["L2"]["misses"].dump());
  CHECK(rows[1][col("measured_l2_demand_misses")] != "");

  // Hard cases: a field with a comma, a quote and a line break; cameras as a list; fields missing.
  nlohmann::json odd = report;
  odd["results"] = nlohmann::json::array({r0, r0});
  odd["results"][0]["scene"] = "my \"brain\", v2\nscan";
  odd["results"][0]["cameras"] = {0, 6};
  odd["results"][1].erase("measured");
  odd["results"][1].erase("software");
  const auto parsed = parse_csv(export_report(odd, ExportFormat::csv, "odd.json"));
  REQUIRE(parsed.size() == 3);
  CHECK(parsed[1][col("scene")] == "my \"brain\", v2\nscan");
  CHECK(parsed[1][col("cameras")] == "0,6");
  CHECK(parsed[2][col("measured_l1d_demand_misses")] == "");
  CHECK(parsed[2][col("cpu_median_s")] == "");
  // Without a task-clock, Google Benchmark's cpu_time is the real time.
  const auto gb = nlohmann::json::parse(export_report(odd, ExportFormat::gbench, "odd.json"));
  CHECK(gb["benchmarks"][1]["cpu_time"] == gb["benchmarks"][1]["real_time"]);
  CHECK_FALSE(gb["benchmarks"][1].contains("measured_l1d_demand_misses"));
}

TEST_CASE("A report as a Markdown table, and a thesis sweep as its rows", "[export]") {
  const auto report = read_report(published("dev-vm-epyc-2core-run.json"));
  nlohmann::json odd = report;
  odd["results"][0]["scene"] = "a|b";
  const std::string md = export_report(odd, ExportFormat::markdown, "r.json");
  std::istringstream in(md);
  std::string line;
  std::vector<std::string> lines;
  while (std::getline(in, line)) lines.push_back(line);
  REQUIRE(lines.size() == report["results"].size() + 2);
  CHECK(lines[0].starts_with("| scene | layout | filter | gradient | rays | image | ns/sample |"));
  CHECK(lines[0].find("measured") == std::string::npos);  // nothing measured on that machine
  CHECK(lines[1].starts_with("| --- | --- |"));
  CHECK(lines[2].starts_with("| a\\|b |"));
  // Every row has as many cells as the header.
  const auto cells = [](const std::string& l) {
    size_t n = 0;
    for (size_t i = 0; i < l.size(); ++i) n += l[i] == '|' && (i == 0 || l[i - 1] != '\\');
    return n;
  };
  for (const auto& l : lines) CHECK(cells(l) == cells(lines[0]));

  const auto thesis = read_report(published("dev-vm-epyc-2core-thesis.json"));
  const size_t n = thesis["thesis"]["rows"].size();
  const auto rows = parse_csv(export_report(thesis, ExportFormat::csv, "t.json"));
  REQUIRE(rows.size() == n + 1);
  CHECK(rows[1][0] == thesis["thesis"]["rows"][0]["volume"]);
  const std::string tmd = export_report(thesis, ExportFormat::markdown, "t.json");
  CHECK(size_t(std::count(tmd.begin(), tmd.end(), '\n')) == n + 2);
  CHECK_THROWS_AS(export_report(thesis, ExportFormat::gbench, "t.json"), InputError);
  CHECK_THROWS_WITH(export_report(thesis, ExportFormat::gbench, "t.json"),
                    Catch::StartsWith("t.json: a thesis sweep's rows are simulated, not timed"));
}
