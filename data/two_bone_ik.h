// Analytic two-bone inverse kinematics (hip-knee-ankle, shoulder-elbow-wrist):
// the law of cosines places the middle joint, the bend direction picks the
// plane. Shared by retarget/ (foot locking) and playback/ (the torus scene).
//
// Geometry: root a, bone lengths l1 (a to the middle joint) and l2 (middle to
// the end), goal g. With d = |g - a| clamped to [|l1 - l2|, l1 + l2] shrunk by
// `margin` (relative to l1 + l2), the angle at the root between a->g and a->mid
// is  alpha = acos((l1^2 + d^2 - l2^2) / (2 l1 d)),  and
//   mid = a + l1 (cos(alpha) u + sin(alpha) v),   end = a + d u
// where u = (g - a) / |g - a| and v is the unit part of `bend_direction`
// perpendicular to u (the side the knee points to). So the chain never
// straightens fully (no snap) and never flips side while bend_direction stays on
// one side of the root-goal line. When bend_direction is (nearly) parallel to u,
// `fallback_bend` is used instead (then any unit vector perpendicular to u).
// Units: whatever the inputs are in (metres in this project). Templated on the
// scalar (double; Ceres Jets work too, except at the clamps).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

namespace mocap {

template <typename T>
struct TwoBoneIkSolution {
  Eigen::Matrix<T, 3, 1> mid;  // middle joint (knee) position
  Eigen::Matrix<T, 3, 1> end;  // end joint (ankle) position: the goal when reached
  bool reached = true;         // false when the goal was out of the (margin-shrunk) reach and was clamped
};

template <typename T>
TwoBoneIkSolution<T> SolveTwoBoneIk(const Eigen::Matrix<T, 3, 1>& root, T l1, T l2, const Eigen::Matrix<T, 3, 1>& goal,
                                    const Eigen::Matrix<T, 3, 1>& bend_direction,
                                    const Eigen::Matrix<T, 3, 1>& fallback_bend = Eigen::Matrix<T, 3, 1>::UnitZ(),
                                    T margin = T(1e-4)) {
  using std::abs;
  using std::acos;
  using std::cos;
  using std::sin;
  using std::sqrt;
  using Vec = Eigen::Matrix<T, 3, 1>;
  TwoBoneIkSolution<T> out;
  Vec to_goal = goal - root;
  T dist = to_goal.norm();
  Vec u = dist > T(1e-12) ? Vec(to_goal / dist) : Vec(-Vec::UnitY());
  const T max_d = (l1 + l2) * (T(1) - margin);
  const T min_d = abs(l1 - l2) + (l1 + l2) * margin;
  T d = dist;
  if (d > max_d) d = max_d, out.reached = false;
  if (d < min_d) d = min_d, out.reached = false;
  auto perpendicular = [&u](const Vec& w) { return Vec(w - u * u.dot(w)); };
  Vec v = perpendicular(bend_direction);
  if (v.norm() < T(1e-9) * (T(1) + bend_direction.norm())) v = perpendicular(fallback_bend);
  if (v.norm() < T(1e-9)) v = perpendicular(abs(u.x()) < T(0.9) ? Vec(Vec::UnitX()) : Vec(Vec::UnitY()));
  v.normalize();
  T c = (l1 * l1 + d * d - l2 * l2) / (T(2) * l1 * d);
  c = std::clamp(c, T(-1), T(1));
  const T alpha = acos(c);
  out.mid = root + l1 * (cos(alpha) * u + sin(alpha) * v);
  out.end = root + d * u;
  return out;
}

// Rotations that move a posed chain (world positions root, mid, end) onto a
// solution: world_delta_root takes the root->mid bone onto solution.mid -
// root (shortest arc), world_delta_mid then takes the (rotated) mid->end bone
// onto solution.end - solution.mid. Pre-multiply the joints' world rotations:
//   new_world_root = world_delta_root * world_root
//   new_world_mid  = world_delta_mid * world_delta_root * world_mid
template <typename T>
void TwoBoneIkRotations(const Eigen::Matrix<T, 3, 1>& root, const Eigen::Matrix<T, 3, 1>& mid,
                        const Eigen::Matrix<T, 3, 1>& end, const TwoBoneIkSolution<T>& solution,
                        Eigen::Quaternion<T>* world_delta_root, Eigen::Quaternion<T>* world_delta_mid) {
  using Vec = Eigen::Matrix<T, 3, 1>;
  *world_delta_root = Eigen::Quaternion<T>::FromTwoVectors(Vec(mid - root), Vec(solution.mid - root));
  const Vec lower = *world_delta_root * Vec(end - mid);
  *world_delta_mid = Eigen::Quaternion<T>::FromTwoVectors(lower, Vec(solution.end - solution.mid));
}

}  // namespace mocap
