// Layouts: where voxel (x, y, z) of a volume with any dims lives in storage.
//
// Every layout stores exactly X*Y*Z voxels, densely, with offsets 0 .. X*Y*Z-1; none pads to a cube.
//   scanline  x fastest, then y, then z.
//   morton    the order of the smallest enclosing 2^n cube's Z-curve, cells outside the volume removed.
//   hilbert   the same with the thesis's Hilbert curve.
//   bricked   bricks of B^3 voxels (B a power of two, default 8) in scanline order, voxels in scanline order
//             inside a brick; bricks on the far faces are partial and store only their voxels.
//
// Compact curve storage: both curves map every aligned 2^K sub-cube to one contiguous index range, so the
// offset of a voxel is (voxels of the volume in the sub-cubes before its own) + (its index inside the
// sub-cube) whenever its sub-cube lies wholly inside the volume. A table holds the first term per sub-cube,
// with K chosen so the table stays within 1% of the voxel data even at one byte per voxel. Sub-cubes cut by
// the volume's far faces take an exact slow path that counts the clipped children level by level.
//
// Footprints: filters ask for the offsets of all N^3 combinations of N taps per axis at once. Each layout
// answers without N^3 full encodes: scanline and bricked from per-axis parts, morton by OR-ing dilated
// per-axis coordinates, hilbert by running the shared high levels once and only the few levels where the
// taps differ per voxel; when all taps share one full sub-cube, one table load serves all of them.
//
// Loads: offset() and footprint() read their tables (a curve layout's sub-cube bases, the Hilbert state
// tables, the constant tables of the footprint code) through a load policy (loads.hpp), so that a traced
// render records them beside the voxels; PlainLoads, the default, is a plain load.
#pragma once

#include <bit>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string_view>
#include <variant>
#include <vector>

#include "raycurve/curve.hpp"
#include "raycurve/loads.hpp"

namespace raycurve {

struct Dims {
  uint32_t x = 0, y = 0, z = 0;
  constexpr uint64_t voxels() const { return uint64_t{x} * y * z; }
  constexpr uint32_t max_axis() const { return x > y ? (x > z ? x : z) : (y > z ? y : z); }
  constexpr bool operator==(const Dims&) const = default;
};

// Refuses dims that are zero or above 2^21 on an axis (InputError naming the axis). With every axis at most
// 2^21 the voxel count is at most 2^63, so it cannot overflow 64 bits.
void validate_dims(const Dims& d);

// Smallest n with 2^n >= every axis (0 for a single voxel).
constexpr unsigned enclosing_order(const Dims& d) {
  return unsigned(std::bit_width(d.max_axis() - 1u));
}

enum class LayoutKind { scanline, morton, hilbert, bricked };
inline constexpr LayoutKind kAllLayouts[] = {LayoutKind::scanline, LayoutKind::morton, LayoutKind::hilbert,
                                             LayoutKind::bricked};
const char* layout_name(LayoutKind k) noexcept;
std::optional<LayoutKind> parse_layout_kind(std::string_view name) noexcept;

// The taps of an N-wide separable filter on each axis, in nondecreasing order and spanning fewer than 8
// voxels (consecutive taps clamped at the volume's border are both). A footprint holds the offsets of all N^3
// combinations, x fastest: out[i + N*j + N*N*k] = offset(x[i], y[j], z[k]).
template <int N>
struct Taps {
  uint32_t x[N], y[N], z[N];
};

// ---------------------------------------------------------------------------------------------------------

class ScanlineLayout {
 public:
  static constexpr LayoutKind kKind = LayoutKind::scanline;
  explicit ScanlineLayout(Dims d);

  const Dims& dims() const { return dims_; }
  size_t index_bytes() const { return 0; }

  // Arithmetic only: no lookups, whatever the load policy.
  template <class M = PlainLoads>
  uint64_t offset(uint32_t x, uint32_t y, uint32_t z, const M& = {}) const {
    return x + stride_y_ * y + stride_z_ * z;
  }
  Coord3 coord(uint64_t offset) const;

