#include "playback/spline.h"

#include <gtest/gtest.h>

#include <cmath>

namespace mocap {
namespace {

std::vector<Eigen::VectorXd> Scalars(const std::vector<double>& v) {
  std::vector<Eigen::VectorXd> out;
  for (double x : v) out.push_back(Eigen::VectorXd::Constant(1, x));
  return out;
}

TEST(Spline, RefusesBadKeys) {
  CatmullRomSpline c;
  CubicSpline s;
  EXPECT_FALSE(c.Fit({0}, Scalars({1})).ok());
  EXPECT_FALSE(s.Fit({0, 0}, Scalars({1, 2})).ok());  // not increasing
  EXPECT_FALSE(s.Fit({0, 1}, Scalars({1})).ok());     // count mismatch
  EXPECT_FALSE(c.Fit({0, NAN}, Scalars({1, 2})).ok());
  EXPECT_FALSE(c.Fit({0, 1}, Scalars({1, INFINITY})).ok());
}

TEST(Spline, BothInterpolateTheirKeys) {
  const std::vector<double> t = {0, 0.4, 1.1, 2.0, 2.3, 3.5};
  const auto v = Scalars({0.2, -1.0, 0.7, 0.1, 2.5, -0.3});
  CatmullRomSpline c;
  CubicSpline s;
  ASSERT_TRUE(c.Fit(t, v).ok());
  ASSERT_TRUE(s.Fit(t, v).ok());
  for (size_t i = 0; i < t.size(); ++i) {
    EXPECT_NEAR(c.Evaluate(t[i])[0], v[i][0], 1e-12);
    EXPECT_NEAR(s.Evaluate(t[i])[0], v[i][0], 1e-12);
  }
}

// A cubic spline reproduces a straight line exactly and its derivatives agree
// with finite differences; the C2 spline's second derivative is continuous at
// the keys, the Catmull-Rom's is not (it jumps for these keys).
TEST(Spline, C2IsContinuousInAccelerationCatmullRomIsNot) {
  const std::vector<double> t = {0, 0.5, 1.0, 1.7, 2.0, 3.0};
  const auto v = Scalars({0, 1, -0.5, 0.8, 0.0, 1.0});
  CatmullRomSpline c;
  CubicSpline s;
  ASSERT_TRUE(c.Fit(t, v).ok());
  ASSERT_TRUE(s.Fit(t, v).ok());
  // One-sided limits at each key: the difference over 2h is at most 2h |p'''|.
  const double h = 1e-9;
  double max_jump_c2 = 0, max_jump_cr = 0;
  for (size_t i = 1; i + 1 < t.size(); ++i) {
    max_jump_c2 = std::max(max_jump_c2, std::abs(s.SecondDerivative(t[i] + h)[0] - s.SecondDerivative(t[i] - h)[0]));
    const auto d2 = [&](double x) {
      const double e = 1e-4;
      return (c.Evaluate(x + e)[0] - 2 * c.Evaluate(x)[0] + c.Evaluate(x - e)[0]) / (e * e);
    };
    max_jump_cr = std::max(max_jump_cr, std::abs(d2(t[i] + 2e-3) - d2(t[i] - 2e-3)));
    // First derivatives continuous for both.
    EXPECT_NEAR(s.Derivative(t[i] + h)[0], s.Derivative(t[i] - h)[0], 1e-6);
    EXPECT_NEAR(c.Derivative(t[i] + h)[0], c.Derivative(t[i] - h)[0], 1e-6);
  }
  EXPECT_LT(max_jump_c2, 1e-5);
  EXPECT_GT(max_jump_cr, 1.0);
  // Natural ends.
  EXPECT_NEAR(s.SecondDerivative(t.front() + 1e-9)[0], 0.0, 1e-6);
  // Derivatives against central differences.
  for (double x : {0.3, 0.77, 1.9, 2.6}) {
    const double e = 1e-6;
    EXPECT_NEAR(s.Derivative(x)[0], (s.Evaluate(x + e)[0] - s.Evaluate(x - e)[0]) / (2 * e), 1e-6);
    EXPECT_NEAR(c.Derivative(x)[0], (c.Evaluate(x + e)[0] - c.Evaluate(x - e)[0]) / (2 * e), 1e-6);
    EXPECT_NEAR(s.SecondDerivative(x)[0], (s.Derivative(x + e)[0] - s.Derivative(x - e)[0]) / (2 * e), 1e-5);
  }
  // A line through the keys stays a line (both).
  const auto line = Scalars({1, 2, 3, 4.4, 5, 7});
  ASSERT_TRUE(s.Fit(t, line).ok());
  ASSERT_TRUE(c.Fit({0, 1, 2, 3}, Scalars({1, 3, 5, 7})).ok());
  EXPECT_NEAR(c.Evaluate(1.37)[0], 1 + 2 * 1.37, 1e-12);
  ASSERT_TRUE(s.Fit({0, 1, 2, 3}, Scalars({1, 3, 5, 7})).ok());
  EXPECT_NEAR(s.Evaluate(2.21)[0], 1 + 2 * 2.21, 1e-12);
}

}  // namespace
}  // namespace mocap
