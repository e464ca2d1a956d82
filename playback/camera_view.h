// OpenGL view and projection matrices for an OpenCV pinhole camera.
//
// The view matrix is cam_from_world itself: eye space is the OpenCV camera
// frame (x right, y down, z forward, metres). The projection maps a point
// (x, y, z) in that frame to clip space so that, with the viewport covering the
// camera's width x height (or any multiple k of it: supersampling),
//   u = fx x/z + s y/z + cx,  v = fy y/z + cy     (OpenCV pixel, centres at integers)
// lands on window coordinates (u + 0.5, height - (v + 0.5)): GL pixel centres sit
// at half-integers and its rows run bottom-up. RenderTarget reads rows back top
// row first, so image row v, column u of a read-back buffer is OpenCV pixel (u, v).
// Depth: z in [near, far] -> NDC [-1, 1]; clip w = z. Handedness is preserved
// (the OpenCV frame is the GL eye frame turned 180 degrees about x), so
// counter-clockwise front faces stay counter-clockwise.
//
// Distortion is not rendered: the image is the pinhole (undistorted) view;
// distort it afterwards with a remap if the camera has distortion.
#pragma once

#include <Eigen/Core>

#include "data/camera_rig.h"
#include "data/status.h"

namespace mocap {

struct GlCamera {
  int width = 0, height = 0;                                 // output pixels (the camera's)
  Eigen::Matrix4f view = Eigen::Matrix4f::Identity();        // cam_from_world (OpenCV frame)
  Eigen::Matrix4f projection = Eigen::Matrix4f::Identity();  // OpenCV frame -> clip
  Eigen::Vector3f eye_in_world = Eigen::Vector3f::Zero();    // camera centre, metres
  double near = 0.05, far = 100.0;                           // metres
};

// The projection alone (double precision, for tests and other callers).
Eigen::Matrix4d ProjectionFromIntrinsics(const Eigen::Matrix3d& K, int width, int height, double near, double far);

// cam_from_world of an OpenCV camera at `eye` looking at `target` (world,
// metres) with `up` (world) pointing up in the image (-y in the camera frame).
// eye != target and up not parallel to the viewing direction (programmer errors).
Rigid3d CamFromWorldLookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
                           const Eigen::Vector3d& up = Eigen::Vector3d::UnitY());

// Fails (one line naming the camera) for a non-positive size or focal length,
// non-finite values, or 0 < near < far not holding.
Status MakeGlCamera(const Camera& camera, double near, double far, GlCamera* out);

}  // namespace mocap
