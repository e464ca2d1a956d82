#include "playback/skinning.h"

#include <cassert>

namespace mocap {

void ComputeSkinMatrices(const std::vector<Rigid3d>& world_from_joint, const SkinnedMesh& mesh,
                         std::vector<Eigen::Matrix4f>* skin) {
  assert(world_from_joint.size() == mesh.inverse_bind.size());
  skin->resize(world_from_joint.size());
  for (size_t j = 0; j < world_from_joint.size(); ++j)
    (*skin)[j] = (world_from_joint[j].Matrix() * mesh.inverse_bind[j]).cast<float>();
}

void SkinPositions(const std::vector<Rigid3d>& world_from_joint, const SkinnedMesh& mesh,
                   std::vector<Eigen::Vector3d>* out) {
  assert(world_from_joint.size() == mesh.inverse_bind.size());
  std::vector<Eigen::Matrix4d> skin(world_from_joint.size());
  for (size_t j = 0; j < skin.size(); ++j) skin[j] = world_from_joint[j].Matrix() * mesh.inverse_bind[j];
  out->resize(mesh.positions.size());
  for (size_t v = 0; v < mesh.positions.size(); ++v) {
    Eigen::Matrix4d m = Eigen::Matrix4d::Zero();
    for (int k = 0; k < 4; ++k)
      if (mesh.weights[v][k] > 0) m += static_cast<double>(mesh.weights[v][k]) * skin[mesh.joints[v][k]];
    (*out)[v] = (m * mesh.positions[v].cast<double>().homogeneous()).head<3>();
  }
}

}  // namespace mocap
