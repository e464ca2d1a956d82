#include "capture/triangulation.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <random>

#include "capture/openpose_json.h"
#include "data/camera_files.h"
#include "data/formats.h"
#include "data/io.h"
#include "data/trc.h"
#include "tests/support/cli_runner.h"
#include "tests/support/test_paths.h"

namespace mocap {
namespace {
namespace fs = std::filesystem;

// A camera at `center` looking at `target` (world Y up), f = 1000 px, 1280x960.
Camera LookAt(const std::string& name, const Eigen::Vector3d& center, const Eigen::Vector3d& target) {
  Camera c;
  c.name = name;
  c.width = 1280;
  c.height = 960;
  c.K << 1000, 0, 640, 0, 1000, 480, 0, 0, 1;
  const Eigen::Vector3d z = (target - center).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitY()).normalized();
  const Eigen::Vector3d y = z.cross(x);  // image y points down
  Eigen::Matrix3d r;
  r.row(0) = x;
  r.row(1) = y;
  r.row(2) = z;
  c.cam_from_world = Rigid3d(Eigen::Quaterniond(r), -(r * center));
  return c;
}

CameraRig ThreeCameras() {
  CameraRig rig;
  const Eigen::Vector3d target(0, 1, 0);
  rig.cameras = {LookAt("a", {3, 1.5, 0.5}, target), LookAt("b", {-0.5, 2, 3}, target),
                 LookAt("c", {-2.5, 1.2, -2}, target)};
  return rig;
}

std::vector<Observation2d> Observe(const CameraRig& rig, const Eigen::Vector3d& point) {
  std::vector<Observation2d> obs;
  for (int i = 0; i < static_cast<int>(rig.cameras.size()); ++i) {
    Eigen::Vector2d pixel;
    EXPECT_TRUE(rig.cameras[i].Project(point, &pixel));
    obs.push_back({i, pixel, 1.0});
  }
  return obs;
}

TEST(Triangulation, InvalidOptionsAreRefused) {
  std::string error;
  TriangulationOptions o;
  EXPECT_TRUE(o.IsValid(&error));
  o.min_cameras = 1;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("min_cameras"), std::string::npos);
  o = {};
  o.max_reprojection_error_px = 0;
  EXPECT_FALSE(o.IsValid(&error));
  o = {};
  o.pixel_noise_px = NAN;
  EXPECT_FALSE(o.IsValid(&error));
  TrackTriangulationOptions t;
  EXPECT_TRUE(t.IsValid(&error));
  t.min_confidence = 1.5;
  EXPECT_FALSE(t.IsValid(&error));
  t = {};
  t.frame_rate = 0;
  EXPECT_FALSE(t.IsValid(&error));
  MarkerTrajectories m;
  const Status s = TriangulateTracks(ThreeCameras(), {}, t, &m);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("frame_rate"), std::string::npos) << s.message();
}

TEST(Triangulation, ExactProjectionsGiveThePoint) {
  const CameraRig rig = ThreeCameras();
  const Eigen::Vector3d truth(0.1, 1.2, -0.3);
  const TriangulatedPoint t = TriangulatePoint(rig, Observe(rig, truth), {});
  ASSERT_TRUE(t.ok);
  EXPECT_LT((t.point_in_world - truth).norm(), 1e-9);
  EXPECT_LT(t.reprojection_error_px, 1e-6);
  EXPECT_EQ(t.cameras, (std::vector<int>{0, 1, 2}));
  EXPECT_EQ(t.cameras_excluded, 0);
  // The covariance is the inverse information: positive, millimetre-sized at
  // 1 px noise, f = 1000 px and ~3 m range (1 px ~ 3 mm at the range).
  EXPECT_GT(t.uncertainty_m, 1e-4);
  EXPECT_LT(t.uncertainty_m, 5e-3);
  EXPECT_GT(t.covariance.determinant(), 0);
}

