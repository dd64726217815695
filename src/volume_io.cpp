#include "raycurve/volume_io.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "raycurve/error.hpp"
#include "raycurve/random.hpp"

namespace raycurve {

ScalarField load_den(const std::string& path) {
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) throw InputError(path + ": cannot open: " + ec.message());
  constexpr size_t kHeader = 62;
  if (size < kHeader)
    throw InputError(path + ": " + std::to_string(size) + " bytes, shorter than a .den header (62)");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open: " + std::strerror(errno));
  unsigned char h[kHeader];
  in.read(reinterpret_cast<char*>(h), kHeader);
  if (!in) throw InputError(path + ": cannot read the .den header");
  // The version (1) tells the byte order of every field.
  const bool little = h[0] == 1 && h[1] == 0;
  const bool big = h[0] == 0 && h[1] == 1;
  if (!little && !big) throw InputError(path + ": not a VolPack .den file (bad magic number)");
  auto u16 = [&](size_t at) {
    return little ? unsigned(h[at] | h[at + 1] << 8) : unsigned(h[at] << 8 | h[at + 1]);
  };
  auto i16 = [&](size_t at) { return int(int16_t(uint16_t(u16(at)))); };
  const int len[3] = {i16(50), i16(52), i16(54)};  // map_len
  const uint32_t length = little ? uint32_t(h[58] | h[59] << 8 | h[60] << 16 | uint32_t(h[61]) << 24)
                                 : uint32_t(uint32_t(h[58]) << 24 | h[59] << 16 | h[60] << 8 | h[61]);
  for (int a = 0; a < 3; ++a)
    if (len[a] <= 0) throw InputError(path + ": .den header gives dimension " + std::to_string(len[a]));
  const uint64_t voxels = uint64_t(len[0]) * uint64_t(len[1]) * uint64_t(len[2]);
  if (voxels != length)
    throw InputError(path + ": inconsistent .den header: " + std::to_string(len[0]) + "x" +
                     std::to_string(len[1]) + "x" + std::to_string(len[2]) + " is not the " +
                     std::to_string(length) + " densities it declares");
  if (size != kHeader + voxels)
    throw InputError(path + ": " + std::to_string(size) + " bytes, but the header declares " +
                     std::to_string(kHeader + voxels));
  ScalarField f;
  f.dims = {uint32_t(len[0]), uint32_t(len[1]), uint32_t(len[2])};
  f.name = path;
  std::vector<unsigned char> raw(voxels);
  in.read(reinterpret_cast<char*>(raw.data()), std::streamsize(voxels));
  if (!in) throw InputError(path + ": truncated density data");
  f.values.resize(voxels);
  for (uint64_t i = 0; i < voxels; ++i) f.values[i] = float(raw[i]) / 255.0f;
  return f;
}

ScalarField engine_phantom() {
  // A cast block with two cylinder bores (empty), a shaft of denser metal through the block, bolt holes
  // and a ribbed top: dense, with sharp interfaces between two materials and air.
  ScalarField f;
  f.dims = {128, 128, 64};
  f.name = "engine";
  f.values.assign(f.dims.voxels(), 0.0f);
  for (uint32_t z = 0; z < 64; ++z)
    for (uint32_t y = 0; y < 128; ++y)
      for (uint32_t x = 0; x < 128; ++x) {
        const float px = float(x) + 0.5f, py = float(y) + 0.5f, pz = float(z) + 0.5f;
        float v = 0;
        const bool block = px > 12 && px < 116 && py > 20 && py < 108 && pz > 6 && pz < 54;
        if (block) v = 0.45f;
        if (block && pz > 46 && int(px / 6) % 2 == 0) v = 0.0f;  // ribs on top
        for (float cx : {40.0f, 88.0f}) {
          const float r = std::hypot(px - cx, py - 64.0f);
          if (r < 18 && pz > 12) v = 0.0f;                       // bore
          if (r >= 18 && r < 21 && block && pz > 12) v = 0.85f;  // liner, second material
        }
        const float shaft = std::hypot(py - 64.0f, pz - 10.0f);
        if (shaft < 4 && px > 4 && px < 124) v = 0.95f;  // shaft through the block
        for (float hx : {20.0f, 108.0f})
          for (float hy : {28.0f, 100.0f})
            if (std::hypot(px - hx, py - hy) < 3 && pz > 6) v = 0.0f;  // bolt holes
        f.values[x + 128u * (y + 128u * z)] = v;
      }
  return f;
}

