#include "raycurve/volume.hpp"

#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <new>

#include "raycurve/error.hpp"

namespace raycurve {

const char* voxel_format_name(VoxelFormat f) noexcept {
  switch (f) {
    case VoxelFormat::u8:
      return "u8";
    case VoxelFormat::u16:
      return "u16";
    case VoxelFormat::f32:
      return "f32";
    case VoxelFormat::rgba32f:
      return "rgba32f";
  }
  return "?";
}

std::optional<VoxelFormat> parse_voxel_format(const std::string& name) noexcept {
  for (VoxelFormat f : {VoxelFormat::u8, VoxelFormat::u16, VoxelFormat::f32, VoxelFormat::rgba32f})
    if (name == voxel_format_name(f)) return f;
  return std::nullopt;
}

size_t checked_voxel_bytes(uint64_t n, size_t bytes) {
  uint64_t total = 0;
  if (__builtin_mul_overflow(n, uint64_t(bytes), &total))
    throw InputError("a volume of " + std::to_string(n) + " voxels of " + std::to_string(bytes) +
                     " bytes overflows 64 bits");
  const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGE_SIZE);
  if (pages > 0 && page > 0 && total > uint64_t(pages) * uint64_t(page))
    throw InputError("a volume of " + std::to_string(total) + " bytes exceeds this machine's memory");
  return size_t(total);
}

template <class T>
VoxelBuffer<T>::VoxelBuffer(size_t n) : size_(n) {
  const size_t huge = size_t{2} << 20;
  const size_t bytes = std::max<size_t>(64, (n * sizeof(T) + 63) / 64 * 64);
  // Align big buffers to 2 MB so that whole huge pages back them.
  const size_t align = bytes >= huge ? huge : 64;
  void* p = std::aligned_alloc(align, (bytes + align - 1) / align * align);
  if (!p) throw std::bad_alloc();
  if (bytes >= huge) madvise(p, bytes, MADV_HUGEPAGE);
  std::memset(p, 0, bytes);  // touch every page before anything is measured
  data_.reset(static_cast<T*>(p));
}

template <class T>
void VoxelBuffer<T>::Free::operator()(T* p) const noexcept {
  std::free(p);
}

void field_gradient(const ScalarField& f, uint32_t x, uint32_t y, uint32_t z, float g[3]) {
  const Dims d = f.dims;
  auto at = [&](int64_t a, int64_t b, int64_t c) {
    return f.at(uint32_t(std::clamp<int64_t>(a, 0, d.x - 1)), uint32_t(std::clamp<int64_t>(b, 0, d.y - 1)),
                uint32_t(std::clamp<int64_t>(c, 0, d.z - 1)));
  };
  g[0] = 0.5f * (at(int64_t(x) + 1, y, z) - at(int64_t(x) - 1, y, z));
  g[1] = 0.5f * (at(x, int64_t(y) + 1, z) - at(x, int64_t(y) - 1, z));
  g[2] = 0.5f * (at(x, y, int64_t(z) + 1) - at(x, y, int64_t(z) - 1));
}

template class VoxelBuffer<uint8_t>;
template class VoxelBuffer<uint16_t>;
template class VoxelBuffer<float>;
template class VoxelBuffer<Rgba32f>;

}  // namespace raycurve
