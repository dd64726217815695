#include "raycurve/sim/hierarchy.hpp"

#include <algorithm>
#include <bit>
#include <numeric>
#include <set>
#include <type_traits>

#include "hierarchy_kernels.hpp"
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
class SeenLines {
 public:
  SeenLines() : slots_(256) {}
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
  // Forgets the line (a slot whose bits empty stays, keyed: probes pass over it as before).
  void erase(uint64_t line) {
    const uint64_t key = line >> 6, bit = uint64_t{1} << (line & 63);
    const size_t mask = slots_.size() - 1;
    for (size_t i = mix(key) & mask; slots_[i].key != kEmpty; i = (i + 1) & mask)
      if (slots_[i].key == key) {
        slots_[i].bits &= ~bit;
        return;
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
    } else if (free_ != kNone) {  // a node that remove() gave back
      n = free_;
      free_ = nodes_[n].next;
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
  // Drops the line where held (its node goes on a free list).
  void remove(uint64_t line) {
    const size_t slot = find(line);
    if (table_[slot].node == kNone) return;
    const uint32_t n = table_[slot].node;
    unlink(n);
    erase(line);
    --size_;
    nodes_[n].next = free_;
    free_ = n;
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
  uint32_t free_ = kNone;  // removed nodes, linked through next
};

}  // namespace

// The classifier's shadow and the lines it has seen (kernels.hpp has the rest of it).
struct Hierarchy::Classifier::State {
  explicit State(uint64_t lines) : shadow(lines) {}
  SeenLines seen;
  FullyAssociativeLru shadow;
};

Hierarchy::Classifier::Classifier(uint64_t lines) : state(std::make_unique<State>(lines)) {}
Hierarchy::Classifier::~Classifier() = default;

bool Hierarchy::Classifier::miss(uint64_t line) {
  settle();
  return state->shadow.access(line);
}

void Hierarchy::Classifier::settle() {
  // From the newest back, each line's last occurrence is kept, packed towards the end of `pending`
  // (the entry written is never below the one read). `latest` remembers the lines kept in this pass, one
  // per slot: where two share a slot a line may be kept twice, which leaves the shadow as it would be with
  // the last occurrence alone (it is applied after the earlier one).
  FullyAssociativeLru& shadow = state->shadow;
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
  if (options.partitions != 1) {
    if (options.partitions == 0 || !std::has_single_bit(options.partitions) ||
        options.partition >= options.partitions)
      throw SpecError("set partition " + std::to_string(options.partition) + " of " +
                      std::to_string(options.partitions) +
                      ": the partitions must be a power of two, the partition below it");
    if (options.classify_misses || options.sample_every != 1)
      throw SpecError("set partitioning is exact only without miss classification and set sampling");
    const std::string why = partition_refusal(levels, options.partitions);
    if (!why.empty()) throw SpecError(why);
  }
  std::string given;
  for (const LevelSpec& l : levels) given += (given.empty() ? "" : " + ") + to_string(l);
  check_memory(state_bytes(levels), "cache " + given, memory_limit);
  if (options.classify_misses)
    for (const LevelSpec& l : levels)
      if (l.size / l.line > kMaxClassifiedLines)
        throw SpecError("miss classification follows at most " + std::to_string(kMaxClassifiedLines) +
                        " lines a level, and " + to_string(l) + " holds " + std::to_string(l.size / l.line) +
                        " (simulate it without --classify)");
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
  if (options_.partitions > 1) {
    unsigned widest = 0;
    for (const CacheLevel& l : levels_) widest = std::max(widest, l.line_shift());
    part_shift_ = widest - top_shift_;
    part_mask_ = options_.partitions - 1;
    part_index_ = options_.partition;
  }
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

void AccessSink::copy_back(uint64_t, bool) {
  throw SpecError("copy-back records (DineroIV's c) need a simulator that holds lines; this one does not");
}

void AccessSink::invalidate(uint64_t, bool) {
  throw SpecError("invalidate records (DineroIV's v) need a simulator that holds lines; this one does not");
}

std::string partition_refusal(const std::vector<LevelSpec>& levels, uint32_t partitions) {
  unsigned widest = 0;
  for (const LevelSpec& l : levels) widest = std::max(widest, unsigned(std::countr_zero(l.line)));
  for (const LevelSpec& l : levels) {
    if (l.policy == Policy::random)
      return "level " + l.name + " replaces at random, by one sequence for all its sets";
    const uint64_t unit = uint64_t{partitions} << (widest - unsigned(std::countr_zero(l.line)));
    if (l.sets() % unit != 0)
      return "level " + l.name + " has " + std::to_string(l.sets()) + " sets, not a multiple of " +
             std::to_string(unit) +
             (unit == partitions ? "" : " (its lines per widest line times the partitions)");
  }
  return "";
}

void Hierarchy::reset_counts() {
  for (LevelStats& s : stats_) s = {};
  top_accesses_ = 0;
  top_lines_all_ = 0;
}

void Hierarchy::copy_back(uint64_t address, bool all) {
  last_dirty_ = false;  // the top level's last line may be clean now: a write to it marks it again
  for (size_t i = 0; i < levels_.size(); ++i) {
    CacheLevel& level = levels_[i];
    const unsigned shift = level.line_shift();
    std::vector<uint64_t> lines;
    if (all)
      lines = level.dirty_lines();
    else
      lines.push_back(address >> shift);
    for (const uint64_t line : lines) {
      // An inclusive write-back below may have evicted it (and written it back) already.
      if (!level.clean(line)) continue;
      ++stats_[i].writebacks;
      if (options_.inclusion != Inclusion::exclusive && i + 1 < levels_.size())
        write_back<isa::Build>(i + 1, line << shift);
    }
  }
}

void Hierarchy::invalidate(uint64_t address, bool all) {
  last_line_ = CacheLevel::kInvalid;
  last_dirty_ = false;
  for (size_t i = 0; i < levels_.size(); ++i) {
    CacheLevel& level = levels_[i];
    const uint64_t line = address >> level.line_shift();
    if (all)
      stats_[i].invalidations += level.invalidate_all();
    else if (level.remove(line, nullptr))
      ++stats_[i].invalidations;
    if (classifiers_.empty()) continue;
    Classifier& c = *classifiers_[i];
    c.settle();  // the hits before it, in order
    if (all) {
      classifiers_[i] = std::make_unique<Classifier>(level.spec().size / level.spec().line);
    } else {
      c.state->shadow.remove(line);
      c.state->seen.erase(line);
    }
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
    if (level != 0) c.state->seen.insert(line);
    c.defer<isa::Build>(line);
    return;
  }
  const bool shadow_hit = c.miss(line);
  const bool fresh = level == 0 ? !shadow_hit && c.state->seen.insert(line) : c.state->seen.insert(line);
  LevelStats& s = stats_[level];
  if (fresh)
    ++s.compulsory;
  else if (!shadow_hit)
    ++s.capacity;
  else
    ++s.conflict;
}

void Hierarchy::reads(const uint64_t* addresses, size_t n, uint32_t size) {
  if (detail::g_sim_avx512) {
    reads_avx512(addresses, n, size);
    return;
  }
  reads_k<isa::Build>(addresses, n, size);
}

uint64_t Hierarchy::records(const Access* records, size_t n, uint64_t* control) {
  if (part_mask_ != 0) return records_partitioned(records, n, control);
  if (options_.sample_every != 1) return AccessSink::records(records, n, control);
  return records_here(records, n, control);
}

uint64_t Hierarchy::records_partitioned(const Access* records, size_t n, uint64_t* control) {
  // This partition's records are gathered first, without a branch on whose each is: tested in the loop
  // that simulates them, the test went either way at random (the partition bit is a line's low set bit)
  // and its mispredictions took most of a thread's time. Kept: a data access whose first line is this
  // partition's or that spans lines (access() takes its own lines of those), and every copy-back and
  // invalidate (each level holds this partition's lines only).
  constexpr size_t kChunk = 4096;
  if (part_buffer_.size() < kChunk) part_buffer_.resize(kChunk);
  Access* const kept = part_buffer_.data();
  const unsigned shift = top_shift_;
  uint64_t data = 0;
  for (size_t at = 0; at < n; at += kChunk) {
    const size_t stop = std::min(n, at + kChunk);
    size_t k = 0;
    for (size_t i = at; i < stop; ++i) {
      const Access& a = records[i];
      const uint64_t first = a.address >> shift, last = (a.address + (a.size - 1)) >> shift;
      const bool is_data = a.kind <= AccessKind::write;
      const bool keep =
          is_data ? (mine(first) | (first != last) | (a.size == 0)) : a.kind != AccessKind::instruction;
      data += is_data;
      kept[k] = a;
      k += keep;
    }
    records_here(kept, k, control);
  }
  return data;
}

uint64_t Hierarchy::records_here(const Access* records, size_t n, uint64_t* control) {
  if (!levels_[0].ordered_) return AccessSink::records(records, n, control);
  uint64_t data = 0;
  for (size_t i = 0; i < n;) {
    i += detail::g_sim_avx512 ? records_avx512(records + i, n - i, &data)
                              : records_k<isa::Build>(records + i, n - i, &data);
    if (i == n) break;
    const Access& a = records[i++];  // a copy-back or an invalidate
    if (a.kind == AccessKind::copy_back)
      copy_back(a.address, a.size == 0);
    else
      invalidate(a.address, a.size == 0);
    if (control) ++*control;
  }
  return data;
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

void Hierarchy::defer_top_hit(uint64_t top_line) {
  classifiers_[0]->defer<isa::Build>(top_line);
}

// The Build kernels that hierarchy.hpp's Dispatch ones call.
template void Hierarchy::access_sampled<isa::Build>(uint64_t, uint64_t, bool);
template void Hierarchy::access_line_slow<isa::Build>(uint64_t, bool);
template void Hierarchy::top_missed<isa::Build>(uint64_t, bool);
template void Hierarchy::top_deeper<isa::Build>(uint64_t, bool);

}  // namespace raycurve::sim
