// raycurve run: the main job. It runs every study that exists on the dims of the default scenes and writes
// one JSON report (by default reports/runs/<host>-<UTC time>.json), printing a summary and the path. Today
// that is the coherence study; the suite grows it with rendering, counters and simulation.
#include <algorithm>
#include <cstdio>
#include <string>

#include "cli.hpp"
#include "raycurve/counters.hpp"
#include "raycurve/error.hpp"
#include "raycurve/report.hpp"
#include "raycurve/topology.hpp"

namespace raycurve::cli {

namespace {

struct RunArgs {
  std::string out, samples = "1000", seed = "1";
  bool quick = false;
};

// The dims of the three default scenes: the UNC MR brain shipped by Debian (128x128x84), the engine
// (128x128x64) and the vessels (128^3) of the thesis.
constexpr Dims kSceneDims[] = {{128, 128, 84}, {128, 128, 64}, {128, 128, 128}};

int run_run(const RunArgs& a) {
  CoherenceOptions base;
  base.samples = uint32_t(parse_uint(a.samples, "--samples", 1, 1000000));
  base.seed = parse_uint(a.seed, "--seed", 0, UINT64_MAX);
  if (a.quick) base.samples = std::min<uint32_t>(base.samples, 200);
  const std::string path = a.out.empty() ? default_report_path() : a.out;

  nlohmann::json results = nlohmann::json::array();
  std::vector<CoherenceRow> all;
  const size_t n = a.quick ? 1 : std::size(kSceneDims);
  Progress progress("run: coherence");
  for (size_t i = 0; i < n; ++i) {
    CoherenceOptions o = base;
    o.dims = kSceneDims[i];
    const auto rows = coherence_study(o, [&](size_t d, size_t m) { progress.update(i * m + d, n * m); });
    for (const auto& r : rows) {
      results.push_back(to_json(r, o));
      all.push_back(r);
    }
  }
  progress.finish();
  nlohmann::json context = report_context();
  // What raycurve probe says of this machine: the caches, the counters (or why there are none), the
  // protocol facts. The studies of today do not measure yet; the suite's experiments will.
  const Topology topo = discover_topology();
  context["caches"] = to_json(topo).at("caches");
  context["topology_flags"] = topo.flags;
  context["counters"] = to_json(counter_support());
  context["protocol"] = to_json(protocol_facts());
  const nlohmann::json doc = {
      {"schema", kReportSchema}, {"context", context}, {"studies", {"coherence"}}, {"results", results}};
  write_file_atomically(path, doc.dump(2) + "\n");
  CoherenceOptions shown = base;
  shown.voxel_bytes = {4};
  // Summary: offset distance and lines at 4-byte voxels (the thesis's float voxels), per dims.
  std::vector<CoherenceRow> summary;
  for (CoherenceRow r : all) {
    r.mean_lines = {r.mean_lines[2]};
    summary.push_back(std::move(r));
  }
  print_coherence_tables(summary, shown);
  std::printf("\nreport: %s (%zu results)\n", path.c_str(), results.size());
  return 0;
}

}  // namespace

void add_run(CLI::App& app, Action& action) {
  auto args = std::make_shared<RunArgs>();
  CLI::App* sub = app.add_subcommand("run", "Run the suite and write a JSON report (the main job)");
  sub->footer(
      "Runs every study on the dims of the default scenes (brain 128x128x84, engine 128x128x64, vessels "
      "128^3)\n"
      "and writes one report: by default reports/runs/<host>-<UTC time>.json, its path printed at the end.\n"
      "Studies today: coherence (see 'raycurve coherence --help'). The report is written atomically.");
  sub->add_option("--out", args->out, "Write the report here instead of reports/runs/");
  sub->add_option("--samples", args->samples, "Sampled voxels per study (default 1000)");
  sub->add_option("--seed", args->seed, "Seed (default 1)");
  sub->add_flag("--quick", args->quick, "One scene's dims and fewer samples: a few seconds");
  sub->callback([args, &action] { action = [args] { return run_run(*args); }; });
}

}  // namespace raycurve::cli
