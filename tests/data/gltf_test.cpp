// glTF 2.0 / GLB: reading the real CesiumMan and RiggedFigure (MANIFEST facts,
// and joint positions and skinning checked against our own matrix chain over the
// raw node tree), sampling of hand-written STEP / LINEAR / CUBICSPLINE files,
// skeleton construction (baked ancestors, uniform scale, in-between nodes),
// read -> write -> read round trips, refusals of bad input, and the Khronos
// validator on what we write.
#include "data/gltf.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <tiny_gltf.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>

#include "data/io.h"
#include "data/kinematics.h"
#include "data/rotation.h"
#include "tests/support/test_paths.h"

namespace mocap {
namespace {

using ::mocap::testing::RealFile;
using ::mocap::testing::SourceFile;
using ::mocap::testing::TempDir;

constexpr char kCesiumMan[] = "gltf/CesiumMan.glb";
constexpr char kRiggedFigure[] = "gltf/RiggedFigure_blender_reexport.glb";

std::vector<Eigen::Vector3d> WorldPositions(const Animation& a, int frame) {
  std::vector<Rigid3d> world;
  ForwardKinematics(a.skeleton, a.motion, frame, &world);
  std::vector<Eigen::Vector3d> out;
  for (const Rigid3d& w : world) out.push_back(w.translation);
  return out;
}

void WriteText(const std::string& path, const std::string& text) { std::ofstream(path, std::ios::binary) << text; }

std::vector<uint8_t> ReadBytes(const std::string& path) {
  std::vector<uint8_t> bytes;
  EXPECT_TRUE(ReadFileBytes(path, &bytes).ok());
  return bytes;
}

void WriteBytes(const std::string& path, const std::vector<uint8_t>& bytes, size_t n) {
  std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(n));
}

// Expects a refusal that names the file.
void ExpectRefused(const Status& s, const std::string& path, const std::string& cause_part = "") {
  ASSERT_FALSE(s.ok()) << "accepted " << path;
  EXPECT_EQ(s.message().rfind(path + ": ", 0), 0u) << s.message();
  EXPECT_NE(s.message().find(cause_part), std::string::npos) << s.message();
  EXPECT_EQ(s.message().find('\n'), std::string::npos) << s.message();
}

// ---------------------------------------------------------------------------
// Hand-written .gltf documents: float/int arrays in one data-URI buffer.

std::string Base64(const std::string& bytes) {
  static const char* kTable = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (size_t i = 0; i < bytes.size(); i += 3) {
    uint32_t v = uint32_t(uint8_t(bytes[i])) << 16;
    if (i + 1 < bytes.size()) v |= uint32_t(uint8_t(bytes[i + 1])) << 8;
    if (i + 2 < bytes.size()) v |= uint32_t(uint8_t(bytes[i + 2]));
    out += kTable[(v >> 18) & 63];
    out += kTable[(v >> 12) & 63];
    out += i + 1 < bytes.size() ? kTable[(v >> 6) & 63] : '=';
    out += i + 2 < bytes.size() ? kTable[v & 63] : '=';
  }
  return out;
}

class GltfText {
 public:
  // Adds an accessor of `type` ("SCALAR", "VEC3", ...) over float values.
  int Floats(const std::vector<float>& values, const std::string& type, int components, bool min_max = false) {
    std::string extra;
    if (min_max) {
      std::vector<float> lo(components, 1e30f), hi(components, -1e30f);
      for (size_t i = 0; i < values.size(); ++i) {
        lo[i % components] = std::min(lo[i % components], values[i]);
        hi[i % components] = std::max(hi[i % components], values[i]);
      }
      extra = ", \"min\": [" + Join(lo) + "], \"max\": [" + Join(hi) + "]";
    }
    return Add(values.data(), values.size() * 4, 5126, values.size() / components, type, extra);
  }
  int U16(const std::vector<uint16_t>& values, const std::string& type, int components) {
    return Add(values.data(), values.size() * 2, 5123, values.size() / components, type, "");
  }
  // The same document with the buffer in the file `bin_path` (written here), named by `uri`.
  std::string ExternalDocument(const std::string& body, const std::string& bin_path, const std::string& uri) const {
    WriteText(bin_path, bin_);
    std::string doc = Document(body);
    const size_t at = doc.find("data:application/octet-stream;base64,");
    const size_t end = doc.find('"', at);
    return doc.replace(at, end - at, uri);
  }
  // Raw access for corrupting tests.
  std::vector<std::string>& accessors() { return accessors_; }
  std::vector<std::string>& views() { return views_; }

  // `body`: the document's other members ("nodes": [...], ...), comma-separated.
  std::string Document(const std::string& body) const {
    std::string doc = "{\"asset\": {\"version\": \"2.0\", \"generator\": \"hand\"},\n" + body;
    if (!bin_.empty()) {
      doc += ",\n\"accessors\": [" + JoinText(accessors_) + "],\n\"bufferViews\": [" + JoinText(views_) + "],\n";
      doc += "\"buffers\": [{\"byteLength\": " + std::to_string(bin_.size()) +
             ", \"uri\": \"data:application/octet-stream;base64," + Base64(bin_) + "\"}]";
    }
    return doc + "}\n";
  }

 private:
  int Add(const void* data, size_t bytes, int component_type, size_t count, const std::string& type,
          const std::string& extra) {
    const size_t offset = bin_.size();
    bin_.append(static_cast<const char*>(data), bytes);
    while (bin_.size() % 4) bin_ += '\0';
    views_.push_back("{\"buffer\": 0, \"byteOffset\": " + std::to_string(offset) +
                     ", \"byteLength\": " + std::to_string(bytes) + "}");
    accessors_.push_back("{\"bufferView\": " + std::to_string(views_.size() - 1) +
                         ", \"componentType\": " + std::to_string(component_type) +
                         ", \"count\": " + std::to_string(count) + ", \"type\": \"" + type + "\"" + extra + "}");
    return static_cast<int>(accessors_.size()) - 1;
  }
  static std::string Join(const std::vector<float>& v) {
    std::ostringstream s;
    s.precision(9);
    for (size_t i = 0; i < v.size(); ++i) s << (i ? ", " : "") << v[i];
    return s.str();
  }
  static std::string JoinText(const std::vector<std::string>& v) {
    std::string out;
    for (size_t i = 0; i < v.size(); ++i) out += (i ? ",\n  " : "") + v[i];
    return out;
  }
  std::string bin_;
  std::vector<std::string> views_, accessors_;
};

std::string Sampler(int input, int output, const std::string& interpolation) {
  return "{\"input\": " + std::to_string(input) + ", \"output\": " + std::to_string(output) +
         ", \"interpolation\": \"" + interpolation + "\"}";
}
std::string ChannelJson(int sampler, int node, const std::string& path) {
  return "{\"sampler\": " + std::to_string(sampler) + ", \"target\": {\"node\": " + std::to_string(node) +
         ", \"path\": \"" + path + "\"}}";
}

// ---------------------------------------------------------------------------
// An independent reference: the raw glTF node tree evaluated with 4x4 matrices
// (T * R * S, scale included), straight from tinygltf's parse.

struct RawGltf {
  tinygltf::Model model;
  std::vector<int> parent;

  bool Load(const std::string& path) {
    tinygltf::TinyGLTF loader;
    std::string err, warn;
    if (!loader.LoadBinaryFromFile(&model, &err, &warn, path)) return false;
    parent.assign(model.nodes.size(), -1);
    for (size_t n = 0; n < model.nodes.size(); ++n)
      for (int c : model.nodes[n].children) parent[c] = static_cast<int>(n);
    return true;
  }

  std::vector<double> Values(int accessor, bool normalized_ints = false) const {
    const tinygltf::Accessor& a = model.accessors[accessor];
    const tinygltf::BufferView& v = model.bufferViews[a.bufferView];
    const std::vector<unsigned char>& b = model.buffers[v.buffer].data;
    const int comps = tinygltf::GetNumComponentsInType(a.type);
    const int size = tinygltf::GetComponentSizeInBytes(a.componentType);
    const size_t stride = v.byteStride ? v.byteStride : size_t(comps * size);
    std::vector<double> out;
    for (size_t i = 0; i < a.count; ++i) {
      for (int c = 0; c < comps; ++c) {
        const unsigned char* p = b.data() + v.byteOffset + a.byteOffset + i * stride + c * size;
        if (a.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT) {
          float f;
          std::memcpy(&f, p, 4);
          out.push_back(f);
        } else if (a.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT) {
          uint16_t s;
          std::memcpy(&s, p, 2);
          out.push_back(normalized_ints ? s / 65535.0 : s);
        } else {
          EXPECT_EQ(a.componentType, TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE);
          out.push_back(normalized_ints ? p[0] / 255.0 : p[0]);
        }
      }
    }
    return out;
  }

  // Local matrix of node n, with its animated paths replaced by the values at
  // time t. Only exact key times (or STEP samplers) are allowed, so no
  // interpolation code is shared with the reader.
  Eigen::Matrix4d Local(int n, double t) const {
    const tinygltf::Node& node = model.nodes[n];
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
    if (node.matrix.size() == 16) {
      for (int i = 0; i < 16; ++i) m(i % 4, i / 4) = node.matrix[i];
      return m;  // matrix nodes are not animated in these files
    }
    Eigen::Vector3d tr = Eigen::Vector3d::Zero(), sc = Eigen::Vector3d::Ones();
    Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
    if (node.translation.size() == 3) tr = Eigen::Vector3d(node.translation.data());
    if (node.scale.size() == 3) sc = Eigen::Vector3d(node.scale.data());
    if (node.rotation.size() == 4)
      q = Eigen::Quaterniond(node.rotation[3], node.rotation[0], node.rotation[1], node.rotation[2]);
    if (t >= 0 && !model.animations.empty()) {
      const tinygltf::Animation& anim = model.animations[0];
      for (const tinygltf::AnimationChannel& ch : anim.channels) {
        if (ch.target_node != n) continue;
        const tinygltf::AnimationSampler& s = anim.samplers[ch.sampler];
        const std::vector<double> times = Values(s.input), values = Values(s.output);
        const size_t dim = ch.target_path == "rotation" ? 4 : 3;
        Eigen::Vector4d value = Eigen::Vector4d::Zero();
        bool found = false;
        for (size_t k = 0; k < times.size(); ++k) {
          const Eigen::Vector4d here(values[dim * k], values[dim * k + 1], values[dim * k + 2],
                                     dim == 4 ? values[dim * k + 3] : 0.0);
          if (std::abs(times[k] - t) < 1e-6 || (s.interpolation == "STEP" && times[k] <= t + 1e-6)) {
            value = here;
            found = true;
          }
          // Blender's two-key LINEAR channels are constant to 1e-7: between such
          // keys a plain lerp (nlerp for rotations) is exact to far below 1e-9.
          if (s.interpolation == "LINEAR" && k + 1 < times.size() && times[k] + 1e-6 < t && t < times[k + 1] - 1e-6) {
            const Eigen::Vector4d next(values[dim * (k + 1)], values[dim * (k + 1) + 1], values[dim * (k + 1) + 2],
                                       dim == 4 ? values[dim * (k + 1) + 3] : 0.0);
            if ((next - here).norm() < 1e-4) {
              const double u = (t - times[k]) / (times[k + 1] - times[k]);
              value = here + u * (next - here);
              found = true;
            }
          }
        }
        EXPECT_TRUE(found) << "time " << t << " is not a key of the channel on node " << n;
        if (!found) continue;
        if (ch.target_path == "translation") tr = value.head<3>();
        if (ch.target_path == "scale") sc = value.head<3>();
        if (ch.target_path == "rotation") q = Eigen::Quaterniond(value[3], value[0], value[1], value[2]);
      }
    }
    m.topLeftCorner<3, 3>() = q.normalized().toRotationMatrix() * sc.asDiagonal();
    m.topRightCorner<3, 1>() = tr;
    return m;
  }

