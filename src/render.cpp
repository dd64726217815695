#include "raycurve/render.hpp"

#include <png.h>

#include <array>
#include <cstdlib>
#include <cstring>
#include <memory>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <mutex>
#include <thread>

#include "raycurve/error.hpp"
#include "raycurve/random.hpp"
#include "raycurve/report.hpp"
#include "raycurve/traced_loads.hpp"
#include "render_paths.hpp"
#include "render_wide.hpp"

namespace raycurve {

namespace detail {
namespace {
bool cpu_has_x86_64_v4() {
#if defined(__x86_64__) && !defined(__AVX512VL__)
  const char* chosen = std::getenv("RAYCURVE_KERNELS");
  if (chosen && std::strcmp(chosen, "build") == 0) return false;
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl") &&
         __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512dq") &&
         __builtin_cpu_supports("avx512cd");
#else
  return false;  // a build for such a CPU already is what render_wide.cpp would add
#endif
}
}  // namespace
const bool g_render_wide = cpu_has_x86_64_v4();
}  // namespace detail

const char* filter_name(Filter f) noexcept {
  switch (f) {
    case Filter::nearest:
      return "nearest";
    case Filter::trilinear:
      return "trilinear";
    case Filter::tricubic:
      return "tricubic";
    case Filter::catmull_rom:
      return "catmull-rom";
  }
  return "?";
}
const char* gradient_name(GradientMode g) noexcept {
  switch (g) {
    case GradientMode::none:
      return "none";
    case GradientMode::central:
      return "central";
    case GradientMode::precomputed:
      return "precomputed";
  }
  return "?";
}
const char* ray_model_name(RayModel r) noexcept {
  switch (r) {
    case RayModel::straight:
      return "straight";
    case RayModel::bent:
      return "bent";
    case RayModel::scatter:
      return "scatter";
    case RayModel::refract:
      return "refract";
  }
  return "?";
}
bool parse_filter(const std::string& s, Filter& f) noexcept {
  for (Filter x : {Filter::nearest, Filter::trilinear, Filter::tricubic, Filter::catmull_rom})
    if (s == filter_name(x)) return f = x, true;
  return false;
}
bool parse_gradient(const std::string& s, GradientMode& g) noexcept {
  for (GradientMode x : {GradientMode::none, GradientMode::central, GradientMode::precomputed})
    if (s == gradient_name(x)) return g = x, true;
  return false;
}
bool parse_ray_model(const std::string& s, RayModel& r) noexcept {
  for (RayModel x : {RayModel::straight, RayModel::bent, RayModel::scatter, RayModel::refract})
    if (s == ray_model_name(x)) return r = x, true;
  return false;
}
const char* trace_scope_name(TraceScope s) noexcept {
  return s == TraceScope::all ? "all" : "voxels";
}
bool parse_trace_scope(std::string_view name, TraceScope& out) noexcept {
  for (TraceScope s : {TraceScope::all, TraceScope::voxels})
    if (name == trace_scope_name(s)) return out = s, true;
  return false;
}
int filter_taps(Filter f) noexcept {
  return f == Filter::nearest ? 1 : f == Filter::trilinear ? 8 : 64;
}

void validate(const RenderOptions& o) {
  auto bad = [](const std::string& field, const std::string& want) {
    throw InputError(field + ": expected " + want);
  };
  if (o.camera < 0 || o.camera >= kCameraCount) bad("camera", "0..16");
  if (o.width < 1 || o.width > 16384 || o.height < 1 || o.height > 16384)
    bad("image", "1..16384 pixels per side");
  if (!(o.step >= 1e-3f && o.step <= 64.0f)) bad("step", "a number of voxels in [0.001, 64]");
  if (!(o.termination >= 0.0f && o.termination <= 1.0f)) bad("termination", "an opacity in [0, 1]");
  if (!(o.bend_degrees >= 0.0f && o.bend_degrees <= 45.0f)) bad("bend", "degrees in [0, 45]");
  if (o.scatter_every < 1) bad("scatter", "at least 1 step between direction changes");
  if (o.threads < 1 || o.threads > 1024) bad("threads", "1..1024");
  if (o.max_steps < 1) bad("max_steps", "at least 1");
}

Vec3 refract_direction(Vec3 dir, Vec3 normal, float n1, float n2, bool& total_internal) {
  total_internal = false;
  if (n1 == n2 || dot(normal, normal) == 0.0f) return dir;
  Vec3 n = normalize(normal);
  float cosi = -dot(n, dir);
  if (cosi < 0) {  // face the normal against the ray
    n = -n;
    cosi = -cosi;
  }
  const float eta = n1 / n2;
  const float k = 1.0f - eta * eta * (1.0f - cosi * cosi);
  if (k < 0.0f) {
    total_internal = true;
    return normalize(dir + n * (2.0f * cosi));
  }
  return normalize(dir * eta + n * (eta * cosi - std::sqrt(k)));
}

namespace {

// The taps of each filter application, addressed as each of several layouts stores the voxels and handed
// to that layout's sink a buffer at a time.
class TapFanOut {
 public:
  TapFanOut(std::span<const LayoutTrace> traces, uint32_t voxel_bytes) {
    for (const LayoutTrace& t : traces) {
      if (!t.layout || !t.sink) throw InputError("render_fanned: a trace without a layout or a sink");
      t.layout->visit([&](const auto& l) {
        lanes_.push_back(std::make_unique<Lane<std::decay_t<decltype(l)>>>(l, t.base, voxel_bytes, t.sink));
      });
    }
  }
  template <int N>
  void taps(const Taps<N>& t) {
    for (const auto& lane : lanes_) lane->take(t);
  }
  void flush() {
    for (const auto& lane : lanes_) lane->flush();
  }

