#include "data/joint_map.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "data/bvh.h"
#include "data/kinematics.h"
#include "data/model_files.h"
#include "data/rotation.h"
#include "tests/support/test_paths.h"

namespace mocap {
namespace {

Joint MakeJoint(const std::string& name, int parent, const Eigen::Vector3d& offset, JointType type = JointType::kBall) {
  Joint j;
  j.name = name;
  j.parent = parent;
  j.rest_translation = offset;
  j.type = type;
  return j;
}

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b)) * 180.0 / M_PI;
}

Eigen::Quaterniond Rot(double deg, const Eigen::Vector3d& axis) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(deg * M_PI / 180.0, axis));
}

TEST(JointMap, RefusesMismatchedInputs) {
  Skeleton s;
  s.joints.push_back(MakeJoint("Hips", -1, Eigen::Vector3d(0, 1, 0), JointType::kFree));
  Skeleton t;
  t.joints.push_back(MakeJoint("spine_only", -1, Eigen::Vector3d(0, 1, 0), JointType::kFree));
  JointMap map;
  const Status no_root = MapJointsByName(s, t, &map);
  EXPECT_FALSE(no_root.ok());
  EXPECT_NE(no_root.message().find("root"), std::string::npos);

  Motion motion;
  motion.InitRest(s, 2, 30);
  Motion out;
  JointMap wrong;
  wrong.source_of_target = {0, 0};
  EXPECT_FALSE(DriveSkeleton(s, motion, t, wrong, &out).ok());
  JointMap unmapped_root;
  unmapped_root.source_of_target = {-1};
  EXPECT_FALSE(DriveSkeleton(s, motion, t, unmapped_root, &out).ok());
  JointMap out_of_range;
  out_of_range.source_of_target = {5};
  EXPECT_FALSE(DriveSkeleton(s, motion, t, out_of_range, &out).ok());
}

