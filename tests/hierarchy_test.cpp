#include "raycurve/sim/hierarchy.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <string>
#include <vector>

#include "raycurve/sim/error.hpp"
#include "reference_sim.hpp"
#include "sim_traces.hpp"

using namespace raycurve::sim;
using namespace raycurve::sim::testing;

namespace {

std::vector<LevelSpec> specs(std::initializer_list<const char*> texts) {
  std::vector<LevelSpec> out;
  for (const char* t : texts) out.push_back(parse_level_spec(t));
  return out;
}

// The fast hierarchy against the reference, with the miss classification as `o` asks and, where it asks
// for it, without it too: the two take different paths (without it the top level's hits and an ordered
// hierarchy's misses stay off the classifying path), and both must count what the reference counts.
void check_equal(const std::vector<LevelSpec>& levels, HierarchyOptions o, const std::vector<Access>& trace,
                 const std::string& what) {
  reference::Hierarchy ref(levels, o);
  replay(ref, trace);
  for (bool classify : {o.classify_misses, false}) {
    HierarchyOptions fo = o;
    fo.classify_misses = classify;
    Hierarchy fast(levels, fo), records(levels, fo);
    replay(fast, trace);
    // And as a trace's records, mixed reads and writes in one call (the loop of an ordered top level).
    raycurve::sim::replay(records, trace);
    for (size_t i = 0; i < levels.size(); ++i) {
      CHECK(records.stats(i) == fast.stats(i));
      LevelStats f = fast.stats(i), r = ref.result(i);
      if (!classify) r.compulsory = r.capacity = r.conflict = 0;
      INFO(what << " level " << levels[i].name << " (" << to_string(levels[i]) << ") "
                << inclusion_name(o.inclusion) << (classify ? "" : ", unclassified") << ": accesses "
                << f.accesses << "/" << r.accesses << " misses " << f.misses << "/" << r.misses
                << " evictions " << f.evictions << "/" << r.evictions << " writebacks " << f.writebacks << "/"
                << r.writebacks << " conflict " << f.conflict << "/" << r.conflict);
      CHECK(f == r);
      CHECK(f.hits + f.misses == f.accesses);
      if (classify) CHECK(f.compulsory + f.capacity + f.conflict == f.misses);
    }
    if (!o.classify_misses) break;
  }
}

const std::vector<std::pair<std::string, std::vector<Access>>>& traces() {
  static const std::vector<std::pair<std::string, std::vector<Access>>> t = {
      {"random", random_trace(20000, 1 << 15, 1)},
      {"random-wide", random_trace(20000, 1 << 22, 2)},
      {"stream", stream_trace(3000, 64, 2)},
      {"thrash", strided_trace(24, 64 * 64, 30)},
      {"rays", ray_trace(40, 3)},
      {"unaligned", unaligned_trace(5000, 4)},
  };
  return t;
}

}  // namespace

TEST_CASE("The fast hierarchy equals the reference for every policy, associativity and set count", "[sim]") {
  // Up to 16 ways lru and fifo keep sets in order, wider ones stamp ways: both sides of 16 are here.
  const char* l1s[] = {"L1=1K:1:64",    "L1=3K:1:64",    "L1=2K:2:32",   "L1=48K:12:64",
                       "L1=4K:full:64", "L1=6K:3:64",    "L1=1280:5:64", "L1=4K:8:16",
                       "L1=2K:16:64",   "L1=3264:17:64", "L1=4K:16:128", "L1=2176:17:128"};
  for (const char* l1 : l1s)
    for (const char* policy : {"lru", "plru", "fifo", "random"}) {
      const std::string spec = std::string(l1) + ":" + policy;
      for (const auto& [name, trace] : traces())
        check_equal(specs({spec.c_str()}), {}, trace, name + " " + spec);
    }
}

TEST_CASE("Two- and three-level hierarchies equal the reference in every inclusion mode", "[sim]") {
  const std::vector<std::vector<LevelSpec>> hierarchies = {
      specs({"L1=2K:4:64", "L2=16K:8:64"}),
      specs({"L1=2K:2:64:plru", "L2=12K:6:64:fifo"}),
      specs({"L1=1K:2:64:random", "L2=8K:4:64:lru", "L3=48K:12:64:plru"}),
      specs({"L1=48K:12:64", "L2=1M:8:64"}),
  };
  for (const auto& h : hierarchies)
    for (Inclusion inc : {Inclusion::non_inclusive, Inclusion::inclusive, Inclusion::exclusive})
      for (const auto& [name, trace] : traces()) {
        HierarchyOptions o;
        o.inclusion = inc;
        check_equal(h, o, trace, name);
      }
  // Different line sizes per level (non-inclusive and inclusive only). In the second, a write-back from
  // L2 gives L3 the line of its victim's first byte, which L3 may never have been asked for (the L1 miss
  // that filled the 128-byte line asked L3 for its other half): such a line is first demanded as a hit, and
  // the miss classification must still know it as seen.
  for (const auto& mixed :
       {specs({"L1=1K:2:32", "L2=8K:4:128"}), specs({"L1=1K:2:64", "L2=4K:2:128", "L3=16K:4:64"})})
    for (Inclusion inc : {Inclusion::non_inclusive, Inclusion::inclusive})
      for (const auto& [name, trace] : traces()) {
        HierarchyOptions o;
        o.inclusion = inc;
        check_equal(mixed, o, trace, name + " mixed lines");
      }
}