TEST(Triangulation, OutlierCameraIsExcluded) {
  const CameraRig rig = ThreeCameras();
  const Eigen::Vector3d truth(0.1, 1.2, -0.3);
  for (auto search : {TriangulationOptions::Search::kAllSubsets, TriangulationOptions::Search::kGreedy}) {
    for (int bad = 0; bad < 3; ++bad) {
      std::vector<Observation2d> obs = Observe(rig, truth);
      obs[bad].pixel.x() += 200;
      TriangulationOptions o;
      o.search = search;
      // With all three cameras the error is far above 15 px.
      Eigen::Vector3d all;
      ASSERT_TRUE(TriangulateDlt(rig, obs, false, &all));
      EXPECT_GT((all - truth).norm(), 0.01);
      const TriangulatedPoint t = TriangulatePoint(rig, obs, o);
      ASSERT_TRUE(t.ok) << bad;
      EXPECT_LT((t.point_in_world - truth).norm(), 1e-9);
      EXPECT_EQ(t.cameras_excluded, 1);
      EXPECT_EQ(std::count(t.cameras.begin(), t.cameras.end(), bad), 0);
      EXPECT_EQ(t.cameras.size(), 2u);
    }
  }
  // Two cameras that disagree cannot be reduced further: the point fails.
  std::vector<Observation2d> two = Observe(rig, truth);
  two.pop_back();
  two[0].pixel.y() += 200;
  EXPECT_FALSE(TriangulatePoint(rig, two, {}).ok);
  // One camera is never enough.
  two.pop_back();
  EXPECT_FALSE(TriangulatePoint(rig, two, {}).ok);
}

TEST(Triangulation, DistortionIsInvertedAndUsed) {
  CameraRig rig = ThreeCameras();
  for (Camera& c : rig.cameras) c.distortion = {-0.25, 0.08, 0.001, -0.0015, -0.01};
  const Eigen::Vector3d truth(0.6, 1.7, 0.6);  // well off every optical axis
  for (const Camera& c : rig.cameras) {
    Eigen::Vector2d distorted;
    ASSERT_TRUE(c.Project(truth, &distorted));
    const Eigen::Vector3d p = c.K * (c.cam_from_world * truth);
    const Eigen::Vector2d ideal = p.head<2>() / p.z();
    EXPECT_GT((distorted - ideal).norm(), 1.0);  // the distortion matters here
    EXPECT_LT((UndistortPixel(c, distorted) - ideal).norm(), 1e-9);
  }
  TriangulationOptions o;
  o.use_distortion = true;
  o.refine_iterations = 5;
  const TriangulatedPoint t = TriangulatePoint(rig, Observe(rig, truth), o);
  ASSERT_TRUE(t.ok);
  EXPECT_LT((t.point_in_world - truth).norm(), 1e-9);
  // Ignoring the distortion is measurably wrong on the same pixels.
  o.use_distortion = false;
  const TriangulatedPoint pinhole = TriangulatePoint(rig, Observe(rig, truth), o);
  EXPECT_GT((pinhole.point_in_world - truth).norm(), 1e-4);
}

TEST(Triangulation, RefinementAndCovarianceMatchMonteCarlo) {
  // Fixed-seed noise of sigma = 1 px: the refined estimates scatter as the
  // first-order covariance sigma^2 (J^T J)^-1 predicts.
  const CameraRig rig = ThreeCameras();
  const Eigen::Vector3d truth(0.1, 1.2, -0.3);
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0, 1);
  TriangulationOptions o;
  o.refine_iterations = 5;
  o.max_reprojection_error_px = 1e9;
  const TriangulatedPoint exact = TriangulatePoint(rig, Observe(rig, truth), o);
  ASSERT_TRUE(exact.ok);
  const int trials = 4000;
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  double refined_cost = 0, dlt_cost = 0;
  for (int k = 0; k < trials; ++k) {
    std::vector<Observation2d> obs = Observe(rig, truth);
    for (Observation2d& ob : obs) ob.pixel += Eigen::Vector2d(noise(rng), noise(rng));
    const TriangulatedPoint t = TriangulatePoint(rig, obs, o);
    ASSERT_TRUE(t.ok);
    const Eigen::Vector3d d = t.point_in_world - truth;
    scatter += d * d.transpose() / trials;
    Eigen::Vector3d dlt;
    ASSERT_TRUE(TriangulateDlt(rig, obs, false, &dlt));
    for (const Observation2d& ob : obs) {
      Eigen::Vector2d a, b;
      ASSERT_TRUE(rig.cameras[ob.camera].Project(t.point_in_world, &a));
      ASSERT_TRUE(rig.cameras[ob.camera].Project(dlt, &b));
      refined_cost += (a - ob.pixel).squaredNorm();
      dlt_cost += (b - ob.pixel).squaredNorm();
    }
  }
  EXPECT_LE(refined_cost, dlt_cost);  // Gauss–Newton never ends worse than its start
  const double predicted = exact.covariance.trace(), measured = scatter.trace();
  EXPECT_NEAR(measured / predicted, 1.0, 0.1) << "predicted " << predicted << " m^2, measured " << measured;
}

