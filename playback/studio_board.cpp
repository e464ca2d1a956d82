#include "playback/studio_board.h"

#include <apriltag/apriltag.h>
#include <apriltag/tag16h5.h>
#include <apriltag/tag25h9.h>
#include <apriltag/tag36h11.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <random>
#include <thread>

#include "data/io.h"
#include "data/rotation.h"

namespace mocap {

namespace {

namespace fs = std::filesystem;
constexpr double kDeg = M_PI / 180.0;

// SplitMix64: a tiny, well-mixed generator whose output is fixed by its
// definition (std:: distributions are not), so footage is the same everywhere.
struct SplitMix64 {
  uint64_t state;
  explicit SplitMix64(uint64_t seed) : state(seed) {}
  uint64_t Next() {
    uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }  // [0, 1)
  double Uniform(double a, double b) { return a + (b - a) * Uniform(); }
};

uint64_t Mix(uint64_t a, uint64_t b) { return SplitMix64(a ^ (b * 0xD6E8FEB86659FD93ull)).Next(); }

// Normalised undistorted coordinates (x/z, y/z) of distorted pixel (u, v):
// Newton on the Brown–Conrady model of Camera::Project, from *xy as the
// initial guess. False when it does not converge or lands where the model
// folds over (Jacobian determinant <= 0).
bool Undistort(const Camera& cam, double u, double v, Eigen::Vector2d* xy) {
  const Eigen::Vector2d initial = *xy;
  return cam.Undistort(Eigen::Vector2d(u, v), xy, &initial);
}

// Largest undistorted r^2 = (x/z)^2 + (y/z)^2 inside the image: points beyond
// it are outside the image even if Camera::Project folds them back in.
double MaxImageRadius2(const Camera& cam) {
  double best = 0;
  for (int i = 0; i <= 8; ++i) {
    for (int j = 0; j <= 8; ++j) {
      if (i != 0 && i != 8 && j != 0 && j != 8) continue;  // the image border
      Eigen::Vector2d xy((i * cam.width / 8.0 - 0.5 - cam.K(0, 2)) / cam.K(0, 0),
                         (j * cam.height / 8.0 - 0.5 - cam.K(1, 2)) / cam.K(1, 1));
      if (Undistort(cam, i * cam.width / 8.0 - 0.5, j * cam.height / 8.0 - 0.5, &xy))
        best = std::max(best, xy.squaredNorm());
    }
  }
  return best > 0 ? best : std::numeric_limits<double>::infinity();
}

// Pixel of a world point when it is in front of the camera, within the image's
// undistorted extent and inside the image with `border` pixels to spare.
bool InImage(const Camera& cam, double max_r2, const Eigen::Vector3d& point_in_world, double border,
             Eigen::Vector2d* pixel) {
  const Eigen::Vector3d p = cam.cam_from_world * point_in_world;
  if (p.z() <= 1e-6) return false;
  if ((p.x() * p.x() + p.y() * p.y()) / (p.z() * p.z()) > max_r2) return false;
  if (!cam.Project(point_in_world, pixel)) return false;
  return (*pixel)[0] >= border - 0.5 && (*pixel)[1] >= border - 0.5 && (*pixel)[0] <= cam.width - 0.5 - border &&
         (*pixel)[1] <= cam.height - 0.5 - border;
}

// Tags of `board` at world_from_board that face `cam` with all 4 corners in its image.
int TagsInView(const Camera& cam, double max_r2, const BoardLayout& board, const Rigid3d& world_from_board) {
  const Eigen::Vector3d centre_in_board = world_from_board.Inverse() * cam.center_in_world();
  if (centre_in_board.y() <= 0) return 0;  // sees the back
  int n = 0;
  Eigen::Vector2d px;
  for (int t = 0; t < board.num_tags(); ++t) {
    bool all = true;
    for (const Eigen::Vector3d& c : board.TagCorners(t))
      all = all && InImage(cam, max_r2, world_from_board * c, 0.0, &px);
    n += all;
  }
  return n;
}

struct Volume {
  Eigen::Vector3d center;
  double radius;
};

Volume VolumeFor(const CameraRig& rig, const CalibrationFootageOptions& o) {
  if (o.volume_radius > 0) return {o.volume_center_in_world, o.volume_radius};
  // Least-squares point nearest every optical axis: sum (I - a a^T)(p - c) = 0.
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (const Camera& cam : rig.cameras) {
    const Eigen::Vector3d c = cam.center_in_world();
    const Eigen::Vector3d a = cam.cam_from_world.rotation.conjugate() * Eigen::Vector3d::UnitZ();
    const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - a * a.transpose();
    A += P;
    b += P * c;
  }
  Eigen::Vector3d center = o.volume_center_in_world;
  if (rig.cameras.size() >= 2 && std::abs(A.determinant()) > 1e-9) center = A.ldlt().solve(b);
  center.y() = std::clamp(center.y(), o.min_height, o.max_height);
  std::vector<double> dist;
  for (const Camera& cam : rig.cameras) {
    const Eigen::Vector3d d = cam.center_in_world() - center;
    dist.push_back(std::hypot(d.x(), d.z()));
  }
  std::nth_element(dist.begin(), dist.begin() + dist.size() / 2, dist.end());
  const double radius = std::clamp(0.25 * dist[dist.size() / 2], 0.2, 5.0);
  return {center, radius};
}

// A rotation taking +Y (the board normal) to `normal` with the board's +X
// horizontal (right as seen along -normal) and +Z downwards where possible.
Eigen::Matrix3d FrameWithNormal(const Eigen::Vector3d& normal) {
  Eigen::Vector3d x = Eigen::Vector3d::UnitY().cross(normal);
  if (x.norm() < 1e-6) x = Eigen::Vector3d::UnitX();
  x.normalize();
  const Eigen::Vector3d z = x.cross(normal).normalized();
  Eigen::Matrix3d r;
  r.col(0) = x;
  r.col(1) = normal;
  r.col(2) = z;
  return r;
}

// Whether image point (u, v), as fractions of the image, lies where coverage
// pose k aims: its corner region (the outer fifth on both axes), its edge band
// (the outer fifth across the edge), or the middle fifth for the centre.
bool InTargetRegion(int k, double u, double v) {
  switch (k) {
    case 0:
      return u < 0.2 && v < 0.2;
    case 1:
      return u > 0.8 && v < 0.2;
    case 2:
      return u > 0.8 && v > 0.8;
    case 3:
      return u < 0.2 && v > 0.8;
    case 4:
      return v < 0.2;
    case 5:
      return u > 0.8;
    case 6:
      return v > 0.8;
    case 7:
      return u < 0.2;
    default:
      return std::abs(u - 0.5) < 0.1 && std::abs(v - 0.5) < 0.1;
  }
}

// Coverage pose k of one camera (see the header): the board's centre on the
// ray through an image target (a corner region, an edge midpoint or the
// centre), as close as fills `coverage_fill` of the image, its normal tilted
// 20-45 degrees off the line of sight. Tries come closer to the image centre
// and the camera until a tag wholly inside the image reaches the target's
// region (InTargetRegion), a quarter of the tags are inside, and the sheet is
// 0.05 m above the floor; otherwise the best try is kept.
Rigid3d CoveragePose(const Camera& cam, double max_r2, const BoardLayout& board, const CalibrationFootageOptions& o,
                     int k, SplitMix64* rng) {
  static constexpr double kTargets[9][2] = {{0.25, 0.25}, {0.75, 0.25}, {0.75, 0.75}, {0.25, 0.75}, {0.5, 0.22},
                                            {0.78, 0.5},  {0.5, 0.78},  {0.22, 0.5},  {0.5, 0.5}};
  const double m = board.margin, sheet_w = board.width() + 2 * m, sheet_h = board.height() + 2 * m;
  const Eigen::Vector3d centre_in_board(board.width() / 2, 0, board.height() / 2);
  const std::array<Eigen::Vector3d, 4> sheet = {Eigen::Vector3d(-m, 0, -m), Eigen::Vector3d(board.width() + m, 0, -m),
                                                Eigen::Vector3d(board.width() + m, 0, board.height() + m),
                                                Eigen::Vector3d(-m, 0, board.height() + m)};
  const Rigid3d world_from_cam = cam.cam_from_world.Inverse();
  const Eigen::Vector3d eye = cam.center_in_world();
  const double f = std::sqrt(cam.K(0, 0) * cam.K(1, 1));
  Rigid3d best;
  int best_score = -1;
  for (int attempt = 0; attempt < 200; ++attempt) {
    // Later tries pull the target towards the image centre and the board closer.
    const double pull = std::min(1.0, attempt / 150.0);
    const double tu = 0.5 + (kTargets[k][0] - 0.5) * (1 - 0.6 * pull) + rng->Uniform(-0.04, 0.04);
    const double tv = 0.5 + (kTargets[k][1] - 0.5) * (1 - 0.6 * pull) + rng->Uniform(-0.04, 0.04);
    Eigen::Vector2d xy;
    if (!cam.Undistort(Eigen::Vector2d(tu * cam.width - 0.5, tv * cam.height - 0.5), &xy)) continue;
    const Eigen::Vector3d ray = (world_from_cam.rotation * Eigen::Vector3d(xy.x(), xy.y(), 1)).normalized();
    const double tilt = rng->Uniform(20, 45) * kDeg;
    const double fill = o.coverage_fill * rng->Uniform(1.0, 1.4) * (1 + pull);
    const double d = f * std::sqrt(sheet_w * sheet_h * std::cos(tilt) / (fill * cam.width * cam.height));
    const Eigen::Vector3d p = eye + d * ray;
    Eigen::Vector3d axis = ray.cross(Eigen::Vector3d(rng->Uniform(-1, 1), rng->Uniform(-1, 1), rng->Uniform(-1, 1)));
    if (axis.norm() < 1e-6) axis = ray.unitOrthogonal();
    const Eigen::Vector3d normal = Eigen::AngleAxisd(tilt, axis.normalized()) * (-ray);
    const double roll = rng->Uniform(-45, 45) * kDeg;
    const Eigen::Matrix3d r = FrameWithNormal(normal) * Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitY()).matrix();
    const Rigid3d pose(Eigen::Quaterniond(r).normalized(), p - r * centre_in_board);
    bool above = true;
    for (const Eigen::Vector3d& c : sheet) above = above && (pose * c).y() > 0.05;
    if (!above) continue;
    // Score: the target's region reached by a corner of a tag wholly in view
    // first, then the tags in view.
    int tags = 0;
    bool reached = false;
    const Eigen::Vector3d eye_in_board = pose.Inverse() * eye;
    for (int t = 0; t < board.num_tags() && eye_in_board.y() > 0; ++t) {
      std::array<Eigen::Vector2d, 4> px;
      bool inside = true;
      const auto corners = board.TagCorners(t);
      for (int i = 0; i < 4 && inside; ++i) inside = InImage(cam, max_r2, pose * corners[i], 4.0, &px[i]);
      if (!inside) continue;
      ++tags;
      for (const Eigen::Vector2d& q : px) reached = reached || InTargetRegion(k, q.x() / cam.width, q.y() / cam.height);
    }
    const int score = (reached ? 1000 : 0) + tags;
    if (score > best_score) best = pose, best_score = score;
    if (reached && 4 * tags >= board.num_tags()) break;
  }
  return best_score >= 0 ? best : Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, 1, 0));
}

