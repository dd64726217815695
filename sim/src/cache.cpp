#include "raycurve/sim/cache.hpp"

#include <bit>

namespace raycurve::sim {

namespace {
__extension__ typedef unsigned __int128 Uint128;
}  // namespace

CacheLevel::CacheLevel(const LevelSpec& spec, uint64_t seed)
    : spec_(spec),
      sets_(spec.sets()),
      ways_(spec.ways),
      line_shift_(unsigned(std::countr_zero(spec.line))),
      sets_pow2_(std::has_single_bit(spec.sets())),
      set_mask_(spec.sets() - 1),
      rng_(seed ^ 0x9e3779b97f4a7c15ULL) {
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
  tags_.assign(sets_ * ways_ + 16, kInvalid);
  dirty_.assign(sets_ * ways_, 0);
  mru_.assign(sets_, 0);
  mru2_.assign(sets_, 0);
  if (spec_.policy == Policy::lru || spec_.policy == Policy::fifo) {
    if (ways_ <= 16) {
      uint64_t identity = 0;
      for (uint32_t w = 0; w < ways_; ++w) identity |= uint64_t{w} << (4 * w);
      order_.assign(sets_, identity);
      valid_.assign(sets_, 0);
    } else {
      stamp_.assign(sets_ * ways_, 0);
    }
  }
}

void CacheLevel::clear() {
  std::fill(tags_.begin(), tags_.end(), kInvalid);
  std::fill(dirty_.begin(), dirty_.end(), 0);
  std::fill(mru_.begin(), mru_.end(), 0);
  std::fill(mru2_.begin(), mru2_.end(), 0);
  std::fill(stamp_.begin(), stamp_.end(), 0);
  std::fill(valid_.begin(), valid_.end(), 0);
  std::fill(plru_.begin(), plru_.end(), 0);
  std::fill(plru_words_.begin(), plru_words_.end(), 0);
  clock_ = 0;
}

uint64_t CacheLevel::next_random() {
  uint64_t z = (rng_ += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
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
  if (!order_.empty()) {
    // The lowest empty way while there is one, else the last digit of the order: the least recent (lru)
    // or the oldest fill (fifo).
    if (valid_[set] < ways_) {
      uint32_t w = 0;
      while (tags_[base + w] != kInvalid) ++w;
      return w;
    }
    return uint32_t(order_[set] >> (4 * (ways_ - 1))) & 15;
  }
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
  switch (spec_.policy) {
    case Policy::lru:
    case Policy::fifo:
      return 0;  // handled above
    case Policy::plru:
      return plru_victim(set);
    case Policy::random:
      return uint32_t((static_cast<Uint128>(next_random()) * ways_) >> 64);
  }
  return 0;
}

CacheLevel::Victim CacheLevel::fill(uint64_t line, bool dirty) {
  const uint64_t set = set_of(line);
  const uint32_t w = victim_way(set);
  const uint64_t i = set * ways_ + w;
  Victim v;
  if (tags_[i] != kInvalid) v = {true, tags_[i], dirty_[i] != 0};
  tags_[i] = line;
  dirty_[i] = dirty ? 1 : 0;
  switch (spec_.policy) {
    case Policy::lru:
    case Policy::fifo:
      if (!order_.empty()) {
        order_[set] = move_to_front(order_[set], w);
        valid_[set] += v.valid ? 0 : 1;
      } else {
        stamp_[i] = ++clock_;
      }
      if (mru_[set] != w) mru2_[set] = mru_[set], mru_[set] = w;
      break;
    case Policy::plru:
    case Policy::random:
      touch(set, w);
      break;
  }
  return v;
}

bool CacheLevel::remove(uint64_t line, bool* dirty) {
  const uint64_t set = set_of(line);
  for (uint32_t w = 0; w < ways_; ++w) {
    const uint64_t i = set * ways_ + w;
    if (tags_[i] == line) {
      if (dirty) *dirty = dirty_[i] != 0;
      tags_[i] = kInvalid;
      dirty_[i] = 0;
      if (!stamp_.empty()) stamp_[i] = 0;
      if (!valid_.empty()) --valid_[set];
      return true;
    }
  }
  return false;
}

bool CacheLevel::mark_dirty(uint64_t line) {
  const uint64_t set = set_of(line);
  for (uint32_t w = 0; w < ways_; ++w)
    if (tags_[set * ways_ + w] == line) {
      dirty_[set * ways_ + w] = 1;
      return true;
    }
  return false;
}

bool CacheLevel::contains(uint64_t line) const {
  const uint64_t set = set_of(line);
  for (uint32_t w = 0; w < ways_; ++w)
    if (tags_[set * ways_ + w] == line) return true;
  return false;
}

}  // namespace raycurve::sim
