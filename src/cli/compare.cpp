// raycurve compare A.json B.json: matched experiments, time and miss changes with their spread, what is
// beyond the noise; exit status 3 when anything got worse by more than the threshold.
// raycurve merge --out FILE SHARD.json...: the shards of one run joined into one report.
// raycurve pool --out FILE RUN.json...: repeated runs of the same experiments joined into one report whose
// spreads are those between the runs.
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include "cli.hpp"
#include "raycurve/compare.hpp"
#include "raycurve/compare_json.hpp"
#include "raycurve/error.hpp"
#include "raycurve/latency.hpp"
#include "raycurve/merge.hpp"
#include "raycurve/pool.hpp"
#include "raycurve/report.hpp"
#include "raycurve/report_read.hpp"
#include "raycurve/sim/spec.hpp"
#include "raycurve/statistics.hpp"

namespace raycurve::cli {

namespace {

struct CompareArgs {
  std::string a, b, threshold = "0.05";
  bool json = false;
};

double parse_fraction(const std::string& text, const std::string& option) {
  size_t used = 0;
  double v = 0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || text.empty() || !(v >= 0 && v <= 10))
    throw UsageError(option + ": '" + text + "' is not a number in 0..10");
  return v;
}

// Two thesis sweeps, row by row: what their settings differ in, the ratios of misses per filter
// application by layout and cache size, the rows that changed, the claims side by side.
void print_thesis(const ThesisComparison& t) {
  if (t.why == "neither report has one") return;
  std::printf("\nthesis sweeps (run --sweep thesis)");
  if (!t.why.empty()) {
    std::printf(": not compared: %s\n", t.why.c_str());
    return;
  }
  std::printf(
      ": %zu rows matched by volume, layout, filter, rays, cache size, ways and line (%zu only in A, %zu "
      "only in B)\n",
      t.matched, t.only_a, t.only_b);
  if (!t.settings.empty()) {
    std::printf(
        "  the sweeps differ in their settings, so their rows are other experiments (shown, not counted):\n");
    for (const ContextDifference& d : t.settings)
      std::printf("    %-16s A %s\n    %-16s B %s\n", d.field.c_str(), d.a.c_str(), "", d.b.c_str());
  }
  if (!t.cells.empty()) {
    std::vector<uint64_t> sizes;
    for (const auto& c : t.cells)
      if (std::find(sizes.begin(), sizes.end(), c.cache_bytes) == sizes.end()) sizes.push_back(c.cache_bytes);
    std::sort(sizes.begin(), sizes.end());
    std::printf(
        "  misses per filter application B/A, the median over each layout's rows at a cache size:\n  %-10s",
        "layout");
    for (uint64_t b : sizes) std::printf(" %7s", sim::size_text(b).c_str());
    std::printf("\n");
    for (size_t i = 0; i < t.cells.size();) {
      const std::string& layout = t.cells[i].layout;
      std::printf("  %-10s", layout.c_str());
      for (uint64_t b : sizes) {
        if (i < t.cells.size() && t.cells[i].layout == layout && t.cells[i].cache_bytes == b)
          std::printf(" %7.3f", t.cells[i++].median);
        else
          std::printf(" %7s", "-");
      }
      std::printf("\n");
    }
  }
  for (size_t i = 0; i < t.changed.size() && i < 10; ++i)
    std::printf("  changed: %-48s misses %llu -> %llu\n", t.changed[i].key.c_str(),
                static_cast<unsigned long long>(t.changed[i].misses_a),
                static_cast<unsigned long long>(t.changed[i].misses_b));
  if (t.changed.size() > 10)
    std::printf("  ... and %zu more rows changed (--json lists them all)\n", t.changed.size() - 10);
  if (!t.claims.empty()) {
    std::printf("  the thesis's claims:\n");
    for (const auto& c : t.claims)
      std::printf("    %-24s A %-14s B %s%s\n", c.id.c_str(), c.a.c_str(), c.b.c_str(),
                  c.a != c.b ? " CHANGED" : "");
  }
  std::printf("  %zu rows with more misses, %zu with fewer (beyond the threshold)%s\n", t.more_misses,
              t.fewer_misses,
              t.worse() ? ": MORE MISSES, counted as worse (simulated, so the change is the code's)" : "");
}

// The two reports' speed against error studies, row by row: what each part's timing became and the
// error beside it (docs/commands.md, "raycurve compare").
void print_study(const StudyComparison& s) {
  if (s.simulator == "neither report has it" && s.renderer == s.simulator) return;
  const bool spread = std::all_of(s.rows.begin(), s.rows.end(), [](const StudyRow& r) { return r.noise; });
  std::printf(
      "\nspeed against error (each run's speed_vs_error study; shown, not counted in the exit status)%s:\n",
      spread ? ""
             : ",\n  where a report is one run's, its row has no spread (noise -) and the threshold alone "
               "judges it");
  for (const auto& [part, why] : {std::pair{"simulator", &s.simulator}, std::pair{"renderer", &s.renderer}})
    if (!why->empty()) std::printf("  %s: not compared: %s\n", part, why->c_str());
  if (!s.rows.empty())
    std::printf("  %-32s %10s %10s %8s %7s  %10s %10s\n", "row", "A", "B", "B/A", "noise", "error A",
                "error B");
  size_t moved = 0, errors = 0;
  for (const StudyRow& r : s.rows) {
    const bool speedup = r.reading == "speedup";
    const std::string label = r.part + " " + r.key + (speedup ? " speed-up" : " ms");
    char noise[16] = "-";
    if (r.noise) std::snprintf(noise, sizeof noise, "%.1f%%", 100 * *r.noise);
    const double scale = speedup ? 1.0 : 1e3;
    const char* verdict = !r.moved      ? ""
                          : speedup     ? (r.ratio > 1 ? " more speed-up" : " LESS SPEED-UP")
                          : r.ratio > 1 ? " SLOWER"
                                        : " faster";
    std::printf("  %-32s %10.3f %10.3f %8.3f %7s  %10.3g %10.3g%s%s%s%s\n", label.c_str(), scale * r.a,
                scale * r.b, r.ratio, noise, r.error_a, r.error_b, verdict,
                r.error_differs ? " ERROR DIFFERS" : "", r.same_levels ? "" : " (other levels)",
                r.same_work             ? ""
                : r.part == "simulator" ? " (other accesses)"
                                        : " (other samples)");
    moved += r.moved, errors += r.error_differs;
  }
  for (const std::string& k : s.only_a) std::printf("  only in A: %s\n", k.c_str());
  for (const std::string& k : s.only_b) std::printf("  only in B: %s\n", k.c_str());
  if (!s.rows.empty())
    std::printf(
        "  %zu of %zu rows moved beyond the noise and threshold; %zu with another error (errors are exact\n"
        "  for one trace and hierarchy: the simulator's the largest relative error of its levels' sampled\n"
        "  misses, the renderer's the image's RMSE against the reference; another hierarchy changes them)\n",
        moved, s.rows.size(), errors);
}

// The two cost models, fit by fit (CostModelComparison): shown, not counted in the exit status.
void print_cost_model(const CostModelComparison& m) {
  if (m.why == "neither report has one") return;
  std::printf("\ncost model (each run's cost_model; shown, not counted in the exit status):\n");
  if (!m.why.empty()) {
    std::printf("  not compared: %s\n", m.why.c_str());
    return;
  }
  for (const ContextDifference& d : m.settings)
    std::printf("  misses fitted: A %s, B %s: the free fits price other misses, not judged\n", d.a.c_str(),
                d.b.c_str());
  const auto r2 = [](const std::optional<double>& v) {
    char t[16] = "-";
    if (v) std::snprintf(t, sizeof t, "%.3f", *v);
    return std::string(t);
  };
  const auto value = [](double v, const std::optional<double>& se) {
    char t[40];
    if (se)
      std::snprintf(t, sizeof t, "%.4g +- %.3g", v, *se);
    else
      std::snprintf(t, sizeof t, "%.4g", v);
    return std::string(t);
  };
  for (const CostModelComparison::Fit& f : m.fits) {
    if (f.filter.empty())
      std::printf("  %s, prices of a miss every filter's fit shares%s%s:\n", f.model.c_str(),
                  f.note.empty() ? "" : "; ", f.note.c_str());
    else
      std::printf("  %s %s: R^2 A %s, B %s\n", f.model.c_str(), f.filter.c_str(), r2(f.r2_a).c_str(),
                  r2(f.r2_b).c_str());
    for (const auto& [side, why] : {std::pair{"A", &f.reason_a}, std::pair{"B", &f.reason_b}})
      if (!why->empty()) std::printf("    %s did not fit: %s\n", side, why->c_str());
    for (const CostModelComparison::Cost& c : m.costs) {
      if (c.model != f.model || c.filter != f.filter) continue;
      char ratio[16] = "-", shares[48] = "";
      if (c.ratio) std::snprintf(ratio, sizeof ratio, "%.3f", *c.ratio);
      if (c.share_a && c.share_b)
        std::snprintf(shares, sizeof shares, "  memory share %.0f%% / %.0f%%", 100 * *c.share_a,
                      100 * *c.share_b);
      std::printf("    %-26s %20s %20s %8s%s%s\n", c.what.c_str(), value(c.a, c.se_a).c_str(),
                  value(c.b, c.se_b).c_str(), ratio, shares, c.differs ? " DIFFERS" : "");
    }
  }
  for (const std::string& k : m.only_a) std::printf("  only in A: %s\n", k.c_str());
  for (const std::string& k : m.only_b) std::printf("  only in B: %s\n", k.c_str());
  std::printf(
      "  %zu of %zu costs with standard errors (the free fit's) lie more than two standard errors of their\n"
      "  difference apart and beyond the threshold; the calibrated fits have none (their prices are the\n"
      "  chases' above, each layout's cost what remains of its time), so they are shown, not judged\n",
      m.differing(), m.judged());
}

// The fields of the two contexts that differ: how or where the reports were measured.
void print_context(const Comparison& c) {
  if (c.context.empty()) return;
  std::printf("the reports differ in how or where they were measured:\n");
  for (const ContextDifference& d : c.context)
    std::printf("  %-38s A %s\n  %-38s B %s\n", d.field.c_str(), d.a.c_str(), "", d.b.c_str());
  std::printf("\n");
}

// Each chase size both reports took, A's and B's latencies with their floors and pause tests, and what a
// difference means.
void print_memory(const Comparison& c) {
  if (c.memory.empty()) return;
  std::printf(
      "what a load took in each report's memory (its pointer chases, by size: one chain, and the\n"
      "floor of independent chains at once where both have it; a range where a report chased a\n"
      "size more than once, or pooled several runs' chases):\n");
  std::printf("  %-10s %17s %17s %7s   %13s %13s %7s\n", "chase", "A ns", "B ns", "B/A", "A floor", "B floor",
              "B/A");
  // A range, or one value where the ends agree to the digits shown.
  const auto text = [](double lo, double hi, int digits) {
    char l[32], h[32], t[64];
    std::snprintf(l, sizeof l, "%.*f", digits, lo);
    std::snprintf(h, sizeof h, "%.*f", digits, hi);
    std::snprintf(t, sizeof t, "%s%s%s", l, std::string(l) == h ? "" : "-", std::string(l) == h ? "" : h);
    return std::string(t);
  };
  bool lost = false;
  for (const MemoryReading& m : c.memory) {
    const LatencyRange &d = m.dependent, &f = m.floor;
    char floor[96] = "";
    if (f.present)
      std::snprintf(floor, sizeof floor, "   %13s %13s %7.2f", text(f.a_min, f.a_max, 2).c_str(),
                    text(f.b_min, f.b_max, 2).c_str(), f.ratio);
    // Each report's pause test at this size, where taken.
    std::string paused;
    for (const auto& [who, p] : {std::pair{"A", &m.paused_a}, std::pair{"B", &m.paused_b}}) {
      if (!p->present) continue;
      char t[48];
      std::snprintf(t, sizeof t, "%s %s %s", paused.empty() ? "  pause test:" : ",", who,
                    p->lost_in_time ? "LOST IN TIME"
                    : p->ratio > 0  ? "held"
                                    : "not judged");
      paused += t;
      if (p->ratio > 0) {
        std::snprintf(t, sizeof t, " %.2fx", p->ratio);
        paused += t;
      }
    }
    std::printf("  %-10s %17s %17s %7.2f%s%s%s\n", sim::size_text(m.bytes).c_str(),
                text(d.a_min, d.a_max, 1).c_str(), text(d.b_min, d.b_max, 1).c_str(), d.ratio, floor,
                d.differs && f.differs ? "  BOTH DIFFER"
                : d.differs            ? "  DIFFERS"
                : f.differs            ? "  FLOOR DIFFERS"
                                       : "",
                paused.c_str());
    lost = lost || m.paused_a.lost_in_time || m.paused_b.lost_in_time;
  }
  if (lost)
    std::printf(
        "a pause test LOST IN TIME: that report's machine lost cached lines at a rate in time (a cache\n"
        "shared with other tenants), so one chain's latency at that size was the pace of the chase; the\n"
        "floors are the steadier reading there.\n");
  if (c.memory_differs())
    std::printf(
        "a chase marked DIFFERS moved by more than %.0f%% between the runs: experiments on volumes of\n"
        "that size (MEMORY) ran on other memory, and their ratios need not be the change's alone. One\n"
        "chain moving with the floor held says less: the renderer's misses overlap, as the floor's do.\n",
        100 * kMemoryChange);
  std::printf("\n");
}

// The matched experiments, one line each: times, ratio, noise, misses and the verdicts.
void print_rows(const Comparison& c) {
  if (!c.rows.empty())
    std::printf("%-60s %10s %10s %8s %7s  %s\n", "experiment", "A ms", "B ms", "B/A", "noise",
                "misses (B/A)");
  for (const ComparisonRow& r : c.rows) {
    std::string misses;
    for (const auto& [name, ma, mb] : r.misses)
      if (name.find("@lru") != std::string::npos)
        misses +=
            name.substr(0, name.find('@')) + " " +
            (ma ? std::to_string(double(mb) / double(ma)).substr(0, 5) : std::string(mb ? "new" : "=")) +
            "  ";
    // The measured demand misses beside the simulated ones ("*" where one moved beyond its noise).
    bool moved = false;
    for (const ComparisonRow::Measured& m : r.measured) {
      moved |= m.moved;
      if (m.key == "l1d_demand_misses" || m.key == "l2_demand_misses") {
        char text[48];
        std::snprintf(text, sizeof text, "measured %s %.3f%s  ", m.key == "l1d_demand_misses" ? "L1" : "L2",
                      m.ratio, m.moved ? "*" : "");
        misses += text;
      }
    }
    char memory[48] = "";
    if (r.memory_differs && r.memory_floor_ratio > 0)
      std::snprintf(memory, sizeof memory, " MEMORY %.2fx, floor %.2fx", r.memory_ratio,
                    r.memory_floor_ratio);
    else if (r.memory_differs)
      std::snprintf(memory, sizeof memory, " MEMORY %.2fx", r.memory_ratio);
    std::printf("%-60s %10.3f %10.3f %8.3f %6.1f%%  %s%s%s%s%s\n", r.key.c_str(), 1e3 * r.time_a,
                1e3 * r.time_b, r.ratio, 100 * r.noise, misses.c_str(),
                r.slower   ? " SLOWER"
                : r.faster ? " faster"
                           : "",
                r.misses_worse    ? " MORE MISSES"
                : r.misses_better ? " fewer misses"
                                  : "",
                memory, moved ? " measured moved" : "");
  }
}

// The totals of the experiments' verdicts, and what moved measured counts and memory say about them.
void print_totals(const Comparison& c) {
  size_t slower = 0, faster = 0, worse_m = 0, moved_by_memory = 0, measured_moved = 0;
  for (const ComparisonRow& r : c.rows) {
    slower += r.slower, faster += r.faster, worse_m += r.misses_worse;
    moved_by_memory += (r.slower || r.faster) && r.memory_differs;
    measured_moved += std::any_of(r.measured.begin(), r.measured.end(),
                                  [](const ComparisonRow::Measured& m) { return m.moved; });
  }
  std::printf("\n%zu matched: %zu slower, %zu faster beyond the noise, %zu with more misses\n", c.rows.size(),
              slower, faster, worse_m);
  if (measured_moved)
    std::printf(
        "%zu with a hardware count moved beyond its noise (*): shown, not counted as worse, since measured\n"
        "L1 counts can move with the process alone (addresses, other tenants); pool several runs of each\n"
        "side first (raycurve pool) to judge them against the spread between runs, and read the\n"
        "simulated misses, which are exact\n",
        measured_moved);
  if (moved_by_memory)
    std::printf("%zu of the %zu slower or faster are on volumes whose memory latency differed (MEMORY)\n",
                moved_by_memory, slower + faster);
}

int run_compare(const CompareArgs& a) {
  CompareOptions o;
  o.threshold = parse_fraction(a.threshold, "--threshold");
  const nlohmann::json ra = read_report(a.a), rb = read_report(a.b);
  const Comparison c = compare_reports(ra, rb, o);
  if (a.json) {
    std::printf("%s\n", to_json(c).dump(2).c_str());
    return c.worse() ? 3 : 0;
  }
  std::printf("A: %s\nB: %s\nthreshold %.1f%% beyond the noise (larger relative spread of the two)\n\n",
              a.a.c_str(), a.b.c_str(), 100 * o.threshold);
  print_context(c);
  print_memory(c);
  print_rows(c);
  for (const std::string& k : c.only_a) std::printf("only in A: %s\n", k.c_str());
  for (const std::string& k : c.only_b) std::printf("only in B: %s\n", k.c_str());
  print_thesis(c.thesis);
  print_study(c.study);
  print_cost_model(c.cost_model);
  print_totals(c);
  return c.worse() ? 3 : 0;
}

struct MergeArgs {
  std::string out;
  std::vector<std::string> inputs;
  bool force = false;
};

int run_merge(const MergeArgs& a) {
  std::vector<nlohmann::json> shards;
  for (const std::string& p : a.inputs) shards.push_back(read_report(p));
  const nlohmann::json merged = merge_reports(shards, a.inputs, MergeOptions{a.force});
  write_file_atomically(a.out, merged.dump(1) + "\n");
  const auto& m = merged["context"]["merged"];
  std::string missing;
  for (const auto& i : m["missing"]) missing.append(missing.empty() ? "" : ", ").append(i.get<std::string>());
  std::printf("merged %zu of %d shards (%zu results%s) into %s\n", m["present"].get<size_t>(),
              m["shards"].get<int>(), merged["results"].size(),
              merged["partial"].get<bool>() ? (", partial, missing shard " + missing).c_str() : "",
              a.out.c_str());
  print_flags(json_at(m, {"flags"}));
  return 0;
}

struct PoolArgs {
  std::string out;
  std::vector<std::string> inputs;
};

// How far apart the runs lay, against the spread one run's repetitions show: per reading, the median
// over the experiments of (max - min) / middle within each run (the median of the runs') and pooled.
void print_pooled_spreads(const std::vector<nlohmann::json>& runs, const nlohmann::json& pooled) {
  const nlohmann::json& results = pooled["results"];
  std::vector<std::string> keys = {"time"};
  for (const auto& r : results)
    if (r.contains("measured") && r["measured"].is_object())
      for (const auto& [k, v] : r["measured"].items())
        if (std::find(keys.begin(), keys.end(), k) == keys.end()) keys.push_back(k);
  std::printf(
      "spread (max - min) / median, the median over the experiments: within one run -> across %zu runs\n",
      runs.size());
  // Each experiment's results in every run (pool_reports has checked that every run has each once).
  std::map<std::string, std::vector<const nlohmann::json*>> in_runs;
  for (const auto& run : runs)
    for (const auto& x : run["results"]) in_runs[experiment_key(x)].push_back(&x);
  for (const std::string& key : keys) {
    // A result's spread of this reading; none where it lacks the reading or its middle is not positive.
    const auto spread_of = [&key](const nlohmann::json& result) -> std::optional<double> {
      const bool time = key == "time";
      const nlohmann::json* v = time ? json_at(result, {"time"}) : json_at(result, {"measured", key.c_str()});
      if (!v || !v->is_object() || !(v->value(time ? "median_s" : "value", 0.0) > 0)) return std::nullopt;
      return time ? spread(*v) : spread(*v, "value", "min", "max");
    };
    std::vector<double> within, across;
    for (const auto& r : results) {
      std::vector<double> each;
      for (const nlohmann::json* x : in_runs.at(experiment_key(r)))
        if (const auto s = spread_of(*x)) each.push_back(*s);
      const auto pooled_spread = spread_of(r);
      if (each.empty() || !pooled_spread) continue;
      within.push_back(median(each));
      across.push_back(*pooled_spread);
    }
    if (within.empty()) continue;
    std::printf("  %-22s %7.1f%% -> %7.1f%%\n", key.c_str(), 100 * median(within), 100 * median(across));
  }
}

// The pointer chases: every chase's spread between the runs (one chain and the floor), or why the first
// run's were kept.
void print_pooled_chases(size_t runs, const nlohmann::json& pooled) {
  if (const nlohmann::json* how = json_at(pooled["context"], {"pooled", "miss_costs"});
      how && how->is_string()) {
    if (*how != "pooled") {
      std::printf("miss costs: %s\n", how->get<std::string>().c_str());
    } else {
      std::vector<double> one_chain, floors;
      size_t lost = 0, paused = 0;
      // A chase past the last level appears at each volume size and as `beyond`: one reading, taken once.
      std::set<std::string> seen;
      const auto take = [&seen](const nlohmann::json* runs_of, std::vector<double>& into) {
        if (!runs_of || !seen.insert(runs_of->dump()).second) return;
        if (const auto s = spread_of_runs(runs_of)) into.push_back(*s);
      };
      const auto chase = [&](const nlohmann::json* c) {
        if (!c || !c->is_object()) return;
        take(json_at(*c, {"runs"}), one_chain);
        take(json_at(*c, {"overlapped", "runs"}), floors);
      };
      const nlohmann::json& m = pooled["context"]["miss_costs"];
      chase(json_at(m, {"beyond"}));
      for (const char* list : {"levels", "last_level_by_data"})
        if (const nlohmann::json* l = json_at(m, {list}); l && l->is_array())
          for (const auto& e : *l) {
            chase(json_at(e, {"chase"}));
            chase(json_at(e, {"before"}));
            if (const nlohmann::json* t = json_at(e, {"paused", "runs"});
                t && t->is_array() && seen.insert(t->dump()).second)
              for (const auto& x : *t) {
                ++paused;
                if (x.is_object() && x.value("lost_in_time", false) == true) ++lost;
              }
          }
      if (!one_chain.empty() || !floors.empty())
        std::printf("pointer chases (context.miss_costs), spread across the %zu runs: median, largest\n",
                    runs);
      for (const auto& [label, v] :
           {std::pair{"one chain", &one_chain}, std::pair{"overlapped floor", &floors}})
        if (!v->empty())
          std::printf("  %-22s %7.1f%%    %7.1f%%  (%zu chases)\n", label, 100 * median(*v),
                      100 * *std::max_element(v->begin(), v->end()), v->size());
      if (paused) std::printf("  pause tests: lost in time in %zu of %zu, every run's\n", lost, paused);
      print_level_flags(m, "  ");
      print_flags(json_at(m, {"flags"}), "  ");
    }
  }
}

// The speed against error study: its timings' spread between the runs, or why the first run's was kept.
void print_pooled_study(size_t runs, const nlohmann::json& pooled) {
  if (const nlohmann::json* how = json_at(pooled["context"], {"pooled", "speed_vs_error"});
      how && how->is_string()) {
    if (how->get<std::string>().rfind("pooled", 0) != 0) {
      std::printf("speed_vs_error: %s\n", how->get<std::string>().c_str());
    } else {
      std::printf("speed_vs_error, spread across the %zu runs: median, largest\n", runs);
      // The seconds of each part's rows, and the speed-ups of the sampled rows (each run's against its own
      // full simulation: paired, so steadier than the seconds).
      const std::tuple<const char*, const char*, const char*> readings[] = {
          {"simulator", "runs", "set sampling seconds"},
          {"simulator", "speedup_runs", "set sampling speed-up"},
          {"renderer", "runs", "renderer seconds"}};
      for (const auto& [part, field, label] : readings) {
        std::vector<double> v;
        if (const nlohmann::json* rows = json_at(pooled["speed_vs_error"], {part, "rows"});
            rows && rows->is_array())
          for (const auto& row : *rows) {
            const nlohmann::json* every = json_at(row, {"sample_every"});
            if (std::strcmp(field, "speedup_runs") == 0 && every && *every == 1) continue;  // 1 by definition
            if (const auto s = spread_of_runs(json_at(row, {field}))) v.push_back(*s);
          }
        if (!v.empty())
          std::printf("  %-22s %7.1f%%    %7.1f%%  (%zu rows)\n", label, 100 * median(v),
                      100 * *std::max_element(v.begin(), v.end()), v.size());
      }
      if (*how != "pooled") std::printf("  %s\n", how->get<std::string>().c_str() + std::strlen("pooled "));
    }
  }
}

int run_pool(const PoolArgs& a) {
  if (a.inputs.size() < 2)
    throw UsageError(
        "pool: give at least two reports, runs of the same experiments (see raycurve pool --help)");
  std::vector<nlohmann::json> runs;
  for (const std::string& p : a.inputs) runs.push_back(read_report(p));
  const nlohmann::json pooled = pool_reports(runs, a.inputs);
  write_file_atomically(a.out, pooled.dump(1) + "\n");
  std::printf("pooled %zu runs of %zu experiments into %s\n", runs.size(), pooled["results"].size(),
              a.out.c_str());
  print_pooled_spreads(runs, pooled);
  print_pooled_chases(runs.size(), pooled);
  print_pooled_study(runs.size(), pooled);
  if (const nlohmann::json* how = json_at(pooled["context"], {"pooled", "coherence"});
      how && how->is_string())
    std::printf("coherence study: %s\n", how->get<std::string>().c_str());
  const auto& differs = pooled["context"]["pooled"]["simulated_differs"];
  if (!differs.empty())
    std::printf(
        "simulated misses differed between the runs in %zu experiments (the first run's kept): set\n"
        "indices that reach past the volume mapping's alignment, or caches larger than it\n",
        differs.size());
  return 0;
}

}  // namespace

