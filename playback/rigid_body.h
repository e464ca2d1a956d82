// The rigid body of the lectures: state = position x (centre of mass, world,
// m), orientation q (world_from_body), linear momentum P = m v (kg m/s) and
// angular momentum L (world, kg m^2/s); constants mass m and the body-frame
// inertia tensor I_body (about the centre of mass, kg m^2). Derived:
//   v = P / m,  I_world = R I_body R^T,  w = I_world^-1 L.
// Step(dt) under a constant world force F and torque tau over the step:
//   P += F dt; x += (P_old + P_new) / (2 m) dt  (exact for a constant force:
//   a ballistic flight lands where the closed form says);
//   L += tau dt; q <- exp(w dt) q with w from the new L at the old orientation
//   (first order in the orientation; |L| is conserved exactly when tau = 0,
//   kinetic energy to O(dt) per unit time).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace mocap {

struct RigidBody {
  double mass = 1.0;                                           // kg, > 0
  Eigen::Matrix3d inertia_body = Eigen::Matrix3d::Identity();  // kg m^2, symmetric positive definite
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d linear_momentum = Eigen::Vector3d::Zero();
  Eigen::Vector3d angular_momentum = Eigen::Vector3d::Zero();

  Eigen::Vector3d velocity() const { return linear_momentum / mass; }
  Eigen::Matrix3d InertiaWorld() const;
  Eigen::Vector3d AngularVelocity() const;  // world, rad/s
  double KineticEnergy() const;             // J
  void SetVelocity(const Eigen::Vector3d& v) { linear_momentum = mass * v; }
  void SetAngularVelocity(const Eigen::Vector3d& w) { angular_momentum = InertiaWorld() * w; }
  void Step(double dt, const Eigen::Vector3d& force, const Eigen::Vector3d& torque = Eigen::Vector3d::Zero());
};

// The inertia tensor of a solid box (full extents, metres) of `mass` kg.
Eigen::Matrix3d BoxInertia(double mass, const Eigen::Vector3d& extents);

}  // namespace mocap
