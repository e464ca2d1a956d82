// `mocap rig` and `mocap retarget` end to end: presets written and valid for the
// Khronos validator, the CMU walk retargeted with report.json, bad inputs
// refused with exit 2 and one line.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>

#include "data/formats.h"
#include "data/gltf.h"
#include "data/kinematics.h"
#include "data/procedural_body.h"
#include "tests/support/cli_runner.h"
#include "tests/support/test_paths.h"

namespace mocap {
namespace {

using testing::RunMocap;
using testing::SourceFile;
using testing::TempDir;

std::string Clip() {
  const std::string shared = testing::SharedFile("bvh/cmu_131_01_start_walk_stop.bvh");
  return shared.empty() ? SourceFile("data/assets/cmu_131_01_start_walk_stop.bvh") : shared;
}

bool OneLine(const std::string& s) {
  return !s.empty() && s.find('\n') == s.size() - 1;
}

// tests/tools/validate_gltf.mjs: exit status, errors and warnings.
int Validate(const std::string& file, int* errors, int* warnings, std::string* report) {
  const std::string out = file + ".report.json";
  const std::string command = "node '" + SourceFile("tests/tools/validate_gltf.mjs") + "' '" + file + "' > '" + out + "' 2>&1";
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

}  // namespace
}  // namespace mocap