std::string Fail(const std::string& take_dir, const std::string& place, const std::string& cause) {
  return FileError(take_dir, place, cause).message();
}

}  // namespace

bool CalibrationFootageOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& why) {
    if (error) *error = "calibration footage options: " + why;
    return false;
  };
  if (poses_per_camera < 0 || poses_per_camera > 10000) return fail("poses_per_camera must be in 0..10000");
  if (floor_frames < 0 || floor_frames > 10000) return fail("floor_frames must be in 0..10000");
  if (poses_per_camera + coverage_poses_per_camera + floor_frames < 1)
    return fail("no frames (poses_per_camera + coverage_poses_per_camera + floor_frames = 0)");
  if (!(max_tilt_deg >= 0 && max_tilt_deg <= 80)) return fail("max_tilt_deg must be in [0, 80]");
  if (coverage_poses_per_camera < 0 || coverage_poses_per_camera > 9)
    return fail("coverage_poses_per_camera must be in 0..9");
  if (!(coverage_fill > 0 && coverage_fill <= 1)) return fail("coverage_fill must be in (0, 1]");
  if (!volume_center_in_world.allFinite() || !std::isfinite(volume_radius)) return fail("the volume must be finite");
  if (!(min_height > 0) || !(max_height >= min_height) || !std::isfinite(max_height))
    return fail("need 0 < min_height <= max_height");
  if (supersample < 1 || supersample > 8) return fail("supersample must be in 1..8");
  if (!(noise_stddev >= 0) || !std::isfinite(noise_stddev)) return fail("noise_stddev must be >= 0");
  for (double v : {white, black, back_face, background, ambient, diffuse})
    if (!(v >= 0 && v <= 1)) return fail("reflectances and light terms must be in [0, 1]");
  if (!(white > black)) return fail("white must be brighter than black");
  if (!(fps > 0) || !std::isfinite(fps)) return fail("fps must be positive");
  if (threads < 0 || threads > 256) return fail("threads must be in 0..256");
  return true;
}