  template <int N, class M = PlainLoads>
  void footprint(const Taps<N>& t, uint64_t* out, const M& = {}) const {
    uint64_t oy[N], oz[N];
    for (int i = 0; i < N; ++i) {
      oy[i] = stride_y_ * t.y[i];
      oz[i] = stride_z_ * t.z[i];
    }
    for (int k = 0; k < N; ++k)
      for (int j = 0; j < N; ++j)
        for (int i = 0; i < N; ++i) *out++ = t.x[i] + oy[j] + oz[k];
  }

 private:
  Dims dims_;
  uint64_t stride_y_, stride_z_;
};

// ---------------------------------------------------------------------------------------------------------

class BrickedLayout {
 public:
  static constexpr LayoutKind kKind = LayoutKind::bricked;
  static constexpr uint32_t kDefaultBrick = 8;
  // brick: a power of two from 1 to 2^21 (InputError otherwise).
  BrickedLayout(Dims d, uint32_t brick = kDefaultBrick);

  const Dims& dims() const { return dims_; }
  uint32_t brick() const { return brick_; }
  size_t index_bytes() const { return 0; }

  // Arithmetic only: no lookups, whatever the load policy.
  template <class M = PlainLoads>
  uint64_t offset(uint32_t x, uint32_t y, uint32_t z, const M& = {}) const {
    const Axis ax = axis_x(x), ay = axis_y(y), az = axis_z(z);
    return combine(ax, ay, az);
  }
  Coord3 coord(uint64_t offset) const;

  template <int N, class M = PlainLoads>
  void footprint(const Taps<N>& t, uint64_t* out, const M& = {}) const {
    // x's share per tap, then per (y, z) pair the rest, so the inner loop is two multiply-adds.
    uint64_t x_start[N], x_local[N], x_extent[N];
    for (int i = 0; i < N; ++i) {
      const Axis a = axis_x(t.x[i]);
      x_start[i] = a.start;
      x_local[i] = a.local;
      x_extent[i] = a.extent;
    }
    for (int k = 0; k < N; ++k) {
      const Axis az = axis_z(t.z[k]);
      for (int j = 0; j < N; ++j) {
        const Axis ay = axis_y(t.y[j]);
        const uint64_t base = az.start * plane_ + ay.start * dims_.x * az.extent;
        const uint64_t hy_hz = uint64_t{ay.extent} * az.extent;
        const uint64_t yz_local = ay.local + uint64_t{ay.extent} * az.local;
        for (int i = 0; i < N; ++i) *out++ = base + x_start[i] * hy_hz + x_local[i] + x_extent[i] * yz_local;
      }
    }
  }

 private:
  // One axis's share of an offset: the brick's start on that axis (in voxels), the coordinate inside the
  // brick, and the brick's extent on that axis (B, or less for the last brick).
  struct Axis {
    uint64_t start;
    uint32_t local, extent;
  };
  Axis axis(uint32_t v, uint32_t dim) const {
    const uint32_t start = v & ~(brick_ - 1);
    const uint32_t extent = dim - start < brick_ ? dim - start : brick_;
    return {start, v - start, extent};
  }
  Axis axis_x(uint32_t v) const { return axis(v, dims_.x); }
  Axis axis_y(uint32_t v) const { return axis(v, dims_.y); }
  Axis axis_z(uint32_t v) const { return axis(v, dims_.z); }
  // Layers of bricks before z's layer (all full height), rows before y's row inside that layer, bricks
  // before x's brick inside that row, then scanline inside the brick.
  uint64_t combine(const Axis& ax, const Axis& ay, const Axis& az) const {
    const uint64_t hy_hz = uint64_t{ay.extent} * az.extent;
    return az.start * plane_ + ay.start * dims_.x * az.extent + ax.start * hy_hz +
           (ax.local + uint64_t{ax.extent} * (ay.local + uint64_t{ay.extent} * az.local));
  }

