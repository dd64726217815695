// One cache level: sets of ways holding line addresses, with a replacement policy.
//
// Lines are addresses divided by the line size. The set of a line is line mod sets, so set counts that
// are not powers of two work (a mask is used when they are). Policies:
//   lru     least recently used (a per-way time stamp; the oldest goes)
//   plru    tree pseudo-LRU: a binary tree over the ways (rounded up to a power of two) whose bits point
//           away from the most recent access; a victim is found by following the bits, stepping into the
//           other subtree where the pointed one holds no real way
//   fifo    first in, first out (the stamp is set on fill only)
//   random  a seeded, reproducible uniform choice
// Empty ways are always filled first, lowest way first.
#pragma once

#include <cstdint>
#include <vector>

#include "raycurve/sim/spec.hpp"

namespace raycurve::sim {

struct LevelStats {
  uint64_t accesses = 0, hits = 0, misses = 0, evictions = 0, writebacks = 0;
  // Lines removed because a level below evicted them (inclusive hierarchies).
  uint64_t invalidations = 0;
  // Misses by cause, when the hierarchy classifies them: first touch (compulsory), also a miss in a fully
  // associative LRU cache of the same size (capacity), and the rest (conflict). They add up to misses.
  uint64_t compulsory = 0, capacity = 0, conflict = 0;
  bool operator==(const LevelStats&) const = default;
};

class CacheLevel {
 public:
  static constexpr uint64_t kInvalid = ~uint64_t{0};

  struct Victim {
    bool valid = false;
    uint64_t line = 0;
    bool dirty = false;
  };

  explicit CacheLevel(const LevelSpec& spec, uint64_t seed = 0x5eed);

  const LevelSpec& spec() const { return spec_; }
  unsigned line_shift() const { return line_shift_; }
  uint64_t sets() const { return sets_; }
  uint32_t ways() const { return ways_; }

  // Demand access: on a hit, updates the replacement state (and the dirty bit for a write) and returns
  // true; on a miss changes nothing and returns false.
  bool lookup(uint64_t line, bool write) {
    const uint64_t set = set_of(line);
    uint64_t* tags = &tags_[set * ways_];
    for (uint32_t w = 0; w < ways_; ++w) {
      if (tags[w] == line) {
        touch(set, w);
        if (write) dirty_[set * ways_ + w] = 1;
        return true;
      }
    }
    return false;
  }

  // Inserts a line that is not present, evicting if the set is full.
  Victim fill(uint64_t line, bool dirty);
  // Removes a line if present; returns whether it was, and its dirty bit.
  bool remove(uint64_t line, bool* dirty);
  // Sets the dirty bit of a present line without touching the replacement state.
  bool mark_dirty(uint64_t line);
  bool contains(uint64_t line) const;
  void clear();

 private:
  uint64_t set_of(uint64_t line) const { return sets_pow2_ ? (line & set_mask_) : line % sets_; }
  void touch(uint64_t set, uint32_t way) {
    switch (spec_.policy) {
      case Policy::lru: stamp_[set * ways_ + way] = ++clock_; break;
      case Policy::plru: plru_touch(set, way); break;
      case Policy::fifo:
      case Policy::random: break;
    }
  }
  void plru_touch(uint64_t set, uint32_t way);
  uint32_t plru_victim(uint64_t set) const;
  uint32_t victim_way(uint64_t set);
  uint64_t next_random();

  LevelSpec spec_;
  uint64_t sets_;
  uint32_t ways_;
  unsigned line_shift_;
  bool sets_pow2_;
  uint64_t set_mask_;
  uint32_t plru_leaves_ = 1;  // ways rounded up to a power of two
  std::vector<uint64_t> tags_;
  std::vector<uint64_t> stamp_;  // lru: last use; fifo: fill time
  std::vector<uint8_t> dirty_;
  std::vector<uint8_t> plru_;  // per set: plru_leaves_ - 1 tree bits, heap order (node n: children 2n+1, 2n+2)
  uint64_t clock_ = 0;
  uint64_t rng_;
};

}  // namespace raycurve::sim
