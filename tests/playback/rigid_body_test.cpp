#include "playback/rigid_body.h"

#include <gtest/gtest.h>

#include <cmath>

namespace mocap {
namespace {

TEST(RigidBody, BallisticFlightLandsWhereTheClosedFormSays) {
  RigidBody b;
  b.mass = 70;
  b.position = Eigen::Vector3d(1, 0.9, -2);
  b.SetVelocity(Eigen::Vector3d(0.5, 3.2, 1.0));
  const Eigen::Vector3d g(0, -9.81, 0);
  const double dt = 1.0 / 240;
  for (int i = 0; i < 168; ++i) b.Step(dt, b.mass * g);
  const double T = 168 * dt;
  const Eigen::Vector3d expected = Eigen::Vector3d(1, 0.9, -2) + Eigen::Vector3d(0.5, 3.2, 1.0) * T + 0.5 * g * T * T;
  EXPECT_LT((b.position - expected).norm(), 1e-12);
}

// Torque-free tumbling of an asymmetric box spun about a non-principal axis:
// the angular momentum (world) stays put exactly, kinetic energy to the
// integrator's first order, while the angular velocity itself wanders.
TEST(RigidBody, SpinInFlightConservesAngularMomentum) {
  RigidBody b;
  b.mass = 70;
  b.inertia_body = BoxInertia(70, Eigen::Vector3d(0.45, 1.7, 0.3));
  b.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 0.5).normalized()));
  b.SetAngularVelocity(Eigen::Vector3d(0.4, 3.0, 0.2));
  const Eigen::Vector3d L0 = b.angular_momentum;
  const Eigen::Vector3d w0 = b.AngularVelocity();
  // Rotational energy only: gravity feeds the linear part.
  const auto rotational = [&] { return 0.5 * b.angular_momentum.dot(b.AngularVelocity()); };
  const double e0 = rotational();
  double max_w_change = 0;
  for (int i = 0; i < 240; ++i) {
    b.Step(1.0 / 2400, b.mass * Eigen::Vector3d(0, -9.81, 0));
    max_w_change = std::max(max_w_change, (b.AngularVelocity() - w0).norm());
  }
  EXPECT_LT((b.angular_momentum - L0).norm(), 1e-12);
  EXPECT_NEAR(rotational(), e0, 2e-3 * e0);
  EXPECT_GT(max_w_change, 1e-2);  // it does precess: the test is not about a trivial spin
  // The body turned: orientation is integrated, not frozen.
  EXPECT_GT(b.orientation.angularDistance(
                Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 0.5).normalized()))),
            0.2);
}

TEST(RigidBody, BoxInertiaMatchesTheTextbook) {
  const Eigen::Matrix3d I = BoxInertia(12, Eigen::Vector3d(1, 2, 3));
  EXPECT_DOUBLE_EQ(I(0, 0), 13);
  EXPECT_DOUBLE_EQ(I(1, 1), 10);
  EXPECT_DOUBLE_EQ(I(2, 2), 5);
  EXPECT_DOUBLE_EQ(I(0, 1), 0);
}

}  // namespace
}  // namespace mocap
