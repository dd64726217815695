#include "raycurve/sim/cache.hpp"

#include <algorithm>
#include <bit>
#include <cstdint>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace raycurve::sim {

namespace {

// v = n copies of value. A large array is first advised to use transparent huge pages (where the kernel
// gives them on request), since filling it otherwise faults once per 4K page: a 256M level's tags
// (32 MB) took 96 ms to build in a VM, almost all of it page faults.
template <class T>
void assign_large(std::vector<T>& v, size_t n, T value) {
  v.clear();
  v.reserve(n);
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  constexpr uintptr_t kHuge = uintptr_t{2} << 20;
  const size_t bytes = n * sizeof(T);
  if (bytes >= 2 * kHuge) {
    const uintptr_t begin = reinterpret_cast<uintptr_t>(v.data());
    const uintptr_t lo = (begin + kHuge - 1) & ~(kHuge - 1), hi = (begin + bytes) & ~(kHuge - 1);
    if (hi > lo) madvise(reinterpret_cast<void*>(lo), hi - lo, MADV_HUGEPAGE);  // advice: may be ignored
  }
#endif
  v.assign(n, value);
}
}  // namespace

CacheLevel::CacheLevel(const LevelSpec& spec, uint64_t seed)
    : spec_(spec),
      sets_(spec.sets()),
      ways_(spec.ways),
      line_shift_(unsigned(std::countr_zero(spec.line))),
      sets_pow2_(std::has_single_bit(spec.sets())),
      set_mask_(spec.sets() - 1),
      rng_seed_(seed ^ 0x9e3779b97f4a7c15ULL),
      rng_(rng_seed_) {
  if (spec_.policy == Policy::plru) {
    plru_leaves_ = std::bit_ceil(ways_);
    if (plru_leaves_ <= 64) {
      plru_words_.assign(sets_, 0);
      for (uint32_t w = 0; w < ways_; ++w) {
        uint64_t mask = 0, bits = 0;
        uint32_t node = 0, lo = 0, size = plru_leaves_;
        while (size > 1) {
          const uint32_t half = size / 2;
          const bool right = w >= lo + half;
          mask |= uint64_t{1} << node;
          if (!right) bits |= uint64_t{1} << node;  // point away from the way just used
          node = 2 * node + (right ? 2 : 1);
          if (right) lo += half;
          size = half;
        }
        path_mask_.push_back(mask);
        path_bits_.push_back(bits);
      }
    } else {
      plru_.assign(sets_ * (plru_leaves_ - 1), 0);
    }
  }
  assign_large(tags_, sets_ * ways_ + 16, kInvalid);
  ordered_ = (spec_.policy == Policy::lru || spec_.policy == Policy::fifo) && ways_ <= 16;
  if (ordered_) {
    dirty_bits_.assign(sets_, 0);
  } else {
    dirty_.assign(sets_ * ways_, 0);
    mru_.assign(sets_, 0);
    mru2_.assign(sets_, 0);
    if (spec_.policy == Policy::lru || spec_.policy == Policy::fifo)
      assign_large(stamp_, sets_ * ways_, uint64_t{0});
  }
}

uint64_t CacheLevel::state_bytes(const LevelSpec& spec) {
  const uint64_t sets = spec.sets(), slots = sets * spec.ways;
  uint64_t bytes = (slots + 16) * sizeof(uint64_t);  // tags
  if (spec.policy == Policy::plru) {
    const uint64_t leaves = std::bit_ceil(uint64_t{spec.ways});
    bytes += leaves <= 64 ? sets * sizeof(uint64_t) : sets * (leaves - 1);
  }
  const bool ordered = (spec.policy == Policy::lru || spec.policy == Policy::fifo) && spec.ways <= 16;
  if (ordered) return bytes + sets * sizeof(uint32_t);
  bytes += slots + 2 * sets * sizeof(uint32_t);  // dirty flags, the two most recent ways
  if (spec.policy == Policy::lru || spec.policy == Policy::fifo) bytes += slots * sizeof(uint64_t);
  return bytes;
}

void CacheLevel::clear() {
  std::fill(tags_.begin(), tags_.end(), kInvalid);
  std::fill(dirty_.begin(), dirty_.end(), 0);
  std::fill(mru_.begin(), mru_.end(), 0);
  std::fill(mru2_.begin(), mru2_.end(), 0);
  std::fill(stamp_.begin(), stamp_.end(), 0);
  std::fill(dirty_bits_.begin(), dirty_bits_.end(), 0);
  std::fill(plru_.begin(), plru_.end(), 0);
  std::fill(plru_words_.begin(), plru_words_.end(), 0);
  clock_ = 0;
  rng_ = SplitMix64(rng_seed_);  // random replacement starts its sequence again, as a new level would
}

void CacheLevel::plru_touch(uint64_t set, uint32_t way) {
  uint8_t* bits = &plru_[set * (plru_leaves_ - 1)];
  uint32_t node = 0, lo = 0, size = plru_leaves_;
  while (size > 1) {
    const uint32_t half = size / 2;
    const bool right = way >= lo + half;
    bits[node] = right ? 0 : 1;  // point away from the way just used
    node = 2 * node + (right ? 2 : 1);
    if (right) lo += half;
    size = half;
  }
}

