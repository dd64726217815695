#include "raycurve/sim/sweep.hpp"

#include <catch2/catch.hpp>

#include "raycurve/sim/error.hpp"
#include "sim_traces.hpp"

using namespace raycurve::sim;
using namespace raycurve::sim::testing;

TEST_CASE("Sweep specs parse ranges and lists", "[sweep]") {
  const SweepSpec s = parse_sweep("sizes=1K..512K,ways=1,2,4,line=16");
  CHECK(s.sizes.size() == 10);
  CHECK(s.sizes.front() == 1024);
  CHECK(s.sizes.back() == 512 * 1024);
  CHECK(s.ways == std::vector<uint32_t>{1, 2, 4});
  CHECK(s.line == 16);
  const SweepSpec l = parse_sweep("line=64,sizes=48K,1M,ways=12");
  CHECK(l.sizes == std::vector<uint64_t>{48 * 1024, 1 << 20});
  // A range doubles from its first size to its last; one that does not reach its last is refused, not
  // cut short, and a range of one size is that size.
  CHECK(parse_sweep("sizes=48K..768K,ways=1,line=64").sizes.size() == 5);
  CHECK(parse_sweep("sizes=3K..3K,ways=1,line=16").sizes == std::vector<uint64_t>{3 * 1024});
  for (const char* uneven : {"sizes=1K..3K,ways=1,line=16", "sizes=48K..1M,ways=1,line=64"})
    CHECK_THROWS_WITH(parse_sweep(uneven),
                      Catch::Contains("does not double from its first size to its last"));
  for (const char* bad :
       {"sizes=1K", "sizes=1K,ways=1", "sizes=4K..1K,ways=1,line=16", "sizes=1K,ways=0,line=16",
        "sizes=1K,ways=1,line=24", "sizes=1K,ways=1,line=16,color=red", "1K,ways=1,line=16",
        "sizes=1K,ways=x,line=16", "sizes=1K,ways=1,line=16,line=32"})
    CHECK_THROWS_AS(parse_sweep(bad), SpecError);
  CHECK_THROWS_AS(LruSweep(parse_sweep("sizes=1K,ways=3,line=16")), SpecError);  // 64 lines, not 3-way sets
}

namespace {

// Every result of `sweep` against the same configuration simulated alone on `trace`.
void check_against_alone(LruSweep& sweep, const std::vector<Access>& trace, const std::string& what) {
  for (const SweepResult& r : sweep.results()) {
    LevelSpec l;
    l.name = "c";
    l.size = r.size;
    l.ways = r.ways;
    l.line = r.line;
    l.policy = Policy::lru;
    HierarchyOptions o;
    o.classify_misses = false;
    Hierarchy alone({l}, o);
    replay(alone, trace);
    INFO(what << ": " << r.size << " bytes " << r.ways << " ways");
    CHECK(r.accesses == alone.stats(0).accesses);
    CHECK(r.misses == alone.stats(0).misses);
    CHECK(r.hits == alone.stats(0).hits);
  }
}

}  // namespace

TEST_CASE("A sweep with more state than the machine's memory is refused before allocating", "[sweep]") {
  // 1024G direct mapped with 2-byte lines: 2^39 sets, 4 TiB of stacks.
  CHECK_THROWS_WITH(LruSweep(parse_sweep("sizes=1K,1024G,ways=1,line=2")),
                    Catch::Contains("sweep up to 1024G with 2-byte lines: ") &&
                        Catch::Contains("GiB of state to simulate, more than this machine's"));
  CHECK_NOTHROW(LruSweep(parse_sweep("sizes=1K..512K,ways=1,2,4,line=16")));
}

TEST_CASE("One sweep pass equals simulating every configuration alone", "[sweep]") {
  const std::vector<std::vector<Access>> traces = {ray_trace(30, 1), random_trace(20000, 1 << 18, 2),
                                                   strided_trace(40, 4096, 20), unaligned_trace(3000, 3)};
  // The thesis sweep (set counts in a chain of doublings, run in pairs); non-powers of two and a depth
  // past the unrolled ones; depths 2 and 1 only; set counts that do not divide each other (16 and 24
  // sets, so no line may skip a finer set count); one set count alone.
  for (const char* text : {"sizes=1K..512K,ways=1,2,4,line=16", "sizes=3K,6K,48K,ways=1,3,12,line=64",
                           "sizes=2K..64K,ways=1,2,line=32", "sizes=1K,1536,ways=1,4,line=16",
                           "sizes=48K,ways=12,line=64", "sizes=4K..32K,ways=8,line=16"}) {
    const SweepSpec spec = parse_sweep(text);
    for (const auto& trace : traces) {
      LruSweep sweep(spec);
      replay(sweep, trace);
      check_against_alone(sweep, trace, text);
    }
  }
}

TEST_CASE("Stack visits count each new line once per set count that is not skipped", "[sweep]") {
  const auto visits = [](const char* text, const std::vector<uint64_t>& lines) {
    LruSweep sweep(parse_sweep(text));
    for (uint64_t line : lines) sweep.access(line * 16, 4, false);
    return sweep.stack_visits();
  };
  std::vector<uint64_t> same_set, other_sets, repeats;
  for (uint64_t i = 0; i < 1000; ++i) {
    same_set.push_back(i % 2 * 64);  // lines 0 and 64: one set of 64, two of 128
    other_sets.push_back(i % 2);     // lines 0 and 1: two sets of either
    for (int r = 0; r < 5; ++r) repeats.push_back(i % 2);
  }
  // One set count: every line that is not a repeat of the one before, once.
  CHECK(visits("sizes=1K,ways=1,line=16", same_set) == 1000);
  CHECK(visits("sizes=1K,ways=1,line=16", repeats) == 1000);
  // 64 and 128 direct-mapped sets, in one loop: lines 0 and 64 evict each other from set 0 of 64, so
  // each goes on to 128 sets; lines 0 and 1 stay most recent in their sets of 64 after their first use,
  // so only those two first uses go on.
  CHECK(visits("sizes=1K,2K,ways=1,line=16", same_set) == 2000);
  CHECK(visits("sizes=1K,2K,ways=1,line=16", other_sets) == 1002);
  // The same where the set counts run one at a time (3 ways: 21 and 42 sets are not powers of two).
  CHECK(visits("sizes=1008,2016,ways=3,line=16", other_sets) == 1002);
}

