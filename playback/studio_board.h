// Synthetic AprilTag calibration footage: the board (data/board.h) carried
// through the capture volume, then laid flat on the floor at the world origin,
// filmed in sync by every camera of a rig, as `mocap calibrate` consumes it.
//
// Image formation (CPU, exact; no GL context needed): the board is a plane
// whose printed pattern is a union of axis-aligned rectangles (tag bit cells,
// white sheet), so each output pixel is rendered by casting rays through its
// footprint *in the distorted image*: a pixel's 4 corners are mapped through
// the inverse of the camera's Brown–Conrady distortion (Newton, to 1e-14,
// once per camera) and intersected with the board plane. When all 4 land in
// the same pattern rectangle (convex, constant colour) the pixel takes that
// colour; otherwise it is the mean of s x s stratified samples across its
// footprint (sample rays bilinear between the corner rays). So lens
// distortion is real in the image, there is no second resampling, and an edge
// pixel integrates its footprint to 1/s^2 of its area.
// Shading: Lambert with a fixed light from above (constant over the board per
// frame); the back of the board is plain grey; everything else is a uniform
// dark background. Gaussian sensor noise, seeded per (camera, frame, row), is
// added before rounding to 8-bit grey. Deterministic: the same inputs and seed
// give the same bytes whatever the thread count.
//
// Frames, as a careful operator carries the board:
//  1. Volume poses: poses_per_camera * N carried poses, aimed at camera 0, 1,
//     ..., N-1 in turn (the board's normal points at the aimed camera, then
//     tilts away from it by 20-100% of max_tilt_deg about a random axis,
//     rolled by up to +-45 degrees; positions uniform over the volume;
//     resampled until the aimed camera sees the whole sheet and no board point
//     is below 0.05 m). Neighbouring cameras see these too: they chain the
//     cameras together.
//  2. Coverage poses: coverage_poses_per_camera per camera, camera after
//     camera: the board brought close to the camera so that its sheet fills
//     coverage_fill (a fraction of the image area, 0.25 = a quarter) and
//     pushed into one image corner after another (top-left, top-right,
//     bottom-right, bottom-left, then the four edge midpoints, then the
//     centre), tilted 20-45 degrees about a random axis. Distortion is only
//     known where the board was seen (calibration.h's coverage), so these
//     take the board's corners into every corner and edge of every image.
//     Tags may leave the image; one wholly inside reaches the corner (or edge)
//     and at least a quarter of them stay inside, and
//     the board stays 0.05 m above the floor (the pose comes closer or moves
//     towards the image centre until both hold).
//  3. floor_frames frames of world_from_board = identity (board frame = world
//     frame, see board.h).
//
// Output in take_dir (created if absent; each file written under a temporary
// name, then renamed):
//   calibration/camNN.mkv        FFV1 in Matroska, 8-bit grey, lossless
//                                (options.png: calibration/camNN/000000.png, ...)
//   board.json                   the layout (data/board.h)
//   truth/board_poses.json       per frame: world_from_board (quaternion
//                                [w, x, y, z], w >= 0, translation m), whether it
//                                is a floor frame, and per camera how many tags
//                                face it with all 4 corners inside its image.
// Camera names (and so file names) are the rig's.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "data/board.h"
#include "data/camera_rig.h"
#include "data/rigid.h"
#include "data/status.h"

namespace mocap {

struct CalibrationFootageOptions {
  int poses_per_camera = 6;           // carried poses aimed at each camera in turn, >= 0
  int floor_frames = 4;               // identity-pose frames at the end, >= 0 (need poses + floor >= 1)
  double max_tilt_deg = 50;           // [0, 80]
  int coverage_poses_per_camera = 4;  // 0..9: corners, then edge midpoints, then the centre
  double coverage_fill = 0.3;         // (0, 1]: the sheet's share of the image area in coverage poses
  // Capture volume the board centre moves through (world, metres). A radius
  // <= 0 derives both from the rig: the centre is the point nearest all the
  // optical axes (least squares; its height clamped into [min_height, max_height]),
  // the radius a quarter of the median horizontal camera distance from it.
  Eigen::Vector3d volume_center_in_world = Eigen::Vector3d(0, 1, 0);
  double volume_radius = 0;                   // horizontal, m
  double min_height = 0.6, max_height = 1.8;  // board centre height, m

