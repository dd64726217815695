// The summary of a report, as `run` prints it when it finishes and `raycurve summary REPORT` prints it
// later: for a run (or a merged or pooled one) the table of time and misses per layout and filter, then
// a line for each thing the reader must know (how the repetitions ran, memory, flags, the cost models,
// set sampling, what was simulated and measured); for a thesis sweep its claims' verdicts. By default it
// fits a screen: a fit that is flagged or undetermined is one line saying why, and the details (each
// pass, each flagged fit's numbers, the cost model at each volume size and at the floors, what each
// claim measured) come with --verbose.
#include <cstdio>
#include <map>
#include <set>
#include <string>

#include "cli.hpp"
#include "raycurve/error.hpp"
#include "raycurve/export.hpp"
#include "raycurve/report.hpp"
#include "raycurve/report_read.hpp"
#include "raycurve/sim/spec.hpp"

namespace raycurve::cli {

namespace {

// A fit with fewer degrees of freedom than this is undetermined whatever its flags say: its standard
// errors rest on one or two residuals.
constexpr int kFewDegreesOfFreedom = 3;

// "flagged: a; b" from a list of flags.
std::string flagged_line(const nlohmann::json& flags) {
  std::string out;
  for (const auto& f : flags)
    if (f.is_string()) out += (out.empty() ? "" : "; ") + f.get<std::string>();
  return "flagged: " + out;
}

// Per layout and filter, the means over its experiments (scenes, ray models) of the time per sample, the
// simulated misses per filter application (of every load, and the L1's of the voxel loads alone, so that
// the difference is what the layout's lookups cost) and, where the PMU counted, the measured ones beside
// them: L1 demand misses, L1 fills (demand and prefetch) and L2 demand misses, each the mean of the
// experiments that have it ("-" where none has).
void print_results_table(const nlohmann::json& results) {
  static const char* const kMeasured[] = {"l1d_demand_misses", "l1d_fills", "l2_demand_misses"};
  // Each column a mean over the experiments that have it: simulated (or counted) L1 and L2 under lru and
  // plru, where a level that was neither has none, then the measured events.
  static const char* const kSimulated[4][2] = {{"lru", "L1"}, {"plru", "L1"}, {"lru", "L2"}, {"plru", "L2"}};
  struct Mean {
    double sum = 0;
    int n = 0;
    void add(const nlohmann::json* v, double per) {
      if (v && v->is_number() && per > 0) sum += v->get<double>() / per, ++n;
    }
    void print() const {
      if (n > 0)
        std::printf(" %9.4f", sum / n);
      else
        std::printf(" %9s", "-");
    }
  };
  struct Row {
    double ns = 0;
    int n = 0;
    Mean simulated[4], voxels, measured[3];
  };
  std::map<std::pair<std::string, std::string>, Row> rows;
  for (const auto& r : results) {
    Row& row = rows[{r["layout"].get<std::string>(), r["filter"].get<std::string>()}];
    row.ns += r["ns_per_sample"].get<double>();
    for (int k = 0; k < 4; ++k)
      row.simulated[k].add(json_at(r, {"misses_per_filter_application", kSimulated[k][0], kSimulated[k][1]}),
                           1);
    const double apps = r["filter_applications"].get<double>();
    row.voxels.add(json_at(r, {"simulated_voxels", "lru", "L1", "misses"}), apps);
    for (int k = 0; k < 3; ++k) row.measured[k].add(json_at(r, {"measured", kMeasured[k], "value"}), apps);
    ++row.n;
  }
  std::printf("\n%-9s %-12s %10s %29s %19s   %s\n", "layout", "filter", "ns/sample", "L1 miss/filter app",
              "L2 miss/filter app", "measured/filter app");
  std::printf("%-9s %-12s %10s %9s %9s %9s %9s %9s   %9s %9s %9s\n", "", "", "", "lru", "plru", "voxels",
              "lru", "plru", "L1 demand", "L1 fills", "L2 demand");
  for (const auto& [key, r] : rows) {
    std::printf("%-9s %-12s %10.1f", key.first.c_str(), key.second.c_str(), r.ns / r.n);
    r.simulated[0].print();
    r.simulated[1].print();
    r.voxels.print();
    r.simulated[2].print();
    r.simulated[3].print();
    std::printf("  ");
    for (const Mean& m : r.measured) m.print();
    std::printf("\n");
  }
}

// A claim's verdict (a report from before verdicts has `holds` alone).
const char* verdict_text(const nlohmann::json& v, const nlohmann::json& holds = nullptr) {
  if (!v.is_string()) return holds.is_boolean() ? (holds.get<bool>() ? "yes" : "NO") : "n/a";
  const std::string s = v.get<std::string>();
  return s == "holds" ? "yes" : s == "direction_only" ? "direction" : "NO";
}

void print_claims(const nlohmann::json& claims, bool verbose, bool& hidden) {
  std::printf("\n%-22s %-9s %s\n", "thesis claim", "holds", "test");
  for (const auto& c : claims) {
    std::printf("%-22s %-9s %s\n", c["id"].get<std::string>().c_str(),
                verdict_text(c.value("verdict", nlohmann::json()), c.value("holds", nlohmann::json())),
                c.value("test", c["claim"].get<std::string>()).c_str());
    if (!c.contains("measured")) continue;
    if (verbose)
      std::printf("%-22s measured: %s\n", "", c["measured"].dump().c_str());
    else
      hidden = true;
  }
}

// The study's verdicts, one line per claim, one column per setting.
void print_study(const nlohmann::json& study) {
  if (study["claims"].empty()) return;
  std::printf("\n%-22s", "verdict at");
  bool models = false;
  for (const auto& v : study["claims"][0]["verdicts"]) {
    const std::string varies = v["varies"];
    models = models || varies != "spacing";
    char head[32];
    std::snprintf(head, sizeof head, "%s%g",
                  varies == "spacing"        ? "s="
                  : varies == "bend_degrees" ? "bend="
                                             : "k=",
                  v["value"].get<double>());
    std::printf(" %-9s", head);
  }
  std::printf("\n");
  for (const auto& c : study["claims"]) {
    std::printf("%-22s", c["id"].get<std::string>().c_str());
    for (const auto& v : c["verdicts"]) std::printf(" %-9s", verdict_text(v["verdict"]));
    std::printf("\n");
  }
  if (models)
    std::printf(
        "(s: ray spacing in voxels; bend: degrees per step, and k: steps between random turns, at s=%g)\n",
        study["model_spacing"].get<double>());
  else
    std::printf("(s: ray spacing in voxels)\n");
}

// The cost model with the misses priced at this machine's chased latencies (analysis.hpp).
// "L1 miss 2.9 ns, L2 miss 15.7 ns" from {level: ns}.
std::string per_level_costs(const nlohmann::json& ns_per_miss, int digits) {
  std::string out;
  for (const auto& [level, ns] : ns_per_miss.items()) {
    char text[64];
    std::snprintf(text, sizeof text, "%s%s miss %.*f ns", out.empty() ? "" : ", ", level.c_str(), digits,
                  ns.get<double>());
    out += text;
  }
  return out;
}

// A calibrated model's fits, a line each; a flagged one as one line saying why unless verbose (then
// `hidden` is set).
void print_calibrated_fits(const nlohmann::json& fits, bool verbose, bool& hidden) {
  for (const auto& f : fits) {
    if (!verbose && !f["flags"].empty()) {
      std::printf("  %-10s %s\n", f["filter"].get<std::string>().c_str(), flagged_line(f["flags"]).c_str());
      hidden = true;
      continue;
    }
    std::string layouts;
    for (const auto& [l, v] : f["layouts"].items()) {
      char text[96];
      std::snprintf(text, sizeof text, " %s %d ns (%.0f%%)", l.c_str(), int(v["ns_per_sample"].get<double>()),
                    100 * v["memory_share"].get<double>());
      layouts += text;
    }
    std::printf("  %-10s %d results, R^2 %.2f, per sample:%s\n", f["filter"].get<std::string>().c_str(),
                f["observations"].get<int>(), f["r2"].get<double>(), layouts.c_str());
    for (const auto& flag : f["flags"])
      std::printf("             flagged: %s\n", flag.get<std::string>().c_str());
  }
}

// The calibrated fits with the last level priced at each volume's size, or that they are the same.
void print_by_volume_size(const nlohmann::json& b, bool verbose, bool& hidden) {
  std::string sizes, names;  // "4M 138.6 ns, 8M 138.6 ns" and "4M, 8M"
  for (const auto& [bytes, ns] : b["last_level_ns_per_miss_by_data_bytes"].items()) {
    const std::string size = sim::size_text(std::stoull(bytes));
    char text[64];
    std::snprintf(text, sizeof text, "%s%s %.1f ns", sizes.empty() ? "" : ", ", size.c_str(),
                  ns.get<double>());
    sizes += text;
    names += (names.empty() ? "" : ", ") + size;
  }
  if (const nlohmann::json* same = json_at(b, {"same_as_fits"});
      same && same->is_boolean() && same->get<bool>()) {
    std::printf(
        "  priced at each volume's size, the same: every volume (%s) is under 4x the last level, whose\n"
        "  chase past it is 4x its size, so each took the one price above\n",
        names.c_str());
  } else {
    std::printf("  the same with the last level's misses at each volume's size (%s):\n", sizes.c_str());
    std::string lost;
    if (const nlohmann::json* l = json_at(b, {"lost_in_time_data_bytes"}); l && l->is_array())
      for (const auto& bytes : *l)
        if (bytes.is_number_unsigned())
          lost += (lost.empty() ? "" : ", ") + sim::size_text(bytes.get<uint64_t>());
    if (!lost.empty())
      std::printf("  (at %s the pause test lost lines in time: those prices are the chase's pace)\n",
                  lost.c_str());
    print_calibrated_fits(b["fits"], verbose, hidden);
  }
}

// The bounded fits: each level's cost fitted within [floor, dependent], and where it landed.
void print_bounded(const nlohmann::json& fits) {
  for (const auto& f : fits) {
    if (!f.contains("ns_per_miss")) {
      std::printf("  %-10s %s\n", f["filter"].get<std::string>().c_str(),
                  f.value("reason", std::string("no fit")).c_str());
      continue;
    }
    std::string levels;
    for (const auto& [level, ns] : f["ns_per_miss"].items()) {
      char text[96];
      std::snprintf(text, sizeof text, "%s%s miss %.2f ns (%s)", levels.empty() ? "" : ", ", level.c_str(),
                    ns.get<double>(), f["at"][level].get<std::string>().c_str());
      levels += text;
    }
    std::printf("  %-10s R^2 %.2f: %s\n", f["filter"].get<std::string>().c_str(), f["r2"].get<double>(),
                levels.c_str());
    for (const auto& flag : f["flags"])
      std::printf("             flagged: %s\n", flag.get<std::string>().c_str());
  }
}

void print_calibrated(const nlohmann::json& c, bool verbose, bool& hidden) {
  if (!c.is_object()) return;
  if (c.contains("reason")) {
    std::printf("calibrated cost model: none (%s)\n", c["reason"].get<std::string>().c_str());
    return;
  }
  const std::string costs = per_level_costs(c["ns_per_miss"], 1);
  std::printf(
      "calibrated: misses at the latencies chased here (%s), samples fitted to the rest;\n"
      "  memory share (in brackets) at most that, as if no miss overlapped another\n",
      costs.c_str());
  if (const nlohmann::json* l = json_at(c, {"levels_not_held"}); l && l->is_array() && !l->empty()) {
    std::string names;
    for (const auto& n : *l)
      if (n.is_string()) names += (names.empty() ? "" : ", ") + n.get<std::string>();
    std::printf(
        "  (%s did not hold its own chase in this run, flagged not_held: those prices are this run's\n"
        "  memory, not the hierarchy's)\n",
        names.c_str());
  }
  print_calibrated_fits(c["fits"], verbose, hidden);
  if (!verbose) {
    hidden = hidden || c.contains("by_volume_size") || c.contains("overlapped") || c.contains("bounded");
    return;
  }
  if (c.contains("by_volume_size")) print_by_volume_size(c["by_volume_size"], verbose, hidden);
  if (c.contains("overlapped") && c["overlapped"].contains("fits")) {
    const std::string floor = per_level_costs(c["overlapped"]["ns_per_miss"], 2);
    std::printf(
        "  the same with the misses at the floor of independent chases (%s):\n"
        "  memory share at least that, but for lines the prefetchers bring early\n",
        floor.c_str());
    print_calibrated_fits(c["overlapped"]["fits"], verbose, hidden);
  }
  if (c.contains("bounded") && c["bounded"].contains("fits")) {
    std::printf("  the same with each level's cost fitted too, within [floor, dependent]:\n");
    print_bounded(c["bounded"]["fits"]);
  }
}

// The cost model's fits and the set sampling's error, a line each.
void print_analysis(const nlohmann::json& cost, const nlohmann::json& sve, bool verbose, bool& hidden) {
  if (cost.is_object()) {
    std::printf("\ncost model (%s misses): %s\n", cost["misses"].get<std::string>().c_str(),
                cost["model"].get<std::string>().c_str());
    for (const auto& f : cost["fits"]) {
      if (f["fit"].is_null()) {
        std::printf("  %-10s no fit: %s\n", f["filter"].get<std::string>().c_str(),
                    f["reason"].get<std::string>().c_str());
        continue;
      }
      std::string layouts, flags;
      for (const auto& [l, v] : f["layouts"].items())
        layouts += " " + l + " " + std::to_string(int(v["ns_per_sample"].get<double>())) + " ns";
      for (const auto& flag : f["fit"]["flags"])
        flags += (flags.empty() ? "" : "; ") + flag.get<std::string>();
      const auto& fit = f["fit"];
      const int dof = fit["degrees_of_freedom"].get<int>();
      if (!verbose && (!flags.empty() || dof < kFewDegreesOfFreedom)) {
        std::string why = flagged_line(fit["flags"]);
        if (dof < kFewDegreesOfFreedom)
          why = "undetermined: " + std::to_string(f["observations"].get<int>()) + " results, " +
                std::to_string(dof) + " degrees of freedom" + (flags.empty() ? "" : "; " + flags);
        std::printf("  %-10s %s\n", f["filter"].get<std::string>().c_str(), why.c_str());
        hidden = true;
        continue;
      }
      const auto priced = [&](const char* key) {
        char text[64];
        std::snprintf(text, sizeof text, "%.1f +- %.1f ns", fit[key].get<double>(),
                      fit[std::string(key) + "_se"].get<double>());
        return std::string(text);
      };
      std::printf(
          "  %-10s %d results (%d degrees of freedom), R^2 %.2f, L1 miss %s, L2 miss %s, per sample:%s\n",
          f["filter"].get<std::string>().c_str(), f["observations"].get<int>(),
          fit["degrees_of_freedom"].get<int>(), fit["r2"].get<double>(), priced("ns_per_L1_miss").c_str(),
          priced("ns_per_L2_miss").c_str(), layouts.c_str());
      if (!flags.empty()) std::printf("             flagged: %s\n", flags.c_str());
    }
    print_calibrated(cost.value("calibrated", nlohmann::json()), verbose, hidden);
  }
  if (sve.is_object() && !sve["simulator"]["rows"].empty()) {
    std::printf("set sampling (L1 miss error, speed-up):");
    for (const auto& r : sve["simulator"]["rows"]) {
      const auto& e = r["relative_error"];
      std::printf("  1/%d %.1f%% %.1fx", r["sample_every"].get<int>(),
                  e.empty() ? 0.0 : 100 * e.begin()->get<double>(), r["speedup"].get<double>());
    }
    std::printf("\n");
  }
}

// How the repetitions were ordered and, for each round robin, how fast each pass ran against each
// experiment's own median: the machine's drift, which a round robin shares out among the experiments.
// How much of the volumes the kernel put on 2 MB pages (their TLB reach is part of what a miss costs).
void print_volume_memory(const nlohmann::json& results) {
  uint64_t bytes = 0, huge = 0;
  size_t known = 0, whole = 0;
  for (const auto& r : results) {
    const nlohmann::json* m = json_at(r, {"volume_memory"});
    if (!m || !m->contains("huge_page_bytes") || !(*m)["huge_page_bytes"].is_number()) continue;
    const uint64_t b = (*m)["bytes"].get<uint64_t>(), h = (*m)["huge_page_bytes"].get<uint64_t>();
    ++known;
    bytes += b;
    huge += h;
    if (h == b || b < (uint64_t{2} << 20)) ++whole;
  }
  if (known == 0) return;
  std::printf("\nvolumes on 2 MB pages: %.0f%% of their bytes over the %zu experiments (%zu wholly)%s\n",
              bytes ? 100.0 * double(huge) / double(bytes) : 100.0, known, whole,
              whole == known ? "" : "; the rest on 4K pages, which adds TLB misses to their times");
}

// Each volume size's pause test (context.miss_costs.last_level_by_data[].paused), on one line.
void print_pause_tests(const nlohmann::json& miss_costs, bool verbose, bool& hidden) {
  const nlohmann::json* by = json_at(miss_costs, {"last_level_by_data"});
  if (!by || !by->is_array()) return;
  std::string line;
  bool lost = false;
  std::set<uint64_t> shown;  // volume sizes sharing one chase share its test
  for (const auto& d : *by) {
    const nlohmann::json* t = json_at(d, {"paused"});
    if (!t || !t->contains("readings") || t->at("readings").size() < 2 ||
        !shown.insert(t->at("bytes").get<uint64_t>()).second)
      continue;
    const auto& first = (*t)["readings"].front();
    const auto& last = (*t)["readings"].back();
    char text[160];
    std::snprintf(text, sizeof text, "%s%s %.1f -> %.1f ns %s", line.empty() ? "" : "; ",
                  sim::size_text((*t)["bytes"].get<uint64_t>()).c_str(), first["ns_per_load"].get<double>(),
                  last["ns_per_load"].get<double>(),
                  (*t)["lost_in_time"].get<bool>()  ? "LOST IN TIME"
                  : (*t)["ratio"].get<double>() > 0 ? "held"
                                                    : "not judged");
    line += text;
    lost = lost || (*t)["lost_in_time"].get<bool>();
  }
  if (line.empty()) return;
  std::printf("\npause test past the last level (one chain, with no pause -> 100 ns pauses): %s\n",
              line.c_str());
  if (lost && !verbose) {
    std::printf("  lost in time: one chain's latency there is the chase's pace, not where the data lives\n");
    hidden = true;
  } else if (lost)
    std::printf(
        "  lost in time: this machine loses cached lines at a rate in time (a cache shared with other\n"
        "  tenants), so one chain's latency at that size is the pace of the chase, not where the data "
        "lives;\n"
        "  the overlapped floors, and the cost model fitted at them, are the steadier reading there\n");
}

void print_passes(const nlohmann::json& suite, bool verbose, bool& hidden) {
  const std::string order = suite.value("repetition_order", "");
  if (order == "back_to_back") {
    std::printf("\nrepetitions: back to back, each experiment's in a row after its warm-up\n");
    return;
  }
  if (order != "round_robin") return;
  std::printf(
      "\nrepetitions: round robin, a scene's experiments in turn, each pass after a read of its volume\n");
  const nlohmann::json passes = suite.value("passes", nlohmann::json::array());
  if (passes.empty()) return;
  if (!verbose) {
    hidden = true;
    return;
  }
  std::printf(
      "each pass's time against each experiment's median (a machine that drifted moves a whole pass):\n");
  for (const auto& p : passes) {
    std::string layouts;
    for (const auto& l : p["layouts"]) layouts += (layouts.empty() ? "" : ", ") + l.get<std::string>();
    std::printf("  %s (%s; %zu experiments):", p["scene"].get<std::string>().c_str(), layouts.c_str(),
                size_t(p["experiments"]));
    double lo = 0, hi = 0;
    for (const auto& f : p["factors"]) {
      if (!f.is_number()) {
        std::printf(" -");
        continue;
      }
      const double x = f.get<double>();
      std::printf(" %.3f", x);
      lo = lo == 0 ? x : std::min(lo, x);
      hi = std::max(hi, x);
    }
    if (lo > 0 && hi / lo > 1.1) std::printf("  drifted %.0f%%", (hi / lo - 1) * 100);
    std::printf("\n");
  }
}

// What the simulated columns modelled: the levels (the same for every policy, the policy aside) and
// every assumption or omission, as the report's context records them.
void print_simulated(const nlohmann::json& hierarchies, bool verbose, bool& hidden) {
  if (!hierarchies.is_object() || hierarchies.empty()) return;
  std::string levels, policies;
  for (const auto& [policy, h] : hierarchies.items()) {
    policies += (policies.empty() ? "" : " and ") + policy;
    if (!levels.empty()) continue;
    for (const auto& l : h["levels"]) {
      std::string spec = l.get<std::string>();
      if (spec.ends_with(":" + policy)) spec.resize(spec.size() - policy.size() - 1);
      levels += " " + spec;
    }
  }
  std::printf("\nsimulated hierarchy:%s, under %s\n", levels.empty() ? " none" : levels.c_str(),
              policies.c_str());
  if (verbose)
    std::printf(
        "  fed every load of the render (voxels, and the lookups made to find and shade them); 'voxels':\n"
        "  the L1 fed the voxel loads alone (the stack and the objects' own fields are not traced)\n");
  else
    hidden = true;
  for (const auto& n : hierarchies.begin().value()["notes"])
    std::printf("  %s\n", n.get<std::string>().c_str());
}

}  // namespace

void print_report_summary(const nlohmann::json& doc, const std::string& path, bool verbose) {
  bool hidden = false;
  const nlohmann::json& context = doc["context"];
  const bool partial = doc.value("partial", false);
  if (const nlohmann::json* t = json_at(doc, {"thesis"}); t && t->is_object()) {
    print_claims((*t)["claims"], verbose, hidden);
    print_flags(json_at(context, {"merged", "flags"}));
    if (const nlohmann::json* study = json_at(*t, {"study"}); study && study->is_object())
      print_study(*study);
    std::printf("\nreport: %s (%zu rows%s)\n", path.c_str(), (*t)["rows"].size(),
                partial ? ", partial: interrupted" : "");
    if (hidden) std::printf("(what each claim measured: raycurve summary --verbose %s)\n", path.c_str());
    return;
  }
  const nlohmann::json& results = doc["results"];
  print_results_table(results);
  print_passes(context.value("suite", nlohmann::json::object()), verbose, hidden);
  print_volume_memory(results);
  print_flags(json_at(context, {"merged", "flags"}));
  print_flags(json_at(context, {"miss_costs", "flags"}), "", "; that volume's times may have moved with it");
  if (const nlohmann::json* costs = json_at(context, {"miss_costs"}); costs && costs->is_object()) {
    print_level_flags(*costs);
    print_pause_tests(*costs, verbose, hidden);
  }
  print_analysis(doc.value("cost_model", nlohmann::json()), doc.value("speed_vs_error", nlohmann::json()),
                 verbose, hidden);
  print_simulated(context.value("simulated_hierarchy", nlohmann::json()), verbose, hidden);
  const nlohmann::json* pooled = json_at(context, {"pooled"});
  if (results.size() > 0 && results[0]["measured"].is_null())
    std::printf("\nmeasured: none (%s)\n",
                results[0].value("measured_reason", std::string("no reason")).c_str());
  else if (const nlohmann::json* aslr = json_at(context, {"protocol", "address_randomization"});
           !pooled && aslr && aslr->is_string() && aslr->get<std::string>().starts_with("on")) {
    if (verbose)
      std::printf(
          "\nmeasured under address randomization (%s): L1 misses can change several times over from one\n"
          "run to the next with where code, tables and volumes happen to sit (--fixed-addresses holds\n"
          "those) and with the host's other tenants: raycurve pool joins repeated runs with their spread\n",
          aslr->get<std::string>().c_str());
    else {
      std::printf(
          "\nmeasured under address randomization: L1 misses move from run to run (pool joins runs)\n");
      hidden = true;
    }
  }
  if (pooled && pooled->is_object())
    std::printf("pooled: %d runs, each reading's spread is the spread between them\n",
                pooled->value("runs", 0));
  const std::string shard = json_at(context, {"suite", "shard"}) && context["suite"]["shard"].is_string()
                                ? context["suite"]["shard"].get<std::string>()
                                : "";
  if (!shard.empty() && !shard.starts_with("0/"))
    std::printf("\nspeed_vs_error and coherence: left to shard 0/%s (they describe the whole run)\n",
                shard.substr(shard.find('/') + 1).c_str());
  std::printf("\nreport: %s (%zu experiments%s)\n", path.c_str(), results.size(),
              partial ? ", partial: interrupted" : "");
  if (hidden) std::printf("(more detail: raycurve summary --verbose %s)\n", path.c_str());
}

}  // namespace raycurve::cli

