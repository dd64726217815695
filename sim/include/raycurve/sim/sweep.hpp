// One pass for a whole sweep of LRU caches (Mattson's stack algorithm, per set count).
//
// For LRU, an access hits in a cache of S sets and A ways exactly when fewer than A distinct lines of its
// set were used since its line's last use: its stack distance within the set. One pass per distinct set
// count S therefore gives the hits of every associativity at once; keeping each set's stack only as deep
// as the largest associativity asked for at that S makes the pass cheap. Repeats of the previous line are
// hits at distance 0 in every configuration and skip the stacks. The result equals simulating each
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
        for (Group& g : groups_) g.access(line);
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
    void access(uint64_t line);
  };
  SweepSpec spec_;
  unsigned shift_;
  std::vector<Group> groups_;
  uint64_t accesses_ = 0, repeats_ = 0;
  uint64_t previous_ = ~uint64_t{0};
};

}  // namespace raycurve::sim
