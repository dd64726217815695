#include "raycurve/layout.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <string>

#include "raycurve/error.hpp"
#include "raycurve/traced_loads.hpp"

namespace raycurve {

void validate_dims(const Dims& d) {
  const uint32_t axes[3] = {d.x, d.y, d.z};
  const char* names[3] = {"x", "y", "z"};
  for (int a = 0; a < 3; ++a) {
    if (axes[a] == 0)
      throw InputError("dims " + std::to_string(d.x) + "x" + std::to_string(d.y) + "x" + std::to_string(d.z) +
                       ": the " + names[a] + " axis is zero");
    if (axes[a] > (1u << kMaxOrder))
      throw InputError("dims " + std::to_string(d.x) + "x" + std::to_string(d.y) + "x" + std::to_string(d.z) +
                       ": the " + names[a] + " axis exceeds 2^21 = 2097152");
  }
}

const char* layout_name(LayoutKind k) noexcept {
  switch (k) {
    case LayoutKind::scanline:
      return "scanline";
    case LayoutKind::morton:
      return "morton";
    case LayoutKind::hilbert:
      return "hilbert";
    case LayoutKind::bricked:
      return "bricked";
  }
  return "?";
}

std::optional<LayoutKind> parse_layout_kind(std::string_view name) noexcept {
  for (LayoutKind k : kAllLayouts)
    if (name == layout_name(k)) return k;
  return std::nullopt;
}

// ---------------------------------------------------------------------------------------------------------

ScanlineLayout::ScanlineLayout(Dims d) : dims_(d) {
  validate_dims(d);
  stride_y_ = d.x;
  stride_z_ = uint64_t{d.x} * d.y;
}

Coord3 ScanlineLayout::coord(uint64_t offset) const {
  return {uint32_t(offset % dims_.x), uint32_t(offset / dims_.x % dims_.y), uint32_t(offset / stride_z_)};
}

// ---------------------------------------------------------------------------------------------------------

BrickedLayout::BrickedLayout(Dims d, uint32_t brick) : dims_(d), brick_(brick) {
  validate_dims(d);
  if (brick == 0 || !std::has_single_bit(brick) || brick > (1u << kMaxOrder))
    throw InputError("brick size " + std::to_string(brick) + ": expected a power of two from 1 to 2097152");
  plane_ = uint64_t{d.x} * d.y;
}

Coord3 BrickedLayout::coord(uint64_t offset) const {
  // Walk the same nesting as combine(): layer, row, brick, then scanline inside the brick.
  const uint64_t b = brick_;
  const uint64_t nz = (dims_.z + b - 1) / b, ny = (dims_.y + b - 1) / b, nx = (dims_.x + b - 1) / b;
  const uint64_t bz = std::min(offset / (b * plane_), nz - 1);
  offset -= bz * b * plane_;
  const uint64_t hz = std::min<uint64_t>(b, dims_.z - bz * b);
  const uint64_t by = std::min(offset / (b * dims_.x * hz), ny - 1);
  offset -= by * b * dims_.x * hz;
  const uint64_t hy = std::min<uint64_t>(b, dims_.y - by * b);
  const uint64_t bx = std::min(offset / (b * hy * hz), nx - 1);
  offset -= bx * b * hy * hz;
  const uint64_t wx = std::min<uint64_t>(b, dims_.x - bx * b);
  return {uint32_t(bx * b + offset % wx), uint32_t(by * b + offset / wx % hy),
          uint32_t(bz * b + offset / (wx * hy))};
}

// ---------------------------------------------------------------------------------------------------------

namespace {

// Voxels of the volume inside the cube of side `side` at origin (ox, oy, oz).
uint64_t clipped_count(const Dims& d, uint64_t ox, uint64_t oy, uint64_t oz, uint64_t side) {
  auto clip = [side](uint64_t dim, uint64_t o) { return o >= dim ? 0 : std::min(side, dim - o); };
  return clip(d.x, ox) * clip(d.y, oy) * clip(d.z, oz);
}

// The curve's order of children: octant (Morton bit order) of child number `digit` of a node in `state`,
// and the state of the child at `octant`.
template <Curve C, class M>
unsigned child_octant(unsigned state, unsigned digit, const M& m) {
  if constexpr (C == Curve::morton)
    return (void)state, (void)m, digit;
  else
    return m.lookup(&detail::kHilbert.dec1[(state << 3) | digit]) & 7;
}
template <Curve C, class M>
unsigned child_digit(unsigned state, unsigned octant, unsigned& next, const M& m) {
  if constexpr (C == Curve::morton) {
    (void)m;
    next = state;
    return octant;
  } else {
    const unsigned e = m.lookup(&detail::kHilbert.enc1[(state << 3) | octant]);
    next = e >> 3;
    return e & 7;
  }
}

// kBelowMasks[k][t]: the local curve indices (0..511, first orientation for Hilbert) of an aligned 8^3 block
// whose coordinate on axis k is below t, as 8 words.
template <Curve C>
constexpr std::array<std::array<std::array<uint64_t, 8>, 9>, 3> make_below_masks() {
  std::array<std::array<std::array<uint64_t, 8>, 9>, 3> m{};
  for (unsigned local = 0; local < 512; ++local) {
    const unsigned morton = C == Curve::morton ? local : detail::kHilbert.dec3[local] & 511;
    const unsigned coord[3] = {detail::undilate3(morton), detail::undilate3(morton >> 1),
                               detail::undilate3(morton >> 2)};
    for (int k = 0; k < 3; ++k)
      for (unsigned t = coord[k] + 1; t <= 8; ++t) m[size_t(k)][t][local >> 6] |= uint64_t{1} << (local & 63);
  }
  return m;
}

template <Curve C>
constexpr auto kBelowMasks = make_below_masks<C>();

// Table budget: 1% of the voxel data at one byte per voxel (9 bytes per entry with the state byte),
// never below one entry, never above 2^21 entries.
unsigned choose_block_levels(const Dims& d, unsigned order) {
  const uint64_t budget = std::max<uint64_t>(d.voxels() / 100, 9);
  // Sub-cubes of at least 8^3, which the footprint and slow paths assume (the budget implies it anyway).
  for (unsigned k = std::min(3u, order); k < order; ++k) {
    const uint64_t entries = uint64_t{1} << (3 * (order - k));
    if (entries <= (uint64_t{1} << 21) && entries * 9 <= budget) return k;
  }
  return order;
}

}  // namespace

template <Curve C>
CurveLayout<C>::CurveLayout(Dims d) : dims_(d) {
  validate_dims(d);
  order_ = enclosing_order(d);
  k_ = choose_block_levels(d, order_);
  low_mask_ = (uint64_t{1} << (3 * k_)) - 1;
  const unsigned top = order_ - k_;
  const uint64_t blocks = uint64_t{1} << (3 * top);
  const uint64_t side = uint64_t{1} << k_;
  table_.resize(blocks);
  if constexpr (C == Curve::hilbert) state_.resize(blocks);
  uint64_t base = 0;
  for (uint64_t b = 0; b < blocks; ++b) {
    const Coord3 bc = C == Curve::morton ? morton_decode(b) : hilbert_decode(b, top);
    const uint64_t n =
        clipped_count(d, uint64_t{bc.x} << k_, uint64_t{bc.y} << k_, uint64_t{bc.z} << k_, side);
    table_[b] = base | (n != 0 && n != side * side * side ? kPartial : 0);
    if constexpr (C == Curve::hilbert) {
      unsigned state = 0;
      detail::hilbert_run_levels(morton_encode(bc.x, bc.y, bc.z), top, top, state);
      state_[b] = uint8_t(state);
    }
    base += n;
  }
}

template <Curve C>
template <class M>
uint64_t CurveLayout<C>::block_base(uint64_t prefix, uint32_t bx, uint32_t by, uint32_t bz, uint64_t base,
                                    unsigned& state, const M& m) const {
  state = C == Curve::hilbert ? m.lookup(&state_[prefix >> (3 * k_)]) : 0;
  uint64_t ox = bx >> k_ << k_, oy = by >> k_ << k_, oz = bz >> k_ << k_;
  uint64_t count = base;
  for (unsigned level = k_; level > 3; --level) {
    const unsigned l = level - 1;  // children have side 2^l
    const uint64_t half = uint64_t{1} << l;
    const unsigned octant = ((bx >> l) & 1) | ((by >> l) & 1) << 1 | ((bz >> l) & 1) << 2;
    unsigned next = 0;
    const unsigned digit = child_digit<C>(state, octant, next, m);
    for (unsigned dgt = 0; dgt < digit; ++dgt) {
      const unsigned o = child_octant<C>(state, dgt, m);
      count +=
          clipped_count(dims_, ox + (o & 1) * half, oy + ((o >> 1) & 1) * half, oz + (o >> 2) * half, half);
    }
    ox += (octant & 1) * half;
    oy += ((octant >> 1) & 1) * half;
    oz += (octant >> 2) * half;
    state = next;
    if (ox + half <= dims_.x && oy + half <= dims_.y && oz + half <= dims_.z) {
      // Wholly inside: the rest is the block's index inside this child. Finish the orientation descent.
      if constexpr (C == Curve::hilbert) {
        const unsigned rest = l - 3;
        detail::hilbert_run_levels(morton_encode(bx >> 3, by >> 3, bz >> 3), rest, rest, state, m);
      }
      return count + (prefix & ((uint64_t{1} << (3 * l)) - 1));
    }
  }
  return count;
}

template <Curve C>
template <class M>
typename CurveLayout<C>::CutBlock CurveLayout<C>::cut_block(unsigned state, uint32_t ox, uint32_t oy,
                                                            uint32_t oz, const M& m) const {
  const uint32_t clip[3] = {std::min<uint32_t>(8, dims_.x - ox), std::min<uint32_t>(8, dims_.y - oy),
                            std::min<uint32_t>(8, dims_.z - oz)};
  CutBlock b;
  // In the block's own frame the volume is the box [0,cx) x [0,cy) x [0,cz). In the canonical frame of
  // the curve's first orientation (where the masks are tabulated) an axis that the orientation complements
  // reads u = 7 - p, so p < c becomes u >= 8 - c.
  const auto& lt = kBelowMasks<C>;
  const detail::HilbertState hs =
      C == Curve::hilbert ? m.lookup(&detail::kHilbert.states[state]) : detail::HilbertState{};
  for (int w = 0; w < 8; ++w) {
    uint64_t mask = ~uint64_t{0};
    for (int k = 0; k < 3; ++k) {
      const uint32_t c = clip[hs.perm[size_t(k)]];
      mask &= hs.flip[size_t(k)] ? ~m.lookup(&lt[k][8 - c][w]) : m.lookup(&lt[k][c][w]);
    }
    b.mask[w] = mask;
  }
  uint32_t running = 0;
  for (int w = 0; w < 8; ++w) {
    b.below[w] = running;
    running += uint32_t(std::popcount(b.mask[w]));
  }
  return b;
}

template <Curve C>
template <class M>
uint64_t CurveLayout<C>::rank_partial(uint64_t index, uint32_t x, uint32_t y, uint32_t z, uint64_t base,
                                      const M& m) const {
  if (order_ < 3) {
    // Tiny volumes (at most 4 voxels per axis): count the earlier voxels of the cube directly (this
    // decoding's table loads are not traced: such a volume lies in a few lines).
    uint64_t before = 0;
    for (uint64_t i = 0; i < index; ++i) {
      const Coord3 p = decode(C, i, order_);
      if (p.x < dims_.x && p.y < dims_.y && p.z < dims_.z) ++before;
    }
    return before;
  }
  unsigned state = 0;
  const uint32_t bx = x & ~7u, by = y & ~7u, bz = z & ~7u;
  const uint64_t b = block_base(index & ~uint64_t{511}, bx, by, bz, base, state, m);
  if (bx + 8 <= dims_.x && by + 8 <= dims_.y && bz + 8 <= dims_.z) return b + (index & 511);
  return b + cut_block(state, bx, by, bz, m).rank(index & 511);
}

template class CurveLayout<Curve::morton>;
template class CurveLayout<Curve::hilbert>;

// The slow paths, for both load policies.
#define RAYCURVE_CURVE_SLOW_PATHS(C, M)                                                                      \
  template uint64_t CurveLayout<C>::block_base(uint64_t, uint32_t, uint32_t, uint32_t, uint64_t, unsigned&,  \
                                               const M&) const;                                              \
  template CurveLayout<C>::CutBlock CurveLayout<C>::cut_block(unsigned, uint32_t, uint32_t, uint32_t,        \
                                                              const M&) const;                               \
  template uint64_t CurveLayout<C>::rank_partial(uint64_t, uint32_t, uint32_t, uint32_t, uint64_t, const M&) \
      const;
RAYCURVE_CURVE_SLOW_PATHS(Curve::morton, PlainLoads)
RAYCURVE_CURVE_SLOW_PATHS(Curve::hilbert, PlainLoads)
RAYCURVE_CURVE_SLOW_PATHS(Curve::morton, TracedLoads)
RAYCURVE_CURVE_SLOW_PATHS(Curve::hilbert, TracedLoads)
#undef RAYCURVE_CURVE_SLOW_PATHS

// ---------------------------------------------------------------------------------------------------------

Layout Layout::make(LayoutKind kind, Dims dims, uint32_t brick) {
  switch (kind) {
    case LayoutKind::scanline:
      return Layout(Variant(std::in_place_type<ScanlineLayout>, dims));
    case LayoutKind::morton:
      return Layout(Variant(std::in_place_type<MortonLayout>, dims));
    case LayoutKind::hilbert:
      return Layout(Variant(std::in_place_type<HilbertLayout>, dims));
    case LayoutKind::bricked:
      return Layout(Variant(std::in_place_type<BrickedLayout>, dims, brick));
  }
  throw InputError("unknown layout");
}

LayoutKind Layout::kind() const {
  return visit([](const auto& l) { return std::decay_t<decltype(l)>::kKind; });
}
const Dims& Layout::dims() const {
  return visit([](const auto& l) -> const Dims& { return l.dims(); });
}
size_t Layout::index_bytes() const {
  return visit([](const auto& l) { return l.index_bytes(); });
}
uint64_t Layout::offset(uint32_t x, uint32_t y, uint32_t z) const {
  return visit([=](const auto& l) { return l.offset(x, y, z); });
}

}  // namespace raycurve