  // world_from_node at time t (t < 0: the rest pose).
  Eigen::Matrix4d World(int n, double t) const {
    Eigen::Matrix4d m = Local(n, t);
    for (int p = parent[n]; p >= 0; p = parent[p]) m = Local(p, t) * m;
    return m;
  }

  int FindNode(const std::string& name) const {
    for (size_t n = 0; n < model.nodes.size(); ++n)
      if (model.nodes[n].name == name) return static_cast<int>(n);
    return -1;
  }

  // Key times of the sampler with the most keys.
  std::vector<double> DensestKeyTimes() const {
    std::vector<double> best;
    for (const tinygltf::AnimationSampler& s : model.animations[0].samplers) {
      std::vector<double> t = Values(s.input);
      if (t.size() > best.size()) best = t;
    }
    return best;
  }
};

// ---------------------------------------------------------------------------
// Real files: MANIFEST facts

TEST(GltfRead, CesiumManManifestFacts) {
  MOCAP_REAL_FILE(path, kCesiumMan);
  Animation a;
  GltfInfo info;
  ASSERT_TRUE(ReadGltf(path, &a, &info).ok());
  EXPECT_EQ(info.generator, "COLLADA2GLTF");
  EXPECT_EQ(info.num_nodes, 22);
  EXPECT_EQ(info.num_meshes, 1);
  EXPECT_EQ(info.num_skins, 1);
  EXPECT_EQ(info.num_animations, 1);
  EXPECT_EQ(info.num_channels, 57);
  EXPECT_EQ(info.num_keys, 48);
  EXPECT_EQ(info.interpolations, std::vector<std::string>{"LINEAR"});
  EXPECT_NEAR(info.start_time, 1.0 / 24, 1e-5);
  EXPECT_NEAR(info.end_time, 2.0, 1e-6);
  // 48 keys 1/24 s apart: 24 fps, one frame per key, frame 0 on the first key.
  EXPECT_EQ(a.motion.frame_rate, 24.0);
  EXPECT_EQ(a.motion.num_frames, 48);

  ASSERT_EQ(a.skeleton.num_joints(), 19);
  const std::map<std::string, std::string> parent_of = {{"Skeleton_torso_joint_2", "Skeleton_torso_joint_1"},
                                                        {"torso_joint_3", "Skeleton_torso_joint_2"},
                                                        {"Skeleton_neck_joint_1", "torso_joint_3"},
                                                        {"Skeleton_neck_joint_2", "Skeleton_neck_joint_1"},
                                                        {"Skeleton_arm_joint_L__4_", "torso_joint_3"},
                                                        {"Skeleton_arm_joint_L__3_", "Skeleton_arm_joint_L__4_"},
                                                        {"Skeleton_arm_joint_L__2_", "Skeleton_arm_joint_L__3_"},
                                                        {"Skeleton_arm_joint_R", "torso_joint_3"},
                                                        {"Skeleton_arm_joint_R__2_", "Skeleton_arm_joint_R"},
                                                        {"Skeleton_arm_joint_R__3_", "Skeleton_arm_joint_R__2_"},
                                                        {"leg_joint_L_1", "Skeleton_torso_joint_1"},
                                                        {"leg_joint_L_2", "leg_joint_L_1"},
                                                        {"leg_joint_L_3", "leg_joint_L_2"},
                                                        {"leg_joint_L_5", "leg_joint_L_3"},
                                                        {"leg_joint_R_1", "Skeleton_torso_joint_1"},
                                                        {"leg_joint_R_2", "leg_joint_R_1"},
                                                        {"leg_joint_R_3", "leg_joint_R_2"},
                                                        {"leg_joint_R_5", "leg_joint_R_3"}};
  EXPECT_EQ(a.skeleton.joints[0].name, "Skeleton_torso_joint_1");
  EXPECT_EQ(a.skeleton.joints[0].type, JointType::kFree);
  for (const auto& [child, parent] : parent_of) {
    const int j = a.skeleton.FindJoint(child);
    ASSERT_GE(j, 0) << child;
    ASSERT_GE(a.skeleton.joints[j].parent, 0) << child;
    EXPECT_EQ(a.skeleton.joints[a.skeleton.joints[j].parent].name, parent) << child;
  }

  // Z_UP and Armature are baked: the figure stands along +Y, feet near the floor.
  std::vector<Rigid3d> rest;
  RestPose(a.skeleton, &rest);
  const double head_y = rest[a.skeleton.FindJoint("Skeleton_neck_joint_2")].translation.y();
  const double hips_y = rest[0].translation.y();
  const double toe_y = rest[a.skeleton.FindJoint("leg_joint_L_5")].translation.y();
  EXPECT_GT(head_y, hips_y + 0.4);
  EXPECT_GT(hips_y, toe_y + 0.5);
  EXPECT_NEAR(toe_y, 0.02, 0.03);

  ASSERT_EQ(a.meshes.size(), 1u);
  const SkinnedMesh& mesh = a.meshes[0];
  EXPECT_EQ(mesh.name, "Cesium_Man");
  EXPECT_EQ(mesh.num_vertices(), 3273);
  EXPECT_EQ(mesh.indices.size(), 3u * 4672);
  EXPECT_EQ(mesh.normals.size(), 3273u);
  EXPECT_EQ(mesh.texcoords.size(), 3273u);
  EXPECT_EQ(mesh.inverse_bind.size(), 19u);
  EXPECT_EQ(mesh.base_color_mime, "image/jpeg");
  ASSERT_GT(mesh.base_color_image.size(), 1000u);
  EXPECT_EQ(mesh.base_color_image[0], 0xFF);  // JPEG SOI
  EXPECT_EQ(mesh.base_color_image[1], 0xD8);
  float min_y = 1e9f, max_y = -1e9f;
  for (const Eigen::Vector3f& p : mesh.positions) {
    min_y = std::min(min_y, p.y());
    max_y = std::max(max_y, p.y());
  }
  EXPECT_NEAR(min_y, 0.0, 0.05);  // standing on the floor, about 1.5 m tall
  EXPECT_NEAR(max_y, 1.5, 0.1);
}

TEST(GltfRead, RiggedFigureManifestFacts) {
  MOCAP_REAL_FILE(path, kRiggedFigure);
  Animation a;
  GltfInfo info;
  ASSERT_TRUE(ReadGltf(path, &a, &info).ok());
  EXPECT_EQ(info.generator.rfind("Khronos glTF Blender I/O", 0), 0u) << info.generator;
  EXPECT_EQ(info.num_nodes, 22);
  EXPECT_EQ(info.num_channels, 57);
  EXPECT_EQ(info.num_keys, 31);
  EXPECT_NE(std::find(info.interpolations.begin(), info.interpolations.end(), "STEP"), info.interpolations.end());
  EXPECT_NE(std::find(info.interpolations.begin(), info.interpolations.end(), "LINEAR"), info.interpolations.end());
  EXPECT_NEAR(info.start_time, 0.0, 1e-9);
  EXPECT_NEAR(info.end_time, 1.25, 1e-6);
  EXPECT_EQ(a.motion.frame_rate, 24.0);  // 31 keys over 1.25 s
  EXPECT_EQ(a.motion.num_frames, 31);
  EXPECT_EQ(a.name, "Anim_0");
  const std::vector<std::string> names = {"torso_joint_1", "torso_joint_2", "torso_joint_3", "neck_joint_1",
                                          "neck_joint_2",  "arm_joint_L_1", "arm_joint_L_2", "arm_joint_L_3",
                                          "arm_joint_R_1", "arm_joint_R_2", "arm_joint_R_3", "leg_joint_L_1",
                                          "leg_joint_L_2", "leg_joint_L_3", "leg_joint_L_5", "leg_joint_R_1",
                                          "leg_joint_R_2", "leg_joint_R_3", "leg_joint_R_5"};
  ASSERT_EQ(a.skeleton.num_joints(), 19);
  for (const std::string& name : names) EXPECT_GE(a.skeleton.FindJoint(name), 0) << name;
  // Nodes are stored children first in this file; the skeleton still lists parents first.
  EXPECT_EQ(a.skeleton.joints[0].name, "torso_joint_1");
  EXPECT_EQ(a.skeleton.joints[a.skeleton.FindJoint("neck_joint_2")].parent, a.skeleton.FindJoint("neck_joint_1"));
  EXPECT_EQ(a.skeleton.joints[a.skeleton.FindJoint("leg_joint_R_1")].parent, 0);
  ASSERT_EQ(a.meshes.size(), 1u);
  EXPECT_EQ(a.meshes[0].name, "Proxy");
  EXPECT_EQ(a.meshes[0].num_vertices(), 372);
  EXPECT_EQ(a.meshes[0].indices.size(), 3u * 256);
  EXPECT_TRUE(a.meshes[0].base_color_image.empty());
  EXPECT_FLOAT_EQ(a.meshes[0].base_color_factor[0], 0.8f);
}

// ---------------------------------------------------------------------------
// Real files against our own matrix chain over the raw node tree

void CheckAgainstRawNodeTree(const std::string& path, const std::vector<int>& keys) {
  Animation a;
  GltfInfo info;
  ASSERT_TRUE(ReadGltf(path, &a, &info).ok());
  RawGltf raw;
  ASSERT_TRUE(raw.Load(path));
  const std::vector<double> times = raw.DensestKeyTimes();
  for (int k : keys) {
    ASSERT_LT(k, static_cast<int>(times.size()));
    const int frame = static_cast<int>(std::lround((times[k] - info.start_time) * a.motion.frame_rate));
    ASSERT_NEAR(info.start_time + frame / a.motion.frame_rate, times[k], 1e-6) << "frame not on key " << k;
    const std::vector<Eigen::Vector3d> ours = WorldPositions(a, frame);
    double worst = 0;
    for (int j = 0; j < a.skeleton.num_joints(); ++j) {
      const int node = raw.FindNode(a.skeleton.joints[j].name);
      ASSERT_GE(node, 0);
      const Eigen::Vector3d truth = raw.World(node, times[k]).topRightCorner<3, 1>();
      worst = std::max(worst, (ours[j] - truth).norm());
    }
    EXPECT_LT(worst, 1e-5) << path << " key " << k << " (frame " << frame << ")";
  }
}

TEST(GltfRead, CesiumManJointsMatchRawNodeTreeAtKeyTimes) {
  MOCAP_REAL_FILE(path, kCesiumMan);
  CheckAgainstRawNodeTree(path, {0, 1, 17, 30, 47});
}

TEST(GltfRead, RiggedFigureJointsMatchRawNodeTreeAtKeyTimes) {
  MOCAP_REAL_FILE(path, kRiggedFigure);
  CheckAgainstRawNodeTree(path, {0, 5, 16, 30});
}

// Skinning the glTF way (raw POSITION, raw inverse bind matrices, the raw node
// tree at a key time) against skinning ours (SkinnedMesh with world_from_joint
// from ForwardKinematics). At rest, ours must also give back the stored
// positions: world_from_joint * inverse_bind = identity (the LBS identity).
void CheckSkinning(const std::string& path, const std::vector<int>& keys) {
  Animation a;
  GltfInfo info;
  ASSERT_TRUE(ReadGltf(path, &a, &info).ok());
  ASSERT_EQ(a.meshes.size(), 1u);
  const SkinnedMesh& mesh = a.meshes[0];
  RawGltf raw;
  ASSERT_TRUE(raw.Load(path));
  const tinygltf::Primitive& prim = raw.model.meshes[0].primitives[0];
  const tinygltf::Skin& skin = raw.model.skins[0];
  const std::vector<double> pos = raw.Values(prim.attributes.at("POSITION"));
  const std::vector<double> joints = raw.Values(prim.attributes.at("JOINTS_0"));
  const std::vector<double> weights = raw.Values(prim.attributes.at("WEIGHTS_0"), true);
  const std::vector<double> ibm = raw.Values(skin.inverseBindMatrices);
  ASSERT_EQ(pos.size(), 3u * mesh.num_vertices());

  auto skin_ours = [&](const std::vector<Rigid3d>& world, int v) {
    Eigen::Vector4d p = Eigen::Vector4d::Zero();
    for (int k = 0; k < 4; ++k)
      p += mesh.weights[v][k] * (world[mesh.joints[v][k]].Matrix() * mesh.inverse_bind[mesh.joints[v][k]] *
                                 mesh.positions[v].cast<double>().homogeneous());
    return Eigen::Vector3d(p.head<3>());
  };
  auto skin_raw = [&](double t, int v) {
    Eigen::Vector4d p = Eigen::Vector4d::Zero();
    double sum = 0;
    for (int k = 0; k < 4; ++k) sum += weights[4 * v + k];
    for (int k = 0; k < 4; ++k) {
      const double w = weights[4 * v + k] / sum;
      if (w == 0) continue;
      const int sj = static_cast<int>(joints[4 * v + k]);
      const Eigen::Matrix4d joint_from_bind = Eigen::Map<const Eigen::Matrix4d>(&ibm[16 * sj]);
      p += w * raw.World(skin.joints[sj], t) * joint_from_bind * Eigen::Vector3d(&pos[3 * v]).homogeneous();
    }
    return Eigen::Vector3d(p.head<3>());
  };

  std::vector<Rigid3d> rest;
  RestPose(a.skeleton, &rest);
  double worst_identity = 0, worst_rest = 0;
  for (int v = 0; v < mesh.num_vertices(); ++v) {
    worst_identity = std::max(worst_identity, (skin_ours(rest, v) - mesh.positions[v].cast<double>()).norm());
    worst_rest = std::max(worst_rest, (skin_ours(rest, v) - skin_raw(-1, v)).norm());
  }
  EXPECT_LT(worst_identity, 1e-4) << path;
  EXPECT_LT(worst_rest, 1e-4) << path;

  const std::vector<double> times = raw.DensestKeyTimes();
  for (int key : keys) {
    const int frame = static_cast<int>(std::lround((times[key] - info.start_time) * a.motion.frame_rate));
    std::vector<Rigid3d> world;
    ForwardKinematics(a.skeleton, a.motion, frame, &world);
    double worst = 0;
    for (int v = 0; v < mesh.num_vertices(); v += 7)
      worst = std::max(worst, (skin_ours(world, v) - skin_raw(times[key], v)).norm());
    EXPECT_LT(worst, 1e-4) << path << " key " << key;
  }
}

TEST(GltfRead, CesiumManSkinningMatchesRawGltf) {
  MOCAP_REAL_FILE(path, kCesiumMan);
  CheckSkinning(path, {10, 33});
}

TEST(GltfRead, RiggedFigureSkinningMatchesRawGltf) {
  MOCAP_REAL_FILE(path, kRiggedFigure);
  CheckSkinning(path, {12, 30});
}

// ---------------------------------------------------------------------------
// Characters as third-party exporters write them (tests/data/characters/, made
// by tests/tools/make_test_characters.py from RiggedFigure)

std::string Character(const std::string& name) { return SourceFile("tests/data/characters/" + name + ".glb"); }

// Every skinned mesh node's primitives, skinned the glTF way with that node's own
// skin (raw bytes, raw node tree with its scales) against ours, at rest and at
// the given key times (none: rest only). Joint world positions against the raw
// node tree too.
void CheckCharacter(const std::string& path, const std::vector<int>& keys) {
  Animation a;
  GltfInfo info;
  const Status status = ReadGltf(path, &a, &info);
  ASSERT_TRUE(status.ok()) << status.message();
  RawGltf raw;
  ASSERT_TRUE(raw.Load(path));
  std::vector<double> times = {-1.0};  // the rest pose
  std::vector<int> frames = {0};
  if (!raw.model.animations.empty()) {
    const std::vector<double> key_times = raw.DensestKeyTimes();
    for (int k : keys) {
      times.push_back(key_times[k]);
      frames.push_back(static_cast<int>(std::lround((key_times[k] - info.start_time) * a.motion.frame_rate)));
    }
  }
  size_t mesh_index = 0;
  for (size_t n = 0; n < raw.model.nodes.size(); ++n) {
    const tinygltf::Node& node = raw.model.nodes[n];
    if (node.mesh < 0 || node.skin < 0) continue;
    const tinygltf::Skin& skin = raw.model.skins[node.skin];
    const std::vector<double> ibm = raw.Values(skin.inverseBindMatrices);
    for (const tinygltf::Primitive& prim : raw.model.meshes[node.mesh].primitives) {
      ASSERT_LT(mesh_index, a.meshes.size()) << path << ": a primitive was not read";
      const SkinnedMesh& mesh = a.meshes[mesh_index++];
      const std::vector<double> pos = raw.Values(prim.attributes.at("POSITION"));
      const std::vector<double> joints = raw.Values(prim.attributes.at("JOINTS_0"));
      const std::vector<double> weights = raw.Values(prim.attributes.at("WEIGHTS_0"), true);
      ASSERT_EQ(pos.size(), 3u * mesh.num_vertices());
      for (size_t i = 0; i < times.size(); ++i) {
        std::vector<Rigid3d> world;
        if (times[i] < 0)
          RestPose(a.skeleton, &world);
        else
          ForwardKinematics(a.skeleton, a.motion, frames[i], &world);
        double worst = 0;
        for (int v = 0; v < mesh.num_vertices(); ++v) {
          Eigen::Vector4d ours = Eigen::Vector4d::Zero(), truth = Eigen::Vector4d::Zero();
          double sum = 0;
          for (int k = 0; k < 4; ++k) sum += weights[4 * v + k];
          for (int k = 0; k < 4; ++k) {
            ours += mesh.weights[v][k] * (world[mesh.joints[v][k]].Matrix() * mesh.inverse_bind[mesh.joints[v][k]] *
                                          mesh.positions[v].cast<double>().homogeneous());
            const double w = weights[4 * v + k] / sum;
            if (w == 0) continue;
            const int sj = static_cast<int>(joints[4 * v + k]);
            truth += w * raw.World(skin.joints[sj], times[i]) * Eigen::Map<const Eigen::Matrix4d>(&ibm[16 * sj]) *
                     Eigen::Vector3d(&pos[3 * v]).homogeneous();
          }
          worst = std::max(worst, (ours - truth).head<3>().norm());
        }
        EXPECT_LT(worst, 1e-4) << path << " mesh " << mesh.name << " at t = " << times[i];
      }
    }
  }
  EXPECT_EQ(mesh_index, a.meshes.size());
  for (size_t i = 0; i < times.size(); ++i) {
    std::vector<Rigid3d> world;
    if (times[i] < 0)
      RestPose(a.skeleton, &world);
    else
      ForwardKinematics(a.skeleton, a.motion, frames[i], &world);
    double worst = 0;
    for (int j = 0; j < a.skeleton.num_joints(); ++j) {
      const int node = raw.FindNode(a.skeleton.joints[j].name);
      ASSERT_GE(node, 0) << a.skeleton.joints[j].name;
      worst = std::max(worst, (world[j].translation - raw.World(node, times[i]).topRightCorner<3, 1>()).norm());
    }
    EXPECT_LT(worst, 1e-5) << path << " joints at t = " << times[i];
  }
}

// The joints' world positions at `frame`, by name (m).
std::map<std::string, Eigen::Vector3d> ByName(const Animation& a, int frame) {
  std::map<std::string, Eigen::Vector3d> out;
  const std::vector<Eigen::Vector3d> world = WorldPositions(a, frame);
  for (int j = 0; j < a.skeleton.num_joints(); ++j) out[a.skeleton.joints[j].name] = world[j];
  return out;
}

TEST(GltfCharacters, ArmatureScaledByAHundredthReadsInMetres) {
  const std::string path = Character("scaled_armature");
  CheckCharacter(path, {0, 9, 30});
  Animation a, original;
  ASSERT_TRUE(ReadGltf(path, &a).ok());
  MOCAP_REAL_FILE(rf, kRiggedFigure);
  ASSERT_TRUE(ReadGltf(rf, &original).ok());
  ASSERT_EQ(a.skeleton.num_joints(), 19);
  // The same figure and walk as the unscaled RiggedFigure, joint for joint (float32 cm -> m).
  ASSERT_EQ(a.motion.num_frames, original.motion.num_frames);
  for (int f : {0, 10, 30}) {
    const auto ours = ByName(a, f), truth = ByName(original, f);
    for (const auto& [name, p] : truth) {
      ASSERT_TRUE(ours.count(name)) << name;
      EXPECT_LT((ours.at(name) - p).norm(), 1e-5) << name << " frame " << f;
    }
  }
}

TEST(GltfCharacters, TwoSkinsShareOneSkeleton) {
  const std::string path = Character("two_skins");
  CheckCharacter(path, {});
  Animation a;
  GltfInfo info;
  ASSERT_TRUE(ReadGltf(path, &a, &info).ok());
  EXPECT_EQ(info.num_skins, 2);
  EXPECT_EQ(a.skeleton.num_joints(), 19);  // the union: upper body 11 + lower body 9, the root in both
  ASSERT_EQ(a.meshes.size(), 2u);
  for (const Joint& j : a.skeleton.joints) EXPECT_NE(j.type, JointType::kFixed) << j.name;
}

TEST(GltfCharacters, NodesBetweenJointsAreFixedPassThroughJoints) {
  const std::string path = Character("extra_nodes");
  CheckCharacter(path, {});
  Animation a;
  ASSERT_TRUE(ReadGltf(path, &a).ok());
  EXPECT_EQ(a.skeleton.num_joints(), 23);
  for (const std::string name : {"arm_joint_L_1", "arm_joint_R_1", "leg_joint_L_2", "leg_joint_R_2"}) {
    const int socket = a.skeleton.FindJoint(name + "_socket");
    ASSERT_GE(socket, 0) << name;
    EXPECT_EQ(a.skeleton.joints[socket].type, JointType::kFixed);
    EXPECT_EQ(a.skeleton.joints[a.skeleton.FindJoint(name)].parent, socket);
  }
}

TEST(GltfCharacters, WeightedLeavesWithoutKeysAreJoints) {
  const std::string path = Character("leaf_joints");
  CheckCharacter(path, {0, 13, 30});
  Animation a;
  ASSERT_TRUE(ReadGltf(path, &a).ok());
  ASSERT_EQ(a.skeleton.num_joints(), 21);
  // toe_L and arm_joint_L_3 have no channels (dropped), toe_R has; all three carry weights.
  for (const std::string name : {"toe_L", "toe_R", "arm_joint_L_3"}) {
    const int j = a.skeleton.FindJoint(name);
    ASSERT_GE(j, 0) << name;
    EXPECT_TRUE(a.skeleton.Children(j).empty()) << name;
    EXPECT_EQ(a.skeleton.joints[j].type, JointType::kBall) << name;
  }
}

// ---------------------------------------------------------------------------
// Sampling: hand-written files, expected values worked by hand

// Two nodes, no skin: the animated node tree is the skeleton.
//   hips  (node 0): translation LINEAR, keys t = 0, 1, 2: (0,0,0) (1,0,0) (1,2,0)
//   chest (node 1): rotation STEP, keys t = 0, 1, 2: identity, 90 deg about Y, 180 deg about Y
//                   translation CUBICSPLINE, keys t = 0, 2
//   head  (node 2): rotation CUBICSPLINE, keys t = 0, 2: identity, 90 deg about Z, zero tangents
std::string SamplingFixture() {
  GltfText g;
  const float h = static_cast<float>(std::sqrt(0.5));
  const int t3 = g.Floats({0, 1, 2}, "SCALAR", 1, true);
  const int t2 = g.Floats({0, 2}, "SCALAR", 1, true);
  const int hips_t = g.Floats({0, 0, 0, 1, 0, 0, 1, 2, 0}, "VEC3", 3);
  const int chest_r = g.Floats({0, 0, 0, 1, 0, h, 0, h, 0, 1, 0, 0}, "VEC4", 4);
  // Per key: in-tangent, value, out-tangent (units per second).
  const int chest_t = g.Floats({0, 0, 0, /*v0*/ 0, 0, 0, /*b0*/ 0, 4, 0,
                                /*a1*/ 3, 0, 0, /*v1*/ 2, 0, 0, 0, 0, 0},
                               "VEC3", 3);
  const int head_r =
      g.Floats({0, 0, 0, 0, /*v0*/ 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, /*v1*/ 0, 0, h, h, 0, 0, 0, 0}, "VEC4", 4);
  return g.Document(
      "\"scene\": 0, \"scenes\": [{\"nodes\": [0]}],\n"
      "\"nodes\": [{\"name\": \"hips\", \"children\": [1]},\n"
      "  {\"name\": \"chest\", \"translation\": [0, 0.5, 0], \"children\": [2]},\n"
      "  {\"name\": \"head\", \"translation\": [0, 0.25, 0]}],\n"
      "\"animations\": [{\"name\": \"fixture\", \"samplers\": [" +
      Sampler(t3, hips_t, "LINEAR") + ", " + Sampler(t3, chest_r, "STEP") + ", " + Sampler(t2, chest_t, "CUBICSPLINE") +
      ", " + Sampler(t2, head_r, "CUBICSPLINE") + "],\n  \"channels\": [" + ChannelJson(0, 0, "translation") + ", " +
      ChannelJson(1, 1, "rotation") + ", " + ChannelJson(2, 1, "translation") + ", " + ChannelJson(3, 2, "rotation") +
      "]}]");
}

TEST(GltfSampling, LinearStepAndCubicSplineAtMidKeyTimes) {
  const std::string path = TempDir() + "/sampling.gltf";
  WriteText(path, SamplingFixture());
  Animation a;
  GltfInfo info;
  GltfReadOptions options;
  options.frame_rate = 4;  // frames at 0, 0.25, 0.5, ... 2.0
  const Status s = ReadGltf(path, &a, &info, options);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(info.num_skins, 0);
  EXPECT_EQ(info.num_keys, 3);
  EXPECT_EQ(info.interpolations, (std::vector<std::string>{"LINEAR", "STEP", "CUBICSPLINE"}));
  ASSERT_EQ(a.skeleton.num_joints(), 3);
  EXPECT_EQ(a.skeleton.joints[0].name, "hips");
  EXPECT_EQ(a.skeleton.joints[2].parent, 1);
  ASSERT_EQ(a.motion.num_frames, 9);
  EXPECT_EQ(a.motion.frame_rate, 4.0);
  const int hips = 0, chest = 1, head = 2;

  // LINEAR translation: t = 0.5 halfway between (0,0,0) and (1,0,0); t = 1.5 between (1,0,0) and (1,2,0).
  EXPECT_LT((a.motion.translation(2, hips) - Eigen::Vector3d(0.5, 0, 0)).norm(), 1e-12);
  EXPECT_LT((a.motion.translation(6, hips) - Eigen::Vector3d(1, 1, 0)).norm(), 1e-12);
  EXPECT_LT((a.motion.translation(5, hips) - Eigen::Vector3d(1, 0.5, 0)).norm(), 1e-12);  // t = 1.25

  // STEP rotation holds the earlier key: identity at 0.5, 90 deg about Y at 1.5 and 1.75, 180 deg at 2.
  const Eigen::Quaterniond y90(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitY()));
  const Eigen::Quaterniond y180(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitY()));
  EXPECT_LT(AngleBetween(a.motion.rotation(2, chest), Eigen::Quaterniond::Identity()), 1e-7);
  EXPECT_LT(AngleBetween(a.motion.rotation(6, chest), y90), 1e-7);
  EXPECT_LT(AngleBetween(a.motion.rotation(7, chest), y90), 1e-7);
  EXPECT_LT(AngleBetween(a.motion.rotation(8, chest), y180), 1e-7);

  // CUBICSPLINE translation, keys 0 and 2 (dt = 2): v0 = 0, b0 = (0,4,0), a1 = (3,0,0), v1 = (2,0,0).
  // At t = 1 (s = 0.5): h00 = 0.5, h10 = 0.125, h01 = 0.5, h11 = -0.125, tangents times dt:
  //   x = 0.5 * 2 - 0.125 * 2 * 3 = 0.25,  y = 0.125 * 2 * 4 = 1.
  // At t = 0.5 (s = 0.25): h10 = 0.140625, h01 = 0.15625, h11 = -0.046875:
  //   x = 0.15625 * 2 - 0.046875 * 2 * 3 = 0.03125,  y = 0.140625 * 2 * 4 = 1.125.
  EXPECT_LT((a.motion.translation(4, chest) - Eigen::Vector3d(0.25, 1.0, 0)).norm(), 1e-6);
  EXPECT_LT((a.motion.translation(2, chest) - Eigen::Vector3d(0.03125, 1.125, 0)).norm(), 1e-6);
  EXPECT_LT((a.motion.translation(0, chest) - Eigen::Vector3d(0, 0, 0)).norm(), 1e-12);
  EXPECT_LT((a.motion.translation(8, chest) - Eigen::Vector3d(2, 0, 0)).norm(), 1e-6);

  // CUBICSPLINE rotation with zero tangents at s = 0.5: 0.5 q0 + 0.5 q1, normalized = 45 deg about Z.
  const Eigen::Quaterniond z45(Eigen::AngleAxisd(M_PI / 4, Eigen::Vector3d::UnitZ()));
  EXPECT_LT(AngleBetween(a.motion.rotation(4, head), z45), 1e-6);
  EXPECT_NEAR(a.motion.rotation(4, head).norm(), 1.0, 1e-12);
  // Not animated: the rest translation.
  EXPECT_LT((a.motion.translation(3, head) - Eigen::Vector3d(0, 0.25, 0)).norm(), 1e-12);
}

