// Anonymous multi-view matching: per frame, the unlabelled 2D blobs of every
// camera of a calibrated rig -> unlabelled 3D points (capture/point_cloud.h).
// World frame, metres, Y up; pixels in OpenCV's convention, as detected
// (distorted).
//
// Per frame (MultiViewMatcher::Match):
//  1. Every blob is undistorted (Camera::Undistort, the exact inverse of the
//     Brown–Conrady model) into an ideal pinhole pixel u = K n. A blob the lens
//     model cannot invert is dropped (counted).
//  2. Seeds: for every camera pair (i, j) with centres apart, every blob a of i
//     and every blob b of j with |l_ab| <= epipolar_gate_px, where l_ab is the
//     distance of u_b to the epipolar line F_ij u_a in camera j's ideal pixels
//     (F_ij = K_j^-T [t]x R K_i^-1 of the relative pose j_from_i), and rays that
//     meet at an angle >= min_ray_angle_deg. A seed whose two blobs already
//     belong to one candidate is skipped (each true marker seeds once, not once
//     per pair).
//  3. Each seed is triangulated (midpoint of the two rays), must lie in front of
//     both cameras (and inside `volume` when it is not empty), and gathers
//     support: in every other camera the nearest blob within
//     reprojection_gate_px of its reprojection. Then a few rounds of a linear
//     least-squares triangulation over all its rays (rows scaled to pixels by
//     focal length / depth) and re-gathering, dropping the worst camera while
//     its residual exceeds the gate: a RANSAC over camera subsets seeded by
//     pairs, with support as the score. A point of four or more cameras also
//     drops a camera whose residual is above consistency_sigmas pixel sigmas
//     (0.55 px at the default pixel_noise_px) and above 3x
//     the RMS of its other cameras' (a neighbouring marker's blob inside the
//     2 px gate: on the demo take it pulled points by up to 3 mm); that camera
//     is not gathered again for the point.
//  4. Conflicts: a blob serves at most one point. Candidates are taken greedily,
//     most cameras first; among equals, one within continuity_radius_m of a
//     point of the previous Match call first, then (two-ray candidates) the
//     one nearest that point, else the smallest mean residual (two markers on
//     nearly one epipolar plane of two cameras also pair crosswise, into
//     points centimetres off with residuals as small). A candidate that lost a
//     blob to a better one is re-solved without it and re-queued while it keeps
//     enough cameras.
//  5. Acceptance: >= min_cameras cameras; or, for a point of 2..min_cameras-1
//     cameras, within continuity_radius_m of a point accepted in the previous
//     Match call (temporal continuity: a marker partly occluded keeps its track;
//     a two-ray ghost has no such predecessor, since it cannot start).
//  6. Each accepted point is refined with TriangulatePoint (capture/
//     triangulation.h: DLT with the lens model, Gauss–Newton on the distorted
//     reprojection error, covariance from the Jacobian with pixel_noise_px):
//     CloudPoint's reprojection_error_px is the mean over its cameras (distorted
//     pixels), uncertainty_m the worst-direction 1 sigma.
//
// Ghost blobs (reflections, other bright spots) that no >= min_cameras
// consensus explains are left unused; MatchingSummary counts them and the
// candidates rejected.
//
// Cost: about (pairs x blobs^2) epipolar tests plus (seeds x cameras x log
// blobs) support look-ups a frame; no allocation per frame once warm.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

#include "capture/point_cloud.h"
#include "data/camera_rig.h"
#include "data/status.h"

