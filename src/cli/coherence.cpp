// raycurve coherence: the thesis's Figures 2.2/2.3 measure for every layout (see coherence.hpp).
#include <algorithm>
#include <cstdio>
#include <string>

#include "cli.hpp"
#include "raycurve/error.hpp"
#include "raycurve/report.hpp"

namespace raycurve::cli {

struct CoherenceArgs {
  std::string dims = "128,128,128", radii = "1,2,3,4,6,8", voxel_bytes = "1,2,4,16", layouts,
              samples = "1000", seed = "1", brick = "8", line = "64", out;
  bool json = false, brick_given = false;
};

CoherenceOptions coherence_options(const CoherenceArgs& a) {
  CoherenceOptions o;
  o.dims = parse_dims(a.dims, "--dims");
  o.radii = parse_uint_list(a.radii, "--radii", 1, 64);
  o.voxel_bytes = parse_uint_list(a.voxel_bytes, "--voxel-bytes", 1, 4096);
  if (!a.layouts.empty()) o.layouts = parse_layouts(a.layouts, "--layout");
  o.samples = uint32_t(parse_uint(a.samples, "--samples", 1, 1000000));
  o.seed = parse_uint(a.seed, "--seed", 0, UINT64_MAX);
  o.brick = uint32_t(parse_uint(a.brick, "--brick", 1, 1u << kMaxOrder));
  if ((o.brick & (o.brick - 1)) != 0) throw UsageError("--brick: " + a.brick + " is not a power of two");
  if (a.brick_given && std::find(o.layouts.begin(), o.layouts.end(), LayoutKind::bricked) == o.layouts.end())
    throw UsageError("--brick applies to the bricked layout, which --layout " + a.layouts + " leaves out");
  o.line_bytes = uint32_t(parse_uint(a.line, "--line", 1, 4096));
  if ((o.line_bytes & (o.line_bytes - 1)) != 0)
    throw UsageError("--line: " + a.line + " is not a power of two");
  const uint32_t rmax = *std::max_element(o.radii.begin(), o.radii.end());
  if (uint64_t{2} * rmax + 1 > std::min({o.dims.x, o.dims.y, o.dims.z}))
    throw UsageError("--radii: radius " + std::to_string(rmax) + " needs at least " +
                     std::to_string(2 * rmax + 1) + " voxels on every axis of --dims " + a.dims);
  return o;
}

nlohmann::json coherence_results(const std::vector<CoherenceRow>& rows, const CoherenceOptions& o) {
  nlohmann::json results = nlohmann::json::array();
  for (const auto& r : rows) results.push_back(to_json(r, o));
  return results;
}

namespace {

int run_coherence(const CoherenceArgs& a) {
  const CoherenceOptions o = coherence_options(a);
  Progress progress("coherence");
  const auto rows = coherence_study(o, [&](size_t d, size_t n) { progress.update(d, n); });
  progress.finish();
  const nlohmann::json doc = {{"schema", kReportSchema},
                              {"context", report_context()},
                              {"study", "coherence"},
                              {"results", coherence_results(rows, o)}};
  if (!a.out.empty()) write_file_atomically(a.out, doc.dump(2) + "\n");
  if (a.json)
    std::printf("%s\n", doc.dump(2).c_str());
  else
    print_coherence_tables(rows, o);
  return 0;
}

}  // namespace

void add_coherence(CLI::App& app, Action& action) {
  auto args = std::make_shared<CoherenceArgs>();
  CLI::App* sub = app.add_subcommand(
      "coherence",
      "How close in storage each layout keeps spatial neighbours (the thesis's Figures 2.2/2.3)");
  sub->footer(
      "For seeded random voxels and each radius: the mean |offset difference| between the voxel and every\n"
      "voxel within that (Euclidean) distance, and the mean number of distinct cache lines the whole\n"
      "neighbourhood touches for each voxel size. Prints tables; --out writes the JSON report, --json prints "
      "it.");
  sub->add_option("--dims", args->dims, "X,Y,Z of the volume (default 128,128,128)")->type_name("X,Y,Z");
  sub->add_option("--radii", args->radii, "Radii, comma-separated, 1..64 (default 1,2,3,4,6,8)")
      ->type_name("R,...");
  sub->add_option("--voxel-bytes", args->voxel_bytes,
                  "Voxel sizes in bytes for the line counts (default 1,2,4,16)")
      ->type_name("BYTES,...");
  sub->add_option("--layout", args->layouts, "Layouts, comma-separated (default all four)")
      ->type_name("{scanline,morton,hilbert,bricked},...");
  sub->add_option("--samples", args->samples, "Number of sampled voxels (default 1000)")->type_name("N");
  sub->add_option("--seed", args->seed, "Seed of the sampled voxels (default 1)")->type_name("N");
  sub->add_option("--brick", args->brick, "Brick side of the bricked layout (default 8)")->type_name("SIDE");
  sub->add_option("--line", args->line, "Cache line size in bytes (default 64)")->type_name("BYTES");
  sub->add_option("--out", args->out, "Write the JSON report to this file (atomically)")->type_name("FILE");
  sub->add_flag("--json", args->json, "Print the JSON report instead of the tables");
  sub->callback([args, sub, &action] {
    args->brick_given = sub->count("--brick") > 0;
    action = [args] { return run_coherence(*args); };
  });
}

}  // namespace raycurve::cli
