// The thesis's experiments (`raycurve run --sweep thesis`): its three volumes, float voxels with 4 voxels
// per cache line (16-byte lines), LRU caches of 1K..512K with associativity 1, 2 and 4, nearest/trilinear/
// tricubic reconstruction with central-difference gradients, straight, bent and random (scatter) rays,
// the 17 cameras together, and misses per filter application as the figure of merit (its Figures 3.1,
// 3.3, 3.4). Rays are a stated spacing apart (the thesis does not give its image size). Each
// configuration is rendered once and its taps traced as every layout stores the voxels
// (render_fanned), each layout's stream into a one-pass LRU sweep (sim/sweep.hpp), which equals
// simulating each of the 30 configurations alone.
//
// The claims of the thesis are then checked against the rows, each with its stated test, the numbers it
// rests on and a verdict: holds, holds in direction only (outside the stated band), or does not hold.
#pragma once

#include <atomic>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "raycurve/render.hpp"

namespace raycurve {

struct ThesisOptions {
  std::vector<std::string> scenes{"brain", "engine", "vessels"};
  std::vector<LayoutKind> layouts{std::begin(kAllLayouts), std::end(kAllLayouts)};
  std::vector<Filter> filters{Filter::nearest, Filter::trilinear, Filter::tricubic};
  std::vector<RayModel> rays{RayModel::straight, RayModel::bent, RayModel::scatter};
  std::vector<int> cameras;  // empty: all 17
  // Rays at most `spacing` voxels apart: each scene's images are square, ceil(diagonal / spacing) pixels
  // a side (thesis_image_side); width and height, where not 0, give one image size for every scene.
  float spacing = 1.0f;
  int width = 0, height = 0;
  float step = 1.0f;
  float bend_degrees = 0.5f;  // the ray models' free parameters (RenderOptions)
  int scatter_every = 8;
  std::string sweep = "sizes=1K..512K,ways=1,2,4,line=16";
  unsigned threads = 0;  // 0: one per CPU this process may run on (its affinity: a batch job's share)
  uint32_t shard = 0, shards = 1;
};

struct ThesisProgress {
  std::function<void(size_t done, size_t total)> update;
  const std::atomic<bool>* interrupted = nullptr;
};

struct ThesisOutcome {
  nlohmann::json thesis;  // {sweep, image, cameras, rows, claims, index_speed}
  bool partial = false;
};

// The side of a scene's images for rays `spacing` voxels apart: the cameras frame the bounding sphere, so
// the image spans the volume's diagonal.
int thesis_image_side(const Dims& d, float spacing);

// Throws sim::SpecError (bad usage) for a bad sweep, UsageError for a bad spacing.
ThesisOutcome run_thesis(const ThesisOptions& o, const ThesisProgress& progress = {});

// The density and ray-model study (`run --sweep thesis --study density`). The thesis states neither its
// image size, nor its bend angle, nor how many steps a random ray takes between turns, so each claim's
// verdict is shown against them: the sweep at each ray spacing; then, at one of those spacings, bent rays
// at each bend angle and random rays at each number of steps between turns, each beside that spacing's rows
// of the other ray models (which those parameters do not change). A setting equal to a spacing's own
// (the base bend angle or scatter steps) is not run twice.
struct StudyOptions {
  std::vector<float> spacings{5, 2, 1, 0.5};
  std::vector<float> bend_degrees{0.25f, 0.5f, 1, 2};
  std::vector<int> scatter_every{4, 8, 16, 32};
  float model_spacing = 2;  // one of the spacings
};

// thesis: the reference setting's section as run_thesis gives it (spacing 1 where studied, else the
// densest), and thesis.study = {kind, model_spacing, settings: [{varies, spacing, bend_degrees,
// scatter_every, images, rows_from, seconds, claims, rows}], claims: [{id, claim, test, verdicts, holds_at,
// holds_at_none, note}]}. A setting's rows are those it ran; rows_from names the setting whose rows of the
// other ray models it was judged with. Interrupted: the settings finished, and partial. UsageError for a
// setting that cannot run (naming the option: --spacings, --bend-degrees, --scatter-every, --spacing).
ThesisOutcome run_thesis_study(const ThesisOptions& base, const StudyOptions& study,
                               const ThesisProgress& progress = {});

// How fast Hilbert and Z indices are computed on this machine, both as the thesis wrote them (its
// Figure 2.5 code against a bit-by-bit Z interleave) and as raycurve computes them (state tables
// against BMI2 pdep): {thesis_code: {hilbert_ns, z_ns, ratio}, raycurve: {...}}.
nlohmann::json index_speed();

// The claims, from rows ({volume, layout, filter, rays, cache_bytes, ways, misses_per_filter_application})
// and index_speed(): a list of {id, claim, measured, holds}. Rows missing for a claim give holds = null
// with the reason.
nlohmann::json thesis_claims(const nlohmann::json& rows, const nlohmann::json& index_speed);

}  // namespace raycurve