ScalarField vessels_phantom() {
  // A seeded tree of tubes: each branch runs a few dozen voxels, splits in two thinner ones; density
  // falls off smoothly across a tube's wall. Most of the volume stays empty.
  ScalarField f;
  f.dims = {128, 128, 128};
  f.name = "vessels";
  f.values.assign(f.dims.voxels(), 0.0f);
  SplitMix64 rng(17);
  struct Branch {
    float p[3], d[3], radius;
    int depth;
  };
  std::vector<Branch> todo = {{{64, 64, 4}, {0, 0, 1}, 5.0f, 0}};
  while (!todo.empty()) {
    Branch b = todo.back();
    todo.pop_back();
    const float length = 20.0f + float(rng.uniform()) * 20.0f;
    float q[3];
    for (int a = 0; a < 3; ++a) q[a] = b.p[a] + b.d[a] * length;
    const float r = b.radius;
    const int lo[3] = {int(std::min(b.p[0], q[0]) - r - 2), int(std::min(b.p[1], q[1]) - r - 2),
                       int(std::min(b.p[2], q[2]) - r - 2)};
    const int hi[3] = {int(std::max(b.p[0], q[0]) + r + 2), int(std::max(b.p[1], q[1]) + r + 2),
                       int(std::max(b.p[2], q[2]) + r + 2)};
    for (int z = std::max(lo[2], 0); z <= std::min(hi[2], 127); ++z)
      for (int y = std::max(lo[1], 0); y <= std::min(hi[1], 127); ++y)
        for (int x = std::max(lo[0], 0); x <= std::min(hi[0], 127); ++x) {
          const float v[3] = {float(x) + 0.5f - b.p[0], float(y) + 0.5f - b.p[1], float(z) + 0.5f - b.p[2]};
          const float t = std::clamp(v[0] * b.d[0] + v[1] * b.d[1] + v[2] * b.d[2], 0.0f, length);
          const float dist = std::hypot(v[0] - t * b.d[0], v[1] - t * b.d[1], v[2] - t * b.d[2]);
          const float density = 0.8f * std::clamp(1.0f - (dist - r) / 1.5f, 0.0f, 1.0f);
          float& cell = f.values[uint64_t(x) + 128u * (uint64_t(y) + 128u * uint64_t(z))];
          cell = std::max(cell, density);
        }
    if (b.depth >= 5 || r < 1.0f) continue;
    for (int child = 0; child < 2; ++child) {
      Branch c{{q[0], q[1], q[2]}, {}, r * 0.72f, b.depth + 1};
      float n = 0;
      for (int a = 0; a < 3; ++a) {
        c.d[a] = b.d[a] + (float(rng.uniform()) - 0.5f) * 1.4f;
        n += c.d[a] * c.d[a];
      }
      n = std::sqrt(n);
      for (float& x : c.d) x /= n;
      todo.push_back(c);
    }
  }
  return f;
}

ScalarField load_scene(const std::string& name) {
  if (name == "brain") {
    if (!std::filesystem::exists(kBrainPath))
      throw InputError(
          std::string("scene brain: ") + kBrainPath +
          " is missing; it comes with Debian's package libvolpack1-dev (scripts/setup.sh installs it)");
    return load_den(kBrainPath);
  }
  if (name == "engine") return engine_phantom();
  if (name == "vessels") return vessels_phantom();
  throw InputError("unknown scene '" + name + "' (expected brain, engine or vessels)");
}

}  // namespace raycurve
