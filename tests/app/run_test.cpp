// `mocap run`: the stages one after another on a small studio take, each
// stage's output and report entry present; a second run redoes nothing; bad
// input exits 2 with one line.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>

#include "tests/support/cli_runner.h"
#include "tests/support/test_paths.h"

namespace mocap {
namespace {

namespace fs = std::filesystem;
using testing::RunMocap;

TEST(Run, RefusesBadInput) {
  const std::string dir = testing::TempDir();
  auto r = RunMocap({"run", dir + "/absent", "--to", dir + "/rig.glb", "--out", dir + "/out"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_NE(r.err.find(dir + "/absent"), std::string::npos) << r.err;
  fs::create_directories(dir + "/take");
  r = RunMocap({"run", dir + "/take", "--to", dir + "/rig.glb", "--out", dir + "/out"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(dir + "/rig.glb"), std::string::npos) << r.err;
  // A take without footage: the first stage (calibrate, no cameras.yaml) says why, the runner names the stage.
  std::ofstream(dir + "/rig.glb") << "x";
  r = RunMocap({"run", dir + "/take", "--to", dir + "/rig.glb", "--out", dir + "/out"});
  EXPECT_EQ(r.exit_code, 2) << r.out << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_NE(r.out.find("calibrate"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("FAILED"), std::string::npos) << r.out;
}

TEST(Run, StudioTakeThroughEveryStage) {
  const std::string dir = testing::TempDir();
  const std::string take = dir + "/take", out = dir + "/out", rig = dir + "/stocky.glb";
  auto r = RunMocap({"studio", "--motion", testing::SourceFile("data/assets/cmu_131_01_start_walk_stop.bvh"), "--out",
                     take, "--seconds", "1", "--size", "640x480", "--no-calibration"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  fs::copy_file(take + "/truth/cameras.yaml", take + "/cameras.yaml");  // calibration is tested on its own
  r = RunMocap({"rig", "--preset", "stocky", "--out", rig});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = RunMocap({"run", take, "--to", rig, "--out", out, "--seconds", "0.5", "--size", "160x90"});
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  for (const char* f : {"markers.c3d", "solved.glb", "retargeted.glb", "torus.mp4", "report.json"})
    EXPECT_TRUE(fs::is_regular_file(out + "/" + f)) << f;
  std::ifstream in(out + "/report.json");
  const nlohmann::json report = nlohmann::json::parse(in);
  std::set<std::string> stages;
  for (const auto& s : report["stages"]) stages.insert(s["stage"].get<std::string>());
  for (const char* s : {"track", "solve", "retarget", "run"}) EXPECT_TRUE(stages.count(s)) << s << ": " << report;
  // Nothing changed: every stage is up to date; --force redoes them.
  r = RunMocap({"run", take, "--to", rig, "--out", out, "--seconds", "0.5", "--size", "160x90"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  size_t up_to_date = 0;
  for (size_t p = r.out.find("up to date"); p != std::string::npos; p = r.out.find("up to date", p + 1)) ++up_to_date;
  EXPECT_EQ(up_to_date, 4u) << r.out;
  const auto before = fs::last_write_time(out + "/solved.glb");
  r = RunMocap({"run", take, "--to", rig, "--out", out, "--seconds", "0.5", "--size", "160x90", "--force"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out.find("up to date"), std::string::npos) << r.out;
  EXPECT_GT(fs::last_write_time(out + "/solved.glb"), before);
}

}  // namespace
}  // namespace mocap
