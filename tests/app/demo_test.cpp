// `mocap demo`: the synthetic round trip of the whole pipeline, each stage
// checked against the studio's truth with the budget its issue states:
// studio (2 s of the shipped CMU walk, 8 cameras at 1280x1024, AprilTag
// footage) -> calibrate -> track -> solve -> retarget onto `stocky` -> play ->
// report.html. About 2 minutes on two cores; MOCAP_LONG_ROUNDTRIP=1 runs a 6 s take.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>

#include "data/camera_files.h"
#include "data/formats.h"
#include "data/rotation.h"
#include "tests/support/cli_runner.h"
#include "tests/support/test_paths.h"

namespace mocap {
namespace {

namespace fs = std::filesystem;
using testing::ReadBytes;
using testing::RunMocap;

TEST(Demo, RefusesBadOptions) {
  const std::string dir = testing::TempDir();
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"demo", "--out", dir + "/a", "--seconds", "0"},
        std::vector<std::string>{"demo", "--out", dir + "/b", "--cameras", "2"},
        std::vector<std::string>{"demo", "--out", dir + "/c", "--size", "big"},
        std::vector<std::string>{"demo", "--out", dir + "/d", "--rig", "giant"}}) {
    const auto r = RunMocap(args);
    EXPECT_EQ(r.exit_code, 2) << args[3] << ": " << r.out << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  }
}

