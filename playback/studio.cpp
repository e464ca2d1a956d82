#include "playback/studio.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <future>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <sstream>
#include <thread>

#include "data/animation.h"
#include "data/board.h"
#include "data/c3d.h"
#include "data/camera_files.h"
#include "data/formats.h"
#include "data/gltf.h"
#include "data/io.h"
#include "data/joint_map.h"
#include "data/kinematics.h"
#include "data/model_files.h"
#include "data/procedural_body.h"
#include "data/rotation.h"
#include "playback/camera_view.h"
#include "playback/studio_board.h"

namespace mocap {
namespace fs = std::filesystem;
namespace {

// Counter-based random numbers: the value depends only on the key, never on
// the order of calls, so threads cannot change the bytes.
uint64_t Mix(uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}
uint64_t Key(uint64_t a, uint64_t b, uint64_t c = 0, uint64_t d = 0) { return Mix(Mix(Mix(Mix(a) ^ b) ^ c) ^ d); }
double Uniform(uint64_t key) { return (Mix(key) >> 11) * (1.0 / 9007199254740992.0); }  // [0, 1)
double Gaussian(uint64_t key) {
  const double u1 = 1.0 - Uniform(key), u2 = Uniform(key ^ 0x5851f42d4c957f2dull);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2 * M_PI * u2);
}
enum Stream : uint64_t { kCameras = 1, kJitter, kGhosts, kNoise, kNoiseShift };

// Squared distance between segments p0-p1 and q0-q1 (Ericson, Real-Time Collision Detection 5.1.9).
double SegmentSegmentDistance2(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, const Eigen::Vector3d& q0,
                               const Eigen::Vector3d& q1) {
  const Eigen::Vector3d d1 = p1 - p0, d2 = q1 - q0, r = p0 - q0;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  double s = 0, t = 0;
  if (a <= 1e-18 && e <= 1e-18) return r.squaredNorm();
  if (a <= 1e-18) {
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e <= 1e-18) {
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2), denom = a * e - b * b;
      s = denom > 1e-18 ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0) {
        t = 0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1) {
        t = 1;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  return (p0 + d1 * s - (q0 + d2 * t)).squaredNorm();
}

double PointSegmentDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double l2 = ab.squaredNorm();
  const double t = l2 > 0 ? std::clamp((p - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
  return (a + t * ab - p).norm();
}

std::string CameraFileName(const Camera& c) { return c.name; }

}  // namespace

bool StudioOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& e) {
    *error = e;
    return false;
  };
  if (motion_path.empty()) return fail("--motion: no motion file given");
  if (take_dir.empty()) return fail("--out: no take folder given");
  if (num_cameras < 1 || num_cameras > 64) return fail("--cameras: must be 1..64");
  if (width < 16 || height < 16 || width > 8192 || height > 8192) return fail("--size: each side must be 16..8192");
  if (!(fov_deg > 10 && fov_deg < 150)) return fail("field of view must be 10..150 degrees");
  if (!(fps >= 0 && fps <= 10000) || !std::isfinite(fps)) return fail("--fps: must be 0 (the motion's) or positive");
  if (!(seconds >= 0) || !std::isfinite(seconds)) return fail("--seconds: must be >= 0");
  if (!(marker_diameter > 0 && marker_diameter < 0.2)) return fail("--marker-diameter: must be in (0, 0.2) m");
  if (!(noise_px >= 0 && noise_px <= 10)) return fail("--noise: must be 0..10 px");
  if (!(sensor_noise >= 0 && sensor_noise <= 64)) return fail("--sensor-noise: must be 0..64 grey levels");
  if (ghosts < 0 || ghosts > 1000) return fail("--ghosts: must be 0..1000");
  if (!(exposure >= 0 && exposure <= 1)) return fail("--exposure: must be 0..1 s");
  if (supersample < 1 || supersample > 16) return fail("supersample must be 1..16");
  if (!(background >= 0 && peak > background && peak <= 255)) return fail("need 0 <= background < peak <= 255");
  if (threads < 0) return fail("threads must be >= 0");
  return true;
}

bool MarkerImageOptions::IsValid(std::string* error) const {
  if (!(marker_radius > 0) || supersample < 1 || supersample > 16 ||
      !(background >= 0 && peak > background && peak <= 255)) {
    *error = "marker image options: need radius > 0, supersample 1..16, 0 <= background < peak <= 255";
    return false;
  }
  return true;
}

// ---------------------------------------------------------------- cameras

