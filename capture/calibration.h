// Camera calibration from AprilTag board footage (data/board.h): every
// camera's intrinsics (fx fy cx cy, k1 k2 p1 p2 k3) and cam_from_world, with
// the world frame taken from the board lying on the floor.
//
// Pipeline (CalibrateFromDetections):
//  1. Tags: the apriltag detector per frame (TagDetector); corners moved to
//     OpenCV's pixel convention (apriltag's minus 0.5 px), refined by an
//     edge-integral line fit (cv::cornerSubPix made them worse: see .cpp). Each id maps to its 4 board corners
//     (TagCorners).
//  2. Intrinsics per camera: cv::calibrateCamera over the frames where the
//     camera sees >= min_tags_per_view tags (k3 held at 0 for this start only).
//  3. cam_from_board per (camera, frame): cv::solvePnP on all seen corners.
//  4. The floor: the trailing run of frames in which the board does not move
//     (every camera that sees the board in consecutive frames sees the same
//     tags within static_px, mean corner motion) is one board pose, the world:
//     world_from_board = identity, so the world origin is the board's
//     reference corner, Y up, the floor y = 0 (see board.h). The footage must
//     end with the board lying on the floor (the studio's, and the documented
//     capture procedure); one frame suffices.
//  5. Chain: cameras that see the floor pose get cam_from_world from it; the
//     rest through the frame they share with a placed camera with the most
//     corners (breadth first). Every other frame's board pose starts from its
//     best placed camera.
//  6. A Ceres bundle adjustment over all intrinsics, all cam_from_world and
//     all carried board poses (the floor pose held at identity), residuals the
//     corner reprojection errors in pixels with a Huber loss (huber_px); then
//     again with each (camera, frame) view weighed by 1 / its RMS^2 from the
//     first pass (weigh_views), so grazing views do not tip the floor.
//
// The board must match board.json: an id outside the layout (decoded with no
// bit errors), a tag size that disagrees with the tag spacing (the measured
// tag-edge / tag-pitch ratio, a projective invariant of each view, off by more
// than max_size_ratio_error), or a camera that never sees the board fails
// with one line naming the camera or board. A uniformly scaled board (every
// length wrong by one factor) is not observable: it scales the world.
#pragma once

#include <Eigen/Core>
#include <array>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "data/board.h"
#include "data/camera_rig.h"
#include "data/status.h"

