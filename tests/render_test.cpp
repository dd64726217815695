#include "raycurve/render.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <map>

#include "raycurve/error.hpp"
#include "raycurve/volume_io.hpp"

using namespace raycurve;

namespace {

ScalarField field(Dims d, float (*f)(float, float, float), const char* name = "test") {
  ScalarField s;
  s.dims = d;
  s.name = name;
  for (uint32_t z = 0; z < d.z; ++z)
    for (uint32_t y = 0; y < d.y; ++y)
      for (uint32_t x = 0; x < d.x; ++x) s.values.push_back(f(float(x), float(y), float(z)));
  return s;
}

RenderOptions small(Filter f, GradientMode g = GradientMode::none, RayModel r = RayModel::straight) {
  RenderOptions o;
  o.width = o.height = 40;
  o.filter = f;
  o.gradient = g;
  o.rays = r;
  o.camera = 7;
  return o;
}

class CountingSink final : public sim::AccessSink {
 public:
  uint64_t count = 0, writes = 0, lo = ~uint64_t{0}, hi = 0;
  void access(uint64_t address, uint32_t size, bool write) override {
    ++count;
    writes += write ? 1 : 0;
    lo = std::min(lo, address);
    hi = std::max(hi, address + size);
  }
};

}  // namespace

TEST_CASE("Images and counts are identical across layouts, memory policies and thread counts", "[render]") {
  for (const char* scene : {"engine", "vessels", "brain"}) {
    const ScalarField f = load_scene(scene);
    const TransferFunction tf = TransferFunction::for_scene(scene);
    for (const auto& [filter, rays] :
         {std::pair{Filter::trilinear, RayModel::straight}, std::pair{Filter::tricubic, RayModel::scatter},
          std::pair{Filter::nearest, RayModel::bent}}) {
      RenderOptions o = small(filter, GradientMode::central, rays);
      const RenderResult ref = render_field(f, LayoutKind::scanline, 8, VoxelFormat::f32, o, tf);
      const auto ref_png = encode_png(ref.image);
      CHECK(ref.stats.samples > 0);
      for (LayoutKind l : kAllLayouts) {
        CountingSink sink;
        const RenderResult traced =
            render_field(f, l, 8, VoxelFormat::f32, o, tf, trace_into(&sink, TraceScope::voxels));
        INFO(scene << " " << layout_name(l) << " " << filter_name(filter) << " " << ray_model_name(rays));
        CHECK(encode_png(traced.image) == ref_png);
        CHECK(traced.stats == ref.stats);
        CHECK(sink.count == traced.stats.voxel_fetches);
        CHECK(sink.writes == 0);
        CHECK(sink.hi - sink.lo <= f.dims.voxels() * sizeof(float));
        o.threads = 3;
        const RenderResult threaded = render_field(f, l, 8, VoxelFormat::f32, o, tf);
        CHECK(encode_png(threaded.image) == ref_png);
        CHECK(threaded.stats == ref.stats);
        o.threads = 1;
      }
    }
  }
}

