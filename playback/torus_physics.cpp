#include "playback/torus_physics.h"

#include <algorithm>
#include <cmath>

#include "data/kinematics.h"
#include "data/rotation.h"
#include "data/two_bone_ik.h"

namespace mocap {
namespace {

const Eigen::Vector3d kGravityVector(0, -BouncingLight::kGravity, 0);

Eigen::Vector3d Outward(double u) { return Eigen::Vector3d(-std::cos(u), 0, std::sin(u)); }
Eigen::Vector3d OutwardDu(double u) { return Eigen::Vector3d(std::sin(u), 0, std::cos(u)); }

}  // namespace

Eigen::Vector3d TorusFrame::Centre(double u) const {
  return Eigen::Vector3d(-major * std::cos(u), minor, major * std::sin(u));
}

Eigen::Vector3d TorusFrame::TubeDirection(double u, double v) const {
  return std::cos(v) * Eigen::Vector3d(0, -1, 0) + std::sin(v) * Outward(u);
}

Eigen::Vector3d TorusFrame::Surface(double u, double v) const { return Centre(u) + minor * TubeDirection(u, v); }

Rigid3d TorusFrame::RingFrame(double u) const {
  return Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(u, Eigen::Vector3d::UnitY())),
                 Eigen::Vector3d(-major * std::cos(u), 0, major * std::sin(u)));
}

// ---------------------------------------------------------------- BouncingLight

BouncingLight::BouncingLight(const TorusFrame& torus, const Eigen::Vector3d& position, const Eigen::Vector3d& velocity,
                             double restitution, double radius)
    : torus_(torus),
      ground_(torus.Ground()),
      position_(position),
      velocity_(velocity),
      restitution_(restitution),
      radius_(radius) {}

double BouncingLight::Clearance(const Eigen::Vector3d& p) const { return ground_.HeightAbove(p) - radius_; }

double BouncingLight::Energy() const { return 0.5 * velocity_.squaredNorm() + kGravity * position_.y(); }

void BouncingLight::Animate(double, double dt) {
  double remaining = dt;
  Eigen::Vector3d p0 = position_, v0 = velocity_;
  const auto at = [&](double tau) { return Eigen::Vector3d(p0 + v0 * tau + 0.5 * kGravityVector * tau * tau); };
  for (int hit = 0; hit < 64 && remaining > 0; ++hit) {
    const double length = v0.norm() * remaining + 0.5 * kGravity * remaining * remaining;
    const int n = std::clamp(static_cast<int>(std::ceil(length / (torus_.minor / 8.0))), 1, 1 << 20);
    double lo = 0, hi = -1;
    for (int i = 1; i <= n; ++i) {
      const double tau = remaining * i / n;
      if (Clearance(at(tau)) < 0) {
        lo = remaining * (i - 1) / n;
        hi = tau;
        break;
      }
    }
    if (hi < 0) {  // no contact in this step
      p0 = at(remaining);
      v0 += kGravityVector * remaining;
      remaining = 0;
      break;
    }
    for (int it = 0; it < 200 && hi - lo > 1e-12 * dt; ++it) {
      const double mid = 0.5 * (lo + hi);
      (Clearance(at(mid)) < 0 ? hi : lo) = mid;
    }
    const Eigen::Vector3d p = at(lo);
    Eigen::Vector3d v = v0 + kGravityVector * lo;
    const Eigen::Vector3d n_in = ground_.Up(p);
    const double vn = v.dot(n_in);
    if (vn < 0) v -= (1.0 + restitution_) * vn * n_in;
    ++bounces_;
    remaining -= lo;
    p0 = p;
    v0 = v;
    if (lo == 0 && vn >= 0) break;  // degenerate: touching while leaving; let the next step go on
  }
  position_ = p0;
  velocity_ = v0;
}

// ---------------------------------------------------------------- RollingBall

