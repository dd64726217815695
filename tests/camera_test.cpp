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
}
