// GPU linear blend skinning against an independent CPU reference: the rendered
// silhouette (flat colour, no antialiasing, so a pixel is covered exactly when
// its centre is inside a projected triangle) is compared with a CPU
// rasterisation of the CPU-skinned triangles projected by Camera::Project.
// Every pixel where they disagree must have its centre within 0.02 px of a
// projected triangle edge (float rounding on the GPU side), and such pixels stay rare.
#include "playback/skinning.h"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <set>

#include "data/gltf.h"
#include "data/kinematics.h"
#include "data/model_files.h"
#include "data/procedural_body.h"
#include "playback/camera_view.h"
#include "playback/gl_context.h"
#include "playback/render_target.h"
#include "playback/renderer.h"
#include "tests/support/gl_test_context.h"
#include "tests/support/test_paths.h"

namespace mocap {
namespace {

GlContext* Context() { return testing::TestGlContext(); }

// The test's own LBS, written from the glTF definition (not playback's).
std::vector<Eigen::Vector3d> CpuSkin(const SkinnedMesh& mesh, const std::vector<Rigid3d>& world_from_joint) {
  std::vector<Eigen::Vector3d> out;
  for (int v = 0; v < mesh.num_vertices(); ++v) {
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    const Eigen::Vector4d bind = mesh.positions[v].cast<double>().homogeneous();
    for (int k = 0; k < 4; ++k) {
      const double w = mesh.weights[v][k];
      if (w == 0) continue;
      const int j = mesh.joints[v][k];
      const Eigen::Vector4d in_joint = mesh.inverse_bind[j] * bind;
      p += w * (world_from_joint[j] * in_joint.head<3>());
    }
    out.push_back(p);
  }
  return out;
}

double SegmentDistance(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double t = ab.squaredNorm() > 0 ? std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0) : 0.0;
  return (a + t * ab - p).norm();
}

struct SilhouetteComparison {
  int covered_cpu = 0, covered_gpu = 0, mismatches = 0, mismatches_off_edge = 0;
  double worst_off_edge = 0;  // px, distance to the nearest edge of a mismatch pixel
};

// `mask` is width*height grey (covered > 127).
SilhouetteComparison CompareSilhouette(const Camera& cam, const SkinnedMesh& mesh,
                                       const std::vector<Eigen::Vector3d>& skinned,
                                       const std::vector<unsigned char>& mask) {
  std::vector<Eigen::Vector2d> px(skinned.size());
  for (size_t v = 0; v < skinned.size(); ++v) EXPECT_TRUE(cam.Project(skinned[v], &px[v]));
  std::vector<unsigned char> cpu(mask.size(), 0);
  for (size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
    const Eigen::Vector2d &a = px[mesh.indices[t]], &b = px[mesh.indices[t + 1]], &c = px[mesh.indices[t + 2]];
    const double area = (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
    if (area == 0) continue;
    const int u0 = std::max(0, static_cast<int>(std::floor(std::min({a.x(), b.x(), c.x()}))));
    const int u1 = std::min(cam.width - 1, static_cast<int>(std::ceil(std::max({a.x(), b.x(), c.x()}))));
    const int v0 = std::max(0, static_cast<int>(std::floor(std::min({a.y(), b.y(), c.y()}))));
    const int v1 = std::min(cam.height - 1, static_cast<int>(std::ceil(std::max({a.y(), b.y(), c.y()}))));
    auto edge = [](const Eigen::Vector2d& p, const Eigen::Vector2d& q, double x, double y) {
      return (q.x() - p.x()) * (y - p.y()) - (q.y() - p.y()) * (x - p.x());
    };
    for (int v = v0; v <= v1; ++v)
      for (int u = u0; u <= u1; ++u) {
        const double e0 = edge(a, b, u, v), e1 = edge(b, c, u, v), e2 = edge(c, a, u, v);
        if ((e0 >= 0 && e1 >= 0 && e2 >= 0) || (e0 <= 0 && e1 <= 0 && e2 <= 0))
          cpu[static_cast<size_t>(v) * cam.width + u] = 1;
      }
  }
  SilhouetteComparison r;
  for (int v = 0; v < cam.height; ++v)
    for (int u = 0; u < cam.width; ++u) {
      const size_t i = static_cast<size_t>(v) * cam.width + u;
      const bool g = mask[i] > 127;
      r.covered_cpu += cpu[i];
      r.covered_gpu += g;
      if (g == (cpu[i] != 0)) continue;
      ++r.mismatches;
      double nearest = INFINITY;
      const Eigen::Vector2d p(u, v);
      for (size_t t = 0; t + 2 < mesh.indices.size(); t += 3)
        for (int e = 0; e < 3; ++e)
          nearest = std::min(nearest, SegmentDistance(p, px[mesh.indices[t + e]], px[mesh.indices[t + (e + 1) % 3]]));
      if (nearest > 0.02) {
        ++r.mismatches_off_edge;
        r.worst_off_edge = std::max(r.worst_off_edge, nearest);
      }
    }
  return r;
}

// Renders `meshes` (each with its own skin) posed by world_from_joint, flat white on black, no antialiasing.
std::vector<unsigned char> RenderMasks(const Camera& cam, const std::vector<SkinnedMesh>& meshes,
                                       const std::vector<Rigid3d>& world_from_joint, bool cull = false);

// Renders `mesh` posed by world_from_joint, flat white on black, no antialiasing.
std::vector<unsigned char> RenderMask(const Camera& cam, const SkinnedMesh& mesh,
                                      const std::vector<Rigid3d>& world_from_joint, bool cull = false) {
  return RenderMasks(cam, {mesh}, world_from_joint, cull);
}

std::vector<unsigned char> RenderMasks(const Camera& cam, const std::vector<SkinnedMesh>& meshes,
                                       const std::vector<Rigid3d>& world_from_joint, bool cull) {
  GlCamera gl_cam;
  EXPECT_TRUE(MakeGlCamera(cam, 0.05, 50, &gl_cam).ok());
  RenderTargetOptions o;
  o.width = cam.width;
  o.height = cam.height;
  RenderTarget target;
  Renderer renderer;
  EXPECT_TRUE(target.Create(o).ok());
  EXPECT_TRUE(renderer.Create().ok());
  std::vector<unsigned char> mask(static_cast<size_t>(cam.width) * cam.height);
  target.Begin(Eigen::Vector4f(0, 0, 0, 1));
  for (const SkinnedMesh& mesh : meshes) {
    GpuSkinnedMesh gpu;
    const Status up = gpu.Upload(mesh, static_cast<int>(mesh.inverse_bind.size()));
    EXPECT_TRUE(up.ok()) << up.message();
    std::vector<Eigen::Matrix4f> skin;
    ComputeSkinMatrices(world_from_joint, mesh, &skin);
    Shading flat;
    flat.lit = false;
    flat.textured = false;
    flat.cull_back_faces = cull;
    // The mesh's base colour factor multiplies the flat colour: undo it for a white mask.
    for (int i = 0; i < 3; ++i) flat.color[i] = 1.0f / std::max(1e-3f, mesh.base_color_factor[i]);
    flat.color[3] = 1.0f;
    const Status drawn = renderer.DrawSkinned(gl_cam, gpu, skin, flat);
    EXPECT_TRUE(drawn.ok()) << drawn.message();
  }
  EXPECT_TRUE(target.ReadGrey(mask.data(), mask.size()).ok());
  return mask;
}

// A square-ish tube along +x from 0 to 2L: octagonal rings every 5 cm, rigid to
// joint 0 below x = L - 5 cm, rigid to joint 1 above L + 5 cm, blended linearly
// between (50/50 at the elbow); closed with end caps.
constexpr double kL = 0.3;
SkinnedMesh TwoBoneTube(Skeleton* skeleton) {
  skeleton->joints.resize(2);
  skeleton->joints[0].name = "upper";
  skeleton->joints[0].type = JointType::kFree;
  skeleton->joints[1].name = "lower";
  skeleton->joints[1].parent = 0;
  skeleton->joints[1].rest_translation = Eigen::Vector3d(kL, 0, 0);
  SkinnedMesh mesh;
  mesh.name = "tube";
  const int sides = 8, stations = 13;
  const double radius = 0.04;
  for (int s = 0; s < stations; ++s) {
    const double x = 2 * kL * s / (stations - 1);
    const float w1 = static_cast<float>(std::clamp((x - (kL - 0.05)) / 0.1, 0.0, 1.0));
    for (int k = 0; k < sides; ++k) {
      const double a = 2 * M_PI * k / sides;
      mesh.positions.emplace_back(x, radius * std::cos(a), radius * std::sin(a));
      mesh.joints.push_back({0, 1, 0, 0});
      mesh.weights.push_back({1 - w1, w1, 0, 0});
    }
  }
  for (int s = 0; s + 1 < stations; ++s)
    for (int k = 0; k < sides; ++k) {
      const uint32_t a = s * sides + k, b = s * sides + (k + 1) % sides, c = a + sides, d = b + sides;
      mesh.indices.insert(mesh.indices.end(), {a, b, d, a, d, c});
    }
  for (int end = 0; end < 2; ++end) {
    const uint32_t centre = static_cast<uint32_t>(mesh.positions.size());
    mesh.positions.emplace_back(end ? 2 * kL : 0, 0, 0);
    mesh.joints.push_back({static_cast<uint16_t>(end), 0, 0, 0});
    mesh.weights.push_back({1, 0, 0, 0});
    const uint32_t ring = end ? (stations - 1) * sides : 0;
    // Counter-clockwise seen from outside: the ring turns right-handed about +x, which faces out at x = 2L only.
    for (int k = 0; k < sides; ++k) {
      const uint32_t p = ring + k, q = ring + (k + 1) % sides;
      mesh.indices.insert(mesh.indices.end(), {centre, end ? p : q, end ? q : p});
    }
  }
  mesh.inverse_bind = {Eigen::Matrix4d::Identity(), Eigen::Matrix4d::Identity()};
  mesh.inverse_bind[1](0, 3) = -kL;
  return mesh;
}

Camera FrontCamera(int width, int height, double f, const Eigen::Vector3d& eye, const Eigen::Vector3d& target) {
  Camera c;
  c.name = "front";
  c.width = width;
  c.height = height;
  c.K << f, 0, (width - 1) / 2.0, 0, f, (height - 1) / 2.0, 0, 0, 1;
  c.cam_from_world = CamFromWorldLookAt(eye, target);
  return c;
}

TEST(Skinning, RefusesMismatchedInputs) {
  ASSERT_NE(Context(), nullptr);
  Skeleton skeleton;
  SkinnedMesh mesh = TwoBoneTube(&skeleton);
  GpuSkinnedMesh gpu;
  EXPECT_FALSE(gpu.Upload(mesh, 3).ok());  // 2 inverse binds for 3 joints
  SkinnedMesh bad = mesh;
  bad.weights[0] = {0.5f, 0.1f, 0, 0};
  EXPECT_FALSE(gpu.Upload(bad, 2).ok());
  ASSERT_TRUE(gpu.Upload(mesh, 2).ok());
  Renderer renderer;
  std::vector<Eigen::Matrix4f> skin(3, Eigen::Matrix4f::Identity());
  GlCamera cam;
  EXPECT_FALSE(renderer.DrawSkinned(cam, gpu, skin).ok());  // before Create
  ASSERT_TRUE(renderer.Create().ok());
  const Status s = renderer.DrawSkinned(cam, gpu, skin);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("3 skin matrices for a mesh of 2 joints"), std::string::npos) << s.message();
}

TEST(Skinning, TwoBonesBentNinetyDegreesMatchCpuSkinning) {
  ASSERT_NE(Context(), nullptr);
  Skeleton skeleton;
  const SkinnedMesh mesh = TwoBoneTube(&skeleton);
  ASSERT_TRUE(mesh.Validate(2).ok());
  // Upper bone turned 20 degrees about y (out of the image plane a little), elbow bent 90 degrees about z.
  const Eigen::Quaterniond r0(Eigen::AngleAxisd(0.35, Eigen::Vector3d::UnitY()));
  const Eigen::Quaterniond r1(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()));
  const Eigen::Quaterniond rotations[2] = {r0, r1};
  const Eigen::Vector3d translations[2] = {Eigen::Vector3d(-0.2, 0, 0), Eigen::Vector3d(kL, 0, 0)};
  std::vector<Rigid3d> world_from_joint(2);
  ForwardKinematics<double>(skeleton, rotations, translations, world_from_joint.data());
  const std::vector<Eigen::Vector3d> skinned = CpuSkin(mesh, world_from_joint);

