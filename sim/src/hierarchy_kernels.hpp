// The hierarchy's access paths, as templates over the instruction set they are compiled for (cache.hpp's
// isa tags), internal to the simulator: hierarchy.cpp instantiates them for isa::Build, and
// hierarchy_avx512.cpp, compiled for AVX-512F, for isa::Avx512. Everything defined here is a template over
// that tag or declared only, so that neither translation unit emits a function the other one also emits.
#pragma once

#include <bit>
#include <memory>
#include <type_traits>

#include "lanes.hpp"
#include "raycurve/sim/hierarchy.hpp"

namespace raycurve::sim {

// A level's miss classification. The shadow's hit or miss matters only at the level's misses, so the
// hits are not given to it one by one: their lines wait in `pending` until the next miss (or until it is
// full), which then gives the shadow each line's last occurrence among them, oldest first. That leaves the
// shadow as every hit would have: a fully associative LRU cache's contents and order after a run of
// accesses depend only on the order of the lines' last accesses in it. In ray traces a run between two
// misses repeats few lines (the real render's: 2.6% distinct among 1000 accesses), so most hits cost a
// store here and one look into `latest`. The shadow and the set of lines seen are in hierarchy.cpp.
struct Hierarchy::Classifier {
  explicit Classifier(uint64_t lines);
  ~Classifier();
  template <class I>
  void defer(uint64_t line) {
    pending[count++] = line;
    if (count == kPending) [[unlikely]]
      settle();
  }
  // The shadow's access for a miss, after the hits before it.
  bool miss(uint64_t line);
  void settle();
  static constexpr size_t kPending = 4096, kLatest = 1024;
  // A line's slot in `latest`, by Fibonacci hashing: with the line's low bits alone, lines a power of two
  // apart share slots, and a volume's rows and slices are (the brain's 128x128 float slices are 1024 lines
  // of 64 bytes apart, so a trilinear footprint's two slices took turns in each slot and no repeat was
  // found: the brain's trace kept 4.6 M of 4.6 M hits for the shadow, now 265 K).
  static size_t slot(uint64_t line) { return size_t((line * 0x9e3779b97f4a7c15ULL) >> 54); }
  static_assert(kLatest == size_t{1} << 10, "slot() gives 10 bits");
  struct Latest {
    uint64_t line = CacheLevel::kInvalid, pass = 0;
  };
  struct State;
  std::unique_ptr<State> state;
  size_t count = 0;
  uint64_t pass = 0;
  uint64_t pending[kPending];
  Latest latest[kLatest];
};

template <class I>
void Hierarchy::reads_k(const uint64_t* addresses, size_t n, uint32_t size) {
  const CacheLevel& top = levels_[0];
  if (size == 0 || size > (uint64_t{1} << top_shift_)) {
    for (size_t i = 0; i < n; ++i) access_k<I>(addresses[i], size, false);
    return;
  }
  if (part_mask_ != 0) {  // partitioned: each read for its own lines
    for (size_t i = 0; i < n; ++i) access_k<I>(addresses[i], size, false);
  } else if (options_.sample_every != 1) {
    reads_sampled<I>(addresses, n, size);
  } else if (!top.ordered_) {
    reads_indexed_any<I>(addresses, n, size);
  } else {
    reads_ordered_any<I>(addresses, n, size);
  }
}

template <class I>
void Hierarchy::access_sampled(uint64_t first, uint64_t last, bool write) {
  if (part_mask_ != 0) {
    for (uint64_t line = first;; ++line) {
      if (mine(line)) access_top_line<I>(line, write);
      if (line == last) break;
    }
    return;
  }
  top_lines_all_ += last - first + 1;
  for (uint64_t line = first;; ++line) {
    if (sampler_.take(line)) access_top_line<I>(line, write);
    if (line == last) break;
  }
}

template <class I>
void Hierarchy::reads_picked(const uint64_t* addresses, size_t n, uint32_t size) {
  if (levels_[0].ordered_) {
    reads_ordered_any<I>(addresses, n, size);
    return;
  }
  reads_indexed_any<I>(addresses, n, size);
}

template <class I>
void Hierarchy::reads_indexed_any(const uint64_t* addresses, size_t n, uint32_t size) {
  const bool pow2 = levels_[0].sets_pow2_;
  if (classifiers_.empty())
    pow2 ? reads_indexed<I, true, false>(addresses, n, size)
         : reads_indexed<I, false, false>(addresses, n, size);
  else
    pow2 ? reads_indexed<I, true, true>(addresses, n, size)
         : reads_indexed<I, false, true>(addresses, n, size);
}

template <class I, bool Pow2, bool Classify>
void Hierarchy::reads_indexed(const uint64_t* addresses, size_t n, uint32_t size) {
  CacheLevel& top = levels_[0];
  const unsigned shift = top_shift_;
  const uint64_t* const tags = top.tags_.data();
  const uint32_t* const mru = top.mru_.data();
  const uint64_t sets = top.sets_, mask = top.set_mask_;
  const uint32_t ways = top.ways_;
  Classifier* const classifier = Classify ? classifiers_[0].get() : nullptr;
  uint64_t last = last_line_, count = 0;
  bool any_new = false;  // a read of a new line on the inline path: the last line is then clean
  for (size_t i = 0; i < n; ++i) {
    const uint64_t address = addresses[i];
    const uint64_t line = address >> shift;
    if (((address + (size - 1)) >> shift) != line || address + (size - 1) < address) [[unlikely]] {
      top_accesses_ += count, count = 0;
      last_line_ = last;
      if (any_new) last_dirty_ = false, any_new = false;
      access_k<I>(address, size, false);
      last = last_line_;
      continue;
    }
    if (line == last) {
      ++count;
      continue;
    }
    ++count;
    last = line;
    any_new = true;
    const uint64_t set = Pow2 ? (line & mask) : line % sets;
    if (tags[set * ways + mru[set]] == line) [[likely]] {
      // The way used last in its set: a hit that changes nothing in any of these policies (plru's path
      // bits already point away from it, a stamped lru's way already has its set's latest stamp).
      if constexpr (Classify)
        classifier->template defer<I>(line);  // all classify() does with a top-level hit
      continue;
    }
    // The rest of access_top_line() and of demand() for a read past that way.
    const bool hit = top.lookup_past_mru_k<I>(set, line, false);
    if constexpr (Classify) classify(0, line, hit);
    if (hit) continue;
    ++stats_[0].misses;
    last_line_ = last;
    top_missed<I>(line, false);
    last = last_line_;  // an inclusive level below may have invalidated it
  }
  top_accesses_ += count;
  last_line_ = last;
  if (any_new) last_dirty_ = false;
}

template <class I, bool Lru, bool Classify>
[[gnu::always_inline]] inline void Hierarchy::top_ordered_rest(uint64_t* t, uint32_t* bits, uint64_t set,
                                                               uint64_t line, bool write, uint64_t& last,
                                                               bool last_dirty) {
  // With classification the top level's classifier sees each line that is not a repeat, hit or miss,
  // before the levels below (as demand() has it); it is independent of them and of the real caches.
  if (CacheLevel::hit_first_two(t, bits, line, levels_[0].ways_, Lru, write)) {
    if constexpr (Classify)
      classifiers_[0]->template defer<I>(line);  // all classify() does with a top-level hit
    return;
  }
  if (fused_) {
    top_deeper<I>(line, write);
    return;
  }
  const bool hit = levels_[0].lookup_deeper_k<I>(set, line, write);
  if (Classify) classify(0, line, hit);
  if (hit) return;
  ++stats_[0].misses;
  last_line_ = last;
  last_dirty_ = last_dirty;
  top_missed<I>(line, write);
  last = last_line_;  // an inclusive level below may have invalidated it
}

template <class I>
void Hierarchy::reads_ordered_any(const uint64_t* addresses, size_t n, uint32_t size) {
  const CacheLevel& top = levels_[0];
  const bool lru = top.spec_.policy == Policy::lru;
  const auto run = [&](auto classify) {
    constexpr bool C = decltype(classify)::value;
    if (top.sets_pow2_)
      lru ? reads_ordered<I, true, true, C>(addresses, n, size)
          : reads_ordered<I, true, false, C>(addresses, n, size);
    else
      lru ? reads_ordered<I, false, true, C>(addresses, n, size)
          : reads_ordered<I, false, false, C>(addresses, n, size);
  };
  if (classifiers_.empty())
    run(std::false_type{});
  else
    run(std::true_type{});
}

template <class I, bool Pow2, bool Lru, bool Classify>
void Hierarchy::reads_ordered(const uint64_t* addresses, size_t n, uint32_t size) {
  CacheLevel& top = levels_[0];
  const unsigned shift = top_shift_;
  uint64_t* const tags = top.tags_.data();
  uint32_t* const dirty_bits = top.dirty_bits_.data();
  const uint64_t sets = top.sets_, mask = top.set_mask_;
  const uint32_t ways = top.ways_;
  Classifier* const classifier = Classify ? classifiers_[0].get() : nullptr;
  uint64_t last = last_line_, count = 0;
  uint64_t moves = 0;  // the reads that are neither repeats nor first in their set
  bool any_new = false;
  const auto one = [&](uint64_t address) {
    const uint64_t line = address >> shift;
    if (((address + (size - 1)) >> shift) != line || address + (size - 1) < address) [[unlikely]] {
      // Two lines (an access never spans more, being no larger than one), or the top of the address space.
      top_accesses_ += count, count = 0;
      last_line_ = last;
      access_k<I>(address, size, false);
      last = last_line_;
      any_new = true;
      return;
    }
    ++count;
    if (line == last) return;
    last = line;
    any_new = true;
    const uint64_t set = Pow2 ? (line & mask) : line % sets;
    uint64_t* const t = tags + set * ways;
    if (t[0] == line) {
      if constexpr (Classify) classifier->template defer<I>(line);
      return;
    }
    ++moves;
    top_ordered_rest<I, Lru, Classify>(t, dirty_bits + set, set, line, false, last, false);
  };
  // Where four reads checked together go one by one, out of line: inlined four times, one() takes the
  // registers of the loop around it (13% slower on the real render's trace, compiled for AVX-512).
  const auto one_apart = [&](uint64_t address) __attribute__((noinline)) {
    one(address);
  };
  size_t i = 0;
  if constexpr (Pow2) {
    // Where the last batch moved few lines (a real render's trace: 97% of its reads repeat the last line
    // or are first in their set, and change nothing), four reads at a time are first checked together
    // against their sets' first entries, without a branch between them: when all four are there (and
    // each within one line), none changes anything and they only count. Otherwise the four go one by one.
    // Reads of a power-of-two size at multiples of it stay in one line (and below the top of the
    // address space): then four are checked with one test of their addresses' low bits.
    if (quads_ && std::has_single_bit(size)) {
      for (; i + 4 <= n; i += 4) {
        const uint64_t a0 = addresses[i], a1 = addresses[i + 1], a2 = addresses[i + 2], a3 = addresses[i + 3];
        const uint64_t l0 = a0 >> shift, l1 = a1 >> shift, l2 = a2 >> shift, l3 = a3 >> shift;
        const uint64_t off = ((a0 | a1 | a2 | a3) & (size - 1)) | (tags[(l0 & mask) * ways] ^ l0) |
                             (tags[(l1 & mask) * ways] ^ l1) | (tags[(l2 & mask) * ways] ^ l2) |
                             (tags[(l3 & mask) * ways] ^ l3);
        if (off == 0) [[likely]] {
          if constexpr (Classify) {
            // The classifier defers each that is not a repeat, as one() would, settling early where four
            // more could fill its buffer (which is exact: the shadow only needs them in order). A full
            // buffer is settled as it fills, so this leaves room for the next single one too.
            Classifier& c = *classifier;
            if (c.count >= Classifier::kPending - 4) c.settle();
            c.pending[c.count] = l0;
            c.count += l0 != last;
            c.pending[c.count] = l1;
            c.count += l1 != l0;
            c.pending[c.count] = l2;
            c.count += l2 != l1;
            c.pending[c.count] = l3;
            c.count += l3 != l2;
          }
          // Whether a new line came makes no difference here: a read of one only clears the note that
          // the last line is dirty, which at worst has a later write mark it again.
          any_new = true;
          last = l3;
          count += 4;
          continue;
        }
        one_apart(a0);
        one_apart(a1);
        one_apart(a2);
        one_apart(a3);
      }
    }
  }
  for (; i < n; ++i) one(addresses[i]);
  top_accesses_ += count;
  last_line_ = last;
  if (any_new) last_dirty_ = false;
  // Four at a time pays where under one read in eight moves a line (then most fours change nothing).
  if constexpr (Pow2)
    if (n >= 64) quads_ = moves * 8 < n;
}

template <class I>
size_t Hierarchy::records_k(const Access* records, size_t n, uint64_t* data) {
  const CacheLevel& top = levels_[0];
  const bool lru = top.spec_.policy == Policy::lru;
  const auto run = [&](auto classify) {
    constexpr bool C = decltype(classify)::value;
    if (top.sets_pow2_)
      return lru ? records_ordered<I, true, true, C>(records, n, data)
                 : records_ordered<I, true, false, C>(records, n, data);
    return lru ? records_ordered<I, false, true, C>(records, n, data)
               : records_ordered<I, false, false, C>(records, n, data);
  };
  return classifiers_.empty() ? run(std::false_type{}) : run(std::true_type{});
}

template <class I, bool Pow2, bool Lru, bool Classify>
size_t Hierarchy::records_ordered(const Access* records, size_t n, uint64_t* data) {
  CacheLevel& top = levels_[0];
  const unsigned shift = top_shift_;
  uint64_t* const tags = top.tags_.data();
  uint32_t* const dirty_bits = top.dirty_bits_.data();
  const uint64_t sets = top.sets_, mask = top.set_mask_;
  const uint32_t ways = top.ways_;
  uint64_t last = last_line_, count = 0, sent = 0;
  bool last_dirty = last_dirty_;
  size_t i = 0;
  for (; i < n; ++i) {
    const Access& a = records[i];
    const AccessKind kind = a.kind;
    if (kind > AccessKind::write) [[unlikely]] {
      if (kind == AccessKind::instruction) continue;
      break;  // a copy-back or invalidate: the caller's
    }
    const bool write = kind == AccessKind::write;
    const uint64_t address = a.address, end = address + (a.size - 1);
    const uint64_t line = address >> shift;
    ++sent;
    if ((end >> shift) != line || end < address || a.size == 0) [[unlikely]] {
      // Over two lines or more, or to the top of the address space: the general path, in its place.
      top_accesses_ += count, count = 0;
      last_line_ = last;
      last_dirty_ = last_dirty;
      access_k<I>(address, a.size, write);
      last = last_line_;
      last_dirty = last_dirty_;
      continue;
    }
    ++count;
    const uint64_t set = Pow2 ? (line & mask) : line % sets;
    uint64_t* const t = tags + set * ways;
    if (line == last) {
      // A repeat changes nothing, but a first write to the line marks it (under lru it is first in its
      // set).
      if (write && !last_dirty) [[unlikely]] {
        if (Lru && t[0] == line)
          dirty_bits[set] |= 1;
        else
          top.mark_dirty(line);
        last_dirty = true;
      }
      continue;
    }
    last = line;
    last_dirty = write;
    top_ordered_rest<I, Lru, Classify>(t, dirty_bits + set, set, line, write, last, last_dirty);
  }
  top_accesses_ += count;
  last_line_ = last;
  last_dirty_ = last_dirty;
  *data += sent;
  return i;
}

template <class I>
void Hierarchy::reads_sampled(const uint64_t* addresses, size_t n, uint32_t size) {
  // The sampled accesses gather here and go on a buffer at a time; an access over two lines (whose two
  // may differ in being sampled) goes through access() in its place in the order.
  constexpr size_t kBuffer = 256;
  uint64_t kept[kBuffer];
  size_t k = 0;
  const unsigned shift = top_shift_;
  const uint8_t* const table = sampler_.table();
  const CacheLevel& top = levels_[0];
  uint64_t seen = CacheLevel::kInvalid;  // without a table: the last line decided, and whether it is sampled
  bool take = false;
  size_t i = 0;
#if defined(__AVX512F__)
  // Up to 512 sets, a power of two: eight reads at a time, each lane's set looked up in the 512 bits of one
  // register, the sampled ones compressed into the buffer (the register form of the compressing store, as
  // the sweep's gathering does).
  if (const uint64_t* bits = sampler_.bits()) {
    const __m512i words = _mm512_loadu_si512(bits);
    const __m512i minus = _mm512_set1_epi64(int64_t{size - 1});
    const __m512i by = _mm512_set1_epi64(int64_t{shift});
    const __m512i set_mask = _mm512_set1_epi64(int64_t(top.set_mask_));
    const __m512i low6 = _mm512_set1_epi64(63), one = _mm512_set1_epi64(1);
    for (; i + 8 <= n; i += 8) {
      const __m512i v = _mm512_loadu_si512(addresses + i);
      __m512i f;
      if (!detail::lines8(v, minus, by, &f)) [[unlikely]]
        break;  // a read over two lines: the rest one by one
      const __m512i set = _mm512_and_si512(f, set_mask);
      const __m512i word = _mm512_maskz_permutexvar_epi64(0xff, _mm512_maskz_srli_epi64(0xff, set, 6), words);
      const __mmask8 take8 =
          _mm512_test_epi64_mask(_mm512_maskz_srlv_epi64(0xff, word, _mm512_and_si512(set, low6)), one);
      _mm512_storeu_si512(kept + k, _mm512_maskz_compress_epi64(take8, v));
      k += size_t(std::popcount(unsigned{take8}));
      if (k > kBuffer - 8) {
        reads_picked<I>(kept, k, size);
        k = 0;
      }
    }
  }
#elif defined(__AVX2__)
  // The same four reads at a time: each lane's word of the 512 bits picked from two registers of four
  // words, and the sampled reads packed by a permute from a table of the 16 masks.
  if (const uint64_t* bits = sampler_.bits()) {
    const __m256i low_words = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(bits));
    const __m256i high_words = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(bits + 4));
    const __m256i minus = _mm256_set1_epi64x(int64_t{size - 1});
    const __m128i by = _mm_cvtsi32_si128(int(shift));
    const __m256i set_mask = _mm256_set1_epi64x(int64_t(top.set_mask_));
    const __m256i low6 = _mm256_set1_epi64x(63), one = _mm256_set1_epi64x(1), three = _mm256_set1_epi64x(3);
    for (; i + 4 <= n; i += 4) {
      const __m256i v = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(addresses + i));
      __m256i f;
      if (!detail::lines4(v, minus, by, &f)) [[unlikely]]
        break;  // a read over two lines: the rest one by one
      const __m256i set = _mm256_and_si256(f, set_mask);
      const __m256i word = _mm256_srli_epi64(set, 6);  // 0..7
      // 32-bit lanes 2w and 2w + 1 of a register of four words hold word w (mod 4).
      const __m256i twice = _mm256_slli_epi64(word, 1);
      const __m256i pick = _mm256_or_si256(twice, _mm256_slli_epi64(_mm256_add_epi64(twice, one), 32));
      const __m256i w =
          _mm256_blendv_epi8(_mm256_permutevar8x32_epi32(low_words, pick),
                             _mm256_permutevar8x32_epi32(high_words, pick), _mm256_cmpgt_epi64(word, three));
      const __m256i taken = _mm256_and_si256(_mm256_srlv_epi64(w, _mm256_and_si256(set, low6)), one);
      const unsigned take4 =
          unsigned(_mm256_movemask_pd(_mm256_castsi256_pd(_mm256_cmpeq_epi64(taken, one))));
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(kept + k), detail::pack4(v, take4));
      k += size_t(std::popcount(take4));
      if (k > kBuffer - 4) {
        reads_picked<I>(kept, k, size);
        k = 0;
      }
    }
  }