TEST(GltfSampling, ExternalBufferBesideTheGltf) {
  GltfText g;
  const int times = g.Floats({0, 1}, "SCALAR", 1, true);
  const int values = g.Floats({0, 0, 0, 0, 3, 0}, "VEC3", 3);
  const std::string dir = TempDir();
  WriteText(dir + "/external.gltf",
            g.ExternalDocument("\"nodes\": [{\"name\": \"root\"}],\n\"animations\": [{\"samplers\": [" +
                                   Sampler(times, values, "LINEAR") + "], \"channels\": [" +
                                   ChannelJson(0, 0, "translation") + "]}]",
                               dir + "/external.bin", "external.bin"));
  Animation a;
  GltfReadOptions options;
  options.frame_rate = 2;
  const Status s = ReadGltf(dir + "/external.gltf", &a, nullptr, options);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(a.motion.num_frames, 3);
  EXPECT_NEAR(a.motion.translation(1, 0).y(), 1.5, 1e-12);
  std::filesystem::remove(dir + "/external.bin");
  Animation b;
  ExpectRefused(ReadGltf(dir + "/external.gltf", &b, nullptr, options), dir + "/external.gltf");
}

TEST(GltfSampling, KeySpacingGivesRateAndFirstKeyGivesStart) {
  GltfText g;
  const int times = g.Floats({1.0f, 1.5f, 2.0f, 2.5f}, "SCALAR", 1, true);
  const int values = g.Floats({0, 0, 0, 1, 0, 0, 2, 0, 0, 3, 0, 0}, "VEC3", 3);
  const std::string path = TempDir() + "/late.gltf";
  WriteText(path, g.Document("\"nodes\": [{\"name\": \"root\"}],\n\"animations\": [{\"samplers\": [" +
                             Sampler(times, values, "LINEAR") + "], \"channels\": [" +
                             ChannelJson(0, 0, "translation") + "]}]"));
  Animation a;
  GltfInfo info;
  ASSERT_TRUE(ReadGltf(path, &a, &info).ok());
  EXPECT_EQ(a.motion.frame_rate, 2.0);
  ASSERT_EQ(a.motion.num_frames, 4);
  EXPECT_DOUBLE_EQ(info.start_time, 1.0);
  EXPECT_DOUBLE_EQ(info.end_time, 2.5);
  for (int f = 0; f < 4; ++f) EXPECT_NEAR(a.motion.translation(f, 0).x(), f, 1e-12);
  EXPECT_EQ(a.name, "late");  // unnamed animation: the file's stem
}

