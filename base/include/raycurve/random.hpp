// Small, fast, reproducible random numbers (SplitMix64), the same on every platform and standard library,
// so that seeded experiments give the same numbers everywhere.
#pragma once

#include <cstdint>

namespace raycurve {

__extension__ typedef unsigned __int128 Uint128;

class SplitMix64 {
 public:
  explicit constexpr SplitMix64(uint64_t seed) : state_(seed) {}
  constexpr uint64_t next() {
    uint64_t z = (state_ += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  // Uniform in [0, n) for n >= 1 (multiply-shift; bias below 2^-32 for n < 2^32).
  constexpr uint64_t below(uint64_t n) { return uint64_t((static_cast<Uint128>(next()) * n) >> 64); }
  // Uniform in [0, 1).
  constexpr double uniform() { return double(next() >> 11) * 0x1.0p-53; }

 private:
  uint64_t state_;
};

}  // namespace raycurve
