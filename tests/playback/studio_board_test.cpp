#include "playback/studio_board.h"

#include <apriltag/apriltag.h>
#include <apriltag/common/image_u8.h>
#include <apriltag/tag16h5.h>
#include <apriltag/tag25h9.h>
#include <apriltag/tag36h11.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "data/io.h"
#include "playback/camera_view.h"
#include "playback/studio.h"
#include "tests/support/test_paths.h"

namespace mocap {
namespace {

namespace fs = std::filesystem;

// Three 640x512 cameras (fx 900 px: a 39 degree field of view) 3.2 m from the
// volume's axis, 2.2 m up, with barrel or pincushion distortion and some
// decentring, so that a 0.12 m tag spans about 30-40 px when it faces a camera:
// the pixel scale of the default 1280x1024, 60 degree cameras 3-5 m away.
CameraRig TestRig() {
  CameraRig rig;
  const double k[3][5] = {
      {-0.20, 0.08, 0.0008, -0.0006, 0.0}, {-0.12, 0.03, -0.0005, 0.0004, -0.01}, {0.05, -0.02, 0.0, 0.0, 0.0}};
  for (int i = 0; i < 3; ++i) {
    Camera c;
    char name[16];
    std::snprintf(name, sizeof name, "cam%02d", i + 1);
    c.name = name;
    c.width = 640, c.height = 512;
    c.K << 900, 0, 321.3, 0, 901.5, 254.2, 0, 0, 1;
    for (int j = 0; j < 5; ++j) c.distortion[j] = k[i][j];
    const double a = 2 * M_PI * i / 3 + 0.3;
    const Eigen::Vector3d eye(0.45 + 3.2 * std::cos(a), 2.2, 0.3 + 3.2 * std::sin(a));
    c.cam_from_world = CamFromWorldLookAt(eye, Eigen::Vector3d(0.45, 0.7, 0.3));
    rig.cameras.push_back(c);
  }
  return rig;
}

CalibrationFootageOptions TestOptions() {
  CalibrationFootageOptions o;
  o.poses_per_camera = 2;
  o.coverage_poses_per_camera = 0;  // the volume poses' rendering; the coverage plan has its own test
  o.floor_frames = 1;
  o.volume_center_in_world = Eigen::Vector3d(0.45, 1.0, 0.3);
  o.volume_radius = 0.35;
  o.min_height = 0.8, o.max_height = 1.3;
  o.seed = 7;
  return o;
}

struct Detection {
  int id;
  int hamming;
  std::array<Eigen::Vector2d, 4> corners;  // OpenCV pixel convention (apriltag's minus 0.5)
};

class Detector {
 public:
  Detector() : family_(tag36h11_create()), detector_(apriltag_detector_create()) {
    apriltag_detector_add_family(detector_, family_);
    detector_->quad_decimate = 1.0;  // full resolution: the accurate setting calibration uses
    detector_->quad_sigma = 0.0;
    detector_->refine_edges = 1;
    detector_->nthreads = 2;
  }
  ~Detector() {
    apriltag_detector_destroy(detector_);
    tag36h11_destroy(family_);
  }
  std::vector<Detection> Detect(const std::vector<unsigned char>& grey, int width, int height) {
    image_u8_t im{width, height, width, const_cast<uint8_t*>(grey.data())};
    zarray_t* found = apriltag_detector_detect(detector_, &im);
    std::vector<Detection> out;
    for (int i = 0; i < zarray_size(found); ++i) {
      apriltag_detection_t* det;
      zarray_get(found, i, &det);
      Detection d{det->id, det->hamming, {}};
      for (int k = 0; k < 4; ++k) d.corners[k] = Eigen::Vector2d(det->p[k][0] - 0.5, det->p[k][1] - 0.5);
      out.push_back(d);
    }
    apriltag_detections_destroy(found);
    return out;
  }

