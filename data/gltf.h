// glTF 2.0 (.gltf / .glb) through tinygltf: skinned characters and their animations.
// glTF is metres and Y up, as we are; nothing converts but the node hierarchy:
// non-joint ancestors of the skin's root (e.g. a "Z_UP" node) are baked into
// the root's rest transform (uniform scale baked into translations).
#pragma once

#include <string>
#include <vector>

#include "data/animation.h"
#include "data/status.h"

namespace mocap {

struct GltfInfo {
  std::string generator;
  int num_nodes = 0, num_meshes = 0, num_skins = 0, num_animations = 0;
  int num_channels = 0;         // of the animation read
  int num_keys = 0;             // most keys of any sampler of that animation
  std::vector<std::string> interpolations;  // distinct sampler modes seen ("LINEAR", "STEP", "CUBICSPLINE")
  double start_time = 0.0, end_time = 0.0;  // seconds, of the animation read
};

struct GltfReadOptions {
  int animation = 0;         // which animation to sample
  double frame_rate = 0.0;   // > 0: resample at this rate; 0: the keys' own spacing (else 30 Hz)
};

Status ReadGltf(const std::string& path, Animation* out, GltfInfo* info = nullptr,
                const GltfReadOptions& options = {});

struct GltfWriteOptions {
  bool binary = true;  // GLB; the writer picks by extension (.glb / .gltf)
};
// Writes the skeleton as a node hierarchy with a skin, the motion as one
// animation (LINEAR, one key per frame), and the meshes skinned to it.
Status WriteGltf(const std::string& path, const Animation& animation,
                 const GltfWriteOptions& options = {});

}  // namespace mocap
