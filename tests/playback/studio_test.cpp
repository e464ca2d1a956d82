#include "playback/studio.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <random>

#include "data/c3d.h"
#include "data/camera_files.h"
#include "data/gltf.h"
#include "data/io.h"
#include "data/kinematics.h"
#include "data/model_files.h"
#include "tests/support/test_paths.h"

namespace mocap {
namespace {
namespace fs = std::filesystem;

Camera TestCamera(int w, int h) {
  CameraRig rig;
  Eigen::AlignedBox3d box(Eigen::Vector3d(-1, 0, -1), Eigen::Vector3d(1, 1.8, 1));
  EXPECT_TRUE(PlaceStudioCameras(box, 1, w, h, 60, 7, &rig).ok());
  Camera c = rig.cameras[0];
  c.distortion = {-0.1, 0.02, 2e-4, -1e-4, 0};  // strong enough that ignoring it would miss by pixels
  return c;
}

// Independent grey-weighted centroid of the window around `guess`, background removed.
Eigen::Vector2d Centroid(const cv::Mat& img, const Eigen::Vector2d& guess, int half, double background) {
  double sw = 0, sx = 0, sy = 0;
  const int cx = static_cast<int>(std::lround(guess.x())), cy = static_cast<int>(std::lround(guess.y()));
  for (int y = cy - half; y <= cy + half; ++y)
    for (int x = cx - half; x <= cx + half; ++x) {
      if (x < 0 || y < 0 || x >= img.cols || y >= img.rows) continue;
      const double v = img.at<unsigned char>(y, x) - background;
      if (v <= 0) continue;
      sw += v, sx += v * x, sy += v * y;
    }
  return sw > 0 ? Eigen::Vector2d(sx / sw, sy / sw) : Eigen::Vector2d::Constant(NAN);
}

TEST(Studio, RefusesInvalidOptions) {
  StudioOptions o;
  std::string error;
  EXPECT_FALSE(o.IsValid(&error));  // no motion
  o.motion_path = "x.bvh";
  o.take_dir = "t";
  EXPECT_TRUE(o.IsValid(&error)) << error;
  StudioOptions bad = o;
  bad.num_cameras = 0;
  EXPECT_FALSE(bad.IsValid(&error));
  bad = o;
  bad.noise_px = -1;
  EXPECT_FALSE(bad.IsValid(&error));
  bad = o;
  bad.width = 3;
  EXPECT_FALSE(bad.IsValid(&error));
  bad = o;
  bad.marker_diameter = NAN;
  EXPECT_FALSE(bad.IsValid(&error));
  MarkerImageOptions mi;
  mi.supersample = 0;
  EXPECT_FALSE(mi.IsValid(&error));
  MarkerImager imager;
  Camera broken = TestCamera(64, 64);
  broken.K(0, 0) = -1;
  EXPECT_FALSE(imager.Create(broken, MarkerImageOptions{}).ok());
  StudioOptions missing = o;
  missing.motion_path = fs::path(testing::TempDir()) / "absent.bvh";
  missing.take_dir = fs::path(testing::TempDir()) / "take";
  const Status st = RenderStudioTake(missing);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("absent.bvh"), std::string::npos) << st.message();
}

TEST(Studio, UndistortInvertsProject) {
  const Camera c = TestCamera(640, 512);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.6, 0.6);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d p_cam(u(rng), 0.8 * u(rng), 1.0);
    const Eigen::Vector3d p_world = c.cam_from_world.Inverse() * p_cam;
    Eigen::Vector2d px, n;
    ASSERT_TRUE(c.Project(p_world, &px));
    ASSERT_TRUE(UndistortPixel(c, px, &n));
    EXPECT_LT((n - p_cam.head<2>()).norm(), 1e-12);
  }
}

