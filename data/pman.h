// The lectures' primitive man ("pman"): a minimal humanoid rig and its builtin
// walk, a procedural clip whose foot positions are known in closed form, so it
// doubles as ground truth for foot-contact and foot-IK tests.
//
// Rig (joint names in the built-in humanoid's style, data/assets/humanoid.json,
// so name-based joint mapping finds them): pelvis (free root) -> spine (torso)
// -> neck -> head -> head_end (fixed leaf); spine -> shoulder_l -> elbow_l
// (hinge) -> wrist_l (fixed leaf), the same for _r; pelvis -> hip_l -> knee_l
// (hinge about +X) -> ankle_l -> toe_l (fixed leaf), the same for _r.
// Rest pose: T-pose facing +Z, left = +X, Y up, every rest rotation identity,
// soles on y = 0 (toe end sites on the floor, ankles at ankle_height).
// Proportions scale with `height` (metres, top of head_end).
//
// Walk (PmanWalk): straight stance leg pivoting about its planted ankle, the
// stance hip angle theta(s) = A cos(pi s) over each step's phase s in [0, 1)
// (forward positive). As in the lectures the hips are driven so the standing
// foot does not slide: per frame the body advances by
//   L * |sin(theta_new) - sin(theta_old)|      (L = thigh + shin)
// and the hip stands at ankle_height + L * cos(theta) above the floor. The
// swing ankle follows z = P - 2 L sin(A) cos(pi s), y = ankle_height +
// clearance * sin(pi s) (P the stance ankle's z), reached by planar two-bone IK.
// Feet stay flat (world orientation = identity). Arms swing about X between two
// keyed extreme angles (+-arm_swing), opposite to the same side's leg.
// Walks along +Z from the origin; units metres, radians, seconds.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "data/motion.h"
#include "data/skeleton.h"
#include "data/status.h"

namespace mocap {

// The pman rig; height in metres (> 0; values outside [0.3, 3] are still
// built, PmanWalkOptions::IsValid bounds them for the walk).
Skeleton PmanSkeleton(double height = 1.75);

struct PmanWalkOptions {
  double height = 1.75;       // metres, in [0.3, 3]
  double step_angle = 0.35;   // A: stance hip angle at heel strike, radians, in (0, 0.8]
  double step_seconds = 0.5;  // one step (half a gait cycle), seconds, in [0.1, 5]
  double clearance = 0.06;    // swing ankle lift at mid-swing, metres, in [0, 0.25 height]
  double arm_swing = 0.45;    // arm extreme angle about X, radians, in [0, 1.5]
  double elbow_bend = 0.25;   // constant elbow flexion, radians, in [0, 2]
  double seconds = 4.0;       // clip length, in (0, 600]
  double frame_rate = 60.0;   // frames per second, in [1, 1000]
  bool IsValid(std::string* error) const;
};

// Analytic truth per frame; index 0 = left, 1 = right.
struct PmanWalkTruth {
  double leg_length = 0;                  // L = thigh + shin, metres
  double ankle_height = 0;                // ankle above the sole while flat, metres
  std::vector<Eigen::Vector3d> ankle[2];  // world ankle joint positions, metres
  std::vector<Eigen::Vector3d> toe[2];    // world toe end-site positions (sole front), metres
  std::vector<Eigen::Vector3d> pelvis;    // world root positions, metres
  // 1 while the foot is the stance foot (flat on y = 0, not moving); the swing
  // foot leaves the floor at the step's start and lands at its end.
  std::vector<uint8_t> planted[2];
};

// Builds the rig (PmanSkeleton(options.height)) and the walk, frames = round(seconds *
// frame_rate) + 1. Any output pointer may be null. Fails only on invalid options.
Status PmanWalk(const PmanWalkOptions& options, Skeleton* skeleton, Motion* motion, PmanWalkTruth* truth);

}  // namespace mocap
