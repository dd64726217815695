// The plain reference simulator: the hierarchy semantics of raycurve/sim/hierarchy.hpp written the
// obvious way, with no shortcut (no repeat collapsing, no masks, no hashing): per set an array of ways
// with a recency array shifted on every access, std::set and std::list for the miss classification.
// Slow and easy to check by reading; the fast simulator must agree with it exactly, and the benchmark
// measures against it (it is the common design of cache simulators: linear tag search, array shift).
#pragma once

#include <algorithm>
#include <cstdint>
#include <list>
#include <map>
#include <numeric>
#include <set>
#include <vector>

#include "raycurve/random.hpp"
#include "raycurve/sim/hierarchy.hpp"

namespace raycurve::sim::reference {

class Level {
 public:
  struct Way {
    bool valid = false;
    uint64_t line = 0;
    bool dirty = false;
  };
  struct Victim {
    bool valid = false;
    uint64_t line = 0;
    bool dirty = false;
  };

  Level(const LevelSpec& s, uint64_t seed) : spec(s), rng(seed ^ 0x9e3779b97f4a7c15ULL) {
    sets.resize(s.sets());
    for (Set& set : sets) {
      set.ways.resize(s.ways);
      set.plru.assign(std::max<size_t>(1, leaves()) - 1, 0);
    }
  }

  LevelSpec spec;
  uint64_t line_of(uint64_t address) const { return address / spec.line; }

  int find(uint64_t line) const {
    const Set& set = sets[line % sets.size()];
    for (size_t w = 0; w < set.ways.size(); ++w)
      if (set.ways[w].valid && set.ways[w].line == line) return int(w);
    return -1;
  }

  bool lookup(uint64_t line, bool write) {
    Set& set = sets[line % sets.size()];
    const int w = find(line);
    if (w < 0) return false;
    if (write) set.ways[size_t(w)].dirty = true;
    used(set, size_t(w));
    return true;
  }

  Victim fill(uint64_t line, bool dirty) {
    Set& set = sets[line % sets.size()];
    size_t w = set.ways.size();
    for (size_t i = 0; i < set.ways.size(); ++i)
      if (!set.ways[i].valid) {
        w = i;
        break;
      }
    Victim v;
    if (w == set.ways.size()) {
      w = choose_victim(set);
      v = {true, set.ways[w].line, set.ways[w].dirty};
      forget(set, w);
    }
    set.ways[w] = {true, line, dirty};
    if (spec.policy == Policy::fifo)
      set.order.insert(set.order.begin(), w);
    else
      used(set, w);
    return v;
  }

  bool remove(uint64_t line, bool* dirty) {
    Set& set = sets[line % sets.size()];
    const int w = find(line);
    if (w < 0) return false;
    *dirty = set.ways[size_t(w)].dirty;
    set.ways[size_t(w)] = {};
    forget(set, size_t(w));
    return true;
  }

  bool mark_dirty(uint64_t line) {
    const int w = find(line);
    if (w < 0) return false;
    sets[line % sets.size()].ways[size_t(w)].dirty = true;
    return true;
  }

 private:
  struct Set {
    std::vector<Way> ways;
    std::vector<size_t> order;  // lru: most recent first; fifo: newest fill first
    std::vector<int> plru;      // tree bits, heap order; 1 = the victim is to the right
  };
  size_t leaves() const {
    size_t p = 1;
    while (p < spec.ways) p *= 2;
    return p;
  }
  void used(Set& set, size_t w) {
    if (spec.policy == Policy::lru) {
      // Array shift: take w out and put it in front.
      set.order.erase(std::remove(set.order.begin(), set.order.end(), w), set.order.end());
      set.order.insert(set.order.begin(), w);
    } else if (spec.policy == Policy::plru) {
      size_t node = 0, lo = 0, size = leaves();
      while (size > 1) {
        const size_t half = size / 2;
        const bool right = w >= lo + half;
        set.plru[node] = right ? 0 : 1;
        node = 2 * node + (right ? 2 : 1);
        if (right) lo += half;
        size = half;
      }
    }
  }
  void forget(Set& set, size_t w) {
    set.order.erase(std::remove(set.order.begin(), set.order.end(), w), set.order.end());
  }
  size_t choose_victim(Set& set) {
    switch (spec.policy) {
      case Policy::lru:
      case Policy::fifo:
        return set.order.back();
      case Policy::plru: {
        size_t node = 0, lo = 0, size = leaves();
        while (size > 1) {
          const size_t half = size / 2;
          const bool right = set.plru[node] == 1 && lo + half < spec.ways;
          node = 2 * node + (right ? 2 : 1);
          if (right) lo += half;
          size = half;
        }
        return lo;
      }
      case Policy::random: {
        return size_t(rng.below(spec.ways));  // floor(next * ways / 2^64)
      }
    }
    return 0;
  }
  std::vector<Set> sets;
  SplitMix64 rng;
};

class Hierarchy {
 public:
  Hierarchy(const std::vector<LevelSpec>& specs, HierarchyOptions o) : options(o) {
    for (size_t i = 0; i < specs.size(); ++i) {
      levels.emplace_back(specs[i], o.seed + 0x1000 * i);
      fa.emplace_back();
      seen.emplace_back();
    }
    stats.resize(specs.size());
  }

