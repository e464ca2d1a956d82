#include "data/rotation.h"

#include <cassert>
#include <cmath>

namespace mocap {

Eigen::Quaterniond Canonical(const Eigen::Quaterniond& q) {
  Eigen::Quaterniond n = q.normalized();
  if (n.w() < 0) n.coeffs() = -n.coeffs();
  return n;
}

Eigen::Quaterniond Slerp(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b, double t) {
  Eigen::Quaterniond bb = b;
  if (a.dot(b) < 0) bb.coeffs() = -b.coeffs();
  return a.slerp(t, bb).normalized();
}

Eigen::Quaterniond ExpMap(const Eigen::Vector3d& v) {
  const double angle = v.norm();
  if (angle < 1e-12) {
    // First-order: q = (1, v/2), then normalise.
    return Eigen::Quaterniond(1.0, 0.5 * v.x(), 0.5 * v.y(), 0.5 * v.z()).normalized();
  }
  return Canonical(Eigen::Quaterniond(Eigen::AngleAxisd(angle, v / angle)));
}

Eigen::Vector3d LogMap(const Eigen::Quaterniond& q_in) {
  const Eigen::Quaterniond q = Canonical(q_in);
  const double s = q.vec().norm();
  if (s < 1e-12) return 2.0 * q.vec();
  const double angle = 2.0 * std::atan2(s, q.w());
  return q.vec() * (angle / s);
}

double AngleBetween(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  // atan2 of the relative rotation keeps full precision near 0 (acos does not).
  const Eigen::Quaterniond d = a.normalized().conjugate() * b.normalized();
  return 2.0 * std::atan2(d.vec().norm(), std::abs(d.w()));
}

namespace {
int AxisIndex(char c) {
  switch (c) {
    case 'X':
    case 'x':
      return 0;
    case 'Y':
    case 'y':
      return 1;
    case 'Z':
    case 'z':
      return 2;
    default:
      return -1;
  }
}
}  // namespace

bool IsValidEulerOrder(const std::string& order) {
  if (order.size() != 3) return false;
  const int a = AxisIndex(order[0]), b = AxisIndex(order[1]), c = AxisIndex(order[2]);
  return a >= 0 && b >= 0 && c >= 0 && a != b && b != c && a != c;
}

Eigen::Quaterniond QuaternionFromEuler(const Eigen::Vector3d& angles, const std::string& order) {
  assert(IsValidEulerOrder(order));
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  for (int i = 0; i < 3; ++i) {
    q = q * Eigen::Quaterniond(Eigen::AngleAxisd(angles[i], Eigen::Vector3d::Unit(AxisIndex(order[i]))));
  }
  return Canonical(q);
}

Eigen::Vector3d EulerFromQuaternion(const Eigen::Quaterniond& q, const std::string& order) {
  assert(IsValidEulerOrder(order));
  // R = R_i(a) R_j(b) R_k(c) with (i, j, k) a permutation of (0, 1, 2).
  // With sign = +1 for even permutations (XYZ, YZX, ZXY) and -1 for odd ones:
  //   R(i,k) = sign * sin(b); R(i,j) = -sign * cos(b) sin(a) ... derived below.
  const int i = AxisIndex(order[0]), j = AxisIndex(order[1]), k = AxisIndex(order[2]);
  const double sign = ((j - i + 3) % 3 == 1) ? 1.0 : -1.0;
  const Eigen::Matrix3d R = q.normalized().toRotationMatrix();
  const double sb = std::clamp(sign * R(i, k), -1.0, 1.0);
  const double b = std::asin(sb);
  double a, c;
  if (std::abs(sb) < 1.0 - 1e-12) {
    a = std::atan2(-sign * R(j, k), R(k, k));
    c = std::atan2(-sign * R(i, j), R(i, i));
  } else {
    // Gimbal lock: only a + c (or a - c) is defined; put it all in a.
    c = 0.0;
    a = std::atan2(sign * R(k, j), R(j, j));
  }
  return Eigen::Vector3d(a, b, c);
}

}  // namespace mocap