  int supersample = 4;        // s x s samples per edge pixel, 1..8
  double noise_stddev = 1.0;  // Gaussian sensor noise, grey levels (0..255), >= 0
  uint64_t seed = 1;          // poses and noise
  // Reflectances and light (fractions of full scale before shading).
  double white = 0.92, black = 0.05, back_face = 0.45, background = 0.2;
  double ambient = 0.65, diffuse = 0.35;  // board radiance = reflectance * (ambient + diffuse * max(0, n.l))

  double fps = 30;   // frame rate written into the video container
  bool png = false;  // PNG folders instead of FFV1 videos
  int threads = 0;   // row bands per frame; 0 = hardware concurrency
  // Called after each camera-frame (done, total); may be empty.
  std::function<void(int done, int total)> progress;

  bool IsValid(std::string* error) const;
};

struct CalibrationFootageSummary {
  int frames = 0;                       // per camera
  int coverage_frame_begin = 0;         // first coverage pose (after the volume poses)
  int floor_frame_begin = 0;            // first floor frame
  std::vector<int> frames_board_whole;  // per camera: frames in which every tag faces it inside its image
};

// world_from_board for every frame (carried poses then floor frames), from the
// seed. Fails on invalid options, board or rig.
Status CalibrationBoardPoses(const CameraRig& rig, const BoardLayout& board, const CalibrationFootageOptions& options,
                             std::vector<Rigid3d>* world_from_board);

// Renders one camera's view of the board, frame after frame, into caller-owned
// memory (width * height bytes, row-major, OpenCV pixel (u, v) at v * width + u).
// Create() builds the camera's undistortion map (about 16 bytes per pixel).
class BoardImager {
 public:
  Status Create(const Camera& camera, const BoardLayout& board, const CalibrationFootageOptions& options);
  // `noise_key` selects the noise field (RenderCalibrationFootage passes the
  // frame index); the noise also depends on options.seed and camera_index.
  void Render(const Rigid3d& world_from_board, int camera_index, uint64_t noise_key, unsigned char* grey);
  int width() const { return width_; }
  int height() const { return height_; }

 private:
  void LabelNodes(int node_row_begin, int node_row_end);
  void ShadeRows(int row_begin, int row_end, int camera_index, uint64_t noise_key, unsigned char* grey);
  int Label(double xn, double yn) const;  // pattern rectangle hit by the ray (xn, yn, 1)
  float Value(int label) const;           // radiance of that rectangle, 0..255
  float SampleValue(double xn, double yn) const { return Value(Label(xn, yn)); }

  Camera camera_;
  BoardLayout board_;
  CalibrationFootageOptions options_;
  int width_ = 0, height_ = 0;
  std::vector<double> corner_rays_;         // (width+1) x (height+1) nodes: xn, yn (NaN: no inverse)
  std::vector<int> node_labels_;            // per frame, same nodes
  std::vector<std::vector<uint8_t>> bits_;  // per tag: width_at_border^2 cells, 1 = white, row-major
  int cells_ = 8;                           // width_at_border
  int labels_x_ = 0, labels_z_ = 0;
  // Per frame: camera centre in the board frame and board_from_cam rotation.
  Eigen::Vector3d origin_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d board_from_cam_ = Eigen::Matrix3d::Identity();
  bool front_ = true;
  float front_scale_ = 1, back_value_ = 0, background_value_ = 0;
};

// The board a rig can read: the built-in board (data/board.h), scaled as a
// whole so that its tags' black squares span at least kMinTagPixels face on
// in every camera at that camera's distance from `volume_centre` (the board
// lies there on the floor and is carried there), up to kMaxBoardScale times
// the built-in size (tags of 0.36 m, a 2.6 m sheet). Where the cap leaves a
// camera below the bound, a line naming it is appended to *notes.
constexpr double kMinTagPixels = 24.0, kMaxBoardScale = 3.0;
BoardLayout StudioBoardFor(const CameraRig& rig, const Eigen::Vector3d& volume_centre, std::vector<std::string>* notes);

// Renders the footage of every camera of `rig` and writes take_dir as above.
// Fails (one line) on an invalid rig, board or options, or an unwritable
// take_dir; never leaves a half-written file under its final name.
Status RenderCalibrationFootage(const CameraRig& rig, const BoardLayout& board,
                                const CalibrationFootageOptions& options, const std::string& take_dir,
                                CalibrationFootageSummary* summary = nullptr);

}  // namespace mocap