// ---------------------------------------------------------------------------
// Skeleton construction

// node 0 "Scaler" (uniform scale 2, not a joint) > 1 "a" > 2 "mid" (not in the
// skin, rotated 90 deg about Z) > 3 "b". The skin lists b before a.
std::string ScaledChain(const std::string& scaler_scale, const std::string& animations = "") {
  GltfText g;
  std::string body =
      "\"nodes\": [{\"name\": \"Scaler\", \"scale\": " + scaler_scale +
      ", \"children\": [1]},\n"
      "  {\"name\": \"a\", \"translation\": [0, 1, 0], \"children\": [2]},\n"
      "  {\"name\": \"mid\", \"translation\": [0, 0.5, 0], \"rotation\": [0, 0, 0.70710678, 0.70710678], "
      "\"children\": [3]},\n"
      "  {\"name\": \"b\", \"translation\": [1, 0, 0]}],\n"
      "\"skins\": [{\"joints\": [3, 1]}]";
  if (!animations.empty()) {
    const int times = g.Floats({0, 1}, "SCALAR", 1, true);
    const int values = g.Floats({1, 1, 1, 1.5f, 1.5f, 1.5f}, "VEC3", 3);
    const int small = g.Floats({1, 1, 1, 1.0005f, 1.0005f, 1.0005f}, "VEC3", 3);
    body += ",\n\"animations\": [{\"samplers\": [" + Sampler(times, animations == "big" ? values : small, "LINEAR") +
            "], \"channels\": [" + ChannelJson(0, 1, "scale") + "]}]";
  }
  return g.Document(body);
}

