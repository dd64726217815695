// Differential fuzzing of the cache simulator: the bytes choose a hierarchy (policies, set counts that are
// not powers of two, fully associative levels, line sizes that differ between levels, two or three
// levels), an inclusion mode, miss classification, set sampling and a batch length, then a trace of
// reads, writes and instruction fetches of any size, over a small region (so that sets collide) or near
// the top of the address space. The fast hierarchy, fed one access at a time and in batches of reads (the
// paths with the top level's hits in a loop, four reads at a time, the fused miss path and the deferred
// classification), must count exactly what the plain reference simulator of the tests counts; and the
// one-pass LRU sweep, fed both ways, must count the same both ways, and give each of a fifth of its
// configurations (a different fifth as the batch length changes) the misses of that configuration
// simulated alone.
//
// Input: byte 0 inclusion (bits 0-1), classification (bit 2), sampling (bits 3-5), sweep line (bit 6),
// trace repeated twice (bit 7); byte 1 the hierarchy; byte 2 the batch length; then 3 bytes an access:
// kind and size, and a 16-bit offset.
#include <algorithm>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "raycurve/sim/error.hpp"
#include "raycurve/sim/hierarchy.hpp"
#include "raycurve/sim/sweep.hpp"
#include "raycurve/sim/trace.hpp"
#include "reference_sim.hpp"
#include "sim_traces.hpp"

namespace {

using namespace raycurve::sim;
using testing::replay;
using testing::replay_batched;

const std::array<std::vector<const char*>, 14> kHierarchies = {{
    {"L1=1K:2:16", "L2=4K:4:32"},
    {"L1=2K:4:64", "L2=16K:8:64"},
    {"L1=3K:12:64", "L2=24K:8:64"},        // 4 sets of 12 ways
    {"L1=1536:2:64:fifo", "L2=12K:4:64"},  // 12 sets
    {"L1=2K:2:64:plru", "L2=12K:6:64:random"},
    {"L1=1K:full:64", "L2=8K:4:64"},
    {"L1=1K:1:64", "L2=8K:4:64", "L3=32K:8:64"},
    {"L1=4K:16:64"},
    {"L1=512:2:16:fifo", "L2=2K:4:32:fifo"},
    {"L1=1K:2:32", "L2=8K:4:128"},
    {"L1=48K:12:64", "L2=64K:8:64"},
    {"L1=1K:4:64:random", "L2=4K:full:64"},
    {"L1=3264:17:64", "L2=16K:8:64"},                   // 3 sets of 17 ways: past the ordered sets' 16
    {"L1=6K:4:64", "L2=24K:4:64:fifo", "L3=96K:8:64"},  // 24 sets, 96 sets, 192 sets
}};

constexpr std::array<uint32_t, 8> kSampling = {1, 1, 1, 1, 2, 3, 4, 16};
constexpr std::array<uint32_t, 8> kSizes = {4, 4, 4, 8, 1, 2, 16, 0};  // 0: the size from the offset

struct Input {
  Inclusion inclusion;
  bool classify;
  uint32_t sample_every;
  uint32_t sweep_line;
  int repeat;
  size_t hierarchy;
  size_t batch;
  std::vector<Access> trace;
};

Input decode(const uint8_t* data, size_t size) {
  Input in;
  const uint8_t b0 = data[0];
  in.inclusion = (b0 & 3) == 1   ? Inclusion::inclusive
                 : (b0 & 3) == 2 ? Inclusion::exclusive
                                 : Inclusion::non_inclusive;
  in.classify = b0 >> 2 & 1;
  in.sample_every = kSampling[b0 >> 3 & 7];
  in.sweep_line = b0 >> 6 & 1 ? 64 : 16;
  in.repeat = b0 >> 7 ? 2 : 1;
  in.hierarchy = data[1] % kHierarchies.size();
  in.batch = size_t(data[2]) + 1;
  for (size_t i = 3; i + 3 <= size; i += 3) {
    const uint8_t op = data[i];
    const uint64_t offset = uint64_t{data[i + 1]} | uint64_t{data[i + 2]} << 8;
    const AccessKind kind = (op & 3) == 1   ? AccessKind::write
                            : (op & 3) == 2 ? (op & 4 ? AccessKind::instruction : AccessKind::write)
                                            : AccessKind::read;
    uint32_t bytes = kSizes[op >> 3 & 7];
    if (bytes == 0) bytes = uint32_t(offset % 200);  // 0 bytes up to more than three lines
    // Mostly 4-byte steps over 256 KiB; one access in eight in the last 4 KiB of the address space.
    const bool top = (op >> 6) == 3 && (op & 4);
    in.trace.push_back({top ? ~uint64_t{0} - offset % 4096 : offset * 4, bytes, kind});
  }
  return in;
}

void check_hierarchy(const Input& in, const std::vector<Access>& trace) {
  std::vector<LevelSpec> levels;
  for (const char* s : kHierarchies[in.hierarchy]) levels.push_back(parse_level_spec(s));
  HierarchyOptions o;
  o.inclusion = in.inclusion;
  o.classify_misses = in.classify;
  o.sample_every = in.sample_every;
  try {
    Hierarchy::check(levels, o);
  } catch (const SpecError&) {
    o.inclusion = Inclusion::non_inclusive;  // exclusive with line sizes that differ
  }
  reference::Hierarchy ref(levels, o);
  Hierarchy one(levels, o), batched(levels, o);
  replay(ref, trace);
  replay(one, trace);
  replay_batched(batched, trace, in.batch);
  for (size_t i = 0; i < levels.size(); ++i) {
    LevelStats r = ref.result(i);
    if (!in.classify) r.compulsory = r.capacity = r.conflict = 0;
    if (!(one.stats(i) == r) || !(batched.stats(i) == r)) __builtin_trap();
  }
}

void check_sweep(const Input& in, const std::vector<Access>& trace) {
  // Set counts from 2 to 256, powers of two and not (384 bytes: 24, 12, 6 and 3 sets), stacks of 1, 2, 4
  // and 8 ways.
  const SweepSpec spec = parse_sweep(in.sweep_line == 16 ? "sizes=256..4K,384,ways=1,2,4,8,line=16"
                                                         : "sizes=1K..16K,1536,ways=1,2,4,line=64");
  LruSweep one(spec), batched(spec);
  replay(one, trace);
  replay_batched(batched, trace, in.batch);
  const std::vector<SweepResult> a = one.results(), b = batched.results();
  if (a.size() != b.size()) __builtin_trap();
  for (size_t k = 0; k < a.size(); ++k)
    if (a[k].accesses != b[k].accesses || a[k].hits != b[k].hits || a[k].misses != b[k].misses)
      __builtin_trap();
  // A fifth of the configurations simulated alone, which ones chosen by the batch length: checking all
  // 15-24 took half of each input's time.
  for (size_t k = in.batch % 5; k < a.size(); k += 5) {
    const SweepResult& x = a[k];
    HierarchyOptions o;
    o.classify_misses = false;
    Hierarchy alone({parse_level_spec("C=" + std::to_string(x.size) + ":" + std::to_string(x.ways) + ":" +
                                      std::to_string(x.line))},
                    o);
    replay(alone, trace);
    const LevelStats s = alone.stats(0);
    if (x.accesses != s.accesses || x.hits != s.hits || x.misses != s.misses) __builtin_trap();
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 3) return 0;
  const Input in = decode(data, size);
  std::vector<Access> trace;
  for (int r = 0; r < in.repeat; ++r) trace.insert(trace.end(), in.trace.begin(), in.trace.end());
  check_hierarchy(in, trace);
  check_sweep(in, trace);
  return 0;
}