namespace mocap {

struct TagDetection {
  int id = 0;
  int hamming = 0;                         // bit errors corrected by the decoder
  std::array<Eigen::Vector2d, 4> corners;  // pixels, OpenCV convention, detector order (board.h)
};

struct TagDetectorOptions {
  double decimate = 1;         // apriltag quad_decimate: 1 = full resolution (accurate), 2 = faster
  bool refine_corners = true;  // edge-integral line fit (RefineTagCorners) on the detector's corners
  bool refine_edges = true;    // apriltag's own refine_edges (its regression answers were made with false)
  int threads = 1;             // apriltag worker threads
  // apriltag's min_white_black_diff, grey levels: a threshold tile with less
  // contrast is skipped. Its default 5 lets sensor noise on a dark background
  // through, which makes detection ~10x slower (120 vs 12 ms at 1280x1024).
  int min_contrast = 20;
  bool IsValid(std::string* error) const;
};

// The apriltag detector for one family; reuse it across frames. Not thread-safe.
class TagDetector {
 public:
  TagDetector();
  ~TagDetector();
  TagDetector(const TagDetector&) = delete;
  TagDetector& operator=(const TagDetector&) = delete;
  // family: tag36h11, tag25h9 or tag16h5 (data/board.h's families).
  Status Create(const std::string& family, const TagDetectorOptions& options);
  // grey: width * height bytes, row-major. Replaces *detections.
  void Detect(const unsigned char* grey, int width, int height, std::vector<TagDetection>* detections);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Moves the 4 corners of a detected tag onto lines fitted to its black
// square's edges (see calibration.cpp); `cells` is the family's
// width_at_border. Leaves the corners as they are when the tag is too small
// (bit cells under 1.5 px), touches the image border, or the fit is implausible.
void RefineTagCorners(const unsigned char* grey, int width, int height, int cells, TagDetection* tag);

// One camera's tag detections, one entry per frame (all cameras frame-synchronised).
struct CameraDetections {
  std::string name;
  std::string source;  // the footage path, for messages
  int width = 0, height = 0;
  std::vector<std::vector<TagDetection>> frames;
};

// Which Brown–Conrady terms the bundle adjustment fits per camera. Distortion
// is known only where the board was seen: a high-order radial term fitted to
// corners that stay near the centre bends the periphery freely (15 px at the
// corner of an image whose board never went there). kAuto keeps k3 at 0 unless
// the used corners reach `full_model_reach` of the image's corner radius in
// every quadrant. Measured on footage whose board stayed near the image
// centres (reach 0.39-0.8): k1 k2 p1 p2 k3 left one camera 2.1 px RMS off the
// truth over its image (15 px at a corner), k1 k2 p1 p2 0.05-0.09 px, and
// k1 p1 p2 alone up to 0.46 px (the lens has a k2), so kAuto never drops k2.
enum class DistortionTerms { kAuto, kFull, kNoK3, kK1 };

struct CameraCalibrationOptions {
  TagDetectorOptions detector;
  DistortionTerms distortion = DistortionTerms::kAuto;
  double full_model_reach = 0.85;  // kAuto: fraction of the image-corner radius (see MeasureCoverage)
  // Coverage (CameraCalibrationReport): the image cut into coverage_cells x
  // coverage_cells cells; a camera whose used corners reach fewer than
  // min_coverage of them, or miss one of the four corner regions (the outer
  // fifth of the image on both axes), is named as under-covered.
  int coverage_cells = 10;
  double min_coverage = 0.5;
  int min_tags_per_view = 4;           // a (camera, frame) with fewer known tags is not used
  double edge_px = 3;                  // a tag with a corner within this + one bit cell of the image edge is not used
  double static_px = 0.5;              // floor detection: mean corner motion between frames, px
  double huber_px = 1.0;               // robust loss scale, px
  bool weigh_views = true;             // a second bundle pass weighing each view by 1 / its RMS^2
  double min_view_sigma_px = 0.01;     // the least RMS a view is credited with (the best views: ~0.017)
  int max_iterations = 200;            // bundle adjustment
  double max_size_ratio_error = 0.02;  // tag size vs spacing disagreement that names a wrong board
  double max_rms_px = 1.0;             // quality gate: a camera's RMS above this fails (exit 1 in the CLI)
  std::string board_name = "board.json";  // names the board in messages (its path)
  int threads = 1;                        // Ceres threads, and cameras detected in parallel by CalibrateTake
  // Called after each camera-frame is detected (done, total), from the
  // detection threads one at a time; may be empty.
  std::function<void(int done, int total)> progress;
  bool IsValid(std::string* error) const;
};

struct CameraCalibrationReport {
  std::string name;
  int views = 0;              // frames in which the camera's board view was used
  int corners = 0;            // corner observations in the bundle adjustment
  double rms_px = 0;          // reprojection RMS after the bundle adjustment
  double initial_rms_px = 0;  // cv::calibrateCamera's own RMS (its per-camera start)
  // Coverage: fraction of the coverage_cells^2 image cells holding a used
  // corner; which of the four corner regions (top-left, top-right,
  // bottom-right, bottom-left) hold one; the least radial reach over the
  // four quadrants (the farthest used corner's normalised radius over the
  // image corner's, in that quadrant).
  double coverage = 0;
  std::array<bool, 4> corner_regions{};
  double radial_reach = 0;
  bool under_covered = false;
  std::string distortion_terms;  // the terms fitted, e.g. "k1 k2 p1 p2"
};

struct CameraCalibrationSummary {
  int frames = 0;                 // per camera
  std::vector<int> floor_frames;  // the frames taken as the board on the floor (world)
  std::vector<CameraCalibrationReport> cameras;
  double rms_px = 0;            // over every corner
  double tag_size_ratio = 0;    // measured (tag edge / pitch) / board.json's, median over views
  int unknown_ids_ignored = 0;  // unknown ids decoded with bit errors (treated as false detections)
  int tags_at_edge = 0;         // detections left out for a corner within edge_px of the image edge
  int iterations = 0;
  double detect_seconds = 0, solve_seconds = 0;
  std::string quality_error;          // non-empty when a camera fails max_rms_px (the rig is still returned)
  std::vector<std::string> warnings;  // under-covered cameras, one line each
  std::string Report() const;         // several lines, for stdout
};

// Steps 2-6 above on detections already made. On success *rig holds one camera
// per entry of `detections`, in order, with their names and sizes.
Status CalibrateFromDetections(const BoardLayout& board, const std::vector<CameraDetections>& detections,
                               const CameraCalibrationOptions& options, CameraRig* rig,
                               CameraCalibrationSummary* summary);

// A calibrated camera against the true one over its whole image: the pixels
// of a grid spanning [margin, 1 - margin] of the true camera's image (grid x
// grid points), each cast to world points at the given distances from the true
// camera's centre (m, along the ray) and projected through `estimate`. RMS of
// the pixel differences per axis (as OpenCV's RMS), and the largest one.
// Both cameras must share the world frame. False when a ray cannot be cast.
struct GridError {
  double rms_px = 0, max_px = 0;
  // Filled by CompareWithTruth: the camera centre's distance (mm), the
  // rotation's angle (degrees) and |fx / true fx - 1|.
  double centre_mm = 0, rotation_deg = 0, focal_fraction = 0;
};
bool CameraGridError(const Camera& truth, const Camera& estimate, const std::vector<double>& distances_m,
                     GridError* error, int grid = 15, double margin = 0.05);

// Every camera of `estimate` against the camera of the same name in `truth`
// (a studio take's truth/cameras.yaml): CameraGridError at 0.6, 1 and 1.4
// times the camera's distance from the point nearest all the rig's optical
// axes (the volume the cameras look at). Fails naming a camera that `truth`
// lacks or whose rays cannot be cast.
Status CompareWithTruth(const CameraRig& truth, const CameraRig& estimate, std::vector<GridError>* errors);

// The whole stage on a take folder: every camera's footage in TAKE/calibration/
// (frame_source.h), checked against the cameras of TAKE/videos/ when that
// exists (a camera with marker footage but no calibration footage fails).
Status CalibrateTake(const std::string& take_dir, const BoardLayout& board, const CameraCalibrationOptions& options,
                     CameraRig* rig, CameraCalibrationSummary* summary);

}  // namespace mocap