// Runs of thousands of hits over a working set that fits the caches, then a burst of new lines with
// revisits of the working set: the classification of each revisit's miss depends on the fully
// associative shadow's exact order after the hits, which the hierarchy gives it in arrears (each line's
// last occurrence among the hits before the next miss, oldest first). The working set holds 384 lines,
// 1024 apart in six groups (a volume's slices), and so many that lines share slots of the 1024-slot
// table that finds those last occurrences (81 of them under its hash).
TEST_CASE("Miss classification is exact after long runs of hits and lines that share a slot", "[sim]") {
  raycurve::SplitMix64 r(7);
  std::vector<uint64_t> working;
  for (uint64_t j = 0; j < 6; ++j)
    for (uint64_t i = 0; i < 64; ++i) working.push_back(i + 1024 * j);  // 6 lines in each of 64 sets
  std::vector<Access> trace;
  uint64_t fresh = 1 << 20;
  for (int round = 0; round < 12; ++round) {
    const uint64_t hits = 2000 + r.below(7000);  // past the 4096 held back before a pass, in some rounds
    for (uint64_t k = 0; k < hits; ++k)
      trace.push_back(
          {working[r.below(working.size())] * 64, 4, r.below(9) == 0 ? AccessKind::write : AccessKind::read});
    const uint64_t burst = 40 + r.below(220);
    for (uint64_t k = 0; k < burst; ++k) {
      trace.push_back({fresh++ * 64 + 8, 8, AccessKind::read});
      if (r.below(2) == 0) trace.push_back({working[r.below(working.size())] * 64, 4, AccessKind::read});
    }
  }
  for (const auto& h : {specs({"L1=32K:8:64"}), specs({"L1=32K:8:64", "L2=64K:16:64"}),
                        specs({"L1=16K:4:64:fifo", "L2=48K:12:64"})})
    for (Inclusion inc : {Inclusion::non_inclusive, Inclusion::inclusive, Inclusion::exclusive}) {
      HierarchyOptions o;
      o.inclusion = inc;
      check_equal(h, o, trace, "hit runs");
      // Fed in batches too, where the top level's hits come from the batch loop.
      reference::Hierarchy ref(h, o);
      replay(ref, trace);
      Hierarchy fast(h, o);
      std::vector<uint64_t> reads;
      for (const Access& a : trace) {
        if (a.kind == AccessKind::read && a.size == 4) {
          reads.push_back(a.address);
          continue;
        }
        fast.reads(reads.data(), reads.size(), 4);
        reads.clear();
        fast.access(a.address, a.size, a.kind == AccessKind::write);
      }
      fast.reads(reads.data(), reads.size(), 4);
      for (size_t i = 0; i < h.size(); ++i) {
        INFO(to_string(h[i]) << " " << inclusion_name(inc) << " in batches");
        CHECK(fast.stats(i) == ref.result(i));
      }
    }
  // The counts are not all one kind: the test would not see a wrong order otherwise.
  Hierarchy one(specs({"L1=32K:8:64"}));
  replay(one, trace);
  CHECK(one.stats(0).capacity > 100);
  CHECK(one.stats(0).conflict > 100);
}

TEST_CASE("Batched reads equal one access at a time in every configuration", "[sim]") {
  std::vector<std::pair<std::string, std::vector<Access>>> all = traces();
  // Reads straddling lines, reads larger than a line, and the top of the address space.
  std::vector<Access> edges;
  for (uint64_t i = 0; i < 3000; ++i)
    edges.push_back({(i * 2654435761u) % (1 << 16), uint32_t(1 + i % 130), AccessKind::read});
  for (uint64_t i = 0; i < 40; ++i)
    edges.push_back({~uint64_t{0} - i * 7, uint32_t(1 + i % 9), AccessKind::read});
  all.push_back({"edges", edges});
  // Reads of one size, some of them over two lines, in batches: one in eight of the reads 12 bytes apart
  // straddles a line, each time across a different pair of sets.
  std::vector<Access> straddling;
  for (uint64_t i = 0; i < 6000; ++i)
    straddling.push_back({(i / 40) * 4160 + (i % 40) * 12 + 4, 8, AccessKind::read});
  all.push_back({"straddling", straddling});
  // A render's shape: reads that repeat or alternate between lines already first in their sets, which
  // change nothing (the batch loop then checks them four at a time), moving on to new lines now and
  // then; one read in 101 over two lines whose first is first in its set; and one in 53 of a line 4 KiB
  // on, in the same set of a 64-set top level, so that the next read of the line it displaced moves it
  // back (each such move falling at every place of a four in turn).
  std::vector<Access> footprints;
  for (uint64_t i = 0; i < 20000; ++i) {
    const uint64_t base = (i / 200) * 192;
    const uint64_t address = i % 101 == 100 ? base + 62
                             : i % 53 == 52 ? base + 4096
                                            : base + (i % 2) * 64 + (i % 8) / 2 * 4;
    footprints.push_back({address, 4, AccessKind::read});
  }
  all.push_back({"footprints", footprints});
  // A sweep over 400 lines in 32 sets, three times: each new line read, then a line never read again
  // (in the other 32 sets), then the 31 lines before it, which are first in their sets (so that the
  // four-at-a-time check takes them), the 31st among them in the middle. The top level (12 ways) misses
  // each line on every pass after the first, and its fully associative shadow of 768 lines has just held
  // it since its last read: a conflict, not a capacity miss, as the shadow only knows if it was given
  // every one of those reads in order (one fewer lets it drop the line).
  std::vector<Access> sweep;
  for (uint64_t k = 0; k < 3 * 400; ++k) {
    sweep.push_back({2 * (k % 400) * 64, 4, AccessKind::read});
    sweep.push_back({(2 * (100000 + k) + 1) * 64, 4, AccessKind::read});
    for (uint64_t i = 1; i < 32; ++i) {
      const uint64_t back = i < 16 ? i : i == 16 ? 31 : i - 1;
      if (back <= k) sweep.push_back({2 * ((k - back) % 400) * 64, 4, AccessKind::read});
    }
  }
  all.push_back({"sweep", sweep});
  {
    Hierarchy alone(specs({"L1=48K:12:64", "L2=1M:8:64"}));
    replay(alone, sweep);
    CHECK(alone.stats(0).conflict > 400);
    CHECK(alone.stats(0).capacity == 0);
  }
  const std::vector<std::vector<LevelSpec>> hierarchies = {
      specs({"L1=48K:12:64", "L2=1M:8:64"}),
      specs({"L1=2K:4:64:fifo", "L2=16K:8:64"}),
      specs({"L1=1K:1:64", "L2=8K:4:64"}),
      specs({"L1=2K:2:64:plru", "L2=12K:6:64:random"}),
      specs({"L1=3264:17:64", "L2=64K:8:64"}),
      specs({"L1=1K:2:32", "L2=8K:4:128"}),
      specs({"L1=3K:3:64", "L2=12K:4:64", "L3=48K:12:64"}),
      // Top levels of 12 sets, not a power of two, in each order the batch loop keeps.
      specs({"L1=3K:4:64", "L2=24K:8:64"}),
      specs({"L1=1536:2:64:fifo", "L2=12K:4:64"}),
      // 512 sets: the sampled sets' bits fill eight words, which a register of four does not hold.
      specs({"L1=32K:1:64", "L2=256K:8:64"}),
      // Top levels that keep their lines by way, whose batch loop keeps the hits on each set's last way:
      // plru as the main job simulates it, over 12 sets, random, and fifo over 16 ways (lru over 16, the
      // stamped kind, is the 17-way level above).
      specs({"L1=48K:12:64:plru", "L2=1M:8:64:plru"}),
      specs({"L1=2304:3:64:plru", "L2=12K:4:64"}),
      specs({"L1=3K:3:64:random", "L2=12K:4:64:random"}),
      specs({"L1=4352:17:64:fifo", "L2=16K:8:64"}),
  };
  for (const auto& h : hierarchies)
    for (Inclusion inc : {Inclusion::non_inclusive, Inclusion::inclusive, Inclusion::exclusive}) {
      if (inc == Inclusion::exclusive && h[0].line != h[1].line) continue;
      for (bool classify : {false, true})
        for (uint32_t every : {1u, 4u, 3u})
          for (const auto& [name, trace] : all) {
            HierarchyOptions o;
            o.inclusion = inc;
            o.classify_misses = classify;
            o.sample_every = every;
            Hierarchy one(h, o), batched(h, o);
            replay(one, trace);
            // Batches longer than the sampled path's buffer of 256, where it samples.
            replay_batched(batched, trace, every == 1 ? 97 : 700);
            for (size_t i = 0; i < h.size(); ++i) {
              INFO(name << " " << to_string(h[0]) << " " << inclusion_name(inc) << " classify " << classify
                        << " 1/" << every << " level " << i);
              CHECK(batched.stats(i) == one.stats(i));
            }
          }
    }
}

