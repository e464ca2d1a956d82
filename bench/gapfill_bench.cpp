// Gap filling + zero-lag filtering (capture/gap_fill.h, capture/filter.h),
// frames per second (items/s) on one core, the stage `mocap track` runs after
// labelling: 600 frames (5 s at 120 Hz) of the shipped CMU walk driven onto
// the built-in humanoid, 41 markers, each with two holes of 3-36 frames
// (0.025-0.3 s) at fixed-seed random places. Each iteration copies the
// trajectories, fills (FillGaps, default options: spline up to 0.1 s, beyond
// that rigid / pattern / spline chosen per gap by a trial on pretend holes) and
// runs the default 6 Hz Butterworth. Beside it, the plain route: every hole
// filled by the cubic spline alone (FillShortGaps, what Pose2Sim does), then
// the same filter.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <random>

#include "capture/filter.h"
#include "capture/gap_fill.h"
#include "capture/triangulation.h"
#include "data/bvh.h"
#include "data/joint_map.h"
#include "data/kinematics.h"
#include "data/model_files.h"

namespace mocap {
namespace {

constexpr int kFrames = 600, kMaxHole = 36;

struct Fixture {
  MarkerSet marker_set;
  MarkerTrajectories holed;
  bool ok = false;
};

const Fixture& Walk() {
  static const Fixture fixture = [] {
    Fixture f;
    Skeleton skeleton;
    BvhClip clip;
    JointMap map;
    Motion driven;
    if (!LoadBuiltinSkeleton(&skeleton).ok() || !LoadBuiltinMarkerSet(skeleton, &f.marker_set).ok() ||
        !ReadBvh(AssetPath("cmu_131_01_start_walk_stop.bvh"), &clip).ok() ||
        !MapJointsByName(clip.animation.skeleton, skeleton, &map).ok() ||
        !DriveSkeleton(clip.animation.skeleton, clip.animation.motion, skeleton, map, &driven).ok() ||
        driven.num_frames < kFrames)
      return f;
    MarkerTrajectories& t = f.holed;
    t.frame_rate = driven.frame_rate;
    for (const MarkerDef& m : f.marker_set.markers) t.labels.push_back(m.name);
    t.Resize(kFrames, t.num_markers());
    std::vector<Rigid3d> world;
    for (int i = 0; i < kFrames; ++i) {
      ForwardKinematics(skeleton, driven, i, &world);
      for (int m = 0; m < t.num_markers(); ++m) {
        const MarkerDef& d = f.marker_set.markers[m];
        t.positions[t.Index(i, m)] = world[skeleton.FindJoint(d.segment)] * d.offset;
        t.states[t.Index(i, m)] = SampleState::kMeasured;
      }
    }
    // Two holes per marker, one in each half, clear of the ends (end runs are not gaps).
    std::mt19937 rng(5);
    std::uniform_int_distribution<int> length(3, kMaxHole);
    for (int m = 0; m < t.num_markers(); ++m)
      for (int half = 0; half < 2; ++half) {
        const int n = length(rng);
        std::uniform_int_distribution<int> start(half * kFrames / 2 + 40, (half + 1) * kFrames / 2 - 40 - n);
        const int s = start(rng);
        for (int i = s; i < s + n; ++i) t.states[t.Index(i, m)] = SampleState::kMissing;
      }
    f.ok = true;
    return f;
  }();
  return fixture;
}

void BM_GapFillAndFilter(benchmark::State& state) {
  const Fixture& f = Walk();
  if (!f.ok) return state.SkipWithError("cannot build the walk fixture");
  MarkerTrajectories work;
  GapFillSummary summary;
  for (auto _ : state) {
    work = f.holed;
    if (!FillGaps(f.marker_set, GapFillOptions{}, &work, &summary).ok() ||
        !ButterworthFilter(ButterworthOptions{}, &work).ok())
      return state.SkipWithError("FillGaps or ButterworthFilter failed");
    benchmark::DoNotOptimize(work.positions.data());
  }
  state.SetItemsProcessed(state.iterations() * kFrames);
  state.counters["gaps_filled"] = summary.gaps_filled_spline + summary.gaps_filled_rigid + summary.gaps_filled_pattern;
  state.counters["gaps_left"] = summary.gaps_left;
}
BENCHMARK(BM_GapFillAndFilter)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_GapFillSplineBaseline(benchmark::State& state) {
  const Fixture& f = Walk();
  if (!f.ok) return state.SkipWithError("cannot build the walk fixture");
  MarkerTrajectories work;
  int filled = 0;
  for (auto _ : state) {
    work = f.holed;
    filled = FillShortGaps(kMaxHole, &work);
    if (!ButterworthFilter(ButterworthOptions{}, &work).ok()) return state.SkipWithError("ButterworthFilter failed");
    benchmark::DoNotOptimize(work.positions.data());
  }
  state.SetItemsProcessed(state.iterations() * kFrames);
  state.counters["samples_filled"] = filled;
}
BENCHMARK(BM_GapFillSplineBaseline)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace mocap
