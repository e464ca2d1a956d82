#include "data/kinematics.h"

namespace mocap {

void ForwardKinematics(const Skeleton& skeleton, const Motion& motion, int frame,
                       std::vector<Rigid3d>* world_from_joint) {
  world_from_joint->resize(skeleton.num_joints());
  const size_t base = static_cast<size_t>(frame) * motion.num_joints;
  ForwardKinematics<double>(skeleton, motion.rotations.data() + base, motion.translations.data() + base,
                            world_from_joint->data());
}

void RestPose(const Skeleton& skeleton, std::vector<Rigid3d>* world_from_joint) {
  std::vector<Eigen::Quaterniond> r(skeleton.num_joints());
  std::vector<Eigen::Vector3d> t(skeleton.num_joints());
  for (int j = 0; j < skeleton.num_joints(); ++j) {
    r[j] = skeleton.joints[j].rest_rotation;
    t[j] = skeleton.joints[j].rest_translation;
  }
  world_from_joint->resize(skeleton.num_joints());
  ForwardKinematics<double>(skeleton, r.data(), t.data(), world_from_joint->data());
}

}  // namespace mocap
