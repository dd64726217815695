// A cache hierarchy: levels listed from the top (L1 first), fed with byte accesses.
//
// Inclusion policies:
//   non-inclusive (default; what pycachesim's load_from chain and cachegrind do): a level is accessed only
//     on a miss in the level above and is filled on its own miss; levels evict independently.
//   inclusive: as non-inclusive, and a line evicted from a level is also removed from every level above
//     (back-invalidation), so each level holds a superset of the one above.
//   exclusive: a line lives in one level at a time. A miss fills only the top level; a hit below moves
//     the line up; each level's victims go into the level below (a victim cache), the last one's out.
// An access spanning several lines is one access per line touched. Writes allocate (the top level's line
// becomes dirty); a dirty eviction counts as a write-back at the evicting level and, in the non-inclusive
// and inclusive modes, marks the line dirty in the level below (allocating it there when absent) without
// counting as a demand access. A repeat of the top level's last line changes no state in any policy and
// is counted without a search.
//
// Set sampling: with sample_every = N > 1 only ceil(S/N) of the top level's S sets are simulated, chosen
// by a fixed permutation of the set indices (so that the chosen sets are spread over the address space,
// not every N-th one, which structured traces such as scanline volumes would alias with). A line is
// simulated when its top-level set is chosen; every level below whose set count is a multiple of S then
// sees whole sets too. Counts are scaled by S / ceil(S/N): an estimate, whose error against a full run
// the caller measures.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "raycurve/sim/cache.hpp"
#include "raycurve/sim/spec.hpp"

namespace raycurve::sim {

enum class Inclusion { non_inclusive, inclusive, exclusive };

// Which lines a sampled run simulates (see above).
class SetSampler {
 public:
  SetSampler(uint64_t sets, uint32_t every);
  bool take(uint64_t line) const {
    if (chosen_ == sets_) return true;
    const uint64_t set = pow2_ ? (line & (sets_ - 1)) : line % sets_;
    return permute(set) < chosen_;
  }
  uint64_t sets() const { return sets_; }
  uint64_t chosen() const { return chosen_; }
  // Where the sets are few (up to 64K) and not all chosen: per set 1 if chosen, else 0, for loops that
  // filter without a branch. Null otherwise.
  const uint8_t* table() const { return table_.empty() ? nullptr : table_.data(); }
  // The same as 512 bits (set s: bit s % 64 of word s / 64), where the sets are a power of two up to 512.
  const uint64_t* bits() const { return pow2_ && sets_ <= 512 && !table_.empty() ? bits_ : nullptr; }
  // Scales a sampled count to the whole cache.
  uint64_t scale(uint64_t count) const;

