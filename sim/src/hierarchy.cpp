#include "raycurve/sim/hierarchy.hpp"

#include <algorithm>
#include <bit>
#include <numeric>
#include <set>
#include <type_traits>

#include "lanes.hpp"
#include "raycurve/sim/error.hpp"

namespace raycurve::sim {

namespace {

uint64_t mix(uint64_t x) {
  x ^= x >> 33;
  x *= 0xff51afd7ed558ccdULL;
  x ^= x >> 33;
  return x;
}

// Lines seen at least once, as bits: open addressing (linear probing, insert only, at most half full)
// from a line's group of 64 neighbours to a word with a bit for each. A trace's lines cluster: where they
// are dense this takes half a byte per line (the brain's trace: 344 K lines in 256 KB, where a table of
// single lines took 8 MB and a cache miss for most inserts), and 32 bytes for a line alone in its group.
class LineSet {
 public:
  LineSet() : slots_(256) {}
  // True when the line is new.
  bool insert(uint64_t line) {
    const uint64_t key = line >> 6, bit = uint64_t{1} << (line & 63);
    const size_t mask = slots_.size() - 1;
    for (size_t i = mix(key) & mask;; i = (i + 1) & mask) {
      Slot& s = slots_[i];
      if (s.key == key) {
        const bool fresh = (s.bits & bit) == 0;
        s.bits |= bit;
        return fresh;
      }
      if (s.key == kEmpty) {
        s = {key, bit};
        if (++count_ * 2 > slots_.size()) grow();
        return true;
      }
    }
  }

 private:
  static constexpr uint64_t kEmpty = ~uint64_t{0};  // no key: keys are lines >> 6
  struct Slot {
    uint64_t key = kEmpty, bits = 0;
  };
  void grow() {
    std::vector<Slot> old(slots_.size() * 2);
    old.swap(slots_);
    const size_t mask = slots_.size() - 1;
    for (const Slot& s : old)
      if (s.key != kEmpty) {
        size_t i = mix(s.key) & mask;
        while (slots_[i].key != kEmpty) i = (i + 1) & mask;
        slots_[i] = s;
      }
  }
  std::vector<Slot> slots_;
  size_t count_ = 0;
};

// Its nodes are numbered in 32 bits, one per line held, so a shadow holds fewer than 2^32 - 1 lines:
// Hierarchy refuses to classify the misses of larger levels.
constexpr uint64_t kMaxClassifiedLines = 0xfffffffe;

// A fully associative LRU cache of `capacity` lines: hash (line -> node; the slot keeps the line too, so a
// probe is one load) plus a doubly linked recency list.
class FullyAssociativeLru {
 public:
  explicit FullyAssociativeLru(uint64_t capacity) : capacity_(capacity), table_(1024) {}

  // True on a hit; either way the line ends most recently used.
  bool access(uint64_t line) {
    const size_t slot = find(line);
    if (table_[slot].node != kNone) {
      const uint32_t n = table_[slot].node;
      if (n != head_) {  // the most recent stays where it is
        unlink(n);
        push_front(n);
      }
      return true;
    }
    uint32_t n;
    if (size_ == capacity_) {
      n = tail_;
      unlink(n);
      erase(nodes_[n].line);
      --size_;
    } else {
      n = uint32_t(nodes_.size());
      nodes_.push_back({});
    }
    nodes_[n].line = line;
    push_front(n);
    ++size_;
    if ((size_ + 1) * 2 > table_.size()) rehash(table_.size() * 2);
    table_[find(line)] = {line, n};
    return false;
  }

