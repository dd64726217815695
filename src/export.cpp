#include "raycurve/export.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>
#include <sstream>
#include <vector>

#include "raycurve/error.hpp"
#include "raycurve/report.hpp"

namespace raycurve {

namespace {

// A table: named columns in order, rows of cells (null where a row lacks the column).
struct Table {
  std::vector<std::string> columns;
  std::vector<std::vector<nlohmann::json>> rows;
};

std::string cameras_text(const nlohmann::json& r) {
  const nlohmann::json* c = json_at(r, {"cameras"});
  if (!c || !c->is_array()) return "";
  bool all = c->size() == 17;
  std::string out;
  for (size_t i = 0; i < c->size(); ++i) {
    const auto& v = (*c)[i];
    all = all && v.is_number_integer() && v.get<int64_t>() == int64_t(i);
    if (i) out += ',';
    out += v.is_number() ? v.dump() : std::string("?");
  }
  return all ? "all" : out;
}

std::string image_text(const nlohmann::json& r) {
  const nlohmann::json* i = json_at(r, {"image"});
  if (!i || !i->is_array() || i->size() != 2) return "";
  return (*i)[0].dump() + "x" + (*i)[1].dump();
}

// The policies and levels simulated over all results, in the report's order (policies sorted by name).
std::vector<std::pair<std::string, std::string>> simulated_levels(const nlohmann::json& results) {
  std::vector<std::pair<std::string, std::string>> out;
  std::set<std::pair<std::string, std::string>> seen;
  for (const auto& r : results)
    if (const nlohmann::json* s = json_at(r, {"simulated"}); s && s->is_object())
      for (const auto& [policy, levels] : s->items())
        if (levels.is_object())
          for (const auto& [level, v] : levels.items())
            if (v.is_object() && seen.insert({policy, level}).second) out.emplace_back(policy, level);
  return out;
}

std::vector<std::string> measured_keys(const nlohmann::json& results) {
  std::vector<std::string> out;
  for (const auto& r : results)
    if (const nlohmann::json* m = json_at(r, {"measured"}); m && m->is_object())
      for (const auto& [key, v] : m->items())
        if (std::find(out.begin(), out.end(), key) == out.end()) out.push_back(key);
  return out;
}

nlohmann::json at_or_null(const nlohmann::json& j, std::initializer_list<const char*> keys) {
  const nlohmann::json* v = json_at(j, keys);
  return v && !v->is_object() && !v->is_array() ? *v : nlohmann::json();
}

// The median task-clock of a result in seconds (its CPU time), null where none was counted.
nlohmann::json cpu_seconds(const nlohmann::json& r) {
  const nlohmann::json* tc = json_at(r, {"software", "task-clock", "value"});
  return tc && tc->is_number() ? nlohmann::json(tc->get<double>() * 1e-9) : nlohmann::json();
}

// A run's results: one row per experiment, every column of the definition, times, counts, simulated
// levels and measured events.
Table results_table(const nlohmann::json& results) {
  Table t;
  t.columns = {"name",          "scene",       "layout",   "voxel",   "filter",  "gradient",
               "rays",          "image",       "step",     "cameras", "samples", "filter_applications",
               "voxel_fetches", "repetitions", "median_s", "min_s",   "max_s",   "cpu_median_s",
               "ns_per_sample"};
  const auto levels = simulated_levels(results);
  for (const auto& [policy, level] : levels) {
    t.columns.push_back(level + "_accesses_" + policy);
    t.columns.push_back(level + "_misses_" + policy);
    t.columns.push_back(level + "_misses_per_filter_application_" + policy);
  }
  for (const auto& [policy, level] : levels)
    if (level == "L1") t.columns.push_back("L1_voxel_misses_" + policy);
  const auto measured = measured_keys(results);
  for (const auto& k : measured) t.columns.push_back("measured_" + k);
  for (const auto& r : results) {
    std::vector<nlohmann::json> row = {benchmark_name(r),
                                       at_or_null(r, {"scene"}),
                                       at_or_null(r, {"layout"}),
                                       at_or_null(r, {"voxel"}),
                                       at_or_null(r, {"filter"}),
                                       at_or_null(r, {"gradient"}),
                                       at_or_null(r, {"rays"}),
                                       image_text(r),
                                       at_or_null(r, {"step"}),
                                       cameras_text(r),
                                       at_or_null(r, {"samples"}),
                                       at_or_null(r, {"filter_applications"}),
                                       at_or_null(r, {"voxel_fetches"}),
                                       at_or_null(r, {"time", "repetitions"}),
                                       at_or_null(r, {"time", "median_s"}),
                                       at_or_null(r, {"time", "min_s"}),
                                       at_or_null(r, {"time", "max_s"}),
                                       cpu_seconds(r),
                                       at_or_null(r, {"ns_per_sample"})};
    for (const auto& [policy, level] : levels) {
      const char* p = policy.c_str();
      const char* l = level.c_str();
      row.push_back(at_or_null(r, {"simulated", p, l, "accesses"}));
      row.push_back(at_or_null(r, {"simulated", p, l, "misses"}));
      row.push_back(at_or_null(r, {"misses_per_filter_application", p, l}));
    }
    for (const auto& [policy, level] : levels)
      if (level == "L1") row.push_back(at_or_null(r, {"simulated_voxels", policy.c_str(), "L1", "misses"}));
    for (const auto& k : measured) row.push_back(at_or_null(r, {"measured", k.c_str(), "value"}));
    t.rows.push_back(std::move(row));
  }
  return t;
}

// A thesis sweep's rows, every field.
Table thesis_table(const nlohmann::json& rows) {
  Table t;
  t.columns = {"volume",
               "layout",
               "filter",
               "rays",
               "cache_bytes",
               "ways",
               "line_bytes",
               "accesses",
               "misses",
               "filter_applications",
               "misses_per_filter_application"};
  for (const auto& r : rows) {
    std::vector<nlohmann::json> row;
    for (const auto& c : t.columns) row.push_back(r.is_object() && r.contains(c) ? r[c] : nlohmann::json());
    t.rows.push_back(std::move(row));
  }
  return t;
}

std::string cell_text(const nlohmann::json& v) {
  if (v.is_null()) return "";
  if (v.is_string()) return v.get<std::string>();
  if (v.is_number_float()) {
    char text[32];
    std::snprintf(text, sizeof text, "%.10g", v.get<double>());
    return text;
  }
  return v.dump();
}

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\r\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) {
    if (c == '"') out += '"';
    out += c;
  }
  out += '"';
  return out;
}