  // Hand-worked geometry: the far cap centre (rigid to the lower bone, 2L along x at bind)
  // sits at elbow + L * (r0 * y), the elbow at (-0.2, 0, 0) + L * (r0 * x).
  const Eigen::Vector3d elbow = Eigen::Vector3d(-0.2, 0, 0) + kL * (r0 * Eigen::Vector3d::UnitX());
  const Eigen::Vector3d tip = elbow + kL * (r0 * Eigen::Vector3d::UnitY());
  EXPECT_LT((skinned[mesh.num_vertices() - 1] - tip).norm(), 1e-6)  // float bind positions
      << skinned[mesh.num_vertices() - 1].transpose() << " vs " << tip.transpose();
  // And playback's own CPU skinning agrees with the test's.
  std::vector<Eigen::Vector3d> library;
  SkinPositions(world_from_joint, mesh, &library);
  for (int v = 0; v < mesh.num_vertices(); ++v) ASSERT_LT((library[v] - skinned[v]).norm(), 1e-12);

  const Camera cam = FrontCamera(320, 240, 500, Eigen::Vector3d(0, 0.15, 2), Eigen::Vector3d(0, 0.15, 0));
  for (bool cull : {false, true}) {
    const std::vector<unsigned char> mask = RenderMask(cam, mesh, world_from_joint, cull);
    const SilhouetteComparison r = CompareSilhouette(cam, mesh, skinned, mask);
    std::printf(
        "[ info     ] two bones (cull %d): %d px covered (CPU %d), %d disagree, %d off an edge (worst %.3f px)\n", cull,
        r.covered_gpu, r.covered_cpu, r.mismatches, r.mismatches_off_edge, r.worst_off_edge);
    EXPECT_GT(r.covered_cpu, 2000);
    EXPECT_EQ(r.mismatches_off_edge, 0) << "worst " << r.worst_off_edge << " px";
    EXPECT_LT(r.mismatches, r.covered_cpu / 200);
    // Known pixels: the bent tip is drawn; where an unbent forearm would reach is empty.
    Eigen::Vector2d px;
    ASSERT_TRUE(cam.Project(elbow + 0.8 * kL * (r0 * Eigen::Vector3d::UnitY()), &px));
    EXPECT_GT(mask[std::lround(px.y()) * cam.width + std::lround(px.x())], 127);
    ASSERT_TRUE(cam.Project(elbow + 0.8 * kL * (r0 * Eigen::Vector3d::UnitX()), &px));
    EXPECT_EQ(mask[std::lround(px.y()) * cam.width + std::lround(px.x())], 0);
  }
}