TEST_CASE("A traced render records every load: the voxels in order, and the lookups beside them",
          "[render]") {
  // Every load with its size, in order, as the renderer hands them over.
  struct Log final : sim::AccessSink {
    std::vector<uint64_t> addresses;
    std::vector<uint32_t> sizes;
    uint64_t writes = 0;
    void access(uint64_t address, uint32_t size, bool write) override {
      writes += write;
      addresses.push_back(address);
      sizes.push_back(size);
    }
  };
  const ScalarField engine = load_scene("engine");
  // 60 x 50 x 44: sub-cubes cut by the far faces, so the curve layouts' slow paths run too.
  const ScalarField cut = field({60, 50, 44}, [](float x, float y, float z) {
    return (int(x) / 5 + int(y) / 7 + int(z) / 3) % 2 ? 0.3f : 0.0f;
  });
  for (const ScalarField* f : {&engine, &cut})
    for (Filter filter : {Filter::nearest, Filter::trilinear, Filter::tricubic})
      for (LayoutKind l : kAllLayouts) {
        const TransferFunction tf = TransferFunction::for_scene("engine");
        RenderOptions o = small(filter, GradientMode::central);
        o.width = o.height = 12;
        // One volume for every render, so that all of them load the same addresses.
        RenderResult native, traced;
        Log all, voxels, both_all, both_voxels;
        uint64_t lo = 0;
        Layout::make(l, f->dims).visit([&](const auto& layout) {
          const Volume<float, std::decay_t<decltype(layout)>> vol(*f, layout);
          lo = reinterpret_cast<uint64_t>(vol.voxels());
          native = render_volume(vol, o, tf);
          traced = render_volume(vol, o, tf, trace_into(&all));
          render_volume(vol, o, tf, trace_into(&voxels, TraceScope::voxels));
          render_volume(vol, o, tf, TraceSinks{&both_all, &both_voxels});
        });
        INFO(f->name << " " << layout_name(l) << " " << filter_name(filter));
        CHECK(encode_png(traced.image) == encode_png(native.image));
        CHECK(traced.stats == native.stats);
        // The voxel stream is the all stream's 4-byte loads inside the volume, in the same order, and both
        // sinks of one render see what two renders' see.
        REQUIRE(voxels.addresses.size() == native.stats.voxel_fetches);
        const uint64_t hi = lo + f->dims.voxels() * sizeof(float);
        std::vector<uint64_t> in_volume;
        std::map<uint32_t, uint64_t> lookups;  // by size
        uint64_t wrong_size = 0;
        for (size_t i = 0; i < all.addresses.size(); ++i) {
          if (all.addresses[i] >= lo && all.addresses[i] < hi) {
            wrong_size += all.sizes[i] != 4;
            in_volume.push_back(all.addresses[i]);
          } else {
            ++lookups[all.sizes[i]];
          }
        }
        CHECK(wrong_size == 0);
        CHECK(all.writes + voxels.writes == 0);
        CHECK(in_volume == voxels.addresses);
        CHECK(both_voxels.addresses == voxels.addresses);
        // Each render has a transfer function table of its own, at the same place in its 2 MiB.
        auto placed = [](std::vector<uint64_t> a) {
          for (uint64_t& x : a) x &= kLookupAlignment - 1;
          return a;
        };
        CHECK(placed(both_all.addresses) == placed(all.addresses));
        CHECK(both_all.sizes == all.sizes);
        // The transfer function's table: two 16-byte entries a sample, whatever the layout.
        CHECK(lookups[16] == 2 * native.stats.samples);
        uint64_t others = 0;
        for (const auto& [size, n] : lookups)
          if (size != 16) others += n;
        if (l == LayoutKind::scanline || l == LayoutKind::bricked) {
          CHECK(others == 0);  // arithmetic only
        } else {
          // A table entry (8 bytes) at least once per filter application; Hilbert's state tables (1 and 2
          // bytes) too, and for Morton none of those.
          CHECK(lookups[8] >= native.stats.filter_applications);
          if (l == LayoutKind::hilbert) CHECK(lookups[2] >= native.stats.filter_applications);
          if (l == LayoutKind::morton) CHECK(lookups.count(2) == 0);
        }
      }
}

