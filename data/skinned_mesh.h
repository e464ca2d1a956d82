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
  std::vector<Eigen::Vector3f> normals;   // empty or one per vertex
  std::vector<Eigen::Vector2f> texcoords; // empty or one per vertex
  std::vector<std::array<uint16_t, 4>> joints;  // skeleton joint indices
  std::vector<std::array<float, 4>> weights;    // sum to 1
  std::vector<uint32_t> indices;  // triangles
  // One per skeleton joint: joint_from_bind (the glTF inverse bind matrix).
  std::vector<Eigen::Matrix4d> inverse_bind;
  // Base colour texture as encoded image bytes (PNG/JPEG), with its MIME type; may be empty.
  std::vector<unsigned char> base_color_image;
  std::string base_color_mime;
  std::array<float, 4> base_color_factor{1, 1, 1, 1};

  int num_vertices() const { return static_cast<int>(positions.size()); }
  Status Validate(int num_skeleton_joints) const;
};

}  // namespace mocap
