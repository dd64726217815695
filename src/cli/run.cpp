// raycurve run: the main job. Experiments (scene x layout x filter x ray model over the 17 cameras) are
// timed natively with counters and replayed through the simulator of this machine's caches under lru and
// plru; the coherence study of the layouts comes along. One JSON report (by default
// reports/runs/<host>-<UTC time>.json, written atomically; on SIGINT, SIGTERM or SIGHUP the finished
// experiments are kept in a report marked partial), a summary table, and the report's path.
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
#include "raycurve/text.hpp"
#include "raycurve/thesis.hpp"
#include "raycurve/volume_io.hpp"

namespace raycurve::cli {

namespace {

struct RunArgs {
  std::string out, scenes, layouts, filters, rays, image, repetitions, order, cameras, shard, samples = "400",
                                                                                              sweep;
  std::string spacing, study, spacings, bend_degrees, scatter_every;  // --sweep thesis's own
  std::string progress_every_text;
  std::vector<std::string> caches, volumes;
  bool quick = false, samples_given = false, fixed_addresses = false, no_chases = false, verbose = false,
       quiet = false;
  double progress_every = Progress::kLogSeconds;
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
    const auto shard = parse_shard(a.shard);
    if (!shard) throw UsageError("--shard: '" + a.shard + "' is not I/N (whole numbers, 0 <= I < N)");
    if (shard->count > 100000)
      throw UsageError("--shard: " + a.shard + " is of too many shards (N <= 100000)");
    o.shard = uint32_t(shard->index);
    o.shards = uint32_t(shard->count);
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

int run_thesis_sweep(const RunArgs& a, const SuiteOptions& so, const std::string& path) {
  const ThesisOptions t = thesis_options(a, so);
  const std::optional<StudyOptions> study =
      a.study.empty() ? std::nullopt : std::optional(study_options(a, t));
  if (!study && (!a.spacings.empty() || !a.bend_degrees.empty() || !a.scatter_every.empty()))
    throw UsageError(std::string(!a.spacings.empty()       ? "--spacings"
                                 : !a.bend_degrees.empty() ? "--bend-degrees"
                                                           : "--scatter-every") +
                     ": only with --study density");
  { AtomicFile probe(path); }  // a report that cannot be written is found now, not after the sweep
  StopSignals stop;
  Progress progress(study ? "thesis study" : "thesis sweep", a.progress_every, a.quiet);
  ThesisOutcome outcome;
  try {
    const ThesisProgress p{[&](size_t d, size_t n) { progress.update(d, n); }, stop.requested()};
    outcome = study ? run_thesis_study(t, *study, p) : run_thesis(t, p);
  } catch (const sim::SpecError& e) {
    throw UsageError(std::string("--sweep: ") + e.what());
  }
  progress.finish();
  outcome.partial = outcome.partial || stop.signal() != 0;
  nlohmann::json context = report_context();
  context["suite"] = {{"sweep", "thesis"}, {"threads", t.threads}};
  const nlohmann::json doc = {{"schema", kReportSchema},
                              {"context", context},
                              {"partial", outcome.partial},
                              {"results", nlohmann::json::array()},
                              {"thesis", outcome.thesis}};
  write_file_atomically(path, doc.dump(1) + "\n");
  print_report_summary(doc, path, a.verbose);
  return stop.exit_status(0);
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
  { AtomicFile probe(path); }  // a report that cannot be written is found now, not after the run
  StopSignals stop;
  Progress progress("run", a.progress_every, a.quiet);
  size_t steps_done = 0, steps = 0;  // the experiments' steps, shown beside the studies after them
  SuiteProgress sp{[&](size_t d, size_t n) { progress.update(steps_done = d, steps = n); }, stop.requested(),
                   [&](const std::string& what) { progress.update(steps_done, steps, what); }};
  SuiteOutcome outcome = run_suite(so, sp);

  nlohmann::json coherence = nlohmann::json::array();
  if (!outcome.partial && stop.signal() == 0 &&
      so.shard == 0) {  // a whole-run study: shard 0's (see suite.cpp)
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
  // Stopped by a signal after the experiments: the studies after them may be missing.
  outcome.partial = outcome.partial || stop.signal() != 0;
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
  print_report_summary(doc, path, a.verbose);
  return stop.exit_status(0);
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
      "reports/runs/<host>-<UTC time>.json unless --out says otherwise; Ctrl-C, SIGTERM or SIGHUP keeps "
      "the finished experiments in\n"
      "a report marked partial (exit status 128 + the signal; a second signal stops at once, the report "
      "left as it was). --shard I/N runs every N-th experiment from the I-th, for job arrays;\n"
      "raycurve merge joins their reports. After the experiments: speed_vs_error (set sampling; step and "
      "filter\n"
      "against image error) and a cost model of this machine (ns per sample per layout, ns per L1 and L2 "
      "miss).\n"
      "speed_vs_error and the coherence study describe the whole run: of the shards, only shard 0 runs "
      "them.\n"
      "The report follows reports/schema.json; reports/plot.py draws its figures; raycurve compare A B "
      "compares two.");
  sub->add_option("--out", args->out, "Write the report here instead of reports/runs/")->type_name("FILE");
  sub->add_flag("--quiet", args->quiet,
                "No progress on stderr (by default a line redrawn on a terminal, and off one a line at most "
                "every --progress-every seconds, for batch logs)");
  sub->add_option("--progress-every", args->progress_every_text,
                  "Off a terminal, a progress line at most every S seconds, and at each stage (default 10; "
                  "0: every step)")
      ->type_name("SECONDS");
  sub->add_flag("--verbose", args->verbose, kVerboseHelp);
  sub->add_flag("--quick", args->quick,
                "Engine only, 3 cameras, 16x16 images, straight and bent rays, 1 repetition");
  sub->add_option("--scene", args->scenes, "Scenes (default brain,engine,vessels; --quick: engine)")
      ->type_name("{brain,engine,vessels},...");
  sub->add_option(
         "--volume", args->volumes,
         "A volume file (.den, .raw named name_XxYxZ_type.raw, .nrrd/.nhdr, .nii/.nii.gz) to run as a "
         "scene; repeatable; replaces the default scenes unless --scene is given too")
      ->type_name("FILE");
  sub->add_option("--layout", args->layouts, "Layouts (default all four)")
      ->type_name("{scanline,morton,hilbert,bricked},...");
  sub->add_option("--filter", args->filters,
                  "Filters (default trilinear,tricubic; --sweep thesis: nearest,trilinear,tricubic)")
      ->type_name("{nearest,trilinear,tricubic,catmull-rom},...");
  sub->add_option("--rays", args->rays, "Ray models (default straight,bent,scatter; --quick: straight,bent)")
      ->type_name("{straight,bent,scatter,refract},...");
  sub->add_option("--cameras", args->cameras, "Cameras, comma-separated 0..16 (default all 17)")
      ->type_name("0..16,...");
  sub->add_option("--image", args->image, "W,H of each image (default 24,24)")->type_name("W,H");
  sub->add_option("--repetitions", args->repetitions, "Timed repetitions per experiment (default 3)")
      ->type_name("N");
  sub->add_option("--order", args->order,
                  "round-robin (default): a scene's experiments timed in turn, one repetition each per "
                  "pass, each repetition after one sequential read of its volume, so that drift slows every "
                  "experiment alike; back-to-back: each experiment's repetitions in a row")
      ->type_name("{round-robin,back-to-back}");
  sub->add_flag("--fixed-addresses", args->fixed_addresses, kFixedAddressesHelp);
  sub->add_flag("--no-chases", args->no_chases,
                "Skip the load-latency chases (what a miss costs here, and whether memory changed during "
                "the run): most of a short run's time; context.miss_costs then gives the reason and the "
                "calibrated cost model has no prices");
  sub->add_option("--cache", args->caches,
                  "Override a level of the discovered hierarchy: L2=512K:8:64 (repeatable)")
      ->type_name("NAME=SIZE:WAYS:LINE");
  sub->add_option("--shard", args->shard, "I/N: run this slice of the experiments")->type_name("I/N");
  sub->add_option(
         "--sweep", args->sweep,
         "thesis: the thesis's experiments instead (3 volumes x 4 layouts x nearest/trilinear/"
         "tricubic x straight/bent/scatter, LRU 1K..512K x 1/2/4 ways, 16-byte lines, rays 1 voxel "
         "apart; --quick: 24x24 images), simulated in one pass each, with the thesis's claims checked")
      ->type_name("{thesis}");
  sub->add_option(
         "--spacing", args->spacing,
         "--sweep thesis: rays at most this many voxels apart (default 1); with --study, the spacing "
         "where the ray models' parameters vary (default 2)")
      ->type_name("VOXELS");
  sub->add_option("--study", args->study,
                  "--sweep thesis: density: the sweep at each of --spacings, then bent rays at each of "
                  "--bend-degrees and random rays at each of --scatter-every, every claim's verdict at each")
      ->type_name("{density}");
  sub->add_option("--spacings", args->spacings, "--study: ray spacings in voxels (default 5,2,1,0.5)")
      ->type_name("VOXELS,...");
  sub->add_option("--bend-degrees", args->bend_degrees,
                  "--study: bent rays' turns per step in degrees (default 0.25,0.5,1,2)")
      ->type_name("DEGREES,...");
  sub->add_option("--scatter-every", args->scatter_every,
                  "--study: random rays' steps between turns (default 4,8,16,32)")
      ->type_name("STEPS,...");
  sub->add_option("--samples", args->samples,
                  "Sampled voxels of the coherence study (default 400; 100 with --quick); under --shard "
                  "only shard 0 runs that study")
      ->type_name("N");
  sub->callback([args, sub, &action] {
    args->samples_given = sub->count("--samples") > 0;
    if (!args->progress_every_text.empty())
      args->progress_every = parse_float(args->progress_every_text, "--progress-every", 0, 86400);
    action = [args] { return run_run(*args); };
  });
}

}  // namespace raycurve::cli
