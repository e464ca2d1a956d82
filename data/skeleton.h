// A joint hierarchy with rest transforms and rotation degrees of freedom.
// Units: metres, radians. Frames: each joint's rest transform is
// parent_from_joint at rest (for the root: world_from_root).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "data/status.h"

namespace mocap {

// How a joint may move relative to its parent in the solve. Readers of
// animation formats (BVH, glTF) mark every joint kBall except the root (kFree)
// and end sites / leaves without channels (kFixed).
enum class JointType {
  kFree,   // 6 DOF: translation + rotation (the root).
  kBall,   // 3 rotational DOF.
  kHinge,  // 1 rotational DOF about `axis` (unit, in the joint frame).
  kFixed,  // no DOF (end sites, rigid attachments).
};

const char* JointTypeName(JointType type);
bool ParseJointType(const std::string& name, JointType* type);

struct Joint {
  std::string name;
  int parent = -1;  // index into Skeleton::joints; -1 for the root. Parents come first.
  Eigen::Vector3d rest_translation = Eigen::Vector3d::Zero();         // in the parent frame, m
  Eigen::Quaterniond rest_rotation = Eigen::Quaterniond::Identity();  // parent_from_joint
  JointType type = JointType::kBall;
  Eigen::Vector3d axis = Eigen::Vector3d::UnitX();  // hinge axis, joint frame
  // Anatomical limits on the rotation relative to rest, as XYZ Euler angles
  // (for hinges only x is used, about `axis`). Radians; min <= max.
  bool has_limits = false;
  Eigen::Vector3d limit_min = Eigen::Vector3d::Constant(-M_PI);
  Eigen::Vector3d limit_max = Eigen::Vector3d::Constant(M_PI);
};

struct Skeleton {
  std::vector<Joint> joints;

  int num_joints() const { return static_cast<int>(joints.size()); }
  // Index of the joint named `name` (exact match), or -1.
  int FindJoint(const std::string& name) const;
  std::vector<int> Children(int joint) const;
  // Checks: at least one joint, exactly one root at index 0, parents before
  // children, unique non-empty names, unit rotations, finite numbers, limits ordered.
  Status Validate() const;
};

}  // namespace mocap
