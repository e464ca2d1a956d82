// Unlabelled 3D points per frame: what multi-view matching (capture/matching.h)
// hands to tracking and labelling (capture/labelling.h). World frame, metres, Y up.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <vector>

namespace mocap {

struct CloudPoint {
  Eigen::Vector3d position = Eigen::Vector3d::Constant(NAN);  // world, metres
  double reprojection_error_px = NAN;                         // mean over the cameras used
  float uncertainty_m = NAN;  // 1 sigma along the worst direction (triangulation covariance)
  uint64_t camera_mask = 0;   // bit i: camera i of the rig contributed
  int num_cameras() const { return __builtin_popcountll(camera_mask); }
};

struct PointCloudSequence {
  double frame_rate = 0;                        // Hz, > 0
  int first_frame = 0;                          // number of frames[0] in the source footage
  std::vector<std::vector<CloudPoint>> frames;  // one entry per frame, points in no particular order
  int num_frames() const { return static_cast<int>(frames.size()); }
};

}  // namespace mocap