void add_compare(CLI::App& app, Action& action) {
  auto args = std::make_shared<CompareArgs>();
  CLI::App* sub =
      app.add_subcommand("compare", "Compare two reports: time and miss changes beyond the noise");
  sub->footer(
      "Experiments are matched by scene, layout, voxel, filter, gradient, rays, image, step and cameras.\n"
      "A time change counts when |B/A - 1| exceeds both the threshold and the noise (the larger (max-min)/\n"
      "median of the two reports); simulated misses are deterministic, so they count beyond the threshold.\n"
      "The reports' pointer chases (context.miss_costs) are matched by size, one chain and the floor of\n"
      "independent chains: a size whose latencies lie more than 25% apart DIFFERS, and the experiments on\n"
      "volumes of that size are marked MEMORY, with both ratios: they ran on other memory (a row stays\n"
      "slower: the mark explains, it does not excuse). Where a report took pause tests (one chain again "
      "with\n"
      "a pause after each load), each size says whether its lines were held or LOST IN TIME.\n"
      "The runs' speed against error studies (speed_vs_error) follow, row by row: the full simulation's\n"
      "seconds, each set sampling fraction's speed-up, each renderer filter and step's seconds, judged\n"
      "against the spread of pooled runs or the threshold alone, with each side's error; shown, not\n"
      "counted in the exit status.\n"
      "Two thesis sweeps (run --sweep thesis) are matched row by row (volume, layout, filter, rays, cache\n"
      "size, ways, line): misses per filter application B/A by layout and cache size, the rows that\n"
      "changed and the claims side by side. Simulated, so where the sweeps' settings are the same a row\n"
      "with more misses beyond the threshold counts as worse; other settings (image, cameras, ...) make\n"
      "them other experiments, shown and not counted.\n"
      "The two cost models (cost_model) last, fit by fit: the free fit and each calibrated one by\n"
      "filter, with R^2, each layout's cost of a sample and memory share and each price of a miss, B/A.\n"
      "The free fit's costs DIFFER beyond two standard errors of their difference and the threshold;\n"
      "the calibrated ones carry none and are shown; not counted in the exit status.\n"
      "Exit status: 0 nothing worse, 3 something slower or with more misses, 1 bad report, 2 bad usage.");
  sub->add_option("A", args->a, "The baseline report")->required()->type_name("REPORT");
  sub->add_option("B", args->b, "The report compared with it")->required()->type_name("REPORT");
  sub->add_option("--threshold", args->threshold, "Relative change that counts (default 0.05)")
      ->type_name("FRACTION");
  sub->add_flag("--json", args->json, "Print the comparison as one JSON object");
  sub->callback([args, &action] { action = [args] { return run_compare(*args); }; });

  auto margs = std::make_shared<MergeArgs>();
  CLI::App* msub = app.add_subcommand("merge", "Join the reports of the shards of one run (--shard I/N)");
  msub->footer(
      "Results are put back in experiment order; thesis claims and the cost model are recomputed over the\n"
      "whole. A missing shard makes the merged report partial (and says which); a shard given twice, or\n"
      "shards of different counts or kinds, are refused, and so are shards that differ in commit, the run's\n"
      "experiments, repetitions, simulated hierarchy or (timed) CPU unless --force. The output is written\n"
      "atomically.");
  msub->add_option("--out", margs->out, "The merged report")->type_name("FILE")->required();
  msub->add_option("SHARDS", margs->inputs, "The shards' reports")->required()->type_name("REPORT");
  msub->add_flag("--force", margs->force,
                 "Join shards that differ in commit, experiments, repetitions, simulated hierarchy or CPU; "
                 "the merged report lists each difference and is flagged");
  msub->callback([margs, &action] { action = [margs] { return run_merge(*margs); }; });

  auto pargs = std::make_shared<PoolArgs>();
  CLI::App* psub = app.add_subcommand(
      "pool", "Join repeated runs of the same experiments, so that compare sees the spread between runs");
  psub->footer(
      "One run's spread is that of its repetitions, all taken in one process; on a shared host\n"
      "measured counts and times move more between processes and hours (docs/methodology.md). pool\n"
      "joins whole runs of the same command on one machine and build: each experiment's\n"
      "times all kept (median, min and max over every repetition of every run; time.runs each run's\n"
      "median), each counter the median of the runs' values with min and max over all of them (runs: each\n"
      "run's value), relative errors and the cost model recomputed, context.pooled naming the runs. The\n"
      "runs' pointer chases (context.miss_costs) are pooled the same way where every run chased the same\n"
      "sizes (each latency the median, runs: each run's), so that compare's MEMORY marks see their spread;\n"
      "otherwise the first run's are kept and context.pooled.miss_costs says why. speed_vs_error is\n"
      "pooled where every run made the same study (each row's seconds the median, runs: each run's; a\n"
      "sampled row's speedup the median of each run's own); context.pooled.speed_vs_error says how. The\n"
      "summary gives each reading's spread within one run and across the runs. Pool each side, then\n"
      "raycurve compare A.json B.json judges changes against the runs' spread. Thesis sweeps (simulated,\n"
      "the same every run), partial runs, runs of other experiments, builds or machines, and one run given\n"
      "twice (the same date and results) are refused.\n"
      "The output is written atomically.\n"
      "  for i in 1 2 3 4 5; do raycurve run --out run-$i.json; sleep 600; done\n"
      "  raycurve pool --out pooled.json run-*.json");
  psub->add_option("--out", pargs->out, "The pooled report")->type_name("FILE")->required();
  psub->add_option("RUNS", pargs->inputs, "The runs' reports (two or more)")->required()->type_name("REPORT");
  psub->callback([pargs, &action] { action = [pargs] { return run_pool(*pargs); }; });
}

}  // namespace raycurve::cli