TEST(JointMap, NameKeysAndDialects) {
  EXPECT_EQ(JointNameKey("mixamorig:LeftUpLeg"), "leftupleg");
  EXPECT_EQ(JointNameKey("Male:Left_Fore-Arm"), "leftforearm");
  Skeleton human;
  ASSERT_TRUE(LoadBuiltinSkeleton(&human).ok());

  // Mixamo: LeftShoulder is the clavicle, LeftArm the humerus.
  Skeleton mixamo;
  const char* names[] = {"Hips",    "Spine",       "Spine1",   "Spine2",    "Neck",    "Head",     "LeftShoulder",
                         "LeftArm", "LeftForeArm", "LeftHand", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase"};
  for (int i = 0; i < 14; ++i)
    mixamo.joints.push_back(MakeJoint(std::string("mixamorig:") + names[i], i - 1, Eigen::Vector3d(0, 0.1, 0)));
  JointMap map;
  ASSERT_TRUE(MapJointsByName(mixamo, human, &map).ok());
  auto src = [&](const char* target) {
    const int s = map.source_of_target[human.FindJoint(target)];
    return s < 0 ? std::string("-") : mixamo.joints[s].name;
  };
  EXPECT_EQ(src("pelvis"), "mixamorig:Hips");
  EXPECT_EQ(src("spine"), "mixamorig:Spine");
  EXPECT_EQ(src("chest"), "mixamorig:Spine2");
  EXPECT_EQ(src("clavicle_l"), "mixamorig:LeftShoulder");
  EXPECT_EQ(src("shoulder_l"), "mixamorig:LeftArm");
  EXPECT_EQ(src("elbow_l"), "mixamorig:LeftForeArm");
  EXPECT_EQ(src("wrist_l"), "mixamorig:LeftHand");
  EXPECT_EQ(src("hip_l"), "mixamorig:LeftUpLeg");
  EXPECT_EQ(src("knee_l"), "mixamorig:LeftLeg");
  EXPECT_EQ(src("toe_l"), "mixamorig:LeftToeBase");
  EXPECT_EQ(src("hip_r"), "-");

  // The same rig maps onto itself one to one.
  JointMap self;
  ASSERT_TRUE(MapJointsByName(human, human, &self).ok());
  for (int j = 0; j < human.num_joints(); ++j) EXPECT_EQ(self.source_of_target[j], j);
}

// Source: hips, a thigh whose rest frame is turned 90 degrees about z (so its
// bones run along its local -x), a shin, a foot. Target: identity rest frames,
// a hinge knee about x limited to 0..150 degrees.
TEST(JointMap, HandWorkedDifferentRestRotations) {
  Skeleton src;
  src.joints.push_back(MakeJoint("Hips", -1, Eigen::Vector3d(0, 1, 0), JointType::kFree));
  src.joints.push_back(MakeJoint("LeftUpLeg", 0, Eigen::Vector3d(0.1, 0, 0)));
  src.joints[1].rest_rotation = Rot(90, Eigen::Vector3d::UnitZ());
  src.joints.push_back(MakeJoint("LeftLeg", 1, Eigen::Vector3d(-0.5, 0, 0)));
  src.joints.push_back(MakeJoint("LeftFoot", 2, Eigen::Vector3d(-0.5, 0, 0)));
  ASSERT_TRUE(src.Validate().ok());
  Skeleton tgt;
  tgt.joints.push_back(MakeJoint("pelvis", -1, Eigen::Vector3d(0, 0.9, 0), JointType::kFree));
  tgt.joints.push_back(MakeJoint("hip_l", 0, Eigen::Vector3d(0.1, 0, 0)));
  tgt.joints.push_back(MakeJoint("knee_l", 1, Eigen::Vector3d(0, -0.4, 0), JointType::kHinge));
  tgt.joints[2].axis = Eigen::Vector3d::UnitX();
  tgt.joints[2].has_limits = true;
  tgt.joints[2].limit_min = Eigen::Vector3d(0, 0, 0);
  tgt.joints[2].limit_max = Eigen::Vector3d(150 * M_PI / 180, 0, 0);
  tgt.joints.push_back(MakeJoint("ankle_l", 2, Eigen::Vector3d(0, -0.4, 0)));
  ASSERT_TRUE(tgt.Validate().ok());

  JointMap map;
  ASSERT_TRUE(MapJointsByName(src, tgt, &map).ok());
  ASSERT_EQ(map.source_of_target, (std::vector<int>{0, 1, 2, 3}));
  EXPECT_NEAR(LegLengthRatio(src, tgt, map), 0.8, 1e-12);

  // Frame 0: hips turned 90 degrees about y and moved; thigh turned 40 degrees
  // about its local y (world -x at rest); shin -50 degrees about its local y.
  // Frame 1: the shin +20 degrees, which the hinge limit clamps to 0.
  Motion motion;
  motion.InitRest(src, 2, 30);
  for (int f = 0; f < 2; ++f) {
    motion.rotation(f, 0) = Rot(90, Eigen::Vector3d::UnitY());
    motion.translation(f, 0) = Eigen::Vector3d(0.2, 1.0, 0.3);
    motion.rotation(f, 1) = src.joints[1].rest_rotation * Rot(40, Eigen::Vector3d::UnitY());
    motion.rotation(f, 2) = Rot(f == 0 ? -50 : 20, Eigen::Vector3d::UnitY());
  }
  Motion out;
  ASSERT_TRUE(DriveSkeleton(src, motion, tgt, map, &out).ok());
  ASSERT_EQ(out.num_frames, 2);
  // By hand: delta(thigh) = Ry(90) Rz(90) Ry(40) Rz(90)^-1 = Ry(90) Rx(-40), and
  // the target thigh (identity rest, already pointing down like the source's)
  // takes it whole, so hip_l local = Rx(-40). Knee: Rx(+50), then 0 (clamped).
  EXPECT_LT(AngleBetween(out.rotation(0, 0), Rot(90, Eigen::Vector3d::UnitY())), 1e-9);
  EXPECT_LT(AngleBetween(out.rotation(0, 1), Rot(-40, Eigen::Vector3d::UnitX())), 1e-9);
  EXPECT_LT(AngleBetween(out.rotation(0, 2), Rot(50, Eigen::Vector3d::UnitX())), 1e-9);
  EXPECT_LT(AngleBetween(out.rotation(1, 2), Eigen::Quaterniond::Identity()), 1e-9);
  EXPECT_LT((out.translation(0, 0) - 0.8 * Eigen::Vector3d(0.2, 1.0, 0.3)).norm(), 1e-12);
  EXPECT_LT((out.translation(0, 2) - Eigen::Vector3d(0, -0.4, 0)).norm(), 1e-12);
}

TEST(JointMap, CmuBvhDrivesTheHumanoid) {
  MOCAP_REAL_FILE(path, "bvh/cmu_131_01_start_walk_stop.bvh");
  BvhClip clip;
  ASSERT_TRUE(ReadBvh(path, &clip).ok());
  const Skeleton& src = clip.animation.skeleton;
  const Motion& src_motion = clip.animation.motion;
  Skeleton human;
  ASSERT_TRUE(LoadBuiltinSkeleton(&human).ok());
  JointMap map;
  ASSERT_TRUE(MapJointsByName(src, human, &map).ok());
  auto src_of = [&](const char* t) { return src.joints[map.source_of_target[human.FindJoint(t)]].name; };
  EXPECT_EQ(src_of("pelvis"), "Hips");
  EXPECT_EQ(src_of("hip_l"), "LeftHip");
  EXPECT_EQ(src_of("knee_r"), "RightKnee");
  EXPECT_EQ(src_of("toe_l"), "LeftToe");
  EXPECT_EQ(src_of("spine"), "Chest");
  EXPECT_EQ(src_of("chest"), "Chest2");
  EXPECT_EQ(src_of("neck"), "Neck");
  EXPECT_EQ(src_of("clavicle_l"), "LeftCollar");
  EXPECT_EQ(src_of("shoulder_l"), "LeftShoulder");
  EXPECT_EQ(src_of("elbow_r"), "RightElbow");
  EXPECT_EQ(src_of("wrist_l"), "LeftWrist");
  EXPECT_EQ(map.num_mapped(), human.num_joints());

  Motion out;
  ASSERT_TRUE(DriveSkeleton(src, src_motion, human, map, &out).ok());
  ASSERT_EQ(out.num_frames, src_motion.num_frames);
  const double scale = LegLengthRatio(src, human, map);
  EXPECT_GT(scale, 0.8);
  EXPECT_LT(scale, 1.2);

  // Bones whose parent joint is a ball (or the root) point where the source's do.
  const std::vector<std::pair<std::string, std::string>> bones = {
      {"hip_l", "knee_l"},          {"hip_r", "knee_r"}, {"shoulder_l", "elbow_l"}, {"shoulder_r", "elbow_r"},
      {"clavicle_l", "shoulder_l"}, {"neck", "head"},    {"spine", "chest"},        {"ankle_l", "toe_l"}};
  std::vector<Rigid3d> tw, sw;
  double worst = 0, worst_shin = 0;
  double min_foot_t = 1e9, min_foot_s = 1e9;
  const int ankle_l = human.FindJoint("ankle_l"), ankle_r = human.FindJoint("ankle_r");
  for (int f = 0; f < out.num_frames; ++f) {
    ForwardKinematics(human, out, f, &tw);
    ForwardKinematics(src, src_motion, f, &sw);
    for (const auto& [a, b] : bones) {
      const int ta = human.FindJoint(a), tb = human.FindJoint(b);
      const Eigen::Vector3d dt = tw[tb].translation - tw[ta].translation;
      const Eigen::Vector3d ds = sw[map.source_of_target[tb]].translation - sw[map.source_of_target[ta]].translation;
      worst = std::max(worst, AngleDeg(dt, ds));
    }
    const int tk = human.FindJoint("knee_l");
    worst_shin = std::max(
        worst_shin, AngleDeg(tw[ankle_l].translation - tw[tk].translation,
                             sw[map.source_of_target[ankle_l]].translation - sw[map.source_of_target[tk]].translation));
    // The root path is the scaled source path.
    EXPECT_LT((tw[0].translation - scale * sw[map.source_of_target[0]].translation).norm(), 1e-9) << f;
    for (int a : {ankle_l, ankle_r}) {
      min_foot_t = std::min(min_foot_t, tw[a].translation.y());
      min_foot_s = std::min(min_foot_s, scale * sw[map.source_of_target[a]].translation.y());
    }
  }
  EXPECT_LT(worst, 0.01) << "degrees";
  // The knee keeps only its flexion: the shin is off by the source knee's
  // sideways swing, a few degrees on this clip.
  EXPECT_LT(worst_shin, 15.0) << "degrees";
  EXPECT_NEAR(min_foot_t, min_foot_s, 0.03);
  EXPECT_GT(min_foot_t, -0.02);
  EXPECT_LT(min_foot_t, 0.15);
}

}  // namespace
}  // namespace mocap
