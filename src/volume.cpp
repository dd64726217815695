#include "raycurve/volume.hpp"

#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <new>
#include <sstream>
#include <string>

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
  const size_t huge = size_t{2} << 20, guard = 4096;
  const size_t bytes = std::max<size_t>(64, (n * sizeof(T) + 63) / 64 * 64);
  if (bytes < huge) {
    void* p = std::aligned_alloc(64, bytes);
    if (!p) throw std::bad_alloc();
    std::memset(p, 0, bytes);
    data_ = std::unique_ptr<T[], Free>(static_cast<T*>(p), Free{});
    return;
  }
  // Whole 2 MB pages, aligned, a guard page on each side: map enough to cut them out, unmap the rest.
  const size_t rounded = (bytes + huge - 1) / huge * huge;
  const size_t span = rounded + 2 * huge;
  void* m = mmap(nullptr, span, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (m == MAP_FAILED) throw std::bad_alloc();
  const uintptr_t base = reinterpret_cast<uintptr_t>(m);
  const uintptr_t data = (base + guard + huge - 1) / huge * huge;
  const uintptr_t first = data - guard, last = data + rounded + guard;  // what stays mapped
  if (first > base) munmap(m, first - base);
  if (base + span > last) munmap(reinterpret_cast<void*>(last), base + span - last);
  mprotect(reinterpret_cast<void*>(first), guard, PROT_NONE);
  mprotect(reinterpret_cast<void*>(data + rounded), guard, PROT_NONE);
  void* p = reinterpret_cast<void*>(data);
  madvise(p, rounded, MADV_HUGEPAGE);
  std::memset(p, 0, bytes);  // touch every page before anything is measured
  data_ = std::unique_ptr<T[], Free>(static_cast<T*>(p), Free{rounded + 2 * guard});
}

template <class T>
void VoxelBuffer<T>::Free::operator()(T* p) const noexcept {
  if (mapped == 0)
    std::free(p);
  else
    munmap(reinterpret_cast<char*>(p) - 4096, mapped);
}

namespace {

// AnonHugePages of the mapping that starts at `start`, in bytes; -1 where smaps does not say.
int64_t mapping_huge_page_bytes(const void* start) {
  std::ifstream smaps("/proc/self/smaps");
  if (!smaps) return -1;
  const uintptr_t want = reinterpret_cast<uintptr_t>(start);
  bool inside = false;
  for (std::string line; std::getline(smaps, line);) {
    unsigned long long lo = 0, hi = 0;
    char dash = 0;
    std::istringstream head(line);
    if (line.find(':') == std::string::npos || line.find(':') > line.find(' ')) {  // a mapping's first line
      if (head >> std::hex >> lo >> dash >> hi && dash == '-') inside = lo == want;
      continue;
    }
    if (inside && line.rfind("AnonHugePages:", 0) == 0)
      return std::strtoll(line.c_str() + 14, nullptr, 10) * 1024;
  }
  return -1;
}

}  // namespace

template <class T>
int64_t VoxelBuffer<T>::huge_page_bytes() const {
  if (data_.get_deleter().mapped == 0) return 0;
  const int64_t h = mapping_huge_page_bytes(data_.get());
  return h < 0 ? h : std::min<int64_t>(h, int64_t(size_ * sizeof(T)));  // the mapping rounds up to 2 MB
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
