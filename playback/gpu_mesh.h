// GPU copies of meshes, textures and sphere instances, uploaded once and drawn
// every frame by Renderer. Move-only; need the creating context current.
//
// Vertex attribute locations shared with the renderer's shaders:
//   0 position vec3 (m), 1 normal vec3, 2 uv vec2, 3 joints uvec4 (from u16x4),
//   4 weights vec4, 5 sphere centre+radius vec4 (per instance), 6 colour vec4 (per instance).
// Absent attributes (no normals, no uvs, an unskinned mesh) get constants at draw time.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "data/skinned_mesh.h"
#include "data/status.h"
#include "playback/gl_handle.h"

namespace mocap {

class GpuMesh {
 public:
  // A skinned mesh: validated against the skeleton's joint count first. Joint
  // indices of zero-weight influences are zeroed so no shader reads past the array.
  Status Upload(const SkinnedMesh& mesh, int num_skeleton_joints);
  // A rigid mesh (drawn with every vertex bound to joint 0 at weight 1);
  // texcoords: empty, or one per position.
  Status Upload(const std::vector<Eigen::Vector3f>& positions, const std::vector<Eigen::Vector3f>& normals,
                const std::vector<uint32_t>& indices, const std::vector<Eigen::Vector2f>& texcoords = {});

  // Binds the vertex array and sets constants for absent attributes (they are
  // context state, not vertex-array state).
  void Bind() const;
  void Draw() const;                                 // Bind + glDrawElements
  void DrawRange(int first_index, int count) const;  // Bind + glDrawElements of indices [first, first + count)
  void DrawInstanced(int instances) const;           // Bind + glDrawElementsInstanced

  unsigned vertex_array() const { return vao_.id(); }
  int num_indices() const { return num_indices_; }
  int num_vertices() const { return num_vertices_; }
  bool has_normals() const { return has_normals_; }
  bool has_texcoords() const { return has_texcoords_; }
  bool skinned() const { return skinned_; }

 private:
  Status UploadArrays(const std::vector<Eigen::Vector3f>& positions, const std::vector<Eigen::Vector3f>& normals,
                      const std::vector<Eigen::Vector2f>& texcoords, const std::vector<std::array<uint16_t, 4>>& joints,
                      const std::vector<std::array<float, 4>>& weights, const std::vector<uint32_t>& indices);
  GlHandle vao_, vbo_, ebo_;
  int num_indices_ = 0, num_vertices_ = 0;
  bool has_normals_ = false, has_texcoords_ = false, skinned_ = false;
};

// An RGBA8 2D texture with mipmaps, decoded from PNG/JPEG bytes (stb_image).
class GpuTexture {
 public:
  // `name` is used in error messages. Fails on undecodable bytes.
  Status UploadEncoded(const std::vector<unsigned char>& bytes, const std::string& name);
  // Tightly packed RGBA8, top row first.
  Status UploadRgba(const unsigned char* rgba, int width, int height, const std::string& name);
  unsigned id() const { return texture_.id(); }
  int width() const { return width_; }
  int height() const { return height_; }
  explicit operator bool() const { return static_cast<bool>(texture_); }

 private:
  GlHandle texture_;
  int width_ = 0, height_ = 0;
};

// A character mesh ready to draw: geometry, optional base-colour texture and factor.
struct GpuSkinnedMesh {
  GpuMesh mesh;
  GpuTexture base_color;  // empty when the mesh has no image
  std::array<float, 4> base_color_factor{1, 1, 1, 1};
  int num_joints = 0;  // the skeleton's; the skin-matrix count Renderer expects

  // Uploads geometry and decodes the embedded base-colour image, if any.
  Status Upload(const SkinnedMesh& mesh, int num_skeleton_joints);
};

// One sphere: centre in world (m), radius (m), linear RGBA colour 0..1.
struct SphereInstance {
  std::array<float, 3> center_in_world{0, 0, 0};
  float radius = 0.007f;
  std::array<float, 4> color{1, 1, 1, 1};
};

// Many spheres in one instanced draw (ray-cast impostors: exact silhouettes).
// Update() reuses the instance buffer while the count fits its capacity.
class SphereBatch {
 public:
  Status Create();
  Status Update(const SphereInstance* spheres, int count);
  Status Update(const std::vector<SphereInstance>& spheres) {
    return Update(spheres.data(), static_cast<int>(spheres.size()));
  }
  int count() const { return count_; }
  void Draw() const;  // Renderer::DrawSpheres binds the program first

 private:
  GlHandle vao_, cube_vbo_, cube_ebo_, instance_vbo_;
  int count_ = 0, capacity_ = 0;
};

}  // namespace mocap