 private:
  static constexpr uint32_t kNone = ~uint32_t{0};
  struct Node {
    uint64_t line = 0;
    uint32_t prev = kNone, next = kNone;
  };
  struct Slot {
    uint64_t line = 0;
    uint32_t node = kNone;
  };
  size_t home(uint64_t line) const { return mix(line) & (table_.size() - 1); }
  size_t find(uint64_t line) const {
    size_t i = home(line);
    while (table_[i].node != kNone && table_[i].line != line) i = (i + 1) & (table_.size() - 1);
    return i;
  }
  // Linear probing deletion by backward shift: no tombstones.
  void erase(uint64_t line) {
    size_t i = find(line);
    const size_t mask = table_.size() - 1;
    table_[i].node = kNone;
    for (size_t j = (i + 1) & mask; table_[j].node != kNone; j = (j + 1) & mask) {
      const size_t h = home(table_[j].line);
      // Move j's entry into the hole at i if its home does not lie cyclically in (i, j].
      if ((j > i && (h <= i || h > j)) || (j < i && (h <= i && h > j))) {
        table_[i] = table_[j];
        table_[j].node = kNone;
        i = j;
      }
    }
  }
  void rehash(size_t n) {
    table_.assign(n, Slot{});
    for (uint32_t k = head_; k != kNone; k = nodes_[k].next)
      table_[find(nodes_[k].line)] = {nodes_[k].line, k};
  }
  void unlink(uint32_t n) {
    Node& x = nodes_[n];
    if (x.prev != kNone)
      nodes_[x.prev].next = x.next;
    else
      head_ = x.next;
    if (x.next != kNone)
      nodes_[x.next].prev = x.prev;
    else
      tail_ = x.prev;
    x.prev = x.next = kNone;
  }
  void push_front(uint32_t n) {
    nodes_[n].prev = kNone;
    nodes_[n].next = head_;
    if (head_ != kNone) nodes_[head_].prev = n;
    head_ = n;
    if (tail_ == kNone) tail_ = n;
  }

