#include "playback/renderer.h"

#include <string>

#include "playback/gl_api.h"

namespace mocap {

namespace {

// Eye space is the OpenCV camera frame (camera_view.h); lighting is done in world space.
const std::string kMeshVertex = R"(#version 330 core
layout(location = 0) in vec3 a_position;
layout(location = 1) in vec3 a_normal;
layout(location = 2) in vec2 a_uv;
layout(location = 3) in uvec4 a_joints;
layout(location = 4) in vec4 a_weights;
uniform mat4 u_skin[MAX_JOINTS];
uniform mat4 u_view;
uniform mat4 u_projection;
out vec3 v_position_world;
out vec3 v_normal_world;
out vec2 v_uv;
void main() {
  mat4 skin = a_weights.x * u_skin[a_joints.x] + a_weights.y * u_skin[a_joints.y] +
              a_weights.z * u_skin[a_joints.z] + a_weights.w * u_skin[a_joints.w];
  vec4 p = skin * vec4(a_position, 1.0);
  v_position_world = p.xyz;
  v_normal_world = mat3(skin) * a_normal;
  v_uv = a_uv;
  gl_Position = u_projection * (u_view * p);
}
)";

const std::string kShade = R"(
uniform vec4 u_color;
uniform int u_lit;
uniform vec3 u_light;   // towards the light, world
uniform vec3 u_eye;     // camera centre, world
uniform vec4 u_terms;   // ambient, diffuse, specular, shininess
vec4 Shade(vec4 base, vec3 n, vec3 position_world) {
  if (u_lit == 0) return base;
  vec3 v = normalize(u_eye - position_world);
  n = normalize(n);
  if (dot(n, v) < 0.0) n = -n;  // two-sided: the side facing the camera
  vec3 l = normalize(u_light);
  float d = max(dot(n, l), 0.0);
  float s = d > 0.0 ? pow(max(dot(n, normalize(l + v)), 0.0), u_terms.w) : 0.0;
  return vec4(base.rgb * (u_terms.x + u_terms.y * d) + vec3(u_terms.z * s), base.a);
}
)";

const std::string kMeshFragment = std::string(R"(#version 330 core
in vec3 v_position_world;
in vec3 v_normal_world;
in vec2 v_uv;
uniform int u_textured;
uniform sampler2D u_texture;
out vec4 o_color;
)") + kShade + R"(
void main() {
  vec4 base = u_color;
  if (u_textured != 0) base *= texture(u_texture, v_uv);
  o_color = Shade(base, v_normal_world, v_position_world);
}
)";

// The cube is built in eye space around the centre so it always covers the
// sphere's image; `sample` interpolation makes MSAA shade (and discard) per sample.
const std::string kSphereVertex = R"(#version 400 core
layout(location = 0) in vec3 a_corner;             // [-1, 1]^3
layout(location = 5) in vec4 i_center_radius;      // world, metres
layout(location = 6) in vec4 i_color;
uniform mat4 u_view;
uniform mat4 u_projection;
sample out vec3 v_position_eye;
flat out vec4 v_sphere_eye;
flat out vec4 v_color;
void main() {
  vec3 c = (u_view * vec4(i_center_radius.xyz, 1.0)).xyz;
  vec3 p = c + a_corner * i_center_radius.w;
  v_position_eye = p;
  v_sphere_eye = vec4(c, i_center_radius.w);
  v_color = i_color;
  gl_Position = u_projection * vec4(p, 1.0);
}
)";

const std::string kSphereFragment = std::string(R"(#version 400 core
sample in vec3 v_position_eye;
flat in vec4 v_sphere_eye;
flat in vec4 v_color;
uniform mat4 u_view;
uniform mat4 u_projection;
out vec4 o_color;
)") + kShade + R"(
void main() {
  // Ray from the camera centre (eye origin) through this sample.
  vec3 d = normalize(v_position_eye);
  vec3 c = v_sphere_eye.xyz;
  float r = v_sphere_eye.w;
  float b = dot(d, c);
  vec3 off = c - b * d;            // closest approach, without the b*b - |c|^2 cancellation
  float h2 = r * r - dot(off, off);
  if (h2 < 0.0 || b <= 0.0) discard;
  vec3 hit = (b - sqrt(h2)) * d;
  vec4 clip = u_projection * vec4(hit, 1.0);
  gl_FragDepth = 0.5 * clip.z / clip.w + 0.5;
  // Shade in world space: eye -> world is the inverse rotation of u_view.
  mat3 world_from_eye = transpose(mat3(u_view));
  vec3 n_world = world_from_eye * ((hit - c) / r);
  vec3 hit_world = world_from_eye * (hit - u_view[3].xyz);
  o_color = Shade(u_color * v_color, n_world, hit_world);
}
)";

}  // namespace

