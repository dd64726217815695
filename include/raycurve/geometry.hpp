// Small value types and the robust pieces of math the renderer stands on: vectors, a NaN-free ray/box
// clip, an orthonormal basis from one direction.
#pragma once

#include <algorithm>
#include <cmath>

namespace raycurve {

struct Vec3 {
  float x = 0, y = 0, z = 0;
  constexpr Vec3 operator+(Vec3 o) const { return {x + o.x, y + o.y, z + o.z}; }
  constexpr Vec3 operator-(Vec3 o) const { return {x - o.x, y - o.y, z - o.z}; }
  constexpr Vec3 operator*(float s) const { return {x * s, y * s, z * s}; }
  constexpr Vec3 operator-() const { return {-x, -y, -z}; }
  constexpr float operator[](int i) const { return i == 0 ? x : i == 1 ? y : z; }
};
constexpr float dot(Vec3 a, Vec3 b) {
  return a.x * b.x + a.y * b.y + a.z * b.z;
}
constexpr Vec3 cross(Vec3 a, Vec3 b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline float length(Vec3 v) {
  return std::sqrt(dot(v, v));
}
inline Vec3 normalize(Vec3 v) {
  const float l = length(v);
  return l > 0 ? v * (1.0f / l) : Vec3{0, 0, 0};
}

// An orthonormal basis (u, v) completing unit vector n (Duff et al. 2017, "Building an orthonormal basis,
// revisited"): no special case, no division by a small number, whatever the direction, poles included.
inline void orthonormal_basis(Vec3 n, Vec3& u, Vec3& v) {
  const float sign = std::copysign(1.0f, n.z);
  const float a = -1.0f / (sign + n.z);
  const float b = n.x * n.y * a;
  u = {1.0f + sign * n.x * n.x * a, sign * b, -sign * n.x};
  v = {b, sign + n.y * n.y * a, -n.y};
}

// Clips the ray o + t d to the box [lo, hi]; returns false when it misses. Axis-parallel rays (a zero
// component) are handled without dividing: inside the slab they are unconstrained on that axis, outside
// they miss, so no 0 * inf (NaN) ever appears, not even for origins on a slab plane.
inline bool clip_ray(Vec3 o, Vec3 d, Vec3 lo, Vec3 hi, float& t0, float& t1) {
  t0 = 0.0f;
  t1 = INFINITY;
  for (int a = 0; a < 3; ++a) {
    const float oa = o[a], da = d[a];
    if (da == 0.0f) {
      if (oa < lo[a] || oa > hi[a]) return false;
      continue;
    }
    float tn = (lo[a] - oa) / da, tf = (hi[a] - oa) / da;
    if (tn > tf) std::swap(tn, tf);
    t0 = std::max(t0, tn);
    t1 = std::min(t1, tf);
    if (t0 > t1) return false;
  }
  return t1 > t0;
}

}  // namespace raycurve
