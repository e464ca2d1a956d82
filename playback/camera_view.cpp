#include "playback/camera_view.h"

#include <cmath>

namespace mocap {

Eigen::Matrix4d ProjectionFromIntrinsics(const Eigen::Matrix3d& K, int width, int height, double near, double far) {
  // x_ndc = 2 (u + 0.5) / W - 1 and y_ndc = 1 - 2 (v + 0.5) / H, multiplied through by w = z.
  const double W = width, H = height;
  Eigen::Matrix4d P = Eigen::Matrix4d::Zero();
  P(0, 0) = 2 * K(0, 0) / W;
  P(0, 1) = 2 * K(0, 1) / W;
  P(0, 2) = (2 * K(0, 2) + 1) / W - 1;
  P(1, 1) = -2 * K(1, 1) / H;
  P(1, 2) = 1 - (2 * K(1, 2) + 1) / H;
  P(2, 2) = (far + near) / (far - near);
  P(2, 3) = -2 * far * near / (far - near);
  P(3, 2) = 1;
  return P;
}

Rigid3d CamFromWorldLookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, const Eigen::Vector3d& up) {
  const Eigen::Vector3d z = (target - eye).normalized();  // forward
  const Eigen::Vector3d x = z.cross(up).normalized();     // right
  const Eigen::Vector3d y = z.cross(x);                   // down
  Eigen::Matrix3d world_from_cam;
  world_from_cam << x, y, z;
  const Eigen::Quaterniond cam_from_world(world_from_cam.transpose());
  return Rigid3d(cam_from_world.normalized(), -(cam_from_world.normalized() * eye));
}

Status MakeGlCamera(const Camera& camera, double near, double far, GlCamera* out) {
  const std::string where = "camera '" + camera.name + "'";
  if (camera.width <= 0 || camera.height <= 0 || camera.width > 16384 || camera.height > 16384)
    return Status::Error(where + ": image size " + std::to_string(camera.width) + "x" + std::to_string(camera.height) +
                         " is out of range 1..16384");
  if (!camera.K.allFinite() || !(camera.K(0, 0) > 0) || !(camera.K(1, 1) > 0))
    return Status::Error(where + ": focal lengths must be positive and finite");
  if (!camera.cam_from_world.translation.allFinite() || !camera.cam_from_world.rotation.coeffs().allFinite() ||
      std::abs(camera.cam_from_world.rotation.norm() - 1.0) > 1e-6)
    return Status::Error(where + ": cam_from_world is not a finite rigid transform");
  if (!(near > 0) || !(far > near) || !std::isfinite(far))
    return Status::Error(where + ": clip range near " + std::to_string(near) + " m, far " + std::to_string(far) +
                         " m: needs 0 < near < far");
  out->width = camera.width;
  out->height = camera.height;
  out->near = near;
  out->far = far;
  Rigid3d cam_from_world = camera.cam_from_world;
  cam_from_world.rotation.normalize();
  out->view = cam_from_world.Matrix().cast<float>();
  out->projection = ProjectionFromIntrinsics(camera.K, camera.width, camera.height, near, far).cast<float>();
  out->eye_in_world = cam_from_world.Inverse().translation.cast<float>();
  return Status::Ok();
}

}  // namespace mocap