Status PlaceStudioCameras(const Eigen::AlignedBox3d& volume, int num_cameras, int width, int height, double fov_deg,
                          uint64_t seed, CameraRig* rig) {
  if (volume.isEmpty() || !volume.min().allFinite() || !volume.max().allFinite())
    return Status::Error("studio: the capture volume is empty or not finite");
  if (num_cameras < 1 || width < 1 || height < 1) return Status::Error("studio: bad camera count or size");
  const Eigen::Vector3d centre = volume.center();
  // The image corner's squared normalised radius, against a 60-degree lens's.
  auto corner_r2 = [&](double fov) {
    const double x = std::tan(0.5 * fov * M_PI / 180.0), y = x * height / width;
    return x * x + y * y;
  };
  const double radial_scale = fov_deg == 60 ? 1.0 : corner_r2(60) / corner_r2(fov_deg);
  CameraRig out;
  for (int i = 0; i < num_cameras; ++i) {
    Camera c;
    char name[16];
    std::snprintf(name, sizeof name, "cam%02d", i + 1);
    c.name = name;
    c.width = width;
    c.height = height;
    auto u = [&](int k) { return Uniform(Key(seed, kCameras, i, k)); };
    const double f = 0.5 * width / std::tan(0.5 * fov_deg * M_PI / 180.0) * (0.98 + 0.04 * u(0));
    c.K << f, 0, 0.5 * (width - 1) + 16 * (u(1) - 0.5), 0, f, 0.5 * (height - 1) + 16 * (u(2) - 0.5), 0, 0, 1;
    // Radial terms scaled with the lens so that every field of view bends its
    // image corners as much as a 60-degree lens with k1 in [-0.1, 0.05] and
    // k2 in [-0.02, 0.02] does (a wide lens with those terms folds over).
    c.distortion = {(-0.1 + 0.15 * u(3)) * radial_scale, (-0.02 + 0.04 * u(4)) * radial_scale * radial_scale,
                    4e-4 * (u(5) - 0.5), 4e-4 * (u(6) - 0.5), 0.0};
    const double height_m = (num_cameras >= 6 ? (i % 2 ? 2.9 : 2.2) : 2.5) + std::max(0.0, centre.y() - 1.0);
    const double angle = 2 * M_PI * i / num_cameras + 0.3 * (u(7) - 0.5) / std::max(1, num_cameras / 4);
    const Eigen::Vector3d dir(std::sin(angle), 0, std::cos(angle));
    // Move out until every corner of the volume lands inside the image with a margin.
    bool fits = false;
    for (double d = 1.0; d < 200 && !fits; d *= 1.03) {
      const Eigen::Vector3d eye = centre + d * dir + Eigen::Vector3d(0, height_m - centre.y(), 0);
      c.cam_from_world = CamFromWorldLookAt(eye, centre);
      fits = true;
      for (int k = 0; k < 8 && fits; ++k) {
        const Eigen::Vector3d corner = volume.corner(static_cast<Eigen::AlignedBox3d::CornerType>(k));
        Eigen::Vector2d px;
        fits = c.Project(corner, &px) && px.x() > 0.04 * width && px.x() < 0.96 * width && px.y() > 0.04 * height &&
               px.y() < 0.96 * height && (c.cam_from_world * corner).z() > 0.5;
      }
    }
    if (!fits) return Status::Error("studio: the capture volume is too large to place cameras around");
    out.cameras.push_back(c);
  }
  MOCAP_RETURN_IF_ERROR(out.Validate());
  *rig = std::move(out);
  return Status::Ok();
}

double StudioMarkerPixels(const CameraRig& rig, const Eigen::AlignedBox3d& volume, double diameter,
                          std::string* camera) {
  std::vector<std::pair<double, std::string>> px;
  for (const Camera& cam : rig.cameras) {
    const double depth = (cam.cam_from_world * volume.center()).z();
    const double f = std::min(cam.K(0, 0), cam.K(1, 1));
    if (depth > 0 && f > 0) px.emplace_back(f * diameter / depth, cam.name);
  }
  if (px.empty()) return 0;
  std::nth_element(px.begin(), px.begin() + px.size() / 2, px.end());
  if (camera) *camera = px[px.size() / 2].second;
  return px[px.size() / 2].first;
}

bool UndistortPixel(const Camera& camera, const Eigen::Vector2d& pixel, Eigen::Vector2d* normalized) {
  return camera.Undistort(pixel, normalized);
}

// ---------------------------------------------------------------- resampling

Motion ResampleMotion(const Motion& motion, double rate, double seconds) {
  double duration = motion.duration();
  if (seconds > 0) duration = std::min(duration, seconds);
  const int frames = std::max(1, static_cast<int>(std::floor(duration * rate + 1e-9)) + 1);
  Motion out;
  out.frame_rate = rate;
  out.num_frames = frames;
  out.num_joints = motion.num_joints;
  out.rotations.resize(static_cast<size_t>(frames) * motion.num_joints);
  out.translations.resize(out.rotations.size());
  for (int f = 0; f < frames; ++f) {
    const double x = std::min(f / rate * motion.frame_rate, motion.num_frames - 1.0);
    const int a = static_cast<int>(std::floor(x)), b = std::min(a + 1, motion.num_frames - 1);
    const double t = x - a;
    for (int j = 0; j < motion.num_joints; ++j) {
      out.rotation(f, j) = Canonical(Slerp(motion.rotation(a, j), motion.rotation(b, j), t));
      out.translation(f, j) = (1 - t) * motion.translation(a, j) + t * motion.translation(b, j);
    }
  }
  return out;
}

MarkerTrajectories ResampleMarkers(const MarkerTrajectories& markers, double rate, double seconds) {
  double duration = markers.duration();
  if (seconds > 0) duration = std::min(duration, seconds);
  const int frames = std::max(1, static_cast<int>(std::floor(duration * rate + 1e-9)) + 1);
  MarkerTrajectories out;
  out.frame_rate = rate;
  out.labels = markers.labels;
  out.source_units = "m";
  out.source_up_axis = "Y";
  out.Resize(frames, markers.num_markers());
  for (int f = 0; f < frames; ++f) {
    const double x = std::min(f / rate * markers.frame_rate, markers.num_frames - 1.0);
    const int a = static_cast<int>(std::floor(x)), b = std::min(a + 1, markers.num_frames - 1);
    const double t = x - a;
    for (int m = 0; m < markers.num_markers(); ++m) {
      const bool va = markers.valid(a, m), vb = markers.valid(b, m);
      if (!va || (!vb && t > 0)) continue;
      out.positions[out.Index(f, m)] =
          t > 0 ? Eigen::Vector3d((1 - t) * markers.position(a, m) + t * markers.position(b, m))
                : markers.position(a, m);
      out.states[out.Index(f, m)] = SampleState::kMeasured;
    }
  }
  return out;
}

// ---------------------------------------------------------------- body