bool RollingBallOptions::IsValid(const TorusFrame& torus, std::string* error) const {
  std::string e;
  if (!(radius > 0 && radius < 0.5 * torus.minor))
    e = "radius must be in (0, minor / 2)";
  else if (!std::isfinite(u0) || !std::isfinite(u_rate))
    e = "u0 and u_rate must be finite";
  else if (v_keys.size() != v_key_times.size() || v_keys.size() < 2)
    e = "needs >= 2 (time, v) keys";
  else
    for (double v : v_keys)
      if (!(std::abs(v) < 1.4)) e = "v keys must be within +-1.4 rad of the tube bottom";
  if (error) *error = e;
  return e.empty();
}

Status RollingBall::Create(const TorusFrame& torus, const RollingBallOptions& options) {
  std::string why;
  if (!options.IsValid(torus, &why)) return Status::Error("RollingBall: options: " + why);
  torus_ = torus;
  options_ = options;
  std::vector<Eigen::VectorXd> keys;
  for (double v : options.v_keys) keys.push_back(Eigen::VectorXd::Constant(1, v));
  MOCAP_RETURN_IF_ERROR(v_path_.Fit(options.v_key_times, keys));
  Eigen::Vector3d vel, n;
  PathAt(0, &centre_, &vel, &n);
  orientation_ = Eigen::Quaterniond::Identity();
  return Status::Ok();
}

void RollingBall::PathAt(double t, Eigen::Vector3d* centre, Eigen::Vector3d* velocity, Eigen::Vector3d* normal) const {
  const double u = options_.u0 + options_.u_rate * t;
  const double v = v_path_.Evaluate(t)[0], v_dot = v_path_.Derivative(t)[0];
  const double rho = torus_.minor - options_.radius;  // the centre rides a tube of radius rho
  const Eigen::Vector3d d = torus_.TubeDirection(u, v);
  *centre = torus_.Centre(u) + rho * d;
  const Eigen::Vector3d dC_du = torus_.major * OutwardDu(u);
  const Eigen::Vector3d dd_du = std::sin(v) * OutwardDu(u);
  const Eigen::Vector3d dd_dv = -std::sin(v) * Eigen::Vector3d(0, -1, 0) + std::cos(v) * Outward(u);
  *velocity = (dC_du + rho * dd_du) * options_.u_rate + rho * dd_dv * v_dot;
  *normal = -d;
}

Eigen::Vector3d RollingBall::AngularVelocityAt(double t) const {
  Eigen::Vector3d c, v, n;
  PathAt(t, &c, &v, &n);
  return n.cross(v) / options_.radius;
}

void RollingBall::Animate(double t, double dt) {
  orientation_ = (ExpMap(AngularVelocityAt(t + 0.5 * dt) * dt) * orientation_).normalized();
  Eigen::Vector3d v, n;
  PathAt(t + dt, &centre_, &v, &n);
}

// ---------------------------------------------------------------- wrapping

Status WrapMotionOntoRing(const TorusFrame& torus, double u0, Motion* motion, double lane) {
  if (motion->num_frames < 1 || motion->num_joints < 1) return Status::Error("WrapMotionOntoRing: empty motion");
  if (!(std::abs(lane) < 0.5 * torus.minor)) return Status::Error("WrapMotionOntoRing: |lane| must be < minor / 2");
  const Eigen::Vector3d first = motion->root_translation(0);
  const Eigen::Vector3d travel = motion->root_translation(motion->num_frames - 1) - first;
  Eigen::Quaterniond heading = Eigen::Quaterniond::Identity();
  if (std::hypot(travel.x(), travel.z()) > 0.05) {
    // Turn about Y so the travel points along +z.
    heading = Eigen::AngleAxisd(-std::atan2(travel.x(), travel.z()), Eigen::Vector3d::UnitY());
  }
  for (int f = 0; f < motion->num_frames; ++f) {
    const Eigen::Vector3d local = heading * (motion->root_translation(f) - first);
    const Eigen::Vector3d clip(local.x() + lane, motion->root_translation(f).y(), local.z());
    const Rigid3d ring = torus.RingFrame(u0 + clip.z() / torus.major);
    motion->translation(f, 0) = ring * Eigen::Vector3d(clip.x(), clip.y(), 0);
    motion->rotation(f, 0) = (ring.rotation * heading * motion->rotation(f, 0)).normalized();
  }
  return Status::Ok();
}

