// The torus scene's moving objects, each a SimObject for the Engine
// (playback/engine.h), all inside the torus of data/ground_surface.h
// (GroundSurface::TorusInside: axis +Y, tube bottom line = circle of radius
// major on y = 0).
//
// Torus parameters (u, v): u = angle around the ring, v = angle around the
// tube, v = 0 at the tube's bottom, v > 0 towards the outer wall:
//   centre line  C(u)   = (-R cos u, r, R sin u)            (R major, r minor)
//   outward      o(u)   = (-cos u, 0, sin u)
//   tube dir     d(u,v) = cos v (0, -1, 0) + sin v o(u)
//   surface      S(u,v) = C(u) + r d(u,v);  inward normal n = -d.
// dC/du = R (sin u, 0, cos u): increasing u walks "forward" along the ring;
// RingFrame(u) maps a clip's local frame (x left, y up, z forward) onto the
// tube's floor at u, with x pointing towards the torus axis.
// Units: metres, seconds, radians; world Y up, gravity -Y.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "data/ground_surface.h"
#include "data/motion.h"
#include "data/rigid.h"
#include "data/skeleton.h"
#include "data/status.h"
#include "playback/engine.h"
#include "playback/rigid_body.h"
#include "playback/spacetime_jump.h"
#include "playback/spline.h"

namespace mocap {

struct TorusFrame {
  double major = 6.0, minor = 2.5;
  Eigen::Vector3d Centre(double u) const;
  Eigen::Vector3d TubeDirection(double u, double v) const;  // d(u, v), unit
  Eigen::Vector3d Surface(double u, double v) const;
  // world_from_clip at ring angle u: origin on the bottom line, z along dC/du, y up, x inwards.
  Rigid3d RingFrame(double u) const;
  // The ring angle u of a point (Centre(u) = (-major cos u, minor, major sin u)), in (-pi, pi].
  static double RingAngle(const Eigen::Vector3d& p) { return std::atan2(p.z(), -p.x()); }
  GroundSurface Ground() const { return GroundSurface::TorusInside(major, minor); }
};

// A point light bouncing inside the torus: exact ballistic flight within a
// step, continuous collision detection along that path (sampled at most
// `minor / 8` apart, first crossing bisected to 1e-12 of the step), and a
// bounce v' = v_t - restitution * v_n at the contact (n = surface normal).
// The light is a sphere of `radius`: it bounces when its surface touches the wall.
class BouncingLight : public SimObject {
 public:
  BouncingLight(const TorusFrame& torus, const Eigen::Vector3d& position, const Eigen::Vector3d& velocity,
                double restitution = 1.0, double radius = 0.08);
  void Control(double, double) override {}
  void Animate(double t, double dt) override;
  const Eigen::Vector3d& position() const { return position_; }
  const Eigen::Vector3d& velocity() const { return velocity_; }
  double radius() const { return radius_; }
  long long bounces() const { return bounces_; }
  // Energy per unit mass, J/kg: |v|^2 / 2 + g y.
  double Energy() const;
  static constexpr double kGravity = 9.81;

 private:
  double Clearance(const Eigen::Vector3d& p) const;  // distance of the sphere's surface inside the wall
  TorusFrame torus_;
  GroundSurface ground_;
  Eigen::Vector3d position_, velocity_;
  double restitution_, radius_;
  long long bounces_ = 0;
};

// A ball of `radius` rolling without slipping on the torus's inside along a
// path in (u, v): u(t) = u0 + u_rate t, v(t) a Catmull-Rom spline through
// keys (v_keys at v_key_times, clamped outside). Its angular velocity from
// the rolling constraint v_c + w x (-n radius) = 0, w = n x v_c / radius
// (no spin about n), integrated per step at the step's midpoint.
struct RollingBallOptions {
  double radius = 0.45;
  double u0 = 0.9, u_rate = -0.35;  // rad, rad/s
  std::vector<double> v_key_times = {0, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20};
  std::vector<double> v_keys = {0.0, 0.35, -0.3, 0.1, 0.4, -0.4, 0.0, 0.3, -0.2, 0.2, 0.0};
  bool IsValid(const TorusFrame& torus, std::string* error) const;
};

class RollingBall : public SimObject {
 public:
  Status Create(const TorusFrame& torus, const RollingBallOptions& options);
  void Control(double, double) override {}
  void Animate(double t, double dt) override;
  // Path state at time t (analytic): centre, its velocity, the inward normal.
  void PathAt(double t, Eigen::Vector3d* centre, Eigen::Vector3d* velocity, Eigen::Vector3d* normal) const;
  Eigen::Vector3d AngularVelocityAt(double t) const;
  const Eigen::Vector3d& centre() const { return centre_; }
  const Eigen::Quaterniond& orientation() const { return orientation_; }  // world_from_ball
  double radius() const { return options_.radius; }

