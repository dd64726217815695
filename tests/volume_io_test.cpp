#include "raycurve/volume_io.hpp"

#include <catch2/catch.hpp>

#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "raycurve/error.hpp"

using namespace raycurve;

namespace {

std::string temp_file(const std::string& name, const std::string& content) {
  const auto p =
      std::filesystem::temp_directory_path() / ("raycurve-vio-" + std::to_string(getpid()) + "-" + name);
  std::ofstream(p, std::ios::binary) << content;
  return p.string();
}

std::string read_all(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

}  // namespace

TEST_CASE("The real UNC brain loads: 128x128x84 from Debian's libvolpack1-dev", "[volume_io]") {
  const ScalarField f = load_scene("brain");
  CHECK(f.dims == Dims{128, 128, 84});
  REQUIRE(f.values.size() == 128u * 128u * 84u);
  double sum = 0;
  size_t nonzero = 0;
  for (float v : f.values) {
    sum += v;
    nonzero += v > 0.05f;
  }
  CHECK(nonzero > f.values.size() / 10);  // an MR head, not an empty box
  CHECK(sum / double(f.values.size()) < 0.5);
}

TEST_CASE("Bad .den files are refused before anything large is allocated", "[volume_io]") {
  const std::string good = read_all(kBrainPath);
  REQUIRE(good.size() == 62 + 128u * 128u * 84u);
  const std::string truncated = temp_file("t.den", good.substr(0, good.size() - 100));
  CHECK_THROWS_WITH(load_den(truncated), Catch::Contains("bytes, but the header declares"));
  CHECK_THROWS_WITH(load_den(temp_file("longer.den", good + "x")), Catch::Contains("header declares"));
  std::string magic = good;
  magic[0] = 7;
  CHECK_THROWS_WITH(load_den(temp_file("magic.den", magic)), Catch::Contains("bad magic"));
  std::string claim = good.substr(0, 62);
  claim[50] = char(0xff), claim[51] = char(0x7f);  // x length 32767
  claim[58] = char(0xff), claim[59] = char(0xff), claim[60] = char(0xff), claim[61] = char(0x7f);
  CHECK_THROWS_WITH(load_den(temp_file("claim.den", claim)), Catch::Contains("inconsistent"));
  CHECK_THROWS_WITH(load_den(temp_file("short.den", "ab")), Catch::Contains("shorter than a .den header"));
  CHECK_THROWS_WITH(load_den("/nonexistent/x.den"), Catch::Contains("/nonexistent/x.den"));
  CHECK_THROWS_WITH(load_scene("teapot"), Catch::Contains("unknown scene"));
}

TEST_CASE("Generated scenes are deterministic and shaped like the thesis's", "[volume_io]") {
  const ScalarField e1 = engine_phantom(), e2 = engine_phantom();
  CHECK(e1.dims == Dims{128, 128, 64});
  CHECK(e1.values == e2.values);
  const ScalarField v = vessels_phantom();
  CHECK(v.dims == Dims{128, 128, 128});
  CHECK(v.values == vessels_phantom().values);
  auto zero_fraction = [](const ScalarField& f) {
    size_t z = 0;
    for (float x : f.values) z += x == 0.0f;
    return double(z) / double(f.values.size());
  };
  CHECK(zero_fraction(v) > 0.9);   // sparse, like the aneurysm
  CHECK(zero_fraction(e1) < 0.7);  // dense, like the engine
  // Two materials and air in the engine.
  bool low = false, high = false;
  for (float x : e1.values) {
    low |= x > 0.3f && x < 0.6f;
    high |= x > 0.8f;
  }
  CHECK(low);
  CHECK(high);
}
