// Our AprilTag wrapper (capture/calibration.h TagDetector) on real photos
// against the detector's own regression answers (AprilRobotics/apriltag
// test/data; ../shared/data/real/apriltag/MANIFEST.md).
//
// The reference ran tag36h11, quad_decimate 1, refine_edges false, the default
// min_white_black_diff (5), apriltag's own JPEG decoder, and reports det->p:
// pixel centres at +0.5 (our corners are OpenCV's, 0.5 less). Our wrapper uses
// refine_edges on, OpenCV's JPEG decoder and optionally its own edge refinement,
// so the corners are compared within the MANIFEST's tolerance (about 1 px);
// ids and counts exactly.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "capture/calibration.h"
#include "data/io.h"
#include "tests/support/test_paths.h"

namespace mocap {
namespace {

struct Expected {
  int id = -1;
  std::array<Eigen::Vector2d, 4> corners;  // apriltag convention (OpenCV + 0.5)
};

// "id, (x0 y0), (x1 y1), (x2 y2), (x3 y3)" per line.
std::vector<Expected> ReadExpected(const std::string& path) {
  std::string text;
  EXPECT_TRUE(ReadFileText(path, &text).ok()) << path;
  std::vector<Expected> out;
  size_t at = 0;
  while (at < text.size()) {
    size_t end = text.find('\n', at);
    if (end == std::string::npos) end = text.size();
    const std::string line = text.substr(at, end - at);
    at = end + 1;
    if (line.find_first_not_of(" \r\t") == std::string::npos) continue;
    Expected e;
    double x[4], y[4];
    const int got = std::sscanf(line.c_str(), "%d, (%lf %lf), (%lf %lf), (%lf %lf), (%lf %lf)", &e.id, &x[0], &y[0],
                                &x[1], &y[1], &x[2], &y[2], &x[3], &y[3]);
    EXPECT_EQ(got, 9) << line;
    if (got != 9) continue;
    for (int k = 0; k < 4; ++k) e.corners[k] = Eigen::Vector2d(x[k], y[k]);
    out.push_back(e);
  }
  return out;
}

struct Match {
  int matched = 0;  // expected detections found (same id, every corner within tolerance)
  int unmatched_ours = 0;
  double worst_px = 0;  // over matched corners
  double rms_px = 0;
};

// Pairs every expected tag with our detection of the nearest centre.
Match Compare(const std::vector<Expected>& expected, const std::vector<TagDetection>& ours, double tolerance_px,
              bool count_only) {
  Match m;
  std::vector<bool> used(ours.size(), false);
  double sum2 = 0;
  int corners = 0;
  for (const Expected& e : expected) {
    const Eigen::Vector2d centre = (e.corners[0] + e.corners[1] + e.corners[2] + e.corners[3]) / 4;
    int best = -1;
    double best_d = INFINITY;
    for (size_t i = 0; i < ours.size(); ++i) {
      if (used[i]) continue;
      Eigen::Vector2d c = Eigen::Vector2d::Zero();
      for (const Eigen::Vector2d& p : ours[i].corners) c += p / 4;
      const double d = (c + Eigen::Vector2d(0.5, 0.5) - centre).norm();
      if (d < best_d) best_d = d, best = static_cast<int>(i);
    }
    if (best < 0 || best_d > 3) {
      if (!count_only) ADD_FAILURE() << "expected tag at (" << centre.transpose() << ") not found";
      continue;
    }
    used[best] = true;
    EXPECT_EQ(ours[best].id, e.id);
    double worst = 0;
    for (int k = 0; k < 4; ++k) {
      // Same corner order as the detector's det->p (board.h's convention).
      const double d = (ours[best].corners[k] + Eigen::Vector2d(0.5, 0.5) - e.corners[k]).norm();
      worst = std::max(worst, d);
      sum2 += d * d;
      ++corners;
    }
    if (!count_only) {
      EXPECT_LE(worst, tolerance_px) << "tag at (" << centre.transpose() << ")";
    }
    m.worst_px = std::max(m.worst_px, worst);
    if (worst <= tolerance_px && ours[best].id == e.id) ++m.matched;
  }
  for (bool u : used) m.unmatched_ours += !u;
  m.rms_px = corners ? std::sqrt(sum2 / corners) : NAN;
  return m;
}

TEST(AprilTagPhotos, RefusesBadOptionsAndNothingDetectedOnBlank) {
  TagDetector detector;
  TagDetectorOptions o;
  o.decimate = 0.5;
  EXPECT_FALSE(detector.Create("tag36h11", o).ok());
  EXPECT_FALSE(detector.Create("tag99x1", TagDetectorOptions()).ok());
  std::vector<TagDetection> found(3);
  detector.Detect(nullptr, 0, 0, &found);  // never created: nothing, no crash
  EXPECT_TRUE(found.empty());
  ASSERT_TRUE(detector.Create("tag36h11", TagDetectorOptions()).ok());
  const std::vector<unsigned char> blank(200 * 100, 128);
  detector.Detect(blank.data(), 200, 100, &found);
  EXPECT_TRUE(found.empty());
}

struct Photo {
  const char* name;
  int tags;  // MANIFEST.md
};

// Every expected tag found (id exact, every corner within tolerance_px) unless
// `allowed_misses` > 0, and nothing found that is not expected.
void CheckPhoto(const Photo& photo, const TagDetectorOptions& options, double tolerance_px, const char* what,
                int allowed_misses = 0) {
  const std::string image_path = testing::RealFile(std::string("apriltag/") + photo.name + ".jpg");
  const std::string expected_path = testing::RealFile(std::string("apriltag/") + photo.name + ".expected.txt");
  if (image_path.empty() || expected_path.empty())
    FAIL() << "in-repo AprilTag photos missing under tests/data/real/apriltag";
  const std::vector<Expected> expected = ReadExpected(expected_path);
  ASSERT_EQ(static_cast<int>(expected.size()), photo.tags);
  const cv::Mat grey = cv::imread(image_path, cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(grey.empty());
  ASSERT_TRUE(grey.isContinuous());
  ASSERT_EQ(grey.cols, 799);
  ASSERT_EQ(grey.rows, 533);
  TagDetector detector;
  ASSERT_TRUE(detector.Create("tag36h11", options).ok());
  std::vector<TagDetection> ours;
  detector.Detect(grey.data, grey.cols, grey.rows, &ours);
  const Match m = Compare(expected, ours, tolerance_px, allowed_misses > 0);
  std::printf("%s %s: %d/%d tags matched, %d extra; corners RMS %.3f px, worst %.3f px\n", photo.name, what, m.matched,
              photo.tags, m.unmatched_ours, m.rms_px, m.worst_px);
  EXPECT_GE(m.matched, photo.tags - allowed_misses);
  EXPECT_EQ(m.unmatched_ours, 0);
}

// The reference's settings: apriltag defaults but refine_edges off; no corner
// refinement of ours.
TagDetectorOptions ReferenceLike() {
  TagDetectorOptions o;
  o.min_contrast = 5;
  o.refine_edges = false;
  o.refine_corners = false;
  return o;
}

// Measured: corners RMS 0.02 px, worst 0.14 px; held to 0.5 px (stricter than
// the MANIFEST's ~1 px for a different JPEG decoder).
TEST(AprilTagPhotos, FindsTheTagsOfPhoto33369213973) {
  CheckPhoto({"33369213973_9d9bb4cc96_c", 12}, ReferenceLike(), 0.5, "reference-like");
}
TEST(AprilTagPhotos, FindsTheTagsOfPhoto34085369442) {
  CheckPhoto({"34085369442_304b6bafd9_c", 25}, ReferenceLike(), 0.5, "reference-like");
}
// What calibration uses (min_contrast 20, our corner refinement).
TEST(AprilTagPhotos, CalibrationSettingsFindTheTagsOfPhoto33369213973) {
  CheckPhoto({"33369213973_9d9bb4cc96_c", 12}, TagDetectorOptions(), 1.0, "calibration defaults");
}
// Known gap: min_contrast 20 loses the faint tag at (702, 114.5) and our edge
// refinement moves one corner of the tag at (226, 403) 1.07 px from apriltag's
// unrefined one (which of the two is nearer the truth is unknown), so here
// only the count (23 of 25 with ids and corners within 1 px) and the absence
// of false tags are held.
TEST(AprilTagPhotos, CalibrationSettingsFindMostTagsOfPhoto34085369442) {
  CheckPhoto({"34085369442_304b6bafd9_c", 25}, TagDetectorOptions(), 1.0, "calibration defaults", 2);
}

}  // namespace
}  // namespace mocap
