#include "capture/calibration.h"

extern "C" {
#include <apriltag/apriltag.h>
#include <apriltag/tag16h5.h>
#include <apriltag/tag25h9.h>
#include <apriltag/tag36h11.h>
}

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <mutex>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <sstream>
#include <thread>

#include "capture/frame_source.h"
#include "data/rotation.h"

namespace mocap {

bool TagDetectorOptions::IsValid(std::string* error) const {
  if (!(decimate >= 1 && decimate <= 8)) return *error = "decimate must be in [1, 8]", false;
  if (threads < 1 || threads > 64) return *error = "threads must be in [1, 64]", false;
  if (min_contrast < 0 || min_contrast > 255) return *error = "min_contrast must be in [0, 255]", false;
  return true;
}

bool CameraCalibrationOptions::IsValid(std::string* error) const {
  if (!detector.IsValid(error)) return false;
  if (min_tags_per_view < 1) return *error = "min_tags_per_view must be >= 1", false;
  if (!(static_px > 0)) return *error = "static_px must be > 0", false;
  if (!(huber_px > 0)) return *error = "huber_px must be > 0", false;
  if (!(min_view_sigma_px > 0)) return *error = "min_view_sigma_px must be > 0", false;
  if (max_iterations < 1) return *error = "max_iterations must be >= 1", false;
  if (!(max_size_ratio_error > 0)) return *error = "max_size_ratio_error must be > 0", false;
  if (!(max_rms_px > 0)) return *error = "max_rms_px must be > 0", false;
  if (threads < 1 || threads > 64) return *error = "threads must be in [1, 64]", false;
  if (!(full_model_reach > 0 && full_model_reach <= 1.5)) return *error = "full_model_reach must be in (0, 1.5]", false;
  if (coverage_cells < 2 || coverage_cells > 100) return *error = "coverage_cells must be in [2, 100]", false;
  if (!(edge_px >= 0 && edge_px <= 100)) return *error = "edge_px must be in [0, 100]", false;
  if (!(min_coverage >= 0 && min_coverage <= 1)) return *error = "min_coverage must be in [0, 1]", false;
  return true;
}

// --- Tag detection -----------------------------------------------------------

namespace {

// Bilinear grey at (x, y), OpenCV pixel centres; the caller keeps 1 px inside.
double Bilinear(const unsigned char* grey, int width, double x, double y) {
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  const double fx = x - x0, fy = y - y0;
  const unsigned char* p = grey + static_cast<size_t>(y0) * width + x0;
  return (1 - fy) * ((1 - fx) * p[0] + fx * p[1]) + fy * ((1 - fx) * p[width] + fx * p[width + 1]);
}

}  // namespace

// Edge-integral corner refinement. Across each edge of the black square the
// image goes from black (inside) to white (the quiet ring). Along the normal,
// the integral of the normalised darkness over [-R, R] is the distance from -R
// to the edge; for a pixel-integrated (box-filtered) step and the trapezoid
// rule over the samples' linear interpolant this is exact for an axis-aligned
// edge and unbiased on average for oblique ones. A total-least-squares line
// through each edge's points, intersected with its neighbours, gives the
// corners. R stays inside one bit cell (the black border); tags with cells
// under 1.5 px keep the detector's corners, and so does a corner that would
// move more than 1 px.
constexpr double kCurvedEdgePx = 48;

void RefineTagCorners(const unsigned char* grey, int width, int height, int cells, TagDetection* tag) {
  const auto& c = tag->corners;
  const Eigen::Vector2d centre = (c[0] + c[1] + c[2] + c[3]) / 4;
  double min_edge = 1e9;
  for (int k = 0; k < 4; ++k) min_edge = std::min(min_edge, (c[(k + 1) % 4] - c[k]).norm());
  const double cell = min_edge / cells;
  // Measured on the 640x512 test take (DetectedCornersMatchTheTruth): corner
  // RMS 0.135 px raw; 0.13 with cells >= 3 px and R = cell - 1.2; 0.087 with
  // cells >= 1.5 px and R = cell - 1.1 (a narrow window still beats none).
  if (cell < 1.5) return;
  const double R = std::min(2.0, cell - 1.1), h = 0.1;
  // Per edge, its line a x + b y + c = 0 ((a, b) unit) near each end: lens
  // distortion bends a long edge (a 100 px edge near the corner of a 60-degree
  // lens with k1 = -0.1 sags 0.5 px), so edges of kCurvedEdgePx or more are fitted
  // with a parabola across the edge and their tangents at both ends are used.
  std::array<Eigen::Vector3d, 4> at_start, at_end;
  for (int k = 0; k < 4; ++k) {
    const Eigen::Vector2d a = c[k], b = c[(k + 1) % 4];
    const double len = (b - a).norm();
    const Eigen::Vector2d dir = (b - a) / len;
    Eigen::Vector2d n(-dir.y(), dir.x());
    if (n.dot((a + b) / 2 - centre) < 0) n = -n;  // outward: towards the white ring
    // Black and white levels: medians at -R and +R along the edge.
    std::vector<double> dark, light;
    std::vector<Eigen::Vector2d> bases;
    for (double t = 0.15 * len; t <= 0.85 * len; t += 0.5) {
      const Eigen::Vector2d base = a + t * dir, in = base - R * n, out = base + R * n;
      if (std::min({in.x(), out.x(), in.y(), out.y()}) < 1 || std::max(in.x(), out.x()) > width - 2 ||
          std::max(in.y(), out.y()) > height - 2)
        continue;
      bases.push_back(base);
      dark.push_back(Bilinear(grey, width, in.x(), in.y()));
      light.push_back(Bilinear(grey, width, out.x(), out.y()));
    }
    if (bases.size() < 4) return;
    std::nth_element(dark.begin(), dark.begin() + dark.size() / 2, dark.end());
    std::nth_element(light.begin(), light.begin() + light.size() / 2, light.end());
    const double black = dark[dark.size() / 2], white = light[light.size() / 2];
    if (white - black < 10) return;
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    std::vector<Eigen::Vector2d> points;
    const int steps = static_cast<int>(std::round(2 * R / h));
    for (const Eigen::Vector2d& base : bases) {
      double darkness = 0;  // trapezoid rule over [-R, R]
      for (int i = 0; i <= steps; ++i) {
        const Eigen::Vector2d q = base + (-R + i * h) * n;
        const double v = std::clamp((white - Bilinear(grey, width, q.x(), q.y())) / (white - black), 0.0, 1.0);
        darkness += (i == 0 || i == steps ? 0.5 : 1.0) * v * h;
      }
      points.push_back(base + (-R + darkness) * n);
      mean += points.back();
    }
    mean /= static_cast<double>(points.size());
    Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
    for (const Eigen::Vector2d& p : points) scatter += (p - mean) * (p - mean).transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(scatter);
    const Eigen::Vector2d normal = eig.eigenvectors().col(0);  // smallest eigenvalue
    at_start[k] = at_end[k] = Eigen::Vector3d(normal.x(), normal.y(), -normal.dot(mean));
    if (len < kCurvedEdgePx) continue;
    // s(t) = p0 + p1 t + p2 t^2 across the line, t along it from the mean.
    const Eigen::Vector2d along(-normal.y(), normal.x());
    Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
    Eigen::Vector3d atb = Eigen::Vector3d::Zero();
    for (const Eigen::Vector2d& p : points) {
      const double t = along.dot(p - mean), across = normal.dot(p - mean);
      const Eigen::Vector3d row(1, t, t * t);
      ata += row * row.transpose(), atb += row * across;
    }
    const Eigen::Vector3d q = ata.ldlt().solve(atb);
    for (const bool start : {true, false}) {
      // The tangent at the end of the edge nearest its corner.
      const double t = along.dot((start ? a : b) - mean);
      const Eigen::Vector2d point = mean + t * along + (q[0] + q[1] * t + q[2] * t * t) * normal;
      const Eigen::Vector2d tangent = (along + (q[1] + 2 * q[2] * t) * normal).normalized();
      const Eigen::Vector2d tn(-tangent.y(), tangent.x());
      (start ? at_start : at_end)[k] = Eigen::Vector3d(tn.x(), tn.y(), -tn.dot(point));
    }
  }
  std::array<Eigen::Vector2d, 4> refined;
  for (int k = 0; k < 4; ++k) {
    // Corner k is where edge k-1 (into it, at its end) meets edge k (out of it, at its start).
    const Eigen::Vector3d p = at_end[(k + 3) % 4].cross(at_start[k]);
    if (std::abs(p.z()) < 1e-12) return;
    refined[k] = p.head<2>() / p.z();
    if ((refined[k] - c[k]).norm() > 1.0) return;
  }
  tag->corners = refined;
}

struct TagDetector::Impl {
  apriltag_family_t* family = nullptr;
  void (*destroy)(apriltag_family_t*) = nullptr;
  apriltag_detector_t* detector = nullptr;
  TagDetectorOptions options;
  int cells = 8;  // bit cells across the black square
  ~Impl() {
    if (detector) apriltag_detector_destroy(detector);
    if (family) destroy(family);
  }
};

TagDetector::TagDetector() = default;
TagDetector::~TagDetector() = default;

Status TagDetector::Create(const std::string& family, const TagDetectorOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return Status::Error("tag detector: " + why);
  auto impl = std::make_unique<Impl>();
  apriltag_family_t* (*create)() = nullptr;
  // To add a family: here, data/board.cpp's kFamilies and playback/studio_board.cpp.
  if (family == "tag36h11") create = tag36h11_create, impl->destroy = tag36h11_destroy;
  if (family == "tag25h9") create = tag25h9_create, impl->destroy = tag25h9_destroy;
  if (family == "tag16h5") create = tag16h5_create, impl->destroy = tag16h5_destroy;
  if (!create) return Status::Error("tag detector: unsupported family '" + family + "'");
  impl->family = create();
  impl->detector = apriltag_detector_create();
  if (!impl->family || !impl->detector) return Status::Error("tag detector: apriltag could not be created");
  apriltag_detector_add_family(impl->detector, impl->family);
  impl->detector->quad_decimate = static_cast<float>(options.decimate);
  impl->detector->quad_sigma = 0;
  impl->detector->refine_edges = options.refine_edges ? 1 : 0;
  impl->detector->nthreads = options.threads;
  impl->detector->qtp.min_white_black_diff = options.min_contrast;
  impl->options = options;
  if (const TagFamilyInfo* info = FindTagFamily(family)) impl->cells = info->width_at_border;
  impl_ = std::move(impl);
  return Status::Ok();
}

void TagDetector::Detect(const unsigned char* grey, int width, int height, std::vector<TagDetection>* detections) {
  detections->clear();
  if (!impl_) return;
  image_u8_t im{width, height, width, const_cast<uint8_t*>(grey)};
  zarray_t* found = apriltag_detector_detect(impl_->detector, &im);
  for (int i = 0; i < zarray_size(found); ++i) {
    apriltag_detection_t* det = nullptr;
    zarray_get(found, i, &det);
    TagDetection d;
    d.id = det->id;
    d.hamming = det->hamming;
    // apriltag puts pixel centres at +0.5; OpenCV (and our cameras) at 0.
    for (int k = 0; k < 4; ++k) d.corners[k] = Eigen::Vector2d(det->p[k][0] - 0.5, det->p[k][1] - 0.5);
    detections->push_back(d);
  }
  apriltag_detections_destroy(found);
  if (impl_->options.refine_corners)
    for (TagDetection& d : *detections) RefineTagCorners(grey, width, height, impl_->cells, &d);
}

// --- Calibration ---------------------------------------------------------------

namespace {

// One camera's usable board view in one frame.
struct View {
  int frame = 0;
  std::vector<int> tags;                      // board indices, 4 corners each
  std::vector<Eigen::Vector2d> pixels;        // 4 per tag
  std::vector<Eigen::Vector3d> board_points;  // 4 per tag, board frame
  Rigid3d cam_from_board;
};

// Board frame -> the z = 0 plane calibrateCamera needs: (x, y, z) -> (x, z, -y), a proper rotation.
const Eigen::Matrix3d& PlanarFromBoard() {
  static const Eigen::Matrix3d m = (Eigen::Matrix3d() << 1, 0, 0, 0, 0, 1, 0, -1, 0).finished();
  return m;
}

Rigid3d RigidFromRvecTvec(const cv::Vec3d& r, const cv::Vec3d& t) {
  return Rigid3d(ExpMap(Eigen::Vector3d(r[0], r[1], r[2])), Eigen::Vector3d(t[0], t[1], t[2]));
}

// Pinhole + Brown–Conrady exactly as Camera::Project (OpenCV's model).
struct CornerResidual {
  CornerResidual(const Eigen::Vector3d& p, const Eigen::Vector2d& px) : point(p), pixel(px) {}
  template <typename T>
  bool operator()(const T* intr, const T* cam_from_world, const T* world_from_board, T* r) const {
    const T pb[3] = {T(point.x()), T(point.y()), T(point.z())};
    T pw[3], pc[3];
    ceres::AngleAxisRotatePoint(world_from_board, pb, pw);
    for (int i = 0; i < 3; ++i) pw[i] += world_from_board[3 + i];
    ceres::AngleAxisRotatePoint(cam_from_world, pw, pc);
    for (int i = 0; i < 3; ++i) pc[i] += cam_from_world[3 + i];
    const T x = pc[0] / pc[2], y = pc[1] / pc[2];
    const T r2 = x * x + y * y;
    const T radial = T(1) + r2 * (intr[4] + r2 * (intr[5] + r2 * intr[8]));
    const T xd = x * radial + T(2) * intr[6] * x * y + intr[7] * (r2 + T(2) * x * x);
    const T yd = y * radial + intr[6] * (r2 + T(2) * y * y) + T(2) * intr[7] * x * y;
    r[0] = intr[0] * xd + intr[2] - T(pixel.x());
    r[1] = intr[1] * yd + intr[3] - T(pixel.y());
    return true;
  }
  static ceres::CostFunction* Create(const Eigen::Vector3d& p, const Eigen::Vector2d& px) {
    return new ceres::AutoDiffCostFunction<CornerResidual, 2, 9, 6, 6>(new CornerResidual(p, px));
  }
  Eigen::Vector3d point;
  Eigen::Vector2d pixel;
};

void ToParams(const Rigid3d& t, double* p) {
  const Eigen::Vector3d aa = LogMap(t.rotation);
  for (int i = 0; i < 3; ++i) p[i] = aa[i], p[3 + i] = t.translation[i];
}
Rigid3d FromParams(const double* p) {
  return Rigid3d(ExpMap(Eigen::Vector3d(p[0], p[1], p[2])), Eigen::Vector3d(p[3], p[4], p[5]));
}

// Best tag-size scale s (tag corners = centre + s * (corner - centre)) for one
// view: the homography fit of the board plane to the undistorted corners is
// best where s matches the printed ratio of tag edge to pitch.
double BestSizeScale(const View& v, const std::vector<cv::Point2f>& normalized) {
  std::vector<cv::Point2f> plane(v.board_points.size());
  auto rms = [&](double s) {
    for (size_t t = 0; t < v.tags.size(); ++t) {
      Eigen::Vector3d centre = Eigen::Vector3d::Zero();
      for (int k = 0; k < 4; ++k) centre += v.board_points[4 * t + k] / 4;
      for (int k = 0; k < 4; ++k) {
        const Eigen::Vector3d p = centre + s * (v.board_points[4 * t + k] - centre);
        plane[4 * t + k] = cv::Point2f(static_cast<float>(p.x()), static_cast<float>(p.z()));
      }
    }
    const cv::Mat h = cv::findHomography(plane, normalized, 0);
    if (h.empty()) return 1e9;
    std::vector<cv::Point2f> mapped;
    cv::perspectiveTransform(plane, mapped, h);
    double sum = 0;
    for (size_t i = 0; i < mapped.size(); ++i) sum += std::pow(cv::norm(mapped[i] - normalized[i]), 2);
    return sum;
  };
  double a = 0.5, b = 2.0;  // golden-section search
  const double g = (std::sqrt(5.0) - 1) / 2;
  double c = b - g * (b - a), d = a + g * (b - a), fc = rms(c), fd = rms(d);
  for (int it = 0; it < 30; ++it) {
    if (fc < fd) {
      b = d, d = c, fd = fc, c = b - g * (b - a), fc = rms(c);
    } else {
      a = c, c = d, fc = fd, d = a + g * (b - a), fd = rms(d);
    }
  }
  return (a + b) / 2;
}

// Coverage of one camera's image by the corners of its used views (see
// CameraCalibrationReport), with the principal point (cx, cy) splitting the
// quadrants of the radial reach.
void MeasureCoverage(const std::vector<View>& views, int width, int height, double cx, double cy, int cells,
                     CameraCalibrationReport* report) {
  std::vector<char> hit(static_cast<size_t>(cells) * cells, 0);
  std::array<double, 4> reach{};  // per quadrant: farthest radius over the image corner's
  const std::array<Eigen::Vector2d, 4> image_corner = {Eigen::Vector2d(-0.5, -0.5), Eigen::Vector2d(width - 0.5, -0.5),
                                                       Eigen::Vector2d(width - 0.5, height - 0.5),
                                                       Eigen::Vector2d(-0.5, height - 0.5)};
  const Eigen::Vector2d pp(cx, cy);
  report->corner_regions = {false, false, false, false};
  for (const View& v : views)
    for (const Eigen::Vector2d& px : v.pixels) {
      const double fx = (px.x() + 0.5) / width, fy = (px.y() + 0.5) / height;  // 0..1 over the image
      const int i = std::clamp(static_cast<int>(fx * cells), 0, cells - 1);
      const int j = std::clamp(static_cast<int>(fy * cells), 0, cells - 1);
      hit[static_cast<size_t>(j) * cells + i] = 1;
      const bool left = fx<0.2, right = fx> 0.8, top = fy<0.2, bottom = fy> 0.8;
      if (top && left) report->corner_regions[0] = true;
      if (top && right) report->corner_regions[1] = true;
      if (bottom && right) report->corner_regions[2] = true;
      if (bottom && left) report->corner_regions[3] = true;
      const int q = px.y() < cy ? (px.x() < cx ? 0 : 1) : (px.x() < cx ? 3 : 2);
      const double r = (px - pp).norm() / std::max(1e-9, (image_corner[q] - pp).norm());
      reach[q] = std::max(reach[q], r);
    }
  report->coverage = std::count(hit.begin(), hit.end(), 1) / static_cast<double>(hit.size());
  report->radial_reach = *std::min_element(reach.begin(), reach.end());
}

// The distortion terms held at 0 for one camera (indices into the 9
// intrinsics fx fy cx cy k1 k2 p1 p2 k3), by options.distortion and its reach.
std::vector<int> HeldDistortionTerms(const CameraCalibrationOptions& options, double reach, std::string* fitted) {
  DistortionTerms terms = options.distortion;
  if (terms == DistortionTerms::kAuto)
    terms = reach >= options.full_model_reach ? DistortionTerms::kFull : DistortionTerms::kNoK3;
  switch (terms) {
    case DistortionTerms::kFull:
      *fitted = "k1 k2 p1 p2 k3";
      return {};
    case DistortionTerms::kNoK3:
      *fitted = "k1 k2 p1 p2";
      return {8};
    default:
      *fitted = "k1 p1 p2";
      return {5, 8};
  }
}

std::string IdRange(const BoardLayout& board) {
  std::set<int> ids;
  for (int i = 0; i < board.num_tags(); ++i) ids.insert(board.IdAt(i));
  return board.family + " ids " + std::to_string(*ids.begin()) + "-" + std::to_string(*ids.rbegin());
}

}  // namespace

Status CalibrateFromDetections(const BoardLayout& board, const std::vector<CameraDetections>& detections,
                               const CameraCalibrationOptions& options, CameraRig* rig,
                               CameraCalibrationSummary* summary) {
  const auto t0 = std::chrono::steady_clock::now();
  std::string why;
  if (!options.IsValid(&why)) return Status::Error("calibration options: " + why);
  MOCAP_RETURN_IF_ERROR(board.Validate());
  if (detections.empty()) return Status::Error("calibration: no cameras");
  const int num_cams = static_cast<int>(detections.size());
  const int num_frames = static_cast<int>(detections[0].frames.size());
  for (const CameraDetections& cd : detections) {
    if (static_cast<int>(cd.frames.size()) != num_frames)
      return FileError(cd.source, "",
                       std::to_string(cd.frames.size()) + " frames but " + detections[0].source + " has " +
                           std::to_string(num_frames) + " (calibration footage must be frame-synchronised)");
    if (cd.width <= 0 || cd.height <= 0) return FileError(cd.source, "", "no image size");
  }
  CameraCalibrationSummary out;
  out.frames = num_frames;

  // 1. Views: known tags only; an unknown id decoded without bit errors is a
  // real tag that is not on this board.
  const TagFamilyInfo* family = FindTagFamily(board.family);
  const double cells = family ? family->width_at_border : 8;
  std::vector<std::vector<View>> views(num_cams);
  std::vector<std::map<int, int>> view_of_frame(num_cams);  // frame -> index into views[c]
  for (int c = 0; c < num_cams; ++c) {
    for (int f = 0; f < num_frames; ++f) {
      View v;
      v.frame = f;
      std::map<int, int> count;
      for (const TagDetection& d : detections[c].frames[f]) ++count[d.id];
      for (const TagDetection& d : detections[c].frames[f]) {
        const int index = board.IndexOf(d.id);
        if (index < 0) {
          if (d.hamming == 0)
            return FileError(detections[c].source, "frame " + std::to_string(f),
                             "tag " + board.family + " id " + std::to_string(d.id) + " is not on the board of " +
                                 options.board_name + " (" + IdRange(board) + "): the footage shows another board");
          ++out.unknown_ids_ignored;
          continue;
        }
        if (count[d.id] > 1) continue;  // the same id twice in one image: neither is trusted
        // A tag cut by the image edge can still decode, with a corner the
        // detector placed on the edge (21 px off, seen on the studio's
        // coverage poses): each corner needs its white ring (one bit cell,
        // an eighth of the tag for 36h11) and edge_px more inside the image.
        double side = 0;
        for (int k = 0; k < 4; ++k) side += (d.corners[k] - d.corners[(k + 1) % 4]).norm() / 4;
        const double keep = options.edge_px + side / cells;
        const bool at_edge = std::any_of(d.corners.begin(), d.corners.end(), [&](const Eigen::Vector2d& p) {
          return p.x() < keep - 0.5 || p.y() < keep - 0.5 || p.x() > detections[c].width - 0.5 - keep ||
                 p.y() > detections[c].height - 0.5 - keep;
        });
        if (at_edge) {
          ++out.tags_at_edge;
          continue;
        }
        const auto corners = board.TagCorners(index);
        v.tags.push_back(index);
        for (int k = 0; k < 4; ++k) v.pixels.push_back(d.corners[k]), v.board_points.push_back(corners[k]);
      }
      if (static_cast<int>(v.tags.size()) >= options.min_tags_per_view) {
        view_of_frame[c][f] = static_cast<int>(views[c].size());
        views[c].push_back(std::move(v));
      }
    }
    if (views[c].empty())
      return FileError(detections[c].source, "",
                       "the board (" + IdRange(board) + ", at least " + std::to_string(options.min_tags_per_view) +
                           " tags) is never seen in its " + std::to_string(num_frames) + " frames");
  }

  // 2-3. Intrinsics and cam_from_board per view.
  std::vector<std::array<double, 9>> intr(num_cams);
  std::vector<double> size_scales;
  out.cameras.resize(num_cams);
  for (int c = 0; c < num_cams; ++c) {
    std::vector<std::vector<cv::Point3f>> object(views[c].size());
    std::vector<std::vector<cv::Point2f>> image(views[c].size());
    for (size_t i = 0; i < views[c].size(); ++i) {
      for (size_t k = 0; k < views[c][i].pixels.size(); ++k) {
        const Eigen::Vector3d p = PlanarFromBoard() * views[c][i].board_points[k];
        object[i].emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()), 0.f);
        image[i].emplace_back(static_cast<float>(views[c][i].pixels[k].x()),
                              static_cast<float>(views[c][i].pixels[k].y()));
      }
    }
    cv::Mat K, dist;
    std::vector<cv::Mat> rvecs, tvecs;
    try {
      out.cameras[c].initial_rms_px = cv::calibrateCamera(
          object, image, cv::Size(detections[c].width, detections[c].height), K, dist, rvecs, tvecs, cv::CALIB_FIX_K3);
    } catch (const cv::Exception& e) {
      return FileError(detections[c].source, "",
                       "cannot start its calibration from " + std::to_string(views[c].size()) +
                           " board views (too few, or all alike): " + e.err);
    }
    intr[c] = {K.at<double>(0, 0), K.at<double>(1, 1), K.at<double>(0, 2),
               K.at<double>(1, 2), dist.at<double>(0), dist.at<double>(1),
               dist.at<double>(2), dist.at<double>(3), 0.0};
    const Rigid3d planar_from_board(Eigen::Quaterniond(PlanarFromBoard()), Eigen::Vector3d::Zero());
    for (size_t i = 0; i < views[c].size(); ++i) {
      views[c][i].cam_from_board = RigidFromRvecTvec(rvecs[i], tvecs[i]) * planar_from_board;
      if (views[c][i].tags.size() >= 4) {
        std::vector<cv::Point2f> normalized;
        cv::undistortPoints(image[i], normalized, K, dist);
        size_scales.push_back(BestSizeScale(views[c][i], normalized));
      }
    }
  }
  // A tag size that disagrees with the spacing (board.json edited or the wrong
  // board printed). A uniform scale error is not observable and not caught.
  if (!size_scales.empty()) {
    std::nth_element(size_scales.begin(), size_scales.begin() + size_scales.size() / 2, size_scales.end());
    out.tag_size_ratio = size_scales[size_scales.size() / 2];
    if (std::abs(out.tag_size_ratio - 1) > options.max_size_ratio_error) {
      // The tag size that gives the measured edge / pitch ratio with spacing_m kept.
      const double r = out.tag_size_ratio * board.tag_size / board.pitch();
      const double implied = r < 1 ? r * board.spacing / (1 - r) : 0;
      char text[256];
      std::snprintf(text, sizeof(text),
                    "tag_size_m %.4g does not match the footage: relative to the tag pitch the tags measure %.3f "
                    "times that (tag_size_m %.3g if spacing_m %.4g is right)",
                    board.tag_size, out.tag_size_ratio, implied, board.spacing);
      return Status::Error(options.board_name + ": " + std::string(text));
    }
  }

  // Coverage, and the distortion terms each camera's coverage supports.
  std::vector<std::vector<int>> held(num_cams);
  for (int c = 0; c < num_cams; ++c) {
    CameraCalibrationReport& r = out.cameras[c];
    r.name = detections[c].name;
    MeasureCoverage(views[c], detections[c].width, detections[c].height, intr[c][2], intr[c][3], options.coverage_cells,
                    &r);
    held[c] = HeldDistortionTerms(options, r.radial_reach, &r.distortion_terms);
    for (int k : held[c]) intr[c][k] = 0;
    const bool corners = std::all_of(r.corner_regions.begin(), r.corner_regions.end(), [](bool b) { return b; });
    r.under_covered = r.coverage < options.min_coverage || !corners;
    if (r.under_covered) {
      char text[256];
      std::snprintf(text, sizeof(text),
                    "%s is under-covered: the board reached %.0f%% of its image (%d corner regions of 4, radial "
                    "reach %.2f); distortion fitted with %s only; sweep the board into every corner of its image",
                    r.name.c_str(), 100 * r.coverage,
                    static_cast<int>(std::count(r.corner_regions.begin(), r.corner_regions.end(), true)),
                    r.radial_reach, r.distortion_terms.c_str());
      out.warnings.push_back(text);
    }
  }

  // 4. The floor: the trailing run of static frames.
  int last = -1;
  for (int f = num_frames - 1; f >= 0 && last < 0; --f)
    for (int c = 0; c < num_cams; ++c)
      if (view_of_frame[c].count(f)) last = f;
  int first_floor = last;
  while (first_floor > 0) {
    const int f = first_floor - 1;
    int compared = 0;
    bool moved = false;
    for (int c = 0; c < num_cams && !moved; ++c) {
      auto a = view_of_frame[c].find(f), b = view_of_frame[c].find(f + 1);
      if (a == view_of_frame[c].end() || b == view_of_frame[c].end()) continue;
      const View &va = views[c][a->second], &vb = views[c][b->second];
      double sum = 0;
      int n = 0;
      for (size_t i = 0; i < va.tags.size(); ++i)
        for (size_t j = 0; j < vb.tags.size(); ++j)
          if (va.tags[i] == vb.tags[j])
            for (int k = 0; k < 4; ++k) sum += (va.pixels[4 * i + k] - vb.pixels[4 * j + k]).norm(), ++n;
      if (n == 0 || sum / n > options.static_px) moved = true;
      ++compared;
    }
    if (moved || compared == 0) break;
    first_floor = f;
  }
  for (int f = first_floor; f <= last; ++f) out.floor_frames.push_back(f);
  auto is_floor = [&](int f) { return f >= first_floor && f <= last; };

  // 5. Chain cameras from the floor pose.
  std::vector<bool> placed(num_cams, false);
  std::vector<Rigid3d> cam_from_world(num_cams);
  for (int c = 0; c < num_cams; ++c) {
    size_t best = 0;
    for (const View& v : views[c])
      if (is_floor(v.frame) && v.tags.size() > best)
        best = v.tags.size(), cam_from_world[c] = v.cam_from_board, placed[c] = true;
  }
  for (bool progress = true; progress;) {
    progress = false;
    for (int b = 0; b < num_cams; ++b) {
      if (placed[b]) continue;
      size_t best = 0;
      for (const View& vb : views[b])
        for (int a = 0; a < num_cams; ++a) {
          if (!placed[a] || !view_of_frame[a].count(vb.frame)) continue;
          const View& va = views[a][view_of_frame[a][vb.frame]];
          const size_t score = std::min(va.tags.size(), vb.tags.size());
          if (score <= best) continue;
          best = score;
          const Rigid3d world_from_board = cam_from_world[a].Inverse() * va.cam_from_board;
          cam_from_world[b] = vb.cam_from_board * world_from_board.Inverse();
        }
      if (best > 0) placed[b] = progress = true;
    }
  }
  for (int c = 0; c < num_cams; ++c)
    if (!placed[c])
      return FileError(detections[c].source, "",
                       "never sees the board in a frame shared with the cameras placed from the floor pose");

  // Board pose per carried frame, from its best placed camera.
  std::map<int, std::array<double, 6>> pose_params;  // frame -> world_from_board
  std::array<double, 6> floor_pose{};                // identity, held constant
  for (int f = 0; f < num_frames; ++f) {
    if (is_floor(f)) continue;
    size_t best = 0;
    for (int c = 0; c < num_cams; ++c) {
      auto it = view_of_frame[c].find(f);
      if (it == view_of_frame[c].end() || views[c][it->second].tags.size() <= best) continue;
      best = views[c][it->second].tags.size();
      ToParams(cam_from_world[c].Inverse() * views[c][it->second].cam_from_board, pose_params[f].data());
    }
  }

  // 6. Bundle adjustment, twice. The first weighs every corner alike; the
  // second weighs each view by its own scatter from the first (1 / RMS^2,
  // the RMS kept above min_view_sigma_px). A board seen at a grazing angle
  // has corners several times noisier than one seen face on (on the demo
  // take the floor's views range 0.017-0.17 px RMS against the truth), and
  // with equal weights those views tip the floor pose, which is the world:
  // with the true cameras, the floor's corners alone give the board 0.019
  // degrees of tilt unweighted and 0.003 weighted by each view's scatter.
  std::vector<std::array<double, 6>> ext(num_cams);
  for (int c = 0; c < num_cams; ++c) ToParams(cam_from_world[c], ext[c].data());
  auto world_from_board_params = [&](const View& v) {
    return is_floor(v.frame) ? floor_pose.data() : pose_params[v.frame].data();
  };
  std::vector<std::vector<double>> view_weight(num_cams);
  for (int c = 0; c < num_cams; ++c) view_weight[c].assign(views[c].size(), 1.0);
  for (int pass = 0; pass < 2; ++pass) {
    ceres::Problem problem;
    auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
    for (int c = 0; c < num_cams; ++c)
      for (size_t i = 0; i < views[c].size(); ++i) {
        const View& v = views[c][i];
        for (size_t k = 0; k < v.pixels.size(); ++k)
          problem.AddResidualBlock(
              CornerResidual::Create(v.board_points[k], v.pixels[k]),
              new ceres::ScaledLoss(new ceres::HuberLoss(options.huber_px), view_weight[c][i], ceres::TAKE_OWNERSHIP),
              intr[c].data(), ext[c].data(), world_from_board_params(v));
      }
    problem.SetParameterBlockConstant(floor_pose.data());
    for (int c = 0; c < num_cams; ++c)
      if (!held[c].empty() && problem.HasParameterBlock(intr[c].data()))
        problem.SetManifold(intr[c].data(), new ceres::SubsetManifold(9, held[c]));
    for (auto& [f, p] : pose_params)
      if (problem.HasParameterBlock(p.data())) ordering->AddElementToGroup(p.data(), 0);
    ordering->AddElementToGroup(floor_pose.data(), 0);
    for (int c = 0; c < num_cams; ++c)
      ordering->AddElementToGroup(intr[c].data(), 1), ordering->AddElementToGroup(ext[c].data(), 1);
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::SPARSE_SCHUR;
    so.linear_solver_ordering = ordering;
    so.max_num_iterations = options.max_iterations;
    so.num_threads = options.threads;
    so.function_tolerance = 1e-12;
    so.parameter_tolerance = 1e-12;
    so.gradient_tolerance = 1e-12;
    ceres::Solver::Summary solver_summary;
    ceres::Solve(so, &problem, &solver_summary);
    if (!solver_summary.IsSolutionUsable())
      return Status::Error("calibration: bundle adjustment failed: " + solver_summary.message);
    out.iterations += static_cast<int>(solver_summary.iterations.size());
    if (!options.weigh_views) break;
    // Each view's scatter, and weights relative to the median view's, so that
    // huber_px keeps its meaning for a typical corner.
    std::vector<std::vector<double>> sigma(num_cams);
    std::vector<double> all;
    for (int c = 0; c < num_cams; ++c)
      for (const View& v : views[c]) {
        double sum = 0;
        for (size_t k = 0; k < v.pixels.size(); ++k) {
          double r[2];
          const double* world_from_board = world_from_board_params(v);
          CornerResidual(v.board_points[k], v.pixels[k])(intr[c].data(), ext[c].data(), world_from_board, r);
          sum += r[0] * r[0] + r[1] * r[1];
        }
        sigma[c].push_back(std::max(options.min_view_sigma_px, std::sqrt(sum / (2.0 * v.pixels.size()))));
        all.push_back(sigma[c].back());
      }
    std::nth_element(all.begin(), all.begin() + all.size() / 2, all.end());
    const double typical = all[all.size() / 2];
    for (int c = 0; c < num_cams; ++c)
      for (size_t i = 0; i < views[c].size(); ++i) view_weight[c][i] = std::pow(typical / sigma[c][i], 2);
  }
  for (int c = 0; c < num_cams; ++c)
    for (const View& v : views[c]) {
      out.cameras[c].views++;
      out.cameras[c].corners += static_cast<int>(v.pixels.size());
    }

  // Per-camera RMS and the rig.
  CameraRig result;
  double total = 0;
  int total_n = 0;
  for (int c = 0; c < num_cams; ++c) {
    Camera cam;
    cam.name = detections[c].name;
    cam.width = detections[c].width;
    cam.height = detections[c].height;
    cam.K << intr[c][0], 0, intr[c][2], 0, intr[c][1], intr[c][3], 0, 0, 1;
    cam.distortion = {intr[c][4], intr[c][5], intr[c][6], intr[c][7], intr[c][8]};
    cam.cam_from_world = FromParams(ext[c].data());
    double sum = 0;
    int n = 0;
    for (const View& v : views[c]) {
      const Rigid3d world_from_board = is_floor(v.frame) ? Rigid3d() : FromParams(pose_params[v.frame].data());
      for (size_t k = 0; k < v.pixels.size(); ++k) {
        Eigen::Vector2d px;
        if (!cam.Project(world_from_board * v.board_points[k], &px)) px = Eigen::Vector2d(1e6, 1e6);
        sum += (px - v.pixels[k]).squaredNorm();
        ++n;
      }
    }
    out.cameras[c].name = cam.name;
    out.cameras[c].rms_px = std::sqrt(sum / (2.0 * n));  // per axis, like OpenCV's
    total += sum, total_n += n;
    if (!(out.cameras[c].rms_px <= options.max_rms_px) && out.quality_error.empty()) {
      char text[160];
      std::snprintf(text, sizeof(text), "%s: reprojection RMS %.3f px is above the %.3g px gate", cam.name.c_str(),
                    out.cameras[c].rms_px, options.max_rms_px);
      out.quality_error = text;
    }
    result.cameras.push_back(cam);
  }
  out.rms_px = std::sqrt(total / (2.0 * total_n));
  MOCAP_RETURN_IF_ERROR(result.Validate());
  out.solve_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  *rig = std::move(result);
  if (summary) {
    out.detect_seconds = summary->detect_seconds;
    *summary = std::move(out);
  }
  return Status::Ok();
}

