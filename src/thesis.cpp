#include "raycurve/thesis.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>

#include "raycurve/curve.hpp"
#include "raycurve/error.hpp"
#include "raycurve/random.hpp"
#include "raycurve/report.hpp"
#include "raycurve/sim/cache.hpp"
#include "raycurve/sim/sweep.hpp"
#include "raycurve/statistics.hpp"
#include "raycurve/suite.hpp"
#include "raycurve/volume_io.hpp"

namespace raycurve {

namespace {

struct Job {
  size_t scene;  // index into ThesisOptions::scenes
  Filter filter;
  RayModel rays;
};

enum class Verdict { holds, direction_only, does_not_hold };

const char* verdict_name(Verdict v) {
  switch (v) {
    case Verdict::holds:
      return "holds";
    case Verdict::direction_only:
      return "direction_only";
    case Verdict::does_not_hold:
      break;
  }
  return "does_not_hold";
}

nlohmann::json number_or_null(double x) {
  return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr);
}

}  // namespace

int thesis_image_side(const Dims& d, float spacing) {
  // The orthographic cameras frame the bounding sphere: the image spans the volume's diagonal.
  const double diagonal = std::sqrt(double(d.x) * d.x + double(d.y) * d.y + double(d.z) * d.z);
  return int(std::ceil(diagonal / double(spacing) - 1e-9));
}

