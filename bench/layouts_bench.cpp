// Footprint addressing cost per sample: the storage offsets of the 1, 8 or 64 voxels that a nearest,
// trilinear or tricubic filter reads at a random sample position, for each layout, on the brain's dims
// (128x128x84, not a power of two, so the compact curve storage is exercised). "footprint/..." uses the
// layouts' footprint method; "per_voxel/..." computes each voxel's offset on its own, for comparison.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "raycurve/layout.hpp"
#include "raycurve/random.hpp"

namespace {

using namespace raycurve;

constexpr Dims kDims{128, 128, 84};
constexpr size_t kSamples = 16384;

struct Pos {
  float x, y, z;
};

const std::vector<Pos>& positions() {
  static const std::vector<Pos> p = [] {
    SplitMix64 rng(11);
    std::vector<Pos> v(kSamples);
    for (Pos& q : v)
      q = {float(rng.uniform() * kDims.x), float(rng.uniform() * kDims.y), float(rng.uniform() * kDims.z)};
    return v;
  }();
  return p;
}

// The taps of an N-wide filter around a position, clamped to the volume (N = 1: nearest voxel).
template <int N>
Taps<N> taps_at(const Pos& p) {
  Taps<N> t;
  auto axis = [](float v, uint32_t dim, uint32_t* out) {
    const int base = N == 1 ? int(v) : int(std::floor(v - 0.5f)) - (N / 2 - 1);
    for (int i = 0; i < N; ++i) out[i] = uint32_t(std::clamp(base + i, 0, int(dim) - 1));
  };
  axis(p.x, kDims.x, t.x);
  axis(p.y, kDims.y, t.y);
  axis(p.z, kDims.z, t.z);
  return t;
}

template <class L, int N, bool kFootprint>
void run(benchmark::State& state) {
  const L layout(kDims);
  const auto& pos = positions();
  uint64_t out[N * N * N];
  for (auto _ : state) {
    uint64_t acc = 0;
    for (const Pos& p : pos) {
      const Taps<N> t = taps_at<N>(p);
      if constexpr (kFootprint) {
        layout.template footprint<N>(t, out);
      } else {
        for (int k = 0; k < N; ++k)
          for (int j = 0; j < N; ++j)
            for (int i = 0; i < N; ++i) out[i + N * j + N * N * k] = layout.offset(t.x[i], t.y[j], t.z[k]);
      }
      for (uint64_t o : out) acc += o;
    }
    benchmark::DoNotOptimize(acc);
  }
  state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(kSamples));
  state.counters["voxels_per_sample"] = N * N * N;
}

}  // namespace

#define RAYCURVE_LAYOUT_BENCH(L, name)                       \
  BENCHMARK(run<L, 1, true>)->Name("footprint/" name "/1");  \
  BENCHMARK(run<L, 2, true>)->Name("footprint/" name "/8");  \
  BENCHMARK(run<L, 4, true>)->Name("footprint/" name "/64"); \
  BENCHMARK(run<L, 2, false>)->Name("per_voxel/" name "/8"); \
  BENCHMARK(run<L, 4, false>)->Name("per_voxel/" name "/64");

RAYCURVE_LAYOUT_BENCH(ScanlineLayout, "scanline")
RAYCURVE_LAYOUT_BENCH(MortonLayout, "morton")
RAYCURVE_LAYOUT_BENCH(HilbertLayout, "hilbert")
RAYCURVE_LAYOUT_BENCH(BrickedLayout, "bricked")

BENCHMARK_MAIN();
