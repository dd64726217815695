// One pass for a whole sweep of LRU caches (Mattson's stack algorithm, per set count).
//
// For LRU, an access hits in a cache of S sets and A ways exactly when fewer than A distinct lines of its
// set were used since its line's last use: its stack distance within the set. One pass per distinct set
// count S therefore gives the hits of every associativity at once; keeping each set's stack only as deep
// as the largest associativity asked for at that S makes the pass cheap. Repeats of the previous line are
// hits at distance 0 in every configuration and skip the stacks, and so does a line found most recent in
// its set at some set count for every finer set count that it divides (its set there holds a subset of
// the lines, the line still first). The result equals simulating each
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

// "sizes=1K..512K,ways=1,2,4,line=16": sizes a doubling range A..B or a list; ways a list; line one value.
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

  void access(uint64_t address, uint32_t size, bool write) override {
    (void)write;
    if (size == 0) return;
    const uint64_t end = address + (size - 1) < address ? ~uint64_t{0} : address + (size - 1);
    const uint64_t first = address >> shift_, last = end >> shift_;
    for (uint64_t line = first;; ++line) {
      ++accesses_;
      if (line != previous_) [[unlikely]] {
        previous_ = line;
        // Set counts ascend. A line at distance 0 (most recent in its set) stays so in every finer set
        // count that the coarser one divides, where the access then changes nothing: count it, skip it.
        for (size_t i = 0; i < groups_.size(); ++i) {
          if (groups_[i].access(groups_[i].stack_of(line), line) == 0 && groups_[i].refined_by_rest) {
            for (size_t j = i + 1; j < groups_.size(); ++j) ++groups_[j].histogram[0];
            break;
          }
        }
      } else {
        ++repeats_;
      }
      if (line == last) break;
    }
  }

  // In the order of the spec: sizes outer, ways inner.
  std::vector<SweepResult> results() const;

 private:
  struct Group {
    uint64_t sets;
    bool pow2;
    uint32_t depth;
    std::vector<uint64_t> stacks;     // sets * depth, most recent first
    std::vector<uint64_t> histogram;  // hits by stack distance 0..depth-1, then misses beyond
    bool refined_by_rest = false;     // every later group's set count is a multiple of this one's
    uint64_t* stack_of(uint64_t line) { return &stacks[(pow2 ? (line & (sets - 1)) : line % sets) * depth]; }
    // Returns the stack distance (depth for a miss beyond the stack).
    uint32_t access(uint64_t* stack, uint64_t line);
  };
  SweepSpec spec_;
  unsigned shift_;
  std::vector<Group> groups_;
  uint64_t accesses_ = 0, repeats_ = 0;
  uint64_t previous_ = ~uint64_t{0};
};

}  // namespace raycurve::sim
