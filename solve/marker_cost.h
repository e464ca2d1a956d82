// Internal to solve/ (includes Ceres): the per-frame residuals of the motion
// solve. Not for other modules; tests include it for gradient checks.
#pragma once

#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <glog/logging.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <vector>

#include "data/skeleton.h"

namespace mocap::solve_internal {

// Ceres logs through glog to stderr (e.g. "Linear solver failure ... not
// positive definite" when a DOF is unobserved, which LM recovers from): the
// solve prints nothing unless asked. Sets glog's process-wide minimum level.
inline void QuietCeresLogging(bool verbose) {
  FLAGS_minloglevel = verbose ? google::GLOG_INFO : google::GLOG_FATAL;
  FLAGS_logtostderr = true;  // never log files in /tmp
}

// An angle in radians brought into (-pi, pi].
inline double WrapAngle(double angle) {
  angle = std::remainder(angle, 2 * M_PI);  // [-pi, pi]
  return angle <= -M_PI ? angle + 2 * M_PI : angle;
}

// Hinge angle (about the axis, relative to rest) of a local rotation: its twist, in (-pi, pi].
inline double HingeAngle(const Joint& joint, const Eigen::Quaterniond& local) {
  const Eigen::Quaterniond rel = joint.rest_rotation.conjugate() * local;
  return WrapAngle(2.0 * std::atan2(rel.vec().dot(joint.axis.normalized()), rel.w()));
}

// Right Jacobian of the SO(3) exponential: R Exp(d + e) ~= R Exp(d) Exp(Jr(d) e).
inline Eigen::Matrix3d RightJacobian(const Eigen::Vector3d& d) {
  const double theta2 = d.squaredNorm();
  Eigen::Matrix3d k;
  k << 0, -d.z(), d.y(), d.z(), 0, -d.x(), -d.y(), d.x(), 0;
  if (theta2 < 1e-12) return Eigen::Matrix3d::Identity() - 0.5 * k + k * k / 6.0;
  const double theta = std::sqrt(theta2);
  return Eigen::Matrix3d::Identity() - (1.0 - std::cos(theta)) / theta2 * k +
         (theta - std::sin(theta)) / (theta2 * theta) * k * k;
}

inline Eigen::Quaterniond ExpQ(const double* d) {
  const Eigen::Vector3d v(d[0], d[1], d[2]);
  const double angle = v.norm();
  if (angle < 1e-12) return Eigen::Quaterniond(1, 0.5 * v.x(), 0.5 * v.y(), 0.5 * v.z()).normalized();
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, v / angle));
}

// The pose of one frame as the solver sees it: per joint, the reference local
// rotation R_ref (previous frame's solution) and the parameter block (3 for a
// kFree/kBall joint's delta, 1 for a hinge angle, none for kFixed), plus the
// root translation. Blocks live in `params` at `offset[j]`; root translation at 0.
struct PoseState {
  std::vector<Eigen::Quaterniond> ref;  // local rotation reference, per joint
  std::vector<double> params;           // [root translation (3), then per-joint blocks]
  std::vector<int> offset;              // per joint: start of its block in params, -1 for kFixed
  std::vector<int> size;                // per joint: 3, 1 or 0
};

// Local rotation of joint j from its block (and reference).
inline Eigen::Quaterniond LocalRotation(const Joint& joint, const Eigen::Quaterniond& ref, const double* block) {
  switch (joint.type) {
    case JointType::kFree:
    case JointType::kBall:
      return ref * ExpQ(block);
    case JointType::kHinge:
      return joint.rest_rotation * Eigen::Quaterniond(Eigen::AngleAxisd(block[0], joint.axis.normalized()));
    case JointType::kFixed:
      break;
  }
  return joint.rest_rotation;
}

