// Labelling an unlabelled export (capture/label_tracklets.h): frames per
// second of LabelTracklets with the built-in CMU 41-marker set on the real
// cmu_85_02 take (810 frames, 120 Hz) prepared as an optical system's export
// (tests/support/unlabelled_export.h, seed 1: tracklets, gaps, ghosts, `*N`
// columns), one core, the self-learning pass included. Beside it, in the same
// run, the floor: nearest-neighbour association over the same export's points
// (each label takes the point nearest its last position, seeded with the truth
// at frame 0; no tracklets, no start search, no gates).
// Skips when the shared file is absent.
#include <benchmark/benchmark.h>

#include <string>
#include <vector>

#include "capture/label_tracklets.h"
#include "data/formats.h"
#include "data/model_files.h"
#include "tests/support/unlabelled_export.h"

#ifndef MOCAP_REPO_REAL_DATA
#define MOCAP_REPO_REAL_DATA "tests/data/real"
#endif

namespace {

using namespace mocap;

struct Fixture {
  LabelModel model;
  testing::UnlabelledExport ex;
  std::vector<Eigen::Vector3d> first_truth;  // frame 0 marker positions (the floor's seed)
  bool ok = false;
};

const Fixture& Export() {
  static const Fixture fixture = [] {
    Fixture f;
    MarkerTrajectories take;
    Skeleton skeleton;
    MarkerSet set;
    if (!ReadMarkerFile(std::string(MOCAP_REPO_REAL_DATA) + "/c3d/cmu_85_02.c3d", &take).ok() ||
        !LoadBuiltinSkeleton(&skeleton).ok() || !LoadBuiltinMarkerSet(skeleton, &set).ok() ||
        !LabelModelFromMarkerSet(set, skeleton, &f.model).ok())
      return f;
    f.ex = testing::MakeUnlabelledExport(take, testing::UnlabelledExportOptions());
    for (int m = 0; m < take.num_markers(); ++m) f.first_truth.push_back(take.position(0, m));
    f.ok = true;
    return f;
  }();
  return fixture;
}

void BM_LabelTracklets(benchmark::State& state) {
  const Fixture& f = Export();
  if (!f.ok) return state.SkipWithError("shared cmu_85_02.c3d absent");
  for (auto _ : state) {
    LabelTrackletsResult result;
    if (!LabelTracklets(f.ex.markers, f.model, LabelTrackletsOptions(), &result).ok())
      return state.SkipWithError("LabelTracklets failed");
    benchmark::DoNotOptimize(result.sample_label.data());
  }
  state.SetItemsProcessed(state.iterations() * f.ex.markers.num_frames);
}
BENCHMARK(BM_LabelTracklets)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_LabelTrackletsNearestNeighbourFloor(benchmark::State& state) {
  const Fixture& f = Export();
  if (!f.ok) return state.SkipWithError("shared cmu_85_02.c3d absent");
  const MarkerTrajectories& m = f.ex.markers;
  const int n = static_cast<int>(f.first_truth.size());
  for (auto _ : state) {
    std::vector<Eigen::Vector3d> last = f.first_truth;
    std::vector<int> label(static_cast<size_t>(m.num_frames) * n, -1);
    for (int i = 0; i < m.num_frames; ++i)
      for (int k = 0; k < n; ++k) {
        double best = 1e30;
        for (int c = 0; c < m.num_markers(); ++c) {
          if (!m.valid(i, c)) continue;
          const double d2 = (m.position(i, c) - last[k]).squaredNorm();
          if (d2 < best) best = d2, label[static_cast<size_t>(i) * n + k] = c;
        }
        if (label[static_cast<size_t>(i) * n + k] >= 0) last[k] = m.position(i, label[static_cast<size_t>(i) * n + k]);
      }
    benchmark::DoNotOptimize(label.data());
  }
  state.SetItemsProcessed(state.iterations() * m.num_frames);
}
BENCHMARK(BM_LabelTrackletsNearestNeighbourFloor)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