TEST(GltfSkeleton, BakesUniformScaleAndKeepsInBetweenNodes) {
  const std::string path = TempDir() + "/scaled.gltf";
  WriteText(path, ScaledChain("[2, 2, 2]"));
  Animation a;
  const Status s = ReadGltf(path, &a);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(a.skeleton.num_joints(), 3);
  EXPECT_EQ(a.skeleton.joints[0].name, "a");
  EXPECT_EQ(a.skeleton.joints[1].name, "mid");
  EXPECT_EQ(a.skeleton.joints[2].name, "b");
  EXPECT_EQ(a.skeleton.joints[1].type, JointType::kFixed);  // not in the skin, not animated
  EXPECT_EQ(a.motion.num_frames, 1);
  // World by hand: a = 2 (0,1,0); mid = a + 2 (0,0.5,0); b = mid + 2 Rz(90) (1,0,0) = mid + (0,2,0).
  const std::vector<Eigen::Vector3d> world = WorldPositions(a, 0);
  EXPECT_LT((world[0] - Eigen::Vector3d(0, 2, 0)).norm(), 1e-7);
  EXPECT_LT((world[1] - Eigen::Vector3d(0, 3, 0)).norm(), 1e-7);
  EXPECT_LT((world[2] - Eigen::Vector3d(0, 5, 0)).norm(), 1e-7);
}

TEST(GltfSkeleton, RefusesNonUniformScale) {
  const std::string path = TempDir() + "/nonuniform.gltf";
  WriteText(path, ScaledChain("[1, 2, 1]"));
  Animation a;
  ExpectRefused(ReadGltf(path, &a), path, "non-uniform scale");
}

TEST(GltfSkeleton, RefusesScaleAnimationButAcceptsNearUnitNoise) {
  const std::string big = TempDir() + "/scale_anim.gltf";
  WriteText(big, ScaledChain("[1, 1, 1]", "big"));
  Animation a;
  ExpectRefused(ReadGltf(big, &a), big, "scale changes over time");
  ExpectRefused(ReadGltf(big, &a), big, "node 1 'a' scale");  // the message names the node
  const std::string small = TempDir() + "/scale_noise.gltf";
  WriteText(small, ScaledChain("[1, 1, 1]", "small"));
  const Status s = ReadGltf(small, &a);
  EXPECT_TRUE(s.ok()) << s.message();
}

// Joint "a" is scaled 2 at rest but its animation keys scale 1 (a unit
// conversion put on the node and not into the keys): playback shows the keys,
// a rig to retarget onto is its rest.
TEST(GltfSkeleton, RestScaleOrKeyedScale) {
  GltfText g;
  const int times = g.Floats({0, 1}, "SCALAR", 1, true);
  const int ones = g.Floats({1, 1, 1, 1, 1, 1}, "VEC3", 3);
  const std::string path = TempDir() + "/rest_scale.gltf";
  WriteText(path,
            g.Document("\"nodes\": [{\"name\": \"a\", \"scale\": [2, 2, 2], \"children\": [1]},\n"
                       "  {\"name\": \"b\", \"translation\": [0, 1, 0]}],\n"
                       "\"skins\": [{\"joints\": [0, 1]}],\n"
                       "\"animations\": [{\"samplers\": [" +
                       Sampler(times, ones, "LINEAR") + "], \"channels\": [" + ChannelJson(0, 0, "scale") + "]}]"));
  Animation keyed, rest;
  ASSERT_TRUE(ReadGltf(path, &keyed).ok());
  GltfReadOptions options;
  options.skeleton_from_rest = true;
  ASSERT_TRUE(ReadGltf(path, &rest, nullptr, options).ok());
  EXPECT_NEAR(keyed.skeleton.joints[1].rest_translation.y(), 1.0, 1e-12);
  EXPECT_NEAR(rest.skeleton.joints[1].rest_translation.y(), 2.0, 1e-12);
}

TEST(GltfSkeleton, SiblingJointsGetTheirCommonAncestorAsRoot) {
  // Skin joints l and r hang from "hips", which the skin does not list.
  const std::string path = TempDir() + "/siblings.gltf";
  WriteText(
      path,
      GltfText().Document(
          "\"nodes\": [{\"name\": \"hips\", \"translation\": [0, 1, 0], \"children\": [1, 2]},\n"
          "  {\"name\": \"l\", \"translation\": [0.1, 0, 0]}, {\"name\": \"r\", \"translation\": [-0.1, 0, 0]}],\n"
          "\"skins\": [{\"joints\": [1, 2]}]"));
  Animation a;
  const Status s = ReadGltf(path, &a);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(a.skeleton.num_joints(), 3);
  EXPECT_EQ(a.skeleton.joints[0].name, "hips");
  EXPECT_EQ(a.skeleton.joints[1].parent, 0);
  EXPECT_EQ(a.skeleton.joints[2].parent, 0);
  EXPECT_LT((WorldPositions(a, 0)[2] - Eigen::Vector3d(-0.1, 1, 0)).norm(), 1e-12);
}

TEST(GltfSkeleton, AnimatedAncestorBecomesTheRoot) {
  // "mover" (not in the skin) slides along x from 0 to 2 m over 1 s; baking its
  // rest pose would freeze the character.
  GltfText g;
  const int times = g.Floats({0, 1}, "SCALAR", 1, true);
  const int values = g.Floats({0, 0, 0, 2, 0, 0}, "VEC3", 3);
  const std::string path = TempDir() + "/mover.gltf";
  WriteText(path, g.Document("\"nodes\": [{\"name\": \"mover\", \"children\": [1]},\n"
                             "  {\"name\": \"a\", \"translation\": [0, 1, 0], \"children\": [2]},\n"
                             "  {\"name\": \"b\", \"translation\": [0, 1, 0]}],\n"
                             "\"skins\": [{\"joints\": [1, 2]}],\n"
                             "\"animations\": [{\"samplers\": [" +
                             Sampler(times, values, "LINEAR") + "], \"channels\": [" +
                             ChannelJson(0, 0, "translation") + "]}]"));
  Animation a;
  GltfReadOptions options;
  options.frame_rate = 4;
  const Status s = ReadGltf(path, &a, nullptr, options);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(a.skeleton.num_joints(), 3);
  EXPECT_EQ(a.skeleton.joints[0].name, "mover");
  ASSERT_EQ(a.motion.num_frames, 5);
  EXPECT_LT((WorldPositions(a, 2)[2] - Eigen::Vector3d(1, 2, 0)).norm(), 1e-12);  // t = 0.5 s
}

// ---------------------------------------------------------------------------
// Round trips

Animation SyntheticChain(int frames, double rate) {
  Animation a;
  a.name = "synthetic";
  const char* names[] = {"pelvis", "spine", "neck", "head", "arm"};
  const int parents[] = {-1, 0, 1, 2, 1};
  for (int j = 0; j < 5; ++j) {
    Joint joint;
    joint.name = names[j];
    joint.parent = parents[j];
    joint.type = j == 0 ? JointType::kFree : JointType::kBall;
    joint.rest_translation = j == 0 ? Eigen::Vector3d(0, 0.9, 0) : Eigen::Vector3d(0.05 * (j == 4), 0.2, 0.01 * j);
    joint.rest_rotation = Eigen::Quaterniond(Eigen::AngleAxisd(0.1 * j, Eigen::Vector3d(1, 2, 3).normalized()));
    a.skeleton.joints.push_back(joint);
  }
  a.motion.InitRest(a.skeleton, frames, rate);
  for (int f = 0; f < frames; ++f) {
    const double t = f / rate;
    a.motion.translation(f, 0) = Eigen::Vector3d(0.5 * t, 0.9 + 0.05 * std::sin(6 * t), 0.1 * t);
    a.motion.translation(f, 4) = a.skeleton.joints[4].rest_translation + Eigen::Vector3d(0, 0.01 * t, 0);
    for (int j = 0; j < 5; ++j)
      a.motion.rotation(f, j) = Canonical(
          a.skeleton.joints[j].rest_rotation *
          Eigen::Quaterniond(Eigen::AngleAxisd(0.8 * std::sin(2 * t + j), Eigen::Vector3d(j, 1, 0.5).normalized())));
  }
  return a;
}

void ExpectSameMotion(const Animation& a, const Animation& b, double tolerance) {
  ASSERT_EQ(a.skeleton.num_joints(), b.skeleton.num_joints());
  for (int j = 0; j < a.skeleton.num_joints(); ++j) {
    EXPECT_EQ(a.skeleton.joints[j].name, b.skeleton.joints[j].name);
    EXPECT_EQ(a.skeleton.joints[j].parent, b.skeleton.joints[j].parent);
    EXPECT_LT((a.skeleton.joints[j].rest_translation - b.skeleton.joints[j].rest_translation).norm(), 1e-6);
    EXPECT_LT(AngleBetween(a.skeleton.joints[j].rest_rotation, b.skeleton.joints[j].rest_rotation), 1e-6);
  }
  ASSERT_EQ(a.motion.num_frames, b.motion.num_frames);
  EXPECT_NEAR(a.motion.frame_rate, b.motion.frame_rate, 1e-6 * a.motion.frame_rate);
  double worst = 0;
  for (int f = 0; f < a.motion.num_frames; ++f) {
    const std::vector<Eigen::Vector3d> pa = WorldPositions(a, f), pb = WorldPositions(b, f);
    for (size_t j = 0; j < pa.size(); ++j) worst = std::max(worst, (pa[j] - pb[j]).norm());
  }
  EXPECT_LE(worst, tolerance);
}

