#include "raycurve/curve.hpp"

#include <catch2/catch.hpp>

#include <cstdlib>
#include <vector>

#include "raycurve/random.hpp"

using namespace raycurve;

namespace {

unsigned manhattan(Coord3 a, Coord3 b) {
  auto d = [](uint32_t p, uint32_t q) { return p > q ? p - q : q - p; };
  return d(a.x, b.x) + d(a.y, b.y) + d(a.z, b.z);
}

// A million seeded random points, orders 1..21, with the corner 2^order-1 on every axis among them.
struct RandomPoint {
  Coord3 p;
  unsigned order;
};
std::vector<RandomPoint> random_points() {
  std::vector<RandomPoint> pts;
  pts.reserve(1000000);
  SplitMix64 rng(42);
  for (unsigned order = 1; order <= kMaxOrder; ++order) {
    const uint32_t max = (1u << order) - 1;
    pts.push_back({{max, max, max}, order});
    pts.push_back({{0, 0, 0}, order});
    pts.push_back({{max, 0, max}, order});
  }
  pts.push_back({{kMaxCoord, kMaxCoord, kMaxCoord}, kMaxOrder});
  while (pts.size() < 1000000) {
    const unsigned order = 1 + unsigned(rng.below(kMaxOrder));
    const uint64_t n = uint64_t{1} << order;
    pts.push_back({{uint32_t(rng.below(n)), uint32_t(rng.below(n)), uint32_t(rng.below(n))}, order});
  }
  return pts;
}

}  // namespace

TEST_CASE("Hilbert reproduces the thesis's worked example: (3,1,2) at order 2 is 20", "[curve][hilbert]") {
  CHECK(hilbert_reference(3, 1, 2, 2) == 20);
  CHECK(hilbert_encode(3, 1, 2, 2) == 20);
  CHECK(hilbert_decode(20, 2) == Coord3{3, 1, 2});
}

TEST_CASE("Hilbert's first level matches the Index column of the thesis's Figure 2.4", "[curve][hilbert]") {
  // Rows of Figure 2.4: (x, y, z) -> index.
  const struct {
    uint32_t x, y, z;
    uint64_t index;
  } rows[] = {{0, 0, 0, 0}, {0, 1, 0, 7}, {1, 0, 0, 3}, {1, 1, 0, 4},
              {0, 0, 1, 1}, {0, 1, 1, 6}, {1, 0, 1, 2}, {1, 1, 1, 5}};
  for (const auto& r : rows) {
    CHECK(hilbert_reference(r.x, r.y, r.z, 1) == r.index);
    CHECK(hilbert_encode(r.x, r.y, r.z, 1) == r.index);
  }
}

TEST_CASE("Figure 2.4's first row disagrees with the code: octant 000 swaps y and z", "[curve][hilbert]") {
  // After (0,0,0) at the top level the code swaps y and z; "change x, y" (the figure) would give another
  // order of the first octant. Point (0,1,0) at order 2: with y<->z it reads as (0,0,1) at level 0 ->
  // digit 1.
  CHECK(hilbert_reference(0, 1, 0, 2) == 1);
  CHECK(hilbert_reference(0, 0, 1, 2) == 7);
}

TEST_CASE("Every curve is a bijection with exact round trips on all points up to order 6", "[curve]") {
  for (unsigned order = 1; order <= 6; ++order) {
    const uint32_t n = 1u << order;
    const uint64_t cells = uint64_t{n} * n * n;
    for (Curve c : {Curve::scanline, Curve::morton, Curve::hilbert}) {
      std::vector<char> seen(cells, 0);
      bool ok = true;
      for (uint32_t z = 0; z < n; ++z)
        for (uint32_t y = 0; y < n; ++y)
          for (uint32_t x = 0; x < n; ++x) {
            const uint64_t i = encode(c, {x, y, z}, order);
            if (i >= cells || seen[i] || decode(c, i, order) != Coord3{x, y, z})
              ok = false;
            else
              seen[i] = 1;
          }
      INFO(curve_name(c) << " order " << order);
      CHECK(ok);
    }
  }
}

TEST_CASE("Fast Hilbert equals the thesis's code on every point up to order 6", "[curve][hilbert]") {
  for (unsigned order = 1; order <= 6; ++order) {
    const uint32_t n = 1u << order;
    size_t mismatches = 0;
    for (uint32_t z = 0; z < n; ++z)
      for (uint32_t y = 0; y < n; ++y)
        for (uint32_t x = 0; x < n; ++x) {
          const uint64_t ref = hilbert_reference(x, y, z, order);
          if (hilbert_encode(x, y, z, order) != ref || hilbert_decode(ref, order) != Coord3{x, y, z} ||
              hilbert_reference_decode(ref, order) != Coord3{x, y, z})
            ++mismatches;
        }
    INFO("order " << order);
    CHECK(mismatches == 0);
  }
}