Status Renderer::Create() {
  std::string vertex = kMeshVertex;
  vertex.replace(vertex.find("MAX_JOINTS"), 10, std::to_string(kMaxJoints));
  MOCAP_RETURN_IF_ERROR(ShaderProgram::Build("skinned mesh", vertex, kMeshFragment, &mesh_.program));
  MOCAP_RETURN_IF_ERROR(ShaderProgram::Build("spheres", kSphereVertex, kSphereFragment, &sphere_.program));
  for (MeshProgram* p : {&mesh_, &sphere_}) {
    p->skin = p->program.Location("u_skin");
    p->view = p->program.Location("u_view");
    p->projection = p->program.Location("u_projection");
    p->color = p->program.Location("u_color");
    p->lit = p->program.Location("u_lit");
    p->textured = p->program.Location("u_textured");
    p->texture = p->program.Location("u_texture");
    p->light = p->program.Location("u_light");
    p->eye = p->program.Location("u_eye");
    p->terms = p->program.Location("u_terms");
  }
  return Status::Ok();
}

void Renderer::SetCommon(const MeshProgram& p, const GlCamera& camera, const Shading& shading) const {
  p.program.Use();
  ShaderProgram::Set(p.view, camera.view);
  ShaderProgram::Set(p.projection, camera.projection);
  ShaderProgram::Set(p.color, shading.color);
  ShaderProgram::Set(p.lit, shading.lit ? 1 : 0);
  ShaderProgram::Set(p.light, shading.light_in_world);
  ShaderProgram::Set(p.eye, camera.eye_in_world);
  ShaderProgram::Set(p.terms, Eigen::Vector4f(shading.ambient, shading.diffuse, shading.specular, shading.shininess));
}

Status Renderer::DrawSkinned(const GlCamera& camera, const GpuSkinnedMesh& mesh,
                             const std::vector<Eigen::Matrix4f>& skin, const Shading& shading) {
  if (!mesh_.program) return Status::Error("renderer: DrawSkinned before Create");
  if (static_cast<int>(skin.size()) != mesh.num_joints)
    return Status::Error("renderer: " + std::to_string(skin.size()) + " skin matrices for a mesh of " +
                         std::to_string(mesh.num_joints) + " joints");
  if (mesh.num_joints > kMaxJoints)
    return Status::Error("renderer: the skeleton has " + std::to_string(mesh.num_joints) + " joints, at most " +
                         std::to_string(kMaxJoints) + " are supported");
  Shading s = shading;
  for (int i = 0; i < 4; ++i) s.color[i] *= mesh.base_color_factor[i];
  SetCommon(mesh_, camera, s);
  ShaderProgram::SetMatrices(mesh_.skin, skin.data(), static_cast<int>(skin.size()));
  const bool textured = shading.textured && static_cast<bool>(mesh.base_color) && mesh.mesh.has_texcoords();
  ShaderProgram::Set(mesh_.textured, textured ? 1 : 0);
  ShaderProgram::Set(mesh_.texture, 0);
  gl::ActiveTexture(GL_TEXTURE0);
  gl::BindTexture(GL_TEXTURE_2D, textured ? mesh.base_color.id() : 0);
  if (shading.cull_back_faces)
    gl::Enable(GL_CULL_FACE);
  else
    gl::Disable(GL_CULL_FACE);
  gl::CullFace(GL_BACK);
  gl::FrontFace(GL_CCW);
  mesh.mesh.Draw();
  gl::BindTexture(GL_TEXTURE_2D, 0);
  return gl::CheckError("drawing a skinned mesh");
}

void Renderer::DrawRigid(const GlCamera& camera, const GpuMesh& mesh, const Eigen::Matrix4f& world_from_mesh,
                         const Shading& shading) {
  SetCommon(mesh_, camera, shading);
  ShaderProgram::SetMatrices(mesh_.skin, &world_from_mesh, 1);
  ShaderProgram::Set(mesh_.textured, 0);
  if (shading.cull_back_faces)
    gl::Enable(GL_CULL_FACE);
  else
    gl::Disable(GL_CULL_FACE);
  gl::CullFace(GL_BACK);
  gl::FrontFace(GL_CCW);
  mesh.Draw();
}

void Renderer::DrawSpheres(const GlCamera& camera, const SphereBatch& spheres, const Shading& shading) {
  SetCommon(sphere_, camera, shading);
  // Front faces only: each covered sample is shaded once, from the near side of the cube.
  gl::Enable(GL_CULL_FACE);
  gl::CullFace(GL_BACK);
  gl::FrontFace(GL_CCW);
  spheres.Draw();
  gl::Disable(GL_CULL_FACE);
}

}  // namespace mocap