  uint64_t capacity_;
  uint64_t size_ = 0;
  std::vector<Slot> table_;
  std::vector<Node> nodes_;
  uint32_t head_ = kNone, tail_ = kNone;
};

}  // namespace

// A level's miss classification. The shadow's hit or miss matters only at the level's misses, so the
// hits are not given to it one by one: their lines wait in `pending` until the next miss (or until it is
// full), which then gives the shadow each line's last occurrence among them, oldest first. That leaves the
// shadow as every hit would have: a fully associative LRU cache's contents and order after a run of
// accesses depend only on the order of the lines' last accesses in it. In ray traces a run between two
// misses repeats few lines (the real render's: 2.6% distinct among 1000 accesses), so most hits cost a
// store here and one look into `latest`.
struct Hierarchy::Classifier {
  explicit Classifier(uint64_t lines) : shadow(lines) {}
  void defer(uint64_t line) {
    pending[count++] = line;
    if (count == kPending) [[unlikely]]
      settle();
  }
  // The shadow's access for a miss, after the hits before it.
  bool miss(uint64_t line) {
    settle();
    return shadow.access(line);
  }
  void settle() {
    // From the newest back, each line's last occurrence is kept, packed towards the end of `pending`
    // (the entry written is never below the one read). `latest` remembers the lines kept in this pass, one
    // per slot: where two share a slot a line may be kept twice, which leaves the shadow as it would be with
    // the last occurrence alone (it is applied after the earlier one).
    if (count <= 4) {  // too few to look for repeats (a run of misses, as scattered rays make)
      for (size_t i = 0; i < count; ++i) shadow.access(pending[i]);
      count = 0;
      return;
    }
    ++pass;
    size_t kept = kPending;
    for (size_t i = count; i-- > 0;) {
      const uint64_t line = pending[i];
      Latest& l = latest[slot(line)];
      if (l.line == line && l.pass == pass) continue;
      l = {line, pass};
      pending[--kept] = line;
    }
    for (size_t i = kept; i < kPending; ++i) shadow.access(pending[i]);  // oldest first
    count = 0;
  }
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
  LineSet seen;
  FullyAssociativeLru shadow;
  size_t count = 0;
  uint64_t pass = 0;
  uint64_t pending[kPending];
  Latest latest[kLatest];
};

const char* inclusion_name(Inclusion i) noexcept {
  switch (i) {
    case Inclusion::non_inclusive:
      return "non-inclusive";
    case Inclusion::inclusive:
      return "inclusive";
    case Inclusion::exclusive:
      return "exclusive";
  }
  return "?";
}

Inclusion parse_inclusion(const std::string& name) {
  for (Inclusion i : {Inclusion::non_inclusive, Inclusion::inclusive, Inclusion::exclusive})
    if (name == inclusion_name(i)) return i;
  throw SpecError("unknown inclusion '" + name + "' (expected non-inclusive, inclusive or exclusive)");
}

namespace {
__extension__ typedef unsigned __int128 Uint128;
}  // namespace

SetSampler::SetSampler(uint64_t sets, uint32_t every)
    : sets_(sets),
      chosen_((sets + every - 1) / every),
      multiplier_(2654435761u),
      pow2_(std::has_single_bit(sets)) {
  // A multiplier coprime with the set count makes s -> s * m mod sets a permutation.
  while (std::gcd(multiplier_, sets_) != 1) multiplier_ += 2;
  if (chosen_ < sets_ && sets_ <= (uint64_t{1} << 16)) {
    table_.resize(sets_);
    for (uint64_t s = 0; s < sets_; ++s) table_[s] = permute(s) < chosen_;
    for (uint64_t s = 0; s < std::min<uint64_t>(sets_, 512); ++s)
      bits_[s / 64] |= uint64_t{table_[s]} << (s % 64);
  }
}

uint64_t SetSampler::permute(uint64_t set) const {
  const Uint128 p = Uint128(set) * multiplier_;
  return pow2_ ? uint64_t(p) & (sets_ - 1) : uint64_t(p % sets_);
}

uint64_t SetSampler::scale(uint64_t count) const {
  return uint64_t((Uint128(count) * sets_ + chosen_ / 2) / chosen_);
}

void Hierarchy::check(const std::vector<LevelSpec>& levels, const HierarchyOptions& options,
                      uint64_t memory_limit) {
  if (levels.empty()) throw SpecError("a cache hierarchy needs at least one level");
  if (options.sample_every == 0) throw SpecError("set sampling 1/0: the fraction must be 1/N with N >= 1");
  std::set<std::string> names;
  for (const LevelSpec& l : levels) {
    if (!names.insert(l.name).second) throw SpecError("cache level name '" + l.name + "' is used twice");
    // Line numbers below 2^63 leave the all-ones line free to mark empty ways and "no line yet".
    if (l.line < 2 || !std::has_single_bit(l.line))
      throw SpecError("cache level " + l.name + ": line size " + std::to_string(l.line) +
                      " is not a power of two of at least 2 bytes");
    if (l.ways == 0 || l.size == 0 || l.size % (uint64_t{l.ways} * l.line) != 0)
      throw SpecError("cache level " + l.name + ": " + std::to_string(l.size) + " bytes do not divide into " +
                      "sets of " + std::to_string(l.ways) + " ways of " + std::to_string(l.line) + " bytes");
  }
  if (options.inclusion == Inclusion::exclusive)
    for (const LevelSpec& l : levels)
      if (l.line != levels.front().line)
        throw SpecError("an exclusive hierarchy needs one line size at every level (" + l.name + " has " +
                        std::to_string(l.line) + ", " + levels.front().name + " " +
                        std::to_string(levels.front().line) + ")");
  std::string given;
  for (const LevelSpec& l : levels) given += (given.empty() ? "" : " + ") + to_string(l);
  check_memory(state_bytes(levels), "cache " + given, memory_limit);
  if (options.classify_misses)
    for (const LevelSpec& l : levels)
      if (l.size / l.line > kMaxClassifiedLines)
        throw SpecError("miss classification follows at most " + std::to_string(kMaxClassifiedLines) +
                        " lines a level, and " + to_string(l) + " holds " + std::to_string(l.size / l.line) +
                        " (turn the classification off: --no-classify on the command line)");
}

Hierarchy::Hierarchy(std::vector<LevelSpec> levels, HierarchyOptions options)
    : options_(options),
      // Checked before the sampler is made from the top level's sets.
      sampler_((check(levels, options), levels.front().sets()), options.sample_every) {
  for (size_t i = 0; i < levels.size(); ++i) {
    levels_.emplace_back(levels[i], options.seed + 0x1000 * i);
    if (options.classify_misses)
      classifiers_.push_back(std::make_unique<Classifier>(levels[i].size / levels[i].line));
  }
  stats_.resize(levels_.size());
  top_shift_ = levels_.front().line_shift();
  fused_ = options_.inclusion == Inclusion::non_inclusive &&
           std::all_of(levels_.begin(), levels_.end(), [](const CacheLevel& l) { return l.ordered_; });
}

uint64_t Hierarchy::state_bytes(const std::vector<LevelSpec>& levels) {
  uint64_t bytes = 0;
  for (const LevelSpec& l : levels) bytes += CacheLevel::state_bytes(l);
  return bytes;
}

Hierarchy::~Hierarchy() = default;
Hierarchy::Hierarchy(Hierarchy&&) noexcept = default;
Hierarchy& Hierarchy::operator=(Hierarchy&&) noexcept = default;

void Hierarchy::reset() {
  for (CacheLevel& l : levels_) l.clear();
  for (LevelStats& s : stats_) s = {};
  for (size_t i = 0; i < classifiers_.size(); ++i)
    classifiers_[i] = std::make_unique<Classifier>(levels_[i].spec().size / levels_[i].spec().line);
  last_line_ = CacheLevel::kInvalid;
  last_dirty_ = false;
  quads_ = false;
  top_accesses_ = 0;
  top_lines_all_ = 0;
}

void Hierarchy::access_sampled(uint64_t first, uint64_t last, bool write) {
  top_lines_all_ += last - first + 1;
  for (uint64_t line = first;; ++line) {
    if (sampler_.take(line)) access_top_line(line, write);
    if (line == last) break;
  }
}

LevelStats Hierarchy::stats(size_t level) const {
  LevelStats s = stats_.at(level);
  if (level == 0) {
    s.accesses += top_accesses_;
    s.hits = s.accesses - s.misses;
  }
  if (options_.sample_every > 1) {
    for (uint64_t* v : {&s.accesses, &s.hits, &s.misses, &s.evictions, &s.writebacks, &s.invalidations,
                        &s.compulsory, &s.capacity, &s.conflict})
      *v = sampler_.scale(*v);
    if (level == 0) {
      s.accesses = top_lines_all_;
      if (s.misses > s.accesses) {
        for (uint64_t* v : {&s.compulsory, &s.capacity, &s.conflict})
          *v = uint64_t(Uint128(*v) * s.accesses / s.misses);
        s.misses = s.accesses;
      }
      s.hits = s.accesses - s.misses;
    }
  }
  return s;
}

void Hierarchy::classify(size_t level, uint64_t line, bool hit) {
  Classifier& c = *classifiers_[level];
  // Only the top level's lines all arrive by a demand miss (a level below may be given a line by a
  // write-back or, exclusive, a victim, and then first see it demanded as a hit): there a line is first
  // seen at a miss that the shadow misses too, and `seen` need only learn lines then. This keeps the
  // large set of every line seen out of the top level's hit path.
  if (hit) {
    if (level != 0) c.seen.insert(line);
    c.defer(line);
    return;
  }
  const bool shadow_hit = c.miss(line);
  const bool fresh = level == 0 ? !shadow_hit && c.seen.insert(line) : c.seen.insert(line);
  LevelStats& s = stats_[level];
  if (fresh)
    ++s.compulsory;
  else if (!shadow_hit)
    ++s.capacity;
  else
    ++s.conflict;
}

void Hierarchy::reads(const uint64_t* addresses, size_t n, uint32_t size) {
  const CacheLevel& top = levels_[0];
  if (size == 0 || size > (uint64_t{1} << top_shift_)) {
    for (size_t i = 0; i < n; ++i) access(addresses[i], size, false);
    return;
  }
  if (options_.sample_every != 1) {
    reads_sampled(addresses, n, size);
  } else if (!top.ordered_) {
    reads_indexed_any(addresses, n, size);
  } else {
    reads_ordered_any(addresses, n, size);
  }
}

void Hierarchy::sized_reads(const uint64_t* addresses, const uint8_t* sizes, size_t n) {
  const uint64_t line = uint64_t{1} << top_shift_;
  bool inside = true;
  for (size_t i = 0; i < n; ++i) inside &= (addresses[i] & (line - 1)) + sizes[i] <= line;
  if (inside && n) {
    reads(addresses, n, 1);
    return;
  }
  AccessSink::sized_reads(addresses, sizes, n);
}

void LoadBatch::flush() {
  if (!count_) return;
  loads_ += count_;
  size_t looked = 0;
  for (size_t i = 0; i < count_; ++i) looked += lookup_[i];
  if (all_) all_->sized_reads(addresses_, sizes_, count_);
  if (data_) {
    if (looked == 0) {
      data_->reads(addresses_, count_, data_size_);
    } else {
      // The data loads alone, in order, moved to the front (a lookup's slot is overwritten).
      size_t m = 0;
      for (size_t i = 0; i < count_; ++i) {
        addresses_[m] = addresses_[i];
        m += 1 - lookup_[i];
      }
      if (m) data_->reads(addresses_, m, data_size_);
    }
  }
  count_ = 0;
}

void Hierarchy::reads_picked(const uint64_t* addresses, size_t n, uint32_t size) {
  if (levels_[0].ordered_) {
    reads_ordered_any(addresses, n, size);
    return;
  }
  reads_indexed_any(addresses, n, size);
}

void Hierarchy::reads_indexed_any(const uint64_t* addresses, size_t n, uint32_t size) {
  const bool pow2 = levels_[0].sets_pow2_;
  if (classifiers_.empty())
    pow2 ? reads_indexed<true, false>(addresses, n, size) : reads_indexed<false, false>(addresses, n, size);
  else
    pow2 ? reads_indexed<true, true>(addresses, n, size) : reads_indexed<false, true>(addresses, n, size);
}

template <bool Pow2, bool Classify>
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
      access(address, size, false);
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
      if constexpr (Classify) classifier->defer(line);  // all classify() does with a top-level hit
      continue;
    }
    // The rest of access_top_line() and of demand() for a read past that way.
    const bool hit = top.lookup_past_mru(set, line, false);
    if constexpr (Classify) classify(0, line, hit);
    if (hit) continue;
    ++stats_[0].misses;
    last_line_ = last;
    top_missed(line, false);
    last = last_line_;  // an inclusive level below may have invalidated it
  }
  top_accesses_ += count;
  last_line_ = last;
  if (any_new) last_dirty_ = false;
}