void ExpectSameMeshes(const Animation& a, const Animation& b) {
  ASSERT_EQ(a.meshes.size(), b.meshes.size());
  for (size_t m = 0; m < a.meshes.size(); ++m) {
    const SkinnedMesh &x = a.meshes[m], &y = b.meshes[m];
    EXPECT_EQ(x.name, y.name);
    ASSERT_EQ(x.num_vertices(), y.num_vertices());
    EXPECT_EQ(x.indices, y.indices);
    EXPECT_EQ(x.texcoords.size(), y.texcoords.size());
    EXPECT_EQ(x.base_color_image, y.base_color_image);
    EXPECT_EQ(x.base_color_mime, y.base_color_mime);
    EXPECT_EQ(x.base_color_factor, y.base_color_factor);
    double worst_position = 0, worst_weight = 0, worst_normal = 0, worst_ibm = 0;
    int joint_mismatches = 0;
    for (int v = 0; v < x.num_vertices(); ++v) {
      worst_position = std::max(worst_position, double((x.positions[v] - y.positions[v]).norm()));
      if (!x.normals.empty()) worst_normal = std::max(worst_normal, double((x.normals[v] - y.normals[v]).norm()));
      for (int k = 0; k < 4; ++k) {
        worst_weight = std::max(worst_weight, double(std::abs(x.weights[v][k] - y.weights[v][k])));
        if (x.weights[v][k] > 0 && x.joints[v][k] != y.joints[v][k]) ++joint_mismatches;
      }
    }
    for (size_t j = 0; j < x.inverse_bind.size(); ++j)
      worst_ibm = std::max(worst_ibm, (x.inverse_bind[j] - y.inverse_bind[j]).cwiseAbs().maxCoeff());
    EXPECT_EQ(worst_position, 0.0);  // float32 in, float32 out
    EXPECT_LT(worst_normal, 1e-6);
    EXPECT_LT(worst_weight, 1e-6);
    EXPECT_LT(worst_ibm, 1e-6);
    EXPECT_EQ(joint_mismatches, 0);
  }
}

void RoundTrip(const std::string& path, bool binary) {
  Animation first;
  ASSERT_TRUE(ReadGltf(path, &first).ok());
  const std::string out = TempDir() + (binary ? "/round.glb" : "/round.gltf");
  GltfWriteOptions options;
  options.binary = binary;
  const Status w = WriteGltf(out, first, options);
  ASSERT_TRUE(w.ok()) << w.message();
  Animation second;
  GltfInfo info;
  const Status r = ReadGltf(out, &second, &info);
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_EQ(info.generator, "mocap");
  EXPECT_DOUBLE_EQ(info.start_time, 0.0);
  ExpectSameMotion(first, second, 1e-5);
  ExpectSameMeshes(first, second);
}

TEST(GltfRoundTrip, CesiumManGlbKeepsJointWorldPositions) {
  MOCAP_REAL_FILE(path, kCesiumMan);
  RoundTrip(path, true);
}

TEST(GltfRoundTrip, RiggedFigureGlbKeepsJointWorldPositions) {
  MOCAP_REAL_FILE(path, kRiggedFigure);
  RoundTrip(path, true);
}

TEST(GltfRoundTrip, RiggedFigureTextGltfKeepsJointWorldPositions) {
  MOCAP_REAL_FILE(path, kRiggedFigure);
  RoundTrip(path, false);
}

TEST(GltfRoundTrip, SkeletonOnlyAnimationIsReadBackAsNodeTree) {
  for (double rate : {30.0, 29.97}) {
    const Animation a = SyntheticChain(40, rate);
    ASSERT_TRUE(a.Validate().ok());
    const std::string out = TempDir() + "/chain.glb";
    ASSERT_TRUE(WriteGltf(out, a).ok());
    Animation b;
    GltfInfo info;
    const Status s = ReadGltf(out, &b, &info);
    ASSERT_TRUE(s.ok()) << s.message();
    EXPECT_EQ(info.num_skins, 0);
    EXPECT_EQ(info.num_meshes, 0);
    EXPECT_EQ(b.name, "synthetic");
    EXPECT_EQ(b.skeleton.joints[0].type, JointType::kFree);
    ExpectSameMotion(a, b, 1e-5);
    // Quaternions come back canonical (w >= 0) and unit.
    for (const Eigen::Quaterniond& q : b.motion.rotations) {
      EXPECT_GE(q.w(), 0.0);
      EXPECT_NEAR(q.norm(), 1.0, 1e-9);
    }
  }
}

SkinnedMesh Triangle(const std::string& name, int num_joints, const Eigen::Vector3d& bind_offset) {
  SkinnedMesh mesh;
  mesh.name = name;
  mesh.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  mesh.normals = {{0, 0, 1}, {0, 0, 2}, {0, 0, 1}};  // one not unit: the writer normalizes it
  mesh.texcoords = {{0, 0}, {1, 0}, {0, 1}};
  mesh.joints = {{0, 0, 0, 0}, {1, 0, 0, 0}, {2, 1, 0, 0}};
  mesh.weights = {{1, 0, 0, 0}, {1, 0, 0, 0}, {0.5f, 0.5f, 0, 0}};
  mesh.indices = {0, 1, 2};
  mesh.inverse_bind.assign(num_joints, Eigen::Matrix4d::Identity());
  for (Eigen::Matrix4d& m : mesh.inverse_bind) m.topRightCorner<3, 1>() = bind_offset;
  return mesh;
}

TEST(GltfRoundTrip, MeshesWithTheirOwnBindsKeepThem) {
  Animation a = SyntheticChain(5, 30);
  a.meshes.push_back(Triangle("one", a.skeleton.num_joints(), Eigen::Vector3d::Zero()));
  a.meshes.push_back(Triangle("two", a.skeleton.num_joints(), Eigen::Vector3d(0, -1, 0)));
  a.meshes.push_back(Triangle("three", a.skeleton.num_joints(), Eigen::Vector3d::Zero()));
  const std::string out = TempDir() + "/meshes.glb";
  ASSERT_TRUE(WriteGltf(out, a).ok());
  Animation b;
  GltfInfo info;
  const Status s = ReadGltf(out, &b, &info);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(info.num_skins, 2);  // "one" and "three" are bound alike
  a.meshes[0].normals[1] = {0, 0, 1};
  a.meshes[1].normals[1] = {0, 0, 1};
  a.meshes[2].normals[1] = {0, 0, 1};
  ExpectSameMeshes(a, b);
  ExpectSameMotion(a, b, 1e-5);
}

// A file's own motion written back into its own node tree (CesiumMan's Z_UP and
// Armature matrices, the scaled armature's 0.01, the socket nodes' 0.5): the
// joints come back where they were, the nodes are the file's.
TEST(GltfRoundTrip, IntoSourceKeepsTheNodeTreeAndTheMotion) {
  const std::string dir = TempDir();
  for (const std::string& path : {RealFile(kCesiumMan), Character("scaled_armature"), Character("leaf_joints")}) {
    SCOPED_TRACE(path);
    Animation a, b;
    GltfInfo info, info_b;
    ASSERT_TRUE(ReadGltf(path, &a, &info).ok());
    const std::string out = dir + "/" + std::filesystem::path(path).stem().string() + "_into.glb";
    const Status w = WriteGltfIntoSource(path, info, a.motion, "again", out);
    ASSERT_TRUE(w.ok()) << w.message();
    ASSERT_TRUE(ReadGltf(out, &b, &info_b).ok());
    EXPECT_EQ(info_b.num_nodes, info.num_nodes);
    EXPECT_EQ(info_b.num_meshes, info.num_meshes);
    EXPECT_EQ(info_b.num_animations, 1);
    ASSERT_EQ(b.skeleton.num_joints(), a.skeleton.num_joints());
    ASSERT_EQ(b.motion.num_frames, a.motion.num_frames);
    double worst = 0;
    for (int f = 0; f < a.motion.num_frames; ++f) {
      const auto pa = WorldPositions(a, f), pb = WorldPositions(b, f);
      for (int j = 0; j < a.skeleton.num_joints(); ++j) worst = std::max(worst, (pa[j] - pb[j]).norm());
    }
    EXPECT_LT(worst, 1e-5);
    ASSERT_EQ(b.meshes.size(), a.meshes.size());
    EXPECT_EQ(b.meshes[0].base_color_image, a.meshes[0].base_color_image);
  }
  // A motion of another skeleton is refused, and nothing is written.
  Animation a;
  GltfInfo info;
  ASSERT_TRUE(ReadGltf(RealFile(kRiggedFigure), &a, &info).ok());
  Motion other;
  other.InitRest(SyntheticChain(3, 30).skeleton, 2, 30);
  const std::string out = dir + "/refused.glb";
  EXPECT_FALSE(WriteGltfIntoSource(RealFile(kRiggedFigure), info, other, "x", out).ok());
  EXPECT_FALSE(std::filesystem::exists(out));
}

TEST(GltfWrite, RefusesInvalidAnimationAndLeavesNoFile) {
  Animation a = SyntheticChain(3, 30);
  a.motion.rotations[4].coeffs() *= 2;  // not unit
  const std::string out = TempDir() + "/bad.glb";
  ExpectRefused(WriteGltf(out, a), out, "unit quaternion");
  EXPECT_FALSE(std::filesystem::exists(out));
}

// ---------------------------------------------------------------------------
// Bad input: each a one-line refusal naming the file, never a crash

// A small valid GLB (skeleton, motion, one skinned triangle) to corrupt.
std::vector<uint8_t> SmallGlb(const std::string& dir) {
  Animation a = SyntheticChain(4, 30);
  SkinnedMesh mesh;
  mesh.name = "tri";
  mesh.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  mesh.joints = {{0, 0, 0, 0}, {1, 0, 0, 0}, {2, 1, 0, 0}};
  mesh.weights = {{1, 0, 0, 0}, {1, 0, 0, 0}, {0.5f, 0.5f, 0, 0}};
  mesh.indices = {0, 1, 2};
  mesh.inverse_bind.assign(a.skeleton.num_joints(), Eigen::Matrix4d::Identity());
  a.meshes.push_back(mesh);
  const std::string path = dir + "/small.glb";
  EXPECT_TRUE(WriteGltf(path, a).ok());
  return ReadBytes(path);
}

void PutU32(std::vector<uint8_t>* bytes, size_t at, uint32_t v) {
  for (int i = 0; i < 4; ++i) (*bytes)[at + i] = static_cast<uint8_t>(v >> (8 * i));
}
uint32_t GetU32(const std::vector<uint8_t>& bytes, size_t at) {
  uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= uint32_t(bytes[at + i]) << (8 * i);
  return v;
}

TEST(GltfBadInput, SmallGlbIsValidToStartWith) {
  const std::string dir = TempDir();
  const std::vector<uint8_t> glb = SmallGlb(dir);
  Animation a;
  const Status s = ReadGltf(dir + "/small.glb", &a);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(a.meshes.size(), 1u);
}

