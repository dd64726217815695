#include "raycurve/compare.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "raycurve/analysis.hpp"
#include "raycurve/error.hpp"
#include "raycurve/latency.hpp"
#include "raycurve/layout.hpp"
#include "raycurve/report.hpp"
#include "raycurve/report_read.hpp"
#include "raycurve/statistics.hpp"
#include "raycurve/thesis.hpp"

namespace raycurve {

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
    const nlohmann::json* v = json_at(ctx, path);
    if (!v && std::string(path.back()) == "repetition_order" && ctx.contains("suite"))
      return "back_to_back (not recorded)";
    return value_text(v);
  };
  std::vector<ContextDifference> out;
  const nlohmann::json &ca = a.at("context"), &cb = b.at("context");
  for (const auto& path : fields) {
    const std::string va = text(ca, path), vb = text(cb, path);
    if (va != vb) out.push_back({field_name(path), va, vb});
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
// The readings of one size in both reports, as ranges (sorted, so front and back are the ends).
LatencyRange latency_range(const std::map<uint64_t, std::vector<double>>& in_a,
                           const std::map<uint64_t, std::vector<double>>& in_b, uint64_t bytes) {
  LatencyRange r;
  const auto ia = in_a.find(bytes), ib = in_b.find(bytes);
  if (ia == in_a.end() || ib == in_b.end() || ia->second.empty() || ib->second.empty()) return r;
  const std::vector<double>&ns_a = ia->second, &ns_b = ib->second;
  r = {true, ns_a.front(), ns_a.back(), ns_b.front(), ns_b.back(), median(ns_b) / median(ns_a), false};
  r.differs = r.b_min > r.a_max * (1 + kMemoryChange) || r.a_min > r.b_max * (1 + kMemoryChange);
  return r;
}

// The chase past the last level at a result's volume size, in a report; 0 where it has none.
uint64_t volume_chase(const nlohmann::json& r, const Chases& ch) {
  const nlohmann::json* v = json_number(r, {"volume_memory", "bytes"});
  if (!v) return 0;
  const auto it = ch.past_for_volume.find(v->get<uint64_t>());
  return it == ch.past_for_volume.end() ? 0 : it->second;
}

// Each chase size both reports took, smallest first, with each report's pause test there.
std::vector<MemoryReading> compare_memory(const Chases& chases_a, const Chases& chases_b) {
  std::vector<MemoryReading> memory;
  for (const auto& [bytes, ns_a] : chases_a.ns) {
    MemoryReading m{bytes,
                    latency_range(chases_a.ns, chases_b.ns, bytes),
                    latency_range(chases_a.floor, chases_b.floor, bytes),
                    {},
                    {}};
    if (!m.dependent.present) continue;
    if (const auto pa = chases_a.paused.find(bytes); pa != chases_a.paused.end()) m.paused_a = pa->second;
    if (const auto pb = chases_b.paused.find(bytes); pb != chases_b.paused.end()) m.paused_b = pb->second;
    memory.push_back(m);
  }
  return memory;
}

// A row's simulated misses per level and policy where both reports have them (`sim_a`, `sim_b`: the
// counts of like streams), flagged beyond the threshold.
void compare_misses(const nlohmann::json& ra, const nlohmann::json& rb, const char* sim_a, const char* sim_b,
                    double threshold, ComparisonRow& row) {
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
      row.misses_worse |= rel > threshold;
      row.misses_better |= -rel > threshold;
    }
  }
}

// The hardware counts both measured, judged as the time is: against their spread and the threshold.
void compare_measured(const nlohmann::json& ra, const nlohmann::json& rb, double threshold,
                      ComparisonRow& row) {
  for (const char* key : {"l1d_demand_misses", "l1d_fills", "l2_demand_misses"}) {
    const nlohmann::json *va = json_at(ra, {"measured", key}), *vb = json_at(rb, {"measured", key});
    if (!va || !vb || !va->is_object() || !vb->is_object() || !va->contains("value") ||
        !vb->contains("value"))
      continue;
    ComparisonRow::Measured m{key, (*va)["value"].get<double>(), (*vb)["value"].get<double>(), 1, 0, false};
    m.ratio = m.a > 0 ? m.b / m.a : (m.b > 0 ? 0 : 1);
    m.noise = std::max(spread(*va, "value", "min", "max"), spread(*vb, "value", "min", "max"));
    m.moved = m.a > 0 && std::abs(m.ratio - 1) > std::max(m.noise, threshold);
    row.measured.push_back(m);
  }
}

}  // namespace

Comparison compare_reports(const nlohmann::json& a, const nlohmann::json& b, const CompareOptions& o) {
  std::map<std::string, const nlohmann::json*> in_b;
  for (const auto& r : b.at("results")) in_b[experiment_key(r)] = &r;
  Comparison c;
  const Chases chases_a = read_chases(a.at("context"), "A: "), chases_b = read_chases(b.at("context"), "B: ");
  c.memory = compare_memory(chases_a, chases_b);
  std::map<uint64_t, size_t> memory_at;  // chase bytes -> index in c.memory
  for (size_t i = 0; i < c.memory.size(); ++i) memory_at[c.memory[i].bytes] = i;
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
    compare_misses(ra, rb, sim_a, sim_b, o.threshold, row);
    compare_measured(ra, rb, o.threshold, row);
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
}  // namespace raycurve
