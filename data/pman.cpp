#include "data/pman.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "data/two_bone_ik.h"

namespace mocap {
namespace {

// Proportions as fractions of the height (top of head_end above the soles).
struct Proportions {
  double ankle, shin, thigh, hip_drop, hip_side, spine, torso, neck, head;
  double shoulder_side, shoulder_up, upper_arm, lower_arm, foot;
  explicit Proportions(double h)
      : ankle(0.045 * h),
        shin(0.235 * h),
        thigh(0.235 * h),
        hip_drop(0.04 * h),
        hip_side(0.05 * h),
        spine(0.03 * h),
        torso(0.26 * h),
        neck(0.05 * h),
        head(0.105 * h),
        shoulder_side(0.1 * h),
        shoulder_up(0.24 * h),
        upper_arm(0.17 * h),
        lower_arm(0.15 * h),
        foot(0.08 * h) {}
  double pelvis_height() const { return ankle + shin + thigh + hip_drop; }
};

int Add(Skeleton* s, const std::string& name, int parent, JointType type, const Eigen::Vector3d& offset,
        const Eigen::Vector3d& axis = Eigen::Vector3d::UnitX()) {
  Joint j;
  j.name = name;
  j.parent = parent;
  j.type = type;
  j.rest_translation = offset;
  j.axis = axis;
  s->joints.push_back(j);
  return s->num_joints() - 1;
}

Eigen::Quaterniond RotX(double a) { return Eigen::Quaterniond(Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX())); }
Eigen::Quaterniond RotZ(double a) { return Eigen::Quaterniond(Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ())); }

bool InRange(double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; }

}  // namespace

Skeleton PmanSkeleton(double height) {
  const Proportions p(height);
  Skeleton s;
  const int pelvis = Add(&s, "pelvis", -1, JointType::kFree, {0, p.pelvis_height(), 0});
  const int spine = Add(&s, "spine", pelvis, JointType::kBall, {0, p.spine, 0});
  const int neck = Add(&s, "neck", spine, JointType::kBall, {0, p.torso, 0});
  const int head = Add(&s, "head", neck, JointType::kBall, {0, p.neck, 0});
  Add(&s, "head_end", head, JointType::kFixed, {0, p.head, 0});
  for (int side = 0; side < 2; ++side) {
    const double x = side == 0 ? 1.0 : -1.0;  // left = +X
    const std::string suffix = side == 0 ? "_l" : "_r";
    const int shoulder = Add(&s, "shoulder" + suffix, spine, JointType::kBall, {x * p.shoulder_side, p.shoulder_up, 0});
    // Flexion brings the forearm forward (+Z) with the arm hanging down, as the humanoid's elbows.
    const int elbow =
        Add(&s, "elbow" + suffix, shoulder, JointType::kHinge, {x * p.upper_arm, 0, 0}, Eigen::Vector3d(0, -x, 0));
    Add(&s, "wrist" + suffix, elbow, JointType::kFixed, {x * p.lower_arm, 0, 0});
  }
  for (int side = 0; side < 2; ++side) {
    const double x = side == 0 ? 1.0 : -1.0;
    const std::string suffix = side == 0 ? "_l" : "_r";
    const int hip = Add(&s, "hip" + suffix, pelvis, JointType::kBall, {x * p.hip_side, -p.hip_drop, 0});
    const int knee = Add(&s, "knee" + suffix, hip, JointType::kHinge, {0, -p.thigh, 0});  // +X: shin goes back
    const int ankle = Add(&s, "ankle" + suffix, knee, JointType::kBall, {0, -p.shin, 0});
    Add(&s, "toe" + suffix, ankle, JointType::kFixed, {0, -p.ankle, p.foot});
  }
  return s;
}

bool PmanWalkOptions::IsValid(std::string* error) const {
  std::ostringstream e;
  if (!InRange(height, 0.3, 3.0))
    e << "height must be in [0.3, 3] m";
  else if (!InRange(step_angle, 1e-3, 0.8))
    e << "step_angle must be in (0, 0.8] rad";
  else if (!InRange(step_seconds, 0.1, 5.0))
    e << "step_seconds must be in [0.1, 5]";
  else if (!InRange(clearance, 0.0, 0.25 * height))
    e << "clearance must be in [0, 0.25 * height] m";
  else if (!InRange(arm_swing, 0.0, 1.5))
    e << "arm_swing must be in [0, 1.5] rad";
  else if (!InRange(elbow_bend, 0.0, 2.0))
    e << "elbow_bend must be in [0, 2] rad";
  else if (!(std::isfinite(seconds) && seconds > 0 && seconds <= 600))
    e << "seconds must be in (0, 600]";
  else if (!InRange(frame_rate, 1.0, 1000.0))
    e << "frame_rate must be in [1, 1000]";
  if (error) *error = e.str();
  return e.str().empty();
}

