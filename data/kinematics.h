// Forward kinematics, the one implementation that playback, the solve and
// retargeting share. Templated on the scalar so Ceres Jets flow through.
//
// world_from_joint[j] = world_from_joint[parent(j)] * Rigid(local_rotation[j], local_translation[j])
#pragma once

#include <vector>

#include "data/motion.h"
#include "data/rigid.h"
#include "data/skeleton.h"

namespace mocap {

// Local transforms given as arrays of num_joints entries; the output array must
// hold num_joints entries. Parents precede children (Skeleton::Validate).
template <typename T>
void ForwardKinematics(const Skeleton& skeleton, const Eigen::Quaternion<T>* local_rotations,
                       const Eigen::Matrix<T, 3, 1>* local_translations, Rigid3<T>* world_from_joint) {
  const int n = skeleton.num_joints();
  for (int j = 0; j < n; ++j) {
    const Rigid3<T> parent_from_joint(local_rotations[j], local_translations[j]);
    const int p = skeleton.joints[j].parent;
    world_from_joint[j] = p < 0 ? parent_from_joint : world_from_joint[p] * parent_from_joint;
  }
}

// World transforms of every joint at one frame of a motion.
void ForwardKinematics(const Skeleton& skeleton, const Motion& motion, int frame,
                       std::vector<Rigid3d>* world_from_joint);

// World transforms of the rest pose.
void RestPose(const Skeleton& skeleton, std::vector<Rigid3d>* world_from_joint);

}  // namespace mocap