std::string to_csv(const Table& t) {
  std::string out;
  for (size_t i = 0; i < t.columns.size(); ++i) {
    if (i) out += ',';
    out += csv_field(t.columns[i]);
  }
  out += "\r\n";
  for (const auto& row : t.rows) {
    for (size_t i = 0; i < row.size(); ++i) {
      if (i) out += ',';
      out += csv_field(cell_text(row[i]));
    }
    out += "\r\n";
  }
  return out;
}

std::string md_cell(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '|') out += '\\';
    out += c == '\n' ? ' ' : c;
  }
  return out;
}

std::string fixed(const nlohmann::json& v, int digits) {
  if (!v.is_number()) return "-";
  char text[48];
  std::snprintf(text, sizeof text, "%.*f", digits, v.get<double>());
  return text;
}

std::string to_markdown(const std::vector<std::string>& head, const std::vector<bool>& numeric,
                        const std::vector<std::vector<std::string>>& rows) {
  std::string out = "|";
  for (const auto& h : head) out.append(" ").append(md_cell(h)).append(" |");
  out += "\n|";
  for (bool n : numeric) out += n ? " ---: |" : " --- |";
  out += "\n";
  for (const auto& row : rows) {
    out += "|";
    for (const auto& c : row) out.append(" ").append(md_cell(c)).append(" |");
    out += "\n";
  }
  return out;
}