namespace {

std::vector<int> cameras_of(const ThesisOptions& o) {
  std::vector<int> cameras = o.cameras;
  if (cameras.empty())
    for (int c = 0; c < kCameraCount; ++c) cameras.push_back(c);
  return cameras;
}

// The sweep's rows ({volume, layout, filter, rays, cache_bytes, ways, ...}, in that order) and each
// scene's image size; partial where interrupted.
struct SweepRows {
  nlohmann::json rows, images;
  bool partial = false;
};

// A scene of the sweep: its field, its layouts and its image, made before any job starts (where a load
// error is thrown). Its volumes, one per layout, are built by the first of its jobs to start and freed
// by the last to finish, so that the threads go from one scene's jobs to the next's with no wait
// between.
struct SweepScene {
  ScalarField field;
  std::vector<Layout> layouts;
  int width = 0, height = 0;
  std::once_flag built;
  std::shared_ptr<const Volume<float, ScanlineLayout>> render;  // the volume the render reads
  std::vector<std::shared_ptr<const void>> volumes;             // a Volume<float, L> per layout
  std::vector<LayoutTrace> traces;                              // their bases; sinks set per job
  std::atomic<size_t> left{0};                                  // its jobs not finished
};

// The scenes of `jobs`, indexed as ThesisOptions::scenes (none where no job renders it).
std::vector<std::unique_ptr<SweepScene>> sweep_scenes(const ThesisOptions& o, const std::vector<Job>& jobs) {
  std::vector<std::unique_ptr<SweepScene>> scenes(o.scenes.size());
  for (const Job& j : jobs) {
    if (scenes[j.scene]) {
      ++scenes[j.scene]->left;
      continue;
    }
    auto sc = std::make_unique<SweepScene>();
    sc->field = load_scene_or_volume(o.scenes[j.scene]);
    for (LayoutKind k : o.layouts) sc->layouts.push_back(Layout::make(k, sc->field.dims));
    sc->width = o.width ? o.width : thesis_image_side(sc->field.dims, o.spacing);
    sc->height = o.height ? o.height : thesis_image_side(sc->field.dims, o.spacing);
    if (sc->width > 16384 || sc->height > 16384)
      throw UsageError("thesis sweep: ray spacing " + std::to_string(o.spacing) + " asks for " +
                       std::to_string(sc->width) + "x" + std::to_string(sc->height) + " images of " +
                       o.scenes[j.scene] + " (at most 16384 a side)");
    sc->left = 1;
    scenes[j.scene] = std::move(sc);
  }
  return scenes;
}

// The scene's volumes, one per layout, and the traces of their bases (the scanline volume is the one the
// render reads).
void build_volumes(SweepScene& sc) {
  sc.render = std::make_shared<const Volume<float, ScanlineLayout>>(sc.field, ScanlineLayout(sc.field.dims));
  for (const Layout& layout : sc.layouts) {
    uint64_t base = 0;
    if (layout.kind() == LayoutKind::scanline) {
      base = reinterpret_cast<uint64_t>(sc.render->voxels());
      sc.volumes.push_back(sc.render);
    } else {
      layout.visit([&](const auto& l) {
        using L = std::decay_t<decltype(l)>;
        auto v = std::make_shared<const Volume<float, L>>(sc.field, l);
        base = reinterpret_cast<uint64_t>(v->voxels());
        sc.volumes.push_back(std::move(v));
      });
    }
    sc.traces.push_back({&layout, base, nullptr});
  }
}

// One job: the scene's render traced once for every layout, each layout's trace through its own one-pass
// sweep; the rows of each layout, in the order of o.layouts. The last of the scene's jobs frees its
// volumes.
std::vector<nlohmann::json> run_sweep_job(const ThesisOptions& o, const sim::SweepSpec& spec,
                                          const std::vector<int>& cameras, const Job& j, SweepScene& sc) {
  std::vector<nlohmann::json> rows;  // by layout
  const std::string& scene = o.scenes[j.scene];
  const TransferFunction tf = TransferFunction::for_scene(scene);
  std::call_once(sc.built, [&] { build_volumes(sc); });
  std::vector<std::unique_ptr<sim::LruSweep>> sweeps;
  std::vector<LayoutTrace> traces = sc.traces;
  for (LayoutTrace& t : traces) {
    sweeps.push_back(std::make_unique<sim::LruSweep>(spec));
    t.sink = sweeps.back().get();
  }
  RenderStats stats;
  const Experiment e{scene,
                     LayoutKind::scanline,
                     VoxelFormat::f32,
                     j.filter,
                     GradientMode::central,
                     j.rays,
                     cameras,
                     sc.width,
                     sc.height,
                     o.step};
  for (int c : cameras) {
    RenderOptions ro = render_options(e, c);
    ro.bend_degrees = o.bend_degrees;
    ro.scatter_every = o.scatter_every;
    stats += render_fanned(*sc.render, ro, tf, traces).stats;
  }
  for (size_t l = 0; l < traces.size(); ++l) {
    nlohmann::json r = nlohmann::json::array();
    for (const sim::SweepResult& s : sweeps[l]->results())
      r.push_back({{"volume", scene},
                   {"layout", layout_name(o.layouts[l])},
                   {"filter", filter_name(j.filter)},
                   {"rays", ray_model_name(j.rays)},
                   {"cache_bytes", s.size},
                   {"ways", s.ways},
                   {"line_bytes", s.line},
                   {"accesses", s.accesses},
                   {"misses", s.misses},
                   {"filter_applications", stats.filter_applications},
                   {"misses_per_filter_application",
                    stats.filter_applications ? double(s.misses) / double(stats.filter_applications) : 0.0}});
    rows.push_back(std::move(r));
  }
  if (--sc.left == 0) {  // every job of the scene is done with its volumes
    sc.traces.clear();
    sc.volumes.clear();
    sc.render.reset();
  }
  return rows;
}

// Runs job(i) for each i of `order` on `threads` threads, stopping between jobs once `interrupted` is
// set or a job threw (its exception rethrown here); `done[i]` is set for each job that finished.
void run_jobs(const std::vector<size_t>& order, unsigned threads, const std::function<void(size_t)>& job,
              const ThesisProgress& progress, std::vector<bool>& done) {
  std::mutex progress_mutex;
  size_t finished = 0;
  std::atomic<size_t> next{0};
  std::atomic<bool> failed{false};
  std::exception_ptr error;
  auto work = [&] {
    for (size_t k; (k = next.fetch_add(1)) < order.size();) {
      if (failed.load() || (progress.interrupted && progress.interrupted->load())) return;
      const size_t i = order[k];
      try {
        job(i);
      } catch (...) {
        std::lock_guard<std::mutex> lock(progress_mutex);
        if (!error) error = std::current_exception();
        failed = true;
        return;
      }
      std::lock_guard<std::mutex> lock(progress_mutex);
      done[i] = true;
      ++finished;
      if (progress.update) progress.update(finished, order.size());
    }
  };
  std::vector<std::thread> pool;
  for (unsigned t = 1; t < std::min<size_t>(threads, order.size()); ++t) pool.emplace_back(work);
  work();
  for (std::thread& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

SweepRows sweep_rows(const ThesisOptions& o, const ThesisProgress& progress) {
  const sim::SweepSpec spec = sim::parse_sweep(o.sweep);
  if (!(o.spacing > 0) || !std::isfinite(o.spacing))
    throw UsageError("thesis sweep: ray spacing " + std::to_string(o.spacing) + " is not a positive number");
  const std::vector<int> cameras = cameras_of(o);
  // One job per (scene, filter, rays): a render traced once for every layout (render_fanned).
  std::vector<Job> all, jobs;
  for (size_t s = 0; s < o.scenes.size(); ++s)
    for (Filter f : o.filters)
      for (RayModel r : o.rays) all.push_back({s, f, r});
  for (size_t i = 0; i < all.size(); ++i)
    if (i % o.shards == o.shard) jobs.push_back(all[i]);
  const unsigned threads = o.threads ? o.threads : sim::usable_cpus();
  const std::vector<std::unique_ptr<SweepScene>> scenes = sweep_scenes(o, jobs);
  // Scene by scene, the dearest filters first, so that the cheap jobs fill in beside them at the end.
  std::vector<size_t> order(jobs.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return jobs[a].scene != jobs[b].scene ? jobs[a].scene < jobs[b].scene
                                          : filter_taps(jobs[a].filter) > filter_taps(jobs[b].filter);
  });
  std::vector<std::vector<nlohmann::json>> job_rows(jobs.size());  // (job, layout) -> its rows
  std::vector<bool> job_done(jobs.size(), false);
  run_jobs(
      order, threads,
      [&](size_t i) { job_rows[i] = run_sweep_job(o, spec, cameras, jobs[i], *scenes[jobs[i].scene]); },
      progress, job_done);
  // The rows in the order of the experiments: scene, layout, filter, rays.
  SweepRows out;
  nlohmann::json rows = nlohmann::json::array();
  out.partial = std::find(job_done.begin(), job_done.end(), false) != job_done.end();
  for (size_t s = 0; s < o.scenes.size(); ++s)
    for (size_t l = 0; l < o.layouts.size(); ++l)
      for (size_t i = 0; i < jobs.size(); ++i)
        if (jobs[i].scene == s && job_done[i])
          for (auto& r : job_rows[i][l]) rows.push_back(std::move(r));
  out.rows = std::move(rows);
  out.images = nlohmann::json::object();
  for (size_t s = 0; s < scenes.size(); ++s)
    if (scenes[s]) out.images[o.scenes[s]] = {scenes[s]->width, scenes[s]->height};
  return out;
}

// The report's thesis section around a sweep's rows.
nlohmann::json thesis_section(const ThesisOptions& o, const SweepRows& r, const std::vector<int>& cameras,
                              const nlohmann::json& speed) {
  nlohmann::json layouts = nlohmann::json::array(), filters = nlohmann::json::array(),
                 rays = nlohmann::json::array();
  for (LayoutKind l : o.layouts) layouts.push_back(layout_name(l));
  for (Filter f : o.filters) filters.push_back(filter_name(f));
  for (RayModel m : o.rays) rays.push_back(ray_model_name(m));
  return {{"sweep", o.sweep},
          // The whole sweep's configurations (every shard's), which merge holds shards to.
          {"matrix", {{"scenes", o.scenes}, {"layouts", layouts}, {"filters", filters}, {"rays", rays}}},
          {"traced_loads", trace_scope_name(TraceScope::voxels)},
          {"traced_loads_note",
           "the thesis's model: the voxel loads alone (16-byte lines of 4 voxels), not the layouts' lookups"},
          {"voxel", "f32"},
          {"gradient", "central"},
          {"ray_spacing", o.width || o.height ? nlohmann::json(nullptr) : nlohmann::json(o.spacing)},
          {"images", r.images},
          {"step", o.step},
          {"bend_degrees", o.bend_degrees},
          {"scatter_every", o.scatter_every},
          {"cameras", cameras},
          {"shard", std::to_string(o.shard) + "/" + std::to_string(o.shards)},
          {"index_speed", speed},
          {"claims", thesis_claims(r.rows, speed)},
          {"rows", r.rows}};
}

}  // namespace

ThesisOutcome run_thesis(const ThesisOptions& o, const ThesisProgress& progress) {
  const SweepRows r = sweep_rows(o, progress);
  ThesisOutcome out;
  out.partial = r.partial;
  out.thesis = thesis_section(o, r, cameras_of(o), index_speed());
  return out;
}

namespace {

std::string number_text(double x) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", x);
  return b;
}

size_t job_count(const ThesisOptions& o) {
  const size_t all = o.scenes.size() * o.filters.size() * o.rays.size();
  return all / o.shards + (o.shard < all % o.shards ? 1 : 0);
}

}  // namespace