void Hierarchy::reads_ordered_any(const uint64_t* addresses, size_t n, uint32_t size) {
  const CacheLevel& top = levels_[0];
  const bool lru = top.spec_.policy == Policy::lru;
  const auto run = [&](auto classify) {
    constexpr bool C = decltype(classify)::value;
    if (top.sets_pow2_)
      lru ? reads_ordered<true, true, C>(addresses, n, size)
          : reads_ordered<true, false, C>(addresses, n, size);
    else
      lru ? reads_ordered<false, true, C>(addresses, n, size)
          : reads_ordered<false, false, C>(addresses, n, size);
  };
  if (classifiers_.empty())
    run(std::false_type{});
  else
    run(std::true_type{});
}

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
        reads_picked(kept, k, size);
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
        reads_picked(kept, k, size);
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
      reads_picked(kept, k, size);
      k = 0;
      access(address, size, false);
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
      reads_picked(kept, k, size);
      k = 0;
    }
  }
  reads_picked(kept, k, size);
  top_lines_all_ += one_line;
}

template <bool Pow2, bool Lru, bool Classify>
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
      access(address, size, false);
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
      if constexpr (Classify) classifier->defer(line);
      return;
    }
    ++moves;
    // With classification the top level's classifier sees each line that is not a repeat, hit or miss,
    // before the levels below (as demand() has it); it is independent of them and of the real caches.
    if (CacheLevel::hit_first_two(t, dirty_bits + set, line, ways, Lru, false)) {
      if constexpr (Classify) classifier->defer(line);  // all classify() does with a top-level hit
      return;
    }
    if (fused_) {
      top_deeper(line, false);
      return;
    }
    const bool hit = top.lookup_deeper(set, line, false);
    if (Classify) classify(0, line, hit);
    if (hit) return;
    ++stats_[0].misses;
    last_line_ = last;
    top_missed(line, false);
    last = last_line_;  // an inclusive level below may have invalidated it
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
        one(a0);
        one(a1);
        one(a2);
        one(a3);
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

