// A hierarchy simulated on several threads, each holding a partition of every level's sets, so that the
// counts are exactly those of one thread (tests/partition_test.cpp).
//
// A line's sets at every level are decided by its address bits above the level's line offset; where
// every level's set count is a multiple of P times its lines per widest line (P a power of two), the P
// values of the address bits just above the widest line offset never share a set at any level, and each
// thread simulates the lines of one value (HierarchyOptions::partitions). A block of records goes in
// two steps: each thread splits 1/P of it by partition (without a branch on whose a record is: a
// partition bit is a line's low set bit, random), then each simulates its partition's records from every
// thread's split, in order. (Each thread filtering the whole block for its own records, as a partition's
// Hierarchy does alone, cost as much per record as simulating it: two threads were slower than one on a
// render's trace.) Where the levels do not allow the threads asked for
// (set counts, random replacement, miss classification, set sampling), plan_partitions() says how many
// they allow and why.
#pragma once

#include <atomic>
#include <exception>
#include <memory>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include "raycurve/sim/hierarchy.hpp"

namespace raycurve::sim {

struct PartitionPlan {
  uint32_t threads = 1;  // the most that the hierarchy allows, up to those asked
  std::string reason;    // why fewer than asked; empty where all
};
// The largest power of two up to `asked` (at least 1) that the levels and options allow.
PartitionPlan plan_partitions(const std::vector<LevelSpec>& levels, const HierarchyOptions& options,
                              uint32_t asked);

class PartitionedHierarchy final : public AccessSink {
 public:
  // `threads` partitions (a power of two that plan_partitions allows; throws SpecError otherwise), one
  // on this thread and the rest on threads of their own.
  PartitionedHierarchy(const std::vector<LevelSpec>& levels, HierarchyOptions options, uint32_t threads);
  ~PartitionedHierarchy() override;  // stops the threads and waits for them
  PartitionedHierarchy(const PartitionedHierarchy&) = delete;
  PartitionedHierarchy& operator=(const PartitionedHierarchy&) = delete;

  // The accesses given one at a time or in small batches are gathered into blocks, which the threads
  // simulate together; a trace's block of records goes to them as it is.
  void access(uint64_t address, uint32_t size, bool write) override;
  void reads(const uint64_t* addresses, size_t n, uint32_t size) override;
  uint64_t records(const Access* records, size_t n, uint64_t* control) override;
  void copy_back(uint64_t address, bool all) override;
  void invalidate(uint64_t address, bool all) override;
  // Simulates what is gathered.
  void flush();

  // A block split by partition before it is simulated, where its records are made (ReadAhead's Arrange
  // on the reading thread), or a whole trace read first: then each thread runs through its own records
  // with no step in between. Splitting costs about 1.3 ns a record here, 70% of simulating a render's
  // trace. The block is regrouped by partition (instruction fetches dropped) and `info` holds the P + 1
  // bounds of the groups, then the data accesses, the copy-backs and invalidates, and the instruction
  // fetches. Not to be called from two threads at once (it keeps its scratch space).
  void arrange(std::vector<Access>& block, std::vector<uint64_t>& info);
  // Simulates an arranged block: returns its data accesses, adds its copy-backs and invalidates to
  // *control and its instruction fetches to *fetches.
  uint64_t records_arranged(const std::vector<Access>& block, const std::vector<uint64_t>& info,
                            uint64_t* control, uint64_t* fetches);

  size_t level_count() const { return parts_.front()->level_count(); }
  const LevelSpec& spec(size_t level) const { return parts_.front()->spec(level); }
  uint32_t threads() const { return uint32_t(parts_.size()); }
  // The partitions' counts, added (what gathered accesses there are are simulated first).
  LevelStats stats(size_t level);
  void reset_counts();

 private:
  static constexpr size_t kGather = size_t{1} << 15, kPiece = size_t{1} << 15;
  void gather(uint64_t address, uint32_t size, AccessKind kind);
  // Every partition simulates its records of [records, records + n), kPiece records at a time.
  uint64_t run(const Access* records, size_t n, uint64_t* control);
  // Thread k's part of a piece: its share split, then its partition simulated.
  void step(size_t k);
  void work(size_t k);
  void stop();  // ends the threads and waits for them
  // Where a record goes: its partition, parts_.size() for every partition (it spans lines, or is a
  // copy-back or invalidate of every line), or parts_.size() + 1 for none (an instruction fetch).
  uint64_t where(const Access& a) const;

  struct Split {
    std::vector<Access> to;  // the records for one partition, from one thread's share
    size_t count = 0;
  };
  std::vector<std::unique_ptr<Hierarchy>> parts_;
  std::vector<Access> gathered_;
  // splits_[k * P + j]: thread k's share's records for partition j; data_/control_ their counts by k.
  std::vector<Split> splits_;
  std::vector<uint64_t> data_, control_;
  std::vector<size_t> counts_;  // step()'s counts of each partition's records, a row per thread
  // The piece the threads are on, announced by a new generation; each thread reports its split, then
  // its simulation, done.
  const Access* block_ = nullptr;
  size_t block_size_ = 0;
  // Set: each thread runs through its own span of records instead.
  std::vector<std::span<const Access>> spans_;
  bool spanned_ = false;
  void run_spans();
  std::vector<Access> arranged_;  // arrange()'s scratch
  std::vector<uint64_t> arranged_n_;
  std::atomic<uint64_t> generation_{0};
  std::atomic<uint32_t> split_{0}, done_{0};
  bool stop_ = false;
  std::vector<std::exception_ptr> errors_;
  std::vector<std::thread> threads_;
};

}  // namespace raycurve::sim