namespace raycurve::cli {

namespace {

struct SummaryArgs {
  std::string report, format, out;
  bool verbose = false;
};

}  // namespace

void add_summary(CLI::App& app, Action& action) {
  auto args = std::make_shared<SummaryArgs>();
  CLI::App* sub =
      app.add_subcommand("summary", "Print a report's summary, as run printed it when it finished");
  sub->add_option("report", args->report, "The report (run, merge, pool, --sweep thesis or crosscheck)")
      ->required()
      ->type_name("REPORT");
  sub->add_flag("--verbose", args->verbose, kVerboseHelp);
  sub->callback([args, &action] {
    action = [args] {
      nlohmann::json j = read_json_report(args->report);
      // A cross-check report is its own kind (reports/crosscheck.schema.json).
      if (j.is_object() && j.value("schema", nlohmann::json()) == "raycurve-crosscheck") {
        try {
          print_crosscheck_summary(j);
        } catch (const nlohmann::json::exception& e) {
          std::fflush(stdout);
          throw InputError(args->report + ": a field of the cross-check report is not what one holds (" +
                           e.what() + ")");
        }
        std::printf("report: %s\n", args->report.c_str());
        return 0;
      }
      const nlohmann::json report = check_report(std::move(j), args->report);
      try {
        print_report_summary(report, args->report, args->verbose);
      } catch (const nlohmann::json::exception& e) {
        std::fflush(stdout);
        throw InputError(args->report + ": a field of the report is not what a report holds (" + e.what() +
                         ")");
      }
      return 0;
    };
  });

  auto ex = std::make_shared<SummaryArgs>();
  CLI::App* esub = app.add_subcommand(
      "export", "Write a report as Google Benchmark JSON, CSV or a Markdown table, one entry per result");
  esub->add_option("report", ex->report, "The report (run, merge, pool or --sweep thesis)")
      ->required()
      ->type_name("REPORT");
  esub->add_option("--format", ex->format,
                   "gbench: Google Benchmark's JSON (its compare.py reads it); csv: one row per result; "
                   "markdown: a table for papers")
      ->required()
      ->type_name("{gbench,csv,markdown}");
  esub->add_option("--out", ex->out, "Write it to this file (replaced whole or not at all) instead of stdout")
      ->type_name("FILE")
      ->type_name("FILE");
  esub->footer(
      "A thesis sweep's report exports its rows (csv, markdown); Google Benchmark's format needs times, "
      "which a thesis sweep has not. docs/reports.md gives the columns.");
  esub->callback([ex, &action] {
    action = [ex] {
      ExportFormat f;
      if (!parse_export_format(ex->format, f))
        throw UsageError("--format: unknown format '" + ex->format + "' (expected " + kExportFormats + ")");
      const nlohmann::json report = read_report(ex->report);
      const std::string text = export_report(report, f, ex->report);
      if (ex->out.empty())
        std::fwrite(text.data(), 1, text.size(), stdout);
      else
        write_file_atomically(ex->out, text);
      return 0;
    };
  });
}

}  // namespace raycurve::cli
