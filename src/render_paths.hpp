// The renderer's native and traced paths (Sampler, render_impl), internal to the renderer: render.cpp
// instantiates them for the build's target, and render_wide.cpp, compiled for x86-64-v4, for the native
// render on CPUs that have it (render_wide.hpp). Everything here is in an anonymous namespace: each file
// has its own copy.
#pragma once

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstring>
#include <mutex>
#include <thread>

#include "raycurve/error.hpp"
#include "raycurve/random.hpp"
#include "raycurve/render.hpp"
#include "raycurve/traced_loads.hpp"

namespace raycurve {

namespace {

// Filter weights for the fractional position t in [0, 1) of the four taps -1, 0, 1, 2.
void cubic_weights(Filter f, float t, float w[4]) {
  const float t2 = t * t, t3 = t2 * t;
  if (f == Filter::tricubic) {  // uniform cubic B-spline
    w[0] = (1 - 3 * t + 3 * t2 - t3) / 6;
    w[1] = (4 - 6 * t2 + 3 * t3) / 6;
    w[2] = (1 + 3 * t + 3 * t2 - 3 * t3) / 6;
    w[3] = t3 / 6;
  } else {  // Catmull-Rom
    w[0] = 0.5f * (-t + 2 * t2 - t3);
    w[1] = 0.5f * (2 - 5 * t2 + 3 * t3);
    w[2] = 0.5f * (t + 4 * t2 - 3 * t3);
    w[3] = 0.5f * (-t2 + t3);
  }
}

// A load policy that also takes each filter application's taps (FannedLoads, render.cpp) gets them
// before the taps are read.
template <class Mem, int N>
concept TakesTaps = requires(const Mem& m, const Taps<N>& t) {
  m.taps(t);
};

struct Sample {
  float value = 0;
  float g[3] = {0, 0, 0};  // interpolated precomputed gradient (rgba32f only)
};

template <class V, class L, class Mem>
class Sampler {
 public:
  Sampler(const Volume<V, L>& v, const Mem& mem, RenderStats& st)
      : vol_(v), d_(v.dims()), mem_(mem), st_(st) {}

  // One filter application at p (voxel coordinates).
  template <bool kChannels>
  Sample filter(Filter f, Vec3 p) {
    ++st_.filter_applications;
    const V* base = vol_.voxels();
    Sample s;
    auto add = [&](const V& v, float w) {
      s.value += w * VoxelTraits<V>::density(v);
      if constexpr (kChannels) {
        s.g[0] += w * v.gx;
        s.g[1] += w * v.gy;
        s.g[2] += w * v.gz;
      }
    };
    if (f == Filter::nearest) {
      const uint32_t x = clamp_index(std::floor(p.x + 0.5f), d_.x),
                     y = clamp_index(std::floor(p.y + 0.5f), d_.y),
                     z = clamp_index(std::floor(p.z + 0.5f), d_.z);
      ++st_.voxel_fetches;
      if constexpr (TakesTaps<Mem, 1>) mem_.taps(Taps<1>{{x}, {y}, {z}});
      add(mem_.data(base, vol_.layout().offset(x, y, z, layout_loads())), 1.0f);
      return s;
    }
    const float fx = std::floor(p.x), fy = std::floor(p.y), fz = std::floor(p.z);
    const float tx = p.x - fx, ty = p.y - fy, tz = p.z - fz;
    if (f == Filter::trilinear) {
      Taps<2> t;
      for (int i = 0; i < 2; ++i) {
        t.x[i] = clamp_index(fx + float(i), d_.x);
        t.y[i] = clamp_index(fy + float(i), d_.y);
        t.z[i] = clamp_index(fz + float(i), d_.z);
      }
      if constexpr (TakesTaps<Mem, 2>) mem_.taps(t);
      uint64_t off[8];
      vol_.layout().template footprint<2>(t, off, layout_loads());
      const float wx[2] = {1 - tx, tx}, wy[2] = {1 - ty, ty}, wz[2] = {1 - tz, tz};
      st_.voxel_fetches += 8;
      for (int k = 0; k < 2; ++k)
        for (int j = 0; j < 2; ++j)
          for (int i = 0; i < 2; ++i) add(mem_.data(base, off[i + 2 * j + 4 * k]), wx[i] * wy[j] * wz[k]);
      return s;
    }
    Taps<4> t;
    for (int i = 0; i < 4; ++i) {
      t.x[i] = clamp_index(fx + float(i - 1), d_.x);
      t.y[i] = clamp_index(fy + float(i - 1), d_.y);
      t.z[i] = clamp_index(fz + float(i - 1), d_.z);
    }
    if constexpr (TakesTaps<Mem, 4>) mem_.taps(t);
    uint64_t off[64];
    vol_.layout().template footprint<4>(t, off, layout_loads());
    float wx[4], wy[4], wz[4];
    cubic_weights(f, tx, wx);
    cubic_weights(f, ty, wy);
    cubic_weights(f, tz, wz);
    st_.voxel_fetches += 64;
    for (int k = 0; k < 4; ++k)
      for (int j = 0; j < 4; ++j)
        for (int i = 0; i < 4; ++i) add(mem_.data(base, off[i + 4 * j + 16 * k]), wx[i] * wy[j] * wz[k]);
    return s;
  }

