// One cache level: sets of ways holding line addresses, with a replacement policy.
//
// Lines are addresses divided by the line size. The set of a line is line mod sets, so set counts that
// are not powers of two work (a mask is used when they are). Policies:
//   lru     least recently used: the least recent goes
//   plru    tree pseudo-LRU: a binary tree over the ways (rounded up to a power of two) whose bits point
//           away from the most recent access; a victim is found by following the bits, stepping into the
//           other subtree where the pointed one holds no real way
//   fifo    first in, first out: the earliest filled goes, hits change nothing
//   random  a seeded, reproducible uniform choice
// Empty ways are always filled first.
//
// Up to 16 ways, lru and fifo keep each set's lines in order, most recent (lru) or latest filled (fifo)
// first, with the empty entries last: a hit on the first entry (what rays do most) is one comparison, a
// victim is the last entry, and a fill shifts the set by one, so neither needs a search. A per-set word
// of dirty bits moves with the entries. Wider lru and fifo sets keep a time stamp per way (a hit writes
// one stamp, a victim is the oldest); plru and random keep lines by way, lowest empty way filled first.
#pragma once

#include <bit>
#include <cstdint>
#include <type_traits>
#include <vector>

#if defined(__AVX512F__) || defined(__AVX2__)
#include <immintrin.h>
#endif

#include "raycurve/random.hpp"
#include "raycurve/sim/spec.hpp"

#if defined(__AVX512F__)
#define RAYCURVE_SIM_AVX512_HERE true
#else
#define RAYCURVE_SIM_AVX512_HERE false
#endif

namespace raycurve::sim {

// The instruction sets of the simulator's kernels: its access paths are templates over one of these tags,
// each instantiated in one translation unit compiled for its set, so that no inline function compiled
// for one set is ever linked in place of another's. Build: what the build targets (x86-64-v3 by default).
// Avx512: AVX-512F, in the translation unit built for it (hierarchy_avx512.cpp). Dispatch: either, chosen
// at run time where the paths leave the inline code of these headers.
namespace isa {
struct Build {};
struct Avx512 {};
struct Dispatch {};
}  // namespace isa

namespace detail {
// Whether the CPU has AVX-512F, so that the Avx512 kernels run; set at static initialisation, false when
// the build itself targets AVX-512 (its Build kernels then are those).
extern const bool g_sim_avx512;
}  // namespace detail

// Whether the simulator runs kernels compiled for AVX-512F on this CPU.
bool sim_uses_avx512();
// The CPUs this process may run on (its affinity mask: a container of one core has one), at least 1.
uint32_t usable_cpus();

struct LevelStats {
  uint64_t accesses = 0, hits = 0, misses = 0, evictions = 0, writebacks = 0;
  // Lines removed because a level below evicted them (inclusive hierarchies), or by a trace's invalidate.
  uint64_t invalidations = 0;
  // Misses by cause, when the hierarchy classifies them: first touch (compulsory), also a miss in a fully
  // associative LRU cache of the same size (capacity), and the rest (conflict). They add up to misses.
  uint64_t compulsory = 0, capacity = 0, conflict = 0;
  bool operator==(const LevelStats&) const = default;
  // Adds another's counts: the partitions of one level add up to the level.
  LevelStats& operator+=(const LevelStats& o) {
    accesses += o.accesses, hits += o.hits, misses += o.misses, evictions += o.evictions;
    writebacks += o.writebacks, invalidations += o.invalidations;
    compulsory += o.compulsory, capacity += o.capacity, conflict += o.conflict;
    return *this;
  }
};

class CacheLevel {
 public:
  static constexpr uint64_t kInvalid = ~uint64_t{0};
  // The bytes of state the constructor allocates for `spec` (tags and the policy's bookkeeping).
  static uint64_t state_bytes(const LevelSpec& spec);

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
  bool lookup(uint64_t line, bool write);
  template <class I>
  bool lookup_k(uint64_t line, bool write) {
    const uint64_t set = set_of(line);
    const uint64_t base = set * ways_;
    if (ordered_)
      return hit_first_two(&tags_[base], &dirty_bits_[set], line, ways_, spec_.policy == Policy::lru,
                           write) ||
             lookup_deeper_k<I>(set, line, write);
    // The two most recently used ways first: rays revisit a few lines per set in turn.
    const uint32_t w = mru_[set];
    if (tags_[base + w] == line) {  // already the most recent: no state changes
      if (write) dirty_[base + w] = 1;
      return true;
    }
    return lookup_past_mru_k<I>(set, line, write);
  }
  // lookup() of a way-indexed level once the way its set used last was found not to hold the line.
  bool lookup_past_mru(uint64_t set, uint64_t line, bool write) {
    return lookup_past_mru_k<isa::Build>(set, line, write);
  }
  template <class I>
  bool lookup_past_mru_k(uint64_t set, uint64_t line, bool write) {
    const uint64_t base = set * ways_;
    uint32_t w = mru2_[set];
    if (tags_[base + w] != line) {
      const int found = find_way_k<I>(set, line);
      if (found < 0) return false;
      w = uint32_t(found);
    }
    touch(set, w);
    if (write) dirty_[base + w] = 1;
    return true;
  }

