// The suite: experiments (scene x layout x filter x ray model over the 17 cameras), each timed natively
// with repetitions and counters, and replayed through the simulator of this machine's caches under two
// replacement policies, the spread between them being the model's uncertainty.
#pragma once

#include <atomic>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "raycurve/render.hpp"
#include "raycurve/sim/spec.hpp"

namespace raycurve {

struct Experiment {
  std::string scene;
  LayoutKind layout = LayoutKind::scanline;
  VoxelFormat voxel = VoxelFormat::f32;
  Filter filter = Filter::trilinear;
  GradientMode gradient = GradientMode::central;
  RayModel rays = RayModel::straight;
  std::vector<int> cameras;
  int width = 24, height = 24;
  float step = 1.0f;
};

enum class RepetitionOrder { round_robin, back_to_back };
const char* repetition_order_name(RepetitionOrder o);
bool parse_repetition_order(const std::string& s, RepetitionOrder& out);

struct SuiteOptions {
  std::vector<std::string> scenes{"brain", "engine", "vessels"};
  std::vector<LayoutKind> layouts{std::begin(kAllLayouts), std::end(kAllLayouts)};
  std::vector<Filter> filters{Filter::trilinear, Filter::tricubic};
  std::vector<RayModel> rays{RayModel::straight, RayModel::bent, RayModel::scatter};
  std::vector<int> cameras;  // empty: all 17
  int width = 24, height = 24;
  float step = 1.0f;
  int repetitions = 3;
  // round_robin: a scene's experiments are timed in turn, one repetition each per pass, so that a machine
  // drifting over seconds slows every experiment's same pass alike instead of a few experiments' all;
  // each timed pass follows one sequential read of its volume. Every layout's volume of the scene is
  // held at once where together they take at most round_robin_bytes, else each layout's experiments are
  // a round robin of their own. back_to_back: each experiment's warm-up and repetitions in a row.
  RepetitionOrder order = RepetitionOrder::round_robin;
  uint64_t round_robin_bytes = uint64_t(1) << 30;
  bool analysis = true;         // speed_vs_error and cost_model after the experiments
  bool quick_analysis = false;  // speed_vs_error over fewer steps and filters (quick())
  // The load-latency chases (context miss_costs, and the chase before each volume's experiments that
  // tells whether memory changed): most of a short run's time. false leaves miss_costs with its reason
  // and the calibrated cost model without prices (run --no-chases).
  bool chases = true;
  std::vector<sim::Policy> policies{sim::Policy::lru, sim::Policy::plru};
  std::vector<sim::LevelSpec> cache_overrides;
  uint32_t shard = 0, shards = 1;  // run experiments i with i % shards == shard
  static SuiteOptions quick();
};

// How one camera of an experiment is rendered: its filter, gradient, rays, image and step, one thread.
RenderOptions render_options(const Experiment& e, int camera);

// What a result says of its experiment: scene, layout, voxel, filter, gradient, rays, cameras, image, step
// (run's results and crosscheck's rows alike).
nlohmann::json experiment_json(const Experiment& e);

// The experiments in a stable order (scene, layout, filter, rays), this shard's only.
std::vector<Experiment> build_experiments(const SuiteOptions& o);

// Progress in steps: each experiment's warm-up, each of its timed repetitions and its traced render.
struct SuiteProgress {
  std::function<void(size_t done, size_t total)> update;
  const std::atomic<bool>* interrupted = nullptr;  // stop between steps when set; unfinished experiments
                                                   // are left out of the results
  // After the experiments, the study under way, for a progress line: the chases through each level and
  // past it, their pause tests, the pricing of the approximations (speed_vs_error).
  std::function<void(const std::string& what)> stage;
};

struct SuiteOutcome {
  nlohmann::json context_additions;  // simulated hierarchy, its notes, counters status
  nlohmann::json results = nlohmann::json::array();
  nlohmann::json speed_vs_error, cost_model;  // analysis.hpp; null when interrupted
  std::map<std::string, Dims> scene_dims;     // of every scene loaded
  bool partial = false;
};

SuiteOutcome run_suite(const SuiteOptions& o, const SuiteProgress& progress = {});

}  // namespace raycurve
