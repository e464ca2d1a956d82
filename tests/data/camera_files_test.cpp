#include "data/camera_files.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "data/io.h"
#include "data/rotation.h"
#include "data/trc.h"
#include "tests/support/test_paths.h"

namespace mocap {
namespace {

using ::mocap::testing::TempDir;

constexpr char kToml[] = "multicam_pose2sim_demo/calibration/Calib_qualisys.toml";
constexpr char kQca[] = "multicam_pose2sim_demo/calibration/Calib.qca.txt";

std::string Slurp(const std::string& path) {
  std::string text;
  EXPECT_TRUE(ReadFileText(path, &text).ok()) << path;
  return text;
}

std::string WriteTemp(const std::string& dir, const std::string& name, const std::string& text) {
  const std::string path = dir + "/" + name;
  EXPECT_TRUE(WriteFileAtomic(path, text).ok());
  return path;
}

std::string ReplaceOnce(std::string text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

// The file must be refused with one line naming it and containing `fragment`.
void ExpectRefused(const std::string& path, const std::string& fragment) {
  CameraRig rig;
  const Status s = ReadCameraRig(path, &rig);
  ASSERT_FALSE(s.ok()) << path << " accepted; expected: " << fragment;
  EXPECT_EQ(s.message().rfind(path + ": ", 0), 0u) << s.message();
  EXPECT_NE(s.message().find(fragment), std::string::npos) << s.message();
  EXPECT_EQ(s.message().find('\n'), std::string::npos) << s.message();
}

void ExpectSameCamera(const Camera& a, const Camera& b, double tolerance) {
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.width, b.width);
  EXPECT_EQ(a.height, b.height);
  EXPECT_LE((a.K - b.K).cwiseAbs().maxCoeff(), tolerance) << a.name;
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(a.distortion[i], b.distortion[i], tolerance) << a.name;
  EXPECT_LE((a.cam_from_world.rotation.toRotationMatrix() - b.cam_from_world.rotation.toRotationMatrix())
                .cwiseAbs()
                .maxCoeff(),
            tolerance)
      << a.name;
  EXPECT_LE((a.cam_from_world.translation - b.cam_from_world.translation).cwiseAbs().maxCoeff(), tolerance) << a.name;
}

CameraRig SyntheticRig() {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  CameraRig rig;
  // "01" and "cam_01" sanitise to the same FileStorage key; "left: #2" needs quoting.
  const char* names[] = {"cam01", "side view", "01", "cam_01", "left: #2"};
  for (const char* name : names) {
    Camera c;
    c.name = name;
    c.width = 1280;
    c.height = 720;
    c.K << 900 + 100 * u(rng), 0.01, 640 + 5 * u(rng), 0, 905 + 100 * u(rng), 360 + 5 * u(rng), 0, 0, 1;
    c.distortion = {0.1 * u(rng), 0.01 * u(rng), 1e-3 * u(rng), 1e-3 * u(rng), 1e-4 * u(rng)};
    c.cam_from_world.rotation = ExpMap(Eigen::Vector3d(u(rng), u(rng), u(rng)) * 2.5);
    c.cam_from_world.translation = Eigen::Vector3d(u(rng), u(rng), u(rng)) * 4;
    rig.cameras.push_back(c);
  }
  return rig;
}

TEST(CameraFiles, YupFromZupMapsAxes) {
  const Eigen::Vector3d p = YupFromZup() * Eigen::Vector3d(1, 2, 3);
  EXPECT_LE((p - Eigen::Vector3d(1, 3, -2)).norm(), 1e-15);
  EXPECT_GE(YupFromZup().rotation.w(), 0.0);
  // Z up becomes Y up.
  EXPECT_LE((YupFromZup() * Eigen::Vector3d::UnitZ() - Eigen::Vector3d::UnitY()).norm(), 1e-15);
}

TEST(CameraFiles, YamlRoundTrip) {
  const CameraRig rig = SyntheticRig();
  for (const char* name : {"cameras.yaml", "cameras.yml", "cameras.xml"}) {
    const std::string path = TempDir() + "/" + name;
    ASSERT_TRUE(WriteCameraRig(path, rig).ok()) << name;
    CameraRig again;
    const Status s = ReadCameraRig(path, &again);
    ASSERT_TRUE(s.ok()) << s.message();
    ASSERT_EQ(again.cameras.size(), rig.cameras.size());
    for (size_t i = 0; i < rig.cameras.size(); ++i) ExpectSameCamera(rig.cameras[i], again.cameras[i], 1e-12);
  }
  // The layout the contract names: one node per camera, units and axes stated.
  const std::string path = TempDir() + "/cameras.yaml";
  ASSERT_TRUE(WriteCameraRig(path, rig).ok());
  const std::string text = Slurp(path);
  EXPECT_EQ(text.rfind("%YAML", 0), 0u);
  for (const char* key :
       {"units: m", "up_axis: Y", "camera_names:", "cam01:", "side_view:", "cam_01:", "cam_01_2:", "left___2:",
        "camera_matrix: !!opencv-matrix", "distortion_coefficients:", "rotation:", "translation:", "image_width: 1280"})
    EXPECT_NE(text.find(key), std::string::npos) << key << "\n" << text;
}

TEST(CameraFiles, YamlMillimetresAndZUp) {
  // A hand-written file: camera at (0, 0, 2) m in a Z-up world, looking down -Z.
  const std::string dir = TempDir();
  const std::string text =
      "%YAML:1.0\n---\nunits: mm\nup_axis: Z\n"
      "top:\n  image_width: 640\n  image_height: 480\n"
      "  camera_matrix: !!opencv-matrix\n    rows: 3\n    cols: 3\n    dt: d\n"
      "    data: [ 500., 0., 320., 0., 500., 240., 0., 0., 1. ]\n"
      "  distortion_coefficients: [ 0., 0., 0., 0. ]\n"
      "  rotation: !!opencv-matrix\n    rows: 3\n    cols: 3\n    dt: d\n"
      "    data: [ 1., 0., 0., 0., -1., 0., 0., 0., -1. ]\n"
      "  translation: [ 0., 0., 2000. ]\n";
  CameraRig rig;
  const Status s = ReadCameraRig(WriteTemp(dir, "top.yaml", text), &rig);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(rig.cameras.size(), 1u);
  EXPECT_EQ(rig.cameras[0].name, "top");
  // Centre (0, 0, 2) Z up -> (0, 2, 0) Y up; the floor point below projects to the principal point.
  EXPECT_LE((rig.cameras[0].center_in_world() - Eigen::Vector3d(0, 2, 0)).norm(), 1e-12);
  Eigen::Vector2d pixel;
  ASSERT_TRUE(rig.cameras[0].Project(Eigen::Vector3d(0, 0, 0), &pixel));
  EXPECT_LE((pixel - Eigen::Vector2d(320, 240)).norm(), 1e-9);
  // A floor point 1 m along +x: file axes keep x, so it lands fx * 1/2 = 250 px to the right.
  ASSERT_TRUE(rig.cameras[0].Project(Eigen::Vector3d(1, 0, 0), &pixel));
  EXPECT_LE((pixel - Eigen::Vector2d(570, 240)).norm(), 1e-9);
}

TEST(CameraFiles, ReadsPose2SimToml) {
  MOCAP_REAL_FILE(path, kToml);
  CameraRig rig;
  const Status s = ReadCameraRig(path, &rig);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(rig.cameras.size(), 4u);
  const char* names[] = {"cam_01", "cam_02", "cam_03", "cam_04"};
  for (int i = 0; i < 4; ++i) {
    const Camera& c = rig.cameras[i];
    EXPECT_EQ(c.name, names[i]);
    EXPECT_EQ(c.width, 1088);
    EXPECT_EQ(c.height, 1920);
    // MANIFEST: fx 1673-1682 px, cx 513-535 (cam_04: 540), cy 948-964.
    EXPECT_GT(c.K(0, 0), 1673);
    EXPECT_LT(c.K(0, 0), 1682);
    EXPECT_GT(c.K(1, 2), 948);
    EXPECT_LT(c.K(1, 2), 965);
    // Every camera stands 1.6-2.2 m above the floor in our Y-up world.
    EXPECT_GT(c.center_in_world().y(), 1.6) << c.name;
    EXPECT_LT(c.center_in_world().y(), 2.2) << c.name;
  }
  EXPECT_DOUBLE_EQ(rig.cameras[0].K(0, 0), 1681.244873046875);
  EXPECT_DOUBLE_EQ(rig.cameras[0].K(0, 2), 532.97369384375);
  EXPECT_DOUBLE_EQ(rig.cameras[0].distortion[0], -0.000721609375);
  EXPECT_DOUBLE_EQ(rig.cameras[0].distortion[3], 1.078125e-05);
  EXPECT_EQ(rig.cameras[0].distortion[4], 0.0);
  // cam_01's centre, worked by hand from the file: C = -R^T t = (1.46023, -1.90916, 1.89651) Z up
  // (the qca's x, y, z in mm), so (1.46023, 1.89651, 1.90916) in our axes.
  EXPECT_LE((rig.cameras[0].center_in_world() - Eigen::Vector3d(1.4602324, 1.8965059, 1.9091590)).norm(), 1e-6);
}

TEST(CameraFiles, QualisysQcaAgreesWithPose2SimToml) {
  MOCAP_REAL_FILE(toml_path, kToml);
  MOCAP_REAL_FILE(qca_path, kQca);
  CameraRig toml, qca;
  ASSERT_TRUE(ReadCameraRig(toml_path, &toml).ok());
  const Status s = ReadCameraRig(qca_path, &qca);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(qca.cameras.size(), 4u);
  for (int i = 0; i < 4; ++i) {
    const Camera& a = qca.cameras[i];
    const Camera& b = toml.cameras[i];
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.width, b.width);
    EXPECT_EQ(a.height, b.height);
    EXPECT_LE((a.K - b.K).cwiseAbs().maxCoeff(), 1e-3) << a.name;
    EXPECT_LE(AngleBetween(a.cam_from_world.rotation, b.cam_from_world.rotation), 1e-4) << a.name;
    EXPECT_LE((a.center_in_world() - b.center_in_world()).norm(), 1e-3) << a.name;
    // Pose2Sim's TOML holds the qca coefficients divided by 64; the importer keeps them as they are.
    for (int k = 0; k < 4; ++k) EXPECT_NEAR(a.distortion[k], 64 * b.distortion[k], 1e-9) << a.name << " " << k;
  }
  EXPECT_DOUBLE_EQ(qca.cameras[0].distortion[0], -0.046183);
  EXPECT_DOUBLE_EQ(qca.cameras[0].distortion[2], 0.000608);
}

// Per-camera median distance between the projection of Pose2Sim's triangulated
// points and the OpenPose detections, frames 0, 50 and 99.
// `inverse_pose` reads the file's pose the other way round (as world_from_cam),
// `convert_axes` false skips the Z-up -> Y-up change of the world: both wrong.
std::vector<double> MedianReprojection(const CameraRig& rig, const MarkerTrajectories& trc, bool inverse_pose,
                                       bool convert_axes) {
  // BODY_25B index of each TRC point (MANIFEST order).
  const std::vector<std::pair<std::string, int>> body25b = {
      {"RHip", 12},     {"RKnee", 14}, {"RAnkle", 16}, {"RBigToe", 22},  {"RSmallToe", 23}, {"RHeel", 24},
      {"LHip", 11},     {"LKnee", 13}, {"LAnkle", 15}, {"LBigToe", 19},  {"LSmallToe", 20}, {"LHeel", 21},
      {"Neck", 17},     {"Head", 18},  {"Nose", 0},    {"RShoulder", 6}, {"RElbow", 8},     {"RWrist", 10},
      {"LShoulder", 5}, {"LElbow", 7}, {"LWrist", 9}};
  std::vector<double> medians;
  for (int c = 0; c < 4; ++c) {
    Camera camera = rig.cameras[c];
    if (inverse_pose) {
      // The file's (R, t) as world_from_cam, in the file's own axes.
      const Rigid3d cam_from_file = camera.cam_from_world * YupFromZup().Inverse();
      camera.cam_from_world = cam_from_file.Inverse() * YupFromZup().Inverse();
    }
    std::vector<double> errors;
    for (int frame : {0, 50, 99}) {
      char file[128];
      std::snprintf(file, sizeof file, "multicam_pose2sim_demo/pose-associated/cam%02d_json/cam%02d.%04d.json", c + 1,
                    c + 1, frame);
      const std::string path = ::mocap::testing::RealFile(file);
      EXPECT_FALSE(path.empty()) << file;
      if (path.empty()) continue;
      const nlohmann::json json = nlohmann::json::parse(Slurp(path), nullptr, false);
      EXPECT_FALSE(json.is_discarded()) << file;
      if (json.is_discarded() || json["people"].empty()) continue;
      const auto& keypoints = json["people"][0]["pose_keypoints_2d"];
      EXPECT_EQ(keypoints.size(), 75u) << file;
      if (keypoints.size() != 75) continue;
      for (const auto& [label, index] : body25b) {
        const double likelihood = keypoints[3 * index + 2].get<double>();
        if (likelihood < 0.3) continue;
        const Eigen::Vector3d p_trc = trc.position(frame, trc.Find(label));
        // MANIFEST: calibration world = (Z, X, Y) of the TRC.
        const Eigen::Vector3d p_calib(p_trc.z(), p_trc.x(), p_trc.y());
        const Eigen::Vector3d p_world = convert_axes ? YupFromZup() * p_calib : p_calib;
        Eigen::Vector2d pixel;
        if (!camera.Project(p_world, &pixel)) {
          errors.push_back(std::numeric_limits<double>::infinity());
          continue;
        }
        const Eigen::Vector2d detected(keypoints[3 * index].get<double>(), keypoints[3 * index + 1].get<double>());
        errors.push_back((pixel - detected).norm());
      }
    }
    EXPECT_GT(errors.size(), 40u);
    std::sort(errors.begin(), errors.end());
    medians.push_back(errors.empty() ? std::numeric_limits<double>::infinity() : errors[errors.size() / 2]);
  }
  return medians;
}

TEST(CameraFiles, CalibrationsReprojectPose2SimPointsOntoDetections) {
  MOCAP_REAL_FILE(toml_path, kToml);
  MOCAP_REAL_FILE(qca_path, kQca);
  MOCAP_REAL_FILE(trc_path, "multicam_pose2sim_demo/expected/S00_P00_T01_BalancingTrial_0-100.trc");
  MarkerTrajectories trc;
  ASSERT_TRUE(ReadTrc(trc_path, &trc).ok());
  for (const std::string& path : {toml_path, qca_path}) {
    CameraRig rig;
    ASSERT_TRUE(ReadCameraRig(path, &rig).ok()) << path;
    const std::vector<double> good = MedianReprojection(rig, trc, false, true);
    const std::vector<double> inverted = MedianReprojection(rig, trc, true, true);
    const std::vector<double> unconverted = MedianReprojection(rig, trc, false, false);
    for (int c = 0; c < 4; ++c) {
      // MANIFEST: 7-17 px per camera.
      EXPECT_LT(good[c], 25.0) << path << " camera " << c;
      EXPECT_GT(good[c], 1.0) << path << " camera " << c;  // detections are noisy, not the projections
      EXPECT_GT(inverted[c], 200.0) << path << " camera " << c;
      EXPECT_GT(unconverted[c], 200.0) << path << " camera " << c;
      std::printf("%s cam%d median reprojection %.1f px (pose inverted: %.0f, world axes unconverted: %.0f)\n",
                  path.substr(path.find_last_of('/') + 1).c_str(), c + 1, good[c], inverted[c], unconverted[c]);
    }
  }
}

TEST(CameraFiles, TomlRefusesBadInput) {
  const std::string dir = TempDir();
  const std::string good =
      "[cam_01]\nname = \"a\"\nsize = [ 640.0, 480.0]\n"
      "matrix = [ [ 500.0, 0.0, 320.0], [ 0.0, 500.0, 240.0], [ 0.0, 0.0, 1.0]]\n"
      "distortions = [ 0.1, 0.0, 0.0, 0.0]\nrotation = [ 0.1, 0.2, 0.3]\n"
      "translation = [ 0.0, 0.0, 3.0]\nfisheye = false\n";
  CameraRig rig;
  ASSERT_TRUE(ReadCameraRig(WriteTemp(dir, "good.toml", good), &rig).ok());
  int n = 0;
  auto bad = [&](const std::string& text, const std::string& fragment) {
    ExpectRefused(WriteTemp(dir, "bad" + std::to_string(n++) + ".toml", text), fragment);
  };
  bad(ReplaceOnce(good, "size = [ 640.0, 480.0]\n", ""), "[cam_01] size: missing");
  bad(ReplaceOnce(good, "rotation = [ 0.1, 0.2, 0.3]\n", ""), "[cam_01] rotation: missing");
  bad(ReplaceOnce(good, "translation = [ 0.0, 0.0, 3.0]\n", ""), "[cam_01] translation: missing");
  bad(ReplaceOnce(good, "distortions = [ 0.1, 0.0, 0.0, 0.0]\n", ""), "[cam_01] distortions: missing");
  bad(ReplaceOnce(good, "matrix = [", "matrixx = ["), "[cam_01] matrix: missing");
  bad(ReplaceOnce(good, "[ 0.0, 0.0, 1.0]]", "]"), "[cam_01] matrix: must be 3 rows of 3 numbers");
  bad(ReplaceOnce(good, "[ 0.0, 500.0, 240.0]", "[ 0.0, 500.0]"), "[cam_01] matrix: must be 3 rows of 3 numbers");
  bad(ReplaceOnce(good, "[ 500.0, 0.0, 320.0]", "[ -500.0, 0.0, 320.0]"), "focal lengths must be positive");
  bad(ReplaceOnce(good, "[ 500.0, 0.0, 320.0]", "[ 0.0, 0.0, 320.0]"), "focal lengths must be positive");
  bad(ReplaceOnce(good, "[ 0.0, 0.0, 1.0]]", "[ 0.0, 0.0, 2.0]]"), "[fx s cx; 0 fy cy; 0 0 1]");
  bad(ReplaceOnce(good, "rotation = [ 0.1, 0.2, 0.3]", "rotation = [ 0.1, nan, 0.3]"),
      "[cam_01] rotation: holds a value that is not finite");
  bad(ReplaceOnce(good, "translation = [ 0.0, 0.0, 3.0]", "translation = [ 0.0, inf, 3.0]"), "not finite");
  bad(ReplaceOnce(good, "rotation = [ 0.1, 0.2, 0.3]", "rotation = [ 0.1, 0.2]"),
      "[cam_01] rotation: expected 3 numbers, got 2");
  bad(ReplaceOnce(good, "rotation = [ 0.1, 0.2, 0.3]", "rotation = [ 0.1, \"x\", 0.3]"), "not a number");
  bad(ReplaceOnce(good, "distortions = [ 0.1, 0.0, 0.0, 0.0]", "distortions = [ 0.1, 0.0]"),
      "[cam_01] distortions: expected 4 numbers");
  bad(ReplaceOnce(good, "size = [ 640.0, 480.0]", "size = [ 640.5, 480.0]"), "[cam_01] size");
  bad(ReplaceOnce(good, "size = [ 640.0, 480.0]", "size = [ 0.0, 480.0]"), "[cam_01] size");
  bad(ReplaceOnce(good, "fisheye = false", "fisheye = true"), "fisheye cameras are not supported");
  bad("[metadata]\nadjusted = false\n", "no camera sections");
  bad("", "no camera sections");
  bad(ReplaceOnce(good, "[cam_01]", "[cam_01"), "line 1");
  bad(good + "\n[cam_02]\n" + good.substr(good.find("name")), "duplicate name");

  // Truncation: a cut between sections leaves a valid, shorter file (TOML cannot
  // tell); every other cut is refused, and no cut gives different numbers.
  MOCAP_REAL_FILE(path, kToml);
  const std::string full = Slurp(path);
  CameraRig whole;
  ASSERT_TRUE(ReadCameraRig(path, &whole).ok());
  int refused = 0, accepted = 0;
  for (size_t cut = 0; cut < full.size(); ++cut) {
    const std::string p = "cut.toml";
    CameraRig part;
    const Status s = ParseCameraRig(p, full.substr(0, cut), &part);
    if (!s.ok()) {
      ++refused;
      EXPECT_EQ(s.message().rfind(p + ": ", 0), 0u) << s.message();
      continue;
    }
    ++accepted;
    ASSERT_LE(part.cameras.size(), whole.cameras.size());
    for (size_t i = 0; i < part.cameras.size(); ++i) ExpectSameCamera(whole.cameras[i], part.cameras[i], 0.0);
  }
  EXPECT_GT(refused, static_cast<int>(full.size()) * 9 / 10);
  EXPECT_GT(accepted, 0);
}

TEST(CameraFiles, QcaRefusesBadInput) {
  MOCAP_REAL_FILE(path, kQca);
  const std::string full = Slurp(path);
  const std::string dir = TempDir();
  int n = 0;
  auto bad = [&](const std::string& text, const std::string& fragment) {
    ExpectRefused(WriteTemp(dir, "bad" + std::to_string(n++) + ".qca.txt", text), fragment);
  };
  bad(ReplaceOnce(full, "focalLengthU=\"107599.671875\"", ""),
      "camera 1 'cam_01', intrinsic: no attribute focalLengthU");
  bad(ReplaceOnce(full, "focalLengthU=\"107599.671875\"", "focalLengthU=\"-107599.671875\""),
      "focal lengths must be positive");
  bad(ReplaceOnce(full, "focalLengthU=\"107599.671875\"", "focalLengthU=\"fast\""), "'fast' is not a number");
  bad(ReplaceOnce(full, "focalLengthU=\"107599.671875\"", "focalLengthU=\"nan\""), "is not finite");
  bad(ReplaceOnce(full, "r11=\"0.5536380477336265\"", "r11=\"0.9\""), "is not a rotation matrix");
  bad(ReplaceOnce(full, "x=\"1460.2323709212087\"", ""), "transform: no attribute x");
  bad(ReplaceOnce(full, "viewrotation=\"0\"", "viewrotation=\"90\""), "viewrotation");
  bad(ReplaceOnce(full, "skew=\"0.000000\"", "skew=\"3\""), "skew");
  bad(ReplaceOnce(ReplaceOnce(full, "<calibration ", "<calib "), "</calibration>", "</calib>"),
      "not a Qualisys calibration");
  bad("<calibration><cameras/></calibration>", "no active camera");
  bad("not xml at all", "XML");
  // XML cannot end early without an unclosed element: every cut before the root's end is refused.
  const size_t end = full.rfind("</calibration>");
  for (size_t cut = 0; cut < end; ++cut) {
    CameraRig rig;
    const Status s = ParseCameraRig("cut.qca.txt", full.substr(0, cut), &rig);
    EXPECT_FALSE(s.ok()) << "cut " << cut;
    if (!s.ok()) {
      EXPECT_EQ(s.message().rfind("cut.qca.txt: ", 0), 0u) << s.message();
    }
  }
}

TEST(CameraFiles, YamlRefusesBadInput) {
  const CameraRig rig = SyntheticRig();
  const std::string dir = TempDir();
  const std::string good_path = dir + "/good.yaml";
  ASSERT_TRUE(WriteCameraRig(good_path, rig).ok());
  const std::string good = Slurp(good_path);
  int n = 0;
  auto bad = [&](const std::string& text, const std::string& fragment) {
    ExpectRefused(WriteTemp(dir, "bad" + std::to_string(n++) + ".yaml", text), fragment);
  };
  bad(ReplaceOnce(good, "camera_matrix:", "camera_matrx:"), "camera 'cam01', camera_matrix: missing");
  bad(ReplaceOnce(good, "image_width: 1280", "image_width: -3"), "image_width: must be a positive whole number");
  bad(ReplaceOnce(good, "units: m", "units: ft"), "units: must be");
  bad(ReplaceOnce(good, "up_axis: Y", "up_axis: X"), "up_axis: must be");
  bad(ReplaceOnce(good, "rows: 3\n      cols: 3", "rows: 1\n      cols: 9"),
      "camera 'cam01', camera_matrix: must be 3x3");
  // Three distortion coefficients.
  {
    std::string text = ReplaceOnce(good, "rows: 1\n      cols: 5", "rows: 1\n      cols: 3");
    const size_t at = text.find("data: [ ", text.find("distortion_coefficients"));
    text.replace(at, text.find(']', at) + 1 - at, "data: [ 0.1, 0.2, 0.3 ]");
    bad(text, "camera 'cam01', distortion_coefficients: must be 1x5");
  }
  // A 3x3 rotation that is not a rotation.
  {
    std::string text = good;
    const size_t key = text.find("rotation: !!opencv-matrix");
    text = text.substr(0, key) + ReplaceOnce(text.substr(key), "rows: 3\n      cols: 1", "rows: 3\n      cols: 3");
    const size_t at = text.find("data: [ ", key);
    text.replace(at, text.find(']', at) + 1 - at, "data: [ 1., 0., 0., 0., 1., 0., 0., 0., 2. ]");
    bad(text, "camera 'cam01', rotation: 3x3 matrix is not a rotation");
  }
  // A NaN focal length.
  {
    std::string text = good;
    const size_t at = text.find("data: [ ", text.find("camera_matrix")) + 8;
    text.replace(at, text.find(',', at) - at, ".nan");
    bad(text, "camera 'cam01', camera_matrix: holds a value that is not finite");
  }
  {
    std::string text = good;
    const size_t at = text.find("data: [ ", text.find("camera_matrix")) + 8;
    text.replace(at, text.find(',', at) - at, "0.");
    bad(text, "focal lengths must be positive");
  }
  bad(ReplaceOnce(good, "- cam01\n", "- cam99\n"), "camera_names: 'cam99' has no camera node");
  bad("%YAML:1.0\n---\nunits: m\n", "no camera nodes");
  bad("%YAML:1.0\n---\ncam: [ 1, 2\n", "OpenCV FileStorage");
  bad("this: is: not: yaml: {", "");
  // Truncated: camera_names comes first, so any cut that loses a camera is refused.
  int accepted = 0;
  for (size_t cut = 0; cut < good.size(); ++cut) {
    const std::string p = "cut.yaml";
    CameraRig part;
    const Status s = ParseCameraRig(p, good.substr(0, cut), &part);
    if (s.ok()) {
      ++accepted;
      ASSERT_EQ(part.cameras.size(), rig.cameras.size()) << "cut " << cut;
    } else {
      EXPECT_EQ(s.message().rfind(p + ": ", 0), 0u) << s.message();
      EXPECT_EQ(s.message().find('\n'), std::string::npos) << s.message();
    }
  }
  EXPECT_LE(accepted, 1);  // only a cut of the final newline can parse
}

TEST(CameraFiles, DispatchAndWriteErrors) {
  const std::string dir = TempDir();
  CameraRig rig;
  ExpectRefused(WriteTemp(dir, "cams.json", "{}"), "not a camera file");
  ExpectRefused(dir + "/absent.yaml", "cannot open");
  Status s = WriteCameraRig(dir + "/out.toml", SyntheticRig());
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find(".yaml"), std::string::npos) << s.message();
  CameraRig invalid = SyntheticRig();
  invalid.cameras[1].K(0, 0) = -1;
  s = WriteCameraRig(dir + "/out.yaml", invalid);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("side view"), std::string::npos) << s.message();
  std::string text;
  EXPECT_FALSE(ReadFileText(dir + "/out.yaml", &text).ok());  // nothing written
  // FileStorage trims unquoted strings: such names are refused, not silently changed.
  CameraRig spaced = SyntheticRig();
  spaced.cameras[0].name = "cam01 ";
  s = WriteCameraRig(dir + "/out.yaml", spaced);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("'cam01 '"), std::string::npos) << s.message();
}

}  // namespace
}  // namespace mocap