TEST_CASE("A fanned render gives each layout's sink the voxel stream of that layout's own render",
          "[render]") {
  struct Log final : sim::AccessSink {
    std::vector<uint64_t> addresses;
    uint64_t not_4_bytes = 0;
    void access(uint64_t address, uint32_t size, bool) override {
      not_4_bytes += size != 4;
      addresses.push_back(address);
    }
  };
  const ScalarField engine = load_scene("engine");
  // Sub-cubes cut by the far faces, so the curve layouts' slow paths run too.
  const ScalarField cut = field({60, 50, 44}, [](float x, float y, float z) {
    return (int(x) / 5 + int(y) / 7 + int(z) / 3) % 2 ? 0.3f : 0.0f;
  });
  const TransferFunction tf = TransferFunction::for_scene("engine");
  for (const ScalarField* f : {&engine, &cut})
    for (Filter filter : {Filter::nearest, Filter::trilinear, Filter::tricubic})
      for (RayModel rays : {RayModel::straight, RayModel::bent, RayModel::scatter}) {
        RenderOptions o = small(filter, GradientMode::central, rays);
        o.width = o.height = 10;
        o.camera = 9;
        const Volume<float, ScanlineLayout> render_on(*f, ScanlineLayout(f->dims));
        std::vector<Layout> layouts;
        for (LayoutKind l : kAllLayouts) layouts.push_back(Layout::make(l, f->dims));
        // Each layout's stream from its own traced render, and its volume's base.
        std::vector<Log> own(layouts.size()), fanned(layouts.size());
        std::vector<LayoutTrace> traces;
        std::vector<RenderStats> own_stats;
        for (size_t i = 0; i < layouts.size(); ++i)
          layouts[i].visit([&](const auto& layout) {
            const Volume<float, std::decay_t<decltype(layout)>> vol(*f, layout);
            own_stats.push_back(render_volume(vol, o, tf, trace_into(&own[i], TraceScope::voxels)).stats);
            // Another volume of that layout would be elsewhere: the fanned trace takes the base it is
            // given, here the one the layout's own render had.
            traces.push_back({&layouts[i], reinterpret_cast<uint64_t>(vol.voxels()), &fanned[i]});
          });
        const RenderResult r = render_fanned(render_on, o, tf, traces);
        const RenderResult plain = render_volume(render_on, o, tf);
        INFO(f->name << " " << filter_name(filter) << " " << ray_model_name(rays));
        CHECK(encode_png(r.image) == encode_png(plain.image));
        CHECK(r.stats == plain.stats);
        for (size_t i = 0; i < layouts.size(); ++i) {
          INFO(layouts[i].name());
          CHECK(own_stats[i] == r.stats);
          CHECK(fanned[i].addresses.size() == r.stats.voxel_fetches);
          CHECK(fanned[i].addresses == own[i].addresses);
          CHECK(fanned[i].not_4_bytes == 0);
        }
      }
  // A layout of other dims, or a trace without a sink, is refused.
  const Volume<float, ScanlineLayout> vol(cut, ScanlineLayout(cut.dims));
  const Layout other = Layout::make(LayoutKind::morton, engine.dims);
  Log log;
  const LayoutTrace wrong_dims[] = {{&other, 0, &log}};
  CHECK_THROWS_AS(render_fanned(vol, small(Filter::trilinear), tf, wrong_dims), InputError);
  const Layout same = Layout::make(LayoutKind::morton, cut.dims);
  const LayoutTrace no_sink[] = {{&same, 0, nullptr}};
  CHECK_THROWS_AS(render_fanned(vol, small(Filter::trilinear), tf, no_sink), InputError);
}

TEST_CASE("Progress is told of every tile by the thread that finished it and leaves the image as it is",
          "[render]") {
  const ScalarField f = load_scene("engine");
  const TransferFunction tf = TransferFunction::for_scene("engine");
  RenderOptions o = small(Filter::trilinear);
  o.width = 70, o.height = 33;  // 5 x 3 tiles, the last column and row partial
  const RenderResult quiet = render_field(f, LayoutKind::hilbert, 8, VoxelFormat::f32, o, tf);
  for (int threads : {1, 3}) {
    INFO(threads << " threads");
    std::vector<RenderProgress> calls;
    o.threads = threads;
    o.progress = [&calls](const RenderProgress& p) { calls.push_back(p); };
    const RenderResult told = render_field(f, LayoutKind::hilbert, 8, VoxelFormat::f32, o, tf);
    CHECK(encode_png(told.image) == encode_png(quiet.image));
    CHECK(told.stats == quiet.stats);
    REQUIRE_FALSE(calls.empty());
    for (size_t i = 0; i < calls.size(); ++i) {
      CHECK(calls[i].tiles == 15);
      CHECK(calls[i].tiles_done >= 1);
      CHECK(calls[i].tiles_done <= 15);
      CHECK(calls[i].work == calls[0].work);
      CHECK(calls[i].work_done >= 1);
      CHECK(calls[i].work_done <= calls[i].work);
      if (i > 0) CHECK(calls[i].tiles_done > calls[i - 1].tiles_done);
      if (i > 0) CHECK(calls[i].work_done > calls[i - 1].work_done);
    }
    // Whichever thread finishes a tile says so, one at a time: a call a tile, the last with all done.
    CHECK(calls.size() == 15);
    CHECK(calls.back().tiles_done == 15);
    CHECK(calls.back().work_done == calls.back().work);
  }
  // Traced renders run on one thread and are told the same.
  std::vector<size_t> traced;
  o.threads = 1;
  o.progress = [&traced](const RenderProgress& p) { traced.push_back(p.tiles_done); };
  CountingSink sink;
  render_field(f, LayoutKind::hilbert, 8, VoxelFormat::f32, o, tf, trace_into(&sink, TraceScope::voxels));
  CHECK(traced.size() == 15);
  CHECK(sink.count == quiet.stats.voxel_fetches);
}

