// Rigid transforms, templated on the scalar so Ceres Jets can flow through.
// Named target_from_source: world_from_joint * point_in_joint = point_in_world.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace mocap {

template <typename T>
struct Rigid3 {
  Eigen::Quaternion<T> rotation = Eigen::Quaternion<T>::Identity();
  Eigen::Matrix<T, 3, 1> translation = Eigen::Matrix<T, 3, 1>::Zero();

  Rigid3() = default;
  Rigid3(const Eigen::Quaternion<T>& r, const Eigen::Matrix<T, 3, 1>& t) : rotation(r), translation(t) {}

  static Rigid3 Identity() { return Rigid3(); }

  Eigen::Matrix<T, 3, 1> operator*(const Eigen::Matrix<T, 3, 1>& p) const { return rotation * p + translation; }
  Rigid3 operator*(const Rigid3& other) const {
    return Rigid3(rotation * other.rotation, rotation * other.translation + translation);
  }
  Rigid3 Inverse() const {
    Eigen::Quaternion<T> inv = rotation.conjugate();
    return Rigid3(inv, -(inv * translation));
  }
  Eigen::Matrix<T, 4, 4> Matrix() const {
    Eigen::Matrix<T, 4, 4> m = Eigen::Matrix<T, 4, 4>::Identity();
    m.template block<3, 3>(0, 0) = rotation.toRotationMatrix();
    m.template block<3, 1>(0, 3) = translation;
    return m;
  }
  template <typename U>
  Rigid3<U> cast() const {
    return Rigid3<U>(rotation.template cast<U>(), translation.template cast<U>());
  }
};

using Rigid3d = Rigid3<double>;

}  // namespace mocap