TEST_CASE("A four of reads that comes back to a line hands the classifier its last use", "[sim]") {
  // L1 of 8 sets and 4 ways, whose fully associative shadow holds 32 lines. A batch of 64 reads
  // alternating lines 0 and 1 turns the four-at-a-time check on; then the four lines 0, 1, 0, 0 pass it,
  // so that the shadow must see line 1 before line 0. Lines 8..38 (four of them in line 1's set) then
  // push line 1 out of the L1 and out of the shadow, but not line 0: line 1's next miss is a capacity
  // miss. Had the four deferred 0, 1 (the third read compared with the first, not its predecessor), the
  // shadow would still hold line 1 and call the miss a conflict. The same with the four 0, 1, 0, 1 and
  // line 0 (the fourth read compared with the second: it would seem a repeat).
  for (const auto& [four, back] : {std::pair{std::vector<uint64_t>{0, 64, 0, 0}, uint64_t{64}},
                                   std::pair{std::vector<uint64_t>{0, 64, 0, 64}, uint64_t{0}}}) {
    std::vector<std::vector<uint64_t>> batches(3);
    for (uint64_t i = 0; i < 64; ++i) batches[0].push_back((i % 2) * 64);
    batches[1] = four;
    for (uint64_t line = 8; line <= 38; ++line) batches[2].push_back(line * 64);
    batches[2].push_back(back);
    const std::vector<LevelSpec> h = specs({"L1=2K:4:64", "L2=16K:8:64"});
    reference::Hierarchy ref(h, {});
    Hierarchy batched(h), one(h);
    for (const auto& b : batches) {
      for (uint64_t a : b) ref.access(a, 4, false), one.read(a, 4);
      batched.reads(b.data(), b.size(), 4);
    }
    INFO("the four " << four[0] << " " << four[1] << " " << four[2] << " " << four[3]);
    CHECK(ref.result(0).compulsory == 33);
    CHECK(ref.result(0).capacity == 1);
    CHECK(ref.result(0).conflict == 0);
    for (size_t i = 0; i < h.size(); ++i) {
      INFO("level " << i);
      CHECK(batched.stats(i) == ref.result(i));
      CHECK(one.stats(i) == ref.result(i));
    }
  }
}

TEST_CASE("Hits waiting for the classifier fill its buffer from batches of any length", "[sim]") {
  // 9000 reads alternating between two lines that stay first in their sets: after the first two misses
  // every read is a hit that waits for the next miss, so the buffer of 4096 fills from the batch loop's
  // four-at-a-time check and its single reads alike, at every phase of the batch length (a length of 82
  // once left a four ending the buffer exactly full, and the next single read then wrote past it, which
  // the sanitizer build reports).
  std::vector<uint64_t> reads;
  for (uint64_t i = 0; i < 9000; ++i) reads.push_back((i % 2) * 64 + 4 * (i % 5));
  Hierarchy one(specs({"L1=48K:12:64", "L2=1M:8:64"}));
  for (uint64_t a : reads) one.read(a, 4);
  for (size_t length = 64; length <= 140; ++length) {
    Hierarchy batched(specs({"L1=48K:12:64", "L2=1M:8:64"}));
    for (size_t i = 0; i < reads.size(); i += length)
      batched.reads(reads.data() + i, std::min(length, reads.size() - i), 4);
    INFO("batches of " << length);
    CHECK(batched.stats(0) == one.stats(0));
    CHECK(batched.stats(1) == one.stats(1));
  }
}

namespace {

// A sampled hierarchy fed in batches of `batch` reads counts what it counts fed one access at a time, and
// each level sees some of the trace.
void check_sampled_batches(const std::vector<LevelSpec>& h, const HierarchyOptions& o,
                           const std::vector<Access>& trace, size_t batch) {
  Hierarchy one(h, o), batched(h, o);
  replay(one, trace);
  replay_batched(batched, trace, batch);
  for (size_t i = 0; i < h.size(); ++i) {
    INFO(to_string(h[0]) << " 1/" << o.sample_every << " level " << i);
    CHECK(batched.stats(i) == one.stats(i));
    CHECK(one.stats(i).accesses > 0);
  }
}

}  // namespace

TEST_CASE("Sampled batches of one-line reads equal one access at a time up to 512 sets", "[sim]") {
  // Reads that never straddle a line, so that the batch path picks the sampled ones a register at a time
  // throughout (the chosen sets' bits in one to eight words), over every set of each top level.
  std::vector<Access> trace;
  raycurve::SplitMix64 r(11);
  for (int i = 0; i < 60000; ++i)
    trace.push_back({(r.below(uint64_t{1} << 16) << 6) + 4 * r.below(16), 4, AccessKind::read});
  for (const auto& h : {specs({"L1=32K:1:64", "L2=256K:8:64"}), specs({"L1=64K:4:64"}),
                        specs({"L1=16K:2:64:fifo", "L2=128K:8:64"}), specs({"L1=48K:12:64"})})
    for (uint32_t every : {2u, 3u, 4u, 16u}) {
      HierarchyOptions o;
      o.classify_misses = false;
      o.sample_every = every;
      check_sampled_batches(h, o, trace, 256);
    }
}

