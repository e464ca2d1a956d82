// Anonymous multi-view matching + triangulation (capture/matching.h), frames
// per second, for the studio's 8-camera ring at 1280x1024 with 41 markers,
// 20 % dropouts, 0.2 px centroid noise and 10 ghost blobs per camera.
// Baseline in the same run: the plain OpenCV route for the same frames when
// the correspondences are already known (labelled): per camera pair,
// cv::undistortPoints + cv::triangulatePoints of the markers both cameras
// see (no matching, no robustness, no refinement).
//   build/bin/mocap_bench --benchmark_filter=Matching
#include <benchmark/benchmark.h>

#include <Eigen/Core>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <random>

#include "capture/matching.h"
#include "playback/studio.h"

namespace mocap {
namespace {

struct Data {
  CameraRig rig;
  std::vector<FrameBlobs> frames;
  std::vector<std::vector<std::vector<int>>> marker_of_blob;  // [frame][camera][blob], -1 ghost
};

const Data& BenchData() {
  static const Data data = [] {
    Data d;
    const Eigen::AlignedBox3d volume(Eigen::Vector3d(-0.8, 0.1, -0.8), Eigen::Vector3d(0.8, 1.8, 0.8));
    (void)PlaceStudioCameras(volume, 8, 1280, 1024, 60, 11, &d.rig);
    std::mt19937 rng(1);
    std::uniform_real_distribution<double> u01(0, 1);
    std::normal_distribution<double> gauss(0, 0.2);
    for (int f = 0; f < 64; ++f) {
      std::vector<Eigen::Vector3d> points;
      while (points.size() < 41) {
        const Eigen::Vector3d p(-0.8 + 1.6 * u01(rng), 0.1 + 1.7 * u01(rng), -0.8 + 1.6 * u01(rng));
        bool far = true;
        for (const Eigen::Vector3d& q : points) far = far && (p - q).norm() >= 0.05;
        if (far) points.push_back(p);
      }
      FrameBlobs blobs(8);
      std::vector<std::vector<int>> owner(8);
      for (int c = 0; c < 8; ++c) {
        const Camera& cam = d.rig.cameras[c];
        for (int m = 0; m < 41; ++m) {
          Eigen::Vector2d px;
          if (!cam.Project(points[m], &px) || u01(rng) < 0.2) continue;
          blobs[c].push_back(px + Eigen::Vector2d(gauss(rng), gauss(rng)));
          owner[c].push_back(m);
        }
        for (int g = 0; g < 10; ++g) {
          blobs[c].emplace_back(u01(rng) * 1279, u01(rng) * 1023);
          owner[c].push_back(-1);
        }
      }
      d.frames.push_back(blobs);
      d.marker_of_blob.push_back(owner);
    }
    return d;
  }();
  return data;
}

void BM_Matching8x41(benchmark::State& state) {
  const Data& d = BenchData();
  MultiViewMatcher matcher;
  MatchingOptions options;
  options.pixel_noise_px = 0.2;
  if (!matcher.Create(d.rig, options).ok()) {
    state.SkipWithError("create failed");
    return;
  }
  std::vector<CloudPoint> points;
  size_t f = 0, found = 0;
  for (auto _ : state) {
    (void)matcher.Match(d.frames[f], &points);
    found += points.size();
    f = (f + 1) % d.frames.size();
    benchmark::DoNotOptimize(points.data());
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["points_per_frame"] = static_cast<double>(found) / state.iterations();
}
BENCHMARK(BM_Matching8x41)->Unit(benchmark::kMicrosecond)->UseRealTime();

// Baseline: known correspondences, per camera pair, OpenCV.
void BM_MatchingBaselineCvTriangulatePairs(benchmark::State& state) {
  const Data& d = BenchData();
  const int n = 8;
  std::vector<cv::Mat> k(n), dist(n), proj(n);
  for (int c = 0; c < n; ++c) {
    const Camera& cam = d.rig.cameras[c];
    cv::eigen2cv(cam.K, k[c]);
    dist[c] = (cv::Mat_<double>(1, 5) << cam.distortion[0], cam.distortion[1], cam.distortion[2], cam.distortion[3],
               cam.distortion[4]);
    Eigen::Matrix<double, 3, 4> rt;
    rt.leftCols<3>() = cam.cam_from_world.rotation.toRotationMatrix();
    rt.col(3) = cam.cam_from_world.translation;
    const Eigen::Matrix<double, 3, 4> p = cam.K * rt;
    cv::eigen2cv(p, proj[c]);
  }
  size_t f = 0, triangulated = 0;
  std::vector<cv::Point2d> a, b, ua, ub;
  cv::Mat out;
  for (auto _ : state) {
    const FrameBlobs& blobs = d.frames[f];
    const std::vector<std::vector<int>>& owner = d.marker_of_blob[f];
    for (int i = 0; i < n; ++i)
      for (int j = i + 1; j < n; ++j) {
        a.clear();
        b.clear();
        for (size_t x = 0; x < owner[i].size(); ++x) {
          if (owner[i][x] < 0) continue;
          for (size_t y = 0; y < owner[j].size(); ++y)
            if (owner[j][y] == owner[i][x]) {
              a.emplace_back(blobs[i][x].x(), blobs[i][x].y());
              b.emplace_back(blobs[j][y].x(), blobs[j][y].y());
            }
        }
        if (a.empty()) continue;
        cv::undistortPoints(a, ua, k[i], dist[i], cv::noArray(), k[i]);
        cv::undistortPoints(b, ub, k[j], dist[j], cv::noArray(), k[j]);
        cv::triangulatePoints(proj[i], proj[j], ua, ub, out);
        triangulated += a.size();
        benchmark::DoNotOptimize(out.data);
      }
    f = (f + 1) % d.frames.size();
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["pair_points_per_frame"] = static_cast<double>(triangulated) / state.iterations();
}
BENCHMARK(BM_MatchingBaselineCvTriangulatePairs)->Unit(benchmark::kMicrosecond)->UseRealTime();

}  // namespace
}  // namespace mocap
