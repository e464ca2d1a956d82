#include "data/skeleton.h"

#include <cmath>
#include <set>

namespace mocap {

const char* JointTypeName(JointType type) {
  switch (type) {
    case JointType::kFree:
      return "free";
    case JointType::kBall:
      return "ball";
    case JointType::kHinge:
      return "hinge";
    case JointType::kFixed:
      return "fixed";
  }
  return "?";
}

bool ParseJointType(const std::string& name, JointType* type) {
  for (JointType t : {JointType::kFree, JointType::kBall, JointType::kHinge, JointType::kFixed}) {
    if (name == JointTypeName(t)) {
      *type = t;
      return true;
    }
  }
  return false;
}

int Skeleton::FindJoint(const std::string& name) const {
  for (int j = 0; j < num_joints(); ++j)
    if (joints[j].name == name) return j;
  return -1;
}

std::vector<int> Skeleton::Children(int joint) const {
  std::vector<int> out;
  for (int j = 0; j < num_joints(); ++j)
    if (joints[j].parent == joint) out.push_back(j);
  return out;
}

Status Skeleton::Validate() const {
  if (joints.empty()) return Status::Error("skeleton has no joints");
  std::set<std::string> names;
  for (int j = 0; j < num_joints(); ++j) {
    const Joint& joint = joints[j];
    const std::string where = "joint " + std::to_string(j) + " '" + joint.name + "'";
    if (joint.name.empty()) return Status::Error("joint " + std::to_string(j) + " has no name");
    if (!names.insert(joint.name).second) return Status::Error(where + ": duplicate name");
    if (j == 0 && joint.parent != -1) return Status::Error(where + ": the first joint must be the root");
    if (j > 0 && (joint.parent < 0 || joint.parent >= j))
      return Status::Error(where + ": parent " + std::to_string(joint.parent) +
                           " must be an earlier joint (one root, parents first)");
    if (!joint.rest_translation.allFinite() || !joint.rest_rotation.coeffs().allFinite())
      return Status::Error(where + ": rest transform is not finite");
    if (std::abs(joint.rest_rotation.norm() - 1.0) > 1e-6)
      return Status::Error(where + ": rest rotation is not a unit quaternion");
    if (joint.type == JointType::kHinge && std::abs(joint.axis.norm() - 1.0) > 1e-6)
      return Status::Error(where + ": hinge axis is not a unit vector");
    if (joint.type == JointType::kFree && j != 0) return Status::Error(where + ": only the root may be a free joint");
    if (joint.has_limits) {
      if (!joint.limit_min.allFinite() || !joint.limit_max.allFinite() ||
          (joint.limit_min.array() > joint.limit_max.array()).any())
        return Status::Error(where + ": limits must be finite with min <= max");
    }
  }
  return Status::Ok();
}

}  // namespace mocap
