// Whether the simulator's Avx512 kernels run on this CPU (cache.hpp). RAYCURVE_KERNELS=build in the
// environment keeps the Build ones, so that the tests run both on a CPU with AVX-512F. And how many CPUs
// the process may use, for its threads.
#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <thread>

#include <sched.h>

#include "raycurve/sim/cache.hpp"

namespace raycurve::sim {

namespace detail {
namespace {
bool cpu_has_avx512f() {
#if (defined(__x86_64__) || defined(__i386__)) && !defined(__AVX512F__)
  const char* chosen = std::getenv("RAYCURVE_KERNELS");
  if (chosen && std::strcmp(chosen, "build") == 0) return false;
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx512f") != 0;
#else
  return false;  // a build for AVX-512 runs it in its Build kernels; elsewhere there is none
#endif
}
}  // namespace

const bool g_sim_avx512 = cpu_has_avx512f();
}  // namespace detail

bool sim_uses_avx512() {
#if defined(__AVX512F__)
  return true;
#else
  return detail::g_sim_avx512;
#endif
}

uint32_t usable_cpus() {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof set, &set) == 0) return uint32_t(std::max(1, CPU_COUNT(&set)));
  return std::max(1u, std::thread::hardware_concurrency());
}

}  // namespace raycurve::sim