TEST(Studio, CamerasSeeTheWholeVolume) {
  const Eigen::AlignedBox3d box(Eigen::Vector3d(-2.0, 0, -0.8), Eigen::Vector3d(1.5, 1.9, 1.2));
  CameraRig rig;
  ASSERT_TRUE(PlaceStudioCameras(box, 8, 1280, 1024, 60, 1, &rig).ok());
  ASSERT_EQ(rig.cameras.size(), 8u);
  for (const Camera& c : rig.cameras) {
    EXPECT_NEAR(2 * std::atan(0.5 * c.width / c.K(0, 0)) * 180 / M_PI, 60, 1.5);
    EXPECT_GE(c.distortion[0], -0.1);
    EXPECT_LE(c.distortion[0], 0.05);
    EXPECT_GT(c.center_in_world().y(), 2.0);
    for (int k = 0; k < 8; ++k) {
      Eigen::Vector2d px;
      ASSERT_TRUE(c.Project(box.corner(static_cast<Eigen::AlignedBox3d::CornerType>(k)), &px));
      EXPECT_GT(px.x(), 0);
      EXPECT_LT(px.x(), c.width - 1);
      EXPECT_GT(px.y(), 0);
      EXPECT_LT(px.y(), c.height - 1);
    }
  }
}

TEST(Studio, BlobCentresMatchProjectedTruth) {
  const Camera c = TestCamera(640, 512);
  MarkerImager imager;
  MarkerImageOptions options;
  ASSERT_TRUE(imager.Create(c, options).ok());
  // Markers spread over the image (including its distorted corners), 1.5-3.5 m away.
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-0.62, 0.62), depth(1.5, 3.5);
  std::vector<Eigen::Vector3d> markers;
  for (int i = 0; i < 60; ++i) {
    const double z = depth(rng);
    markers.push_back(c.cam_from_world.Inverse() * Eigen::Vector3d(u(rng) * z, 0.78 * u(rng) * z, z));
  }
  cv::Mat img(c.height, c.width, CV_8UC1, cv::Scalar(options.background));
  std::vector<MarkerView> views;
  imager.Render({markers}, markers, {}, {}, img.data, &views);
  double sum2 = 0;
  int n = 0;
  for (size_t i = 0; i < markers.size(); ++i) {
    if (views[i].visible_fraction < 1.0) continue;
    Eigen::Vector2d px;
    ASSERT_TRUE(c.Project(markers[i], &px));
    EXPECT_LT((px - views[i].pixel).norm(), 1e-12);
    bool isolated = px.x() > 6 && px.y() > 6 && px.x() < c.width - 7 && px.y() < c.height - 7;
    for (size_t k = 0; k < markers.size(); ++k)
      if (k != i && views[k].pixel.allFinite() && (views[k].pixel - px).norm() < 14) isolated = false;
    if (!isolated) continue;
    const Eigen::Vector2d centroid = Centroid(img, px, 5, options.background);
    sum2 += (centroid - px).squaredNorm();
    ++n;
  }
  ASSERT_GT(n, 30);
  const double rms = std::sqrt(sum2 / n);
  RecordProperty("centroid_rms_px", std::to_string(rms));
  EXPECT_LT(rms, 0.05) << n << " blobs";
  std::cout << "blob centroid vs projected truth: " << rms << " px RMS over " << n << " blobs\n";
}

// Markers and capsules given in the camera's frame (m), rendered through a
// 320x256 test camera.
struct CameraFrameRender {
  std::vector<MarkerView> views;
  cv::Mat img;
  MarkerImageOptions options;
};
CameraFrameRender RenderInCameraFrame(double marker_radius, const std::vector<Eigen::Vector3d>& markers_cam,
                                      const std::vector<Capsule>& capsules_cam) {
  CameraFrameRender out;
  const Camera c = TestCamera(320, 256);
  out.options.marker_radius = marker_radius;
  MarkerImager imager;
  EXPECT_TRUE(imager.Create(c, out.options).ok());
  const Rigid3d world_from_cam = c.cam_from_world.Inverse();
  std::vector<Eigen::Vector3d> markers;
  for (const Eigen::Vector3d& m : markers_cam) markers.push_back(world_from_cam * m);
  std::vector<Capsule> capsules;
  for (const Capsule& cap : capsules_cam)
    capsules.push_back({world_from_cam * cap.a, world_from_cam * cap.b, cap.radius});
  out.img = cv::Mat(c.height, c.width, CV_8UC1, cv::Scalar(out.options.background));
  imager.Render({markers}, markers, capsules, {}, out.img.data, &out.views);
  return out;
}