  Dims dims_;
  uint32_t brick_;
  uint64_t plane_;  // X * Y
};

// ---------------------------------------------------------------------------------------------------------

template <Curve C>
class CurveLayout {
  static_assert(C == Curve::morton || C == Curve::hilbert);

 public:
  static constexpr LayoutKind kKind = C == Curve::morton ? LayoutKind::morton : LayoutKind::hilbert;
  explicit CurveLayout(Dims d);

  const Dims& dims() const { return dims_; }
  unsigned order() const { return order_; }
  // Levels below the table's granularity: table entries are sub-cubes of side 2^block_levels().
  unsigned block_levels() const { return k_; }
  size_t index_bytes() const { return table_.size() * sizeof(uint64_t) + state_.size(); }

  // Index of (x, y, z) on the enclosing cube's curve.
  template <class M = PlainLoads>
  uint64_t curve_index(uint32_t x, uint32_t y, uint32_t z, const M& m = {}) const {
    if constexpr (C == Curve::morton)
      return (void)m, morton_encode(x, y, z);
    else
      return hilbert_encode(x, y, z, order_, m);
  }

  template <class M = PlainLoads>
  uint64_t offset(uint32_t x, uint32_t y, uint32_t z, const M& m = {}) const {
    return rank(curve_index(x, y, z, m), x, y, z, m);
  }

  template <int N, class M = PlainLoads>
  void footprint(const Taps<N>& t, uint64_t* out, const M& m = {}) const {
    static_assert(N >= 1 && N <= 8, "taps of one axis span at most two aligned 8-voxel blocks");
    if (order_ < 3) {
      for (int k = 0; k < N; ++k)
        for (int j = 0; j < N; ++j)
          for (int i = 0; i < N; ++i) *out++ = offset(t.x[i], t.y[j], t.z[k], m);
      return;
    }
    // The taps of each axis fall into one or two aligned 8-voxel runs, so the footprint is covered by at
    // most 8 aligned 8^3 blocks. Each block is located once (its curve prefix, orientation and base
    // offset); inside a block a voxel's index is its 9-bit local code: the local Morton bits themselves, or
    // one load from the three-level Hilbert table. The per-voxel loops have fixed trip counts and no
    // branches: each voxel picks its block by the run bits of its three taps.
    uint32_t lx[N], ly[N], lz[N];  // dilated local coordinates, in place for OR-ing
    unsigned rx[N], ry[N], rz[N];  // run of each tap: 0 or 1, as block-selector bits
    for (int i = 0; i < N; ++i) {
      lx[i] = m.lookup(&kLocalDilate[t.x[i] & 7]);
      ly[i] = m.lookup(&kLocalDilate[t.y[i] & 7]) << 1;
      lz[i] = m.lookup(&kLocalDilate[t.z[i] & 7]) << 2;
      rx[i] = (t.x[i] >> 3) != (t.x[0] >> 3);
      ry[i] = unsigned((t.y[i] >> 3) != (t.y[0] >> 3)) << 1;
      rz[i] = unsigned((t.z[i] >> 3) != (t.z[0] >> 3)) << 2;
    }
    uint64_t base[8];
    unsigned state[8] = {};
    bool any_cut = false;
    for (unsigned bk = 0; bk <= (rz[N - 1] >> 2); ++bk)
      for (unsigned bj = 0; bj <= (ry[N - 1] >> 1); ++bj)
        for (unsigned bi = 0; bi <= rx[N - 1]; ++bi) {
          const unsigned sel = bi | bj << 1 | bk << 2;
          const uint32_t bx = (t.x[0] >> 3) + bi, by = (t.y[0] >> 3) + bj, bz = (t.z[0] >> 3) + bk;
          uint64_t prefix;  // curve index of the block's first voxel
          if constexpr (C == Curve::morton) {
            prefix = morton_encode(bx, by, bz) << 9;
          } else {
            prefix =
                detail::hilbert_run_levels(morton_encode(bx, by, bz), order_ - 3, order_ - 3, state[sel], m)
                << 9;
          }
          const uint64_t entry = m.lookup(&table_[prefix >> (3 * k_)]);
          any_cut |= entry >= kPartial;
          base[sel] = entry + (prefix & low_mask_);  // meaningless for cut sub-cubes: redone below
        }
    if (!any_cut) [[likely]] {
      for (int k = 0; k < N; ++k)
        for (int j = 0; j < N; ++j) {
          // Along x a row has at most two blocks: a select between them keeps the row vectorisable.
          const unsigned sel0 = ry[j] | rz[k];
          const uint32_t lyz = ly[j] | lz[k];
          if constexpr (C == Curve::morton) {
            const uint64_t b0 = base[sel0] + lyz, b1 = base[sel0 | 1] + lyz;
            for (int i = 0; i < N; ++i) *out++ = (rx[i] ? b1 : b0) + lx[i];
          } else {
            const uint64_t b0 = base[sel0], b1 = base[sel0 | 1];
            const unsigned s0 = state[sel0] << 9, s1 = state[sel0 | 1] << 9;
            for (int i = 0; i < N; ++i)
              *out++ = (rx[i] ? b1 : b0) +
                       (m.lookup(&detail::kHilbert.enc3[(rx[i] ? s1 : s0) | lx[i] | lyz]) & 511);
          }
        }
      return;
    }
    footprint_cut<N>(t, lx, ly, lz, rx, ry, rz, out, m);
  }

