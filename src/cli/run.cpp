// raycurve run: the main job. Experiments (scene x layout x filter x ray model over the 17 cameras) are
// timed natively with counters and replayed through the simulator of this machine's caches under lru and
// plru; the coherence study of the layouts comes along. One JSON report (by default
// reports/runs/<host>-<UTC time>.json, written atomically; on Ctrl-C the finished experiments are kept in
// a report marked partial), a summary table, and the report's path.
#include <algorithm>
#include <csignal>
#include <cstdio>
#include <map>
#include <optional>
#include <set>
#include <string>

#include "cli.hpp"
#include "raycurve/counters.hpp"
#include "raycurve/error.hpp"
#include "raycurve/report.hpp"
#include "raycurve/sim/error.hpp"
#include "raycurve/suite.hpp"
#include "raycurve/thesis.hpp"
#include "raycurve/volume_io.hpp"

namespace raycurve::cli {

namespace {

std::atomic<bool> g_interrupted{false};
extern "C" void on_interrupt(int) {
  g_interrupted = true;
}

struct RunArgs {
  std::string out, scenes, layouts, filters, rays, image, repetitions, order, cameras, shard, samples = "400",
                                                                                              sweep;
  std::string spacing, study, spacings, bend_degrees, scatter_every;  // --sweep thesis's own
  std::vector<std::string> caches, volumes;
  bool quick = false, samples_given = false, fixed_addresses = false, no_chases = false;
};

SuiteOptions suite_options(const RunArgs& a) {
  SuiteOptions o = a.quick ? SuiteOptions::quick() : SuiteOptions{};
  if (!a.scenes.empty())
    o.scenes = parse_list<std::string>(a.scenes, "--scene", parse_scene, "brain, engine or vessels");
  if (!a.volumes.empty()) {
    // Volume files join the scenes given (or replace the default scenes when none are).
    if (a.scenes.empty()) o.scenes.clear();
    for (const std::string& v : a.volumes) {
      if (v.empty()) throw UsageError("--volume: an empty path");
      o.scenes.push_back(v);
    }
  }
  if (!a.layouts.empty()) o.layouts = parse_layouts(a.layouts, "--layout");
  if (!a.filters.empty())
    o.filters = parse_list<Filter>(a.filters, "--filter", parse_filter,
                                   "nearest, trilinear, tricubic or catmull-rom");
  if (!a.rays.empty())
    o.rays = parse_list<RayModel>(a.rays, "--rays", parse_ray_model, "straight, bent, scatter or refract");
  if (!a.image.empty()) parse_image(a.image, 4096, &o.width, &o.height);
  if (!a.repetitions.empty()) o.repetitions = int(parse_uint(a.repetitions, "--repetitions", 1, 1000));
  o.chases = !a.no_chases;
  if (!a.order.empty() && !parse_repetition_order(a.order, o.order))
    throw UsageError("--order: unknown value '" + a.order + "' (expected round-robin or back-to-back)");
  if (!a.cameras.empty()) {
    o.cameras.clear();
    for (uint32_t c : parse_uint_list(a.cameras, "--cameras", 0, kCameraCount - 1))
      o.cameras.push_back(int(c));
  }
  if (!a.shard.empty()) {
    const size_t slash = a.shard.find('/');
    if (slash == std::string::npos) throw UsageError("--shard: '" + a.shard + "' is not I/N");
    o.shards = uint32_t(parse_uint(a.shard.substr(slash + 1), "--shard", 1, 100000));
    o.shard = uint32_t(parse_uint(a.shard.substr(0, slash), "--shard", 0, o.shards - 1));
  }
  for (const std::string& c : a.caches)
    if (const size_t eq = c.find('=');
        eq != std::string::npos && std::count(c.begin() + eq, c.end(), ':') > 2)
      throw UsageError("--cache: " + c +
                       " names a policy, but run simulates every level under lru and plru both "
                       "(give NAME=SIZE:WAYS:LINE)");
  try {
    for (const std::string& c : a.caches) o.cache_overrides.push_back(sim::parse_level_spec(c));
  } catch (const sim::SpecError& e) {
    throw UsageError(std::string("--cache: ") + e.what());
  }
  return o;
}

// Per layout and filter, the means over its experiments (scenes, ray models) of the time per sample, the
// simulated misses per filter application (of every load, and the L1's of the voxel loads alone, so that
// the difference is what the layout's lookups cost) and, where the PMU counted, the measured ones beside
// them: L1 demand misses, L1 fills (demand and prefetch) and L2 demand misses, each the mean of the
// experiments that have it ("-" where none has).
void print_summary(const nlohmann::json& results) {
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

ThesisOptions thesis_options(const RunArgs& a, const SuiteOptions& so) {
  ThesisOptions t;
  if (!a.scenes.empty() || !a.volumes.empty()) t.scenes = so.scenes;
  if (!a.layouts.empty()) t.layouts = so.layouts;
  if (!a.filters.empty()) t.filters = so.filters;
  if (!a.rays.empty()) t.rays = so.rays;
  if (!a.cameras.empty()) t.cameras = so.cameras;
  if (!a.image.empty()) t.width = so.width, t.height = so.height;
  if (!a.image.empty() && !a.spacing.empty() && a.study.empty())
    throw UsageError("--spacing: not with --image (each sets the images' size)");
  // --quick: the thesis sweep at 24x24, rays 5 to 9 voxels apart.
  if (a.quick) {
    if (!a.spacing.empty()) throw UsageError("--spacing: not with --quick, whose images are 24x24");
    if (a.image.empty()) t.width = t.height = 24;
  }
  if (!a.spacing.empty()) t.spacing = parse_float(a.spacing, "--spacing", 0.01f, 1000.0f);
  if (!a.caches.empty()) throw UsageError("--cache: not with --sweep thesis, whose caches are its sweep");
  // What only the main job has is refused, not ignored.
  if (!a.repetitions.empty())
    throw UsageError("--repetitions: not with --sweep thesis, whose experiments are simulated, not timed");
  if (!a.order.empty())
    throw UsageError("--order: not with --sweep thesis, whose experiments are simulated, not timed");
  if (a.samples_given) throw UsageError("--samples: not with --sweep thesis, which has no coherence study");
  if (a.no_chases) throw UsageError("--no-chases: not with --sweep thesis, which takes no chases");
  t.shard = so.shard;
  t.shards = so.shards;
  return t;
}

// --image and --shard are refused by run_thesis_study, from the thesis options.
StudyOptions study_options(const RunArgs& a, const ThesisOptions& t) {
  if (a.study != "density") throw UsageError("--study: unknown study '" + a.study + "' (expected density)");
  if (a.quick) throw UsageError("--quick: not with --study, whose image sizes follow from its --spacings");
  StudyOptions st;
  if (!a.spacings.empty()) st.spacings = parse_float_list(a.spacings, "--spacings", 0.01f, 1000.0f);
  if (!a.bend_degrees.empty())
    st.bend_degrees = parse_float_list(a.bend_degrees, "--bend-degrees", 0.001f, 90.0f);
  if (!a.scatter_every.empty()) {
    st.scatter_every.clear();
    for (uint32_t k : parse_uint_list(a.scatter_every, "--scatter-every", 1, 1000000))
      st.scatter_every.push_back(int(k));
  }
  if (!a.spacing.empty()) st.model_spacing = parse_float(a.spacing, "--spacing", 0.01f, 1000.0f);
  // The default parameters of a ray model that --rays leaves out are not studied; asked for, they are
  // refused (run_thesis_study).
  const auto has = [&](RayModel r) { return std::find(t.rays.begin(), t.rays.end(), r) != t.rays.end(); };
  if (a.bend_degrees.empty() && !has(RayModel::bent)) st.bend_degrees.clear();
  if (a.scatter_every.empty() && !has(RayModel::scatter)) st.scatter_every.clear();
  return st;
}

const char* verdict_text(const nlohmann::json& v) {
  if (!v.is_string()) return "n/a";
  const std::string s = v.get<std::string>();
  return s == "holds" ? "yes" : s == "direction_only" ? "direction" : "NO";
}

void print_claims(const nlohmann::json& claims) {
  std::printf("\n%-22s %-9s %s\n", "thesis claim", "holds", "test");
  for (const auto& c : claims)
    std::printf("%-22s %-9s %s\n", c["id"].get<std::string>().c_str(), verdict_text(c["verdict"]),
                c.value("test", c["claim"].get<std::string>()).c_str());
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

int run_thesis_sweep(const RunArgs& a, const SuiteOptions& so, const std::string& path) {
  const ThesisOptions t = thesis_options(a, so);
  const std::optional<StudyOptions> study =
      a.study.empty() ? std::nullopt : std::optional(study_options(a, t));
  if (!study && (!a.spacings.empty() || !a.bend_degrees.empty() || !a.scatter_every.empty()))
    throw UsageError(std::string(!a.spacings.empty()       ? "--spacings"
                                 : !a.bend_degrees.empty() ? "--bend-degrees"
                                                           : "--scatter-every") +
                     ": only with --study density");
  g_interrupted = false;
  auto previous = std::signal(SIGINT, on_interrupt);
  Progress progress(study ? "thesis study" : "thesis sweep");
  ThesisOutcome outcome;
  try {
    const ThesisProgress p{[&](size_t d, size_t n) { progress.update(d, n); }, &g_interrupted};
    outcome = study ? run_thesis_study(t, *study, p) : run_thesis(t, p);
  } catch (const sim::SpecError& e) {
    throw UsageError(std::string("--sweep: ") + e.what());
  }
  progress.finish();
  std::signal(SIGINT, previous);
  nlohmann::json context = report_context();
  context["suite"] = {{"sweep", "thesis"}, {"threads", t.threads}};
  const nlohmann::json doc = {{"schema", kReportSchema},
                              {"context", context},
                              {"partial", outcome.partial},
                              {"results", nlohmann::json::array()},
                              {"thesis", outcome.thesis}};
  write_file_atomically(path, doc.dump(1) + "\n");
  print_claims(outcome.thesis["claims"]);
  if (study) print_study(outcome.thesis["study"]);
  std::printf("\nreport: %s (%zu rows%s)\n", path.c_str(), outcome.thesis["rows"].size(),
              outcome.partial ? ", partial: interrupted" : "");
  return outcome.partial ? 130 : 0;
}

// The cost model with the misses priced at this machine's chased latencies (analysis.hpp).
void print_calibrated(const nlohmann::json& c) {
  if (!c.is_object()) return;
  if (c.contains("reason")) {
    std::printf("calibrated cost model: none (%s)\n", c["reason"].get<std::string>().c_str());
    return;
  }
  // "L1 miss 2.9 ns, L2 miss 15.7 ns" from {level: ns}.
  const auto per_level = [](const nlohmann::json& ns_per_miss, int digits) {
    std::string out;
    for (const auto& [level, ns] : ns_per_miss.items()) {
      char text[64];
      std::snprintf(text, sizeof text, "%s%s miss %.*f ns", out.empty() ? "" : ", ", level.c_str(), digits,
                    ns.get<double>());
      out += text;
    }
    return out;
  };
  const std::string costs = per_level(c["ns_per_miss"], 1);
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
  const auto print_fits = [](const nlohmann::json& fits) {
    for (const auto& f : fits) {
      std::string layouts;
      for (const auto& [l, v] : f["layouts"].items()) {
        char text[96];
        std::snprintf(text, sizeof text, " %s %d ns (%.0f%%)", l.c_str(),
                      int(v["ns_per_sample"].get<double>()), 100 * v["memory_share"].get<double>());
        layouts += text;
      }
      std::printf("  %-10s %d results, R^2 %.2f, per sample:%s\n", f["filter"].get<std::string>().c_str(),
                  f["observations"].get<int>(), f["r2"].get<double>(), layouts.c_str());
      for (const auto& flag : f["flags"])
        std::printf("             flagged: %s\n", flag.get<std::string>().c_str());
    }
  };
  print_fits(c["fits"]);
  if (c.contains("by_volume_size")) {
    const nlohmann::json& b = c["by_volume_size"];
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
      print_fits(b["fits"]);
    }
  }
  if (c.contains("overlapped") && c["overlapped"].contains("fits")) {
    const std::string floor = per_level(c["overlapped"]["ns_per_miss"], 2);
    std::printf(
        "  the same with the misses at the floor of independent chases (%s):\n"
        "  memory share at least that, but for lines the prefetchers bring early\n",
        floor.c_str());
    print_fits(c["overlapped"]["fits"]);
  }
  if (c.contains("bounded") && c["bounded"].contains("fits")) {
    std::printf("  the same with each level's cost fitted too, within [floor, dependent]:\n");
    for (const auto& f : c["bounded"]["fits"]) {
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
}

// The cost model's fits and the set sampling's error, a line each.
void print_analysis(const nlohmann::json& cost, const nlohmann::json& sve) {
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
    print_calibrated(cost.value("calibrated", nlohmann::json()));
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
void print_pause_tests(const nlohmann::json& miss_costs) {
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
  if (lost)
    std::printf(
        "  lost in time: this machine loses cached lines at a rate in time (a cache shared with other\n"
        "  tenants), so one chain's latency at that size is the pace of the chase, not where the data "
        "lives;\n"
        "  the overlapped floors, and the cost model fitted at them, are the steadier reading there\n");
}

void print_passes(const nlohmann::json& suite) {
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
void print_simulated(const nlohmann::json& hierarchies) {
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
  std::printf(
      "  fed every load of the render (voxels, and the lookups made to find and shade them); 'voxels':\n"
      "  the L1 fed the voxel loads alone (the stack and the objects' own fields are not traced)\n");
  for (const auto& n : hierarchies.begin().value()["notes"])
    std::printf("  %s\n", n.get<std::string>().c_str());
}

int run_run(const RunArgs& a) {
  const SuiteOptions so = suite_options(a);  // a bad option is refused before running again
  if (a.fixed_addresses) run_again_with_fixed_addresses();
  if (!a.sweep.empty() && a.sweep != "thesis")
    throw UsageError("--sweep: unknown sweep '" + a.sweep + "' (expected thesis)");
  if (!a.sweep.empty()) return run_thesis_sweep(a, so, a.out.empty() ? default_report_path() : a.out);
  for (const auto& [given, name] : {std::pair{&a.spacing, "--spacing"},
                                    {&a.study, "--study"},
                                    {&a.spacings, "--spacings"},
                                    {&a.bend_degrees, "--bend-degrees"},
                                    {&a.scatter_every, "--scatter-every"}})
    if (!given->empty()) throw UsageError(std::string(name) + ": only with --sweep thesis");
  const uint32_t samples = uint32_t(parse_uint(a.samples, "--samples", 1, 1000000));
  const std::string path = a.out.empty() ? default_report_path() : a.out;
  g_interrupted = false;
  auto previous = std::signal(SIGINT, on_interrupt);
  Progress progress("run");
  size_t steps_done = 0, steps = 0;  // the experiments' steps, shown beside the studies after them
  SuiteProgress sp{[&](size_t d, size_t n) { progress.update(steps_done = d, steps = n); }, &g_interrupted,
                   [&](const std::string& what) { progress.update(steps_done, steps, what); }};
  SuiteOutcome outcome = run_suite(so, sp);
  std::signal(SIGINT, previous);

  nlohmann::json coherence = nlohmann::json::array();
  if (!outcome.partial && so.shard == 0) {  // a whole-run study: shard 0's (see suite.cpp)
    progress.update(steps_done, steps, "(coherence study)");
    CoherenceOptions co;
    co.samples = a.quick && !a.samples_given ? 100 : samples;  // --quick's own 100 unless --samples says
    for (const std::string& scene : so.scenes) {
      co.dims = scene == "brain"                  ? Dims{128, 128, 84}
                : scene == "engine"               ? Dims{128, 128, 64}
                : scene == "vessels"              ? Dims{128, 128, 128}
                : outcome.scene_dims.count(scene) ? outcome.scene_dims.at(scene)
                                                  : load_scene_or_volume(scene).dims;
      for (const auto& r : coherence_study(co)) coherence.push_back(to_json(r, co));
    }
  }
  progress.finish();
  nlohmann::json context = report_context();
  for (auto& [k, v] : outcome.context_additions.items()) context[k] = v;
  const nlohmann::json doc = {{"schema", kReportSchema},
                              {"context", context},
                              {"partial", outcome.partial},
                              {"results", outcome.results},
                              {"speed_vs_error", outcome.speed_vs_error},
                              {"cost_model", outcome.cost_model},
                              {"coherence", coherence}};
  write_file_atomically(path, doc.dump(2) + "\n");
  print_summary(outcome.results);
  print_passes(outcome.context_additions.value("suite", nlohmann::json::object()));
  print_volume_memory(outcome.results);
  print_flags(json_at(outcome.context_additions, {"miss_costs", "flags"}), "",
              "; that volume's times may have moved with it");
  if (const nlohmann::json* costs = json_at(outcome.context_additions, {"miss_costs"})) {
    print_level_flags(*costs);
    print_pause_tests(*costs);
  }
  print_analysis(outcome.cost_model, outcome.speed_vs_error);
  print_simulated(outcome.context_additions.value("simulated_hierarchy", nlohmann::json()));
  if (outcome.results.size() > 0 && outcome.results[0]["measured"].is_null())
    std::printf("\nmeasured: none (%s)\n", outcome.results[0]["measured_reason"].get<std::string>().c_str());
  else if (const nlohmann::json* aslr =
               json_at(outcome.context_additions, {"protocol", "address_randomization"});
           aslr && aslr->is_string() && aslr->get<std::string>().starts_with("on"))
    std::printf(
        "\nmeasured under address randomization (%s): L1 misses can change several times over from one\n"
        "run to the next with where code, tables and volumes happen to sit (--fixed-addresses holds\n"
        "those) and with the host's other tenants: raycurve pool joins repeated runs with their spread\n",
        aslr->get<std::string>().c_str());
  if (so.shard != 0)
    std::printf("\nspeed_vs_error and coherence: left to shard 0/%u (they describe the whole run)\n",
                so.shards);
  std::printf("\nreport: %s (%zu experiments%s)\n", path.c_str(), outcome.results.size(),
              outcome.partial ? ", partial: interrupted" : "");
  return outcome.partial ? 130 : 0;
}

}  // namespace

void add_run(CLI::App& app, Action& action) {
  auto args = std::make_shared<RunArgs>();
  CLI::App* sub = app.add_subcommand("run", "Run the suite and write a JSON report (the main job)");
  sub->footer(
      "Default: scenes brain, engine, vessels x layouts scanline, morton, hilbert, bricked x filters "
      "trilinear,\n"
      "tricubic (central-difference gradients) x rays straight, bent, scatter, over the 17 cameras (24x24 "
      "images,\n"
      "step 1): native time (1 warm-up, 3 repetitions, median/min/max) with counters around it, the\n"
      "repetitions of a scene's experiments taken in turn (--order), and the same rays traced into this\n"
      "machine's cache hierarchy (from hwloc) under lru and plru. The report goes to\n"
      "reports/runs/<host>-<UTC time>.json unless --out says otherwise; Ctrl-C keeps the finished "
      "experiments in\n"
      "a report marked partial. --shard I/N runs every N-th experiment from the I-th, for job arrays;\n"
      "raycurve merge joins their reports. After the experiments: speed_vs_error (set sampling; step and "
      "filter\n"
      "against image error) and a cost model of this machine (ns per sample per layout, ns per L1 and L2 "
      "miss).\n"
      "speed_vs_error and the coherence study describe the whole run: of the shards, only shard 0 runs "
      "them.\n"
      "The report follows reports/schema.json; reports/plot.py draws its figures; raycurve compare A B "
      "compares two.");
  sub->add_option("--out", args->out, "Write the report here instead of reports/runs/");
  sub->add_flag("--quick", args->quick,
                "Engine only, 3 cameras, 16x16 images, straight and bent rays, 1 repetition");
  sub->add_option("--scene", args->scenes, "Scenes, comma-separated: brain, engine, vessels");
  sub->add_option(
      "--volume", args->volumes,
      "A volume file (.den, .raw named name_XxYxZ_type.raw, .nrrd/.nhdr, .nii/.nii.gz) to run as a "
      "scene; repeatable; replaces the default scenes unless --scene is given too");
  sub->add_option("--layout", args->layouts, "Layouts, comma-separated");
  sub->add_option("--filter", args->filters,
                  "Filters, comma-separated: nearest, trilinear, tricubic, catmull-rom");
  sub->add_option("--rays", args->rays, "Ray models, comma-separated: straight, bent, scatter, refract");
  sub->add_option("--cameras", args->cameras, "Cameras, comma-separated 0..16 (default all 17)");
  sub->add_option("--image", args->image, "W,H of each image (default 24,24)");
  sub->add_option("--repetitions", args->repetitions, "Timed repetitions per experiment (default 3)");
  sub->add_option("--order", args->order,
                  "round-robin (default): a scene's experiments timed in turn, one repetition each per "
                  "pass, each repetition after one sequential read of its volume, so that drift slows every "
                  "experiment alike; back-to-back: each experiment's repetitions in a row");
  sub->add_flag("--fixed-addresses", args->fixed_addresses, kFixedAddressesHelp);
  sub->add_flag("--no-chases", args->no_chases,
                "Skip the load-latency chases (what a miss costs here, and whether memory changed during "
                "the run): most of a short run's time; context.miss_costs then gives the reason and the "
                "calibrated cost model has no prices");
  sub->add_option("--cache", args->caches,
                  "Override a level of the discovered hierarchy: L2=512K:8:64 (repeatable)");
  sub->add_option("--shard", args->shard, "I/N: run this slice of the experiments");
  sub->add_option(
      "--sweep", args->sweep,
      "thesis: the thesis's experiments instead (3 volumes x 4 layouts x nearest/trilinear/"
      "tricubic x straight/bent/scatter, LRU 1K..512K x 1/2/4 ways, 16-byte lines, rays 1 voxel "
      "apart; --quick: 24x24 images), simulated in one pass each, with the thesis's claims checked");
  sub->add_option(
      "--spacing", args->spacing,
      "--sweep thesis: rays at most this many voxels apart (default 1); with --study, the spacing "
      "where the ray models' parameters vary (default 2)");
  sub->add_option("--study", args->study,
                  "--sweep thesis: density: the sweep at each of --spacings, then bent rays at each of "
                  "--bend-degrees and random rays at each of --scatter-every, every claim's verdict at each");
  sub->add_option("--spacings", args->spacings, "--study: ray spacings in voxels (default 5,2,1,0.5)");
  sub->add_option("--bend-degrees", args->bend_degrees,
                  "--study: bent rays' turns per step in degrees (default 0.25,0.5,1,2)");
  sub->add_option("--scatter-every", args->scatter_every,
                  "--study: random rays' steps between turns (default 4,8,16,32)");
  sub->add_option("--samples", args->samples,
                  "Sampled voxels of the coherence study (default 400; 100 with --quick); under --shard "
                  "only shard 0 runs that study");
  sub->callback([args, sub, &action] {
    args->samples_given = sub->count("--samples") > 0;
    action = [args] { return run_run(*args); };
  });
}

}  // namespace raycurve::cli