Status CalibrateTake(const std::string& take_dir, const BoardLayout& board, const CameraCalibrationOptions& options,
                     CameraRig* rig, CameraCalibrationSummary* summary) {
  std::string why;
  if (!options.IsValid(&why)) return Status::Error("calibration options: " + why);
  MOCAP_RETURN_IF_ERROR(board.Validate());
  const auto t0 = std::chrono::steady_clock::now();
  const std::string cal_dir = take_dir + "/calibration";
  std::vector<CameraFootage> footage;
  MOCAP_RETURN_IF_ERROR(ListCameraFootage(cal_dir, &footage));
  if (footage.empty()) return FileError(cal_dir, "", "no camera footage (camNN.mkv or camNN/000000.png)");
  std::error_code ec;
  if (std::filesystem::is_directory(take_dir + "/videos", ec)) {
    std::vector<CameraFootage> videos;
    MOCAP_RETURN_IF_ERROR(ListCameraFootage(take_dir + "/videos", &videos));
    for (const CameraFootage& v : videos) {
      const bool found =
          std::any_of(footage.begin(), footage.end(), [&](const CameraFootage& f) { return f.name == v.name; });
      if (!found)
        return FileError(cal_dir, "",
                         "no calibration footage for camera " + v.name + " (" + v.path + " has its marker footage)");
    }
  }
  std::vector<FrameSource> sources(footage.size());
  int total = 0;
  for (size_t c = 0; c < footage.size(); ++c) {
    MOCAP_RETURN_IF_ERROR(sources[c].Open(footage[c].path));
    total += sources[c].frame_count();
  }
  // Cameras in parallel (video decoding costs about as much as detection),
  // each worker with its own detector; results land in per-camera slots.
  std::vector<CameraDetections> detections(footage.size());
  std::vector<Status> statuses(footage.size());
  std::atomic<int> next{0};
  std::mutex progress_mutex;
  int done = 0;
  auto work = [&]() {
    TagDetector detector;
    TagDetectorOptions dopt = options.detector;
    dopt.threads = 1;
    const Status created = detector.Create(board.family, dopt);
    std::vector<unsigned char> grey;
    for (int c = next++; c < static_cast<int>(footage.size()); c = next++) {
      if (!created.ok()) {
        statuses[c] = created;
        continue;
      }
      CameraDetections& cd = detections[c];
      cd.name = footage[c].name;
      cd.source = footage[c].path;
      cd.width = sources[c].width();
      cd.height = sources[c].height();
      grey.resize(static_cast<size_t>(cd.width) * cd.height);
      cd.frames.resize(sources[c].frame_count());
      for (auto& frame : cd.frames) {
        statuses[c] = sources[c].Read(grey.data());
        if (!statuses[c].ok()) break;
        detector.Detect(grey.data(), cd.width, cd.height, &frame);
        if (options.progress) {
          std::lock_guard<std::mutex> lock(progress_mutex);
          options.progress(++done, total);
        }
      }
    }
  };
  const int workers = std::min<int>(options.threads, static_cast<int>(footage.size()));
  std::vector<std::thread> pool;
  for (int i = 1; i < workers; ++i) pool.emplace_back(work);
  work();
  for (std::thread& t : pool) t.join();
  for (const Status& st : statuses) MOCAP_RETURN_IF_ERROR(st);
  CameraCalibrationSummary s;
  s.detect_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  MOCAP_RETURN_IF_ERROR(CalibrateFromDetections(board, detections, options, rig, &s));
  if (summary) *summary = std::move(s);
  return Status::Ok();
}

