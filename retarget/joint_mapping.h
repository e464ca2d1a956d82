// Automatic joint mapping between humanoid rigs of different naming schemes.
//
// Each joint name is split into lower-case tokens (at non-alphanumerics and
// camelCase humps; a "prefix:" such as mixamorig: dropped; noise tokens def,
// org, mch, bip, bip01, j, jnt, bn, bone dropped). A side comes from a token
// "left"/"l"/"right"/"r" or a glued l/r in front of a known word (lfemur,
// rhand). The remaining tokens joined give the base word, looked up in the
// synonyms of each body part (roles):
//   pelvis  hips pelvis hip(unsided) root(last)      head  head
//   clavicle collar clavicle shoulder(*)             upper arm  arm uparm upperarm humerus shoulder(*)
//   forearm forearm lowerarm elbow radius            hand  wrist hand
//   thigh   upleg upperleg thigh femur hip(sided)    shin  leg lowerleg knee shin calf tibia
//   foot    foot ankle                               toe   toebase toe toes ball
// (*) "shoulder" is the clavicle when that side also has an upper-arm word,
// else the upper arm. Covers CMU (ASF and both BVH dialects), Mixamo, Unreal
// (thigh_l, calf_l, spine_01), Blender/Rigify (upper_arm.L, DEF-thigh.L),
// VRM (leftUpperLeg, J_Bip_L_UpperArm) and our humanoid (hip_l, knee_l).
// The spine and neck are mapped by structure: the chest is the lowest common
// ancestor of the head and both upper arms; the spine chain is the path from
// the pelvis (exclusive) to the chest, the neck chain from the chest to the
// head (both exclusive of the chest/head). Chains of different lengths map
// first to first, last to last and the rest proportionally.
// Target joints left over take the source joint of the same comparison key
// (JointNameKey), so a rig onto itself maps one to one. Each source joint drives
// at most one target joint.
#pragma once

#include <Eigen/Geometry>
#include <string>
#include <utility>
#include <vector>

#include "data/skeleton.h"
#include "data/status.h"

namespace mocap {

// Body parts a humanoid's joints are recognised as (canonical names = the
// built-in humanoid's).
enum class BodyRole {
  kNone,
  kPelvis,
  kSpine,
  kChest,
  kNeck,
  kHead,
  kClavicleL,
  kUpperArmL,
  kForearmL,
  kHandL,
  kThighL,
  kShinL,
  kFootL,
  kToeL,
  kClavicleR,
  kUpperArmR,
  kForearmR,
  kHandR,
  kThighR,
  kShinR,
  kFootR,
  kToeR,
};
const char* BodyRoleName(BodyRole role);  // "pelvis", "hip_l", ... (the humanoid's names), "" for kNone

// Role of every joint of `skeleton` (kNone for most); at most one joint per
// role except kSpine/kNeck, which mark every joint of those chains.
std::vector<BodyRole> ClassifyJoints(const Skeleton& skeleton);

// The joint of `role`, or -1 (the first of a chain for kSpine/kNeck).
int FindRole(const std::vector<BodyRole>& roles, BodyRole role);

// The turn that stands `skeleton` upright in the common frame (Y up): the
// identity when its pelvis-to-head line (else feet-to-pelvis) is nearest +Y;
// for a rig exported Z up, lying down or upside down, the quarter or half turn
// that brings the world axis nearest that line onto +Y. `roles`: ClassifyJoints.
Eigen::Quaterniond UprightRotation(const Skeleton& skeleton, const std::vector<BodyRole>& roles);

// For every target joint, the source joint that drives it, or -1. `overrides`
// (target name, source name; exact names) replace the automatic choice; an
// empty source name unmaps. Fails when an override names a joint that does not
// exist, when the target has no humanoid chain (a pelvis and both legs, by name
// or by shape; a quadruped's or a single bone's rest has none), or when the
// target's pelvis finds no source joint.
Status MapJoints(const Skeleton& source, const Skeleton& target,
                 const std::vector<std::pair<std::string, std::string>>& overrides, std::vector<int>* source_of_target);

}  // namespace mocap