namespace mocap {

struct MatchingOptions {
  double epipolar_gate_px = 2.0;      // > 0, ideal pixels of the second camera
  double reprojection_gate_px = 2.0;  // > 0, per camera, ideal pixels
  // >= 0; 0 = off. A point of 4 or more cameras drops the one whose residual
  // is above consistency_sigmas * pixel_noise_px and above 3x the RMS of its
  // other cameras' (isotropic noise puts a residual there with p ~ 1e-6).
  double consistency_sigmas = 5.5;
  int min_cameras = 3;                // >= 2: cameras a new point needs
  double continuity_radius_m = 0.03;  // >= 0: a 2..min_cameras-1 camera point is kept this close to
                                      // a previous frame's point; 0 = never
  double min_ray_angle_deg = 2.0;     // [0, 90): seeds whose rays meet at a smaller angle are skipped
  double pixel_noise_px = 0.1;        // > 0, assumed centroid noise (1 sigma) for the covariance
  int refine_iterations = 5;          // >= 0, Gauss–Newton steps of the final refinement
  int max_blobs_per_camera = 4096;    // > 0: a frame with more fails (bounds the work)
  Eigen::AlignedBox3d volume;         // world, m; empty (the default) = unbounded
  int threads = 1;                    // >= 1, for MatchPointClouds (frames split in chunks)
  bool IsValid(std::string* error) const;
};

struct CameraMatchStats {
  int blobs = 0;  // given
  int used = 0;   // by an accepted point
  int undistort_failed = 0;
  double sum_squared_residual_px2 = 0;  // over used blobs, distorted pixels, after refinement
  double rms_px() const;
};

struct MatchingSummary {
  int frames = 0;
  int points = 0;                // accepted, all frames
  int points_by_continuity = 0;  // of those, kept by the continuity rule
  int seeds = 0;                 // pair seeds triangulated
  int candidates = 0;            // distinct candidates after support gathering
  int candidates_rejected = 0;   // never accepted: ghosts, mismatches, too few cameras
  int blobs = 0, blobs_unused = 0;
  std::vector<CameraMatchStats> cameras;  // per rig camera
  double mean_cameras_per_point() const;
  std::string OneLine() const;
  void Add(const MatchingSummary& other);  // sums (cameras by index)
};

// Per-camera blob centres of one frame: frame_blobs[c] are camera c's detected
// (distorted) pixel centres.
using FrameBlobs = std::vector<std::vector<Eigen::Vector2d>>;

class MultiViewMatcher {
 public:
  // Copies the rig; precomputes fundamental matrices. Fails on invalid options
  // or a rig that does not validate, has under 2 or over 64 cameras.
  Status Create(const CameraRig& rig, const MatchingOptions& options);
  const MatchingOptions& options() const { return options_; }

  // One frame. blobs.size() must equal the rig's camera count and every pixel
  // be finite (else a failed Status). *points is cleared first. blob_of_point,
  // when given, receives per point the blob index used in each camera (-1 =
  // none), indexed [point][camera]. Accumulates into summary().
  Status Match(const FrameBlobs& blobs, std::vector<CloudPoint>* points,
               std::vector<std::vector<int>>* blob_of_point = nullptr);
  // Forgets the previous frame (for continuity) — call between takes.
  void Reset() { previous_.clear(); }
  const MatchingSummary& summary() const { return summary_; }
  void ClearSummary();

 private:
  struct View {                  // one undistorted blob
    Eigen::Vector2d normalized;  // (x/z, y/z) of the ray in the camera
    Eigen::Vector2d ideal;       // K n, pixels
    Eigen::Vector3d ray;         // world direction, unit
    int blob;                    // index into the caller's blobs
  };
  struct Candidate {
    std::vector<int> view_of_camera;  // per camera, index into views_[c] or -1
    Eigen::Vector3d x;
    int num_cameras = 0;
    double mean_residual_px = 0;
    bool alive = true;
  };
  bool Solve(Candidate* c) const;                             // least squares over its views, drop outliers
  void Gather(const Eigen::Vector3d& x, Candidate* c) const;  // nearest blob per camera within the gate
  bool Project(int camera, const Eigen::Vector3d& x, Eigen::Vector2d* ideal) const;

  CameraRig rig_;
  MatchingOptions options_;
  bool created_ = false;
  std::vector<Eigen::Matrix<double, 3, 4>> cam_from_world_;  // [R | t]
  std::vector<Eigen::Vector3d> centre_;
  std::vector<Eigen::Matrix3d> fundamental_;  // [i * n + j]: x_j^T F x_i = 0 in ideal pixels
  // Scratch (reused).
  std::vector<std::vector<View>> views_;
  std::vector<std::vector<int>> by_x_;  // per camera, view indices sorted by ideal x
  std::vector<Candidate> candidates_;
  std::vector<std::vector<uint8_t>> used_;             // [camera][view]: taken by an accepted point
  std::vector<std::vector<std::vector<int>>> owners_;  // [camera][view]: candidate ids that use it
  std::vector<Eigen::Vector3d> previous_;              // accepted points of the previous frame
  MatchingSummary summary_;
};

// A whole sequence: frames[f] -> clouds->frames[f]. frame_rate > 0 and
// first_frame are copied into the sequence. Frames are matched in order (the
// continuity rule links each to the one before); with threads > 1 the frames
// are split in contiguous chunks, each chunk's first frame without a
// predecessor. Fails on the first frame that fails, naming it.
Status MatchPointClouds(const CameraRig& rig, const std::vector<FrameBlobs>& frames, double frame_rate, int first_frame,
                        const MatchingOptions& options, PointCloudSequence* clouds, MatchingSummary* summary = nullptr);

}  // namespace mocap