 private:
  TorusFrame torus_;
  RollingBallOptions options_;
  CatmullRomSpline v_path_;
  Eigen::Vector3d centre_ = Eigen::Vector3d::Zero();
  Eigen::Quaterniond orientation_ = Eigen::Quaterniond::Identity();
};

// Rotates a clip so its root travels along +z (from its first to last frame's
// horizontal root displacement; unchanged if it does not travel), then wraps
// it onto the ring: clip (x, y, z) -> RingFrame(u0 + (z - z_0) / major) * (x - x_0 + lane, y, 0),
// root rotations turned with the frame. `lane` (m, |lane| < minor / 2) walks the
// path off the bottom line, towards the torus axis for lane > 0, where the floor
// rises across the feet. Only the root joint changes.
Status WrapMotionOntoRing(const TorusFrame& torus, double u0, Motion* motion, double lane = 0.0);

// The character: a clip already in the world (wrapped), plus a jump that
// blends a rigid-body flight into it. When the ball's centre comes within
// `trigger_distance` of the root (checked in Control, from the previous step's
// state), or when RequestJump asks (a click in the window), a jump starts: the
// body's centre of mass leaves on the ballistic path that reaches the landing
// point (the clip's centre of mass `flight_seconds` later, moved `jump_distance`
// away from the ball within the floor's tangent plane, along
// `scripted_direction` when that is non-zero, or along the requested
// direction). The body's rigid state (mass, the inertia tensor of the take-off
// pose, momentum, angular momentum with the optional spin about the local up)
// is integrated per step; in flight every pose is the clip's, turned by the
// body's rotation since take-off and placed so that its centre of mass is the
// body's position: the centre of mass follows the parabola exactly and the
// angular momentum is conserved. After landing the offset from the clip (of
// the centre of mass, and the turn) fades out over `settle_seconds`.
//
// Space-time jump (`space_time`): the trigger starts a push-off of
// space_time_options.push_seconds before take-off and the landing an absorption
// of land_seconds, both by PlanPushOff / PlanLanding (playback/spacetime_jump.h):
// the centre of mass on the least-effort path (a crouch before take-off, a give
// at landing), the ankles of the legs in contact (within contact_height of the
// lower ankle's height) held by two-bone IK where they stood at the trigger and
// where they touched down, released over release_seconds after landing; the
// hips within 60-99.5 % of the legs' length from them. Flight is as above, from the
// push-off's take-off state. Legs: hip, knee, ankle joints, found by the names
// hip_l/knee_l/ankle_l (_r) unless given; a rig without them jumps ballistically.
// The effort of each jump (SpaceTimeJumpOptions: squared contact force per unit
// mass over push-off and landing) beside the ballistic blend's on the same samples.
//
// Mass model: each bone (joint to child joint) is a solid cylinder of the
// procedural body's capsule radius (clamp(0.12 length, 0.035, 0.065) m) and
// uniform density, its mass at the bone's midpoint, scaled so all bones weigh
// `mass`; bones shorter than 5 mm weigh nothing.
struct TorusJumpOptions {
  double trigger_distance = 1.6;  // metres, ball centre to root
  double flight_seconds = 0.7;
  double jump_distance = 0.9;  // metres sideways
  double spin = 0.0;           // rad/s about the up axis at take-off
  double settle_seconds = 1.2;
  double cooldown_seconds = 2.0;                                 // after landing, before the next jump
  double mass = 70.0;                                            // kg
  Eigen::Vector3d scripted_direction = Eigen::Vector3d::Zero();  // world; zero = away from the ball
  bool enabled = true;
  bool space_time = false;
  SpaceTimeJumpOptions space_time_options;
  double contact_height = 0.03;    // m above the lower ankle's height: that ankle stands too
  double release_seconds = 0.2;    // after the landing's absorption, the feet return to the clip
  double max_jump_distance = 3.0;  // m: a jump to a point (RequestJumpTo) lands at most this far
  std::array<std::array<int, 3>, 2> legs{{{-1, -1, -1}, {-1, -1, -1}}};  // hip, knee, ankle; -1: by name
  bool IsValid(std::string* error) const;
};

class TorusCharacter : public SimObject {
 public:
  // `motion` in the world (WrapMotionOntoRing), played in a loop from t = 0. `ball` may be null.
  Status Create(const Skeleton& skeleton, const Motion& motion, const TorusJumpOptions& options,
                const RollingBall* ball);
  void Control(double t, double dt) override;
  void Animate(double t, double dt) override;
  // Pose at the engine's current time (after the last Animate), world_from_joint.
  void Pose(std::vector<Rigid3d>* world_from_joint) const;
  // The clip's own root at time t (frames linearly interpolated, looped).
  Rigid3d ClipRoot(double t) const;
  // The whole-body centre of mass of a pose (world_from_joint), and of the clip's own pose at time t.
  Eigen::Vector3d CentreOfMass(const std::vector<Rigid3d>& world_from_joint) const;
  Eigen::Vector3d ClipCentreOfMass(double t) const;
  // The inertia tensor of a pose about its centre of mass, in the root joint's frame, kg m^2.
  Eigen::Matrix3d InertiaAboutCentreOfMass(const std::vector<Rigid3d>& world_from_joint) const;
  // Jump at the next step (when on the ground) along `direction` (world; its
  // part in the floor's tangent plane); false when it has none there.
  bool RequestJump(const Eigen::Vector3d& direction);
  // Jump to land over `point` (a floor point, world): the centre of mass comes
  // down over it (at most max_jump_distance away, along the floor) at the
  // clip's height above the floor. False when it has no direction (straight above).
  bool RequestJumpTo(const Eigen::Vector3d& point);
  const Eigen::Vector3d& jump_direction() const { return jump_direction_; }
  int requested_jumps() const { return requested_jumps_; }
  bool in_flight() const { return in_flight_; }
  // Space-time jump: in the push-off or the landing's absorption, and the
  // ankle points held there (world; empty otherwise).
  bool pushing_off() const { return phase_ == Phase::kPushOff; }
  bool landing() const { return phase_ == Phase::kLanding; }
  const std::vector<Eigen::Vector3d>& planted_ankles() const { return planted_; }
  // The legs' ankle joints (-1: none found) and the efforts of the last jump
  // (push-off + landing, m^2/s^3), planned and the ballistic blend's.
  int ankle_joint(int leg) const { return legs_[leg][2]; }
  double last_effort() const { return last_effort_; }
  double last_ballistic_effort() const { return last_ballistic_effort_; }
  int jumps() const { return jumps_; }
  const RigidBody& body() const { return body_; }
  double time() const { return time_; }