namespace {

// The study's options checked: a setting refused before any of it runs.
void check_study(const ThesisOptions& base, const StudyOptions& st) {
  if (base.width || base.height)
    throw UsageError("--image: not with --study, whose image sizes follow from its ray spacings");
  if (base.shards != 1)
    throw UsageError(
        "--shard: not with --study (shard one setting instead, e.g. --spacing 0.5 --shard I/N, and merge)");
  if (st.spacings.empty()) throw UsageError("--spacings: the study needs at least one ray spacing");
  const auto has_rays = [&](RayModel r) {
    return std::find(base.rays.begin(), base.rays.end(), r) != base.rays.end();
  };
  // The scenes' diagonals bound the spacings: each must leave at least 2 rays across every scene.
  std::vector<std::pair<std::string, Dims>> dims;
  for (const std::string& scene : base.scenes) dims.emplace_back(scene, load_scene_or_volume(scene).dims);
  for (float s : st.spacings) {
    if (!(s > 0) || !std::isfinite(s))
      throw UsageError("--spacings: " + number_text(s) + " is not a positive number of voxels");
    if (std::count(st.spacings.begin(), st.spacings.end(), s) > 1)
      throw UsageError("--spacings: " + number_text(s) + " is given twice");
    for (const auto& [scene, d] : dims)
      if (thesis_image_side(d, s) < 2)
        throw UsageError("--spacings: " + number_text(s) + " leaves at most one ray across " + scene);
  }
  const bool models = !st.bend_degrees.empty() || !st.scatter_every.empty();
  if (models && std::find(st.spacings.begin(), st.spacings.end(), st.model_spacing) == st.spacings.end())
    throw UsageError("--spacing: " + number_text(st.model_spacing) +
                     ", where the ray models' parameters vary, is not one of the --spacings");
  for (float b : st.bend_degrees)
    if (!(b > 0) || !(b <= 90))
      throw UsageError("--bend-degrees: " + number_text(b) + " is not an angle in (0, 90]");
  for (int k : st.scatter_every)
    if (k < 1 || k > 1000000)
      throw UsageError("--scatter-every: " + std::to_string(k) + " is not in 1..1000000");
  if (!st.bend_degrees.empty() && !has_rays(RayModel::bent))
    throw UsageError("--bend-degrees: the study's rays (--rays) have no bent rays to bend");
  if (!st.scatter_every.empty() && !has_rays(RayModel::scatter))
    throw UsageError("--scatter-every: the study's rays (--rays) have no random rays to turn");
}

// A setting of the study: the sweep it runs, what it varies, and the spacing setting whose other rays it
// is judged with.
struct Setting {
  const char* varies;
  ThesisOptions o;
  std::optional<size_t> rows_from;  // the spacing setting whose other rays it is judged with
};

// The study's points, each a setting's verdicts: a spacing's, or at the model spacing one bend angle's
// or one number of steps' (the base ones that spacing's own setting).
struct Point {
  size_t setting;
  const char* varies;
  double value;
};

// The study's settings and points: each spacing's, then at the model spacing each bend angle's and each
// number of steps' (the base ones that spacing's own setting).
void plan_study(const ThesisOptions& base, const StudyOptions& st, std::vector<Setting>& settings,
                std::vector<Point>& points) {
  for (float s : st.spacings) {
    ThesisOptions o = base;
    o.spacing = s;
    points.push_back({settings.size(), "spacing", s});
    settings.push_back({"spacing", o, std::nullopt});
  }
  const size_t model_base =
      size_t(std::find(st.spacings.begin(), st.spacings.end(), st.model_spacing) - st.spacings.begin());
  for (float b : st.bend_degrees) {
    if (b == base.bend_degrees) {
      points.push_back({model_base, "bend_degrees", b});
      continue;
    }
    ThesisOptions o = base;
    o.spacing = st.model_spacing;
    o.bend_degrees = b;
    o.rays = {RayModel::bent};
    points.push_back({settings.size(), "bend_degrees", b});
    settings.push_back({"bend_degrees", o, model_base});
  }
  for (int k : st.scatter_every) {
    if (k == base.scatter_every) {
      points.push_back({model_base, "scatter_every", double(k)});
      continue;
    }
    ThesisOptions o = base;
    o.spacing = st.model_spacing;
    o.scatter_every = k;
    o.rays = {RayModel::scatter};
    points.push_back({settings.size(), "scatter_every", double(k)});
    settings.push_back({"scatter_every", o, model_base});
  }
}

// Each setting's sweep, in order, until one is interrupted (`partial`): the settings' JSON as the report
// holds them (`ran`) and their rows (`results`).
void run_settings(const std::vector<Setting>& settings, const ThesisProgress& progress,
                  const nlohmann::json& speed, nlohmann::json& ran, std::vector<SweepRows>& results,
                  bool& partial) {
  size_t total = 0, done = 0;
  for (const Setting& s : settings) total += job_count(s.o);

  for (const Setting& s : settings) {
    ThesisProgress p = progress;
    p.update = [&](size_t d, size_t) {
      if (progress.update) progress.update(done + d, total);
    };
    const auto t0 = std::chrono::steady_clock::now();
    SweepRows r = sweep_rows(s.o, p);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    done += job_count(s.o);
    if (r.partial) {
      partial = true;
      break;
    }
    // The rows the claims are judged on: this setting's, and its spacing's of the other ray models.
    nlohmann::json judged = r.rows, rays = nlohmann::json::array();
    for (RayModel m : s.o.rays) rays.push_back(ray_model_name(m));
    if (s.rows_from)
      for (const auto& row : results[*s.rows_from].rows)
        if (std::find(rays.begin(), rays.end(), row["rays"]) == rays.end()) judged.push_back(row);
    nlohmann::json setting = {
        {"varies", s.varies},
        {"spacing", s.o.spacing},
        {"bend_degrees", s.o.bend_degrees},
        {"scatter_every", s.o.scatter_every},
        {"images", r.images},
        {"rays", rays},
        {"rows_from", s.rows_from ? nlohmann::json(*s.rows_from) : nlohmann::json(nullptr)},
        {"seconds", seconds},
        {"claims", thesis_claims(judged, speed)},
        {"rows", r.rows}};
    ran.push_back(std::move(setting));
    results.push_back(std::move(r));
  }
}

// The reference setting: spacing 1 where it ran, else the densest spacing that ran.
std::optional<size_t> reference_setting(const nlohmann::json& ran) {
  std::optional<size_t> ref;
  for (size_t i = 0; i < ran.size(); ++i)
    if (ran[i]["varies"] == "spacing" &&
        (!ref || ran[i]["spacing"] == 1.0 ||
         (ran[*ref]["spacing"] != 1.0 &&
          ran[i]["spacing"].get<double>() < ran[*ref]["spacing"].get<double>())))
      ref = i;
  return ref;
}

// Per claim: its verdict at every setting, and where it holds.
nlohmann::json study_claims(const nlohmann::json& ran, const std::vector<Point>& points,
                            const nlohmann::json& first) {
  nlohmann::json summary = nlohmann::json::array();
  for (size_t c = 0; c < first.size(); ++c) {
    nlohmann::json verdicts = nlohmann::json::array(), holds_at = nlohmann::json::array();
    for (const Point& p : points) {
      if (p.setting >= ran.size()) continue;  // not run: interrupted
      const nlohmann::json& claim = ran[p.setting]["claims"][c];
      nlohmann::json v = {
          {"setting", p.setting}, {"varies", p.varies}, {"value", p.value}, {"verdict", claim["verdict"]}};
      verdicts.push_back(v);
      if (claim["verdict"] == "holds") holds_at.push_back(v);
    }
    nlohmann::json entry = {{"id", first[c]["id"]},     {"claim", first[c]["claim"]},
                            {"test", first[c]["test"]}, {"verdicts", verdicts},
                            {"holds_at", holds_at},     {"holds_at_none", holds_at.empty()}};
    if (holds_at.empty()) {
      std::string tried;
      for (const auto& v : verdicts)
        tried += (tried.empty() ? "" : ", ") + v["varies"].get<std::string>() + " " +
                 number_text(v["value"].get<double>());
      entry["note"] =
          "holds at none of the " + std::to_string(verdicts.size()) + " settings tried (" + tried + ")";
    }
    summary.push_back(std::move(entry));
  }
  return summary;
}

}  // namespace