 private:
  static constexpr uint64_t kPartial = uint64_t{1} << 63;
  // Bits 0..2 of a coordinate spread to bits 0, 3, 6.
  static constexpr uint32_t kLocalDilate[8] = {0, 1, 8, 9, 64, 65, 72, 73};

  // Index inside an aligned 8^3 block from the block's orientation and the voxel's local Morton code.
  template <class M>
  static uint64_t local_index(unsigned state, uint32_t local_morton, const M& m) {
    if constexpr (C == Curve::morton)
      return (void)state, (void)m, local_morton;
    else
      return m.lookup(&detail::kHilbert.enc3[(state << 9) | local_morton]) & 511;
  }

  template <class M>
  uint64_t rank(uint64_t index, uint32_t x, uint32_t y, uint32_t z, const M& m) const {
    const uint64_t entry = m.lookup(&table_[index >> (3 * k_)]);
    if (entry < kPartial) [[likely]]
      return entry + (index & low_mask_);
    return rank_partial(index, x, y, z, entry & ~kPartial, m);
  }

  // The volume's voxels inside an aligned 8^3 block, as a 512-bit mask over the block's local curve
  // indices, with running popcounts: rank(local) = voxels of the block that precede `local`. A block
  // wholly inside the volume has every bit set, so rank(local) == local.
  struct CutBlock {
    uint64_t mask[8];
    uint32_t below[8];
    uint64_t rank(uint64_t local) const {
      const unsigned w = unsigned(local >> 6);
      return below[w] + uint64_t(std::popcount(mask[w] & ((uint64_t{1} << (local & 63)) - 1)));
    }
  };
  template <class M>
  CutBlock cut_block(unsigned state, uint32_t ox, uint32_t oy, uint32_t oz, const M& m) const;

