// Robust triangulation of labelled 2D observations from N calibrated cameras.
//
// One point: likelihood-weighted DLT. For every camera i that sees the point at
// pixel (u, v) with weight w (a detector's likelihood, 1 for markers) and whose
// projection matrix is P = K [R | t] (R, t = cam_from_world; world in metres,
// Y up), the rows w * (P_0 - u P_2) and w * (P_1 - v P_2) go into A; the point
// is the right singular vector of A with the smallest singular value,
// dehomogenised. The rows stay in pixel units, as Pose2Sim builds them, so a
// camera's influence is its weight times its focal length.
//
// Distortion: with use_distortion = false the cameras are taken as pure
// pinholes (the distortion coefficients are ignored in the DLT and in the
// reprojection): Pose2Sim's `undistort_points = false`, which is what produced
// its demo TRC. With use_distortion = true each pixel is first undistorted
// (the exact inverse of Camera::Project's Brown–Conrady model, by fixed-point
// iteration) into an ideal pinhole pixel, and reprojection uses Camera::Project.
//
// Robustness (Pose2Sim's rule): the reprojection error of a solution is the
// mean, over the cameras used, of the pixel distance between observation and
// reprojection (unweighted). While it exceeds max_reprojection_error_px and
// more than min_cameras remain, one more camera is dropped: kAllSubsets tries
// every subset with one camera fewer than the last level (Pose2Sim's
// itertools.combinations search), kGreedy only drops one camera from the best
// set so far. A point behind a camera it uses scores an infinite error. Still
// above the threshold with min_cameras left: the point fails.
//
// Then optionally a few Gauss–Newton steps on the weighted squared reprojection
// error (same camera model), and an uncertainty: covariance = sigma^2 (J^T J)^-1
// with J the 2n x 3 Jacobian of the used reprojections (pixels per metre) and
// sigma = pixel_noise_px, an assumed isotropic 2D noise.
//
// Adding a camera model: Camera::Project (data/camera_rig.cpp), the undistortion
// and Jacobian in capture/triangulation.cpp, tests in tests/capture/triangulation_test.cpp.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "capture/points2d.h"
#include "data/camera_rig.h"
#include "data/marker_trajectories.h"
#include "data/status.h"

namespace mocap {

struct TriangulationOptions {
  enum class Search { kAllSubsets, kGreedy };
  bool use_distortion = false;            // false = Pose2Sim's undistort_points false (see above)
  double max_reprojection_error_px = 15;  // mean over the used cameras, > 0
  int min_cameras = 2;                    // >= 2
  Search search = Search::kAllSubsets;    // kAllSubsets falls back to kGreedy above 12 cameras
  int refine_iterations = 0;              // Gauss–Newton steps after the DLT; 0 = none
  double pixel_noise_px = 1.0;            // assumed 2D noise (1 sigma) for the covariance, > 0
  bool IsValid(std::string* error) const;
};

struct Observation2d {
  int camera = 0;         // index into CameraRig::cameras
  Eigen::Vector2d pixel;  // as detected (distorted), pixels
  double weight = 1;      // > 0; rows of the DLT are scaled by it
};

struct TriangulatedPoint {
  bool ok = false;  // false: too few cameras or error above the threshold
  Eigen::Vector3d point_in_world = Eigen::Vector3d::Constant(NAN);  // metres; the last try when !ok
  double reprojection_error_px = INFINITY;                          // mean over `cameras`
  std::vector<int> cameras;                                         // the cameras of the solution, ascending
  int cameras_excluded = 0;                                         // observations given minus cameras used
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Constant(NAN);      // m^2; NaN when not ok or singular
  double uncertainty_m = NAN;  // sqrt of covariance's largest eigenvalue (worst-direction 1 sigma)
};

// Triangulates one point. `observations` hold at most one entry per camera
// (at most 64; more fail),
// camera indices valid for `rig` and finite pixels (asserted: callers build
// them). Allocates only small per-call vectors.
TriangulatedPoint TriangulatePoint(const CameraRig& rig, const std::vector<Observation2d>& observations,
                                   const TriangulationOptions& options);

// The linear step alone: weighted DLT of the given observations (all used).
// False when fewer than two observations or the solution is at infinity.
bool TriangulateDlt(const CameraRig& rig, const std::vector<Observation2d>& observations, bool use_distortion,
                    Eigen::Vector3d* point_in_world);

// Ideal pinhole pixel of a detected pixel: undistorts with the camera's
// Brown–Conrady coefficients (inverse of Camera::Project's distortion).
Eigen::Vector2d UndistortPixel(const Camera& camera, const Eigen::Vector2d& pixel);

// --- Labelled 2D tracks -> labelled 3D tracks ---------------------------------

struct LabelledView {
  std::string source;  // the file or folder it came from, for messages
  Points2d points;     // frame, label, pixel, confidence (truth rows with visible = 0 are skipped)
};

struct TrackTriangulationOptions {
  TriangulationOptions point;
  double min_confidence = 0.3;  // observations below are ignored (Pose2Sim's likelihood threshold)
  bool weight_by_confidence = true;
  double frame_rate = 30;  // Hz of the output; the 2D sources carry none
  int max_gap_frames = 9;  // gaps up to this many frames are filled by cubic interpolation; 0 = none
  // The marker order of the output; labels seen but not listed are appended in
  // order of first appearance. Empty: order of first appearance.
  std::vector<std::string> labels;
  bool IsValid(std::string* error) const;
};

struct TrackTriangulationSummary {
  int samples = 0;                            // frames x markers
  int measured = 0;                           // triangulated within the threshold
  int filled = 0;                             // by the gap filler
  int failed = 0;                             // had >= min_cameras observations but no solution within the threshold
  int too_few_cameras = 0;                    // fewer than min_cameras observations above min_confidence
  int cameras_excluded = 0;                   // summed over measured samples
  double median_reprojection_error_px = NAN;  // over measured samples
  // Per sample (frame-major like MarkerTrajectories): mean reprojection error
  // in pixels and cameras used; NaN / 0 where not measured.
  std::vector<float> reprojection_error_px;
  std::vector<uint8_t> cameras_used;
  std::string OneLine() const;
};

// One view per camera of `rig`, in its order. Frames run from the smallest to
// the largest frame number in any view (first_frame = the smallest). Output in
// our world (metres, Y up), states kMeasured / kFilled / kMissing, and
// `uncertainty` (metres, 1 sigma) for measured samples, NaN for the others.
// Fails with one line naming the source: a view count that differs from the
// rig's cameras, an unlabelled point, a label seen twice in one frame of one
// view, a frame span over 1e6 frames, invalid options.
Status TriangulateTracks(const CameraRig& rig, const std::vector<LabelledView>& views,
                         const TrackTriangulationOptions& options, MarkerTrajectories* markers,
                         TrackTriangulationSummary* summary = nullptr);

// Fills every run of at most max_gap_frames missing samples that has measured
// samples on both sides, per marker, from the not-a-knot cubic spline through
// all of that marker's measured samples (frame number as abscissa): what
// Pose2Sim's interpolation (scipy interp1d 'cubic') gives. With 2 or 3 measured
// samples: linear. Marks them kFilled with NaN uncertainty; gaps at the ends
// stay missing. Returns the count.
int FillShortGaps(int max_gap_frames, MarkerTrajectories* markers);

}  // namespace mocap