 private:
  uint64_t permute(uint64_t set) const;
  uint64_t sets_, chosen_, multiplier_;
  bool pow2_;
  std::vector<uint8_t> table_;
  uint64_t bits_[8] = {};
};
const char* inclusion_name(Inclusion i) noexcept;
// Throws SpecError for an unknown name.
Inclusion parse_inclusion(const std::string& name);

struct HierarchyOptions {
  Inclusion inclusion = Inclusion::non_inclusive;
  bool classify_misses = true;  // compulsory / capacity / conflict, at some cost in speed
  uint32_t sample_every = 1;    // set sampling: simulate 1/N of the lines
  uint64_t seed = 1;            // random replacement
  // Set partitioning (sim/partition.hpp runs the partitions on threads): with partitions = P > 1 (a
  // power of two) only the lines whose address bits [B, B + log2 P) equal `partition` are simulated, B
  // being the largest line shift of the levels; every level's set count must be a multiple of P times
  // its lines per B-line, so that no two partitions share a set anywhere. The P partitions' counts add
  // up to the whole hierarchy's, exactly. Not with miss classification (its fully associative shadow
  // spans every set), set sampling or random replacement (one sequence for all sets).
  uint32_t partitions = 1, partition = 0;
};

// Why `levels` cannot be split into `partitions` set partitions (a random level, or a set count that is
// not a multiple of what it needs); empty where they can.
std::string partition_refusal(const std::vector<LevelSpec>& levels, uint32_t partitions);

// A trace's record. Reads, writes and instruction fetches carry bytes [address, address + size); a
// copy-back or an invalidate names the line holding `address` in each level, or, with size 0, every line.
enum class AccessKind : uint8_t { read = 0, write = 1, instruction = 2, copy_back = 3, invalidate = 4 };

struct Access {
  uint64_t address;
  uint32_t size;
  AccessKind kind;
  bool operator==(const Access&) const = default;
};

// Where addresses go: the renderer's traced memory policy streams into one of these without files.
class AccessSink {
 public:
  virtual ~AccessSink() = default;
  virtual void access(uint64_t address, uint32_t size, bool write) = 0;
  // Reads of `size` bytes at each of addresses[0, n), in order: the same as n calls of access(), which
  // is what it does unless a sink has a faster way (one call per batch rather than per access).
  virtual void reads(const uint64_t* addresses, size_t n, uint32_t size) {
    for (size_t i = 0; i < n; ++i) access(addresses[i], size, false);
  }
  // Reads of sizes[i] bytes (1..255) at addresses[i], in order: the same as n calls of access(). By
  // default each run of one size goes through reads(); a sink for which a read's size only decides which
  // lines it touches does better (Hierarchy: reads inside one line are one-byte reads of it).
  virtual void sized_reads(const uint64_t* addresses, const uint8_t* sizes, size_t n) {
    for (size_t i = 0, j; i < n; i = j) {
      for (j = i + 1; j < n && sizes[j] == sizes[i];) ++j;
      reads(addresses + i, j - i, sizes[i]);
    }
  }
  // DineroIV's copy-back and invalidate records: in each level the line holding `address` (every line
  // where `all`) is written back where dirty and kept (copy_back), or dropped without a write-back
  // (invalidate). A sink that holds no lines it could write back refuses them: by default these throw
  // SpecError.
  virtual void copy_back(uint64_t address, bool all);
  virtual void invalidate(uint64_t address, bool all);
  // A trace's records in order: reads and writes as access() (runs of reads of one size through reads()
  // by default), instruction fetches skipped, copy-backs and invalidates as above (each adding one to
  // *control where it is given). Returns the reads and writes.
  virtual uint64_t records(const Access* records, size_t n, uint64_t* control);
};

// Hands every access to each of several sinks in turn, batches as batches: one traced render feeding the
// hierarchies of several policies, or a hierarchy and a trace writer.
class TeeSink final : public AccessSink {
 public:
  explicit TeeSink(std::vector<AccessSink*> sinks) : sinks_(std::move(sinks)) {}
  void access(uint64_t address, uint32_t size, bool write) override {
    for (AccessSink* s : sinks_) s->access(address, size, write);
  }
  void reads(const uint64_t* addresses, size_t n, uint32_t size) override {
    for (AccessSink* s : sinks_) s->reads(addresses, n, size);
  }
  void sized_reads(const uint64_t* addresses, const uint8_t* sizes, size_t n) override {
    for (AccessSink* s : sinks_) s->sized_reads(addresses, sizes, n);
  }
  uint64_t records(const Access* records, size_t n, uint64_t* control) override {
    uint64_t data = 0;
    for (size_t i = 0; i < sinks_.size(); ++i)
      data = sinks_[i]->records(records, n, i == 0 ? control : nullptr);
    return data;
  }
  void copy_back(uint64_t address, bool all) override {
    for (AccessSink* s : sinks_) s->copy_back(address, all);
  }
  void invalidate(uint64_t address, bool all) override {
    for (AccessSink* s : sinks_) s->invalidate(address, all);
  }