TEST_CASE("Sampled batches over more sets than the sampler's table equal one access at a time", "[sim]") {
  // 128K and 256K sets at the top: the batch path decides each line through the sampler, not the table.
  std::vector<Access> trace;
  raycurve::SplitMix64 r(5);  // reads of 4 bytes, in runs of one line (a ray's), a write now and then
  for (int i = 0; i < 20000; ++i) {
    const uint64_t base = r.below(uint64_t{1} << 27) & ~uint64_t{63};
    for (int k = 0; k < 4; ++k) trace.push_back({base + r.below(60), 4, AccessKind::read});
    if (i % 50 == 0) trace.push_back({base, 8, AccessKind::write});
  }
  for (uint64_t i = 0; i < 3000; ++i)
    trace.push_back({(i * 2654435761u) % (uint64_t{1} << 24), uint32_t(1 + i % 70), AccessKind::read});
  for (const auto& h : {specs({"L1=8M:1:64", "L2=32M:2:64"}), specs({"L1=16M:1:64:fifo"})})
    for (uint32_t every : {2u, 3u, 16u}) {
      HierarchyOptions o;
      o.classify_misses = every == 3;  // the sampled reads then go on one at a time
      o.sample_every = every;
      check_sampled_batches(h, o, trace, 700);
    }
}

TEST_CASE("A reset hierarchy counts as a new one in every policy", "[sim]") {
  const auto& all = traces();
  for (const char* policy : {"lru", "plru", "fifo", "random"})
    for (bool classify : {false, true}) {
      const std::vector<LevelSpec> levels = {parse_level_spec(std::string("L1=2K:4:64:") + policy),
                                             parse_level_spec(std::string("L2=16K:8:64:") + policy)};
      HierarchyOptions o;
      o.classify_misses = classify;
      o.sample_every = classify ? 1 : 2;
      Hierarchy used(levels, o), fresh(levels, o);
      replay(used, all[0].second);
      used.reset();
      replay(used, all[4].second);
      replay(fresh, all[4].second);
      for (size_t i = 0; i < levels.size(); ++i) {
        INFO(policy << " classify " << classify << " level " << i);
        CHECK(used.stats(i) == fresh.stats(i));
        CHECK(fresh.stats(i).misses > 0);
      }
    }
}

TEST_CASE("A load batch hands every load to one sink and the data loads alone to the other, in order",
          "[sim]") {
  struct Log final : AccessSink {
    std::vector<std::pair<uint64_t, uint32_t>> seen;
    std::vector<size_t> batches;
    void access(uint64_t address, uint32_t s, bool write) override {
      CHECK_FALSE(write);
      seen.emplace_back(address, s);
    }
    void reads(const uint64_t* a, size_t n, uint32_t s) override {
      batches.push_back(n);
      for (size_t i = 0; i < n; ++i) seen.emplace_back(a[i], s);
    }
    void sized_reads(const uint64_t* a, const uint8_t* s, size_t n) override {
      batches.push_back(n);
      for (size_t i = 0; i < n; ++i) seen.emplace_back(a[i], s[i]);
    }
  };
  Log all, data;
  std::vector<std::pair<uint64_t, uint32_t>> sent_all, sent_data;
  uint64_t lookups = 0;
  {
    LoadBatch batch(&all, &data, 4);
    for (uint64_t i = 0; i < 600; ++i) {
      if (i % 3 == 0) {
        batch.lookup(1000000 + i * 8, 8 + uint32_t(i % 2) * 8);
        sent_all.emplace_back(1000000 + i * 8, 8 + uint32_t(i % 2) * 8);
        ++lookups;
      } else {
        batch.data(i * 13);
        sent_all.emplace_back(i * 13, 4);
        sent_data.emplace_back(i * 13, 4);
      }
    }
    CHECK(all.seen.size() == 512);  // two full batches so far
    CHECK(batch.loads() == 600);
    CHECK(batch.lookups() == lookups);
    batch.flush();
    CHECK(all.seen == sent_all);
    CHECK(data.seen == sent_data);
    batch.flush();  // nothing left: no call
    for (uint64_t i = 0; i < 5; ++i) batch.data(i), sent_all.emplace_back(i, 4), sent_data.emplace_back(i, 4);
  }
  CHECK(all.seen == sent_all);
  CHECK(data.seen == sent_data);
  CHECK(all.batches == std::vector<size_t>{256, 256, 88, 5});
  // Without a sink for every load, the lookups are dropped where they are made.
  Log only;
  {
    LoadBatch batch(nullptr, &only, 2);
    batch.lookup(7, 8);
    batch.data(40);
    batch.lookup(9, 8);
    batch.data(42);
    CHECK(batch.lookups() == 0);
  }
  CHECK(only.seen == std::vector<std::pair<uint64_t, uint32_t>>{{40, 2}, {42, 2}});
  CHECK(only.batches == std::vector<size_t>{2});
  // Without an override, a sink's reads are its accesses one by one, and its sized reads runs of reads.
  struct Plain final : AccessSink {
    std::vector<std::pair<uint64_t, uint32_t>> seen;
    std::vector<uint32_t> runs;
    void access(uint64_t address, uint32_t s, bool write) override {
      CHECK_FALSE(write);
      seen.emplace_back(address, s);
    }
    void reads(const uint64_t* a, size_t n, uint32_t s) override {
      runs.push_back(s);
      AccessSink::reads(a, n, s);
    }
  } plain;
  const uint64_t a[5] = {5, 1, 9, 30, 31};
  const uint8_t sizes[5] = {4, 4, 16, 16, 4};
  plain.sized_reads(a, sizes, 5);
  CHECK(plain.seen == std::vector<std::pair<uint64_t, uint32_t>>{{5, 4}, {1, 4}, {9, 16}, {30, 16}, {31, 4}});
  CHECK(plain.runs == std::vector<uint32_t>{4, 16, 4});
}