Status CalibrationBoardPoses(const CameraRig& rig, const BoardLayout& board, const CalibrationFootageOptions& options,
                             std::vector<Rigid3d>* world_from_board) {
  std::string why;
  if (!options.IsValid(&why)) return Status::Error(why);
  MOCAP_RETURN_IF_ERROR(rig.Validate());
  if (Status s = board.Validate(); !s.ok()) return Status::Error("board: " + s.message());
  const Volume volume = VolumeFor(rig, options);
  const int n = static_cast<int>(rig.cameras.size());
  std::vector<double> max_r2;
  for (const Camera& cam : rig.cameras) max_r2.push_back(MaxImageRadius2(cam));
  const Eigen::Vector3d centre_in_board(board.width() / 2, 0, board.height() / 2);
  const double m = board.margin;
  const std::array<Eigen::Vector3d, 4> sheet = {Eigen::Vector3d(-m, 0, -m), Eigen::Vector3d(board.width() + m, 0, -m),
                                                Eigen::Vector3d(board.width() + m, 0, board.height() + m),
                                                Eigen::Vector3d(-m, 0, board.height() + m)};

  SplitMix64 rng(Mix(options.seed, 0xB0A2D));
  world_from_board->clear();
  for (int i = 0; i < options.poses_per_camera * n; ++i) {
    const Camera& cam = rig.cameras[i % n];
    Rigid3d pose;
    // Resample until the aimed camera sees the whole sheet (8 px inside its
    // image) and the board clears the floor; keep the last try otherwise.
    for (int attempt = 0; attempt < 500; ++attempt) {
      const double phi = rng.Uniform(0, 2 * M_PI), rho = volume.radius * std::sqrt(rng.Uniform());
      const Eigen::Vector3d p(volume.center.x() + rho * std::cos(phi),
                              rng.Uniform(options.min_height, options.max_height),
                              volume.center.z() + rho * std::sin(phi));
      const Eigen::Vector3d to_cam = (cam.center_in_world() - p).normalized();
      // Tilt the normal away from the camera about a random axis perpendicular to it.
      Eigen::Vector3d axis = to_cam.cross(Eigen::Vector3d(rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(-1, 1)));
      if (axis.norm() < 1e-6) axis = to_cam.unitOrthogonal();
      const double tilt = options.max_tilt_deg * kDeg * rng.Uniform(0.2, 1.0);
      const Eigen::Vector3d normal = Eigen::AngleAxisd(tilt, axis.normalized()) * to_cam;
      const double roll = rng.Uniform(-45, 45) * kDeg;
      const Eigen::Matrix3d r = FrameWithNormal(normal) * Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitY()).matrix();
      pose = Rigid3d(Eigen::Quaterniond(r).normalized(), p - r * centre_in_board);
      bool ok = true;
      Eigen::Vector2d px;
      for (const Eigen::Vector3d& c : sheet) {
        const Eigen::Vector3d w = pose * c;
        ok = ok && w.y() > 0.05 && InImage(cam, max_r2[i % n], w, 8.0, &px);
      }
      if (ok) break;
    }
    world_from_board->push_back(pose);
  }
  for (int c = 0; c < n; ++c)
    for (int k = 0; k < options.coverage_poses_per_camera; ++k)
      world_from_board->push_back(CoveragePose(rig.cameras[c], max_r2[c], board, options, k, &rng));
  for (int i = 0; i < options.floor_frames; ++i) world_from_board->push_back(Rigid3d::Identity());
  return Status::Ok();
}

