#include "playback/gpu_mesh.h"

#include <cmath>
#include <cstring>

#include "playback/gl_api.h"

#define STB_IMAGE_STATIC
#define STB_IMAGE_IMPLEMENTATION
#define STBI_ONLY_PNG
#define STBI_ONLY_JPEG
#define STBI_NO_STDIO
#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#pragma GCC diagnostic ignored "-Wshadow"
#pragma GCC diagnostic ignored "-Wsign-compare"
#pragma GCC diagnostic ignored "-Wunused-but-set-variable"
#pragma GCC diagnostic ignored "-Wimplicit-fallthrough"
#endif
#include <stb/stb_image.h>
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif

namespace mocap {

namespace {

template <typename T>
size_t Bytes(const std::vector<T>& v) {
  return v.size() * sizeof(T);
}

}  // namespace

Status GpuMesh::UploadArrays(const std::vector<Eigen::Vector3f>& positions, const std::vector<Eigen::Vector3f>& normals,
                             const std::vector<Eigen::Vector2f>& texcoords,
                             const std::vector<std::array<uint16_t, 4>>& joints,
                             const std::vector<std::array<float, 4>>& weights, const std::vector<uint32_t>& indices) {
  static_assert(sizeof(Eigen::Vector3f) == 12 && sizeof(Eigen::Vector2f) == 8, "packed Eigen vectors");
  if (!gl::FunctionsLoaded()) return Status::Error("mesh upload: no OpenGL context");
  if (positions.empty() || indices.empty()) return Status::Error("mesh upload: no vertices or no triangles");
  if (indices.size() > static_cast<size_t>(INT32_MAX) || positions.size() > static_cast<size_t>(INT32_MAX))
    return Status::Error("mesh upload: too many vertices or indices");
  *this = GpuMesh();
  vao_ = GlHandle::Make(GlObjectKind::kVertexArray);
  vbo_ = GlHandle::Make(GlObjectKind::kBuffer);
  ebo_ = GlHandle::Make(GlObjectKind::kBuffer);
  gl::BindVertexArray(vao_.id());
  gl::BindBuffer(GL_ARRAY_BUFFER, vbo_.id());
  // One buffer, one section per attribute (not interleaved): absent sections are empty.
  const size_t offsets[6] = {0,
                             Bytes(positions),
                             Bytes(positions) + Bytes(normals),
                             Bytes(positions) + Bytes(normals) + Bytes(texcoords),
                             Bytes(positions) + Bytes(normals) + Bytes(texcoords) + Bytes(joints),
                             Bytes(positions) + Bytes(normals) + Bytes(texcoords) + Bytes(joints) + Bytes(weights)};
  gl::BufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(offsets[5]), nullptr, GL_STATIC_DRAW);
  auto section = [&](int i, const void* data, size_t bytes) {
    if (bytes > 0)
      gl::BufferSubData(GL_ARRAY_BUFFER, static_cast<GLintptr>(offsets[i]), static_cast<GLsizeiptr>(bytes), data);
  };
  section(0, positions.data(), Bytes(positions));
  section(1, normals.data(), Bytes(normals));
  section(2, texcoords.data(), Bytes(texcoords));
  section(3, joints.data(), Bytes(joints));
  section(4, weights.data(), Bytes(weights));
  auto at = [&](int i) { return reinterpret_cast<const void*>(offsets[i]); };
  gl::EnableVertexAttribArray(0);
  gl::VertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 0, at(0));
  has_normals_ = !normals.empty();
  has_texcoords_ = !texcoords.empty();
  skinned_ = !joints.empty();
  if (has_normals_) {
    gl::EnableVertexAttribArray(1);
    gl::VertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 0, at(1));
  }
  if (has_texcoords_) {
    gl::EnableVertexAttribArray(2);
    gl::VertexAttribPointer(2, 2, GL_FLOAT, GL_FALSE, 0, at(2));
  }
  if (skinned_) {
    gl::EnableVertexAttribArray(3);
    gl::VertexAttribIPointer(3, 4, GL_UNSIGNED_SHORT, 0, at(3));
    gl::EnableVertexAttribArray(4);
    gl::VertexAttribPointer(4, 4, GL_FLOAT, GL_FALSE, 0, at(4));
  }
  gl::BindBuffer(GL_ELEMENT_ARRAY_BUFFER, ebo_.id());  // recorded in the vertex array
  gl::BufferData(GL_ELEMENT_ARRAY_BUFFER, static_cast<GLsizeiptr>(Bytes(indices)), indices.data(), GL_STATIC_DRAW);
  gl::BindVertexArray(0);
  gl::BindBuffer(GL_ARRAY_BUFFER, 0);
  num_indices_ = static_cast<int>(indices.size());
  num_vertices_ = static_cast<int>(positions.size());
  return gl::CheckError("uploading a mesh");
}

