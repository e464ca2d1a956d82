// The procedural body's shapes against hand-worked geometry: every capsule's
// surface lies its radius from its bone; HumanBodyOptions gives each body part
// the tabled radius of a 1.75 m adult, scaled with the skeleton's size and
// multiplied by the girth; a rig that stops at the head gets the head's end.
#include "data/procedural_body.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "data/kinematics.h"
#include "data/model_files.h"

namespace mocap {
namespace {

double PointSegment(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d d = b - a;
  const double t = std::clamp((p - a).dot(d) / d.squaredNorm(), 0.0, 1.0);
  return (p - (a + t * d)).norm();
}

// The radius of the capsule on joint -> its child `child`: the distance from
// that bone of every vertex bound wholly to `joint`, min and max.
void CapsuleRadius(const Skeleton& s, const SkinnedMesh& mesh, int joint, int child, double* lo, double* hi) {
  std::vector<Rigid3d> rest;
  RestPose(s, &rest);
  *lo = 1e9;
  *hi = 0;
  for (int v = 0; v < mesh.num_vertices(); ++v) {
    if (mesh.joints[v][0] != joint || mesh.weights[v][0] != 1.0f) continue;
    const double d = PointSegment(mesh.positions[v].cast<double>(), rest[joint].translation, rest[child].translation);
    if (d > 0.2) continue;  // another capsule of the same joint (the pelvis has three)
    *lo = std::min(*lo, d);
    *hi = std::max(*hi, d);
  }
}

std::vector<std::string> NamesAsRoles(const Skeleton& s) {
  std::vector<std::string> roles;
  for (const Joint& j : s.joints) roles.push_back(j.name);
  return roles;
}

TEST(ProceduralBody, HumanPartsHaveTheirRadiusScaledBySizeAndGirth) {
  Skeleton h;
  ASSERT_TRUE(LoadBuiltinSkeleton(&h).ok());
  const int hip = h.FindJoint("hip_l"), knee = h.FindJoint("knee_l"), elbow = h.FindJoint("elbow_l"),
            wrist = h.FindJoint("wrist_l");
  ASSERT_GE(hip, 0);
  ASSERT_GE(knee, 0);
  ASSERT_GE(elbow, 0);
  ASSERT_GE(wrist, 0);
  Skeleton big = h;  // the same body at twice the size
  for (Joint& j : big.joints) j.rest_translation *= 2.0;
  struct Case {
    const Skeleton* s;
    double girth, thigh, forearm;  // expected radii, m
  } cases[] = {{&h, 1.0, 0.075, 0.04}, {&big, 1.0, 0.15, 0.08}, {&h, 1.45, 0.075 * 1.45, 0.04 * 1.45}};
  for (const Case& c : cases) {
    ProceduralBodyOptions o;
    ASSERT_TRUE(HumanBodyOptions(*c.s, NamesAsRoles(*c.s), c.girth, &o).ok());
    o.blend = 0;               // rigid capsules: every vertex wholly on its bone's joint
    o.ends_at_leaves = false;  // each capsule the whole bone long (the wrist is a leaf)
    SkinnedMesh mesh;
    ASSERT_TRUE(BuildProceduralBody(*c.s, o, &mesh).ok());
    double lo = 0, hi = 0;
    CapsuleRadius(*c.s, mesh, hip, knee, &lo, &hi);
    EXPECT_NEAR(lo, c.thigh, 1e-5);
    EXPECT_NEAR(hi, c.thigh, 1e-5);
    CapsuleRadius(*c.s, mesh, elbow, wrist, &lo, &hi);
    EXPECT_NEAR(lo, c.forearm, 1e-5);
    EXPECT_NEAR(hi, c.forearm, 1e-5);
  }
}

// A leaf head gets an end capsule 0.2 m on along the neck-to-head line at 1.75 m:
// its farthest vertex lies 0.2 m + the head's radius beyond the head joint.
TEST(ProceduralBody, ALeafHeadGetsItsEnd) {
  Skeleton h;
  ASSERT_TRUE(LoadBuiltinSkeleton(&h).ok());
  const int head = h.FindJoint("head");
  ASSERT_GE(head, 0);
  ASSERT_TRUE(h.Children(head).empty()) << "the case needs a rig that stops at the head";
  ProceduralBodyOptions o;
  ASSERT_TRUE(HumanBodyOptions(h, NamesAsRoles(h), 1.0, &o).ok());
  SkinnedMesh mesh;
  ASSERT_TRUE(BuildProceduralBody(h, o, &mesh).ok());
  std::vector<Rigid3d> rest;
  RestPose(h, &rest);
  const Eigen::Vector3d up = (rest[head].translation - rest[h.joints[head].parent].translation).normalized();
  double reach = 0;
  for (int v = 0; v < mesh.num_vertices(); ++v)
    if (mesh.joints[v][0] == head)
      reach = std::max(reach, (mesh.positions[v].cast<double>() - rest[head].translation).dot(up));
  EXPECT_NEAR(reach, 0.2 + 0.095, 1e-5);
  ProceduralBodyOptions plain;
  SkinnedMesh without;
  ASSERT_TRUE(BuildProceduralBody(h, plain, &without).ok());
  for (int v = 0; v < without.num_vertices(); ++v) EXPECT_NE(without.joints[v][0], head) << "no bone starts at a leaf";
}

TEST(ProceduralBody, HumanOptionsRefuseWhatDoesNotFit) {
  Skeleton h;
  ASSERT_TRUE(LoadBuiltinSkeleton(&h).ok());
  ProceduralBodyOptions o;
  EXPECT_FALSE(HumanBodyOptions(h, {"pelvis"}, 1.0, &o).ok());
  EXPECT_FALSE(HumanBodyOptions(h, NamesAsRoles(h), 0.1, &o).ok());
  EXPECT_FALSE(HumanBodyOptions(h, NamesAsRoles(h), std::nan(""), &o).ok());
  o.end_length_by_joint = {-1.0};
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
}

}  // namespace
}  // namespace mocap