// ---------------------------------------------------------------- character

bool TorusJumpOptions::IsValid(std::string* error) const {
  std::string e;
  if (!(trigger_distance >= 0 && trigger_distance < 100))
    e = "trigger_distance must be in [0, 100) m";
  else if (!(flight_seconds > 0.05 && flight_seconds < 10))
    e = "flight_seconds must be in (0.05, 10)";
  else if (!(jump_distance >= 0 && jump_distance < 10))
    e = "jump_distance must be in [0, 10) m";
  else if (!std::isfinite(spin) || std::abs(spin) > 100)
    e = "spin must be within +-100 rad/s";
  else if (!(settle_seconds > 0 && settle_seconds < 60))
    e = "settle_seconds must be in (0, 60)";
  else if (!(cooldown_seconds >= settle_seconds && cooldown_seconds < 600))
    e = "cooldown_seconds must be >= settle_seconds";
  else if (!(mass > 0 && mass < 1e4))
    e = "mass must be in (0, 1e4) kg";
  else if (!scripted_direction.allFinite())
    e = "scripted_direction must be finite";
  else if (!(contact_height >= 0 && contact_height < 1))
    e = "contact_height must be in [0, 1) m";
  else if (!(max_jump_distance > 0 && max_jump_distance < 20))
    e = "max_jump_distance must be in (0, 20) m";
  else if (!(release_seconds > 0 && release_seconds < 10))
    e = "release_seconds must be in (0, 10) s";
  else if (!space_time_options.IsValid(&e))
    e = "space_time_options: " + e;
  if (error) *error = e;
  return e.empty();
}

Status TorusCharacter::Create(const Skeleton& skeleton, const Motion& motion, const TorusJumpOptions& options,
                              const RollingBall* ball) {
  std::string why;
  if (!options.IsValid(&why)) return Status::Error("TorusCharacter: options: " + why);
  MOCAP_RETURN_IF_ERROR(motion.Validate(skeleton));
  if (motion.num_frames < 1) return Status::Error("TorusCharacter: the motion has no frames");
  skeleton_ = skeleton;
  motion_ = motion;
  options_ = options;
  ball_ = ball;
  // Bones as uniform solid cylinders of the procedural body's radius.
  segments_.clear();
  std::vector<Rigid3d> rest;
  RestPose(skeleton, &rest);
  double volume = 0;
  for (int j = 0; j < skeleton.num_joints(); ++j) {
    const int parent = skeleton.joints[j].parent;
    if (parent < 0) continue;
    const double length = (rest[j].translation - rest[parent].translation).norm();
    if (length < 0.005) continue;
    const double radius = std::clamp(0.12 * length, 0.035, 0.065);
    segments_.push_back({parent, j, M_PI * radius * radius * length, length, radius});
    volume += segments_.back().mass;
  }
  if (segments_.empty()) return Status::Error("TorusCharacter: the skeleton has no bone longer than 5 mm");
  for (Segment& g : segments_) g.mass *= options.mass / volume;
  body_ = RigidBody();
  body_.mass = options.mass;
  std::vector<Rigid3d> first;
  ClipPose(0.0, &first);
  body_.inertia_body = InertiaAboutCentreOfMass(first);
  in_flight_ = want_jump_ = requested_ = false;
  jumps_ = requested_jumps_ = 0;
  time_ = 0;
  land_time_ = landing_end_ = offset_time_ = -1e9;
  phase_ = Phase::kWalk;
  planted_.clear();
  planted_legs_.clear();
  // The legs for the space-time jump's foot holds: given, else by name; a
  // chain that is not hip -> knee -> ankle is no leg.
  const char* names[2][3] = {{"hip_l", "knee_l", "ankle_l"}, {"hip_r", "knee_r", "ankle_r"}};
  for (int leg = 0; leg < 2; ++leg) {
    std::array<int, 3> j = options.legs[leg];
    for (int k = 0; k < 3; ++k)
      if (j[k] < 0) j[k] = skeleton.FindJoint(names[leg][k]);
    const bool chain = j[0] >= 0 && j[1] >= 0 && j[2] >= 0 && j[0] < skeleton.num_joints() &&
                       j[1] < skeleton.num_joints() && j[2] < skeleton.num_joints() &&
                       skeleton.joints[j[1]].parent == j[0] && skeleton.joints[j[2]].parent == j[1];
    legs_[leg] = chain ? j : std::array<int, 3>{-1, -1, -1};
  }
  return Status::Ok();
}

