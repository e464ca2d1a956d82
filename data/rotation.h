// Rotation helpers. Angles in radians. Quaternions are unit; stored with w >= 0.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>

namespace mocap {

// The representative of q with w >= 0 (q and -q are the same rotation).
Eigen::Quaterniond Canonical(const Eigen::Quaterniond& q);

// Spherical linear interpolation along the shorter arc; t in [0, 1].
Eigen::Quaterniond Slerp(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b, double t);

// Rotation vector (axis * angle) <-> quaternion. ExpMap(LogMap(q)) == Canonical(q).
Eigen::Quaterniond ExpMap(const Eigen::Vector3d& rotation_vector);
Eigen::Vector3d LogMap(const Eigen::Quaterniond& q);

// Angle of the relative rotation between a and b, in [0, pi].
double AngleBetween(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b);

// Euler angles as BVH and most DCC tools use them: `order` is three distinct
// axes among "XYZ" (e.g. "ZXY"), angles[i] turns about order[i], and the
// rotation is R = R_order[0](angles[0]) * R_order[1](angles[1]) * R_order[2](angles[2])
// (intrinsic, the first listed axis outermost). Both functions assert a valid order.
bool IsValidEulerOrder(const std::string& order);
Eigen::Quaterniond QuaternionFromEuler(const Eigen::Vector3d& angles, const std::string& order);
// Inverse of the above; the middle angle lies in [-pi/2, pi/2]. Near gimbal lock
// the first angle takes the whole twist (third angle 0).
Eigen::Vector3d EulerFromQuaternion(const Eigen::Quaterniond& q, const std::string& order);

}  // namespace mocap