// The labelling's start-up used to depend on 13th-digit calibration
// differences (another report path: the frames' first template fits lie
// within 1.2 % of each other); it now ranks the starts after correcting their
// labels, where the start that exchanged a wrist's markers scores 12 % worse.
// Not under the sanitizers: two minutes here, several times that there, and
// every stage it runs has its own test under them.
TEST(Demo, EveryStageWithinItsBudgetAgainstTheTruth) {
#if defined(__SANITIZE_ADDRESS__)
  GTEST_SKIP() << "the whole demo is several times slower under ASan; its stages are tested there one by one";
#endif
  const std::string out = testing::TempDir() + "/demo";
  const char* long_run = std::getenv("MOCAP_LONG_ROUNDTRIP");
  const std::string seconds = long_run && *long_run == '1' ? "6" : "2";
  const auto r = RunMocap({"demo", "--out", out, "--seconds", seconds});
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("where the time went"), std::string::npos) << r.out;
  for (const char* f : {"walk.glb", "walk.bvh", "stocky.glb", "cameras.yaml", "markers.c3d", "solved.glb",
                        "retargeted.glb", "torus.mp4", "report.json", "report.html"})
    EXPECT_TRUE(fs::is_regular_file(out + "/" + f)) << f;

  const nlohmann::json report = nlohmann::json::parse(ReadBytes(out + "/report.json"));
  std::map<std::string, nlohmann::json> stage;
  for (const auto& s : report["stages"]) stage[s["stage"].get<std::string>()] = s;
  for (const char* s : {"calibrate", "track", "solve", "retarget", "play", "run"}) {
    ASSERT_TRUE(stage.count(s)) << s;
    EXPECT_EQ(stage[s]["status"], "ok") << s;
  }

  // Calibration (issue 4): reprojection RMS <= 0.15 px on every camera,
  // centres within 1 mm of the truth, rotations within 0.02 degrees, focal
  // within 0.1 % (0.28-0.95 mm, 0.0013-0.0089 deg, <= 0.011 % here).
  for (const auto& c : stage["calibrate"]["per_camera"]) EXPECT_LE(c["rms_px"].get<double>(), 0.15) << c;
  CameraRig calibrated, truth_rig;
  ASSERT_TRUE(ReadCameraRig(out + "/cameras.yaml", &calibrated).ok());
  ASSERT_TRUE(ReadCameraRig(out + "/take/truth/cameras.yaml", &truth_rig).ok());
  ASSERT_EQ(calibrated.cameras.size(), truth_rig.cameras.size());
  double worst_centre_mm = 0, worst_angle_deg = 0, worst_focal = 0;
  for (size_t c = 0; c < calibrated.cameras.size(); ++c) {
    const Camera &got_cam = calibrated.cameras[c], &want_cam = truth_rig.cameras[c];
    worst_centre_mm = std::max(worst_centre_mm, 1e3 * (got_cam.center_in_world() - want_cam.center_in_world()).norm());
    worst_angle_deg = std::max(
        worst_angle_deg, AngleBetween(got_cam.cam_from_world.rotation, want_cam.cam_from_world.rotation) * 180 / M_PI);
    worst_focal = std::max(worst_focal, std::abs(got_cam.K(0, 0) / want_cam.K(0, 0) - 1));
  }
  std::printf("calibration: worst camera centre %.2f mm, rotation %.4f deg, focal %.4f %% from the truth\n",
              worst_centre_mm, worst_angle_deg, 100 * worst_focal);
  EXPECT_LE(worst_centre_mm, 1.0);
  EXPECT_LE(worst_angle_deg, 0.02);
  EXPECT_LE(worst_focal, 0.001);

  // Tracking (issue 4): 100 % of the samples correctly labelled and 3D marker
  // RMS <= 0.5 mm, here through our own calibration (0.36 mm; 0.19 mm with the
  // true cameras on this take, whose left hand covers the hip). It was 0.62 /
  // 0.52 mm while the studio let capsules cut into markers (the right toe
  // marker half hidden in every camera) and the matcher kept a neighbouring
  // marker's blob inside the 2 px gate.
  MarkerTrajectories got, truth;
  ASSERT_TRUE(ReadMarkerFile(out + "/markers.c3d", &got).ok());
  ASSERT_TRUE(ReadMarkerFile(out + "/take/truth/markers.c3d", &truth).ok());
  ASSERT_EQ(got.num_frames, truth.num_frames);
  int samples = 0, mislabelled = 0;
  double sum2 = 0, worst = 0;
  for (int k = 0; k < got.num_markers(); ++k) {
    const int tk = truth.Find(got.labels[k]);
    ASSERT_GE(tk, 0) << got.labels[k];
    for (int f = 0; f < got.num_frames; ++f) {
      if (!got.valid(f, k)) continue;
      const double e = (got.position(f, k) - truth.position(f, tk)).norm();
      for (int o = 0; o < truth.num_markers(); ++o)
        if ((got.position(f, k) - truth.position(f, o)).norm() < e) {
          ++mislabelled;
          break;
        }
      ++samples, sum2 += e * e, worst = std::max(worst, e);
    }
  }
  std::printf("track: %d samples, %d mislabelled, %.2f mm RMS from the truth (worst %.2f)\n", samples, mislabelled,
              1e3 * std::sqrt(sum2 / std::max(1, samples)), 1e3 * worst);
  EXPECT_EQ(mislabelled, 0);
  EXPECT_LE(1e3 * std::sqrt(sum2 / std::max(1, samples)), 0.5);
  EXPECT_GT(samples, got.num_markers() * got.num_frames * 8 / 10);

  // Solve (issue 5): its own gates, recorded in its entry.
  ASSERT_EQ(stage["solve"]["gates"].size(), 2u) << stage["solve"].dump();
  for (const auto& g : stage["solve"]["gates"])
    EXPECT_LE(g["value"].get<double>(), g["budget"].get<double>()) << g.dump();
  EXPECT_LE(stage["solve"]["marker_rms_mm"].get<double>(), stage["solve"]["gate_rms_mm"].get<double>());
  EXPECT_EQ(stage["solve"]["frames_over_gate"]["frames"], 0);

  // Retarget (issue 7): planted feet do not skate (3 mm) nor go through the
  // floor (1 mm); the rig is stocky, so the motion is scaled.
  EXPECT_LE(stage["retarget"]["max_skate_mm"].get<double>(), 3.0);
  EXPECT_LE(stage["retarget"]["max_penetration_mm"].get<double>(), 1.0);
  EXPECT_LT(stage["retarget"]["vertical_scale"].get<double>(), 0.9);

  // Play (issues 8, 28): the clip once, for its own length, at 30 fps, from the follow camera.
  const double clip_seconds = stage["play"]["clip_seconds"].get<double>();
  EXPECT_NEAR(clip_seconds, 2.0, 0.05);
  EXPECT_EQ(stage["play"]["frames"].get<int>(), static_cast<int>(std::floor(clip_seconds * 30 + 1e-9)) + 1);
  EXPECT_FALSE(stage["play"]["looped"].get<bool>());
  EXPECT_EQ(stage["play"]["camera"], "follow");
  EXPECT_GT(fs::file_size(out + "/torus.mp4"), 10000u);

  // The report: every chart and still inline.
  const std::string html = ReadBytes(out + "/report.html");
  EXPECT_NE(html.find("<svg"), std::string::npos);
  EXPECT_NE(html.find("data:image/png;base64,"), std::string::npos);
}

}  // namespace
}  // namespace mocap