Eigen::Vector3d TorusCharacter::CentreOfMass(const std::vector<Rigid3d>& w) const {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const Segment& g : segments_) sum += g.mass * 0.5 * (w[g.from].translation + w[g.to].translation);
  return sum / options_.mass;
}

Eigen::Matrix3d TorusCharacter::InertiaAboutCentreOfMass(const std::vector<Rigid3d>& w) const {
  // Each cylinder: m L^2 / 12 (I - a a^T) about its midpoint (its thin-rod
  // part; the radius term m r^2 / 4 (I + a a^T) beside it), then moved to the
  // centre of mass by the parallel-axis theorem; expressed in the root's frame.
  const Eigen::Vector3d c = CentreOfMass(w);
  const Eigen::Matrix3d R = w[0].rotation.toRotationMatrix();
  Eigen::Matrix3d I = Eigen::Matrix3d::Zero();
  const Eigen::Matrix3d id = Eigen::Matrix3d::Identity();
  for (const Segment& g : segments_) {
    const Eigen::Vector3d axis = R.transpose() * (w[g.to].translation - w[g.from].translation);
    const Eigen::Vector3d a = axis.norm() > 0 ? Eigen::Vector3d(axis.normalized()) : Eigen::Vector3d::UnitY();
    const Eigen::Vector3d r = R.transpose() * (0.5 * (w[g.from].translation + w[g.to].translation) - c);
    I += g.mass * g.length * g.length / 12.0 * (id - a * a.transpose()) +
         g.mass * g.radius * g.radius / 4.0 * (id + a * a.transpose()) +
         g.mass * (r.squaredNorm() * id - r * r.transpose());
  }
  return 0.5 * (I + I.transpose());
}

void TorusCharacter::ClipPose(double t, std::vector<Rigid3d>* world_from_joint) const {
  std::vector<Eigen::Quaterniond> r;
  std::vector<Eigen::Vector3d> p;
  ClipLocal(t, &r, &p);
  world_from_joint->resize(r.size());
  ForwardKinematics(skeleton_, r.data(), p.data(), world_from_joint->data());
}

Eigen::Vector3d TorusCharacter::ClipCentreOfMass(double t) const {
  std::vector<Rigid3d> w;
  ClipPose(t, &w);
  return CentreOfMass(w);
}

Eigen::Vector3d TorusCharacter::LandingCentre(double land_time, const std::vector<Rigid3d>& pose) const {
  const Eigen::Vector3d clip = ClipCentreOfMass(land_time);
  if (!jump_target_) return clip + options_.jump_distance * jump_direction_;
  // Over the target at the clip's height above its own floor (y = 0 at the
  // bottom line), at most max_jump_distance from where the jump starts.
  const Eigen::Vector3d from = CentreOfMass(pose);
  Eigen::Vector3d across = *jump_target_ - from;
  across.y() = 0;
  if (across.norm() > options_.max_jump_distance) across *= options_.max_jump_distance / across.norm();
  return Eigen::Vector3d(from.x() + across.x(), jump_target_->y() + clip.y(), from.z() + across.z());
}

bool TorusCharacter::RequestJumpTo(const Eigen::Vector3d& point) {
  if (!point.allFinite()) return false;
  std::vector<Rigid3d> pose;
  Pose(&pose);
  if (!RequestJump(point - pose[0].translation)) return false;
  requested_target_ = point;
  return true;
}