void Hierarchy::access_line_slow(uint64_t top_line, bool write) {
  const uint64_t address = top_line << top_shift_;
  if (options_.inclusion == Inclusion::exclusive)
    demand_exclusive(address, write);
  else
    demand(0, address, write);
  last_line_ = top_line;
  last_dirty_ = write;
}

bool Hierarchy::demand(size_t level, uint64_t address, bool write) {
  CacheLevel& cache = levels_[level];
  LevelStats& s = stats_[level];
  const uint64_t line = address >> cache.line_shift();
  const bool dirty = write && level == 0;
  ++s.accesses;
  const bool hit = cache.lookup(line, dirty);
  if (!classifiers_.empty()) classify(level, line, hit);
  if (hit) {
    ++s.hits;
    return true;
  }
  ++s.misses;
  if (level + 1 < levels_.size()) demand(level + 1, address, false);
  const CacheLevel::Victim v = cache.fill(line, dirty);
  if (v.valid) evicted(level, v);
  return false;
}

void Hierarchy::demand_exclusive(uint64_t address, bool write) {
  const uint64_t line = address >> top_shift_;  // one line size at every level
  ++stats_[0].accesses;
  const bool hit = levels_[0].lookup(line, write);
  if (!classifiers_.empty()) classify(0, line, hit);
  if (hit) {
    ++stats_[0].hits;
    return;
  }
  ++stats_[0].misses;
  exclusive_below(line, write);
}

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
  const CacheLevel::Victim v = levels_[0].fill(line, dirty);
  if (v.valid) evicted(0, v);
}

