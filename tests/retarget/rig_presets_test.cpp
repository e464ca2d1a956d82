// The presets look like the people they are named for: measured on their skins
// at rest, the stocky rig's waist is wider for its height than the tall rig's
// by about their girths' ratio (1.45 / 0.95), every preset's limbs have volume
// (not sticks), and BuildHumanBody gives a clip without a skin the same parts.
#include "retarget/rig_presets.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>

#include "data/kinematics.h"
#include "retarget/joint_mapping.h"

namespace mocap {
namespace {

struct Shape {
  double height = 0, waist = 0, thigh = 0;  // m: top of the skin; x-extent at the spine joint's height; thigh radius
};

Shape Measure(const Skeleton& s, const SkinnedMesh& mesh) {
  std::vector<Rigid3d> rest;
  RestPose(s, &rest);
  const std::vector<BodyRole> roles = ClassifyJoints(s);
  const int spine = FindRole(roles, BodyRole::kSpine), hip = FindRole(roles, BodyRole::kThighL),
            knee = FindRole(roles, BodyRole::kShinL);
  Shape out;
  double lo = 1e9, hi = -1e9;
  for (const Eigen::Vector3f& v : mesh.positions) out.height = std::max(out.height, static_cast<double>(v.y()));
  const double y = rest[spine].translation.y();
  for (const Eigen::Vector3f& v : mesh.positions)
    if (std::abs(v.y() - y) < 0.02) {
      lo = std::min(lo, static_cast<double>(v.x()));
      hi = std::max(hi, static_cast<double>(v.x()));
    }
  out.waist = hi - lo;
  // The thigh's radius: the distance from the bone of its capsule's equator
  // rings (the vertices bound to the thigh's joint level with the bone's ends).
  const Eigen::Vector3d a = rest[hip].translation, b = rest[knee].translation, d = (b - a).normalized();
  const double length = (b - a).norm();
  for (int v = 0; v < mesh.num_vertices(); ++v) {
    if (mesh.joints[v][0] != hip) continue;
    const Eigen::Vector3d p = mesh.positions[v].cast<double>() - a;
    const double t = p.dot(d);
    if (t > -1e-4 && t < length + 1e-4) out.thigh = std::max(out.thigh, (p - t * d).norm());
  }
  return out;
}

TEST(RigPresets, StockyIsStockyAndEveryLimbHasVolume) {
  Shape shapes[4];
  const char* names[4] = {"tall", "child", "stocky", "longarms"};
  for (int i = 0; i < 4; ++i) {
    Animation rig;
    ASSERT_TRUE(BuildRigPreset(names[i], 0, &rig).ok()) << names[i];
    ASSERT_EQ(rig.meshes.size(), 1u);
    shapes[i] = Measure(rig.skeleton, rig.meshes[0]);
    std::printf("[ figures  ] %s: %.3f m tall, waist %.3f m (%.3f of the height), thigh radius %.3f m\n", names[i],
                shapes[i].height, shapes[i].waist, shapes[i].waist / shapes[i].height, shapes[i].thigh);
    // A thigh of an adult's 75 mm at 1.75 m, scaled: well above the old stick's 35-65 mm clamp at the child's size.
    EXPECT_GT(shapes[i].thigh / shapes[i].height, 0.035) << names[i];
  }
  const double tall = shapes[0].waist / shapes[0].height, stocky = shapes[2].waist / shapes[2].height;
  EXPECT_GT(stocky / tall, 1.4) << "stocky's waist for its height against tall's";
}

TEST(RigPresets, AClipWithoutASkinGetsAPersonsVolume) {
  Animation rig;
  ASSERT_TRUE(BuildRigPreset("tall", 0, &rig).ok());
  SkinnedMesh body;
  ASSERT_TRUE(BuildHumanBody(rig.skeleton, {1, 1, 1, 1}, &body).ok());
  const Shape a = Measure(rig.skeleton, rig.meshes[0]), b = Measure(rig.skeleton, body);
  // Girth 1 against the preset's 0.95.
  EXPECT_NEAR(b.thigh / a.thigh, 1.0 / 0.95, 0.02);
  // What the player draws: the rig's own mesh; with none, that body.
  std::vector<SkinnedMesh> drawn;
  ASSERT_TRUE(CharacterMeshes(rig, &drawn).ok());
  ASSERT_EQ(drawn.size(), 1u);
  EXPECT_EQ(drawn[0].positions, rig.meshes[0].positions);
  Animation bare = rig;
  bare.meshes.clear();
  ASSERT_TRUE(CharacterMeshes(bare, &drawn).ok());
  ASSERT_EQ(drawn.size(), 1u);
  EXPECT_EQ(drawn[0].positions, body.positions);
  // A chain with no humanoid part: plain capsules, no failure.
  Skeleton chain;
  chain.joints.resize(3);
  chain.joints[0].name = "a";
  chain.joints[1].name = "b";
  chain.joints[1].parent = 0;
  chain.joints[1].rest_translation = Eigen::Vector3d(0, 0.5, 0);
  chain.joints[2].name = "c";
  chain.joints[2].parent = 1;
  chain.joints[2].rest_translation = Eigen::Vector3d(0, 0.5, 0);
  EXPECT_TRUE(BuildHumanBody(chain, {1, 1, 1, 1}, &body).ok());
}

}  // namespace
}  // namespace mocap
