// `mocap track` through the built binary: refusals first, then a studio take
// (rendered by `mocap studio`) tracked from its videos and compared with its truth.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "data/formats.h"
#include "data/io.h"
#include "tests/support/cli_runner.h"
#include "tests/support/test_paths.h"

namespace mocap {
namespace {

namespace fs = std::filesystem;
using testing::RunMocap;

TEST(Track, RefusesBadInput) {
  testing::CliResult r = RunMocap({"track", "/nonexistent/take"});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("/nonexistent/take"), std::string::npos) << r.err;

  const std::string take = testing::TempDir() + "/empty_take";
  fs::create_directories(take + "/videos");
  r = RunMocap({"track", take});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("run mocap calibrate first"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;

  r = RunMocap({"track", take, "--out", take + "/markers.bvh"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(".c3d or .trc"), std::string::npos) << r.err;

  ASSERT_TRUE(WriteFileAtomic(take + "/cameras.yaml", "not yaml at all: [").ok());
  r = RunMocap({"track", take});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("cameras.yaml"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(take + "/markers.c3d"));
}

// The command end to end on a 1 s studio take with the true cameras: videos
// -> blobs -> matching -> labelling -> gaps -> markers.c3d + report.json,
// against the studio's truth (0.5 mm RMS, issue 4's bound at default noise).
TEST(Track, StudioTakeFromVideos) {
  const std::string take = testing::TempDir() + "/take";
  testing::CliResult r =
      RunMocap({"studio", "--motion", testing::SourceFile("data/assets/cmu_131_01_start_walk_stop.bvh"), "--out",
                take, "--cameras", "8", "--fps", "60", "--seconds", "1", "--ghosts", "3", "--no-calibration"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  fs::copy_file(take + "/truth/cameras.yaml", take + "/cameras.yaml");
  r = RunMocap({"track", take, "--threads", "2"});
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  EXPECT_TRUE(r.err.empty()) << "progress is for a TTY only: " << r.err;
  std::printf("%s", r.out.c_str());

  MarkerTrajectories got, truth;
  ASSERT_TRUE(ReadMarkerFile(take + "/markers.c3d", &got).ok());
  ASSERT_TRUE(ReadMarkerFile(take + "/truth/markers.c3d", &truth).ok());
  EXPECT_EQ(got.source_units, "mm");
  ASSERT_EQ(got.num_frames, truth.num_frames);
  ASSERT_EQ(got.num_markers(), truth.num_markers());
  EXPECT_NEAR(got.frame_rate, 60, 1e-9);
  double sum2 = 0;
  int n = 0;
  for (int k = 0; k < got.num_markers(); ++k) {
    const int tk = truth.Find(got.labels[k]);
    ASSERT_GE(tk, 0) << got.labels[k];
    for (int f = 0; f < got.num_frames; ++f)
      if (got.valid(f, k)) {
        sum2 += (got.position(f, k) - truth.position(f, tk)).squaredNorm();
        ++n;
      }
  }
  const double rms_mm = 1e3 * std::sqrt(sum2 / std::max(1, n));
  std::printf("track via CLI: %d valid samples of %d, %.3f mm RMS against truth\n", n,
              got.num_frames * got.num_markers(), rms_mm);
  EXPECT_GT(n, got.num_frames * got.num_markers() * 8 / 10);
  EXPECT_LE(rms_mm, 0.5);  // C3D stores floats in mm: 1e-4 mm rounding, far below

  std::string text;
  ASSERT_TRUE(ReadFileText(take + "/report.json", &text).ok());
  const nlohmann::json report = nlohmann::json::parse(text);
  const nlohmann::json* stage = nullptr;
  for (const nlohmann::json& s : report["stages"])
    if (s["stage"] == "track") stage = &s;
  ASSERT_NE(stage, nullptr) << text;
  EXPECT_EQ((*stage)["status"], "ok");
  ASSERT_EQ((*stage)["per_camera"].size(), 8u);
  for (const nlohmann::json& c : (*stage)["per_camera"]) {
    EXPECT_GT(c["reprojection_rms_px"].get<double>(), 0);
    EXPECT_LT(c["reprojection_rms_px"].get<double>(), 0.2);
    EXPECT_GE(c["unused"].get<int>(), 3);  // the ghost reflections (while in view)
  }
  EXPECT_EQ((*stage)["per_marker"].size(), static_cast<size_t>(got.num_markers()));
  EXPECT_TRUE(stage->contains("swaps_repaired"));
  EXPECT_TRUE(stage->contains("gaps_filled"));
  EXPECT_TRUE(stage->contains("spikes_removed"));

  // The labelling's start frame chosen by hand: recorded in the report; one
  // past the take is bad input (exit 2, one line), and the markers written
  // before stay as they were.
  const std::string before = testing::ReadBytes(take + "/markers.c3d");
  r = RunMocap(
      {"track", take, "--threads", "2", "--init-frame", "60", "--keep-spikes", "--out", take + "/from60.c3d"});
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  ASSERT_TRUE(ReadFileText(take + "/report.json", &text).ok());
  const nlohmann::json again = nlohmann::json::parse(text);  // named: a loop over parse(text)["stages"] would dangle
  int track_stages = 0;
  for (const nlohmann::json& s : again["stages"])
    if (s["stage"] == "track") {
      EXPECT_EQ(s["init_frame"], 60);
      EXPECT_EQ(s["spikes_removed"], 0);  // --keep-spikes
      ++track_stages;
    }
  EXPECT_EQ(track_stages, 1);
  r = RunMocap({"track", take, "--threads", "2", "--init-frame", std::to_string(got.num_frames)});
  EXPECT_EQ(r.exit_code, 2) << r.err << r.out;
  EXPECT_NE(r.err.find("--init-frame " + std::to_string(got.num_frames) + ": the take has frames 0 to " +
                       std::to_string(got.num_frames - 1)),
            std::string::npos)
      << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_EQ(testing::ReadBytes(take + "/markers.c3d"), before);
}

}  // namespace
}  // namespace mocap