TEST(GltfBadInput, WrongMagicAndVersion) {
  const std::string dir = TempDir();
  std::vector<uint8_t> glb = SmallGlb(dir);
  const std::string path = dir + "/magic.glb";
  glb[0] = 'x';
  WriteBytes(path, glb, glb.size());
  Animation a;
  ExpectRefused(ReadGltf(path, &a), path, "magic");
  glb[0] = 'g';
  PutU32(&glb, 4, 1);
  WriteBytes(path, glb, glb.size());
  ExpectRefused(ReadGltf(path, &a), path, "version 1");
}

TEST(GltfBadInput, BadChunkLengths) {
  const std::string dir = TempDir();
  const std::vector<uint8_t> good = SmallGlb(dir);
  const std::string path = dir + "/chunks.glb";
  Animation a;
  const uint32_t json_length = GetU32(good, 12);
  for (uint32_t lie : {json_length + 4000u, 0xFFFFFFF0u, 0u}) {  // 0: no JSON
    std::vector<uint8_t> glb = good;
    PutU32(&glb, 12, lie);
    WriteBytes(path, glb, glb.size());
    ExpectRefused(ReadGltf(path, &a), path, "chunk");
  }
  // A JSON length that lands the BIN chunk header inside the JSON text.
  std::vector<uint8_t> glb = good;
  PutU32(&glb, 12, json_length - 8);
  WriteBytes(path, glb, glb.size());
  ExpectRefused(ReadGltf(path, &a), path);
  // BIN chunk longer than the file.
  glb = good;
  PutU32(&glb, 20 + json_length, GetU32(good, 20 + json_length) + 64);
  WriteBytes(path, glb, glb.size());
  ExpectRefused(ReadGltf(path, &a), path, "chunk length");
  // Total length in the header larger than the file.
  glb = good;
  PutU32(&glb, 8, static_cast<uint32_t>(good.size()) + 1);
  WriteBytes(path, glb, glb.size());
  ExpectRefused(ReadGltf(path, &a), path, "truncated");
}

TEST(GltfBadInput, TruncatedGlbAtEveryLength) {
  const std::string dir = TempDir();
  const std::vector<uint8_t> good = SmallGlb(dir);
  Animation a;
  for (size_t n = 0; n < good.size(); ++n) {
    // As cut, and with the header's length patched to the cut, so the cut is
    // found by the chunk, JSON and accessor checks rather than the header.
    for (bool patch : {false, true}) {
      // A new file each time: rewriting one file in place costs ms per write on ext4.
      const std::string path = dir + "/cut" + std::to_string(n) + (patch ? "p" : "") + ".glb";
      std::vector<uint8_t> glb = good;
      if (patch && n >= 12) PutU32(&glb, 8, static_cast<uint32_t>(n));
      WriteBytes(path, glb, n);
      const Status s = ReadGltf(path, &a);
      ASSERT_FALSE(s.ok()) << "accepted a GLB cut to " << n << " of " << good.size() << " bytes";
      ASSERT_EQ(s.message().rfind(path + ": ", 0), 0u) << s.message();
      ASSERT_EQ(s.message().find('\n'), std::string::npos) << s.message();
      std::filesystem::remove(path);
    }
  }
}

TEST(GltfBadInput, TruncatedTextGltfAtManyLengths) {
  const std::string dir = TempDir();
  const std::string text = SamplingFixture();
  Animation a;
  for (size_t n = 0; n + 1 < text.size(); n += 3) {  // the last byte is a newline
    const std::string path = dir + "/cut" + std::to_string(n) + ".gltf";
    WriteText(path, text.substr(0, n));
    const Status s = ReadGltf(path, &a);
    ASSERT_FALSE(s.ok()) << "accepted a .gltf cut to " << n << " bytes";
    ASSERT_EQ(s.message().rfind(path + ": ", 0), 0u) << s.message();
    ASSERT_EQ(s.message().find('\n'), std::string::npos) << s.message();
    std::filesystem::remove(path);
  }
}

