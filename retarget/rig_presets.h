// Built-in skinned rigs of clearly different proportions, naming schemes, rest
// poses and bone axes, to retarget onto (`mocap rig --preset NAME`).
//
//   tall      adult, 1.85 m; Mixamo names (mixamorig:Hips ...); Blender-style
//             bone axes (each joint's local +Y along its bone), T-pose
//   child     1.20 m; big head, short limbs; Unreal names (pelvis, spine_01,
//             thigh_l, calf_l, ball_l ...); world-aligned axes, T-pose
//   stocky    1.60 m; legs 0.7x, wide hips and shoulders; VRM names (hips,
//             leftUpperLeg ...); world-aligned axes, T-pose
//   longarms  1.75 m; arms 1.35x; Blender metarig names (thigh.L, upper_arm.L
//             ...); A-pose (arms 40 degrees below horizontal)
//   pman      the primitive man: head, torso, two arms, two legs (upper/lower
//             segments and feet), 1.75 m; data/pman.h when present
// All are built from the built-in humanoid (data/assets/humanoid.json) with
// scaled bone offsets plus end joints for head, hands and toes (kFixed), stand
// on y = 0 facing +Z with their left on +X, and carry a skin of capsules
// with a person's volume (HumanBodyOptions, data/procedural_body.h): stocky
// at 1.45 times an average adult's girth, tall 0.95, child 1.05. `height` (> 0, metres, <= 4) replaces the preset's
// height (top of the head end joint); proportions are kept.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "data/animation.h"
#include "data/skinned_mesh.h"
#include "data/status.h"

namespace mocap {

std::vector<std::string> RigPresetNames();

// The rig as an Animation: skeleton, one frame of its rest pose (30 Hz), and
// one skinned mesh. Fails on an unknown name or a height outside (0, 4] m.
Status BuildRigPreset(const std::string& name, double height, Animation* rig);

// A skin with a person's volume for any skeleton that comes without one (a BVH
// clip, a solved take): body parts found by ClassifyJoints (retarget/
// joint_mapping.h), HumanBodyOptions at girth 1; a rig of no humanoid part
// gets the plain capsules of ProceduralBodyOptions.
Status BuildHumanBody(const Skeleton& skeleton, const std::array<float, 4>& color, SkinnedMesh* mesh);

// What a player draws for `animation`: its own meshes, or, when it has none,
// BuildHumanBody in the playback's skin colour.
Status CharacterMeshes(const Animation& animation, std::vector<SkinnedMesh>* meshes);

}  // namespace mocap
