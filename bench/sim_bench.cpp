// Simulator speed, in accesses per second, on ray-like traces (image order, scattered, and a real traced
// render) through raycurve::sim, the plain C design and the reference simulator of the tests; the one-pass
// sweep; set sampling with its error; and trace parsing. What each benchmark measures, and the targets
// read from them: docs/simulator.md, "Benchmarks".
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include "raycurve/error.hpp"
#include "raycurve/random.hpp"
#include "raycurve/render.hpp"
#include "raycurve/sim/hierarchy.hpp"
#include "raycurve/sim/sweep.hpp"
#include "raycurve/sim/trace.hpp"
#include "raycurve/transfer.hpp"
#include "raycurve/volume_io.hpp"
#include "reference_sim.hpp"

namespace {

using namespace raycurve::sim;

constexpr int kN = 128;

void footprint(std::vector<uint64_t>& t, double px, double py, double pz) {
  const int x = int(px), y = int(py), z = int(pz);
  for (int k = 0; k < 2; ++k)
    for (int j = 0; j < 2; ++j)
      for (int i = 0; i < 2; ++i) t.push_back(uint64_t(((z + k) * kN + (y + j)) * kN + (x + i)) * 4);
}

const std::vector<uint64_t>& image_order() {
  static const std::vector<uint64_t> t = [] {
    std::vector<uint64_t> tr;
    const double dir[3] = {0.3, 0.2, 0.93};
    for (int v = 0; v < 96; ++v)
      for (int u = 0; u < 96; ++u)
        for (double px = 8 + u, py = 8 + v, pz = 0; pz < kN - 1 && px < kN - 1 && py < kN - 1;
             px += dir[0] * 0.5, py += dir[1] * 0.5, pz += dir[2] * 0.5)
          footprint(tr, px, py, pz);
    return tr;
  }();
  return t;
}

const std::vector<uint64_t>& scattered() {
  static const std::vector<uint64_t> t = [] {
    std::vector<uint64_t> tr;
    raycurve::SplitMix64 r(3);
    for (int ray = 0; ray < 1500; ++ray) {
      double px = r.uniform() * kN, py = r.uniform() * kN;
      const double dx = r.uniform() - 0.5, dy = r.uniform() - 0.5;
      for (double pz = 0; pz < kN - 1 && px >= 0 && py >= 0 && px < kN - 1 && py < kN - 1;
           px += dx * 0.5, py += dy * 0.5, pz += 0.5)
        footprint(tr, px, py, pz);
    }
    return tr;
  }();
  return t;
}

// Keeps the addresses of a traced render.
class Recorder final : public AccessSink {
 public:
  void access(uint64_t address, uint32_t, bool) override { addresses.push_back(address); }
  std::vector<uint64_t> addresses;
};

// A real render's voxel fetches: the brain (or the engine where the brain file is not installed), Hilbert
// layout, float voxels, tricubic filter with central-difference gradients, camera 0, 32x32 rays.
const std::vector<uint64_t>& rendered() {
  static const std::vector<uint64_t> t = [] {
    raycurve::ScalarField field;
    std::string scene = "brain";
    try {
      field = raycurve::load_scene(scene);
    } catch (const raycurve::InputError&) {
      scene = "engine";
      field = raycurve::load_scene(scene);
    }
    raycurve::RenderOptions o;
    o.filter = raycurve::Filter::tricubic;
    o.gradient = raycurve::GradientMode::central;
    o.width = o.height = 32;
    Recorder r;
    raycurve::render_field(field, raycurve::LayoutKind::hilbert, 8, raycurve::VoxelFormat::f32, o,
                           raycurve::TransferFunction::for_scene(scene),
                           raycurve::trace_into(&r, raycurve::TraceScope::voxels));
    return r.addresses;
  }();
  return t;
}

enum class Trace { image, scattered, rendered };

const std::vector<uint64_t>& trace_of(Trace t) {
  return t == Trace::scattered ? scattered() : t == Trace::rendered ? rendered() : image_order();
}

template <class Sim>
void feed(Sim& sim, const std::vector<uint64_t>& trace) {
  for (uint64_t a : trace) sim.access(a, 4, false);
  benchmark::DoNotOptimize(&sim);
}

// The same through the batch interface, in batches of 256 as the renderer's traced loads send them.
template <class Sim>
void feed_batches(Sim& sim, const std::vector<uint64_t>& trace) {
  for (size_t i = 0; i < trace.size(); i += 256)
    sim.reads(&trace[i], std::min<size_t>(256, trace.size() - i), 4);
  benchmark::DoNotOptimize(&sim);
}

// One access at a time, or in batches.
template <class Sim>
void feed(Sim& sim, const std::vector<uint64_t>& trace, bool batches) {
  if (batches)
    feed_batches(sim, trace);
  else
    feed(sim, trace);
}

void items(benchmark::State& state, const std::vector<uint64_t>& trace) {
  state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(trace.size()));
}

