#include "raycurve/camera.hpp"

#include <cmath>

namespace raycurve {

Vec3 camera_direction(int index) {
  static const std::array<Vec3, kCameraCount> dirs = [] {
    std::array<Vec3, kCameraCount> d{};
    int i = 0;
    for (Vec3 axis :
         {Vec3{1, 0, 0}, Vec3{-1, 0, 0}, Vec3{0, 1, 0}, Vec3{0, -1, 0}, Vec3{0, 0, 1}, Vec3{0, 0, -1}})
      d[size_t(i++)] = axis;
    for (int s = 0; s < 8; ++s)
      d[size_t(i++)] = normalize({s & 1 ? -1.0f : 1.0f, s & 2 ? -1.0f : 1.0f, s & 4 ? -1.0f : 1.0f});
    for (Vec3 f : {Vec3{1, 1, 0}, Vec3{0, 1, 1}, Vec3{1, 0, 1}}) d[size_t(i++)] = normalize(f);
    return d;
  }();
  return dirs[size_t(((index % kCameraCount) + kCameraCount) % kCameraCount)];
}

Camera make_camera(const Dims& d, int index, Projection projection, int width, int height) {
  Camera c;
  c.projection = projection;
  const Vec3 centre{(float(d.x) - 1) * 0.5f, (float(d.y) - 1) * 0.5f, (float(d.z) - 1) * 0.5f};
  const float radius =
      0.5f * std::sqrt(float(d.x) * float(d.x) + float(d.y) * float(d.y) + float(d.z) * float(d.z));
  c.forward = camera_direction(index);
  orthonormal_basis(c.forward, c.right, c.up);
  const float aspect = float(width) / float(height);
  if (projection == Projection::orthographic) {
    c.eye = centre - c.forward * (2.0f * radius);
    c.half_height = radius;
    c.half_width = radius * aspect;
  } else {
    const float fov_half = 0.35f;  // about 40 degrees of view
    const float distance = radius / std::sin(fov_half);
    c.eye = centre - c.forward * distance;
    c.half_height = std::tan(fov_half);
    c.half_width = c.half_height * aspect;
  }
  return c;
}

void primary_ray(const Camera& c, int width, int height, int px, int py, Vec3& origin, Vec3& direction) {
  const float sx = (2.0f * (float(px) + 0.5f) / float(width) - 1.0f) * c.half_width;
  const float sy = (1.0f - 2.0f * (float(py) + 0.5f) / float(height)) * c.half_height;
  if (c.projection == Projection::orthographic) {
    origin = c.eye + c.right * sx + c.up * sy;
    direction = c.forward;
  } else {
    origin = c.eye;
    direction = normalize(c.forward + c.right * sx + c.up * sy);
  }
}

}  // namespace raycurve
