// OpenSim inverse kinematics (solve/opensim_ik.h) on the shared gait2354
// subject01 walk (23 coordinates, 31 marker tasks + 4 coordinate tasks, the
// setup's 0.4-1.6 s = 73 frames), frames per second (items/s) on one core:
//  - ours: Ceres LM with the analytic Jacobian, warm-started per frame;
//  - baseline: the same Ceres problem with central-difference Jacobians
//    (plain Ceres on our FK, 2 x 23 FK evaluations per Jacobian);
//  - floor: one FK evaluation of the 39 model markers.
// Context: OpenSim publishes about 2 ms per frame for unconstrained IK of a
// full-body model (60 ms with constraints); not measured here (no OpenSim).
#include <benchmark/benchmark.h>

#include <string>

#include "data/osim.h"
#include "data/trc.h"
#include "solve/opensim_ik.h"

namespace {

using namespace mocap;

struct Case {
  OsimModel model;
  OpenSimIkTasks tasks;
  MarkerTrajectories markers;
  int first = 0, last = -1;
  bool ok = false;
};

const Case& Gait() {
  static const Case c = [] {
    Case k;
    const std::string dir = std::string(MOCAP_REPO_REAL_DATA) + "/opensim_gait2354_subject01/";
    OsimIkSetup setup;
    TrcInfo info;
    if (!ReadOsimModel(dir + "subject01_simbody.osim", &k.model).ok() ||
        !ReadOsimIkSetup(dir + "subject01_Setup_IK.xml", &setup).ok() ||
        !ReadTrc(dir + "subject01_walk1.trc", &k.markers, &info).ok() ||
        !ResolveOpenSimIkTasks(k.model, setup, k.markers, &k.tasks).ok() ||
        !OpenSimFrameRange(k.markers, info.first_time, setup.time_start, setup.time_end, &k.first, &k.last))
      return k;
    k.ok = true;
    return k;
  }();
  return c;
}

void Run(benchmark::State& state, OpenSimIkOptions::Jacobian jacobian) {
  const Case& c = Gait();
  if (!c.ok) {
    state.SkipWithError("shared opensim_gait2354_subject01 absent");
    return;
  }
  OpenSimIkOptions options;
  options.jacobian = jacobian;
  std::vector<OpenSimIkFrame> frames;
  OpenSimIkSummary summary;
  for (auto _ : state) {
    if (!SolveOpenSimIk(c.model, c.tasks, c.markers, c.first, c.last, options, &frames, &summary).ok()) {
      state.SkipWithError("solve failed");
      return;
    }
    benchmark::DoNotOptimize(frames.data());
  }
  state.SetItemsProcessed(state.iterations() * (c.last - c.first + 1));
  state.counters["rms_mm"] = 1e3 * summary.mean_rms;
  state.counters["iters"] = summary.mean_iterations;
}

void BM_OpenSimIk_Ours(benchmark::State& state) { Run(state, OpenSimIkOptions::Jacobian::kAnalytic); }
void BM_OpenSimIk_CeresNumericBaseline(benchmark::State& state) { Run(state, OpenSimIkOptions::Jacobian::kNumeric); }

void BM_OpenSimIk_FkFloor(benchmark::State& state) {
  const Case& c = Gait();
  if (!c.ok) {
    state.SkipWithError("shared opensim_gait2354_subject01 absent");
    return;
  }
  const std::vector<double> q = c.model.DefaultValues();
  for (auto _ : state) benchmark::DoNotOptimize(OsimMarkerPositions(c.model, q).data());
  state.SetItemsProcessed(state.iterations());
}

BENCHMARK(BM_OpenSimIk_Ours)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_OpenSimIk_CeresNumericBaseline)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_OpenSimIk_FkFloor)->Unit(benchmark::kMicrosecond);

}  // namespace