TEST(Triangulation, ShortGapsAreFilledLongOnesLeft) {
  MarkerTrajectories m;
  m.frame_rate = 100;
  m.labels = {"A"};
  m.Resize(40, 1);
  auto cubic = [](double f) { return Eigen::Vector3d(0.001 * f * f * f - 0.02 * f, 1 + 0.01 * f, -0.5 * f); };
  for (int f = 0; f < 40; ++f) {
    m.positions[f] = cubic(f);
    m.states[f] = SampleState::kMeasured;
  }
  auto clear = [&](int from, int to) {
    for (int f = from; f < to; ++f) {
      m.positions[f] = Eigen::Vector3d::Constant(NAN);
      m.states[f] = SampleState::kMissing;
    }
  };
  clear(0, 2);    // at the start: stays missing
  clear(5, 8);    // 3 frames: filled exactly (a not-a-knot spline reproduces a cubic)
  clear(12, 24);  // 12 frames > 9: stays missing
  EXPECT_EQ(FillShortGaps(9, &m), 3);
  for (int f = 5; f < 8; ++f) {
    EXPECT_EQ(m.state(f, 0), SampleState::kFilled);
    EXPECT_LT((m.position(f, 0) - cubic(f)).norm(), 1e-9) << f;
  }
  EXPECT_FALSE(m.valid(0, 0));
  EXPECT_FALSE(m.valid(12, 0));
  EXPECT_FALSE(m.valid(23, 0));
  EXPECT_TRUE(m.Validate().ok());
}

TEST(Triangulation, TracksFromLabelledViews) {
  const CameraRig rig = ThreeCameras();
  std::vector<LabelledView> views(3);
  const Eigen::Vector3d a(0.1, 1.2, -0.3), b(-0.3, 0.4, 0.2);
  for (int c = 0; c < 3; ++c) {
    views[c].source = "cam" + std::to_string(c) + ".csv";
    for (int f = 10; f < 13; ++f) {
      Eigen::Vector2d pa, pb;
      ASSERT_TRUE(rig.cameras[c].Project(a, &pa));
      ASSERT_TRUE(rig.cameras[c].Project(b, &pb));
      views[c].points.points.push_back({f, "A", pa.x(), pa.y(), 1, true, 1});
      // B: too unsure in camera 2 at frame 11, so seen by two cameras there.
      views[c].points.points.push_back({f, "B", pb.x(), pb.y(), c == 2 && f == 11 ? 0.1 : 0.9, true, 1});
    }
  }
  TrackTriangulationOptions o;
  o.labels = {"B"};
  MarkerTrajectories m;
  TrackTriangulationSummary s;
  Status st = TriangulateTracks(rig, views, o, &m, &s);
  ASSERT_TRUE(st.ok()) << st.message();
  ASSERT_EQ(m.labels, (std::vector<std::string>{"B", "A"}));
  EXPECT_EQ(m.first_frame, 10);
  EXPECT_EQ(m.num_frames, 3);
  EXPECT_EQ(s.measured, 6);
  EXPECT_EQ(s.cameras_used[m.Index(1, 0)], 2);
  EXPECT_EQ(s.cameras_used[m.Index(1, 1)], 3);
  for (int f = 0; f < 3; ++f) {
    EXPECT_LT((m.position(f, 1) - a).norm(), 1e-9);
    EXPECT_LT((m.position(f, 0) - b).norm(), 1e-9);
  }
  EXPECT_TRUE(m.Validate().ok());

  // Bad inputs: count, duplicate label, unlabelled point.
  std::vector<LabelledView> two(views.begin(), views.begin() + 2);
  st = TriangulateTracks(rig, two, o, &m);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("2 2D sources for 3 cameras"), std::string::npos) << st.message();
  std::vector<LabelledView> dup = views;
  dup[1].points.points.push_back(dup[1].points.points[0]);
  st = TriangulateTracks(rig, dup, o, &m);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("cam1.csv: frame 10: label 'A' appears twice"), std::string::npos) << st.message();
  std::vector<LabelledView> anon = views;
  anon[2].points.points[3].label = "";
  st = TriangulateTracks(rig, anon, o, &m);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("cam2.csv"), std::string::npos) << st.message();
}