namespace {

double DefaultRadius(const std::string& name) {
  static const std::vector<std::pair<std::string, double>> table = {
      {"pelvis", 0.10},    {"spine", 0.10},     {"chest", 0.11},  {"neck", 0.05},   {"head", 0.085},
      {"clavicle", 0.045}, {"shoulder", 0.045}, {"elbow", 0.038}, {"wrist", 0.035}, {"hip", 0.07},
      {"knee", 0.05},      {"ankle", 0.04},     {"toe", 0.03}};
  for (const auto& [prefix, r] : table)
    if (name.rfind(prefix, 0) == 0) return r;
  return 0.04;
}

}  // namespace

void StudioBody::Capsules(const std::vector<Eigen::Quaterniond>& local_rotations,
                          const std::vector<Eigen::Vector3d>& local_translations, std::vector<Capsule>* out) const {
  const int n = augmented.num_joints();
  const int base = static_cast<int>(local_rotations.size());
  std::vector<Rigid3d> world(n);
  for (int j = 0; j < n; ++j) {
    const Joint& joint = augmented.joints[j];
    const Rigid3d local = j < base ? Rigid3d(local_rotations[j], local_translations[j])
                                   : Rigid3d(joint.rest_rotation, joint.rest_translation);
    world[j] = joint.parent < 0 ? local : world[joint.parent] * local;
  }
  out->clear();
  for (int k = 1; k < n; ++k) {
    const int j = augmented.joints[k].parent;
    if (augmented.joints[k].rest_translation.norm() < 0.005) continue;
    out->push_back({world[j].translation, world[k].translation, radius_by_joint[j]});
  }
}

Status BuildStudioBody(const Skeleton& skeleton, const MarkerSet& markers, double marker_radius, double clearance,
                       StudioBody* body) {
  MOCAP_RETURN_IF_ERROR(skeleton.Validate());
  StudioBody out;
  out.augmented = skeleton;
  // End joints, so the head, hands and toes have volume (leaves get no capsule otherwise).
  for (int j = 0; j < skeleton.num_joints(); ++j) {
    if (!skeleton.Children(j).empty()) continue;
    const std::string& name = skeleton.joints[j].name;
    Eigen::Vector3d offset = Eigen::Vector3d::Zero();
    if (name.rfind("head", 0) == 0)
      offset = Eigen::Vector3d(0, 0.13, 0.02);
    else if (name.rfind("wrist", 0) == 0)
      offset = skeleton.joints[j].rest_translation.normalized() * 0.08;
    else if (name.rfind("toe", 0) == 0)
      offset = Eigen::Vector3d(0, 0, 0.05);
    else
      continue;
    Joint end;
    end.name = name + "_end";
    end.parent = j;
    end.type = JointType::kFixed;
    end.rest_translation = offset;
    out.augmented.joints.push_back(end);
    out.end_of.push_back(j);
  }
  const int n = out.augmented.num_joints();
  out.radius_by_joint.assign(n, 0.0);
  for (int j = 0; j < n; ++j) out.radius_by_joint[j] = DefaultRadius(out.augmented.joints[j].name);
  std::vector<Rigid3d> rest;
  RestPose(out.augmented, &rest);
  std::vector<Eigen::Vector3d> marker_rest;
  for (const MarkerDef& m : markers.markers) {
    const int s = skeleton.FindJoint(m.segment);
    if (s < 0) return Status::Error("marker set: marker '" + m.name + "': unknown segment '" + m.segment + "'");
    marker_rest.push_back(rest[s] * m.offset);
  }
  for (int k = 1; k < n; ++k) {
    const int j = out.augmented.joints[k].parent;
    for (const Eigen::Vector3d& p : marker_rest) {
      const double room = PointSegmentDistance(p, rest[j].translation, rest[k].translation) - marker_radius - clearance;
      out.radius_by_joint[j] = std::min(out.radius_by_joint[j], std::max(0.01, room));
    }
  }
  *body = std::move(out);
  return Status::Ok();
}

Status StudioBodyMesh(const StudioBody& body, int num_skeleton_joints, SkinnedMesh* mesh) {
  ProceduralBodyOptions options;
  options.radius_by_joint = body.radius_by_joint;
  options.blend = 0;  // rigid capsules: exactly the occluders the images were rendered with
  options.color = {0.25f, 0.25f, 0.28f, 1.0f};
  SkinnedMesh m;
  MOCAP_RETURN_IF_ERROR(BuildProceduralBody(body.augmented, options, &m));
  // Appended end joints are rigid on their parents: bind to those instead.
  for (auto& jw : m.joints)
    for (auto& j : jw)
      if (j >= num_skeleton_joints) j = static_cast<uint16_t>(body.end_of[j - num_skeleton_joints]);
  m.inverse_bind.resize(num_skeleton_joints);
  *mesh = std::move(m);
  return Status::Ok();
}

// ---------------------------------------------------------------- imaging

Status MarkerImager::Create(const Camera& camera, const MarkerImageOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) return Status::Error(error);
  CameraRig one;
  one.cameras.push_back(camera);
  MOCAP_RETURN_IF_ERROR(one.Validate());
  camera_ = camera;
  options_ = options;
  R_ = camera.cam_from_world.rotation.toRotationMatrix();
  t_ = camera.cam_from_world.translation;
  return Status::Ok();
}

