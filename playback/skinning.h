// Linear blend skinning matrices and a CPU reference of what the GPU computes.
//   skin[j] = world_from_joint[j] * joint_from_bind[j]   (SkinnedMesh::inverse_bind)
//   p_world = sum_k weight_k * skin[joint_k] * p_bind
// world_from_joint comes from forward kinematics (data/kinematics.h), metres.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "data/rigid.h"
#include "data/skinned_mesh.h"

namespace mocap {

// `skin` is resized to world_from_joint.size(), which must equal mesh.inverse_bind.size().
// Computed in double, stored as float for upload (column-major, as GL wants).
void ComputeSkinMatrices(const std::vector<Rigid3d>& world_from_joint, const SkinnedMesh& mesh,
                         std::vector<Eigen::Matrix4f>* skin);

// CPU skinning of every vertex into world positions (metres); `out` resized.
void SkinPositions(const std::vector<Rigid3d>& world_from_joint, const SkinnedMesh& mesh,
                   std::vector<Eigen::Vector3d>* out);

}  // namespace mocap