BoardLayout StudioBoardFor(const CameraRig& rig, const Eigen::Vector3d& volume_centre,
                           std::vector<std::string>* notes) {
  BoardLayout board = DefaultBoard();
  double scale = 1;
  std::string worst;
  for (const Camera& cam : rig.cameras) {
    const double depth = (cam.cam_from_world * volume_centre).z();
    const double f = std::min(cam.K(0, 0), cam.K(1, 1));
    if (!(depth > 0) || !(f > 0)) continue;
    const double need = kMinTagPixels * depth / (f * board.tag_size);
    if (need > scale) scale = need, worst = cam.name;
  }
  if (scale > kMaxBoardScale) {
    char text[256];
    std::snprintf(text, sizeof(text),
                  "%s: its tags would need %.2f m to span %.0f px from the volume's centre; the board is capped at "
                  "%.2f m tags, so it may not read the board there",
                  worst.c_str(), scale * board.tag_size, kMinTagPixels, kMaxBoardScale * board.tag_size);
    if (notes) notes->push_back(text);
    scale = kMaxBoardScale;
  }
  if (scale > 1) {
    // Round up to a millimetre of tag, the whole layout with it.
    const double tag = std::ceil(1000 * scale * board.tag_size) / 1000;
    scale = tag / board.tag_size;
    board.tag_size = tag;
    board.spacing *= scale;
    board.margin *= scale;
  }
  return board;
}

