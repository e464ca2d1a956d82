#include "data/camera_rig.h"

#include <gtest/gtest.h>

#include "data/marker_trajectories.h"

namespace mocap {
namespace {

Camera TestCamera() {
  Camera c;
  c.name = "cam01";
  c.width = 1280;
  c.height = 1024;
  c.K << 1000, 0, 640, 0, 1000, 512, 0, 0, 1;
  return c;
}

TEST(Camera, ProjectsHandWorkedPoints) {
  Camera c = TestCamera();
  Eigen::Vector2d px;
  ASSERT_TRUE(c.Project(Eigen::Vector3d(0.1, 0.2, 1.0), &px));
  EXPECT_TRUE(px.isApprox(Eigen::Vector2d(740, 712), 1e-12)) << px.transpose();
  // k1 = 0.1: r^2 = 0.05, radial factor 1.005.
  c.distortion[0] = 0.1;
  ASSERT_TRUE(c.Project(Eigen::Vector3d(0.1, 0.2, 1.0), &px));
  EXPECT_TRUE(px.isApprox(Eigen::Vector2d(740.5, 713.0), 1e-12)) << px.transpose();
  // p1 = 0.01: x += 2 p1 x y = 0.0004, y += p1 (r^2 + 2 y^2) = 0.0013.
  c.distortion = {0, 0, 0.01, 0, 0};
  ASSERT_TRUE(c.Project(Eigen::Vector3d(0.1, 0.2, 1.0), &px));
  EXPECT_TRUE(px.isApprox(Eigen::Vector2d(740.4, 713.3), 1e-12)) << px.transpose();
  EXPECT_FALSE(c.Project(Eigen::Vector3d(0, 0, -1), &px));
  // A camera 5 m up the world's +Z axis looking back at the origin (rotated 180 degrees about Y).
  c.distortion = {};
  c.cam_from_world =
      Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitY())), Eigen::Vector3d(0, 0, 5));
  ASSERT_TRUE(c.Project(Eigen::Vector3d(0, 0, 0), &px));
  EXPECT_TRUE(px.isApprox(Eigen::Vector2d(640, 512), 1e-12));
  EXPECT_TRUE(c.center_in_world().isApprox(Eigen::Vector3d(0, 0, 5), 1e-12));
}

TEST(Camera, UndistortInvertsProject) {
  Camera c = TestCamera();
  c.distortion = {-0.12, 0.03, 2e-4, -1e-4, 0.002};
  c.K(0, 1) = 0.5;  // a little skew, which Project honours
  for (double x = -0.55; x <= 0.55; x += 0.05) {
    for (double y = -0.45; y <= 0.45; y += 0.05) {
      Eigen::Vector2d px, n;
      ASSERT_TRUE(c.Project(Eigen::Vector3d(x, y, 1.0), &px));
      ASSERT_TRUE(c.Undistort(px, &n)) << x << " " << y;
      EXPECT_LT((n - Eigen::Vector2d(x, y)).norm(), 1e-12) << x << " " << y;
    }
  }
  // With k1 = -0.3 alone the distorted radius r (1 - 0.3 r^2) never exceeds 0.70:
  // a pixel at distorted radius 1.0 has no preimage, and is refused, not answered with garbage.
  Camera fold = TestCamera();
  fold.distortion = {-0.3, 0, 0, 0, 0};
  Eigen::Vector2d n;
  EXPECT_FALSE(fold.Undistort(Eigen::Vector2d(640 + 1000, 512), &n));
  EXPECT_TRUE(fold.Undistort(Eigen::Vector2d(640 + 500, 512), &n));
}

TEST(CameraRig, RefusesInvalidRigs) {
  CameraRig rig;
  EXPECT_FALSE(rig.Validate().ok());
  rig.cameras = {TestCamera()};
  ASSERT_TRUE(rig.Validate().ok());
  CameraRig dup = rig;
  dup.cameras.push_back(TestCamera());
  EXPECT_NE(dup.Validate().message().find("duplicate"), std::string::npos);
  CameraRig focal = rig;
  focal.cameras[0].K(0, 0) = 0;
  EXPECT_FALSE(focal.Validate().ok());
  CameraRig size = rig;
  size.cameras[0].width = 0;
  EXPECT_FALSE(size.Validate().ok());
  CameraRig nan = rig;
  nan.cameras[0].distortion[4] = std::nan("");
  EXPECT_FALSE(nan.Validate().ok());
  EXPECT_EQ(rig.Find("cam01"), 0);
  EXPECT_EQ(rig.Find("cam02"), -1);
}

TEST(MarkerTrajectories, ValidatesAndFindsLabels) {
  MarkerTrajectories m;
  m.frame_rate = 100;
  m.Resize(3, 2);
  m.labels = {"Male:LFWT", "RFWT"};
  EXPECT_TRUE(m.Validate().ok());  // all missing is valid
  EXPECT_EQ(m.CountValid(), 0);
  m.positions[m.Index(1, 0)] = Eigen::Vector3d(1, 2, 3);
  m.states[m.Index(1, 0)] = SampleState::kMeasured;
  EXPECT_TRUE(m.Validate().ok());
  EXPECT_EQ(m.CountValid(), 1);
  EXPECT_EQ(m.Find("lfwt"), 0);
  EXPECT_EQ(m.Find("Female:RFWT"), 1);
  EXPECT_EQ(m.Find("LBWT"), -1);
  m.states[m.Index(2, 1)] = SampleState::kFilled;  // valid state with a NaN position
  EXPECT_NE(m.Validate().message().find("not finite"), std::string::npos);
  m.states[m.Index(2, 1)] = SampleState::kMissing;
  m.uncertainty.assign(5, 0.001f);
  EXPECT_FALSE(m.Validate().ok());
  m.uncertainty.clear();
  m.frame_rate = -1;
  EXPECT_FALSE(m.Validate().ok());
  m.frame_rate = 100;
  m.positions.pop_back();
  EXPECT_FALSE(m.Validate().ok());
}

}  // namespace
}  // namespace mocap
