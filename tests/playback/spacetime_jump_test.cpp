// The space-time jump planner against what can be worked by hand:
// - a vertical jump from rest, no reach limit: the least-effort push-off is the
//   cubic that leaves the standing height at rest and comes back to it at the
//   launch speed v over P (for E = integral |c'' - g|^2, whose minimiser with
//   these ends is that cubic: a crouch of 4 v P / 27 at 2P/3; on samples, the
//   cubic with the sampled ends' slopes);
// - the launch velocity flies the centre of mass to `land` exactly;
// - a tight reach keeps the pelvis within it;
// - landing: from the touchdown velocity back to rest, the mirror crouch;
// - effort below the ballistic blend's (an instant launch) on the same samples.
#include "playback/spacetime_jump.h"

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <cmath>
#include <cstdio>

namespace mocap {
namespace {

const Eigen::Vector3d kG(0, -9.81, 0);

TEST(SpaceTimeJump, AVerticalJumpFromRestCrouchesByTheCubic) {
  SpaceTimeJumpOptions o;
  o.height_weight = 1e4;  // take off at the standing height
  JumpPhase p;
  p.start = Eigen::Vector3d(0, 1.0, 0);
  p.flight_seconds = 0.6;
  p.land = p.start;  // straight up and down: v = g T / 2 upwards
  p.takeoff_height = 1.0;
  JumpPath path;
  ASSERT_TRUE(PlanPushOff(p, o, &path).ok());
  const double v = 9.81 * 0.6 / 2, P = o.push_seconds;
  EXPECT_NEAR(path.end_velocity.y(), v, 1e-9 + 0.01 * v);  // launched from (nearly) the standing height
  double lowest = 1e9, at = 0;
  for (size_t i = 0; i < path.samples.size(); ++i)
    if (path.samples[i].y() < lowest) lowest = path.samples[i].y(), at = i * path.step;
  // The least-effort path is a cubic (the sum's stationarity makes its second
  // differences affine). On the samples, the fixed velocities are differences:
  // (c_0 - c_{-1}) / h = 0 is p'(-h/2), (c_{N+1} - c_N) / h = v + g h / 2 is
  // p'(P + h/2). The cubic p with p(0) = 1, p(P) = y_N and those slopes, by hand:
  const double h = path.step, yn = path.samples.back().y(), vend = path.end_velocity.y() - 9.81 * h / 2;
  Eigen::Matrix4d A;
  Eigen::Vector4d rhs(1.0, yn, 0.0, vend);
  const double t0 = -h / 2, t1 = P + h / 2;
  A << 1, 0, 0, 0, 1, P, P * P, P * P * P, 0, 1, 2 * t0, 3 * t0 * t0, 0, 1, 2 * t1, 3 * t1 * t1;
  const Eigen::Vector4d k = A.lu().solve(rhs);  // p = k0 + k1 t + k2 t^2 + k3 t^3
  const double disc = k[2] * k[2] - 3 * k[3] * k[1];
  const double t_min = (-k[2] + std::sqrt(disc)) / (3 * k[3]);
  const double depth = 1.0 - (k[0] + k[1] * t_min + k[2] * t_min * t_min + k[3] * t_min * t_min * t_min);
  std::printf(
      "[ figures  ] take-off %.4f m below standing at %.3f m/s; crouch %.4f m at %.3f s (the cubic: %.4f m "
      "at %.3f s; continuous 4vP/27 = %.4f); effort %.1f\n",
      1.0 - yn, path.end_velocity.y(), 1.0 - lowest, at, depth, t_min, 4 * v * P / 27, path.effort);
  EXPECT_NEAR(1.0 - lowest, depth, 2e-3 * depth + 1e-4);
  EXPECT_NEAR(at, t_min, path.step);
  // The flight from the take-off sample with that velocity lands on `land`.
  const Eigen::Vector3d c =
      path.samples.back() + path.end_velocity * p.flight_seconds + 0.5 * kG * p.flight_seconds * p.flight_seconds;
  EXPECT_LT((c - p.land).norm(), 1e-9);
}

TEST(SpaceTimeJump, TheReachHoldsTheHipsNearThePlantedFeet) {
  SpaceTimeJumpOptions o;
  JumpPhase p;
  p.start = Eigen::Vector3d(0, 0.95, 0);
  p.start_velocity = Eigen::Vector3d(0, 0, 1.2);  // walking forward
  p.flight_seconds = 0.7;
  p.land = Eigen::Vector3d(0.9, 0.95, 1.2);
  p.takeoff_height = 0.95;
  p.planted = {Eigen::Vector3d(-0.1, 0.08, 0), Eigen::Vector3d(0.1, 0.08, 0.1)};
  p.hip_from_com = {Eigen::Vector3d(-0.1, -0.05, 0), Eigen::Vector3d(0.1, -0.05, 0)};
  p.reach = 0.86;
  JumpPath free, held;
  JumpPhase unlimited = p;
  unlimited.reach = 10;
  ASSERT_TRUE(PlanPushOff(unlimited, o, &free).ok());
  ASSERT_TRUE(PlanPushOff(p, o, &held).ok());
  double free_worst = 0;
  for (const Eigen::Vector3d& c : free.samples)
    for (size_t k = 0; k < 2; ++k) free_worst = std::max(free_worst, (c + p.hip_from_com[k] - p.planted[k]).norm());
  std::printf("[ figures  ] hip to ankle at most %.3f m free, %.3f m past the 0.86 m reach held; effort %.1f / %.1f\n",
              free_worst, held.worst_reach, free.effort, held.effort);
  EXPECT_GT(free_worst, p.reach + 0.02) << "the case needs the limit";
  EXPECT_LT(held.worst_reach, 2e-3);
  EXPECT_GE(held.effort, free.effort);
}

TEST(SpaceTimeJump, LandingAbsorbsAndEndsOnTheClip) {
  SpaceTimeJumpOptions o;
  JumpPhase p;
  p.start = Eigen::Vector3d(0, 1.0, 0);
  p.start_velocity = Eigen::Vector3d(0, -3.0, 0.5);
  p.end = Eigen::Vector3d(0, 1.0, 0.3);
  p.end_velocity = Eigen::Vector3d(0, 0, 1.0);
  JumpPath path;
  ASSERT_TRUE(PlanLanding(p, o, &path).ok());
  EXPECT_LT((path.samples.front() - p.start).norm(), 1e-12);
  EXPECT_LT((path.samples.back() - p.end).norm(), 1e-12);
  double lowest = 1e9;
  for (const Eigen::Vector3d& c : path.samples) lowest = std::min(lowest, c.y());
  EXPECT_LT(lowest, 0.95) << "the knees give";
  // Against the ballistic blend's landing on the same samples: stop dead at touchdown, then follow the end path.
  std::vector<Eigen::Vector3d> blend = {p.start - p.start_velocity * o.step};
  for (size_t i = 0; i < path.samples.size(); ++i)
    blend.push_back(p.start + (p.end - p.start) * (static_cast<double>(i) / (path.samples.size() - 1)));
  blend.push_back(p.end + p.end_velocity * o.step);
  const double ballistic = PathEffort(blend, o.step);
  std::printf("[ figures  ] landing effort %.1f against the ballistic blend's %.1f\n", path.effort, ballistic);
  EXPECT_LT(path.effort, ballistic);
}

TEST(SpaceTimeJump, RefusesBadInput) {
  SpaceTimeJumpOptions o;
  o.step = 0;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  JumpPath path;
  JumpPhase p;
  EXPECT_FALSE(PlanPushOff(p, o, &path).ok());
  o = SpaceTimeJumpOptions();
  p.start.x() = std::nan("");
  EXPECT_FALSE(PlanPushOff(p, o, &path).ok());
  p = JumpPhase();
  p.flight_seconds = 0;
  EXPECT_FALSE(PlanPushOff(p, o, &path).ok());
}

}  // namespace
}  // namespace mocap
