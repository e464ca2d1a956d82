// Joint-name mapping between skeletons and driving one skeleton with another's
// motion. A stand-in for the retarget stage's full mapping: enough for the
// studio to put a BVH or GLB clip onto the built-in humanoid, so a synthetic
// take's truth lives on the solve's own skeleton.
//
// Names: the built-in humanoid's names are canonical (pelvis, spine, chest, neck,
// head, clavicle_l, shoulder_l, elbow_l, wrist_l, hip_l, knee_l, ankle_l, toe_l
// and the _r side). Recognised dialects, compared case-insensitively after
// dropping any "prefix:" (mixamorig:) and every non-alphanumeric character:
//   CMU (daz-friendly BVH): Hips LeftHip LeftKnee LeftAnkle LeftToe Chest Chest2
//     Neck Head LeftCollar LeftShoulder(=humerus) LeftElbow LeftWrist
//   CMU (cgspeed BVH) and Mixamo: Hips Spine Spine1 Spine2 Neck Head
//     LeftShoulder(=clavicle) LeftArm LeftForeArm LeftHand LeftUpLeg LeftLeg
//     LeftFoot LeftToeBase. "LeftShoulder" is the clavicle whenever the
//     skeleton also has a LeftArm, else the upper arm.
//   CMU ASF: root lowerback thorax lowerneck head lclavicle lhumerus lradius
//     lwrist lfemur ltibia lfoot ltoes.
// To add a dialect: a name in the candidate lists of joint_map.cpp and a case
// in tests/data/joint_map_test.cpp.
#pragma once

#include <string>
#include <vector>

#include "data/motion.h"
#include "data/skeleton.h"
#include "data/status.h"

namespace mocap {

// For each target joint, the source joint that drives it, or -1.
struct JointMap {
  std::vector<int> source_of_target;
  int num_mapped() const;
};

// "mixamorig:LeftUpLeg" -> "leftupleg": the comparison key of joint names.
std::string JointNameKey(const std::string& name);

// Maps `source` onto `target` by name: exact key matches first (the same rig),
// then the dialect lists above for targets whose joints carry canonical names.
// Each source joint drives at most one target joint. Fails when the target's
// root finds no source joint (nothing could place the body).
Status MapJointsByName(const Skeleton& source, const Skeleton& target, JointMap* map);

struct DriveOptions {
  // Multiplies the source root path; <= 0: target leg length / source leg
  // length (hip-knee-ankle chains of the mapped legs; rest-pose heights
  // when no leg is mapped).
  double translation_scale = 0.0;
  // Clamp hinge angles to the target's limits (when it has them).
  bool clamp_hinges = true;
};

// Drives `target` with `source_motion` (on `source`) through `map`, in one
// world frame (both rigs' worlds are taken as the same, Y up):
//   delta_j(t)  = q_src_world(s, t) * q_src_rest_world(s)^-1        (s = map[j])
//   q_world(j,t) = delta_j(t) * C_j * Y * q_tgt_rest_world(j)
// where Y turns the target about world Y to face the way the source faces at
// rest (from the mapped hips' or shoulders' left-right line), and C_j is the
// shortest rotation taking the target's rest bone (j to its one mapped child)
// onto the source's rest bone (identity for joints with several or no mapped
// children). So every mapped single-child bone points exactly where the
// source's bone points, frame by frame, whatever each rig's rest pose; a source
// resting in an A-pose puts the target in that A-pose at its rest frame.
// Unmapped target joints keep their rest local rotation (they follow their
// parent); kFixed joints too. Local rotation = actual parent world^-1 *
// q_world. Hinge joints keep only the twist about their axis (swing-twist),
// clamped to their limits, so the result is a motion the solve can represent
// exactly; children still get their desired world rotation. Root translation
// = scale * the mapped source joint's world position; other joints keep their
// rest translations. Output: rate and frame count of the source motion.
// Fails when the map's size or the motion do not match the skeletons.
Status DriveSkeleton(const Skeleton& source, const Motion& source_motion, const Skeleton& target, const JointMap& map,
                     Motion* out, const DriveOptions& options = {});

// The scale DriveSkeleton uses when options.translation_scale <= 0.
double LegLengthRatio(const Skeleton& source, const Skeleton& target, const JointMap& map);

}  // namespace mocap
