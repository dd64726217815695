#include "raycurve/volume.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <cstdint>
#include <fstream>
#include <sstream>
#include <string>

using namespace raycurve;

TEST_CASE("Volumes store every voxel at its layout offset in each format", "[volume]") {
  ScalarField f;
  f.dims = {9, 5, 7};
  for (uint32_t i = 0; i < f.dims.voxels(); ++i) f.values.push_back(float(i % 251) / 250.0f);
  const Volume<uint8_t, HilbertLayout> u8(f, HilbertLayout(f.dims));
  const Volume<uint16_t, BrickedLayout> u16(f, BrickedLayout(f.dims, 2));
  const Volume<float, MortonLayout> f32(f, MortonLayout(f.dims));
  const Volume<Rgba32f, ScanlineLayout> rgba(f, ScanlineLayout(f.dims));
  CHECK(reinterpret_cast<uintptr_t>(f32.voxels()) % 64 == 0);
  CHECK(rgba.bytes() == f.dims.voxels() * 16);
  for (uint32_t z = 0; z < 7; ++z)
    for (uint32_t y = 0; y < 5; ++y)
      for (uint32_t x = 0; x < 9; ++x) {
        const float v = f.at(x, y, z);
        CHECK(VoxelTraits<uint8_t>::density(u8.voxels()[u8.layout().offset(x, y, z)]) ==
              Approx(v).margin(0.51 / 255));
        CHECK(VoxelTraits<uint16_t>::density(u16.voxels()[u16.layout().offset(x, y, z)]) ==
              Approx(v).margin(0.51 / 65535));
        CHECK(f32.voxels()[f32.layout().offset(x, y, z)] == v);
        float g[3];
        field_gradient(f, x, y, z, g);
        const Rgba32f& r = rgba.voxels()[rgba.layout().offset(x, y, z)];
        CHECK(r.density == v);
        CHECK(r.gx == g[0]);
        CHECK(r.gz == g[2]);
      }
  CHECK(parse_voxel_format("rgba32f") == VoxelFormat::rgba32f);
  CHECK_FALSE(parse_voxel_format("f64").has_value());
}

namespace {

// The permissions of the mapping that holds address a in /proc/self/maps ("rw-p"), empty where none does.
std::string mapping_at(uintptr_t a) {
  std::ifstream maps("/proc/self/maps");
  for (std::string line; std::getline(maps, line);) {
    unsigned long long lo = 0, hi = 0;
    char dash = 0;
    std::string perms;
    std::istringstream in(line);
    if (in >> std::hex >> lo >> dash >> hi >> perms && lo <= a && a < hi) return perms;
  }
  return "";
}

}  // namespace

TEST_CASE("Voxel buffers are zeroed and aligned and large ones say what backs them", "[volume]") {
  const VoxelBuffer<float> small(1000);
  CHECK(reinterpret_cast<uintptr_t>(small.data()) % 64 == 0);
  CHECK(small.huge_page_bytes() == 0);
  CHECK(std::all_of(small.data(), small.data() + small.size(), [](float x) { return x == 0.0f; }));
  // 5.25 MB (the brain's volume in f32): its own mapping, on a 2 MB boundary, every byte usable.
  const size_t n = size_t(128) * 128 * 84;
  VoxelBuffer<float> big(n);
  CHECK(reinterpret_cast<uintptr_t>(big.data()) % (size_t{2} << 20) == 0);
  CHECK(std::all_of(big.data(), big.data() + n, [](float x) { return x == 0.0f; }));
  big[0] = 1.0f;
  big[n - 1] = 2.0f;
  const int64_t huge = big.huge_page_bytes();
  if (std::ifstream("/proc/self/smaps")) {
    // The kernel may grant none of the 2 MB pages, never more than the buffer.
    CHECK(huge >= 0);
    CHECK(huge <= int64_t(n * sizeof(float)));
    CHECK((huge % (int64_t{2} << 20) == 0 || huge == int64_t(n * sizeof(float))));
  } else {
    CHECK(huge == -1);
  }
  // Moved, the buffer is the same memory; freed, its mapping and guard pages go.
  const float* at = big.data();
  VoxelBuffer<float> moved(std::move(big));
  CHECK(moved.data() == at);
  CHECK(moved[n - 1] == 2.0f);
  if (std::ifstream("/proc/self/maps")) {
    // A guard page on each side, inaccessible; freed, the buffer and its guards are unmapped.
    uintptr_t at_data = 0;
    size_t bytes = 0;
    {
      VoxelBuffer<uint8_t> b(size_t(3) << 20);
      b[b.size() - 1] = 1;
      at_data = reinterpret_cast<uintptr_t>(b.data());
      bytes = size_t(4) << 20;  // rounded up to whole 2 MB pages
      CHECK(mapping_at(at_data).substr(0, 2) == "rw");
      CHECK(mapping_at(at_data - 1) == "---p");
      CHECK(mapping_at(at_data + bytes) == "---p");
    }
    CHECK(mapping_at(at_data) == "");
    CHECK(mapping_at(at_data - 1) == "");
    CHECK(mapping_at(at_data + bytes) == "");
  }
}
