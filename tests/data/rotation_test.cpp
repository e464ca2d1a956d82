#include "data/rotation.h"

#include <gtest/gtest.h>

#include <random>

namespace mocap {
namespace {

Eigen::Quaterniond RandomRotation(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  return Canonical(Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)));
}

TEST(Rotation, RefusesBadEulerOrders) {
  EXPECT_FALSE(IsValidEulerOrder("XXY"));
  EXPECT_FALSE(IsValidEulerOrder("XY"));
  EXPECT_FALSE(IsValidEulerOrder("XYW"));
  EXPECT_TRUE(IsValidEulerOrder("ZXY"));
}

TEST(Rotation, CanonicalHasNonNegativeW) {
  const Eigen::Quaterniond q = Canonical(Eigen::Quaterniond(-0.5, 0.5, 0.5, 0.5));
  EXPECT_GE(q.w(), 0.0);
  EXPECT_NEAR(q.w(), 0.5, 1e-15);
  EXPECT_NEAR(q.x(), -0.5, 1e-15);
}

TEST(Rotation, EulerMatchesHandWorkedCase) {
  // ZXY with (90, 0, 0) degrees: 90 degrees about Z maps X to Y.
  const Eigen::Quaterniond q = QuaternionFromEuler(Eigen::Vector3d(M_PI / 2, 0, 0), "ZXY");
  EXPECT_TRUE((q * Eigen::Vector3d::UnitX()).isApprox(Eigen::Vector3d::UnitY(), 1e-12));
  // XYZ (a, b, c) equals Rx(a) * Ry(b) * Rz(c) as matrices.
  const Eigen::Vector3d e(0.3, -0.7, 1.1);
  const Eigen::Matrix3d expected =
      (Eigen::AngleAxisd(e[0], Eigen::Vector3d::UnitX()) * Eigen::AngleAxisd(e[1], Eigen::Vector3d::UnitY()) *
       Eigen::AngleAxisd(e[2], Eigen::Vector3d::UnitZ()))
          .toRotationMatrix();
  EXPECT_TRUE(QuaternionFromEuler(e, "XYZ").toRotationMatrix().isApprox(expected, 1e-12));
}

TEST(Rotation, EulerRoundTripsEveryOrder) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-M_PI, M_PI);
  std::uniform_real_distribution<double> mid(-M_PI / 2 + 1e-3, M_PI / 2 - 1e-3);
  for (const std::string order : {"XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"}) {
    for (int i = 0; i < 500; ++i) {
      const Eigen::Vector3d angles(u(rng), mid(rng), u(rng));
      const Eigen::Quaterniond q = QuaternionFromEuler(angles, order);
      const Eigen::Vector3d back = EulerFromQuaternion(q, order);
      ASSERT_TRUE(back.isApprox(angles, 1e-9)) << order << " " << angles.transpose() << " -> " << back.transpose();
      // And any rotation survives quaternion -> Euler -> quaternion.
      const Eigen::Quaterniond r = RandomRotation(rng);
      ASSERT_LT(AngleBetween(QuaternionFromEuler(EulerFromQuaternion(r, order), order), r), 1e-9) << order;
    }
  }
}

TEST(Rotation, EulerSurvivesGimbalLock) {
  for (const std::string order : {"XYZ", "ZXY", "ZYX", "YZX"}) {
    const Eigen::Quaterniond q = QuaternionFromEuler(Eigen::Vector3d(0.4, M_PI / 2, 0.2), order);
    EXPECT_LT(AngleBetween(QuaternionFromEuler(EulerFromQuaternion(q, order), order), q), 1e-7) << order;
  }
}

TEST(Rotation, ExpLogRoundTrip) {
  std::mt19937 rng(11);
  for (int i = 0; i < 1000; ++i) {
    const Eigen::Quaterniond q = RandomRotation(rng);
    const Eigen::Vector3d v = LogMap(q);
    EXPECT_LE(v.norm(), M_PI + 1e-12);
    EXPECT_LT(AngleBetween(ExpMap(v), q), 1e-12);
  }
  EXPECT_TRUE(ExpMap(Eigen::Vector3d::Zero()).isApprox(Eigen::Quaterniond::Identity()));
  EXPECT_NEAR(LogMap(ExpMap(Eigen::Vector3d(1e-14, 0, 0))).x(), 1e-14, 1e-20);
}

TEST(Rotation, SlerpTakesShortArcAndHitsEnds) {
  std::mt19937 rng(3);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Quaterniond a = RandomRotation(rng), b = RandomRotation(rng);
    Eigen::Quaterniond nb = b;
    nb.coeffs() = -b.coeffs();  // same rotation, other hemisphere
    EXPECT_LT(AngleBetween(Slerp(a, nb, 0.0), a), 1e-9);
    EXPECT_LT(AngleBetween(Slerp(a, nb, 1.0), b), 1e-9);
    const Eigen::Quaterniond m = Slerp(a, nb, 0.5);
    EXPECT_NEAR(AngleBetween(a, m), AngleBetween(a, b) / 2, 1e-9);
    EXPECT_NEAR(AngleBetween(m, b), AngleBetween(a, b) / 2, 1e-9);
  }
}

}  // namespace
}  // namespace mocap
