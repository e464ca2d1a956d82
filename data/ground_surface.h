// The floor a character stands on: the plane y = height, or the inside of a
// torus (the playback scene's room). Shared by retarget/ (foot contacts and IK)
// and playback/ (the torus scene) so neither depends on the other.
//
// Torus: axis = world +Y, its tube's centre line the circle of radius
// major_radius around the Y axis at height minor_radius, so the tube's lowest
// line is the circle of radius major_radius on y = 0: near any point of that
// line the floor looks like the plane y = 0, curving up on every side.
// "Up" at a point is the inward normal (towards the tube's centre line).
//
// Adding a surface kind: this header and ground_surface.cpp, tests in
// tests/data/ground_surface_test.cpp.
#pragma once

#include <Eigen/Core>
#include <string>

namespace mocap {

struct GroundSurface {
  enum class Kind { kPlane, kTorusInside };
  Kind kind = Kind::kPlane;
  double height = 0;        // plane: y of the floor, metres
  double major_radius = 0;  // torus: ring radius (Y axis to the tube's centre line), metres, > minor_radius
  double minor_radius = 0;  // torus: tube radius, metres, > 0

  static GroundSurface Plane(double y = 0) { return {Kind::kPlane, y, 0, 0}; }
  static GroundSurface TorusInside(double major, double minor) { return {Kind::kTorusInside, 0, major, minor}; }
  bool IsValid(std::string* error) const;

  // Signed height of p above the floor along the local up, metres: > 0 in the
  // room, < 0 under the floor (plane: p.y - height; torus: minor - distance to
  // the centre line). Undefined on the torus's centre line itself.
  double HeightAbove(const Eigen::Vector3d& p) const;
  // Unit up (inward normal) of the floor at the surface point nearest to p.
  Eigen::Vector3d Up(const Eigen::Vector3d& p) const;
  // The surface point nearest to p (p moved along Up by -HeightAbove).
  Eigen::Vector3d Project(const Eigen::Vector3d& p) const;
};

}  // namespace mocap