Status BoardImager::Create(const Camera& camera, const BoardLayout& board, const CalibrationFootageOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return Status::Error(why);
  CameraRig one;
  one.cameras = {camera};
  MOCAP_RETURN_IF_ERROR(one.Validate());
  if (Status s = board.Validate(); !s.ok()) return Status::Error("board: " + s.message());
  if (static_cast<int64_t>(camera.width) * camera.height > (int64_t{1} << 26))
    return Status::Error("camera '" + camera.name + "': image larger than 64 Mpixel");
  camera_ = camera;
  board_ = board;
  options_ = options;
  width_ = camera.width;
  height_ = camera.height;

  // Tag bit patterns from the apriltag library: its printed image is total_width
  // cells with a 1-cell (for these families) white ring around the black square.
  apriltag_family_t* (*create)() = nullptr;
  void (*destroy)(apriltag_family_t*) = nullptr;
  if (board.family == "tag36h11") create = tag36h11_create, destroy = tag36h11_destroy;
  if (board.family == "tag25h9") create = tag25h9_create, destroy = tag25h9_destroy;
  if (board.family == "tag16h5") create = tag16h5_create, destroy = tag16h5_destroy;
  const TagFamilyInfo* info = FindTagFamily(board.family);
  if (!create || !info) return Status::Error("board: no tag patterns for family '" + board.family + "'");
  apriltag_family_t* family = create();
  cells_ = info->width_at_border;
  const int ring = (info->total_width - info->width_at_border) / 2;
  bits_.assign(board.num_tags(), {});
  Status status;
  for (int t = 0; t < board.num_tags() && status.ok(); ++t) {
    image_u8_t* im = apriltag_to_image(family, board.IdAt(t));
    if (!im || im->width != info->total_width || im->height != info->total_width) {
      status =
          Status::Error("board: apriltag gave no image for " + board.family + " id " + std::to_string(board.IdAt(t)));
    } else {
      bits_[t].resize(cells_ * cells_);
      for (int r = 0; r < cells_; ++r)
        for (int c = 0; c < cells_; ++c) bits_[t][r * cells_ + c] = im->buf[(r + ring) * im->stride + c + ring] > 127;
    }
    // apriltag_to_image allocates with image_u8_create (calloc'd struct + buffer).
    if (im) {
      free(im->buf);
      free(im);
    }
  }
  destroy(family);
  MOCAP_RETURN_IF_ERROR(status);

  // Corner rays: node (i, j) is the corner (i - 0.5, j - 0.5) of pixels. Each
  // node starts Newton from its left (or upper) neighbour's solution.
  const int nw = width_ + 1, nh = height_ + 1;
  corner_rays_.assign(static_cast<size_t>(nw) * nh * 2, std::numeric_limits<double>::quiet_NaN());
  Eigen::Vector2d row_start((-0.5 - camera.K(0, 2)) / camera.K(0, 0), (-0.5 - camera.K(1, 2)) / camera.K(1, 1));
  for (int j = 0; j < nh; ++j) {
    Eigen::Vector2d guess = row_start;
    for (int i = 0; i < nw; ++i) {
      Eigen::Vector2d xy = guess;
      if (!Undistort(camera_, i - 0.5, j - 0.5, &xy)) {
        xy = Eigen::Vector2d((i - 0.5 - camera.K(0, 2)) / camera.K(0, 0), (j - 0.5 - camera.K(1, 2)) / camera.K(1, 1));
        if (!Undistort(camera_, i - 0.5, j - 0.5, &xy)) continue;
      }
      corner_rays_[(static_cast<size_t>(j) * nw + i) * 2] = xy[0];
      corner_rays_[(static_cast<size_t>(j) * nw + i) * 2 + 1] = xy[1];
      guess = xy;
      if (i == 0) row_start = xy;
    }
  }
  node_labels_.assign(static_cast<size_t>(nw) * nh, -1);
  labels_x_ = 4 + board.cols * (cells_ + 1);
  labels_z_ = 4 + board.rows * (cells_ + 1);
  return Status::Ok();
}