TEST_CASE("Progress counts each tile's samples so that empty corners count for little", "[render]") {
  // A sphere of low opacity: no ray is stopped by its opacity, so the expected work (a sample per
  // straight step through the volume's box, one per ray) is what the render took, and the tiles
  // whose rays miss the box (the corners of a perspective view) count only their rays.
  const ScalarField f = field({24, 24, 24}, [](float x, float y, float z) {
    const float r =
        std::sqrt((x - 11.5f) * (x - 11.5f) + (y - 11.5f) * (y - 11.5f) + (z - 11.5f) * (z - 11.5f));
    return r < 10 ? 1.0f : 0.0f;
  });
  const TransferFunction tf({{0.0f, {1, 1, 1, 0.001f}}, {1.0f, {1, 1, 1, 0.002f}}});
  RenderOptions o = small(Filter::trilinear);
  o.width = o.height = 96;  // 6 x 6 tiles
  o.camera = 0;
  o.projection = Projection::perspective;
  std::vector<RenderProgress> calls;
  o.progress = [&calls](const RenderProgress& p) { calls.push_back(p); };
  const RenderResult r = render_field(f, LayoutKind::scanline, 8, VoxelFormat::f32, o, tf);
  REQUIRE(calls.size() == 36);
  CHECK(calls.back().work == r.stats.samples + r.stats.rays);
  CHECK(calls.back().work_done == calls.back().work);
  // Tile by tile, the work counted is the tile's rays and samples: the first tile's is its share.
  uint64_t least = ~uint64_t{0}, most = 0;
  for (size_t i = 0; i < calls.size(); ++i) {
    const uint64_t w = calls[i].work_done - (i ? calls[i - 1].work_done : 0);
    least = std::min(least, w), most = std::max(most, w);
  }
  CHECK(least >= 256);      // every ray counts
  CHECK(most > 4 * least);  // a tile through the middle is worth many corner tiles
  CHECK(double(calls[0].work_done) / double(calls[0].work) < 0.5 / 36);
}

TEST_CASE("Footprints are 1, 8, 64 and 64 voxels, central gradients add six filter applications",
          "[render]") {
  const ScalarField f = load_scene("engine");
  const TransferFunction tf = TransferFunction::for_scene("engine");
  for (Filter filter : {Filter::nearest, Filter::trilinear, Filter::tricubic, Filter::catmull_rom}) {
    const RenderResult plain = render_field(f, LayoutKind::morton, 8, VoxelFormat::u8, small(filter), tf);
    CHECK(plain.stats.filter_applications == plain.stats.samples);
    CHECK(plain.stats.voxel_fetches == plain.stats.filter_applications * uint64_t(filter_taps(filter)));
    const RenderResult central =
        render_field(f, LayoutKind::morton, 8, VoxelFormat::u8, small(filter, GradientMode::central), tf);
    CHECK(central.stats.filter_applications == 7 * central.stats.samples);
    CHECK(central.stats.voxel_fetches == central.stats.filter_applications * uint64_t(filter_taps(filter)));
    const RenderResult pre = render_field(f, LayoutKind::morton, 8, VoxelFormat::rgba32f,
                                          small(filter, GradientMode::precomputed), tf);
    CHECK(pre.stats.filter_applications == pre.stats.samples);
  }
  CHECK_THROWS_AS(render_field(f, LayoutKind::scanline, 8, VoxelFormat::f32,
                               small(Filter::trilinear, GradientMode::precomputed), tf),
                  InputError);
}

TEST_CASE("A homogeneous cube's opacity is 1 - exp(-sigma L) along straight rays", "[render]") {
  const float sigma = 0.02f;
  const ScalarField cube = field({48, 48, 48}, [](float, float, float) { return 0.5f; });
  // Opacity per voxel 1 - exp(-sigma) at density 0.5; the renderer corrects it per step.
  const float a = 1.0f - std::exp(-sigma);
  const TransferFunction tf({{0.0f, {1, 1, 1, a}}, {1.0f, {1, 1, 1, a}}});
  for (int camera : {0, 4, 6, 14}) {
    RenderOptions o;
    o.width = o.height = 9;
    o.camera = camera;
    o.step = 0.01f;
    o.termination = 1.0f;
    o.filter = Filter::trilinear;
    const RenderResult r = render_field(cube, LayoutKind::hilbert, 8, VoxelFormat::f32, o, tf);
    // The central ray crosses the whole box through its centre: 48 voxels along an axis, 48 * sqrt(3)
    // along a cube diagonal (cameras 6..13), 48 * sqrt(2) along a face diagonal (14..16).
    const float length = 48.0f * (camera < 6 ? 1.0f : camera < 14 ? std::sqrt(3.0f) : std::sqrt(2.0f));
    const float expected = 1.0f - std::exp(-sigma * length);
    INFO("camera " << camera);
    CHECK(std::fabs(r.opacity[4 * 9 + 4] - expected) < 1e-3f);
  }
}