void MarkerImager::Integrate(const std::vector<Eigen::Vector3d>& positions, int m,
                             const std::vector<Capsule>& occluders, const Eigen::Vector2d& jitter, double weight,
                             bool accumulate, double* visible_hits, double* all_hits) {
  const double r = options_.marker_radius;
  const Eigen::Vector3d& pw = positions[m];
  if (!pw.allFinite()) return;
  const Eigen::Vector3d c = R_ * pw + t_;
  if (c.z() < r + 0.01) return;
  Eigen::Vector2d centre_px;
  if (!camera_.Project(pw, &centre_px)) return;
  centre_px += jitter;
  const double f = std::max(camera_.K(0, 0), camera_.K(1, 1));
  const double reach = 1.5 * f * r / (c.z() - r) + 2.0;
  const int x0 = static_cast<int>(std::floor(centre_px.x() - reach)),
            x1 = static_cast<int>(std::ceil(centre_px.x() + reach));
  const int y0 = static_cast<int>(std::floor(centre_px.y() - reach)),
            y1 = static_cast<int>(std::ceil(centre_px.y() + reach));
  if (x1 < -1 || y1 < -1 || x0 > camera_.width || y0 > camera_.height || x1 - x0 > 4096 || y1 - y0 > 4096) return;

  // Occluders that can cross the line of sight to this marker.
  near_markers_.clear();
  for (int k = 0; k < static_cast<int>(positions.size()); ++k) {
    if (k == m || !positions[k].allFinite()) continue;
    const Eigen::Vector3d ck = R_ * positions[k] + t_;
    if (ck.norm() > c.norm() + r) continue;
    if (PointSegmentDistance(ck, Eigen::Vector3d::Zero(), c) < 2.0 * r + 1e-4) near_markers_.push_back(k);
  }
  centres_cam_.resize(near_markers_.size());
  for (size_t i = 0; i < near_markers_.size(); ++i) centres_cam_[i] = R_ * positions[near_markers_[i]] + t_;
  // A marker is solid and sits on the skin: no capsule passes through it. A
  // capsule that would (a bent toe under a foot marker, a flexed hand under a
  // wrist marker; the body's radii keep clear of the markers only at rest) is
  // thinned, for this marker, until it touches the marker's sphere: it still
  // hides the marker from behind the limb but never swallows part of it.
  near_capsules_.clear();
  near_radii_.clear();
  for (const Capsule& cap : occluders) {
    const Eigen::Vector3d a = R_ * cap.a + t_, b = R_ * cap.b + t_;
    const double radius = std::min(cap.radius, std::max(0.0, PointSegmentDistance(c, a, b) - r));
    const double reach3 = radius + r + 1e-4;
    if (radius > 0 && SegmentSegmentDistance2(Eigen::Vector3d::Zero(), c, a, b) < reach3 * reach3) {
      near_capsules_.push_back({a, b});
      near_radii_.push_back(radius);
    }
  }

  // Pixel corners -> undistorted normalized rays.
  const int gw = x1 - x0 + 2, gh = y1 - y0 + 2;
  corners_.resize(static_cast<size_t>(gw) * gh);
  for (int gy = 0; gy < gh; ++gy)
    for (int gx = 0; gx < gw; ++gx) {
      Eigen::Vector2d n;
      const Eigen::Vector2d corner(x0 + gx - 0.5 - jitter.x(), y0 + gy - 0.5 - jitter.y());
      if (!UndistortPixel(camera_, corner, &n)) n = Eigen::Vector2d::Constant(NAN);
      corners_[static_cast<size_t>(gy) * gw + gx] = n;
    }
  const int s = options_.supersample;
  const double inv_s = 1.0 / s;
  const double cc = c.squaredNorm() - r * r;
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x) {
      const Eigen::Vector2d& n00 = corners_[static_cast<size_t>(y - y0) * gw + (x - x0)];
      const Eigen::Vector2d& n10 = corners_[static_cast<size_t>(y - y0) * gw + (x - x0 + 1)];
      const Eigen::Vector2d& n01 = corners_[static_cast<size_t>(y - y0 + 1) * gw + (x - x0)];
      const Eigen::Vector2d& n11 = corners_[static_cast<size_t>(y - y0 + 1) * gw + (x - x0 + 1)];
      if (!n00.allFinite() || !n10.allFinite() || !n01.allFinite() || !n11.allFinite()) continue;
      const bool inside = x >= 0 && y >= 0 && x < camera_.width && y < camera_.height;
      int vis = 0, all = 0;
      for (int b = 0; b < s; ++b) {
        const double fy = (b + 0.5) * inv_s;
        const Eigen::Vector2d left = (1 - fy) * n00 + fy * n01, right = (1 - fy) * n10 + fy * n11;
        for (int a = 0; a < s; ++a) {
          const double fx = (a + 0.5) * inv_s;
          const Eigen::Vector3d d((1 - fx) * left.x() + fx * right.x(), (1 - fx) * left.y() + fx * right.y(), 1.0);
          const double dd = d.squaredNorm(), dc = d.dot(c);
          const double disc = dc * dc - dd * cc;
          if (disc < 0) continue;
          ++all;
          if (!inside) continue;
          const double t_hit = (dc - std::sqrt(disc)) / dd;
          const Eigen::Vector3d hit = t_hit * d;
          bool hidden = false;
          for (size_t i = 0; i < near_markers_.size() && !hidden; ++i) {
            const Eigen::Vector3d& ck = centres_cam_[i];
            const double dk = d.dot(ck), disc_k = dk * dk - dd * (ck.squaredNorm() - r * r);
            hidden = disc_k >= 0 && (dk - std::sqrt(disc_k)) / dd < t_hit;
          }
          for (size_t i = 0; i < near_capsules_.size() && !hidden; ++i)
            hidden = SegmentSegmentDistance2(Eigen::Vector3d::Zero(), hit, near_capsules_[i].first,
                                             near_capsules_[i].second) < near_radii_[i] * near_radii_[i];
          if (!hidden) ++vis;
        }
      }
      *all_hits += all;
      *visible_hits += vis;
      if (accumulate && vis > 0) {
        const int px = x - px0_, py = y - py0_;
        if (px >= 0 && py >= 0 && px < pw_ && py < ph_) patch_[static_cast<size_t>(py) * pw_ + px] += weight * vis;
      }
    }
}

