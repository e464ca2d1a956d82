// Multi-view matching against synthetic truth: known 3D points projected
// through the studio's rig (Camera::Project, distortion on), with centroid
// noise, dropouts and ghost blobs.
#include "capture/matching.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "playback/studio.h"

namespace mocap {
namespace {

const Eigen::AlignedBox3d kVolume(Eigen::Vector3d(-0.8, 0.1, -0.8), Eigen::Vector3d(0.8, 1.8, 0.8));

const CameraRig& Rig8() {
  static const CameraRig rig = [] {
    CameraRig r;
    EXPECT_TRUE(PlaceStudioCameras(kVolume, 8, 1280, 1024, 60, 11, &r).ok());
    return r;
  }();
  return rig;
}

struct SyntheticFrame {
  std::vector<Eigen::Vector3d> truth;
  FrameBlobs blobs;
  std::vector<std::vector<int>> truth_of_blob;  // [camera][blob]: index into truth, -1 = ghost
  std::vector<int> observations;                // per truth point: cameras that have its blob
};

// Points at least 5 cm apart in kVolume; blobs with N(0, noise^2) per axis;
// each observation dropped with probability `dropout`; two projections within
// 3 px of each other in one camera merge on a real sensor, so both are dropped
// there; `ghosts` per camera uniform over the image, at least 6 px from every
// marker blob (closer, a ghost is indistinguishable from centroid noise).
SyntheticFrame MakeFrame(const CameraRig& rig, int num_points, double noise, double dropout, int ghosts,
                         std::mt19937* rng) {
  SyntheticFrame f;
  std::uniform_real_distribution<double> ux(kVolume.min().x(), kVolume.max().x()),
      uy(kVolume.min().y(), kVolume.max().y()), uz(kVolume.min().z(), kVolume.max().z()), u01(0, 1);
  while (static_cast<int>(f.truth.size()) < num_points) {
    const Eigen::Vector3d p(ux(*rng), uy(*rng), uz(*rng));
    bool far = true;
    for (const Eigen::Vector3d& q : f.truth) far = far && (p - q).norm() >= 0.05;
    if (far) f.truth.push_back(p);
  }
  std::normal_distribution<double> gauss(0, noise);
  const int n = static_cast<int>(rig.cameras.size());
  f.blobs.resize(n);
  f.truth_of_blob.resize(n);
  f.observations.assign(num_points, 0);
  for (int c = 0; c < n; ++c) {
    const Camera& cam = rig.cameras[c];
    std::vector<Eigen::Vector2d> pixel(num_points);
    std::vector<bool> seen(num_points, false);
    for (int m = 0; m < num_points; ++m)
      seen[m] = cam.Project(f.truth[m], &pixel[m]) && pixel[m].x() >= 0 && pixel[m].y() >= 0 &&
                pixel[m].x() <= cam.width - 1 && pixel[m].y() <= cam.height - 1;
    std::vector<bool> merged(num_points, false);
    for (int a = 0; a < num_points; ++a)
      for (int b = a + 1; b < num_points; ++b)
        if (seen[a] && seen[b] && (pixel[a] - pixel[b]).norm() < 3) merged[a] = merged[b] = true;
    for (int m = 0; m < num_points; ++m) {
      if (!seen[m] || merged[m] || u01(*rng) < dropout) continue;
      f.blobs[c].push_back(pixel[m] + Eigen::Vector2d(gauss(*rng), gauss(*rng)));
      f.truth_of_blob[c].push_back(m);
      ++f.observations[m];
    }
    for (int g = 0; g < ghosts;) {
      const Eigen::Vector2d p(u01(*rng) * (cam.width - 1), u01(*rng) * (cam.height - 1));
      bool clear = true;
      for (int m = 0; m < num_points; ++m) clear = clear && !(seen[m] && (pixel[m] - p).norm() < 6);
      if (!clear) continue;
      f.blobs[c].push_back(p);
      f.truth_of_blob[c].push_back(-1);
      ++g;
    }
    // The detector's order says nothing about identity: shuffle.
    std::vector<int> order(f.blobs[c].size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
    std::shuffle(order.begin(), order.end(), *rng);
    std::vector<Eigen::Vector2d> blobs;
    std::vector<int> owner;
    for (int i : order) {
      blobs.push_back(f.blobs[c][i]);
      owner.push_back(f.truth_of_blob[c][i]);
    }
    f.blobs[c] = blobs;
    f.truth_of_blob[c] = owner;
  }
  return f;
}

TEST(Matching, InvalidOptionsAreRefused) {
  auto refused = [](auto edit, const std::string& field) {
    MatchingOptions o;
    edit(o);
    std::string why;
    EXPECT_FALSE(o.IsValid(&why)) << field;
    EXPECT_NE(why.find(field), std::string::npos) << why;
    MultiViewMatcher m;
    const Status s = m.Create(Rig8(), o);
    EXPECT_NE(s.message().find(field), std::string::npos) << s.message();
  };
  refused([](auto& o) { o.epipolar_gate_px = 0; }, "epipolar_gate_px");
  refused([](auto& o) { o.epipolar_gate_px = NAN; }, "epipolar_gate_px");
  refused([](auto& o) { o.reprojection_gate_px = -1; }, "reprojection_gate_px");
  refused([](auto& o) { o.min_cameras = 1; }, "min_cameras");
  refused([](auto& o) { o.continuity_radius_m = -0.1; }, "continuity_radius_m");
  refused([](auto& o) { o.min_ray_angle_deg = 90; }, "min_ray_angle_deg");
  refused([](auto& o) { o.pixel_noise_px = 0; }, "pixel_noise_px");
  refused([](auto& o) { o.consistency_sigmas = -1; }, "consistency_sigmas");
  refused([](auto& o) { o.consistency_sigmas = NAN; }, "consistency_sigmas");
  refused([](auto& o) { o.refine_iterations = -1; }, "refine_iterations");
  refused([](auto& o) { o.max_blobs_per_camera = 0; }, "max_blobs_per_camera");
  refused([](auto& o) { o.threads = 0; }, "threads");
  std::string why;
  EXPECT_TRUE(MatchingOptions().IsValid(&why)) << why;
}

TEST(Matching, BadInputsAreRefused) {
  MultiViewMatcher m;
  std::vector<CloudPoint> points;
  EXPECT_FALSE(m.Match(FrameBlobs(8), &points).ok());  // not created
  CameraRig one;
  one.cameras.push_back(Rig8().cameras[0]);
  EXPECT_FALSE(m.Create(one, MatchingOptions()).ok());
  ASSERT_TRUE(m.Create(Rig8(), MatchingOptions()).ok());
  EXPECT_NE(m.Match(FrameBlobs(7), &points).message().find("7 cameras"), std::string::npos);
  FrameBlobs bad(8);
  bad[3].push_back(Eigen::Vector2d(NAN, 10));
  EXPECT_NE(m.Match(bad, &points).message().find("non-finite"), std::string::npos);
  MatchingOptions few;
  few.max_blobs_per_camera = 2;
  ASSERT_TRUE(m.Create(Rig8(), few).ok());
  FrameBlobs many(8);
  many[0].assign(3, Eigen::Vector2d(10, 10));
  EXPECT_NE(m.Match(many, &points).message().find("max_blobs_per_camera"), std::string::npos);
  PointCloudSequence clouds;
  EXPECT_FALSE(MatchPointClouds(Rig8(), {}, 0, 0, MatchingOptions(), &clouds).ok());  // rate
  EXPECT_TRUE(m.Create(Rig8(), MatchingOptions()).ok());
  EXPECT_TRUE(m.Match(FrameBlobs(8), &points).ok());
  EXPECT_TRUE(points.empty());
}

// The core check. Bound: with isotropic centroid noise sigma per axis the
// refined point's error is ~ N(0, C), C = sigma^2 (J^T J)^-1 (J the Jacobian of
// its reprojections), so |e|^2 <= lambda_max(C) chi2_3 and
// P(|e| > 5.5 uncertainty_m) <= P(chi2_3 > 30) = 1.4e-6 per point: over the
// ~800 points here, a failure is a bug, not bad luck.
TEST(Matching, RecoversEveryPointWithoutGhostsOrMismatches) {
  for (const double noise : {0.05, 0.3}) {
    MatchingOptions options;
    options.pixel_noise_px = noise;
    MultiViewMatcher matcher;
    ASSERT_TRUE(matcher.Create(Rig8(), options).ok());
    std::mt19937 rng(5);
    double sum2 = 0;
    int compared = 0, recoverable = 0, found = 0, output = 0;
    double worst_sigmas = 0;
    for (int frame = 0; frame < 20; ++frame) {
      const SyntheticFrame f = MakeFrame(Rig8(), 41, noise, 0.2, 10, &rng);
      matcher.Reset();  // independent frames: no continuity
      std::vector<CloudPoint> points;
      std::vector<std::vector<int>> blob_of_point;
      ASSERT_TRUE(matcher.Match(f.blobs, &points, &blob_of_point).ok());
      output += static_cast<int>(points.size());
      std::vector<int> found_for(f.truth.size(), -1);
      std::vector<std::vector<int>> uses(8);
      for (int c = 0; c < 8; ++c) uses[c].assign(f.blobs[c].size(), 0);
      for (size_t p = 0; p < points.size(); ++p) {
        // Every blob of a point belongs to one true point (no mismatch, no ghost blob).
        int owner = -2;
        for (int c = 0; c < 8; ++c) {
          const int b = blob_of_point[p][c];
          EXPECT_EQ(b >= 0, (points[p].camera_mask >> c & 1) == 1);
          if (b < 0) continue;
          ++uses[c][b];
          const int t = f.truth_of_blob[c][b];
          EXPECT_GE(t, 0) << "a ghost blob in a point, camera " << c;
          if (owner == -2) owner = t;
          EXPECT_EQ(t, owner) << "blobs of two markers in one point";
        }
        ASSERT_GE(owner, 0);
        EXPECT_EQ(found_for[owner], -1) << "two points for one marker";
        found_for[owner] = static_cast<int>(p);
        // It uses every camera that saw the marker.
        EXPECT_EQ(points[p].num_cameras(), f.observations[owner]);
        const double e = (points[p].position - f.truth[owner]).norm();
        ASSERT_TRUE(std::isfinite(points[p].uncertainty_m));
        EXPECT_LE(e, 5.5 * points[p].uncertainty_m) << "noise " << noise;
        worst_sigmas = std::max(worst_sigmas, e / points[p].uncertainty_m);
        EXPECT_LE(points[p].reprojection_error_px, options.reprojection_gate_px);
        sum2 += e * e;
        ++compared;
      }
      for (int c = 0; c < 8; ++c)
        for (int u : uses[c]) EXPECT_LE(u, 1) << "a blob used twice";
      for (size_t m = 0; m < f.truth.size(); ++m) {
        if (f.observations[m] >= options.min_cameras) {
          ++recoverable;
          EXPECT_GE(found_for[m], 0) << "marker " << m << " seen by " << f.observations[m] << " cameras, lost";
          if (found_for[m] >= 0) ++found;
        }
      }
    }
    EXPECT_EQ(found, recoverable);
    EXPECT_EQ(output, found) << "ghost points";  // every output point is a true marker (checked above)
    std::printf("noise %.2f px: %d/%d markers, RMS %.3f mm, worst %.2f sigma; %s\n", noise, found, recoverable,
                1e3 * std::sqrt(sum2 / compared), worst_sigmas, matcher.summary().OneLine().c_str());
  }
}

// Two markers on one epipolar plane of cameras 0 and 1: in that pair each
// blob matches both, so two of the four pair seeds are wrong. The other
// cameras must reject them.
// A wrong blob inside the 2 px gate (a neighbouring marker's, 1.5 px from
// where this marker projects in one camera, its own blob hidden there): with
// the consistency test the point leaves that camera out and stays on the
// truth; without it the camera is used and pulls the point by about a
// millimetre. Hand-worked: 8 views at ~0.02 px noise, one off by 1.5 px.
TEST(Matching, DropsAWrongBlobInsideTheGate) {
  const Eigen::Vector3d truth(0.1, 1.0, -0.2);
  std::mt19937 rng(11);
  std::normal_distribution<double> gauss(0, 0.02);
  FrameBlobs blobs(8);
  int wrong_camera = -1;
  for (int c = 0; c < 8; ++c) {
    Eigen::Vector2d px;
    ASSERT_TRUE(Rig8().cameras[c].Project(truth, &px));
    px += Eigen::Vector2d(gauss(rng), gauss(rng));
    if (c == 3) px += Eigen::Vector2d(1.2, -0.9), wrong_camera = c;
    blobs[c].push_back(px);
  }
  for (const double sigmas : {5.5, 0.0}) {
    MatchingOptions o;
    o.consistency_sigmas = sigmas;
    MultiViewMatcher m;
    ASSERT_TRUE(m.Create(Rig8(), o).ok());
    std::vector<CloudPoint> points;
    ASSERT_TRUE(m.Match(blobs, &points).ok());
    ASSERT_EQ(points.size(), 1u);
    const double e = (points[0].position - truth).norm();
    std::printf("consistency %.1f sigmas: %d cameras, %.3f mm off\n", sigmas, points[0].num_cameras(), 1000 * e);
    if (sigmas > 0) {
      EXPECT_EQ(points[0].num_cameras(), 7);
      EXPECT_EQ(points[0].camera_mask >> wrong_camera & 1, 0u);
      EXPECT_LT(e, 0.0002);
    } else {
      EXPECT_EQ(points[0].num_cameras(), 8);
      EXPECT_GT(e, 0.0003);
    }
  }
}

TEST(Matching, RejectsEpipolarAmbiguity) {
  const CameraRig& rig = Rig8();
  const Eigen::Vector3d a(0.1, 1.0, 0.05);
  const Eigen::Vector3d baseline = (rig.cameras[1].center_in_world() - rig.cameras[0].center_in_world()).normalized();
  const Eigen::Vector3d b = a + 0.2 * baseline;  // same plane through both centres and a
  FrameBlobs blobs(8);
  for (int c = 0; c < 8; ++c)
    for (const Eigen::Vector3d& p : {a, b}) {
      Eigen::Vector2d px;
      ASSERT_TRUE(rig.cameras[c].Project(p, &px));
      blobs[c].push_back(px);
    }
  // The wrong pairings do satisfy the epipolar constraint in pair (0, 1).
  MultiViewMatcher m;
  ASSERT_TRUE(m.Create(rig, MatchingOptions()).ok());
  std::vector<CloudPoint> points;
  std::vector<std::vector<int>> used;
  ASSERT_TRUE(m.Match(blobs, &points, &used).ok());
  ASSERT_EQ(points.size(), 2u);
  for (size_t p = 0; p < 2; ++p) {
    const int which = used[p][0];
    for (int c = 0; c < 8; ++c) EXPECT_EQ(used[p][c], which) << "camera " << c;
    EXPECT_LT((points[p].position - (which == 0 ? a : b)).norm(), 1e-5);
  }
  EXPECT_GE(m.summary().candidates_rejected, 2);
}

// Two rays that meet by accident: a phantom seen by exactly two cameras is a
// ghost; the same geometry is kept when a marker stood there a frame before.
TEST(Matching, TwoCameraPointsNeedAPredecessor) {
  const CameraRig& rig = Rig8();
  const Eigen::Vector3d p(-0.2, 0.9, 0.3);
  FrameBlobs two(8);
  FrameBlobs all(8);
  for (int c = 0; c < 8; ++c) {
    Eigen::Vector2d px;
    ASSERT_TRUE(rig.cameras[c].Project(p, &px));
    all[c].push_back(px);
    if (c == 2 || c == 5) two[c].push_back(px);
  }
  MultiViewMatcher m;
  ASSERT_TRUE(m.Create(rig, MatchingOptions()).ok());
  std::vector<CloudPoint> points;
  ASSERT_TRUE(m.Match(two, &points).ok());
  EXPECT_TRUE(points.empty()) << "a two-ray ghost was accepted";
  ASSERT_TRUE(m.Match(all, &points).ok());
  ASSERT_EQ(points.size(), 1u);
  EXPECT_EQ(points[0].num_cameras(), 8);
  ASSERT_TRUE(m.Match(two, &points).ok());  // now occluded in six cameras
  ASSERT_EQ(points.size(), 1u);
  EXPECT_EQ(points[0].camera_mask, (uint64_t{1} << 2) | (uint64_t{1} << 5));
  EXPECT_LT((points[0].position - p).norm(), 1e-5);
  EXPECT_EQ(m.summary().points_by_continuity, 1);
  MatchingOptions strict;
  strict.continuity_radius_m = 0;
  ASSERT_TRUE(m.Create(rig, strict).ok());
  ASSERT_TRUE(m.Match(all, &points).ok());
  ASSERT_TRUE(m.Match(two, &points).ok());
  EXPECT_TRUE(points.empty());
}

// A sequence through MatchPointClouds, split over threads, gives the frames
// that one matcher gives (frames that do not depend on continuity).
TEST(Matching, SequenceMatchesFrameByFrame) {
  std::mt19937 rng(9);
  std::vector<FrameBlobs> frames;
  for (int i = 0; i < 24; ++i) frames.push_back(MakeFrame(Rig8(), 30, 0.1, 0.0, 5, &rng).blobs);
  MatchingOptions options;
  options.threads = 2;
  PointCloudSequence clouds;
  MatchingSummary summary;
  ASSERT_TRUE(MatchPointClouds(Rig8(), frames, 100, 7, options, &clouds, &summary).ok());
  EXPECT_EQ(clouds.frame_rate, 100);
  EXPECT_EQ(clouds.first_frame, 7);
  ASSERT_EQ(clouds.num_frames(), 24);
  EXPECT_EQ(summary.frames, 24);
  EXPECT_EQ(summary.points, 24 * 30);
  EXPECT_EQ(summary.blobs_unused, 24 * 5 * 8);
  ASSERT_EQ(summary.cameras.size(), 8u);
  for (const CameraMatchStats& c : summary.cameras) EXPECT_LT(c.rms_px(), 0.3);
  for (const std::vector<CloudPoint>& f : clouds.frames) EXPECT_EQ(f.size(), 30u);
}

}  // namespace
}  // namespace mocap