// One marker's residual sqrt(w) * c * (world_from_segment * offset - measured), metres,
// with analytic Jacobians. Parameter blocks: root translation (3), then one per
// joint of `chain` (root .. segment) that has one, in chain order. The measured
// position and scale are read through pointers so a problem built once serves
// every frame; scale 0 switches the marker off (missing this frame).
class MarkerCost : public ceres::CostFunction {
 public:
  MarkerCost(const Skeleton* skeleton, std::vector<int> chain, const PoseState* state, Eigen::Vector3d offset,
             const Eigen::Vector3d* measured, const double* scale)
      : skeleton_(skeleton),
        chain_(std::move(chain)),
        state_(state),
        offset_(offset),
        measured_(measured),
        scale_(scale) {
    set_num_residuals(3);
    mutable_parameter_block_sizes()->push_back(3);
    for (int j : chain_)
      if (state_->size[j] > 0) mutable_parameter_block_sizes()->push_back(state_->size[j]);
  }

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    // Forward along the chain, remembering each joint's world origin and rotation.
    constexpr int kMaxChain = 32;
    const int n = static_cast<int>(chain_.size());
    if (n > kMaxChain) return false;
    Eigen::Vector3d origin[kMaxChain];
    Eigen::Quaterniond world_rot[kMaxChain];
    const double* blocks[kMaxChain];
    Eigen::Quaterniond r = Eigen::Quaterniond::Identity();
    Eigen::Vector3d t(parameters[0][0], parameters[0][1], parameters[0][2]);
    int b = 1;
    for (int k = 0; k < n; ++k) {
      const int j = chain_[k];
      const Joint& joint = skeleton_->joints[j];
      if (k > 0) t = r * joint.rest_translation + t;
      blocks[k] = state_->size[j] > 0 ? parameters[b++] : nullptr;
      r = r * LocalRotation(joint, state_->ref[j], blocks[k]);
      origin[k] = t;
      world_rot[k] = r;
    }
    const Eigen::Vector3d p = r * offset_ + t;
    const double s = *scale_;
    Eigen::Map<Eigen::Vector3d> res(residuals);
    res = s * (p - *measured_);
    if (jacobians == nullptr) return true;
    if (jacobians[0]) {
      Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> j0(jacobians[0]);
      j0 = s * Eigen::Matrix3d::Identity();
    }
    b = 1;
    for (int k = 0; k < n; ++k) {
      const int j = chain_[k];
      if (!blocks[k]) continue;
      double* jac = jacobians[b++];
      if (!jac) continue;
      const Joint& joint = skeleton_->joints[j];
      const Eigen::Vector3d lever = p - origin[k];
      if (joint.type == JointType::kHinge) {
        Eigen::Map<Eigen::Vector3d> jh(jac);
        jh = s * (world_rot[k] * joint.axis.normalized()).cross(lever);
      } else {
        // d p / d delta = -[lever]x * R_world * Jr(delta).
        Eigen::Matrix3d skew;
        skew << 0, -lever.z(), lever.y(), lever.z(), 0, -lever.x(), -lever.y(), lever.x(), 0;
        const Eigen::Vector3d d(blocks[k][0], blocks[k][1], blocks[k][2]);
        Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> jb(jac);
        jb = -s * skew * world_rot[k].toRotationMatrix() * RightJacobian(d);
      }
    }
    return true;
  }

 private:
  const Skeleton* skeleton_;
  std::vector<int> chain_;
  const PoseState* state_;
  Eigen::Vector3d offset_;
  const Eigen::Vector3d* measured_;
  const double* scale_;
};

// The same Jacobians as MarkerCost for every marker of one frame at once, for
// the solve's own LM loops (the per-frame solve and the smoother): the pose's
// forward kinematics once, then per marker d p / d value = axis.cross(p -
// origin), where axis is a hinge's world axis or a column of R_world Jr(delta)
// for a ball, and the identity for the root translation.
class PoseJacobian {
 public:
  // `size` and `offset` as PoseState's; `ref` per joint; `x` the frame's values.
  void Compute(const Skeleton& sk, const std::vector<int>& size, const std::vector<int>& offset,
               const Eigen::Quaterniond* ref, const double* x) {
    const int nj = sk.num_joints();
    size_ = &size;
    offset_ = &offset;
    origin_.resize(nj);
    rot_.resize(nj);
    axes_.resize(nj);
    for (int j = 0; j < nj; ++j) {
      const Joint& joint = sk.joints[j];
      const double* block = size[j] > 0 ? x + offset[j] : nullptr;
      const Eigen::Matrix3d local = LocalRotation(joint, ref[j], block).toRotationMatrix();
      if (joint.parent < 0) {
        origin_[j] = Eigen::Vector3d(x[0], x[1], x[2]);
        rot_[j] = local;
      } else {
        origin_[j] = rot_[joint.parent] * joint.rest_translation + origin_[joint.parent];
        rot_[j] = rot_[joint.parent] * local;
      }
      if (size[j] == 3) axes_[j] = rot_[j] * RightJacobian(Eigen::Vector3d(block[0], block[1], block[2]));
      if (size[j] == 1) axes_[j].col(0) = rot_[j] * joint.axis.normalized();
    }
  }