TEST(OpenPoseJson, FramesAndBadInput) {
  std::vector<std::string> layout;
  ASSERT_TRUE(KeypointLayout("body25b", &layout));
  ASSERT_EQ(layout.size(), 25u);
  EXPECT_EQ(layout[17], "Neck");
  EXPECT_EQ(layout[24], "RHeel");
  std::vector<std::string> body25;
  ASSERT_TRUE(KeypointLayout("BODY_25", &body25));
  EXPECT_EQ(body25[8], "MidHip");
  EXPECT_FALSE(KeypointLayout("coco", &body25));

  Points2d p;
  // Keypoint 3 written as OpenPose's "not detected" triple.
  std::string kp;
  for (int k = 0; k < 25; ++k)
    kp += std::string(k ? ", " : "") +
          (k == 3 ? "0, 0, 0" : std::to_string(10 + k) + ", " + std::to_string(20 + k) + ", 0.5");
  Status st = ParseOpenPoseFrame("f.json", "{\"people\": [{\"pose_keypoints_2d\": [" + kp + "]}]}", 7, layout, &p);
  ASSERT_TRUE(st.ok()) << st.message();
  ASSERT_EQ(p.points.size(), 24u);
  EXPECT_EQ(p.points[3].label, "REar");
  EXPECT_EQ(p.points[3].x, 14);
  EXPECT_EQ(p.points[3].frame, 7);
  EXPECT_EQ(p.points[3].confidence, 0.5);
  for (const char* empty :
       {"{\"people\": []}", "{\"people\": [{}]}", "{}", "{\"people\": [{\"pose_keypoints_2d\": null}]}"}) {
    Points2d e;
    EXPECT_TRUE(ParseOpenPoseFrame("e.json", empty, 0, layout, &e).ok()) << empty;
    EXPECT_TRUE(e.points.empty());
  }
  struct Bad {
    const char* text;
    const char* cause;
  };
  for (const Bad& bad : {Bad{"hello", "e.json: not JSON"}, Bad{"{\"people\": 3}", "e.json: people: not an array"},
                         Bad{"{\"people\": [{\"pose_keypoints_2d\": [1, 2, 0.5]}]}", "3 numbers, expected 75"},
                         Bad{"[1]", "not a JSON object"}}) {
    Points2d e;
    st = ParseOpenPoseFrame("e.json", bad.text, 0, layout, &e);
    EXPECT_FALSE(st.ok()) << bad.text;
    EXPECT_NE(st.message().find(bad.cause), std::string::npos) << st.message();
    EXPECT_EQ(st.message().find('\n'), std::string::npos);
  }
  std::string nan_kp = kp;
  nan_kp.replace(nan_kp.rfind("0.5"), 3, "1.5");
  st = ParseOpenPoseFrame("e.json", "{\"people\": [{\"pose_keypoints_2d\": [" + nan_kp + "]}]}", 0, layout, &p);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("RHeel"), std::string::npos) << st.message();
  EXPECT_EQ(p.points.size(), 24u);  // nothing appended by the failed frame
  // Truncated at every offset: an error or (for a valid prefix) fine, never a crash.
  const std::string whole = "{\"people\": [{\"pose_keypoints_2d\": [" + kp + "]}]}";
  for (size_t n = 0; n < whole.size(); ++n) {
    Points2d e;
    EXPECT_FALSE(ParseOpenPoseFrame("t.json", whole.substr(0, n), 0, layout, &e).ok()) << n;
  }
}

