// Retargeting the CMU walk (994 frames, 38 joints) onto the `tall` preset, one
// core, frames per second, beside its baseline: plain forward kinematics of the
// same frames on the source skeleton (RetargetMotion runs FK of both rigs several
// times per frame, so a few FK passes is the floor).
#include <benchmark/benchmark.h>

#include <cstdlib>

#include "data/formats.h"
#include "data/kinematics.h"
#include "data/model_files.h"
#include "retarget/retarget.h"
#include "retarget/rig_presets.h"

namespace mocap {
namespace {

struct Inputs {
  Animation clip, rig;
  bool ok = false;
};

// The walk ships with the program (data/assets), so this needs no shared data.
const Inputs& Load() {
  static const Inputs in = [] {
    Inputs i;
    i.ok = ReadAnimationFile(AssetPath("cmu_131_01_start_walk_stop.bvh"), &i.clip).ok() &&
           BuildRigPreset("tall", 0, &i.rig).ok();
    return i;
  }();
  return in;
}

void BM_RetargetWalk(benchmark::State& state) {
  const Inputs& in = Load();
  if (!in.ok) return state.SkipWithError("cannot load the walk or the 'tall' rig");
  RetargetOptions options;
  options.foot_ik = state.range(0) != 0;
  Motion out;
  for (auto _ : state) {
    if (!RetargetMotion(in.clip.skeleton, in.clip.motion, in.rig.skeleton, options, &out).ok())
      return state.SkipWithError("RetargetMotion failed");
    benchmark::DoNotOptimize(out.rotations.data());
  }
  state.SetItemsProcessed(state.iterations() * in.clip.motion.num_frames);
}
BENCHMARK(BM_RetargetWalk)->Arg(1)->Arg(0)->ArgName("foot_ik")->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_ForwardKinematicsBaseline(benchmark::State& state) {
  const Inputs& in = Load();
  if (!in.ok) return state.SkipWithError("cannot load the walk or the 'tall' rig");
  std::vector<Rigid3d> world;
  for (auto _ : state) {
    for (int f = 0; f < in.clip.motion.num_frames; ++f) {
      ForwardKinematics(in.clip.skeleton, in.clip.motion, f, &world);
      benchmark::DoNotOptimize(world.data());
    }
  }
  state.SetItemsProcessed(state.iterations() * in.clip.motion.num_frames);
}
BENCHMARK(BM_ForwardKinematicsBaseline)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace mocap