ThesisOutcome run_thesis_study(const ThesisOptions& base, const StudyOptions& st,
                               const ThesisProgress& progress) {
  check_study(base, st);
  std::vector<Setting> settings;
  std::vector<Point> points;
  plan_study(base, st, settings, points);
  const nlohmann::json speed = index_speed();
  const std::vector<int> cameras = cameras_of(base);
  ThesisOutcome out;
  nlohmann::json ran = nlohmann::json::array();
  std::vector<SweepRows> results;
  run_settings(settings, progress, speed, ran, results, out.partial);
  const std::optional<size_t> ref = reference_setting(ran);
  ThesisOptions ref_o = base;
  SweepRows ref_rows;
  if (ref) {
    ref_o.spacing = ran[*ref]["spacing"].get<float>();
    ref_rows = results[*ref];
  } else {
    ref_rows.rows = nlohmann::json::array();
    ref_rows.images = nlohmann::json::object();
  }
  out.thesis = thesis_section(ref_o, ref_rows, cameras, speed);

  const nlohmann::json summary =
      study_claims(ran, points, ran.empty() ? out.thesis["claims"] : ran[0]["claims"]);
  nlohmann::json spacings = nlohmann::json::array(), bends = nlohmann::json::array(),
                 steps = nlohmann::json::array();
  for (float s : st.spacings) spacings.push_back(s);
  for (float b : st.bend_degrees) bends.push_back(b);
  for (int k : st.scatter_every) steps.push_back(k);
  out.thesis["study"] = {{"kind", "density"},
                         {"spacings", spacings},
                         {"bend_degrees", bends},
                         {"scatter_every", steps},
                         {"model_spacing", st.model_spacing},
                         {"reference_setting", ref ? nlohmann::json(*ref) : nlohmann::json(nullptr)},
                         {"settings", ran},
                         {"claims", summary}};
  return out;
}