constexpr char kDemo[] = "multicam_pose2sim_demo/";

// The expected TRC read by ReadTrc holds (Y, Z, X) of the calibration's Z-up
// world; ours is YupFromZup of that world: (X, Z, -Y). So ours = (e.z, e.y, -e.x).
Eigen::Vector3d OursFromExpected(const Eigen::Vector3d& e) { return Eigen::Vector3d(e.z(), e.y(), -e.x()); }

struct Differences {
  double median = NAN, p90 = NAN, max = NAN;
  size_t count = 0;
};

Differences Compare(const MarkerTrajectories& ours, const MarkerTrajectories& expected) {
  std::vector<double> d;
  for (int k = 0; k < expected.num_markers(); ++k) {
    const int j = ours.Find(expected.labels[k]);
    EXPECT_GE(j, 0) << expected.labels[k];
    if (j < 0) continue;
    for (int f = 0; f < expected.num_frames; ++f)
      if (ours.state(f, j) == SampleState::kMeasured && expected.valid(f, k))
        d.push_back((ours.position(f, j) - OursFromExpected(expected.position(f, k))).norm());
  }
  Differences out;
  out.count = d.size();
  if (d.empty()) return out;
  std::sort(d.begin(), d.end());
  out.median = d[d.size() / 2];
  out.p90 = d[d.size() * 9 / 10];
  out.max = d.back();
  return out;
}