Status GpuMesh::Upload(const SkinnedMesh& mesh, int num_skeleton_joints) {
  MOCAP_RETURN_IF_ERROR(mesh.Validate(num_skeleton_joints));
  std::vector<std::array<uint16_t, 4>> joints = mesh.joints;
  for (size_t v = 0; v < joints.size(); ++v)
    for (int k = 0; k < 4; ++k)
      if (!(mesh.weights[v][k] > 0)) joints[v][k] = 0;
  return UploadArrays(mesh.positions, mesh.normals, mesh.texcoords, joints, mesh.weights, mesh.indices);
}

Status GpuMesh::Upload(const std::vector<Eigen::Vector3f>& positions, const std::vector<Eigen::Vector3f>& normals,
                       const std::vector<uint32_t>& indices, const std::vector<Eigen::Vector2f>& texcoords) {
  if (!normals.empty() && normals.size() != positions.size())
    return Status::Error("mesh upload: " + std::to_string(normals.size()) + " normals for " +
                         std::to_string(positions.size()) + " positions");
  if (!texcoords.empty() && texcoords.size() != positions.size())
    return Status::Error("mesh upload: " + std::to_string(texcoords.size()) + " texcoords for " +
                         std::to_string(positions.size()) + " positions");
  for (uint32_t i : indices)
    if (i >= positions.size()) return Status::Error("mesh upload: index " + std::to_string(i) + " out of range");
  if (indices.size() % 3 != 0) return Status::Error("mesh upload: index count is not a multiple of 3");
  return UploadArrays(positions, normals, texcoords, {}, {}, indices);
}

void GpuMesh::Bind() const {
  gl::BindVertexArray(vao_.id());
  if (!has_normals_) gl::VertexAttrib4f(1, 0, 0, 1, 0);
  if (!has_texcoords_) gl::VertexAttrib4f(2, 0, 0, 0, 1);
  if (!skinned_) {
    gl::VertexAttribI4ui(3, 0, 0, 0, 0);
    gl::VertexAttrib4f(4, 1, 0, 0, 0);
  }
}

void GpuMesh::Draw() const {
  Bind();
  gl::DrawElements(GL_TRIANGLES, num_indices_, GL_UNSIGNED_INT, nullptr);
  gl::BindVertexArray(0);
}

void GpuMesh::DrawRange(int first_index, int count) const {
  if (first_index < 0 || count <= 0 || first_index + count > num_indices_) return;
  Bind();
  gl::DrawElements(GL_TRIANGLES, count, GL_UNSIGNED_INT,
                   reinterpret_cast<const void*>(static_cast<uintptr_t>(first_index) * sizeof(uint32_t)));
  gl::BindVertexArray(0);
}

void GpuMesh::DrawInstanced(int instances) const {
  Bind();
  gl::DrawElementsInstanced(GL_TRIANGLES, num_indices_, GL_UNSIGNED_INT, nullptr, instances);
  gl::BindVertexArray(0);
}

Status GpuTexture::UploadRgba(const unsigned char* rgba, int width, int height, const std::string& name) {
  if (!gl::FunctionsLoaded()) return Status::Error("texture '" + name + "': no OpenGL context");
  GLint max_size = 0;
  gl::GetIntegerv(GL_MAX_TEXTURE_SIZE, &max_size);
  if (width < 1 || height < 1 || width > max_size || height > max_size)
    return Status::Error("texture '" + name + "': size " + std::to_string(width) + "x" + std::to_string(height) +
                         " is out of range 1.." + std::to_string(max_size));
  texture_ = GlHandle::Make(GlObjectKind::kTexture);
  gl::BindTexture(GL_TEXTURE_2D, texture_.id());
  gl::PixelStorei(GL_UNPACK_ALIGNMENT, 1);
  // Rows top first: glTF uv (0, 0) is the image's top-left, which GL samples at t = 0 = the first row.
  gl::TexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, width, height, 0, GL_RGBA, GL_UNSIGNED_BYTE, rgba);
  gl::GenerateMipmap(GL_TEXTURE_2D);
  gl::TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_LINEAR);
  gl::TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  gl::TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_REPEAT);
  gl::TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_REPEAT);
  gl::BindTexture(GL_TEXTURE_2D, 0);
  width_ = width;
  height_ = height;
  return gl::CheckError(("uploading texture '" + name + "'").c_str());
}

Status GpuTexture::UploadEncoded(const std::vector<unsigned char>& bytes, const std::string& name) {
  if (bytes.empty() || bytes.size() > static_cast<size_t>(INT32_MAX))
    return Status::Error("texture '" + name + "': no image bytes");
  int w = 0, h = 0, channels = 0;
  stbi_uc* pixels = stbi_load_from_memory(bytes.data(), static_cast<int>(bytes.size()), &w, &h, &channels, 4);
  if (pixels == nullptr)
    return Status::Error("texture '" + name + "': cannot decode the image (" + stbi_failure_reason() + ")");
  Status s = UploadRgba(pixels, w, h, name);
  stbi_image_free(pixels);
  return s;
}

Status GpuSkinnedMesh::Upload(const SkinnedMesh& source, int num_skeleton_joints) {
  MOCAP_RETURN_IF_ERROR(mesh.Upload(source, num_skeleton_joints));
  num_joints = num_skeleton_joints;
  base_color_factor = source.base_color_factor;
  base_color = GpuTexture();
  if (!source.base_color_image.empty() && !source.texcoords.empty())
    MOCAP_RETURN_IF_ERROR(base_color.UploadEncoded(source.base_color_image, "mesh '" + source.name + "' base colour"));
  return Status::Ok();
}

