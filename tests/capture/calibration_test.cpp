#include "capture/calibration.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "capture/frame_source.h"
#include "data/board.h"
#include "data/io.h"
#include "data/rotation.h"
#include "playback/studio.h"
#include "playback/studio_board.h"
#include "tests/support/test_paths.h"

namespace mocap {
namespace {
namespace fs = std::filesystem;

// A small studio take: 4 cameras at 640x512 round a compact volume (so the
// board's tags span ~20-40 px), 5 carried poses per camera, 3 floor frames.
struct SmallTake {
  CameraRig truth;
  std::string dir;
};

CalibrationFootageOptions TakeOptions() {
  CalibrationFootageOptions o;
  o.poses_per_camera = 5;
  o.coverage_poses_per_camera = 0;  // volume poses only: Calibration.PlannedBoardPath* tests the coverage plan
  o.floor_frames = 3;
  o.threads = 2;
  o.seed = 3;
  return o;
}

const SmallTake& Take() {
  static const SmallTake take = [] {
    SmallTake t;
    const Eigen::AlignedBox3d volume(Eigen::Vector3d(-0.5, 0, -0.5), Eigen::Vector3d(0.5, 1.6, 0.5));
    EXPECT_TRUE(PlaceStudioCameras(volume, 4, 640, 512, 60, 7, &t.truth).ok());
    t.dir = testing::TempDir() + "/take";
    const Status s = RenderCalibrationFootage(t.truth, DefaultBoard(), TakeOptions(), t.dir);
    EXPECT_TRUE(s.ok()) << s.message();
    return t;
  }();
  return take;
}

CameraCalibrationOptions TestOptions() {
  CameraCalibrationOptions o;
  o.threads = 2;
  o.detector.threads = 2;
  return o;
}

void CopyTake(const std::string& to) { fs::copy(Take().dir, to, fs::copy_options::recursive); }

TEST(Calibration, InvalidOptionsAreRefused) {
  auto refused = [](auto edit, const std::string& cause) {
    CameraCalibrationOptions o;
    edit(o);
    std::string why;
    EXPECT_FALSE(o.IsValid(&why));
    EXPECT_NE(why.find(cause), std::string::npos) << why;
    CameraRig rig;
    const Status s = CalibrateTake("/nonexistent", DefaultBoard(), o, &rig, nullptr);
    EXPECT_NE(s.message().find(cause), std::string::npos) << s.message();
  };
  refused([](auto& o) { o.detector.decimate = 0.5; }, "decimate");
  refused([](auto& o) { o.min_tags_per_view = 0; }, "min_tags_per_view");
  refused([](auto& o) { o.huber_px = NAN; }, "huber_px");
  refused([](auto& o) { o.min_view_sigma_px = 0; }, "min_view_sigma_px");
  refused([](auto& o) { o.max_rms_px = 0; }, "max_rms_px");
  TagDetector detector;
  EXPECT_FALSE(detector.Create("tag99x", {}).ok());
}

// Corner accuracy against the truth: the board poses the renderer used,
// projected by the true cameras. Raw apriltag corners vs refined ones.
TEST(Calibration, DetectedCornersMatchTheTruth) {
  const SmallTake& take = Take();
  const BoardLayout board = DefaultBoard();
  std::vector<Rigid3d> poses;
  ASSERT_TRUE(CalibrationBoardPoses(take.truth, board, TakeOptions(), &poses).ok());
  double rms[2] = {0, 0};
  Eigen::Vector2d mean[2] = {Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};
  int n[2] = {0, 0};
  for (int refine = 0; refine < 2; ++refine) {
    TagDetectorOptions o;
    o.refine_corners = refine == 1;
    TagDetector detector;
    ASSERT_TRUE(detector.Create("tag36h11", o).ok());
    for (const Camera& cam : take.truth.cameras) {
      FrameSource source;
      ASSERT_TRUE(source.Open(take.dir + "/calibration/" + cam.name + ".mkv").ok());
      ASSERT_EQ(source.frame_count(), static_cast<int>(poses.size()));
      std::vector<unsigned char> grey(static_cast<size_t>(cam.width) * cam.height);
      std::vector<TagDetection> found;
      for (size_t f = 0; f < poses.size(); ++f) {
        ASSERT_TRUE(source.Read(grey.data()).ok());
        detector.Detect(grey.data(), cam.width, cam.height, &found);
        for (const TagDetection& d : found) {
          const int index = board.IndexOf(d.id);
          ASSERT_GE(index, 0);
          const auto corners = board.TagCorners(index);
          for (int k = 0; k < 4; ++k) {
            Eigen::Vector2d px;
            ASSERT_TRUE(cam.Project(poses[f] * corners[k], &px));
            rms[refine] += (px - d.corners[k]).squaredNorm();
            mean[refine] += d.corners[k] - px;
            ++n[refine];
          }
        }
      }
    }
    rms[refine] = std::sqrt(rms[refine] / (2 * n[refine]));
    mean[refine] /= n[refine];
  }
  std::printf("corner RMS per axis: detector %.4f px (%d corners), refined %.4f px (%d)\n", rms[0], n[0], rms[1], n[1]);
  std::printf("mean corner offset (detected - truth): detector %+.4f %+.4f px, refined %+.4f %+.4f px\n", mean[0].x(),
              mean[0].y(), mean[1].x(), mean[1].y());
  EXPECT_EQ(n[0], n[1]);
  EXPECT_LT(mean[1].norm(), 0.02);
  EXPECT_GT(n[0], 4000);
  EXPECT_LT(rms[1], rms[0]);
}

TEST(Calibration, RecoversTheStudioRig) {
  CameraRig rig;
  CameraCalibrationSummary summary;
  const Status s = CalibrateTake(Take().dir, DefaultBoard(), TestOptions(), &rig, &summary);
  ASSERT_TRUE(s.ok()) << s.message();
  std::printf("%s", summary.Report().c_str());
  EXPECT_TRUE(summary.quality_error.empty()) << summary.quality_error;
  // The three identity frames at the end, found from the images alone.
  EXPECT_EQ(summary.floor_frames, (std::vector<int>{20, 21, 22}));
  EXPECT_NEAR(summary.tag_size_ratio, 1.0, 0.005);
  EXPECT_EQ(summary.unknown_ids_ignored, 0);
  const CameraRig& truth = Take().truth;
  ASSERT_EQ(rig.cameras.size(), truth.cameras.size());
  for (size_t c = 0; c < truth.cameras.size(); ++c) {
    const Camera &got = rig.cameras[c], &want = truth.cameras[c];
    EXPECT_EQ(got.name, want.name);
    const double centre_mm = 1000 * (got.center_in_world() - want.center_in_world()).norm();
    const double angle_deg = AngleBetween(got.cam_from_world.rotation, want.cam_from_world.rotation) * 180 / M_PI;
    const double focal = std::abs(got.K(0, 0) / want.K(0, 0) - 1);
    std::printf("  %s: centre %.3f mm, rotation %.4f deg, focal %.4f%%, cx %+.3f cy %+.3f px, k1 %+.5f (%+.5f)\n",
                got.name.c_str(), centre_mm, angle_deg, 100 * focal, got.K(0, 2) - want.K(0, 2),
                got.K(1, 2) - want.K(1, 2), got.distortion[0], want.distortion[0]);
    // The budgets (1 mm, 0.02 deg, 0.1 %), at half its 1280x1024
    // resolution and only 5 poses per camera; only the RMS bound is looser
    // (0.25 px: the tags span 20-40 px). This take gives RMS 0.07-0.12 px,
    // centres 0.26-0.30 mm, rotations 0.005-0.015 deg, focal <= 0.009 %,
    // principal points within 0.16 px. With every view weighed alike (one
    // bundle pass) it gave centres 1.0-1.6 mm, rotations 0.04-0.11 deg and
    // cam04's cy 1.06 px off: the grazing views tipped the floor.
    EXPECT_LT(summary.cameras[c].rms_px, 0.25) << got.name;
    EXPECT_LT(centre_mm, 1.0) << got.name;
    EXPECT_LT(angle_deg, 0.02) << got.name;
    EXPECT_LT(focal, 0.001) << got.name;
    EXPECT_LT(std::abs(got.K(0, 2) - want.K(0, 2)), 0.5) << got.name;
    EXPECT_LT(std::abs(got.K(1, 2) - want.K(1, 2)), 0.5) << got.name;
  }
}

TEST(Calibration, MissingFootageIsNamed) {
  CameraRig rig;
  const std::string dir = testing::TempDir();
  Status s = CalibrateTake(dir, DefaultBoard(), TestOptions(), &rig, nullptr);
  EXPECT_EQ(s.message(), dir + "/calibration: no such folder");
  fs::create_directories(dir + "/calibration");
  s = CalibrateTake(dir, DefaultBoard(), TestOptions(), &rig, nullptr);
  EXPECT_NE(s.message().find("no camera footage"), std::string::npos) << s.message();

  // A camera with marker footage but no calibration video.
  const std::string take = dir + "/take";
  CopyTake(take);
  fs::create_directories(take + "/videos");
  for (const Camera& c : Take().truth.cameras)
    ASSERT_TRUE(WriteFileAtomic(take + "/videos/" + c.name + ".mkv", "x").ok());
  fs::remove(take + "/calibration/cam03.mkv");
  s = CalibrateTake(take, DefaultBoard(), TestOptions(), &rig, nullptr);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("no calibration footage for camera cam03"), std::string::npos) << s.message();
}

TEST(Calibration, AWrongBoardIsNamed) {
  CameraRig rig;
  // Another tag size with the same spacing: the tag / pitch ratio is off.
  BoardLayout small = DefaultBoard();
  small.tag_size = 0.10;
  Status s = CalibrateTake(Take().dir, small, TestOptions(), &rig, nullptr);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("board.json: tag_size_m 0.1 does not match the footage"), std::string::npos)
      << s.message();
  // (0.12 / 0.16) / (0.10 / 0.14) = 1.05; with spacing 0.04 kept, the true 0.12 m.
  EXPECT_NE(s.message().find("measure 1.05"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("(tag_size_m 0.12 if spacing_m 0.04 is right)"), std::string::npos) << s.message();
  // Other ids: the footage's tags 0-23 are not on a board of ids 100-123.
  BoardLayout other = DefaultBoard();
  other.first_id = 100;
  s = CalibrateTake(Take().dir, other, TestOptions(), &rig, nullptr);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("is not on the board of board.json (tag36h11 ids 100-123)"), std::string::npos)
      << s.message();
  // Another family: nothing decodes, so no camera sees the board.
  BoardLayout family = DefaultBoard();
  family.family = "tag25h9";
  s = CalibrateTake(Take().dir, family, TestOptions(), &rig, nullptr);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("cam01.mkv: the board (tag25h9 ids 0-23"), std::string::npos) << s.message();
}