// The common design of a plain C cache simulator: per set an array of tags kept in recency order, a
// linear search, and on every access the array shifted to bring the line to the front.
class PlainLru {
 public:
  PlainLru(uint64_t size, uint32_t ways, uint32_t line) : ways_(ways), sets_(size / line / ways) {
    tags_.assign(sets_ * ways_, ~uint64_t{0});
  }
  bool access(uint64_t line) {
    uint64_t* set = &tags_[(line % sets_) * ways_];
    uint32_t w = 0;
    while (w < ways_ && set[w] != line) ++w;
    const bool hit = w < ways_;
    if (!hit) w = ways_ - 1;  // the last one is the least recent: it goes
    for (uint32_t i = w; i > 0; --i) set[i] = set[i - 1];
    set[0] = line;
    return hit;
  }
  uint64_t misses = 0;
  const uint64_t* tags() const { return tags_.data(); }
  uint64_t sets() const { return sets_; }
  uint32_t ways() const { return ways_; }

 private:
  uint32_t ways_;
  uint64_t sets_;
  std::vector<uint64_t> tags_;
};

// Two levels, LRU, non-inclusive, reads only: the configuration of the speed target.
struct PlainHierarchy {
  PlainLru l1{48 * 1024, 12, 64}, l2{1024 * 1024, 8, 64};
  void access(uint64_t address, uint32_t size, bool) {
    for (uint64_t l = address / 64; l <= (address + size - 1) / 64; ++l)
      if (!l1.access(l)) {
        ++l1.misses;
        if (!l2.access(l)) ++l2.misses;
      }
  }
};

std::vector<LevelSpec> l1_l2(const std::string& policy) {
  return {parse_level_spec("L1=48K:12:64:" + policy), parse_level_spec("L2=1M:8:64:" + policy)};
}

// raycurve::sim without the miss classification, fed one access at a time or in batches.
void simulate_unclassified(const std::vector<LevelSpec>& levels, const std::vector<uint64_t>& t,
                           bool batches) {
  HierarchyOptions o;
  o.classify_misses = false;
  Hierarchy sim(levels, o);
  feed(sim, t, batches);
}

void plain_lru(benchmark::State& state, Trace trace) {
  for (auto _ : state) {
    PlainHierarchy sim;
    feed(sim, trace_of(trace));
  }
  items(state, trace_of(trace));
}

void reference_lru(benchmark::State& state) {
  HierarchyOptions o;
  o.classify_misses = false;
  for (auto _ : state) {
    reference::Hierarchy sim(l1_l2("lru"), o);
    feed(sim, image_order());
  }
  items(state, image_order());
}

void hierarchy(benchmark::State& state, const char* policy, bool classify, Trace trace, bool batches) {
  HierarchyOptions o;
  o.classify_misses = classify;
  for (auto _ : state) {
    Hierarchy sim(l1_l2(policy), o);
    feed(sim, trace_of(trace), batches);
  }
  items(state, trace_of(trace));
}

void sweep_thesis(benchmark::State& state, const char* sizes, Trace trace, bool batches) {
  const SweepSpec spec = parse_sweep(std::string("sizes=") + sizes + ",ways=1,2,4,line=16");
  for (auto _ : state) {
    LruSweep sweep(spec);
    feed(sweep, trace_of(trace), batches);
  }
  items(state, trace_of(trace));
  state.counters["configurations"] = double(spec.sizes.size() * spec.ways.size());
}