 private:
  std::vector<AccessSink*> sinks_;
};

// The loads of a traced program, in order, each with its size and whether it reads the data under study
// (a voxel) or something the program reads to find it (an index table, a lookup table): handed in batches
// to up to two sinks, one for every load (through sized_reads) and one for the data loads alone (through
// reads, all of one size). Either sink may be null; with no sink for every load, the others are dropped
// where they are made.
class LoadBatch {
 public:
  LoadBatch(AccessSink* all, AccessSink* data, uint32_t data_size)
      : all_(all), data_(data), data_size_(data_size) {}
  LoadBatch(const LoadBatch&) = delete;
  LoadBatch& operator=(const LoadBatch&) = delete;
  ~LoadBatch() { flush(); }
  // A load of the data under study (data_size bytes).
  void data(uint64_t address) {
    addresses_[count_] = address;
    sizes_[count_] = uint8_t(data_size_);
    lookup_[count_] = 0;
    if (++count_ == kSize) [[unlikely]]
      flush();
  }
  // Any other load, of 1..255 bytes.
  void lookup(uint64_t address, uint32_t size) {
    if (!all_) return;
    ++lookups_;
    addresses_[count_] = address;
    sizes_[count_] = uint8_t(size);
    lookup_[count_] = 1;
    if (++count_ == kSize) [[unlikely]]
      flush();
  }
  void flush();
  // Loads recorded so far, and of them the lookups (none where no sink takes every load).
  uint64_t loads() const { return loads_ + count_; }
  uint64_t lookups() const { return lookups_; }

 private:
  static constexpr size_t kSize = 256;
  AccessSink* all_;
  AccessSink* data_;
  uint32_t data_size_;
  size_t count_ = 0;
  uint64_t loads_ = 0, lookups_ = 0;
  uint64_t addresses_[kSize];
  uint8_t sizes_[kSize];
  uint8_t lookup_[kSize];
};

class Hierarchy final : public AccessSink {
 public:
  // Levels from the top; line sizes may differ between levels. Throws what check() throws, against this
  // machine's memory.
  Hierarchy(std::vector<LevelSpec> levels, HierarchyOptions options = {});
  // What the constructor checks before it allocates, against `memory_limit` bytes for the state: throws
  // SpecError for an empty list, repeated names, a line size that is not a power of two of at least 2
  // bytes, a size that does not divide into sets (no ways, no size), a sample_every of 0, mixed line sizes
  // in an exclusive hierarchy, more state than the limit, and (with classification, whose shadow caches
  // number lines in 32 bits) a level of 2^32 - 1 lines or more.
  static void check(const std::vector<LevelSpec>& levels, const HierarchyOptions& options,
                    uint64_t memory_limit = physical_memory_bytes());
  // The bytes of state that the levels take, allocated at construction (miss classification grows its
  // own with the lines it sees).
  static uint64_t state_bytes(const std::vector<LevelSpec>& levels);
  ~Hierarchy() override;
  Hierarchy(Hierarchy&&) noexcept;
  Hierarchy& operator=(Hierarchy&&) noexcept;

