#include "raycurve/transfer.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <limits>

#include "raycurve/error.hpp"

using namespace raycurve;

TEST_CASE("Transfer functions interpolate linearly between their points", "[transfer]") {
  const TransferFunction tf({{0.0f, {0, 0, 0, 0}}, {0.5f, {1, 0.5f, 0, 0.2f}}, {1.0f, {1, 1, 1, 1}}});
  CHECK(tf(0.0f).a == Approx(0.0f));
  CHECK(tf(0.25f).r == Approx(0.5f).margin(2e-3));
  CHECK(tf(0.5f).g == Approx(0.5f).margin(2e-3));
  CHECK(tf(0.75f).a == Approx(0.6f).margin(2e-3));
  CHECK(tf(2.0f).a == Approx(1.0f));  // clamped
  CHECK(tf(-1.0f).a == Approx(0.0f));
  for (const char* s : {"brain", "engine", "vessels"})
    CHECK_FALSE(TransferFunction::for_scene(s).points().empty());
}

TEST_CASE("Transfer-function JSON is read and bad files are refused", "[transfer]") {
  const auto tf =
      TransferFunction::from_json(R"({"points": [[0, 0, 0, 0, 0], [1, 1, 1, 1, 0.5]]})", "t.json");
  CHECK(tf(1.0f).a == Approx(0.5f));
  for (const char* bad :
       {"", "[]", R"({"points": []})", R"({"points": [[0, 0, 0, 0]]})", R"({"points": [[0, 0, 0, 0, "x"]]})",
        R"({"points": [[0.5, 0, 0, 0, 0], [0.2, 0, 0, 0, 0]]})", R"({"points": [[0, 2, 0, 0, 0]]})",
        R"({"points": [[-0.1, 0, 0, 0, 0]]})"}) {
    INFO(bad);
    CHECK_THROWS_AS(TransferFunction::from_json(bad, "t.json"), InputError);
  }
  CHECK_THROWS_WITH(TransferFunction::load("/nonexistent/tf.json"), Catch::Contains("/nonexistent/tf.json"));
}

TEST_CASE("Transfer values beyond float's range are refused, NaN densities read as zero", "[transfer]") {
  // Found by fuzzing: 1e300 used to be converted to float unchecked.
  CHECK_THROWS_AS(TransferFunction::from_json(R"({"points": [[0, 0, 0, 0, 1e300]]})", "big.json"),
                  InputError);
  CHECK_THROWS_AS(TransferFunction::from_json(R"({"points": [[-1e39, 0, 0, 0, 0]]})", "big.json"),
                  InputError);
  const TransferFunction tf({{0.0f, {0.1f, 0.2f, 0.3f, 0.4f}}, {1.0f, {1, 1, 1, 1}}});
  const Rgba nan = tf(std::nanf(""));
  const Rgba zero = tf(0.0f);
  CHECK(nan.r == zero.r);
  CHECK(nan.a == zero.a);
  CHECK(tf(std::numeric_limits<float>::infinity()).a == 1.0f);
  CHECK(tf(-std::numeric_limits<float>::infinity()).a == zero.a);
}
