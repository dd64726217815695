#include "raycurve/compare.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "raycurve/analysis.hpp"
#include "raycurve/error.hpp"
#include "raycurve/latency.hpp"
#include "raycurve/layout.hpp"
#include "raycurve/report.hpp"
#include "raycurve/sim/spec.hpp"
#include "raycurve/statistics.hpp"
#include "raycurve/thesis.hpp"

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

// The pointer chases of a report's context.miss_costs: each size's latencies (a pooled chase's, every
// run's), and the size of the chase past the last level taken for each volume size. Malformed entries are
// refused naming the field (`at` names the report); a report without miss costs has none.
struct Chases {
  std::map<uint64_t, std::vector<double>> ns;     // chase bytes -> ns per load of each chase of that size
  std::map<uint64_t, std::vector<double>> floor;  // the same for the overlapped floors, where taken
  std::map<uint64_t, uint64_t> past_for_volume;   // volume bytes -> bytes of its chase past the last level
  std::map<uint64_t, PauseVerdict> paused;        // chase bytes -> its pause test, where taken
};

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

}  // namespace

double spread(const nlohmann::json& reading, const char* middle, const char* min, const char* max) {
  const double mid = reading.value(middle, 0.0);
  return mid > 0 ? (reading.value(max, mid) - reading.value(min, mid)) / mid : 0.0;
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

size_t CostModelComparison::judged() const {
  return size_t(std::count_if(costs.begin(), costs.end(), [](const Cost& c) { return c.se_a && c.se_b; }));
}

size_t CostModelComparison::differing() const {
  return size_t(std::count_if(costs.begin(), costs.end(), [](const Cost& c) { return c.differs; }));
}

bool Comparison::memory_differs() const {
  return std::any_of(memory.begin(), memory.end(), [](const MemoryReading& m) { return m.differs(); });
}

bool Comparison::worse() const {
  return thesis.worse() || std::any_of(rows.begin(), rows.end(),
                                       [](const ComparisonRow& r) { return r.slower || r.misses_worse; });
}

namespace {

// The context fields that say where and how the numbers were taken. A report from before the round
// robin has no repetition_order: its repetitions were back to back.
std::vector<ContextDifference> context_differences(const nlohmann::json& a, const nlohmann::json& b) {
  static const std::vector<std::vector<const char*>> fields = {{"host"},
                                                               {"cpu"},
                                                               {"kernel"},
                                                               {"compiler"},
                                                               {"flags"},
                                                               {"build_type"},
                                                               {"raycurve_version"},
                                                               {"git_commit"},
                                                               {"protocol", "transparent_hugepages"},
                                                               {"protocol", "hypervisor"},
                                                               {"protocol", "address_randomization"},
                                                               {"suite", "repetitions"},
                                                               {"suite", "repetition_order"},
                                                               {"simulated_hierarchy", "lru", "levels"},
                                                               {"traced_loads"}};
  const auto text = [](const nlohmann::json& ctx, const std::vector<const char*>& path) -> std::string {
    const nlohmann::json* v = &ctx;
    for (const char* k : path) {
      if (!v->is_object() || !v->contains(k)) {
        if (std::string(path.back()) == "repetition_order" && ctx.contains("suite"))
          return "back_to_back (not recorded)";
        return "-";
      }
      v = &(*v)[k];
    }
    return v->is_string() ? v->get<std::string>() : v->dump();
  };
  std::vector<ContextDifference> out;
  const nlohmann::json &ca = a.at("context"), &cb = b.at("context");
  for (const auto& path : fields) {
    std::string name;
    for (const char* k : path) {
      if (!name.empty()) name += '.';
      name += k;
    }
    const std::string va = text(ca, path), vb = text(cb, path);
    if (va != vb) out.push_back({name, va, vb});
  }
  return out;
}

// Why two reports' parts cannot be compared where one or both lack it ("" where both have it): "neither
// report has <it>", "A has none", "B has none".
std::string lacking(bool has_a, bool has_b, const char* it) {
  if (has_a && has_b) return "";
  return !has_a && !has_b ? std::string("neither report has ") + it : !has_a ? "A has none" : "B has none";
}

// The string at `key` of an object; "" where it is missing, not a string, or `j` is not an object.
std::string string_at(const nlohmann::json& j, const char* key) {
  const nlohmann::json* v = json_at(j, {key});
  return v && v->is_string() ? v->get<std::string>() : std::string();
}

// A setting's value as text: "-" where it is missing (nullptr or null), a string as it is, the rest as JSON.
std::string value_text(const nlohmann::json* v) {
  return !v || v->is_null() ? std::string("-") : v->is_string() ? v->get<std::string>() : v->dump();
}

// The name of a speed_vs_error row within its part, by what the study varies there: "1/16" (the
// simulator's fraction of sets), "trilinear step 0.5" (the renderer's filter and step); "" where those
// fields are missing or of another type.
std::string study_row_key(bool simulator, const nlohmann::json& row) {
  if (!row.is_object()) return "";
  if (simulator) {
    const nlohmann::json* every = json_number(row, {"sample_every"});
    return every && every->is_number_unsigned() ? "1/" + std::to_string(every->get<uint64_t>()) : "";
  }
  const nlohmann::json *filter = json_at(row, {"filter"}), *step = json_number(row, {"step"});
  if (!filter || !filter->is_string() || !step) return "";
  std::ostringstream k;
  k << filter->get<std::string>() << " step " << step->get<double>();
  return k.str();
}

// The largest relative error of a simulator row's levels; 0 where it has none.
double largest_error(const nlohmann::json& row) {
  double e = 0;
  if (const nlohmann::json* errors = json_at(row, {"relative_error"}); errors && errors->is_object())
    for (const auto& [level, v] : errors->items())
      if (v.is_number()) e = std::max(e, v.get<double>());
  return e;
}

// The two reports' speed against error studies, row by row (StudyRow), each part compared where both
// made it with the same scene, layout, filter, camera, image and reference.
StudyComparison compare_studies(const nlohmann::json& a, const nlohmann::json& b, double threshold) {
  StudyComparison out;
  const nlohmann::json *sa = json_at(a, {"speed_vs_error"}), *sb = json_at(b, {"speed_vs_error"});
  for (const char* part : {"simulator", "renderer"}) {
    const bool simulator = std::string(part) == "simulator";
    std::string& why = simulator ? out.simulator : out.renderer;
    const nlohmann::json *pa = sa && sa->is_object() ? json_at(*sa, {part}) : nullptr,
                         *pb = sb && sb->is_object() ? json_at(*sb, {part}) : nullptr;
    const bool has_a = pa && pa->is_object(), has_b = pb && pb->is_object();
    if (!has_a || !has_b) {
      why = lacking(has_a, has_b, "it");
      continue;
    }
    const nlohmann::json *ra = json_at(*pa, {"rows"}), *rb = json_at(*pb, {"rows"});
    if (!ra || !rb || !ra->is_array() || !rb->is_array()) {
      why = std::string(!ra || !ra->is_array() ? "A" : "B") + "'s rows are not a list";
      continue;
    }
    nlohmann::json setting_a = *pa, setting_b = *pb;
    setting_a.erase("rows");
    setting_b.erase("rows");
    if (setting_a != setting_b) {
      why = "another scene, layout, filter, camera, image or reference (A " + setting_a.dump() + ", B " +
            setting_b.dump() + ")";
      continue;
    }
    std::map<std::string, const nlohmann::json*> in_b;
    for (const auto& row : *rb)
      if (const std::string k = study_row_key(simulator, row); !k.empty()) in_b.emplace(k, &row);
    std::set<std::string> matched;
    for (const auto& x : *ra) {
      const std::string key = study_row_key(simulator, x);
      if (key.empty()) continue;
      const auto it = in_b.find(key);
      if (it == in_b.end()) {
        out.only_a.push_back(std::string(part) + " " + key);
        continue;
      }
      matched.insert(key);
      const nlohmann::json& y = *it->second;
      // The full simulation is timed; a sampled row is read as its speed-up over it, paired in its run.
      const bool speedup = simulator && key != "1/1";
      const char* reading = speedup ? "speedup" : "seconds";
      const nlohmann::json *va = json_number(x, {reading}), *vb = json_number(y, {reading});
      if (!va || !vb) continue;
      StudyRow row;
      row.part = part;
      row.key = key;
      row.reading = reading;
      row.a = va->get<double>();
      row.b = vb->get<double>();
      row.ratio = row.a > 0 ? row.b / row.a : 1.0;
      const char* runs = speedup ? "speedup_runs" : "runs";
      const auto spread_a = spread_of_runs(json_at(x, {runs})), spread_b = spread_of_runs(json_at(y, {runs}));
      if (spread_a && spread_b) row.noise = std::max(*spread_a, *spread_b);
      row.moved = row.a > 0 && std::abs(row.ratio - 1) > std::max(row.noise.value_or(0.0), threshold);
      if (simulator) {
        row.error_a = largest_error(x);
        row.error_b = largest_error(y);
        // Over the levels both simulated, by name; other levels are another hierarchy, said apart.
        const nlohmann::json *ea = json_at(x, {"relative_error"}), *eb = json_at(y, {"relative_error"});
        if (ea && eb && ea->is_object() && eb->is_object()) {
          std::set<std::string> la, lb;
          for (const auto& [level, v] : ea->items()) {
            la.insert(level);
            if (eb->contains(level) && (*eb)[level] != v) row.error_differs = true;
          }
          for (const auto& [level, v] : eb->items()) lb.insert(level);
          row.same_levels = la == lb;
        }
      } else {
        const nlohmann::json *ea = json_number(x, {"rmse"}), *eb = json_number(y, {"rmse"});
        row.error_a = ea ? ea->get<double>() : 0;
        row.error_b = eb ? eb->get<double>() : 0;
        row.error_differs = row.error_a != row.error_b;
      }
      const char* work = simulator ? "accesses" : "samples";
      row.same_work = x.value(work, nlohmann::json()) == y.value(work, nlohmann::json());
      out.rows.push_back(row);
    }
    for (const auto& [key, row] : in_b)
      if (!matched.count(key)) out.only_b.push_back(std::string(part) + " " + key);
  }
  return out;
}

// Where a layout comes in the layouts' own order (scanline, morton, hilbert, bricked), others after them.
int layout_rank(const std::string& layout) {
  const auto it = std::find_if(std::begin(kAllLayouts), std::end(kAllLayouts),
                               [&](LayoutKind k) { return layout == layout_name(k); });
  return int(it - std::begin(kAllLayouts));
}

// A thesis row's configuration as text, "" where a field is missing or of another type.
std::string thesis_row_key(const nlohmann::json& row) {
  if (!row.is_object()) return "";
  std::string key;
  for (const char* k : {"volume", "layout", "filter", "rays"}) {
    const nlohmann::json* v = json_at(row, {k});
    if (!v || !v->is_string()) return "";
    key += v->get<std::string>() + " ";
  }
  const nlohmann::json *bytes = json_number(row, {"cache_bytes"}), *ways = json_number(row, {"ways"}),
                       *line = json_number(row, {"line_bytes"});
  if (!bytes || !ways || !bytes->is_number_unsigned() || !ways->is_number_unsigned()) return "";
  key += sim::size_text(bytes->get<uint64_t>()) + " " + std::to_string(ways->get<uint64_t>()) + "-way";
  if (line && line->is_number_unsigned()) key += " " + std::to_string(line->get<uint64_t>()) + "B";
  return key;
}

// A thesis row's misses per filter application; none where it has no such number or no misses.
std::optional<double> per_application(const nlohmann::json& row) {
  if (const nlohmann::json* v = json_number(row, {"misses_per_filter_application"})) return v->get<double>();
  const nlohmann::json *m = json_number(row, {"misses"}), *f = json_number(row, {"filter_applications"});
  if (m && f && f->get<double>() > 0) return m->get<double>() / f->get<double>();
  return std::nullopt;
}

ThesisComparison compare_theses(const nlohmann::json& a, const nlohmann::json& b, double threshold) {
  ThesisComparison out;
  const nlohmann::json *ta = json_at(a, {"thesis"}), *tb = json_at(b, {"thesis"});
  const bool has_a = ta && ta->is_object(), has_b = tb && tb->is_object();
  if (!has_a || !has_b) {
    out.why = lacking(has_a, has_b, "one");
    return out;
  }
  for (const char* k : {"sweep", "image", "images", "ray_spacing", "bend_degrees", "scatter_every", "cameras",
                        "step", "voxel", "gradient"}) {
    const nlohmann::json va = ta->value(k, nlohmann::json()), vb = tb->value(k, nlohmann::json());
    if (va != vb) out.settings.push_back({std::string("thesis.") + k, value_text(&va), value_text(&vb)});
  }
  const nlohmann::json *ra = json_at(*ta, {"rows"}), *rb = json_at(*tb, {"rows"});
  if (!ra || !rb || !ra->is_array() || !rb->is_array()) {
    out.why = std::string(!ra || !ra->is_array() ? "A" : "B") + "'s thesis.rows is not a list";
    return out;
  }
  std::map<std::string, const nlohmann::json*> in_b;
  for (const auto& row : *rb)
    if (const std::string k = thesis_row_key(row); !k.empty()) in_b.emplace(k, &row);
  std::map<std::tuple<int, std::string, uint64_t>, std::vector<double>> by_cell;
  std::set<std::string> matched;
  for (const auto& x : *ra) {
    const std::string key = thesis_row_key(x);
    if (key.empty()) continue;
    const auto it = in_b.find(key);
    if (it == in_b.end()) {
      ++out.only_a;
      continue;
    }
    if (!matched.insert(key).second) continue;  // a row given twice is matched once
    const nlohmann::json& y = *it->second;
    const auto pa = per_application(x), pb = per_application(y);
    if (!pa || !pb) continue;
    ++out.matched;
    const double ratio = *pa > 0 ? *pb / *pa : (*pb > 0 ? 2.0 : 1.0);  // from none to some: more
    out.more_misses += ratio > 1 + threshold;
    out.fewer_misses += ratio < 1 - threshold;
    const std::string layout = x["layout"].get<std::string>();
    by_cell[{layout_rank(layout), layout, x["cache_bytes"].get<uint64_t>()}].push_back(ratio);
    const nlohmann::json *ma = json_number(x, {"misses"}), *mb = json_number(y, {"misses"});
    if (out.settings.empty() && ma && mb && *ma != *mb && ma->is_number_unsigned() &&
        mb->is_number_unsigned())
      out.changed.push_back({key, ma->get<uint64_t>(), mb->get<uint64_t>()});
  }
  for (const auto& [key, row] : in_b)
    if (!matched.count(key)) ++out.only_b;
  for (auto& [cell, ratios] : by_cell) {
    std::sort(ratios.begin(), ratios.end());
    out.cells.push_back(
        {std::get<1>(cell), std::get<2>(cell), ratios.size(), median(ratios), ratios.front(), ratios.back()});
  }
  // The claims of both, in A's order, then B's own.
  const auto verdict = [](const nlohmann::json* claims, const std::string& id) -> std::string {
    if (!claims || !claims->is_array()) return "-";
    for (const auto& c : *claims)
      if (c.is_object() && c.value("id", nlohmann::json()) == id) {
        const nlohmann::json h = c.value("holds", nlohmann::json());
        return h.is_boolean() ? (h.get<bool>() ? "holds" : "does not hold") : "not judged";
      }
    return "-";
  };
  const nlohmann::json *ca = json_at(*ta, {"claims"}), *cb = json_at(*tb, {"claims"});
  std::set<std::string> ids;
  for (const nlohmann::json* claims : {ca, cb})
    if (claims && claims->is_array())
      for (const auto& c : *claims) {
        const nlohmann::json id = c.is_object() ? c.value("id", nlohmann::json()) : nlohmann::json();
        if (!id.is_string() || !ids.insert(id.get<std::string>()).second) continue;
        const nlohmann::json text = c.value("claim", nlohmann::json());
        out.claims.push_back({id.get<std::string>(), text.is_string() ? text.get<std::string>() : "",
                              verdict(ca, id.get<std::string>()), verdict(cb, id.get<std::string>())});
      }
  return out;
}

// One cost both reports have: B over A, and whether it differs, judged only where both carry standard
// errors (`judge` false where the fits priced other misses).
CostModelComparison::Cost cost_pair(const std::string& model, const std::string& filter,
                                    const std::string& what, double a, double b, const nlohmann::json* se_a,
                                    const nlohmann::json* se_b, bool judge, double threshold) {
  CostModelComparison::Cost c{model, filter, what, a, b, {}, {}, {}, {}, {}, false};
  if (a > 0) c.ratio = b / a;
  if (se_a && se_b) {
    c.se_a = se_a->get<double>();
    c.se_b = se_b->get<double>();
    const double apart = std::abs(b - a), noise = 2 * std::sqrt(*c.se_a * *c.se_a + *c.se_b * *c.se_b);
    c.differs = judge && apart > noise && (!c.ratio || std::abs(*c.ratio - 1) > threshold);
  }
  return c;
}

// Each price of a miss both objects hold ({"L1": ns, ...} or {"4194304": ns, ...}), in A's order or,
// for sizes, ascending.
void compare_prices(CostModelComparison& out, const std::string& model, const std::string& filter,
                    const nlohmann::json* pa, const nlohmann::json* pb, bool by_bytes) {
  if (!pa || !pb || !pa->is_object() || !pb->is_object()) return;
  std::vector<std::pair<uint64_t, std::string>> keys;
  for (const auto& [k, v] : pa->items()) {
    if (!v.is_number() || !pb->contains(k) || !(*pb)[k].is_number()) continue;
    uint64_t bytes = 0;
    if (by_bytes) {
      if (k.empty() || k.size() > 19 || k.find_first_not_of("0123456789") != std::string::npos) continue;
      bytes = std::stoull(k);
    }
    keys.emplace_back(bytes, k);
  }
  if (by_bytes) std::sort(keys.begin(), keys.end());
  for (const auto& [bytes, k] : keys)
    out.costs.push_back(
        cost_pair(model, filter, by_bytes ? "last level at " + sim::size_text(bytes) : k + " ns per miss",
                  (*pa)[k].get<double>(), (*pb)[k].get<double>(), nullptr, nullptr, false, 0));
}

// A model's fits (a list of per-filter fits in each report), matched by filter: R^2, each layout's cost
// of a sample with its memory share, and the prices of a miss that the fit itself made.
void compare_fits(CostModelComparison& out, const std::string& model, const nlohmann::json* fa,
                  const nlohmann::json* fb, double threshold) {
  const bool has_a = fa && fa->is_array(), has_b = fb && fb->is_array();
  if (!has_a || !has_b) {
    if (has_a && !fa->empty()) out.only_a.push_back(model);
    if (has_b && !fb->empty()) out.only_b.push_back(model);
    return;
  }
  const bool free = model == "fitted", judge = out.settings.empty();
  std::map<std::string, const nlohmann::json*> in_b;
  for (const auto& y : *fb)
    if (const std::string k = string_at(y, "filter"); !k.empty()) in_b.emplace(k, &y);
  std::set<std::string> matched;
  for (const auto& x : *fa) {
    const std::string filter = string_at(x, "filter");
    if (filter.empty()) continue;
    const auto it = in_b.find(filter);
    if (it == in_b.end()) {
      out.only_a.push_back(model + " " + filter);
      continue;
    }
    if (!matched.insert(filter).second) continue;  // a filter given twice is matched once
    const nlohmann::json& y = *it->second;
    // The free fit keeps its R^2 and prices under "fit" (null where it could not fit).
    const nlohmann::json *ga = free ? json_at(x, {"fit"}) : &x, *gb = free ? json_at(y, {"fit"}) : &y;
    if (ga && !ga->is_object()) ga = nullptr;
    if (gb && !gb->is_object()) gb = nullptr;
    CostModelComparison::Fit fit{model, filter, {}, {}, {}, {}, {}};
    if (const nlohmann::json* r = ga ? json_number(*ga, {"r2"}) : nullptr) fit.r2_a = r->get<double>();
    if (const nlohmann::json* r = gb ? json_number(*gb, {"r2"}) : nullptr) fit.r2_b = r->get<double>();
    fit.reason_a = string_at(x, "reason");
    fit.reason_b = string_at(y, "reason");
    out.fits.push_back(fit);
    const nlohmann::json *la = json_at(x, {"layouts"}), *lb = json_at(y, {"layouts"});
    if (la && lb && la->is_object() && lb->is_object()) {
      std::vector<std::pair<int, std::string>> layouts;
      for (const auto& [name, v] : la->items())
        if (v.is_object() && lb->contains(name) && (*lb)[name].is_object())
          layouts.emplace_back(layout_rank(name), name);
      std::sort(layouts.begin(), layouts.end());
      for (const auto& [rank, name] : layouts) {
        const nlohmann::json &va = (*la)[name], &vb = (*lb)[name];
        const nlohmann::json *na = json_number(va, {"ns_per_sample"}),
                             *nb = json_number(vb, {"ns_per_sample"});
        if (!na || !nb) continue;
        CostModelComparison::Cost c = cost_pair(model, filter, name + " ns per sample", na->get<double>(),
                                                nb->get<double>(), json_number(va, {"ns_per_sample_se"}),
                                                json_number(vb, {"ns_per_sample_se"}), judge, threshold);
        if (const nlohmann::json* m = json_number(va, {"memory_share"})) c.share_a = m->get<double>();
        if (const nlohmann::json* m = json_number(vb, {"memory_share"})) c.share_b = m->get<double>();
        out.costs.push_back(c);
      }
    }
    if (free && ga && gb) {
      for (const char* level : {"L1", "L2"}) {
        const std::string key = std::string("ns_per_") + level + "_miss";
        const nlohmann::json *pa = json_number(*ga, {key.c_str()}), *pb = json_number(*gb, {key.c_str()});
        if (!pa || !pb) continue;
        const std::string se = key + "_se";
        out.costs.push_back(cost_pair(model, filter, std::string("ns per ") + level + " miss",
                                      pa->get<double>(), pb->get<double>(), json_number(*ga, {se.c_str()}),
                                      json_number(*gb, {se.c_str()}), judge, threshold));
      }
    } else if (!free) {
      compare_prices(out, model, filter, json_at(x, {"ns_per_miss"}), json_at(y, {"ns_per_miss"}), false);
    }
  }
  for (const auto& [filter, y] : in_b)
    if (!matched.count(filter)) out.only_b.push_back(model + " " + filter);
}

CostModelComparison compare_cost_models(const nlohmann::json& a, const nlohmann::json& b, double threshold) {
  CostModelComparison out;
  const nlohmann::json *ma = json_at(a, {"cost_model"}), *mb = json_at(b, {"cost_model"});
  const bool has_a = ma && ma->is_object(), has_b = mb && mb->is_object();
  if (!has_a || !has_b) {
    out.why = lacking(has_a, has_b, "one");
    return out;
  }
  if (const std::string va = value_text(json_at(*ma, {"misses"})), vb = value_text(json_at(*mb, {"misses"}));
      va != vb)
    out.settings.push_back({"cost_model.misses", va, vb});
  compare_fits(out, "fitted", json_at(*ma, {"fits"}), json_at(*mb, {"fits"}), threshold);
  // The calibrated models: each a part of `calibrated` (itself the first), with its prices shared by
  // every filter's fit, or a reason where it could not price the misses.
  const nlohmann::json *ca = json_at(*ma, {"calibrated"}), *cb = json_at(*mb, {"calibrated"});
  struct Part {
    const char* model;
    const char* key;     // under calibrated; nullptr for calibrated itself
    const char* prices;  // the prices every fit shares; nullptr where each fit has its own
  };
  for (const Part& p : {Part{"calibrated", nullptr, "ns_per_miss"},
                        Part{"overlapped", "overlapped", "ns_per_miss"}, Part{"bounded", "bounded", nullptr},
                        Part{"by volume size", "by_volume_size", "last_level_ns_per_miss_by_data_bytes"}}) {
    const auto part = [&](const nlohmann::json* c) -> const nlohmann::json* {
      if (!c || !c->is_object()) return nullptr;
      const nlohmann::json* v = p.key ? json_at(*c, {p.key}) : c;
      return v && v->is_object() ? v : nullptr;
    };
    const nlohmann::json *pa = part(ca), *pb = part(cb);
    if (!pa || !pb) {
      if (pa) out.only_a.push_back(p.model);
      if (pb) out.only_b.push_back(p.model);
      continue;
    }
    CostModelComparison::Fit shared{p.model, "", {}, {}, string_at(*pa, "reason"), string_at(*pb, "reason"),
                                    ""};
    if (!p.key) {  // levels whose own chase did not hold in the run are priced at that run's memory
      const auto held = [&](const nlohmann::json& c) {  // "-" where none is named
        const nlohmann::json* v = json_at(c, {"levels_not_held"});
        return v && !(v->is_array() && v->empty()) ? value_text(v) : std::string("-");
      };
      const std::string na = held(*pa), nb = held(*pb);
      if (na != "-" || nb != "-") shared.note = "levels not held: A " + na + ", B " + nb;
    }
    // Where every volume was priced by the one chase past the last level, these fits repeat the first.
    const nlohmann::json *first_a = json_at(*ca, {"fits"}), *first_b = json_at(*cb, {"fits"}),
                         *own_a = json_at(*pa, {"fits"}), *own_b = json_at(*pb, {"fits"});
    const bool repeats = p.key && std::string(p.key) == "by_volume_size" && first_a && own_a && first_b &&
                         own_b && *first_a == *own_a && *first_b == *own_b;
    if (repeats) shared.note = "its fits repeat calibrated's in both (every volume priced by the one chase)";
    if (p.prices || !shared.reason_a.empty() || !shared.reason_b.empty()) out.fits.push_back(shared);
    if (p.prices)
      compare_prices(out, p.model, "", json_at(*pa, {p.prices}), json_at(*pb, {p.prices}),
                     std::string(p.prices) != "ns_per_miss");
    if (!repeats) compare_fits(out, p.model, own_a, own_b, threshold);
  }
  return out;
}
}  // namespace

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

Comparison compare_reports(const nlohmann::json& a, const nlohmann::json& b, const CompareOptions& o) {
  std::map<std::string, const nlohmann::json*> in_b;
  for (const auto& r : b.at("results")) in_b[experiment_key(r)] = &r;
  Comparison c;
  const Chases chases_a = read_chases(a.at("context"), "A: "), chases_b = read_chases(b.at("context"), "B: ");
  // The readings of one size in both reports, as ranges (sorted, so front and back are the ends).
  const auto range = [](const std::map<uint64_t, std::vector<double>>& in_a,
                        const std::map<uint64_t, std::vector<double>>& in_b, uint64_t bytes) {
    LatencyRange r;
    const auto ia = in_a.find(bytes), ib = in_b.find(bytes);
    if (ia == in_a.end() || ib == in_b.end() || ia->second.empty() || ib->second.empty()) return r;
    const std::vector<double>&ns_a = ia->second, &ns_b = ib->second;
    r = {true, ns_a.front(), ns_a.back(), ns_b.front(), ns_b.back(), median(ns_b) / median(ns_a), false};
    r.differs = r.b_min > r.a_max * (1 + kMemoryChange) || r.a_min > r.b_max * (1 + kMemoryChange);
    return r;
  };
  std::map<uint64_t, size_t> memory_at;  // chase bytes -> index in c.memory
  for (const auto& [bytes, ns_a] : chases_a.ns) {
    MemoryReading m{
        bytes, range(chases_a.ns, chases_b.ns, bytes), range(chases_a.floor, chases_b.floor, bytes), {}, {}};
    if (!m.dependent.present) continue;
    if (const auto pa = chases_a.paused.find(bytes); pa != chases_a.paused.end()) m.paused_a = pa->second;
    if (const auto pb = chases_b.paused.find(bytes); pb != chases_b.paused.end()) m.paused_b = pb->second;
    memory_at[bytes] = c.memory.size();
    c.memory.push_back(m);
  }
  // The chase past the last level at a result's volume size, in each report.
  const auto volume_chase = [](const nlohmann::json& r, const Chases& ch) -> uint64_t {
    const nlohmann::json* v = json_number(r, {"volume_memory", "bytes"});
    if (!v) return 0;
    const auto it = ch.past_for_volume.find(v->get<uint64_t>());
    return it == ch.past_for_volume.end() ? 0 : it->second;
  };
  std::set<std::string> matched;
  // The simulated counts of like streams: where one report traced every load and the other the voxels
  // alone (context.traced_loads; reports before it traced the voxels alone), the voxels' counts of both.
  const auto traced = [](const nlohmann::json& r) {
    const nlohmann::json& ctx = r.at("context");
    return ctx.contains("traced_loads") && ctx["traced_loads"].is_string()
               ? ctx["traced_loads"].get<std::string>()
               : std::string(trace_scope_name(TraceScope::voxels));
  };
  const std::string all = trace_scope_name(TraceScope::all);
  const bool like = traced(a) == traced(b);
  const char* sim_a = !like && traced(a) == all ? "simulated_voxels" : "simulated";
  const char* sim_b = !like && traced(b) == all ? "simulated_voxels" : "simulated";
  for (const auto& ra : a.at("results")) {
    const std::string key = experiment_key(ra);
    const auto it = in_b.find(key);
    if (it == in_b.end()) {
      c.only_a.push_back(key);
      continue;
    }
    matched.insert(key);
    const nlohmann::json& rb = *it->second;
    ComparisonRow row;
    row.key = key;
    row.time_a = ra["time"]["median_s"].get<double>();
    row.time_b = rb["time"]["median_s"].get<double>();
    row.ratio = row.time_a > 0 ? row.time_b / row.time_a : 1.0;
    row.noise = std::max(spread(ra["time"]), spread(rb["time"]));
    const double limit = std::max(row.noise, o.threshold);
    row.slower = row.ratio - 1 > limit;
    row.faster = 1 - row.ratio > limit;
    const uint64_t past = volume_chase(ra, chases_a);
    if (past != 0 && past == volume_chase(rb, chases_b) && memory_at.count(past)) {
      const MemoryReading& m = c.memory[memory_at[past]];
      row.memory_ratio = m.dependent.ratio;
      row.memory_floor_ratio = m.floor.present ? m.floor.ratio : 0;
      row.memory_differs = m.differs();
    }
    static const nlohmann::json kNone = nlohmann::json::object();
    const nlohmann::json& counts_a = ra.contains(sim_a) && ra[sim_a].is_object() ? ra[sim_a] : kNone;
    for (const auto& [policy, levels] : counts_a.items()) {
      if (!levels.is_object()) continue;
      for (const auto& [level, s] : levels.items()) {
        // Counts that read_report checked, where both reports have them.
        const nlohmann::json *in_a = json_number(s, {"misses"}),
                             *in_b = json_number(rb, {sim_b, policy.c_str(), level.c_str(), "misses"});
        if (!in_a || !in_b) continue;
        const uint64_t ma = in_a->get<uint64_t>(), mb = in_b->get<uint64_t>();
        row.misses.emplace_back(level + "@" + policy, ma, mb);
        const double rel = ma ? (double(mb) - double(ma)) / double(ma) : (mb ? 1.0 : 0.0);
        row.misses_worse |= rel > o.threshold;
        row.misses_better |= -rel > o.threshold;
      }
    }
    // The hardware counts both measured, judged as the time is: against their spread and the threshold.
    for (const char* key : {"l1d_demand_misses", "l1d_fills", "l2_demand_misses"}) {
      const nlohmann::json *va = json_at(ra, {"measured", key}), *vb = json_at(rb, {"measured", key});
      if (!va || !vb || !va->is_object() || !vb->is_object() || !va->contains("value") ||
          !vb->contains("value"))
        continue;
      ComparisonRow::Measured m{key, (*va)["value"].get<double>(), (*vb)["value"].get<double>(), 1, 0, false};
      m.ratio = m.a > 0 ? m.b / m.a : (m.b > 0 ? 0 : 1);
      m.noise = std::max(spread(*va, "value", "min", "max"), spread(*vb, "value", "min", "max"));
      m.moved = m.a > 0 && std::abs(m.ratio - 1) > std::max(m.noise, o.threshold);
      row.measured.push_back(m);
    }
    c.rows.push_back(row);
  }
  for (const auto& [key, r] : in_b)
    if (!matched.count(key)) c.only_b.push_back(key);
  c.context = context_differences(a, b);
  c.study = compare_studies(a, b, o.threshold);
  c.thesis = compare_theses(a, b, o.threshold);
  c.cost_model = compare_cost_models(a, b, o.threshold);
  return c;
}

nlohmann::json to_json(const Comparison& c) {
  nlohmann::json rows = nlohmann::json::array();
  for (const ComparisonRow& r : c.rows) {
    nlohmann::json m = nlohmann::json::object();
    for (const auto& [name, ma, mb] : r.misses) m[name] = {{"a", ma}, {"b", mb}};
    nlohmann::json measured = nlohmann::json::object();
    for (const ComparisonRow::Measured& x : r.measured)
      measured[x.key] = {{"a", x.a}, {"b", x.b}, {"ratio", x.ratio}, {"noise", x.noise}, {"moved", x.moved}};
    rows.push_back({{"experiment", r.key},
                    {"time_a_s", r.time_a},
                    {"time_b_s", r.time_b},
                    {"ratio", r.ratio},
                    {"noise", r.noise},
                    {"slower", r.slower},
                    {"faster", r.faster},
                    {"misses", m},
                    {"misses_worse", r.misses_worse},
                    {"misses_better", r.misses_better},
                    {"measured", measured},
                    {"memory_ratio", r.memory_ratio > 0 ? nlohmann::json(r.memory_ratio) : nlohmann::json()},
                    {"memory_floor_ratio",
                     r.memory_floor_ratio > 0 ? nlohmann::json(r.memory_floor_ratio) : nlohmann::json()},
                    {"memory_differs", r.memory_differs}});
  }
  nlohmann::json memory = nlohmann::json::array();
  const auto range = [](const LatencyRange& r) -> nlohmann::json {
    if (!r.present) return nullptr;
    return {{"a_ns_min", r.a_min}, {"a_ns_max", r.a_max}, {"b_ns_min", r.b_min},
            {"b_ns_max", r.b_max}, {"ratio", r.ratio},    {"differs", r.differs}};
  };
  const auto paused = [](const PauseVerdict& p) -> nlohmann::json {
    if (!p.present) return nullptr;
    return {{"lost_in_time", p.lost_in_time}, {"ratio", p.ratio}};
  };
  for (const MemoryReading& m : c.memory)
    memory.push_back({{"bytes", m.bytes},
                      {"dependent", range(m.dependent)},
                      {"floor", range(m.floor)},
                      {"paused", {{"a", paused(m.paused_a)}, {"b", paused(m.paused_b)}}},
                      {"differs", m.differs()}});
  const auto differences = [](const std::vector<ContextDifference>& list) {
    nlohmann::json out = nlohmann::json::array();
    for (const ContextDifference& d : list) out.push_back({{"field", d.field}, {"a", d.a}, {"b", d.b}});
    return out;
  };
  const nlohmann::json context = differences(c.context);
  nlohmann::json study_rows = nlohmann::json::array();
  for (const StudyRow& r : c.study.rows)
    study_rows.push_back({{"part", r.part},
                          {"row", r.key},
                          {"reading", r.reading},
                          {"a", r.a},
                          {"b", r.b},
                          {"ratio", r.ratio},
                          {"noise", r.noise ? nlohmann::json(*r.noise) : nlohmann::json()},
                          {"moved", r.moved},
                          {"error_a", r.error_a},
                          {"error_b", r.error_b},
                          {"error_differs", r.error_differs},
                          {"same_work", r.same_work},
                          {"same_levels", r.same_levels}});
  const auto compared = [](const std::string& why) -> nlohmann::json {
    return why.empty() ? nlohmann::json("compared") : nlohmann::json("not compared: " + why);
  };
  const nlohmann::json study = {{"simulator", compared(c.study.simulator)},
                                {"renderer", compared(c.study.renderer)},
                                {"rows", study_rows},
                                {"only_a", c.study.only_a},
                                {"only_b", c.study.only_b}};
  nlohmann::json thesis = nullptr;
  if (c.thesis.why != "neither report has one") {
    const ThesisComparison& t = c.thesis;
    nlohmann::json cells = nlohmann::json::array(), changed = nlohmann::json::array(),
                   claims = nlohmann::json::array();
    for (const auto& x : t.cells)
      cells.push_back({{"layout", x.layout},
                       {"cache_bytes", x.cache_bytes},
                       {"rows", x.rows},
                       {"median_ratio", x.median},
                       {"min_ratio", x.min},
                       {"max_ratio", x.max}});
    for (const auto& x : t.changed)
      changed.push_back({{"row", x.key}, {"misses_a", x.misses_a}, {"misses_b", x.misses_b}});
    for (const auto& x : t.claims)
      claims.push_back({{"id", x.id}, {"claim", x.claim}, {"a", x.a}, {"b", x.b}});
    thesis = {{"compared", compared(t.why)},
              {"settings_differ", differences(t.settings)},
              {"matched", t.matched},
              {"only_a", t.only_a},
              {"only_b", t.only_b},
              {"more_misses", t.more_misses},
              {"fewer_misses", t.fewer_misses},
              {"by_layout_and_size", cells},
              {"changed", changed},
              {"claims", claims},
              {"worse", t.worse()}};
  }
  nlohmann::json cost = nullptr;
  if (c.cost_model.why != "neither report has one") {
    const CostModelComparison& m = c.cost_model;
    const auto optional = [](const std::optional<double>& v) {
      return v ? nlohmann::json(*v) : nlohmann::json();
    };
    const auto reason = [](const std::string& r) { return r.empty() ? nlohmann::json() : nlohmann::json(r); };
    nlohmann::json fits = nlohmann::json::array(), costs = nlohmann::json::array();
    for (const auto& f : m.fits)
      fits.push_back({{"model", f.model},
                      {"filter", f.filter.empty() ? nlohmann::json() : nlohmann::json(f.filter)},
                      {"r2_a", optional(f.r2_a)},
                      {"r2_b", optional(f.r2_b)},
                      {"reason_a", reason(f.reason_a)},
                      {"reason_b", reason(f.reason_b)},
                      {"note", reason(f.note)}});
    for (const auto& x : m.costs)
      costs.push_back({{"model", x.model},
                       {"filter", x.filter.empty() ? nlohmann::json() : nlohmann::json(x.filter)},
                       {"cost", x.what},
                       {"a", x.a},
                       {"b", x.b},
                       {"ratio", optional(x.ratio)},
                       {"se_a", optional(x.se_a)},
                       {"se_b", optional(x.se_b)},
                       {"memory_share_a", optional(x.share_a)},
                       {"memory_share_b", optional(x.share_b)},
                       {"differs", x.differs}});
    cost = {{"compared", compared(m.why)},
            {"settings_differ", differences(m.settings)},
            {"fits", fits},
            {"costs", costs},
            {"only_a", m.only_a},
            {"only_b", m.only_b},
            {"judged", m.judged()},
            {"differing", m.differing()}};
  }
  return {{"rows", rows},
          {"thesis", thesis},
          {"cost_model", cost},
          {"only_a", c.only_a},
          {"only_b", c.only_b},
          {"context_differences", context},
          {"memory", memory},
          {"memory_differs", c.memory_differs()},
          {"speed_vs_error", study},
          {"worse", c.worse()}};
}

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

std::string field_name(const std::vector<const char*>& path) {
  std::string out;
  for (const char* k : path) out.append(out.empty() ? "" : ".").append(k);
  return out;
}

nlohmann::json field_at(const nlohmann::json& report, const std::vector<const char*>& path) {
  const nlohmann::json* v = json_at(report, path);
  return v ? *v : nullptr;
}

std::string shown_value(const nlohmann::json& v) {
  std::string t = v.is_null() ? "absent" : v.dump();
  if (t.size() > 60) t.resize(57), t.append("...");
  return t;
}

}  // namespace