namespace {

// 1-D pattern label along one board axis: 0 before the sheet, 1 the leading
// margin, 2 + j*(w+1) + k cell k of tag j (k = w: the gap after it), then the
// trailing margin and beyond. Every label is an interval, so a 2-D label is a
// rectangle of constant colour.
int AxisLabel(double x, int n, double pitch, double size, double cell, int w, double margin, double extent) {
  if (x < -margin) return 0;
  if (x < 0) return 1;
  if (x >= extent + margin) return 3 + n * (w + 1);
  if (x >= extent) return 2 + n * (w + 1);
  const int j = std::min(static_cast<int>(x / pitch), n - 1);
  const double local = x - j * pitch;
  if (local >= size) return 2 + j * (w + 1) + w;
  return 2 + j * (w + 1) + std::min(static_cast<int>(local / cell), w - 1);
}

}  // namespace

int BoardImager::Label(double xn, double yn) const {
  // The ray (xn, yn, 1) in the board frame, intersected with the plane y = 0.
  const Eigen::Vector3d d = board_from_cam_.col(0) * xn + board_from_cam_.col(1) * yn + board_from_cam_.col(2);
  const double t = -origin_.y() / d.y();
  if (!(t > 0) || !std::isfinite(t)) return -1;
  const double x = origin_.x() + t * d.x(), z = origin_.z() + t * d.z();
  const BoardLayout& b = board_;
  const double cell = b.tag_size / cells_;
  const int lx = AxisLabel(x, b.cols, b.pitch(), b.tag_size, cell, cells_, b.margin, b.width());
  const int lz = AxisLabel(z, b.rows, b.pitch(), b.tag_size, cell, cells_, b.margin, b.height());
  return lx * labels_z_ + lz;
}

float BoardImager::Value(int label) const {
  if (label < 0) return background_value_;
  const int lx = label / labels_z_, lz = label % labels_z_;
  if (lx == 0 || lz == 0 || lx == labels_x_ - 1 || lz == labels_z_ - 1) return background_value_;
  if (!front_) return back_value_;
  const float white = static_cast<float>(options_.white) * front_scale_;
  if (lx == 1 || lz == 1 || lx == labels_x_ - 2 || lz == labels_z_ - 2) return white;
  const int jx = (lx - 2) / (cells_ + 1), kx = (lx - 2) % (cells_ + 1);
  const int jz = (lz - 2) / (cells_ + 1), kz = (lz - 2) % (cells_ + 1);
  if (kx == cells_ || kz == cells_) return white;
  return bits_[jz * board_.cols + jx][kz * cells_ + kx] ? white : static_cast<float>(options_.black) * front_scale_;
}

void BoardImager::Render(const Rigid3d& world_from_board, int camera_index, uint64_t noise_key, unsigned char* grey) {
  const Rigid3d board_from_cam = (camera_.cam_from_world * world_from_board).Inverse();
  board_from_cam_ = board_from_cam.rotation.toRotationMatrix();
  origin_ = board_from_cam.translation;
  front_ = origin_.y() > 0;
  // Lambert from a fixed light above, constant over the plane; radiance in grey levels.
  const Eigen::Vector3d light = Eigen::Vector3d(0.2, 1.0, 0.3).normalized();
  const double cos_light = std::max(0.0, (world_from_board.rotation * Eigen::Vector3d::UnitY()).dot(light));
  front_scale_ = static_cast<float>(255.0 * (options_.ambient + options_.diffuse * cos_light));
  back_value_ = static_cast<float>(255.0 * options_.back_face * options_.ambient);
  background_value_ = static_cast<float>(255.0 * options_.background);

  int threads = options_.threads > 0 ? options_.threads : static_cast<int>(std::thread::hardware_concurrency());
  threads = std::clamp(threads, 1, std::max(1, height_ / 16));
  // Two passes over row bands: the corner labels of every node, then the
  // pixels (a pixel row reads two node rows, so the first pass must finish).
  auto run = [&](int rows, auto&& work) {
    if (threads == 1) return work(0, rows);
    std::vector<std::thread> pool;
    for (int t = 0; t < threads; ++t) pool.emplace_back(work, rows * t / threads, rows * (t + 1) / threads);
    for (std::thread& th : pool) th.join();
  };
  run(height_ + 1, [this](int begin, int end) { LabelNodes(begin, end); });
  run(height_, [=, this](int begin, int end) { ShadeRows(begin, end, camera_index, noise_key, grey); });
}

