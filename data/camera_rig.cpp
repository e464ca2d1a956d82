#include "data/camera_rig.h"

#include <cmath>
#include <set>

namespace mocap {

bool Camera::Project(const Eigen::Vector3d& point_in_world, Eigen::Vector2d* pixel) const {
  const Eigen::Vector3d p = cam_from_world * point_in_world;
  if (p.z() <= 0) return false;
  const double x = p.x() / p.z(), y = p.y() / p.z();
  const double r2 = x * x + y * y;
  const auto& d = distortion;  // k1 k2 p1 p2 k3
  const double radial = 1 + d[0] * r2 + d[1] * r2 * r2 + d[4] * r2 * r2 * r2;
  const double xd = x * radial + 2 * d[2] * x * y + d[3] * (r2 + 2 * x * x);
  const double yd = y * radial + d[2] * (r2 + 2 * y * y) + 2 * d[3] * x * y;
  *pixel = Eigen::Vector2d(K(0, 0) * xd + K(0, 1) * yd + K(0, 2), K(1, 1) * yd + K(1, 2));
  return true;
}

bool Camera::Undistort(const Eigen::Vector2d& pixel, Eigen::Vector2d* normalized,
                       const Eigen::Vector2d* initial) const {
  const double fx = K(0, 0), fy = K(1, 1), skew = K(0, 1), cx = K(0, 2), cy = K(1, 2);
  const double yd = (pixel.y() - cy) / fy, xd = (pixel.x() - cx - skew * yd) / fx;
  const auto& d = distortion;  // k1 k2 p1 p2 k3
  double x = initial ? initial->x() : xd, y = initial ? initial->y() : yd;
  for (int iter = 0; iter < 40; ++iter) {
    const double r2 = x * x + y * y;
    const double radial = 1 + r2 * (d[0] + r2 * (d[1] + r2 * d[4]));
    const double dradial = d[0] + r2 * (2 * d[1] + 3 * r2 * d[4]);  // d radial / d r2
    const double ex = x * radial + 2 * d[2] * x * y + d[3] * (r2 + 2 * x * x) - xd;
    const double ey = y * radial + d[2] * (r2 + 2 * y * y) + 2 * d[3] * x * y - yd;
    const double jxx = radial + 2 * x * x * dradial + 2 * d[2] * y + 6 * d[3] * x;
    const double jxy = 2 * x * y * dradial + 2 * d[2] * x + 2 * d[3] * y;
    const double jyy = radial + 2 * y * y * dradial + 6 * d[2] * y + 2 * d[3] * x;
    const double det = jxx * jyy - jxy * jxy;  // the Jacobian is symmetric
    if (!(det > 0) || !std::isfinite(det)) return false;
    const double dx = (jyy * ex - jxy * ey) / det, dy = (jxx * ey - jxy * ex) / det;
    x -= dx;
    y -= dy;
    if (std::abs(dx) + std::abs(dy) < 1e-14) {
      if (!std::isfinite(x) || !std::isfinite(y)) return false;
      *normalized = Eigen::Vector2d(x, y);
      return true;
    }
  }
  return false;
}

int CameraRig::Find(const std::string& name) const {
  for (int i = 0; i < static_cast<int>(cameras.size()); ++i)
    if (cameras[i].name == name) return i;
  return -1;
}

Status CameraRig::Validate() const {
  if (cameras.empty()) return Status::Error("no cameras");
  std::set<std::string> names;
  for (const Camera& c : cameras) {
    const std::string where = "camera '" + c.name + "'";
    if (c.name.empty()) return Status::Error("a camera has no name");
    if (!names.insert(c.name).second) return Status::Error(where + ": duplicate name");
    if (c.width <= 0 || c.height <= 0) return Status::Error(where + ": image size must be positive");
    if (!c.K.allFinite() || !(c.K(0, 0) > 0) || !(c.K(1, 1) > 0))
      return Status::Error(where + ": focal lengths must be positive and finite");
    for (double v : c.distortion)
      if (!std::isfinite(v)) return Status::Error(where + ": distortion is not finite");
    if (!c.cam_from_world.translation.allFinite() || !c.cam_from_world.rotation.coeffs().allFinite() ||
        std::abs(c.cam_from_world.rotation.norm() - 1.0) > 1e-6)
      return Status::Error(where + ": cam_from_world is not a finite rigid transform");
  }
  return Status::Ok();
}

}  // namespace mocap
