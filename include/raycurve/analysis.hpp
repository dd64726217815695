// What a run learns beyond its experiments: the price of each approximation against its error, and a
// cost model of this machine.
//
// speed_vs_error:
//   simulator: the set sampling of sim/hierarchy.hpp at 1, 1/4, 1/16, 1/64 on one traced view, fed in
//     batches as the renderer feeds it, each with its simulation time (median of 3) and the relative
//     error of every level's misses against the full run;
//   renderer: step size (0.25 .. 2 voxels) and filter against image error (RMSE of RGBA in [0,1] against
//     a tricubic, quarter-step reference of the same view) and render time (median of 3).
// cost_model: per filter, a least-squares fit time_s = a[layout]*samples + b*L1_misses + c*L2_misses
//   across the results (simulated LRU misses, or measured ones where counters exist): each layout's cost
//   of a sample (its addressing and arithmetic), this machine's cost of a miss at each level, the fit's
//   R^2, and per layout the share of time spent on addressing (a term) and on memory (b and c terms).
//   Each coefficient comes with its standard error (from the residuals, over the fit's degrees of
//   freedom: results less coefficients). Negative coefficients are kept and flagged, and so are those
//   whose standard error exceeds them: either means the misses explain too little of the time to be
//   priced from these results. So are L1 and L2 misses that move together once each layout's samples
//   are fitted away (their partial correlation beyond +-0.9), where no fit can split their costs.
//   calibrated: the misses priced instead at what pointer chases measured on this machine (latency.hpp:
//   each level's miss at the next level's load latency less its own), and only each layout's cost of a
//   sample fitted, to the time that remains (a closed form per layout). Its memory share is an upper
//   bound, since the chases' loads wait on each other and the renderer's need not; `overlapped` fits
//   the same with each miss at the floor of the overlapped chases (latency.hpp), the share as small as
//   overlap alone makes it, so that the two bracket the misses' part of the time; `bounded` fits each
//   level's cost too, with each layout's, every cost held within [floor, dependent] (exact least squares
//   with bounds over the few levels), flagged weakly determined where both ends fit within the noise.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "raycurve/render.hpp"

namespace raycurve {

struct SpeedVsErrorOptions {
  std::string scene = "engine";
  int camera = 0;
  int width = 24, height = 24;
  std::vector<uint32_t> sample_every{1, 4, 16, 64};
  std::vector<float> steps{0.25f, 0.5f, 1.0f, 2.0f};
  std::vector<Filter> filters{Filter::nearest, Filter::trilinear, Filter::tricubic};
  std::vector<sim::LevelSpec> levels;  // the simulated hierarchy (lru)
};

nlohmann::json speed_vs_error(const SpeedVsErrorOptions& o);

// RMSE of two RGBA images of equal size, channels scaled to [0, 1]. Throws InputError on a size mismatch.
double image_rmse(const Image& a, const Image& b);

// Least squares y = X b for the columns of X (rows of equal length), with the diagonal of (X^T X)^-1,
// which times the residual variance gives each coefficient's variance; both empty when singular.
struct LeastSquaresFit {
  std::vector<double> b, inverse_diagonal;
};
LeastSquaresFit least_squares_fit(const std::vector<std::vector<double>>& x, const std::vector<double>& y);

// The cost model over a report's results (see above), with the calibrated model when `miss_costs` (a
// report's context.miss_costs, latency.hpp) holds usable costs, and the reason where it does not.
nlohmann::json cost_model(const nlohmann::json& results, const nlohmann::json& miss_costs = nullptr);

}  // namespace raycurve