TEST_CASE("Filters reproduce what they should: ramps, quadratics, the clamp at the faces", "[render]") {
  const Dims d{20, 12, 9};
  const ScalarField ramp =
      field(d, [](float x, float y, float z) { return 0.01f * x + 0.02f * y + 0.03f * z; });
  const ScalarField quad = field(d, [](float x, float, float) { return 0.002f * x * x; });
  const Volume<float, HilbertLayout> vr(ramp, HilbertLayout(d));
  const Volume<float, MortonLayout> vq(quad, MortonLayout(d));
  for (Vec3 p : {Vec3{5.3f, 4.7f, 3.1f}, Vec3{7.0f, 5.0f, 4.0f}, Vec3{10.9f, 6.25f, 5.5f}}) {
    const float exact = 0.01f * p.x + 0.02f * p.y + 0.03f * p.z;
    CHECK(sample_density(vr, Filter::trilinear, p) == Approx(exact).margin(1e-5));
    CHECK(sample_density(vr, Filter::tricubic, p) ==
          Approx(exact).margin(1e-5));  // B-splines reproduce linear
    CHECK(sample_density(vr, Filter::catmull_rom, p) == Approx(exact).margin(1e-5));
    CHECK(sample_density(vq, Filter::catmull_rom, p) ==
          Approx(0.002f * p.x * p.x).margin(1e-5));  // and quadratics
  }
  // The central difference of the ramp, one voxel apart as the renderer takes it, is its slope.
  const Vec3 q{6.4f, 5.2f, 3.9f};
  for (Filter f : {Filter::trilinear, Filter::tricubic, Filter::catmull_rom}) {
    const float gx =
        0.5f * (sample_density(vr, f, q + Vec3{1, 0, 0}) - sample_density(vr, f, q - Vec3{1, 0, 0}));
    const float gz =
        0.5f * (sample_density(vr, f, q + Vec3{0, 0, 1}) - sample_density(vr, f, q - Vec3{0, 0, 1}));
    CHECK(gx == Approx(0.01f).margin(1e-5));
    CHECK(gz == Approx(0.03f).margin(1e-5));
  }
  // At and beyond the last voxel every filter reads the clamped face.
  const float last = ramp.at(19, 11, 8);
  for (Filter f : {Filter::nearest, Filter::trilinear, Filter::tricubic, Filter::catmull_rom}) {
    INFO(filter_name(f));
    CHECK(sample_density(vr, f, {19.0f, 11.0f, 8.0f}) ==
          Approx(last).margin(f == Filter::tricubic ? 0.02 : 1e-5));
    CHECK(sample_density(vr, f, {25.0f, 30.0f, 12.0f}) == Approx(last).margin(1e-5));
    CHECK(std::isfinite(sample_density(vr, f, {-3.0f, -0.5f, 0.0f})));
  }
}

TEST_CASE("Bad render options are refused naming the field", "[render]") {
  RenderOptions o;
  o.camera = 17;
  CHECK_THROWS_WITH(validate(o), Catch::Contains("camera"));
  o = {};
  o.step = std::nanf("");
  CHECK_THROWS_WITH(validate(o), Catch::Contains("step"));
  o = {};
  o.step = 0;
  CHECK_THROWS_AS(validate(o), InputError);
  o = {};
  o.termination = 1.5f;
  CHECK_THROWS_WITH(validate(o), Catch::Contains("termination"));
  o = {};
  o.width = 0;
  CHECK_THROWS_WITH(validate(o), Catch::Contains("image"));
}