TEST_CASE("Sweep results may be read mid-stream and the pass goes on exactly", "[sweep]") {
  // Lines are run through the stacks in batches: reading results between batches must neither lose nor
  // repeat any, however the trace splits.
  const std::vector<Access> trace = ray_trace(60, 4);
  REQUIRE(trace.size() > 3 * 4096);
  const SweepSpec spec = parse_sweep("sizes=1K..64K,ways=1,2,4,line=16");
  LruSweep sweep(spec);
  std::vector<Access> prefix;
  for (size_t cut : {size_t{1}, size_t{4095}, size_t{4097}, trace.size() / 2, trace.size()}) {
    while (prefix.size() < cut) {
      const Access& a = trace[prefix.size()];
      sweep.access(a.address, a.size, a.kind == AccessKind::write);
      prefix.push_back(a);
    }
    check_against_alone(sweep, prefix, "after " + std::to_string(cut) + " accesses");
  }
}

TEST_CASE("Sweep reads in batches equal one access at a time", "[sweep]") {
  std::vector<Access> edges;  // reads straddling lines, larger than a line, and at the top of the space
  for (uint64_t i = 0; i < 3000; ++i)
    edges.push_back({(i * 2654435761u) % (1 << 16), uint32_t(1 + i % 70), AccessKind::read});
  for (uint64_t i = 0; i < 40; ++i)
    edges.push_back({~uint64_t{0} - i * 7, uint32_t(1 + i % 9), AccessKind::read});
  // One read size throughout, so that batches run eight at a time where they can: runs of repeated
  // lines across groups of eight, a read spanning two lines now and then, and reads wrapping at the top.
  std::vector<Access> eights;
  for (uint64_t i = 0; i < 6000; ++i) {
    const uint64_t voxel = (i / 3) % 700 * 5;  // each voxel read three times
    uint64_t address = voxel * 4 + (i % 97 == 0 ? 14 : 0);
    if (i % 1001 == 500) address = ~uint64_t{0} - i % 5;
    eights.push_back({address, 4, AccessKind::read});
  }
  // Two lines of one set at every set count read in turn, then three: a register's first line is new
  // against its predecessor's last line only, never the one before that.
  std::vector<Access> turns;
  for (uint64_t i = 0; i < 4000; ++i)
    turns.push_back({(i % (i < 2000 ? 2 : 3)) * 65536, 4, AccessKind::read});
  for (const auto& trace : {ray_trace(60, 5), edges, eights, turns}) {
    const SweepSpec spec = parse_sweep("sizes=1K..64K,ways=1,2,4,line=16");
    LruSweep one(spec), batched(spec);
    replay(one, trace);
    std::vector<uint64_t> pending;
    uint32_t size = 0;
    for (const Access& a : trace) {
      if (a.size != size || pending.size() == 300) {
        batched.reads(pending.data(), pending.size(), size);
        pending.clear();
      }
      size = a.size;
      pending.push_back(a.address);
    }
    batched.reads(pending.data(), pending.size(), size);
    const auto a = one.results(), b = batched.results();
    REQUIRE(a.size() == b.size());
    for (size_t i = 0; i < a.size(); ++i) {
      INFO(a[i].size << " bytes " << a[i].ways << " ways");
      CHECK(a[i].accesses == b[i].accesses);
      CHECK(a[i].misses == b[i].misses);
    }
  }
}

TEST_CASE("A sweep fed one access at a time drops only the repeats of the line before", "[sweep]") {
  // Its lines are dropped from a batch where they repeat their predecessor, four at a time and then one
  // by one: here the batch of 4096 ends with line 5000 and the last, of five lines, is 5000 again, which
  // repeats the line before the batch but not its own predecessor (5064, of its set at 16 sets and below).
  // Counted as a repeat, it would hit in the direct-mapped 256-byte cache where it misses. Mixed with
  // reads in batches, whose lines come without repeats, the same.
  std::vector<Access> trace;
  for (uint64_t line = 0; line < 4095; ++line) trace.push_back({line * 16, 4, AccessKind::read});
  for (uint64_t line : {5000, 5016, 5032, 5048, 5064, 5000})
    trace.push_back({line * 16, 4, AccessKind::read});
  const SweepSpec spec = parse_sweep("sizes=256..1K,ways=1,2,line=16");
  LruSweep one(spec);
  replay(one, trace);
  check_against_alone(one, trace, "one at a time");
  LruSweep mixed(spec);
  for (size_t i = 0; i < trace.size(); ++i) {
    if (i % 7 == 3 && i + 5 < trace.size()) {
      std::vector<uint64_t> reads;
      for (size_t j = i; j < i + 5; ++j) reads.push_back(trace[j].address);
      mixed.reads(reads.data(), reads.size(), 4);
      i += 4;
    } else {
      mixed.access(trace[i].address, 4, false);
    }
  }
  check_against_alone(mixed, trace, "mixed");
}