TEST(ProceduralBody, RefusesBadOptionsAndBonelessSkeletons) {
  ProceduralBodyOptions o;
  std::string error;
  EXPECT_TRUE(o.IsValid(&error));
  o.segments = 2;
  EXPECT_FALSE(o.IsValid(&error));
  o = {};
  o.blend = 0.6;
  EXPECT_FALSE(o.IsValid(&error));
  o = {};
  o.min_radius = 0.1;
  o.max_radius = 0.05;
  EXPECT_FALSE(o.IsValid(&error));
  SkinnedMesh mesh;
  Skeleton one;
  one.joints.resize(1);
  one.joints[0].name = "root";
  one.joints[0].type = JointType::kFree;
  const Status s = BuildProceduralBody(one, {}, &mesh);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("no bone"), std::string::npos) << s.message();
  Skeleton broken = one;
  broken.joints.push_back(one.joints[0]);  // duplicate name, second root
  EXPECT_FALSE(BuildProceduralBody(broken, {}, &mesh).ok());
}

// On the built-in humanoid: every vertex lies on its bone's capsule surface,
// triangles face outwards, and the posed body renders where CPU skinning says.
TEST(ProceduralBody, CapsulesFollowTheBonesAndRenderWhereCpuSkinningSays) {
  ASSERT_NE(Context(), nullptr);
  Skeleton skeleton;
  ASSERT_TRUE(LoadBuiltinSkeleton(&skeleton).ok());
  ProceduralBodyOptions o;
  SkinnedMesh mesh;
  ASSERT_TRUE(BuildProceduralBody(skeleton, o, &mesh).ok());
  ASSERT_TRUE(mesh.Validate(skeleton.num_joints()).ok());
  EXPECT_EQ(mesh.normals.size(), mesh.positions.size());
  std::vector<Rigid3d> rest;
  RestPose(skeleton, &rest);
  // Each vertex's first influence is the bone's parent joint; its distance to the
  // nearest segment from that joint to one of its children is one capsule radius.
  for (int v = 0; v < mesh.num_vertices(); ++v) {
    const int j = mesh.joints[v][0];
    const Eigen::Vector3d p = mesh.positions[v].cast<double>();
    double best = INFINITY;
    for (int c : skeleton.Children(j)) {
      const Eigen::Vector3d a = rest[j].translation, b = rest[c].translation;
      const double len = (b - a).norm();
      if (len < o.min_bone_length) continue;
      const double t = std::clamp((p - a).dot(b - a) / (len * len), 0.0, 1.0);
      const double r = std::clamp(o.radius_fraction * len, o.min_radius, o.max_radius);
      best = std::min(best, std::abs((a + t * (b - a) - p).norm() - r));
    }
    ASSERT_LT(best, 1e-5) << "vertex " << v;
  }
  int outward = 0, total = 0;
  for (size_t t = 0; t < mesh.indices.size(); t += 3) {
    const Eigen::Vector3f a = mesh.positions[mesh.indices[t]], b = mesh.positions[mesh.indices[t + 1]],
                          c = mesh.positions[mesh.indices[t + 2]];
    const Eigen::Vector3f n = (b - a).cross(c - a);
    if (n.norm() < 1e-9f) continue;
    ++total;
    outward += n.dot(mesh.normals[mesh.indices[t]] + mesh.normals[mesh.indices[t + 1]] +
                     mesh.normals[mesh.indices[t + 2]]) > 0;
  }
  EXPECT_EQ(outward, total);

  // A pose: every non-root joint turned 0.3 rad about a joint-dependent axis.
  std::vector<Eigen::Quaterniond> rotations(skeleton.num_joints());
  std::vector<Eigen::Vector3d> translations(skeleton.num_joints());
  for (int j = 0; j < skeleton.num_joints(); ++j) {
    const Eigen::Vector3d axis = Eigen::Vector3d(std::sin(j), std::cos(2 * j), 0.5).normalized();
    rotations[j] = skeleton.joints[j].rest_rotation * Eigen::Quaterniond(Eigen::AngleAxisd(j ? 0.3 : 0.0, axis));
    translations[j] = skeleton.joints[j].rest_translation;
  }
  std::vector<Rigid3d> posed(skeleton.num_joints());
  ForwardKinematics<double>(skeleton, rotations.data(), translations.data(), posed.data());
  const std::vector<Eigen::Vector3d> skinned = CpuSkin(mesh, posed);
  Eigen::Vector3d lo = skinned[0], hi = skinned[0];
  for (const auto& p : skinned) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const Eigen::Vector3d centre = (lo + hi) / 2;
  const Camera cam = FrontCamera(240, 320, 380, centre + Eigen::Vector3d(0.8, 0.3, 3.2), centre);
  const std::vector<unsigned char> mask = RenderMask(cam, mesh, posed);
  const SilhouetteComparison r = CompareSilhouette(cam, mesh, skinned, mask);
  std::printf(
      "[ info     ] procedural body (%d vertices, %zu triangles): %d px covered (CPU %d), %d disagree, "
      "%d off an edge (worst %.3f px)\n",
      mesh.num_vertices(), mesh.indices.size() / 3, r.covered_gpu, r.covered_cpu, r.mismatches, r.mismatches_off_edge,
      r.worst_off_edge);
  EXPECT_GT(r.covered_cpu, 3000);
  EXPECT_EQ(r.mismatches_off_edge, 0);
  EXPECT_LT(r.mismatches, r.covered_cpu / 200);
}