bool CameraGridError(const Camera& truth, const Camera& estimate, const std::vector<double>& distances_m,
                     GridError* error, int grid, double margin) {
  if (grid < 2 || distances_m.empty()) return false;
  const Rigid3d world_from_cam = truth.cam_from_world.Inverse();
  double sum = 0, worst = 0;
  int n = 0;
  for (int j = 0; j < grid; ++j)
    for (int i = 0; i < grid; ++i) {
      const Eigen::Vector2d px((margin + (1 - 2 * margin) * i / (grid - 1.0)) * truth.width - 0.5,
                               (margin + (1 - 2 * margin) * j / (grid - 1.0)) * truth.height - 0.5);
      Eigen::Vector2d xy;
      if (!truth.Undistort(px, &xy)) return false;
      const Eigen::Vector3d ray = Eigen::Vector3d(xy.x(), xy.y(), 1).normalized();
      for (double d : distances_m) {
        Eigen::Vector2d back;
        if (!estimate.Project(world_from_cam * (d * ray), &back)) return false;
        const double e2 = (back - px).squaredNorm();
        sum += e2, worst = std::max(worst, std::sqrt(e2)), ++n;
      }
    }
  error->rms_px = std::sqrt(sum / (2.0 * n));
  error->max_px = worst;
  return true;
}

