// Calibrated cameras: OpenCV pinhole + Brown–Conrady distortion (k1 k2 p1 p2 k3),
// pixel centres at integer coordinates.
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "data/rigid.h"
#include "data/status.h"

namespace mocap {

struct Camera {
  std::string name;
  int width = 0, height = 0;                        // pixels
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();  // fx 0 cx; 0 fy cy; 0 0 1
  std::array<double, 5> distortion{};               // k1 k2 p1 p2 k3
  Rigid3d cam_from_world;                           // world in metres, Y up

  Eigen::Vector3d center_in_world() const { return cam_from_world.Inverse().translation; }
  // Pixel of a world point (with distortion); false when behind the camera.
  bool Project(const Eigen::Vector3d& point_in_world, Eigen::Vector2d* pixel) const;
  // The inverse of Project's lens model: the normalized ray (x/z, y/z) of a
  // distorted pixel, by Newton's method from `initial` (default: the pixel
  // without distortion). False when it does not converge or lands where the
  // model folds over (Jacobian determinant <= 0).
  bool Undistort(const Eigen::Vector2d& pixel, Eigen::Vector2d* normalized,
                 const Eigen::Vector2d* initial = nullptr) const;
};

struct CameraRig {
  std::vector<Camera> cameras;
  int Find(const std::string& name) const;
  // Unique names, positive sizes and focal lengths, finite numbers, unit rotations.
  Status Validate() const;
};

}  // namespace mocap
