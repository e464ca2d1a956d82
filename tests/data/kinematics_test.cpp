#include "data/kinematics.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <random>

#include "data/rotation.h"

namespace mocap {
namespace {

Skeleton Chain3() {
  Skeleton s;
  Joint root;
  root.name = "root";
  root.type = JointType::kFree;
  s.joints.push_back(root);
  Joint a;
  a.name = "a";
  a.parent = 0;
  a.rest_translation = Eigen::Vector3d(1, 0, 0);
  s.joints.push_back(a);
  Joint b;
  b.name = "b";
  b.parent = 1;
  b.rest_translation = Eigen::Vector3d(0, 2, 0);
  s.joints.push_back(b);
  return s;
}

TEST(Skeleton, RefusesInvalidSkeletons) {
  Skeleton empty;
  EXPECT_FALSE(empty.Validate().ok());
  Skeleton s = Chain3();
  ASSERT_TRUE(s.Validate().ok());
  Skeleton dup = s;
  dup.joints[2].name = "a";
  EXPECT_NE(dup.Validate().message().find("duplicate"), std::string::npos);
  Skeleton order = s;
  order.joints[1].parent = 2;
  EXPECT_FALSE(order.Validate().ok());
  Skeleton two_roots = s;
  two_roots.joints[2].parent = -1;
  EXPECT_FALSE(two_roots.Validate().ok());
  Skeleton nan = s;
  nan.joints[1].rest_translation.x() = std::nan("");
  EXPECT_FALSE(nan.Validate().ok());
  Skeleton hinge = s;
  hinge.joints[1].type = JointType::kHinge;
  hinge.joints[1].axis = Eigen::Vector3d(0, 2, 0);
  EXPECT_FALSE(hinge.Validate().ok());
  Skeleton limits = s;
  limits.joints[1].has_limits = true;
  limits.joints[1].limit_min = Eigen::Vector3d(1, 0, 0);
  limits.joints[1].limit_max = Eigen::Vector3d(0, 0, 0);
  EXPECT_FALSE(limits.Validate().ok());
  Skeleton free_child = s;
  free_child.joints[2].type = JointType::kFree;
  EXPECT_FALSE(free_child.Validate().ok());
}

TEST(Motion, RefusesMismatchedMotion) {
  const Skeleton s = Chain3();
  Motion m;
  m.InitRest(s, 4, 30.0);
  ASSERT_TRUE(m.Validate(s).ok());
  Motion bad_rate = m;
  bad_rate.frame_rate = 0;
  EXPECT_FALSE(bad_rate.Validate(s).ok());
  Motion short_arrays = m;
  short_arrays.rotations.pop_back();
  EXPECT_FALSE(short_arrays.Validate(s).ok());
  Motion non_unit = m;
  non_unit.rotation(2, 1) = Eigen::Quaterniond(2, 0, 0, 0);
  EXPECT_FALSE(non_unit.Validate(s).ok());
  Motion nan = m;
  nan.translation(3, 0).y() = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(nan.Validate(s).ok());
  EXPECT_DOUBLE_EQ(m.duration(), 0.1);
}

TEST(ForwardKinematics, MatchesHandWorkedChain) {
  const Skeleton s = Chain3();
  Motion m;
  m.InitRest(s, 1, 30.0);
  // Root at (0, 1, 0) turned 90 degrees about +Y: its +X axis points to -Z.
  m.translation(0, 0) = Eigen::Vector3d(0, 1, 0);
  m.rotation(0, 0) = Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitY()));
  // Joint a turned 90 degrees about +Z: b's offset (0, 2, 0) becomes (-2, 0, 0) in a's parent frame.
  m.rotation(0, 1) = Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()));
  std::vector<Rigid3d> world;
  ForwardKinematics(s, m, 0, &world);
  EXPECT_TRUE(world[1].translation.isApprox(Eigen::Vector3d(0, 1, -1), 1e-12)) << world[1].translation.transpose();
  // (-2, 0, 0) in the root frame, turned about Y by 90 degrees: (0, 0, 2); plus a at (0, 1, -1).
  EXPECT_TRUE(world[2].translation.isApprox(Eigen::Vector3d(0, 1, 1), 1e-12)) << world[2].translation.transpose();
  std::vector<Rigid3d> rest;
  RestPose(s, &rest);
  EXPECT_TRUE(rest[2].translation.isApprox(Eigen::Vector3d(1, 2, 0), 1e-12));
}

TEST(ForwardKinematics, JetDerivativesMatchFiniteDifferences) {
  // The templated FK must carry Ceres Jets: d(world position of b)/d(rotation vector of a).
  using Jet = ceres::Jet<double, 3>;
  const Skeleton s = Chain3();
  std::mt19937 rng(5);
  std::normal_distribution<double> n(0, 0.7);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Vector3d v0(n(rng), n(rng), n(rng));
    const Eigen::Quaterniond root_r = ExpMap(Eigen::Vector3d(n(rng), n(rng), n(rng)));
    auto position_of_b = [&](const auto& rotvec) {
      using T = typename std::decay_t<decltype(rotvec)>::Scalar;
      const T angle = rotvec.norm();
      const Eigen::Matrix<T, 3, 1> axis = rotvec / angle;
      std::vector<Eigen::Quaternion<T>> r = {root_r.cast<T>(), Eigen::Quaternion<T>(Eigen::AngleAxis<T>(angle, axis)),
                                             Eigen::Quaternion<T>::Identity()};
      std::vector<Eigen::Matrix<T, 3, 1>> t;
      for (const Joint& j : s.joints) t.push_back(j.rest_translation.cast<T>());
      std::vector<Rigid3<T>> w(3);
      ForwardKinematics<T>(s, r.data(), t.data(), w.data());
      return Eigen::Matrix<T, 3, 1>(w[2].translation);
    };
    Eigen::Matrix<Jet, 3, 1> vj;
    for (int i = 0; i < 3; ++i) vj[i] = Jet(v0[i], i);
    const Eigen::Matrix<Jet, 3, 1> pj = position_of_b(vj);
    for (int i = 0; i < 3; ++i) {
      const double h = 1e-6;
      Eigen::Vector3d vp = v0, vm = v0;
      vp[i] += h;
      vm[i] -= h;
      const Eigen::Vector3d fd = (position_of_b(vp) - position_of_b(vm)) / (2 * h);
      for (int k = 0; k < 3; ++k) EXPECT_NEAR(pj[k].v[i], fd[k], 1e-6);
    }
  }
}

}  // namespace
}  // namespace mocap