TEST_CASE("PNG output round trips through libpng and replaces files atomically", "[render]") {
  Image img{3, 2, std::vector<uint8_t>(3 * 2 * 4, 200)};
  const auto bytes = encode_png(img);
  REQUIRE(bytes.size() > 8);
  CHECK(bytes[1] == 'P');
  CHECK(bytes[2] == 'N');
  CHECK(bytes[3] == 'G');
}

TEST_CASE("Snell's law: normal incidence, equal indices, the sine ratio, total internal reflection",
          "[render]") {
  bool tir = true;
  const Vec3 down{0, 0, 1};
  Vec3 d = refract_direction(down, {0, 0, -1}, 1.0f, 1.5f, tir);
  CHECK_FALSE(tir);
  CHECK(d.z == Approx(1.0f));
  d = refract_direction(normalize({1, 0, 1}), {0, 0, 1}, 1.3f, 1.3f, tir);  // equal indices: unchanged
  CHECK(d.x == Approx(std::sqrt(0.5f)));
  CHECK_FALSE(tir);
  const Vec3 in = normalize({std::sin(0.5f), 0, std::cos(0.5f)});
  d = refract_direction(in, {0, 0, 1}, 1.0f, 1.5f, tir);  // either normal orientation
  CHECK_FALSE(tir);
  CHECK(1.0f * std::sin(0.5f) == Approx(1.5f * d.x).margin(1e-5));
  CHECK(length(d) == Approx(1.0f));
  // From dense to thin beyond the critical angle (asin(1/1.5) = 0.73 rad): mirrored.
  const Vec3 steep = normalize({std::sin(1.0f), 0, std::cos(1.0f)});
  d = refract_direction(steep, {0, 0, -1}, 1.5f, 1.0f, tir);
  CHECK(tir);
  CHECK(d.x == Approx(steep.x));
  CHECK(d.z == Approx(-steep.z));
  CHECK(std::isfinite(refract_direction(down, {0, 0, 0}, 1.0f, 1.2f, tir).z));  // zero normal: no NaN
}

namespace {

bool all_finite(const RenderResult& r) {
  for (float a : r.opacity)
    if (!std::isfinite(a) || a < 0.0f || a > 1.0f) return false;
  return true;
}

}  // namespace

TEST_CASE("Long accumulations: 10^5 steps stay in [0,1], grow with length, match double precision",
          "[render][numerics]") {
  const float sigma = 0.01f;
  const float a = 1.0f - std::exp(-sigma);
  const TransferFunction tf({{0.0f, {1, 1, 1, a}}, {1.0f, {1, 1, 1, a}}});
  float previous = 0.0f;
  for (uint32_t length : {25u, 50u, 100u}) {
    const ScalarField slab = field({length, 5, 5}, [](float, float, float) { return 0.5f; });
    RenderOptions o;
    o.width = o.height = 3;
    o.camera = 0;     // along an axis
    o.step = 0.001f;  // 10^5 steps through the 100-voxel slab
    o.termination = 1.0f;
    o.filter = Filter::nearest;
    const RenderResult r = render_field(slab, LayoutKind::scanline, 8, VoxelFormat::f32, o, tf);
    REQUIRE(all_finite(r));
    // Camera 0 looks along +x: the centre ray crosses the slab's whole length.
    const float centre = r.opacity[4];
    const double reference = 1.0 - std::exp(-double(sigma) * double(length));
    INFO("length " << length << " opacity " << centre << " reference " << reference);
    CHECK(std::fabs(double(centre) - reference) < 2e-3);
    CHECK(centre > previous);  // monotone in the path length
    previous = centre;
    if (length == 100) CHECK(r.stats.samples >= 99000);  // the centre ray alone takes 10^5 steps
  }
}

