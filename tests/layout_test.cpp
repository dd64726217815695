#include "raycurve/layout.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <string>
#include <vector>

#include "raycurve/error.hpp"
#include "raycurve/random.hpp"

using namespace raycurve;

namespace {

// Dims that are not powers of two, not cubes, thin, tiny, and the thesis's real sizes.
const std::vector<Dims> kDims = {{1, 1, 1},  {2, 2, 2},    {3, 5, 7},     {17, 9, 33},    {1, 1, 300},
                                 {64, 1, 3}, {31, 32, 33}, {100, 60, 20}, {128, 128, 84}, {65, 65, 65}};

std::string text(Dims d) {
  return std::to_string(d.x) + "x" + std::to_string(d.y) + "x" + std::to_string(d.z);
}

// The brute-force order of a curve layout: the cube's curve, cells outside the volume removed.
std::vector<Coord3> curve_order(Curve c, Dims d) {
  const unsigned order = enclosing_order(d);
  std::vector<Coord3> out;
  for (uint64_t i = 0; i < (uint64_t{1} << (3 * order)); ++i) {
    const Coord3 p = decode(c, i, order);
    if (p.x < d.x && p.y < d.y && p.z < d.z) out.push_back(p);
  }
  return out;
}

// The brute-force order of bricked: bricks in scanline order, voxels in scanline order inside each.
std::vector<Coord3> bricked_order(Dims d, uint32_t b) {
  std::vector<Coord3> out;
  for (uint32_t bz = 0; bz < d.z; bz += b)
    for (uint32_t by = 0; by < d.y; by += b)
      for (uint32_t bx = 0; bx < d.x; bx += b)
        for (uint32_t z = bz; z < std::min(d.z, bz + b); ++z)
          for (uint32_t y = by; y < std::min(d.y, by + b); ++y)
            for (uint32_t x = bx; x < std::min(d.x, bx + b); ++x) out.push_back({x, y, z});
  return out;
}

std::vector<Coord3> scanline_order(Dims d) {
  std::vector<Coord3> out;
  for (uint32_t z = 0; z < d.z; ++z)
    for (uint32_t y = 0; y < d.y; ++y)
      for (uint32_t x = 0; x < d.x; ++x) out.push_back({x, y, z});
  return out;
}

std::vector<Coord3> reference_order(LayoutKind k, Dims d, uint32_t brick) {
  switch (k) {
    case LayoutKind::scanline:
      return scanline_order(d);
    case LayoutKind::morton:
      return curve_order(Curve::morton, d);
    case LayoutKind::hilbert:
      return curve_order(Curve::hilbert, d);
    case LayoutKind::bricked:
      return bricked_order(d, brick);
  }
  return {};
}

template <int N>
Taps<N> clamped_taps(Dims d, int x0, int y0, int z0) {
  Taps<N> t;
  auto clamp = [](int v, uint32_t dim) { return uint32_t(std::clamp(v, 0, int(dim) - 1)); };
  for (int i = 0; i < N; ++i) {
    t.x[i] = clamp(x0 + i, d.x);
    t.y[i] = clamp(y0 + i, d.y);
    t.z[i] = clamp(z0 + i, d.z);
  }
  return t;
}

template <int N>
void check_footprints(const Layout& layout, uint64_t seed) {
  const Dims d = layout.dims();
  SplitMix64 rng(seed);
  size_t bad = 0;
  layout.visit([&](const auto& l) {
    uint64_t out[N * N * N];
    for (int trial = 0; trial < 3000; ++trial) {
      // Start one voxel outside the volume now and then so that clamping repeats taps at the faces.
      const int x0 = int(rng.below(d.x + 2)) - 1, y0 = int(rng.below(d.y + 2)) - 1,
                z0 = int(rng.below(d.z + 2)) - 1;
      const Taps<N> t = clamped_taps<N>(d, x0, y0, z0);
      l.template footprint<N>(t, out);
      for (int k = 0; k < N; ++k)
        for (int j = 0; j < N; ++j)
          for (int i = 0; i < N; ++i)
            if (out[i + N * j + N * N * k] != l.offset(t.x[i], t.y[j], t.z[k])) ++bad;
    }
  });
  INFO(layout.name() << " " << text(d) << " footprint " << N);
  CHECK(bad == 0);
}

}  // namespace

TEST_CASE("Each layout's offsets are exactly the reference order, dense and compact", "[layout]") {
  for (const Dims& d : kDims) {
    for (LayoutKind k : kAllLayouts) {
      for (uint32_t brick : {1u, 2u, 8u}) {
        if (k != LayoutKind::bricked && brick != 8) continue;
        const Layout layout = Layout::make(k, d, brick);
        const auto ref = reference_order(k, d, brick);
        REQUIRE(ref.size() == d.voxels());
        size_t bad = 0;
        for (uint64_t i = 0; i < ref.size(); ++i)
          if (layout.offset(ref[i].x, ref[i].y, ref[i].z) != i) ++bad;
        INFO(layout_name(k) << " " << text(d) << " brick " << brick);
        CHECK(bad == 0);
      }
    }
  }
}