TEST(Calibration, ACameraThatNeverSeesTheBoardIsNamed) {
  // Replace cam02's footage by one filmed looking away from the volume.
  const std::string take = testing::TempDir() + "/take";
  CopyTake(take);
  const std::string dark = testing::TempDir() + "/dark";
  const CalibrationFootageOptions o = TakeOptions();
  CameraRig one = Take().truth;
  one.cameras[1].cam_from_world =
      Rigid3d(ExpMap(Eigen::Vector3d(0, M_PI, 0)), Eigen::Vector3d::Zero()) * one.cameras[1].cam_from_world;
  ASSERT_TRUE(RenderCalibrationFootage(one, DefaultBoard(), o, dark).ok());
  fs::copy_file(dark + "/calibration/cam02.mkv", take + "/calibration/cam02.mkv", fs::copy_options::overwrite_existing);
  CameraRig rig;
  const Status s = CalibrateTake(take, DefaultBoard(), TestOptions(), &rig, nullptr);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(
      s.message().find("cam02.mkv: the board (tag36h11 ids 0-23, at least 4 tags) is never seen in its 23 frames"),
      std::string::npos)
      << s.message();
}

}  // namespace
}  // namespace mocap

namespace mocap {
namespace {

// Hand-worked: the principal point moved by (1, -2) px moves every pixel of
// the grid by that, so the per-axis RMS is sqrt((1 + 4) / 2) and the worst
// sqrt(5), at any distance; the true camera against itself is exact.
TEST(CalibrationTruth, GridErrorOfAShiftedPrincipalPoint) {
  Camera truth;
  truth.name = "cam01";
  truth.width = 640, truth.height = 480;
  truth.K << 500, 0, 320, 0, 500, 240, 0, 0, 1;
  truth.distortion = {-0.08, 0.01, 1e-4, -1e-4, 0};
  truth.cam_from_world = Rigid3d(ExpMap(Eigen::Vector3d(0.1, -0.2, 0.05)), Eigen::Vector3d(0.3, -1, 4));
  GridError e;
  ASSERT_TRUE(CameraGridError(truth, truth, {2.0, 5.0}, &e));
  EXPECT_LT(e.rms_px, 1e-9);
  // Distortion acts on normalised coordinates, before K: a shifted principal
  // point shifts the distorted pixel exactly.
  Camera shifted = truth;
  shifted.K(0, 2) += 1, shifted.K(1, 2) -= 2;
  ASSERT_TRUE(CameraGridError(truth, shifted, {2.0, 5.0}, &e));
  EXPECT_NEAR(e.rms_px, std::sqrt(2.5), 1e-9);
  EXPECT_NEAR(e.max_px, std::sqrt(5.0), 1e-9);
  // Moved 1 mm along the optical axis: points at 2 m move more than at 5 m.
  Camera moved = truth;
  moved.cam_from_world.translation.z() += 0.001;
  GridError near, far;
  ASSERT_TRUE(CameraGridError(truth, moved, {2.0}, &near));
  ASSERT_TRUE(CameraGridError(truth, moved, {5.0}, &far));
  EXPECT_GT(near.rms_px, 2 * far.rms_px);
  CameraRig a, b;
  a.cameras = {truth};
  b.cameras = {shifted};
  b.cameras[0].name = "cam09";
  std::vector<GridError> errors;
  EXPECT_EQ(CompareWithTruth(a, b, &errors).message(), "truth: no camera cam09");
}

// The volume-only footage of Take() keeps the board near the middle of every
// image: each camera is named as under-covered, and fitted without k3.
TEST(Calibration, UnderCoveredCamerasAreNamed) {
  CameraRig rig;
  CameraCalibrationSummary summary;
  ASSERT_TRUE(CalibrateTake(Take().dir, DefaultBoard(), TestOptions(), &rig, &summary).ok());
  ASSERT_EQ(summary.cameras.size(), 4u);
  ASSERT_EQ(summary.warnings.size(), 4u);
  std::vector<GridError> errors;
  ASSERT_TRUE(CompareWithTruth(Take().truth, rig, &errors).ok());
  for (size_t c = 0; c < 4; ++c) {
    const CameraCalibrationReport& r = summary.cameras[c];
    EXPECT_TRUE(r.under_covered) << r.name;
    EXPECT_LT(r.coverage, 0.6) << r.name;
    EXPECT_LT(r.radial_reach, 0.6) << r.name;
    EXPECT_EQ(r.distortion_terms, "k1 k2 p1 p2") << r.name;
    EXPECT_EQ(rig.cameras[c].distortion[4], 0.0) << r.name;
    EXPECT_EQ(summary.warnings[c].rfind(r.name + " is under-covered: the board reached ", 0), 0u)
        << summary.warnings[c];
    std::printf("[ figures  ] %s: coverage %.0f%%, reach %.2f, grid against the truth %.3f px RMS (%.3f worst)\n",
                r.name.c_str(), 100 * r.coverage, r.radial_reach, errors[c].rms_px, errors[c].max_px);
  }
  // Asked for every term, the same footage says which it fitted.
  CameraCalibrationOptions full = TestOptions();
  full.distortion = DistortionTerms::kFull;
  ASSERT_TRUE(CalibrateTake(Take().dir, DefaultBoard(), full, &rig, &summary).ok());
  for (const CameraCalibrationReport& r : summary.cameras) EXPECT_EQ(r.distortion_terms, "k1 k2 p1 p2 k3");
}

// The studio's planned board path (volume poses, then the board pushed into
// every corner of every image, then the floor) on a budget rig: 4 cameras at
// 640x480 round a walk-sized volume, with the board the studio sizes for it.
// Every camera is covered, and every camera's whole image (5-95 %) is within
// the 0.5 px RMS of the truth.
TEST(Calibration, PlannedBoardPathCoversEveryImage) {
  const Eigen::AlignedBox3d volume(Eigen::Vector3d(-1.2, 0, -0.8), Eigen::Vector3d(1.4, 1.9, 1.2));
  CameraRig truth;
  ASSERT_TRUE(PlaceStudioCameras(volume, 4, 640, 480, 60, 11, &truth).ok());
  const BoardLayout board = StudioBoardFor(truth, volume.center(), nullptr);
  EXPECT_GT(board.tag_size, DefaultBoard().tag_size);  // the built-in board is too small to read here
  CalibrationFootageOptions footage;
  footage.threads = 2;
  footage.seed = 5;
  const std::string dir = testing::TempDir() + "/take";
  ASSERT_TRUE(RenderCalibrationFootage(truth, board, footage, dir).ok());
  CameraRig rig;
  CameraCalibrationSummary summary;
  const Status s = CalibrateTake(dir, board, TestOptions(), &rig, &summary);
  ASSERT_TRUE(s.ok()) << s.message();
  std::printf("%s", summary.Report().c_str());
  EXPECT_TRUE(summary.quality_error.empty()) << summary.quality_error;
  EXPECT_TRUE(summary.warnings.empty());
  std::vector<GridError> errors;
  ASSERT_TRUE(CompareWithTruth(truth, rig, &errors).ok());
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    const CameraCalibrationReport& r = summary.cameras[c];
    std::printf("[ figures  ] %s: grid against the truth %.3f px RMS (%.3f worst), centre %.2f mm\n", r.name.c_str(),
                errors[c].rms_px, errors[c].max_px, errors[c].centre_mm);
    EXPECT_FALSE(r.under_covered) << r.name;
    EXPECT_GE(r.coverage, 0.75) << r.name;  // 0.78-0.88 here; volume poses alone 0.44-0.50
    EXPECT_TRUE(r.corner_regions[0] && r.corner_regions[1] && r.corner_regions[2] && r.corner_regions[3]) << r.name;
    EXPECT_LE(errors[c].rms_px, 0.5) << r.name;
  }
}

}  // namespace
}  // namespace mocap
