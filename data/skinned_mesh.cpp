#include "data/skinned_mesh.h"

#include <cmath>

namespace mocap {

Status SkinnedMesh::Validate(int num_skeleton_joints) const {
  const size_t n = positions.size();
  const std::string where = "mesh '" + name + "'";
  if (n == 0) return Status::Error(where + ": no vertices");
  if ((!normals.empty() && normals.size() != n) || (!texcoords.empty() && texcoords.size() != n) ||
      (!tangents.empty() && tangents.size() != n) || joints.size() != n || weights.size() != n)
    return Status::Error(where + ": vertex attribute counts differ");
  if (indices.size() % 3 != 0) return Status::Error(where + ": index count is not a multiple of 3");
  for (uint32_t i : indices)
    if (i >= n) return Status::Error(where + ": index " + std::to_string(i) + " out of range");
  if (static_cast<int>(inverse_bind.size()) != num_skeleton_joints)
    return Status::Error(where + ": needs one inverse bind matrix per joint");
  for (const MorphTarget& t : morph_targets)
    if (t.position_deltas.size() != n || (!t.normal_deltas.empty() && t.normal_deltas.size() != n))
      return Status::Error(where + ": morph target '" + t.name + "' has a delta count unlike the vertex count");
  if (!morph_weights.empty() && morph_weights.size() != morph_targets.size())
    return Status::Error(where + ": " + std::to_string(morph_weights.size()) + " morph weights for " +
                         std::to_string(morph_targets.size()) + " targets");
  for (size_t v = 0; v < n; ++v) {
    float sum = 0;
    for (int k = 0; k < 4; ++k) {
      if (weights[v][k] > 0 && joints[v][k] >= num_skeleton_joints)
        return Status::Error(where + ": vertex " + std::to_string(v) + " names joint " + std::to_string(joints[v][k]) +
                             " of " + std::to_string(num_skeleton_joints));
      sum += weights[v][k];
    }
    if (!positions[v].allFinite() || std::abs(sum - 1.0f) > 1e-2f)
      return Status::Error(where + ": vertex " + std::to_string(v) + " has bad position or weights (sum " +
                           std::to_string(sum) + ")");
  }
  return Status::Ok();
}

}  // namespace mocap
