#include "playback/rigid_body.h"

#include "data/rotation.h"

namespace mocap {

Eigen::Matrix3d RigidBody::InertiaWorld() const {
  const Eigen::Matrix3d r = orientation.toRotationMatrix();
  return r * inertia_body * r.transpose();
}

Eigen::Vector3d RigidBody::AngularVelocity() const {
  const Eigen::Matrix3d r = orientation.toRotationMatrix();
  return r * inertia_body.ldlt().solve(r.transpose() * angular_momentum);
}

double RigidBody::KineticEnergy() const {
  return 0.5 * linear_momentum.squaredNorm() / mass + 0.5 * angular_momentum.dot(AngularVelocity());
}

void RigidBody::Step(double dt, const Eigen::Vector3d& force, const Eigen::Vector3d& torque) {
  const Eigen::Vector3d p_old = linear_momentum;
  linear_momentum += force * dt;
  position += (p_old + linear_momentum) / (2.0 * mass) * dt;
  angular_momentum += torque * dt;
  orientation = (ExpMap(AngularVelocity() * dt) * orientation).normalized();
}

Eigen::Matrix3d BoxInertia(double mass, const Eigen::Vector3d& e) {
  const Eigen::Vector3d s = e.cwiseProduct(e);
  return (mass / 12.0) * Eigen::Vector3d(s.y() + s.z(), s.x() + s.z(), s.x() + s.y()).asDiagonal();
}

}  // namespace mocap
