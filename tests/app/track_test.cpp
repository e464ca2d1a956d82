// `mocap track` through the built binary: refusals first, then a studio take
// (rendered by `mocap studio`) tracked from its videos and compared with its truth.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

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
      RunMocap({"studio", "--motion", testing::SourceFile("data/assets/cmu_131_01_start_walk_stop.bvh"), "--out", take,
                "--cameras", "8", "--fps", "60", "--seconds", "1", "--ghosts", "3", "--no-calibration"});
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

  // --model-fill on the take's 2D truth with LSHN hidden from every camera
  // for 0.3 s (frames 20-37): the same measured samples as without it; the
  // hole filled from the solved skeleton within 3 mm of the truth; its counts
  // in the report.
  const std::string hidden = take + "/hidden2d";
  fs::create_directories(hidden);
  for (const fs::directory_entry& e : fs::directory_iterator(take + "/truth/points2d")) {
    std::string csv;
    ASSERT_TRUE(ReadFileText(e.path().string(), &csv).ok());
    std::istringstream in(csv);
    std::ostringstream kept;
    for (std::string line; std::getline(in, line);) {
      const size_t c1 = line.find(','), c2 = line.find(',', c1 + 1);
      const std::string frame = line.substr(0, c1), label = line.substr(c1 + 1, c2 - c1 - 1);
      const bool hide = label == "LSHN" && frame != "frame" && std::stoi(frame) >= 20 && std::stoi(frame) <= 37;
      kept << (hide ? line.substr(0, line.rfind(',', line.rfind(',') - 1)) + ",0,0" : line) << "\n";
    }
    std::ofstream(hidden + "/" + e.path().filename().string()) << kept.str();
  }
  r = RunMocap({"track", take, "--threads", "2", "--points2d", hidden, "--fps", "60", "--out", take + "/capture.c3d"});
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  r = RunMocap({"track", take, "--threads", "2", "--points2d", hidden, "--fps", "60", "--model-fill", "--out",
                take + "/model.c3d"});
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  EXPECT_NE(r.out.find("model fill: gaps"), std::string::npos) << r.out;
  MarkerTrajectories by_capture, model;
  ASSERT_TRUE(ReadMarkerFile(take + "/capture.c3d", &by_capture).ok());
  ASSERT_TRUE(ReadMarkerFile(take + "/model.c3d", &model).ok());
  ASSERT_EQ(model.num_frames, by_capture.num_frames);
  // (C3D keeps valid or missing, not measured or filled.)
  const int shin = model.Find("LSHN"), shin_truth = truth.Find("LSHN");
  int same = 0, valid = 0;
  for (int k = 0; k < model.num_markers(); ++k)
    for (int f = 0; f < model.num_frames; ++f) {
      if ((k == shin && f >= 20 && f <= 37) || !by_capture.valid(f, k)) continue;
      ++valid;
      same += model.valid(f, k) && (model.position(f, k) - by_capture.position(f, k)).norm() < 1e-6;
    }
  EXPECT_EQ(same, valid);
  double model2 = 0, capture2 = 0;
  int capture_filled = 0;
  for (int f = 20; f <= 37; ++f) {
    ASSERT_TRUE(model.valid(f, shin)) << f;
    model2 += (model.position(f, shin) - truth.position(f, shin_truth)).squaredNorm();
    if (by_capture.valid(f, shin))
      capture2 += (by_capture.position(f, shin) - truth.position(f, shin_truth)).squaredNorm(), ++capture_filled;
  }
  const double model_mm = 1e3 * std::sqrt(model2 / 18);
  std::printf(
      "--model-fill, LSHN hidden 0.3 s: %.3f mm RMS against truth (the capture alone: %d of 18 filled, %.3f mm)\n",
      model_mm, capture_filled, 1e3 * std::sqrt(capture2 / std::max(1, capture_filled)));
  EXPECT_LE(model_mm, 3.0);
  ASSERT_TRUE(ReadFileText(take + "/report.json", &text).ok());
  const nlohmann::json with_model = nlohmann::json::parse(text);
  bool reported = false;
  for (const nlohmann::json& s : with_model["stages"])
    if (s["stage"] == "track" && s.contains("model_fill")) {
      reported = true;
      EXPECT_GE(s["model_fill"]["gaps_filled"].get<int>(), 1) << s.dump();
      EXPECT_GE(s["model_fill"]["samples_filled"].get<int>(), 18) << s.dump();
    }
  EXPECT_TRUE(reported) << text;

  // The labelling's start frame chosen by hand: recorded in the report; one
  // past the take is bad input (exit 2, one line), and the markers written
  // before stay as they were.
  const std::string before = testing::ReadBytes(take + "/markers.c3d");
  r = RunMocap({"track", take, "--threads", "2", "--init-frame", "60", "--keep-spikes", "--out", take + "/from60.c3d"});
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