TEST(Studio, OccludersHideMarkers) {
  // A capsule across the line of sight of marker 0 (which crosses z = 1.5 m at
  // x = -0.225 m); one whose edge runs through the line of sight of marker 2,
  // hiding about half of it; marker 1 in the clear.
  const CameraFrameRender r = RenderInCameraFrame(
      0.02, {{-0.3, 0, 2.0}, {0.3, 0, 2.0}, {0.3, 0.3, 2.0}},
      {{{-0.225, -0.2, 1.5}, {-0.225, 0.2, 1.5}, 0.05}, {{0.275, 0.1, 1.5}, {0.275, 0.5, 1.5}, 0.05}});
  const std::vector<MarkerView>& views = r.views;
  ASSERT_EQ(views.size(), 3u);
  EXPECT_FALSE(views[0].visible);
  EXPECT_EQ(views[0].visible_fraction, 0.0);
  EXPECT_TRUE(views[1].visible);
  EXPECT_EQ(views[1].visible_fraction, 1.0);
  auto peak = [&](const Eigen::Vector2d& p) {
    int best = 0;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx)
        best = std::max<int>(best, r.img.at<unsigned char>(static_cast<int>(std::lround(p.y())) + dy,
                                                           static_cast<int>(std::lround(p.x())) + dx));
    return best;
  };
  EXPECT_EQ(peak(views[0].pixel), static_cast<int>(r.options.background));
  EXPECT_GT(peak(views[1].pixel), 200);
  EXPECT_GT(views[2].visible_fraction, 0.35);
  EXPECT_LT(views[2].visible_fraction, 0.65);
}

// A marker resting on a limb whose capsule would cut into it (the capsule's
// axis 25 mm from the marker's centre, radius 20 mm, marker radius 10 mm: the
// spheres overlap by 5 mm) is whole when the limb is seen side-on and hidden
// from behind the limb: markers are solid, the skin under them gives way.
TEST(Studio, CapsulesNeverCutIntoAMarker) {
  // Limb along camera x at depth 2 m; marker 0 on its side (25 mm off the axis
  // in camera y, at the axis' depth), marker 1 on its far side.
  const CameraFrameRender r =
      RenderInCameraFrame(0.01, {{-0.2, 0.025, 2.0}, {0.2, 0, 2.025}}, {{{-0.4, 0, 2.0}, {0.4, 0, 2.0}, 0.02}});
  ASSERT_EQ(r.views.size(), 2u);
  // 0.86 before capsules were thinned for the marker: the limb's surface cut
  // off the sliver of the marker inside it.
  EXPECT_EQ(r.views[0].visible_fraction, 1.0);
  EXPECT_EQ(r.views[1].visible_fraction, 0.0);
}

struct TakeRun {
  std::string dir;
  Status status;
};

TakeRun RunTake(const std::string& name, StudioOptions o) {
  TakeRun run;
  run.dir = (fs::path(testing::TempDir()) / name).string();
  o.take_dir = run.dir;
  run.status = RenderStudioTake(o);
  return run;
}

StudioOptions SmallTake(const std::string& motion) {
  StudioOptions o;
  o.motion_path = motion;
  o.num_cameras = 3;
  o.width = 480;
  o.height = 384;
  o.fps = 30;
  o.seconds = 0.2;
  o.calibration = false;
  o.png = true;
  return o;
}

std::vector<std::vector<std::string>> ReadCsv(const std::string& path) {
  std::string text;
  EXPECT_TRUE(ReadFileText(path, &text).ok());
  std::vector<std::vector<std::string>> rows;
  std::stringstream ss(text);
  std::string line;
  std::getline(ss, line);
  while (std::getline(ss, line)) {
    std::vector<std::string> cells;
    std::stringstream ls(line);
    std::string cell;
    while (std::getline(ls, cell, ',')) cells.push_back(cell);
    rows.push_back(cells);
  }
  return rows;
}

