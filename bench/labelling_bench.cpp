// Tracking + automatic labelling speed (capture/labelling.h): frames per second
// of LabelPointClouds on 600 frames (5 s at 120 Hz) of the shipped CMU walk
// driven onto the built-in humanoid, 41 markers, 0.3 mm noise, 4 ghosts per
// frame, points shuffled per frame. Beside it, in the same run, the floor a
// labeller must beat: a plain nearest-neighbour frame-to-frame association
// (each labelled point of the previous frame takes the nearest point of this
// one, no prediction, no gates, no one-to-one constraint, no initialisation).
// Reports frames per second (items/s) on one core; the LabelPointClouds
// figure includes the initialisation and the swap-repair pass.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <random>

#include "capture/labelling.h"
#include "data/bvh.h"
#include "data/joint_map.h"
#include "data/kinematics.h"
#include "data/model_files.h"

namespace {

using namespace mocap;

struct Fixture {
  Skeleton skeleton;
  MarkerSet marker_set;
  PointCloudSequence clouds;
  std::vector<Eigen::Vector3d> first_truth;  // frame 0 marker positions (the baseline's seed)
  bool ok = false;
};

const Fixture& Walk() {
  static const Fixture fixture = [] {
    Fixture f;
    BvhClip clip;
    JointMap map;
    Motion driven;
    if (!LoadBuiltinSkeleton(&f.skeleton).ok() || !LoadBuiltinMarkerSet(f.skeleton, &f.marker_set).ok() ||
        !ReadBvh(AssetPath("cmu_131_01_start_walk_stop.bvh"), &clip).ok() ||
        !MapJointsByName(clip.animation.skeleton, f.skeleton, &map).ok() ||
        !DriveSkeleton(clip.animation.skeleton, clip.animation.motion, f.skeleton, map, &driven).ok())
      return f;
    const int nf = std::min(600, driven.num_frames);
    f.clouds.frame_rate = driven.frame_rate;
    f.clouds.frames.resize(nf);
    std::mt19937_64 rng(3);
    std::normal_distribution<double> noise(0, 0.0003);
    std::uniform_real_distribution<double> uni(0, 1);
    std::vector<Rigid3d> world;
    for (int i = 0; i < nf; ++i) {
      ForwardKinematics(f.skeleton, driven, i, &world);
      std::vector<CloudPoint>& pts = f.clouds.frames[i];
      Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo;
      for (const MarkerDef& d : f.marker_set.markers) {
        const Eigen::Vector3d p = world[f.skeleton.FindJoint(d.segment)] * d.offset;
        if (i == 0) f.first_truth.push_back(p);
        lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
        CloudPoint q;
        q.position = p + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
        q.uncertainty_m = 0.0003f;
        pts.push_back(q);
      }
      for (int g = 0; g < 4; ++g) {
        CloudPoint q;
        for (int a = 0; a < 3; ++a) q.position[a] = lo[a] - 0.3 + uni(rng) * (hi[a] - lo[a] + 0.6);
        q.position.y() = std::max(0.0, q.position.y());
        q.uncertainty_m = 0.0003f;
        pts.push_back(q);
      }
      std::shuffle(pts.begin(), pts.end(), rng);
    }
    f.ok = true;
    return f;
  }();
  return fixture;
}

void BM_LabelPointClouds(benchmark::State& state) {
  const Fixture& f = Walk();
  if (!f.ok) return state.SkipWithError("fixture");
  for (auto _ : state) {
    MarkerTrajectories out;
    LabellingSummary summary;
    if (!LabelPointClouds(f.clouds, f.skeleton, f.marker_set, LabellingOptions(), &out, &summary).ok())
      return state.SkipWithError("LabelPointClouds failed");
    benchmark::DoNotOptimize(out.positions.data());
  }
  state.SetItemsProcessed(state.iterations() * f.clouds.num_frames());
}
BENCHMARK(BM_LabelPointClouds)->Unit(benchmark::kMillisecond)->UseRealTime();

// Baseline: nearest neighbour from the previous frame's labelled positions,
// seeded with the truth at frame 0 (so it does no initialisation at all).
void BM_NearestNeighbourBaseline(benchmark::State& state) {
  const Fixture& f = Walk();
  if (!f.ok) return state.SkipWithError("fixture");
  const int n = static_cast<int>(f.first_truth.size());
  for (auto _ : state) {
    std::vector<Eigen::Vector3d> last = f.first_truth;
    std::vector<std::vector<int>> label(f.clouds.num_frames(), std::vector<int>(n, -1));
    for (int i = 0; i < f.clouds.num_frames(); ++i) {
      const std::vector<CloudPoint>& pts = f.clouds.frames[i];
      for (int m = 0; m < n; ++m) {
        double best = 1e30;
        for (size_t q = 0; q < pts.size(); ++q) {
          const double d2 = (pts[q].position - last[m]).squaredNorm();
          if (d2 < best) best = d2, label[i][m] = static_cast<int>(q);
        }
        if (label[i][m] >= 0) last[m] = pts[label[i][m]].position;
      }
    }
    benchmark::DoNotOptimize(label.data());
  }
  state.SetItemsProcessed(state.iterations() * f.clouds.num_frames());
}
BENCHMARK(BM_NearestNeighbourBaseline)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