nlohmann::json merge_reports(const std::vector<nlohmann::json>& shards, const std::vector<std::string>& names,
                             const MergeOptions& options) {
  if (shards.empty()) throw InputError("merge: no reports given");
  auto name = [&](size_t i) { return i < names.size() ? names[i] : "report " + std::to_string(i); };
  auto shard_of = [&](size_t i, uint32_t& index, uint32_t& count) {
    const auto& ctx = shards[i].at("context");
    std::string s = "0/1";
    if (ctx.contains("suite") && ctx["suite"].contains("shard") && ctx["suite"]["shard"].is_string())
      s = ctx["suite"]["shard"].get<std::string>();
    else if (shards[i].contains("thesis") && shards[i]["thesis"].contains("shard"))
      s = shards[i]["thesis"]["shard"].get<std::string>();
    if (std::sscanf(s.c_str(), "%u/%u", &index, &count) != 2 || count == 0 || index >= count)
      throw InputError(name(i) + ": shard '" + s + "' is not I/N");
  };
  const bool thesis = shards[0].contains("thesis") && shards[0]["thesis"].is_object();
  uint32_t count0 = 0, dummy = 0;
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
  // Shards of one run, or joined by force (then each difference recorded).
  nlohmann::json forced = nlohmann::json::array();
  for (const auto& path : thesis ? kThesisShardFields : kSuiteShardFields) {
    const nlohmann::json first = field_at(shards[0], path);
    nlohmann::json values = nlohmann::json::object();
    for (size_t i = 1; i < shards.size(); ++i) {
      const nlohmann::json v = field_at(shards[i], path);
      if (v == first) continue;
      if (!options.force)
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
  nlohmann::json merged = shards[by_index.begin()->second];
  // Shard I holds experiments I, I+N, I+2N, ...: interleave them back into the full order.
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

namespace {

// The runs' readings of one counter pooled: the value the median of the runs' values, min and max over
// every repetition of every run (a reading without them, a software event's last repetition, is its
// value), `runs` each run's value in the order given, times enabled and running summed, flags joined,
// the empty region's reading the largest of the runs'.
nlohmann::json pool_counter(const std::vector<const nlohmann::json*>& readings, const std::string& at) {
  nlohmann::json out = *readings[0];
  std::vector<double> values;
  double lo = 0, hi = 0;
  uint64_t enabled = 0, running = 0, empty = 0;
  std::set<std::string> flags;
  const auto event = [](const nlohmann::json& r) {
    return r.contains("event") && r["event"].is_string() ? r["event"].get<std::string>() : std::string();
  };
  for (const nlohmann::json* r : readings) {
    if (!r->is_object() || !r->contains("value") || !(*r)["value"].is_number())
      throw InputError(at + " is not a counter value (an object with value)");
    if (event(*r) != event(out))
      throw InputError(at + " counted '" + event(*r) + "' in one run and '" + event(out) + "' in another");
    const auto number = [&](const char* k, double fallback) {
      return r->contains(k) && (*r)[k].is_number() ? (*r)[k].get<double>() : fallback;
    };
    const double v = (*r)["value"].get<double>();
    const double rmin = number("min", v), rmax = number("max", v);
    lo = values.empty() ? rmin : std::min(lo, rmin);
    hi = values.empty() ? rmax : std::max(hi, rmax);
    values.push_back(v);
    const auto count = [&](const char* k) {
      return r->contains(k) && is_count((*r)[k]) ? (*r)[k].get<uint64_t>() : uint64_t(0);
    };
    enabled += count("time_enabled");
    running += count("time_running");
    empty = std::max(empty, count("empty_region"));
    if (r->contains("flags") && (*r)["flags"].is_array())
      for (const auto& f : (*r)["flags"])
        if (f.is_string()) flags.insert(f.get<std::string>());
  }
  out["value"] = median(values);
  out["min"] = lo;
  out["max"] = hi;
  out["runs"] = values;
  out["time_enabled"] = enabled;
  out["time_running"] = running;
  if (out.contains("empty_region")) out["empty_region"] = empty;
  out["flags"] = std::vector<std::string>(flags.begin(), flags.end());
  return out;
}

// The runs' counters of one kind (`field`: measured or software) pooled event by event, over the runs
// that have them; null where none has.
nlohmann::json pool_counters(const std::vector<const nlohmann::json*>& results, const char* field,
                             const std::string& at) {
  std::vector<const nlohmann::json*> with;
  for (const nlohmann::json* r : results)
    if (r->contains(field) && (*r)[field].is_object()) with.push_back(&(*r)[field]);
  if (with.empty()) return nullptr;
  nlohmann::json out = nlohmann::json::object();
  for (const auto& [key, first] : with[0]->items()) {
    std::vector<const nlohmann::json*> readings;
    for (const nlohmann::json* w : with)
      if (w->contains(key)) readings.push_back(&(*w)[key]);
    out[key] = pool_counter(readings, at + field + "." + key);
  }
  return out;
}

// The element `i` of the list at `key` of `j`; null where there is none.
const nlohmann::json* element(const nlohmann::json* j, const char* key, size_t i) {
  const nlohmann::json* l = j ? json_at(*j, {key}) : nullptr;
  return l && l->is_array() && i < l->size() ? &(*l)[i] : nullptr;
}

// A chase as read_chases accepts it: an object with a latency.
bool is_chase(const nlohmann::json* c) {
  return c && c->is_object() && json_number(*c, {"ns_per_load"});
}

// The overlapped floors of every run pooled (`each`: each run's `overlapped`, all with a floor): by_chains
// every chain count that some run chased, its ns_per_load the median of the runs that chased it and `runs`
// each run's (null where a run stopped doubling before it); chains the count at which most runs found
// their floor (the smaller of a tie), `chains_runs` each run's. The floor itself is pool_chase's.
void pool_by_chains(const std::vector<const nlohmann::json*>& each, nlohmann::json& out) {
  std::map<uint64_t, std::vector<nlohmann::json>> by_count;  // chain count -> each run's reading or null
  std::vector<uint64_t> floor_at;
  for (size_t i = 0; i < each.size(); ++i) {
    const nlohmann::json *chains = json_at(*each[i], {"chains"}), *by = json_at(*each[i], {"by_chains"});
    if (!chains || !is_count(*chains) || !by || !by->is_array()) return;  // not a floor to pool: as it was
    floor_at.push_back(chains->get<uint64_t>());
    for (const auto& e : *by) {
      const nlohmann::json *n = json_at(e, {"chains"}), *ns = json_number(e, {"ns_per_load"});
      if (!n || !is_count(*n) || !ns) return;
      std::vector<nlohmann::json>& runs = by_count[n->get<uint64_t>()];
      runs.resize(each.size());
      runs[i] = *ns;
    }
  }
  nlohmann::json by = nlohmann::json::array();
  for (const auto& [count, runs] : by_count) {
    std::vector<double> v;
    for (const nlohmann::json& x : runs)
      if (x.is_number()) v.push_back(x.get<double>());
    by.push_back({{"chains", count}, {"ns_per_load", median(v)}, {"runs", runs}});
  }
  out["by_chains"] = by;
  uint64_t mode = floor_at[0];
  size_t most = 0;
  for (const uint64_t c : std::set<uint64_t>(floor_at.begin(), floor_at.end())) {
    const size_t n = size_t(std::count(floor_at.begin(), floor_at.end(), c));
    if (n > most) most = n, mode = c;  // counts in increasing order: a tie keeps the smaller
  }
  out["chains"] = mode;
  out["chains_runs"] = floor_at;
}

// One chase of every run pooled: ns_per_load the median of the runs', ns_min and ns_max the bounds over
// them, `runs` each run's ns_per_load in run order; the overlapped floor's ns_per_load the same way, its
// chains and by_chains by pool_by_chains. The first run's, unchanged, where some run lacks it.
nlohmann::json pool_chase(const std::vector<const nlohmann::json*>& each) {
  nlohmann::json out = *each[0];
  if (!std::all_of(each.begin(), each.end(), is_chase)) return out;
  std::vector<double> ns, floors;
  double lo = 0, hi = 0;
  for (size_t i = 0; i < each.size(); ++i) {
    const nlohmann::json& c = *each[i];
    const double v = json_number(c, {"ns_per_load"})->get<double>();
    const nlohmann::json *cmin = json_number(c, {"ns_min"}), *cmax = json_number(c, {"ns_max"});
    const double vmin = cmin ? cmin->get<double>() : v, vmax = cmax ? cmax->get<double>() : v;
    ns.push_back(v);
    lo = i == 0 ? vmin : std::min(lo, vmin);
    hi = i == 0 ? vmax : std::max(hi, vmax);
    if (const nlohmann::json* f = json_number(c, {"overlapped", "ns_per_load"}))
      floors.push_back(f->get<double>());
  }
  out["ns_per_load"] = median(ns);
  if (out.contains("ns_min")) out["ns_min"] = lo;
  if (out.contains("ns_max")) out["ns_max"] = hi;
  out["runs"] = ns;
  if (floors.size() == each.size()) {
    out["overlapped"]["ns_per_load"] = median(floors);
    out["overlapped"]["runs"] = floors;
    std::vector<const nlohmann::json*> overlapped;
    for (const nlohmann::json* c : each) overlapped.push_back(&c->at("overlapped"));
    pool_by_chains(overlapped, out["overlapped"]);
  }
  return out;
}

// The flags the runs raised (`each`, a run's list or null, in run order), each marked with the run that
// raised it: "every run: F" for one that all raised (in the first run's order), then "NAME: F" for the
// rest, run by run.
nlohmann::json flags_by_run(const std::vector<const nlohmann::json*>& each,
                            const std::vector<std::string>& names) {
  std::vector<std::vector<std::string>> raised(each.size());
  for (size_t r = 0; r < each.size(); ++r)
    if (each[r] && each[r]->is_array())
      for (const auto& f : *each[r])
        if (f.is_string()) raised[r].push_back(f.get<std::string>());
  const auto in_all = [&](const std::string& f) {
    return std::all_of(raised.begin(), raised.end(), [&](const std::vector<std::string>& v) {
      return std::find(v.begin(), v.end(), f) != v.end();
    });
  };
  nlohmann::json joined = nlohmann::json::array();
  for (const std::string& f : raised[0])
    if (in_all(f)) joined.push_back("every run: " + f);
  for (size_t r = 0; r < each.size(); ++r)
    for (const std::string& f : raised[r])
      if (!in_all(f)) joined.push_back(names[r] + ": " + f);
  return joined;
}

// Where two runs' miss costs are not alike enough to pool, a line saying how; "" where they are: the same
// chases (the same sizes at the same places, floors at the same ones, pause tests at the same volume
// sizes) and the same usable verdict.
std::string miss_costs_unlike(const nlohmann::json* a, const nlohmann::json* b) {
  if (!a || !b || !a->is_object() || !b->is_object()) return "miss costs missing";
  if (a->value("usable", false) != b->value("usable", false)) return "usable differs";
  const auto shape = [](const nlohmann::json* c) -> std::string {
    if (!is_chase(c)) return "-";
    const nlohmann::json* n = json_at(*c, {"bytes"});
    return (n ? n->dump() : std::string("?")) +
           (json_number(*c, {"overlapped", "ns_per_load"}) ? "+floor" : "");
  };
  const auto count = [](const nlohmann::json* m, const char* key) -> size_t {
    const nlohmann::json* l = json_at(*m, {key});
    return l && l->is_array() ? l->size() : 0;
  };
  const auto has = [](const nlohmann::json* e, const char* key) {
    return e && e->is_object() && e->contains(key);
  };
  for (const char* list : {"levels", "last_level_by_data"}) {
    if (count(a, list) != count(b, list))
      return std::string(list) + ": " + std::to_string(count(b, list)) + " entries against " +
             std::to_string(count(a, list));
    for (size_t i = 0; i < count(a, list); ++i) {
      const nlohmann::json *ea = element(a, list, i), *eb = element(b, list, i);
      const std::string at = std::string(list) + "[" + std::to_string(i) + "]";
      for (const char* k : {"level", "data_bytes"}) {
        const nlohmann::json *va = has(ea, k) ? &(*ea)[k] : nullptr, *vb = has(eb, k) ? &(*eb)[k] : nullptr;
        if ((va ? va->dump() : "-") != (vb ? vb->dump() : "-")) return at + "." + k + " differs";
      }
      for (const char* k : {"chase", "before"})
        if (shape(has(ea, k) ? &(*ea)[k] : nullptr) != shape(has(eb, k) ? &(*eb)[k] : nullptr))
          return at + "." + k + " differs in size or floor";
      for (const char* k : {"ns_per_miss", "overlapped_ns_per_miss", "paused"})
        if (has(ea, k) != has(eb, k)) return at + "." + k + " in one run only";
    }
  }
  if (shape(json_at(*a, {"beyond"})) != shape(json_at(*b, {"beyond"})))
    return "beyond differs in size or floor";
  return "";
}

// The runs' miss costs pooled where they are alike (miss_costs_unlike): each chase by pool_chase, each
// level's and volume size's ns_per_miss and overlapped_ns_per_miss the median of the runs', flags
// each marked with the run that raised it (flags_by_run; a level's after those of the pooled readings), a
// pause test the first run's with `runs`, each run's {ratio, lost_in_time}. Otherwise the first run's
// (with nothing to pool where the first run's have a reason instead of chases, as under --no-chases).
// `how` says which, for context.pooled.miss_costs.
nlohmann::json pool_miss_costs(const std::vector<nlohmann::json>& runs, const std::vector<std::string>& names,
                               std::string& how) {
  std::vector<const nlohmann::json*> costs;
  for (const auto& r : runs) costs.push_back(json_at(r.at("context"), {"miss_costs"}));
  const nlohmann::json* first = costs[0];
  if (!first || !first->is_object()) {
    how = "none: the first run has no miss costs";
    return first ? *first : nlohmann::json();
  }
  if (const nlohmann::json* reason = json_at(*first, {"reason"}); reason && reason->is_string()) {
    how = "none: the first run chased nothing (" + reason->get<std::string>() + ")";
    return *first;
  }
  for (size_t i = 1; i < runs.size(); ++i) {
    const std::string unlike = miss_costs_unlike(first, costs[i]);
    if (!unlike.empty()) {
      how = "the first run's: " + names[i] + "'s are not alike (" + unlike + ")";
      return *first;
    }
  }
  how = "pooled";
  nlohmann::json out = *first;
  // `pick` of every run's miss costs.
  const auto all = [&](auto&& pick) {
    std::vector<const nlohmann::json*> each;
    for (const nlohmann::json* m : costs) each.push_back(pick(m));
    return each;
  };
  if (out.contains("flags") && out["flags"].is_array())
    out["flags"] = flags_by_run(all([](const nlohmann::json* m) { return json_at(*m, {"flags"}); }), names);
  if (is_chase(json_at(out, {"beyond"})))
    out["beyond"] = pool_chase(all([](const nlohmann::json* m) { return json_at(*m, {"beyond"}); }));
  for (const char* list : {"levels", "last_level_by_data"}) {
    if (!out.contains(list) || !out[list].is_array()) continue;
    for (size_t i = 0; i < out[list].size(); ++i) {
      nlohmann::json& e = out[list][i];
      if (!e.is_object()) continue;
      const auto in_entry = [&](const char* k) {
        return all([&](const nlohmann::json* m) {
          const nlohmann::json* x = element(m, list, i);
          return x && x->is_object() ? json_at(*x, {k}) : nullptr;
        });
      };
      for (const char* k : {"chase", "before"})
        if (is_chase(json_at(e, {k}))) e[k] = pool_chase(in_entry(k));
      for (const char* k : {"ns_per_miss", "overlapped_ns_per_miss"}) {
        std::vector<double> v;
        for (const nlohmann::json* x : in_entry(k))
          if (x && x->is_number()) v.push_back(x->get<double>());
        if (e.contains(k) && v.size() == runs.size()) e[k] = median(v);
      }
      // The runs' flags of a level, each with the run that raised it; the pooled readings' own are put
      // before them below.
      if (e.contains("flags") && e["flags"].is_array()) e["flags"] = flags_by_run(in_entry("flags"), names);
      if (e.contains("paused") && e["paused"].is_object()) {
        nlohmann::json each = nlohmann::json::array();
        for (const nlohmann::json* t : in_entry("paused")) {
          const nlohmann::json *ratio = t ? json_at(*t, {"ratio"}) : nullptr,
                               *lost = t ? json_at(*t, {"lost_in_time"}) : nullptr;
          each.push_back({{"ratio", ratio ? *ratio : nlohmann::json()},
                          {"lost_in_time", lost ? *lost : nlohmann::json()}});
        }
        e["paused"]["runs"] = each;
      }
    }
  }
  // The levels' flags from the pooled readings themselves (latency.hpp, flag_level_costs), unmarked, so
  // that a level the runs' middle did not hold reads as such.
  if (const nlohmann::json* beyond = json_number(out, {"beyond", "ns_per_load"});
      beyond && out.contains("levels") && out["levels"].is_array()) {
    std::vector<LevelMissCost> levels;
    for (const nlohmann::json& e : out["levels"]) {
      LevelMissCost l;
      const nlohmann::json *name = json_at(e, {"level"}), *bytes = json_at(e, {"chase", "bytes"}),
                           *ns = json_number(e, {"chase", "ns_per_load"}),
                           *cost = json_number(e, {"ns_per_miss"});
      if (!name || !name->is_string() || !bytes || !is_count(*bytes) || !ns || !cost) return out;
      l.level = name->get<std::string>();
      l.resident.bytes = bytes->get<uint64_t>();
      l.resident.ns_per_load = ns->get<double>();
      l.ns_per_miss = cost->get<double>();
      levels.push_back(std::move(l));
    }
    ChaseResult past;
    past.ns_per_load = beyond->get<double>();
    flag_level_costs(levels, past, "at the runs' middle");
    for (size_t i = 0; i < levels.size(); ++i) {
      nlohmann::json& flags = out["levels"][i]["flags"];
      nlohmann::json all = levels[i].flags;
      if (flags.is_array())
        for (const auto& f : flags) all.push_back(f);
      flags = all;
    }
  }
  return out;
}

// The fields that make two speed_vs_error rows the same experiment, by part.
const std::vector<const char*>& row_identity(const std::string& part) {
  static const std::vector<const char*> simulator = {"sample_every", "accesses"},
                                        renderer = {"filter", "step", "samples"};
  return part == "simulator" ? simulator : renderer;
}

// Where a run's speed_vs_error study is not the same experiments as the first run's, a line saying how;
// "" where it is: each part's scene, camera and settings the same, and its rows the same in number and in
// what defines them, each with its seconds.
std::string speed_vs_error_unlike(const nlohmann::json& a, const nlohmann::json& b) {
  if (!b.is_object()) return "it has none";
  for (const char* part : {"simulator", "renderer"}) {
    const nlohmann::json *pa = json_at(a, {part}), *pb = json_at(b, {part});
    if (!pa || !pb || !pa->is_object() || !pb->is_object()) return std::string(part) + " missing";
    nlohmann::json sa = *pa, sb = *pb;
    sa.erase("rows");
    sb.erase("rows");
    if (sa != sb) return std::string(part) + ": another scene, camera or reference";
    const nlohmann::json *ra = json_at(*pa, {"rows"}), *rb = json_at(*pb, {"rows"});
    if (!ra || !rb || !ra->is_array() || !rb->is_array() || ra->size() != rb->size())
      return std::string(part) + ".rows: another number of rows";
    for (size_t i = 0; i < ra->size(); ++i) {
      const nlohmann::json &x = (*ra)[i], &y = (*rb)[i];
      const std::string at = std::string(part) + ".rows[" + std::to_string(i) + "]";
      if (!x.is_object() || !y.is_object()) return at + " is not an object";
      for (const char* k : row_identity(part))
        if (x.value(k, nlohmann::json()) != y.value(k, nlohmann::json())) return at + "." + k + " differs";
      if (!json_number(x, {"seconds"}) || !json_number(y, {"seconds"})) return at + ".seconds missing";
      if (std::string(part) == "simulator" && (!json_number(x, {"speedup"}) || !json_number(y, {"speedup"})))
        return at + ".speedup missing";
    }
  }
  return "";
}

// The runs' speed_vs_error studies pooled where they are the same experiments (speed_vs_error_unlike):
// each row's seconds the median of the runs', `runs` each run's; a set sampling row's speedup the median
// of the speedups each run measured against its own full simulation, `speedup_runs` each run's. Misses,
// errors and RMSE are the first run's (a row's misses can differ only where set indices reach past the
// volume mapping's alignment; the rows where they did are named in `how`). Otherwise the first run's, and
// `how` says why, for context.pooled.speed_vs_error.
nlohmann::json pool_speed_vs_error(const std::vector<nlohmann::json>& runs,
                                   const std::vector<std::string>& names, std::string& how) {
  const nlohmann::json first = runs[0].value("speed_vs_error", nlohmann::json());
  if (!first.is_object()) {
    how = "none: the first run has none";
    return first;
  }
  for (size_t i = 1; i < runs.size(); ++i) {
    const std::string unlike =
        speed_vs_error_unlike(first, runs[i].value("speed_vs_error", nlohmann::json()));
    if (!unlike.empty()) {
      how = "the first run's: " + names[i] + "'s is not alike (" + unlike + ")";
      return first;
    }
  }
  nlohmann::json out = first;
  std::vector<std::string> differ;
  const auto text = [](const nlohmann::json& v) { return v.is_string() ? v.get<std::string>() : v.dump(); };
  for (const char* part : {"simulator", "renderer"}) {
    const bool simulator = std::string(part) == "simulator";
    nlohmann::json& rows = out[part]["rows"];
    for (size_t i = 0; i < rows.size(); ++i) {
      std::vector<double> seconds, speedups;
      bool same = true;
      for (const auto& r : runs) {
        const nlohmann::json& row = r.at("speed_vs_error").at(part).at("rows").at(i);
        seconds.push_back(row["seconds"].get<double>());
        if (simulator) speedups.push_back(row["speedup"].get<double>());
        for (const char* k : {"misses", "relative_error", "rmse"})
          if (row.value(k, nlohmann::json()) != rows[i].value(k, nlohmann::json())) same = false;
      }
      rows[i]["seconds"] = median(seconds);
      rows[i]["runs"] = seconds;
      if (simulator) {
        rows[i]["speedup"] = median(speedups);
        rows[i]["speedup_runs"] = speedups;
      }
      if (!same)
        differ.push_back(simulator ? "1/" + rows[i].value("sample_every", nlohmann::json()).dump()
                                   : text(rows[i].value("filter", nlohmann::json())) + " step " +
                                         rows[i].value("step", nlohmann::json()).dump());
    }
  }
  how = "pooled";
  if (!differ.empty()) {
    how += " (the first run's misses, errors and RMSE kept; they differed between the runs at";
    for (size_t i = 0; i < differ.size(); ++i) how += (i ? ", " : " ") + differ[i];
    how += ")";
  }
  return out;
}

// Whether every run's coherence study (seeded: the same in every run of one build) is the first run's.
std::string coherence_same(const std::vector<nlohmann::json>& runs, const std::vector<std::string>& names) {
  const nlohmann::json first = runs[0].value("coherence", nlohmann::json());
  if (first.is_null()) return "none: the first run has none";
  for (size_t i = 1; i < runs.size(); ++i)
    if (runs[i].value("coherence", nlohmann::json()) != first)
      return "the first run's: " + names[i] + "'s differs";
  return "the same in every run";
}

}  // namespace

nlohmann::json pool_reports(const std::vector<nlohmann::json>& runs, const std::vector<std::string>& names) {
  if (runs.size() < 2)
    throw InputError("pool: at least two reports (runs of the same experiments) are needed");
  auto name = [&](size_t i) { return i < names.size() ? names[i] : "report " + std::to_string(i); };
  auto text = [](const nlohmann::json* v) {
    return v ? (v->is_string() ? v->get<std::string>() : v->dump()) : "-";
  };
  for (size_t i = 0; i < runs.size(); ++i) {
    const nlohmann::json& r = runs[i];
    if (r.contains("thesis") && r["thesis"].is_object())
      throw InputError(name(i) +
                       ": a thesis sweep: its rows are simulated, the same in every run, with "
                       "nothing to pool");
    if (r.value("partial", false))
      throw InputError(name(i) + ": a partial run: pool whole runs of the same experiments");
    if (r.at("context").contains("pooled"))
      throw InputError(name(i) + ": already pooled: pool the runs it was made from");
    // One machine, one build, one simulated hierarchy, one slice of the experiments.
    const std::pair<const char*, const char*> fields[] = {{"host", nullptr},
                                                          {"cpu", nullptr},
                                                          {"compiler", nullptr},
                                                          {"flags", nullptr},
                                                          {"build_type", nullptr},
                                                          {"git_commit", nullptr},
                                                          {"raycurve_version", nullptr},
                                                          {"simulated_hierarchy", nullptr},
                                                          {"suite", "shard"}};
    for (const auto& field : fields) {
      const char *f0 = field.first, *f1 = field.second;
      const auto at = [&](const nlohmann::json& report) {
        return f1 ? json_at(report.at("context"), {f0, f1}) : json_at(report.at("context"), {f0});
      };
      const nlohmann::json *a = at(runs[0]), *b = at(r);
      if (text(a) != text(b))
        throw InputError(name(i) + ": context." + f0 + (f1 ? std::string(".") + f1 : std::string()) + " '" +
                         text(b) + "' differs from " + name(0) + "'s '" + text(a) +
                         "': pool runs of one build on one machine");
    }
  }
  // One run given twice would pool into no spread at all. Two runs never time alike, so the same start
  // and the same results (every repetition's time among them) are the same run.
  for (size_t i = 1; i < runs.size(); ++i)
    for (size_t j = 0; j < i; ++j)
      if (text(json_at(runs[i]["context"], {"date"})) == text(json_at(runs[j]["context"], {"date"})) &&
          runs[i]["results"] == runs[j]["results"])
        throw InputError(name(i) + ": the same run as " + name(j) +
                         " (the same context.date and the same results, every time among them): pool "
                         "distinct runs");
  // Every run's experiments, by what defines them.
  std::vector<std::map<std::string, const nlohmann::json*>> by_key(runs.size());
  for (size_t i = 0; i < runs.size(); ++i)
    for (const auto& r : runs[i]["results"]) {
      const std::string k = experiment_key(r);
      if (!by_key[i].emplace(k, &r).second) throw InputError(name(i) + ": experiment '" + k + "' twice");
    }
  for (size_t i = 1; i < runs.size(); ++i) {
    for (const auto& [k, r] : by_key[0])
      if (!by_key[i].count(k)) throw InputError(name(i) + ": lacks experiment '" + k + "' of " + name(0));
    for (const auto& [k, r] : by_key[i])
      if (!by_key[0].count(k)) throw InputError(name(i) + ": experiment '" + k + "' is not in " + name(0));
  }
  nlohmann::json pooled = runs[0];
  nlohmann::json results = nlohmann::json::array();
  std::vector<std::string> simulated_differs;
  for (const auto& first : runs[0]["results"]) {
    const std::string k = experiment_key(first);
    const std::string at = "experiment '" + k + "': ";
    std::vector<const nlohmann::json*> each;
    for (size_t i = 0; i < runs.size(); ++i) each.push_back(by_key[i].at(k));
    nlohmann::json r = first;
    // The same rays in every run: the render's counts are deterministic.
    for (const char* c : {"samples", "filter_applications", "voxel_fetches"})
      for (size_t i = 1; i < runs.size(); ++i)
        if (each[i]->value(c, nlohmann::json()) != first.value(c, nlohmann::json()))
          throw InputError(name(i) + ": " + at + c + " differs from " + name(0) +
                           "'s: not runs of the same experiments");
    std::vector<double> seconds, medians;
    bool every_time = true;
    double lo = 0, hi = 0;
    uint64_t repetitions = 0;
    for (size_t i = 0; i < each.size(); ++i) {
      const nlohmann::json& t = (*each[i])["time"];
      if (!t.contains("median_s")) throw InputError(name(i) + ": " + at + "time.median_s is missing");
      const double m = t["median_s"].get<double>();
      medians.push_back(m);
      lo = i == 0 ? t.value("min_s", m) : std::min(lo, t.value("min_s", m));
      hi = i == 0 ? t.value("max_s", m) : std::max(hi, t.value("max_s", m));
      repetitions +=
          t.contains("repetitions") && is_count(t["repetitions"]) ? t["repetitions"].get<uint64_t>() : 1;
      if (t.contains("seconds") && t["seconds"].is_array()) {
        for (const auto& s : t["seconds"])
          if (s.is_number()) seconds.push_back(s.get<double>());
      } else {
        every_time = false;
      }
    }
    // The median over every repetition; over the runs' medians where a run kept only its summary.
    const double med = every_time && !seconds.empty() ? median(seconds) : median(medians);
    r["time"] = {
        {"median_s", med}, {"min_s", lo}, {"max_s", hi}, {"repetitions", repetitions}, {"runs", medians}};
    if (every_time) r["time"]["seconds"] = seconds;
    const uint64_t samples =
        r.contains("samples") && is_count(r["samples"]) ? r["samples"].get<uint64_t>() : 0;
    if (r.contains("ns_per_sample")) r["ns_per_sample"] = samples ? med * 1e9 / double(samples) : 0.0;
    const nlohmann::json measured = pool_counters(each, "measured", at);
    r["measured"] = measured;
    if (measured.is_null()) {
      if (!r.contains("measured_reason")) r["measured_reason"] = "no run measured it";
    } else {
      r.erase("measured_reason");
    }
    if (r.contains("software")) {
      const nlohmann::json sw = pool_counters(each, "software", at);
      r["software"] = sw.is_null() ? nlohmann::json::object() : sw;
    }
    // Simulated misses follow from the rays and from where the volume sits: the same in every run but
    // where set indices reach past the alignment of its mapping. The first run's are kept; those that
    // differed are listed.
    for (size_t i = 1; i < each.size(); ++i)
      if (each[i]->value("simulated", nlohmann::json()) != first.value("simulated", nlohmann::json())) {
        simulated_differs.push_back(k);
        break;
      }
    if (r.contains("volume_memory") && r["volume_memory"].is_object())
      for (const nlohmann::json* e : each) {
        const nlohmann::json* h = json_at(*e, {"volume_memory", "huge_page_bytes"});
        const nlohmann::json& mine = r["volume_memory"]["huge_page_bytes"];
        if (!h || !is_count(*h) || !is_count(mine))
          r["volume_memory"]["huge_page_bytes"] = nullptr;  // unknown in some run: unknown
        else if (h->get<uint64_t>() < mine.get<uint64_t>())
          r["volume_memory"]["huge_page_bytes"] = *h;  // the least that every run had
      }
    // The simulated L1 misses against the pooled L1 fills, as run computes them.
    const nlohmann::json* fills = json_number(measured, {"l1d_fills", "value"});
    r["relative_error"] = measured.is_null() ? nlohmann::json(nullptr)
                                             : l1_relative_errors(r.value("simulated", nlohmann::json()),
                                                                  fills ? fills->get<double>() : 0.0);
    results.push_back(std::move(r));
  }
  pooled["results"] = results;
  std::vector<std::string> dates;
  for (const auto& r : runs) {
    const nlohmann::json* d = json_at(r["context"], {"date"});
    dates.push_back(d && d->is_string() ? d->get<std::string>() : "-");
  }
  std::vector<std::string> labels;
  for (size_t i = 0; i < runs.size(); ++i) labels.push_back(name(i));
  std::string costs_how;
  if (pooled["context"].contains("miss_costs"))
    pooled["context"]["miss_costs"] = pool_miss_costs(runs, labels, costs_how);
  pooled["context"]["pooled"] = {
      {"runs", runs.size()}, {"reports", names}, {"dates", dates}, {"simulated_differs", simulated_differs}};
  if (!costs_how.empty()) pooled["context"]["pooled"]["miss_costs"] = costs_how;
  if (pooled.contains("speed_vs_error")) {
    std::string speed_how;
    pooled["speed_vs_error"] = pool_speed_vs_error(runs, labels, speed_how);
    pooled["context"]["pooled"]["speed_vs_error"] = speed_how;
  }
  pooled["context"]["pooled"]["coherence"] = coherence_same(runs, labels);
  // Every run's round robins, each marked with its run.
  if (const nlohmann::json* p0 = json_at(runs[0]["context"], {"suite", "passes"}); p0 && p0->is_array()) {
    nlohmann::json passes = nlohmann::json::array();
    for (size_t i = 0; i < runs.size(); ++i) {
      const nlohmann::json* p = json_at(runs[i]["context"], {"suite", "passes"});
      if (!p || !p->is_array()) continue;
      for (nlohmann::json unit : *p) {
        if (unit.is_object()) unit["run"] = i;
        passes.push_back(std::move(unit));
      }
    }
    pooled["context"]["suite"]["passes"] = passes;
  }
  if (!results.empty()) {
    // The pooled miss costs: the memory latencies every run chased.
    const nlohmann::json* costs = json_at(pooled["context"], {"miss_costs"});
    pooled["cost_model"] = cost_model(results, costs ? *costs : nlohmann::json());
  }
  return pooled;
}

}  // namespace raycurve
