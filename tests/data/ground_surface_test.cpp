#include "data/ground_surface.h"

#include <gtest/gtest.h>

#include <cmath>

namespace mocap {
namespace {

TEST(GroundSurface, RefusesInvalid) {
  std::string error;
  EXPECT_FALSE(GroundSurface::Plane(NAN).IsValid(&error));
  EXPECT_FALSE(GroundSurface::TorusInside(1, 0).IsValid(&error));
  EXPECT_FALSE(GroundSurface::TorusInside(1, 2).IsValid(&error));
  EXPECT_NE(error.find("major"), std::string::npos);
  EXPECT_TRUE(GroundSurface::TorusInside(5, 2).IsValid(&error));
}

TEST(GroundSurface, PlaneIsHeightAboveY) {
  const GroundSurface g = GroundSurface::Plane(0.25);
  EXPECT_DOUBLE_EQ(g.HeightAbove({3, 1.0, -2}), 0.75);
  EXPECT_EQ(g.Up({1, 2, 3}), Eigen::Vector3d::UnitY());
  EXPECT_TRUE(g.Project({1, -4, 3}).isApprox(Eigen::Vector3d(1, 0.25, 3)));
}

TEST(GroundSurface, TorusFloorByHand) {
  // R = 5, r = 2: the tube's lowest line is the circle of radius 5 on y = 0,
  // its centre line the circle of radius 5 at y = 2.
  const GroundSurface g = GroundSurface::TorusInside(5, 2);
  EXPECT_NEAR(g.HeightAbove({5, 0, 0}), 0, 1e-12);
  EXPECT_NEAR(g.HeightAbove({0, 0.5, -5}), 0.5, 1e-12);
  EXPECT_TRUE(g.Up({0, 0.5, -5}).isApprox(Eigen::Vector3d::UnitY()));
  // On the outer wall at the centre line's height: up points back towards the axis.
  EXPECT_NEAR(g.HeightAbove({6.5, 2, 0}), 0.5, 1e-12);
  EXPECT_TRUE(g.Up({6.5, 2, 0}).isApprox(Eigen::Vector3d(-1, 0, 0)));
  // 45 degrees round the tube: the nearest floor point is on the tube circle.
  const Eigen::Vector3d p(5 + 1.0 / std::sqrt(2.0), 2 - 1.0 / std::sqrt(2.0), 0);  // 1 m from the centre line
  EXPECT_NEAR(g.HeightAbove(p), 1, 1e-12);
  const Eigen::Vector3d q = g.Project(p);
  EXPECT_NEAR((q - Eigen::Vector3d(5, 2, 0)).norm(), 2, 1e-12);
  EXPECT_NEAR(g.HeightAbove(q), 0, 1e-12);
  // Under the floor is negative.
  EXPECT_NEAR(g.HeightAbove({5, -0.1, 0}), -0.1, 1e-12);
}

}  // namespace
}  // namespace mocap
