#include "raycurve/camera.hpp"

#include <catch2/catch.hpp>

#include <cmath>

using namespace raycurve;

TEST_CASE("The 17 views are unit, distinct, and include the six axes", "[camera]") {
  int axes = 0;
  for (int i = 0; i < kCameraCount; ++i) {
    const Vec3 d = camera_direction(i);
    CHECK(length(d) == Approx(1.0f));
    for (int j = 0; j < i; ++j) CHECK(dot(d, camera_direction(j)) < 0.999f);
    const float m = std::max({std::fabs(d.x), std::fabs(d.y), std::fabs(d.z)});
    if (m == 1.0f) ++axes;
  }
  CHECK(axes == 6);
}

TEST_CASE("View bases stay orthonormal for every view, the poles included", "[camera]") {
  for (int i = 0; i < kCameraCount; ++i)
    for (Projection p : {Projection::orthographic, Projection::perspective}) {
      const Camera c = make_camera({128, 128, 84}, i, p, 64, 48);
      INFO("camera " << i);
      CHECK(length(c.right) == Approx(1.0f).margin(1e-5));
      CHECK(length(c.up) == Approx(1.0f).margin(1e-5));
      CHECK(std::fabs(dot(c.right, c.up)) < 1e-5f);
      CHECK(std::fabs(dot(c.right, c.forward)) < 1e-5f);
      CHECK(std::fabs(dot(c.up, c.forward)) < 1e-5f);
      Vec3 o, d;
      primary_ray(c, 64, 48, 31, 23, o, d);
      CHECK(length(d) == Approx(1.0f).margin(1e-5));
      CHECK(std::isfinite(o.x + o.y + o.z));
    }
  // Directions exactly along +-z, where up-vector constructions break.
  for (Vec3 n : {Vec3{0, 0, 1}, Vec3{0, 0, -1}, Vec3{0, 1, 0}, Vec3{0, -1, 0}}) {
    Vec3 u, v;
    orthonormal_basis(n, u, v);
    CHECK(std::fabs(dot(u, v)) < 1e-6f);
    CHECK(std::fabs(dot(u, n)) < 1e-6f);
    CHECK(length(cross(u, v) - n) < 1e-5f);
  }
}

TEST_CASE("Ray clipping is NaN-free for axis-parallel, on-plane, grazing and missing rays", "[camera]") {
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
}