TEST_CASE("A million random points up to order 21: fast == reference, round trips, both Morton paths",
          "[curve]") {
  const auto pts = random_points();
  size_t hilbert_bad = 0, morton_bad = 0, bmi2_bad = 0, scan_bad = 0;
  const bool bmi2 = cpu_has_bmi2();
  for (const auto& [p, order] : pts) {
    const uint64_t ref = hilbert_reference(p.x, p.y, p.z, order);
    if (hilbert_encode(p.x, p.y, p.z, order) != ref || hilbert_decode(ref, order) != p ||
        hilbert_reference_decode(ref, order) != p || ref >> (3 * order) != 0)
      ++hilbert_bad;
    const uint64_t m = morton_encode_portable(p.x, p.y, p.z);
    if (morton_decode_portable(m) != p || morton_encode(p.x, p.y, p.z) != m || morton_decode(m) != p)
      ++morton_bad;
#if defined(RAYCURVE_X86)
    if (bmi2 && (morton_encode_bmi2(p.x, p.y, p.z) != m || morton_decode_bmi2(m) != p)) ++bmi2_bad;
#endif
    if (scanline_decode(scanline_encode(p.x, p.y, p.z, order), order) != p) ++scan_bad;
  }
  CHECK(hilbert_bad == 0);
  CHECK(morton_bad == 0);
  CHECK(bmi2_bad == 0);
  CHECK(scan_bad == 0);
  if (!bmi2) WARN("this CPU has no BMI2: only the portable Morton path was tested");
}

TEST_CASE("Morton interleaves x into bit 0, y into bit 1, z into bit 2 of each group", "[curve][morton]") {
  CHECK(morton_encode(1, 0, 0) == 1);
  CHECK(morton_encode(0, 1, 0) == 2);
  CHECK(morton_encode(0, 0, 1) == 4);
  CHECK(morton_encode(2, 0, 0) == 8);
  CHECK(morton_encode_portable(kMaxCoord, 0, 0) == 0x1249249249249249ULL);
  CHECK(morton_encode_portable(kMaxCoord, kMaxCoord, kMaxCoord) == 0x7fffffffffffffffULL);
  CHECK(morton_decode_portable(0x7fffffffffffffffULL) == Coord3{kMaxCoord, kMaxCoord, kMaxCoord});
}

TEST_CASE("Scanline runs x fastest", "[curve][scanline]") {
  CHECK(scanline_encode(1, 0, 0, 3) == 1);
  CHECK(scanline_encode(0, 1, 0, 3) == 8);
  CHECK(scanline_encode(0, 0, 1, 3) == 64);
  CHECK(scanline_encode(kMaxCoord, kMaxCoord, kMaxCoord, kMaxOrder) == 0x7fffffffffffffffULL);
}

TEST_CASE("Consecutive Hilbert indices are face neighbours over whole cubes up to order 7",
          "[curve][hilbert]") {
  for (unsigned order = 1; order <= 7; ++order) {
    const uint64_t cells = uint64_t{1} << (3 * order);
    Coord3 prev = hilbert_decode(0, order);
    CHECK(prev == Coord3{0, 0, 0});
    size_t jumps = 0;
    for (uint64_t i = 1; i < cells; ++i) {
      const Coord3 cur = hilbert_decode(i, order);
      if (manhattan(prev, cur) != 1) ++jumps;
      prev = cur;
    }
    INFO("order " << order);
    CHECK(jumps == 0);
  }
}

TEST_CASE("Consecutive Hilbert indices are face neighbours on random stretches at order 21",
          "[curve][hilbert]") {
  SplitMix64 rng(7);
  const uint64_t cells = uint64_t{1} << 63;
  size_t jumps = 0;
  for (int stretch = 0; stretch < 200; ++stretch) {
    uint64_t start = rng.below(cells - 5000);
    if (stretch == 0) start = cells - 5000;  // the end of the curve
    Coord3 prev = hilbert_decode(start, kMaxOrder);
    CHECK(hilbert_reference(prev.x, prev.y, prev.z, kMaxOrder) == start);
    for (uint64_t i = start + 1; i < start + 5000; ++i) {
      const Coord3 cur = hilbert_decode(i, kMaxOrder);
      if (manhattan(prev, cur) != 1) ++jumps;
      prev = cur;
    }
  }
  CHECK(jumps == 0);
}

TEST_CASE("The state table has the 24 orientations of the thesis curve", "[curve][hilbert]") {
  CHECK(detail::kHilbert.state_count == 24);
  // Each state's one-level encoding is a permutation of the 8 digits.
  for (int s = 0; s < detail::kHilbert.state_count; ++s) {
    unsigned mask = 0;
    for (unsigned o = 0; o < 8; ++o) mask |= 1u << (detail::kHilbert.enc1[size_t(s * 8) + o] & 7);
    CHECK(mask == 0xffu);
  }
}