bool TorusCharacter::RequestJump(const Eigen::Vector3d& direction) {
  if (!direction.allFinite()) return false;
  Eigen::Vector3d d = direction;
  d.y() = 0;  // within the floor's tangent plane at the bottom line (up = +Y), as the dodge
  if (d.norm() < 1e-6) return false;
  requested_direction_ = d.normalized();
  requested_target_.reset();
  requested_ = true;
  return true;
}

void TorusCharacter::ClipLocal(double t, std::vector<Eigen::Quaterniond>* r, std::vector<Eigen::Vector3d>* p) const {
  const int n = motion_.num_joints;
  r->resize(n);
  p->resize(n);
  const double length = motion_.duration();
  int loop = 0;
  double tt = std::max(t, 0.0);
  if (length > 0 && tt > length) {
    loop = static_cast<int>(std::floor(tt / length));
    tt -= loop * length;
  }
  const double f = length > 0 ? tt * motion_.frame_rate : 0.0;
  const int i = std::clamp(static_cast<int>(std::floor(f)), 0, motion_.num_frames - 1);
  const int k = std::min(i + 1, motion_.num_frames - 1);
  const double a = std::clamp(f - i, 0.0, 1.0);
  for (int j = 0; j < n; ++j) {
    (*r)[j] = motion_.rotation(i, j).slerp(a, motion_.rotation(k, j));
    (*p)[j] = (1 - a) * motion_.translation(i, j) + a * motion_.translation(k, j);
  }
  if (loop > 0) {  // each loop continues around the ring by the clip's own turn about Y
    const Eigen::Vector3d s = motion_.root_translation(0), e = motion_.root_translation(motion_.num_frames - 1);
    double turn = std::atan2(e.x(), e.z()) - std::atan2(s.x(), s.z());
    turn = std::remainder(turn, 2 * M_PI);
    const Eigen::Quaterniond q(Eigen::AngleAxisd(loop * turn, Eigen::Vector3d::UnitY()));
    (*p)[0] = q * (*p)[0];
    (*r)[0] = q * (*r)[0];
  }
}

Rigid3d TorusCharacter::ClipRoot(double t) const {
  std::vector<Eigen::Quaterniond> r;
  std::vector<Eigen::Vector3d> p;
  ClipLocal(t, &r, &p);
  return Rigid3d(r[0], p[0]);
}

void TorusCharacter::Control(double t, double) {
  want_jump_ = false;
  if (in_flight_ || phase_ != Phase::kWalk) return;
  if (requested_) {  // a click: on the ground, jumps at once
    jump_direction_ = requested_direction_;
    jump_target_ = requested_target_;
    want_jump_ = true;
    return;
  }
  if (!options_.enabled || ball_ == nullptr) return;
  if (t - land_time_ < options_.cooldown_seconds) return;
  const Eigen::Vector3d root = ClipRoot(t).translation;
  const Eigen::Vector3d to_root = root - ball_->centre();
  if (to_root.norm() >= options_.trigger_distance) return;
  Eigen::Vector3d dir = options_.scripted_direction;
  if (dir.norm() < 1e-9) dir = to_root;  // away from the ball
  dir.y() = 0;                           // within the floor's tangent plane at the bottom line (up = +Y)
  if (dir.norm() < 1e-9) dir = Eigen::Vector3d::UnitX();
  jump_direction_ = dir.normalized();
  jump_target_.reset();
  want_jump_ = true;
}

