// Fuzzes the trace readers (din text and raycurve's binary format) and feeds what they accept into a
// hierarchy: malformed content must raise TraceError naming the line or offset, and any accepted trace,
// addresses near 2^64 included, must simulate without a fault.
#include <cstdint>
#include <string_view>

#include "raycurve/sim/error.hpp"
#include "raycurve/sim/hierarchy.hpp"
#include "raycurve/sim/sweep.hpp"
#include "raycurve/sim/trace.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace raycurve::sim;
  if (size < 1) return 0;
  const bool binary = data[0] & 1;
  const std::string_view text(reinterpret_cast<const char*>(data + 1), size - 1);
  std::vector<Access> trace;
  try {
    trace = binary ? parse_bin(text, "fuzz.bin") : parse_din(text, "fuzz.din");
  } catch (const TraceError&) {
    return 0;
  }
  HierarchyOptions o;
  o.inclusion = Inclusion(data[0] >> 1 & 1 ? 1 : 0);
  Hierarchy h({parse_level_spec("L1=1K:2:16:plru"), parse_level_spec("L2=4K:4:32")}, o);
  LruSweep sweep(parse_sweep("sizes=256..1K,ways=1,2,line=16"));
  for (const Access& a : trace) {
    if (a.kind == AccessKind::instruction) continue;
    h.access(a.address, a.size, a.kind == AccessKind::write);
    sweep.access(a.address, a.size, false);
  }
  if (h.stats(0).accesses < h.stats(0).misses) __builtin_trap();
  return 0;
}
