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

struct SuiteOptions {
  std::vector<std::string> scenes{"brain", "engine", "vessels"};
  std::vector<LayoutKind> layouts{std::begin(kAllLayouts), std::end(kAllLayouts)};
  std::vector<Filter> filters{Filter::trilinear, Filter::tricubic};
  std::vector<RayModel> rays{RayModel::straight, RayModel::bent, RayModel::scatter};
  std::vector<int> cameras;  // empty: all 17
  int width = 24, height = 24;
  float step = 1.0f;
  int repetitions = 3;
  bool analysis = true;  // speed_vs_error and cost_model after the experiments
  std::vector<sim::Policy> policies{sim::Policy::lru, sim::Policy::plru};
  std::vector<sim::LevelSpec> cache_overrides;
  uint32_t shard = 0, shards = 1;  // run experiments i with i % shards == shard
  static SuiteOptions quick();
};

// How one camera of an experiment is rendered: its filter, gradient, rays, image and step, one thread.
RenderOptions render_options(const Experiment& e, int camera);

// The experiments in a stable order (scene, layout, filter, rays), this shard's only.
std::vector<Experiment> build_experiments(const SuiteOptions& o);

struct SuiteProgress {
  std::function<void(size_t done, size_t total)> update;
  const std::atomic<bool>* interrupted = nullptr;  // stop between experiments when set
};

struct SuiteOutcome {
  nlohmann::json context_additions;  // simulated hierarchy, its notes, counters status
  nlohmann::json results = nlohmann::json::array();
  nlohmann::json speed_vs_error, cost_model;  // analysis.hpp; null when interrupted
  std::map<std::string, Dims> scene_dims;      // of every scene loaded
  bool partial = false;
};

SuiteOutcome run_suite(const SuiteOptions& o, const SuiteProgress& progress = {});

}  // namespace raycurve
