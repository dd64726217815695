#include "raycurve/sim/partition.hpp"

#include <catch2/catch.hpp>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "raycurve/sim/error.hpp"
#include "raycurve/sim/trace.hpp"
#include "sim_traces.hpp"
#include "support.hpp"

using namespace raycurve::sim;
using namespace raycurve::sim::testing;

namespace {

std::vector<LevelSpec> specs(std::initializer_list<std::string> texts) {
  std::vector<LevelSpec> out;
  for (const std::string& t : texts) out.push_back(parse_level_spec(t));
  return out;
}

HierarchyOptions plain(Inclusion inclusion = Inclusion::non_inclusive) {
  HierarchyOptions o;
  o.classify_misses = false;
  o.inclusion = inclusion;
  return o;
}

// A program-like trace: reads and writes of sizes 1..16, some over two lines, with instruction fetches,
// copy-backs and invalidates among them.
std::vector<Access> mixed_trace(size_t n, uint64_t seed) {
  std::vector<Access> t = random_trace(n, 1 << 17, seed, 0.3);
  for (size_t i = 0; i < t.size(); i += 29) t[i].kind = AccessKind::instruction;
  for (size_t i = 3; i < t.size(); i += 97) t[i].address = (t[i].address | 63) - 3, t[i].size = 8;
  for (size_t i = 7; i < t.size(); i += 2003) t[i] = {t[i].address, i % 2 ? 1u : 0u, AccessKind::copy_back};
  for (size_t i = 11; i < t.size(); i += 3001) t[i] = {t[i].address, i % 4 ? 1u : 0u, AccessKind::invalidate};
  return t;
}

void check_same(const std::vector<LevelSpec>& levels, const HierarchyOptions& o,
                const std::vector<Access>& trace, uint32_t threads) {
  Hierarchy one(levels, o);
  uint64_t control_one = 0;
  const uint64_t data = replay(one, trace, &control_one);
  // Blocks of a trace, split by the threads; the whole trace arranged first (--read-first); blocks
  // arranged as a reading thread does; and accesses given one at a time (gathered into blocks).
  PartitionedHierarchy blocks(levels, o, threads), presplit(levels, o, threads), arranged(levels, o, threads),
      single(levels, o, threads);
  REQUIRE(blocks.threads() == threads);
  uint64_t control = 0;
  CHECK(replay(blocks, trace, &control) == data);
  CHECK(control == control_one);
  std::vector<Access> whole = trace;
  std::vector<uint64_t> whole_info;
  presplit.arrange(whole, whole_info);
  control = 0;
  uint64_t whole_fetches = 0;
  CHECK(presplit.records_arranged(whole, whole_info, &control, &whole_fetches) == data);
  CHECK(control == control_one);
  CHECK(whole_fetches + data + control == trace.size());
  uint64_t arranged_data = 0, fetches = 0;
  control = 0;
  for (size_t at = 0; at < trace.size(); at += 5000) {
    std::vector<Access> block(trace.begin() + long(at),
                              trace.begin() + long(std::min(trace.size(), at + 5000)));
    std::vector<uint64_t> info;
    arranged.arrange(block, info);
    arranged_data += arranged.records_arranged(block, info, &control, &fetches);
  }
  CHECK(arranged_data == data);
  CHECK(control == control_one);
  CHECK(fetches + data + control == trace.size());
  for (const Access& a : trace) {
    if (a.kind == AccessKind::read || a.kind == AccessKind::write)
      single.access(a.address, a.size, a.kind == AccessKind::write);
    else if (a.kind == AccessKind::copy_back)
      single.copy_back(a.address, a.size == 0);
    else if (a.kind == AccessKind::invalidate)
      single.invalidate(a.address, a.size == 0);
  }
  for (size_t l = 0; l < levels.size(); ++l) {
    INFO("level " << levels[l].name);
    const LevelStats expected = one.stats(l);
    CHECK(blocks.stats(l) == expected);
    CHECK(presplit.stats(l) == expected);
    CHECK(arranged.stats(l) == expected);
    CHECK(single.stats(l) == expected);
  }
}

}  // namespace

TEST_CASE("Set-partitioned threads count exactly what one thread counts", "[sim][partition]") {
  const std::vector<Access> trace = mixed_trace(120000, 5);
  for (const char* policy : {"lru", "fifo", "plru"})
    for (const Inclusion inclusion : {Inclusion::non_inclusive, Inclusion::inclusive, Inclusion::exclusive})
      for (const uint32_t threads : {2u, 4u}) {
        const std::string p = policy;
        // Equal lines; an L2 of longer lines; a 12-way L1 (64 sets) and a 3 MiB L3 (3072 sets, not a
        // power of two).
        std::vector<std::vector<LevelSpec>> hierarchies = {
            specs({"L1=4K:4:64:" + p, "L2=32K:8:64:" + p}),
            specs({"L1=48K:12:64:" + p, "L2=256K:8:64:" + p, "L3=3M:16:64:" + p}),
        };
        if (inclusion != Inclusion::exclusive)
          hierarchies.push_back(specs({"L1=4K:4:32:" + p, "L2=64K:8:128:" + p}));
        for (const auto& levels : hierarchies) {
          INFO(policy << " " << inclusion_name(inclusion) << " threads " << threads << " "
                      << to_string(levels[0]) << " + " << to_string(levels[1]));
          check_same(levels, plain(inclusion), trace, threads);
        }
      }
}