 private:
  // The policy the layout's own lookups go through: a fanning policy's plain base (the layouts are built
  // for plain and traced loads alone).
  const auto& layout_loads() const {
    if constexpr (TakesTaps<Mem, 1>)
      return static_cast<const PlainLoads&>(mem_);
    else
      return mem_;
  }
  static uint32_t clamp_index(float v, uint32_t dim) {
    return v <= 0.0f ? 0u : v >= float(dim - 1) ? dim - 1 : uint32_t(v);
  }
  const Volume<V, L>& vol_;
  Dims d_;
  const Mem& mem_;
  RenderStats& st_;
};

Vec3 rotate_towards(Vec3 d, Vec3 target, float cos_a, float sin_a) {
  const Vec3 axis = cross(d, target);
  const float n = length(axis);
  if (n < 1e-6f) return d;  // already along the target (or opposite): no plane to turn in
  const Vec3 a = axis * (1.0f / n);
  return normalize(d * cos_a + cross(a, d) * sin_a);
}

Vec3 random_direction(SplitMix64& rng) {
  const float z = float(2.0 * rng.uniform() - 1.0), phi = float(6.283185307179586 * rng.uniform());
  const float r = std::sqrt(std::max(0.0f, 1 - z * z));
  return {r * std::cos(phi), r * std::sin(phi), z};
}

template <class V, class L, class Mem>
RenderResult render_impl(const Volume<V, L>& vol, const RenderOptions& o, const TransferFunction& tf,
                         const Mem& mem, int threads) {
  validate(o);
  const bool precomputed = o.gradient == GradientMode::precomputed;
  if (precomputed && VoxelTraits<V>::kFormat != VoxelFormat::rgba32f)
    throw InputError("gradient precomputed needs rgba32f voxels (density plus gradient)");
  const Dims d = vol.dims();
  const Camera cam = make_camera(d, o.camera, o.projection, o.width, o.height);
  const Vec3 lo{-0.5f, -0.5f, -0.5f}, hi{float(d.x) - 0.5f, float(d.y) - 0.5f, float(d.z) - 0.5f};
  // Opacity per step from opacity per voxel: 1 - (1 - a)^step, tabulated once, at a fixed alignment
  // (LookupAllocator) rather than on the stack, so that its lookups miss alike on every run.
  std::vector<Rgba, LookupAllocator<Rgba>> table(1024);
  for (int i = 0; i < 1024; ++i) {
    Rgba c = tf(float(i) / 1023.0f);
    c.a = 1.0f - std::pow(1.0f - std::min(c.a, 1.0f), o.step);
    table[size_t(i)] = c;
  }
  auto classify = [&table, &mem](float density) {
    const float x = std::clamp(density, 0.0f, 1.0f) * 1023.0f;
    const int i = int(x);
    const int j = std::min(i + 1, 1023);
    const float f = x - float(i);
    const Rgba p = mem.lookup(&table[size_t(i)]);
    const Rgba q = mem.lookup(&table[size_t(j)]);
    return Rgba{p.r + (q.r - p.r) * f, p.g + (q.g - p.g) * f, p.b + (q.b - p.b) * f, p.a + (q.a - p.a) * f};
  };
  const float cos_b = std::cos(o.bend_degrees * 3.14159265f / 180.0f),
              sin_b = std::sin(o.bend_degrees * 3.14159265f / 180.0f);
  const float diagonal =
      std::sqrt(float(d.x) * float(d.x) + float(d.y) * float(d.y) + float(d.z) * float(d.z));
  const uint64_t max_steps = std::min<uint64_t>(o.max_steps, uint64_t(4.0f * diagonal / o.step) + 2);

  RenderResult result;
  result.image = {o.width, o.height, std::vector<uint8_t>(size_t(o.width) * size_t(o.height) * 4, 0)};
  result.opacity.assign(size_t(o.width) * size_t(o.height), 0.0f);
  const int tiles_x = (o.width + 15) / 16, tiles_y = (o.height + 15) / 16;
  std::atomic<int> next_tile{0};
  std::vector<RenderStats> per_thread(static_cast<size_t>(threads));
  // The steps of a straight ray that the box clips to [t0, t1].
  auto straight_steps = [&o, max_steps](float t0, float t1) {
    return std::min(uint64_t(std::floor((t1 - t0) / o.step)) + 1, max_steps);
  };
  // Each tile's expected work (RenderProgress), counted only for a progress line: its rays' straight
  // steps through the volume, as shade_pixel takes them, and one for each ray.
  std::vector<uint64_t> tile_work;
  RenderProgress told;  // what the last call said; under told_mutex
  std::mutex told_mutex;
  if (o.progress) {
    tile_work.assign(size_t(tiles_x) * size_t(tiles_y), 0);
    for (int py = 0; py < o.height; ++py)
      for (int px = 0; px < o.width; ++px) {
        Vec3 origin, dir;
        primary_ray(cam, o.width, o.height, px, py, origin, dir);
        float t0, t1;
        uint64_t w = 1;
        if (clip_ray(origin, dir, lo, hi, t0, t1)) w += straight_steps(t0, t1);
        tile_work[size_t(py / 16) * size_t(tiles_x) + size_t(px / 16)] += w;
        told.work += w;
      }
    told.tiles = tile_work.size();
  }

  auto shade_pixel = [&](Sampler<V, L, Mem>& sampler, RenderStats& st, int px, int py) {
    Vec3 origin, dir;
    primary_ray(cam, o.width, o.height, px, py, origin, dir);
    ++st.rays;
    float t0, t1;
    float r = 0, g = 0, b = 0, a = 0;
    if (clip_ray(origin, dir, lo, hi, t0, t1)) {
      SplitMix64 rng(o.seed ^
                     (0x9e3779b97f4a7c15ULL * (uint64_t(py) * uint64_t(o.width) + uint64_t(px) + 1)));
      Vec3 p = origin + dir * t0;
      float index = 1.0f;  // refract: the refractive index at the previous sample
      const uint64_t steps = o.rays == RayModel::straight ? straight_steps(t0, t1) : max_steps;
      for (uint64_t i = 0; i < steps; ++i) {
        if (o.rays != RayModel::straight) {
          if (p.x < lo.x || p.y < lo.y || p.z < lo.z || p.x > hi.x || p.y > hi.y || p.z > hi.z) break;
        } else {
          p = origin + dir * (t0 + float(i) * o.step);
        }
        ++st.samples;
        const Sample s =
            precomputed
                ? sampler.template filter<VoxelTraits<V>::kFormat == VoxelFormat::rgba32f>(o.filter, p)
                : sampler.template filter<false>(o.filter, p);
        Rgba c = classify(s.value);
        auto central_gradient = [&] {
          const float gx = sampler.template filter<false>(o.filter, p + Vec3{1, 0, 0}).value -
                           sampler.template filter<false>(o.filter, p - Vec3{1, 0, 0}).value;
          const float gy = sampler.template filter<false>(o.filter, p + Vec3{0, 1, 0}).value -
                           sampler.template filter<false>(o.filter, p - Vec3{0, 1, 0}).value;
          const float gz = sampler.template filter<false>(o.filter, p + Vec3{0, 0, 1}).value -
                           sampler.template filter<false>(o.filter, p - Vec3{0, 0, 1}).value;
          return Vec3{gx, gy, gz} * 0.5f;
        };
        Vec3 grad{0, 0, 0};
        bool have_grad = false;
        if (o.gradient != GradientMode::none) {
          grad = precomputed ? Vec3{s.g[0], s.g[1], s.g[2]} : central_gradient();
          have_grad = true;
          const float gl = length(grad);
          if (gl > 1e-6f) {
            const float ndotl = std::fabs(dot(grad * (1.0f / gl), dir));
            const float k = 0.3f + 0.7f * ndotl;
            const float spec = 0.25f * std::pow(ndotl, 16.0f);
            c.r = std::min(1.0f, c.r * k + spec);
            c.g = std::min(1.0f, c.g * k + spec);
            c.b = std::min(1.0f, c.b * k + spec);
          }
        }
        const float w = (1.0f - a) * c.a;
        r += w * c.r;
        g += w * c.g;
        b += w * c.b;
        a += w;
        if (a >= o.termination) break;
        if (o.rays == RayModel::bent) {
          dir = rotate_towards(dir, {0, -1, 0}, cos_b, sin_b);
          p = p + dir * o.step;
        } else if (o.rays == RayModel::scatter) {
          if ((i + 1) % uint64_t(o.scatter_every) == 0) dir = random_direction(rng);
          p = p + dir * o.step;
        } else if (o.rays == RayModel::refract) {
          const float n = 1.0f + 0.5f * std::clamp(s.value, 0.0f, 1.0f);
          if (i > 0 && std::fabs(n - index) > 1e-4f) {
            if (!have_grad) grad = central_gradient();
            if (length(grad) > 1e-6f) {
              bool tir = false;
              dir = refract_direction(dir, grad, index, n, tir);
            }
          }
          index = n;
          p = p + dir * o.step;
        }
      }
    }
    auto q = [](float v) { return uint8_t(std::lround(std::clamp(v, 0.0f, 1.0f) * 255.0f)); };
    uint8_t* px_out = &result.image.rgba[(size_t(py) * size_t(o.width) + size_t(px)) * 4];
    px_out[0] = q(r);
    px_out[1] = q(g);
    px_out[2] = q(b);
    px_out[3] = q(a);
    result.opacity[size_t(py) * size_t(o.width) + size_t(px)] = a;
  };

  auto worker = [&](int id) {
    RenderStats& st = per_thread[size_t(id)];
    Sampler<V, L, Mem> sampler(vol, mem, st);
    for (int tile = next_tile++; tile < tiles_x * tiles_y; tile = next_tile++) {
      const int tx = tile % tiles_x, ty = tile / tiles_x;
      for (int py = ty * 16; py < std::min(o.height, ty * 16 + 16); ++py)
        for (int px = tx * 16; px < std::min(o.width, tx * 16 + 16); ++px) shade_pixel(sampler, st, px, py);
      if (o.progress) {  // counted only for it, one tile at a time (a lock a tile of 256 rays)
        const std::lock_guard<std::mutex> lock(told_mutex);
        ++told.tiles_done;
        told.work_done += tile_work[size_t(tile)];
        o.progress(told);
      }
    }
  };
  if (threads == 1) {
    worker(0);
  } else {
    std::vector<std::thread> pool;
    for (int i = 0; i < threads; ++i) pool.emplace_back(worker, i);
    for (auto& t : pool) t.join();
  }
  for (const RenderStats& s : per_thread) result.stats += s;
  return result;
}

}  // namespace

}  // namespace raycurve