void TorusCharacter::Animate(double t, double dt) {
  time_ = t;  // Pose() below: the state at the step's start
  const double T = options_.flight_seconds;
  const bool legs = legs_[0][2] >= 0 || legs_[1][2] >= 0;
  if (want_jump_ && !in_flight_ && phase_ == Phase::kWalk && options_.space_time && legs) {
    StartPushOff(t);
    want_jump_ = false;
  }
  bool launch = false;
  Eigen::Vector3d c0, v0;
  std::vector<Rigid3d> start;
  if (want_jump_ && !in_flight_ && phase_ == Phase::kWalk) {
    // From the pose as drawn now (still settling from a previous landing, it
    // carries that offset and turn): no jump in the pose at take-off.
    Pose(&start);
    c0 = CentreOfMass(start);
    const Eigen::Vector3d land = LandingCentre(t + T, start);
    // c(T) = c0 + v0 T + g T^2 / 2 = land.
    v0 = (land - c0) / T - 0.5 * kGravityVector * T;
    launch = true;
  } else if (phase_ == Phase::kPushOff && t >= push_start_ + options_.space_time_options.push_seconds - 1e-9) {
    Pose(&start);
    c0 = push_path_.samples.back();
    v0 = push_path_.end_velocity;
    phase_ = Phase::kWalk;
    planted_.clear();
    planted_legs_.clear();
    launch = true;
  }
  if (launch) {
    body_.position = c0;
    body_.orientation = start[0].rotation;
    body_.inertia_body = InertiaAboutCentreOfMass(start);
    body_.SetVelocity(v0);
    body_.SetAngularVelocity(options_.spin * Eigen::Vector3d::UnitY());
    launch_rotation_ = ClipRoot(t).rotation;
    launch_time_ = t;
    in_flight_ = true;
    want_jump_ = false;
    if (requested_) ++requested_jumps_;
    requested_ = false;
    ++jumps_;
  }
  time_ = t + dt;
  if (in_flight_) {
    body_.Step(dt, body_.mass * kGravityVector);
    if (time_ >= launch_time_ + T - 1e-9) {
      in_flight_ = false;
      land_time_ = offset_time_ = time_;
      landed_offset_ = body_.position - ClipCentreOfMass(time_);
      landed_turn_ = (body_.orientation * launch_rotation_.conjugate()).normalized();
      if (options_.space_time && legs) StartLanding(time_);
    }
  }
  if (phase_ == Phase::kLanding && time_ >= land_time_ + options_.space_time_options.land_seconds - 1e-9) {
    // The settle's offset fades from where the landing left the centre of mass.
    std::vector<Rigid3d> pose;
    Pose(&pose);
    phase_ = Phase::kWalk;
    landed_offset_ = CentreOfMass(pose) - ClipCentreOfMass(time_);
    offset_time_ = time_;
    landing_end_ = time_;  // planted_ stays while the feet are released
  }
  if (phase_ == Phase::kWalk && !planted_.empty() && time_ - landing_end_ > options_.release_seconds) {
    planted_.clear();
    planted_legs_.clear();
  }
}

// The legs in contact in `pose` (ankles within contact_height of the lower
// one's height) are held where they are: planted_, and the phase's ankles, hip
// offsets from its start and the reach (60-99.5 % of the shorter leg's length).
void TorusCharacter::PlantLegs(const std::vector<Rigid3d>& pose, JumpPhase* phase) {
  double lowest = 1e300;
  for (int leg = 0; leg < 2; ++leg)
    if (legs_[leg][2] >= 0) lowest = std::min(lowest, pose[legs_[leg][2]].translation.y());
  planted_.clear();
  planted_legs_.clear();
  phase->hip_from_com.clear();
  double reach = 1e300, min_reach = 0;
  for (int leg = 0; leg < 2; ++leg) {
    const std::array<int, 3>& j = legs_[leg];
    if (j[2] < 0 || pose[j[2]].translation.y() > lowest + options_.contact_height) continue;
    planted_legs_.push_back(leg);
    planted_.push_back(pose[j[2]].translation);
    phase->hip_from_com.push_back(pose[j[0]].translation - phase->start);
    const double length = (pose[j[1]].translation - pose[j[0]].translation).norm() +
                          (pose[j[2]].translation - pose[j[1]].translation).norm();
    reach = std::min(reach, 0.995 * length);
    min_reach = std::max(min_reach, 0.6 * length);
  }
  phase->planted = planted_;
  phase->reach = reach;
  phase->min_reach = std::min(min_reach, 0.9 * reach);
}