void BoardImager::LabelNodes(int node_row_begin, int node_row_end) {
  const int nw = width_ + 1;
  for (int j = node_row_begin; j < node_row_end; ++j) {
    for (int i = 0; i < nw; ++i) {
      const size_t n = static_cast<size_t>(j) * nw + i;
      const double xn = corner_rays_[2 * n], yn = corner_rays_[2 * n + 1];
      node_labels_[n] = std::isnan(xn) ? -1 : Label(xn, yn);
    }
  }
}

void BoardImager::ShadeRows(int row_begin, int row_end, int camera_index, uint64_t noise_key, unsigned char* grey) {
  const int nw = width_ + 1;
  const int s = options_.supersample;
  const float inv = 1.0f / static_cast<float>(s * s);
  const double sigma = options_.noise_stddev;
  for (int v = row_begin; v < row_end; ++v) {
    SplitMix64 rng(Mix(Mix(Mix(options_.seed, 0x5E2502ull + static_cast<uint64_t>(camera_index)), noise_key),
                       static_cast<uint64_t>(v)));
    double spare = 0;
    bool has_spare = false;
    for (int u = 0; u < width_; ++u) {
      const size_t n00 = static_cast<size_t>(v) * nw + u, n01 = n00 + 1, n10 = n00 + nw, n11 = n10 + 1;
      const int l = node_labels_[n00];
      float value;
      if (l == node_labels_[n01] && l == node_labels_[n10] && l == node_labels_[n11]) {
        value = Value(l);
      } else {
        const double* r00 = &corner_rays_[2 * n00];
        const double* r01 = &corner_rays_[2 * n01];
        const double* r10 = &corner_rays_[2 * n10];
        const double* r11 = &corner_rays_[2 * n11];
        const bool all_rays = !std::isnan(r00[0]) && !std::isnan(r01[0]) && !std::isnan(r10[0]) && !std::isnan(r11[0]);
        float sum = 0;
        for (int b = 0; b < s; ++b) {
          const double fy = (b + 0.5) / s;
          for (int a = 0; a < s; ++a) {
            const double fx = (a + 0.5) / s;
            if (!all_rays) {
              sum += background_value_;
              continue;
            }
            const double w00 = (1 - fx) * (1 - fy), w01 = fx * (1 - fy), w10 = (1 - fx) * fy, w11 = fx * fy;
            sum += SampleValue(w00 * r00[0] + w01 * r01[0] + w10 * r10[0] + w11 * r11[0],
                               w00 * r00[1] + w01 * r01[1] + w10 * r10[1] + w11 * r11[1]);
          }
        }
        value = sum * inv;
      }
      double out = value;
      if (sigma > 0) {
        // Box–Muller, both outputs used.
        if (has_spare) {
          out += sigma * spare;
          has_spare = false;
        } else {
          const double u1 = 1.0 - rng.Uniform(), u2 = rng.Uniform();
          const double radius = std::sqrt(-2.0 * std::log(u1));
          out += sigma * radius * std::cos(2 * M_PI * u2);
          spare = radius * std::sin(2 * M_PI * u2);
          has_spare = true;
        }
      }
      grey[static_cast<size_t>(v) * width_ + u] = static_cast<unsigned char>(std::clamp(std::lround(out), 0L, 255L));
    }
  }
}

