#include "raycurve/geometry.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <vector>

#include "raycurve/random.hpp"

using namespace raycurve;

namespace {

// A direction uniform on the sphere.
Vec3 random_direction(SplitMix64& r) {
  const double z = 2 * r.uniform() - 1, phi = 2 * M_PI * r.uniform(), s = std::sqrt(1 - z * z);
  return {float(s * std::cos(phi)), float(s * std::sin(phi)), float(z)};
}

// The slab clip in double precision: the reference clip_ray is held against.
bool clip_reference(Vec3 o, Vec3 d, Vec3 lo, Vec3 hi, double& t0, double& t1) {
  t0 = 0, t1 = INFINITY;
  for (int a = 0; a < 3; ++a) {
    const double oa = o[a], da = d[a];
    if (da == 0) {
      if (oa < lo[a] || oa > hi[a]) return false;
      continue;
    }
    double tn = (lo[a] - oa) / da, tf = (hi[a] - oa) / da;
    if (tn > tf) std::swap(tn, tf);
    t0 = std::max(t0, tn), t1 = std::min(t1, tf);
  }
  return t1 > t0;
}

}  // namespace

TEST_CASE("Orthonormal bases are orthonormal and right-handed for every direction, the poles included",
          "[geometry]") {
  std::vector<Vec3> directions = {{0, 0, 1},
                                  {0, 0, -1},
                                  {0, 1, 0},
                                  {0, -1, 0},
                                  {1, 0, 0},
                                  {-1, 0, 0},
                                  {1, 0, -0.0f},  // a signed zero picks the other branch
                                  normalize({1e-4f, 0, -1}),
                                  normalize({0, 1e-7f, -1}),  // n.z rounds to -1 with a component beside it
                                  normalize({1e-7f, 1e-7f, 1}),
                                  normalize({1, 1, 1})};
  SplitMix64 r(17);
  for (int i = 0; i < 20000; ++i) directions.push_back(random_direction(r));
  for (const Vec3 n : directions) {
    INFO("n = " << n.x << ", " << n.y << ", " << n.z);
    Vec3 u, v;
    orthonormal_basis(n, u, v);
    REQUIRE(std::isfinite(u.x + u.y + u.z + v.x + v.y + v.z));
    CHECK(length(u) == Approx(1.0f).margin(2e-6));
    CHECK(length(v) == Approx(1.0f).margin(2e-6));
    CHECK(std::fabs(dot(u, v)) < 2e-6f);
    CHECK(std::fabs(dot(u, n)) < 2e-6f);
    CHECK(std::fabs(dot(v, n)) < 2e-6f);
    CHECK(length(cross(u, v) - n) < 1e-5f);
  }
}

TEST_CASE("Ray clipping is NaN-free for axis-parallel, on-plane, grazing and missing rays", "[geometry]") {
  const Vec3 lo{-0.5f, -0.5f, -0.5f}, hi{9.5f, 9.5f, 9.5f};
  float t0, t1;
  REQUIRE(clip_ray({-5, 4, 4}, {1, 0, 0}, lo, hi, t0, t1));
  CHECK(t0 == Approx(4.5f));
  CHECK(t1 == Approx(14.5f));
  // Origin exactly on a slab plane with a zero direction component on that axis: 0 * inf would be NaN.
  REQUIRE(clip_ray({-5, -0.5f, 4}, {1, 0, 0}, lo, hi, t0, t1));
  CHECK(std::isfinite(t0));
  CHECK(std::isfinite(t1));
  CHECK_FALSE(clip_ray({-5, -0.6f, 4}, {1, 0, 0}, lo, hi, t0, t1));  // just outside: a miss
  CHECK_FALSE(clip_ray({-5, 20, 4}, normalize({1, 0.1f, 0}), lo, hi, t0, t1));
  // Grazing an edge: touching in a single point is a miss (empty interval), never NaN.
  const bool edge = clip_ray({-0.5f, -10.5f, 4}, normalize({0, 1, 0}), lo, hi, t0, t1);
  if (edge) CHECK(std::isfinite(t1 - t0));
  CHECK_FALSE(clip_ray({20, 20, 20}, {1, 0, 0}, lo, hi, t0, t1));  // pointing away
  // From inside, the interval starts at the origin.
  REQUIRE(clip_ray({4, 4, 4}, normalize({1, 2, 3}), lo, hi, t0, t1));
  CHECK(t0 == 0.0f);
  // A direction component far below the others (a denormal): no NaN, the axis barely constrains.
  REQUIRE(clip_ray({-5, 4, 4}, {1, 1e-40f, 0}, lo, hi, t0, t1));
  CHECK(t0 == Approx(4.5f));
  CHECK(t1 == Approx(14.5f));
}

TEST_CASE("Ray clipping agrees with a double-precision clip on random rays", "[geometry]") {
  const Vec3 lo{-0.5f, -0.5f, -0.5f}, hi{9.5f, 63.5f, 20.5f};
  SplitMix64 r(5);
  int hits = 0, compared = 0;
  for (int i = 0; i < 50000; ++i) {
    Vec3 o{float(-20 + 100 * r.uniform()), float(-20 + 100 * r.uniform()), float(-20 + 100 * r.uniform())};
    Vec3 d = random_direction(r);
    // A quarter of the rays parallel to an axis plane, some of them starting on a face's plane.
    if (r.below(4) == 0) {
      const int axis = int(r.below(3));
      (axis == 0 ? d.x : axis == 1 ? d.y : d.z) = 0;
      d = normalize(d);
      if (r.below(2) == 0) (axis == 0 ? o.x : axis == 1 ? o.y : o.z) = r.below(2) ? lo[axis] : hi[axis];
    }
    float t0, t1;
    double r0, r1;
    const bool hit = clip_ray(o, d, lo, hi, t0, t1), ref = clip_reference(o, d, lo, hi, r0, r1);
    INFO("ray " << i);
    if (hit) {
      ++hits;
      CHECK(std::isfinite(t0));
      CHECK(std::isfinite(t1));
      CHECK(t0 >= 0.0f);
      CHECK(t0 < t1);
    }
    // Where the interval is not a graze, float and double agree on it.
    if (ref && r1 - r0 > 1e-3) {
      ++compared;
      REQUIRE(hit);
      CHECK(t0 == Approx(r0).margin(1e-4).epsilon(1e-5));
      CHECK(t1 == Approx(r1).margin(1e-4).epsilon(1e-5));
    } else if (!ref) {
      CHECK_FALSE(hit);
    }
  }
  CHECK(hits > 2000);  // 4202 of these rays hit, every one compared
  CHECK(compared > 2000);
}

TEST_CASE("Normalising zero and tiny vectors gives a unit vector or zero never NaN", "[geometry]") {
  CHECK(length(normalize({0, 0, 0})) == 0.0f);
  for (float s : {1e-10f, 1e-19f, 1e-25f, 1e-30f, 1e-38f, 1e-45f, 1e30f, 3e38f}) {
    INFO("scale " << s);
    const Vec3 n = normalize({s, -s, s});
    REQUIRE(std::isfinite(n.x + n.y + n.z));
    const float l = length(n);
    CHECK((l == 0.0f || l == Approx(1.0f).margin(1e-6)));
  }
}
