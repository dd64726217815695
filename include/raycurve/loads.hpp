// Load policies: how the renderer and the layouts read memory on the hot path.
//
// Every load that a render makes per tap and per sample from memory that outlives the sample goes through
// a policy: the voxels, and the lookups made to find them and to shade them (a curve layout's table of
// sub-cube bases, the Hilbert state tables, the small constant tables of the footprint code, the transfer
// function's table). So a traced render records the loads of the native one, in the same order, at the
// same addresses, with their sizes:
//   PlainLoads   a plain load (native renders, and every caller that does not trace);
//   TracedLoads  the same load, recorded in a sim::LoadBatch as data (a voxel) or a lookup
//                (traced_loads.hpp, which brings in the simulator's headers).
// Left out, because no policy can see them: the stack (locals, spills, a footprint's offsets written and
// read back), the fields of the objects themselves (dims, strides, a table's pointer), which the compiler
// keeps in registers or reads from lines that stay in the L1, and the C library's own tables (powf's,
// behind the specular term). docs/measurements.md measures what they amount to against cachegrind.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <new>
#include <string_view>

namespace raycurve {

struct PlainLoads {
  template <class T>
  const T& data(const T* base, uint64_t index) const {
    return base[index];
  }
  template <class T>
  T lookup(const T* p) const {
    return *p;
  }
};

// Storage for the tables a render looks up, at a fixed alignment of 2 MiB (the set period of any cache up to
// 32 MiB and 16 ways, and the alignment of a large volume's voxels), so that where a table falls in every
// cache's sets, and so what its lookups miss, is the same on every run rather than wherever the heap or the
// stack put it. Only the pages touched take memory.
inline constexpr size_t kLookupAlignment = size_t{2} << 20;
template <class T>
struct LookupAllocator {
  using value_type = T;
  LookupAllocator() = default;
  template <class U>
  LookupAllocator(const LookupAllocator<U>&) noexcept {}
  T* allocate(size_t n) {
    if (n > (SIZE_MAX - kLookupAlignment) / sizeof(T)) throw std::bad_alloc();
    const size_t bytes = (n * sizeof(T) + kLookupAlignment - 1) / kLookupAlignment * kLookupAlignment;
    void* p = std::aligned_alloc(kLookupAlignment, bytes);
    if (!p) throw std::bad_alloc();
    return static_cast<T*>(p);
  }
  void deallocate(T* p, size_t) noexcept { std::free(p); }
  template <class U>
  bool operator==(const LookupAllocator<U>&) const noexcept {
    return true;
  }
};

// A bound on the bytes of the fixed lookup tables a render reads besides a layout's own index (the
// transfer function's 16 KiB, the Hilbert tables' 24.4 KiB, the footprint code's masks): a footprint
// counted with it is never too small.
inline constexpr uint64_t kLookupTableBytes = uint64_t{64} << 10;

// Which loads a traced render hands on: all of them (what the native program reads), or the voxels alone
// (the thesis's model of a raycaster's memory traffic).
enum class TraceScope { all, voxels };
const char* trace_scope_name(TraceScope s) noexcept;
bool parse_trace_scope(std::string_view name, TraceScope& out) noexcept;

}  // namespace raycurve
