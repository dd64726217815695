// Volumes: a scalar field on a grid (what files and phantoms produce), and Volume<Voxel, Layout>, its
// voxels stored in one layout for rendering.
//
// Voxel formats in memory: u8, u16 and f32 density, and rgba32f (density plus a precomputed gradient, 16
// bytes, four voxels per 64-byte line as in the thesis). Every format reads back as a density in [0, 1]
// (integer formats scaled by their maximum) so that images do not depend on the format beyond rounding.
// Voxel storage is 64-byte aligned and asks the kernel for 2 MB pages (madvise), so that cache set
// indexing matches what the simulator assumes for a contiguous buffer. A buffer of 2 MB or more is its
// own mapping, 2 MB aligned between two inaccessible guard pages (so that it never merges with a
// neighbour and what the kernel says of it is its own), advised before its first touch; whether the
// kernel granted the 2 MB pages depends on its free memory, so the buffer can say how much it got.
#pragma once

#include <cstdint>
#include <cstring>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "raycurve/layout.hpp"

namespace raycurve {

// A density field in scanline order (x fastest), values in [0, 1].
struct ScalarField {
  Dims dims;
  std::vector<float> values;
  std::string name;                // where it came from
  std::vector<std::string> notes;  // what the loader decided (e.g. "first 3-D volume of a 4-D file")
  float at(uint32_t x, uint32_t y, uint32_t z) const {
    return values[x + uint64_t{dims.x} * (y + uint64_t{dims.y} * z)];
  }
};

enum class VoxelFormat { u8, u16, f32, rgba32f };
const char* voxel_format_name(VoxelFormat f) noexcept;
std::optional<VoxelFormat> parse_voxel_format(const std::string& name) noexcept;

struct Rgba32f {
  float density, gx, gy, gz;
};

template <class V>
struct VoxelTraits;
template <>
struct VoxelTraits<uint8_t> {
  static constexpr VoxelFormat kFormat = VoxelFormat::u8;
  static float density(uint8_t v) { return float(v) * (1.0f / 255.0f); }
  static uint8_t from(float d, float, float, float) { return uint8_t(d * 255.0f + 0.5f); }
};
template <>
struct VoxelTraits<uint16_t> {
  static constexpr VoxelFormat kFormat = VoxelFormat::u16;
  static float density(uint16_t v) { return float(v) * (1.0f / 65535.0f); }
  static uint16_t from(float d, float, float, float) { return uint16_t(d * 65535.0f + 0.5f); }
};
template <>
struct VoxelTraits<float> {
  static constexpr VoxelFormat kFormat = VoxelFormat::f32;
  static float density(float v) { return v; }
  static float from(float d, float, float, float) { return d; }
};
template <>
struct VoxelTraits<Rgba32f> {
  static constexpr VoxelFormat kFormat = VoxelFormat::rgba32f;
  static float density(const Rgba32f& v) { return v.density; }
  static Rgba32f from(float d, float gx, float gy, float gz) { return {d, gx, gy, gz}; }
};

// 64-byte aligned, huge-page advised storage of n elements of T (trivially copyable).
template <class T>
class VoxelBuffer {
 public:
  VoxelBuffer() = default;
  explicit VoxelBuffer(size_t n);
  T* data() { return data_.get(); }
  const T* data() const { return data_.get(); }
  size_t size() const { return size_; }
  T& operator[](size_t i) { return data_[i]; }
  const T& operator[](size_t i) const { return data_[i]; }
  // Bytes of the buffer on 2 MB pages now, from /proc/self/smaps (AnonHugePages of its own mapping);
  // 0 for a buffer under 2 MB, -1 where the kernel does not say.
  int64_t huge_page_bytes() const;

 private:
  struct Free {
    size_t mapped = 0;  // 0: from aligned_alloc; else the length mapped, a guard page before data
    void operator()(T* p) const noexcept;
  };
  std::unique_ptr<T[], Free> data_;
  size_t size_ = 0;
};

// Bytes to allocate for n voxels of `bytes` each; throws InputError when that overflows or exceeds the
// machine's memory.
size_t checked_voxel_bytes(uint64_t n, size_t bytes);

template <class V, class L>
class Volume {
 public:
  using Voxel = V;
  using LayoutType = L;

  // Stores the field in the layout. Gradients (rgba32f) are central differences of the field.
  Volume(const ScalarField& field, L layout);

  const Dims& dims() const { return layout_.dims(); }
  const L& layout() const { return layout_; }
  const V* voxels() const { return buffer_.data(); }
  size_t bytes() const { return buffer_.size() * sizeof(V); }
  int64_t huge_page_bytes() const { return buffer_.huge_page_bytes(); }  // VoxelBuffer's
  const std::string& name() const { return name_; }

 private:
  L layout_;
  VoxelBuffer<V> buffer_;
  std::string name_;
};

// Central-difference gradient of the field at a voxel (clamped at the faces), in density per voxel.
void field_gradient(const ScalarField& f, uint32_t x, uint32_t y, uint32_t z, float g[3]);

template <class V, class L>
Volume<V, L>::Volume(const ScalarField& field, L layout) : layout_(std::move(layout)), name_(field.name) {
  const Dims d = layout_.dims();
  checked_voxel_bytes(d.voxels(), sizeof(V));
  buffer_ = VoxelBuffer<V>(size_t(d.voxels()));
  for (uint32_t z = 0; z < d.z; ++z)
    for (uint32_t y = 0; y < d.y; ++y)
      for (uint32_t x = 0; x < d.x; ++x) {
        float g[3] = {0, 0, 0};
        if constexpr (VoxelTraits<V>::kFormat == VoxelFormat::rgba32f) field_gradient(field, x, y, z, g);
        buffer_[layout_.offset(x, y, z)] = VoxelTraits<V>::from(field.at(x, y, z), g[0], g[1], g[2]);
      }
}

extern template class VoxelBuffer<uint8_t>;
extern template class VoxelBuffer<uint16_t>;
extern template class VoxelBuffer<float>;
extern template class VoxelBuffer<Rgba32f>;

}  // namespace raycurve
