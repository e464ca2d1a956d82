#include "retarget/rig_presets.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "data/kinematics.h"
#include "data/model_files.h"
#include "data/procedural_body.h"
#include "retarget/joint_mapping.h"

#if __has_include("data/pman.h")
#include "data/pman.h"
#define MOCAP_HAVE_PMAN 1
#endif

namespace mocap {
namespace {

using Vec3 = Eigen::Vector3d;

struct Proportions {
  double height = 1.75;
  double leg = 1, arm = 1, torso = 1, head = 1, width = 1;
  bool a_pose = false;
  bool bone_axes = false;                    // local +Y along the bone (Blender), else world-aligned frames
  std::map<std::string, std::string> names;  // humanoid name -> preset name
  std::array<float, 4> color{0.8f, 0.8f, 0.8f, 1.0f};
  double girth = 1.0;  // HumanBodyOptions: the body's thickness against an average adult's
};

std::map<std::string, std::string> SidedNames(const std::map<std::string, std::string>& centre,
                                              const std::map<std::string, std::string>& left,
                                              const std::string& from_left, const std::string& to_right) {
  std::map<std::string, std::string> out = centre;
  for (const auto& [ours, theirs] : left) {
    out[ours] = theirs;
    std::string right = theirs;
    const size_t at = right.find(from_left);
    if (at != std::string::npos) right.replace(at, from_left.size(), to_right);
    out[ours.substr(0, ours.size() - 1) + "r"] = right;
  }
  return out;
}

Status PresetProportions(const std::string& name, Proportions* p) {
  Proportions q;
  if (name == "tall") {
    q.height = 1.85;
    q.girth = 0.95;
    q.bone_axes = true;
    q.color = {0.55f, 0.65f, 0.85f, 1.0f};
    q.names = SidedNames({{"pelvis", "mixamorig:Hips"},
                          {"spine", "mixamorig:Spine"},
                          {"chest", "mixamorig:Spine1"},
                          {"neck", "mixamorig:Neck"},
                          {"head", "mixamorig:Head"},
                          {"head_end", "mixamorig:HeadTop_End"}},
                         {{"clavicle_l", "mixamorig:LeftShoulder"},
                          {"shoulder_l", "mixamorig:LeftArm"},
                          {"elbow_l", "mixamorig:LeftForeArm"},
                          {"wrist_l", "mixamorig:LeftHand"},
                          {"hand_end_l", "mixamorig:LeftHandMiddle4"},
                          {"hip_l", "mixamorig:LeftUpLeg"},
                          {"knee_l", "mixamorig:LeftLeg"},
                          {"ankle_l", "mixamorig:LeftFoot"},
                          {"toe_l", "mixamorig:LeftToeBase"},
                          {"toe_end_l", "mixamorig:LeftToe_End"}},
                         "Left", "Right");
  } else if (name == "child") {
    q.height = 1.2;
    q.leg = 0.85, q.arm = 0.9, q.torso = 0.95, q.head = 1.45, q.width = 0.9;
    q.girth = 1.05;
    q.color = {0.9f, 0.7f, 0.4f, 1.0f};
    q.names = SidedNames({{"pelvis", "pelvis"},
                          {"spine", "spine_01"},
                          {"chest", "spine_02"},
                          {"neck", "neck_01"},
                          {"head", "head"},
                          {"head_end", "head_end"}},
                         {{"clavicle_l", "clavicle_l"},
                          {"shoulder_l", "upperarm_l"},
                          {"elbow_l", "lowerarm_l"},
                          {"wrist_l", "hand_l"},
                          {"hand_end_l", "middle_03_l"},
                          {"hip_l", "thigh_l"},
                          {"knee_l", "calf_l"},
                          {"ankle_l", "foot_l"},
                          {"toe_l", "ball_l"},
                          {"toe_end_l", "ball_end_l"}},
                         "_l", "_r");
  } else if (name == "stocky") {
    q.height = 1.6;
    q.leg = 0.7, q.torso = 1.1, q.width = 1.35, q.arm = 0.95;
    q.girth = 1.45;
    q.color = {0.6f, 0.8f, 0.5f, 1.0f};
    q.names = SidedNames({{"pelvis", "hips"},
                          {"spine", "spine"},
                          {"chest", "chest"},
                          {"neck", "neck"},
                          {"head", "head"},
                          {"head_end", "headEnd"}},
                         {{"clavicle_l", "leftShoulder"},
                          {"shoulder_l", "leftUpperArm"},
                          {"elbow_l", "leftLowerArm"},
                          {"wrist_l", "leftHand"},
                          {"hand_end_l", "leftMiddleDistal"},
                          {"hip_l", "leftUpperLeg"},
                          {"knee_l", "leftLowerLeg"},
                          {"ankle_l", "leftFoot"},
                          {"toe_l", "leftToes"},
                          {"toe_end_l", "leftToesEnd"}},
                         "left", "right");
  } else if (name == "longarms") {
    q.height = 1.75;
    q.arm = 1.35;
    q.a_pose = true;
    q.color = {0.8f, 0.5f, 0.6f, 1.0f};
    q.names = SidedNames({{"pelvis", "hips"},
                          {"spine", "spine"},
                          {"chest", "chest"},
                          {"neck", "neck"},
                          {"head", "head"},
                          {"head_end", "head.end"}},
                         {{"clavicle_l", "shoulder.L"},
                          {"shoulder_l", "upper_arm.L"},
                          {"elbow_l", "forearm.L"},
                          {"wrist_l", "hand.L"},
                          {"hand_end_l", "hand.end.L"},
                          {"hip_l", "thigh.L"},
                          {"knee_l", "shin.L"},
                          {"ankle_l", "foot.L"},
                          {"toe_l", "toe.L"},
                          {"toe_end_l", "toe.end.L"}},
                         ".L", ".R");
  } else {
    return Status::Error("rig preset: unknown preset '" + name + "' (tall, child, stocky, longarms, pman)");
  }
  *p = q;
  return Status::Ok();
}

// Humanoid + end joints, positions in the world at rest.
struct Body {
  std::vector<std::string> names;
  std::vector<int> parent;
  std::vector<Vec3> world;
};

Status HumanoidBody(Body* body) {
  Skeleton h;
  MOCAP_RETURN_IF_ERROR(LoadBuiltinSkeleton(&h));
  std::vector<Rigid3d> rest;
  RestPose(h, &rest);
  Body b;
  for (int j = 0; j < h.num_joints(); ++j) {
    b.names.push_back(h.joints[j].name);
    b.parent.push_back(h.joints[j].parent);
    b.world.push_back(rest[j].translation);
  }
  auto add = [&](const std::string& name, const std::string& parent, const Vec3& offset) {
    const int p = h.FindJoint(parent);
    b.names.push_back(name);
    b.parent.push_back(p);
    b.world.push_back(b.world[p] + offset);
  };
  add("head_end", "head", Vec3(0, 0.2, 0));
  add("hand_end_l", "wrist_l", Vec3(0.17, 0, 0));
  add("hand_end_r", "wrist_r", Vec3(-0.17, 0, 0));
  add("toe_end_l", "toe_l", Vec3(0, -0.02, 0.07));
  add("toe_end_r", "toe_r", Vec3(0, -0.02, 0.07));
  *body = std::move(b);
  return Status::Ok();
}

enum class Segment { kRoot, kLeg, kArm, kTorso, kHead };

Segment SegmentOf(const std::string& n) {
  if (n == "pelvis") return Segment::kRoot;
  if (n.rfind("knee", 0) == 0 || n.rfind("ankle", 0) == 0 || n.rfind("toe", 0) == 0) return Segment::kLeg;
  if (n.rfind("elbow", 0) == 0 || n.rfind("wrist", 0) == 0 || n.rfind("hand", 0) == 0) return Segment::kArm;
  if (n == "head" || n == "head_end") return Segment::kHead;
  return Segment::kTorso;  // spine, chest, neck, clavicles, shoulders, hips
}

Skeleton SkeletonFromBody(const Body& b, bool bone_axes, const std::map<std::string, std::string>& names) {
  const int n = static_cast<int>(b.names.size());
  std::vector<Eigen::Quaterniond> frame(n, Eigen::Quaterniond::Identity());
  if (bone_axes) {
    for (int j = 0; j < n; ++j) {
      int child = -1;
      for (int k = 0; k < n && child < 0; ++k)
        if (b.parent[k] == j) child = k;
      Vec3 along = child >= 0 ? Vec3(b.world[child] - b.world[j]) : Vec3(b.world[j] - b.world[b.parent[j]]);
      if (b.names[j] == "pelvis") along = Vec3::UnitY();
      along.normalize();
      // Local +Y along the bone, local +Z as close to world +Z (forward) as it can be.
      Vec3 z = Vec3::UnitZ() - along * along.z();
      if (z.norm() < 1e-6) z = Vec3::UnitX() - along * along.x();
      z.normalize();
      Eigen::Matrix3d r;
      r.col(1) = along;
      r.col(2) = z;
      r.col(0) = along.cross(z);
      frame[j] = Eigen::Quaterniond(r).normalized();
    }
  }
  Skeleton s;
  for (int j = 0; j < n; ++j) {
    Joint joint;
    auto it = names.find(b.names[j]);
    joint.name = it != names.end() ? it->second : b.names[j];
    joint.parent = b.parent[j];
    const int p = b.parent[j];
    const Eigen::Quaterniond parent_frame = p < 0 ? Eigen::Quaterniond::Identity() : frame[p];
    const Vec3 parent_pos = p < 0 ? Vec3::Zero() : b.world[p];
    joint.rest_translation = parent_frame.conjugate() * (b.world[j] - parent_pos);
    joint.rest_rotation = (parent_frame.conjugate() * frame[j]).normalized();
    bool leaf = true;
    for (int k = 0; k < n; ++k) leaf = leaf && b.parent[k] != j;
    joint.type = p < 0 ? JointType::kFree : leaf ? JointType::kFixed : JointType::kBall;
    s.joints.push_back(joint);
  }
  return s;
}

#ifndef MOCAP_HAVE_PMAN
// The primitive man: pelvis, torso, head, upper/lower arms, thighs, shins, feet.
Skeleton FallbackPman(double height) {
  const double k = height / 1.75;
  Body b;
  auto add = [&](const std::string& name, int parent, const Vec3& world) {
    b.names.push_back(name);
    b.parent.push_back(parent);
    b.world.push_back(world * k);
    return static_cast<int>(b.names.size()) - 1;
  };
  const int pelvis = add("pelvis", -1, Vec3(0, 0.95, 0));
  const int torso = add("torso", pelvis, Vec3(0, 1.05, 0));
  const int head = add("head", torso, Vec3(0, 1.50, 0));
  add("head_end", head, Vec3(0, 1.75, 0));
  for (int side = 0; side < 2; ++side) {
    const double x = side == 0 ? 1 : -1;
    const std::string s = side == 0 ? "_l" : "_r";
    const int upper = add("upperarm" + s, torso, Vec3(0.2 * x, 1.42, 0));
    const int lower = add("forearm" + s, upper, Vec3(0.5 * x, 1.42, 0));
    const int hand = add("hand" + s, lower, Vec3(0.76 * x, 1.42, 0));
    add("hand_end" + s, hand, Vec3(0.9 * x, 1.42, 0));
    const int thigh = add("thigh" + s, pelvis, Vec3(0.1 * x, 0.88, 0));
    const int shin = add("shin" + s, thigh, Vec3(0.1 * x, 0.47, 0));
    const int foot = add("foot" + s, shin, Vec3(0.1 * x, 0.07, 0));
    add("foot_end" + s, foot, Vec3(0.1 * x, 0.0, 0.2));
  }
  return SkeletonFromBody(b, false, {});
}
#endif

}  // namespace

std::vector<std::string> RigPresetNames() { return {"tall", "child", "stocky", "longarms", "pman"}; }

Status BuildRigPreset(const std::string& name, double height, Animation* rig) {
  if (!(height == 0 || (std::isfinite(height) && height > 0 && height <= 4)))
    return Status::Error("rig preset: height " + std::to_string(height) + " m is outside (0, 4]");
  Animation a;
  a.name = name;
  a.source_units = "m";
  ProceduralBodyOptions body_options;
  if (name == "pman") {
    const double h = height > 0 ? height : 1.75;
#ifdef MOCAP_HAVE_PMAN
    a.skeleton = PmanSkeleton(h);
#else
    a.skeleton = FallbackPman(h);
#endif
    body_options.color = {0.9f, 0.9f, 0.3f, 1.0f};
  } else {
    Proportions p;
    MOCAP_RETURN_IF_ERROR(PresetProportions(name, &p));
    Body b;
    MOCAP_RETURN_IF_ERROR(HumanoidBody(&b));
    // Scale each bone offset by its segment's factor (lateral offsets by width).
    Body scaled = b;
    for (size_t j = 0; j < b.names.size(); ++j) {
      const int parent = b.parent[j];
      if (parent < 0) continue;
      Vec3 offset = b.world[j] - b.world[parent];
      double f = 1;
      switch (SegmentOf(b.names[j])) {
        case Segment::kLeg:
          f = p.leg;
          break;
        case Segment::kArm:
          f = p.arm;
          break;
        case Segment::kHead:
          f = p.head;
          break;
        case Segment::kTorso:
          f = p.torso;
          break;
        case Segment::kRoot:
          break;
      }
      offset *= f;
      if (b.names[j].rfind("hip", 0) == 0 || b.names[j].rfind("clavicle", 0) == 0 ||
          b.names[j].rfind("shoulder", 0) == 0)
        offset.x() *= p.width;
      scaled.world[j] = scaled.world[parent] + offset;
    }
    if (p.a_pose) {
      for (const char* side : {"_l", "_r"}) {
        int shoulder = -1;
        for (size_t j = 0; j < b.names.size(); ++j)
          if (b.names[j] == std::string("shoulder") + side) shoulder = static_cast<int>(j);
        const double angle = (side[1] == 'l' ? -1 : 1) * 40.0 * M_PI / 180;
        const Eigen::AngleAxisd turn(angle, Vec3::UnitZ());
        for (size_t j = 0; j < b.names.size(); ++j) {
          bool below = false;
          for (int k = b.parent[j]; k >= 0; k = b.parent[k]) below = below || k == shoulder;
          if (below) scaled.world[j] = scaled.world[shoulder] + turn * (scaled.world[j] - scaled.world[shoulder]);
        }
      }
    }
    // Stand on y = 0, then scale to the height of the head end.
    double lo = 1e300, top = 0;
    for (const Vec3& w : scaled.world) lo = std::min(lo, w.y());
    for (Vec3& w : scaled.world) w.y() -= lo;
    for (size_t j = 0; j < b.names.size(); ++j)
      if (b.names[j] == "head_end") top = scaled.world[j].y();
    const double k = (height > 0 ? height : p.height) / top;
    for (Vec3& w : scaled.world) w *= k;
    a.skeleton = SkeletonFromBody(scaled, p.bone_axes, p.names);
    body_options.color = p.color;
    // A person's volume: each joint's body part is the humanoid name it was made from.
    std::map<std::string, std::string> role_of;
    for (const auto& [ours, theirs] : p.names) role_of[theirs] = ours;
    std::vector<std::string> roles;
    for (const Joint& j : a.skeleton.joints) {
      const auto it = role_of.find(j.name);
      const std::string role = it == role_of.end() ? j.name : it->second;
      roles.push_back(role.find("_end") == std::string::npos ? role : "");
    }
    MOCAP_RETURN_IF_ERROR(HumanBodyOptions(a.skeleton, roles, p.girth, &body_options));
  }
  MOCAP_RETURN_IF_ERROR(a.skeleton.Validate());
  a.motion.InitRest(a.skeleton, 1, 30.0);
  SkinnedMesh mesh;
  MOCAP_RETURN_IF_ERROR(BuildProceduralBody(a.skeleton, body_options, &mesh));
  // Stand the skin (not the joints) on y = 0: lift by the capsules' overhang.
  float lowest = 0;
  for (const Eigen::Vector3f& v : mesh.positions) lowest = std::min(lowest, v.y());
  if (lowest < 0) {
    a.skeleton.joints[0].rest_translation.y() -= lowest;
    a.motion.InitRest(a.skeleton, 1, 30.0);
    MOCAP_RETURN_IF_ERROR(BuildProceduralBody(a.skeleton, body_options, &mesh));
  }
  a.meshes.push_back(std::move(mesh));
  MOCAP_RETURN_IF_ERROR(a.Validate());
  *rig = std::move(a);
  return Status::Ok();
}

Status BuildHumanBody(const Skeleton& skeleton, const std::array<float, 4>& color, SkinnedMesh* mesh) {
  MOCAP_RETURN_IF_ERROR(skeleton.Validate());
  const std::vector<BodyRole> roles = ClassifyJoints(skeleton);
  std::vector<std::string> names;
  bool any = false;
  for (const BodyRole r : roles) {
    names.push_back(BodyRoleName(r));
    any = any || r != BodyRole::kNone;
  }
  ProceduralBodyOptions options;
  options.color = color;
  if (any) MOCAP_RETURN_IF_ERROR(HumanBodyOptions(skeleton, names, 1.0, &options));
  return BuildProceduralBody(skeleton, options, mesh);
}

Status CharacterMeshes(const Animation& animation, std::vector<SkinnedMesh>* meshes) {
  if (!animation.meshes.empty()) {
    *meshes = animation.meshes;
    return Status::Ok();
  }
  meshes->assign(1, SkinnedMesh());
  return BuildHumanBody(animation.skeleton, {0.85f, 0.55f, 0.35f, 1.0f}, &meshes->front());
}

}  // namespace mocap
