// Uses both installed libraries: a Hilbert index from raycurve::core, and raycurve::sim's hierarchy fed
// a sequential sweep whose misses are known (one per 64-byte line). Exits 0 when both agree with that.
#include <cstdio>

#include <raycurve/curve.hpp>
#include <raycurve/sim/hierarchy.hpp>
#include <raycurve/sim/spec.hpp>

int main() {
  raycurve::sim::Hierarchy h({raycurve::sim::parse_level_spec("L1=32K:8:64:lru")});
  for (uint64_t a = 0; a < 64 * 1024; a += 8) h.access(a, 8, false);
  const uint64_t misses = h.stats(0).misses;
  const uint64_t index = raycurve::hilbert_encode(1, 0, 0, 1);
  std::printf("L1 misses %llu (expected 1024), hilbert(1,0,0) %llu\n", (unsigned long long)misses,
              (unsigned long long)index);
  return misses == 1024 && index != 0 ? 0 : 1;
}