#endif
  uint64_t one_line = i;  // the reads of one line each so far (access() counts the others)
  for (; i < n; ++i) {
    const uint64_t address = addresses[i];
    const uint64_t line = address >> shift;
    if (((address + (size - 1)) >> shift) != line || address + (size - 1) < address) [[unlikely]] {
      reads_picked<I>(kept, k, size);
      k = 0;
      access_k<I>(address, size, false);
      continue;
    }
    ++one_line;
    if (table) {  // branch-free: whether a line is sampled follows no pattern a predictor learns
      kept[k] = address;
      k += table[top.set_of(line)];
    } else {
      if (line != seen) {
        seen = line;
        take = sampler_.take(line);
      }
      if (!take) continue;
      kept[k++] = address;
    }
    if (k == kBuffer) {
      reads_picked<I>(kept, k, size);
      k = 0;
    }
  }
  reads_picked<I>(kept, k, size);
  top_lines_all_ += one_line;
}

template <class I>
void Hierarchy::access_line_slow(uint64_t top_line, bool write) {
  const uint64_t address = top_line << top_shift_;
  if (options_.inclusion == Inclusion::exclusive)
    demand_exclusive<I>(address, write);
  else
    demand<I>(0, address, write);
  last_line_ = top_line;
  last_dirty_ = write;
}