void TorusCharacter::StartPushOff(double t) {
  const SpaceTimeJumpOptions& so = options_.space_time_options;
  std::vector<Rigid3d> pose;
  Pose(&pose);
  const double h = so.step;
  JumpPhase phase;
  phase.start = CentreOfMass(pose);
  phase.start_velocity = (ClipCentreOfMass(t) - ClipCentreOfMass(t - h)) / h;
  phase.flight_seconds = options_.flight_seconds;
  const double takeoff = t + so.push_seconds;
  phase.land = LandingCentre(takeoff + options_.flight_seconds, pose);
  phase.takeoff_height = ClipCentreOfMass(takeoff).y();
  PlantLegs(pose, &phase);
  // A plan that fails (it should not) leaves the ballistic jump.
  if (!PlanPushOff(phase, so, &push_path_).ok()) {
    planted_.clear();
    planted_legs_.clear();
    want_jump_ = true;
    return;
  }
  // The ballistic blend on the same samples: the walk's path to the trigger,
  // then launched at once.
  std::vector<Eigen::Vector3d> blend = {phase.start - phase.start_velocity * h, phase.start};
  const Eigen::Vector3d v = (LandingCentre(t + options_.flight_seconds, pose) - phase.start) / options_.flight_seconds -
                            0.5 * kGravityVector * options_.flight_seconds;
  blend.push_back(phase.start + v * h + 0.5 * kGravityVector * h * h);
  last_ballistic_effort_ = PathEffort(blend, h);
  last_effort_ = push_path_.effort;
  push_start_ = t;
  phase_ = Phase::kPushOff;
}

void TorusCharacter::StartLanding(double t) {
  const SpaceTimeJumpOptions& so = options_.space_time_options;
  const double h = so.step, A = so.land_seconds, S = options_.settle_seconds;
  std::vector<Rigid3d> pose;
  Pose(&pose);  // the touchdown pose (the flight's last)
  JumpPhase phase;
  phase.start = body_.position;
  phase.start_velocity = body_.velocity();
  // Back on the clip's path carrying the settle's offset at A, at its pace.
  const double w = std::max(0.0, 1.0 - A / S);
  phase.end = ClipCentreOfMass(t + A) + w * landed_offset_;
  phase.end_velocity = (ClipCentreOfMass(t + A + h) - ClipCentreOfMass(t + A)) / h - landed_offset_ / S;
  phase.free_end = true;  // the feet may not reach the clip's path by then: the settle takes over from where it ends
  // The feet where they touched down (the flight lands the centre of mass, not
  // the feet, on the clip's path: the touchdown pose is the reachable one).
  PlantLegs(pose, &phase);
  if (!PlanLanding(phase, so, &landing_path_).ok()) {
    planted_.clear();
    planted_legs_.clear();
    return;
  }
  std::vector<Eigen::Vector3d> blend;  // the ballistic blend's landing: stop at touchdown, then the settle
  for (int i = -1; i <= static_cast<int>(landing_path_.samples.size()); ++i) {
    const double s = t + i * h;
    blend.push_back(i < 0 ? Eigen::Vector3d(phase.start - phase.start_velocity * h)
                          : Eigen::Vector3d(ClipCentreOfMass(s) + std::max(0.0, 1.0 - (s - t) / S) * landed_offset_));
  }
  last_ballistic_effort_ += PathEffort(blend, h);
  last_effort_ += landing_path_.effort;
  phase_ = Phase::kLanding;
}

