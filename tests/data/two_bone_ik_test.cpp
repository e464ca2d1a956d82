// Analytic two-bone IK against hand-worked triangles.
#include "data/two_bone_ik.h"

#include <gtest/gtest.h>

namespace mocap {
namespace {

using Vec = Eigen::Vector3d;

TEST(TwoBoneIk, UnreachableGoalsAreClampedNotNan) {
  // Too far (7 > 3 + 4) and too near (0.5 < 4 - 3): the chain stops at its
  // (margin-shrunk) limits, says so, and stays finite.
  const auto far = SolveTwoBoneIk<double>(Vec::Zero(), 3, 4, Vec(7, 0, 0), Vec::UnitY());
  EXPECT_FALSE(far.reached);
  EXPECT_NEAR(far.end.x(), 7 * (1 - 1e-4), 1e-9);
  EXPECT_NEAR((far.mid - Vec::Zero()).norm(), 3, 1e-9);
  EXPECT_NEAR((far.end - far.mid).norm(), 4, 1e-9);
  const auto near = SolveTwoBoneIk<double>(Vec::Zero(), 3, 4, Vec(0.5, 0, 0), Vec::UnitY());
  EXPECT_FALSE(near.reached);
  EXPECT_TRUE(near.mid.allFinite() && near.end.allFinite());
  EXPECT_NEAR((near.end - near.mid).norm(), 4, 1e-9);
}

TEST(TwoBoneIk, ThreeFourFiveTriangle) {
  // Root at the origin, bones 3 and 4, goal 5 away on +x, knee towards +y:
  // cos(alpha) = (9 + 25 - 16) / (2 * 3 * 5) = 0.6, so mid = 3 (0.6, 0.8) = (1.8, 2.4),
  // and the angle at the middle joint is 90 degrees.
  const auto s = SolveTwoBoneIk<double>(Vec::Zero(), 3, 4, Vec(5, 0, 0), Vec(0.3, 2, 0));
  EXPECT_TRUE(s.reached);
  EXPECT_NEAR((s.mid - Vec(1.8, 2.4, 0)).norm(), 0, 1e-12);
  EXPECT_NEAR((s.end - Vec(5, 0, 0)).norm(), 0, 1e-12);
  EXPECT_NEAR((s.mid).dot(s.end - s.mid), 0, 1e-12);
  // The bend direction picks the side: -z puts the knee at (1.8, 0, -2.4).
  const auto t = SolveTwoBoneIk<double>(Vec::Zero(), 3, 4, Vec(5, 0, 0), -Vec::UnitZ());
  EXPECT_NEAR((t.mid - Vec(1.8, 0, -2.4)).norm(), 0, 1e-12);
  // A bend direction along the root-goal line falls back to fallback_bend.
  const auto u = SolveTwoBoneIk<double>(Vec::Zero(), 3, 4, Vec(5, 0, 0), Vec::UnitX(), Vec::UnitY());
  EXPECT_NEAR((u.mid - Vec(1.8, 2.4, 0)).norm(), 0, 1e-12);
}

TEST(TwoBoneIk, RotationsMoveAPosedLegOntoTheSolution) {
  // A straight-down leg (hip 1 m up, bones 0.5 + 0.5) asked to put its ankle
  // at (0, 0.2, 0.3) with the knee forward (+z).
  const Vec hip(0, 1, 0), knee(0, 0.5, 0), ankle(0, 0, 0), goal(0, 0.2, 0.3);
  const auto s = SolveTwoBoneIk<double>(hip, 0.5, 0.5, goal, Vec::UnitZ());
  ASSERT_TRUE(s.reached);
  EXPECT_GT(s.mid.z(), 0.3) << "knee forward of the hip-goal line";
  Eigen::Quaterniond dr, dm;
  TwoBoneIkRotations<double>(hip, knee, ankle, s, &dr, &dm);
  const Vec new_knee = hip + dr * (knee - hip);
  const Vec new_ankle = new_knee + dm * (dr * (ankle - knee));
  EXPECT_NEAR((new_knee - s.mid).norm(), 0, 1e-12);
  EXPECT_NEAR((new_ankle - goal).norm(), 0, 1e-12);
}

}  // namespace
}  // namespace mocap
