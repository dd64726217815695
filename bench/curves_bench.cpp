// Encoding and decoding cost of each curve: the same 65536 random points of a 128^3 volume per iteration.
// encode/hilbert_seed and decode/hilbert_seed are the plain transcription of the thesis's code (and its
// plain inverse); encode/hilbert is the state-table encoder. Targets (docs/measurements.md): fast Hilbert
// encode at least 20x the transcription and within 4x of Morton, measured in one run.
#include <benchmark/benchmark.h>

#include <vector>

#include "raycurve/curve.hpp"
#include "raycurve/random.hpp"

namespace {

using namespace raycurve;

// 128^3. The order is read at run time, as in the layouts, so the compiler cannot specialise the loops.
volatile unsigned g_order = 7;
constexpr size_t kPoints = 65536;

const std::vector<Coord3>& points() {
  static const std::vector<Coord3> pts = [] {
    SplitMix64 rng(2024);
    std::vector<Coord3> p(kPoints);
    for (Coord3& c : p) c = {uint32_t(rng.below(128)), uint32_t(rng.below(128)), uint32_t(rng.below(128))};
    return p;
  }();
  return pts;
}

template <class F>
void run_encode(benchmark::State& state, F encode_one) {
  const auto& pts = points();
  const unsigned order = g_order;
  for (auto _ : state) {
    uint64_t acc = 0;
    for (const Coord3& p : pts) acc += encode_one(p, order);
    benchmark::DoNotOptimize(acc);
  }
  state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(kPoints));
}

template <class Enc, class Dec>
void run_decode(benchmark::State& state, Enc encode_one, Dec decode_one) {
  const unsigned order = g_order;
  std::vector<uint64_t> idx;
  for (const Coord3& p : points()) idx.push_back(encode_one(p, order));
  for (auto _ : state) {
    uint32_t acc = 0;
    for (uint64_t i : idx) {
      const Coord3 c = decode_one(i, order);
      acc += c.x ^ c.y ^ c.z;
    }
    benchmark::DoNotOptimize(acc);
  }
  state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(kPoints));
}

auto scan_enc = [](Coord3 p, unsigned order) { return scanline_encode(p.x, p.y, p.z, order); };
auto morton_enc = [](Coord3 p, unsigned) { return morton_encode(p.x, p.y, p.z); };
auto morton_portable_enc = [](Coord3 p, unsigned) { return morton_encode_portable(p.x, p.y, p.z); };
auto hilbert_enc = [](Coord3 p, unsigned order) { return hilbert_encode(p.x, p.y, p.z, order); };
auto seed_enc = [](Coord3 p, unsigned order) { return hilbert_reference(p.x, p.y, p.z, order); };

void encode_scanline(benchmark::State& s) {
  run_encode(s, scan_enc);
}
void encode_morton(benchmark::State& s) {
  run_encode(s, morton_enc);
}
void encode_morton_portable(benchmark::State& s) {
  run_encode(s, morton_portable_enc);
}
void encode_hilbert(benchmark::State& s) {
  run_encode(s, hilbert_enc);
}
void encode_hilbert_seed(benchmark::State& s) {
  run_encode(s, seed_enc);
}

void decode_scanline(benchmark::State& s) {
  run_decode(s, scan_enc, [](uint64_t i, unsigned order) { return scanline_decode(i, order); });
}
void decode_morton(benchmark::State& s) {
  run_decode(s, morton_enc, [](uint64_t i, unsigned) { return morton_decode(i); });
}
void decode_morton_portable(benchmark::State& s) {
  run_decode(s, morton_enc, [](uint64_t i, unsigned) { return morton_decode_portable(i); });
}
void decode_hilbert(benchmark::State& s) {
  run_decode(s, hilbert_enc, [](uint64_t i, unsigned order) { return hilbert_decode(i, order); });
}
void decode_hilbert_seed(benchmark::State& s) {
  run_decode(s, hilbert_enc, [](uint64_t i, unsigned order) { return hilbert_reference_decode(i, order); });
}

}  // namespace

BENCHMARK(encode_scanline)->Name("encode/scanline");
BENCHMARK(encode_morton)->Name("encode/morton");
BENCHMARK(encode_morton_portable)->Name("encode/morton_portable");
BENCHMARK(encode_hilbert)->Name("encode/hilbert");
BENCHMARK(encode_hilbert_seed)->Name("encode/hilbert_seed");
BENCHMARK(decode_scanline)->Name("decode/scanline");
BENCHMARK(decode_morton)->Name("decode/morton");
BENCHMARK(decode_morton_portable)->Name("decode/morton_portable");
BENCHMARK(decode_hilbert)->Name("decode/hilbert");
BENCHMARK(decode_hilbert_seed)->Name("decode/hilbert_seed");

BENCHMARK_MAIN();