// A glTF character posed at a third of its clip: the GPU-skinned silhouette
// matches the CPU-skinned triangles projected by Camera::Project. Returns the camera used.
// Every mesh of the character is drawn with its own skin; the CPU side
// rasterises all their triangles together.
Camera ExpectGltfSilhouetteMatches(const Animation& animation, const char* name) {
  std::vector<Rigid3d> world_from_joint;
  ForwardKinematics(animation.skeleton, animation.motion, animation.motion.num_frames / 3, &world_from_joint);
  SkinnedMesh mesh;  // all meshes' triangles, for the CPU side (positions only: skinned below)
  std::vector<Eigen::Vector3d> skinned;
  for (const SkinnedMesh& m : animation.meshes) {
    const uint32_t first = static_cast<uint32_t>(skinned.size());
    for (const Eigen::Vector3d& p : CpuSkin(m, world_from_joint)) skinned.push_back(p);
    for (uint32_t i : m.indices) mesh.indices.push_back(first + i);
    mesh.positions.insert(mesh.positions.end(), m.positions.begin(), m.positions.end());
  }
  Eigen::Vector3d lo = skinned[0], hi = skinned[0];
  for (const auto& p : skinned) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const Eigen::Vector3d centre = (lo + hi) / 2;
  const double size = (hi - lo).norm();
  const Camera cam = FrontCamera(256, 320, 360, centre + size * Eigen::Vector3d(0.6, 0.3, 1.8), centre);
  const std::vector<unsigned char> mask = RenderMasks(cam, animation.meshes, world_from_joint);
  const SilhouetteComparison r = CompareSilhouette(cam, mesh, skinned, mask);
  std::printf(
      "[ info     ] %s (%zu meshes, %zu vertices): %d px covered (CPU %d), %d disagree, %d off an edge "
      "(worst %.3f px)\n",
      name, animation.meshes.size(), skinned.size(), r.covered_gpu, r.covered_cpu, r.mismatches, r.mismatches_off_edge,
      r.worst_off_edge);
  EXPECT_GT(r.covered_cpu, 3000) << name;
  EXPECT_EQ(r.mismatches_off_edge, 0) << name;
  EXPECT_LT(r.mismatches, r.covered_cpu / 200) << name;
  return cam;
}

