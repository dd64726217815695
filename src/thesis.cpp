#include "raycurve/thesis.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <map>
#include <memory>
#include <mutex>
#include <thread>

#include "raycurve/curve.hpp"
#include "raycurve/error.hpp"
#include "raycurve/random.hpp"
#include "raycurve/report.hpp"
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

nlohmann::json number_or_null(double x) {
  return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr);
}

}  // namespace

int thesis_image_side(const Dims& d, float spacing) {
  // The orthographic cameras frame the bounding sphere: the image spans the volume's diagonal.
  const double diagonal = std::sqrt(double(d.x) * d.x + double(d.y) * d.y + double(d.z) * d.z);
  return int(std::ceil(diagonal / double(spacing) - 1e-9));
}

ThesisOutcome run_thesis(const ThesisOptions& o, const ThesisProgress& progress) {
  const sim::SweepSpec spec = sim::parse_sweep(o.sweep);
  if (!(o.spacing > 0) || !std::isfinite(o.spacing))
    throw UsageError("thesis sweep: ray spacing " + std::to_string(o.spacing) + " is not a positive number");
  std::vector<int> cameras = o.cameras;
  if (cameras.empty())
    for (int c = 0; c < kCameraCount; ++c) cameras.push_back(c);
  // One job per (scene, filter, rays): a render traced once for every layout (render_fanned).
  std::vector<Job> all, jobs;
  for (size_t s = 0; s < o.scenes.size(); ++s)
    for (Filter f : o.filters)
      for (RayModel r : o.rays) all.push_back({s, f, r});
  for (size_t i = 0; i < all.size(); ++i)
    if (i % o.shards == o.shard) jobs.push_back(all[i]);

  ThesisOutcome out;
  const unsigned threads = o.threads ? o.threads : std::max(1u, std::thread::hardware_concurrency());
  std::mutex progress_mutex;
  size_t done = 0;
  // Each scene's field, its layouts and its image, made here (where a load error is thrown) before any
  // job starts. Its volumes, one per layout, are built by the first of its jobs to start and freed by the
  // last to finish, so that the threads go from one scene's jobs to the next's with no wait between.
  struct Scene {
    ScalarField field;
    std::vector<Layout> layouts;
    int width = 0, height = 0;
    std::once_flag built;
    std::shared_ptr<const Volume<float, ScanlineLayout>> render;  // the volume the render reads
    std::vector<std::shared_ptr<const void>> volumes;             // a Volume<float, L> per layout
    std::vector<LayoutTrace> traces;                              // their bases; sinks set per job
    std::atomic<size_t> left{0};                                  // its jobs not finished
  };
  std::vector<std::unique_ptr<Scene>> scenes(o.scenes.size());
  for (const Job& j : jobs) {
    if (scenes[j.scene]) {
      ++scenes[j.scene]->left;
      continue;
    }
    auto sc = std::make_unique<Scene>();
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
  const auto build = [](Scene& sc) {
    sc.render =
        std::make_shared<const Volume<float, ScanlineLayout>>(sc.field, ScanlineLayout(sc.field.dims));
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
  };
  // (job, layout) -> its rows
  std::vector<std::vector<nlohmann::json>> job_rows(jobs.size());
  std::vector<bool> job_done(jobs.size(), false);
  std::vector<size_t> order(jobs.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  // Scene by scene, the dearest filters first, so that the cheap jobs fill in beside them at the end.
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return jobs[a].scene != jobs[b].scene ? jobs[a].scene < jobs[b].scene
                                          : filter_taps(jobs[a].filter) > filter_taps(jobs[b].filter);
  });

  const auto run_job = [&](size_t i) {
    const Job& j = jobs[i];
    Scene& sc = *scenes[j.scene];
    const std::string& scene = o.scenes[j.scene];
    const TransferFunction tf = TransferFunction::for_scene(scene);
    std::call_once(sc.built, [&] { build(sc); });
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
        r.push_back(
            {{"volume", scene},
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
      job_rows[i].push_back(std::move(r));
    }
    if (--sc.left == 0) {  // every job of the scene is done with its volumes
      sc.traces.clear();
      sc.volumes.clear();
      sc.render.reset();
    }
  };

  std::atomic<size_t> next{0};
  std::atomic<bool> failed{false};
  std::exception_ptr error;
  auto work = [&] {
    for (size_t k; (k = next.fetch_add(1)) < order.size();) {
      if (failed.load() || (progress.interrupted && progress.interrupted->load())) return;
      const size_t i = order[k];
      try {
        run_job(i);
      } catch (...) {
        std::lock_guard<std::mutex> lock(progress_mutex);
        if (!error) error = std::current_exception();
        failed = true;
        return;
      }
      std::lock_guard<std::mutex> lock(progress_mutex);
      job_done[i] = true;
      ++done;
      if (progress.update) progress.update(done, jobs.size());
    }
  };
  std::vector<std::thread> pool;
  for (unsigned t = 1; t < std::min<size_t>(threads, jobs.size()); ++t) pool.emplace_back(work);
  work();
  for (std::thread& t : pool) t.join();
  if (error) std::rethrow_exception(error);
  // The rows in the order of the experiments: scene, layout, filter, rays.
  nlohmann::json rows = nlohmann::json::array();
  out.partial = std::find(job_done.begin(), job_done.end(), false) != job_done.end();
  for (size_t s = 0; s < o.scenes.size(); ++s)
    for (size_t l = 0; l < o.layouts.size(); ++l)
      for (size_t i = 0; i < jobs.size(); ++i)
        if (jobs[i].scene == s && job_done[i])
          for (auto& r : job_rows[i][l]) rows.push_back(std::move(r));
  nlohmann::json images = nlohmann::json::object();
  for (size_t s = 0; s < scenes.size(); ++s)
    if (scenes[s]) images[o.scenes[s]] = {scenes[s]->width, scenes[s]->height};
  const nlohmann::json speed = index_speed();
  out.thesis = {
      {"sweep", o.sweep},
      {"traced_loads", trace_scope_name(TraceScope::voxels)},
      {"traced_loads_note",
       "the thesis's model: the voxel loads alone (16-byte lines of 4 voxels), not the layouts' lookups"},
      {"voxel", "f32"},
      {"gradient", "central"},
      {"ray_spacing", o.width || o.height ? nlohmann::json(nullptr) : nlohmann::json(o.spacing)},
      {"images", images},
      {"step", o.step},
      {"bend_degrees", o.bend_degrees},
      {"scatter_every", o.scatter_every},
      {"cameras", cameras},
      {"shard", std::to_string(o.shard) + "/" + std::to_string(o.shards)},
      {"index_speed", speed},
      {"claims", thesis_claims(rows, speed)},
      {"rows", rows}};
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

nlohmann::json thesis_claims(const nlohmann::json& rows, const nlohmann::json& speed) {
  // (volume, filter, rays, size, ways) -> layout -> misses per filter application
  using Key = std::tuple<std::string, std::string, std::string, uint64_t, uint32_t>;
  std::map<Key, std::map<std::string, double>> cell;
  std::vector<uint64_t> sizes;
  for (const auto& r : rows) {
    // A row of a report read from a file may lack a field or have another type: it is left out.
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
    const Key k{volume, filter, rays, bytes->get<uint64_t>(), uint32_t(ways->get<uint64_t>())};
    cell[k][layout] = misses->get<double>();
    sizes.push_back(std::get<3>(k));
  }
  std::sort(sizes.begin(), sizes.end());
  sizes.erase(std::unique(sizes.begin(), sizes.end()), sizes.end());
  const uint64_t smallest = sizes.empty() ? 0 : sizes.front(), largest = sizes.empty() ? 0 : sizes.back();
  auto has = [](const std::map<std::string, double>& m, std::initializer_list<const char*> names) {
    for (const char* n : names)
      if (!m.count(n)) return false;
    return true;
  };
  nlohmann::json claims = nlohmann::json::array();
  auto add = [&](const char* id, const char* claim, nlohmann::json measured, std::optional<bool> holds,
                 const std::string& missing = "") {
    nlohmann::json c = {{"id", id}, {"claim", claim}, {"measured", measured}};
    c["holds"] = holds ? nlohmann::json(*holds) : nlohmann::json(nullptr);
    if (!holds) c["reason"] = missing.empty() ? "the rows this claim needs were not run" : missing;
    claims.push_back(c);
  };

  // Scanline against the curves (straight rays): the ratio per configuration.
  std::map<uint64_t, std::vector<double>> ratio_by_size;
  std::vector<double> ratios;
  for (const auto& [k, m] : cell) {
    if (std::get<2>(k) != "straight" || !has(m, {"scanline", "morton", "hilbert"})) continue;
    const double curves = 0.5 * (m.at("morton") + m.at("hilbert"));
    if (curves <= 0) continue;
    ratio_by_size[std::get<3>(k)].push_back(m.at("scanline") / curves);
    ratios.push_back(m.at("scanline") / curves);
  }
  nlohmann::json by_size = nlohmann::json::object();
  for (const auto& [s, v] : ratio_by_size) by_size[std::to_string(s)] = median(v);
  const double ratio = median(ratios);
  add("scanline_2_3x", "Scanline has 2-3x the misses of the space-filling curves (straight rays)",
      {{"median_ratio_scanline_to_curves", number_or_null(ratio)},
       {"median_ratio_by_cache_bytes", by_size},
       {"configurations", ratios.size()}},
      ratios.empty() ? std::nullopt : std::optional<bool>(ratio >= 2.0 && ratio <= 3.0));

  std::vector<double> small_ratios;
  for (const auto& [s, v] : ratio_by_size)
    if (s <= 32 * 1024) small_ratios.insert(small_ratios.end(), v.begin(), v.end());
  const double small = median(small_ratios),
               large = ratio_by_size.count(largest) ? median(ratio_by_size[largest]) : std::nan("");
  add("gap_narrows_large",
      "The gap narrows at the largest cache (512K, a typical L2) but a considerable difference remains",
      {{"median_ratio_up_to_32K", number_or_null(small)},
       {"median_ratio_at_largest", number_or_null(large)},
       {"largest_cache_bytes", largest}},
      std::isfinite(small) && std::isfinite(large) && largest > 32 * 1024
          ? std::optional<bool>(large < small && large > 1.2)
          : std::nullopt);

  // Z against Hilbert, by cache size, every ray model.
  auto z_vs_h = [&](auto&& in_range) {
    int z_fewer = 0, n = 0;
    std::vector<double> h_over_z;
    for (const auto& [k, m] : cell) {
      if (!in_range(std::get<3>(k)) || !has(m, {"morton", "hilbert"})) continue;
      ++n;
      z_fewer += m.at("morton") < m.at("hilbert");
      if (m.at("morton") > 0) h_over_z.push_back(m.at("hilbert") / m.at("morton"));
    }
    return std::tuple{z_fewer, n, median(h_over_z)};
  };
  {
    const auto [z_fewer, n, h_over_z] = z_vs_h([](uint64_t s) { return s <= 16 * 1024; });
    add("z_beats_hilbert_small", "The Z curve has fewer misses than Hilbert with small caches (up to 16K)",
        {{"configurations", n},
         {"z_fewer", z_fewer},
         {"fraction_z_fewer", n ? double(z_fewer) / n : 0.0},
         {"median_hilbert_to_z", number_or_null(h_over_z)}},
        n ? std::optional<bool>(2 * z_fewer > n) : std::nullopt);
  }
  {
    const auto [z_fewer, n, h_over_z] = z_vs_h([](uint64_t s) { return s >= 256 * 1024; });
    add("hilbert_pays_large", "Hilbert's better clustering pays only with large caches (256K and 512K)",
        {{"configurations", n},
         {"hilbert_at_most_z", n - z_fewer},
         {"fraction_hilbert_at_most_z", n ? double(n - z_fewer) / n : 0.0},
         {"median_hilbert_to_z", number_or_null(h_over_z)}},
        n ? std::optional<bool>(2 * (n - z_fewer) > n) : std::nullopt);
  }

  // Ray models, for the curves: per (volume, layout, filter, size, ways) compare straight, bent, scatter.
  using RayKey = std::tuple<std::string, std::string, std::string, uint64_t, uint32_t>;
  std::map<RayKey, std::map<std::string, double>> by_rays;
  for (const auto& [k, m] : cell)
    for (const auto& [layout, v] : m)
      if (layout != "scanline")
        by_rays[{std::get<0>(k), layout, std::get<1>(k), std::get<3>(k), std::get<4>(k)}][std::get<2>(k)] = v;
  int bent_fewest = 0, scatter_more = 0, n_rays = 0;
  std::map<std::string, std::vector<double>> per_model;
  for (const auto& [k, m] : by_rays) {
    if (!has(m, {"straight", "bent", "scatter"})) continue;
    ++n_rays;
    bent_fewest += m.at("bent") < m.at("straight") && m.at("bent") < m.at("scatter");
    scatter_more += m.at("scatter") > m.at("straight");
    for (const auto& [model, v] : m) per_model[model].push_back(v);
  }
  nlohmann::json medians = nlohmann::json::object();
  for (const auto& [model, v] : per_model) medians[model] = median(v);
  add("bent_fewest", "Bent rays give the fewest misses of the ray models (curves)",
      {{"configurations", n_rays},
       {"bent_fewest", bent_fewest},
       {"fraction_bent_fewest", n_rays ? double(bent_fewest) / n_rays : 0.0},
       {"median_misses_per_filter_application", medians}},
      n_rays ? std::optional<bool>(2 * bent_fewest > n_rays) : std::nullopt);
  add("random_more_misses", "Random (scattered) rays give more misses than straight rays (curves)",
      {{"configurations", n_rays},
       {"scatter_more", scatter_more},
       {"fraction_scatter_more", n_rays ? double(scatter_more) / n_rays : 0.0}},
      n_rays ? std::optional<bool>(2 * scatter_more > n_rays) : std::nullopt);

  // Random rays: the curves alike; little gain from bigger caches.
  auto spread = [&](const char* rays) {
    std::vector<double> d;
    for (const auto& [k, m] : cell)
      if (std::get<2>(k) == rays && has(m, {"morton", "hilbert"}) && m.at("morton") + m.at("hilbert") > 0)
        d.push_back(std::abs(m.at("morton") - m.at("hilbert")) / (0.5 * (m.at("morton") + m.at("hilbert"))));
    return median(d);
  };
  const double spread_scatter = spread("scatter"), spread_straight = spread("straight");
  add("random_curves_alike", "With random rays Z and Hilbert behave almost the same",
      {{"median_relative_difference_scatter", number_or_null(spread_scatter)},
       {"median_relative_difference_straight", number_or_null(spread_straight)}},
      std::isfinite(spread_scatter) && std::isfinite(spread_straight)
          ? std::optional<bool>(spread_scatter < 0.1 && spread_scatter <= spread_straight)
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
  add("random_little_gain",
      "Random rays gain only modestly from bigger caches: misses at the largest cache over the smallest "
      "stay higher than with straight rays (curves)",
      {{"median_largest_to_smallest_scatter", number_or_null(gain_scatter)},
       {"median_largest_to_smallest_straight", number_or_null(gain_straight)},
       {"smallest_cache_bytes", smallest},
       {"largest_cache_bytes", largest}},
      std::isfinite(gain_scatter) && std::isfinite(gain_straight) && largest > smallest
          ? std::optional<bool>(gain_scatter > gain_straight)
          : std::nullopt);

  // Index computation.
  if (const nlohmann::json* thesis_code = json_number(speed, {"thesis_code", "ratio"})) {
    const double r = thesis_code->get<double>();
    const nlohmann::json* ours = json_number(speed, {"raycurve", "ratio"});
    add("hilbert_index_2_5x", "Hilbert index computation is about 2.5x slower than Z (2x-3x)",
        {{"thesis_code_ratio", r}, {"raycurve_ratio", ours ? *ours : nlohmann::json(nullptr)}},
        std::optional<bool>(r >= 2.0 && r <= 3.0));
  } else {
    add("hilbert_index_2_5x", "Hilbert index computation is about 2.5x slower than Z (2x-3x)", nullptr,
        std::nullopt, "index speed not measured");
  }
  return claims;
}

}  // namespace raycurve
