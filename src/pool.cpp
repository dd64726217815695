#include "raycurve/pool.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "raycurve/analysis.hpp"
#include "raycurve/error.hpp"
#include "raycurve/latency.hpp"
#include "raycurve/report.hpp"
#include "raycurve/report_read.hpp"
#include "raycurve/statistics.hpp"
#include "raycurve/thesis.hpp"

namespace raycurve {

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
// `pick` of every run's miss costs.
template <class Pick>
std::vector<const nlohmann::json*> of_every_run(const std::vector<const nlohmann::json*>& costs,
                                                Pick&& pick) {
  std::vector<const nlohmann::json*> each;
  for (const nlohmann::json* m : costs) each.push_back(pick(m));
  return each;
}

// Each entry of the pooled miss costs' lists (the levels', and past the last level at each volume size),
// pooled over the runs: its chases, its prices (the median of the runs'), its flags with the run that
// raised each, and each run's pause test.
void pool_cost_entries(nlohmann::json& out, const std::vector<const nlohmann::json*>& costs,
                       const std::vector<std::string>& names) {
  for (const char* list : {"levels", "last_level_by_data"}) {
    if (!out.contains(list) || !out[list].is_array()) continue;
    for (size_t i = 0; i < out[list].size(); ++i) {
      nlohmann::json& e = out[list][i];
      if (!e.is_object()) continue;
      const auto in_entry = [&](const char* k) {
        return of_every_run(costs, [&](const nlohmann::json* m) {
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
        if (e.contains(k) && v.size() == costs.size()) e[k] = median(v);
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
}

// The levels' flags from the pooled readings themselves (latency.hpp, flag_level_costs), unmarked, put
// before the runs' own, so that a level the runs' middle did not hold reads as such. Nothing where a
// level lacks what the flags are judged on.
void flag_pooled_levels(nlohmann::json& out) {
  if (const nlohmann::json* beyond = json_number(out, {"beyond", "ns_per_load"});
      beyond && out.contains("levels") && out["levels"].is_array()) {
    std::vector<LevelMissCost> levels;
    for (const nlohmann::json& e : out["levels"]) {
      LevelMissCost l;
      const nlohmann::json *name = json_at(e, {"level"}), *bytes = json_at(e, {"chase", "bytes"}),
                           *ns = json_number(e, {"chase", "ns_per_load"}),
                           *cost = json_number(e, {"ns_per_miss"});
      if (!name || !name->is_string() || !bytes || !is_count(*bytes) || !ns || !cost) return;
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
}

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
  if (out.contains("flags") && out["flags"].is_array())
    out["flags"] = flags_by_run(
        of_every_run(costs, [](const nlohmann::json* m) { return json_at(*m, {"flags"}); }), names);
  if (is_chase(json_at(out, {"beyond"})))
    out["beyond"] =
        pool_chase(of_every_run(costs, [](const nlohmann::json* m) { return json_at(*m, {"beyond"}); }));
  pool_cost_entries(out, costs, names);
  flag_pooled_levels(out);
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
                                   : value_text(json_at(rows[i], {"filter"})) + " step " +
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

// Refuses what cannot be pooled: fewer than two runs, thesis sweeps, partial or pooled reports, runs of
// other machines, builds, simulated hierarchies or slices of the experiments, and one run given twice.
void check_poolable(const std::vector<nlohmann::json>& runs, const std::vector<std::string>& names) {
  if (runs.size() < 2)
    throw InputError("pool: at least two reports (runs of the same experiments) are needed");
  const auto name = [&](size_t i) { return report_name(names, i); };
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
      if (value_text(a) != value_text(b))
        throw InputError(name(i) + ": context." + f0 + (f1 ? std::string(".") + f1 : std::string()) + " '" +
                         value_text(b) + "' differs from " + name(0) + "'s '" + value_text(a) +
                         "': pool runs of one build on one machine");
    }
  }
  // One run given twice would pool into no spread at all. Two runs never time alike, so the same start
  // and the same results (every repetition's time among them) are the same run.
  for (size_t i = 1; i < runs.size(); ++i)
    for (size_t j = 0; j < i; ++j)
      if (value_text(json_at(runs[i]["context"], {"date"})) ==
              value_text(json_at(runs[j]["context"], {"date"})) &&
          runs[i]["results"] == runs[j]["results"])
        throw InputError(name(i) + ": the same run as " + name(j) +
                         " (the same context.date and the same results, every time among them): pool "
                         "distinct runs");
}

// Every run's experiments, by what defines them; each run must have every experiment of the first, and
// no other.
std::vector<std::map<std::string, const nlohmann::json*>> experiments_by_key(
    const std::vector<nlohmann::json>& runs, const std::vector<std::string>& names) {
  const auto name = [&](size_t i) { return report_name(names, i); };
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
  return by_key;
}

// One experiment's times over its runs: every repetition of every run kept (`seconds`, where each run
// kept its own), the median over them (over the runs' medians where a run kept only its summary), the
// min and max over all, and each run's median (`runs`).
nlohmann::json pool_time(const std::vector<const nlohmann::json*>& each,
                         const std::vector<std::string>& names, const std::string& at) {
  const auto name = [&](size_t i) { return report_name(names, i); };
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
  nlohmann::json time = {
      {"median_s", med}, {"min_s", lo}, {"max_s", hi}, {"repetitions", repetitions}, {"runs", medians}};
  if (every_time) time["seconds"] = seconds;
  return time;
}

// One experiment pooled over its runs (`each`, the first run's first): the render's counts, which must be
// the same in every run, its times (pool_time), counters, huge pages and relative errors. An experiment
// whose simulated misses differ between the runs is added to `simulated_differs`.
nlohmann::json pool_result(const std::vector<const nlohmann::json*>& each,
                           const std::vector<std::string>& names,
                           std::vector<std::string>& simulated_differs) {
  const auto name = [&](size_t i) { return report_name(names, i); };
  const nlohmann::json& first = *each[0];
  const std::string k = experiment_key(first);
  const std::string at = "experiment '" + k + "': ";
  nlohmann::json r = first;
  // The same rays in every run: the render's counts are deterministic.
  for (const char* c : {"samples", "filter_applications", "voxel_fetches"})
    for (size_t i = 1; i < each.size(); ++i)
      if (each[i]->value(c, nlohmann::json()) != first.value(c, nlohmann::json()))
        throw InputError(name(i) + ": " + at + c + " differs from " + name(0) +
                         "'s: not runs of the same experiments");
  r["time"] = pool_time(each, names, at);
  const double med = r["time"]["median_s"].get<double>();
  const uint64_t samples = r.contains("samples") && is_count(r["samples"]) ? r["samples"].get<uint64_t>() : 0;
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
  return r;
}

// The pooled report's context: the runs' dates and names, their pooled miss costs, speed against error
// study and coherence, and every run's round robins, each marked with its run.
void pool_context(nlohmann::json& pooled, const std::vector<nlohmann::json>& runs,
                  const std::vector<std::string>& names, const std::vector<std::string>& simulated_differs) {
  const auto name = [&](size_t i) { return report_name(names, i); };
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
}

}  // namespace

nlohmann::json pool_reports(const std::vector<nlohmann::json>& runs, const std::vector<std::string>& names) {
  check_poolable(runs, names);
  const auto by_key = experiments_by_key(runs, names);
  nlohmann::json pooled = runs[0];
  nlohmann::json results = nlohmann::json::array();
  std::vector<std::string> simulated_differs;
  for (const auto& first : runs[0]["results"]) {
    const std::string k = experiment_key(first);
    std::vector<const nlohmann::json*> each;
    for (size_t i = 0; i < runs.size(); ++i) each.push_back(by_key[i].at(k));
    results.push_back(pool_result(each, names, simulated_differs));
  }
  pooled["results"] = results;
  pool_context(pooled, runs, names, simulated_differs);
  if (!results.empty()) {
    // The pooled miss costs: the memory latencies every run chased.
    const nlohmann::json* costs = json_at(pooled["context"], {"miss_costs"});
    pooled["cost_model"] = cost_model(results, costs ? *costs : nlohmann::json());
  }
  return pooled;
}
}  // namespace raycurve