TEST_CASE("Sized reads count as the same accesses one by one, lines crossed included", "[sim]") {
  // Mixed sizes inside lines (the batch of one-byte reads), and batches with reads that cross a line
  // (the runs of one size), against access() one at a time, classified and not, in every inclusion.
  raycurve::SplitMix64 rng(5);
  for (const char* inclusion : {"non-inclusive", "inclusive", "exclusive"})
    for (bool classify : {false, true}) {
      HierarchyOptions ho;
      ho.inclusion = parse_inclusion(inclusion);
      ho.classify_misses = classify;
      const auto levels = specs({"L1=1K:2:64", "L2=4K:4:64"});
      Hierarchy batched(levels, ho), alone(levels, ho);
      for (int round = 0; round < 200; ++round) {
        uint64_t a[64];
        uint8_t s[64];
        const bool crossing = round % 4 == 3;
        for (int i = 0; i < 64; ++i) {
          s[i] = uint8_t(1u << rng.below(5));                                     // 1..16 bytes
          a[i] = (rng.below(256) * 64 + rng.below(64)) & ~uint64_t{s[i] - 1u};    // aligned: inside a line
          if (crossing && i % 7 == 0) a[i] = rng.below(256) * 64 + 60, s[i] = 8;  // crosses into the next
          alone.access(a[i], s[i], false);
        }
        batched.sized_reads(a, s, 64);
      }
      for (size_t i = 0; i < 2; ++i) {
        INFO(inclusion << (classify ? " classified" : "") << " level " << i);
        CHECK(batched.stats(i) == alone.stats(i));
      }
    }
}

TEST_CASE("A tee feeds several hierarchies as if each were fed alone", "[sim]") {
  const auto lru = specs({"L1=2K:4:64", "L2=16K:8:64"}),
             plru = specs({"L1=2K:4:64:plru", "L2=16K:8:64:plru"});
  for (const auto& [name, trace] : traces()) {
    Hierarchy a(lru), b(plru), alone_a(lru), alone_b(plru);
    TeeSink tee({&a, &b});
    replay_batched(tee, trace, 97);  // batches through reads(), the rest (writes, sizes) through access()
    replay(alone_a, trace);
    replay(alone_b, trace);
    for (size_t i = 0; i < 2; ++i) {
      INFO(name << " level " << i);
      CHECK(a.stats(i) == alone_a.stats(i));
      CHECK(b.stats(i) == alone_b.stats(i));
    }
  }
  // A batch reaches every sink as one batch, in order.
  struct Log final : AccessSink {
    std::vector<size_t> batches;
    std::vector<uint64_t> seen;
    void access(uint64_t address, uint32_t, bool) override { seen.push_back(address); }
    void reads(const uint64_t* a, size_t n, uint32_t) override {
      batches.push_back(n);
      seen.insert(seen.end(), a, a + n);
    }
  } x, y;
  TeeSink tee({&x, &y});
  const uint64_t batch[4] = {3, 1, 4, 1};
  tee.reads(batch, 4, 8);
  tee.access(5, 4, true);
  CHECK(x.batches == std::vector<size_t>{4});
  CHECK(x.seen == std::vector<uint64_t>{3, 1, 4, 1, 5});
  CHECK(y.seen == x.seen);
  CHECK(y.batches == x.batches);
}

TEST_CASE("Sampled runs equal the reference's sampled runs", "[sim]") {
  for (uint32_t n : {2u, 4u, 3u, 64u}) {
    HierarchyOptions o;
    o.sample_every = n;
    check_equal(specs({"L1=2K:4:64", "L2=16K:8:64"}), o, traces()[4].second, "rays 1/" + std::to_string(n));
    check_equal(specs({"L1=2K:4:64"}), o, traces()[0].second, "random 1/" + std::to_string(n));
  }
}

TEST_CASE("A sampled run counts the top level's accesses in full", "[sim]") {
  // Reads of one line and over two, writes, fed one at a time and in batches: the top level's accesses
  // are the full run's exactly, its hits the accesses less the estimated misses.
  std::vector<Access> trace;
  raycurve::SplitMix64 r(3);
  for (int i = 0; i < 30000; ++i) {
    const uint64_t a = r.below(uint64_t{1} << 20);
    trace.push_back({a, i % 7 == 0 ? 60u : 4u, i % 11 == 0 ? AccessKind::write : AccessKind::read});
  }
  for (const auto& h : {specs({"L1=2K:4:64", "L2=16K:8:64"}), specs({"L1=32K:1:64"}), specs({"L1=8M:1:64"})})
    for (uint32_t every : {2u, 4u, 64u}) {
      HierarchyOptions full_options, o;
      full_options.classify_misses = o.classify_misses = false;
      o.sample_every = every;
      Hierarchy full(h, full_options), one(h, o), batched(h, o);
      replay(full, trace);
      replay(one, trace);
      replay_batched(batched, trace, 300);
      INFO(to_string(h[0]) << " 1/" << every);
      for (const Hierarchy* x : {&one, &batched}) {
        const LevelStats s = x->stats(0);
        CHECK(s.accesses == full.stats(0).accesses);
        CHECK(s.hits + s.misses == s.accesses);
        CHECK(s.misses > 0);
      }
    }
}

TEST_CASE("A sampled estimate of more misses than accesses is held to the accesses", "[sim]") {
  // 4 sets sampled 1/4: one set is simulated, and every access goes to a new line of it, so that its
  // misses scaled by 4 would be four times the accesses.
  SetSampler sampler(4, 4);
  uint64_t set = 0;
  while (!sampler.take(set)) ++set;
  HierarchyOptions o;
  o.sample_every = 4;
  Hierarchy h(specs({"L1=1K:4:64"}), o);  // 4 sets of 4 ways
  for (uint64_t i = 0; i < 100; ++i) h.read((set + 4 * i) * 64, 4);
  const LevelStats s = h.stats(0);
  CHECK(s.accesses == 100);
  CHECK(s.misses == 100);
  CHECK(s.hits == 0);
  CHECK(s.compulsory == 100);    // all of them, in proportion
  CHECK(s.evictions == 4 * 96);  // the other counts stay scaled
}