TEST(TriangulationReal, ReproducesPose2SimDemo) {
  MOCAP_REAL_FILE(calib, std::string(kDemo) + "calibration/Calib_qualisys.toml");
  MOCAP_REAL_FILE(trc, std::string(kDemo) + "expected/S00_P00_T01_BalancingTrial_0-100.trc");
  CameraRig rig;
  Status st = ReadCameraRig(calib, &rig);
  ASSERT_TRUE(st.ok()) << st.message();
  ASSERT_EQ(rig.cameras.size(), 4u);
  std::vector<std::string> layout;
  ASSERT_TRUE(KeypointLayout("body25b", &layout));
  std::vector<LabelledView> views(4);
  for (int c = 0; c < 4; ++c) {
    views[c].source = testing::RealFile(std::string(kDemo) + "pose-associated/cam0" + std::to_string(c + 1) + "_json");
    st = ReadOpenPoseFolder(views[c].source, layout, &views[c].points);
    ASSERT_TRUE(st.ok()) << st.message();
  }
  // The quirk: cam03.0052.json is {"people": [{}]}: no point at frame 52 in camera 3.
  for (const Point2d& p : views[2].points.points) EXPECT_NE(p.frame, 52);
  MarkerTrajectories expected;
  st = ReadTrc(trc, &expected);
  ASSERT_TRUE(st.ok()) << st.message();
  ASSERT_EQ(expected.num_frames, 100);
  ASSERT_EQ(expected.num_markers(), 21);
  // Frame 1 RHip as the MANIFEST gives it.
  EXPECT_LT((expected.position(0, expected.Find("RHip")) - Eigen::Vector3d(-0.064972, 0.901505, -1.400589)).norm(),
            1e-6);

  TrackTriangulationOptions o;  // Pose2Sim's settings: 15 px, 0.3, 2 cameras, pinhole
  o.frame_rate = 60;
  o.labels = layout;
  for (auto search : {TriangulationOptions::Search::kAllSubsets, TriangulationOptions::Search::kGreedy}) {
    o.point.search = search;
    MarkerTrajectories ours;
    TrackTriangulationSummary s;
    st = TriangulateTracks(rig, views, o, &ours, &s);
    ASSERT_TRUE(st.ok()) << st.message();
    ASSERT_EQ(ours.num_frames, 100);
    ASSERT_EQ(ours.first_frame, 0);
    const Differences d = Compare(ours, expected);
    std::printf("[ figures ] %s search: %zu samples, median %.6f mm, p90 %.6f mm, max %.6f mm; %s\n",
                search == TriangulationOptions::Search::kGreedy ? "greedy" : "all-subsets", d.count, 1e3 * d.median,
                1e3 * d.p90, 1e3 * d.max, s.OneLine().c_str());
    // MANIFEST: 2100 point-frames of which Pose2Sim skipped 6 (then interpolated them).
    EXPECT_EQ(d.count, 2094u);
    EXPECT_LE(d.median, 0.002);
    EXPECT_LE(d.p90, 0.005);
    if (search == TriangulationOptions::Search::kAllSubsets) {
      // Pose2Sim's own search: the same numbers, within the TRC's printed precision.
      EXPECT_LE(d.max, 1e-6);
      // The 6 samples both filled: the same not-a-knot spline as scipy's interp1d 'cubic'.
      std::vector<double> filled;
      for (int k = 0; k < expected.num_markers(); ++k) {
        const int j = ours.Find(expected.labels[k]);
        for (int f = 0; f < 100; ++f)
          if (ours.state(f, j) == SampleState::kFilled)
            filled.push_back((ours.position(f, j) - OursFromExpected(expected.position(f, k))).norm());
      }
      EXPECT_EQ(filled.size(), 6u);
      for (double d6 : filled) EXPECT_LE(d6, 1e-6);
      std::printf("[ figures ] gap-filled samples: %zu, max difference %.3f mm\n", filled.size(),
                  filled.empty() ? 0.0 : 1e3 * *std::max_element(filled.begin(), filled.end()));
    }
  }
  {
    // With the lens distortion and 3 Gauss-Newton steps (not what Pose2Sim did): for the report only.
    TrackTriangulationOptions u = o;
    u.point.search = TriangulationOptions::Search::kAllSubsets;
    u.point.use_distortion = true;
    u.point.refine_iterations = 3;
    MarkerTrajectories ours;
    TrackTriangulationSummary s;
    ASSERT_TRUE(TriangulateTracks(rig, views, u, &ours, &s).ok());
    const Differences d = Compare(ours, expected);
    std::printf("[ figures ] undistort + refine: %zu samples, median %.3f mm, p90 %.3f mm, max %.3f mm; %s\n", d.count,
                1e3 * d.median, 1e3 * d.p90, 1e3 * d.max, s.OneLine().c_str());
  }
  // Without the camera exclusion the answer is visibly worse (MANIFEST: p90 56 mm).
  o.point.max_reprojection_error_px = 1e9;
  MarkerTrajectories all;
  ASSERT_TRUE(TriangulateTracks(rig, views, o, &all).ok());
  EXPECT_GT(Compare(all, expected).p90, 0.02);
}

std::string DemoJson(int camera) {
  return testing::RealFile(std::string(kDemo) + "pose-associated/cam0" + std::to_string(camera) + "_json");
}

