// Joint motion of a Skeleton over time, sampled at a fixed rate.
// Every frame stores each joint's local rotation (parent_from_joint, absolute,
// not relative to rest) and local translation in metres. Joints whose
// translation is not animated carry their rest translation; the root's
// translation is the root position in the world.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "data/status.h"

namespace mocap {

struct Skeleton;

struct Motion {
  double frame_rate = 0.0;  // frames per second, > 0
  int num_frames = 0;
  int num_joints = 0;
  // Frame-major: index frame * num_joints + joint.
  std::vector<Eigen::Quaterniond> rotations;
  std::vector<Eigen::Vector3d> translations;

  // Resets to `frames` frames of the skeleton's rest pose.
  void InitRest(const Skeleton& skeleton, int frames, double rate);

  Eigen::Quaterniond& rotation(int frame, int joint) { return rotations[Index(frame, joint)]; }
  const Eigen::Quaterniond& rotation(int frame, int joint) const { return rotations[Index(frame, joint)]; }
  Eigen::Vector3d& translation(int frame, int joint) { return translations[Index(frame, joint)]; }
  const Eigen::Vector3d& translation(int frame, int joint) const { return translations[Index(frame, joint)]; }
  const Eigen::Vector3d& root_translation(int frame) const { return translation(frame, 0); }

  double duration() const { return num_frames > 1 ? (num_frames - 1) / frame_rate : 0.0; }
  // Checks sizes against `skeleton`, rate, unit quaternions and finite values.
  Status Validate(const Skeleton& skeleton) const;

 private:
  size_t Index(int frame, int joint) const { return static_cast<size_t>(frame) * num_joints + joint; }
};

}  // namespace mocap