template <class I>
bool Hierarchy::demand(size_t level, uint64_t address, bool write) {
  CacheLevel& cache = levels_[level];
  LevelStats& s = stats_[level];
  const uint64_t line = address >> cache.line_shift();
  const bool dirty = write && level == 0;
  ++s.accesses;
  const bool hit = cache.lookup_k<I>(line, dirty);
  if (!classifiers_.empty()) classify(level, line, hit);
  if (hit) {
    ++s.hits;
    return true;
  }
  ++s.misses;
  if (level + 1 < levels_.size()) demand<I>(level + 1, address, false);
  const CacheLevel::Victim v = cache.fill_k<I>(line, dirty);
  if (v.valid) evicted<I>(level, v);
  return false;
}

template <class I>
void Hierarchy::demand_exclusive(uint64_t address, bool write) {
  const uint64_t line = address >> top_shift_;  // one line size at every level
  ++stats_[0].accesses;
  const bool hit = levels_[0].lookup_k<I>(line, write);
  if (!classifiers_.empty()) classify(0, line, hit);
  if (hit) {
    ++stats_[0].hits;
    return;
  }
  ++stats_[0].misses;
  exclusive_below<I>(line, write);
}

template <class I>
void Hierarchy::exclusive_below(uint64_t line, bool write) {
  bool dirty = write;
  for (size_t k = 1; k < levels_.size(); ++k) {
    ++stats_[k].accesses;
    bool was_dirty = false;
    const bool found = levels_[k].remove(line, &was_dirty);
    if (!classifiers_.empty()) classify(k, line, found);
    if (found) {
      ++stats_[k].hits;
      dirty |= was_dirty;
      break;
    }
    ++stats_[k].misses;
  }
  const CacheLevel::Victim v = levels_[0].fill_k<I>(line, dirty);
  if (v.valid) evicted<I>(0, v);
}

