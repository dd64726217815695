#include "raycurve/random.hpp"

#include <catch2/catch.hpp>

#include <vector>

using raycurve::SplitMix64;

TEST_CASE("SplitMix64 is reproducible and matches its published sequence", "[random]") {
  // Reference values of SplitMix64 seeded with 0 (Vigna's splitmix64.c).
  SplitMix64 a(0);
  CHECK(a.next() == 0xe220a8397b1dcdafULL);
  CHECK(a.next() == 0x6e789e6aa1b965f4ULL);
  SplitMix64 b(123), c(123);
  for (int i = 0; i < 100; ++i) CHECK(b.next() == c.next());
}

TEST_CASE("below(n) stays in range and covers it evenly", "[random]") {
  SplitMix64 r(5);
  std::vector<int> counts(10, 0);
  for (int i = 0; i < 100000; ++i) {
    const uint64_t v = r.below(10);
    REQUIRE(v < 10);
    ++counts[v];
  }
  for (int c : counts) CHECK(std::abs(c - 10000) < 500);
  for (int i = 0; i < 1000; ++i) {
    const double u = r.uniform();
    CHECK(u >= 0.0);
    CHECK(u < 1.0);
  }
}