nlohmann::json index_speed() {
  constexpr unsigned kOrder = 7;  // 128^3, the thesis's volumes
  constexpr size_t kPoints = 1 << 16;
  std::vector<Coord3> points(kPoints);
  SplitMix64 rng(11);
  for (Coord3& p : points) p = {uint32_t(rng.below(128)), uint32_t(rng.below(128)), uint32_t(rng.below(128))};
  auto time_ns = [&](auto&& encode) {
    std::vector<double> runs;
    uint64_t sink = 0;
    for (int r = 0; r < 7; ++r) {
      const auto t0 = std::chrono::steady_clock::now();
      for (const Coord3& p : points) sink += encode(p);
      runs.push_back(std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count() /
                     double(kPoints));
    }
    volatile uint64_t keep = sink;
    (void)keep;
    return median(runs);
  };
  const double thesis_h = time_ns([](Coord3 p) { return hilbert_reference(p.x, p.y, p.z, kOrder); });
  const double thesis_z = time_ns([](Coord3 p) { return morton_encode_portable(p.x, p.y, p.z); });
  const double fast_h = time_ns([](Coord3 p) { return hilbert_encode(p.x, p.y, p.z, kOrder); });
  const double fast_z = time_ns([](Coord3 p) { return morton_encode(p.x, p.y, p.z); });
  return {{"points", kPoints},
          {"order", kOrder},
          {"thesis_code",
           {{"hilbert", "Figure 2.5, transcribed"},
            {"z", "bit interleave with shifts and masks"},
            {"hilbert_ns", thesis_h},
            {"z_ns", thesis_z},
            {"ratio", thesis_h / thesis_z}}},
          {"raycurve",
           {{"hilbert", "state tables, 3 levels per load"},
            {"z", cpu_has_bmi2() ? "BMI2 pdep" : "bit interleave with shifts and masks"},
            {"hilbert_ns", fast_h},
            {"z_ns", fast_z},
            {"ratio", fast_h / fast_z}}}};
}

namespace {

// The rows' misses per filter application by configuration: (volume, filter, rays, cache bytes, ways)
// -> layout -> misses. A row of a report read from a file may lack a field or have another type: it is
// left out.
struct ClaimCells {
  using Key = std::tuple<std::string, std::string, std::string, uint64_t, uint32_t>;
  std::map<Key, std::map<std::string, double>> cell;
  uint64_t smallest = 0, largest = 0;  // cache sizes
};

ClaimCells claim_cells(const nlohmann::json& rows) {
  ClaimCells c;
  std::vector<uint64_t> sizes;
  for (const auto& r : rows) {
    const auto text = [&](const char* key) {
      const nlohmann::json* v = json_at(r, {key});
      return v && v->is_string() ? v->get<std::string>() : std::string();
    };
    const nlohmann::json *bytes = json_at(r, {"cache_bytes"}), *ways = json_at(r, {"ways"}),
                         *misses = json_number(r, {"misses_per_filter_application"});
    const std::string volume = text("volume"), filter = text("filter"), rays = text("rays"),
                      layout = text("layout");
    if (volume.empty() || filter.empty() || rays.empty() || layout.empty() || !misses || !bytes ||
        !is_count(*bytes) || !ways || !is_count(*ways) || ways->get<uint64_t>() > UINT32_MAX)
      continue;
    const ClaimCells::Key k{volume, filter, rays, bytes->get<uint64_t>(), uint32_t(ways->get<uint64_t>())};
    c.cell[k][layout] = misses->get<double>();
    sizes.push_back(std::get<3>(k));
  }
  if (!sizes.empty()) {
    c.smallest = *std::min_element(sizes.begin(), sizes.end());
    c.largest = *std::max_element(sizes.begin(), sizes.end());
  }
  return c;
}

bool has_all(const std::map<std::string, double>& m, std::initializer_list<const char*> names) {
  for (const char* n : names)
    if (!m.count(n)) return false;
  return true;
}

double median_at(const std::map<std::string, std::vector<double>>& m, const char* k) {
  const auto it = m.find(k);
  return it == m.end() ? std::nan("") : median(it->second);
}

// The claims as they are judged, in order. Each claim states its test. A verdict is "holds",
// "direction_only" (the effect is there but outside the stated band) or "does_not_hold"; null where the
// rows it needs were not run. `holds` is true for "holds" alone.
struct Claims {
  nlohmann::json list = nlohmann::json::array();

