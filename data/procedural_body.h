// A skinned body for skeletons that come without a mesh (BVH clips, solved
// motions): one capsule per bone, from each joint to each of its children, in
// the rest pose. Each capsule is skinned to the bone's parent joint; within
// `blend` of either end the weights ramp linearly to 50/50 with the joint on the
// other side of that end (the child joint at the far end, the joint's own parent
// at the near end), so capsules meeting at a joint bend together.
//
// Bind space = world at rest (RestPose); inverse_bind = inverse rest world_from_joint.
// Works for any Skeleton; in data/ so the studio, the playback and retarget's
// rig presets share one body.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "data/skeleton.h"
#include "data/skinned_mesh.h"
#include "data/status.h"

namespace mocap {

struct ProceduralBodyOptions {
  double radius_fraction = 0.12;  // capsule radius / bone length
  double min_radius = 0.035;      // metres
  double max_radius = 0.065;      // metres
  double min_bone_length = 0.005; // shorter bones (coincident joints, zero end sites) get no capsule, metres
  double blend = 0.25;            // fraction of the bone length ramped at each end; 0 = rigid
  // Optional per-joint radius (metres) for the capsules starting at that joint;
  // empty, or 0 for a joint, falls back to the clamped fraction of the bone length.
  std::vector<double> radius_by_joint;
  int segments = 16;              // around the axis, >= 3
  int rings = 4;                  // per hemispherical cap, >= 1
  std::array<float, 4> color{0.8f, 0.8f, 0.8f, 1.0f};  // base_color_factor
  bool IsValid(std::string* error) const;
};

// Fails when the options or the skeleton are invalid, the skeleton has more
// than 65535 joints, or no bone is long enough.
Status BuildProceduralBody(const Skeleton& skeleton, const ProceduralBodyOptions& options, SkinnedMesh* out);

}  // namespace mocap
