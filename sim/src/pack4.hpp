// Packing the chosen lanes of a four-lane register of 64-bit values first, in order, where AVX2 has no
// compressing store (AVX-512's): a permute of its eight 32-bit lanes by the entry of this table for the
// four lanes' mask. Internal to the simulator's sources.
#pragma once

#if defined(__AVX2__)
#include <immintrin.h>

#include <array>
#include <cstdint>

namespace raycurve::sim::detail {

struct Pack4 {
  alignas(32) uint32_t lanes[8];
};

inline constexpr std::array<Pack4, 16> kPack4 = [] {
  std::array<Pack4, 16> t{};
  for (unsigned m = 0; m < 16; ++m) {
    unsigned k = 0;
    for (unsigned j = 0; j < 4; ++j)
      if (m >> j & 1) {
        t[m].lanes[2 * k] = 2 * j;
        t[m].lanes[2 * k + 1] = 2 * j + 1;
        ++k;
      }
  }
  return t;
}();

// The lanes of `v` whose bit is set in `mask` (0..15), first and in order; the other lanes undefined.
inline __m256i pack4(__m256i v, unsigned mask) {
  return _mm256_permutevar8x32_epi32(v,
                                     _mm256_load_si256(reinterpret_cast<const __m256i*>(kPack4[mask].lanes)));
}

}  // namespace raycurve::sim::detail
#endif
