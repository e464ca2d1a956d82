// The studio's marker imaging: camera-frames per second for the built-in
// humanoid's 41 markers with its capsule body as occluder, beside the floor any
// renderer pays here (clearing the same frame buffer).
#include <benchmark/benchmark.h>

#include <cstring>

#include "data/kinematics.h"
#include "data/model_files.h"
#include "playback/studio.h"

namespace mocap {
namespace {

struct Scene {
  Camera camera;
  std::vector<std::vector<Eigen::Vector3d>> positions;  // one blur sample
  std::vector<Eigen::Vector3d> truth;
  std::vector<Capsule> capsules;
};

Scene MakeScene(int width, int height) {
  Scene s;
  Skeleton skeleton;
  MarkerSet markers;
  if (!LoadBuiltinSkeleton(&skeleton).ok() || !LoadBuiltinMarkerSet(skeleton, &markers).ok()) std::abort();
  std::vector<Rigid3d> rest;
  RestPose(skeleton, &rest);
  for (const MarkerDef& m : markers.markers) s.truth.push_back(rest[skeleton.FindJoint(m.segment)] * m.offset);
  s.positions = {s.truth};
  StudioBody body;
  if (!BuildStudioBody(skeleton, markers, 0.007, 0.003, &body).ok()) std::abort();
  std::vector<Rigid3d> augmented_rest;
  RestPose(body.augmented, &augmented_rest);
  std::vector<Eigen::Quaterniond> r;
  std::vector<Eigen::Vector3d> t;
  for (const Joint& j : body.augmented.joints) r.push_back(j.rest_rotation), t.push_back(j.rest_translation);
  body.Capsules(r, t, &s.capsules);
  CameraRig rig;
  const Eigen::AlignedBox3d volume(Eigen::Vector3d(-1, 0, -1), Eigen::Vector3d(1, 1.9, 1));
  if (!PlaceStudioCameras(volume, 8, width, height, 60, 1, &rig).ok()) std::abort();
  s.camera = rig.cameras[0];
  return s;
}

void BM_StudioMarkerFrame(benchmark::State& state) {
  const int w = static_cast<int>(state.range(0)), h = static_cast<int>(state.range(1));
  const Scene s = MakeScene(w, h);
  MarkerImager imager;
  if (!imager.Create(s.camera, MarkerImageOptions{}).ok()) std::abort();
  std::vector<unsigned char> grey(static_cast<size_t>(w) * h);
  std::vector<MarkerView> views;
  for (auto _ : state) {
    std::memset(grey.data(), 8, grey.size());
    imager.Render(s.positions, s.truth, s.capsules, {}, grey.data(), &views);
    benchmark::DoNotOptimize(grey.data());
  }
  state.counters["camera_frames_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_StudioMarkerFrame)->Args({1280, 1024})->Args({640, 480})->UseRealTime();

void BM_StudioClearFloor(benchmark::State& state) {
  std::vector<unsigned char> grey(static_cast<size_t>(state.range(0)) * state.range(1));
  for (auto _ : state) {
    std::memset(grey.data(), 8, grey.size());
    benchmark::DoNotOptimize(grey.data());
    benchmark::ClobberMemory();
  }
  state.counters["camera_frames_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_StudioClearFloor)->Args({1280, 1024})->Args({640, 480})->UseRealTime();

}  // namespace
}  // namespace mocap