void sweep_one_config(benchmark::State& state, Trace trace, bool batches) {
  const std::vector<LevelSpec> one = {parse_level_spec("c=32K:4:16")};
  for (auto _ : state) simulate_unclassified(one, trace_of(trace), batches);
  items(state, trace_of(trace));
}

void sweep_one_set_count(benchmark::State& state) {
  const SweepSpec spec = parse_sweep("sizes=32K,ways=4,line=16");
  for (auto _ : state) {
    LruSweep sweep(spec);
    feed(sweep, image_order());
  }
  items(state, image_order());
}

void sample(benchmark::State& state, Trace trace, bool batches) {
  const std::vector<uint64_t>& t = trace_of(trace);
  HierarchyOptions o;
  o.classify_misses = false;
  Hierarchy full(l1_l2("lru"), o);
  feed(full, t);
  o.sample_every = uint32_t(state.range(0));
  LevelStats l1{}, l2{};
  for (auto _ : state) {
    Hierarchy sim(l1_l2("lru"), o);
    feed(sim, t, batches);
    l1 = sim.stats(0);
    l2 = sim.stats(1);
  }
  auto err = [](uint64_t est, uint64_t exact) {
    return exact ? std::abs(double(est) - double(exact)) / double(exact) : 0.0;
  };
  state.counters["l1_error"] = err(l1.misses, full.stats(0).misses);
  state.counters["l2_error"] = err(l2.misses, full.stats(1).misses);
  items(state, t);
}

// The first 2 M accesses of the image-order trace as a din text or a binary trace.
std::string trace_text(TraceFormat format) {
  const std::vector<uint64_t>& t = image_order();
  const size_t n = std::min<size_t>(t.size(), 2'000'000);
  std::ostringstream out;
  if (format == TraceFormat::bin) {
    BinWriter w(out);
    for (size_t i = 0; i < n; ++i) w.access(t[i], 4, false);
  } else {
    DinWriter w(out);
    for (size_t i = 0; i < n; ++i) w.access(t[i], 4, false);
  }
  return out.str();
}

// The parsers as TraceReader runs them, into a vector that keeps its capacity (a fresh one each time
// would measure the kernel's page faults).
void parse(benchmark::State& state, TraceFormat format) {
  const std::string text = trace_text(format);
  const char* const begin = text.data();
  const char* const end = begin + text.size();
  std::vector<Access> out;
  uint64_t accesses = 0;
  for (auto _ : state) {
    // In blocks of at most TraceReader::kMaxAccesses, each handed on before the next is parsed.
    accesses = 0;
    detail::BinParser bin{"t.bin"};
    detail::DinParser din{"t.din"};
    for (const char* p = format == TraceFormat::bin ? begin + kBinMagic.size() : begin; p != end;) {
      out.clear();
      p = format == TraceFormat::bin
              ? bin.run(p, end, true, uint64_t(p - begin), out, TraceReader::kMaxAccesses)
              : din.run(p, end, true, out, TraceReader::kMaxAccesses);
      accesses += out.size();
      benchmark::DoNotOptimize(out.data());
    }
  }
  state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(accesses));
  state.counters["bytes_per_access"] = double(text.size()) / double(accesses);
}

