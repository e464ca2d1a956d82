// `mocap play`: usage errors, the offscreen outputs (video and PNG folder, each
// via a temp name), and the feet on the curved torus floor through the
// retarget composition (foot IK against GroundSurface::TorusInside).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "tests/support/cli_runner.h"
#include "tests/support/test_paths.h"

namespace mocap {
namespace {

using testing::RunMocap;
namespace fs = std::filesystem;

std::string Slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

double FeetMm(const std::string& out) {
  const auto at = out.find("feet_planted_max_mm=");
  if (at == std::string::npos) return -1;
  return std::atof(out.c_str() + at + 20);
}

TEST(Play, RefusesBadInput) {
  const std::string dir = testing::TempDir();
  EXPECT_EQ(RunMocap({"play", "builtin:nothing", "--out", dir + "/a.mp4"}).exit_code, 2);
  EXPECT_EQ(RunMocap({"play", dir + "/missing.bvh", "--out", dir + "/a.mp4"}).exit_code, 2);
  auto r = RunMocap({"play", "builtin:pman-walk", "--out", dir + "/a.mp4", "--size", "12x"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--size"), std::string::npos);
  r = RunMocap({"play", "builtin:pman-walk", "--out", dir + "/a.mp4", "--camera", "top"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("follow, pov or orbit"), std::string::npos) << r.err;
  r = RunMocap({"play", "builtin:pman-walk"});  // no --out, no display
  EXPECT_EQ(r.exit_code, 2);
  r = RunMocap({"play", "builtin:pman-walk", "--window"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("display"), std::string::npos);
  // One line on stderr.
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1);
  EXPECT_FALSE(fs::exists(dir + "/a.mp4"));
}

TEST(Play, WritesAVideoAndAPngFolder) {
  const std::string dir = testing::TempDir();
  auto r = RunMocap({"play", "builtin:pman-walk", "--out", dir + "/walk.mp4", "--size", "320x240", "--seconds", "1",
                     "--fps", "10", "--camera", "orbit"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // app_tests links no video decoder: check the container and its size.
  const std::string mp4 = Slurp(dir + "/walk.mp4");
  ASSERT_GT(mp4.size(), 1000u);
  EXPECT_EQ(mp4.substr(4, 4), "ftyp");
  EXPECT_NE(r.out.find("10 frames 320x240"), std::string::npos) << r.out;
  r = RunMocap(
      {"play", "builtin:pman-walk", "--out", dir + "/png", "--size", "320x240", "--seconds", "0.5", "--fps", "8"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  int pngs = 0;
  for (const auto& e : fs::directory_iterator(dir + "/png")) pngs += e.path().extension() == ".png";
  EXPECT_EQ(pngs, 4);
  const std::string png = Slurp(dir + "/png/000000.png");
  ASSERT_GT(png.size(), 1000u);  // a lit frame, not a constant one (that compresses to ~1 KB at most)
  EXPECT_EQ(png.substr(1, 3), "PNG");
  // No temp names left behind.
  for (const auto& e : fs::directory_iterator(dir)) EXPECT_EQ(e.path().string().find(".tmp-"), std::string::npos);
}

// A clip from a file plays once, for its own length, by default (the real BVH
// file: 455 frames of 0.033333 s = 15.133 s, at 10 fps 152 frames), from the follow
// camera; --seconds longer loops it on round the ring, and says so in the report.
TEST(Play, AClipPlaysForItsOwnLengthUnlessToldOtherwise) {
  const std::string dir = testing::TempDir();
  MOCAP_REAL_FILE(bvh, "bvh/bvhpython_test_mocapbank.bvh");
  auto r = RunMocap(
      {"play", bvh, "--out", dir + "/once", "--size", "64x36", "--fps", "10", "--report", dir + "/report.json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  int pngs = 0;
  for (const auto& e : fs::directory_iterator(dir + "/once")) pngs += e.path().extension() == ".png";
  const nlohmann::json report = nlohmann::json::parse(Slurp(dir + "/report.json"));
  const nlohmann::json& play = report["stages"].back();
  const double clip = play["clip_seconds"].get<double>();
  EXPECT_NEAR(clip, 454 * 0.033333, 1e-6);
  EXPECT_EQ(pngs, static_cast<int>(std::floor(clip * 10)) + 1);
  EXPECT_EQ(play["frames"], pngs);
  EXPECT_EQ(play["camera"], "follow");
  EXPECT_FALSE(play["looped"].get<bool>());
  r = RunMocap({"play", bvh, "--out", dir + "/looped", "--size", "64x36", "--fps", "10", "--seconds", "16", "--inset",
                "pov", "--report", dir + "/report.json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json looped = nlohmann::json::parse(Slurp(dir + "/report.json"))["stages"].back();
  EXPECT_EQ(looped["frames"], 160);
  EXPECT_TRUE(looped["looped"].get<bool>());
  EXPECT_EQ(looped["inset"], "pov");
  r = RunMocap({"play", bvh, "--out", dir + "/x", "--inset", "orbit"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--inset"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir + "/x"));
}

// The walk off the bottom line (lane 0.6 m in a 2.5 m tube): the floor under
// the feet rises up to ~90 mm across them. With the retarget's foot IK the
// planted feet stay within 5 mm of the torus floor; without it they are far off
// (the test would notice a composition that ignores the surface).
TEST(Play, PlantedFeetFollowTheCurvedFloor) {
  const std::string dir = testing::TempDir();
  auto r = RunMocap({"play", "builtin:pman-walk", "--out", dir + "/ik.mp4", "--size", "64x48", "--seconds", "3",
                     "--fps", "5", "--lane", "0.6", "--no-jump"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const double with_ik = FeetMm(r.out);
  r = RunMocap({"play", "builtin:pman-walk", "--out", dir + "/noik.mp4", "--size", "64x48", "--seconds", "3", "--fps",
                "5", "--lane", "0.6", "--no-jump", "--no-foot-ik"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const double without_ik = FeetMm(r.out);
  std::printf("[ figures  ] planted feet off the torus floor: %.3f mm with foot IK, %.3f mm without\n", with_ik,
              without_ik);
  ASSERT_GE(with_ik, 0);
  EXPECT_LT(with_ik, 5.0);
  EXPECT_GT(without_ik, 20.0);
}

// `mocap play --window` on a private Xvfb display, driven as a user would
// (tests/tools/window_play.sh: xdotool clicks the floor, pauses with space,
// ImageMagick's import takes a screenshot, Escape quits): the click makes a
// jump, and the paused window shows exactly the last frame written to the
// PNG folder beside it (the window presents the offscreen render).
TEST(PlayWindow, ClickJumpsAndTheWindowShowsTheRenderedFrame) {
  if (std::system("command -v Xvfb xdotool import > /dev/null 2>&1") != 0)
    GTEST_SKIP() << "Xvfb, xdotool or import absent (apt-get install xvfb xdotool imagemagick)";
  const std::string dir = testing::TempDir() + "/window";
  const std::string cmd = "bash '" + testing::SourceFile("tests/tools/window_play.sh") + "' '" +
                          testing::MocapBinary() + "' '" + dir + "' 160 150 --size 320x180 --camera orbit > '" +
                          testing::TempDir() + "/window_rc.txt' 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << Slurp(testing::TempDir() + "/window_rc.txt");
  const std::string play = Slurp(dir + "/play.txt");
  ASSERT_EQ(std::atoi(Slurp(testing::TempDir() + "/window_rc.txt").c_str()), 0) << play;
  EXPECT_NE(play.find("click at (160, 150)"), std::string::npos) << play;
  EXPECT_NE(play.find("jump towards"), std::string::npos) << play;
  EXPECT_NE(play.find("(1 from clicks)"), std::string::npos) << play;
  std::vector<std::string> frames;
  for (const auto& e : fs::directory_iterator(dir + "/png")) frames.push_back(e.path().string());
  ASSERT_GT(frames.size(), 30u) << play;
  std::sort(frames.begin(), frames.end());
  const cv::Mat screen = cv::imread(dir + "/screen.png", cv::IMREAD_COLOR);
  const cv::Mat last = cv::imread(frames.back(), cv::IMREAD_COLOR);
  ASSERT_FALSE(screen.empty());
  ASSERT_EQ(screen.size(), last.size());
  cv::Mat diff;
  cv::absdiff(screen, last, diff);
  double worst = 0;
  cv::minMaxLoc(diff.reshape(1), nullptr, &worst);
  EXPECT_EQ(worst, 0.0) << "the window differs from " << frames.back();
  cv::Scalar mean, stddev;
  cv::meanStdDev(screen, mean, stddev);
  EXPECT_GT(stddev[0] + stddev[1] + stddev[2], 20.0);  // a scene, not a blank window
  std::printf("[ figures  ] %zu frames written; window = last frame, worst channel difference %.0f\n", frames.size(),
              worst);
}

}  // namespace
}  // namespace mocap
