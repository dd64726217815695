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