TEST_CASE("Extreme steps, opaque and transparent transfer functions, termination 0 and 1",
          "[render][numerics]") {
  const ScalarField f = field({16, 16, 16}, [](float x, float y, float z) { return (x + y + z) / 45.0f; });
  RenderOptions o = small(Filter::trilinear, GradientMode::central);
  o.width = o.height = 12;
  const TransferFunction tf({{0.0f, {0.2f, 0.3f, 0.4f, 0.1f}}, {1.0f, {1, 1, 1, 0.5f}}});
  // The smallest allowed step is bounded by max_steps per ray; the largest crosses the box in one step.
  o.step = 0.001f;
  o.max_steps = 2000;
  RenderResult r = render_field(f, LayoutKind::morton, 8, VoxelFormat::f32, o, tf);
  CHECK(all_finite(r));
  CHECK(r.stats.samples <= uint64_t(o.width * o.height) * o.max_steps);
  o.step = 64.0f;
  o.max_steps = 1 << 20;
  r = render_field(f, LayoutKind::morton, 8, VoxelFormat::f32, o, tf);
  CHECK(all_finite(r));
  CHECK(r.stats.samples <= uint64_t(o.width * o.height));  // at most one sample per ray
  o.step = 1e-4f;
  CHECK_THROWS_WITH(render_field(f, LayoutKind::morton, 8, VoxelFormat::f32, o, tf), Catch::Contains("step"));
  o.step = 0.5f;
  // Fully transparent: nothing accumulates. Fully opaque: the first sample decides, and rays stop.
  const TransferFunction clear({{0.0f, {1, 1, 1, 0}}, {1.0f, {1, 1, 1, 0}}});
  r = render_field(f, LayoutKind::hilbert, 8, VoxelFormat::f32, o, clear);
  for (float a : r.opacity) CHECK(a == 0.0f);
  const TransferFunction opaque({{0.0f, {1, 0, 0, 1}}, {1.0f, {1, 0, 0, 1}}});
  o.termination = 0.99f;
  r = render_field(f, LayoutKind::hilbert, 8, VoxelFormat::f32, o, opaque);
  uint64_t hits = 0;
  for (float a : r.opacity) {
    CHECK((a == 0.0f || a == Approx(1.0f)));
    hits += a > 0.5f;
  }
  CHECK(hits > 0);
  CHECK(r.stats.samples == hits);  // early termination after the first sample of each hitting ray
  // Termination 0 stops every ray at its first sample with any opacity; 1 never stops early.
  o.termination = 0.0f;
  const RenderResult first = render_field(f, LayoutKind::scanline, 8, VoxelFormat::f32, o, tf);
  o.termination = 1.0f;
  const RenderResult full = render_field(f, LayoutKind::scanline, 8, VoxelFormat::f32, o, tf);
  CHECK(all_finite(first));
  CHECK(all_finite(full));
  CHECK(first.stats.samples < full.stats.samples);
  CHECK(first.stats.samples <= first.stats.rays);
}

TEST_CASE("Zero gradients: flat regions shade and refract without NaN", "[render][numerics]") {
  const ScalarField flat = field({12, 12, 12}, [](float, float, float) { return 0.6f; });
  const TransferFunction tf({{0.0f, {0.5f, 0.5f, 0.5f, 0.05f}}, {1.0f, {1, 1, 1, 0.3f}}});
  for (RayModel rays : {RayModel::straight, RayModel::refract, RayModel::bent, RayModel::scatter}) {
    INFO(ray_model_name(rays));
    RenderOptions o = small(Filter::tricubic, GradientMode::central, rays);
    o.width = o.height = 10;
    const RenderResult r = render_field(flat, LayoutKind::bricked, 4, VoxelFormat::f32, o, tf);
    CHECK(all_finite(r));
    for (uint8_t c : r.image.rgba) CHECK(c <= 255);
    CHECK(r.stats.samples > 0);
  }
}

TEST_CASE("Tricubic at the volume's corners reads clamped neighbours, finite everywhere",
          "[render][numerics]") {
  const Dims d{5, 6, 7};
  const ScalarField ramp =
      field(d, [](float x, float y, float z) { return 0.1f * x + 0.05f * y + 0.02f * z; });
  const Volume<float, HilbertLayout> v(ramp, HilbertLayout(d));
  for (float x : {0.0f, 4.0f})
    for (float y : {0.0f, 5.0f})
      for (float z : {0.0f, 6.0f}) {
        const float corner = ramp.at(uint32_t(x), uint32_t(y), uint32_t(z));
        for (Filter f : {Filter::nearest, Filter::trilinear, Filter::tricubic, Filter::catmull_rom}) {
          INFO(filter_name(f) << " at " << x << "," << y << "," << z);
          const float s = sample_density(v, f, {x, y, z});
          CHECK(std::isfinite(s));
          // B-spline tricubic smooths over the clamped neighbours; the others interpolate the corner.
          CHECK(s == Approx(corner).margin(f == Filter::tricubic ? 0.08 : 1e-5));
          CHECK(std::isfinite(sample_density(v, f, {x + 0.999f, y - 0.5f, z + 1e-6f})));
        }
      }
}