  size_t add(const char* id, const char* claim, const char* test, nlohmann::json measured,
             std::optional<Verdict> verdict, const std::string& missing = "") {
    nlohmann::json c = {{"id", id}, {"claim", claim}, {"test", test}, {"measured", measured}};
    c["verdict"] = verdict ? nlohmann::json(verdict_name(*verdict)) : nlohmann::json(nullptr);
    c["holds"] = verdict ? nlohmann::json(*verdict == Verdict::holds) : nlohmann::json(nullptr);
    if (!verdict) c["reason"] = missing.empty() ? "the rows this claim needs were not run" : missing;
    list.push_back(c);
    return list.size() - 1;
  }
  static Verdict banded(double x, double lo, double hi, double direction) {
    return x >= lo && x <= hi ? Verdict::holds
           : x > direction    ? Verdict::direction_only
                              : Verdict::does_not_hold;
  }
  // A claim decided per configuration, where a pooled median is given beside the count: both verdicts,
  // and which decides.
  void paired(size_t at, bool by_count, std::optional<bool> by_median) {
    nlohmann::json& c = list[at];
    c["by_count"] = by_count ? "holds" : "does_not_hold";
    c["by_median"] =
        by_median ? nlohmann::json(*by_median ? "holds" : "does_not_hold") : nlohmann::json(nullptr);
    c["decided_by"] = "count";
    c["decided_by_why"] =
        "the count compares the two sides configuration by configuration (the same volume, layout, filter "
        "and cache); the medians pool each side over every configuration, where cache size alone spreads "
        "the misses over orders of magnitude";
    c["count_and_median_agree"] =
        by_median ? nlohmann::json(*by_median == by_count) : nlohmann::json(nullptr);
  }
};

// Scanline against the curves: 2-3x the misses, a gap that narrows at the largest cache.
void scanline_claims(const ClaimCells& cells, Claims& out) {
  const auto& cell = cells.cell;
  const uint64_t largest = cells.largest;
  // The ratio per configuration (straight rays).
  std::map<uint64_t, std::vector<double>> ratio_by_size;
  std::vector<double> ratios;
  size_t scanline_more = 0;
  for (const auto& [k, m] : cell) {
    if (std::get<2>(k) != "straight" || !has_all(m, {"scanline", "morton", "hilbert"})) continue;
    const double curves = 0.5 * (m.at("morton") + m.at("hilbert"));
    if (curves <= 0) continue;
    ratio_by_size[std::get<3>(k)].push_back(m.at("scanline") / curves);
    ratios.push_back(m.at("scanline") / curves);
    scanline_more += m.at("scanline") > curves;
  }
  nlohmann::json by_size = nlohmann::json::object();
  for (const auto& [s, v] : ratio_by_size) by_size[std::to_string(s)] = median(v);
  const double ratio = median(ratios);
  out.add(
      "scanline_2_3x", "Scanline has 2-3x the misses of the space-filling curves (straight rays)",
      "the median over configurations of scanline's misses over the mean of Z's and Hilbert's is in [2, 3] "
      "(above 1: in direction only)",
      {{"median_ratio_scanline_to_curves", number_or_null(ratio)},
       {"median_ratio_by_cache_bytes", by_size},
       {"configurations", ratios.size()},
       {"configurations_scanline_more", scanline_more}},
      ratios.empty() ? std::nullopt : std::optional<Verdict>(Claims::banded(ratio, 2.0, 3.0, 1.0)));

  std::vector<double> small_ratios;
  for (const auto& [s, v] : ratio_by_size)
    if (s <= 32 * 1024) small_ratios.insert(small_ratios.end(), v.begin(), v.end());
  const double small = median(small_ratios),
               large = ratio_by_size.count(largest) ? median(ratio_by_size[largest]) : std::nan("");
  out.add("gap_narrows_large",
          "The gap narrows at the largest cache (512K, a typical L2) but a considerable difference remains",
          "the median scanline-to-curves ratio at the largest cache is below the median up to 32K and above "
          "1.2 (narrower and above 1 but not above 1.2: in direction only)",
          {{"median_ratio_up_to_32K", number_or_null(small)},
           {"median_ratio_at_largest", number_or_null(large)},
           {"largest_cache_bytes", largest}},
          std::isfinite(small) && std::isfinite(large) && largest > 32 * 1024
              ? std::optional<Verdict>(large >= small ? Verdict::does_not_hold
                                                      : Claims::banded(large, 1.2, INFINITY, 1.0))
              : std::nullopt);
}

// Z against Hilbert, by cache size, every ray model.
void curve_claims(const ClaimCells& cells, Claims& out) {
  const auto& cell = cells.cell;
  auto z_vs_h = [&](auto&& in_range) {
    int z_fewer = 0, n = 0;
    std::vector<double> h_over_z, z_all, h_all;
    for (const auto& [k, m] : cell) {
      if (!in_range(std::get<3>(k)) || !has_all(m, {"morton", "hilbert"})) continue;
      ++n;
      z_fewer += m.at("morton") < m.at("hilbert");
      z_all.push_back(m.at("morton"));
      h_all.push_back(m.at("hilbert"));
      if (m.at("morton") > 0) h_over_z.push_back(m.at("hilbert") / m.at("morton"));
    }
    return std::tuple{z_fewer, n, median(h_over_z), median(z_all), median(h_all)};
  };
  {
    const auto [z_fewer, n, h_over_z, z_med, h_med] = z_vs_h([](uint64_t s) { return s <= 16 * 1024; });
    const size_t at = out.add(
        "z_beats_hilbert_small", "The Z curve has fewer misses than Hilbert with small caches (up to 16K)",
        "Z has fewer misses than Hilbert in more than half of the configurations up to 16K",
        {{"configurations", n},
         {"z_fewer", z_fewer},
         {"fraction_z_fewer", n ? double(z_fewer) / n : 0.0},
         {"median_hilbert_to_z", number_or_null(h_over_z)},
         {"median_misses_z", number_or_null(z_med)},
         {"median_misses_hilbert", number_or_null(h_med)}},
        n ? std::optional<Verdict>(2 * z_fewer > n ? Verdict::holds : Verdict::does_not_hold) : std::nullopt);
    if (n) out.paired(at, 2 * z_fewer > n, std::optional<bool>(z_med < h_med));
  }
  {
    const auto [z_fewer, n, h_over_z, z_med, h_med] = z_vs_h([](uint64_t s) { return s >= 256 * 1024; });
    const size_t at = out.add(
        "hilbert_pays_large", "Hilbert's better clustering pays only with large caches (256K and 512K)",
        "Hilbert has at most Z's misses in more than half of the configurations at 256K and above",
        {{"configurations", n},
         {"hilbert_at_most_z", n - z_fewer},
         {"fraction_hilbert_at_most_z", n ? double(n - z_fewer) / n : 0.0},
         {"median_hilbert_to_z", number_or_null(h_over_z)},
         {"median_misses_z", number_or_null(z_med)},
         {"median_misses_hilbert", number_or_null(h_med)}},
        n ? std::optional<Verdict>(2 * (n - z_fewer) > n ? Verdict::holds : Verdict::does_not_hold)
          : std::nullopt);
    if (n) out.paired(at, 2 * (n - z_fewer) > n, std::optional<bool>(h_med <= z_med));
  }
}

// The curves' misses per configuration (volume, layout, filter, cache bytes, ways) by ray model.
using RayKey = std::tuple<std::string, std::string, std::string, uint64_t, uint32_t>;
using ByRays = std::map<RayKey, std::map<std::string, double>>;

ByRays by_ray_model(const ClaimCells& cells) {
  ByRays by_rays;
  for (const auto& [k, m] : cells.cell)
    for (const auto& [layout, v] : m)
      if (layout != "scanline")
        by_rays[{std::get<0>(k), layout, std::get<1>(k), std::get<3>(k), std::get<4>(k)}][std::get<2>(k)] = v;
  return by_rays;
}

// The ray models, for the curves: bent rays give the fewest misses, random rays more than straight ones.
void ray_model_claims(const ByRays& by_rays, Claims& out) {
  int bent_fewest = 0, scatter_more = 0, n_rays = 0;
  std::map<std::string, std::vector<double>> per_model;
  for (const auto& [k, m] : by_rays) {
    if (!has_all(m, {"straight", "bent", "scatter"})) continue;
    ++n_rays;
    bent_fewest += m.at("bent") < m.at("straight") && m.at("bent") < m.at("scatter");
    scatter_more += m.at("scatter") > m.at("straight");
    for (const auto& [model, v] : m) per_model[model].push_back(v);
  }
  nlohmann::json medians = nlohmann::json::object();
  for (const auto& [model, v] : per_model) medians[model] = median(v);
  const double med_straight = median_at(per_model, "straight"), med_bent = median_at(per_model, "bent"),
               med_scatter = median_at(per_model, "scatter");
  {
    const size_t at = out.add(
        "bent_fewest", "Bent rays give the fewest misses of the ray models (curves)",
        "bent rays have fewer misses than both straight and random rays in more than half of the "
        "configurations (Z and Hilbert)",
        {{"configurations", n_rays},
         {"bent_fewest", bent_fewest},
         {"fraction_bent_fewest", n_rays ? double(bent_fewest) / n_rays : 0.0},
         {"median_misses_per_filter_application", medians}},
        n_rays ? std::optional<Verdict>(2 * bent_fewest > n_rays ? Verdict::holds : Verdict::does_not_hold)
               : std::nullopt);
    if (n_rays)
      out.paired(at, 2 * bent_fewest > n_rays,
                 std::optional<bool>(med_bent < med_straight && med_bent < med_scatter));
  }
  {
    const size_t at = out.add(
        "random_more_misses", "Random (scattered) rays give more misses than straight rays (curves)",
        "random rays have more misses than straight rays in more than half of the configurations (Z and "
        "Hilbert)",
        {{"configurations", n_rays},
         {"scatter_more", scatter_more},
         {"fraction_scatter_more", n_rays ? double(scatter_more) / n_rays : 0.0},
         {"median_scatter_to_straight",
          number_or_null(med_straight > 0 ? med_scatter / med_straight : std::nan(""))}},
        n_rays ? std::optional<Verdict>(2 * scatter_more > n_rays ? Verdict::holds : Verdict::does_not_hold)
               : std::nullopt);
    if (n_rays) out.paired(at, 2 * scatter_more > n_rays, std::optional<bool>(med_scatter > med_straight));
  }
}

// Random rays: the curves alike, and little gain from bigger caches.
void random_ray_claims(const ClaimCells& cells, const ByRays& by_rays, Claims& out) {
  const auto& cell = cells.cell;
  const uint64_t smallest = cells.smallest, largest = cells.largest;
  auto spread = [&](const char* rays) {
    std::vector<double> d;
    for (const auto& [k, m] : cell)
      if (std::get<2>(k) == rays && has_all(m, {"morton", "hilbert"}) && m.at("morton") + m.at("hilbert") > 0)
        d.push_back(std::abs(m.at("morton") - m.at("hilbert")) / (0.5 * (m.at("morton") + m.at("hilbert"))));
    return median(d);
  };
  const double spread_scatter = spread("scatter"), spread_straight = spread("straight");
  out.add("random_curves_alike", "With random rays Z and Hilbert behave almost the same",
          "the median relative difference of Z and Hilbert under random rays is below 0.1 and no more than "
          "under straight rays (one of the two: in direction only)",
          {{"median_relative_difference_scatter", number_or_null(spread_scatter)},
           {"median_relative_difference_straight", number_or_null(spread_straight)}},
          std::isfinite(spread_scatter) && std::isfinite(spread_straight)
              ? std::optional<Verdict>(
                    (spread_scatter < 0.1) + (spread_scatter <= spread_straight) == 2 ? Verdict::holds
                    : (spread_scatter < 0.1) || (spread_scatter <= spread_straight) ? Verdict::direction_only
                                                                                    : Verdict::does_not_hold)
              : std::nullopt);
  auto gain = [&](const char* rays) {
    std::vector<double> g;
    for (const auto& [k, m] : by_rays) {
      if (std::get<3>(k) != smallest || !m.count(rays) || m.at(rays) <= 0) continue;
      const auto big =
          by_rays.find({std::get<0>(k), std::get<1>(k), std::get<2>(k), largest, std::get<4>(k)});
      if (big != by_rays.end() && big->second.count(rays)) g.push_back(big->second.at(rays) / m.at(rays));
    }
    return median(g);
  };
  const double gain_scatter = gain("scatter"), gain_straight = gain("straight");
  out.add("random_little_gain",
          "Random rays gain only modestly from bigger caches: misses at the largest cache over the smallest "
          "stay higher than with straight rays (curves)",
          "the median of misses at the largest cache over the smallest is higher under random rays than "
          "under straight rays (Z and Hilbert)",
          {{"median_largest_to_smallest_scatter", number_or_null(gain_scatter)},
           {"median_largest_to_smallest_straight", number_or_null(gain_straight)},
           {"smallest_cache_bytes", smallest},
           {"largest_cache_bytes", largest}},
          std::isfinite(gain_scatter) && std::isfinite(gain_straight) && largest > smallest
              ? std::optional<Verdict>(gain_scatter > gain_straight ? Verdict::holds : Verdict::does_not_hold)
              : std::nullopt);
}

void ray_claims(const ClaimCells& cells, Claims& out) {
  const ByRays by_rays = by_ray_model(cells);
  ray_model_claims(by_rays, out);
  random_ray_claims(cells, by_rays, out);
}

// Index computation: the thesis's Hilbert code against a Z code.
void index_claim(const nlohmann::json& speed, Claims& out) {
  const char* index_test =
      "the thesis's Hilbert code (its Figure 2.5) takes 2-3x the time of a bit-interleaving Z code per "
      "index (above 1: in direction only)";
  if (const nlohmann::json* thesis_code = json_number(speed, {"thesis_code", "ratio"})) {
    const double r = thesis_code->get<double>();
    const nlohmann::json* ours = json_number(speed, {"raycurve", "ratio"});
    out.add("hilbert_index_2_5x", "Hilbert index computation is about 2.5x slower than Z (2x-3x)", index_test,
            {{"thesis_code_ratio", r}, {"raycurve_ratio", ours ? *ours : nlohmann::json(nullptr)}},
            std::optional<Verdict>(Claims::banded(r, 2.0, 3.0, 1.0)));
  } else {
    out.add("hilbert_index_2_5x", "Hilbert index computation is about 2.5x slower than Z (2x-3x)", index_test,
            nullptr, std::nullopt, "index speed not measured");
  }
}

}  // namespace

nlohmann::json thesis_claims(const nlohmann::json& rows, const nlohmann::json& speed) {
  const ClaimCells cells = claim_cells(rows);
  Claims claims;
  scanline_claims(cells, claims);
  curve_claims(cells, claims);
  ray_claims(cells, claims);
  index_claim(speed, claims);
  return claims.list;
}
}  // namespace raycurve
