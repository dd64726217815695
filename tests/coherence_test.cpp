#include "raycurve/coherence.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <cstdlib>
#include <set>

#include "raycurve/error.hpp"

using namespace raycurve;

namespace {

const CoherenceRow& find(const std::vector<CoherenceRow>& rows, LayoutKind l, uint32_t radius) {
  for (const auto& r : rows)
    if (r.layout == l && r.radius == radius) return r;
  FAIL("no row");
  return rows.front();
}

}  // namespace

TEST_CASE("Coherence of a 3^3 scanline volume matches the hand count", "[coherence]") {
  CoherenceOptions o;
  o.dims = {3, 3, 3};
  o.radii = {1};
  o.voxel_bytes = {1, 16};
  o.layouts = {LayoutKind::scanline};
  o.samples = 5;  // every centre is (1,1,1): the only voxel one away from all faces
  const auto rows = coherence_study(o);
  REQUIRE(rows.size() == 1);
  CHECK(rows[0].neighbours == 6);
  // Face neighbours of offset 13 are 13 +- 1, +- 3, +- 9.
  CHECK(rows[0].mean_abs_offset_difference == Approx(26.0 / 6.0));
  // 1-byte voxels: all of 4..22 in line 0. 16-byte voxels: offsets 4,10,12,13,14,16,22 -> lines
  // 1,2,3,3,3,4,5.
  CHECK(rows[0].mean_lines[0] == Approx(1.0));
  CHECK(rows[0].mean_lines[1] == Approx(5.0));
}

TEST_CASE("Ball sizes and the scanline offset distance follow from geometry alone", "[coherence]") {
  CoherenceOptions o;
  o.dims = {40, 30, 20};
  o.radii = {1, 2, 3};
  o.layouts = {LayoutKind::scanline};
  o.samples = 50;
  const auto rows = coherence_study(o);
  CHECK(find(rows, LayoutKind::scanline, 1).neighbours == 6);
  CHECK(find(rows, LayoutKind::scanline, 2).neighbours == 32);
  CHECK(find(rows, LayoutKind::scanline, 3).neighbours == 122);
  // For scanline the offset difference does not depend on the centre: sum over the ball of |dx+40dy+1200dz|.
  for (uint32_t r : o.radii) {
    double sum = 0;
    int n = 0;
    const int ri = int(r);
    for (int dz = -ri; dz <= ri; ++dz)
      for (int dy = -ri; dy <= ri; ++dy)
        for (int dx = -ri; dx <= ri; ++dx) {
          if (dx * dx + dy * dy + dz * dz > ri * ri || (dx == 0 && dy == 0 && dz == 0)) continue;
          sum += std::abs(dx + 40 * dy + 1200 * dz);
          ++n;
        }
    CHECK(find(rows, LayoutKind::scanline, r).mean_abs_offset_difference == Approx(sum / n));
  }
}

TEST_CASE("Space-filling curves touch fewer cache lines than scanline (the thesis's premise)",
          "[coherence]") {
  CoherenceOptions o;
  o.dims = {64, 64, 64};
  o.radii = {1, 2, 4};
  o.voxel_bytes = {4};
  o.samples = 300;
  const auto rows = coherence_study(o);
  for (uint32_t r : o.radii) {
    const double scan = find(rows, LayoutKind::scanline, r).mean_lines[0];
    INFO("radius " << r);
    CHECK(find(rows, LayoutKind::morton, r).mean_lines[0] < scan);
    CHECK(find(rows, LayoutKind::hilbert, r).mean_lines[0] < scan);
    CHECK(find(rows, LayoutKind::bricked, r).mean_lines[0] < scan);
    // A neighbourhood touches at least the lines its voxels need and at most one per voxel.
    for (const auto& row : rows)
      if (row.radius == r) {
        CHECK(row.mean_lines[0] >= double(row.neighbours + 1) * 4 / 64);
        CHECK(row.mean_lines[0] <= double(row.neighbours + 1));
      }
  }
}