TEST_CASE("Known answers: streams, thrashing, FIFO against LRU", "[sim]") {
  SECTION("a stream over N distinct lines misses N times") {
    Hierarchy h(specs({"L1=4K:4:64"}));
    for (uint64_t i = 0; i < 1000; ++i) h.read(i * 64, 4);
    CHECK(h.stats(0).misses == 1000);
    CHECK(h.stats(0).compulsory == 1000);
  }
  SECTION("k > ways lines of one set thrash under LRU; k == ways lines stay") {
    for (uint32_t k : {4u, 5u}) {
      Hierarchy h(specs({"L1=4K:4:64"}));  // 16 sets: lines 1024 bytes apart share a set
      for (int pass = 0; pass < 10; ++pass)
        for (uint32_t i = 0; i < k; ++i) h.read(i * 1024);
      CHECK(h.stats(0).misses == (k == 4 ? 4 : 50));
      if (k == 5) CHECK(h.stats(0).conflict == 45);  // a fully associative cache of 64 lines would hold them
    }
  }
  SECTION("FIFO and LRU differ where a hit refreshes recency") {
    // 2-way, one set: A B A C A. LRU keeps A (hit refreshed it): misses A B C = 3, then A hits.
    // FIFO evicts A (oldest fill) for C: misses A B C A = 4.
    for (const char* p : {"lru", "fifo"}) {
      Hierarchy h({parse_level_spec(std::string("c=128:2:64:") + p)});
      for (uint64_t line : {0, 1, 0, 2, 0}) h.read(line * 64);
      CHECK(h.stats(0).misses == (std::string(p) == "lru" ? 3 : 4));
    }
  }
  SECTION("tree PLRU picks the way the tree points at") {
    // 4 ways, one set: fill A B C D, touch A, then E replaces the way the tree points to (C's half, then C).
    Hierarchy h({parse_level_spec("c=256:4:64:plru")});
    for (uint64_t line : {0, 1, 2, 3, 0, 4}) h.read(line * 64);
    h.read(2 * 64);  // C was evicted
    h.read(0);       // A survived
    CHECK(h.stats(0).misses == 6);
  }
  SECTION("writes allocate and dirty evictions are write-backs") {
    Hierarchy h(specs({"L1=128:1:64", "L2=1K:1:64"}));
    h.write(0);   // miss, L1 line dirty
    h.read(128);  // same L1 set: evicts the dirty line -> write-back into L2
    CHECK(h.stats(0).writebacks == 1);
    CHECK(h.stats(1).writebacks == 0);
    CHECK(h.stats(1).accesses == 2);
  }
  SECTION("an access spanning lines is one access per line") {
    Hierarchy h(specs({"L1=4K:4:64"}));
    h.read(60, 8);   // lines 0 and 1
    h.read(0, 192);  // lines 0, 1, 2
    CHECK(h.stats(0).accesses == 5);
    CHECK(h.stats(0).misses == 3);
  }
  SECTION("inclusive back-invalidation and exclusive victims") {
    HierarchyOptions o;
    o.inclusion = Inclusion::inclusive;
    Hierarchy inc(specs({"L1=256:4:64", "L2=128:2:64"}), o);  // L2 smaller than L1: inclusion bites
    for (uint64_t line : {0, 1, 2}) inc.read(line * 64);
    CHECK(inc.stats(0).invalidations == 1);
    inc.read(0);  // invalidated from L1 when L2 evicted it
    CHECK(inc.stats(0).misses == 4);
    o.inclusion = Inclusion::exclusive;
    Hierarchy exc(specs({"L1=128:2:64", "L2=256:4:64"}), o);
    for (uint64_t line : {0, 1, 2, 0}) exc.read(line * 64);
    CHECK(exc.stats(1).hits == 1);  // line 0 went to L2 as L1's victim and came back
  }
}

TEST_CASE("Addresses at the top of the address space and empty traces", "[sim]") {
  Hierarchy h(specs({"L1=4K:4:64", "L2=16K:4:64"}));
  CHECK(h.stats(0).accesses == 0);
  CHECK(h.stats(1).misses == 0);
  h.read(~uint64_t{0} - 3, 4);     // the last line
  h.read(~uint64_t{0} - 70, 200);  // runs past the top: stops at the last byte (two lines)
  CHECK(h.stats(0).accesses == 3);
  CHECK(h.stats(0).misses == 2);
  h.read(~uint64_t{0}, 0);  // empty access: nothing
  CHECK(h.stats(0).accesses == 3);
  // With the smallest lines, of 2 bytes, the last byte's line is 2^63 - 1: a first touch like any other
  // (a 1-byte line would be the all-ones number that marks an empty way, and is refused).
  for (const bool classify : {true, false}) {
    HierarchyOptions o;
    o.classify_misses = classify;
    Hierarchy small(specs({"L1=64:2:2", "L2=128:2:2"}), o);
    small.read(~uint64_t{0});
    small.read(~uint64_t{0} - 1);  // the same line
    small.read(0);
    CHECK(small.stats(0).accesses == 3);
    CHECK(small.stats(0).misses == 2);
    CHECK(small.stats(1).misses == 2);
    if (classify) CHECK(small.stats(0).compulsory == 2);
  }
}