 private:
  apriltag_family_t* family_;
  apriltag_detector_t* detector_;
};

TEST(StudioBoard, InvalidInputsAreRefused) {
  const CameraRig rig = TestRig();
  const BoardLayout board = DefaultBoard();
  auto refused = [&](auto edit, const std::string& cause) {
    CalibrationFootageOptions o = TestOptions();
    edit(o);
    std::string why;
    EXPECT_FALSE(o.IsValid(&why));
    EXPECT_NE(why.find(cause), std::string::npos) << why;
    std::vector<Rigid3d> poses;
    const Status s = CalibrationBoardPoses(rig, board, o, &poses);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message().find(cause), std::string::npos) << s.message();
  };
  refused([](auto& o) { o.supersample = 0; }, "supersample");
  refused([](auto& o) { o.supersample = 9; }, "supersample");
  refused([](auto& o) { o.poses_per_camera = 0, o.floor_frames = 0; }, "no frames");
  refused([](auto& o) { o.noise_stddev = -1; }, "noise_stddev");
  refused([](auto& o) { o.noise_stddev = NAN; }, "noise_stddev");
  refused([](auto& o) { o.max_tilt_deg = 85; }, "max_tilt_deg");
  refused([](auto& o) { o.white = 0.01; }, "white must be brighter");
  refused([](auto& o) { o.fps = 0; }, "fps");
  refused([](auto& o) { o.min_height = 2, o.max_height = 1; }, "min_height");

