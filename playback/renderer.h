// Draws skinned meshes and instanced spheres into the bound RenderTarget, seen
// by a GlCamera. Holds the shader programs; the geometry lives in GpuSkinnedMesh
// and SphereBatch. Needs its context current; draws are deterministic.
//
// Skinned meshes: linear blend skinning in the vertex shader with up to
// kMaxJoints joint matrices (skinning.h), Lambert + Blinn-Phong from one
// directional light, optional base-colour texture.
// Spheres: each instance is a camera-aligned cube whose fragments ray-cast the
// exact sphere (silhouette and depth exact, shaded per sample under MSAA), so
// marker discs have no tessellation error. A sphere is not drawn while the
// camera is inside its cube (within radius * sqrt(3) of the centre).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "data/status.h"
#include "playback/camera_view.h"
#include "playback/gpu_mesh.h"
#include "playback/shader.h"

namespace mocap {

struct Shading {
  bool lit = true;                                  // false: flat colour (masks, markers)
  Eigen::Vector4f color = Eigen::Vector4f::Ones();  // multiplies base colour / texture / instance colour
  bool textured = true;                             // use the mesh's base-colour texture if it has one
  Eigen::Vector3f light_in_world = Eigen::Vector3f(0.3f, 1.0f, 0.5f);  // direction towards the light
  float ambient = 0.3f, diffuse = 0.7f, specular = 0.15f, shininess = 32.0f;
  bool cull_back_faces = false;  // meshes only (glTF may be double-sided)
};

class Renderer {
 public:
  static constexpr int kMaxJoints = 256;

  Status Create();  // compiles the programs

  // `skin` holds mesh.num_joints matrices (ComputeSkinMatrices). Fails when
  // the count differs or exceeds kMaxJoints.
  Status DrawSkinned(const GlCamera& camera, const GpuSkinnedMesh& mesh, const std::vector<Eigen::Matrix4f>& skin,
                     const Shading& shading = {});
  // A rigid mesh (GpuMesh without skin) placed by world_from_mesh.
  void DrawRigid(const GlCamera& camera, const GpuMesh& mesh, const Eigen::Matrix4f& world_from_mesh,
                 const Shading& shading = {});
  void DrawSpheres(const GlCamera& camera, const SphereBatch& spheres, const Shading& shading = {});

 private:
  struct MeshProgram {
    ShaderProgram program;
    int skin = -1, view = -1, projection = -1, color = -1, lit = -1, textured = -1, texture = -1, light = -1, eye = -1,
        terms = -1;
  };
  void SetCommon(const MeshProgram& p, const GlCamera& camera, const Shading& shading) const;
  MeshProgram mesh_;
  MeshProgram sphere_;
};

}  // namespace mocap
