// Keyframe interpolation of independent motion parameters (one scalar or
// vector channel per parameter: a translation, an axis-angle, a (u, v) path
// parameter): matrices are built from the interpolated parameters, never
// interpolated themselves.
//
// CatmullRomSpline: C1 cubic Hermite through the keys, tangents
//   m_i = (p_{i+1} - p_{i-1}) / (t_{i+1} - t_{i-1})   (one-sided at the ends),
// local: moving a key changes four segments only. Second derivative jumps at keys.
// CubicSpline: the C2 interpolating cubic (natural ends: p'' = 0 at the first
// and last key), for paths whose acceleration must be continuous (a camera's
// flight, so its orientation from the tangent turns smoothly). Global: a key
// influences every segment. Solved with the tridiagonal (Thomas) algorithm.
//
// Times are seconds, strictly increasing; values of any fixed dimension.
// Outside [t_0, t_last] both clamp to the end keys' values (zero derivatives).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "data/status.h"

namespace mocap {

class CatmullRomSpline {
 public:
  // >= 2 keys, strictly increasing finite times, equal-size finite values.
  Status Fit(const std::vector<double>& times, const std::vector<Eigen::VectorXd>& values);
  Eigen::VectorXd Evaluate(double t) const;
  Eigen::VectorXd Derivative(double t) const;  // d/dt, per second
  double start() const { return times_.front(); }
  double end() const { return times_.back(); }

 private:
  int Segment(double t) const;
  std::vector<double> times_;
  std::vector<Eigen::VectorXd> values_, tangents_;
};

class CubicSpline {
 public:
  Status Fit(const std::vector<double>& times, const std::vector<Eigen::VectorXd>& values);
  Eigen::VectorXd Evaluate(double t) const;
  Eigen::VectorXd Derivative(double t) const;
  Eigen::VectorXd SecondDerivative(double t) const;
  double start() const { return times_.front(); }
  double end() const { return times_.back(); }

 private:
  int Segment(double t) const;
  std::vector<double> times_;
  std::vector<Eigen::VectorXd> values_, second_;  // second_: p'' at each key
};

}  // namespace mocap
