// A triangle mesh skinned to a Skeleton (linear blend skinning, 4 influences).
// Positions in metres in the mesh's bind space (world at bind time).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "data/rigid.h"
#include "data/status.h"

namespace mocap {

struct SkinnedMesh {
  std::string name;
  std::vector<Eigen::Vector3f> positions;
  std::vector<Eigen::Vector3f> normals;         // empty or one per vertex
  std::vector<Eigen::Vector2f> texcoords;       // empty or one per vertex
  std::vector<Eigen::Vector4f> tangents;        // empty or one per vertex: unit xyz, w = +-1 (bitangent sign)
  std::vector<std::array<uint16_t, 4>> joints;  // skeleton joint indices
  std::vector<std::array<float, 4>> weights;    // sum to 1
  std::vector<uint32_t> indices;                // triangles
  // One per skeleton joint: joint_from_bind (the glTF inverse bind matrix).
  std::vector<Eigen::Matrix4d> inverse_bind;
  // Base colour texture as encoded image bytes (PNG/JPEG), with its MIME type; may be empty.
  std::vector<unsigned char> base_color_image;
  std::string base_color_mime;
  std::array<float, 4> base_color_factor{1, 1, 1, 1};
  // The rest of the glTF material, carried through so a retargeted file still
  // looks like the character (playback draws the base colour alone). Textures
  // are encoded image bytes on TEXCOORD_0; empty image: none.
  struct Texture {
    std::vector<unsigned char> image;
    std::string mime;
    float scale = 1.0f;                    // normal: scale; occlusion: strength; others unused
    int mag_filter = -1, min_filter = -1;  // glTF sampler enums; -1: unset
    int wrap_s = 10497, wrap_t = 10497;    // REPEAT
  };
  std::string material_name;
  Texture base_color_sampler;  // the base colour's sampler only (its image is base_color_image)
  Texture metallic_roughness, normal, occlusion, emissive;
  float metallic_factor = 0.0f, roughness_factor = 1.0f;  // 0: skin and cloth, as our rigs are written
  std::array<float, 3> emissive_factor{0, 0, 0};
  std::string alpha_mode = "OPAQUE";  // OPAQUE, MASK, BLEND
  float alpha_cutoff = 0.5f;
  bool double_sided = false;
  // Morph targets (blend shapes), kept for the output file; skinning and
  // retargeting ignore them. Deltas in the same space as positions/normals.
  struct MorphTarget {
    std::string name;
    std::vector<Eigen::Vector3f> position_deltas;  // one per vertex, m
    std::vector<Eigen::Vector3f> normal_deltas;    // empty or one per vertex
  };
  std::vector<MorphTarget> morph_targets;
  std::vector<float> morph_weights;  // default weights: empty or one per target

  int num_vertices() const { return static_cast<int>(positions.size()); }
  Status Validate(int num_skeleton_joints) const;
};

}  // namespace mocap