TEST_CASE("Bad hierarchies are refused", "[sim]") {
  CHECK_THROWS_AS(Hierarchy({}), SpecError);
  CHECK_THROWS_WITH(Hierarchy(specs({"L1=1K:1:64", "L1=2K:1:64"})), Catch::Contains("used twice"));
  // Specs built in code, not parsed: a line of 1 byte, or of a size that is not a power of two.
  for (const uint32_t line : {1u, 0u, 48u}) {
    LevelSpec l = parse_level_spec("L2=1K:1:64");
    l.line = line;
    CHECK_THROWS_WITH(Hierarchy({parse_level_spec("L1=1K:1:64"), l}),
                      Catch::Contains("cache level L2: line size " + std::to_string(line)));
  }
  // At the top too (the set sampler is made from the top level before the check), and with no ways, no
  // size or a size that does not divide into sets.
  LevelSpec top = parse_level_spec("L1=1K:1:64");
  top.line = 0;
  CHECK_THROWS_WITH(Hierarchy({top}), Catch::Contains("cache level L1: line size 0"));
  for (const auto& [size, ways] : {std::pair<uint64_t, uint32_t>{1024, 0}, {0, 1}, {1000, 1}, {1024, 3}}) {
    top = parse_level_spec("L1=1K:1:64");
    top.size = size;
    top.ways = ways;
    CHECK_THROWS_WITH(Hierarchy({top}), Catch::Contains("do not divide into sets"));
  }
  HierarchyOptions o;
  o.inclusion = Inclusion::exclusive;
  CHECK_THROWS_WITH(Hierarchy(specs({"L1=1K:1:64", "L2=2K:1:128"}), o), Catch::Contains("one line size"));
  o = {};
  o.sample_every = 0;
  CHECK_THROWS_AS(Hierarchy(specs({"L1=1K:1:64"}), o), SpecError);
  // More state than any machine has (2^39 sets) is refused before anything is allocated: an allocation
  // would throw std::bad_alloc instead, or succeed and leave the filling to the out-of-memory killer.
  HierarchyOptions plain;
  plain.classify_misses = false;
  CHECK_THROWS_WITH(Hierarchy(specs({"L1=48K:12:64", "L2=1024G:1:2"}), plain),
                    Catch::Contains("cache L1=48K:12:64:lru + L2=1024G:1:2:lru: ") &&
                        Catch::Contains("GiB of state to simulate"));
  // The classification's shadow numbers its lines in 32 bits: with it, a level of more than 4294967294
  // lines is refused once the memory check has passed (here only with a larger limit than this machine's:
  // such a level's tags alone take 32 GiB), and one of exactly 4294967294 is not.
  CHECK_THROWS_WITH(Hierarchy(specs({"L1=48K:12:64", "L3=256G:16:64"})),
                    Catch::Contains("GiB of state to simulate"));
  const uint64_t huge = uint64_t{1} << 50;
  CHECK_THROWS_WITH(Hierarchy::check(specs({"L1=48K:12:64", "L3=256G:16:64"}), {}, huge),
                    Catch::Contains("miss classification follows at most 4294967294 lines a level") &&
                        Catch::Contains("L3=256G:16:64:lru holds 4294967296"));
  CHECK_NOTHROW(Hierarchy::check(specs({"L1=48K:12:64", "L3=256G:16:64"}), plain, huge));
  CHECK_NOTHROW(Hierarchy::check(specs({"L3=274877906816:1:64"}), {}, huge));  // 4294967294 lines
  CHECK_THROWS_AS(Hierarchy::check(specs({"L3=274877906880:1:64"}), {}, huge), SpecError);  // one more
  CHECK(Hierarchy::state_bytes(specs({"L1=48K:12:64", "L2=1M:8:64"})) ==
        CacheLevel::state_bytes(parse_level_spec("L1=48K:12:64")) +
            CacheLevel::state_bytes(parse_level_spec("L2=1M:8:64")));
  CHECK(parse_inclusion("exclusive") == Inclusion::exclusive);
  CHECK_THROWS_AS(parse_inclusion("mostly"), SpecError);
}

TEST_CASE("The set sampler keeps exactly ceil(S/N) sets, spread by a permutation", "[sim][sampling]") {
  for (uint64_t sets : {64ull, 48ull, 2048ull, 1ull, 7ull}) {
    for (uint32_t n : {1u, 2u, 3u, 16u, 64u}) {
      const SetSampler s(sets, n);
      uint64_t kept = 0;
      for (uint64_t set = 0; set < sets; ++set) kept += s.take(set) ? 1 : 0;
      INFO(sets << " sets, 1/" << n);
      CHECK(kept == (sets + n - 1) / n);
      CHECK(s.chosen() == kept);
      // Lines of a kept set are all kept: sampling is by set.
      for (uint64_t set = 0; set < sets; ++set) CHECK(s.take(set) == s.take(set + 5 * sets));
      CHECK(s.scale(kept) == sets);
      // The batch path's table says the same of every set, where there is one.
      REQUIRE((s.table() != nullptr) == (kept < sets));
      if (s.table())
        for (uint64_t set = 0; set < sets; ++set) CHECK(bool(s.table()[set]) == s.take(set));
    }
  }
  // No table past 64K sets: the batch path asks take() instead.
  CHECK(SetSampler(65536, 4).table() != nullptr);
  CHECK(SetSampler(65537, 4).table() == nullptr);
  // Not simply every N-th set: the kept sets of 64 at 1/4 are not {0, 4, 8, ...}.
  const SetSampler s(64, 4);
  bool every_fourth = true;
  for (uint64_t set = 0; set < 64; ++set) every_fourth &= s.take(set) == (set % 4 == 0);
  CHECK_FALSE(every_fourth);
}

TEST_CASE("Sampling error shrinks as the sampled fraction grows", "[sim][sampling]") {
  // A cache with many sets and a trace that uses all of them: the estimate converges to the full count.
  const auto trace = random_trace(200000, 1 << 22, 11, 0.0);
  const std::vector<LevelSpec> levels = specs({"L1=256K:4:64"});
  HierarchyOptions o;
  o.classify_misses = false;
  Hierarchy full(levels, o);
  replay(full, trace);
  const double exact = double(full.stats(0).misses);
  std::vector<double> errors;
  for (uint32_t n : {64u, 16u, 4u, 2u, 1u}) {
    o.sample_every = n;
    Hierarchy h(levels, o);
    replay(h, trace);
    errors.push_back(std::abs(double(h.stats(0).misses) - exact) / exact);
  }
  INFO("errors at 1/64, 1/16, 1/4, 1/2, 1: " << errors[0] << " " << errors[1] << " " << errors[2] << " "
                                             << errors[3]);
  CHECK(errors[4] == 0.0);
  CHECK(errors[0] < 0.2);
  CHECK(errors[3] < errors[0]);
  CHECK(errors[2] < errors[0]);
}