TEST_CASE("Scanline and bricked invert their offsets", "[layout]") {
  for (const Dims& d : kDims) {
    const ScanlineLayout s(d);
    for (uint32_t brick : {1u, 4u, 8u, 16u}) {
      const BrickedLayout b(d, brick);
      size_t bad = 0;
      for (uint32_t z = 0; z < d.z; ++z)
        for (uint32_t y = 0; y < d.y; ++y)
          for (uint32_t x = 0; x < d.x; ++x) {
            if (b.coord(b.offset(x, y, z)) != Coord3{x, y, z}) ++bad;
            if (s.coord(s.offset(x, y, z)) != Coord3{x, y, z}) ++bad;
          }
      INFO(text(d) << " brick " << brick);
      CHECK(bad == 0);
    }
  }
}

TEST_CASE("Footprints equal per-voxel offsets for every layout, 2^3 and 4^3, at faces too", "[layout]") {
  for (const Dims& d : kDims) {
    for (LayoutKind k : kAllLayouts) {
      const Layout layout = Layout::make(k, d);
      check_footprints<1>(layout, 1);
      check_footprints<2>(layout, 2);
      check_footprints<4>(layout, 3);
    }
  }
}

TEST_CASE("Curve layouts of power-of-two cubes are the plain curves", "[layout]") {
  const Dims d{32, 32, 32};
  const MortonLayout m(d);
  const HilbertLayout h(d);
  SplitMix64 rng(9);
  for (int i = 0; i < 10000; ++i) {
    const uint32_t x = uint32_t(rng.below(32)), y = uint32_t(rng.below(32)), z = uint32_t(rng.below(32));
    REQUIRE(m.offset(x, y, z) == morton_encode(x, y, z));
    REQUIRE(h.offset(x, y, z) == hilbert_reference(x, y, z, 5));
  }
}

TEST_CASE("Index tables stay within 1% of the voxel data at one byte per voxel", "[layout]") {
  const std::vector<Dims> dims = {{64, 64, 64},    {128, 128, 84},  {128, 128, 64},
                                  {128, 128, 128}, {100, 100, 100}, {129, 129, 129},
                                  {256, 256, 33},  {65, 300, 70},   {512, 512, 512}};
  for (const Dims& d : dims) {
    for (LayoutKind k : kAllLayouts) {
      const Layout layout = Layout::make(k, d);
      INFO(layout.name() << " " << text(d) << ": " << layout.index_bytes() << " bytes");
      CHECK(double(layout.index_bytes()) <= 0.01 * double(d.voxels()));
    }
  }
}

TEST_CASE("Large and extreme dims work without large tables", "[layout]") {
  // A line of 2^21 voxels along x: order 21, almost every sub-cube empty or cut.
  const Dims line{1u << 21, 1, 1};
  for (LayoutKind k : kAllLayouts) {
    const Layout layout = Layout::make(k, line);
    CHECK(layout.index_bytes() <= 0.01 * double(line.voxels()));
    std::vector<uint64_t> seen;
    for (uint32_t x : {0u, 1u, 2u, 1000u, (1u << 20) + 3, (1u << 21) - 1})
      seen.push_back(layout.offset(x, 0, 0));
    for (uint64_t o : seen) CHECK(o < line.voxels());
    std::sort(seen.begin(), seen.end());
    CHECK(std::adjacent_find(seen.begin(), seen.end()) == seen.end());
  }
  const Dims max{1u << 21, 1u << 21, 1u << 21};
  CHECK(max.voxels() == uint64_t{1} << 63);
  const ScanlineLayout s(max);
  CHECK(s.offset((1u << 21) - 1, (1u << 21) - 1, (1u << 21) - 1) == (uint64_t{1} << 63) - 1);
  const BrickedLayout b(max, 8);
  CHECK(b.coord(b.offset(12345, 2000000, 7)) == Coord3{12345, 2000000, 7});
}

TEST_CASE("Bad dims and bricks are refused with the axis or value named", "[layout]") {
  CHECK_THROWS_WITH(Layout::make(LayoutKind::scanline, {0, 4, 4}), Catch::Contains("x axis is zero"));
  CHECK_THROWS_WITH(Layout::make(LayoutKind::morton, {4, 0, 4}), Catch::Contains("y axis is zero"));
  CHECK_THROWS_WITH(Layout::make(LayoutKind::hilbert, {4, 4, (1u << 21) + 1}),
                    Catch::Contains("z axis exceeds"));
  CHECK_THROWS_AS(Layout::make(LayoutKind::bricked, {4, 4, 4}, 6), InputError);
  CHECK_THROWS_AS(Layout::make(LayoutKind::bricked, {4, 4, 4}, 0), InputError);
  CHECK(enclosing_order({1, 1, 1}) == 0);
  CHECK(enclosing_order({2, 1, 1}) == 1);
  CHECK(enclosing_order({128, 128, 84}) == 7);
  CHECK(enclosing_order({129, 1, 1}) == 8);
}

TEST_CASE("Layout names round trip", "[layout]") {
  for (LayoutKind k : kAllLayouts) CHECK(parse_layout_kind(layout_name(k)) == k);
  CHECK_FALSE(parse_layout_kind("zorder").has_value());
}
