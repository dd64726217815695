// The distinct lines that accesses touch within one address range: the misses of a cache that holds the
// whole range, which are all compulsory whatever its policy or associativity, so that one count serves
// every policy beside it (raycurve run counts the levels that hold a volume this way).
//
// A byte per line of the range, set by a plain store and summed when asked: no load and no branch on
// whether the line was seen before. (A bit per line, tested and counted at each new line, took 7.3% of
// the samples of `raycurve run --scene engine --layout scanline,hilbert`, against 3.9% for this.) The
// state is 1/LINE of the range's bytes. Bytes outside the range are not counted, or, where asked for, counted
// in a hash set (for the few lines of the lookup tables that a program reads beside its data); an access
// running past the top of the address space stops there.
#pragma once

#include <algorithm>
#include <bit>
#include <cstdint>
#include <unordered_set>
#include <vector>

#include "raycurve/sim/hierarchy.hpp"

namespace raycurve::sim {

class DistinctLines final : public AccessSink {
 public:
  // The range [base, base + bytes) (one byte where bytes is 0), in lines of `line` bytes (a power of two,
  // 1 included).
  DistinctLines(uint64_t base, uint64_t bytes, uint32_t line, bool count_outside = false)
      : shift_(unsigned(std::countr_zero(line))),
        first_(base >> shift_),
        seen_((top(base, std::max<uint64_t>(bytes, 1)) >> shift_) - first_ + 1, 0),
        count_outside_(count_outside) {}

  void access(uint64_t address, uint32_t size, bool) override { mark(address, size); }
  void reads(const uint64_t* addresses, size_t n, uint32_t size) override {
    touch(addresses, n, [size](size_t) { return size; });
  }
  void sized_reads(const uint64_t* addresses, const uint8_t* sizes, size_t n) override {
    touch(addresses, n, [sizes](size_t i) { return uint32_t{sizes[i]}; });
  }
  // Lines touched so far: of the range, and outside it where they are counted.
  uint64_t distinct() const {
    return uint64_t(std::count(seen_.begin(), seen_.end(), uint8_t{1})) + outside_.size();
  }
  uint32_t line() const { return uint32_t{1} << shift_; }

 private:
  // The last byte of [address, address + size), held to the top of the address space.
  static uint64_t top(uint64_t address, uint64_t size) {
    return address + (size - 1) < address ? ~uint64_t{0} : address + (size - 1);
  }
  // Reads of size_of(i) bytes at addresses[i]: a read of one line in the range is one store, anything else
  // goes to mark(). The state is read into locals first: a byte store may alias any member.
  template <class SizeOf>
  void touch(const uint64_t* addresses, size_t n, SizeOf size_of) {
    uint8_t* const seen = seen_.data();
    const uint64_t lines = seen_.size(), first = first_;
    const unsigned shift = shift_;
    for (size_t i = 0; i < n; ++i) {
      const uint64_t a = addresses[i], l = a >> shift;
      const uint32_t size = size_of(i);
      // One line, in the range (l - first wraps past `lines` for a line before it).
      if (size != 0 && ((a + (size - 1)) >> shift) == l && l - first < lines && a + (size - 1) >= a)
          [[likely]]
        seen[l - first] = 1;
      else
        mark(a, size);
    }
  }
  // The access's lines within the range only. The loop stops at the last one rather than past it: with
  // 1-byte lines the last line of the address space is 2^64 - 1, where a bound past it would wrap.
  void mark(uint64_t address, uint32_t size) {
    if (size == 0) return;
    const uint64_t last = top(address, size) >> shift_;
    if (count_outside_)
      for (uint64_t l = address >> shift_;; ++l) {
        if (l < first_ || l - first_ >= seen_.size()) outside_.insert(l);
        if (l == last) break;
      }
    const uint64_t lo = std::max(address >> shift_, first_);
    const uint64_t hi = std::min(last, first_ + (seen_.size() - 1));
    if (lo > hi) return;
    for (uint64_t l = lo;; ++l) {
      seen_[l - first_] = 1;
      if (l == hi) break;
    }
  }

  unsigned shift_;
  uint64_t first_;             // the range's first line
  std::vector<uint8_t> seen_;  // per line of the range: 1 once touched
  bool count_outside_;
  std::unordered_set<uint64_t> outside_;  // lines outside the range, where counted
};

}  // namespace raycurve::sim