Status RenderCalibrationFootage(const CameraRig& rig, const BoardLayout& board,
                                const CalibrationFootageOptions& options, const std::string& take_dir,
                                CalibrationFootageSummary* summary) {
  std::vector<Rigid3d> poses;
  MOCAP_RETURN_IF_ERROR(CalibrationBoardPoses(rig, board, options, &poses));
  const int frames = static_cast<int>(poses.size());
  const int n = static_cast<int>(rig.cameras.size());
  for (const Camera& cam : rig.cameras) {
    // The name becomes a file name.
    if (cam.name.find_first_of("/\\") != std::string::npos || cam.name == "." || cam.name == "..")
      return Status::Error("camera '" + cam.name + "': name cannot be a file name");
  }
  const fs::path root(take_dir), calib = root / "calibration", truth = root / "truth";
  std::error_code ec;
  fs::create_directories(calib, ec);
  if (!ec) fs::create_directories(truth, ec);
  if (ec) return Status::Error(Fail(take_dir, "", "cannot create folders: " + ec.message()));

  // Truth first: poses, and what each camera sees of each frame.
  nlohmann::ordered_json doc;
  doc["format"] = "mocap-board-poses";
  doc["frames"] = frames;
  doc["fps"] = options.fps;
  doc["coverage_frame_begin"] = options.poses_per_camera * n;
  doc["floor_frame_begin"] = frames - options.floor_frames;
  doc["world_from_board"] = nlohmann::json::array();
  std::vector<double> max_r2;
  for (const Camera& cam : rig.cameras) max_r2.push_back(MaxImageRadius2(cam));
  CalibrationFootageSummary sum;
  sum.frames = frames;
  sum.coverage_frame_begin = options.poses_per_camera * n;
  sum.floor_frame_begin = frames - options.floor_frames;
  sum.frames_board_whole.assign(n, 0);
  nlohmann::ordered_json in_view;
  std::vector<std::vector<int>> tags(n, std::vector<int>(frames));
  for (int f = 0; f < frames; ++f) {
    const Eigen::Quaterniond q = Canonical(poses[f].rotation);
    const Eigen::Vector3d& t = poses[f].translation;
    nlohmann::ordered_json entry;
    entry["frame"] = f;
    entry["on_floor"] = f >= sum.floor_frame_begin;
    entry["rotation_wxyz"] = {q.w(), q.x(), q.y(), q.z()};
    entry["translation_m"] = {t.x(), t.y(), t.z()};
    doc["world_from_board"].push_back(entry);
    for (int c = 0; c < n; ++c) {
      tags[c][f] = TagsInView(rig.cameras[c], max_r2[c], board, poses[f]);
      sum.frames_board_whole[c] += tags[c][f] == board.num_tags();
    }
  }
  for (int c = 0; c < n; ++c) in_view[rig.cameras[c].name] = tags[c];
  doc["tags_in_view"] = in_view;
  MOCAP_RETURN_IF_ERROR(WriteFileAtomic((truth / "board_poses.json").string(), doc.dump(1) + "\n"));
  MOCAP_RETURN_IF_ERROR(WriteBoardJson((root / "board.json").string(), board));

  const std::string tmp_tag = ".tmp-" + std::to_string(getpid());
  RemoveStaleTemporaries(calib.string());  // what a stopped earlier run left
  int done = 0;
  for (int c = 0; c < n; ++c) {
    const Camera& cam = rig.cameras[c];
    BoardImager imager;
    MOCAP_RETURN_IF_ERROR(imager.Create(cam, board, options));
    cv::Mat image(cam.height, cam.width, CV_8UC1);
    const fs::path final_path = options.png ? calib / cam.name : calib / (cam.name + ".mkv");
    // The container is chosen from the extension, so the temporary keeps ".mkv".
    const fs::path tmp_path = options.png ? calib / (cam.name + tmp_tag) : calib / (cam.name + tmp_tag + ".mkv");
    const std::string place = "calibration/" + final_path.filename().string();
    std::string error;
    try {
      cv::VideoWriter writer;
      if (options.png) {
        fs::remove_all(tmp_path, ec);
        fs::create_directories(tmp_path, ec);
        if (ec) error = "cannot create folder: " + ec.message();
      } else if (!writer.open(tmp_path.string(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc('F', 'F', 'V', '1'),
                              options.fps, cv::Size(cam.width, cam.height), false)) {
        error = "OpenCV cannot open an FFV1 Matroska writer";
      }
      for (int f = 0; f < frames && error.empty(); ++f) {
        imager.Render(poses[f], c, static_cast<uint64_t>(f), image.data);
        if (options.png) {
          std::vector<unsigned char> png;
          if (!cv::imencode(".png", image, png)) {
            error = "PNG encoding failed";
            break;
          }
          char name[32];
          std::snprintf(name, sizeof name, "%06d.png", f);
          const Status s = WriteFileAtomic((tmp_path / name).string(),
                                           std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
          if (!s.ok()) error = s.message();
        } else {
          writer.write(image);
        }
        if (options.progress) options.progress(++done, frames * n);
      }
      writer.release();
    } catch (const cv::Exception& e) {
      error = std::string("OpenCV: ") + e.what();
      std::replace(error.begin(), error.end(), '\n', ' ');
    }
    if (error.empty()) {
      if (options.png) fs::remove_all(final_path, ec);
      if (!ec) fs::rename(tmp_path, final_path, ec);
      if (ec) error = "cannot rename into place: " + ec.message();
    }
    if (!error.empty()) {
      fs::remove_all(tmp_path, ec);
      return Status::Error(Fail(take_dir, place, error));
    }
  }
  if (summary) *summary = sum;
  return Status::Ok();
}

}  // namespace mocap
