// One pass for a whole sweep of LRU caches (Mattson's stack algorithm, per set count).
//
// For LRU, an access hits in a cache of S sets and A ways exactly when fewer than A distinct lines of its
// set were used since its line's last use: its stack distance within the set. One pass per distinct set
// count S therefore gives the hits of every associativity at once; keeping each set's stack only as deep
// as the largest associativity asked for at that S makes the pass cheap. Repeats of the previous line are
// hits at distance 0 in every configuration and skip the stacks.
//
// Lines are gathered in batches and each batch runs through one set count at a time, coarsest first, so
// that only that set count's stacks are in the host's caches while it runs. A line found most recent in
// its set (distance 0) at one set count is also most recent at every finer set count that the coarser one
// divides (its set there holds a subset of the lines, the line still first), where the access changes
// nothing: such lines are counted and dropped from the batch before the finer set counts see it, which
// keeps the order of the rest and therefore every stack exact. The result equals simulating each
// configuration alone (tests/sweep_test.cpp), for any set count, power of two or not.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "raycurve/sim/hierarchy.hpp"

namespace raycurve::sim {

struct SweepSpec {
  std::vector<uint64_t> sizes;  // bytes
  std::vector<uint32_t> ways;
  uint32_t line = 64;
};

// "sizes=1K..512K,ways=1,2,4,line=16": sizes a doubling range A..B (B = A * 2^k) or a list; ways a list;
// line one value.
// Throws SpecError saying what is wrong.
SweepSpec parse_sweep(const std::string& text);

struct SweepResult {
  uint64_t size;
  uint32_t ways;
  uint32_t line;
  uint64_t sets;
  uint64_t accesses, hits, misses;
};

class LruSweep final : public AccessSink {
 public:
  // Throws SpecError for configurations that do not divide into sets.
  explicit LruSweep(const SweepSpec& spec);
  LruSweep(const LruSweep&) = delete;  // it points into its own buffer
  LruSweep& operator=(const LruSweep&) = delete;

  void access(uint64_t address, uint32_t size, bool write) override {
    (void)write;
    if (size == 0) return;
    const uint64_t end = address + (size - 1) < address ? ~uint64_t{0} : address + (size - 1);
    const uint64_t first = address >> shift_, last = end >> shift_;
    // Every line is stored, repeats too: flush() counts them and drops the repeats four at a time, so
    // that one pointer is all an access changes. (Counting each access, comparing it with the line
    // before and keeping that line chained every access to the previous one's stores: the gathering
    // alone took 2-2.5x as long.)
    for (uint64_t line = first;; ++line) {
      *cursor_++ = line;
      if (cursor_ >= batch_end_) [[unlikely]]
        flush();
      if (line == last) break;
    }
  }

  // As access() for each, a register of reads at a time, the repeats dropped as they come. (One body for
  // both, access() calling it with one address, measured 1.7x slower one access at a time.)
  void reads(const uint64_t* addresses, size_t n, uint32_t size) override;

  // Runs the lines gathered so far through the stacks (results() does it too).
  void flush();
  // Zeroes the counts and keeps the stacks: the end of a warm-up.
  void reset_counts();
  // In the order of the spec: sizes outer, ways inner.
  std::vector<SweepResult> results();
  // The pass's work so far (flush() first): how many times a line ran through one set count's stacks,
  // summed over the set counts. A configuration simulated alone looks up each access once; the sweep
  // looks up only the lines that are not repeats, at each set count where a coarser one did not find
  // them most recent.
  uint64_t stack_visits();

 private:
  // Lines are run through the stacks once kBatch have gathered (repeats included); reads() may gather
  // up to 7 more.
  static constexpr size_t kBatch = 4096;
  struct Group {
    uint64_t sets;
    bool pow2;
    uint32_t depth;
    std::vector<uint64_t> stacks;     // sets * depth, most recent first
    std::vector<uint64_t> histogram;  // hits by stack distance 0..depth-1, then misses beyond
    bool refined_by_rest = false;     // every later group's set count is a multiple of this one's
    uint64_t visits = 0;              // lines run through these stacks
    // Runs lines[0, n) through the stacks. With `drop`, the lines found at distance 0 are removed from
    // the array (the others keep their order); returns how many remain.
    size_t run(uint64_t* lines, size_t n, bool drop);
    // Whether this group and the next can run in one loop (both powers of two, depths 1, 2 or 4, and
    // this one refined by the rest, so that its distance-0 lines skip the next one).
    bool pairs_with(const Group& next) const;
    // This group and the next in one loop; `drop` applies to the next group's distance-0 lines and
    // *dropped_here counts this group's.
    size_t run_with(Group& next, uint64_t* lines, size_t n, bool drop, uint64_t* dropped_here);
    uint64_t* stack_of(uint64_t line);
    template <uint32_t D, bool Pow2>
    size_t run_fixed(uint64_t* lines, size_t n, bool drop);
    template <uint32_t D1, uint32_t D2>
    size_t run_pair(Group& next, uint64_t* lines, size_t n, bool drop, uint64_t* dropped_here);
  };
  SweepSpec spec_;
  unsigned shift_;
  std::vector<Group> groups_;
  // The gathered lines from pending_[1]; pending_[0] holds the last line of the batch before.
  std::vector<uint64_t> pending_;
  uint64_t* cursor_;                      // where the next line goes
  uint64_t* batch_end_;                   // pending_ + 1 + kBatch
  uint64_t accesses_ = 0, gathered_ = 0;  // accesses run through flush(), and those not repeats
  // Of the lines gathered since the last flush, how many reads() stored (its repeats dropped) and how
  // many accesses they stand for.
  uint64_t batched_entries_ = 0, batched_accesses_ = 0;
};

}  // namespace raycurve::sim
