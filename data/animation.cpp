#include "data/animation.h"

namespace mocap {

Status Animation::Validate() const {
  MOCAP_RETURN_IF_ERROR(skeleton.Validate());
  MOCAP_RETURN_IF_ERROR(motion.Validate(skeleton));
  for (const SkinnedMesh& mesh : meshes) MOCAP_RETURN_IF_ERROR(mesh.Validate(skeleton.num_joints()));
  return Status::Ok();
}

}  // namespace mocap
