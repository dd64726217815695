// The coherence study of the thesis's Figures 2.2/2.3: how close in storage a voxel's spatial neighbours
// are under each layout. For sampled voxels and each radius r it measures
//   - the mean absolute offset difference (in voxels) between the voxel and every voxel within distance r;
//   - the mean number of distinct cache lines that the whole neighbourhood (the voxel and its neighbours)
//     touches, for several voxel sizes on lines of a given size.
// The neighbourhood is the Euclidean ball; centres are drawn (seeded) at least the largest radius away from
// every face, and the same centres serve every layout and radius so the rows compare like with like.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include <nlohmann/json.hpp>

#include "raycurve/layout.hpp"

namespace raycurve {

struct CoherenceOptions {
  Dims dims{128, 128, 128};
  std::vector<uint32_t> radii{1, 2, 3, 4, 6, 8};
  std::vector<uint32_t> voxel_bytes{1, 2, 4, 16};
  std::vector<LayoutKind> layouts{std::begin(kAllLayouts), std::end(kAllLayouts)};
  uint32_t line_bytes = 64;
  uint32_t brick = BrickedLayout::kDefaultBrick;
  uint32_t samples = 1000;
  uint64_t seed = 1;
};

struct CoherenceRow {
  LayoutKind layout;
  Dims dims;
  uint32_t brick;
  uint32_t radius;
  uint64_t neighbours;                // voxels within the radius, the centre excluded
  double mean_abs_offset_difference;  // voxels
  std::vector<double> mean_lines;     // per options.voxel_bytes, neighbourhood incl. centre
};

// Checks the options (InputError naming the field) and runs the study. progress(done, total) is called
// after each layout.
std::vector<CoherenceRow> coherence_study(const CoherenceOptions& options,
                                          const std::function<void(size_t, size_t)>& progress = {});

nlohmann::json to_json(const CoherenceRow& row, const CoherenceOptions& options);

}  // namespace raycurve