TEST(TriangulationCli, WritesTrcAndRefusesBadInput) {
  MOCAP_REAL_FILE(calib, std::string(kDemo) + "calibration/Calib_qualisys.toml");
  const std::string out = (fs::path(testing::TempDir()) / "tri.trc").string();
  testing::CliResult r = testing::RunMocap({"triangulate", calib, "--points2d", DemoJson(1), "--points2d", DemoJson(2),
                                            "--points2d", DemoJson(3), "--points2d", DemoJson(4), "--keypoints",
                                            "body25b", "--min-confidence", "0.3", "--fps", "60", "--out", out});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  MarkerTrajectories m;
  Status st = ReadTrc(out, &m);
  ASSERT_TRUE(st.ok()) << st.message();
  EXPECT_TRUE(m.num_markers() == 21 || m.num_markers() == 25) << m.num_markers();
  EXPECT_EQ(m.num_frames, 100);
  EXPECT_DOUBLE_EQ(m.frame_rate, 60);

  // Three sources for four cameras.
  r = testing::RunMocap({"triangulate", calib, "--points2d", DemoJson(1), "--points2d", DemoJson(2), "--points2d",
                         DemoJson(3), "--out", out});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("3 sources given, but"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  // A missing folder.
  const std::string missing = (fs::path(testing::TempDir()) / "no_such_json").string();
  r = testing::RunMocap({"triangulate", calib, "--points2d", DemoJson(1), "--points2d", missing, "--points2d",
                         DemoJson(3), "--points2d", DemoJson(4), "--out", out});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(missing + ": no such file or folder"), std::string::npos) << r.err;
  // A JSON frame that is not JSON.
  const std::string bad_dir = (fs::path(testing::TempDir()) / "bad_json").string();
  fs::create_directories(bad_dir);
  const std::string bad = bad_dir + "/cam02.0003.json";
  ASSERT_TRUE(WriteFileAtomic(bad, "this is not json {").ok());
  r = testing::RunMocap({"triangulate", calib, "--points2d", DemoJson(1), "--points2d", bad_dir, "--points2d",
                         DemoJson(3), "--points2d", DemoJson(4), "--out", out});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(bad + ": not JSON"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  // The earlier output is untouched by the failed runs.
  EXPECT_TRUE(ReadTrc(out, &m).ok());
  EXPECT_EQ(m.num_frames, 100);
}

TEST(TriangulationCli, CsvSourcesToC3d) {
  // Our YAML calibration + points2d CSVs (one with a confidence column) -> C3D.
  const CameraRig rig = ThreeCameras();
  const std::string dir = testing::TempDir();
  const std::string calib = dir + "/cameras.yaml";
  ASSERT_TRUE(WriteCameraRig(calib, rig).ok());
  const Eigen::Vector3d a(0.1, 1.2, -0.3);
  std::vector<std::string> args = {"triangulate", calib};
  for (int c = 0; c < 3; ++c) {
    Points2d p;
    p.has_confidence = c == 1;
    for (int f = 0; f < 5; ++f) {
      const Eigen::Vector3d at = a + Eigen::Vector3d(0.01 * f, 0, 0);
      Eigen::Vector2d px;
      ASSERT_TRUE(rig.cameras[c].Project(at, &px));
      p.points.push_back({f, "LASI", px.x(), px.y(), 1, true, 1});
    }
    const std::string csv = dir + "/cam" + std::to_string(c) + ".csv";
    ASSERT_TRUE(WritePoints2dCsv(csv, p).ok());
    args.insert(args.end(), {"--points2d", csv});
  }
  const std::string out = dir + "/out.c3d";
  args.insert(args.end(), {"--fps", "100", "--out", out});
  const testing::CliResult r = testing::RunMocap(args);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  MarkerTrajectories m;
  const Status st = ReadMarkerFile(out, &m);
  ASSERT_TRUE(st.ok()) << st.message();
  ASSERT_EQ(m.num_markers(), 1);
  ASSERT_EQ(m.num_frames, 5);
  EXPECT_DOUBLE_EQ(m.frame_rate, 100);
  for (int f = 0; f < 5; ++f) {
    ASSERT_TRUE(m.valid(f, 0));
    // C3D keeps float32 millimetres: ~1e-4 mm at this range.
    EXPECT_LT((m.position(f, 0) - (a + Eigen::Vector3d(0.01 * f, 0, 0))).norm(), 1e-6) << f;
  }
  // An unknown layout and a source that is neither a folder nor a CSV.
  std::vector<std::string> bad = args;
  bad.insert(bad.end(), {"--keypoints", "coco"});
  testing::CliResult b = testing::RunMocap(bad);
  EXPECT_EQ(b.exit_code, 2);
  EXPECT_NE(b.err.find("unknown layout 'coco'"), std::string::npos) << b.err;
  bad = args;
  bad[3] = calib;  // the YAML given as camera 0's 2D points
  b = testing::RunMocap(bad);
  EXPECT_EQ(b.exit_code, 2);
  EXPECT_NE(b.err.find(calib + ": not a folder of OpenPose JSON frames or a .csv"), std::string::npos) << b.err;
}

}  // namespace
}  // namespace mocap
