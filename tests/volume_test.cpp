#include "raycurve/volume.hpp"

#include <catch2/catch.hpp>

#include <cstdint>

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
