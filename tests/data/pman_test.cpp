#include "data/pman.h"

#include <gtest/gtest.h>

#include <cmath>

#include "data/joint_map.h"
#include "data/kinematics.h"
#include "data/model_files.h"

namespace mocap {
namespace {

TEST(Pman, RefusesInvalidOptions) {
  PmanWalkOptions o;
  std::string why;
  EXPECT_TRUE(o.IsValid(&why)) << why;
  for (double bad : {0.0, -1.0, 10.0, double(NAN)}) {
    PmanWalkOptions b = o;
    b.height = bad;
    EXPECT_FALSE(b.IsValid(&why));
    EXPECT_FALSE(PmanWalk(b, nullptr, nullptr, nullptr).ok());
  }
  PmanWalkOptions b = o;
  b.step_angle = 0;
  EXPECT_FALSE(b.IsValid(&why));
  b = o;
  b.frame_rate = 0;
  EXPECT_FALSE(b.IsValid(&why));
  b = o;
  b.seconds = INFINITY;
  EXPECT_FALSE(b.IsValid(&why));
}

TEST(Pman, SkeletonIsValidHumanoidStyleAndStandsOnTheFloor) {
  for (double h : {1.0, 1.75}) {
    const Skeleton s = PmanSkeleton(h);
    ASSERT_TRUE(s.Validate().ok()) << s.Validate().message();
    std::vector<Rigid3d> rest;
    RestPose(s, &rest);
    double top = -1e9, bottom = 1e9;
    for (const auto& x : rest) {
      top = std::max(top, x.translation.y());
      bottom = std::min(bottom, x.translation.y());
    }
    EXPECT_NEAR(top, h, 1e-12);
    EXPECT_NEAR(bottom, 0.0, 1e-12);
    // Left is +X.
    EXPECT_GT(rest[s.FindJoint("hip_l")].translation.x(), 0);
    EXPECT_GT(rest[s.FindJoint("wrist_l")].translation.x(), 0);
  }
  // Every pman joint that the humanoid also has maps onto it by name.
  Skeleton humanoid;
  ASSERT_TRUE(LoadBuiltinSkeleton(&humanoid).ok());
  const Skeleton pman = PmanSkeleton();
  JointMap map;
  ASSERT_TRUE(MapJointsByName(pman, humanoid, &map).ok());
  for (const char* name : {"pelvis", "spine", "neck", "head", "shoulder_l", "elbow_l", "hip_r", "knee_r", "ankle_r"}) {
    const int t = humanoid.FindJoint(name);
    ASSERT_GE(t, 0) << name;
    EXPECT_EQ(map.source_of_target[t], pman.FindJoint(name)) << name;
  }
}

// FK of the generated clip against the analytic truth, which is built from the
// plant positions (2k + 1) L sin A, not from the pelvis path: the stance ankle
// must not slide, the swing ankle must follow its arc.
TEST(Pman, WalkMatchesAnalyticFeetThroughForwardKinematics) {
  PmanWalkOptions o;
  o.seconds = 3.0;
  Skeleton s;
  Motion m;
  PmanWalkTruth truth;
  ASSERT_TRUE(PmanWalk(o, &s, &m, &truth).ok());
  ASSERT_TRUE(m.Validate(s).ok()) << m.Validate(s).message();
  ASSERT_EQ(m.num_frames, 181);
  const int ankle[2] = {s.FindJoint("ankle_l"), s.FindJoint("ankle_r")};
  const int toe[2] = {s.FindJoint("toe_l"), s.FindJoint("toe_r")};
  std::vector<Rigid3d> w;
  double max_err = 0, max_slide = 0;
  int planted_frames = 0;
  Eigen::Vector3d prev_ankle[2];
  for (int f = 0; f < m.num_frames; ++f) {
    ForwardKinematics(s, m, f, &w);
    EXPECT_NEAR((w[0].translation - truth.pelvis[f]).norm(), 0.0, 1e-9) << f;
    for (int foot = 0; foot < 2; ++foot) {
      max_err = std::max(max_err, (w[ankle[foot]].translation - truth.ankle[foot][f]).norm());
      max_err = std::max(max_err, (w[toe[foot]].translation - truth.toe[foot][f]).norm());
      EXPECT_GE(w[toe[foot]].translation.y(), -1e-9);
      if (truth.planted[foot][f]) {
        ++planted_frames;
        EXPECT_NEAR(w[toe[foot]].translation.y(), 0.0, 1e-9);
        // Foot flat on the floor.
        EXPECT_LT(w[ankle[foot]].rotation.angularDistance(Eigen::Quaterniond::Identity()), 1e-9);
        if (f > 0 && truth.planted[foot][f - 1])
          max_slide = std::max(max_slide, (w[ankle[foot]].translation - prev_ankle[foot]).norm());
      }
      prev_ankle[foot] = w[ankle[foot]].translation;
    }
    EXPECT_EQ(truth.planted[0][f] + truth.planted[1][f], 1) << f;
  }
  EXPECT_LT(max_err, 1e-9);
  EXPECT_LT(max_slide, 1e-9);
  EXPECT_EQ(planted_frames, m.num_frames);
  // Speed: 2 L sin A per step.
  const double expected = 2.0 * truth.leg_length * std::sin(o.step_angle) * (3.0 / o.step_seconds);
  EXPECT_NEAR(m.root_translation(m.num_frames - 1).z(), expected, 1e-9);
  // Swing foot clears the floor at mid-swing by the clearance.
  const int mid = static_cast<int>(std::lround(0.25 * o.frame_rate));  // s = 0.5 of step 0, right swings
  EXPECT_NEAR(truth.ankle[1][mid].y() - truth.ankle_height, o.clearance, 1e-9);
}

TEST(Pman, ArmsReachTheirKeyedExtremes) {
  PmanWalkOptions o;
  o.elbow_bend = 0;
  Skeleton s;
  Motion m;
  ASSERT_TRUE(PmanWalk(o, &s, &m, nullptr).ok());
  const int sh = s.FindJoint("shoulder_l"), wr = s.FindJoint("wrist_l");
  std::vector<Rigid3d> w;
  double min_angle = 1e9, max_angle = -1e9;
  for (int f = 0; f < m.num_frames; ++f) {
    ForwardKinematics(s, m, f, &w);
    const Eigen::Vector3d arm = w[wr].translation - w[sh].translation;
    const double forward = std::atan2(arm.z(), -arm.y());
    min_angle = std::min(min_angle, forward);
    max_angle = std::max(max_angle, forward);
    EXPECT_NEAR(arm.x(), 0.0, 1e-9);  // hangs in the sagittal plane
  }
  EXPECT_NEAR(max_angle, o.arm_swing, 1e-9);
  EXPECT_NEAR(min_angle, -o.arm_swing, 1e-9);
}

}  // namespace
}  // namespace mocap
