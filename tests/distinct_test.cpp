#include "raycurve/sim/distinct.hpp"

#include <catch2/catch.hpp>

#include <set>
#include <vector>

#include "raycurve/random.hpp"

using raycurve::sim::DistinctLines;

namespace {

// The plain count: every line of every access, kept where it lies in the range's lines.
uint64_t reference(uint64_t base, uint64_t bytes, uint32_t line,
                   const std::vector<std::pair<uint64_t, uint32_t>>& t) {
  std::set<uint64_t> lines;
  const uint64_t first = base / line, last = (base + bytes - 1) / line;
  for (const auto& [a, size] : t)
    for (uint64_t b = a; b < a + size && b >= a; ++b)
      if (b / line >= first && b / line <= last) lines.insert(b / line);
  return lines.size();
}

}  // namespace

TEST_CASE("Distinct lines equal a plain count for accesses of every size in and around the range", "[sim]") {
  raycurve::SplitMix64 rng(7);
  for (uint32_t line : {16u, 64u, 128u})
    for (uint64_t base : {uint64_t{0}, uint64_t{4096}, uint64_t{100003}}) {
      const uint64_t bytes = 50000;
      for (uint32_t size : {1u, 4u, 12u, 200u}) {
        INFO("line " << line << " base " << base << " size " << size);
        std::vector<std::pair<uint64_t, uint32_t>> t;
        std::vector<uint64_t> addresses;
        // Runs of nearby reads (repeats, neighbours, reads across two or more lines), some starting
        // before the range or ending after it.
        uint64_t a = base;
        for (int i = 0; i < 20000; ++i) {
          if (i % 300 == 0) a = base - 2 * size - 256 + rng.below(bytes + 4 * size + 512);
          a += rng.below(3) * size;
          if (a > base + bytes + 4096) a = base;
          t.push_back({a, size});
          addresses.push_back(a);
        }
        DistinctLines one(base, bytes, line), batched(base, bytes, line);
        for (const auto& [x, s] : t) one.access(x, s, false);
        for (size_t i = 0; i < addresses.size(); i += 97)
          batched.reads(addresses.data() + i, std::min<size_t>(97, addresses.size() - i), size);
        const uint64_t expected = reference(base, bytes, line, t);
        CHECK(expected > 0);
        CHECK(one.distinct() == expected);
        CHECK(batched.distinct() == expected);
      }
    }
}

TEST_CASE("Distinct lines known answers: a stream counts its lines once and nothing outside counts",
          "[sim]") {
  DistinctLines d(1 << 20, 64 * 100, 64);
  CHECK(d.distinct() == 0);
  CHECK(d.line() == 64);
  for (int pass = 0; pass < 3; ++pass)
    for (uint64_t a = (1 << 20) - 640; a < (1 << 20) + 64 * 200; a += 4) d.access(a, 4, false);
  CHECK(d.distinct() == 100);
  d.access(0, 0, false);                  // empty
  d.access(~uint64_t{0} - 3, 16, false);  // stops at the top of the address space, outside
  const uint64_t top = ~uint64_t{0} - 1;
  d.reads(&top, 1, 8);
  CHECK(d.distinct() == 100);
  // A range at the top of the address space: its last line is counted, and reads running past it stop.
  DistinctLines high(~uint64_t{0} - 255, 256, 64);
  const uint64_t near_top[] = {~uint64_t{0} - 255, ~uint64_t{0} - 2, ~uint64_t{0}};
  high.reads(near_top, 3, 8);
  CHECK(high.distinct() == 2);  // the first line, and the last (the two reads that run past the top)
  high.access(~uint64_t{0} - 130, 8, true);
  CHECK(high.distinct() == 4);  // across the second and third lines
  // Lines of one byte: the last line of the address space is the last address itself.
  DistinctLines bytes(~uint64_t{0} - 7, 8, 1);
  bytes.access(~uint64_t{0} - 3, 16, false);  // its last four bytes, the rest past the top
  CHECK(bytes.distinct() == 4);
  const uint64_t last_two[] = {~uint64_t{0} - 1, ~uint64_t{0}};
  bytes.reads(last_two, 2, 1);
  bytes.reads(last_two, 1, 4);  // from the second-last byte, past the top
  CHECK(bytes.distinct() == 4);
  bytes.access(~uint64_t{0} - 9, 4, false);  // two bytes before the range, two in it
  CHECK(bytes.distinct() == 6);
}

TEST_CASE("Distinct lines outside the range count once each where asked for", "[sim]") {
  DistinctLines inside(4096, 4096, 64), all(4096, 4096, 64, true);
  for (DistinctLines* d : {&inside, &all}) {
    d->access(4096, 4, false);   // the range's first line
    d->access(4100, 4, false);   // again
    d->access(100, 8, false);    // outside, below
    d->access(104, 8, false);    // the same line
    d->access(9000, 64, false);  // outside, above: two lines (8960 and 9024)
    const uint64_t a[3] = {64, 4096 + 64, 1 << 20};
    const uint8_t s[3] = {16, 16, 2};
    d->sized_reads(a, s, 3);  // line 1 again, the range's second line, one more outside
    d->reads(a, 3, 2);
  }
  CHECK(inside.distinct() == 2);
  CHECK(all.distinct() == 2 + 4);  // outside: lines 1, 140, 141 and 16384
}