// The sampling fixture with one part of it replaced.
std::string Corrupted(const std::string& from, const std::string& to) {
  std::string text = SamplingFixture();
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

TEST(GltfBadInput, AccessorPastItsBufferView) {
  // Accessor 2 (hips translation, 3 VEC3) claims 300 elements.
  const std::string path = TempDir() + "/accessor.gltf";
  WriteText(path, Corrupted("\"count\": 3, \"type\": \"VEC3\"", "\"count\": 300, \"type\": \"VEC3\""));
  Animation a;
  ExpectRefused(ReadGltf(path, &a), path, "run past the end of bufferView");
}

TEST(GltfBadInput, BufferViewPastItsBuffer) {
  const std::string path = TempDir() + "/view.gltf";
  WriteText(path, Corrupted("\"byteOffset\": 0, \"byteLength\": 12}", "\"byteOffset\": 0, \"byteLength\": 100000}"));
  Animation a;
  ExpectRefused(ReadGltf(path, &a), path);
}

TEST(GltfBadInput, NanInRotationKey) {
  GltfText g;
  const int times = g.Floats({0, 1}, "SCALAR", 1, true);
  const int values = g.Floats({0, 0, 0, 1, 0, std::nanf(""), 0, 1}, "VEC4", 4);
  const std::string path = TempDir() + "/nan.gltf";
  WriteText(path, g.Document("\"nodes\": [{\"name\": \"root\"}],\n\"animations\": [{\"samplers\": [" +
                             Sampler(times, values, "LINEAR") + "], \"channels\": [" + ChannelJson(0, 0, "rotation") +
                             "]}]"));
  Animation a;
  ExpectRefused(ReadGltf(path, &a), path, "key 1 is not finite");
}

TEST(GltfBadInput, SkinReferencingMissingNode) {
  const std::string path = TempDir() + "/skin.gltf";
  std::string text = ScaledChain("[1, 1, 1]");
  text.replace(text.find("\"joints\": [3, 1]"), 16, "\"joints\": [3, 9]");
  WriteText(path, text);
  Animation a;
  ExpectRefused(ReadGltf(path, &a), path, "refers to node 9, which does not exist");
}

// The skin's joint "b" hangs in a second tree that the scene does not show.
TEST(GltfBadInput, SkinJointOutsideTheScene) {
  GltfText g;
  const int pos = g.Floats({0, 0, 0, 1, 0, 0, 0, 1, 0}, "VEC3", 3, true);
  const int joints = g.U16({0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0}, "VEC4", 4);
  const int weights = g.Floats({1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0}, "VEC4", 4);
  const std::string path = TempDir() + "/outside.gltf";
  WriteText(path, g.Document("\"scene\": 0, \"scenes\": [{\"nodes\": [0, 1]}],\n"
                             "\"nodes\": [{\"name\": \"a\"}, {\"name\": \"body\", \"mesh\": 0, \"skin\": 0},\n"
                             "  {\"name\": \"b\", \"translation\": [0, 1, 0]}],\n"
                             "\"skins\": [{\"joints\": [0, 2]}],\n"
                             "\"meshes\": [{\"primitives\": [{\"attributes\": {\"POSITION\": " +
                             std::to_string(pos) + ", \"JOINTS_0\": " + std::to_string(joints) +
                             ", \"WEIGHTS_0\": " + std::to_string(weights) + "}}]}]"));
  Animation a;
  ExpectRefused(ReadGltf(path, &a), path, "node 2 'b') is not in the scene");
}

TEST(GltfBadInput, NodeCycle) {
  const std::string path = TempDir() + "/cycle.gltf";
  std::string text = ScaledChain("[1, 1, 1]");
  text.replace(text.find("\"translation\": [1, 0, 0]}"), 25, "\"translation\": [1, 0, 0], \"children\": [1]}");
  WriteText(path, text);
  Animation a;
  ExpectRefused(ReadGltf(path, &a), path, "more than one parent");
  // A loop in which every node has one parent.
  const std::string loop = TempDir() + "/loop.gltf";
  WriteText(loop, GltfText().Document("\"nodes\": [{\"name\": \"p\", \"children\": [1]}, "
                                      "{\"name\": \"q\", \"children\": [0]}], \"skins\": [{\"joints\": [0, 1]}]"));
  ExpectRefused(ReadGltf(loop, &a), loop, "cycle");
}

TEST(GltfBadInput, EmptyNotJsonAndMissingFiles) {
  const std::string dir = TempDir();
  Animation a;
  WriteText(dir + "/empty.gltf", "");
  ExpectRefused(ReadGltf(dir + "/empty.gltf", &a), dir + "/empty.gltf", "empty");
  WriteText(dir + "/text.gltf", "this is not JSON");
  ExpectRefused(ReadGltf(dir + "/text.gltf", &a), dir + "/text.gltf", "glTF JSON");
  WriteText(dir + "/text.glb", "this is not a GLB at all");
  ExpectRefused(ReadGltf(dir + "/text.glb", &a), dir + "/text.glb", "magic");
  EXPECT_FALSE(ReadGltf(dir + "/absent.glb", &a).ok());
}

TEST(GltfBadInput, NoSkinAndNoAnimation) {
  const std::string path = TempDir() + "/static.gltf";
  GltfText g;
  g.Floats({0}, "SCALAR", 1);
  WriteText(path, g.Document("\"nodes\": [{\"name\": \"lonely\"}]"));
  Animation a;
  ExpectRefused(ReadGltf(path, &a), path, "nothing to read as a skeleton");
}

// ---------------------------------------------------------------------------
// The Khronos validator on what we write (tests/tools, `npm ci` there)

// Runs tests/tools/validate_gltf.mjs; returns its exit status and fills the counts.
int Validate(const std::string& file, int* errors, int* warnings, std::string* report) {
  const std::string out = file + ".report.json";
  const std::string command =
      "node '" + SourceFile("tests/tools/validate_gltf.mjs") + "' '" + file + "' > '" + out + "' 2>&1";
  const int status = std::system(command.c_str());
  std::ifstream in(out);
  std::stringstream text;
  text << in.rdbuf();
  *report = text.str();
  std::smatch m;
  *errors = *warnings = -1;
  if (std::regex_search(*report, m, std::regex("\"numErrors\": (\\d+)"))) *errors = std::stoi(m[1]);
  if (std::regex_search(*report, m, std::regex("\"numWarnings\": (\\d+)"))) *warnings = std::stoi(m[1]);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

#define MOCAP_VALIDATOR_OR_SKIP()                                                                   \
  if (std::system("node --version > /dev/null 2>&1") != 0) GTEST_SKIP() << "node is not installed"; \
  if (!std::filesystem::exists(SourceFile("tests/tools/node_modules/gltf-validator")))              \
  GTEST_SKIP() << "gltf-validator absent: run `npm ci` in tests/tools"

void ExpectValidatorClean(const std::string& file) {
  int errors = 0, warnings = 0;
  std::string report;
  EXPECT_EQ(Validate(file, &errors, &warnings, &report), 0) << report;
  EXPECT_EQ(errors, 0) << report;
  EXPECT_EQ(warnings, 0) << report;
}

TEST(GltfValidator, RejectsABrokenFile) {
  // The runner itself must be able to fail: a node rotation that is not unit.
  MOCAP_VALIDATOR_OR_SKIP();
  const std::string path = TempDir() + "/broken.gltf";
  WriteText(path, "{\"asset\": {\"version\": \"2.0\"}, \"nodes\": [{\"rotation\": [0, 0, 0, 2]}]}");
  int errors = 0, warnings = 0;
  std::string report;
  EXPECT_EQ(Validate(path, &errors, &warnings, &report), 1) << report;
  EXPECT_GT(errors, 0) << report;
}

TEST(GltfValidator, CesiumManAsWeWriteIt) {
  MOCAP_VALIDATOR_OR_SKIP();
  MOCAP_REAL_FILE(path, kCesiumMan);
  Animation a;
  ASSERT_TRUE(ReadGltf(path, &a).ok());
  const std::string out = TempDir() + "/cesium.glb";
  ASSERT_TRUE(WriteGltf(out, a).ok());
  ExpectValidatorClean(out);
}

TEST(GltfValidator, RiggedFigureAsWeWriteIt) {
  MOCAP_VALIDATOR_OR_SKIP();
  MOCAP_REAL_FILE(path, kRiggedFigure);
  Animation a;
  ASSERT_TRUE(ReadGltf(path, &a).ok());
  const std::string out = TempDir() + "/rigged.glb";
  ASSERT_TRUE(WriteGltf(out, a).ok());
  ExpectValidatorClean(out);
}

// CesiumMan dressed up as character exporters write them, by tinygltf: its
// JPEG also as normal, occlusion, emissive and metallic-roughness maps (one
// image, four uses), a clamped sampler, MASK alpha, double-sided, an emissive
// factor, and two morph targets with names and default weights.
std::string DressedCesiumMan(const std::string& dir) {
  tinygltf::Model model;
  tinygltf::TinyGLTF io;
  io.SetImageLoader([](tinygltf::Image*, const int, std::string*, std::string*, int, int, const unsigned char*, int,
                       void*) { return true; },
                    nullptr);  // keep the JPEG bytes as they are
  std::string err, warn;
  EXPECT_TRUE(io.LoadBinaryFromFile(&model, &err, &warn, RealFile(kCesiumMan))) << err;
  tinygltf::Material& m = model.materials[0];
  m.normalTexture.index = m.occlusionTexture.index = m.emissiveTexture.index = 0;
  m.pbrMetallicRoughness.metallicRoughnessTexture.index = 0;
  m.normalTexture.scale = 0.5;
  m.occlusionTexture.strength = 0.25;
  m.emissiveFactor = {0.1, 0.2, 0.3};
  m.alphaMode = "MASK";
  m.alphaCutoff = 0.3;
  m.doubleSided = true;
  m.pbrMetallicRoughness.metallicFactor = 0.4;
  m.pbrMetallicRoughness.roughnessFactor = 0.6;
  model.samplers[model.textures[0].sampler].wrapS = TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE;
  tinygltf::Primitive& prim = model.meshes[0].primitives[0];
  const size_t n = model.accessors[prim.attributes.at("POSITION")].count;
  std::vector<unsigned char>& bin = model.buffers[0].data;
  for (int t = 0; t < 2; ++t) {
    std::vector<float> deltas(3 * n, 0.0f);
    for (size_t v = 0; v < n; v += 2) deltas[3 * v + t] = 0.01f * (t + 1);  // every other vertex, along x or y
    tinygltf::BufferView view;
    view.buffer = 0;
    view.byteOffset = bin.size();
    view.byteLength = deltas.size() * 4;
    const auto* bytes = reinterpret_cast<const unsigned char*>(deltas.data());
    bin.insert(bin.end(), bytes, bytes + view.byteLength);
    model.bufferViews.push_back(view);
    tinygltf::Accessor acc;
    acc.bufferView = static_cast<int>(model.bufferViews.size()) - 1;
    acc.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
    acc.type = TINYGLTF_TYPE_VEC3;
    acc.count = n;
    acc.minValues = {0, 0, 0};
    acc.maxValues = {t == 0 ? 0.01 : 0.0, t == 1 ? 0.02 : 0.0, 0};
    model.accessors.push_back(acc);
    prim.targets.push_back({{"POSITION", static_cast<int>(model.accessors.size()) - 1}});
  }
  {  // A normal map wants tangents: any unit vector across the normal, w = 1.
    const std::vector<double> normals = [&] {
      RawGltf raw;
      raw.model = model;
      return raw.Values(prim.attributes.at("NORMAL"));
    }();
    std::vector<float> tangents(4 * n);
    for (size_t v = 0; v < n; ++v) {
      const Eigen::Vector3d nv(&normals[3 * v]);
      const Eigen::Vector3d t = nv.unitOrthogonal();
      for (int c = 0; c < 3; ++c) tangents[4 * v + c] = static_cast<float>(t[c]);
      tangents[4 * v + 3] = 1.0f;
    }
    tinygltf::BufferView view;
    view.buffer = 0;
    view.byteOffset = bin.size();
    view.byteLength = tangents.size() * 4;
    const auto* bytes = reinterpret_cast<const unsigned char*>(tangents.data());
    bin.insert(bin.end(), bytes, bytes + view.byteLength);
    model.bufferViews.push_back(view);
    tinygltf::Accessor acc;
    acc.bufferView = static_cast<int>(model.bufferViews.size()) - 1;
    acc.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
    acc.type = TINYGLTF_TYPE_VEC4;
    acc.count = n;
    model.accessors.push_back(acc);
    prim.attributes["TANGENT"] = static_cast<int>(model.accessors.size()) - 1;
  }
  model.meshes[0].weights = {0.0, 0.75};
  tinygltf::Value::Object extras;
  extras["targetNames"] = tinygltf::Value(
      tinygltf::Value::Array{tinygltf::Value(std::string("smile")), tinygltf::Value(std::string("blink"))});
  model.meshes[0].extras = tinygltf::Value(extras);
  const std::string path = dir + "/dressed.glb";
  EXPECT_TRUE(io.WriteGltfSceneToFile(&model, path, true, true, false, true));
  return path;
}

void ExpectDressed(const SkinnedMesh& m, const std::string& what) {
  SCOPED_TRACE(what);
  EXPECT_FALSE(m.base_color_image.empty());
  for (const SkinnedMesh::Texture* t : {&m.normal, &m.occlusion, &m.emissive, &m.metallic_roughness}) {
    EXPECT_EQ(t->image, m.base_color_image);
    EXPECT_EQ(t->mime, "image/jpeg");
    EXPECT_EQ(t->wrap_s, TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE);
  }
  EXPECT_EQ(m.base_color_sampler.wrap_s, TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE);
  EXPECT_FLOAT_EQ(m.normal.scale, 0.5f);
  EXPECT_FLOAT_EQ(m.occlusion.scale, 0.25f);
  EXPECT_FLOAT_EQ(m.emissive_factor[2], 0.3f);
  EXPECT_EQ(m.alpha_mode, "MASK");
  EXPECT_FLOAT_EQ(m.alpha_cutoff, 0.3f);
  EXPECT_TRUE(m.double_sided);
  EXPECT_FLOAT_EQ(m.metallic_factor, 0.4f);
  EXPECT_FLOAT_EQ(m.roughness_factor, 0.6f);
  EXPECT_EQ(m.material_name, "Cesium_Man-effect");
  ASSERT_EQ(m.tangents.size(), static_cast<size_t>(m.num_vertices()));
  for (int v = 0; v < m.num_vertices(); v += 97) {
    EXPECT_NEAR(m.tangents[v].head<3>().norm(), 1.0, 1e-5);
    EXPECT_NEAR(m.tangents[v].head<3>().dot(m.normals[v]), 0.0, 1e-4) << "tangents move with the normals";
    EXPECT_EQ(m.tangents[v][3], 1.0f);
  }
  ASSERT_EQ(m.morph_targets.size(), 2u);
  EXPECT_EQ(m.morph_targets[0].name, "smile");
  EXPECT_EQ(m.morph_targets[1].name, "blink");
  ASSERT_EQ(m.morph_weights.size(), 2u);
  EXPECT_FLOAT_EQ(m.morph_weights[1], 0.75f);
  // The deltas are directions: moved with the mesh into the world, their lengths stay.
  for (int t = 0; t < 2; ++t) {
    ASSERT_EQ(m.morph_targets[t].position_deltas.size(), static_cast<size_t>(m.num_vertices()));
    EXPECT_NEAR(m.morph_targets[t].position_deltas[0].norm(), 0.01 * (t + 1), 1e-7);
    EXPECT_NEAR(m.morph_targets[t].position_deltas[1].norm(), 0.0, 1e-9);
  }
}

TEST(GltfMaterials, TexturesMaterialAndMorphTargetsPassThrough) {
  const std::string dir = TempDir();
  const std::string path = DressedCesiumMan(dir);
  Animation a;
  Status s = ReadGltf(path, &a);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(a.meshes.size(), 1u);
  ExpectDressed(a.meshes[0], "read");
  const std::string out = dir + "/dressed_out.glb";
  ASSERT_TRUE(WriteGltf(out, a).ok());
  Animation b;
  s = ReadGltf(out, &b);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(b.meshes.size(), 1u);
  ExpectDressed(b.meshes[0], "written and read back");
  RawGltf raw;
  ASSERT_TRUE(raw.Load(out));
  EXPECT_EQ(raw.model.images.size(), 1u) << "one image however many maps use it";
  EXPECT_EQ(raw.model.textures.size(), 1u);
  if (std::system("node --version > /dev/null 2>&1") == 0 &&
      std::filesystem::exists(SourceFile("tests/tools/node_modules/gltf-validator")))
    ExpectValidatorClean(out);
}

TEST(GltfValidator, SkeletonOnlyAnimationGlbAndText) {
  MOCAP_VALIDATOR_OR_SKIP();
  const std::string dir = TempDir();
  for (int frames : {40, 1}) {
    const Animation a = SyntheticChain(frames, 30);
    ASSERT_TRUE(WriteGltf(dir + "/chain.glb", a).ok());
    ExpectValidatorClean(dir + "/chain.glb");
    GltfWriteOptions text;
    text.binary = false;
    ASSERT_TRUE(WriteGltf(dir + "/chain.gltf", a, text).ok());
    ExpectValidatorClean(dir + "/chain.gltf");
  }
  SmallGlb(dir);
  ExpectValidatorClean(dir + "/small.glb");
  Animation a = SyntheticChain(5, 30);
  a.meshes.push_back(Triangle("one", a.skeleton.num_joints(), Eigen::Vector3d::Zero()));
  a.meshes.push_back(Triangle("two", a.skeleton.num_joints(), Eigen::Vector3d(0, -1, 0)));
  ASSERT_TRUE(WriteGltf(dir + "/meshes.glb", a).ok());
  ExpectValidatorClean(dir + "/meshes.glb");
}

}  // namespace
}  // namespace mocap