// The two speed targets of the simulator, each measured as the ratio a's time / b's time of two runs made
// back to back in one iteration (which goes first alternates), so that the machine's drift, which reaches
// 1.5x within minutes here, cancels: the counters are the median of the per-iteration ratios, the two
// medians of time (ms), the target (the ratio at most, or at least, that), and met (1 or 0); with the
// number of accesses, each side's rate in M accesses/s (from its median time) for targets stated as rates.
// A third run `c` (a bound, say), where given, follows the two in each iteration: its median time is
// c_ms and the median of a's time over its, a_over_c. Before the first iteration each side runs once
// untimed, so that no iteration pays for first touches (the trace's pages, the allocator's first
// mappings of large blocks).
template <class A, class B, class C = std::nullptr_t>
void paired(benchmark::State& state, A&& a, B&& b, bool at_most, double target, uint64_t accesses,
            C&& c = nullptr) {
  using clock = std::chrono::steady_clock;
  const auto timed = [](auto& f) {
    const auto t0 = clock::now();
    f();
    return std::chrono::duration<double>(clock::now() - t0).count();
  };
  constexpr bool with_c = !std::is_same_v<std::decay_t<C>, std::nullptr_t>;
  a();
  b();
  if constexpr (with_c) c();
  std::vector<double> ta, tb, tc, ratios, over_c;
  for (auto _ : state) {
    double x, y;
    if (ta.size() % 2 == 0) {
      x = timed(a);
      y = timed(b);
    } else {
      y = timed(b);
      x = timed(a);
    }
    ta.push_back(x), tb.push_back(y), ratios.push_back(x / y);
    if constexpr (with_c) {
      const double z = timed(c);
      tc.push_back(z), over_c.push_back(x / z);
    }
    state.SetIterationTime(x + y);
  }
  const auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 0.0 : v[v.size() / 2];
  };
  if constexpr (with_c) {
    state.counters["c_ms"] = median(tc) * 1e3;
    state.counters["a_over_c"] = median(over_c);
  }
  const double ratio = median(ratios);
  state.counters["ratio"] = ratio;
  state.counters["a_ms"] = median(ta) * 1e3;
  state.counters["b_ms"] = median(tb) * 1e3;
  state.counters["target"] = target;
  state.counters["met"] = (at_most ? ratio <= target : ratio >= target) ? 1 : 0;
  state.counters["a_M_per_s"] = double(accesses) / median(ta) * 1e-6;
  state.counters["b_M_per_s"] = double(accesses) / median(tb) * 1e-6;
}

// Lines of `line` bytes that differ from the line of the access before: what the sweep runs through its
// stacks (repeats skip them).
uint64_t new_lines(const std::vector<uint64_t>& t, uint32_t line) {
  uint64_t n = 0, last = ~uint64_t{0};
  for (uint64_t a : t) {
    n += a / line != last ? 1 : 0;
    last = a / line;
  }
  return n;
}

// What a simulator that looks up every access does at the least: compare its line with the first entry
// of its set. This loop does only that, over the L1 tags that the plain design leaves after the
// trace (so the comparisons come out as in a run), with no update, no miss handling and no second
// level, branch-free (skipping repeats with a branch measured slower), and a mask where the plain design
// divides (its 64 sets are a power of two). Returns how many compared equal.
__attribute__((noinline)) uint64_t check_only(const std::vector<uint64_t>& t, const uint64_t* tags,
                                              uint64_t set_mask, uint32_t ways) {
  uint64_t first = 0;
  for (uint64_t a : t) {
    const uint64_t line = a >> 6;
    first += tags[(line & set_mask) * ways] == line ? 1 : 0;
  }
  return first;
}

// "At least 5x the accesses per second of a plain C simulator of the common design": a = the plain
// design (one access at a time, as such simulators are fed), b = raycurve::sim lru, L1=48K:12:64 +
// L2=1M:8:64; ratio = plain time / raycurve time, target 5 or more. c = check_only() above: a_over_c,
// the plain design's time over that loop's, is the most that any simulator comparing each access with
// its set could reach were every update, miss and level below free.
void target_vs_plain(benchmark::State& state, Trace trace, bool batches) {
  const std::vector<uint64_t>& t = trace_of(trace);
  const std::vector<LevelSpec> levels = l1_l2("lru");
  PlainHierarchy after;
  feed(after, t);
  uint64_t first = 0;
  paired(
      state,
      [&] {
        PlainHierarchy sim;
        feed(sim, t);
      },
      [&] { simulate_unclassified(levels, t, batches); }, false, 5.0, t.size(),
      [&] { first += check_only(t, after.l1.tags(), after.l1.sets() - 1, after.l1.ways()); });
  benchmark::DoNotOptimize(first);
}