  // Bytes [address, address + size); an access running past the top of the address space stops there.
  void access(uint64_t address, uint32_t size, bool write) override;
  template <class I>
  void access_k(uint64_t address, uint32_t size, bool write) {
    if (size == 0) return;
    const uint64_t end = address + (size - 1) < address ? ~uint64_t{0} : address + (size - 1);
    const uint64_t first = address >> top_shift_, last = end >> top_shift_;
    if (options_.sample_every != 1 || part_mask_ != 0) [[unlikely]] {
      access_sampled<I>(first, last, write);
      return;
    }
    for (uint64_t line = first;; ++line) {
      access_top_line<I>(line, write);
      if (line == last) break;
    }
  }
  // The top level's hits stay in one loop with its state in registers (its miss classification too, where
  // asked for): every hit where the sets are kept in order, and where they are kept by way the repeats and
  // the hits on the way that a set used last; anything else (misses, lines past the first of an access)
  // takes the path of access(). Under set sampling the sampled reads are picked first (eight at a time where
  // the top level has up to 512 sets).
  void reads(const uint64_t* addresses, size_t n, uint32_t size) override;
  // A batch whose reads each lie inside one top-level line is a batch of one-byte reads (a read's size
  // decides only the lines it touches); any other goes a run of one size at a time.
  void sized_reads(const uint64_t* addresses, const uint8_t* sizes, size_t n) override;
  // Where the top level keeps its sets in order and nothing is sampled, the reads and writes of any size
  // stay in one loop (a program's trace mixes them, a record or two at a time); else as AccessSink's.
  uint64_t records(const Access* records, size_t n, uint64_t* control) override;
  // In every level, the line holding `address` or every line: a dirty one is written back (counted at
  // its level, and marking the line dirty in the level below, as an eviction's write-back does, but for
  // an exclusive hierarchy, where the line lives in one level) and kept; levels from the top. With miss
  // classification each level's shadow keeps its order.
  void copy_back(uint64_t address, bool all) override;
  // In every level, the line holding `address` or every line is dropped without a write-back (counted as
  // an invalidation). With miss classification the line leaves each level's fully associative shadow and
  // its record of lines seen, so that its next miss counts as compulsory again (DineroIV's -ccc does the
  // same).
  void invalidate(uint64_t address, bool all) override;
  // Zeroes the counts and keeps the contents (and what miss classification has seen): the end of a
  // warm-up.
  void reset_counts();
  void read(uint64_t address, uint32_t size = 1) { access(address, size, false); }
  void write(uint64_t address, uint32_t size = 1) { access(address, size, true); }

  size_t level_count() const { return levels_.size(); }
  const LevelSpec& spec(size_t level) const { return levels_[level].spec(); }
  // Counts so far. With sampling, scaled by S / ceil(S/N) (an estimate), but for the top level's
  // accesses, which are counted in full: its hits are those accesses less the estimated misses (the
  // misses, and their breakdown in proportion, held to the accesses where the estimate exceeds them).
  LevelStats stats(size_t level) const;
  const HierarchyOptions& options() const { return options_; }
  // Clears the contents and the counts: it then counts as a new hierarchy would (random replacement
  // starting its sequence again).
  void reset();

 private:
  friend class PartitionedHierarchy;  // splits records by partition, reads the partitioning
  struct Classifier;