  // World position of a point at `offset` in joint `segment`'s frame.
  Eigen::Vector3d Point(int segment, const Eigen::Vector3d& offset) const {
    return rot_[segment] * offset + origin_[segment];
  }

  // scale * d p / d value for the point p on `chain` (root .. its segment):
  // the value indices (increasing) and columns; returns their count (at most kMaxColumns).
  static constexpr int kMaxColumns = 128;
  int Columns(const std::vector<int>& chain, const Eigen::Vector3d& p, double scale, int* index,
              Eigen::Vector3d* column) const {
    int nc = 0;
    for (int c = 0; c < 3; ++c) index[nc] = c, column[nc++] = scale * Eigen::Vector3d::Unit(c);
    for (int j : chain) {
      const Eigen::Vector3d lever = p - origin_[j];
      for (int c = 0; c < (*size_)[j] && nc < kMaxColumns; ++c)
        index[nc] = (*offset_)[j] + c, column[nc++] = scale * axes_[j].col(c).cross(lever);
    }
    return nc;
  }

 private:
  const std::vector<int>* size_ = nullptr;
  const std::vector<int>* offset_ = nullptr;
  std::vector<Eigen::Vector3d> origin_;
  std::vector<Eigen::Matrix3d> rot_, axes_;
};

// h (lower half) += w J^T J and g += w J^T r for one 3-row residual r whose
// Jacobian has the given columns (value indices increasing).
inline void AddNormal(int nc, const int* index, const Eigen::Vector3d* column, const Eigen::Vector3d& r, double w,
                      Eigen::MatrixXd* h, Eigen::VectorXd* g) {
  for (int a = 0; a < nc; ++a) {
    const Eigen::Vector3d wa = w * column[a];
    (*g)[index[a]] += wa.dot(r);
    for (int b = 0; b <= a; ++b) (*h)(index[a], index[b]) += wa.dot(column[b]);
  }
}

// The damping of the solve's own Levenberg-Marquardt loops, as Ceres' (its
// initial trust region 1e4, Nielsen's update): each step solves
// (H + lambda clamp(diag H, 1e-6, 1e32)) dx = -g.
struct LmDamping {
  double lambda = 1e-4;
  double nu = 2.0;
  // A step taken; rho = actual / predicted decrease of the cost.
  void Accepted(double rho) {
    lambda *= std::max(1.0 / 3.0, 1.0 - std::pow(2.0 * rho - 1.0, 3));
    nu = 2.0;
  }
  void Rejected() {
    lambda *= nu;
    nu *= 2.0;
  }
  bool GaveUp() const { return lambda > 1e32; }
};

// Cauchy loss of scale a, with b = a^2 as Ceres: rho(s) = b log(1 + s / b),
// rho'(s) = 1 / (1 + s / b).
inline double CauchyRho(double s, double b) { return b * std::log1p(s / b); }
inline double CauchyWeight(double s, double b) { return 1.0 / (1.0 + s / b); }

// XYZ Euler angles (R = Rx(a) Ry(b) Rz(c)) of a rotation matrix, templated for Jets.
template <typename T>
Eigen::Matrix<T, 3, 1> EulerXyz(const Eigen::Matrix<T, 3, 3>& m) {
  using std::asin;
  using std::atan2;
  T s = m(0, 2);
  if (s > T(1.0 - 1e-12)) s = T(1.0 - 1e-12);
  if (s < T(-1.0 + 1e-12)) s = T(-1.0 + 1e-12);
  return Eigen::Matrix<T, 3, 1>(atan2(-m(1, 2), m(2, 2)), asin(s), atan2(-m(0, 1), m(0, 0)));
}

// One-sided penalty: weight * (amount past [lo, hi]); 0 inside.
template <typename T>
T PastLimit(const T& v, double lo, double hi, double weight) {
  if (v > T(hi)) return T(weight) * (v - T(hi));
  if (v < T(lo)) return T(weight) * (v - T(lo));
  return T(0.0);
}

