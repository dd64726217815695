// Renderer cost per sample for each layout and filter, single thread, native loads:
//   resident/<layout>/<filter>   a 64^3 float volume (1 MB: the L2 holds it): addressing cost alone
//   large/<layout>/<filter>      a 512^3 float volume (512 MB): the memory hierarchy's effect
// Each iteration renders one 64x64 orthographic view along a cube diagonal with straight rays and no
// early termination. Counter per_sample = time / samples. Target: on the resident volume, morton and
// hilbert at most 2x scanline per sample.
#include <benchmark/benchmark.h>

#include <cmath>
#include <map>
#include <memory>
#include <string>
#include <utility>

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
  for (auto _ : state) {
    const RenderResult r = render_volume(vol, o, tf());
    samples += r.stats.samples;
    benchmark::DoNotOptimize(r.image.rgba.data());
  }
  // Seconds per sample (printed with an SI prefix: "31n" is 31 ns).
  state.counters["per_sample"] =
      benchmark::Counter(double(samples), benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

}  // namespace

template <class L>
void register_layout(const char* name) {
  for (const auto& [size, n] : {std::pair{"resident", 64u}, std::pair{"large", 512u}})
    for (Filter f : {Filter::trilinear, Filter::tricubic})
      benchmark::RegisterBenchmark((std::string(size) + "/" + name + "/" + filter_name(f)).c_str(),
                                   [n = n, f](benchmark::State& s) { render_bench<L>(s, n, f); })
          ->Unit(benchmark::kMillisecond);
}

int main(int argc, char** argv) {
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