template <class I>
void Hierarchy::top_missed(uint64_t top_line, bool write) {
  if (options_.inclusion == Inclusion::exclusive) {
    exclusive_below<I>(top_line, write);
    return;
  }
  if (levels_.size() > 1) demand<I>(1, top_line << top_shift_, false);
  const CacheLevel::Victim v = levels_[0].fill_k<I>(top_line, write);
  if (v.valid) evicted<I>(0, v);
}

template <class I>
void Hierarchy::top_deeper(uint64_t top_line, bool write) {
  CacheLevel::Victim v;
  const bool hit = levels_[0].deeper_or_fill_ordered_k<I>(top_line, write, &v);
  if (!classifiers_.empty()) classify(0, top_line, hit);
  if (hit) return;
  ++stats_[0].misses;
  if (levels_.size() > 1) demand_fused<I>(1, top_line << top_shift_);
  if (v.valid) evicted_fused<I>(0, v);
}

template <class I>
void Hierarchy::demand_fused(size_t level, uint64_t address) {
  CacheLevel& cache = levels_[level];
  LevelStats& s = stats_[level];
  ++s.accesses;
  CacheLevel::Victim v;
  const uint64_t line = address >> cache.line_shift();
  const bool hit = cache.lookup_or_fill_ordered_k<I>(line, false, &v);
  if (!classifiers_.empty()) classify(level, line, hit);
  if (hit) {
    ++s.hits;
    return;
  }
  ++s.misses;
  if (level + 1 < levels_.size()) demand_fused<I>(level + 1, address);
  if (v.valid) evicted_fused<I>(level, v);
}

