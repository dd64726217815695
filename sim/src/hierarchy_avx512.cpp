// The simulator's access paths compiled for AVX-512F (this file alone is built with -mavx512f): the
// Avx512 kernels behind the Dispatch ones, which call them only where the CPU has AVX-512F.
#include "hierarchy_kernels.hpp"

namespace raycurve::sim {

#if defined(__AVX512F__)
using Wide = isa::Avx512;
#else
using Wide = isa::Build;  // a compiler or target without the flag: never called (g_sim_avx512 is false)
#endif

bool CacheLevel::lookup_deeper_avx512(uint64_t set, uint64_t line, bool write) {
  return lookup_deeper_k<Wide>(set, line, write);
}
bool CacheLevel::lookup_past_mru_avx512(uint64_t set, uint64_t line, bool write) {
  return lookup_past_mru_k<Wide>(set, line, write);
}
CacheLevel::Victim CacheLevel::fill_avx512(uint64_t line, bool dirty) {
  return fill_k<Wide>(line, dirty);
}

void Hierarchy::reads_avx512(const uint64_t* addresses, size_t n, uint32_t size) {
  reads_k<Wide>(addresses, n, size);
}
size_t Hierarchy::records_avx512(const Access* records, size_t n, uint64_t* data) {
  return records_k<Wide>(records, n, data);
}
void Hierarchy::access_sampled_avx512(uint64_t first, uint64_t last, bool write) {
  access_sampled<Wide>(first, last, write);
}
void Hierarchy::access_line_slow_avx512(uint64_t top_line, bool write) {
  access_line_slow<Wide>(top_line, write);
}
void Hierarchy::top_missed_avx512(uint64_t top_line, bool write) {
  top_missed<Wide>(top_line, write);
}
void Hierarchy::top_deeper_avx512(uint64_t top_line, bool write) {
  top_deeper<Wide>(top_line, write);
}

}  // namespace raycurve::sim
