// Register helpers shared by the batch paths of the hierarchy (sampled reads picked) and the sweep (new
// lines gathered), internal to the simulator's sources:
//   - the lines of four (AVX2) or eight (AVX-512) reads of one size, and whether each read stays in its
//     line;
//   - where AVX2 has no compressing store (AVX-512's), the chosen lanes of a four-lane register of 64-bit
//     values packed first, in order, by a permute of its eight 32-bit lanes from a table of the 16 masks;
//   - which of four lines are new against their predecessors (the sweep's repeats dropped).
#pragma once

#if defined(__AVX2__)
#include <immintrin.h>

#include <array>
#include <cstdint>

namespace raycurve::sim::detail {

// The lines of four reads at `v` (line = address >> `by`), each `minus` + 1 bytes long (`minus` in every
// lane), into *lines; true when every read stays in its line. A read that spans two lines, or wraps at the
// top of the address space, ends in another line.
inline bool lines4(__m256i v, __m256i minus, __m128i by, __m256i* lines) {
  *lines = _mm256_srl_epi64(v, by);
  const __m256i last = _mm256_srl_epi64(_mm256_add_epi64(v, minus), by);
  return _mm256_movemask_pd(_mm256_castsi256_pd(_mm256_cmpeq_epi64(*lines, last))) == 0xf;
}

// The AVX-512 kernels' attribute: compiled for AVX-512F whatever the build targets, and run only where
// detail::use_avx512().
#define RAYCURVE_SIM_AVX512 __attribute__((target("avx512f")))

// lines4() for eight reads (`by` the shift in every lane).
RAYCURVE_SIM_AVX512 inline bool lines8(__m512i v, __m512i minus, __m512i by, __m512i* lines) {
  *lines = _mm512_maskz_srlv_epi64(0xff, v, by);
  return _mm512_cmpneq_epu64_mask(*lines, _mm512_maskz_srlv_epi64(0xff, _mm512_add_epi64(v, minus), by)) == 0;
}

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

// Which of four lines differ from their predecessors (bit j for lane j): lane j - 1's line, or for lane 0
// the line in lane 0 of `before_first`.
inline unsigned new_lines4(__m256i lines, __m256i before_first) {
  // Lanes 0, 0, 1, 2, the first of them replaced.
  const __m256i before = _mm256_blend_epi32(_mm256_permute4x64_epi64(lines, 0x90), before_first, 0x03);
  return ~unsigned(_mm256_movemask_pd(_mm256_castsi256_pd(_mm256_cmpeq_epi64(lines, before)))) & 0xf;
}

}  // namespace raycurve::sim::detail
#endif