// "The thesis sweep (8 sizes x 3 associativities) must cost at most 2x one configuration": a = the sweep,
// b = one of its configurations (32K, 4 ways, 16-byte lines) alone in the hierarchy, both fed the same
// way; ratio = sweep time / one configuration's, target 2 or less. sweep_ns_per_new_line is the sweep's
// time for each line it runs through its stacks (the accesses that are not repeats of the line before);
// stack_visits_per_access how many lookups in some set count's stacks it makes per access.
void target_sweep(benchmark::State& state, const char* sizes, Trace trace, bool batches) {
  const SweepSpec spec = parse_sweep(std::string("sizes=") + sizes + ",ways=1,2,4,line=16");
  const std::vector<uint64_t>& t = trace_of(trace);
  const std::vector<LevelSpec> one = {parse_level_spec("c=32K:4:16")};
  uint64_t visits = 0;  // the same in every iteration
  paired(
      state,
      [&] {
        LruSweep sweep(spec);
        feed(sweep, t, batches);
        benchmark::DoNotOptimize(sweep.results());
        visits = sweep.stack_visits();
      },
      [&] { simulate_unclassified(one, t, batches); }, true, 2.0, t.size());
  const double sweep_ms = state.counters["a_ms"];
  state.counters["sweep_ns_per_new_line"] = sweep_ms * 1e6 / double(new_lines(t, 16));
  // The work behind the ratio: lookups in some set count's stacks per access, where the configuration
  // alone looks up each access once.
  state.counters["stack_visits_per_access"] = double(visits) / double(t.size());
}

// The same target against each of the sweep's configurations in turn, since "one configuration" does not
// say which and they differ in cost (the small ones miss and move often, the large ones seldom): each
// iteration times the sweep and all 30 configurations alone (1K..512K x 1, 2, 4 ways, 16-byte lines),
// fed the same way. Per configuration the median over iterations; then the sweep's time over the
// cheapest configuration's (ratio_cheapest), the median configuration's (ratio_median) and the dearest
// one's (ratio_dearest), with their sizes and ways, and over all 30 run one after another
// (ratio_all_alone: what the one pass saves), and the rank of target/sweep_2x's configuration.
void target_sweep_each(benchmark::State& state, Trace trace, bool batches) {
  const SweepSpec spec = parse_sweep("sizes=1K..512K,ways=1,2,4,line=16");
  const std::vector<uint64_t>& t = trace_of(trace);
  struct Config {
    uint64_t size;
    uint32_t ways;
    std::vector<LevelSpec> levels;
    std::vector<double> seconds;
  };
  std::vector<Config> configs;
  for (uint64_t size : spec.sizes)
    for (uint32_t ways : spec.ways)
      configs.push_back({size,
                         ways,
                         {parse_level_spec("c=" + std::to_string(size) + ":" + std::to_string(ways) + ":16")},
                         {}});
  using clock = std::chrono::steady_clock;
  const auto timed = [](auto&& f) {
    const auto t0 = clock::now();
    f();
    return std::chrono::duration<double>(clock::now() - t0).count();
  };
  std::vector<double> sweep_seconds;
  for (auto _ : state) {
    // The sweep first in even iterations and last in odd ones, the configurations in turn between.
    const auto sweep = [&] {
      sweep_seconds.push_back(timed([&] {
        LruSweep sw(spec);
        feed(sw, t, batches);
        benchmark::DoNotOptimize(sw.results());
      }));
    };
    const bool sweep_first = sweep_seconds.size() % 2 == 0;
    if (sweep_first) sweep();
    double total = 0;
    for (Config& c : configs) {
      c.seconds.push_back(timed([&] { simulate_unclassified(c.levels, t, batches); }));
      total += c.seconds.back();
    }
    if (!sweep_first) sweep();
    state.SetIterationTime(total + sweep_seconds.back());
  }
  const auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 0.0 : v[v.size() / 2];
  };
  std::vector<std::pair<double, const Config*>> by_cost;
  double all = 0;
  for (const Config& c : configs) {
    by_cost.push_back({median(c.seconds), &c});
    all += by_cost.back().first;
  }
  std::sort(by_cost.begin(), by_cost.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
  const double sweep_s = median(sweep_seconds);
  const auto reading = [&](const char* name, const std::pair<double, const Config*>& c) {
    state.counters[std::string("ratio_") + name] = sweep_s / c.first;
    state.counters[std::string(name) + "_ms"] = c.first * 1e3;
    state.counters[std::string(name) + "_size_K"] = double(c.second->size) / 1024;
    state.counters[std::string(name) + "_ways"] = c.second->ways;
  };
  reading("cheapest", by_cost.front());
  reading("median", by_cost[by_cost.size() / 2]);
  reading("dearest", by_cost.back());
  state.counters["ratio_all_alone"] = sweep_s / all;
  // Where target/sweep_2x's configuration (32K, 4 ways) ranks, 1 the cheapest.
  for (size_t i = 0; i < by_cost.size(); ++i)
    if (by_cost[i].second->size == 32 * 1024 && by_cost[i].second->ways == 4)
      state.counters["rank_of_32K_4"] = double(i + 1);
  state.counters["sweep_ms"] = sweep_s * 1e3;
  state.counters["target"] = 2.0;
}

}  // namespace

