#include "playback/spline.h"

#include <algorithm>
#include <cmath>

namespace mocap {
namespace {

Status CheckKeys(const char* what, const std::vector<double>& times, const std::vector<Eigen::VectorXd>& values) {
  const std::string w = what;
  if (times.size() < 2) return Status::Error(w + ": needs at least 2 keys");
  if (times.size() != values.size()) return Status::Error(w + ": times and values differ in count");
  for (size_t i = 0; i < times.size(); ++i) {
    if (!std::isfinite(times[i])) return Status::Error(w + ": key " + std::to_string(i) + ": time not finite");
    if (i > 0 && !(times[i] > times[i - 1]))
      return Status::Error(w + ": key " + std::to_string(i) + ": times must increase strictly");
    if (values[i].size() != values[0].size() || values[i].size() == 0)
      return Status::Error(w + ": key " + std::to_string(i) + ": value size differs");
    if (!values[i].allFinite()) return Status::Error(w + ": key " + std::to_string(i) + ": value not finite");
  }
  return Status::Ok();
}

int FindSegment(const std::vector<double>& times, double t) {
  const auto it = std::upper_bound(times.begin(), times.end(), t);
  const int i = static_cast<int>(it - times.begin()) - 1;
  return std::clamp(i, 0, static_cast<int>(times.size()) - 2);
}

}  // namespace

Status CatmullRomSpline::Fit(const std::vector<double>& times, const std::vector<Eigen::VectorXd>& values) {
  MOCAP_RETURN_IF_ERROR(CheckKeys("CatmullRomSpline", times, values));
  times_ = times;
  values_ = values;
  const int n = static_cast<int>(times.size());
  tangents_.assign(n, Eigen::VectorXd::Zero(values[0].size()));
  for (int i = 0; i < n; ++i) {
    const int a = std::max(i - 1, 0), b = std::min(i + 1, n - 1);
    tangents_[i] = (values[b] - values[a]) / (times[b] - times[a]);
  }
  return Status::Ok();
}

int CatmullRomSpline::Segment(double t) const { return FindSegment(times_, t); }

Eigen::VectorXd CatmullRomSpline::Evaluate(double t) const {
  if (t <= times_.front()) return values_.front();
  if (t >= times_.back()) return values_.back();
  const int i = Segment(t);
  const double h = times_[i + 1] - times_[i], s = (t - times_[i]) / h;
  const double s2 = s * s, s3 = s2 * s;
  return (2 * s3 - 3 * s2 + 1) * values_[i] + (s3 - 2 * s2 + s) * h * tangents_[i] +
         (-2 * s3 + 3 * s2) * values_[i + 1] + (s3 - s2) * h * tangents_[i + 1];
}

Eigen::VectorXd CatmullRomSpline::Derivative(double t) const {
  if (t <= times_.front() || t >= times_.back()) return Eigen::VectorXd::Zero(values_[0].size());
  const int i = Segment(t);
  const double h = times_[i + 1] - times_[i], s = (t - times_[i]) / h;
  const double s2 = s * s;
  return ((6 * s2 - 6 * s) * values_[i] + (-6 * s2 + 6 * s) * values_[i + 1]) / h +
         (3 * s2 - 4 * s + 1) * tangents_[i] + (3 * s2 - 2 * s) * tangents_[i + 1];
}

Status CubicSpline::Fit(const std::vector<double>& times, const std::vector<Eigen::VectorXd>& values) {
  MOCAP_RETURN_IF_ERROR(CheckKeys("CubicSpline", times, values));
  times_ = times;
  values_ = values;
  const int n = static_cast<int>(times.size());
  const int dim = static_cast<int>(values[0].size());
  second_.assign(n, Eigen::VectorXd::Zero(dim));
  if (n == 2) return Status::Ok();
  // Interior equations: h_{i-1} M_{i-1} + 2 (h_{i-1} + h_i) M_i + h_i M_{i+1}
  //   = 6 ((p_{i+1} - p_i) / h_i - (p_i - p_{i-1}) / h_{i-1}),  M_0 = M_{n-1} = 0.
  const int m = n - 2;
  std::vector<double> sub(m), diag(m), sup(m);
  std::vector<Eigen::VectorXd> rhs(m);
  for (int k = 0; k < m; ++k) {
    const int i = k + 1;
    const double h0 = times[i] - times[i - 1], h1 = times[i + 1] - times[i];
    sub[k] = h0;
    diag[k] = 2 * (h0 + h1);
    sup[k] = h1;
    rhs[k] = 6 * ((values[i + 1] - values[i]) / h1 - (values[i] - values[i - 1]) / h0);
  }
  for (int k = 1; k < m; ++k) {  // forward elimination (diagonally dominant: stable)
    const double w = sub[k] / diag[k - 1];
    diag[k] -= w * sup[k - 1];
    rhs[k] -= w * rhs[k - 1];
  }
  second_[m] = rhs[m - 1] / diag[m - 1];
  for (int k = m - 2; k >= 0; --k) second_[k + 1] = (rhs[k] - sup[k] * second_[k + 2]) / diag[k];
  return Status::Ok();
}

int CubicSpline::Segment(double t) const { return FindSegment(times_, t); }

Eigen::VectorXd CubicSpline::Evaluate(double t) const {
  if (t <= times_.front()) return values_.front();
  if (t >= times_.back()) return values_.back();
  const int i = Segment(t);
  const double h = times_[i + 1] - times_[i];
  const double a = (times_[i + 1] - t) / h, b = (t - times_[i]) / h;
  return a * values_[i] + b * values_[i + 1] +
         ((a * a * a - a) * second_[i] + (b * b * b - b) * second_[i + 1]) * (h * h / 6.0);
}

Eigen::VectorXd CubicSpline::Derivative(double t) const {
  if (t <= times_.front() || t >= times_.back()) return Eigen::VectorXd::Zero(values_[0].size());
  const int i = Segment(t);
  const double h = times_[i + 1] - times_[i];
  const double a = (times_[i + 1] - t) / h, b = (t - times_[i]) / h;
  return (values_[i + 1] - values_[i]) / h +
         (-(3 * a * a - 1) * second_[i] + (3 * b * b - 1) * second_[i + 1]) * (h / 6.0);
}

Eigen::VectorXd CubicSpline::SecondDerivative(double t) const {
  if (t <= times_.front() || t >= times_.back()) return Eigen::VectorXd::Zero(values_[0].size());
  const int i = Segment(t);
  const double h = times_[i + 1] - times_[i];
  const double a = (times_[i + 1] - t) / h, b = (t - times_[i]) / h;
  return a * second_[i] + b * second_[i + 1];
}

}  // namespace mocap
