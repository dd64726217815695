// Space-filling curves on a cube of side 2^order: scanline, Morton (Z-order) and Hilbert.
//
// Every curve maps (x, y, z) with coordinates below 2^order to a 64-bit index below 8^order and back;
// orders 1..21 are supported (21 * 3 = 63 bits, so no index can overflow). The functions are small and
// header-only so that layouts and the renderer inline them; each method (BMI2, portable, table) stays
// callable on its own so tests and benchmarks can hold them against each other.
//
// Hilbert is the curve of the thesis's Figure 2.5, treated as the definition: hilbert_reference is a plain
// transcription of that code, and hilbert_encode/hilbert_decode are a state-table implementation proven
// identical to it (tests/curve_test.cpp). Where the thesis's prose disagrees with its code, the code wins:
// Figure 2.4's first row says octant 000 "changes x, y", but the code (and Figure 2.1's caption) swaps
// y and z there, and the curve is a Hilbert curve (consecutive indices are face neighbours) only that way.
#pragma once

#include <array>
#include <cstdint>

#include "raycurve/loads.hpp"

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define RAYCURVE_X86 1
#endif

namespace raycurve {

struct Coord3 {
  uint32_t x = 0, y = 0, z = 0;
  constexpr bool operator==(const Coord3&) const = default;
};

inline constexpr unsigned kMaxOrder = 21;
inline constexpr uint32_t kMaxCoord = (1u << kMaxOrder) - 1;

enum class Curve { scanline, morton, hilbert };

// ---------------------------------------------------------------------------------------------------------
// Scanline: x fastest, then y, then z.

constexpr uint64_t scanline_encode(uint32_t x, uint32_t y, uint32_t z, unsigned order) {
  return uint64_t{x} | (uint64_t{y} << order) | (uint64_t{z} << (2 * order));
}

constexpr Coord3 scanline_decode(uint64_t index, unsigned order) {
  const uint64_t mask = (uint64_t{1} << order) - 1;
  return {uint32_t(index & mask), uint32_t((index >> order) & mask), uint32_t((index >> (2 * order)) & mask)};
}

// ---------------------------------------------------------------------------------------------------------
// Morton: bit i of x goes to bit 3i, of y to 3i+1, of z to 3i+2. The index does not depend on the order
// (interleaving is the same on every cube that holds the point), so the functions take none.

namespace detail {
inline constexpr uint64_t kMortonMaskX = 0x1249249249249249ULL;  // bits 0, 3, ..., 60
inline constexpr uint64_t kMortonMaskY = kMortonMaskX << 1;
inline constexpr uint64_t kMortonMaskZ = kMortonMaskX << 2;

// Spreads the low 21 bits of v so that bit i lands on bit 3i ("magic bits" method).
constexpr uint64_t dilate3(uint32_t v) {
  uint64_t x = v & kMaxCoord;
  x = (x | x << 32) & 0x001f00000000ffffULL;
  x = (x | x << 16) & 0x001f0000ff0000ffULL;
  x = (x | x << 8) & 0x100f00f00f00f00fULL;
  x = (x | x << 4) & 0x10c30c30c30c30c3ULL;
  x = (x | x << 2) & 0x1249249249249249ULL;
  return x;
}

// Inverse of dilate3: gathers bits 0, 3, 6, ... of v into the low 21 bits.
constexpr uint32_t undilate3(uint64_t v) {
  uint64_t x = v & kMortonMaskX;
  x = (x ^ (x >> 2)) & 0x10c30c30c30c30c3ULL;
  x = (x ^ (x >> 4)) & 0x100f00f00f00f00fULL;
  x = (x ^ (x >> 8)) & 0x001f0000ff0000ffULL;
  x = (x ^ (x >> 16)) & 0x001f00000000ffffULL;
  x = (x ^ (x >> 32)) & 0x00000000001fffffULL;
  return uint32_t(x);
}
}  // namespace detail

constexpr uint64_t morton_encode_portable(uint32_t x, uint32_t y, uint32_t z) {
  return detail::dilate3(x) | (detail::dilate3(y) << 1) | (detail::dilate3(z) << 2);
}

constexpr Coord3 morton_decode_portable(uint64_t index) {
  return {detail::undilate3(index), detail::undilate3(index >> 1), detail::undilate3(index >> 2)};
}

// True when the running CPU has BMI2 (pdep/pext). Decided once, at first call.
bool cpu_has_bmi2() noexcept;

#if defined(RAYCURVE_X86)
// BMI2 versions: one pdep/pext per axis. Compiled for BMI2 whatever the build flags, so the tests can run
// them wherever the CPU has the instructions; call them only when cpu_has_bmi2().
__attribute__((target("bmi2"))) inline uint64_t morton_encode_bmi2(uint32_t x, uint32_t y, uint32_t z) {
  return _pdep_u64(x, detail::kMortonMaskX) | _pdep_u64(y, detail::kMortonMaskY) |
         _pdep_u64(z, detail::kMortonMaskZ);
}
__attribute__((target("bmi2"))) inline Coord3 morton_decode_bmi2(uint64_t index) {
  return {uint32_t(_pext_u64(index, detail::kMortonMaskX)), uint32_t(_pext_u64(index, detail::kMortonMaskY)),
          uint32_t(_pext_u64(index, detail::kMortonMaskZ))};
}
#endif

namespace detail {
// Set at static initialisation from cpu_has_bmi2(); read on every dispatching call (a predictable branch).
extern const bool g_use_bmi2;
}  // namespace detail

// The dispatching encoder: BMI2 inline when the build targets it (-march with BMI2), otherwise chosen at
// run time, otherwise the portable magic-bits path.
inline uint64_t morton_encode(uint32_t x, uint32_t y, uint32_t z) {
#if defined(__BMI2__)
  return morton_encode_bmi2(x, y, z);
#elif defined(RAYCURVE_X86)
  return detail::g_use_bmi2 ? morton_encode_bmi2(x, y, z) : morton_encode_portable(x, y, z);
#else
  return morton_encode_portable(x, y, z);
#endif
}

inline Coord3 morton_decode(uint64_t index) {
#if defined(__BMI2__)
  return morton_decode_bmi2(index);
#elif defined(RAYCURVE_X86)
  return detail::g_use_bmi2 ? morton_decode_bmi2(index) : morton_decode_portable(index);
#else
  return morton_decode_portable(index);
#endif
}

namespace detail {
// One axis's dilation for hot loops: pdep when the build targets BMI2, the magic-bits path otherwise.
inline uint64_t dilate3_fast(uint32_t v) {
#if defined(__BMI2__)
  return _pdep_u64(v, kMortonMaskX);
#else
  return dilate3(v);
#endif
}
}  // namespace detail

// ---------------------------------------------------------------------------------------------------------
// Hilbert, reference: the thesis's Figure 2.5, transcribed. The only change is the coordinate type: the
// thesis uses 16-bit shorts (orders up to 16); here they are 32 bits wide so that orders up to 21 work.
// Complementing with ^(-1) and swapping whole values behave identically for every bit the loop reads.

constexpr uint64_t hilbert_reference(uint32_t x, uint32_t y, uint32_t z, unsigned order) {
  constexpr int transform[8] = {0, 1, 7, 6, 3, 2, 4, 5};
  constexpr int kBits = int(sizeof(uint32_t) * 8);
  const uint32_t all_ones = ~uint32_t{0};
  unsigned long long s = 0;
  uint32_t xi, yi, zi, temp;
  const int offset = kBits - int(order);
  for (int i = kBits - 1 - offset; i >= 0; i--) {
    xi = (x >> i) & 1;
    yi = (y >> i) & 1;
    zi = (z >> i) & 1;
    if (xi == 0 && yi == 0 && zi == 0) {  // change y and z
      temp = z;
      z = y;
      y = temp;
    } else if (xi == 0 && yi == 0 && zi == 1) {  // change x and y
      temp = x;
      x = y;
      y = temp;
    } else if (xi == 1 && yi == 0 && zi == 1) {  // change x and y
      temp = x;
      x = y;
      y = temp;
    } else if (xi == 1 && yi == 0 && zi == 0) {  // complement z and x
      x = x ^ all_ones;
      z = z ^ all_ones;
    } else if (xi == 1 && yi == 1 && zi == 0) {  // complement z and x
      x = x ^ all_ones;
      z = z ^ all_ones;
    } else if (xi == 1 && yi == 1 && zi == 1) {  // change x and y and complement them
      temp = x ^ all_ones;
      x = y ^ all_ones;
      y = temp;
    } else if (xi == 0 && yi == 1 && zi == 1) {  // change x and y and complement them
      temp = x ^ all_ones;
      x = y ^ all_ones;
      y = temp;
    } else {  // xi == 0, yi == 1, zi == 0: change z and y and complement them
      temp = z ^ all_ones;
      z = y ^ all_ones;
      y = temp;
    }
    int index = int((xi << 2) + (yi << 1) + zi);
    s = (s << 3) + unsigned(transform[index]);
  }
  return s;
}

// The plain inverse of hilbert_reference, written in the same style (one level per step, the thesis's case
// analysis spelled out, no tables): it tracks which original axis each running coordinate stands for and
// whether it is complemented. It exists to be held against the fast decoder and benchmarked.
constexpr Coord3 hilbert_reference_decode(uint64_t s, unsigned order) {
  constexpr int transform[8] = {0, 1, 7, 6, 3, 2, 4, 5};
  int axis[3] = {0, 1, 2};       // running coordinate k is original axis axis[k] ...
  unsigned flip[3] = {0, 0, 0};  // ... complemented when flip[k] is 1
  uint32_t out[3] = {0, 0, 0};
  for (int i = int(order) - 1; i >= 0; i--) {
    const int digit = int((s >> (3 * i)) & 7);
    int index = 0;
    while (transform[index] != digit) ++index;
    const unsigned xi = unsigned(index >> 2) & 1, yi = unsigned(index >> 1) & 1, zi = unsigned(index) & 1;
    const unsigned bits[3] = {xi, yi, zi};
    for (int k = 0; k < 3; ++k) out[axis[k]] |= (bits[k] ^ flip[k]) << i;
    auto swap = [&](int a, int b, unsigned complement) {
      const int ta = axis[a];
      axis[a] = axis[b];
      axis[b] = ta;
      const unsigned fa = flip[a];
      flip[a] = flip[b] ^ complement;
      flip[b] = fa ^ complement;
    };
    if (xi == 0 && yi == 0 && zi == 0)
      swap(1, 2, 0);  // change y and z
    else if ((xi == 0 && yi == 0 && zi == 1) || (xi == 1 && yi == 0 && zi == 1))
      swap(0, 1, 0);                                                                // x and y
    else if ((xi == 1 && yi == 0 && zi == 0) || (xi == 1 && yi == 1 && zi == 0)) {  // complement z and x
      flip[0] ^= 1;
      flip[2] ^= 1;
    } else if ((xi == 1 && yi == 1 && zi == 1) || (xi == 0 && yi == 1 && zi == 1))
      swap(0, 1, 1);  // x, y, compl.
    else
      swap(1, 2, 1);  // 0 1 0: change z and y and complement them
  }
  return {out[0], out[1], out[2]};
}

// ---------------------------------------------------------------------------------------------------------
// Hilbert, fast: the reference's per-level transformation is a signed permutation of the axes, and only
// 24 of them are reachable from the identity. Tabulating (state, octant) -> (digit, next state) turns each
// level into one table load; a larger table consumes three levels per load. The octant is read from the
// Morton interleave of the point (one pdep per axis), so the loop does shifts, masks and loads only, and
// visits just the `order` levels the cube needs.

namespace detail {

inline constexpr int kHilbertStates = 24;

struct HilbertState {
  std::array<uint8_t, 3> perm{0, 1, 2};  // current axis k reads original axis perm[k]
  std::array<uint8_t, 3> flip{0, 0, 0};  // ... complemented when flip[k]
  constexpr bool operator==(const HilbertState&) const = default;
};

struct HilbertTables {
  // Index (state << 3) | octant, octant in Morton bit order (x bit 0, y bit 1, z bit 2):
  // value digit | next_state << 3.
  std::array<uint8_t, kHilbertStates * 8> enc1{};
  // Index (state << 6) | two octants (upper level in bits 3..5): value digits (6 bits) | next_state << 6.
  std::array<uint16_t, kHilbertStates * 64> enc2{};
  // Inverses: index (state << 3) | digit -> octant | next << 3; (state << 6) | two digits -> octants | next
  // << 6.
  std::array<uint8_t, kHilbertStates * 8> dec1{};
  std::array<uint16_t, kHilbertStates * 64> dec2{};
  // Three levels per load (24 KiB each): index (state << 9) | three octants -> digits (9 bits) | next << 9.
  std::array<uint16_t, kHilbertStates * 512> enc3{};
  std::array<uint16_t, kHilbertStates * 512> dec3{};
  std::array<HilbertState, kHilbertStates> states{};
  int state_count = 0;
};

// One level of the reference algorithm acting on a state: what the reference does to the running
// coordinates for the octant (cx, cy, cz) it just read (in the current, transformed frame).
constexpr HilbertState hilbert_step(HilbertState s, unsigned cx, unsigned cy, unsigned cz) {
  auto swap = [&](int a, int b, bool complement) {
    HilbertState t = s;
    t.perm[a] = s.perm[b];
    t.perm[b] = s.perm[a];
    t.flip[a] = uint8_t(s.flip[b] ^ (complement ? 1 : 0));
    t.flip[b] = uint8_t(s.flip[a] ^ (complement ? 1 : 0));
    return t;
  };
  const unsigned c = (cx << 2) | (cy << 1) | cz;
  switch (c) {
    case 0b000:
      return swap(1, 2, false);
    case 0b001:
    case 0b101:
      return swap(0, 1, false);
    case 0b100:
    case 0b110: {
      HilbertState t = s;
      t.flip[0] ^= 1;
      t.flip[2] ^= 1;
      return t;
    }
    case 0b111:
    case 0b011:
      return swap(0, 1, true);
    default:
      return swap(1, 2, true);  // 0b010
  }
}

constexpr HilbertTables make_hilbert_tables() {
  constexpr int transform[8] = {0, 1, 7, 6, 3, 2, 4, 5};
  HilbertTables t;
  t.states[0] = HilbertState{};
  t.state_count = 1;
  auto id_of = [&t](const HilbertState& s) {
    for (int i = 0; i < t.state_count; ++i)
      if (t.states[size_t(i)] == s) return i;
    t.states[size_t(t.state_count)] = s;
    return t.state_count++;
  };
  // Breadth-first over reachable states; each state gets its row of the one-level tables.
  for (int si = 0; si < t.state_count; ++si) {
    const HilbertState s = t.states[size_t(si)];
    for (unsigned oct = 0; oct < 8; ++oct) {
      const unsigned orig[3] = {oct & 1, (oct >> 1) & 1, (oct >> 2) & 1};
      const unsigned cx = orig[s.perm[0]] ^ s.flip[0];
      const unsigned cy = orig[s.perm[1]] ^ s.flip[1];
      const unsigned cz = orig[s.perm[2]] ^ s.flip[2];
      const unsigned digit = unsigned(transform[(cx << 2) | (cy << 1) | cz]);
      const int next = id_of(hilbert_step(s, cx, cy, cz));
      t.enc1[size_t(si * 8 + int(oct))] = uint8_t(digit | unsigned(next) << 3);
      t.dec1[size_t(si * 8 + int(digit))] = uint8_t(oct | unsigned(next) << 3);
    }
  }
  for (int si = 0; si < t.state_count; ++si) {
    for (unsigned two = 0; two < 64; ++two) {
      const unsigned e_hi = t.enc1[size_t(si * 8) + (two >> 3)];
      const unsigned e_lo = t.enc1[size_t((e_hi >> 3) * 8) + (two & 7)];
      t.enc2[size_t(si * 64) + two] = uint16_t(((e_hi & 7) << 3) | (e_lo & 7) | ((e_lo >> 3) << 6));
      const unsigned d_hi = t.dec1[size_t(si * 8) + (two >> 3)];
      const unsigned d_lo = t.dec1[size_t((d_hi >> 3) * 8) + (two & 7)];
      t.dec2[size_t(si * 64) + two] = uint16_t(((d_hi & 7) << 3) | (d_lo & 7) | ((d_lo >> 3) << 6));
    }
  }
  for (int si = 0; si < t.state_count; ++si) {
    for (unsigned three = 0; three < 512; ++three) {
      const unsigned e_hi = t.enc1[size_t(si * 8) + (three >> 6)];
      const unsigned e_lo = t.enc2[size_t((e_hi >> 3) * 64) + (three & 63)];
      t.enc3[size_t(si * 512) + three] = uint16_t(((e_hi & 7) << 6) | (e_lo & 63) | ((e_lo >> 6) << 9));
      const unsigned d_hi = t.dec1[size_t(si * 8) + (three >> 6)];
      const unsigned d_lo = t.dec2[size_t((d_hi >> 3) * 64) + (three & 63)];
      t.dec3[size_t(si * 512) + three] = uint16_t(((d_hi & 7) << 6) | (d_lo & 63) | ((d_lo >> 6) << 9));
    }
  }
  return t;
}

inline constexpr HilbertTables kHilbert = make_hilbert_tables();
static_assert(kHilbert.state_count == kHilbertStates, "the thesis curve reaches 24 orientations");

// Runs `levels` levels of a Hilbert state machine over the 3-bit groups of `in`, starting at level
// `level_top` - 1 and going down, from `state`; returns the output groups and updates state. The encoder
// reads Morton octants and writes Hilbert digits (enc tables); the decoder the reverse (dec tables). Levels
// beyond a multiple of three go one at a time first, the rest three per load; the table loads go through
// the load policy `m` (loads.hpp).
template <bool kEncode, class M = PlainLoads>
inline uint64_t hilbert_run(uint64_t in, unsigned level_top, unsigned levels, unsigned& state,
                            const M& m = {}) {
  const auto& one = kEncode ? kHilbert.enc1 : kHilbert.dec1;
  const auto& three = kEncode ? kHilbert.enc3 : kHilbert.dec3;
  uint64_t out = 0;
  unsigned level = level_top;
  const unsigned stop = level_top - levels;
  for (unsigned single = levels % 3; single > 0; --single) {
    --level;
    const unsigned e = m.lookup(&one[(state << 3) | unsigned((in >> (3 * level)) & 7)]);
    out = (out << 3) | (e & 7);
    state = e >> 3;
  }
  while (level > stop) {
    level -= 3;
    const unsigned e = m.lookup(&three[(state << 9) | unsigned((in >> (3 * level)) & 511)]);
    out = (out << 9) | (e & 511);
    state = e >> 9;
  }
  return out;
}

template <class M = PlainLoads>
inline uint64_t hilbert_run_levels(uint64_t morton, unsigned level_top, unsigned levels, unsigned& state,
                                   const M& m = {}) {
  return hilbert_run<true>(morton, level_top, levels, state, m);
}

}  // namespace detail

namespace detail {
// A whole-cube run, three levels per load for any order. An order that is not a multiple of three is
// padded on top with zero octants: each of them emits digit 0 and swaps y and z, so starting one swap
// early (from state kHilbertSwapYZ when the padding is odd) leaves the real levels in the first
// orientation, exactly as an unpadded run. The steps are unrolled (constant shifts, no loop branches) and
// entered by one jump on the order.
inline constexpr unsigned kHilbertSwapYZ = kHilbert.enc1[0] >> 3;

template <bool kEncode, class M = PlainLoads>
[[gnu::always_inline]] inline uint64_t hilbert_run_cube(uint64_t in, unsigned order, const M& m = {}) {
  const auto& three = kEncode ? kHilbert.enc3 : kHilbert.dec3;
  const unsigned triples = (order + 2) / 3;
  unsigned state = ((3 * triples - order) & 1) ? kHilbertSwapYZ : 0;
  uint64_t out = 0;
  unsigned e;
#define RAYCURVE_HILBERT_STEP(t)                                          \
  e = m.lookup(&three[(state << 9) | unsigned((in >> (9 * (t))) & 511)]); \
  out = (out << 9) | (e & 511);                                           \
  state = e >> 9;
  // One jump into a straight run of steps: constant shifts, no loop.
  switch (triples) {
    default:
    case 7:
      RAYCURVE_HILBERT_STEP(6) [[fallthrough]];
    case 6:
      RAYCURVE_HILBERT_STEP(5) [[fallthrough]];
    case 5:
      RAYCURVE_HILBERT_STEP(4) [[fallthrough]];
    case 4:
      RAYCURVE_HILBERT_STEP(3) [[fallthrough]];
    case 3:
      RAYCURVE_HILBERT_STEP(2) [[fallthrough]];
    case 2:
      RAYCURVE_HILBERT_STEP(1) [[fallthrough]];
    case 1:
      RAYCURVE_HILBERT_STEP(0) [[fallthrough]];
    case 0:
      break;
  }
#undef RAYCURVE_HILBERT_STEP
  return out;
}
}  // namespace detail

// Hilbert index of (x, y, z) on the 2^order cube; coordinates must be below 2^order.
template <class M = PlainLoads>
inline uint64_t hilbert_encode(uint32_t x, uint32_t y, uint32_t z, unsigned order, const M& m = {}) {
  return detail::hilbert_run_cube<true>(morton_encode(x, y, z), order, m);
}

inline Coord3 hilbert_decode(uint64_t index, unsigned order) {
  return morton_decode(detail::hilbert_run_cube<false>(index, order));
}

// ---------------------------------------------------------------------------------------------------------
// Uniform entry points, for callers that pick the curve at run time (the CLI, the coherence study).

inline uint64_t encode(Curve c, Coord3 p, unsigned order) {
  switch (c) {
    case Curve::scanline:
      return scanline_encode(p.x, p.y, p.z, order);
    case Curve::morton:
      return morton_encode(p.x, p.y, p.z);
    case Curve::hilbert:
      return hilbert_encode(p.x, p.y, p.z, order);
  }
  return 0;
}

inline Coord3 decode(Curve c, uint64_t index, unsigned order) {
  switch (c) {
    case Curve::scanline:
      return scanline_decode(index, order);
    case Curve::morton:
      return morton_decode(index);
    case Curve::hilbert:
      return hilbert_decode(index, order);
  }
  return {};
}

const char* curve_name(Curve c) noexcept;

}  // namespace raycurve
