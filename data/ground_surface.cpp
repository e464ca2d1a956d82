#include "data/ground_surface.h"

#include <Eigen/Geometry>
#include <cmath>

namespace mocap {
namespace {

// Nearest point of the torus's centre line (circle of radius R at y = r) to p.
Eigen::Vector3d CentreLinePoint(const GroundSurface& g, const Eigen::Vector3d& p) {
  Eigen::Vector2d radial(p.x(), p.z());
  const double len = radial.norm();
  // On the Y axis every centre-line point is nearest; pick +X for determinism.
  const Eigen::Vector2d dir = len > 1e-12 ? Eigen::Vector2d(radial / len) : Eigen::Vector2d(1, 0);
  return {g.major_radius * dir.x(), g.minor_radius, g.major_radius * dir.y()};
}

}  // namespace

bool GroundSurface::IsValid(std::string* error) const {
  auto fail = [&](const char* why) {
    if (error) *error = why;
    return false;
  };
  if (kind == Kind::kPlane) {
    if (!std::isfinite(height)) return fail("plane height must be finite");
    return true;
  }
  if (!(minor_radius > 0) || !std::isfinite(minor_radius)) return fail("torus minor radius must be > 0");
  if (!(major_radius > minor_radius) || !std::isfinite(major_radius))
    return fail("torus major radius must exceed the minor radius");
  return true;
}

double GroundSurface::HeightAbove(const Eigen::Vector3d& p) const {
  if (kind == Kind::kPlane) return p.y() - height;
  return minor_radius - (p - CentreLinePoint(*this, p)).norm();
}

Eigen::Vector3d GroundSurface::Up(const Eigen::Vector3d& p) const {
  if (kind == Kind::kPlane) return Eigen::Vector3d::UnitY();
  const Eigen::Vector3d to_centre = CentreLinePoint(*this, p) - p;
  const double len = to_centre.norm();
  return len > 1e-12 ? Eigen::Vector3d(to_centre / len) : Eigen::Vector3d::UnitY();
}

Eigen::Vector3d GroundSurface::Project(const Eigen::Vector3d& p) const { return p - HeightAbove(p) * Up(p); }

}  // namespace mocap