// CesiumMan (glTF sample model, CC-BY 4.0): textured, 19 joints, skinned with up to 4 influences.
TEST(Skinning, CesiumManSilhouetteMatchesCpuSkinning) {
  ASSERT_NE(Context(), nullptr);
  MOCAP_REAL_FILE(path, "gltf/CesiumMan.glb");
  Animation animation;
  const Status read = ReadGltf(path, &animation);
  if (!read.ok() && read.message().find("not implemented") != std::string::npos)
    GTEST_SKIP() << "ReadGltf not available yet: " << read.message();
  ASSERT_TRUE(read.ok()) << read.message();
  ASSERT_FALSE(animation.meshes.empty());
  ASSERT_GT(animation.motion.num_frames, 1);
  const SkinnedMesh& mesh = animation.meshes[0];
  const Camera cam = ExpectGltfSilhouetteMatches(animation, "CesiumMan");
  std::vector<Rigid3d> world_from_joint;
  ForwardKinematics(animation.skeleton, animation.motion, animation.motion.num_frames / 3, &world_from_joint);

  // The base-colour texture is decoded and sampled: flat-shaded with it, the
  // covered pixels take many colours; without it, one.
  GpuSkinnedMesh gpu;
  ASSERT_TRUE(gpu.Upload(mesh, animation.skeleton.num_joints()).ok());
  ASSERT_TRUE(static_cast<bool>(gpu.base_color)) << "CesiumMan has an embedded base-colour image";
  EXPECT_GT(gpu.base_color.width(), 16);
  GlCamera gl_cam;
  ASSERT_TRUE(MakeGlCamera(cam, 0.05, 50, &gl_cam).ok());
  RenderTargetOptions o;
  o.width = cam.width;
  o.height = cam.height;
  RenderTarget target;
  Renderer renderer;
  ASSERT_TRUE(target.Create(o).ok());
  ASSERT_TRUE(renderer.Create().ok());
  std::vector<Eigen::Matrix4f> skin;
  ComputeSkinMatrices(world_from_joint, mesh, &skin);
  std::vector<unsigned char> rgba(static_cast<size_t>(cam.width) * cam.height * 4);
  for (bool textured : {true, false}) {
    Shading flat;
    flat.lit = false;
    flat.textured = textured;
    target.Begin(Eigen::Vector4f(0, 0, 0, 0));
    ASSERT_TRUE(renderer.DrawSkinned(gl_cam, gpu, skin, flat).ok());
    ASSERT_TRUE(target.ReadRgba(rgba.data(), rgba.size()).ok());
    std::set<uint32_t> colours;
    for (size_t i = 0; i < rgba.size(); i += 4)
      if (rgba[i + 3] != 0) colours.insert(rgba[i] | rgba[i + 1] << 8 | rgba[i + 2] << 16);
    std::printf("[ info     ] CesiumMan %s: %zu distinct colours\n", textured ? "textured" : "untextured",
                colours.size());
    if (textured) {
      EXPECT_GT(colours.size(), 50u);
    } else {
      EXPECT_EQ(colours.size(), 1u);
    }
  }
}