void MarkerImager::Render(const std::vector<std::vector<Eigen::Vector3d>>& positions,
                          const std::vector<Eigen::Vector3d>& truth_positions, const std::vector<Capsule>& occluders,
                          const std::vector<Eigen::Vector2d>& jitter_px, unsigned char* grey,
                          std::vector<MarkerView>* views) {
  const int num = static_cast<int>(truth_positions.size());
  views->assign(num, MarkerView{});
  const int s = options_.supersample;
  const double r = options_.marker_radius;
  const double f = std::max(camera_.K(0, 0), camera_.K(1, 1));
  const bool same = positions.size() == 1 && jitter_px.empty();
  for (int m = 0; m < num; ++m) {
    MarkerView& view = (*views)[m];
    const Eigen::Vector3d& p = truth_positions[m];
    if (!p.allFinite() || !camera_.Project(p, &view.pixel)) {
      view.pixel = Eigen::Vector2d::Constant(NAN);
      continue;
    }
    // The patch box: the union over blur samples (and jitter) of each disc's reach.
    int bx0 = 1 << 30, by0 = 1 << 30, bx1 = -(1 << 30), by1 = -(1 << 30);
    for (const auto& sample : positions) {
      const Eigen::Vector3d& q = sample[m];
      Eigen::Vector2d px;
      if (!q.allFinite() || !camera_.Project(q, &px)) continue;
      const double z = (R_ * q + t_).z();
      if (z < r + 0.01) continue;
      if (!jitter_px.empty()) px += jitter_px[m];
      const double reach = 1.5 * f * r / (z - r) + 2.0;
      bx0 = std::min(bx0, static_cast<int>(std::floor(px.x() - reach)));
      by0 = std::min(by0, static_cast<int>(std::floor(px.y() - reach)));
      bx1 = std::max(bx1, static_cast<int>(std::ceil(px.x() + reach)));
      by1 = std::max(by1, static_cast<int>(std::ceil(px.y() + reach)));
    }
    bx0 = std::max(bx0, 0);
    by0 = std::max(by0, 0);
    bx1 = std::min(bx1, camera_.width - 1);
    by1 = std::min(by1, camera_.height - 1);
    const bool drawable = bx1 >= bx0 && by1 >= by0 && bx1 - bx0 < 4096 && by1 - by0 < 4096;
    if (drawable) {
      px0_ = bx0;
      py0_ = by0;
      pw_ = bx1 - bx0 + 1;
      ph_ = by1 - by0 + 1;
      patch_.assign(static_cast<size_t>(pw_) * ph_, 0.0f);
    } else {
      pw_ = ph_ = 0;
    }
    const double weight = 1.0 / (static_cast<double>(s) * s * positions.size());
    double vis = 0, all = 0;
    if (same) {
      Integrate(truth_positions, m, occluders, Eigen::Vector2d::Zero(), weight, drawable, &vis, &all);
    } else {
      Integrate(truth_positions, m, occluders, Eigen::Vector2d::Zero(), weight, false, &vis, &all);
      if (drawable) {
        double v2 = 0, a2 = 0;
        for (const auto& sample : positions)
          Integrate(sample, m, occluders, jitter_px.empty() ? Eigen::Vector2d::Zero() : jitter_px[m], weight, true, &v2,
                    &a2);
      }
    }
    view.visible_fraction = all > 0 ? vis / all : 0.0;
    view.visible = view.visible_fraction >= 0.5;
    if (!drawable) continue;
    const double gain = options_.peak - options_.background;
    for (int y = 0; y < ph_; ++y)
      for (int x = 0; x < pw_; ++x) {
        const float cov = patch_[static_cast<size_t>(y) * pw_ + x];
        if (cov <= 0) continue;
        unsigned char& g = grey[static_cast<size_t>(py0_ + y) * camera_.width + (px0_ + x)];
        g = static_cast<unsigned char>(std::min(255.0, g + std::round(gain * std::min(1.0f, cov))));
      }
  }
}

// ---------------------------------------------------------------- the take

