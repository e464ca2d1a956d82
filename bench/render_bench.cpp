// Offscreen render throughput (llvmpipe through OSMesa) in camera-frames per
// second (items_per_second): a procedural skinned body (built-in humanoid,
// 3200 vertices) + 40 marker spheres, re-posed and re-uploaded every frame,
// read back as 8-bit grey; beside the floor, a bare clear + read-back of the
// same framebuffer (grey, and RGBA). Modes: 0 plain, 1 4x MSAA, 2 4x4 supersampling.
//   build/bin/mocap_bench --benchmark_filter=Render
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>
#include <memory>

#include "data/kinematics.h"
#include "data/model_files.h"
#include "data/procedural_body.h"
#include "playback/camera_view.h"
#include "playback/gl_context.h"
#include "playback/render_target.h"
#include "playback/renderer.h"
#include "playback/skinning.h"

namespace mocap {
namespace {

GlContext* Context() {
  // Initialised from Create's result: destroyed before Mesa's exit handlers run (gl_context.h).
  static std::unique_ptr<GlContext> context = [] {
    std::unique_ptr<GlContext> c;
    const Status status = GlContext::Create(16, 16, &c);
    if (!status.ok()) std::fprintf(stderr, "%s\n", status.message().c_str());
    return c;
  }();
  return context.get();
}

struct Frame {
  Camera camera;
  GlCamera gl_camera;
  RenderTarget target;
  std::vector<unsigned char> grey;
};

bool MakeFrame(benchmark::State& state, Frame* f) {
  if (Context() == nullptr || !Context()->MakeCurrent().ok()) {
    state.SkipWithError("no OpenGL context");
    return false;
  }
  const int width = static_cast<int>(state.range(0)), height = static_cast<int>(state.range(1));
  const int mode = static_cast<int>(state.range(2));
  f->camera.name = "bench";
  f->camera.width = width;
  f->camera.height = height;
  const double focal = 0.9 * width;
  f->camera.K << focal, 0, (width - 1) / 2.0, 0, focal, (height - 1) / 2.0, 0, 0, 1;
  f->camera.cam_from_world = CamFromWorldLookAt(Eigen::Vector3d(0.8, 1.3, 2.8), Eigen::Vector3d(0, 0.9, 0));
  RenderTargetOptions o;
  o.width = width;
  o.height = height;
  o.msaa_samples = mode == 1 ? 4 : 0;
  o.supersample = mode == 2 ? 4 : 1;
  if (!MakeGlCamera(f->camera, 0.1, 20, &f->gl_camera).ok() || !f->target.Create(o).ok()) {
    state.SkipWithError("render target");
    return false;
  }
  f->grey.resize(static_cast<size_t>(width) * height);
  state.SetLabel(mode == 0 ? "plain" : mode == 1 ? "msaa4" : "ss4x4");
  return true;
}

void BM_RenderBodyAndMarkers(benchmark::State& state) {
  Frame f;
  if (!MakeFrame(state, &f)) return;
  Skeleton skeleton;
  SkinnedMesh body;
  Renderer renderer;
  GpuSkinnedMesh gpu_body;
  SphereBatch markers;
  if (!LoadBuiltinSkeleton(&skeleton).ok() || !BuildProceduralBody(skeleton, {}, &body).ok() ||
      !renderer.Create().ok() || !gpu_body.Upload(body, skeleton.num_joints()).ok() || !markers.Create().ok()) {
    state.SkipWithError("scene set-up");
    return;
  }
  const int n = skeleton.num_joints();
  std::vector<Eigen::Quaterniond> rotations(n);
  std::vector<Eigen::Vector3d> translations(n);
  std::vector<Rigid3d> world_from_joint(n);
  std::vector<Eigen::Matrix4f> skin;
  std::vector<SphereInstance> spheres(40);
  int frame = 0;
  for (auto _ : state) {
    // A new pose each frame: every joint swings a little.
    const double phase = 0.1 * frame++;
    for (int j = 0; j < n; ++j) {
      rotations[j] = skeleton.joints[j].rest_rotation *
                     Eigen::Quaterniond(Eigen::AngleAxisd(0.2 * std::sin(phase + j), Eigen::Vector3d::UnitX()));
      translations[j] = skeleton.joints[j].rest_translation;
    }
    ForwardKinematics<double>(skeleton, rotations.data(), translations.data(), world_from_joint.data());
    ComputeSkinMatrices(world_from_joint, body, &skin);
    for (int i = 0; i < 40; ++i) {
      const Eigen::Vector3d p = world_from_joint[i % n] * Eigen::Vector3d(0.04, 0.02, 0.05);
      spheres[i].center_in_world = {static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())};
      spheres[i].radius = 0.007f;
    }
    if (!markers.Update(spheres).ok()) state.SkipWithError("markers");
    f.target.Begin(Eigen::Vector4f(0, 0, 0, 1));
    Shading dark;
    dark.color = Eigen::Vector4f(0.2f, 0.2f, 0.2f, 1);
    if (!renderer.DrawSkinned(f.gl_camera, gpu_body, skin, dark).ok()) state.SkipWithError("draw");
    Shading flat;
    flat.lit = false;
    renderer.DrawSpheres(f.gl_camera, markers, flat);
    if (!f.target.ReadGrey(f.grey.data(), f.grey.size()).ok()) state.SkipWithError("read-back");
    benchmark::DoNotOptimize(f.grey.data());
  }
  state.SetItemsProcessed(state.iterations());
}

// The floor: the same framebuffer cleared, resolved/filtered and read back, nothing drawn.
void BM_RenderClearReadbackFloor(benchmark::State& state) {
  Frame f;
  if (!MakeFrame(state, &f)) return;
  for (auto _ : state) {
    f.target.Begin(Eigen::Vector4f(0, 0, 0, 1));
    if (!f.target.ReadGrey(f.grey.data(), f.grey.size()).ok()) state.SkipWithError("read-back");
    benchmark::DoNotOptimize(f.grey.data());
  }
  state.SetItemsProcessed(state.iterations());
}

// The same floor read back as RGBA8 (no grey conversion pass when not supersampled).
void BM_RenderClearReadbackRgbaFloor(benchmark::State& state) {
  Frame f;
  if (!MakeFrame(state, &f)) return;
  std::vector<unsigned char> rgba(f.grey.size() * 4);
  for (auto _ : state) {
    f.target.Begin(Eigen::Vector4f(0, 0, 0, 1));
    if (!f.target.ReadRgba(rgba.data(), rgba.size()).ok()) state.SkipWithError("read-back");
    benchmark::DoNotOptimize(rgba.data());
  }
  state.SetItemsProcessed(state.iterations());
}

void Sizes(benchmark::internal::Benchmark* b) {
  for (int mode : {0, 1, 2}) {
    b->Args({640, 480, mode});
    b->Args({1280, 1024, mode});
  }
  b->ArgNames({"w", "h", "mode"})->Unit(benchmark::kMillisecond)->UseRealTime();
}

BENCHMARK(BM_RenderBodyAndMarkers)->Apply(Sizes);
BENCHMARK(BM_RenderClearReadbackFloor)->Apply(Sizes);
BENCHMARK(BM_RenderClearReadbackRgbaFloor)->Apply(Sizes);

}  // namespace
}  // namespace mocap