  void access(uint64_t address, uint32_t size, bool write) {
    if (size == 0) return;
    const uint64_t line_bytes = levels[0].spec.line;
    uint64_t end = address + (size - 1);
    if (end < address) end = ~uint64_t{0};
    for (uint64_t line = address / line_bytes; line <= end / line_bytes; ++line) {
      ++top_lines;
      if (chosen(line)) {
        if (options.inclusion == Inclusion::exclusive)
          exclusive(line, write);
        else
          demand(0, line * line_bytes, write);
      }
      if (line == ~uint64_t{0}) break;
    }
  }

  LevelStats result(size_t i) const {
    LevelStats s = stats[i];
    const uint64_t sets = levels[0].spec.sets(), k = (sets + options.sample_every - 1) / options.sample_every;
    __extension__ typedef unsigned __int128 U128;
    auto scale = [&](uint64_t& v) { v = uint64_t((U128(v) * sets + k / 2) / k); };
    for (uint64_t* v : {&s.accesses, &s.hits, &s.misses, &s.evictions, &s.writebacks, &s.invalidations,
                        &s.compulsory, &s.capacity, &s.conflict})
      scale(*v);
    if (i == 0 && options.sample_every > 1) {
      // The top level's accesses are counted in full; the estimated misses held to them.
      s.accesses = top_lines;
      if (s.misses > s.accesses) {
        for (uint64_t* v : {&s.compulsory, &s.capacity, &s.conflict})
          *v = uint64_t(U128(*v) * s.accesses / s.misses);
        s.misses = s.accesses;
      }
      s.hits = s.accesses - s.misses;
    }
    return s;
  }

 private:
  // The sampled lines: the top-level set s is kept when (s * m) mod sets < ceil(sets / N), m the first
  // number from 2654435761 up (in steps of 2) that shares no factor with the set count.
  bool chosen(uint64_t line) const {
    const uint64_t sets = levels[0].spec.sets(), k = (sets + options.sample_every - 1) / options.sample_every;
    uint64_t m = 2654435761u;
    while (std::gcd(m, sets) != 1) m += 2;
    __extension__ typedef unsigned __int128 U128;
    return uint64_t((U128(line % sets) * m) % sets) < k;
  }

  void classify(size_t i, uint64_t line, bool hit) {
    if (!options.classify_misses) return;
    const bool fresh = seen[i].insert(line).second;
    std::list<uint64_t>& lru = fa[i];
    const auto it = std::find(lru.begin(), lru.end(), line);
    const bool fa_hit = it != lru.end();
    if (fa_hit) lru.erase(it);
    lru.push_front(line);
    if (lru.size() > levels[i].spec.size / levels[i].spec.line) lru.pop_back();
    if (hit) return;
    if (fresh)
      ++stats[i].compulsory;
    else if (!fa_hit)
      ++stats[i].capacity;
    else
      ++stats[i].conflict;
  }

  void demand(size_t i, uint64_t address, bool write) {
    const uint64_t line = levels[i].line_of(address);
    const bool dirty = write && i == 0;
    ++stats[i].accesses;
    const bool hit = levels[i].lookup(line, dirty);
    classify(i, line, hit);
    if (hit) {
      ++stats[i].hits;
      return;
    }
    ++stats[i].misses;
    if (i + 1 < levels.size()) demand(i + 1, address, false);
    const auto v = levels[i].fill(line, dirty);
    if (v.valid) evicted(i, v.line, v.dirty);
  }

  void exclusive(uint64_t line, bool write) {
    ++stats[0].accesses;
    const bool hit = levels[0].lookup(line, write);
    classify(0, line, hit);
    if (hit) {
      ++stats[0].hits;
      return;
    }
    ++stats[0].misses;
    bool dirty = write;
    for (size_t k = 1; k < levels.size(); ++k) {
      ++stats[k].accesses;
      bool d = false;
      const bool found = levels[k].remove(line, &d);
      classify(k, line, found);
      if (found) {
        ++stats[k].hits;
        dirty = dirty || d;
        break;
      }
      ++stats[k].misses;
    }
    const auto v = levels[0].fill(line, dirty);
    if (v.valid) evicted(0, v.line, v.dirty);
  }

  void evicted(size_t i, uint64_t line, bool dirty) {
    ++stats[i].evictions;
    const uint64_t bytes = levels[i].spec.line;
    if (options.inclusion == Inclusion::inclusive) {
      for (size_t up = 0; up < i; ++up) {
        const uint64_t ub = levels[up].spec.line;
        for (uint64_t l = line * bytes / ub; l <= (line * bytes + bytes - 1) / ub; ++l) {
          bool d = false;
          if (levels[up].remove(l, &d)) {
            ++stats[up].invalidations;
            dirty = dirty || d;
          }
        }
      }
    }
    if (dirty) ++stats[i].writebacks;
    if (i + 1 >= levels.size()) return;
    if (options.inclusion == Inclusion::exclusive) {
      const auto v = levels[i + 1].fill(line, dirty);
      if (v.valid) evicted(i + 1, v.line, v.dirty);
    } else if (dirty) {
      const uint64_t l = levels[i + 1].line_of(line * bytes);
      if (!levels[i + 1].mark_dirty(l)) {
        const auto v = levels[i + 1].fill(l, true);
        if (v.valid) evicted(i + 1, v.line, v.dirty);
      }
    }
  }

  HierarchyOptions options;
  std::vector<Level> levels;
  std::vector<LevelStats> stats;
  uint64_t top_lines = 0;  // every top-level access, sampled or not
  std::vector<std::list<uint64_t>> fa;
  std::vector<std::set<uint64_t>> seen;
};

}  // namespace raycurve::sim::reference
