// Internal to solve/ (tests and the bench include it): the smoother's normal
// equations, block pentadiagonal in time, and their block Cholesky factor.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <vector>

namespace mocap::solve_internal {

// H = J^T J and g = J^T r of a problem over `frames` frames of n values each,
// where a residual couples frames at most two apart: the markers couple the
// values of one frame (d[f], n x n), the second differences each value with
// itself one and two frames away (e1[f] = H(f+1, f), e2[f] = H(f+2, f)).
// d is read through its lower half only; e1 and e2 are whole blocks.
struct BandedSystem {
  int n = 0, frames = 0;
  std::vector<Eigen::MatrixXd> d, e1, e2;
  std::vector<Eigen::VectorXd> g;

  void Reset(int values, int nf);  // sized and zeroed
  void Clear();                    // zeroed
  // v^T H v for per-frame vectors v.
  double Quadratic(const std::vector<Eigen::VectorXd>& v) const;
};

// H + lambda diag(H) = L L^T with L block lower triangular and two blocks
// wide: per frame one n x n Cholesky, two products with the rows above and two
// triangular solves, about 6 n^3 flops a frame, no fill outside the band
// (300 frames of 54 values: 31 ms against 68 for Eigen's simplicial LDLT of
// the same matrix, Ceres' sparse choice here; BM_SmootherBandedCholesky).
class BandedCholesky {
 public:
  // The diagonal added is lambda * clamp(H_ii, 1e-6, 1e32), as Ceres' LM.
  // False when a pivot block is not positive definite.
  bool Factor(const BandedSystem& h, double lambda);
  // x = (H + lambda diag(H))^-1 b, frame by frame.
  void Solve(const std::vector<Eigen::VectorXd>& b, std::vector<Eigen::VectorXd>* x) const;

 private:
  std::vector<Eigen::LLT<Eigen::MatrixXd>> l0_;  // L(i, i)
  std::vector<Eigen::MatrixXd> l1_, l2_;         // L(i+1, i), L(i+2, i)
};

}  // namespace mocap::solve_internal