  // lookup() of an ordered level (lru or fifo up to 16 ways), and where it misses fill() into the same
  // set, the victim (valid or not) in *victim: one pass over the set where the two would take two. Only
  // where nothing may happen between the miss and the fill (a non-inclusive level: the levels below never
  // touch this one).
  bool lookup_or_fill_ordered(uint64_t line, bool write, Victim* victim) {
    return lookup_or_fill_ordered_k<isa::Build>(line, write, victim);
  }
  template <class I>
  bool lookup_or_fill_ordered_k(uint64_t line, bool write, Victim* victim) {
    return first_two_ordered(line, write) || deeper_or_fill_ordered_k<I>(line, write, victim);
  }
  // The two halves of lookup_or_fill_ordered(): the hit on the set's first two entries, and the rest.
  bool first_two_ordered(uint64_t line, bool write) {
    const uint64_t set = set_of(line);
    return hit_first_two(&tags_[set * ways_], &dirty_bits_[set], line, ways_, spec_.policy == Policy::lru,
                         write);
  }
  bool deeper_or_fill_ordered(uint64_t line, bool write, Victim* victim) {
    return deeper_or_fill_ordered_k<isa::Build>(line, write, victim);
  }
  template <class I>
  bool deeper_or_fill_ordered_k(uint64_t line, bool write, Victim* victim) {
    const uint64_t set = set_of(line);
    uint64_t* t = &tags_[set * ways_];
    uint32_t* bits = &dirty_bits_[set];
    const int found = find_way_k<I>(set, line);
    if (found >= 0) {
      move_to_front<I>(t, bits, uint32_t(found), line, spec_.policy == Policy::lru, write);
      return true;
    }
    *victim = fill_ordered<I>(t, bits, ways_, line, write);
    return false;
  }

  // Inserts a line that is not present, evicting if the set is full.
  Victim fill(uint64_t line, bool dirty);
  template <class I>
  Victim fill_k(uint64_t line, bool dirty) {
    const uint64_t set = set_of(line);
    if (ordered_) return fill_ordered<I>(&tags_[set * ways_], &dirty_bits_[set], ways_, line, dirty);
    return fill_indexed(set, line, dirty);
  }
  // Removes a line if present; returns whether it was, and its dirty bit.
  bool remove(uint64_t line, bool* dirty);
  // Sets the dirty bit of a present line without touching the replacement state.
  bool mark_dirty(uint64_t line);
  // Clears the line's dirty bit: true where it was held dirty.
  bool clean(uint64_t line);
  // The dirty lines held, set by set.
  std::vector<uint64_t> dirty_lines() const;
  // Empties the level, keeping its random replacement's sequence where it is: the lines it held.
  uint64_t invalidate_all();
  bool contains(uint64_t line) const;
  void clear();