namespace {

struct TakeData {
  CameraRig rig;
  MarkerTrajectories truth;                     // world, m
  std::vector<std::vector<Capsule>> occluders;  // per frame
  bool has_body = false;
  Skeleton skeleton;
  MarkerSet marker_set;
  Motion motion;
  StudioBody body;
  double marker_diameter = 0;  // m, as rendered
};

Status LoadTake(const StudioOptions& o, TakeData* take) {
  const FileKind kind = KindOfFile(o.motion_path);
  if (kind == FileKind::kMarkers) {
    MarkerTrajectories raw;
    MOCAP_RETURN_IF_ERROR(ReadMarkerFile(o.motion_path, &raw));
    if (raw.num_frames < 1 || raw.num_markers() < 1) return FileError(o.motion_path, "", "no markers to render");
    take->truth = ResampleMarkers(raw, o.fps > 0 ? o.fps : raw.frame_rate, o.seconds);
    take->occluders.assign(take->truth.num_frames, {});
    return Status::Ok();
  }
  if (kind != FileKind::kAnimation)
    return FileError(o.motion_path, "", "not a motion file (expected .bvh .glb .gltf .c3d .trc)");
  Animation anim;
  MOCAP_RETURN_IF_ERROR(ReadAnimationFile(o.motion_path, &anim));
  MOCAP_RETURN_IF_ERROR(LoadBuiltinSkeleton(&take->skeleton));
  if (o.markerset_path.empty()) {
    MOCAP_RETURN_IF_ERROR(LoadBuiltinMarkerSet(take->skeleton, &take->marker_set));
  } else {
    MOCAP_RETURN_IF_ERROR(ReadMarkerSetJson(o.markerset_path, take->skeleton, &take->marker_set));
  }
  JointMap map;
  Status mapped = MapJointsByName(anim.skeleton, take->skeleton, &map);
  if (!mapped.ok()) return FileError(o.motion_path, "skeleton", mapped.message());
  Motion driven;
  Status drive = DriveSkeleton(anim.skeleton, anim.motion, take->skeleton, map, &driven);
  if (!drive.ok()) return FileError(o.motion_path, "motion", drive.message());
  take->motion = ResampleMotion(driven, o.fps > 0 ? o.fps : driven.frame_rate, o.seconds);
  take->has_body = true;

  const Motion& mo = take->motion;
  MarkerTrajectories& t = take->truth;
  t.frame_rate = mo.frame_rate;
  t.source_units = "m";
  t.source_up_axis = "Y";
  for (const MarkerDef& m : take->marker_set.markers) t.labels.push_back(m.name);
  t.Resize(mo.num_frames, static_cast<int>(t.labels.size()));
  std::vector<int> segment;
  for (const MarkerDef& m : take->marker_set.markers) segment.push_back(take->skeleton.FindJoint(m.segment));
  std::vector<Rigid3d> world;
  for (int f = 0; f < mo.num_frames; ++f) {
    ForwardKinematics(take->skeleton, mo, f, &world);
    for (int m = 0; m < t.num_markers(); ++m) {
      t.positions[t.Index(f, m)] = world[segment[m]] * take->marker_set.markers[m].offset;
      t.states[t.Index(f, m)] = SampleState::kMeasured;
    }
  }
  return Status::Ok();
}

// The body's capsules (thinned round markers of `marker_radius`) and the
// occluders of every frame; a marker-only take has none.
Status BuildOccluders(double marker_radius, TakeData* take) {
  if (!take->has_body) return Status::Ok();
  MOCAP_RETURN_IF_ERROR(BuildStudioBody(take->skeleton, take->marker_set, marker_radius, 0.003, &take->body));
  const Motion& mo = take->motion;
  take->occluders.assign(mo.num_frames, {});
  std::vector<Eigen::Quaterniond> rot(mo.num_joints);
  std::vector<Eigen::Vector3d> tra(mo.num_joints);
  for (int f = 0; f < mo.num_frames; ++f) {
    for (int j = 0; j < mo.num_joints; ++j) rot[j] = mo.rotation(f, j), tra[j] = mo.translation(f, j);
    take->body.Capsules(rot, tra, &take->occluders[f]);
  }
  return Status::Ok();
}

Eigen::AlignedBox3d CaptureVolume(const MarkerTrajectories& t, const BoardLayout& board) {
  Eigen::AlignedBox3d box;
  for (size_t i = 0; i < t.positions.size(); ++i)
    if (t.states[i] != SampleState::kMissing) box.extend(t.positions[i]);
  if (box.isEmpty()) return box;
  box.min() -= Eigen::Vector3d(0.25, 0, 0.25);
  box.max() += Eigen::Vector3d(0.25, 0.15, 0.25);
  box.min().y() = std::min(0.0, box.min().y());
  // The calibration board lies on the floor at the world origin for the frames
  // that define the world: every camera must see it there too.
  box.extend(Eigen::Vector3d(-0.1, 0, -0.1));
  box.extend(Eigen::Vector3d(board.width() + 0.1, 0, board.height() + 0.1));
  return box;
}

std::string FormatCsvNumber(double v) {
  if (!std::isfinite(v)) return "nan";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6f", v);
  return buf;
}

// Renders every frame of one camera into its video (or PNG folder) under tmp_dir, and its CSV text.
Status RenderCamera(const StudioOptions& o, const TakeData& take, int cam, const std::string& tmp_dir,
                    std::atomic<int>* done, std::string* csv, double* visible_sum) {
  const Camera& camera = take.rig.cameras[cam];
  MarkerImager imager;
  MarkerImageOptions mo;
  mo.marker_radius = 0.5 * take.marker_diameter;
  mo.supersample = o.supersample;
  mo.background = o.background;
  mo.peak = o.peak;
  MOCAP_RETURN_IF_ERROR(imager.Create(camera, mo));
  const int w = camera.width, h = camera.height;
  const size_t pixels = static_cast<size_t>(w) * h;

  // Background with the camera's static ghost reflections.
  std::vector<unsigned char> background(pixels, static_cast<unsigned char>(std::lround(o.background)));
  for (int g = 0; g < o.ghosts; ++g) {
    auto u = [&](int k) { return Uniform(Key(o.seed, kGhosts, cam * 1000 + g, k)); };
    const double gx = u(0) * (w - 1), gy = u(1) * (h - 1), gr = 0.8 + 1.2 * u(2), amp = 80 + 140 * u(3);
    for (int y = std::max(0, static_cast<int>(gy - gr - 1)); y <= std::min(h - 1, static_cast<int>(gy + gr + 1)); ++y)
      for (int x = std::max(0, static_cast<int>(gx - gr - 1)); x <= std::min(w - 1, static_cast<int>(gx + gr + 1));
           ++x) {
        int hits = 0;
        for (int b = 0; b < 8; ++b)
          for (int a = 0; a < 8; ++a) {
            const double sx = x - 0.5 + (a + 0.5) / 8 - gx, sy = y - 0.5 + (b + 0.5) / 8 - gy;
            hits += sx * sx + sy * sy <= gr * gr;
          }
        unsigned char& p = background[static_cast<size_t>(y) * w + x];
        p = static_cast<unsigned char>(std::min(255.0, p + std::round(amp * hits / 64.0)));
      }
  }
  std::vector<int8_t> noise;
  if (o.sensor_noise > 0) {
    noise.resize(pixels);
    for (size_t i = 0; i < pixels; ++i)
      noise[i] = static_cast<int8_t>(
          std::clamp(std::lround(o.sensor_noise * Gaussian(Key(o.seed, kNoise, cam, i))), -127l, 127l));
  }

  cv::VideoWriter writer;
  const std::string base = tmp_dir + "/" + CameraFileName(camera);
  try {
    if (o.png) {
      fs::create_directories(base);
    } else {
      const double fps = take.truth.frame_rate;
      if (!writer.open(base + ".mkv", cv::CAP_FFMPEG, cv::VideoWriter::fourcc('F', 'F', 'V', '1'), fps, cv::Size(w, h),
                       false))
        return Status::Error(base + ".mkv: OpenCV/FFmpeg cannot open an FFV1 writer");
    }
  } catch (const std::exception& e) {
    return Status::Error(base + ": " + e.what());
  }

  const MarkerTrajectories& truth = take.truth;
  const int num = truth.num_markers();
  cv::Mat image(h, w, CV_8UC1);
  std::vector<std::vector<Eigen::Vector3d>> samples;
  std::vector<Eigen::Vector3d> now(num);
  std::vector<Eigen::Vector2d> jitter;
  std::vector<MarkerView> views;
  const int blur = o.exposure > 0 ? 5 : 1;
  std::ostringstream out;
  out << "frame,label,x,y,visible,visible_fraction\n";
  for (int f = 0; f < truth.num_frames; ++f) {
    for (int m = 0; m < num; ++m) now[m] = truth.position(f, m);
    samples.assign(blur, now);
    if (blur > 1) {
      for (int b = 0; b < blur; ++b) {
        const double x =
            std::clamp(f + o.exposure * truth.frame_rate * (b / (blur - 1.0) - 0.5), 0.0, truth.num_frames - 1.0);
        const int a = static_cast<int>(std::floor(x)), c = std::min(a + 1, truth.num_frames - 1);
        const double t = x - a;
        for (int m = 0; m < num; ++m)
          samples[b][m] = truth.valid(a, m) && truth.valid(c, m)
                              ? Eigen::Vector3d((1 - t) * truth.position(a, m) + t * truth.position(c, m))
                              : now[m];
      }
    }
    jitter.clear();
    if (o.noise_px > 0) {
      jitter.resize(num);
      for (int m = 0; m < num; ++m)
        jitter[m] = o.noise_px * Eigen::Vector2d(Gaussian(Key(o.seed, kJitter, cam, f * 4096ull + m * 2)),
                                                 Gaussian(Key(o.seed, kJitter, cam, f * 4096ull + m * 2 + 1)));
    }
    std::memcpy(image.data, background.data(), pixels);
    imager.Render(samples, now, take.occluders[f], jitter, image.data, &views);
    if (!noise.empty()) {
      const size_t shift = static_cast<size_t>(Mix(Key(o.seed, kNoiseShift, cam, f)) % pixels);
      unsigned char* p = image.data;
      for (size_t i = 0; i < pixels; ++i) {
        const int v = p[i] + noise[(i + shift) % pixels];
        p[i] = static_cast<unsigned char>(std::clamp(v, 0, 255));
      }
    }
    try {
      if (o.png) {
        char name[32];
        std::snprintf(name, sizeof name, "/%06d.png", f);
        if (!cv::imwrite(base + name, image)) return Status::Error(base + name + ": cannot write the PNG");
      } else {
        writer.write(image);
      }
    } catch (const std::exception& e) {
      return Status::Error(base + ": frame " + std::to_string(f) + ": " + e.what());
    }
    for (int m = 0; m < num; ++m) {
      const MarkerView& v = views[m];
      out << f << ',' << truth.labels[m] << ',' << FormatCsvNumber(v.pixel.x()) << ',' << FormatCsvNumber(v.pixel.y())
          << ',' << (v.visible ? 1 : 0) << ',' << FormatCsvNumber(v.visible_fraction) << '\n';
      *visible_sum += v.visible ? 1 : 0;
    }
    done->fetch_add(1);
  }
  try {
    writer.release();
  } catch (const std::exception& e) {
    return Status::Error(base + ".mkv: " + e.what());
  }
  *csv = out.str();
  return Status::Ok();
}

// Moves `from` onto `to`, replacing what is there.
Status MoveInto(const std::string& from, const std::string& to) {
  std::error_code ec;
  fs::remove_all(to, ec);
  fs::rename(from, to, ec);
  if (ec) return Status::Error(to + ": cannot move the rendered output into place: " + ec.message());
  return Status::Ok();
}

}  // namespace

