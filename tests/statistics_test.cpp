#include "raycurve/statistics.hpp"

#include <catch2/catch.hpp>

using namespace raycurve;

TEST_CASE("Median of odd and even counts, unsorted input, and no values", "[statistics]") {
  CHECK(median({3.0}) == 3.0);
  CHECK(median({5.0, 1.0, 3.0}) == 3.0);
  CHECK(median({4.0, 1.0, 3.0, 2.0}) == 2.5);
  CHECK(median({2.0, 2.0, 9.0, -1.0}) == 2.0);
  CHECK(median({1e300, -1e300}) == 0.0);
  CHECK(std::isnan(median({})));
}

TEST_CASE("Pass factors find a pass that ran slow for every experiment", "[statistics]") {
  // Three experiments of very different cost; pass 1 ran 1.5x slow for all of them.
  const std::vector<std::vector<double>> drifted = {{1.0, 1.5, 1.0}, {20.0, 30.0, 20.0}, {0.3, 0.45, 0.3}};
  const std::vector<double> f = pass_factors(drifted);
  REQUIRE(f.size() == 3);
  CHECK(f[0] == Approx(1.0));
  CHECK(f[1] == Approx(1.5));
  CHECK(f[2] == Approx(1.0));
  // One experiment's own outlier does not move the pass: the median over experiments holds.
  const std::vector<double> g = pass_factors({{1.0, 1.0, 1.0}, {2.0, 9.0, 2.0}, {3.0, 3.0, 3.0}});
  CHECK(g[1] == Approx(1.0));
  // A steady machine: every factor 1.
  for (double x : pass_factors({{2.0, 2.0}, {5.0, 5.0}})) CHECK(x == Approx(1.0));
}

TEST_CASE("Pass factors leave out experiments they cannot scale", "[statistics]") {
  CHECK(pass_factors({}).empty());
  // A zero median, a NaN time and a shorter experiment: the others still give each pass.
  const double nan = std::nan("");
  const std::vector<double> f = pass_factors({{0.0, 0.0, 0.0}, {1.0, nan, 2.0}, {4.0, 4.0}, {1.0, 2.0, 1.0}});
  REQUIRE(f.size() == 3);
  CHECK(f[0] == Approx(1.0));  // 1/1.5, 1 and 1: the median
  CHECK(f[1] == Approx(1.5));  // the NaN left out: 1 and 2
  // Pass 2 is held only by the two experiments that reached it.
  CHECK(f[2] == Approx(0.5 * (2.0 / 1.5 + 1.0)));
  // No experiment usable: each pass NaN.
  const std::vector<double> none = pass_factors({{0.0, 0.0}});
  REQUIRE(none.size() == 2);
  CHECK(std::isnan(none[0]));
  CHECK(std::isnan(none[1]));
}