 private:
  friend class Hierarchy;  // its batch loop reads the top level's ordered sets directly
  uint64_t set_of(uint64_t line) const { return sets_pow2_ ? (line & set_mask_) : line % sets_; }
  // The way holding `line` in `set`, or -1. Up to 16 ways the comparison runs without early exit, as a
  // bit mask the compiler vectorises; wider sets search linearly.
  int find_way(uint64_t set, uint64_t line) const { return find_way_k<isa::Build>(set, line); }
  template <class I>
  int find_way_k(uint64_t set, uint64_t line) const {
    const uint64_t* tags = &tags_[set * ways_];
    if (ways_ <= 16) {
      // Reads 16 tags whatever the ways: the ones past this set belong to other sets (or the padding at
      // the end) and never hold this line, since a line lives only in its own set.
      static_assert(!std::is_same_v<I, isa::Avx512> || RAYCURVE_SIM_AVX512_HERE,
                    "the Avx512 kernels are compiled with AVX-512F only");
#if defined(__AVX512F__)
      const __m512i key = _mm512_set1_epi64(int64_t(line));
      const uint32_t mask = uint32_t(_mm512_cmpeq_epi64_mask(_mm512_loadu_si512(tags), key)) |
                            uint32_t(_mm512_cmpeq_epi64_mask(_mm512_loadu_si512(tags + 8), key)) << 8;
#else
      uint32_t mask = 0;
      for (uint32_t w = 0; w < 16; ++w) mask |= uint32_t(tags[w] == line) << w;
#endif
      return mask ? std::countr_zero(mask) : -1;
    }
    for (uint32_t w = 0; w < ways_; ++w)
      if (tags[w] == line) return int(w);
    return -1;
  }
  // An ordered set's hit on its first two entries (rays mostly find their line first in its set, or
  // alternate between two lines of a set): the second moves first under lru, its dirty bit with it.
  // False when the line is in neither. `bits` is the set's word of dirty bits.
  static bool hit_first_two(uint64_t* t, uint32_t* bits, uint64_t line, uint32_t ways, bool lru, bool write) {
    if (t[0] == line) {
      if (write) *bits |= 1;
      return true;
    }
    if (ways < 2 || t[1] != line) return false;
    if (lru) {
      t[1] = t[0];
      t[0] = line;
      const uint32_t b = *bits;
      uint32_t moved = ((b ^ (b >> 1)) & 1) != 0 ? b ^ 3 : b;  // bits 0 and 1 swapped
      if (write) moved |= 1;
      if (moved != b) *bits = moved;
    } else if (write) {
      *bits |= 2;
    }
    return true;
  }
  // An ordered set's search past its first two entries, and the move to the front (lru).
  template <class I>
  bool lookup_deeper_k(uint64_t set, uint64_t line, bool write) {
    const int found = find_way_k<I>(set, line);
    if (found < 0) return false;
    move_to_front<I>(&tags_[set * ways_], &dirty_bits_[set], uint32_t(found), line,
                     spec_.policy == Policy::lru, write);
    return true;
  }
  // fill() of a way-indexed level.
  Victim fill_indexed(uint64_t set, uint64_t line, bool dirty);
  // The Avx512 kernels that the Dispatch ones call, defined in the translation unit built for AVX-512F.
  bool lookup_deeper_avx512(uint64_t set, uint64_t line, bool write);
  bool lookup_past_mru_avx512(uint64_t set, uint64_t line, bool write);
  Victim fill_avx512(uint64_t line, bool dirty);
  // An ordered set's hit on the entry at p: under lru it moves to the front with its dirty bit; a write
  // sets that bit.
  template <class I>
  static void move_to_front(uint64_t* t, uint32_t* dirty_bits, uint32_t p, uint64_t line, bool lru,
                            bool write) {
    uint32_t bits = *dirty_bits;
    if (lru) {
      insert_first<I>(t, p, line);
      if (bits) bits = move_bit_to_front(bits, p);
      if (write) bits |= 1;
    } else if (write) {
      bits |= uint32_t{1} << p;
    }
    *dirty_bits = bits;
  }
  // Way-indexed representations (stamped lru and fifo, plru, random) after a hit on `way`.
  void touch(uint64_t set, uint32_t way) {
    if (mru_[set] != way) {
      mru2_[set] = mru_[set];
      mru_[set] = way;
    }
    switch (spec_.policy) {
      case Policy::lru:
        stamp_[set * ways_ + way] = ++clock_;
        break;
      case Policy::plru:
        if (!plru_words_.empty())
          plru_words_[set] = (plru_words_[set] & ~path_mask_[way]) | path_bits_[way];
        else
          plru_touch(set, way);
        break;
      case Policy::fifo:
      case Policy::random:
        break;
    }
  }
  // An ordered set's entries 0..p-1 move down by one and `line` goes first (the entry at p, a hit moving
  // to the front or a fill's victim, is overwritten). Past 8 ways two AVX-512 registers of the set's 16
  // entries do it, where the compiler targets them, or four AVX2 registers (two up to 8 ways): the
  // entries past p (and past the set, or the padding) are stored back unchanged. Where only AVX2 is
  // there, that took 11-18% off the hierarchy on image order and scattered rays against the loop below
  // (whose trip count, a deep hit's position, no branch predictor learns).
  template <class I>
  static void insert_first(uint64_t* t, uint32_t p, uint64_t line) {
#if defined(__AVX512F__)
    // Lane i of a two-register permute takes lane i-1; index 8 is the other register's lane 0.
    const __m512i down = _mm512_set_epi64(14, 13, 12, 11, 10, 9, 8, 7);
    const __m512i v0 = _mm512_loadu_si512(t);
    const uint32_t take = (uint32_t{2} << p) - 1;  // entries 0..p take their predecessor
    const __m512i first = _mm512_permutex2var_epi64(_mm512_set1_epi64(int64_t(line)), down, v0);
    _mm512_storeu_si512(t, _mm512_mask_blend_epi64(__mmask8(take), v0, first));
    if (p >= 8) {
      const __m512i v1 = _mm512_loadu_si512(t + 8);
      const __m512i second = _mm512_permutex2var_epi64(v0, down, v1);
      _mm512_storeu_si512(t + 8, _mm512_mask_blend_epi64(__mmask8(take >> 8), v1, second));
    }
#elif defined(__AVX2__)
    // Four entries a register: each register rotated by one lane, its lane 0 from the register before (the
    // line, for the first), and blended in where the entry's index is at most p.
    const __m256i limit = _mm256_set1_epi64x(int64_t{p} + 1);
    const __m256i index = _mm256_set_epi64x(3, 2, 1, 0), four = _mm256_set1_epi64x(4);
    __m256i before = _mm256_set1_epi64x(int64_t(line)), at = index;
    for (uint32_t k = 0; k < (p >= 8 ? 4u : 2u); ++k) {
      __m256i* r = reinterpret_cast<__m256i*>(t + 4 * k);
      const __m256i v = _mm256_loadu_si256(r);
      const __m256i rotated = _mm256_permute4x64_epi64(v, 0x93);  // lanes 3, 0, 1, 2
      const __m256i moved = _mm256_blend_epi32(rotated, before, 0x03);
      _mm256_storeu_si256(r, _mm256_blendv_epi8(v, moved, _mm256_cmpgt_epi64(limit, at)));
      before = rotated;
      at = _mm256_add_epi64(at, four);
    }
#else
    for (uint32_t i = p; i > 0; --i) t[i] = t[i - 1];
    t[0] = line;
#endif
  }
  // An ordered set's fill: the last entry goes (an empty one while the set is not full), the rest move
  // down by one, and the line goes first with its dirty bit.
  template <class I>
  static Victim fill_ordered(uint64_t* t, uint32_t* dirty_bits, uint32_t ways, uint64_t line, bool dirty) {
    const uint32_t last = ways - 1, bits = *dirty_bits;
    Victim v;
    if (t[last] != kInvalid) v = {true, t[last], ((bits >> last) & 1) != 0};
    insert_first<I>(t, last, line);
    *dirty_bits = ((bits << 1) & ((uint32_t{2} << last) - 1)) | (dirty ? 1 : 0);
    return v;
  }
  // Dirty bits of an ordered set after the entry at p moved to the front.
  static uint32_t move_bit_to_front(uint32_t bits, uint32_t p) {
    const uint32_t before = (uint32_t{1} << p) - 1;
    return (bits & ~(before | (uint32_t{1} << p))) | ((bits & before) << 1) | ((bits >> p) & 1);
  }
  void plru_touch(uint64_t set, uint32_t way);
  uint32_t plru_victim(uint64_t set) const;
  uint32_t victim_way(uint64_t set);