Status RenderStudioTake(const StudioOptions& options, const StudioProgress& progress, StudioSummary* summary) {
  std::string error;
  if (!options.IsValid(&error)) return Status::Error(error);
  TakeData take;
  MOCAP_RETURN_IF_ERROR(LoadTake(options, &take));
  // Cameras round the volume (which holds the built-in board's place on the
  // floor, so they see the world's origin), then the board they can read (a
  // larger one for low-resolution or distant cameras: it lies on the floor
  // from the same corner, its far side may leave some images), then markers
  // they can see.
  std::vector<std::string> notes;
  const Eigen::AlignedBox3d volume = CaptureVolume(take.truth, DefaultBoard());
  if (volume.isEmpty()) return FileError(options.motion_path, "", "no marker position to frame the cameras on");
  MOCAP_RETURN_IF_ERROR(PlaceStudioCameras(volume, options.num_cameras, options.width, options.height, options.fov_deg,
                                           options.seed, &take.rig));
  const BoardLayout board = StudioBoardFor(take.rig, volume.center(), &notes);
  const double marker_diameter = options.marker_diameter;
  std::string median_camera;
  const double marker_px = StudioMarkerPixels(take.rig, volume, marker_diameter, &median_camera);
  if (marker_px < kMinMarkerPixels) {
    char text[320];
    std::snprintf(text, sizeof(text),
                  "markers of %.0f mm span %.1f px at the volume's centre in the median camera (%s), under %.0f px; "
                  "kept as asked: larger ones merge where the marker set packs them (the wrist), which costs more "
                  "than small blobs do (docs/STATUS.md); --marker-diameter to choose",
                  1000 * marker_diameter, marker_px, median_camera.c_str(), kMinMarkerPixels);
    notes.push_back(text);
  }
  take.marker_diameter = marker_diameter;
  MOCAP_RETURN_IF_ERROR(BuildOccluders(0.5 * marker_diameter, &take));

  const std::string dir = options.take_dir;
  const std::string tmp = dir + "/.studio-tmp-" + std::to_string(::getpid());
  std::error_code ec;
  for (const std::string& d : {dir, dir + "/truth", dir + "/truth/points2d", dir + "/videos", tmp}) {
    fs::create_directories(d, ec);
    if (ec) return Status::Error(d + ": cannot create the folder: " + ec.message());
  }
  RemoveStaleTemporaries(dir);  // what a stopped earlier run left
  auto cleanup = [&]() { fs::remove_all(tmp, ec); };

  // Truth that does not depend on the images.
  Status st = WriteCameraRig(dir + "/truth/cameras.yaml", take.rig);
  if (st.ok()) st = WriteC3d(dir + "/truth/markers.c3d", take.truth);
  if (st.ok() && take.has_body) {
    st = WriteFileAtomic(dir + "/markerset.json", SerializeMarkerSetJson(take.marker_set));
    if (st.ok()) st = WriteFileAtomic(dir + "/truth/skeleton.json", SerializeSkeletonJson(take.skeleton));
    Animation anim;
    anim.name = "studio truth";
    anim.skeleton = take.skeleton;
    anim.motion = take.motion;
    anim.meshes.emplace_back();
    if (st.ok()) st = StudioBodyMesh(take.body, take.skeleton.num_joints(), &anim.meshes[0]);
    if (st.ok()) st = WriteGltf(dir + "/truth/motion.glb", anim);
  }
  if (!st.ok()) {
    cleanup();
    return st;
  }

  // Marker footage: cameras in parallel, each thread owning whole cameras.
  const int cams = static_cast<int>(take.rig.cameras.size());
  const int total = cams * take.truth.num_frames;
  int threads =
      options.threads > 0 ? options.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  threads = std::min(threads, cams);
  std::vector<std::string> csv(cams);
  std::vector<double> visible(cams, 0.0);
  std::vector<Status> results(cams);
  std::atomic<int> done{0}, next{0};
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<std::thread> pool;
  for (int w = 0; w < threads; ++w)
    pool.emplace_back([&]() {
      for (int c = next.fetch_add(1); c < cams; c = next.fetch_add(1))
        results[c] = RenderCamera(options, take, c, tmp, &done, &csv[c], &visible[c]);
    });
  if (progress) {
    // Every worker's last fetch_add leaves next at cams + threads, also after a failure.
    while (done.load() < total && next.load() < cams + threads) {
      progress("markers", done.load(), total);
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
  }
  for (auto& t : pool) t.join();
  if (progress) progress("markers", done.load(), total);
  const double render_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  for (int c = 0; c < cams; ++c)
    if (!results[c].ok()) {
      cleanup();
      return results[c];
    }
  for (int c = 0; c < cams && st.ok(); ++c) {
    const std::string name = take.rig.cameras[c].name;
    st = WriteFileAtomic(dir + "/truth/points2d/" + name + ".csv", csv[c]);
    if (st.ok())
      st = options.png ? MoveInto(tmp + "/" + name, dir + "/videos/" + name)
                       : MoveInto(tmp + "/" + name + ".mkv", dir + "/videos/" + name + ".mkv");
  }
  cleanup();
  if (!st.ok()) return st;

  // AprilTag calibration footage (playback/studio_board.h).
  double calibration_seconds = 0;
  if (options.calibration) {
    const auto c0 = std::chrono::steady_clock::now();
    CalibrationFootageOptions cal;
    cal.seed = options.seed;
    cal.png = options.png;
    cal.threads = options.threads;
    if (progress) cal.progress = [&](int d, int t) { progress("calibration", d, t); };
    MOCAP_RETURN_IF_ERROR(RenderCalibrationFootage(take.rig, board, cal, dir));
    calibration_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - c0).count();
  }

  if (summary) {
    summary->frames = take.truth.num_frames;
    summary->cameras = cams;
    summary->fps = take.truth.frame_rate;
    double vis = 0;
    for (double v : visible) vis += v;
    int valid = 0;
    for (auto s : take.truth.states) valid += s != SampleState::kMissing;
    summary->visible_fraction = valid > 0 ? vis / (static_cast<double>(valid) * cams) : 0.0;
    summary->render_seconds = render_seconds;
    summary->calibration_seconds = calibration_seconds;
    summary->marker_diameter = marker_diameter;
    summary->board = board;
    summary->notes = notes;
  }
  return Status::Ok();
}

}  // namespace mocap
