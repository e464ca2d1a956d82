#include "solve/banded.h"

#include <algorithm>
#include <utility>

namespace mocap::solve_internal {

void BandedSystem::Reset(int values, int nf) {
  n = values, frames = nf;
  d.assign(nf, Eigen::MatrixXd::Zero(n, n));
  e1.assign(std::max(nf - 1, 0), Eigen::MatrixXd::Zero(n, n));
  e2.assign(std::max(nf - 2, 0), Eigen::MatrixXd::Zero(n, n));
  g.assign(nf, Eigen::VectorXd::Zero(n));
}

void BandedSystem::Clear() {
  for (auto& m : d) m.setZero();
  for (auto& m : e1) m.setZero();
  for (auto& m : e2) m.setZero();
  for (auto& v : g) v.setZero();
}

double BandedSystem::Quadratic(const std::vector<Eigen::VectorXd>& v) const {
  double q = 0;
  for (int k = 0; k < frames; ++k) {
    q += v[k].dot(d[k].selfadjointView<Eigen::Lower>() * v[k]);
    if (k + 1 < frames) q += 2 * v[k + 1].dot(e1[k] * v[k]);
    if (k + 2 < frames) q += 2 * v[k + 2].dot(e2[k] * v[k]);
  }
  return q;
}

bool BandedCholesky::Factor(const BandedSystem& h, double lambda) {
  const int nf = h.frames, n = h.n;
  l0_.resize(nf);
  l1_.resize(std::max(nf - 1, 0));
  l2_.resize(std::max(nf - 2, 0));
  Eigen::MatrixXd s;
  for (int i = 0; i < nf; ++i) {
    // A(i,i) = L(i,i-2) L(i,i-2)^T + L(i,i-1) L(i,i-1)^T + L(i,i) L(i,i)^T.
    s = h.d[i].selfadjointView<Eigen::Lower>();
    for (int k = 0; k < n; ++k) s(k, k) += lambda * std::clamp(h.d[i](k, k), 1e-6, 1e32);
    if (i >= 1) s.noalias() -= l1_[i - 1] * l1_[i - 1].transpose();
    if (i >= 2) s.noalias() -= l2_[i - 2] * l2_[i - 2].transpose();
    l0_[i].compute(s);
    if (l0_[i].info() != Eigen::Success) return false;
    // A(i+1,i) = L(i+1,i-1) L(i,i-1)^T + L(i+1,i) L(i,i)^T.
    if (i + 1 < nf) {
      l1_[i] = h.e1[i];
      if (i >= 1) l1_[i].noalias() -= l2_[i - 1] * l1_[i - 1].transpose();
      l0_[i].matrixU().solveInPlace<Eigen::OnTheRight>(l1_[i]);
    }
    // A(i+2,i) = L(i+2,i) L(i,i)^T.
    if (i + 2 < nf) {
      l2_[i] = h.e2[i];
      l0_[i].matrixU().solveInPlace<Eigen::OnTheRight>(l2_[i]);
    }
  }
  return true;
}

void BandedCholesky::Solve(const std::vector<Eigen::VectorXd>& b, std::vector<Eigen::VectorXd>* x) const {
  const int nf = static_cast<int>(l0_.size());
  x->resize(nf);
  for (int i = 0; i < nf; ++i) {
    Eigen::VectorXd y = b[i];
    if (i >= 1) y.noalias() -= l1_[i - 1] * (*x)[i - 1];
    if (i >= 2) y.noalias() -= l2_[i - 2] * (*x)[i - 2];
    l0_[i].matrixL().solveInPlace(y);
    (*x)[i] = std::move(y);
  }
  for (int i = nf - 1; i >= 0; --i) {
    Eigen::VectorXd& y = (*x)[i];
    if (i + 1 < nf) y.noalias() -= l1_[i].transpose() * (*x)[i + 1];
    if (i + 2 < nf) y.noalias() -= l2_[i].transpose() * (*x)[i + 2];
    l0_[i].matrixU().solveInPlace(y);
  }
}

}  // namespace mocap::solve_internal