Status PmanWalk(const PmanWalkOptions& options, Skeleton* skeleton_out, Motion* motion_out, PmanWalkTruth* truth_out) {
  std::string why;
  if (!options.IsValid(&why)) return Status::Error("PmanWalk: options: " + why);
  const Proportions p(options.height);
  const Skeleton skeleton = PmanSkeleton(options.height);
  const double L = p.thigh + p.shin;
  const double A = options.step_angle;
  const double T = options.step_seconds;
  const int frames = static_cast<int>(std::lround(options.seconds * options.frame_rate)) + 1;

  Motion motion;
  motion.InitRest(skeleton, frames, options.frame_rate);
  PmanWalkTruth truth;
  truth.leg_length = L;
  truth.ankle_height = p.ankle;
  for (int f = 0; f < 2; ++f) {
    truth.ankle[f].resize(frames);
    truth.toe[f].resize(frames);
    truth.planted[f].assign(frames, 0);
  }
  truth.pelvis.resize(frames);

  const int pelvis = skeleton.FindJoint("pelvis");
  const int hip[2] = {skeleton.FindJoint("hip_l"), skeleton.FindJoint("hip_r")};
  const int knee[2] = {skeleton.FindJoint("knee_l"), skeleton.FindJoint("knee_r")};
  const int ankle[2] = {skeleton.FindJoint("ankle_l"), skeleton.FindJoint("ankle_r")};
  const int shoulder[2] = {skeleton.FindJoint("shoulder_l"), skeleton.FindJoint("shoulder_r")};
  const int elbow[2] = {skeleton.FindJoint("elbow_l"), skeleton.FindJoint("elbow_r")};
  const double side_x[2] = {p.hip_side, -p.hip_side};

  // Step k: stance foot = k % 2 (left first), planted at z = (2k + 1) L sin A.
  double body_z = 0.0;   // pelvis z, advanced by the lectures' rule
  double old_theta = A;  // stance angle at the previous frame
  int old_step = 0;
  for (int frame = 0; frame < frames; ++frame) {
    const double t = frame / options.frame_rate;
    const int step = static_cast<int>(std::floor(t / T + 1e-9));
    const double s = std::clamp(t / T - step, 0.0, 1.0);
    const double theta = A * std::cos(M_PI * s);
    // Stance changes at a step boundary: the old stance swept to -A, the new one starts at +A.
    if (step != old_step) {
      body_z += L * std::abs(std::sin(-A) - std::sin(old_theta));
      body_z += L * std::abs(std::sin(theta) - std::sin(A)) + 2.0 * L * std::sin(A) * (step - old_step - 1);
    } else {
      body_z += L * std::abs(std::sin(theta) - std::sin(old_theta));
    }
    old_theta = theta;
    old_step = step;

    const int stance = step % 2, swing = 1 - stance;
    const double plant_z = (2.0 * step + 1.0) * L * std::sin(A);
    const double hip_y = p.ankle + L * std::cos(theta);
    motion.translation(frame, pelvis) = Eigen::Vector3d(0, hip_y + p.hip_drop, body_z);
    motion.rotation(frame, pelvis) = Eigen::Quaterniond::Identity();

    // Stance: straight leg, hip angle theta (rotation about X by -theta swings the leg forward).
    motion.rotation(frame, hip[stance]) = RotX(-theta);
    motion.rotation(frame, knee[stance]) = Eigen::Quaterniond::Identity();
    motion.rotation(frame, ankle[stance]) = RotX(theta);  // foot flat

    // Swing: the ankle on its target by two-bone IK in the leg's plane (x
    // dropped), the knee forward of the hip-to-ankle line (its hinge bends the
    // shin back); no margin, so a fully reached step keeps the leg straight.
    const double swing_z = plant_z - 2.0 * L * std::sin(A) * std::cos(M_PI * s);
    const double swing_y = p.ankle + options.clearance * std::sin(M_PI * s);
    const Eigen::Vector3d hip_point(0, hip_y, body_z);
    const TwoBoneIkSolution<double> leg =
        SolveTwoBoneIk<double>(hip_point, p.thigh, p.shin, Eigen::Vector3d(0, swing_y, swing_z),
                               Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitZ(), 0.0);
    // RotX(-t) swings the hanging thigh (0, -l, 0) to (0, -l cos t, l sin t); the
    // knee angle is the one between thigh and shin.
    const Eigen::Vector3d thigh = leg.mid - hip_point, shin = leg.end - leg.mid;
    const double swing_theta = std::atan2(thigh.z(), -thigh.y());
    const double k = std::atan2(thigh.cross(shin).norm(), thigh.dot(shin));
    motion.rotation(frame, hip[swing]) = RotX(-swing_theta);
    motion.rotation(frame, knee[swing]) = RotX(k);
    motion.rotation(frame, ankle[swing]) = RotX(swing_theta - k);

    // Arms: keyed extremes +-arm_swing, blended with the leg's phase (cosine key
    // interpolation); each arm opposite to its side's leg.
    const double leg_angle[2] = {stance == 0 ? theta : -theta, stance == 1 ? theta : -theta};
    for (int side = 0; side < 2; ++side) {
      const double w = 0.5 * (1.0 - leg_angle[side] / A);  // 0 when the leg is fully forward
      const double arm = (1.0 - w) * (-options.arm_swing) + w * options.arm_swing;
      const double down = side == 0 ? -M_PI / 2 : M_PI / 2;  // T-pose arm to hanging
      motion.rotation(frame, shoulder[side]) = RotX(-arm) * RotZ(down);
      motion.rotation(frame, elbow[side]) =
          Eigen::Quaterniond(Eigen::AngleAxisd(options.elbow_bend, skeleton.joints[elbow[side]].axis));
    }

    // Truth, from the plants (not from the pelvis path above).
    truth.pelvis[frame] = Eigen::Vector3d(0, hip_y + p.hip_drop, plant_z - L * std::sin(theta));
    truth.ankle[stance][frame] = Eigen::Vector3d(side_x[stance], p.ankle, plant_z);
    truth.ankle[swing][frame] = Eigen::Vector3d(side_x[swing], swing_y, swing_z);
    truth.planted[stance][frame] = 1;
    for (int f = 0; f < 2; ++f) truth.toe[f][frame] = truth.ankle[f][frame] + Eigen::Vector3d(0, -p.ankle, p.foot);
  }
  if (skeleton_out) *skeleton_out = skeleton;
  if (motion_out) *motion_out = std::move(motion);
  if (truth_out) *truth_out = std::move(truth);
  return Status::Ok();
}

}  // namespace mocap