  std::vector<Rigid3d> poses;
  BoardLayout bad = board;
  bad.tag_size = -1;
  Status s = CalibrationBoardPoses(rig, bad, TestOptions(), &poses);
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(s.message().rfind("board: tag_size_m", 0), 0u) << s.message();
  CameraRig no_cameras;
  EXPECT_FALSE(CalibrationBoardPoses(no_cameras, board, TestOptions(), &poses).ok());
  BoardImager imager;
  Camera zero = rig.cameras[0];
  zero.width = 0;
  EXPECT_FALSE(imager.Create(zero, board, TestOptions()).ok());
  const std::string dir = testing::TempDir();
  ASSERT_TRUE(WriteFileAtomic(dir + "/file", "x").ok());
  s = RenderCalibrationFootage(rig, board, TestOptions(), dir + "/file/take");
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(s.message().rfind(dir + "/file/take: ", 0), 0u) << s.message();
}

TEST(StudioBoard, FamilyTableMatchesTheAprilTagLibrary) {
  struct Fam {
    const char* name;
    apriltag_family_t* (*create)();
    void (*destroy)(apriltag_family_t*);
  };
  for (const Fam& f :
       {Fam{"tag36h11", tag36h11_create, tag36h11_destroy}, Fam{"tag25h9", tag25h9_create, tag25h9_destroy},
        Fam{"tag16h5", tag16h5_create, tag16h5_destroy}}) {
    apriltag_family_t* fam = f.create();
    const TagFamilyInfo* info = FindTagFamily(f.name);
    ASSERT_NE(info, nullptr) << f.name;
    EXPECT_EQ(info->num_codes, static_cast<int>(fam->ncodes)) << f.name;
    EXPECT_EQ(info->width_at_border, fam->width_at_border) << f.name;
    EXPECT_EQ(info->total_width, fam->total_width) << f.name;
    EXPECT_FALSE(fam->reversed_border) << f.name;
    f.destroy(fam);
  }
}

// Corner errors of the detector against the truth, in px.
struct CornerStats {
  double sum2 = 0, worst = 0;
  int corners = 0;
  void Add(double e) {
    sum2 += e * e;
    worst = std::max(worst, e);
    ++corners;
  }
  double rms() const { return std::sqrt(sum2 / std::max(corners, 1)); }
};

// The heart of it: the rendered tags are found by the apriltag detector with
// the board's ids, and their corners sit where Camera::Project (distortion on)
// puts the truth corners, in every camera, carried and on the floor. The
// image itself is exact to far better than that (ImageCoverageMatchesTheProjectedAreas;
// supersampling 8x8 instead of 4x4 changes none of these figures): what is left
// is the detector's own line fitting, which grows on foreshortened quads. So
// the 0.3 px bound holds per corner for tags seen within 45 degrees of their
// normal; from 45 to 60 degrees (the floor frames, seen from 2.2 m up at 3.2 m,
// are at 55-59) the bound is 0.5 px per corner, and 0.15 px RMS over all.
TEST(StudioBoard, RenderedTagsAreDetectedAtTheProjectedCorners) {
  const CameraRig rig = TestRig();
  const BoardLayout board = DefaultBoard();
  constexpr double kMaxViewAngleDeg = 60, kFacingDeg = 45;
  for (const double noise : {0.0, 1.0}) {
    CalibrationFootageOptions o = TestOptions();
    o.noise_stddev = noise;
    std::vector<Rigid3d> poses;
    ASSERT_TRUE(CalibrationBoardPoses(rig, board, o, &poses).ok());
    ASSERT_EQ(poses.size(), 7u);
    // The floor frame is the identity: board frame = world frame.
    EXPECT_TRUE(poses.back().rotation.isApprox(Eigen::Quaterniond::Identity()));
    EXPECT_EQ(poses.back().translation.norm(), 0.0);

    Detector detector;
    CornerStats facing, within60, oblique, floor_stats;
    Eigen::Vector2d bias = Eigen::Vector2d::Zero();
    double worst_pinhole = 0;
    int detected = 0, expected = 0, expected_found = 0, floor_detected = 0;
    for (int c = 0; c < 3; ++c) {
      const Camera& cam = rig.cameras[c];
      BoardImager imager;
      ASSERT_TRUE(imager.Create(cam, board, o).ok());
      std::vector<unsigned char> grey(cam.width * cam.height);
      for (int f = 0; f < static_cast<int>(poses.size()); ++f) {
        imager.Render(poses[f], c, f, grey.data());
        const bool floor = f + 1 == static_cast<int>(poses.size());
        auto view_angle_deg = [&](int t) {
          const Eigen::Vector3d centre = poses[f] * board.BoardFromTag(t).translation;
          const Eigen::Vector3d normal = poses[f].rotation * Eigen::Vector3d::UnitY();
          return std::acos(normal.dot((cam.center_in_world() - centre).normalized())) * 180 / M_PI;
        };
        const std::vector<Detection> found = detector.Detect(grey, cam.width, cam.height);
        // Tags within the view-angle bound with every corner 3 px inside the image.
        for (int t = 0; t < board.num_tags(); ++t) {
          if (view_angle_deg(t) > kMaxViewAngleDeg) continue;
          bool inside = true;
          for (const Eigen::Vector3d& p : board.TagCorners(t)) {
            Eigen::Vector2d px;
            inside = inside && cam.Project(poses[f] * p, &px) && px.x() > 2.5 && px.y() > 2.5 &&
                     px.x() < cam.width - 3.5 && px.y() < cam.height - 3.5;
          }
          if (!inside) continue;
          ++expected;
          for (const Detection& d : found) expected_found += d.id == board.IdAt(t);
        }
        for (const Detection& d : found) {
          const int index = board.IndexOf(d.id);
          ASSERT_GE(index, 0) << "camera " << c << " frame " << f << ": id " << d.id << " is not on the board";
          EXPECT_EQ(d.hamming, 0);
          ++detected;
          floor_detected += floor;
          const double angle = view_angle_deg(index);
          for (int k = 0; k < 4; ++k) {
            const Eigen::Vector3d corner = board.TagCorners(index)[k];
            // On the floor frame, the world point is the board point itself.
            const Eigen::Vector3d in_world = floor ? corner : poses[f] * corner;
            Eigen::Vector2d truth;
            ASSERT_TRUE(cam.Project(in_world, &truth));
            const double e = (d.corners[k] - truth).norm();
            if (angle <= kFacingDeg) facing.Add(e);
            (angle <= kMaxViewAngleDeg ? within60 : oblique).Add(e);
            if (angle <= kMaxViewAngleDeg) bias += d.corners[k] - truth;
            if (floor) floor_stats.Add(e);
            // The same corner without the lens: the image really is distorted.
            Camera pinhole = cam;
            pinhole.distortion = {};
            Eigen::Vector2d ideal;
            ASSERT_TRUE(pinhole.Project(in_world, &ideal));
            worst_pinhole = std::max(worst_pinhole, (d.corners[k] - ideal).norm());
            const double bound = angle <= kFacingDeg ? 0.3 : angle <= kMaxViewAngleDeg ? 0.5 : 2.0;
            EXPECT_LT(e, bound) << "camera " << c << " frame " << f << " id " << d.id << " corner " << k << " seen at "
                                << angle << " deg";
          }
        }
      }
    }
    bias /= std::max(within60.corners, 1);
    std::printf(
        "[ figures  ] noise %.1f: %d tags detected (%d on the floor); %d of the %d in view within %.0f deg "
        "found. Corner error, within %.0f deg: RMS %.3f px, max %.3f (%d corners); within %.0f deg: RMS "
        "%.3f, max %.3f, mean (%+.4f, %+.4f) (%d corners); floor frames: RMS %.3f, max %.3f; beyond %.0f "
        "deg: RMS %.3f, max %.3f (%d corners). Ignoring the lens the worst corner would be off %.1f px\n",
        noise, detected, floor_detected, expected_found, expected, kMaxViewAngleDeg, kFacingDeg, facing.rms(),
        facing.worst, facing.corners, kMaxViewAngleDeg, within60.rms(), within60.worst, bias.x(), bias.y(),
        within60.corners, floor_stats.rms(), floor_stats.worst, kMaxViewAngleDeg, oblique.rms(), oblique.worst,
        oblique.corners, worst_pinhole);
    EXPECT_EQ(expected_found, expected);
    EXPECT_GE(floor_detected, 3 * 20);  // the floor view fixes the world frame: nearly every tag in every camera
    EXPECT_GE(facing.corners, 200);
    EXPECT_LT(facing.worst, 0.3);
    EXPECT_LT(within60.rms(), 0.15);
    EXPECT_LT(within60.worst, 0.5);
    EXPECT_LT(bias.norm(), 0.02);   // no shift: the +0.5 px convention and the projection agree
    EXPECT_GT(worst_pinhole, 2.0);  // the lens matters: without it corners are off by many tolerances
  }
}

// Area of the image region bounded by the board rectangle [x0, x1] x [z0, z1]
// (board frame) at world_from_board, through the lens: shoelace over 64
// projected points per side (the sides are curved by the distortion), px^2.
double ProjectedArea(const Camera& cam, const Rigid3d& world_from_board, double x0, double z0, double x1, double z1) {
  const Eigen::Vector3d corners[4] = {{x0, 0, z0}, {x1, 0, z0}, {x1, 0, z1}, {x0, 0, z1}};
  std::vector<Eigen::Vector2d> ring;
  for (int side = 0; side < 4; ++side) {
    for (int i = 0; i < 64; ++i) {
      const Eigen::Vector3d p = corners[side] + (corners[(side + 1) % 4] - corners[side]) * (i / 64.0);
      Eigen::Vector2d px;
      EXPECT_TRUE(cam.Project(world_from_board * p, &px));
      ring.push_back(px);
    }
  }
  double twice = 0;
  for (size_t i = 0; i < ring.size(); ++i) {
    const Eigen::Vector2d& a = ring[i];
    const Eigen::Vector2d& b = ring[(i + 1) % ring.size()];
    twice += a.x() * b.y() - a.y() * b.x();
  }
  return std::abs(twice) / 2;
}

// Image formation checked against independent truth: with integer grey levels
// and no noise, the image's summed brightness above the background equals
// (white - background) * area(sheet) - (white - black) * area(black cells),
// each area the exact projection through the lens. A systematic edge offset of
// d px would change the sum by about d * (edge length) * (level step).
TEST(StudioBoard, ImageCoverageMatchesTheProjectedAreas) {
  const CameraRig rig = TestRig();
  const BoardLayout board = DefaultBoard();
  CalibrationFootageOptions o = TestOptions();
  o.noise_stddev = 0;
  o.ambient = 1, o.diffuse = 0;
  o.white = 235 / 255.0, o.black = 13 / 255.0, o.background = 51 / 255.0;
  std::vector<Rigid3d> poses;
  ASSERT_TRUE(CalibrationBoardPoses(rig, board, o, &poses).ok());
  apriltag_family_t* family = tag36h11_create();
  for (int c = 0; c < 2; ++c) {
    const Camera& cam = rig.cameras[c];
    BoardImager imager;
    ASSERT_TRUE(imager.Create(cam, board, o).ok());
    std::vector<unsigned char> grey(cam.width * cam.height);
    for (int f : {c, 6}) {  // a pose aimed at this camera (its whole sheet in view), and the floor
      imager.Render(poses[f], c, f, grey.data());
      double measured = 0;
      for (unsigned char g : grey) measured += g - 51.0;
      const double m = board.margin, cell = board.cell_size();
      const double sheet = ProjectedArea(cam, poses[f], -m, -m, board.width() + m, board.height() + m);
      double black = 0, black_edges = 0;
      for (int t = 0; t < board.num_tags(); ++t) {
        image_u8_t* im = apriltag_to_image(family, board.IdAt(t));
        for (int kz = 0; kz < 8; ++kz) {
          for (int kx = 0; kx < 8; ++kx) {
            if (im->buf[(kz + 1) * im->stride + kx + 1] > 127) continue;
            const double x0 = (t % board.cols) * board.pitch() + kx * cell,
                         z0 = (t / board.cols) * board.pitch() + kz * cell;
            const double a = ProjectedArea(cam, poses[f], x0, z0, x0 + cell, z0 + cell);
            black += a;
            black_edges += 4 * std::sqrt(a);  // a scale for the sensitivity, not exact
          }
        }
        image_u8_destroy(im);
      }
      const double expected = (235.0 - 51.0) * sheet - (235.0 - 13.0) * black;
      const double offset_px = (measured - expected) / (222.0 * black_edges + 184.0 * 4 * std::sqrt(sheet));
      std::printf(
          "[ figures  ] %s frame %d: brightness sum %.0f, from projected areas %.0f (%+.4f%%), as a uniform "
          "edge offset %+.5f px\n",
          cam.name.c_str(), f, measured, expected, 100 * (measured - expected) / expected, offset_px);
      EXPECT_LT(std::abs(measured - expected) / expected, 1e-3);
      EXPECT_LT(std::abs(offset_px), 0.002);
    }
  }
  tag36h11_destroy(family);
}

std::vector<unsigned char> ReadBytes(const std::string& path) {
  std::vector<uint8_t> bytes;
  EXPECT_TRUE(ReadFileBytes(path, &bytes).ok()) << path;
  return bytes;
}

TEST(StudioBoard, FootageFilesAreLosslessAndReproducible) {
  const CameraRig rig = TestRig();
  BoardLayout board = DefaultBoard();
  board.first_id = 40;
  CalibrationFootageOptions o = TestOptions();
  o.poses_per_camera = 1;
  const std::string video_take = testing::TempDir() + "/video", png_take = testing::TempDir() + "/png",
                    png_again = testing::TempDir() + "/png2", other_seed = testing::TempDir() + "/seed";
  CalibrationFootageSummary summary;
  Status s = RenderCalibrationFootage(rig, board, o, video_take, &summary);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(summary.frames, 4);
  EXPECT_EQ(summary.floor_frame_begin, 3);
  o.png = true;
  ASSERT_TRUE(RenderCalibrationFootage(rig, board, o, png_take).ok());
  ASSERT_TRUE(RenderCalibrationFootage(rig, board, o, png_again).ok());
  o.seed = 8;
  ASSERT_TRUE(RenderCalibrationFootage(rig, board, o, other_seed).ok());
  o.seed = 7;

  // board.json is the layout; board_poses.json the poses CalibrationBoardPoses gives.
  BoardLayout read;
  ASSERT_TRUE(ReadBoardJson(video_take + "/board.json", &read).ok());
  EXPECT_EQ(SerializeBoardJson(read), SerializeBoardJson(board));
  std::vector<Rigid3d> poses;
  ASSERT_TRUE(CalibrationBoardPoses(rig, board, o, &poses).ok());
  std::string text;
  ASSERT_TRUE(ReadFileText(video_take + "/truth/board_poses.json", &text).ok());
  const nlohmann::json doc = nlohmann::json::parse(text);
  ASSERT_EQ(doc["world_from_board"].size(), poses.size());
  for (size_t f = 0; f < poses.size(); ++f) {
    const auto& e = doc["world_from_board"][f];
    const auto& q = e["rotation_wxyz"];
    const Eigen::Quaterniond rotation(q[0].get<double>(), q[1].get<double>(), q[2].get<double>(), q[3].get<double>());
    EXPECT_GE(rotation.w(), 0.0);
    EXPECT_LT(rotation.angularDistance(poses[f].rotation), 1e-12);
    for (int i = 0; i < 3; ++i) EXPECT_EQ(e["translation_m"][i].get<double>(), poses[f].translation[i]);
    EXPECT_EQ(e["on_floor"].get<bool>(), f == 3);
  }
  EXPECT_EQ(doc["tags_in_view"]["cam02"].size(), poses.size());

  for (int c = 0; c < 3; ++c) {
    const Camera& cam = rig.cameras[c];
    BoardImager imager;
    ASSERT_TRUE(imager.Create(cam, board, o).ok());
    cv::VideoCapture video(video_take + "/calibration/" + cam.name + ".mkv", cv::CAP_FFMPEG);
    ASSERT_TRUE(video.isOpened());
    std::vector<unsigned char> grey(cam.width * cam.height);
    int frames = 0;
    cv::Mat bgr;
    for (int f = 0; video.read(bgr); ++f, ++frames) {
      ASSERT_LT(f, 4);
      imager.Render(poses[f], c, f, grey.data());
      const cv::Mat rendered(cam.height, cam.width, CV_8UC1, grey.data());
      ASSERT_EQ(bgr.type(), CV_8UC3);
      std::vector<cv::Mat> channels;
      cv::split(bgr, channels);
      for (const cv::Mat& ch : channels)
        EXPECT_EQ(cv::norm(ch, rendered, cv::NORM_INF), 0.0) << cam.name << " frame " << f;

      char name[32];
      std::snprintf(name, sizeof name, "/%06d.png", f);
      const std::string png = png_take + "/calibration/" + cam.name + name;
      const cv::Mat decoded = cv::imread(png, cv::IMREAD_UNCHANGED);
      ASSERT_EQ(decoded.type(), CV_8UC1) << png;
      EXPECT_EQ(cv::norm(decoded, rendered, cv::NORM_INF), 0.0) << png;
      EXPECT_EQ(ReadBytes(png), ReadBytes(png_again + "/calibration/" + cam.name + name)) << "same seed, same bytes";
      const cv::Mat other = cv::imread(other_seed + "/calibration/" + cam.name + name, cv::IMREAD_UNCHANGED);
      ASSERT_FALSE(other.empty());
      EXPECT_GT(cv::norm(other, rendered, cv::NORM_INF), 0.0) << "another seed, other noise";
    }
    EXPECT_EQ(frames, 4) << cam.name;
  }
  // Nothing temporary left behind.
  for (const std::string& take : {video_take, png_take})
    for (const auto& entry : fs::recursive_directory_iterator(take))
      EXPECT_EQ(entry.path().string().find(".tmp-"), std::string::npos) << entry.path();
}

}  // namespace
}  // namespace mocap

