// Fuzzes the trace readers (din text, valgrind lackey text and raycurve's binary format: bits 0-1 of the
// first input byte, 3 meaning din) and feeds what they accept into a hierarchy: malformed content must
// raise TraceError naming the line or offset, and any accepted trace, addresses near 2^64 and copy-back
// and invalidate records included, must simulate without a fault. The same bytes are also parsed in
// pieces, as the streaming reader meets them at its block boundaries (cut where bits 3-7 of the first
// input byte say): the accesses, or the refusal, must be the same. An lru hierarchy fed the accepted trace
// with miss classification and without it (which takes other paths) must count the same.
#include <algorithm>
#include <cstdint>
#include <string>
#include <string_view>

#include "raycurve/sim/error.hpp"
#include "raycurve/sim/hierarchy.hpp"
#include "raycurve/sim/sweep.hpp"
#include "raycurve/sim/trace.hpp"

namespace {

using namespace raycurve::sim;

// Parses `text` in two runs, the first ending at `cut`, the way TraceReader carries a line or record
// that runs past its block into the next one. Returns false where the parser refuses it.
bool parse_in_pieces(std::string_view text, size_t cut, TraceFormat format, std::vector<Access>& out) {
  const char* const begin = text.data();
  const char* const end = begin + text.size();
  const char* const middle = begin + std::min(cut, text.size());
  try {
    if (format == TraceFormat::bin) {
      detail::BinParser p{"fuzz.bin"};
      const char* stop = p.run(begin, middle, false, 0, out);
      p.run(stop, end, true, uint64_t(stop - begin), out);
    } else if (format == TraceFormat::lackey) {
      detail::LackeyParser p{"fuzz.lackey"};
      const char* stop = p.run(begin, middle, false, out);
      p.run(stop, end, true, out);
    } else {
      detail::DinParser p{"fuzz.din"};
      const char* stop = p.run(begin, middle, false, out);
      p.run(stop, end, true, out);
    }
  } catch (const TraceError&) {
    return false;
  }
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const TraceFormat format = (data[0] & 3) == 1   ? TraceFormat::bin
                             : (data[0] & 3) == 2 ? TraceFormat::lackey
                                                  : TraceFormat::din;
  const bool binary = format == TraceFormat::bin;
  const size_t cut = data[0] >> 3;
  const std::string_view text(reinterpret_cast<const char*>(data + 1), size - 1);
  std::vector<Access> trace;
  bool accepted = true;
  try {
    trace = binary                          ? parse_bin(text, "fuzz.bin")
            : format == TraceFormat::lackey ? parse_lackey(text, "fuzz.lackey")
                                            : parse_din(text, "fuzz.din");
  } catch (const TraceError&) {
    accepted = false;
  }
  if (!binary || (text.size() >= kBinMagic.size() && text.substr(0, kBinMagic.size()) == kBinMagic)) {
    const std::string_view body = binary ? text.substr(kBinMagic.size()) : text;
    std::vector<Access> pieces;
    if (parse_in_pieces(body, cut, format, pieces) != accepted || (accepted && pieces != trace))
      __builtin_trap();
  }
  if (!accepted) return 0;
  HierarchyOptions o;
  o.inclusion = Inclusion(data[0] >> 2 & 1 ? 1 : 0);
  Hierarchy h({parse_level_spec("L1=1K:2:16:plru"), parse_level_spec("L2=4K:4:32")}, o);
  // The same lru hierarchy with and without miss classification: without it a non-inclusive one takes
  // the inline paths (hits in a loop, each level's miss and fill in one pass), with it the general one.
  // Both must count alike.
  const std::vector<LevelSpec> lru = {parse_level_spec("L1=512:2:16"), parse_level_spec("L2=2K:4:32")};
  Hierarchy classified(lru, o);
  HierarchyOptions plain = o;
  plain.classify_misses = false;
  Hierarchy unclassified(lru, plain);
  LruSweep sweep(parse_sweep("sizes=256..1K,ways=1,2,line=16"));
  uint64_t data_accesses = 0;
  try {
    data_accesses = replay(sweep, trace);
  } catch (const SpecError&) {  // a copy-back or invalidate, which a sweep has no form of
    if (std::none_of(trace.begin(), trace.end(), [](const Access& a) {
          return a.kind == AccessKind::copy_back || a.kind == AccessKind::invalidate;
        }))
      __builtin_trap();
  }
  for (const Access& a : trace) {
    if (a.kind == AccessKind::instruction) continue;
    if (a.kind == AccessKind::copy_back || a.kind == AccessKind::invalidate) {
      for (Hierarchy* x : {&h, &classified, &unclassified})
        a.kind == AccessKind::copy_back ? x->copy_back(a.address, a.size == 0)
                                        : x->invalidate(a.address, a.size == 0);
      continue;
    }
    const bool write = a.kind == AccessKind::write;
    h.access(a.address, a.size, write);
    classified.access(a.address, a.size, write);
    unclassified.access(a.address, a.size, write);
  }
  if (h.stats(0).accesses < h.stats(0).misses || data_accesses > trace.size()) __builtin_trap();
  for (size_t l = 0; l < lru.size(); ++l) {
    LevelStats c = classified.stats(l);
    c.compulsory = c.capacity = c.conflict = 0;
    if (!(c == unclassified.stats(l))) __builtin_trap();
  }
  return 0;
}
