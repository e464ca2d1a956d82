#include "playback/torus_physics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "data/kinematics.h"
#include "data/pman.h"
#include "playback/engine.h"

namespace mocap {
namespace {

TEST(TorusPhysics, RefusesInvalidOptions) {
  TorusFrame torus;
  RollingBall ball;
  RollingBallOptions b;
  b.radius = 2.0;  // more than minor / 2
  EXPECT_FALSE(ball.Create(torus, b).ok());
  b = RollingBallOptions();
  b.v_keys.pop_back();
  EXPECT_FALSE(ball.Create(torus, b).ok());
  TorusJumpOptions j;
  j.flight_seconds = 0;
  std::string why;
  EXPECT_FALSE(j.IsValid(&why));
  j = TorusJumpOptions();
  j.cooldown_seconds = 0.1;  // shorter than settle
  EXPECT_FALSE(j.IsValid(&why));
  Motion empty;
  EXPECT_FALSE(WrapMotionOntoRing(torus, 0, &empty).ok());
}

TEST(TorusPhysics, SurfaceIsTheGroundSurfaceTorus) {
  TorusFrame t;
  const GroundSurface g = t.Ground();
  for (double u : {0.0, 1.0, -2.5})
    for (double v : {0.0, 0.7, -1.9, 3.0}) {
      EXPECT_NEAR(g.HeightAbove(t.Surface(u, v)), 0.0, 1e-12);
      EXPECT_LT((g.Up(t.Surface(u, v) + 0.1 * g.Up(t.Surface(u, v))) + t.TubeDirection(u, v)).norm(), 1e-9);
    }
  EXPECT_NEAR(t.Surface(0.3, 0).y(), 0.0, 1e-12);  // the bottom line lies on y = 0
  // RingFrame: origin on the bottom line, z along increasing u.
  const Rigid3d f = t.RingFrame(0.4);
  EXPECT_NEAR((f.translation - t.Surface(0.4, 0)).norm(), 0.0, 1e-12);
  const Eigen::Vector3d ahead = (t.Surface(0.4 + 1e-6, 0) - t.Surface(0.4 - 1e-6, 0)).normalized();
  EXPECT_NEAR((f.rotation * Eigen::Vector3d::UnitZ() - ahead).norm(), 0.0, 1e-6);
}

// Restitution 1: |v| is kept at each bounce and the flight between is exact,
// so the energy per unit mass stays within 1% over 1000 bounces.
TEST(TorusPhysics, LightKeepsItsEnergyOverAThousandBounces) {
  TorusFrame t;
  BouncingLight light(t, Eigen::Vector3d(-6.0, 1.6, 0.0), Eigen::Vector3d(0.4, 0.0, 0.9), 1.0);
  Engine e;
  ASSERT_TRUE(e.Create({1.0 / 240}).ok());
  e.Add(&light);
  const double e0 = light.Energy();
  const GroundSurface g = t.Ground();
  double worst = 0, lowest_clearance = 1e9;
  while (light.bounces() < 1000 && e.time() < 5000) {
    e.Advance(1.0 / 30);
    worst = std::max(worst, std::abs(light.Energy() - e0) / e0);
    lowest_clearance = std::min(lowest_clearance, g.HeightAbove(light.position()) - light.radius());
  }
  EXPECT_GE(light.bounces(), 1000);
  EXPECT_LT(worst, 0.01);
  EXPECT_GE(lowest_clearance, -1e-9);
  std::printf("[ figures  ] 1000 bounces: worst relative energy error %.3g, lowest clearance %.3g m\n", worst,
              lowest_clearance);
}

TEST(TorusPhysics, NoTunnellingAtTenTimesTheStep) {
  TorusFrame t;
  const GroundSurface g = t.Ground();
  for (double restitution : {1.0, 0.8}) {
    BouncingLight light(t, Eigen::Vector3d(-5.0, 2.5, 1.0), Eigen::Vector3d(9.0, 4.0, -6.0), restitution);
    Engine e;
    ASSERT_TRUE(e.Create({10.0 / 240}).ok());
    e.Add(&light);
    const double e0 = light.Energy();
    double lowest = 1e9;
    for (int f = 0; f < 3000; ++f) {
      e.Advance(10.0 / 240);
      lowest = std::min(lowest, g.HeightAbove(light.position()) - light.radius());
    }
    EXPECT_GE(lowest, -1e-9) << restitution;
    EXPECT_GT(light.bounces(), 100);
    if (restitution == 1.0)
      EXPECT_NEAR(light.Energy(), e0, 0.01 * e0);
    else
      EXPECT_LT(light.Energy(), 0.9 * e0);
  }
}

// The material point of the ball at the contact has zero velocity: central
// differences of the integrated orientation and the path over one step.
TEST(TorusPhysics, RollingBallContactPointDoesNotSlip) {
  TorusFrame t;
  RollingBall ball;
  ASSERT_TRUE(ball.Create(t, {}).ok());
  Engine e;
  const double h = 1e-4;
  ASSERT_TRUE(e.Create({h}).ok());
  e.Add(&ball);
  double worst = 0, fastest = 0;
  for (double t_check : {1.3, 3.1, 5.55}) {
    e.Advance(t_check - h - e.time());
    const Eigen::Vector3d c0 = ball.centre();
    const Eigen::Quaterniond q0 = ball.orientation();
    e.Advance(h);
    const Eigen::Vector3d c1 = ball.centre();
    const Eigen::Quaterniond q1 = ball.orientation();
    e.Advance(h);
    const Eigen::Vector3d c2 = ball.centre();
    const Eigen::Quaterniond q2 = ball.orientation();
    Eigen::Vector3d c, v, n;
    ball.PathAt(e.time() - h, &c, &v, &n);
    const Eigen::Vector3d contact = c1 - ball.radius() * n;
    EXPECT_NEAR(t.Ground().HeightAbove(contact), 0.0, 1e-9);
    const Eigen::Vector3d body_point = q1.conjugate() * (contact - c1);
    const Eigen::Vector3d velocity = ((c2 + q2 * body_point) - (c0 + q0 * body_point)) / (2 * h);
    worst = std::max(worst, velocity.norm());
    fastest = std::max(fastest, ((c2 - c0) / (2 * h)).norm());
  }
  EXPECT_LT(worst, 1e-6);
  EXPECT_GT(fastest, 1.0);  // the ball does move: a frozen one would pass trivially
  std::printf("[ figures  ] contact point speed %.3g m/s (centre %.3g m/s)\n", worst, fastest);
}

// The 8 s pman walk wrapped onto the default torus's ring, and its rolling ball.
Status WalkWithTheBall(Skeleton* s, Motion* m, RollingBall* ball) {
  const TorusFrame t;
  PmanWalkOptions w;
  w.seconds = 8;
  MOCAP_RETURN_IF_ERROR(PmanWalk(w, s, m, nullptr));
  MOCAP_RETURN_IF_ERROR(WrapMotionOntoRing(t, 0.0, m));
  return ball->Create(t, {});
}

// The character jumps when the ball comes; in flight the body's centre of
// mass is on the closed-form parabola, every drawn pose has its centre of mass
// there, the angular momentum (with spin) is constant; it lands at the
// computed point.
TEST(TorusPhysics, CharacterJumpsBallisticallyAndKeepsItsSpin) {
  Skeleton s;
  Motion m;
  RollingBall ball;
  ASSERT_TRUE(WalkWithTheBall(&s, &m, &ball).ok());
  TorusJumpOptions j;
  j.spin = 2.5;
  TorusCharacter ch;
  ASSERT_TRUE(ch.Create(s, m, j, &ball).ok());
  Engine e;
  ASSERT_TRUE(e.Create({1.0 / 240}).ok());
  e.Add(&ch);  // the character before the ball: order must not matter
  e.Add(&ball);
  bool was_flying = false;
  Eigen::Vector3d p0 = Eigen::Vector3d::Zero(), v0 = p0, L0 = p0;
  double t0 = 0, worst_path = 0, worst_L = 0, worst_pose = 0;
  int flights = 0;
  while (e.time() < 7.5) {
    e.Advance(1.0 / 240);
    if (ch.in_flight() && !was_flying) {
      p0 = ch.body().position;
      v0 = ch.body().velocity();
      L0 = ch.body().angular_momentum;
      t0 = e.time();
      ++flights;
      EXPECT_GT(L0.norm(), 1.0);
    } else if (ch.in_flight()) {
      const double tau = e.time() - t0;
      const Eigen::Vector3d expected = p0 + v0 * tau + 0.5 * Eigen::Vector3d(0, -9.81, 0) * tau * tau;
      worst_path = std::max(worst_path, (ch.body().position - expected).norm());
      worst_L = std::max(worst_L, (ch.body().angular_momentum - L0).norm());
      std::vector<Rigid3d> pose;
      ch.Pose(&pose);
      worst_pose = std::max(worst_pose, (ch.CentreOfMass(pose) - ch.body().position).norm());
    } else if (was_flying) {
      // Landed: `jump_distance` from where the clip's centre of mass is now, sideways.
      const Eigen::Vector3d off = ch.body().position - ch.ClipCentreOfMass(e.time());
      EXPECT_NEAR(off.norm(), j.jump_distance, 0.02);
      EXPECT_NEAR(off.y(), 0.0, 0.02);
    }
    was_flying = ch.in_flight();
  }
  EXPECT_GE(flights, 1);
  EXPECT_EQ(flights, ch.jumps());
  EXPECT_LT(worst_path, 1e-9);
  EXPECT_LT(worst_L, 1e-9);
  EXPECT_LT(worst_pose, 1e-9);
  // The centre of mass is not the root: the model puts it where the bones are.
  std::vector<Rigid3d> pose;
  ch.Pose(&pose);
  EXPECT_GT((ch.CentreOfMass(pose) - pose[0].translation).norm(), 0.01);
}

// The space-time jump (space_time): the same walk and ball. In the push-off
// the ankles in contact stay within 1 mm of where they stood, the centre of mass
// crouches below its standing height and leaves at the planned velocity; in
// flight it is on the parabola within 1 mm; in the landing the ankles stay
// within 1 mm of where they touched down; each jump's effort is
// below the ballistic blend's on the same samples.
TEST(TorusPhysics, SpaceTimeJumpCrouchesHoldsTheFeetAndCostsLessEffort) {
  Skeleton s;
  Motion m;
  RollingBall ball;
  ASSERT_TRUE(WalkWithTheBall(&s, &m, &ball).ok());
  TorusJumpOptions j;
  j.space_time = true;
  TorusCharacter ch;
  ASSERT_TRUE(ch.Create(s, m, j, &ball).ok());
  ASSERT_GE(ch.ankle_joint(0), 0);
  ASSERT_GE(ch.ankle_joint(1), 0);
  Engine e;
  ASSERT_TRUE(e.Create({1.0 / 240}).ok());
  e.Add(&ball);
  e.Add(&ch);
  bool was_flying = false;
  Eigen::Vector3d p0 = Eigen::Vector3d::Zero(), v0 = p0;
  double t0 = 0, worst_flight = 0, worst_push_foot = 0, worst_land_foot = 0, deepest = 0;
  int flights = 0, push_steps = 0, land_steps = 0;
  std::vector<double> efforts, ballistic;
  std::vector<Rigid3d> pose;
  while (e.time() < 7.5) {
    e.Advance(1.0 / 240);
    ch.Pose(&pose);
    const Eigen::Vector3d c = ch.CentreOfMass(pose);
    if (ch.pushing_off() || ch.landing()) {
      ASSERT_FALSE(ch.planted_ankles().empty());
      double worst = 0;
      for (const Eigen::Vector3d& a : ch.planted_ankles()) {
        double nearest = 1e9;
        for (int leg = 0; leg < 2; ++leg)
          nearest = std::min(nearest, (pose[ch.ankle_joint(leg)].translation - a).norm());
        worst = std::max(worst, nearest);
      }
      (ch.pushing_off() ? worst_push_foot : worst_land_foot) =
          std::max(ch.pushing_off() ? worst_push_foot : worst_land_foot, worst);
      (ch.pushing_off() ? push_steps : land_steps)++;
      if (ch.pushing_off()) deepest = std::max(deepest, ch.ClipCentreOfMass(e.time()).y() - c.y());
    }
    if (ch.in_flight() && !was_flying) {
      p0 = ch.body().position;
      v0 = ch.body().velocity();
      t0 = e.time();
      ++flights;
      efforts.push_back(ch.last_effort());
      ballistic.push_back(ch.last_ballistic_effort());
    } else if (ch.in_flight()) {
      const double tau = e.time() - t0;
      const Eigen::Vector3d expected = p0 + v0 * tau + 0.5 * Eigen::Vector3d(0, -9.81, 0) * tau * tau;
      worst_flight = std::max(worst_flight, (c - expected).norm());
    }
    if (!ch.in_flight() && was_flying) {
      efforts.back() = ch.last_effort();  // push-off + landing, once landed
      ballistic.back() = ch.last_ballistic_effort();
    }
    was_flying = ch.in_flight();
  }
  std::printf(
      "[ figures  ] %d jumps; push-off %d steps, ankles within %.4f mm, crouch %.3f m; flight centre of mass "
      "within %.2e m of the parabola; landing %d steps, ankles within %.4f mm\n",
      flights, push_steps, 1e3 * worst_push_foot, deepest, worst_flight, land_steps, 1e3 * worst_land_foot);
  ASSERT_GE(flights, 1);
  EXPECT_GT(push_steps, 0);
  EXPECT_GT(land_steps, 0);
  EXPECT_LT(worst_push_foot, 1e-3);
  EXPECT_LT(worst_land_foot, 1e-3);
  EXPECT_LT(worst_flight, 1e-3);
  EXPECT_GT(deepest, 0.03) << "a crouch before take-off";
  for (size_t i = 0; i < efforts.size(); ++i) {
    std::printf("[ figures  ] jump %zu: effort %.1f against the ballistic blend's %.1f (m^2/s^3)\n", i, efforts[i],
                ballistic[i]);
    EXPECT_LT(efforts[i], ballistic[i]);
  }
}

// The mass model by hand: two 1 m bones, one up and one forward, both of the
// capsule's largest radius, so equal masses at their midpoints; the inertia
// of the pair about their centre of mass from the cylinder and parallel-axis
// formulas.
TEST(TorusPhysics, CentreOfMassAndInertiaByHand) {
  Skeleton s;
  s.joints.resize(3);
  s.joints[0].name = "root";
  s.joints[1].name = "a";
  s.joints[1].parent = 0;
  s.joints[1].rest_translation = Eigen::Vector3d(0, 1, 0);
  s.joints[2].name = "b";
  s.joints[2].parent = 1;
  s.joints[2].rest_translation = Eigen::Vector3d(0, 0, 1);
  Motion m;
  m.InitRest(s, 1, 30);
  TorusJumpOptions o;
  o.mass = 10;
  TorusCharacter ch;
  ASSERT_TRUE(ch.Create(s, m, o, nullptr).ok());
  std::vector<Rigid3d> pose;
  ch.Pose(&pose);
  const Eigen::Vector3d c = ch.CentreOfMass(pose);
  EXPECT_LT((c - Eigen::Vector3d(0, 0.75, 0.25)).norm(), 1e-12);
  // Each 5 kg, r = 0.065: rod part m/12, radius part m r^2 / 4; midpoints
  // (0, .5, 0) and (0, 1, .5) are (0, -.25, -.25) and (0, .25, .25) from c.
  const double rod = 5.0 / 12.0, rad = 5.0 * 0.065 * 0.065 / 4.0, par = 2 * 5.0 * 0.125;
  Eigen::Matrix3d expected;
  expected << 2 * rod + 2 * rad + par, 0, 0,            //
      0, rod + 3 * rad + 2 * 5.0 * 0.0625, -par / 2.0,  // y: bone b's rod part, both radius parts
      0, -par / 2.0, rod + 3 * rad + 2 * 5.0 * 0.0625;
  EXPECT_LT((ch.InertiaAboutCentreOfMass(pose) - expected).norm(), 1e-12) << ch.InertiaAboutCentreOfMass(pose);
}

}  // namespace
}  // namespace mocap