  // A top-level line's partition: its address bits [B, B + log2 P) (0 without partitioning). (A hash of
  // all the set-index bits that every level shares balanced no better: a render's trace splits 61:39
  // either way, from a few lines read at every sample, and gzip's went from 47:53 to 53:47.)
  uint64_t partition_of(uint64_t top_line) const { return (top_line >> part_shift_) & part_mask_; }
  bool mine(uint64_t top_line) const { return partition_of(top_line) == part_index_; }
  // access() under set sampling: lines first..last counted, the sampled ones accessed; or partitioned:
  // this partition's lines of them accessed.
  // The access paths are templates over the instruction set they are compiled for (cache.hpp); the
  // Dispatch ones choose at run time, and those for AVX-512F are behind the *_avx512 functions.
  template <class I>
  void access_sampled(uint64_t first, uint64_t last, bool write);
  template <class I>
  void access_top_line(uint64_t line, bool write) {
    // One counter for the top level's accesses on the inline paths (hits follow as accesses - misses):
    // a single scalar increment per access keeps the loop free of store-forwarding stalls.
    if (line == last_line_) [[likely]] {
      ++top_accesses_;
      if (write && !last_dirty_) {
        levels_[0].mark_dirty(line);
        last_dirty_ = true;
      }
      return;
    }
    // Where the levels are fused (with or without classification) or nothing is classified, the top
    // level's hit path stays inline and only misses leave it.
    if (fused_) {
      ++top_accesses_;
      last_line_ = line;
      last_dirty_ = write;
      if (!levels_[0].first_two_ordered(line, write))
        top_deeper<I>(line, write);
      else if (!classifiers_.empty())
        defer_top_hit(line);  // all classify() does with a top-level hit
      return;
    }
    if (classifiers_.empty()) {
      ++top_accesses_;
      last_line_ = line;
      last_dirty_ = write;
      if (levels_[0].lookup_k<I>(line, write)) [[likely]]
        return;
      ++stats_[0].misses;
      top_missed<I>(line, write);
      return;
    }
    access_line_slow<I>(line, write);
  }
  template <class I>
  void access_line_slow(uint64_t top_line, bool write);
  void defer_top_hit(uint64_t top_line);
  // reads() where the top level keeps its sets in order, for its kind of set count and policy, with or
  // without miss classification.
  template <class I, bool Pow2, bool Lru, bool Classify>
  void reads_ordered(const uint64_t* addresses, size_t n, uint32_t size);
  template <class I>
  void reads_ordered_any(const uint64_t* addresses, size_t n, uint32_t size);
  // What reads_ordered() and records_ordered() do with a line that is not a repeat (nor, for reads, first
  // in its set): the hit on the set's first two entries, else the search past them and on a miss the
  // levels below. `last` is the caller's last line, which an inclusive level below may invalidate;
  // `last_dirty` whether it is dirty, for the paths that read the members.
  template <class I, bool Lru, bool Classify>
  void top_ordered_rest(uint64_t* t, uint32_t* bits, uint64_t set, uint64_t line, bool write, uint64_t& last,
                        bool last_dirty);
  // reads() where the top level keeps its lines by way (plru, random, lru and fifo over 16 ways): repeats
  // and hits on the way its set used last stay in the loop; anything else takes the path of access().
  template <class I, bool Pow2, bool Classify>
  void reads_indexed(const uint64_t* addresses, size_t n, uint32_t size);
  template <class I>
  void reads_indexed_any(const uint64_t* addresses, size_t n, uint32_t size);
  // reads() under set sampling: the reads whose line is sampled go on to reads_picked, in order.
  template <class I>
  void reads_sampled(const uint64_t* addresses, size_t n, uint32_t size);
  // Reads of one sampled line each: through the batch loop where it applies, else one at a time.
  template <class I>
  void reads_picked(const uint64_t* addresses, size_t n, uint32_t size);
  template <class I>
  void reads_k(const uint64_t* addresses, size_t n, uint32_t size);
  // records() for an ordered top level, by its kind of set count and policy, with or without miss
  // classification: the records up to the first copy-back or invalidate; returns how many it took and
  // adds the data accesses to *data.
  template <class I, bool Pow2, bool Lru, bool Classify>
  size_t records_ordered(const Access* records, size_t n, uint64_t* data);
  template <class I>
  size_t records_k(const Access* records, size_t n, uint64_t* data);
  size_t records_avx512(const Access* records, size_t n, uint64_t* data);
  // records() of a partition: its own records gathered, then records_here().
  uint64_t records_partitioned(const Access* records, size_t n, uint64_t* control);
  // records() of an ordered top level (else AccessSink's). Partitioned, the records must be this
  // partition's already, as records_partitioned() and PartitionedHierarchy hand them on: a record over
  // one line is taken as this partition's (one over several takes the path of access(), which keeps
  // only its own lines).
  uint64_t records_here(const Access* records, size_t n, uint64_t* control);
  // After a miss in the top level (counted): the levels below, then the fill.
  template <class I>
  void top_missed(uint64_t top_line, bool write);
  // Where fused_: the top level's access past its set's first two entries, and on a miss the levels
  // below and the fill. Each level's search and fill share one pass over its set (the fill first, which
  // is exact when non-inclusive: the levels below never touch the ones above, nor their classifiers),
  // and the victims go down after the levels below have been accessed, as in demand(). Each level's
  // access is classified where asked for, in the same order as demand() has them.
  template <class I>
  void top_deeper(uint64_t top_line, bool write);
  template <class I>
  void demand_fused(size_t level, uint64_t byte_address);
  template <class I>
  void evicted_fused(size_t level, const CacheLevel::Victim& v) {
    if (v.dirty)
      evicted<I>(level, v);
    else
      ++stats_[level].evictions;  // all evicted() does with a clean victim, non-inclusive
  }
  // Demand access of a line (in level `level`'s own line units) that missed everywhere above.
  template <class I>
  bool demand(size_t level, uint64_t byte_address, bool write);
  template <class I>
  void demand_exclusive(uint64_t byte_address, bool write);
  template <class I>
  void exclusive_below(uint64_t line, bool write);
  template <class I>
  void write_back(size_t level, uint64_t byte_address);
  template <class I>
  void evicted(size_t level, const CacheLevel::Victim& v);
  // The Avx512 kernels that the Dispatch ones call, defined in hierarchy_avx512.cpp.
  void reads_avx512(const uint64_t* addresses, size_t n, uint32_t size);
  void access_sampled_avx512(uint64_t first, uint64_t last, bool write);
  void access_line_slow_avx512(uint64_t top_line, bool write);
  void top_missed_avx512(uint64_t top_line, bool write);
  void top_deeper_avx512(uint64_t top_line, bool write);
  // Classification of one demand access (when enabled).
  void classify(size_t level, uint64_t line, bool hit);

