#include "playback/follow_camera.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "playback/torus_scene.h"

namespace mocap {
namespace {

// One exact step of the critically damped spring x'' = -2 w x' - w^2 (x - target).
template <typename T>
void SpringStep(const T& target, double omega, double dt, T* x, T* v) {
  const T y0 = *x - target;
  const T a = *v + omega * y0;
  const double e = std::exp(-omega * dt);
  *x = target + (y0 + a * dt) * e;
  *v = (*v - omega * a * dt) * e;
}

// `angle` moved by whole turns to lie within pi of `near`.
double Unwrap(double angle, double near) { return angle + 2 * M_PI * std::round((near - angle) / (2 * M_PI)); }

}  // namespace

bool FollowCameraOptions::IsValid(std::string* error) const {
  std::string e;
  if (!(hfov > 0.1 && hfov < 3.0)) {
    e = "hfov must be in (0.1, 3) rad";
  } else if (width < 1 || height < 1) {
    e = "width and height must be positive";
  } else if (!(margin >= 1.0 && margin < 10.0)) {
    e = "margin must be in [1, 10)";
  } else if (!(lag_weight >= 0 && lag_weight <= 1)) {
    e = "lag_weight must be in [0, 1]";
  } else if (!(omega_position > 0 && omega_look > 0 && omega_reach > 0) || !std::isfinite(omega_position) ||
             !std::isfinite(omega_look) || !std::isfinite(omega_reach)) {
    e = "the spring rates must be positive and finite";
  } else if (!(max_pitch > 0.1 && max_pitch < 1.5)) {
    e = "max_pitch must be in (0.1, 1.5) rad";
  } else if (!(max_ring_angle > 0.05 && max_ring_angle < M_PI)) {
    e = "max_ring_angle must be in (0.05, pi) rad";
  } else if (!(cut_speed > 0) || !std::isfinite(cut_speed)) {
    e = "cut_speed must be positive";
  }
  if (error) *error = e;
  return e.empty();
}

int FollowSide(const Motion& motion) {
  double travel = 0;
  for (int f = 1; f < motion.num_frames; ++f)
    travel += std::remainder(
        TorusFrame::RingAngle(motion.root_translation(f)) - TorusFrame::RingAngle(motion.root_translation(f - 1)),
        2 * M_PI);
  return travel < 0 ? -1 : 1;
}

double BodyReach(const SkinnedMesh& mesh) {
  std::vector<Eigen::Vector3d> joints;
  joints.reserve(mesh.inverse_bind.size());
  for (const Eigen::Matrix4d& m : mesh.inverse_bind) {
    // bind_from_joint = inverse(joint_from_bind): the joint's origin in bind space.
    const Eigen::Matrix3d r = m.topLeftCorner<3, 3>();
    joints.push_back(-(r.inverse() * m.topRightCorner<3, 1>()));
  }
  double reach = 0;
  for (const Eigen::Vector3f& p : mesh.positions) {
    double nearest = std::numeric_limits<double>::infinity();
    for (const Eigen::Vector3d& j : joints) nearest = std::min(nearest, (p.cast<double>() - j).squaredNorm());
    if (std::isfinite(nearest)) reach = std::max(reach, std::sqrt(nearest));
  }
  return reach;
}

void BoundingSphere(const std::vector<Rigid3d>& world_from_joint, double pad, Eigen::Vector3d* centre, double* radius) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (const Rigid3d& j : world_from_joint) {
    lo = lo.cwiseMin(j.translation);
    hi = hi.cwiseMax(j.translation);
  }
  if (world_from_joint.empty()) lo = hi = Eigen::Vector3d::Zero();
  *centre = 0.5 * (lo + hi);
  *radius = 0.5 * (hi - lo).norm() + pad;
}

Status FollowCamera::Create(const TorusFrame& torus, const FollowCameraOptions& options,
                            const TorusCharacter* character, double pad, int side) {
  std::string why;
  if (!options.IsValid(&why)) return Status::Error("FollowCamera: options: " + why);
  if (!character) return Status::Error("FollowCamera: no character");
  if (!(pad >= 0) || !std::isfinite(pad)) return Status::Error("FollowCamera: pad must be >= 0");
  torus_ = torus;
  options_ = options;
  character_ = character;
  pad_ = pad;
  side_ = side < 0 ? -1 : 1;
  const double vfov = 2 * std::atan(std::tan(0.5 * options.hfov) * options.height / options.width);
  half_fov_ = 0.5 * std::min(options.hfov, vfov);
  started_ = false;
  cuts_ = 0;
  Animate(0, 0);  // on target at rest from the first frame
  return Status::Ok();
}