TEST(Studio, TakeFolderTruthAndOcclusion) {
  MOCAP_REAL_FILE(bvh, "bvh/cmu_131_01_start_walk_stop.bvh");
  StudioOptions o = SmallTake(bvh);
  o.calibration = true;
  const TakeRun run = RunTake("take", o);
  ASSERT_TRUE(run.status.ok()) << run.status.message();
  for (const char* f : {"markerset.json", "truth/cameras.yaml", "truth/markers.c3d", "truth/motion.glb",
                        "truth/skeleton.json", "truth/points2d/cam01.csv", "truth/points2d/cam03.csv",
                        "videos/cam01/000000.png", "videos/cam03/000006.png", "board.json"})
    EXPECT_TRUE(fs::exists(fs::path(run.dir) / f)) << f;
  EXPECT_FALSE(fs::exists(fs::path(run.dir) / "videos/cam01/000007.png"));
  EXPECT_TRUE(fs::exists(fs::path(run.dir) / "calibration/cam01") ||
              fs::exists(fs::path(run.dir) / "calibration/cam01.mkv"));

  // The 3D truth is FK of the truth motion with the marker set written beside it.
  Animation anim;
  ASSERT_TRUE(ReadGltf(run.dir + "/truth/motion.glb", &anim).ok());
  ASSERT_FALSE(anim.meshes.empty());
  Skeleton skeleton;
  ASSERT_TRUE(ReadSkeletonJson(run.dir + "/truth/skeleton.json", &skeleton).ok());
  MarkerSet set;
  ASSERT_TRUE(ReadMarkerSetJson(run.dir + "/markerset.json", skeleton, &set).ok());
  C3dFile c3d;
  ASSERT_TRUE(ReadC3d(run.dir + "/truth/markers.c3d", &c3d).ok());
  const MarkerTrajectories& truth = c3d.markers;
  ASSERT_EQ(truth.num_frames, 7);
  ASSERT_EQ(truth.num_markers(), static_cast<int>(set.markers.size()));
  EXPECT_EQ(truth.CountValid(), truth.num_frames * truth.num_markers());
  ASSERT_EQ(anim.motion.num_frames, truth.num_frames);
  double worst = 0;
  std::vector<Rigid3d> world;
  for (int f = 0; f < truth.num_frames; ++f) {
    ForwardKinematics(anim.skeleton, anim.motion, f, &world);
    for (int m = 0; m < truth.num_markers(); ++m) {
      const int seg = anim.skeleton.FindJoint(set.markers[m].segment);
      ASSERT_GE(seg, 0);
      worst = std::max(worst, (world[seg] * set.markers[m].offset - truth.position(f, m)).norm());
    }
  }
  EXPECT_LT(worst, 1e-5) << "m";

  // 2D truth = projection of the 3D truth; visible markers are bright, hidden ones dark.
  CameraRig rig;
  ASSERT_TRUE(ReadCameraRig(run.dir + "/truth/cameras.yaml", &rig).ok());
  int visible = 0, hidden = 0;
  for (const Camera& c : rig.cameras) {
    const auto rows = ReadCsv(run.dir + "/truth/points2d/" + c.name + ".csv");
    ASSERT_EQ(rows.size(), static_cast<size_t>(truth.num_frames * truth.num_markers()));
    std::vector<cv::Mat> frames;
    for (int f = 0; f < truth.num_frames; ++f) {
      char name[32];
      std::snprintf(name, sizeof name, "/%06d.png", f);
      frames.push_back(cv::imread(run.dir + "/videos/" + c.name + name, cv::IMREAD_UNCHANGED));
      ASSERT_EQ(frames.back().type(), CV_8UC1);
    }
    for (size_t i = 0; i < rows.size(); ++i) {
      ASSERT_EQ(rows[i].size(), 6u);
      const int f = std::stoi(rows[i][0]);
      const int m = static_cast<int>(i % truth.num_markers());
      EXPECT_EQ(rows[i][1], truth.labels[m]);
      Eigen::Vector2d px;
      ASSERT_TRUE(c.Project(truth.position(f, m), &px));
      // The CSV is projected from the double truth; the C3D keeps float32 mm
      // (about 6e-8 m here, 1e-5 px), the CSV 1e-6 px.
      EXPECT_NEAR(std::stod(rows[i][2]), px.x(), 2e-5);
      EXPECT_NEAR(std::stod(rows[i][3]), px.y(), 2e-5);
      const double fraction = std::stod(rows[i][5]);
      if (px.x() < 3 || px.y() < 3 || px.x() > c.width - 4 || px.y() > c.height - 4) continue;
      // Skip markers with another marker's projection close by.
      bool crowded = false;
      for (int k = 0; k < truth.num_markers(); ++k) {
        Eigen::Vector2d q;
        if (k != m && c.Project(truth.position(f, k), &q) && (q - px).norm() < 5) crowded = true;
      }
      if (crowded) continue;
      int peak = 0;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx)
          peak = std::max<int>(peak, frames[f].at<unsigned char>(static_cast<int>(std::lround(px.y())) + dy,
                                                                 static_cast<int>(std::lround(px.x())) + dx));
      if (rows[i][4] == "1" && fraction == 1.0) {
        EXPECT_GT(peak, 60) << c.name << " frame " << f << " " << truth.labels[m];
        ++visible;
      } else if (fraction == 0.0) {
        EXPECT_LE(peak, 8) << c.name << " frame " << f << " " << truth.labels[m];
        ++hidden;
      }
    }
  }
  EXPECT_GT(visible, 100);
  EXPECT_GT(hidden, 5);  // the body really hides markers
}

