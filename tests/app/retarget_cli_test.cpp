// `mocap rig` and `mocap retarget` end to end: presets written and valid for the
// Khronos validator, the CMU walk retargeted with report.json, bad inputs
// refused with exit 2 and one line, the result opened by Blender.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "data/formats.h"
#include "data/gltf.h"
#include "data/kinematics.h"
#include "data/procedural_body.h"
#include "retarget/retarget.h"
#include "tests/support/cli_runner.h"
#include "tests/support/foot_plants.h"
#include "tests/support/test_paths.h"

namespace mocap {
namespace {

using testing::RunMocap;
using testing::SourceFile;
using testing::TempDir;

std::string Clip() {
  const std::string shared = testing::RealFile("bvh/cmu_131_01_start_walk_stop.bvh");
  return shared.empty() ? SourceFile("data/assets/cmu_131_01_start_walk_stop.bvh") : shared;
}

bool OneLine(const std::string& s) { return !s.empty() && s.find('\n') == s.size() - 1; }

// tests/tools/validate_gltf.mjs: exit status, errors and warnings.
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

bool HaveValidator() {
  return std::system("node --version > /dev/null 2>&1") == 0 &&
         std::filesystem::exists(SourceFile("tests/tools/node_modules/gltf-validator"));
}

TEST(RigCli, RefusesBadPresetsAndHeights) {
  const std::string dir = TempDir();
  auto r = RunMocap({"rig", "--preset", "giant", "--out", dir + "/g.glb"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(OneLine(r.err)) << r.err;
  r = RunMocap({"rig", "--preset", "tall", "--height", "-1", "--out", dir + "/t.glb"});
  EXPECT_EQ(r.exit_code, 2);
  r = RunMocap({"rig", "--preset", "tall", "--out", dir + "/t.txt"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_FALSE(std::filesystem::exists(dir + "/g.glb"));
}

TEST(RigCli, EveryPresetIsASkinnedValidGlbOfItsHeight) {
  const std::string dir = TempDir();
  for (const std::string name : {"tall", "child", "stocky", "longarms", "pman"}) {
    const std::string path = dir + "/" + name + ".glb";
    const auto r = RunMocap({"rig", "--preset", name, "--height", "1.5", "--out", path});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    Animation a;
    ASSERT_TRUE(ReadGltf(path, &a).ok());
    ASSERT_FALSE(a.meshes.empty()) << name;
    float lo = 1e9f, hi = -1e9f;
    for (const auto& v : a.meshes[0].positions) lo = std::min(lo, v.y()), hi = std::max(hi, v.y());
    EXPECT_NEAR(lo, 0.0, 1e-3) << name << ": the skin stands on the floor";
    EXPECT_GT(hi, 1.4) << name;
    EXPECT_LT(hi, 1.7) << name;
    if (HaveValidator()) {
      int errors = 0, warnings = 0;
      std::string report;
      EXPECT_EQ(Validate(path, &errors, &warnings, &report), 0) << report;
      EXPECT_EQ(errors, 0) << report;
      EXPECT_EQ(warnings, 0) << report;
    }
  }
}

TEST(RetargetCli, RefusesBadInputsWithOneLine) {
  const std::string dir = TempDir();
  ASSERT_EQ(RunMocap({"rig", "--preset", "stocky", "--out", dir + "/stocky.glb"}).exit_code, 0);
  // Missing motion, missing rig.
  auto r = RunMocap({"retarget", dir + "/none.bvh", "--to", dir + "/stocky.glb", "--out", dir + "/o.glb"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(OneLine(r.err)) << r.err;
  r = RunMocap({"retarget", Clip(), "--to", dir + "/none.glb", "--out", dir + "/o.glb"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(OneLine(r.err)) << r.err;
  // A rig without a skin: the clip itself as GLB.
  ASSERT_EQ(RunMocap({"convert", Clip(), dir + "/bare.glb"}).exit_code, 0);
  r = RunMocap({"retarget", Clip(), "--to", dir + "/bare.glb", "--out", dir + "/o.glb"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("skin"), std::string::npos) << r.err;
  // A rig nothing maps onto: a skinned tentacle.
  Animation tentacle;
  for (int i = 0; i < 4; ++i) {
    Joint j;
    j.name = "segment" + std::to_string(i);
    j.parent = i - 1;
    j.type = i == 0 ? JointType::kFree : JointType::kBall;
    j.rest_translation = Eigen::Vector3d(0, i == 0 ? 0.2 : 0.3, 0);
    tentacle.skeleton.joints.push_back(j);
  }
  tentacle.motion.InitRest(tentacle.skeleton, 1, 30);
  SkinnedMesh mesh;
  ASSERT_TRUE(BuildProceduralBody(tentacle.skeleton, ProceduralBodyOptions(), &mesh).ok());
  tentacle.meshes.push_back(mesh);
  ASSERT_TRUE(WriteGltf(dir + "/tentacle.glb", tentacle).ok());
  r = RunMocap({"retarget", Clip(), "--to", dir + "/tentacle.glb", "--out", dir + "/o.glb"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(OneLine(r.err)) << r.err;
  // A rig with no humanoid chain: a four-legged one (names that say nothing, every paw on the floor).
  Animation quadruped;
  auto add = [&](int parent, const Eigen::Vector3d& world) {
    Joint j;
    j.name = "bone_" + std::to_string(quadruped.skeleton.joints.size());
    j.parent = parent;
    j.type = parent < 0 ? JointType::kFree : JointType::kBall;
    Eigen::Vector3d at = Eigen::Vector3d::Zero();
    for (int p = parent; p >= 0; p = quadruped.skeleton.joints[p].parent)
      at += quadruped.skeleton.joints[p].rest_translation;
    j.rest_translation = world - at;
    quadruped.skeleton.joints.push_back(j);
    return static_cast<int>(quadruped.skeleton.joints.size()) - 1;
  };
  const int hips = add(-1, {0, 0.6, -0.4});
  const int chest = add(add(hips, {0, 0.62, 0.0}), {0, 0.62, 0.4});
  add(add(chest, {0, 0.75, 0.55}), {0, 0.85, 0.7});
  for (double x : {0.15, -0.15})
    for (int top : {hips, chest}) {
      const double z = top == hips ? -0.4 : 0.4;
      add(add(add(add(top, {x, 0.55, z}), {x, 0.3, z + 0.03}), {x, 0.05, z}), {x, 0.0, z + 0.06});
    }
  quadruped.motion.InitRest(quadruped.skeleton, 1, 30);
  SkinnedMesh fur;
  ASSERT_TRUE(BuildProceduralBody(quadruped.skeleton, ProceduralBodyOptions(), &fur).ok());
  quadruped.meshes.push_back(fur);
  ASSERT_TRUE(WriteGltf(dir + "/quadruped.glb", quadruped).ok());
  r = RunMocap({"retarget", Clip(), "--to", dir + "/quadruped.glb", "--out", dir + "/o.glb"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(OneLine(r.err)) << r.err;
  EXPECT_NE(r.err.find("no humanoid chain"), std::string::npos) << r.err;
  // A bad map file.
  std::ofstream(dir + "/map.json") << "{\"hips\": 3}";
  r = RunMocap({"retarget", Clip(), "--to", dir + "/stocky.glb", "--map", dir + "/map.json", "--out", dir + "/o.glb"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(OneLine(r.err)) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir + "/o.glb"));
}

TEST(RetargetCli, WalkOntoPresetWritesMeshAnimationAndReport) {
  const std::string dir = TempDir();
  ASSERT_EQ(RunMocap({"rig", "--preset", "longarms", "--out", dir + "/longarms.glb"}).exit_code, 0);
  // The map override: leave the head at rest.
  std::ofstream(dir + "/map.json") << "{\"head\": null}";
  const auto r = RunMocap({"retarget", Clip(), "--to", dir + "/longarms.glb", "--map", dir + "/map.json", "--out",
                           dir + "/walk_longarms.glb"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  Animation a;
  ASSERT_TRUE(ReadGltf(dir + "/walk_longarms.glb", &a).ok());
  EXPECT_EQ(a.motion.num_frames, 994);
  EXPECT_FALSE(a.meshes.empty());
  std::ifstream in(dir + "/report.json");
  const nlohmann::json report = nlohmann::json::parse(in, nullptr, false);
  ASSERT_FALSE(report.is_discarded());
  nlohmann::json stage;
  for (const auto& s : report["stages"])
    if (s["stage"] == "retarget") stage = s;
  ASSERT_TRUE(stage.is_object());
  EXPECT_EQ(stage["joint_map"]["thigh.L"], "LeftHip");
  EXPECT_TRUE(stage["joint_map"]["head"].is_null());
  EXPECT_LE(stage["max_skate_mm"].get<double>(), 3.0);
  EXPECT_GT(stage["contacts"].size(), 6u);
  if (HaveValidator()) {
    int errors = 0, warnings = 0;
    std::string text;
    EXPECT_EQ(Validate(dir + "/walk_longarms.glb", &errors, &warnings, &text), 0) << text;
    EXPECT_EQ(errors, 0) << text;
  }
  // BVH by extension.
  const auto b = RunMocap({"retarget", Clip(), "--to", dir + "/longarms.glb", "--out", dir + "/walk.bvh"});
  ASSERT_EQ(b.exit_code, 0) << b.err;
  Animation bvh;
  ASSERT_TRUE(ReadAnimationFile(dir + "/walk.bvh", &bvh).ok());
  EXPECT_EQ(bvh.motion.num_frames, 994);
}

// Issue 27's characters (tests/data/characters/: RiggedFigure as Mixamo, multi-skin,
// socket-node and leaf-bone exports write it) through `mocap retarget`, each
// figure measured on the written file: the source's planted runs found by the
// tests' own rule (tests/support/foot_plants.h), the target's ankle and toe
// drift over them <= 2 mm; no joint and no skinned vertex below the floor by
// more than 5 mm; the head above the hips in every frame; the file re-read by
// our reader puts every joint where our FK of the in-process retarget does
// (1e-4 m); every mesh of the character in the output; 0 validator errors.
TEST(RetargetCli, ThirdPartyCharactersRetargetAndReadBack) {
  const std::string dir = TempDir();
  Animation clip;
  ASSERT_TRUE(ReadAnimationFile(Clip(), &clip).ok());
  auto fk = [](const Animation& a) {
    std::vector<std::vector<Rigid3d>> w(a.motion.num_frames);
    for (int f = 0; f < a.motion.num_frames; ++f) ForwardKinematics(a.skeleton, a.motion, f, &w[f]);
    return w;
  };
  const auto ws = fk(clip);
  const double rate = clip.motion.frame_rate;
  for (const std::string name : {"scaled_armature", "two_skins", "extra_nodes", "leaf_joints"}) {
    SCOPED_TRACE(name);
    const std::string rig_path = SourceFile("tests/data/characters/" + name + ".glb");
    const std::string out_path = dir + "/" + name + "_walk.glb";
    // mocap info counts every skin's joints, and weighted leaves as joints.
    const auto info = RunMocap({"info", rig_path});
    ASSERT_EQ(info.exit_code, 0) << info.err;
    const int joints = name == "leaf_joints" ? 21 : name == "extra_nodes" ? 23 : 19;
    EXPECT_NE(info.out.find("\njoints: " + std::to_string(joints) + "\n"), std::string::npos) << info.out;
    EXPECT_NE(info.out.find("\nend_sites: 0\n"), std::string::npos) << info.out;
    EXPECT_NE(info.out.find(name == "two_skins" ? "\nmeshes: 2\n" : "\nmeshes: 1\n"), std::string::npos) << info.out;
    const auto r = RunMocap({"retarget", Clip(), "--to", rig_path, "--out", out_path});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.out.find("joint map (target <- source)"), std::string::npos) << r.out;
    EXPECT_TRUE(std::regex_search(r.out, std::regex("\n  leg_joint_L_1 +<- LeftHip  \\(hip_l\\)\n"))) << r.out;
    Animation rig, out;
    ASSERT_TRUE(ReadAnimationFile(rig_path, &rig).ok());
    GltfInfo out_nodes, rig_nodes;
    const Status read = ReadGltf(out_path, &out, &out_nodes);
    ASSERT_TRUE(read.ok()) << read.message();
    ASSERT_EQ(out.meshes.size(), rig.meshes.size());
    ASSERT_TRUE(ReadGltf(rig_path, &rig, &rig_nodes).ok());
    EXPECT_EQ(out_nodes.num_nodes, rig_nodes.num_nodes) << "the rig's own node tree";
    EXPECT_EQ(out_nodes.num_skins, rig_nodes.num_skins);
    ASSERT_EQ(out.motion.num_frames, clip.motion.num_frames);
    Animation expected = rig;
    RetargetOptions options;  // as the CLI sets them: the rig stands on its skin's soles
    ASSERT_TRUE(TargetSolesFromMeshes(rig.skeleton, rig.meshes, &options.target_floor_height, &options.target_soles));
    ASSERT_TRUE(RetargetMotion(clip.skeleton, clip.motion, rig.skeleton, options, &expected.motion).ok());
    const auto wt = fk(out), we = fk(expected);

    double worst_readback = 0, lowest_joint = 1e9, least_upright = 1e9;
    const int head = out.skeleton.FindJoint("neck_joint_2"), hips = out.skeleton.FindJoint("torso_joint_1");
    ASSERT_GE(head, 0);
    ASSERT_GE(hips, 0);
    for (int f = 0; f < out.motion.num_frames; ++f) {
      for (int j = 0; j < out.skeleton.num_joints(); ++j) {
        const int e = expected.skeleton.FindJoint(out.skeleton.joints[j].name);
        ASSERT_GE(e, 0) << out.skeleton.joints[j].name;
        const double d = (wt[f][j].translation - we[f][e].translation).norm();
        worst_readback = std::max(worst_readback, d);
        lowest_joint = std::min(lowest_joint, wt[f][j].translation.y());
      }
      least_upright = std::min(least_upright, wt[f][head].translation.y() - wt[f][hips].translation.y());
    }
    EXPECT_LT(worst_readback, 1e-4) << "joints of the re-read file vs our FK (m)";
    EXPECT_GT(lowest_joint, -0.005) << "lowest joint (m)";
    EXPECT_GT(least_upright, 0.0) << "head above the hips (m)";
    // Skinned vertices (linear blend skinning of the output's own meshes), every 5th frame.
    double lowest_vertex = 1e9;
    for (int f = 0; f < out.motion.num_frames; f += 5)
      for (const SkinnedMesh& mesh : out.meshes)
        for (int v = 0; v < mesh.num_vertices(); ++v) {
          Eigen::Vector4d p = Eigen::Vector4d::Zero();
          for (int k = 0; k < 4; ++k)
            p += mesh.weights[v][k] * (wt[f][mesh.joints[v][k]].Matrix() * mesh.inverse_bind[mesh.joints[v][k]] *
                                       mesh.positions[v].cast<double>().homogeneous());
          lowest_vertex = std::min(lowest_vertex, p.y());
        }
    EXPECT_GT(lowest_vertex, -0.005) << "lowest skinned vertex (m)";
    // Planted feet.
    double drift = 0;
    int planted = 0;
    const char* source_feet[2][2] = {{"LeftAnkle", "LeftToe"}, {"RightAnkle", "RightToe"}};
    const char* target_feet[2][2] = {{"leg_joint_L_3", "leg_joint_L_5"}, {"leg_joint_R_3", "leg_joint_R_5"}};
    for (int side = 0; side < 2; ++side) {
      const int sa = clip.skeleton.FindJoint(source_feet[side][0]), st = clip.skeleton.FindJoint(source_feet[side][1]);
      for (auto [a, b] : testing::PlantedRuns(ws, sa, st, rate)) {
        planted += b - a + 1;
        for (const char* joint : target_feet[side]) {
          const int j = out.skeleton.FindJoint(joint);
          for (int f = a; f <= b; ++f) drift = std::max(drift, (wt[f][j].translation - wt[a][j].translation).norm());
        }
      }
    }
    EXPECT_GT(planted, 300);
    EXPECT_LE(drift, 0.002) << "planted-foot drift (m)";
    int errors = -1, warnings = -1;
    std::string report;
    if (HaveValidator()) {
      EXPECT_EQ(Validate(out_path, &errors, &warnings, &report), 0) << report;
      EXPECT_EQ(errors, 0) << report;
    }
    // A fresh file (one node per joint) holds the same motion as the default (the rig's own node tree).
    const std::string tree_path = dir + "/" + name + "_walk_fresh.glb";
    const auto k = RunMocap({"retarget", Clip(), "--to", rig_path, "--fresh-node-tree", "--out", tree_path});
    ASSERT_EQ(k.exit_code, 0) << k.err;
    Animation tree;
    GltfInfo tree_info, rig_info;
    GltfReadOptions rest_options;
    rest_options.skeleton_from_rest = true;
    ASSERT_TRUE(ReadGltf(tree_path, &tree, &tree_info, rest_options).ok());
    ASSERT_TRUE(ReadGltf(rig_path, &rig, &rig_info, rest_options).ok());
    EXPECT_EQ(tree_info.num_nodes, tree.skeleton.num_joints() + static_cast<int>(tree.meshes.size()));
    ASSERT_EQ(tree.motion.num_frames, expected.motion.num_frames);
    const auto wk = fk(tree);
    double worst_tree = 0;
    for (int f = 0; f < tree.motion.num_frames; f += 3)
      for (int j = 0; j < tree.skeleton.num_joints(); ++j) {
        const int e = expected.skeleton.FindJoint(tree.skeleton.joints[j].name);
        ASSERT_GE(e, 0);
        worst_tree = std::max(worst_tree, (wk[f][j].translation - we[f][e].translation).norm());
      }
    EXPECT_LT(worst_tree, 1e-4) << "joints of the fresh file (m)";
    int tree_errors = -1;
    if (HaveValidator()) {
      EXPECT_EQ(Validate(tree_path, &tree_errors, &warnings, &report), 0) << report;
      EXPECT_EQ(tree_errors, 0) << report;
    }
    std::printf(
        "[%s] drift %.3f mm over %d planted frames, lowest joint %.1f mm, lowest vertex %.1f mm, head-hips "
        "min %.3f m, read-back %.2g m, validator errors %d; fresh node tree: read-back %.2g m, validator "
        "errors %d\n",
        name.c_str(), 1000 * drift, planted, 1000 * lowest_joint, 1000 * lowest_vertex, least_upright, worst_readback,
        errors, worst_tree, tree_errors);
  }
}

// Blender (Debian's 3.4, its own glTF importer) opens the CMU walk retargeted
// onto RiggedFigure, a rig it has not seen that Blender itself exported lying
// along +Z in glTF's Y-up world: one armature with the rig's 19 bones, the
// skinned mesh, one action as long as the clip, and every bone's head where
// our own reading of the file puts it (Blender's axes: x, -z, y). The
// character stands in Blender: head above pelvis, the feet on the floor.
void CheckInBlender(const std::string& rig, size_t num_meshes, bool fresh_node_tree = false) {
  SCOPED_TRACE(rig + (fresh_node_tree ? " --fresh-node-tree" : ""));
  const std::string dir = TempDir() + "/" + std::filesystem::path(rig).stem().string();
  std::filesystem::create_directories(dir);
  const auto r =
      RunMocap(fresh_node_tree ? std::vector<std::string>{"retarget", Clip(), "--to", rig, "--fresh-node-tree", "--out",
                                                          dir + "/walk.glb"}
                               : std::vector<std::string>{"retarget", Clip(), "--to", rig, "--out", dir + "/walk.glb"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  Animation ours;
  GltfReadOptions rest_options;
  rest_options.skeleton_from_rest = true;
  ASSERT_TRUE(ReadGltf(dir + "/walk.glb", &ours, nullptr, rest_options).ok());
  ASSERT_EQ(ours.motion.num_frames, 994);
  const double rate = ours.motion.frame_rate;
  const std::vector<int> frames = {0, 24, 60, 120, 198};  // Blender's frames at 24 fps: t = frame / 24
  std::string list;
  for (int f : frames) list += (list.empty() ? "" : ",") + std::to_string(f);
  const std::string out = dir + "/blender.txt";
  const std::string cmd = "blender -b --factory-startup -noaudio --python '" +
                          SourceFile("tests/tools/blender_pose.py") + "' -- '" + dir + "/walk.glb' " + list + " > '" +
                          out + "' 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  std::ifstream in(out);
  std::string line, json;
  while (std::getline(in, line))
    if (line.rfind("JSON:", 0) == 0) json = line.substr(5);
  ASSERT_FALSE(json.empty()) << "Blender printed no result; its log: " << out;
  const nlohmann::json b = nlohmann::json::parse(json);
  ASSERT_EQ(b["armatures"], 1);
  EXPECT_EQ(b["bones"].size(), 19u);
  EXPECT_EQ(b["skinned_meshes"].size(), num_meshes);
  ASSERT_EQ(b["actions"].size(), 1u);
  const double fps = b["fps"];
  // The action spans the clip: 993 frames at 120 fps is 8.275 s.
  EXPECT_NEAR((b["actions"][0]["range"][1].get<double>() - b["actions"][0]["range"][0].get<double>()) / fps,
              (ours.motion.num_frames - 1) / rate, 1.5 / fps);
  // Our reader samples the file at Blender's frames (t = frame / fps): the clip's
  // rate is CMU's 120.00048 Hz, so they fall between its keys.
  Animation at_fps;
  GltfReadOptions read_options;
  read_options.frame_rate = fps;
  read_options.skeleton_from_rest = true;
  ASSERT_TRUE(ReadGltf(dir + "/walk.glb", &at_fps, nullptr, read_options).ok());
  double worst = 0, lowest_foot = 1e9, least_upright = 1e9;
  for (int f : frames) {
    ASSERT_LT(f, at_fps.motion.num_frames);
    std::vector<Rigid3d> w;
    ForwardKinematics(at_fps.skeleton, at_fps.motion, f, &w);
    const nlohmann::json& heads = b["heads"][std::to_string(f)];
    for (int j = 0; j < ours.skeleton.num_joints(); ++j) {
      const std::string& name = ours.skeleton.joints[j].name;
      ASSERT_TRUE(heads.contains(name)) << name;
      const Eigen::Vector3d p(heads[name][0].get<double>(), heads[name][2].get<double>(),
                              -heads[name][1].get<double>());
      worst = std::max(worst, (p - w[j].translation).norm());
    }
    auto z = [&](const char* bone) { return heads[bone][2].get<double>(); };
    lowest_foot =
        std::min({lowest_foot, z("leg_joint_L_5"), z("leg_joint_R_5"), z("leg_joint_L_3"), z("leg_joint_R_3")});
    least_upright = std::min(least_upright, z("neck_joint_2") - z("torso_joint_1"));
  }
  EXPECT_LT(worst, 1e-4) << "bone heads in Blender vs our FK of the file (m)";
  EXPECT_GT(least_upright, 0.25) << "head above the pelvis in Blender (m)";
  EXPECT_GE(lowest_foot, 0.0);
  EXPECT_LT(lowest_foot, 0.1) << "a foot on the floor in Blender (m)";
  std::printf(
      "Blender, %s: 19 bones, heads within %.2g m of our FK, head %.3f m above the pelvis, lowest foot joint %.3f m\n",
      std::filesystem::path(rig).stem().c_str(), worst, least_upright, lowest_foot);
}

TEST(RetargetCli, BlenderPlaysTheRetargetedRig) {
  if (std::system("blender --version > /dev/null 2>&1") != 0)
    GTEST_SKIP() << "blender absent (apt-get install blender)";
  MOCAP_REAL_FILE(rig, "gltf/RiggedFigure_blender_reexport.glb");
  CheckInBlender(rig, 1);
  // Two meshes with two skins over parts of one skeleton: one armature in Blender, both meshes on it.
  CheckInBlender(SourceFile("tests/data/characters/two_skins.glb"), 2);
  // The Mixamo-style character (armature node scaled 0.01): into its own node tree, and as a fresh file.
  CheckInBlender(SourceFile("tests/data/characters/scaled_armature.glb"), 1);
  CheckInBlender(SourceFile("tests/data/characters/scaled_armature.glb"), 1, true);
}

}  // namespace
}  // namespace mocap
