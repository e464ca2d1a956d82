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
  double radius_fraction = 0.12;   // capsule radius / bone length
  double min_radius = 0.035;       // metres
  double max_radius = 0.065;       // metres
  double min_bone_length = 0.005;  // shorter bones (coincident joints, zero end sites) get no capsule, metres
  double blend = 0.25;             // fraction of the bone length ramped at each end; 0 = rigid
  // Optional per-joint radius (metres) for the capsules starting at that joint;
  // empty, or 0 for a joint, falls back to the clamped fraction of the bone length.
  std::vector<double> radius_by_joint;
  // Optional per-joint end length (metres): a leaf joint with one > 0 gets a
  // capsule carrying its parent bone on that far (the head, a hand, a toe of a
  // rig without end joints), rigid on the leaf, of the leaf's radius_by_joint
  // (else min_radius).
  std::vector<double> end_length_by_joint;
  // A capsule onto a leaf joint stops its radius short of it, so the skin ends
  // at the leaf (a rig's head-top, fingertip and toe-tip end joints).
  bool ends_at_leaves = false;
  int segments = 16;                                   // around the axis, >= 3
  int rings = 4;                                       // per hemispherical cap, >= 1
  std::array<float, 4> color{0.8f, 0.8f, 0.8f, 1.0f};  // base_color_factor
  bool IsValid(std::string* error) const;
};

// Options that give a humanoid skeleton a person's volume: each body part its
// own radius (torso, pelvis, upper and lower limbs, neck, head, hands, feet),
// and the head, hands and toes their ends where the rig stops at those joints;
// the skin ends at a rig's end joints (ends_at_leaves).
// `roles[j]`: joint j's body part by the built-in humanoid's names ("pelvis",
// "spine", "chest", "neck", "head", "clavicle_l", "shoulder_l" (upper arm),
// "elbow_l" (forearm), "wrist_l" (hand), "hip_l" (thigh), "knee_l" (shin),
// "ankle_l" (foot), "toe_l", and _r), "" for none; a joint of no role inherits
// its parent's radius (a spine of five joints all get the spine's); under a
// hand, 12 mm at 1.75 m (fingers).
// Radii are an adult's at 1.75 m, scaled by the skeleton's size (the head-to-
// ankle distance against the built-in humanoid's, else the rest pose's
// extent) and multiplied by `girth` (1 average; 1.4 stocky), in [0.3, 3].
// Fails when the sizes disagree or girth is out of range.
Status HumanBodyOptions(const Skeleton& skeleton, const std::vector<std::string>& roles, double girth,
                        ProceduralBodyOptions* options);

// Fails when the options or the skeleton are invalid, the skeleton has more
// than 65535 joints, or no bone is long enough.
Status BuildProceduralBody(const Skeleton& skeleton, const ProceduralBodyOptions& options, SkinnedMesh* out);

}  // namespace mocap