TEST(Studio, SeedsAndLosslessVideo) {
  MOCAP_REAL_FILE(bvh, "bvh/cmu_131_01_start_walk_stop.bvh");
  StudioOptions o = SmallTake(bvh);
  o.num_cameras = 2;
  o.seconds = 0.1;
  o.noise_px = 0.2;
  o.sensor_noise = 1.5;
  o.ghosts = 3;
  const TakeRun a = RunTake("seed_a", o), b = RunTake("seed_b", o);
  StudioOptions other = o;
  other.seed = 2;
  const TakeRun c = RunTake("seed_c", other);
  StudioOptions video = o;
  video.png = false;
  const TakeRun v = RunTake("seed_video", video);
  for (const TakeRun* r : {&a, &b, &c, &v}) ASSERT_TRUE(r->status.ok()) << r->status.message();
  auto bytes = [](const std::string& path) {
    std::vector<uint8_t> data;
    EXPECT_TRUE(ReadFileBytes(path, &data).ok()) << path;
    return data;
  };
  for (const char* f : {"videos/cam01/000000.png", "videos/cam02/000003.png", "truth/points2d/cam02.csv"})
    EXPECT_EQ(bytes(a.dir + "/" + f), bytes(b.dir + "/" + f)) << f;
  EXPECT_NE(bytes(a.dir + "/videos/cam01/000000.png"), bytes(c.dir + "/videos/cam01/000000.png"));

  // The FFV1 video reads back as exactly the PNG frames.
  cv::VideoCapture cap(v.dir + "/videos/cam01.mkv");
  ASSERT_TRUE(cap.isOpened());
  cv::Mat frame;
  int n = 0;
  while (cap.read(frame)) {
    char name[32];
    std::snprintf(name, sizeof name, "/%06d.png", n);
    const cv::Mat png = cv::imread(a.dir + "/videos/cam01" + name, cv::IMREAD_UNCHANGED);
    cv::Mat grey;
    if (frame.channels() == 3) {
      std::vector<cv::Mat> ch;
      cv::split(frame, ch);
      EXPECT_EQ(cv::countNonZero(ch[0] != ch[1]) + cv::countNonZero(ch[0] != ch[2]), 0);
      grey = ch[0];
    } else {
      grey = frame;
    }
    EXPECT_EQ(cv::countNonZero(grey != png), 0) << "frame " << n;
    ++n;
  }
  EXPECT_EQ(n, 4);
}

TEST(Studio, MarkerFileRendersItsMarkers) {
  MOCAP_REAL_FILE(c3d, "c3d/cmu_85_02.c3d");
  StudioOptions o = SmallTake(c3d);
  o.num_cameras = 2;
  o.seconds = 0.1;
  const TakeRun run = RunTake("c3d_take", o);
  ASSERT_TRUE(run.status.ok()) << run.status.message();
  EXPECT_TRUE(fs::exists(run.dir + "/truth/markers.c3d"));
  EXPECT_FALSE(fs::exists(run.dir + "/truth/motion.glb"));
  const auto rows = ReadCsv(run.dir + "/truth/points2d/cam01.csv");
  int visible = 0;
  for (const auto& r : rows) visible += r[4] == "1";
  EXPECT_GT(visible, static_cast<int>(rows.size()) / 2);
}

}  // namespace
}  // namespace mocap