 private:
  enum class Phase { kWalk, kPushOff, kLanding };
  void ClipLocal(double t, std::vector<Eigen::Quaterniond>* r, std::vector<Eigen::Vector3d>* p) const;
  void StartPushOff(double t);
  void PlantLegs(const std::vector<Rigid3d>& pose, JumpPhase* phase);
  // Where the jump's flight brings the centre of mass down at land_time (from `pose`, the take-off's).
  Eigen::Vector3d LandingCentre(double land_time, const std::vector<Rigid3d>& pose) const;
  void StartLanding(double t);
  // Moves the planted legs' ankles onto planted_ (weight 1) or part way.
  void HoldAnkles(double weight, std::vector<Eigen::Quaterniond>* r, std::vector<Eigen::Vector3d>* p,
                  std::vector<Rigid3d>* world) const;
  void ClipPose(double t, std::vector<Rigid3d>* world_from_joint) const;
  struct Segment {
    int from = 0, to = 0;
    double mass = 0, length = 0, radius = 0;
  };
  Skeleton skeleton_;
  std::vector<Segment> segments_;
  Motion motion_;
  TorusJumpOptions options_;
  const RollingBall* ball_ = nullptr;
  RigidBody body_;
  bool in_flight_ = false, want_jump_ = false, requested_ = false;
  int jumps_ = 0, requested_jumps_ = 0;
  Eigen::Vector3d requested_direction_ = Eigen::Vector3d::Zero();
  std::optional<Eigen::Vector3d> requested_target_, jump_target_;
  double time_ = 0, launch_time_ = 0, land_time_ = -1e9, offset_time_ = -1e9;  // offset: the settle's start
  Eigen::Quaterniond launch_rotation_ = Eigen::Quaterniond::Identity();
  Eigen::Vector3d landed_offset_ = Eigen::Vector3d::Zero();
  Eigen::Quaterniond landed_turn_ = Eigen::Quaterniond::Identity();
  Eigen::Vector3d jump_direction_ = Eigen::Vector3d::Zero();
  Phase phase_ = Phase::kWalk;
  std::array<std::array<int, 3>, 2> legs_{{{-1, -1, -1}, {-1, -1, -1}}};
  double push_start_ = 0, landing_end_ = -1e9;
  JumpPath push_path_, landing_path_;
  std::vector<int> planted_legs_;
  std::vector<Eigen::Vector3d> planted_;
  double last_effort_ = 0, last_ballistic_effort_ = 0;
};

}  // namespace mocap