std::string results_markdown(const nlohmann::json& results) {
  std::vector<std::string> head = {"scene",
                                   "layout",
                                   "filter",
                                   "gradient",
                                   "rays",
                                   "image",
                                   "ns/sample",
                                   "L1 miss/app (lru)",
                                   "L2 miss/app (lru)"};
  std::vector<bool> numeric = {false, false, false, false, false, false, true, true, true};
  const bool measured = std::any_of(results.begin(), results.end(), [](const nlohmann::json& r) {
    return json_at(r, {"measured", "l1d_demand_misses", "value"}) != nullptr;
  });
  if (measured) head.push_back("L1 demand miss/app (measured)"), numeric.push_back(true);
  std::vector<std::vector<std::string>> rows;
  for (const auto& r : results) {
    std::vector<std::string> row = {cell_text(at_or_null(r, {"scene"})),
                                    cell_text(at_or_null(r, {"layout"})),
                                    cell_text(at_or_null(r, {"filter"})),
                                    cell_text(at_or_null(r, {"gradient"})),
                                    cell_text(at_or_null(r, {"rays"})),
                                    image_text(r),
                                    fixed(at_or_null(r, {"ns_per_sample"}), 1),
                                    fixed(at_or_null(r, {"misses_per_filter_application", "lru", "L1"}), 4),
                                    fixed(at_or_null(r, {"misses_per_filter_application", "lru", "L2"}), 4)};
    if (measured) {
      const nlohmann::json v = at_or_null(r, {"measured", "l1d_demand_misses", "value"});
      const nlohmann::json apps = at_or_null(r, {"filter_applications"});
      row.push_back(v.is_number() && apps.is_number() && apps.get<double>() > 0
                        ? fixed(v.get<double>() / apps.get<double>(), 4)
                        : "-");
    }
    rows.push_back(std::move(row));
  }
  return to_markdown(head, numeric, rows);
}

std::string thesis_markdown(const nlohmann::json& rows) {
  std::vector<std::vector<std::string>> out;
  for (const auto& r : rows) {
    const nlohmann::json bytes = at_or_null(r, {"cache_bytes"});
    out.push_back({cell_text(at_or_null(r, {"volume"})), cell_text(at_or_null(r, {"layout"})),
                   cell_text(at_or_null(r, {"filter"})), cell_text(at_or_null(r, {"rays"})), cell_text(bytes),
                   cell_text(at_or_null(r, {"ways"})), cell_text(at_or_null(r, {"line_bytes"})),
                   cell_text(at_or_null(r, {"misses"})),
                   fixed(at_or_null(r, {"misses_per_filter_application"}), 4)});
  }
  return to_markdown(
      {"volume", "layout", "filter", "rays", "cache bytes", "ways", "line bytes", "misses", "miss/app"},
      {false, false, false, false, true, true, true, true, true}, out);
}