  // The footprint when some of its blocks lie in sub-cubes cut by the volume's faces: every block's base
  // by descent, and ranks inside cut blocks by popcount (near the faces only, so off the hot path).
  template <int N, class M>
  void footprint_cut(const Taps<N>& t, const uint32_t* lx, const uint32_t* ly, const uint32_t* lz,
                     const unsigned* rx, const unsigned* ry, const unsigned* rz, uint64_t* out,
                     const M& m) const {
    uint64_t base[8];
    unsigned state[8] = {};
    CutBlock cut[8];
    for (unsigned bk = 0; bk <= (rz[N - 1] >> 2); ++bk)
      for (unsigned bj = 0; bj <= (ry[N - 1] >> 1); ++bj)
        for (unsigned bi = 0; bi <= rx[N - 1]; ++bi) {
          const unsigned sel = bi | bj << 1 | bk << 2;
          const uint32_t ox = ((t.x[0] >> 3) + bi) << 3, oy = ((t.y[0] >> 3) + bj) << 3,
                         oz = ((t.z[0] >> 3) + bk) << 3;
          unsigned st = 0;
          const uint64_t prefix = curve_index(ox, oy, oz, m) & ~uint64_t{511};
          if constexpr (C == Curve::hilbert)
            detail::hilbert_run_levels(morton_encode(ox >> 3, oy >> 3, oz >> 3), order_ - 3, order_ - 3, st,
                                       m);
          const uint64_t entry = m.lookup(&table_[prefix >> (3 * k_)]);
          if (entry < kPartial) {
            base[sel] = entry + (prefix & low_mask_);
            cut[sel] = cut_block(st, 0, 0, 0, m);  // wholly inside: every bit set
          } else {
            base[sel] = block_base(prefix, ox, oy, oz, entry & ~kPartial, st, m);
            cut[sel] = cut_block(st, ox, oy, oz, m);
          }
          state[sel] = st;
        }
    for (int k = 0; k < N; ++k)
      for (int j = 0; j < N; ++j)
        for (int i = 0; i < N; ++i) {
          const unsigned sel = rx[i] | ry[j] | rz[k];
          *out++ = base[sel] + cut[sel].rank(local_index(state[sel], lx[i] | ly[j] | lz[k], m));
        }
  }

  // Voxels of the volume before the aligned 8^3 block at origin (ox, oy, oz) whose first curve index is
  // `prefix`, inside a cut sub-cube whose own base is `base`: descend from the sub-cube, adding the clipped
  // counts of the children before the block's, until a child lies wholly inside the volume. Sets `state`
  // to the block's orientation (Hilbert; 0 for Morton).
  // Both are instantiated in layout.cpp for PlainLoads and TracedLoads.
  template <class M>
  uint64_t block_base(uint64_t prefix, uint32_t ox, uint32_t oy, uint32_t oz, uint64_t base, unsigned& state,
                      const M& m) const;
  template <class M>
  uint64_t rank_partial(uint64_t index, uint32_t x, uint32_t y, uint32_t z, uint64_t base, const M& m) const;

  Dims dims_;
  unsigned order_ = 0;
  unsigned k_ = 0;
  uint64_t low_mask_ = 0;
  // Per sub-cube in curve order: the base offset, | kPartial when cut; and for Hilbert the orientation
  // at each sub-cube (slow path only). At a fixed alignment (LookupAllocator), so that their lookups miss
  // alike on every run.
  std::vector<uint64_t, LookupAllocator<uint64_t>> table_;
  std::vector<uint8_t, LookupAllocator<uint8_t>> state_;
};

using MortonLayout = CurveLayout<Curve::morton>;
using HilbertLayout = CurveLayout<Curve::hilbert>;

extern template class CurveLayout<Curve::morton>;
extern template class CurveLayout<Curve::hilbert>;

// ---------------------------------------------------------------------------------------------------------

// A layout chosen at run time. Hot loops call visit() once and run on the concrete type.
class Layout {
 public:
  using Variant = std::variant<ScanlineLayout, MortonLayout, HilbertLayout, BrickedLayout>;

  // InputError for bad dims or brick size.
  static Layout make(LayoutKind kind, Dims dims, uint32_t brick = BrickedLayout::kDefaultBrick);

  LayoutKind kind() const;
  const char* name() const { return layout_name(kind()); }
  const Dims& dims() const;
  size_t index_bytes() const;
  uint64_t offset(uint32_t x, uint32_t y, uint32_t z) const;

  template <class F>
  decltype(auto) visit(F&& f) const {
    return std::visit(std::forward<F>(f), impl_);
  }

 private:
  explicit Layout(Variant v) : impl_(std::move(v)) {}
  Variant impl_;
};

}  // namespace raycurve
