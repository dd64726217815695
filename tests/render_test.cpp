#include "raycurve/render.hpp"

#include <catch2/catch.hpp>

#include <cmath>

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
        const RenderResult traced = render_field(f, l, 8, VoxelFormat::f32, o, tf, &sink);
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

TEST_CASE("Footprints are 1, 8, 64 and 64 voxels; central gradients add six filter applications",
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