Status CompareWithTruth(const CameraRig& truth, const CameraRig& estimate, std::vector<GridError>* errors) {
  // Least-squares point nearest every optical axis: sum (I - a a^T)(p - c) = 0.
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (const Camera& cam : truth.cameras) {
    const Eigen::Vector3d a = cam.cam_from_world.rotation.conjugate() * Eigen::Vector3d::UnitZ();
    const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - a * a.transpose();
    A += P;
    b += P * cam.center_in_world();
  }
  const bool converge = truth.cameras.size() >= 2 && std::abs(A.determinant()) > 1e-9;
  const Eigen::Vector3d centre = converge ? Eigen::Vector3d(A.ldlt().solve(b)) : Eigen::Vector3d::Zero();
  errors->clear();
  for (const Camera& cam : estimate.cameras) {
    const int t = truth.Find(cam.name);
    if (t < 0) return Status::Error("truth: no camera " + cam.name);
    const Camera& want = truth.cameras[t];
    const double d = std::max(0.5, (want.center_in_world() - centre).norm());
    GridError e;
    if (!CameraGridError(want, cam, {0.6 * d, d, 1.4 * d}, &e))
      return Status::Error(cam.name + ": its grid cannot be cast through the true camera or projected back");
    e.centre_mm = 1000 * (cam.center_in_world() - want.center_in_world()).norm();
    e.rotation_deg = cam.cam_from_world.rotation.angularDistance(want.cam_from_world.rotation) * 180 / M_PI;
    e.focal_fraction = std::abs(cam.K(0, 0) / want.K(0, 0) - 1);
    errors->push_back(e);
  }
  return Status::Ok();
}

std::string CameraCalibrationSummary::Report() const {
  std::ostringstream os;
  char line[256];
  std::snprintf(line, sizeof(line),
                "calibrate: %zu cameras, %d frames, floor frames %d-%d, RMS %.4f px, %d iterations, "
                "tag size ratio %.4f, %d tags at the image edge left out; detection %.2f s, solve %.2f s\n",
                cameras.size(), frames, floor_frames.empty() ? -1 : floor_frames.front(),
                floor_frames.empty() ? -1 : floor_frames.back(), rms_px, iterations, tag_size_ratio, tags_at_edge,
                detect_seconds, solve_seconds);
  os << line;
  for (const CameraCalibrationReport& c : cameras) {
    std::snprintf(line, sizeof(line),
                  "  %s: %d views, %d corners, RMS %.4f px (start %.4f px), coverage %.0f%%, reach %.2f, %s%s\n",
                  c.name.c_str(), c.views, c.corners, c.rms_px, c.initial_rms_px, 100 * c.coverage, c.radial_reach,
                  c.distortion_terms.c_str(), c.under_covered ? ", UNDER-COVERED" : "");
    os << line;
  }
  for (const std::string& w : warnings) os << "  warning: " << w << "\n";
  return os.str();
}

}  // namespace mocap