void TorusCharacter::HoldAnkles(double weight, std::vector<Eigen::Quaterniond>* r, std::vector<Eigen::Vector3d>* p,
                                std::vector<Rigid3d>* world) const {
  for (size_t k = 0; k < planted_legs_.size(); ++k) {
    const std::array<int, 3>& leg = legs_[planted_legs_[k]];
    const Eigen::Vector3d hip = (*world)[leg[0]].translation, knee = (*world)[leg[1]].translation,
                          ankle = (*world)[leg[2]].translation;
    const Eigen::Vector3d goal = ankle + weight * (planted_[k] - ankle);
    const double l1 = (knee - hip).norm(), l2 = (ankle - knee).norm();
    // The knee bends the way it bends now (else forward, the root's +z).
    Eigen::Vector3d bend = knee - hip - (knee - hip).dot((ankle - hip).normalized()) * (ankle - hip).normalized();
    const Eigen::Vector3d forward = (*world)[0].rotation * Eigen::Vector3d::UnitZ();
    if (bend.norm() < 1e-6) bend = forward;
    const TwoBoneIkSolution<double> ik = SolveTwoBoneIk<double>(hip, l1, l2, goal, bend, forward);
    Eigen::Quaterniond d_hip, d_knee;
    TwoBoneIkRotations<double>(hip, knee, ankle, ik, &d_hip, &d_knee);
    const int parent = skeleton_.joints[leg[0]].parent;
    const Eigen::Quaterniond parent_world = parent >= 0 ? (*world)[parent].rotation : Eigen::Quaterniond::Identity();
    const Eigen::Quaterniond hip_world = (d_hip * (*world)[leg[0]].rotation).normalized();
    const Eigen::Quaterniond knee_world = (d_knee * d_hip * (*world)[leg[1]].rotation).normalized();
    (*r)[leg[0]] = (parent_world.conjugate() * hip_world).normalized();
    (*r)[leg[1]] = (hip_world.conjugate() * knee_world).normalized();
  }
  // The legs are sibling chains: one leg's new rotations do not move the other's joints, so one FK serves both.
  if (!planted_legs_.empty()) ForwardKinematics(skeleton_, r->data(), p->data(), world->data());
}

void TorusCharacter::Pose(std::vector<Rigid3d>* world_from_joint) const {
  std::vector<Eigen::Quaterniond> r;
  std::vector<Eigen::Vector3d> p;
  ClipLocal(time_, &r, &p);
  world_from_joint->resize(r.size());
  // In flight: the clip's pose turned by the body's rotation since take-off,
  // its centre of mass on the body's position. Settling: the turn and the
  // centre of mass's offset from the clip's fade out together. Space-time
  // push-off and landing: the centre of mass on the planned path.
  const double settle =
      time_ - land_time_ < options_.settle_seconds ? 1.0 - (time_ - land_time_) / options_.settle_seconds : 0.0;
  const double offset_weight =
      time_ - offset_time_ < options_.settle_seconds ? 1.0 - (time_ - offset_time_) / options_.settle_seconds : 0.0;
  Eigen::Vector3d centre;
  bool place = true;
  if (in_flight_) {
    r[0] = (body_.orientation * launch_rotation_.conjugate() * r[0]).normalized();
    centre = body_.position;
  } else {
    if (phase_ == Phase::kPushOff) {
      centre = push_path_.At(time_ - push_start_);
    } else if (phase_ == Phase::kLanding) {
      centre = landing_path_.At(time_ - land_time_);
    } else if (settle > 0 || offset_weight > 0) {  // the offset from the clip's own centre of mass, before the turn
      ForwardKinematics(skeleton_, r.data(), p.data(), world_from_joint->data());
      centre = CentreOfMass(*world_from_joint) + offset_weight * landed_offset_;
    } else {
      place = false;
    }
    if (settle > 0) r[0] = (Eigen::Quaterniond::Identity().slerp(settle, landed_turn_) * r[0]).normalized();
  }
  ForwardKinematics(skeleton_, r.data(), p.data(), world_from_joint->data());
  if (place) {
    p[0] += centre - CentreOfMass(*world_from_joint);  // FK is rigid in the root: this moves the centre of mass exactly
    ForwardKinematics(skeleton_, r.data(), p.data(), world_from_joint->data());
  }
  if (!planted_.empty() && !in_flight_) {
    const double weight = phase_ != Phase::kWalk ? 1.0 : 1.0 - (time_ - landing_end_) / options_.release_seconds;
    if (weight > 0) HoldAnkles(std::min(1.0, weight), &r, &p, world_from_joint);
  }
}

}  // namespace mocap