uint32_t CacheLevel::plru_victim(uint64_t set) const {
  const uint64_t word = plru_words_.empty() ? 0 : plru_words_[set];
  const uint8_t* bits = plru_words_.empty() ? &plru_[set * (plru_leaves_ - 1)] : nullptr;
  uint32_t node = 0, lo = 0, size = plru_leaves_;
  while (size > 1) {
    const uint32_t half = size / 2;
    const bool bit = bits ? bits[node] != 0 : ((word >> node) & 1) != 0;
    // The right subtree may hold no real way when the ways are not a power of two.
    const bool right = bit && lo + half < ways_;
    node = 2 * node + (right ? 2 : 1);
    if (right) lo += half;
    size = half;
  }
  return lo;
}

uint32_t CacheLevel::victim_way(uint64_t set) {
  const uint64_t base = set * ways_;
  if (spec_.policy == Policy::lru || spec_.policy == Policy::fifo) {
    // Empty ways have stamp 0 and every filled way a later one, so the first way with the smallest stamp
    // is the lowest empty way when there is one, else the oldest. Both loops vectorise.
    const uint64_t* st = &stamp_[base];
    uint64_t oldest = st[0];
    for (uint32_t w = 1; w < ways_; ++w) oldest = st[w] < oldest ? st[w] : oldest;
    uint32_t w = 0;
    while (st[w] != oldest) ++w;
    return w;
  }
  for (uint32_t w = 0; w < ways_; ++w)
    if (tags_[base + w] == kInvalid) return w;
  if (spec_.policy == Policy::plru) return plru_victim(set);
  return uint32_t(rng_.below(ways_));
}

CacheLevel::Victim CacheLevel::fill_indexed(uint64_t set, uint64_t line, bool dirty) {
  Victim v;
  const uint32_t w = victim_way(set);
  const uint64_t i = set * ways_ + w;
  if (tags_[i] != kInvalid) v = {true, tags_[i], dirty_[i] != 0};
  tags_[i] = line;
  dirty_[i] = dirty ? 1 : 0;
  if (!stamp_.empty()) {
    stamp_[i] = ++clock_;
    if (mru_[set] != w) mru2_[set] = mru_[set], mru_[set] = w;
  } else {
    touch(set, w);
  }
  return v;
}

bool CacheLevel::remove(uint64_t line, bool* dirty) {
  const uint64_t set = set_of(line);
  const int found = find_way(set, line);
  if (found < 0) return false;
  const uint32_t w = uint32_t(found);
  const uint64_t i = set * ways_ + w;
  if (ordered_) {
    // The entries after it move up; the empty entry goes last.
    uint64_t* t = &tags_[set * ways_];
    const uint32_t bits = dirty_bits_[set];
    if (dirty) *dirty = ((bits >> w) & 1) != 0;
    for (uint32_t k = w; k + 1 < ways_; ++k) t[k] = t[k + 1];
    t[ways_ - 1] = kInvalid;
    const uint32_t before = (uint32_t{1} << w) - 1;
    dirty_bits_[set] = (bits & before) | ((bits >> 1) & ~before);
    return true;
  }
  if (dirty) *dirty = dirty_[i] != 0;
  tags_[i] = kInvalid;
  dirty_[i] = 0;
  if (!stamp_.empty()) stamp_[i] = 0;
  return true;
}

bool CacheLevel::mark_dirty(uint64_t line) {
  const uint64_t set = set_of(line);
  const int found = find_way(set, line);
  if (found < 0) return false;
  if (ordered_)
    dirty_bits_[set] |= uint32_t{1} << found;
  else
    dirty_[set * ways_ + uint32_t(found)] = 1;
  return true;
}

bool CacheLevel::clean(uint64_t line) {
  const uint64_t set = set_of(line);
  const int found = find_way(set, line);
  if (found < 0) return false;
  if (ordered_) {
    const uint32_t bit = uint32_t{1} << found;
    const bool was = (dirty_bits_[set] & bit) != 0;
    dirty_bits_[set] &= ~bit;
    return was;
  }
  uint8_t& d = dirty_[set * ways_ + uint32_t(found)];
  const bool was = d != 0;
  d = 0;
  return was;
}

std::vector<uint64_t> CacheLevel::dirty_lines() const {
  std::vector<uint64_t> lines;
  for (uint64_t set = 0; set < sets_; ++set)
    for (uint32_t w = 0; w < ways_; ++w) {
      const uint64_t tag = tags_[set * ways_ + w];
      const bool dirty = ordered_ ? ((dirty_bits_[set] >> w) & 1) != 0 : dirty_[set * ways_ + w] != 0;
      if (tag != kInvalid && dirty) lines.push_back(tag);
    }
  return lines;
}

uint64_t CacheLevel::invalidate_all() {
  const uint64_t held =
      uint64_t(std::count_if(tags_.begin(), tags_.end(), [](uint64_t t) { return t != kInvalid; }));
  const SplitMix64 rng = rng_;
  clear();
  rng_ = rng;
  return held;
}

bool CacheLevel::contains(uint64_t line) const {
  return find_way(set_of(line), line) >= 0;
}

}  // namespace raycurve::sim