BENCHMARK_CAPTURE(plain_lru, image, Trace::image)->Name("plain_c/lru")->Unit(benchmark::kMillisecond);
BENCHMARK(reference_lru)->Name("reference/lru")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(hierarchy, lru, "lru", false, Trace::image, false)
    ->Name("hierarchy/lru")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(hierarchy, lru_batches, "lru", false, Trace::image, true)
    ->Name("hierarchy/lru/batches")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(hierarchy, plru, "plru", false, Trace::image, false)
    ->Name("hierarchy/plru")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(hierarchy, plru_batches, "plru", false, Trace::image, true)
    ->Name("hierarchy/plru/batches")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(hierarchy, plru_rendered_batches, "plru", false, Trace::rendered, true)
    ->Name("hierarchy/plru/rendered/batches")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(hierarchy, random_rendered_batches, "random", false, Trace::rendered, true)
    ->Name("hierarchy/random/rendered/batches")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(hierarchy, fifo, "fifo", false, Trace::image, false)
    ->Name("hierarchy/fifo")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(hierarchy, random, "random", false, Trace::image, false)
    ->Name("hierarchy/random")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(hierarchy, classified, "lru", true, Trace::image, false)
    ->Name("hierarchy/lru_classified")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(hierarchy, classified_batches, "lru", true, Trace::image, true)
    ->Name("hierarchy/lru_classified/batches")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(hierarchy, classified_rendered_batches, "lru", true, Trace::rendered, true)
    ->Name("hierarchy/lru_classified/rendered/batches")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(plain_lru, scattered, Trace::scattered)
    ->Name("plain_c/lru/scattered")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(hierarchy, scattered, "lru", false, Trace::scattered, false)
    ->Name("hierarchy/lru/scattered")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(plain_lru, rendered, Trace::rendered)
    ->Name("plain_c/lru/rendered")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(hierarchy, rendered, "lru", false, Trace::rendered, false)
    ->Name("hierarchy/lru/rendered")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(hierarchy, rendered_batches, "lru", false, Trace::rendered, true)
    ->Name("hierarchy/lru/rendered/batches")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(sweep_thesis, one, "1K..512K", Trace::image, false)
    ->Name("sweep/thesis")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(sweep_thesis, eight, "1K..128K", Trace::image, false)
    ->Name("sweep/thesis_8_sizes")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(sweep_one_config, one, Trace::image, false)
    ->Name("sweep/one_config")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(sweep_thesis, batches, "1K..512K", Trace::image, true)
    ->Name("sweep/thesis/batches")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(sweep_thesis, eight_batches, "1K..128K", Trace::image, true)
    ->Name("sweep/thesis_8_sizes/batches")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(sweep_one_config, batches, Trace::image, true)
    ->Name("sweep/one_config/batches")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(sweep_thesis, rendered, "1K..512K", Trace::rendered, false)
    ->Name("sweep/thesis/rendered")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(sweep_one_config, rendered, Trace::rendered, false)
    ->Name("sweep/one_config/rendered")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(sweep_thesis, rendered_batches, "1K..512K", Trace::rendered, true)
    ->Name("sweep/thesis/rendered/batches")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(sweep_one_config, rendered_batches, Trace::rendered, true)
    ->Name("sweep/one_config/rendered/batches")
    ->Unit(benchmark::kMillisecond);