  LevelSpec spec_;
  uint64_t sets_;
  uint32_t ways_;
  unsigned line_shift_;
  bool sets_pow2_;
  uint64_t set_mask_;
  uint32_t plru_leaves_ = 1;          // ways rounded up to a power of two
  std::vector<uint64_t> tags_;        // sets * ways, then 16 invalid entries of padding for find_way
  bool ordered_ = false;              // lru or fifo, up to 16 ways: entries in order (see the top)
  std::vector<uint32_t> dirty_bits_;  // ordered: per set, bit i for entry i
  std::vector<uint64_t> stamp_;       // lru and fifo over 16 ways: per way, the time of the last use or fill
  std::vector<uint8_t> dirty_;        // way-indexed: per way
  std::vector<uint32_t> mru_, mru2_;  // way-indexed: per set, the way used last, and the one before
  // PLRU tree bits, heap order (node n: children 2n+1, 2n+2; bit 1 = the victim is to the right). Up to 64
  // leaves one word per set, where a touch is one masked update: path_mask_[w] covers the nodes on way w's
  // path and path_bits_[w] their new values; wider trees keep a byte per node.
  std::vector<uint64_t> plru_words_;
  std::vector<uint64_t> path_mask_, path_bits_;
  std::vector<uint8_t> plru_;
  uint64_t clock_ = 0;
  uint64_t rng_seed_;
  SplitMix64 rng_;
};

// The Dispatch kernels: where the inline paths leave for code of one instruction set or the other.
template <>
inline bool CacheLevel::lookup_deeper_k<isa::Dispatch>(uint64_t set, uint64_t line, bool write) {
  return detail::g_sim_avx512 ? lookup_deeper_avx512(set, line, write)
                              : lookup_deeper_k<isa::Build>(set, line, write);
}
template <>
inline bool CacheLevel::lookup_past_mru_k<isa::Dispatch>(uint64_t set, uint64_t line, bool write) {
  return detail::g_sim_avx512 ? lookup_past_mru_avx512(set, line, write)
                              : lookup_past_mru_k<isa::Build>(set, line, write);
}
template <>
inline CacheLevel::Victim CacheLevel::fill_k<isa::Dispatch>(uint64_t line, bool dirty) {
  return detail::g_sim_avx512 ? fill_avx512(line, dirty) : fill_k<isa::Build>(line, dirty);
}

inline bool CacheLevel::lookup(uint64_t line, bool write) {
  return lookup_k<isa::Dispatch>(line, write);
}
inline CacheLevel::Victim CacheLevel::fill(uint64_t line, bool dirty) {
  return fill_k<isa::Dispatch>(line, dirty);
}

}  // namespace raycurve::sim