Status SphereBatch::Create() {
  if (!gl::FunctionsLoaded()) return Status::Error("sphere batch: no OpenGL context");
  *this = SphereBatch();
  // A cube circumscribing the unit sphere, triangles wound counter-clockwise seen from outside.
  std::vector<float> corners;
  for (int i = 0; i < 8; ++i) {
    corners.push_back(i & 1 ? 1.f : -1.f);
    corners.push_back(i & 2 ? 1.f : -1.f);
    corners.push_back(i & 4 ? 1.f : -1.f);
  }
  const uint32_t quads[6][4] = {{1, 3, 7, 5}, {0, 4, 6, 2}, {2, 6, 7, 3}, {0, 1, 5, 4}, {4, 5, 7, 6}, {0, 2, 3, 1}};
  std::vector<uint32_t> indices;
  for (const auto& q : quads) {
    const uint32_t tri[2][3] = {{q[0], q[1], q[2]}, {q[0], q[2], q[3]}};
    for (const auto& t : tri) {
      const Eigen::Vector3f a(&corners[3 * t[0]]), b(&corners[3 * t[1]]), c(&corners[3 * t[2]]);
      const bool outward = (b - a).cross(c - a).dot(a + b + c) > 0;
      indices.insert(indices.end(), {t[0], outward ? t[1] : t[2], outward ? t[2] : t[1]});
    }
  }
  vao_ = GlHandle::Make(GlObjectKind::kVertexArray);
  cube_vbo_ = GlHandle::Make(GlObjectKind::kBuffer);
  cube_ebo_ = GlHandle::Make(GlObjectKind::kBuffer);
  instance_vbo_ = GlHandle::Make(GlObjectKind::kBuffer);
  gl::BindVertexArray(vao_.id());
  gl::BindBuffer(GL_ARRAY_BUFFER, cube_vbo_.id());
  gl::BufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(Bytes(corners)), corners.data(), GL_STATIC_DRAW);
  gl::EnableVertexAttribArray(0);
  gl::VertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 0, nullptr);
  gl::BindBuffer(GL_ELEMENT_ARRAY_BUFFER, cube_ebo_.id());
  gl::BufferData(GL_ELEMENT_ARRAY_BUFFER, static_cast<GLsizeiptr>(Bytes(indices)), indices.data(), GL_STATIC_DRAW);
  gl::BindBuffer(GL_ARRAY_BUFFER, instance_vbo_.id());
  static_assert(sizeof(SphereInstance) == 32, "SphereInstance must be 8 packed floats");
  gl::EnableVertexAttribArray(5);
  gl::VertexAttribPointer(5, 4, GL_FLOAT, GL_FALSE, sizeof(SphereInstance), nullptr);
  gl::VertexAttribDivisor(5, 1);
  gl::EnableVertexAttribArray(6);
  gl::VertexAttribPointer(6, 4, GL_FLOAT, GL_FALSE, sizeof(SphereInstance), reinterpret_cast<const void*>(16));
  gl::VertexAttribDivisor(6, 1);
  gl::BindVertexArray(0);
  gl::BindBuffer(GL_ARRAY_BUFFER, 0);
  return gl::CheckError("creating a sphere batch");
}

Status SphereBatch::Update(const SphereInstance* spheres, int count) {
  if (!vao_) return Status::Error("sphere batch: Update before Create");
  if (count < 0 || (count > 0 && spheres == nullptr)) return Status::Error("sphere batch: bad sphere array");
  for (int i = 0; i < count; ++i) {
    const SphereInstance& s = spheres[i];
    if (!std::isfinite(s.center_in_world[0]) || !std::isfinite(s.center_in_world[1]) ||
        !std::isfinite(s.center_in_world[2]) || !(s.radius > 0) || !std::isfinite(s.radius))
      return Status::Error("sphere batch: sphere " + std::to_string(i) + " has a non-finite centre or a bad radius");
  }
  gl::BindBuffer(GL_ARRAY_BUFFER, instance_vbo_.id());
  const GLsizeiptr bytes = static_cast<GLsizeiptr>(count) * static_cast<GLsizeiptr>(sizeof(SphereInstance));
  if (count > capacity_) {
    gl::BufferData(GL_ARRAY_BUFFER, bytes, spheres, GL_DYNAMIC_DRAW);
    capacity_ = count;
  } else if (count > 0) {
    gl::BufferSubData(GL_ARRAY_BUFFER, 0, bytes, spheres);
  }
  gl::BindBuffer(GL_ARRAY_BUFFER, 0);
  count_ = count;
  return gl::CheckError("updating a sphere batch");
}

void SphereBatch::Draw() const {
  if (count_ == 0) return;
  gl::BindVertexArray(vao_.id());
  gl::DrawElementsInstanced(GL_TRIANGLES, 36, GL_UNSIGNED_INT, nullptr, count_);
  gl::BindVertexArray(0);
}

}  // namespace mocap