TEST_CASE("Coherence is reproducible for a seed and changes with it", "[coherence]") {
  CoherenceOptions o;
  o.dims = {32, 32, 32};
  o.radii = {2};
  o.samples = 100;
  const auto a = coherence_study(o), b = coherence_study(o);
  o.seed = 2;
  const auto c = coherence_study(o);
  REQUIRE(a.size() == b.size());
  bool any_difference = false;
  for (size_t i = 0; i < a.size(); ++i) {
    CHECK(a[i].mean_abs_offset_difference == b[i].mean_abs_offset_difference);
    CHECK(a[i].mean_lines == b[i].mean_lines);
    any_difference |= a[i].mean_abs_offset_difference != c[i].mean_abs_offset_difference;
  }
  CHECK(any_difference);
}

TEST_CASE("Coherence refuses options it cannot honour", "[coherence]") {
  CoherenceOptions o;
  o.dims = {8, 8, 8};
  o.radii = {4};
  CHECK_THROWS_AS(coherence_study(o), InputError);
  o.radii = {0};
  CHECK_THROWS_AS(coherence_study(o), InputError);
  o.radii = {1};
  o.line_bytes = 48;
  CHECK_THROWS_WITH(coherence_study(o), Catch::Contains("power of two"));
  o.line_bytes = 64;
  o.samples = 0;
  CHECK_THROWS_AS(coherence_study(o), InputError);
}

TEST_CASE("Coherence rows serialise with their parameters", "[coherence]") {
  CoherenceOptions o;
  o.dims = {16, 16, 16};
  o.radii = {1};
  o.layouts = {LayoutKind::bricked};
  o.samples = 10;
  const auto rows = coherence_study(o);
  const auto j = to_json(rows.at(0), o);
  CHECK(j.at("layout") == "bricked");
  CHECK(j.at("brick") == 8);
  CHECK(j.at("radius") == 1);
  CHECK(j.at("dims") == nlohmann::json({16, 16, 16}));
  CHECK(j.at("mean_distinct_lines_by_voxel_bytes").size() == o.voxel_bytes.size());
}

TEST_CASE("Distinct-line counts equal a set of every neighbour's line, for every layout and voxel size",
          "[coherence]") {
  // With dims of 2R+1 on every axis the only centre the study can draw is the middle voxel, so the
  // reference can rebuild each neighbourhood itself.
  constexpr uint32_t R = 5;
  CoherenceOptions o;
  o.dims = {2 * R + 1, 2 * R + 1, 2 * R + 1};
  o.radii = {1, 2, 3, 4, 5};
  o.voxel_bytes = {1, 2, 4, 16, 64, 256};
  o.line_bytes = 64;
  o.samples = 3;
  const auto rows = coherence_study(o);
  for (LayoutKind kind : kAllLayouts) {
    const Layout layout = Layout::make(kind, o.dims, o.brick);
    for (uint32_t r : o.radii)
      for (size_t vi = 0; vi < o.voxel_bytes.size(); ++vi) {
        std::set<uint64_t> lines;
        const int ir = int(r), c = int(R);
        for (int dz = -ir; dz <= ir; ++dz)
          for (int dy = -ir; dy <= ir; ++dy)
            for (int dx = -ir; dx <= ir; ++dx)
              if (dx * dx + dy * dy + dz * dz <= ir * ir)
                layout.visit([&](const auto& l) {
                  lines.insert(l.offset(uint32_t(c + dx), uint32_t(c + dy), uint32_t(c + dz)) *
                               o.voxel_bytes[vi] / o.line_bytes);
                });
        INFO(layout_name(kind) << " radius " << r << " voxel bytes " << o.voxel_bytes[vi]);
        CHECK(find(rows, kind, r).mean_lines[vi] == double(lines.size()));
      }
  }
}
