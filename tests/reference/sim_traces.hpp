// Structured and random address traces for the simulator tests.
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

#include "raycurve/random.hpp"
#include "raycurve/sim/trace.hpp"

namespace raycurve::sim::testing {

inline std::vector<Access> random_trace(size_t n, uint64_t span, uint64_t seed, double write_fraction = 0.2) {
  SplitMix64 r(seed);
  std::vector<Access> t;
  for (size_t i = 0; i < n; ++i)
    t.push_back({r.below(span), 1 + uint32_t(r.below(8)),
                 r.uniform() < write_fraction ? AccessKind::write : AccessKind::read});
  return t;
}

inline std::vector<Access> stream_trace(size_t lines, uint32_t line_bytes, int passes) {
  std::vector<Access> t;
  for (int p = 0; p < passes; ++p)
    for (size_t i = 0; i < lines; ++i) t.push_back({i * line_bytes, 4, AccessKind::read});
  return t;
}

// Lines `stride` bytes apart, cycled: with stride = sets * line they all fall into one set.
inline std::vector<Access> strided_trace(size_t count, uint64_t stride, int passes) {
  std::vector<Access> t;
  for (int p = 0; p < passes; ++p)
    for (size_t i = 0; i < count; ++i)
      t.push_back({0x100000 + i * stride, 4, (i + p) % 5 == 0 ? AccessKind::write : AccessKind::read});
  return t;
}

// Rays marching through a 64^3 float volume in scanline order, each sample reading a trilinear footprint.
inline std::vector<Access> ray_trace(size_t rays, uint64_t seed) {
  SplitMix64 r(seed);
  std::vector<Access> t;
  const int n = 64;
  for (size_t ray = 0; ray < rays; ++ray) {
    double px = r.uniform() * n, py = r.uniform() * n, pz = 0;
    const double dx = r.uniform() - 0.5, dy = r.uniform() - 0.5, dz = 1.0;
    while (pz < n - 1 && px >= 0 && py >= 0 && px < n - 1 && py < n - 1) {
      const int x = int(px), y = int(py), z = int(pz);
      for (int k = 0; k < 2; ++k)
        for (int j = 0; j < 2; ++j)
          for (int i = 0; i < 2; ++i)
            t.push_back({uint64_t(((z + k) * n + (y + j)) * n + (x + i)) * 4, 4, AccessKind::read});
      px += dx * 0.5, py += dy * 0.5, pz += dz * 0.5;
    }
  }
  return t;
}

// Accesses that straddle line boundaries.
inline std::vector<Access> unaligned_trace(size_t n, uint64_t seed) {
  SplitMix64 r(seed);
  std::vector<Access> t;
  for (size_t i = 0; i < n; ++i)
    t.push_back({r.below(1 << 16) * 7 + 61, 8 + uint32_t(r.below(120)),
                 i % 3 ? AccessKind::read : AccessKind::write});
  return t;
}

template <class Sim>
void replay(Sim& sim, const std::vector<Access>& t) {
  for (const Access& a : t)
    if (a.kind != AccessKind::instruction) sim.access(a.address, a.size, a.kind == AccessKind::write);
}

// Reads in batches of up to `batch` (AccessSink::reads; a batch ends where the read size changes), with
// the writes of the trace between them one at a time.
template <class Sim>
void replay_batched(Sim& sim, const std::vector<Access>& t, size_t batch) {
  std::vector<uint64_t> pending;
  uint32_t pending_size = 0;
  auto flush = [&] {
    sim.reads(pending.data(), pending.size(), pending_size);
    pending.clear();
  };
  for (const Access& a : t) {
    if (a.kind == AccessKind::instruction) continue;
    if (a.kind == AccessKind::write || a.size != pending_size || pending.size() == batch) flush();
    if (a.kind == AccessKind::write) {
      sim.access(a.address, a.size, true);
    } else {
      pending_size = a.size;
      pending.push_back(a.address);
    }
  }
  flush();
}

}  // namespace raycurve::sim::testing
