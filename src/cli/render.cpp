// raycurve render: one image of a scene or volume file, in a chosen layout and voxel format, with a filter,
// gradient mode and ray model; prints what it fetched; optionally writes the trace of its loads (din or
// binary): every load the native render makes, or the voxels alone (--trace-scope).
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <optional>
#include <string>

#include "cli.hpp"
#include "raycurve/error.hpp"
#include "raycurve/render.hpp"
#include "raycurve/report.hpp"
#include "raycurve/sim/trace.hpp"
#include "raycurve/volume_io.hpp"

namespace raycurve::cli {

namespace {

struct RenderArgs {
  std::string scene, volume, layout = "scanline", brick = "8", voxel = "f32", filter = "trilinear",
                             gradient = "none", rays = "straight", camera = "0", image = "256,256",
                             step = "0.5", seed = "1", threads = "1", tf, trace, trace_format, trace_scope,
                             out, projection = "orthographic", termination = "0.99", dims, type;
  bool brick_given = false, seed_given = false;
};

// The render the options ask for, every option checked before the volume is loaded.
struct RenderPlan {
  RenderOptions o;
  LayoutKind layout = LayoutKind::scanline;
  uint32_t brick = 0;
  VoxelFormat format = VoxelFormat::f32;
  TraceScope scope = TraceScope::all;
};

RenderPlan render_plan(const RenderArgs& a) {
  RenderPlan plan;
  RenderOptions& o = plan.o;
  if (a.scene.empty() == a.volume.empty())
    throw UsageError("give --scene brain|engine|vessels or --volume PATH");
  if (a.out.empty()) throw UsageError("--out IMAGE.png is required");
  const auto layout = parse_layout_kind(a.layout);
  if (!layout)
    throw UsageError("--layout: unknown layout '" + a.layout +
                     "' (expected scanline, morton, hilbert or bricked)");
  const uint32_t brick = uint32_t(parse_uint(a.brick, "--brick", 1, 1u << 21));
  if ((brick & (brick - 1)) != 0) throw UsageError("--brick: " + a.brick + " is not a power of two");
  const auto format = parse_voxel_format(a.voxel);
  if (!format) throw UsageError("--voxel: '" + a.voxel + "' (expected u8, u16, f32 or rgba32f)");
  if (!parse_filter(a.filter, o.filter))
    throw UsageError("--filter: '" + a.filter + "' (expected nearest, trilinear, tricubic or catmull-rom)");
  if (!parse_gradient(a.gradient, o.gradient))
    throw UsageError("--gradient: '" + a.gradient + "' (expected none, central or precomputed)");
  if (!parse_ray_model(a.rays, o.rays))
    throw UsageError("--rays: '" + a.rays + "' (expected straight, bent, scatter or refract)");
  if (o.gradient == GradientMode::precomputed && *format != VoxelFormat::rgba32f)
    throw UsageError("--gradient precomputed needs --voxel rgba32f");
  if (a.projection == "orthographic")
    o.projection = Projection::orthographic;
  else if (a.projection == "perspective")
    o.projection = Projection::perspective;
  else
    throw UsageError("--projection: '" + a.projection + "' (expected orthographic or perspective)");
  o.camera = int(parse_uint(a.camera, "--camera", 0, kCameraCount - 1));
  parse_image(a.image, 16384, &o.width, &o.height);
  o.step = parse_float(a.step, "--step", 0.001f, 64.0f);
  o.termination = parse_float(a.termination, "--termination", 0.0f, 1.0f);
  o.seed = parse_uint(a.seed, "--seed", 0, UINT64_MAX);
  o.threads = int(parse_uint(a.threads, "--threads", 1, 1024));
  // An option that would change nothing here is refused, not ignored.
  if (a.brick_given && *layout != LayoutKind::bricked)
    throw UsageError("--brick applies to --layout bricked, not " + a.layout);
  if (a.seed_given && o.rays != RayModel::scatter)
    throw UsageError("--seed applies to --rays scatter, the only random rays, not " + a.rays);
  if (!a.trace_format.empty() && a.trace.empty()) throw UsageError("--trace-format needs --trace FILE");
  if (!a.trace_scope.empty() && a.trace.empty()) throw UsageError("--trace-scope needs --trace FILE");
  TraceScope scope = TraceScope::all;
  if (!a.trace_scope.empty() && !parse_trace_scope(a.trace_scope, scope))
    throw UsageError("--trace-scope: '" + a.trace_scope + "' (expected all or voxels)");
  if (o.threads > 1 && !a.trace.empty())
    throw UsageError("--threads " + a.threads + ": a traced render runs on one thread, its fetches in order");
  if ((!a.dims.empty() || !a.type.empty()) && !a.volume.ends_with(".raw"))
    throw UsageError("--dims and --type apply to a raw --volume (a .raw file), which names no dims or type");

  plan.layout = *layout;
  plan.brick = brick;
  plan.format = *format;
  plan.scope = scope;
  return plan;
}

// The scene or volume file to render; `scene` is the scene's name, or "volume" for a file (its notes
// printed).
ScalarField render_field_of(const RenderArgs& a, std::string& scene) {
  ScalarField field;
  scene = a.scene;
  if (!a.scene.empty()) {
    if (a.scene != "brain" && a.scene != "engine" && a.scene != "vessels")
      throw UsageError("--scene: unknown scene '" + a.scene + "' (expected brain, engine or vessels)");
    field = load_scene(a.scene);
  } else {
    std::optional<RawSpec> raw;
    if (!a.dims.empty() || !a.type.empty()) {
      if (a.dims.empty() || a.type.empty()) throw UsageError("--dims and --type go together (for raw files)");
      RawSpec spec{parse_dims(a.dims, "--dims"), RawType::uint8};
      // --voxel's names; the raw file names' (uint8, uint16, float32) as well.
      if (a.type == "u8" || a.type == "uint8")
        spec.type = RawType::uint8;
      else if (a.type == "u16" || a.type == "uint16")
        spec.type = RawType::uint16;
      else if (a.type == "f32" || a.type == "float32")
        spec.type = RawType::float32;
      else
        throw UsageError("--type: '" + a.type + "' (expected u8, u16 or f32)");
      raw = spec;
    }
    field = load_volume(a.volume, raw);
    for (const std::string& note : field.notes) std::printf("note: %s\n", note.c_str());
    scene = "volume";
  }
  return field;
}

int run_render(const RenderArgs& a) {
  const RenderPlan plan = render_plan(a);
  RenderOptions o = plan.o;
  std::string scene;
  const ScalarField field = render_field_of(a, scene);
  const TransferFunction tf =
      a.tf.empty() ? TransferFunction::for_scene(scene) : TransferFunction::load(a.tf);
  // The trace streams into an AtomicFile, which takes its name only once the image is written too: a
  // failed render never leaves a half trace in place of a good one.
  const bool binary = a.trace_format.empty() ? a.trace.ends_with(".bin") : a.trace_format == "bin";
  if (!a.trace_format.empty() && a.trace_format != "din" && a.trace_format != "bin")
    throw UsageError("--trace-format: '" + a.trace_format + "' (expected din or bin)");
  std::optional<AtomicFile> trace_file;
  std::unique_ptr<sim::AccessSink> writer;
  if (!a.trace.empty()) {
    trace_file.emplace(a.trace);
    if (binary)
      writer = std::make_unique<sim::BinWriter>(trace_file->stream());
    else
      writer = std::make_unique<sim::DinWriter>(trace_file->stream());
  }
  Progress progress("render, tiles of 16x16 pixels");
  o.progress = [&progress](const RenderProgress& p) {
    progress.update(p.tiles_done, p.tiles, p.work ? double(p.work_done) / double(p.work) : 1.0);
  };
  const auto t0 = std::chrono::steady_clock::now();
  const RenderResult r =
      render_field(field, plan.layout, plan.brick, plan.format, o, tf, trace_into(writer.get(), plan.scope));
  progress.finish();
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  write_png(r.image, a.out);
  if (trace_file) {
    writer.reset();  // writes what it holds
    trace_file->commit();
  }
  std::printf("%s %ux%ux%u, %s %s, %s filter, %s gradient, %s rays, camera %d, %dx%d, step %g\n",
              field.name.c_str(), field.dims.x, field.dims.y, field.dims.z, layout_name(plan.layout),
              voxel_format_name(plan.format), filter_name(o.filter), gradient_name(o.gradient),
              ray_model_name(o.rays), o.camera, o.width, o.height, double(o.step));
  std::printf(
      "rays %llu, samples %llu, filter applications %llu, voxel fetches %llu, %.3f s (volume built and "
      "rendered)\n",
      static_cast<unsigned long long>(r.stats.rays), static_cast<unsigned long long>(r.stats.samples),
      static_cast<unsigned long long>(r.stats.filter_applications),
      static_cast<unsigned long long>(r.stats.voxel_fetches), seconds);
  const std::string traced =
      a.trace.empty()
          ? std::string()
          : ", trace: " + a.trace + " (" +
                (plan.scope == TraceScope::all ? "every load: voxels and lookups" : "voxel loads alone") +
                ")";
  std::printf("image: %s%s\n", a.out.c_str(), traced.c_str());
  return 0;
}

}  // namespace

void add_render(CLI::App& app, Action& action) {
  auto args = std::make_shared<RenderArgs>();
  CLI::App* sub =
      app.add_subcommand("render", "Render one image of a scene or volume and count what it fetched");
  sub->footer(
      "The image is identical for every layout, voxel storage order being the only difference; the counts "
      "of\n"
      "samples, filter applications and voxel fetches too. --trace writes every load of the render (one\n"
      "thread): the voxels and the lookups made to find and shade them (a curve layout's table, the Hilbert\n"
      "tables, the transfer function's table), or with --trace-scope voxels the voxels alone; as extended\n"
      "din for raycurve simulate or other simulators, or in raycurve's binary format (t.bin, or\n"
      "--trace-format bin): about 2.7 bytes an access instead of 17, and 3x faster to read.");
  sub->add_option("--scene", args->scene, "brain (the real UNC MR brain), engine or vessels")
      ->type_name("{brain,engine,vessels}");
  sub->add_option("--volume", args->volume, "A volume file: .den, .raw, .nrrd/.nhdr, .nii/.nii.gz")
      ->type_name("FILE");
  sub->add_option("--dims", args->dims,
                  "X,Y,Z of a raw file (else from its name, e.g. head_256x256x128_uint8.raw)")
      ->type_name("X,Y,Z");
  sub->add_option("--type", args->type,
                  "Voxel type of a raw file: u8, u16 or f32, as --voxel names them (uint8, uint16 and "
                  "float32, as file names do, also work)")
      ->type_name("{u8,u16,f32}");
  sub->add_option("--layout", args->layout, "scanline (default), morton, hilbert or bricked")
      ->type_name("{scanline,morton,hilbert,bricked}");
  sub->add_option("--brick", args->brick, "Brick side for bricked (default 8)")->type_name("SIDE");
  sub->add_option("--voxel", args->voxel, "u8, u16, f32 (default) or rgba32f (density + gradient)")
      ->type_name("{u8,u16,f32,rgba32f}");
  sub->add_option("--filter", args->filter, "nearest, trilinear (default), tricubic or catmull-rom")
      ->type_name("{nearest,trilinear,tricubic,catmull-rom}");
  sub->add_option("--gradient", args->gradient, "none (default), central or precomputed (rgba32f)")
      ->type_name("{none,central,precomputed}");
  sub->add_option("--rays", args->rays, "straight (default), bent, scatter or refract")
      ->type_name("{straight,bent,scatter,refract}");
  sub->add_option("--projection", args->projection, "orthographic (default) or perspective")
      ->type_name("{orthographic,perspective}");
  sub->add_option("--camera", args->camera, "View 0..16 (default 0)")->type_name("0..16");
  sub->add_option("--image", args->image, "W,H in pixels (default 256,256)")->type_name("W,H");
  sub->add_option("--step", args->step, "Sample spacing in voxels (default 0.5)")->type_name("VOXELS");
  sub->add_option("--termination", args->termination, "Early ray termination opacity 0..1 (default 0.99)")
      ->type_name("OPACITY");
  sub->add_option("--seed", args->seed, "Seed of scatter rays (default 1)")->type_name("N");
  sub->add_option("--threads", args->threads, "Threads (default 1; the image is the same for any count)")
      ->type_name("N");
  sub->add_option("--tf", args->tf, "Transfer function JSON {\"points\": [[density, r, g, b, a], ...]}")
      ->type_name("FILE");
  sub->add_option("--trace", args->trace,
                  "Write the render's loads to this file: extended din, or raycurve's binary format for a "
                  "name ending in .bin")
      ->type_name("FILE");
  sub->add_option("--trace-format", args->trace_format, "din or bin, whatever the --trace name")
      ->type_name("{din,bin}");
  sub->add_option("--trace-scope", args->trace_scope,
                  "all (default: every load the native render makes) or voxels (the voxel loads alone)")
      ->type_name("{all,voxels}");
  sub->add_option("--out", args->out, "The PNG image to write")->type_name("FILE")->required();
  sub->callback([args, sub, &action] {
    args->brick_given = sub->count("--brick") > 0;
    args->seed_given = sub->count("--seed") > 0;
    action = [args] { return run_render(*args); };
  });
}

}  // namespace raycurve::cli
