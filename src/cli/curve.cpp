// raycurve curve: the layouts' orders as data. With --dims, every voxel of a volume as CSV in increasing
// storage offset; with --order and --encode/--decode, one index on the 2^order cube.
#include <cstdio>
#include <string>

#include "cli.hpp"
#include "raycurve/curve.hpp"
#include "raycurve/error.hpp"

namespace raycurve::cli {

namespace {

struct CurveArgs {
  std::string curve, dims, order, encode, decode, brick = "8";
  bool brick_given = false;
};

// Buffered CSV writer: the volume can have millions of rows.
class CsvOut {
 public:
  CsvOut() { std::fputs("offset,x,y,z\n", stdout); }
  ~CsvOut() { flush(); }
  void row(uint64_t offset, uint32_t x, uint32_t y, uint32_t z) {
    if (buf_.size() > (1 << 20)) flush();
    buf_ += std::to_string(offset);
    buf_ += ',';
    buf_ += std::to_string(x);
    buf_ += ',';
    buf_ += std::to_string(y);
    buf_ += ',';
    buf_ += std::to_string(z);
    buf_ += '\n';
  }
  void flush() {
    std::fwrite(buf_.data(), 1, buf_.size(), stdout);
    buf_.clear();
  }

 private:
  std::string buf_;
};

// Rows in increasing offset. Scanline and bricked invert their offsets directly; the curve layouts walk the
// enclosing cube's curve, skipping cells outside the volume, which visits the volume in storage order.
int print_volume(LayoutKind kind, Dims dims, uint32_t brick) {
  const Layout layout = Layout::make(kind, dims, brick);
  CsvOut out;
  layout.visit([&](const auto& l) {
    using L = std::decay_t<decltype(l)>;
    if constexpr (requires { l.coord(uint64_t{0}); }) {
      for (uint64_t off = 0; off < dims.voxels(); ++off) {
        const Coord3 c = l.coord(off);
        out.row(off, c.x, c.y, c.z);
      }
    } else {
      const unsigned order = l.order();
      const uint64_t cells = uint64_t{1} << (3 * order);
      for (uint64_t i = 0; i < cells; ++i) {
        const Coord3 c = L::kKind == LayoutKind::morton ? morton_decode(i) : hilbert_decode(i, order);
        if (c.x < dims.x && c.y < dims.y && c.z < dims.z) out.row(l.offset(c.x, c.y, c.z), c.x, c.y, c.z);
      }
    }
  });
  return 0;
}

int run_curve(const CurveArgs& a) {
  if (a.curve.empty()) throw UsageError("--layout is required");
  const auto kind = parse_layout_kind(a.curve);
  if (!kind)
    throw UsageError("--layout: unknown layout '" + a.curve +
                     "' (expected scanline, morton, hilbert or bricked)");
  const uint32_t brick = uint32_t(parse_uint(a.brick, "--brick", 1, uint64_t{1} << kMaxOrder));
  if ((brick & (brick - 1)) != 0) throw UsageError("--brick: " + a.brick + " is not a power of two");
  if (a.brick_given && *kind != LayoutKind::bricked)
    throw UsageError("--brick applies to --layout bricked, not " + a.curve);
  if (!a.dims.empty()) {
    if (!a.order.empty() || !a.encode.empty() || !a.decode.empty())
      throw UsageError(
          "--dims prints a whole volume; it does not combine with --order, --encode or --decode");
    return print_volume(*kind, parse_dims(a.dims, "--dims"), brick);
  }
  if (a.order.empty()) throw UsageError("give --dims X,Y,Z, or --order N with --encode X,Y,Z or --decode I");
  const unsigned order = unsigned(parse_uint(a.order, "--order", 1, kMaxOrder));
  if (a.encode.empty() == a.decode.empty())
    throw UsageError("--order needs exactly one of --encode X,Y,Z and --decode I");
  const uint32_t side = 1u << order;
  const Dims cube{side, side, side};
  if (!a.encode.empty()) {
    const Coord3 p = parse_coord3(a.encode, "--encode", side - 1);
    uint64_t index = 0;
    switch (*kind) {
      case LayoutKind::scanline:
        index = scanline_encode(p.x, p.y, p.z, order);
        break;
      case LayoutKind::morton:
        index = morton_encode(p.x, p.y, p.z);
        break;
      case LayoutKind::hilbert:
        index = hilbert_encode(p.x, p.y, p.z, order);
        break;
      case LayoutKind::bricked:
        index = BrickedLayout(cube, brick).offset(p.x, p.y, p.z);
        break;
    }
    std::printf("%llu\n", static_cast<unsigned long long>(index));
    return 0;
  }
  const uint64_t cells = cube.voxels();
  const uint64_t index = parse_uint(a.decode, "--decode", 0, cells - 1);
  Coord3 p;
  switch (*kind) {
    case LayoutKind::scanline:
      p = scanline_decode(index, order);
      break;
    case LayoutKind::morton:
      p = morton_decode(index);
      break;
    case LayoutKind::hilbert:
      p = hilbert_decode(index, order);
      break;
    case LayoutKind::bricked:
      p = BrickedLayout(cube, brick).coord(index);
      break;
  }
  std::printf("%u,%u,%u\n", p.x, p.y, p.z);
  return 0;
}

}  // namespace

void add_curve(CLI::App& app, Action& action) {
  auto args = std::make_shared<CurveArgs>();
  CLI::App* sub =
      app.add_subcommand("curve", "Print a layout's voxel order, or encode/decode one curve index");
  sub->footer(
      "Examples:\n"
      "  raycurve curve --layout hilbert --dims 4,4,4      CSV 'offset,x,y,z', one row per voxel, by offset\n"
      "  raycurve curve --layout hilbert --order 2 --encode 3,1,2   prints 20 (the thesis's worked example)\n"
      "  raycurve curve --layout morton --order 5 --decode 7        prints 1,1,1\n"
      "Volumes of any dims are stored compactly: exactly X*Y*Z voxels, no padding to a cube.");
  sub->add_option("--layout", args->curve, "The layout whose order to print (required)")
      ->type_name("{scanline,morton,hilbert,bricked}");
  add_old_name(sub, "--curve", args->curve, "--layout");
  sub->add_option("--dims", args->dims,
                  "X,Y,Z: print every voxel of a volume of these dims (1..2097152 each)")
      ->type_name("X,Y,Z");
  sub->add_option("--brick", args->brick, "Brick side for bricked, a power of two (default 8)")
      ->type_name("SIDE");
  sub->add_option("--order", args->order, "N: bits per axis of the cube (1..21) for --encode/--decode")
      ->type_name("N");
  sub->add_option("--encode", args->encode, "X,Y,Z: print the index of this point on the 2^N cube")
      ->type_name("X,Y,Z");
  sub->add_option("--decode", args->decode, "I: print X,Y,Z of this index on the 2^N cube")
      ->type_name("INDEX");
  sub->callback([args, sub, &action] {
    args->brick_given = sub->count("--brick") > 0;
    action = [args] { return run_curve(*args); };
  });
}

}  // namespace raycurve::cli
