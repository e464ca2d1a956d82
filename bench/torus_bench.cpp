// The torus scene (`mocap play`) in frames per second (items_per_second) at
// 1280x720, software rendering (llvmpipe through OSMesa): engine steps for one
// 30 fps frame (two bouncing lights, the rolling ball, the character), the
// room (256 x 96 quads, per-pixel Phong with two point lights and procedural
// texture), the ball, light markers and the skinned pman (procedural capsule
// body), read back as RGBA; beside the floor, a bare clear + RGBA read-back of
// the same size. Threads: LP_NUM_THREADS (read once, at context creation).
//   LP_NUM_THREADS=2 build/bin/mocap_bench --benchmark_filter=Torus
#include <benchmark/benchmark.h>

#include <cstdio>
#include <memory>

#include "data/pman.h"
#include "playback/gl_context.h"
#include "playback/render_target.h"
#include "playback/torus_scene.h"

namespace mocap {
namespace {

GlContext* TorusBenchContext() {
  static std::unique_ptr<GlContext> context = [] {
    std::unique_ptr<GlContext> c;
    const Status status = GlContext::Create(16, 16, &c);
    if (!status.ok()) std::fprintf(stderr, "%s\n", status.message().c_str());
    return c;
  }();
  return context.get();
}

void BM_TorusFrame(benchmark::State& state) {
  if (TorusBenchContext() == nullptr || !TorusBenchContext()->MakeCurrent().ok()) {
    state.SkipWithError("no OpenGL context");
    return;
  }
  Skeleton s;
  Motion m;
  PmanWalkOptions w;
  w.seconds = 30;
  TorusPlayerOptions po;
  po.width = static_cast<int>(state.range(0));
  po.height = static_cast<int>(state.range(1));
  // 0 pov (no body drawn), 1 orbit, 2 follow (the default: the character always in view).
  po.camera = state.range(2) == 2 ? TorusCameraKind::kFollow
              : state.range(2)    ? TorusCameraKind::kOrbit
                                  : TorusCameraKind::kPov;
  if (!PmanWalk(w, &s, &m, nullptr).ok() || !WrapMotionOntoRing(po.scene.torus, 0, &m).ok()) {
    state.SkipWithError("pman walk");
    return;
  }
  TorusPlayer player;
  const Status st = player.Create(po, s, m);
  if (!st.ok()) {
    state.SkipWithError(st.message().c_str());
    return;
  }
  std::vector<unsigned char> rgba(static_cast<size_t>(po.width) * po.height * 4);
  for (auto _ : state) {
    player.Advance(1.0 / 30);
    if (!player.Render(rgba.data(), rgba.size()).ok()) state.SkipWithError("render");
    benchmark::DoNotOptimize(rgba.data());
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_TorusFrame)
    ->Args({1280, 720, 0})
    ->Args({1280, 720, 1})
    ->Args({1280, 720, 2})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_TorusClearReadBackFloor(benchmark::State& state) {
  if (TorusBenchContext() == nullptr || !TorusBenchContext()->MakeCurrent().ok()) {
    state.SkipWithError("no OpenGL context");
    return;
  }
  RenderTargetOptions o;
  o.width = static_cast<int>(state.range(0));
  o.height = static_cast<int>(state.range(1));
  RenderTarget target;
  if (!target.Create(o).ok()) {
    state.SkipWithError("target");
    return;
  }
  std::vector<unsigned char> rgba(static_cast<size_t>(o.width) * o.height * 4);
  for (auto _ : state) {
    target.Begin(Eigen::Vector4f(0.02f, 0.02f, 0.03f, 1));
    if (!target.ReadRgba(rgba.data(), rgba.size()).ok()) state.SkipWithError("read");
    benchmark::DoNotOptimize(rgba.data());
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_TorusClearReadBackFloor)->Args({1280, 720})->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace mocap
