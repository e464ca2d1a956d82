// glTF 2.0 (.gltf / .glb) through tinygltf: skinned characters and their animations.
// glTF is metres and Y up, as we are; nothing converts but the node hierarchy.
//
// Reading builds a rigid Skeleton from the node tree of the scene shown (the
// default scene, else scene 0):
// - With skins (those of the scene's skinned mesh nodes, else skin 0): the union
//   of their joints (several meshes, primitives and skins share one skeleton),
//   plus the nodes between a joint and its nearest joint ancestor (so world
//   positions stay right; kFixed unless animated), rooted at the joints' lowest
//   common ancestor, or higher where an ancestor is animated. A skin with a joint
//   outside the scene, or skins with no common ancestor, are refused. Without a
//   skin: the subtree under the lowest common ancestor of the animated nodes.
// - Joint types: the root kFree; a joint that is animated, has joint children,
//   or moves vertices (a weight > 0 in some mesh) kBall, even a leaf without
//   keys; skin leaves that neither move vertices nor have keys (where the file
//   animates something) and unanimated in-between nodes kFixed.
// - Parents precede children; otherwise the skins' joint order is kept. Names
//   are made unique ("name_<node>") and non-empty ("node_<index>").
// - The root's non-joint ancestors (e.g. CesiumMan's "Z_UP" and "Armature"
//   matrices) are baked into the root's rest transform and into every frame's
//   root rotation and translation, so the root translation is in the world.
// - Uniform scale (components within 1e-3 of each other) is baked into the
//   translations below it and into the inverse bind matrices; joint positions
//   are exact. Non-uniform scale, shear, mirroring, or a scale channel whose keys
//   vary by more than 1e-3 (relative) is refused: a rigid skeleton cannot hold it.
// Motion: frame 0 at the first key of the skeleton's channels (GltfInfo::start_time),
// frame f at start + f / rate, clamped to the last key; rate = options.frame_rate,
// or the spacing of the sampler with the most keys (snapped to a whole rate within
// 1e-6, relative), or 30 Hz with a single key. LINEAR (slerp for rotations), STEP and
// CUBICSPLINE (Hermite, tangents times the key interval) samplers; rotations are
// normalized after sampling and stored with w >= 0. Absent channels take the node's
// rest TRS. No animation: one frame of the rest pose.
// Meshes: the TRIANGLES primitives of the scene's skinned mesh nodes, one SkinnedMesh each: POSITION, NORMAL,
// TANGENT, TEXCOORD_0 (float or normalized u8/u16), JOINTS_0 (u8/u16, remapped to skeleton indices), WEIGHTS_0
// (float or normalized u8/u16; renormalized to sum 1), indices (u8/u16/u32, or none); the whole material
// (base colour, metallic-roughness, normal, occlusion and emissive maps on TEXCOORD_0 with their samplers and
// image bytes from a bufferView, a data URI or a file beside the .gltf; factors, alpha mode and cutoff,
// double-sided); morph targets (POSITION and NORMAL deltas, extras.targetNames, the mesh's default weights),
// kept for the output and ignored by skinning and retargeting.
// inverse_bind holds one matrix per skeleton joint (identity for joints not in
// the skin). When every skin joint's rest world transform times its inverse bind
// matrix is one transform C (the mesh bound in its node's space, as CesiumMan
// below "Z_UP"), vertices are moved by C and inverse bind matrices by C^-1: the
// skinned result of every pose is unchanged and at rest
// world_from_joint * inverse_bind = identity. More than 4 influences (JOINTS_1)
// and sparse accessors are refused.
// Failure: a Status "PATH: PLACE: CAUSE" for a bad GLB container, JSON,
// out-of-range index or byte range, non-finite or decreasing key, and the
// unsupported cases above; nothing is written to *out then.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "data/animation.h"
#include "data/status.h"

namespace mocap {

struct GltfInfo {
  std::string generator;
  int num_nodes = 0, num_meshes = 0, num_skins = 0, num_animations = 0;
  int num_channels = 0;                     // of the animation read
  int num_keys = 0;                         // most keys of any sampler of that animation
  std::vector<std::string> interpolations;  // distinct sampler modes seen ("LINEAR", "STEP", "CUBICSPLINE")
  double start_time = 0.0, end_time = 0.0;  // seconds, of the skeleton's channels in the animation read
  // Where each skeleton joint came from, so a motion of this skeleton can be
  // written back into the file's own node tree (WriteGltfIntoSource): joint j is
  // node joint_nodes[j]; a non-root joint's translation is its node's times
  // translation_scale[j]; the root's transform is root_parent (the baked
  // ancestors: rotation, translation, uniform scale) times its node's.
  std::vector<int> joint_nodes;
  std::vector<double> translation_scale;
  Eigen::Quaterniond root_parent_rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d root_parent_translation = Eigen::Vector3d::Zero();
  double root_parent_scale = 1.0;
};

struct GltfReadOptions {
  int animation = 0;        // which animation to sample
  double frame_rate = 0.0;  // > 0: resample at this rate; 0: the keys' own spacing (else 30 Hz)
  // true: joint scales come from the nodes' rest transforms, as a rig to retarget
  // onto (or any bind-pose use) wants; false: from a joint's constant scale
  // channel where it has one, as glTF playback does. A scale that changes over
  // time is refused either way.
  bool skeleton_from_rest = false;
};

Status ReadGltf(const std::string& path, Animation* out, GltfInfo* info = nullptr, const GltfReadOptions& options = {});

struct GltfWriteOptions {
  // true: GLB; false: .gltf JSON with the buffer embedded as a data URI.
  // (WriteAnimationFile in data/formats.h picks it by extension.)
  bool binary = true;
};
// Writes node j for joint j (rest TRS), one LINEAR animation with a key per
// frame at t = frame / rate (rotation for every joint, translation for the root
// and for joints whose translation leaves its rest value), and for each mesh a
// top-level node with the mesh and a skin (all joints, skeleton root 0, its
// inverse bind matrices; meshes bound alike share one), its morph targets, and its material as read (PNG/JPEG
// textures; each image, sampler and texture written once however many meshes use it). Accessors are float32
// (JOINTS_0 u16, indices u32); weights are renormalized in float32 and non-unit normals normalized. The
// output passes the Khronos glTF validator. Fails on an Animation that does not
// Validate(); the file is written atomically (WriteFileAtomic).
Status WriteGltf(const std::string& path, const Animation& animation, const GltfWriteOptions& options = {});

// Writes `motion` (of the skeleton ReadGltf made of `source_path`, whose GltfInfo
// is `info`) into a copy of that file: its nodes, meshes, skins, materials,
// textures, morph targets and extensions as they are, its animations replaced
// by one LINEAR animation `name` with a key per frame (rotation for every joint
// that moves, translation for the root and for joints whose translation leaves
// the rest), in the nodes' own local frames and units (the baked scales and
// ancestors undone). Buffers are merged into one and images embedded, so the
// output stands alone; GLB or .gltf by `binary`. Fails when the motion does not
// fit info's skeleton; written atomically.
Status WriteGltfIntoSource(const std::string& source_path, const GltfInfo& info, const Motion& motion,
                           const std::string& name, const std::string& out_path, const GltfWriteOptions& options = {});

}  // namespace mocap