  std::vector<CacheLevel> levels_;
  std::vector<LevelStats> stats_;
  std::vector<std::unique_ptr<Classifier>> classifiers_;
  HierarchyOptions options_;
  unsigned top_shift_;
  SetSampler sampler_;
  uint64_t top_accesses_ = 0;   // top-level accesses counted on the inline paths
  uint64_t top_lines_all_ = 0;  // under set sampling: every top-level access, sampled or not
  uint64_t last_line_ = CacheLevel::kInvalid;
  bool last_dirty_ = false;
  // Non-inclusive and every level ordered (lru or fifo up to 16 ways): the misses take top_deeper().
  bool fused_ = false;
  // Whether reads_ordered() checks reads four at a time, from how many lines the last batch moved.
  bool quads_ = false;
  // Partitioning: a top-level line is this partition's where partition_of() is part_index_; part_mask_
  // is P - 1 (0: not partitioned).
  unsigned part_shift_ = 0;
  uint64_t part_mask_ = 0, part_index_ = 0;
  std::vector<Access> part_buffer_;  // records_partitioned()'s gathered records
};

// The Dispatch kernels, where the inline paths leave: the Avx512 ones on a CPU with AVX-512F, else the
// Build ones (instantiated in hierarchy.cpp).
template <>
inline void Hierarchy::access_sampled<isa::Dispatch>(uint64_t first, uint64_t last, bool write) {
  detail::g_sim_avx512 ? access_sampled_avx512(first, last, write)
                       : access_sampled<isa::Build>(first, last, write);
}
template <>
inline void Hierarchy::access_line_slow<isa::Dispatch>(uint64_t top_line, bool write) {
  detail::g_sim_avx512 ? access_line_slow_avx512(top_line, write)
                       : access_line_slow<isa::Build>(top_line, write);
}
template <>
inline void Hierarchy::top_missed<isa::Dispatch>(uint64_t top_line, bool write) {
  detail::g_sim_avx512 ? top_missed_avx512(top_line, write) : top_missed<isa::Build>(top_line, write);
}
template <>
inline void Hierarchy::top_deeper<isa::Dispatch>(uint64_t top_line, bool write) {
  detail::g_sim_avx512 ? top_deeper_avx512(top_line, write) : top_deeper<isa::Build>(top_line, write);
}

inline void Hierarchy::access(uint64_t address, uint32_t size, bool write) {
  access_k<isa::Dispatch>(address, size, write);
}

}  // namespace raycurve::sim