namespace mocap {
namespace {

// The noise: Gaussian of the stated deviation, fixed by the seed, independent
// of the thread count; another seed gives another field over the same image.
TEST(StudioBoard, NoiseIsSeededAndIndependentOfThreads) {
  const CameraRig rig = TestRig();
  const Camera& cam = rig.cameras[2];
  CalibrationFootageOptions o = TestOptions();
  o.noise_stddev = 2.0;
  std::vector<Rigid3d> poses;
  ASSERT_TRUE(CalibrationBoardPoses(rig, DefaultBoard(), o, &poses).ok());
  auto render = [&](uint64_t seed, int threads) {
    CalibrationFootageOptions opt = o;
    opt.seed = seed, opt.threads = threads;
    BoardImager imager;
    EXPECT_TRUE(imager.Create(cam, DefaultBoard(), opt).ok());
    std::vector<unsigned char> grey(cam.width * cam.height);
    imager.Render(poses[2], 2, 2, grey.data());
    return grey;
  };
  const std::vector<unsigned char> a = render(7, 1), b = render(7, 3), c = render(8, 2);
  EXPECT_EQ(a, b);
  // Rounded values: var(a - c) = 2 (sigma^2 + 1/12) in flat regions, which is
  // most of the image (background, board interior); edges add a little.
  double sum = 0, sum2 = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    const double d = double(a[i]) - double(c[i]);
    sum += d, sum2 += d * d;
  }
  const double mean = sum / a.size(), sd = std::sqrt(sum2 / a.size() - mean * mean);
  std::printf("[ figures  ] noise 2.0: difference of two seeds: mean %+.4f, sd %.3f (expected %.3f)\n", mean, sd,
              std::sqrt(2 * (4 + 1 / 12.0)));
  EXPECT_LT(std::abs(mean), 0.02);
  EXPECT_NEAR(sd, std::sqrt(2 * (4 + 1 / 12.0)), 0.05);
}

}  // namespace
}  // namespace mocap

