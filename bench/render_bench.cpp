// Renderer cost per sample for each layout and filter, single thread, native loads:
//   resident/<layout>/<filter>   a 64^3 float volume (1 MB: the L2 holds it): addressing cost alone
//   large/<layout>/<filter>      a 512^3 float volume (512 MB): the memory hierarchy's effect
// Each iteration renders one 64x64 orthographic view along a cube diagonal with straight rays and no
// early termination. Counter per_sample = time / samples; hw_<event>/sample and sw_<event>/sample are the
// counters (bench_counters.hpp; hardware where the machine has a PMU, the label says why not), and
// sim_L1/sample, sim_L2/sample the simulator's misses for the same render through this machine's caches.
// sample/native_trilinear against sample/plain_array_trilinear checks that the Native memory policy adds
// nothing to plain loads. Target: on the resident volume, morton and hilbert at most 2x scanline per sample.
#include <benchmark/benchmark.h>

#include <cmath>
#include <map>
#include <memory>
#include <string>
#include <utility>

#include "bench_counters.hpp"
#include "raycurve/render.hpp"

namespace {

using namespace raycurve;

ScalarField make_field(uint32_t n) {
  ScalarField f;
  f.dims = {n, n, n};
  f.name = "bench";
  f.values.resize(f.dims.voxels());
  for (uint32_t z = 0; z < n; ++z)
    for (uint32_t y = 0; y < n; ++y)
      for (uint32_t x = 0; x < n; ++x) {
        const float u = float(x) / float(n), v = float(y) / float(n), w = float(z) / float(n);
        f.values[x + uint64_t(n) * (y + uint64_t(n) * z)] =
            0.5f + 0.5f * std::sin(12 * u) * std::cos(9 * v) * std::sin(7 * w);
      }
  return f;
}

const TransferFunction& tf() {
  static const TransferFunction t({{0.0f, {0.2f, 0.2f, 0.2f, 0.002f}}, {1.0f, {1, 1, 1, 0.004f}}});
  return t;
}

template <class L>
void render_bench(benchmark::State& state, uint32_t n, Filter filter) {
  static std::map<uint32_t, std::unique_ptr<ScalarField>> fields;
  auto& f = fields[n];
  if (!f) f = std::make_unique<ScalarField>(make_field(n));
  const Volume<float, L> vol(*f, L(f->dims));
  RenderOptions o;
  o.width = o.height = 64;
  o.camera = 6;
  o.filter = filter;
  o.termination = 1.0f;
  o.step = n > 64 ? 4.0f : 0.5f;
  uint64_t samples = 0;
  raycurve::bench::BenchCounters counters;
  counters.start();
  for (auto _ : state) {
    const RenderResult r = render_volume(vol, o, tf());
    samples += r.stats.samples;
    benchmark::DoNotOptimize(r.image.rgba.data());
  }
  counters.stop();
  counters.report(state, double(samples));
  // The simulator's misses for one render of the same view, per sample, beside the measured ones.
  const double one_render = samples ? double(samples) / double(state.iterations()) : 0.0;
  raycurve::bench::BenchCounters::predict(
      state, one_render, [&](sim::AccessSink& sink) { render_volume(vol, o, tf(), trace_into(&sink)); });
  // Seconds per sample (printed with an SI prefix: "31n" is 31 ns).
  state.counters["per_sample"] =
      benchmark::Counter(double(samples), benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

}  // namespace

// Native memory costs nothing: the renderer's trilinear reconstruction (sample_density, through the Native
// policy and the scanline layout) against the same arithmetic written by hand on a plain array.
struct Positions {
  std::vector<Vec3> p;
};
const Positions& positions() {
  static const Positions pos = [] {
    Positions out;
    uint64_t s = 7;
    auto u = [&s] {
      s = s * 6364136223846793005ULL + 1442695040888963407ULL;
      return float(s >> 40) / float(1 << 24);
    };
    for (int i = 0; i < 16384; ++i) out.p.push_back({u() * 62.0f, u() * 62.0f, u() * 62.0f});
    return out;
  }();
  return pos;
}

void sample_native(benchmark::State& state) {
  const ScalarField f = make_field(64);
  const Volume<float, ScanlineLayout> vol(f, ScanlineLayout(f.dims));
  for (auto _ : state) {
    float acc = 0;
    for (const Vec3& p : positions().p) acc += sample_density(vol, Filter::trilinear, p);
    benchmark::DoNotOptimize(acc);
  }
  state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(positions().p.size()));
}

void sample_plain(benchmark::State& state) {
  const ScalarField f = make_field(64);
  const float* v = f.values.data();
  for (auto _ : state) {
    float acc = 0;
    for (const Vec3& p : positions().p) {
      const int x = int(p.x), y = int(p.y), z = int(p.z);
      const float tx = p.x - float(x), ty = p.y - float(y), tz = p.z - float(z);
      auto at = [&](int i, int j, int k) { return v[(x + i) + 64 * ((y + j) + 64 * (z + k))]; };
      const float c00 = at(0, 0, 0) * (1 - tx) + at(1, 0, 0) * tx,
                  c10 = at(0, 1, 0) * (1 - tx) + at(1, 1, 0) * tx;
      const float c01 = at(0, 0, 1) * (1 - tx) + at(1, 0, 1) * tx,
                  c11 = at(0, 1, 1) * (1 - tx) + at(1, 1, 1) * tx;
      acc += (c00 * (1 - ty) + c10 * ty) * (1 - tz) + (c01 * (1 - ty) + c11 * ty) * tz;
    }
    benchmark::DoNotOptimize(acc);
  }
  state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(positions().p.size()));
}

template <class L>
void register_layout(const char* name) {
  for (const auto& [size, n] : {std::pair{"resident", 64u}, std::pair{"large", 512u}})
    for (Filter f : {Filter::trilinear, Filter::tricubic})
      benchmark::RegisterBenchmark((std::string(size) + "/" + name + "/" + filter_name(f)).c_str(),
                                   [n = n, f](benchmark::State& s) { render_bench<L>(s, n, f); })
          ->Unit(benchmark::kMillisecond);
}

int main(int argc, char** argv) {
  benchmark::RegisterBenchmark("sample/native_trilinear", sample_native);
  benchmark::RegisterBenchmark("sample/plain_array_trilinear", sample_plain);
  register_layout<ScanlineLayout>("scanline");
  register_layout<MortonLayout>("morton");
  register_layout<HilbertLayout>("hilbert");
  register_layout<BrickedLayout>("bricked");
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