TEST_CASE("What cannot be partitioned is said, with how many threads can be", "[sim][partition]") {
  const auto levels = specs({"L1=32K:8:64", "L2=1M:8:64"});
  CHECK(plan_partitions(levels, plain(), 1).threads == 1);
  CHECK(plan_partitions(levels, plain(), 1).reason.empty());
  CHECK(plan_partitions(levels, plain(), 16).threads == 16);
  CHECK(plan_partitions(levels, plain(), 16).reason.empty());
  const PartitionPlan three = plan_partitions(levels, plain(), 3);
  CHECK(three.threads == 2);
  CHECK(three.reason == "partitions come in powers of two");
  // 64 sets in L1: 64 partitions at most.
  const PartitionPlan many = plan_partitions(levels, plain(), 128);
  CHECK(many.threads == 64);
  CHECK(many.reason == "level L1 has 64 sets, not a multiple of 128");
  // 128-byte lines below 32-byte ones: L1's 4 lines per widest line leave 128 / 4 = 32 partitions.
  const PartitionPlan wide = plan_partitions(specs({"L1=16K:4:32", "L2=256K:8:128"}), plain(), 64);
  CHECK(wide.threads == 32);
  CHECK(wide.reason ==
        "level L1 has 128 sets, not a multiple of 256 (its lines per widest line times the partitions)");
  const PartitionPlan odd = plan_partitions(specs({"L1=24K:8:64", "L2=1M:8:64"}), plain(), 4);  // 48 sets
  CHECK(odd.threads == 4);
  CHECK(plan_partitions(specs({"L1=24K:8:64"}), plain(), 32).threads == 16);
  CHECK(plan_partitions(specs({"L1=24K:8:64"}), plain(), 32).reason ==
        "level L1 has 48 sets, not a multiple of 32");
  const PartitionPlan random = plan_partitions(specs({"L1=32K:8:64:random"}), plain(), 2);
  CHECK(random.threads == 1);
  CHECK(random.reason == "level L1 replaces at random, by one sequence for all its sets");
  HierarchyOptions classified = plain();
  classified.classify_misses = true;
  CHECK(plan_partitions(levels, classified, 2).threads == 1);
  CHECK(plan_partitions(levels, classified, 2).reason.find("miss classification") != std::string::npos);
  HierarchyOptions sampled = plain();
  sampled.sample_every = 4;
  CHECK(plan_partitions(levels, sampled, 2).threads == 1);
  // A partitioning the levels do not allow is refused where it is made.
  CHECK_THROWS_AS(PartitionedHierarchy(specs({"L1=32K:8:64:random"}), plain(), 2), SpecError);
  CHECK_THROWS_AS(PartitionedHierarchy(levels, classified, 2), SpecError);
  CHECK_THROWS_AS(PartitionedHierarchy(levels, plain(), 3), SpecError);
  HierarchyOptions bad = plain();
  bad.partitions = 2;
  bad.partition = 2;
  CHECK_THROWS_AS(Hierarchy(levels, bad), SpecError);
}

TEST_CASE("A partition alone counts its own lines, and the partitions add up", "[sim][partition]") {
  const std::vector<Access> trace = mixed_trace(40000, 9);
  const auto levels = specs({"L1=2K:2:64", "L2=16K:4:64"});
  Hierarchy whole(levels, plain());
  replay(whole, trace);
  LevelStats sum[2];
  for (uint32_t k = 0; k < 4; ++k) {
    HierarchyOptions o = plain();
    o.partitions = 4;
    o.partition = k;
    Hierarchy part(levels, o);
    replay(part, trace);
    for (size_t l = 0; l < 2; ++l) {
      const LevelStats s = part.stats(l);
      CHECK(s.accesses > 0);
      CHECK(s.accesses < whole.stats(l).accesses);
      sum[l] += s;
    }
  }
  for (size_t l = 0; l < 2; ++l) CHECK(sum[l] == whole.stats(l));
}

TEST_CASE("A trace read ahead and arranged on the reading thread counts as one thread does",
          "[sim][partition]") {
  const std::vector<Access> trace = mixed_trace(200000, 13);
  const std::string path = (raycurve::test::scratch() / "partition.din").string();
  {
    std::ofstream out(path);
    DinWriter din(out);
    for (const Access& a : trace) {
      if (a.kind == AccessKind::instruction)
        din.instruction(a.address, a.size);
      else if (a.kind == AccessKind::copy_back)
        din.copy_back(a.address, a.size == 0);
      else if (a.kind == AccessKind::invalidate)
        din.invalidate(a.address, a.size == 0);
      else
        din.access(a.address, a.size, a.kind == AccessKind::write);
    }
  }
  const auto levels = specs({"L1=8K:4:64", "L2=64K:8:64"});
  Hierarchy one(levels, plain());
  uint64_t control_one = 0;
  const uint64_t data_one = replay(one, read_trace(path, TraceFormat::din), &control_one);
  PartitionedHierarchy parted(levels, plain(), 2);
  ReadAhead reader(
      path, TraceFormat::din, false, ReadAhead::Threading::always,
      [&parted](std::vector<Access>& block, std::vector<uint64_t>& info) { parted.arrange(block, info); });
  uint64_t data = 0, control = 0, fetches = 0;
  for (;;) {
    const std::vector<Access>& block = reader.next();
    if (block.empty()) break;
    data += parted.records_arranged(block, reader.info(), &control, &fetches);
  }
  std::filesystem::remove(path);
  CHECK(data == data_one);
  CHECK(control == control_one);
  CHECK(data + control + fetches == trace.size());
  for (size_t l = 0; l < levels.size(); ++l) CHECK(parted.stats(l) == one.stats(l));
}
