// Retargeting the CMU walk (994 frames, 38 joints) onto the `tall` preset, one
// core, frames per second, beside its baseline: plain forward kinematics of the
// same frames on the source skeleton (RetargetMotion runs FK of both rigs several
// times per frame, so a few FK passes is the floor).
#include <benchmark/benchmark.h>

#include <cstdlib>

#include "data/formats.h"
#include "data/kinematics.h"
#include "retarget/retarget.h"
#include "retarget/rig_presets.h"

namespace mocap {
namespace {

struct Inputs {
  Animation clip, rig;
};

const Inputs& Load() {
  static const Inputs in = [] {
    Inputs i;
    if (!ReadAnimationFile(MOCAP_SHARED_DATA "/bvh/cmu_131_01_start_walk_stop.bvh", &i.clip).ok()) std::abort();
    if (!BuildRigPreset("tall", 0, &i.rig).ok()) std::abort();
    return i;
  }();
  return in;
}

void BM_RetargetWalk(benchmark::State& state) {
  const Inputs& in = Load();
  RetargetOptions options;
  options.foot_ik = state.range(0) != 0;
  Motion out;
  for (auto _ : state) {
    if (!RetargetMotion(in.clip.skeleton, in.clip.motion, in.rig.skeleton, options, &out).ok()) std::abort();
    benchmark::DoNotOptimize(out.rotations.data());
  }
  state.counters["frames_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * in.clip.motion.num_frames, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_RetargetWalk)->Arg(1)->Arg(0)->ArgName("foot_ik")->Unit(benchmark::kMillisecond);

void BM_ForwardKinematicsBaseline(benchmark::State& state) {
  const Inputs& in = Load();
  std::vector<Rigid3d> world;
  for (auto _ : state) {
    for (int f = 0; f < in.clip.motion.num_frames; ++f) {
      ForwardKinematics(in.clip.skeleton, in.clip.motion, f, &world);
      benchmark::DoNotOptimize(world.data());
    }
  }
  state.counters["frames_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * in.clip.motion.num_frames, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_ForwardKinematicsBaseline)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace mocap