void Hierarchy::top_missed(uint64_t top_line, bool write) {
  if (options_.inclusion == Inclusion::exclusive) {
    exclusive_below(top_line, write);
    return;
  }
  if (levels_.size() > 1) demand(1, top_line << top_shift_, false);
  const CacheLevel::Victim v = levels_[0].fill(top_line, write);
  if (v.valid) evicted(0, v);
}

void Hierarchy::defer_top_hit(uint64_t top_line) {
  classifiers_[0]->defer(top_line);
}

void Hierarchy::top_deeper(uint64_t top_line, bool write) {
  CacheLevel::Victim v;
  const bool hit = levels_[0].deeper_or_fill_ordered(top_line, write, &v);
  if (!classifiers_.empty()) classify(0, top_line, hit);
  if (hit) return;
  ++stats_[0].misses;
  if (levels_.size() > 1) demand_fused(1, top_line << top_shift_);
  if (v.valid) evicted_fused(0, v);
}

void Hierarchy::demand_fused(size_t level, uint64_t address) {
  CacheLevel& cache = levels_[level];
  LevelStats& s = stats_[level];
  ++s.accesses;
  CacheLevel::Victim v;
  const uint64_t line = address >> cache.line_shift();
  const bool hit = cache.lookup_or_fill_ordered(line, false, &v);
  if (!classifiers_.empty()) classify(level, line, hit);
  if (hit) {
    ++s.hits;
    return;
  }
  ++s.misses;
  if (level + 1 < levels_.size()) demand_fused(level + 1, address);
  if (v.valid) evicted_fused(level, v);
}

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
    const CacheLevel::Victim next = levels_[level + 1].fill(v.line, v.dirty);
    if (next.valid) evicted(level + 1, next);
  } else {
    write_back(level + 1, v.line << shift);
  }
}

void Hierarchy::write_back(size_t level, uint64_t address) {
  CacheLevel& cache = levels_[level];
  const uint64_t line = address >> cache.line_shift();
  if (cache.mark_dirty(line)) return;
  const CacheLevel::Victim v = cache.fill(line, true);
  if (v.valid) evicted(level, v);
}

}  // namespace raycurve::sim
