// The raycaster, written once, run on any voxel format, any layout and either memory policy:
//   PlainLoads    plain loads (for timing and hardware counters);
//   TracedLoads   every load also goes to an AccessSink (a simulator hierarchy or a trace writer): the voxels
//                 and the lookups made to find and shade them (loads.hpp), or the voxels alone.
// The image never depends on the layout or the policy: positions, taps and arithmetic are the same, only
// the storage offsets differ.
//
// Sampling: voxel centres sit at integer coordinates; a sample position is clamped per tap to the volume
// (clamp-to-edge), so positions at and beyond the last voxel read the last voxel. Filters: nearest (1
// voxel), trilinear (2^3), tricubic B-spline (4^3) and Catmull-Rom (4^3). Gradients: none; central
// differences of six more filter applications one voxel apart (the enlarged footprint the thesis
// measured), at every sample; or precomputed (rgba32f), interpolated from the same voxels. Phong shading
// with a headlight when there is a gradient; a zero gradient leaves the sample unshaded.
//
// Rays: straight; bent (each step turns the direction by a fixed angle towards -y, like refraction in a
// graded medium); scatter (every k steps a new direction, drawn from a generator seeded per ray); refract
// (Snell's law wherever the refractive index n = 1 + 0.5 density changes between samples, the interface
// normal from the density gradient, total internal reflection where Snell has no solution). Front-to-
// back compositing with the transfer function's opacity corrected for the step, early termination at an
// opacity threshold, and at most max_steps samples per ray.
//
// Counts (samples, filter applications, voxel fetches) are part of the result and equal across layouts.
// Multi-threaded over 16x16 tiles; the image is the same for any thread count. Traced renders run on one
// thread (a sink sees one ordered stream).
#pragma once

#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include "raycurve/camera.hpp"
#include "raycurve/loads.hpp"
#include "raycurve/sim/hierarchy.hpp"
#include "raycurve/transfer.hpp"
#include "raycurve/volume.hpp"

namespace raycurve {

enum class Filter { nearest, trilinear, tricubic, catmull_rom };
enum class GradientMode { none, central, precomputed };
enum class RayModel { straight, bent, scatter, refract };

const char* filter_name(Filter f) noexcept;
const char* gradient_name(GradientMode g) noexcept;
const char* ray_model_name(RayModel r) noexcept;
bool parse_filter(const std::string& s, Filter& f) noexcept;
bool parse_gradient(const std::string& s, GradientMode& g) noexcept;
bool parse_ray_model(const std::string& s, RayModel& r) noexcept;
int filter_taps(Filter f) noexcept;  // voxels per filter application: 1, 8, 64, 64

// How far a render has come. Tiles differ in cost (an empty corner's rays miss the volume; a tile across
// its middle samples all the way through it), so the work is counted too: each pixel's samples along a
// straight ray clipped to the volume, capped at the steps a ray may take, plus one for the ray itself.
// That is exact for straight rays that are not stopped early by their opacity, and an estimate for the
// rest; it is what a progress line's time left should be paced by, not the tiles.
struct RenderProgress {
  size_t tiles_done = 0, tiles = 0;  // finished by all threads, and the image's count
  uint64_t work_done = 0, work = 0;  // the finished tiles' expected work, and the image's
};

struct RenderOptions {
  Filter filter = Filter::trilinear;
  GradientMode gradient = GradientMode::none;
  RayModel rays = RayModel::straight;
  Projection projection = Projection::orthographic;
  int camera = 0;  // 0..16
  int width = 128, height = 128;
  float step = 0.5f;          // voxels
  float termination = 0.99f;  // stop a ray once its opacity reaches this (0..1)
  float bend_degrees = 0.5f;  // bent rays: turn per step
  int scatter_every = 8;      // scatter rays: steps between direction changes
  uint64_t seed = 1;
  int threads = 1;
  uint64_t max_steps = 1 << 20;  // per ray
  // Called after each tile (16x16 pixels), for a progress line, by the thread that finished it, one call
  // at a time (the threads wait for each other's); never when empty.
  std::function<void(const RenderProgress&)> progress;
};

struct RenderStats {
  uint64_t rays = 0, samples = 0, filter_applications = 0, voxel_fetches = 0;
  RenderStats& operator+=(const RenderStats& o) {
    rays += o.rays;
    samples += o.samples;
    filter_applications += o.filter_applications;
    voxel_fetches += o.voxel_fetches;
    return *this;
  }
  bool operator==(const RenderStats&) const = default;
};

struct Image {
  int width = 0, height = 0;
  std::vector<uint8_t> rgba;  // 8 bits per channel, row-major, top row first
};

struct RenderResult {
  Image image;
  RenderStats stats;
  std::vector<float> opacity;  // accumulated opacity per pixel, unquantised (for analytic checks)
};

// Checks options (InputError naming the field and the expected range).
void validate(const RenderOptions& o);

// Where a traced render's loads go, at their real addresses and in program order: every load (what the
// native render reads: voxels and lookups), and the voxel loads alone. Either may be null; with both
// null the render is native (plain loads, options.threads threads).
struct TraceSinks {
  sim::AccessSink* all = nullptr;
  sim::AccessSink* voxels = nullptr;
};
inline TraceSinks trace_into(sim::AccessSink* sink, TraceScope scope = TraceScope::all) {
  return scope == TraceScope::all ? TraceSinks{sink, nullptr} : TraceSinks{nullptr, sink};
}

// Stores the field in the layout and format and renders it, traced where a sink is given. The volume is
// built on each call: callers that render many times use render_volume.
RenderResult render_field(const ScalarField& field, LayoutKind layout, uint32_t brick, VoxelFormat format,
                          const RenderOptions& options, const TransferFunction& tf, TraceSinks sinks = {});

// The same on a stored volume (any format, any layout); instantiated in render.cpp.
template <class V, class L>
RenderResult render_volume(const Volume<V, L>& volume, const RenderOptions& options,
                           const TransferFunction& tf, TraceSinks sinks = {});

// One render traced as several layouts store the volume: each filter application's voxel taps go, as
// layout i would address them (traces[i].base + offset * sizeof(V)), to traces[i].sink, in program order.
// Positions, taps and their order do not depend on the layout, so each sink sees exactly what
// render_volume on that layout's volume at that base, traced with TraceScope::voxels, gives it (render_test
// holds the two equal): the thesis sweep renders each configuration once for all its layouts. The
// render itself reads `volume`; every layout must have its dims. Runs on one thread.
struct LayoutTrace {
  const Layout* layout;
  uint64_t base;  // the address of the layout's voxel storage
  sim::AccessSink* sink;
};
template <class V, class L>
RenderResult render_fanned(const Volume<V, L>& volume, const RenderOptions& options,
                           const TransferFunction& tf, std::span<const LayoutTrace> traces);

// Snell's law: the direction after crossing from index n1 into n2 at an interface with unit normal
// `normal` (either orientation). Sets total_internal and returns the mirror direction when there is no
// refracted ray. Equal indices leave the direction as it is.
Vec3 refract_direction(Vec3 dir, Vec3 normal, float n1, float n2, bool& total_internal);

// One filter application at p (voxel coordinates) on a float volume: the reconstruction the renderer uses.
template <class L>
float sample_density(const Volume<float, L>& volume, Filter filter, Vec3 p);

// PNG, 8-bit RGBA, written atomically (InputError on failure, the previous file kept).
void write_png(const Image& image, const std::string& path);
std::vector<uint8_t> encode_png(const Image& image);

}  // namespace raycurve