// RiggedFigure (Khronos sample, CC-BY 4.0; Blender re-export): 19 joints, STEP + LINEAR samplers, untextured.
TEST(Skinning, RiggedFigureSilhouetteMatchesCpuSkinning) {
  ASSERT_NE(Context(), nullptr);
  MOCAP_REAL_FILE(path, "gltf/RiggedFigure_blender_reexport.glb");
  Animation animation;
  const Status read = ReadGltf(path, &animation);
  ASSERT_TRUE(read.ok()) << read.message();
  ASSERT_FALSE(animation.meshes.empty());
  ASSERT_GT(animation.motion.num_frames, 1);
  ExpectGltfSilhouetteMatches(animation, "RiggedFigure");
}

}  // namespace
}  // namespace mocap

namespace mocap {
namespace {

// A character of two skinned meshes with two skins (tests/data/characters/
// two_skins.glb, made in Blender from RiggedFigure: Upper over 11 joints,
// Lower over 9), posed with every joint bent: every mesh drawn, each with its
// own skin, matches the CPU skinning of both; silhouette disagreement under
// 0.5 % of the character's pixels (the issue asks 1 %).
TEST(Skinning, TwoSkinCharacterSilhouetteMatchesCpuSkinning) {
  ASSERT_NE(Context(), nullptr);
  const std::string path = testing::SourceFile("tests/data/characters/two_skins.glb");
  Animation animation;
  const Status read = ReadGltf(path, &animation);
  ASSERT_TRUE(read.ok()) << read.message();
  ASSERT_EQ(animation.meshes.size(), 2u) << "both meshes read";
  ASSERT_GE(animation.motion.num_frames, 1);
  // Posed off its rest: every joint below the root bent 0.3 rad about its local x.
  const int f = animation.motion.num_frames / 3;
  for (int j = 1; j < animation.skeleton.num_joints(); ++j)
    animation.motion.rotation(f, j) =
        (animation.motion.rotation(f, j) * Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX())))
            .normalized();
  // Each mesh alone covers part of the figure; together the whole.
  std::vector<Rigid3d> world_from_joint;
  ForwardKinematics(animation.skeleton, animation.motion, animation.motion.num_frames / 3, &world_from_joint);
  const Camera cam = ExpectGltfSilhouetteMatches(animation, "two_skins");
  int alone[2] = {0, 0};
  for (int k = 0; k < 2; ++k)
    for (unsigned char v : RenderMask(cam, animation.meshes[k], world_from_joint)) alone[k] += v > 127;
  int both = 0;
  for (unsigned char v : RenderMasks(cam, animation.meshes, world_from_joint)) both += v > 127;
  std::printf("[ info     ] two_skins: %d + %d px alone, %d together\n", alone[0], alone[1], both);
  EXPECT_GT(alone[0], both / 5);
  EXPECT_GT(alone[1], both / 5);
  EXPECT_GT(both, std::max(alone[0], alone[1]));
}

}  // namespace
}  // namespace mocap