template <class I>
void Hierarchy::evicted(size_t level, const CacheLevel::Victim& v) {
  LevelStats& s = stats_[level];
  ++s.evictions;
  bool dirty = v.dirty;
  const unsigned shift = levels_[level].line_shift();
  if (options_.inclusion == Inclusion::inclusive) {
    // Back-invalidate every copy above of the bytes this line held.
    const uint64_t first_byte = v.line << shift;
    const uint64_t last_byte = first_byte + ((uint64_t{1} << shift) - 1);
    for (size_t up = 0; up < level; ++up) {
      const unsigned us = levels_[up].line_shift();
      for (uint64_t l = first_byte >> us;; ++l) {
        bool d = false;
        if (levels_[up].remove(l, &d)) {
          ++stats_[up].invalidations;
          dirty |= d;
          if (up == 0 && l == last_line_) last_line_ = CacheLevel::kInvalid;
        }
        if (l == last_byte >> us) break;
      }
    }
  }
  if (!dirty && options_.inclusion != Inclusion::exclusive) return;
  if (dirty) ++s.writebacks;
  if (level + 1 >= levels_.size()) return;
  if (options_.inclusion == Inclusion::exclusive) {
    const CacheLevel::Victim next = levels_[level + 1].fill_k<I>(v.line, v.dirty);
    if (next.valid) evicted<I>(level + 1, next);
  } else {
    write_back<I>(level + 1, v.line << shift);
  }
}

template <class I>
void Hierarchy::write_back(size_t level, uint64_t address) {
  CacheLevel& cache = levels_[level];
  const uint64_t line = address >> cache.line_shift();
  if (cache.mark_dirty(line)) return;
  const CacheLevel::Victim v = cache.fill_k<I>(line, true);
  if (v.valid) evicted<I>(level, v);
}

}  // namespace raycurve::sim
