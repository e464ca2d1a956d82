// Retargeting: moves a clip recorded on one rig (source) onto another rig
// (target) of different proportions, rest pose, joint names and bone axes,
// keeping the feet planted on the floor.
//
// Pipeline (RetargetMotion):
// 1. Joint map (retarget/joint_mapping.h): automatic by name over the common
//    dialects (CMU, Mixamo, Unreal, Rigify, VRM, ours), or options.joint_map
//    overrides. Unmapped target joints keep their rest local rotation.
// 2. Rotation transfer in one common world frame (Y up), relative to each rig's
//    rest pose, never by copying local angles:
//      delta_j(t)   = q_src_world(s, t) * q_src_rest_world(s)^-1      (s = map[j])
//      q_world(j,t) = delta_j(t) * C_j * Y * q_tgt_rest_world(j)
//    Y turns the target to face where the source faces at rest; C_j aligns the
//    target's rest bone with the source's rest bone (so a T-pose target follows
//    an A-pose source and vice versa). Retargeting onto the source's own rig is
//    the identity (C_j = Y = 1).
// 3. Root: the target pelvis follows the source pelvis; its horizontal
//    displacement from the first frame is scaled by the leg-length ratio
//    (target / source, hip-knee-ankle), its height above the floor by the
//    pelvis-height ratio (standing pelvis height: the pelvis's rest offset
//    above the hips plus the straightened leg, plus the ankles' height above
//    the floor; rest legs need not be vertical). With foot IK the heights are taken from the
//    ankles' floor levels (a_s: the source ankle's during contacts; a_t: the
//    target ankle's at rest when the rig stands on y = 0, else V * a_s).
//    Without foot IK it is pure scaling, so onto its own rig the clip comes
//    back exactly.
// 4. Foot contacts on the source (retarget/foot_contacts.h): per foot, heel
//    (ankle) and toe height above options.source_ground and speed, with hysteresis.
// 5. Each contact locks the target foot at one world position and orientation
//    (orientation of the transferred foot at the contact's stillest frame, the ankle
//    at the scaled source ankle height, raised until no foot point is under
//    options.ground; toes hold their pose); analytic two-bone IK
//    (data/two_bone_ik.h) on hip-knee-ankle, knee direction from the
//    source's thigh, places it, solved every frame on a goal blended (smoothstep
//    over blend_frames) between the lock and the free transferred foot. The
//    lock's position is the transferred ankle's mean over the contact (the
//    source's slide split between both ends); contacts closer than
//    blend_frames are merged. A free foot that would go under the floor is
//    lifted, the lift spread over time so it never switches on in one frame.
//    Where a goal is beyond the leg's reach the pelvis is lowered (smoothed,
//    iterated until all goals are in reach; RetargetSummary::max_pelvis_drop_mm).
//
// 0. A target rig whose rest does not stand along +Y (exported Z up, lying on
//    its back) is first stood upright by a quarter or half turn of its root
//    (UprightRotation, retarget/joint_mapping.h): the output's root rotation
//    carries that turn, so the character stands in the world.
//
// Units: metres, radians, seconds. Frames: world right-handed, Y up.
// Failure: a Status (one line) when the options, skeletons or motion are invalid,
// or no joint can be mapped to the target's pelvis; *target_motion is untouched then.
// Summary figures are measured on the output's own FK (skate: ankle drift from
// the contact's first frame, 3D).
#pragma once

#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "data/ground_surface.h"
#include "data/motion.h"
#include "data/skeleton.h"
#include "data/skinned_mesh.h"
#include "data/status.h"
#include "retarget/foot_contacts.h"

namespace mocap {

struct RetargetOptions {
  GroundSurface ground = GroundSurface::Plane();         // the target's floor (lock, penetration)
  GroundSurface source_ground = GroundSurface::Plane();  // the floor the source clip walks on (contacts, root height)
  bool foot_ik = true;                                   // false: rotation transfer + root scaling only
  FootContactOptions contacts;                           // detection on the source (retarget/foot_contacts.h)
  int blend_frames = 16;  // fade of each lock in and out, frames (>= 0); 12 and 8 let the knee jump
  // Root scaling; <= 0: automatic (leg-length ratio horizontally, pelvis-height
  // ratio vertically).
  double horizontal_scale = 0.0;
  double vertical_scale = 0.0;
  // The floor the target stands on at rest, as a height in its upright rest frame
  // (after step 0's turn; m), where it is known: its skin's soles
  // (TargetFloorFromMeshes), which may sit well below its foot joints. NaN:
  // unknown; then y = 0 where the rig's foot joints rest on or just above it,
  // else the ankles are put at the source's ankle height, scaled.
  double target_floor_height = std::numeric_limits<double>::quiet_NaN();
  // Points of the target's soles (its skin under the feet), each fixed in a joint
  // of a foot (the kFoot joint or below it): kept above the floor like the foot
  // joints themselves (locks, lifts, penetration). Empty: the joints alone.
  struct SolePoint {
    std::string joint;
    Eigen::Vector3d in_joint = Eigen::Vector3d::Zero();  // m, in the joint's frame
  };
  std::vector<SolePoint> target_soles;
  // Explicit target->source joint names (overrides the automatic map for the
  // listed targets; a source name "" unmaps the target joint).
  std::vector<std::pair<std::string, std::string>> joint_map;
  bool IsValid(std::string* error) const;
};

struct RetargetSummary {
  // target joint name -> source joint name ("" = unmapped, keeps its rest pose).
  std::vector<std::pair<std::string, std::string>> joint_map;
  int num_mapped = 0;
  double horizontal_scale = 0, vertical_scale = 0;
  struct Contact {
    int foot = 0;                         // 0 left, 1 right
    int first_frame = 0, last_frame = 0;  // inclusive
    double skate_mm = 0;  // max distance of the target ankle from its lock over the contact's full-weight frames
  };
  std::vector<Contact> contacts;
  double mean_skate_mm = 0, max_skate_mm = 0;
  double max_penetration_mm = 0;            // deepest any foot point goes below the floor, >= 0
  double max_deviation_outside_ik_deg = 0;  // world rotation of mapped joints outside the leg chains vs the source's
  double max_pelvis_drop_mm = 0;            // lowering of the pelvis where a locked foot was out of reach
  double root_speed_ratio = 0;              // target mean horizontal root speed / source's
  double upright_turn_deg = 0;              // turn that stood the target's rest upright (90: a Z-up export)
  std::string OneLine() const;
};

// `rig`'s soles from its skin: the rest vertices that the feet (the kFoot joints
// and below) carry at least half of (any of them can meet the floor: the toes'
// top edge when they bend), thinned to the lowest per cell of an 8 x 8 x 8 grid
// over their extent in the upright rest frame (UprightRotation), each fixed in
// the foot joint that carries most of it. *floor_height: the lowest one's
// height there. False when no vertex is carried by the feet (nothing written).
bool TargetSolesFromMeshes(const Skeleton& rig, const std::vector<SkinnedMesh>& meshes, double* floor_height,
                           std::vector<RetargetOptions::SolePoint>* soles);

Status RetargetMotion(const Skeleton& source, const Motion& source_motion, const Skeleton& target,
                      const RetargetOptions& options, Motion* target_motion, RetargetSummary* summary = nullptr);

}  // namespace mocap