 private:
  struct AnyLane {
    virtual ~AnyLane() = default;
    virtual void take(const Taps<1>&) = 0;
    virtual void take(const Taps<2>&) = 0;
    virtual void take(const Taps<4>&) = 0;
    virtual void flush() = 0;
  };
  template <class L>
  struct Lane final : AnyLane {
    Lane(const L& l, uint64_t b, uint32_t bytes, sim::AccessSink* s)
        : layout(l), base(b), voxel_bytes(bytes), sink(s) {}
    template <int N>
    void add(const Taps<N>& t) {
      constexpr int kCount = N * N * N;
      uint64_t off[kCount];
      if constexpr (N == 1)
        off[0] = layout.offset(t.x[0], t.y[0], t.z[0]);
      else
        layout.template footprint<N>(t, off);
      for (int i = 0; i < kCount; ++i) buffer[count + size_t(i)] = base + off[i] * voxel_bytes;
      count += kCount;
      if (count > kBuffer - 64) flush();
    }
    void take(const Taps<1>& t) override { add(t); }
    void take(const Taps<2>& t) override { add(t); }
    void take(const Taps<4>& t) override { add(t); }
    void flush() override {
      if (count) sink->reads(buffer, count, voxel_bytes);
      count = 0;
    }
    static constexpr size_t kBuffer = 512;
    const L layout;
    const uint64_t base;
    const uint32_t voxel_bytes;
    sim::AccessSink* const sink;
    size_t count = 0;
    uint64_t buffer[kBuffer];
  };
  std::vector<std::unique_ptr<AnyLane>> lanes_;
};

// Plain loads that hand each filter application's taps to a TapFanOut.
struct FannedLoads : PlainLoads {
  TapFanOut* fan;
  template <int N>
  void taps(const Taps<N>& t) const {
    fan->taps(t);
  }
};

}  // namespace

template <class V, class L>
RenderResult render_fanned(const Volume<V, L>& volume, const RenderOptions& options,
                           const TransferFunction& tf, std::span<const LayoutTrace> traces) {
  for (const LayoutTrace& t : traces)
    if (t.layout && !(t.layout->dims() == volume.dims()))
      throw InputError(std::string("render_fanned: the ") + t.layout->name() +
                       " layout's dims differ from the volume's");
  TapFanOut fan(traces, uint32_t(sizeof(V)));
  RenderResult r = render_impl(volume, options, tf, FannedLoads{{}, &fan}, 1);
  fan.flush();
  return r;
}

template <class V, class L>
RenderResult render_volume(const Volume<V, L>& volume, const RenderOptions& options,
                           const TransferFunction& tf, TraceSinks sinks) {
  if (sinks.all || sinks.voxels) {
    sim::LoadBatch batch(sinks.all, sinks.voxels, uint32_t(sizeof(V)));
    RenderResult r = render_impl(volume, options, tf, TracedLoads{&batch}, 1);
    batch.flush();
    return r;
  }
  if (detail::g_render_wide) return detail::render_native_wide(volume, options, tf);
  return render_impl(volume, options, tf, PlainLoads{}, options.threads);
}

RenderResult render_field(const ScalarField& field, LayoutKind layout, uint32_t brick, VoxelFormat format,
                          const RenderOptions& options, const TransferFunction& tf, TraceSinks sinks) {
  validate(options);
  const Layout any = Layout::make(layout, field.dims, brick);
  return any.visit([&](const auto& l) {
    using L = std::decay_t<decltype(l)>;
    switch (format) {
      case VoxelFormat::u8:
        return render_volume(Volume<uint8_t, L>(field, l), options, tf, sinks);
      case VoxelFormat::u16:
        return render_volume(Volume<uint16_t, L>(field, l), options, tf, sinks);
      case VoxelFormat::f32:
        return render_volume(Volume<float, L>(field, l), options, tf, sinks);
      case VoxelFormat::rgba32f:
        return render_volume(Volume<Rgba32f, L>(field, l), options, tf, sinks);
    }
    throw InputError("unknown voxel format");
  });
}

template <class L>
float sample_density(const Volume<float, L>& volume, Filter filter, Vec3 p) {
  RenderStats st;
  PlainLoads mem;
  Sampler<float, L, PlainLoads> s(volume, mem, st);
  return s.template filter<false>(filter, p).value;
}

#define RAYCURVE_RENDER_INSTANCES(L)                                                    \
  template RenderResult render_volume(const Volume<uint8_t, L>&, const RenderOptions&,  \
                                      const TransferFunction&, TraceSinks);             \
  template RenderResult render_volume(const Volume<uint16_t, L>&, const RenderOptions&, \
                                      const TransferFunction&, TraceSinks);             \
  template RenderResult render_volume(const Volume<float, L>&, const RenderOptions&,    \
                                      const TransferFunction&, TraceSinks);             \
  template RenderResult render_volume(const Volume<Rgba32f, L>&, const RenderOptions&,  \
                                      const TransferFunction&, TraceSinks);             \
  template float sample_density(const Volume<float, L>&, Filter, Vec3);                 \
  template RenderResult render_fanned(const Volume<float, L>&, const RenderOptions&,    \
                                      const TransferFunction&, std::span<const LayoutTrace>);
RAYCURVE_RENDER_INSTANCES(ScanlineLayout)
RAYCURVE_RENDER_INSTANCES(MortonLayout)
RAYCURVE_RENDER_INSTANCES(HilbertLayout)
RAYCURVE_RENDER_INSTANCES(BrickedLayout)
#undef RAYCURVE_RENDER_INSTANCES

std::vector<uint8_t> encode_png(const Image& image) {
  png_image img;
  std::memset(&img, 0, sizeof img);
  img.version = PNG_IMAGE_VERSION;
  img.width = png_uint_32(image.width);
  img.height = png_uint_32(image.height);
  img.format = PNG_FORMAT_RGBA;
  png_alloc_size_t size = 0;
  if (!png_image_write_to_memory(&img, nullptr, &size, 0, image.rgba.data(), 0, nullptr))
    throw InputError(std::string("PNG encoding failed: ") + img.message);
  std::vector<uint8_t> out(size);
  if (!png_image_write_to_memory(&img, out.data(), &size, 0, image.rgba.data(), 0, nullptr))
    throw InputError(std::string("PNG encoding failed: ") + img.message);
  out.resize(size);
  return out;
}

void write_png(const Image& image, const std::string& path) {
  const std::vector<uint8_t> bytes = encode_png(image);
  write_file_atomically(path, std::string(bytes.begin(), bytes.end()));
}

}  // namespace raycurve
