#include "data/motion.h"

#include <cmath>

#include "data/skeleton.h"

namespace mocap {

void Motion::InitRest(const Skeleton& skeleton, int frames, double rate) {
  frame_rate = rate;
  num_frames = frames;
  num_joints = skeleton.num_joints();
  rotations.resize(static_cast<size_t>(frames) * num_joints);
  translations.resize(rotations.size());
  for (int f = 0; f < frames; ++f) {
    for (int j = 0; j < num_joints; ++j) {
      rotation(f, j) = skeleton.joints[j].rest_rotation;
      translation(f, j) = skeleton.joints[j].rest_translation;
    }
  }
}

Status Motion::Validate(const Skeleton& skeleton) const {
  if (!(frame_rate > 0.0) || !std::isfinite(frame_rate))
    return Status::Error("motion frame rate must be positive, got " + std::to_string(frame_rate));
  if (num_frames < 0) return Status::Error("motion has a negative frame count");
  if (num_joints != skeleton.num_joints())
    return Status::Error("motion has " + std::to_string(num_joints) + " joints, the skeleton " +
                         std::to_string(skeleton.num_joints()));
  const size_t n = static_cast<size_t>(num_frames) * num_joints;
  if (rotations.size() != n || translations.size() != n)
    return Status::Error("motion arrays do not match frames x joints");
  for (size_t i = 0; i < n; ++i) {
    const int f = static_cast<int>(i / num_joints), j = static_cast<int>(i % num_joints);
    if (!rotations[i].coeffs().allFinite() || !translations[i].allFinite())
      return Status::Error("motion frame " + std::to_string(f) + " joint '" + skeleton.joints[j].name +
                           "': value is not finite");
    if (std::abs(rotations[i].norm() - 1.0) > 1e-6)
      return Status::Error("motion frame " + std::to_string(f) + " joint '" + skeleton.joints[j].name +
                           "': rotation is not a unit quaternion");
  }
  return Status::Ok();
}

}  // namespace mocap
