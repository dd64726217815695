#include "raycurve/report_read.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include "raycurve/error.hpp"
#include "raycurve/report.hpp"
#include "raycurve/statistics.hpp"

namespace raycurve {

namespace {

// Every field that comparing and merging read, of the type they read it as: a report edited by hand or
// cut by another tool is refused naming the field, where reading it would have failed without a name
// or compared a negative count as a huge one.
void check_result(const nlohmann::json& r, const std::string& at) {
  const auto bad = [&](const std::string& field, const char* expected) {
    return InputError(at + field + " is not " + expected);
  };
  for (const char* k : {"scene", "layout", "voxel", "filter", "gradient", "rays"})
    if (r.contains(k) && !r[k].is_string()) throw bad(k, "a string");
  for (const char* k : {"median_s", "min_s", "max_s"}) {
    if (!r["time"].contains(k)) continue;
    const auto& t = r["time"][k];
    if (!t.is_number() || !std::isfinite(t.get<double>()) || t.get<double>() < 0)
      throw bad(std::string("time.") + k, "a time in seconds (a number >= 0)");
  }
  if (r.contains("image") && !(r["image"].is_array() && r["image"].size() == 2 && is_count(r["image"][0]) &&
                               is_count(r["image"][1])))
    throw bad("image", "[width, height]");
  if (r.contains("step") && !r["step"].is_number()) throw bad("step", "a number");
  if (r.contains("volume_memory") &&
      !(r["volume_memory"].is_object() && r["volume_memory"].contains("bytes") &&
        is_count(r["volume_memory"]["bytes"])))
    throw bad("volume_memory.bytes", "a count of bytes");
  if (r.contains("cameras")) {
    if (!r["cameras"].is_array()) throw bad("cameras", "a list of camera numbers");
    for (const auto& c : r["cameras"])
      if (!is_count(c)) throw bad("cameras", "a list of camera numbers");
  }
  if (r.contains("measured") && !r["measured"].is_null()) {
    if (!r["measured"].is_object()) throw bad("measured", "an object of counter values (or null)");
    for (const auto& [key, v] : r["measured"].items()) {
      if (!v.is_object()) throw bad("measured." + key, "a counter value (an object with value)");
      for (const char* k : {"value", "min", "max"})
        if (v.contains(k) &&
            !(v[k].is_number() && std::isfinite(v[k].get<double>()) && v[k].get<double>() >= 0))
          throw bad("measured." + key + "." + k, "a count (a number >= 0)");
    }
  }
  for (const auto& [policy, levels] : r["simulated"].items()) {
    if (levels.is_null()) continue;  // a policy that could not be simulated
    if (!levels.is_object()) throw bad("simulated." + policy, "an object of cache levels (or null)");
    for (const auto& [level, counts] : levels.items()) {
      if (!counts.is_object()) continue;  // per-level notes and the like: not counts
      if (counts.contains("misses") && !is_count(counts["misses"]))
        throw bad("simulated." + policy + "." + level + ".misses", "a count (a whole number >= 0)");
    }
  }
}

}  // namespace

Chases read_chases(const nlohmann::json& context, const std::string& at) {
  Chases c;
  if (!context.is_object() || !context.contains("miss_costs") || context["miss_costs"].is_null()) return c;
  const nlohmann::json& m = context["miss_costs"];
  const std::string where = at + "context.miss_costs";
  if (!m.is_object()) throw InputError(where + " is not an object");
  // One chase: {bytes, ns_per_load, ...}; returns its bytes.
  const auto chase = [&](const nlohmann::json& j, const std::string& field) -> uint64_t {
    if (!j.is_object() || !j.contains("bytes") || !is_count(j["bytes"]) || !j.contains("ns_per_load") ||
        !j["ns_per_load"].is_number() || !std::isfinite(j["ns_per_load"].get<double>()) ||
        !(j["ns_per_load"].get<double>() > 0))
      throw InputError(where + "." + field + " is not a chase ({bytes, ns_per_load > 0, ...})");
    const uint64_t bytes = j["bytes"].get<uint64_t>();
    // A pooled chase's `runs`: each run's latency, all of them readings of this size.
    const auto runs = [&](const nlohmann::json& o, const std::string& f, std::vector<double>& into) {
      if (!o.contains("runs")) return;
      const nlohmann::json& r = o["runs"];
      if (!r.is_array() || r.empty() || !std::all_of(r.begin(), r.end(), [](const nlohmann::json& v) {
            return v.is_number() && std::isfinite(v.get<double>()) && v.get<double>() > 0;
          }))
        throw InputError(where + "." + f + ".runs is not a list of latencies > 0");
      for (const auto& v : r) into.push_back(v.get<double>());
    };
    c.ns[bytes].push_back(j["ns_per_load"].get<double>());
    runs(j, field, c.ns[bytes]);
    if (j.contains("overlapped") && !j["overlapped"].is_null()) {
      const nlohmann::json& f = j["overlapped"];
      if (!f.is_object() || !f.contains("ns_per_load") || !f["ns_per_load"].is_number() ||
          !std::isfinite(f["ns_per_load"].get<double>()) || !(f["ns_per_load"].get<double>() > 0))
        throw InputError(where + "." + field + ".overlapped is not a floor ({ns_per_load > 0, ...} or null)");
      c.floor[bytes].push_back(f["ns_per_load"].get<double>());
      runs(f, field + ".overlapped", c.floor[bytes]);
    }
    return bytes;
  };
  const auto list = [&](const char* key) -> const nlohmann::json* {
    if (!m.contains(key)) return nullptr;
    if (!m[key].is_array()) throw InputError(where + "." + key + " is not a list");
    return &m[key];
  };
  if (const nlohmann::json* levels = list("levels"))
    for (size_t i = 0; i < levels->size(); ++i) {
      const nlohmann::json& l = (*levels)[i];
      if (!l.is_object() || !l.contains("chase"))
        throw InputError(where + ".levels[" + std::to_string(i) + "] has no chase");
      chase(l["chase"], "levels[" + std::to_string(i) + "].chase");
    }
  if (m.contains("beyond") && !m["beyond"].is_null()) chase(m["beyond"], "beyond");
  if (const nlohmann::json* by_data = list("last_level_by_data"))
    for (size_t i = 0; i < by_data->size(); ++i) {
      const nlohmann::json& d = (*by_data)[i];
      const std::string field = "last_level_by_data[" + std::to_string(i) + "]";
      if (!d.is_object() || !d.contains("data_bytes") || !is_count(d["data_bytes"]) || !d.contains("chase"))
        throw InputError(where + "." + field + " lacks data_bytes or chase");
      const uint64_t past = chase(d["chase"], field + ".chase");
      if (d.contains("before")) {
        if (chase(d["before"], field + ".before") != past)
          throw InputError(where + "." + field + ".before is not of the chase's size");
      }
      c.past_for_volume[d["data_bytes"].get<uint64_t>()] = past;
      if (d.contains("paused")) {
        const nlohmann::json& t = d["paused"];
        if (!t.is_object() || !t.contains("bytes") || !is_count(t["bytes"]) || !t.contains("lost_in_time") ||
            !t["lost_in_time"].is_boolean() || !t.contains("ratio") || !t["ratio"].is_number() ||
            !(t["ratio"].get<double>() >= 0) || !std::isfinite(t["ratio"].get<double>()))
          throw InputError(where + "." + field +
                           ".paused is not a pause test ({bytes, lost_in_time, ratio >= 0, ...})");
        if (t["bytes"].get<uint64_t>() != past)
          throw InputError(where + "." + field + ".paused is not of the chase's size");
        c.paused[past] = {true, t["lost_in_time"].get<bool>(), t["ratio"].get<double>()};
      }
    }
  // The chase past the last level at the largest volume is both `beyond` and that volume's: one reading.
  for (auto* readings : {&c.ns, &c.floor})
    for (auto& [bytes, ns] : *readings) {
      std::sort(ns.begin(), ns.end());
      ns.erase(std::unique(ns.begin(), ns.end()), ns.end());
    }
  return c;
}

double spread(const nlohmann::json& reading, const char* middle, const char* min, const char* max) {
  const double mid = reading.value(middle, 0.0);
  return mid > 0 ? (reading.value(max, mid) - reading.value(min, mid)) / mid : 0.0;
}

std::string report_name(const std::vector<std::string>& names, size_t i) {
  return i < names.size() ? names[i] : "report " + std::to_string(i);
}

std::string experiment_key(const nlohmann::json& r) {
  std::ostringstream k;
  k << r.value("scene", "?") << ' ' << r.value("layout", "?") << ' ' << r.value("voxel", "?") << ' '
    << r.value("filter", "?") << ' ' << r.value("gradient", "?") << ' ' << r.value("rays", "?");
  if (r.contains("image") && r["image"].is_array() && r["image"].size() == 2)
    k << ' ' << r["image"][0].get<int>() << 'x' << r["image"][1].get<int>();
  if (r.contains("step") && r["step"].is_number()) k << " step " << r["step"].get<double>();
  if (r.contains("cameras") && r["cameras"].is_array()) {
    k << " cams";
    for (const auto& c : r["cameras"]) k << (c == r["cameras"][0] ? " " : ",") << c.get<int>();
  }
  return k.str();
}

nlohmann::json read_json_report(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open the report");
  nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (j.is_discarded()) throw InputError(path + ": not JSON");
  return j;
}

nlohmann::json read_report(const std::string& path) {
  return check_report(read_json_report(path), path);
}

nlohmann::json check_report(nlohmann::json j, const std::string& path) {
  if (!j.is_object() || !j.contains("schema") || !j["schema"].is_string())
    throw InputError(path + ": not a raycurve report (no \"schema\")");
  if (const std::string schema = j["schema"].get<std::string>(); schema != kReportSchema) {
    // "raycurve-report/N" with N above this build's: a report of a later raycurve.
    const std::string ours = kReportSchema, kind = ours.substr(0, ours.find('/') + 1);
    const std::string number = schema.starts_with(kind) ? schema.substr(kind.size()) : "";
    if (!number.empty() && number.size() < 9 && number.find_first_not_of("0123456789") == std::string::npos &&
        std::stoul(number) > std::stoul(ours.substr(kind.size())))
      throw InputError(path + ": schema '" + schema + "' is of a newer raycurve: this one (" +
                       raycurve_version() + ") reads '" + ours + "'");
    throw InputError(path + ": schema '" + schema + "', expected a raycurve report ('" + ours + "')");
  }
  if (!j.contains("results") || !j["results"].is_array())
    throw InputError(path + ": \"results\" is missing or not a list");
  if (!j.contains("context") || !j["context"].is_object())
    throw InputError(path + ": \"context\" is missing or not an object");
  if (j.contains("partial") && !j["partial"].is_boolean())
    throw InputError(path + ": \"partial\" is not true or false");
  const auto& ctx = j["context"];
  if (ctx.contains("suite") && ctx["suite"].is_object() && ctx["suite"].contains("shard") &&
      !ctx["suite"]["shard"].is_string())
    throw InputError(path + ": context.suite.shard is not a string");
  read_chases(ctx, path + ": ");
  if (j.contains("thesis") && j["thesis"].is_object()) {
    const auto& t = j["thesis"];
    if (t.contains("shard") && !t["shard"].is_string())
      throw InputError(path + ": thesis.shard is not a string");
    if (!t.contains("rows") || !t["rows"].is_array())
      throw InputError(path + ": thesis.rows is missing or not a list");
  }
  for (size_t i = 0; i < j["results"].size(); ++i) {
    const auto& r = j["results"][i];
    if (!r.is_object() || !r.contains("time") || !r["time"].is_object() || !r["time"].contains("median_s") ||
        !r["time"]["median_s"].is_number() || !r.contains("simulated") || !r["simulated"].is_object())
      throw InputError(path + ": results[" + std::to_string(i) + "] lacks time.median_s or simulated");
    check_result(r, path + ": results[" + std::to_string(i) + "].");
  }
  return j;
}

std::optional<double> spread_of_runs(const nlohmann::json* runs) {
  if (!runs || !runs->is_array()) return std::nullopt;
  std::vector<double> v;
  for (const auto& x : *runs)
    if (x.is_number()) v.push_back(x.get<double>());
  if (v.empty()) return std::nullopt;
  const double mid = median(v);
  if (!(mid > 0)) return std::nullopt;
  return (*std::max_element(v.begin(), v.end()) - *std::min_element(v.begin(), v.end())) / mid;
}

}  // namespace raycurve
