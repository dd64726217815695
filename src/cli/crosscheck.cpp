// raycurve crosscheck: experiments' native renders under valgrind's cachegrind beside the same renders
// traced into the simulator with cachegrind's two levels (crosscheck.hpp says what is compared and how);
// and crosscheck-render, the child it runs under valgrind (hidden: it only makes sense there).
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>
#include <thread>

#include "cli.hpp"
#include "raycurve/crosscheck.hpp"
#include "raycurve/error.hpp"
#include "raycurve/report.hpp"
#include "raycurve/sim/error.hpp"
#include "raycurve/topology.hpp"

extern char** environ;

namespace raycurve::cli {

namespace {

struct CrosscheckArgs {
  std::string scenes = "engine", layouts = "scanline,morton,hilbert,bricked", filters = "trilinear",
              gradients = "central", rays = "straight", camera = "5", image = "64,64", step = "1", l1, ll,
              jobs, out;
};

struct ChildArgs {
  std::string scene, layout, filter, gradient, rays, camera, image, step, flush, placement;
};

// The executable named `name` on PATH, or "" where there is none.
std::string find_on_path(const std::string& name) {
  const char* path = std::getenv("PATH");
  if (!path) return "";
  std::stringstream dirs(path);
  for (std::string dir; std::getline(dirs, dir, ':');) {
    const std::string candidate = (dir.empty() ? "." : dir) + "/" + name;
    if (::access(candidate.c_str(), X_OK) == 0 && !std::filesystem::is_directory(candidate)) return candidate;
  }
  return "";
}

// Runs argv with stdout and stderr into `output`; the exit status, or 128 + the signal that ended it.
int run_child(const std::vector<std::string>& argv, const std::string& output) {
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, output.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = 0;
  const int err = posix_spawn(&pid, args[0], &actions, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (err != 0) throw InputError("cannot start " + argv[0] + ": " + std::strerror(err));
  int status = 0;
  while (waitpid(pid, &status, 0) < 0)
    if (errno != EINTR) throw InputError("waiting for " + argv[0] + ": " + std::strerror(errno));
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 1;
}

std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

struct Setup {
  std::string valgrind, self, dir;
  sim::LevelSpec l1, ll, i1;
  uint64_t flush = 0;
};

// A sample spacing in voxels, 0.001 .. 64.
float parse_step(const std::string& text) {
  char* end = nullptr;
  const float v = std::strtof(text.c_str(), &end);
  if (text.empty() || *end || !(v >= 0.001f && v <= 64.0f))
    throw UsageError("--step: '" + text + "' is not a spacing of 0.001 .. 64 voxels");
  return v;
}

std::string experiment_name(const Experiment& e) {
  return e.scene + "/" + layout_name(e.layout) + "/" + filter_name(e.filter) + "/" +
         gradient_name(e.gradient) + "/" + ray_model_name(e.rays);
}

// One child under cachegrind: its counts and where its voxels were.
std::pair<CachegrindCounts, Placement> cachegrind_run(const Setup& s, const Experiment& e, int width,
                                                      int height, const std::string& tag) {
  const std::string base = s.dir + "/" + tag, out = base + ".cg", log = base + ".log",
                    place = base + ".place";
  std::vector<std::string> argv = {s.valgrind,
                                   "--tool=cachegrind",
                                   "--cache-sim=yes",
                                   cachegrind_option("--I1", s.i1),
                                   cachegrind_option("--D1", s.l1),
                                   cachegrind_option("--LL", s.ll),
                                   "--cachegrind-out-file=" + out,
                                   s.self,
                                   "crosscheck-render",
                                   "--scene",
                                   e.scene,
                                   "--layout",
                                   layout_name(e.layout),
                                   "--filter",
                                   filter_name(e.filter),
                                   "--gradient",
                                   gradient_name(e.gradient),
                                   "--rays",
                                   ray_model_name(e.rays),
                                   "--camera",
                                   std::to_string(e.cameras.at(0)),
                                   "--image",
                                   std::to_string(width) + "," + std::to_string(height),
                                   "--step",
                                   std::to_string(e.step),
                                   "--flush",
                                   std::to_string(s.flush),
                                   "--placement",
                                   place};
  const int status = run_child(argv, log);
  const std::string text = read_text(log);
  if (status != 0 || !std::filesystem::exists(out))
    throw InputError(
        "valgrind failed on the " + experiment_name(e) + " render (" +
        (status > 128 ? "signal " + std::to_string(status - 128) : "exit " + std::to_string(status)) +
        "): " + valgrind_reason(text));
  const CachegrindCounts counts = parse_cachegrind(read_text(out), out);
  Placement p;
  std::istringstream in(read_text(place));
  std::string word;
  if (!(in >> word >> std::hex >> p.voxels >> word >> std::dec >> p.bytes) || p.bytes == 0)
    throw InputError(place + ": the child did not say where its voxels were");
  return {counts, p};
}

std::string valgrind_version(const Setup& s) {
  const std::string path = s.dir + "/version.txt";
  if (run_child({s.valgrind, "--version"}, path) != 0) return "unknown";
  std::string v = read_text(path);
  while (!v.empty() && (v.back() == '\n' || v.back() == '\r')) v.pop_back();
  return v;
}

std::string self_path() {
  std::error_code ec;
  const std::filesystem::path p = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) throw InputError(std::string("cannot tell this program's path (/proc/self/exe): ") + ec.message());
  return p.string();
}

sim::LevelSpec level_from(const std::string& text, const char* name, const char* option) {
  try {
    sim::LevelSpec s = sim::parse_level_spec(std::string(name) + "=" + text);
    s.policy = sim::Policy::lru;  // cachegrind's
    return s;
  } catch (const sim::SpecError& e) {
    throw UsageError(std::string(option) + ": " + e.what());
  }
}

// The L1 data cache and the last level of this machine, as the simulator would model them.
void machine_levels(sim::LevelSpec* l1, sim::LevelSpec* ll, bool need_l1, bool need_ll) {
  const Topology topo = discover_topology();
  const SimulatedHierarchy h = to_simulated(topo, sim::Policy::lru);
  if (h.levels.empty())
    throw InputError(
        "crosscheck: hwloc found no data caches here; give them with --l1 SIZE:WAYS:LINE and --ll "
        "SIZE:WAYS:LINE");
  if (need_l1) *l1 = h.levels.front();
  if (need_ll) *ll = h.levels.back();
}

}  // namespace

void print_crosscheck_summary(const nlohmann::json& report) {
  const nlohmann::json& c = report["context"]["crosscheck"];
  const auto bare = [](const nlohmann::json& spec) {  // "L1=48K:12:64:lru" -> "48K:12:64"
    std::string t = spec.get<std::string>();
    t = t.substr(t.find('=') + 1);
    return t.substr(0, t.rfind(':'));
  };
  std::printf(
      "cachegrind (%s), D1 %s, LL %s, LRU: the render's read misses (its image less one pixel);\n"
      "simulated: every load, the voxels alone, and every load in an L1 of one way less\n",
      c["valgrind"].get<std::string>().c_str(), bare(c["l1"]).c_str(), bare(c["ll"]).c_str());
  std::printf("%-8s %-9s %-10s %-8s | %11s %11s %6s %11s %6s %7s | %11s %11s %6s\n", "scene", "layout",
              "filter", "gradient", "D1 cachegr.", "every load", "ratio", "voxels", "ratio", "1 way-",
              "LL cachegr.", "every load", "ratio");
  const auto r = [](const nlohmann::json& v) {
    char b[16];
    if (v.is_null()) return std::string("-");
    std::snprintf(b, sizeof b, "%.3f", v.get<double>());
    return std::string(b);
  };
  for (const nlohmann::json& x : report["experiments"]) {
    const nlohmann::json &cg = x["cachegrind"], &all = x["simulated"]["all"], &vox = x["simulated"]["voxels"];
    std::printf("%-8s %-9s %-10s %-8s | %11lld %11lld %6s %11lld %6s %7s | %11lld %11lld %6s\n",
                x["scene"].get<std::string>().c_str(), x["layout"].get<std::string>().c_str(),
                x["filter"].get<std::string>().c_str(), x["gradient"].get<std::string>().c_str(),
                static_cast<long long>(cg["d1_read_misses"].get<int64_t>()),
                static_cast<long long>(all["l1_misses"].get<int64_t>()), r(all["l1_ratio"]).c_str(),
                static_cast<long long>(vox["l1_misses"].get<int64_t>()), r(vox["l1_ratio"]).c_str(),
                r(all["l1_ratio_one_way_less"]).c_str(),
                static_cast<long long>(cg["ll_read_misses"].get<int64_t>()),
                static_cast<long long>(all["ll_misses"].get<int64_t>()), r(all["ll_ratio"]).c_str());
  }
  for (const nlohmann::json& g : report["ranking"]) {
    std::string a, b;
    for (const auto& n : g["cachegrind"]) a += (a.empty() ? "" : " < ") + n.get<std::string>();
    for (const auto& n : g["simulated_all"]) b += (b.empty() ? "" : " < ") + n.get<std::string>();
    std::printf("L1 ranking, %s: cachegrind %s; every load %s (%s)\n", g["group"].get<std::string>().c_str(),
                a.c_str(), b.c_str(), g["agree"].get<bool>() ? "alike" : "differ");
  }
}

namespace {

// The experiments the options ask for: the suite's matrix, each experiment in every gradient mode.
struct CrosscheckMatrix {
  SuiteOptions so;
  std::vector<GradientMode> gradients;
};

CrosscheckMatrix crosscheck_matrix(const CrosscheckArgs& a) {
  SuiteOptions so;
  so.scenes = parse_list<std::string>(a.scenes, "--scene", parse_scene, "brain, engine or vessels");
  so.layouts = parse_layouts(a.layouts, "--layout");
  so.filters =
      parse_list<Filter>(a.filters, "--filter", parse_filter, "nearest, trilinear, tricubic or catmull-rom");
  const std::vector<GradientMode> gradients =
      parse_list<GradientMode>(a.gradients, "--gradient", parse_gradient, "none or central");
  for (GradientMode g : gradients)
    if (g == GradientMode::precomputed)
      throw UsageError("--gradient: precomputed needs rgba32f voxels, which the cross-check does not store");
  so.rays = parse_list<RayModel>(a.rays, "--rays", parse_ray_model, "straight, bent, scatter or refract");
  so.cameras = {int(parse_uint(a.camera, "--camera", 0, kCameraCount - 1))};
  parse_image(a.image, 4096, &so.width, &so.height);
  so.step = parse_step(a.step);
  return {so, gradients};
}

std::vector<Experiment> crosscheck_experiments(const CrosscheckMatrix& m) {
  std::vector<Experiment> experiments;
  for (const Experiment& e : build_experiments(m.so))
    for (GradientMode g : m.gradients) {
      Experiment x = e;
      x.gradient = g;
      experiments.push_back(x);
    }
  return experiments;
}

// The caches cachegrind and the simulator model (given, or this machine's), valgrind, and this program.
Setup crosscheck_setup(const CrosscheckArgs& a) {
  Setup s;
  if (!a.l1.empty()) s.l1 = level_from(a.l1, "L1", "--l1");
  if (!a.ll.empty()) s.ll = level_from(a.ll, "LL", "--ll");
  s.valgrind = find_on_path("valgrind");
  if (s.valgrind.empty())
    throw InputError(
        "crosscheck: valgrind is not installed (apt-get install valgrind, or bash scripts/setup.sh)");
  if (a.l1.empty() || a.ll.empty()) machine_levels(&s.l1, &s.ll, a.l1.empty(), a.ll.empty());
  s.l1.name = "L1";
  s.ll.name = "LL";
  s.l1.policy = s.ll.policy = sim::Policy::lru;
  s.i1 = sim::parse_level_spec("I1=32K:8:64");
  s.flush = 2 * std::max(s.l1.size, s.ll.size);
  s.self = self_path();
  return s;
}

// Each experiment under cachegrind (the image, then one pixel) and simulated, on `jobs` threads; the first
// failure is thrown once they stop.
std::vector<CrosscheckRow> crosscheck_rows(const Setup& s, const std::vector<Experiment>& experiments,
                                           unsigned jobs) {
  std::vector<CrosscheckRow> rows(experiments.size());
  std::atomic<size_t> next{0}, done{0};
  std::mutex lock;
  std::string failure;
  Progress progress("crosscheck, experiments under cachegrind");
  const auto work = [&] {
    for (size_t i; (i = next++) < experiments.size();) {
      {
        std::lock_guard<std::mutex> g(lock);
        if (!failure.empty()) return;
      }
      try {
        CrosscheckRow& row = rows[i];
        row.experiment = experiments[i];
        const Experiment& e = row.experiment;
        Experiment pixel = e;
        pixel.width = pixel.height = 1;
        const auto [image, image_at] = cachegrind_run(s, e, e.width, e.height, std::to_string(i) + "-image");
        const auto [one, one_at] = cachegrind_run(s, e, 1, 1, std::to_string(i) + "-pixel");
        row.image = image;
        row.pixel = one;
        row.sim_image = simulate_crosscheck(e, s.l1, s.ll, image_at.voxels);
        row.sim_pixel = simulate_crosscheck(pixel, s.l1, s.ll, one_at.voxels);
      } catch (const std::exception& ex) {
        std::lock_guard<std::mutex> g(lock);
        if (failure.empty()) failure = ex.what();
        return;
      }
      std::lock_guard<std::mutex> g(lock);
      progress.update(++done, experiments.size());
    }
  };
  std::vector<std::thread> pool;
  for (unsigned t = 0; t < std::min<size_t>(jobs, experiments.size()); ++t) pool.emplace_back(work);
  for (std::thread& t : pool) t.join();
  progress.finish();
  if (!failure.empty()) throw InputError(failure);

  return rows;
}

// The cross-check report around its rows: the context, how it was measured, and the ranking.
nlohmann::json crosscheck_report(const Setup& s, const std::string& version,
                                 const std::vector<CrosscheckRow>& rows) {
  nlohmann::json report;
  report["schema"] = "raycurve-crosscheck";
  report["schema_version"] = 1;
  report["context"] = report_context();
  report["context"]["crosscheck"] = {{"valgrind", version},
                                     {"tool", "cachegrind --cache-sim=yes"},
                                     {"l1", sim::to_string(s.l1)},
                                     {"ll", sim::to_string(s.ll)},
                                     {"i1", sim::to_string(s.i1)},
                                     {"flush_bytes", s.flush},
                                     {"method",
                                      "each experiment's render runs twice under cachegrind, a child "
                                      "building its volume, reading flush_bytes "
                                      "and rendering (the image, then one pixel); its read misses are the "
                                      "first run's less the second's. The "
                                      "simulated ones are the same difference, of the render traced into L1 "
                                      "and LL (LRU, non-inclusive) with "
                                      "the voxel loads at the child's addresses."}};
  nlohmann::json list = nlohmann::json::array();
  for (const CrosscheckRow& r : rows) list.push_back(to_json(r));
  report["experiments"] = list;
  report["ranking"] = crosscheck_ranking(list);
  return report;
}

int run_crosscheck(const CrosscheckArgs& a) {
  const CrosscheckMatrix matrix = crosscheck_matrix(a);
  const unsigned jobs = a.jobs.empty() ? std::max(1u, std::thread::hardware_concurrency())
                                       : unsigned(parse_uint(a.jobs, "--jobs", 1, 256));
  Setup s = crosscheck_setup(a);
  const std::string out = a.out.empty() ? default_report_path("reports/crosscheck") : a.out;
  const std::vector<Experiment> experiments = crosscheck_experiments(matrix);
  char tmpl[] = "/tmp/raycurve-crosscheck-XXXXXX";
  if (!mkdtemp(tmpl))
    throw InputError(std::string("cannot make a directory in /tmp: ") + std::strerror(errno));
  s.dir = tmpl;
  struct RemoveDir {
    std::string dir;
    ~RemoveDir() {
      std::error_code ec;
      std::filesystem::remove_all(dir, ec);
    }
  } remove_dir{s.dir};
  const std::string version = valgrind_version(s);
  const std::vector<CrosscheckRow> rows = crosscheck_rows(s, experiments, jobs);
  const nlohmann::json report = crosscheck_report(s, version, rows);
  AtomicFile file(out);
  file.stream() << report.dump(2) << "\n";
  file.commit();
  print_crosscheck_summary(report);
  std::printf("report: %s\n", out.c_str());
  return 0;
}

int run_child_render(const ChildArgs& a) {
  Experiment e;
  if (!parse_scene(a.scene, e.scene))
    throw UsageError("--scene: '" + a.scene + "' (expected brain, engine or vessels)");
  const auto layout = parse_layout_kind(a.layout);
  if (!layout) throw UsageError("--layout: '" + a.layout + "'");
  e.layout = *layout;
  if (!parse_filter(a.filter, e.filter)) throw UsageError("--filter: '" + a.filter + "'");
  if (!parse_gradient(a.gradient, e.gradient)) throw UsageError("--gradient: '" + a.gradient + "'");
  if (!parse_ray_model(a.rays, e.rays)) throw UsageError("--rays: '" + a.rays + "'");
  e.cameras = {int(parse_uint(a.camera, "--camera", 0, kCameraCount - 1))};
  parse_image(a.image, 4096, &e.width, &e.height);
  e.step = parse_step(a.step);
  const uint64_t flush = parse_uint(a.flush, "--flush", 0, uint64_t{1} << 36);
  const Placement p = crosscheck_render(e, flush);
  std::ofstream place(a.placement);
  place << "voxels " << std::hex << p.voxels << " bytes " << std::dec << p.bytes << "\n";
  if (!place.flush()) throw InputError(a.placement + ": cannot write");
  return 0;
}

}  // namespace

void add_crosscheck(CLI::App& app, Action& action) {
  auto args = std::make_shared<CrosscheckArgs>();
  CLI::App* sub = app.add_subcommand(
      "crosscheck", "Run experiments' native renders under valgrind's cachegrind beside the simulated ones");
  sub->footer(
      "Where no PMU counts cache misses, cachegrind is an independent measurement. Each experiment's render\n"
      "runs under cachegrind with this machine's L1 data cache and last level (or --l1 and --ll), twice: "
      "its\n"
      "image, and one pixel; the difference is the render's read misses. The same render is traced into the\n"
      "simulator with the same two levels (LRU, non-inclusive), every load and the voxels alone. Needs\n"
      "valgrind, and a build that valgrind decodes (the default x86-64-v3, not -march=native on a CPU with\n"
      "AVX-512). Writes a JSON report and prints the table.");
  sub->add_option("--scene", args->scenes, "Scenes, comma-separated: brain, engine (default), vessels")
      ->type_name("{brain,engine,vessels},...");
  sub->add_option("--layout", args->layouts, "Layouts (default all four)")
      ->type_name("{scanline,morton,hilbert,bricked},...");
  sub->add_option("--filter", args->filters, "Filters (default trilinear)")
      ->type_name("{nearest,trilinear,tricubic,catmull-rom},...");
  sub->add_option("--gradient", args->gradients, "Gradients: none, central (default)")
      ->type_name("{none,central},...");
  sub->add_option("--rays", args->rays, "Ray models (default straight)")
      ->type_name("{straight,bent,scatter,refract},...");
  sub->add_option("--camera", args->camera, "View 0..16 (default 5)")->type_name("0..16");
  sub->add_option("--image", args->image, "W,H of each render (default 64,64; about 5 s under cachegrind)")
      ->type_name("W,H");
  sub->add_option("--step", args->step, "Sample spacing in voxels (default 1, as run's)")
      ->type_name("VOXELS");
  sub->add_option("--l1", args->l1, "L1 data cache as SIZE:WAYS:LINE (default this machine's, from hwloc)")
      ->type_name("SIZE:WAYS:LINE");
  sub->add_option("--ll", args->ll, "Last level as SIZE:WAYS:LINE (default this machine's last, from hwloc)")
      ->type_name("SIZE:WAYS:LINE");
  sub->add_option("--jobs", args->jobs, "valgrind runs at once (default: one per core)")->type_name("N");
  sub->add_option("--out", args->out, "Write the report here instead of reports/crosscheck/")
      ->type_name("FILE");
  sub->callback([args, &action] { action = [args] { return run_crosscheck(*args); }; });

  auto child = std::make_shared<ChildArgs>();
  CLI::App* c = app.add_subcommand("crosscheck-render", "The render that crosscheck runs under cachegrind");
  c->group("");  // not listed: crosscheck runs it
  for (auto [name, field] :
       std::initializer_list<std::pair<const char*, std::string*>>{{"--scene", &child->scene},
                                                                   {"--layout", &child->layout},
                                                                   {"--filter", &child->filter},
                                                                   {"--gradient", &child->gradient},
                                                                   {"--rays", &child->rays},
                                                                   {"--camera", &child->camera},
                                                                   {"--image", &child->image},
                                                                   {"--step", &child->step},
                                                                   {"--flush", &child->flush},
                                                                   {"--placement", &child->placement}})
    c->add_option(name, *field)->required();
  c->callback([child, &action] { action = [child] { return run_child_render(*child); }; });
}

}  // namespace raycurve::cli