std::string gbench(const nlohmann::json& report, const std::string& source) {
  const nlohmann::json& results = report["results"];
  if (results.empty() && report.contains("thesis"))
    throw InputError(source +
                     ": a thesis sweep's rows are simulated, not timed: Google Benchmark's format needs "
                     "times (export it as csv or markdown)");
  const nlohmann::json& ctx = report["context"];
  nlohmann::json caches = nlohmann::json::array();
  if (const nlohmann::json* cs = json_at(ctx, {"caches"}); cs && cs->is_array())
    for (const auto& c : *cs) {
      if (!c.is_object()) continue;
      const nlohmann::json t = at_or_null(c, {"type"});
      const std::string type = t.is_string() ? t.get<std::string>() : "";
      caches.push_back({{"type", type == "data"          ? "Data"
                                 : type == "instruction" ? "Instruction"
                                                         : "Unified"},
                        {"level", at_or_null(c, {"level"})},
                        {"size", at_or_null(c, {"size"})},
                        {"num_sharing", at_or_null(c, {"shared_by"})}});
    }
  const auto text = [&](const char* key) {
    return ctx.contains(key) && ctx[key].is_string() ? ctx[key] : "";
  };
  std::string build = text("build_type").get<std::string>();
  std::transform(build.begin(), build.end(), build.begin(), [](unsigned char c) { return std::tolower(c); });
  nlohmann::json context = {{"date", text("date")},
                            {"host_name", text("host")},
                            {"executable", "raycurve"},
                            {"num_cpus", 1},
                            {"mhz_per_cpu", 0},
                            {"cpu_scaling_enabled", false},
                            {"caches", caches},
                            {"load_avg", nlohmann::json::array()},
                            {"library_build_type", build == "release" ? "release" : "debug"},
                            {"raycurve_version", text("raycurve_version")},
                            {"raycurve_git_commit", text("git_commit")},
                            {"raycurve_report_schema", report["schema"]},
                            {"cpu", text("cpu")}};
  nlohmann::json benchmarks = nlohmann::json::array();
  const Table t = results_table(results);
  // The user counters: every numeric column from the time per sample on (the counts after the times).
  const size_t counters =
      size_t(std::find(t.columns.begin(), t.columns.end(), "ns_per_sample") - t.columns.begin());
  for (size_t i = 0; i < results.size(); ++i) {
    const nlohmann::json& r = results[i];
    const std::string name = benchmark_name(r);
    const double real_ns = r["time"]["median_s"].get<double>() * 1e9;
    const nlohmann::json cpu = cpu_seconds(r);
    nlohmann::json b = {{"name", name},
                        {"family_index", i},
                        {"per_family_instance_index", 0},
                        {"run_name", name},
                        {"run_type", "iteration"},
                        {"repetitions", at_or_null(r, {"time", "repetitions"})},
                        {"repetition_index", 0},
                        {"threads", 1},
                        {"iterations", 1},
                        {"real_time", real_ns},
                        {"cpu_time", cpu.is_number() ? cpu.get<double>() * 1e9 : real_ns},
                        {"time_unit", "ns"}};
    for (size_t c = counters; c < t.columns.size(); ++c)
      if (t.rows[i][c].is_number()) b[t.columns[c]] = t.rows[i][c];
    for (const char* k : {"samples", "filter_applications", "voxel_fetches"})
      if (r.contains(k) && r[k].is_number()) b[k] = r[k];
    benchmarks.push_back(std::move(b));
  }
  return nlohmann::json{{"context", context}, {"benchmarks", benchmarks}}.dump(2) + "\n";
}

}  // namespace

// export_report, its JSON type errors not yet named with the report.
std::string export_checked(const nlohmann::json& report, ExportFormat format, const std::string& source);

bool parse_export_format(const std::string& name, ExportFormat& out) {
  if (name == "gbench") return out = ExportFormat::gbench, true;
  if (name == "csv") return out = ExportFormat::csv, true;
  if (name == "markdown") return out = ExportFormat::markdown, true;
  return false;
}

std::string benchmark_name(const nlohmann::json& r) {
  std::string name = "render";
  for (const char* k : {"scene", "layout", "voxel", "filter", "gradient", "rays"})
    name.append("/").append(r.contains(k) && r[k].is_string() ? r[k].get<std::string>() : std::string("?"));
  if (const std::string image = image_text(r); !image.empty()) name.append("/image:").append(image);
  if (const nlohmann::json step = at_or_null(r, {"step"}); step.is_number())
    name.append("/step:").append(cell_text(step));
  if (const std::string cams = cameras_text(r); !cams.empty()) name.append("/cameras:").append(cams);
  return name;
}

std::string export_report(const nlohmann::json& report, ExportFormat format, const std::string& source) {
  try {
    return export_checked(report, format, source);
  } catch (const nlohmann::json::exception& e) {
    throw InputError(source + ": a field of the report is not what a report holds (" + e.what() + ")");
  }
}

std::string export_checked(const nlohmann::json& report, ExportFormat format, const std::string& source) {
  const nlohmann::json& results = report.at("results");
  const nlohmann::json* rows = json_at(report, {"thesis", "rows"});
  const bool thesis = results.empty() && rows && rows->is_array();
  switch (format) {
    case ExportFormat::gbench:
      return gbench(report, source);
    case ExportFormat::csv:
      return to_csv(thesis ? thesis_table(*rows) : results_table(results));
    case ExportFormat::markdown:
      return thesis ? thesis_markdown(*rows) : results_markdown(results);
  }
  return "";
}

}  // namespace raycurve