TEST_CASE("Copy-back and invalidate records: known answers in every level", "[sim][control]") {
  for (const bool classify : {false, true}) {
    HierarchyOptions o;
    o.classify_misses = classify;
    Hierarchy h(specs({"L1=256:2:64", "L2=1K:4:128"}), o);
    h.write(0x1000, 8);
    h.copy_back(0x1000, false);  // L1's dirty line goes to L2 (dirty there), which writes it back in turn
    CHECK(h.stats(0).writebacks == 1);
    CHECK(h.stats(1).writebacks == 1);
    h.copy_back(0x1000, false);  // clean everywhere now
    CHECK(h.stats(0).writebacks == 1);
    CHECK(h.stats(1).writebacks == 1);
    h.read(0x1004);  // still held: a hit
    CHECK(h.stats(0).misses == 1);
    h.write(0x1008);  // the last line again, but clean since the copy-back: dirty once more
    h.copy_back(0x1000, false);
    CHECK(h.stats(0).writebacks == 2);
    h.invalidate(0x1000, false);  // gone from both levels, with no write-back
    CHECK(h.stats(0).invalidations == 1);
    CHECK(h.stats(1).invalidations == 1);
    h.read(0x1000);
    CHECK(h.stats(0).misses == 2);
    CHECK(h.stats(1).misses == 2);
    if (classify) {  // a line invalidated is new again, as DineroIV's -ccc has it
      CHECK(h.stats(0).compulsory == 2);
      CHECK(h.stats(1).compulsory == 2);
    }
    // Every line: four dirty lines in L1 (two sets of two ways), then all invalidated.
    for (uint64_t a : {0x0, 0x40, 0x80, 0xc0}) h.write(a);
    const LevelStats before = h.stats(0), below = h.stats(1);
    h.copy_back(0, true);
    CHECK(h.stats(0).writebacks == before.writebacks + 4);
    h.invalidate(0, true);
    CHECK(h.stats(0).invalidations == before.invalidations + 4);
    for (uint64_t a : {0x0, 0x40, 0x80, 0xc0}) h.read(a);
    CHECK(h.stats(0).misses == before.misses + 4);
    CHECK(h.stats(1).misses == below.misses + 2);  // L2's lines are 128 bytes: two, gone too
  }
}

TEST_CASE("Copy-backs leave the top level's counts alone, a whole invalidation starts it afresh",
          "[sim][control]") {
  const std::vector<Access> trace = random_trace(20000, 1 << 15, 7, 0.3);
  const std::vector<Access> rest = random_trace(20000, 1 << 15, 8, 0.3);
  for (const char* policy : {"lru", "fifo", "plru", "random"})
    for (const Inclusion inclusion : {Inclusion::non_inclusive, Inclusion::inclusive, Inclusion::exclusive})
      for (const bool classify : {false, true}) {
        const std::string p = policy;
        const auto levels = specs({("L1=2K:4:64:" + p).c_str(), ("L2=8K:8:64:" + p).c_str()});
        HierarchyOptions o;
        o.inclusion = inclusion;
        o.classify_misses = classify;
        INFO(policy << " " << inclusion_name(inclusion) << " classify " << classify);
        // Copy-backs every 97 accesses change no line's place: the top level hits and misses as before.
        Hierarchy plain(levels, o), cleaned(levels, o);
        for (size_t i = 0; i < trace.size(); ++i) {
          const Access& a = trace[i];
          plain.access(a.address, a.size, a.kind == AccessKind::write);
          cleaned.access(a.address, a.size, a.kind == AccessKind::write);
          if (i % 97 == 0) cleaned.copy_back(a.address, i % 3 == 0);
        }
        LevelStats x = plain.stats(0), y = cleaned.stats(0);
        // (Exclusive: a dirty line moving between the levels counts a write-back each time it goes down,
        // and a copy-back cleans it for good.)
        if (inclusion != Inclusion::exclusive) CHECK(y.writebacks >= x.writebacks);
        x.writebacks = y.writebacks = 0;
        if (inclusion != Inclusion::non_inclusive) {
          // A copy-back may fill a line below (or, exclusive, not): evictions there may reach the top.
          x.invalidations = y.invalidations = 0;
        }
        if (inclusion == Inclusion::non_inclusive) CHECK(x == y);
        // Invalidating everything: what follows counts as on a new hierarchy (but random replacement's
        // sequence, which goes on).
        if (p == "random") continue;
        Hierarchy used(levels, o), fresh(levels, o);
        replay(used, trace);
        used.invalidate(0, true);
        used.reset_counts();
        replay(used, rest);
        replay(fresh, rest);
        for (size_t l = 0; l < levels.size(); ++l) CHECK(used.stats(l) == fresh.stats(l));
      }
}

TEST_CASE("A trace's records in one call count as its accesses one at a time, fetches and controls in place",
          "[sim][control]") {
  std::vector<Access> trace = random_trace(30000, 1 << 16, 11, 0.35);
  // Instruction fetches, copy-backs and invalidates among them, and accesses over two lines.
  for (size_t i = 0; i < trace.size(); i += 37) trace[i].kind = AccessKind::instruction;
  for (size_t i = 5; i < trace.size(); i += 1001)
    trace[i] = {trace[i].address, i % 2 ? 1u : 0u, AccessKind::copy_back};
  for (size_t i = 9; i < trace.size(); i += 1503)
    trace[i] = {trace[i].address, i % 3 ? 1u : 0u, AccessKind::invalidate};
  for (size_t i = 3; i < trace.size(); i += 101)
    trace[i].address = (trace[i].address | 63) - 2, trace[i].size = 8;
  for (const char* policy : {"lru", "fifo", "plru"})
    for (const Inclusion inclusion : {Inclusion::non_inclusive, Inclusion::inclusive, Inclusion::exclusive})
      for (const bool classify : {false, true})
        for (const char* sets : {"2K:4:64", "3K:4:64"}) {  // a power of two of sets, and not
          const std::string p = policy;
          const auto levels =
              specs({("L1=" + std::string(sets) + ":" + p).c_str(), ("L2=16K:8:64:" + p).c_str()});
          HierarchyOptions o;
          o.inclusion = inclusion;
          o.classify_misses = classify;
          INFO(policy << " " << sets << " " << inclusion_name(inclusion) << " classify " << classify);
          Hierarchy one(levels, o), batch(levels, o);
          uint64_t data = 0, control = 0;
          for (const Access& a : trace) {
            if (a.kind == AccessKind::instruction) continue;
            if (a.kind == AccessKind::copy_back || a.kind == AccessKind::invalidate) {
              a.kind == AccessKind::copy_back ? one.copy_back(a.address, a.size == 0)
                                              : one.invalidate(a.address, a.size == 0);
              ++control;
              continue;
            }
            one.access(a.address, a.size, a.kind == AccessKind::write);
            ++data;
          }
          uint64_t counted = 0;
          CHECK(raycurve::sim::replay(batch, trace, &counted) == data);
          CHECK(counted == control);
          for (size_t l = 0; l < levels.size(); ++l) CHECK(batch.stats(l) == one.stats(l));
        }
}
