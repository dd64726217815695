#include "raycurve/merge.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "raycurve/analysis.hpp"
#include "raycurve/error.hpp"
#include "raycurve/report.hpp"
#include "raycurve/report_read.hpp"
#include "raycurve/text.hpp"
#include "raycurve/thesis.hpp"

namespace raycurve {

namespace {

// What every shard of one run has alike, by where it is in a report: the build, the run's whole matrix
// of experiments (scenes first, so that a message names them), how they were timed and simulated, and,
// for timed results, the kind of machine. A thesis sweep's are its configurations.
const std::vector<std::vector<const char*>> kSuiteShardFields = {{"context", "git_commit"},
                                                                 {"context", "suite", "matrix", "scenes"},
                                                                 {"context", "suite", "matrix"},
                                                                 {"context", "suite", "repetitions"},
                                                                 {"context", "suite", "repetition_order"},
                                                                 {"context", "traced_loads"},
                                                                 {"context", "simulated_hierarchy"},
                                                                 {"context", "cpu"}};
const std::vector<std::vector<const char*>> kThesisShardFields = {
    {"context", "git_commit"},  {"thesis", "matrix", "scenes"},
    {"thesis", "matrix"},       {"thesis", "sweep"},
    {"thesis", "ray_spacing"},  {"thesis", "images"},
    {"thesis", "image"},        {"thesis", "step"},
    {"thesis", "bend_degrees"}, {"thesis", "scatter_every"},
    {"thesis", "cameras"},      {"thesis", "traced_loads"}};

nlohmann::json field_at(const nlohmann::json& report, const std::vector<const char*>& path) {
  const nlohmann::json* v = json_at(report, path);
  return v ? *v : nullptr;
}

std::string shown_value(const nlohmann::json& v) {
  std::string t = v.is_null() ? "absent" : v.dump();
  if (t.size() > 60) t.resize(57), t.append("...");
  return t;
}

// The shards by their index (each index once), all of one count and one kind (suite runs or thesis
// sweeps): throws InputError naming the shard where not. `count0` is set to the shards' N.
std::map<uint32_t, size_t> shards_by_index(const std::vector<nlohmann::json>& shards,
                                           const std::vector<std::string>& names, uint32_t& count0) {
  const auto name = [&](size_t i) { return report_name(names, i); };
  auto shard_of = [&](size_t i, uint32_t& index, uint32_t& count) {
    const auto& ctx = shards[i].at("context");
    std::string s = "0/1";
    if (ctx.contains("suite") && ctx["suite"].contains("shard") && ctx["suite"]["shard"].is_string())
      s = ctx["suite"]["shard"].get<std::string>();
    else if (shards[i].contains("thesis") && shards[i]["thesis"].contains("shard"))
      s = shards[i]["thesis"]["shard"].get<std::string>();
    const auto shard = parse_shard(s);
    if (!shard || shard->count > UINT32_MAX) throw InputError(name(i) + ": shard '" + s + "' is not I/N");
    index = uint32_t(shard->index);
    count = uint32_t(shard->count);
  };
  const bool thesis = shards[0].contains("thesis") && shards[0]["thesis"].is_object();
  uint32_t dummy = 0;
  shard_of(0, dummy, count0);
  std::map<uint32_t, size_t> by_index;
  for (size_t i = 0; i < shards.size(); ++i) {
    uint32_t index = 0, count = 0;
    shard_of(i, index, count);
    if (count != count0)
      throw InputError(name(i) + ": shard of " + std::to_string(count) + ", the first report's is of " +
                       std::to_string(count0));
    if ((shards[i].contains("thesis") && shards[i]["thesis"].is_object()) != thesis)
      throw InputError(name(i) + ": a thesis sweep and a suite run cannot be merged");
    if (by_index.count(index))
      throw InputError(name(i) + ": shard " + std::to_string(index) + " given twice (also " +
                       name(by_index[index]) + ")");
    by_index[index] = i;
  }
  return by_index;
}

// What makes the shards one run, field by field: refused where a field differs (unless forced); with
// --force each difference, with every shard's value.
nlohmann::json forced_differences(const std::vector<nlohmann::json>& shards,
                                  const std::vector<std::string>& names, bool thesis, bool force) {
  const auto name = [&](size_t i) { return report_name(names, i); };
  nlohmann::json forced = nlohmann::json::array();
  for (const auto& path : thesis ? kThesisShardFields : kSuiteShardFields) {
    const nlohmann::json first = field_at(shards[0], path);
    nlohmann::json values = nlohmann::json::object();
    for (size_t i = 1; i < shards.size(); ++i) {
      const nlohmann::json v = field_at(shards[i], path);
      if (v == first) continue;
      if (!force)
        throw InputError(name(i) + " and " + name(0) + " differ in " + field_name(path) + " (" +
                         shown_value(v) + " and " + shown_value(first) +
                         "): not shards of one run (merge --force joins them anyway)");
      values[name(i)] = v;
    }
    if (!values.empty()) {
      values[name(0)] = first;
      forced.push_back({{"field", field_name(path)}, {"values", values}});
    }
  }
  return forced;
}

// The shards' results in the run's order: shard I holds experiments I, I+N, I+2N, ...
nlohmann::json interleaved_results(const std::vector<nlohmann::json>& shards,
                                   const std::map<uint32_t, size_t>& by_index) {
  std::vector<const nlohmann::json*> lists;
  for (const auto& [index, i] : by_index) lists.push_back(&shards[i]["results"]);
  nlohmann::json results = nlohmann::json::array();
  for (size_t k = 0;; ++k) {
    bool any = false;
    for (const auto* l : lists)
      if (k < l->size()) {
        results.push_back((*l)[k]);
        any = true;
      }
    if (!any) break;
  }
  return results;
}

// The merged report's partial flag and context.merged (shards, present, missing, forced), and its suite
// context: merged, whether it has the whole-run studies, and every shard's round robins, each marked with
// its shard.
void merged_context(nlohmann::json& merged, const std::vector<nlohmann::json>& shards,
                    const std::map<uint32_t, size_t>& by_index, uint32_t count0,
                    const nlohmann::json& forced) {
  bool partial = by_index.size() != count0;
  for (const auto& s : shards) partial = partial || s.value("partial", false);
  merged["partial"] = partial;
  std::vector<std::string> missing;
  for (uint32_t i = 0; i < count0; ++i)
    if (!by_index.count(i)) missing.push_back(std::to_string(i));
  merged["context"]["merged"] = {{"shards", count0}, {"present", by_index.size()}, {"missing", missing}};
  if (!forced.empty()) {
    std::string fields;
    for (const auto& f : forced)
      fields.append(fields.empty() ? "" : ", ").append(f["field"].get<std::string>());
    merged["context"]["merged"]["forced"] = forced;
    merged["context"]["merged"]["flags"] = {"forced: merged with --force, the shards differ in " + fields};
  }
  if (merged["context"].contains("suite")) {
    nlohmann::json& suite = merged["context"]["suite"];
    suite["shard"] = "merged";
    suite["whole_run_studies"] = by_index.count(0) > 0;
    // Each shard ran its own round robins: all of them, each marked with its shard.
    if (suite.contains("passes")) {
      nlohmann::json passes = nlohmann::json::array();
      for (const auto& [index, i] : by_index) {
        const nlohmann::json* p = json_at(shards[i].at("context"), {"suite", "passes"});
        if (!p || !p->is_array()) continue;
        for (nlohmann::json unit : *p) {
          if (unit.is_object()) unit["shard"] = std::to_string(index) + "/" + std::to_string(count0);
          passes.push_back(std::move(unit));
        }
      }
      suite["passes"] = passes;
    }
  }
}

}  // namespace

nlohmann::json merge_reports(const std::vector<nlohmann::json>& shards, const std::vector<std::string>& names,
                             const MergeOptions& options) {
  if (shards.empty()) throw InputError("merge: no reports given");
  const bool thesis = shards[0].contains("thesis") && shards[0]["thesis"].is_object();
  uint32_t count0 = 0;
  const std::map<uint32_t, size_t> by_index = shards_by_index(shards, names, count0);
  const nlohmann::json forced = forced_differences(shards, names, thesis, options.force);
  nlohmann::json merged = shards[by_index.begin()->second];
  const nlohmann::json results = interleaved_results(shards, by_index);
  merged["results"] = results;
  // The whole-run studies come from shard 0 (the lowest shard that has them, for reports of versions
  // that ran them in every shard); with shard 0 missing they are absent, as the report is partial.
  if (!thesis) {
    const auto lowest_with = [&](const char* key, nlohmann::json none) {
      for (const auto& [index, i] : by_index) {
        const nlohmann::json v = shards[i].value(key, nlohmann::json());
        if (!v.empty()) return v;  // neither null nor an empty list
      }
      return none;
    };
    merged["speed_vs_error"] = lowest_with("speed_vs_error", nullptr);
    merged["coherence"] = lowest_with("coherence", nlohmann::json::array());
  }
  merged_context(merged, shards, by_index, count0, forced);
  if (thesis) {
    nlohmann::json rows = nlohmann::json::array();
    for (const auto& [index, i] : by_index)
      for (const auto& r : shards[i]["thesis"]["rows"]) rows.push_back(r);
    merged["thesis"]["rows"] = rows;
    merged["thesis"]["shard"] = "merged";
    merged["thesis"]["claims"] = thesis_claims(rows, merged["thesis"].value("index_speed", nlohmann::json()));
  } else if (!results.empty()) {
    // The miss costs of the context kept (the first shard present): shards of one run share a machine.
    const nlohmann::json* costs = json_at(merged["context"], {"miss_costs"});
    merged["cost_model"] = cost_model(results, costs ? *costs : nlohmann::json());
  }
  return merged;
}

}  // namespace raycurve