// Ball joint limit: the XYZ Euler angles of rest^-1 * R_ref * Exp(delta) kept in
// [limit_min, limit_max]. Residual 3, block: delta (3).
struct BallLimitCost {
  BallLimitCost(const Joint* joint, const Eigen::Quaterniond* ref, const double* weight)
      : joint_(joint), ref_(ref), weight_(weight) {}
  template <typename T>
  bool operator()(const T* delta, T* residual) const {
    Eigen::Matrix<T, 3, 3, Eigen::ColMajor> exp_delta;
    ceres::AngleAxisToRotationMatrix(delta, ceres::ColumnMajorAdapter3x3(exp_delta.data()));
    const Eigen::Matrix3d base = (joint_->rest_rotation.conjugate() * *ref_).toRotationMatrix();
    const Eigen::Matrix<T, 3, 3> rel = base.cast<T>() * exp_delta;
    const Eigen::Matrix<T, 3, 1> e = EulerXyz<T>(rel);
    for (int i = 0; i < 3; ++i) residual[i] = PastLimit(e[i], joint_->limit_min[i], joint_->limit_max[i], *weight_);
    return true;
  }
  static ceres::CostFunction* Create(const Joint* joint, const Eigen::Quaterniond* ref, const double* weight) {
    return new ceres::AutoDiffCostFunction<BallLimitCost, 3, 3>(new BallLimitCost(joint, ref, weight));
  }
  const Joint* joint_;
  const Eigen::Quaterniond* ref_;
  const double* weight_;
};

// Hinge limit on the angle itself; the weight is read through a pointer (it may change per frame). Residual 1, block:
// angle (1).
struct HingeLimitCost {
  HingeLimitCost(double lo, double hi, const double* weight) : lo_(lo), hi_(hi), weight_(weight) {}
  template <typename T>
  bool operator()(const T* angle, T* residual) const {
    residual[0] = PastLimit(angle[0], lo_, hi_, *weight_);
    return true;
  }
  static ceres::CostFunction* Create(double lo, double hi, const double* weight) {
    return new ceres::AutoDiffCostFunction<HingeLimitCost, 1, 1>(new HingeLimitCost(lo, hi, weight));
  }
  double lo_, hi_;
  const double* weight_;
};

// weight * (x - predicted), the constant-velocity prior, for a block of N values;
// `predicted` is read through a pointer (updated per frame).
template <int N>
struct SmoothnessCost {
  SmoothnessCost(const double* predicted, const double* weight) : predicted_(predicted), weight_(weight) {}
  template <typename T>
  bool operator()(const T* x, T* residual) const {
    for (int i = 0; i < N; ++i) residual[i] = T(*weight_) * (x[i] - T(predicted_[i]));
    return true;
  }
  static ceres::CostFunction* Create(const double* predicted, const double* weight) {
    return new ceres::AutoDiffCostFunction<SmoothnessCost, N, N>(new SmoothnessCost(predicted, weight));
  }
  const double* predicted_;
  const double* weight_;
};

// Sparse normal Cholesky through Eigen's simplicial LDLT when Ceres has it
// (else SuiteSparse, else dense QR). The solve's problems are banded in time
// (frames coupled to their neighbours only) and run one per thread: with
// SuiteSparse, CHOLMOD's supernodal BLAS calls on small blocks spent a third
// of the smoother's wall time switching ATLAS threads, and Eigen's factor was
// faster outright (300-frame walk, 20 iterations: linear solver 3.25 s
// against 5.5 s; `mocap_bench --benchmark_filter=BM_SolveMotion`).
inline void UseSparseCholesky(ceres::Solver::Options* so) {
  so->linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  for (ceres::SparseLinearAlgebraLibraryType lib : {ceres::EIGEN_SPARSE, ceres::SUITE_SPARSE, ceres::CX_SPARSE})
    if (ceres::IsSparseLinearAlgebraLibraryTypeAvailable(lib)) {
      so->sparse_linear_algebra_library_type = lib;
      return;
    }
  so->linear_solver_type = ceres::DENSE_QR;
}

}  // namespace mocap::solve_internal