// The targets' fixed iteration counts, or one where RAYCURVE_BENCH_SMOKE is set in the environment
// (bench/smoke.py, which checks that every benchmark runs, not what it measures).
static int target_iterations(int n) {
  const char* smoke = std::getenv("RAYCURVE_BENCH_SMOKE");
  return smoke && *smoke ? 1 : n;
}
// The targets: 9 paired iterations each.
#define RAYCURVE_TARGET(fn, name, ...)   \
  BENCHMARK_CAPTURE(fn, x, __VA_ARGS__)  \
      ->Name(name)                       \
      ->Iterations(target_iterations(9)) \
      ->UseManualTime()                  \
      ->Unit(benchmark::kMillisecond)
RAYCURVE_TARGET(target_vs_plain, "target/5x_plain/image", Trace::image, false);
RAYCURVE_TARGET(target_vs_plain, "target/5x_plain/image/batches", Trace::image, true);
RAYCURVE_TARGET(target_vs_plain, "target/5x_plain/scattered", Trace::scattered, false);
RAYCURVE_TARGET(target_vs_plain, "target/5x_plain/rendered", Trace::rendered, false);
RAYCURVE_TARGET(target_vs_plain, "target/5x_plain/rendered/batches", Trace::rendered, true);
RAYCURVE_TARGET(target_sweep, "target/sweep_2x/image", "1K..512K", Trace::image, false);
RAYCURVE_TARGET(target_sweep, "target/sweep_2x/image/batches", "1K..512K", Trace::image, true);
RAYCURVE_TARGET(target_sweep, "target/sweep_2x/image_8_sizes", "1K..128K", Trace::image, false);
RAYCURVE_TARGET(target_sweep, "target/sweep_2x/image_8_sizes/batches", "1K..128K", Trace::image, true);
RAYCURVE_TARGET(target_sweep, "target/sweep_2x/rendered", "1K..512K", Trace::rendered, false);
RAYCURVE_TARGET(target_sweep, "target/sweep_2x/rendered/batches", "1K..512K", Trace::rendered, true);
// Three iterations: each times 31 runs of the trace.
#define RAYCURVE_TARGET_EACH(name, ...)                \
  BENCHMARK_CAPTURE(target_sweep_each, x, __VA_ARGS__) \
      ->Name(name)                                     \
      ->Iterations(target_iterations(3))               \
      ->UseManualTime()                                \
      ->Unit(benchmark::kMillisecond)
RAYCURVE_TARGET_EACH("target/sweep_2x/each/image", Trace::image, false);
RAYCURVE_TARGET_EACH("target/sweep_2x/each/image/batches", Trace::image, true);
RAYCURVE_TARGET_EACH("target/sweep_2x/each/rendered", Trace::rendered, false);
RAYCURVE_TARGET_EACH("target/sweep_2x/each/rendered/batches", Trace::rendered, true);
BENCHMARK(sweep_one_set_count)->Name("sweep/one_set_count")->Unit(benchmark::kMillisecond);
// The sampled fractions: 1 (the full run), 1/4, 1/16, 1/64.
static void fractions(benchmark::internal::Benchmark* b) {
  for (int n : {1, 4, 16, 64}) b->Arg(n);
  b->Unit(benchmark::kMillisecond);
}
BENCHMARK_CAPTURE(sample, image, Trace::image, false)->Name("sample")->Apply(fractions);
BENCHMARK_CAPTURE(sample, batches, Trace::image, true)->Name("sample/batches")->Apply(fractions);
BENCHMARK_CAPTURE(sample, rendered_batches, Trace::rendered, true)
    ->Name("sample/rendered/batches")
    ->Apply(fractions);
BENCHMARK_CAPTURE(parse, din, TraceFormat::din)->Name("trace/din")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(parse, bin, TraceFormat::bin)->Name("trace/bin")->Unit(benchmark::kMillisecond);

int main(int argc, char** argv) {
  image_order();  // build the traces before any timing
  scattered();
  rendered();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