namespace mocap {
namespace {

// Every image corner region (the outer fifth on both axes) that some tag
// corner of these poses reaches, with the tag fully inside the image.
std::array<bool, 4> CornerRegionsReached(const Camera& cam, const BoardLayout& board, const std::vector<Rigid3d>& poses,
                                         double* least_tag_px) {
  std::array<bool, 4> hit{};
  for (const Rigid3d& pose : poses) {
    if ((pose.Inverse() * cam.center_in_world()).y() <= 0) continue;  // its back
    for (int t = 0; t < board.num_tags(); ++t) {
      std::array<Eigen::Vector2d, 4> px;
      bool inside = true;
      for (int k = 0; k < 4; ++k) {
        const Eigen::Vector3d p = pose * board.TagCorners(t)[k];
        inside = inside && (cam.cam_from_world * p).z() > 0 && cam.Project(p, &px[k]) && px[k].x() >= 0 &&
                 px[k].y() >= 0 && px[k].x() <= cam.width - 1 && px[k].y() <= cam.height - 1;
      }
      if (!inside) continue;
      *least_tag_px = std::min(*least_tag_px, (px[0] - px[2]).norm() / std::sqrt(2.0));
      for (const Eigen::Vector2d& p : px) {
        const double u = p.x() / cam.width, v = p.y() / cam.height;
        if (u < 0.2 && v < 0.2) hit[0] = true;
        if (u > 0.8 && v < 0.2) hit[1] = true;
        if (u > 0.8 && v > 0.8) hit[2] = true;
        if (u < 0.2 && v > 0.8) hit[3] = true;
      }
    }
  }
  return hit;
}

// The coverage plan takes the board into all four corners of every camera's
// image, for rigs of 3 to 64 cameras, 320x240 to 4096x3000 sensors and 60 to
// 120 degree lenses, with the board the studio chooses for the rig; its tags
// stay large enough to decode and the board stays above the floor.
TEST(StudioBoardPlan, CoveragePosesReachEveryImageCorner) {
  struct Rig {
    int cameras, width, height;
    double fov;
  };
  const Eigen::AlignedBox3d volume(Eigen::Vector3d(-1.5, 0, -1), Eigen::Vector3d(2, 1.9, 1.5));
  for (const Rig& r : {Rig{3, 320, 240, 60}, Rig{4, 640, 480, 60}, Rig{8, 1280, 1024, 60}, Rig{16, 2048, 2048, 90},
                       Rig{64, 4096, 3000, 120}, Rig{6, 640, 512, 120}}) {
    CameraRig rig;
    ASSERT_TRUE(PlaceStudioCameras(volume, r.cameras, r.width, r.height, r.fov, 5, &rig).ok());
    std::vector<std::string> notes;
    const BoardLayout board = StudioBoardFor(rig, volume.center(), &notes);
    CalibrationFootageOptions o;
    o.poses_per_camera = 1;
    std::vector<Rigid3d> poses;
    ASSERT_TRUE(CalibrationBoardPoses(rig, board, o, &poses).ok());
    const int n = r.cameras, per = o.coverage_poses_per_camera;
    ASSERT_EQ(poses.size(), static_cast<size_t>(n * (o.poses_per_camera + per) + o.floor_frames));
    int reached = 0;
    double least_tag_px = 1e9;
    for (int c = 0; c < n; ++c) {
      const std::vector<Rigid3d> own(poses.begin() + n * o.poses_per_camera + c * per,
                                     poses.begin() + n * o.poses_per_camera + (c + 1) * per);
      for (const Rigid3d& pose : own) {
        const double m = board.margin;
        for (const Eigen::Vector3d& corner :
             {Eigen::Vector3d(-m, 0, -m), Eigen::Vector3d(board.width() + m, 0, -m),
              Eigen::Vector3d(-m, 0, board.height() + m), Eigen::Vector3d(board.width() + m, 0, board.height() + m)})
          EXPECT_GT((pose * corner).y(), 0.05) << rig.cameras[c].name;
      }
      const std::array<bool, 4> hit = CornerRegionsReached(rig.cameras[c], board, own, &least_tag_px);
      reached += std::count(hit.begin(), hit.end(), true);
      EXPECT_TRUE(hit[0] && hit[1] && hit[2] && hit[3])
          << r.cameras << " x " << r.width << "x" << r.height << " fov " << r.fov << ": " << rig.cameras[c].name
          << " corners " << hit[0] << hit[1] << hit[2] << hit[3];
    }
    std::printf(
        "[ figures  ] %d cameras %dx%d fov %.0f: tags %.3f m, %d of %d corner regions reached, least tag "
        "%.1f px across, %zu notes\n",
        r.cameras, r.width, r.height, r.fov, board.tag_size, reached, 4 * n, least_tag_px, notes.size());
    EXPECT_GE(least_tag_px, 12.0);
  }
}

// The board grows (as a whole) until every camera sees its tags at least
// kMinTagPixels across at the volume's centre, and says so where it cannot.
TEST(StudioBoardPlan, BoardIsSizedForTheRig) {
  CameraRig rig;
  Camera cam;
  cam.name = "cam01";
  cam.width = 640, cam.height = 480;
  cam.K << 500, 0, 319.5, 0, 500, 239.5, 0, 0, 1;
  cam.cam_from_world = CamFromWorldLookAt(Eigen::Vector3d(0, 1, 4), Eigen::Vector3d(0, 1, 0));
  rig.cameras = {cam};
  std::vector<std::string> notes;
  // 4 m away: 0.12 m tags span 15 px, so they grow to 24 * 4 / 500 = 0.192 m.
  BoardLayout b = StudioBoardFor(rig, Eigen::Vector3d(0, 1, 0), &notes);
  EXPECT_NEAR(b.tag_size, 0.192, 1e-9);
  EXPECT_NEAR(b.spacing / b.tag_size, DefaultBoard().spacing / DefaultBoard().tag_size, 1e-9);
  EXPECT_NEAR(b.margin / b.tag_size, DefaultBoard().margin / DefaultBoard().tag_size, 1e-9);
  EXPECT_TRUE(b.Validate().ok());
  EXPECT_TRUE(notes.empty());
  // 2 m away: the built-in board is read (30 px).
  rig.cameras[0].cam_from_world = CamFromWorldLookAt(Eigen::Vector3d(0, 1, 2), Eigen::Vector3d(0, 1, 0));
  EXPECT_EQ(SerializeBoardJson(StudioBoardFor(rig, Eigen::Vector3d(0, 1, 0), &notes)),
            SerializeBoardJson(DefaultBoard()));
  // 20 m away: capped at 3x, with a note naming the camera.
  rig.cameras[0].cam_from_world = CamFromWorldLookAt(Eigen::Vector3d(0, 1, 20), Eigen::Vector3d(0, 1, 0));
  b = StudioBoardFor(rig, Eigen::Vector3d(0, 1, 0), &notes);
  EXPECT_NEAR(b.tag_size, 3 * DefaultBoard().tag_size, 1e-9);
  ASSERT_EQ(notes.size(), 1u);
  EXPECT_EQ(notes[0].rfind("cam01: its tags would need 0.96 m", 0), 0u) << notes[0];
}

}  // namespace
}  // namespace mocap