double FollowCamera::Target(const Eigen::Vector3d& centre, double reach) const {
  // Far enough for the sphere, and for looking down at most max_pitch.
  const double drop = std::max(0.0, torus_.Centre(0).y() - centre.y());
  const double distance = std::max(reach / std::sin(half_fov_ / options_.margin), drop / std::sin(options_.max_pitch));
  // |Centre(u0 - side du) - centre| grows with du over (0, max_ring_angle] for
  // a centre inside the tube: bisect for the first du at the distance.
  const auto gap = [&](double du) { return (torus_.Centre(ring_angle_ - side_ * du) - centre).norm(); };
  double lo = 0, hi = options_.max_ring_angle;
  if (gap(hi) <= distance) {
    lo = hi;
  } else {
    for (int i = 0; i < 50; ++i) {
      const double mid = 0.5 * (lo + hi);
      (gap(mid) < distance ? lo : hi) = mid;
    }
  }
  return ring_angle_ - side_ * lo;
}

void FollowCamera::Animate(double, double dt) {
  character_->Pose(&pose_);
  Eigen::Vector3d centre;
  double radius = 0;
  BoundingSphere(pose_, pad_, &centre, &radius);
  ring_angle_ = Unwrap(TorusFrame::RingAngle(centre), ring_angle_);
  const bool cut = dt > 0 && (centre - last_centre_).norm() > options_.cut_speed * dt;
  if (!started_ || cut) {
    if (started_ && !cutting_) ++cuts_;  // a jump spread over a few steps is one cut
    cutting_ = started_;
    started_ = true;
    look_ = centre;
    look_velocity_.setZero();
    centre_velocity_.setZero();
    reach_ = radius;
    u_ = u_target_ = Target(centre, reach_);
    u_velocity_ = 0;
    last_centre_ = centre;
    return;
  }
  cutting_ = false;
  // The sphere's horizontal velocity, low-passed (time constant 1 / omega_look),
  // leads the look spring's target by 2 v / omega: a spring chasing c + 2 v / w
  // settles on c itself for a steady walk, with no lag. Up and down (a jump)
  // are left to the spring alone, which smooths them; the lag is framed.
  if (dt > 0) {
    const double k = 1.0 - std::exp(-options_.omega_look * dt);
    centre_velocity_ += k * ((centre - last_centre_) / dt - centre_velocity_);
  }
  last_centre_ = centre;
  Eigen::Vector3d lead = (2.0 / options_.omega_look) * centre_velocity_;
  lead.y() = 0;
  SpringStep<Eigen::Vector3d>(centre + lead, options_.omega_look, dt, &look_, &look_velocity_);
  // Part of the look's lag is framed: all of it pushes the camera back at every
  // take-off (and pitches the view), none of it leaves nothing in hand.
  const double wanted = radius + options_.lag_weight * (centre - look_).norm();
  // Up at once, down slowly: r(t) = wanted + (r0 - wanted) e^-wt.
  reach_ = wanted >= reach_ ? wanted : wanted + (reach_ - wanted) * std::exp(-options_.omega_reach * dt);
  const double u_target = Target(centre, reach_);
  const double target_velocity = dt > 0 ? (u_target - u_target_) / dt : 0.0;
  u_target_ = u_target;
  SpringStep<double>(u_target, options_.omega_position, dt, &u_, &u_velocity_);
  // The spring may lag a character coming towards the camera: never closer
  // than the framing distance (the camera is pushed back at the target's pace).
  if (side_ * (u_target - u_) < 0) {
    u_ = u_target;
    u_velocity_ = target_velocity;
  }
}

Camera FollowCamera::CurrentCamera() const {
  const Eigen::Vector3d e = eye();
  Eigen::Vector3d target = look_;
  if ((target - e).norm() < 1e-6) target = e + torus_.RingFrame(u_).rotation * Eigen::Vector3d::UnitZ();
  // Upright: the image's up is the world's (the torus's axis, against gravity),
  // so the picture does not roll when the character walks up the wall or jumps.
  return LookAtCamera(e, target, Eigen::Vector3d::UnitY(), options_.width, options_.height, options_.hfov);
}

}  // namespace mocap
