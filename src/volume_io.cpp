#include "raycurve/volume_io.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <nifti1_io.h>
#include <teem/nrrd.h>
#include <zlib.h>

#include <algorithm>
#include <cctype>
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
  std::vector<Branch> pending = {{{64, 64, 4}, {0, 0, 1}, 5.0f, 0}};
  while (!pending.empty()) {
    Branch b = pending.back();
    pending.pop_back();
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
      pending.push_back(c);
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

ScalarField load_scene_or_volume(const std::string& name) {
  for (const char* s : kScenes)
    if (name == s) return load_scene(name);
  return load_volume(name);
}

namespace {

// Rescales raw values to [0, 1] by their range (a constant volume becomes all zero).
template <class T>
std::vector<float> normalised(const T* data, uint64_t n) {
  std::vector<float> out(n);
  double lo = INFINITY, hi = -INFINITY;
  for (uint64_t i = 0; i < n; ++i) {
    const double v = double(data[i]);
    if (std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
  }
  const double scale = hi > lo ? 1.0 / (hi - lo) : 0.0;
  for (uint64_t i = 0; i < n; ++i) {
    const double v = double(data[i]);
    out[i] = std::isfinite(v) ? float((v - lo) * scale) : 0.0f;
  }
  return out;
}

Dims checked_dims(const std::string& path, uint64_t x, uint64_t y, uint64_t z, size_t bytes_per_voxel) {
  const uint64_t limit = uint64_t{1} << kMaxOrder;
  if (x == 0 || y == 0 || z == 0 || x > limit || y > limit || z > limit)
    throw InputError(path + ": dims " + std::to_string(x) + "x" + std::to_string(y) + "x" +
                     std::to_string(z) + " (each axis must be 1 .. 2097152)");
  checked_voxel_bytes(x * y * z, std::max<size_t>(bytes_per_voxel, sizeof(float)));
  return {uint32_t(x), uint32_t(y), uint32_t(z)};
}

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

}  // namespace

std::optional<RawSpec> raw_spec_from_name(const std::string& path) {
  std::string name = std::filesystem::path(path).filename().string();
  if (!ends_with(name, ".raw")) return std::nullopt;
  name.resize(name.size() - 4);
  const size_t type_at = name.rfind('_');
  if (type_at == std::string::npos) return std::nullopt;
  const std::string type = name.substr(type_at + 1);
  const size_t dims_at = name.rfind('_', type_at - 1);
  const std::string dims = name.substr(dims_at == std::string::npos ? 0 : dims_at + 1,
                                       type_at - (dims_at == std::string::npos ? 0 : dims_at + 1));
  RawSpec spec{};
  if (type == "uint8")
    spec.type = RawType::uint8;
  else if (type == "uint16")
    spec.type = RawType::uint16;
  else if (type == "float32")
    spec.type = RawType::float32;
  else
    return std::nullopt;
  uint64_t v[3];
  size_t pos = 0;
  for (int a = 0; a < 3; ++a) {
    const size_t end = a < 2 ? dims.find('x', pos) : dims.size();
    if (end == std::string::npos || end == pos) return std::nullopt;
    const std::string part = dims.substr(pos, end - pos);
    if (part.find_first_not_of("0123456789") != std::string::npos || part.size() > 8) return std::nullopt;
    v[a] = std::stoull(part);
    pos = end + 1;
  }
  if (v[0] == 0 || v[1] == 0 || v[2] == 0 || v[0] > (1u << 21) || v[1] > (1u << 21) || v[2] > (1u << 21))
    return std::nullopt;
  spec.dims = {uint32_t(v[0]), uint32_t(v[1]), uint32_t(v[2])};
  return spec;
}

ScalarField load_raw(const std::string& path, const RawSpec& spec) {
  const size_t bytes = spec.type == RawType::uint8 ? 1 : spec.type == RawType::uint16 ? 2 : 4;
  const Dims d = checked_dims(path, spec.dims.x, spec.dims.y, spec.dims.z, bytes);
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) throw InputError(path + ": cannot open: " + ec.message());
  if (size != d.voxels() * bytes)
    throw InputError(path + ": " + std::to_string(size) + " bytes, but " + std::to_string(d.x) + "x" +
                     std::to_string(d.y) + "x" + std::to_string(d.z) + " voxels of " + std::to_string(bytes) +
                     " bytes need " + std::to_string(d.voxels() * bytes));
  std::ifstream in(path, std::ios::binary);
  std::vector<char> raw(size);
  in.read(raw.data(), std::streamsize(size));
  if (!in) throw InputError(path + ": read error");
  ScalarField f;
  f.dims = d;
  f.name = path;
  if (spec.type == RawType::uint8) {
    f.values.resize(d.voxels());
    for (size_t i = 0; i < raw.size(); ++i) f.values[i] = float(uint8_t(raw[i])) / 255.0f;
  } else if (spec.type == RawType::uint16) {
    std::vector<uint16_t> v(d.voxels());
    for (size_t i = 0; i < v.size(); ++i) v[i] = uint16_t(uint8_t(raw[2 * i]) | uint8_t(raw[2 * i + 1]) << 8);
    f.values.resize(v.size());
    for (size_t i = 0; i < v.size(); ++i) f.values[i] = float(v[i]) / 65535.0f;
  } else {
    std::vector<float> v(d.voxels());
    std::memcpy(v.data(), raw.data(), raw.size());
    f.values = normalised(v.data(), v.size());
  }
  return f;
}

namespace {

// A teem failure as an InputError naming the file, with teem's own message where it left one.
InputError nrrd_error(const std::string& path, const std::string& what) {
  char* err = biffGetDone(NRRD);
  std::string msg = err ? err : "";
  free(err);
  while (!msg.empty() && (msg.back() == '\n' || msg.back() == ' ')) msg.pop_back();
  for (char& c : msg)
    if (c == '\n') c = ' ';
  return InputError(path + ": " + what + (msg.empty() ? "" : " (teem: " + msg + ")"));
}

// What a NRRD header claims, read without its data, and the bytes its data can come from: the detached
// data files, or the file itself.
struct NrrdHeader {
  unsigned dim = 0;
  uint64_t size[5] = {1, 1, 1, 1, 1};
  int type = 0;
  std::string encoding;  // lower case: "raw", "ascii", "hex", "gzip", ...
  std::string missing_file;
  uint64_t available = 0, data_files = 0;
};

NrrdHeader read_nrrd_header(const std::string& path) {
  Nrrd* header = nrrdNew();
  NrrdIoState* nio = nrrdIoStateNew();
  nio->skipData = AIR_TRUE;
  if (nrrdLoad(header, path.c_str(), nio)) {
    nrrdIoStateNix(nio);
    nrrdNuke(header);
    throw nrrd_error(path, "not a readable NRRD header");
  }
  NrrdHeader h;
  h.dim = header->dim;
  for (unsigned a = 0; a < std::min(h.dim, 5u); ++a) h.size[a] = header->axis[a].size;
  h.type = header->type;
  if (nio->dataFNArr && nio->dataFNArr->len > 0) {
    const std::filesystem::path dir = std::filesystem::path(path).parent_path();
    for (unsigned i = 0; i < nio->dataFNArr->len; ++i) {
      const std::filesystem::path name(nio->dataFN[i] ? nio->dataFN[i] : "");
      const std::filesystem::path full = name.is_absolute() ? name : dir / name;
      std::error_code ec;
      const auto bytes = std::filesystem::file_size(full, ec);
      if (ec) h.missing_file = full.string();
      h.available += ec ? 0 : uint64_t(bytes);
      ++h.data_files;
    }
  } else if (!nio->dataFNFormat) {
    h.available = uint64_t(std::filesystem::file_size(path));
  }
  h.encoding = nio->encoding ? nio->encoding->name : "";
  for (char& c : h.encoding) c = char(std::tolower(static_cast<unsigned char>(c)));  // teem says "ASCII"
  nrrdIoStateNix(nio);
  nrrdNuke(header);
  return h;
}

// What the header claims must fit in the bytes there are, before teem allocates it: raw data one to one,
// hex two characters a byte, text at least one character a value, deflate at most 1032:1.
void check_nrrd_claim(const std::string& path, const NrrdHeader& h, uint64_t all, size_t elem) {
  if (!h.missing_file.empty()) throw InputError(path + ": its data file " + h.missing_file + " is missing");
  if (h.available == 0 && h.data_files == 0) return;
  const std::string& enc = h.encoding;
  const uint64_t need = all * elem;
  const bool fits = enc == "raw"     ? need <= h.available
                    : enc == "hex"   ? need <= h.available / 2
                    : enc == "ascii" ? all <= h.available
                    : enc == "gzip"  ? need / 1032 <= h.available
                                     : true;  // bzip2 and others: teem's own checks
  if (!fits)
    throw InputError(path + ": the header claims " + std::to_string(need) + " bytes of " + enc +
                     " data, but " + (h.data_files ? "its data files hold " : "the file holds ") +
                     std::to_string(h.available) + " bytes");
}

// The first `count` values of a loaded NRRD, normalised; throws for a type it cannot hold (freeing `n`).
std::vector<float> nrrd_values(Nrrd* n, uint64_t count, const std::string& path, int type) {
  std::vector<float> values;
  switch (n->type) {
    case nrrdTypeUChar:
      values = normalised(static_cast<const uint8_t*>(n->data), count);
      break;
    case nrrdTypeChar:
      values = normalised(static_cast<const int8_t*>(n->data), count);
      break;
    case nrrdTypeUShort:
      values = normalised(static_cast<const uint16_t*>(n->data), count);
      break;
    case nrrdTypeShort:
      values = normalised(static_cast<const int16_t*>(n->data), count);
      break;
    case nrrdTypeUInt:
      values = normalised(static_cast<const uint32_t*>(n->data), count);
      break;
    case nrrdTypeInt:
      values = normalised(static_cast<const int32_t*>(n->data), count);
      break;
    case nrrdTypeFloat:
      values = normalised(static_cast<const float*>(n->data), count);
      break;
    case nrrdTypeDouble:
      values = normalised(static_cast<const double*>(n->data), count);
      break;
    default:
      nrrdNuke(n);
      throw InputError(path + ": NRRD type " + std::to_string(type) +
                       " is not supported (integers, float or double)");
  }
  return values;
}

}  // namespace

ScalarField load_nrrd(const std::string& path) {
  if (!std::filesystem::exists(path)) throw InputError(path + ": cannot open: no such file");
  // Header first, without data: the sizes it claims are checked before anything is allocated.
  const NrrdHeader h = read_nrrd_header(path);
  if (h.dim < 2 || h.dim > 5)
    throw InputError(path + ": a " + std::to_string(h.dim) + "-D NRRD; expected 2-D to 5-D");
  ScalarField f;
  f.name = path;
  if (h.dim == 2) f.notes.push_back("2-D file: read as one slice");
  if (h.dim > 3) f.notes.push_back(std::to_string(h.dim) + "-D file: its first 3-D volume");
  const size_t elem = nrrdTypeSize[h.type];
  f.dims = checked_dims(path, h.size[0], h.size[1], h.size[2], elem);
  uint64_t all = 0;
  if (__builtin_mul_overflow(h.size[0] * h.size[1] * h.size[2], h.size[3] * h.size[4], &all))
    throw InputError(path + ": sizes overflow");
  checked_voxel_bytes(all, elem);
  check_nrrd_claim(path, h, all, elem);
  Nrrd* n = nrrdNew();
  if (nrrdLoad(n, path.c_str(), nullptr)) {
    nrrdNuke(n);
    throw nrrd_error(path, "cannot read the NRRD data");
  }
  f.values = nrrd_values(n, f.dims.voxels(), path, h.type);
  nrrdNuke(n);
  return f;
}

namespace {
// niftilib reports some errors on stderr itself; ours is the one line that counts, so its stderr is
// silenced while it reads.
class QuietStderr {
 public:
  QuietStderr() : saved_(dup(STDERR_FILENO)) {
    const int null = ::open("/dev/null", O_WRONLY | O_CLOEXEC);
    if (null >= 0) {
      dup2(null, STDERR_FILENO);
      ::close(null);
    }
  }
  ~QuietStderr() {
    if (saved_ >= 0) {
      dup2(saved_, STDERR_FILENO);
      ::close(saved_);
    }
  }

 private:
  int saved_;
};
}  // namespace

ScalarField load_nifti(const std::string& path) {
  nifti_set_debug_level(0);
  const QuietStderr quiet;
  if (!std::filesystem::exists(path)) throw InputError(path + ": cannot open: no such file");
  nifti_image* nim = nifti_image_read(path.c_str(), 0);  // header only
  if (!nim) throw InputError(path + ": not a readable NIfTI file");
  struct Free {
    nifti_image* p;
    ~Free() { nifti_image_free(p); }
  } guard{nim};
  const int ndim = nim->dim[0];
  if (ndim < 2 || ndim > 7)
    throw InputError(path + ": NIfTI header gives " + std::to_string(ndim) + " dimensions");
  ScalarField f;
  f.name = path;
  if (ndim == 2) f.notes.push_back("2-D file: read as one slice");
  if (ndim > 3) f.notes.push_back(std::to_string(ndim) + "-D file: its first 3-D volume");
  for (int a = 1; a <= 3; ++a)
    if (nim->dim[a] < 1 && a <= std::max(ndim, 2))
      throw InputError(path + ": NIfTI dimension " + std::to_string(a) + " is " +
                       std::to_string(nim->dim[a]));
  f.dims = checked_dims(path, uint64_t(nim->dim[1]), uint64_t(std::max(nim->dim[2], 1)),
                        ndim >= 3 ? uint64_t(std::max(nim->dim[3], 1)) : 1, size_t(nim->nbyper));
  checked_voxel_bytes(nim->nvox, size_t(nim->nbyper));
  // Compressed files must decompress to what the header claims: counted by streaming through zlib in
  // constant memory before niftilib allocates the header's size.
  if (ends_with(path, ".gz")) {
    const uint64_t need = uint64_t(nim->iname_offset) + uint64_t(nim->nvox) * uint64_t(nim->nbyper);
    gzFile gz = gzopen(path.c_str(), "rb");
    if (!gz) throw InputError(path + ": cannot open");
    std::vector<char> chunk(1 << 16);
    uint64_t total = 0;
    int got = 0;
    while (total < need && (got = gzread(gz, chunk.data(), unsigned(chunk.size()))) > 0)
      total += uint64_t(got);
    gzclose(gz);
    if (total < need)
      throw InputError(path + ": decompresses to " + std::to_string(total) + " bytes, the header needs " +
                       std::to_string(need) + (got < 0 ? " (corrupt gzip data)" : ""));
  }
  // Uncompressed files must hold what the header claims.
  if (!ends_with(path, ".gz") && nim->iname) {
    std::error_code ec;
    const auto size = std::filesystem::file_size(nim->iname, ec);
    const uint64_t need = uint64_t(nim->iname_offset) + uint64_t(nim->nvox) * uint64_t(nim->nbyper);
    if (ec || size < need)
      throw InputError(path + ": " +
                       (ec ? std::string("data file missing")
                           : std::to_string(size) + " bytes, the header needs " + std::to_string(need)));
  }
  if (nifti_image_load(nim) != 0 || !nim->data)
    throw InputError(path + ": cannot read the NIfTI data (truncated or corrupt)");
  const uint64_t count = f.dims.voxels();
  switch (nim->datatype) {
    case DT_UINT8:
      f.values = normalised(static_cast<const uint8_t*>(nim->data), count);
      break;
    case DT_INT8:
      f.values = normalised(static_cast<const int8_t*>(nim->data), count);
      break;
    case DT_UINT16:
      f.values = normalised(static_cast<const uint16_t*>(nim->data), count);
      break;
    case DT_INT16:
      f.values = normalised(static_cast<const int16_t*>(nim->data), count);
      break;
    case DT_UINT32:
      f.values = normalised(static_cast<const uint32_t*>(nim->data), count);
      break;
    case DT_INT32:
      f.values = normalised(static_cast<const int32_t*>(nim->data), count);
      break;
    case DT_FLOAT32:
      f.values = normalised(static_cast<const float*>(nim->data), count);
      break;
    case DT_FLOAT64:
      f.values = normalised(static_cast<const double*>(nim->data), count);
      break;
    default:
      throw InputError(path + ": NIfTI datatype " + std::to_string(nim->datatype) +
                       " is not supported (integers, float32, float64)");
  }
  return f;
}

ScalarField load_volume(const std::string& path, const std::optional<RawSpec>& raw) {
  if (ends_with(path, ".den")) return load_den(path);
  if (ends_with(path, ".nrrd") || ends_with(path, ".nhdr")) return load_nrrd(path);
  if (ends_with(path, ".nii") || ends_with(path, ".nii.gz")) return load_nifti(path);
  if (ends_with(path, ".raw")) {
    const auto spec = raw ? raw : raw_spec_from_name(path);
    if (!spec)
      throw InputError(path +
                       ": a raw file needs its dims and type, from a name like head_256x256x128_uint8.raw or "
                       "from --dims and --type");
    return load_raw(path, *spec);
  }
  throw InputError(path + ": unknown volume format (expected .den, .raw, .nrrd, .nhdr, .nii or .nii.gz)");
}

}  // namespace raycurve
