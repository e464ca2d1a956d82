// Zero-lag Butterworth against independent truth: scipy.signal.butter's
// published coefficients, the analytic magnitude of a bilinear Butterworth,
// and sinusoids whose phase must not move.
#include "capture/filter.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <vector>

namespace mocap {
namespace {

constexpr double kPi = 3.14159265358979323846;

std::vector<double> Multiply(const std::vector<double>& p, const std::vector<double>& q) {
  std::vector<double> r(p.size() + q.size() - 1, 0.0);
  for (size_t i = 0; i < p.size(); ++i)
    for (size_t j = 0; j < q.size(); ++j) r[i + j] += p[i] * q[j];
  return r;
}

// The transfer function's polynomials from the sections (scipy's sos2tf).
void ToTransferFunction(const std::vector<Biquad>& sections, std::vector<double>* b, std::vector<double>* a) {
  *b = {1};
  *a = {1};
  for (const Biquad& q : sections) {
    *b = Multiply(*b, {q.b0, q.b1, q.b2});
    *a = Multiply(*a, {1, q.a1, q.a2});
  }
}

// One marker, `frames` samples of f(t) on x (y, z constant).
MarkerTrajectories Signal(int frames, double rate, double (*f)(double)) {
  MarkerTrajectories m;
  m.frame_rate = rate;
  m.labels = {"m"};
  m.Resize(frames, 1);
  for (int i = 0; i < frames; ++i) {
    m.positions[i] = Eigen::Vector3d(f(i / rate), 1.0, -0.5);
    m.states[i] = SampleState::kMeasured;
  }
  return m;
}

// Amplitude and phase of the frequency-`hz` component of x over frames
// [from, to), by least squares on sin and cos.
void FitSine(const MarkerTrajectories& m, double hz, int from, int to, double* amplitude, double* phase) {
  Eigen::MatrixXd a(to - from, 3);
  Eigen::VectorXd y(to - from);
  for (int i = from; i < to; ++i) {
    const double w = 2 * kPi * hz * i / m.frame_rate;
    a.row(i - from) << std::sin(w), std::cos(w), 1;
    y(i - from) = m.position(i, 0).x();
  }
  const Eigen::Vector3d c = a.colPivHouseholderQr().solve(y);
  *amplitude = std::hypot(c(0), c(1));
  *phase = std::atan2(c(1), c(0));
}

TEST(Butterworth, RefusesBadOptionsAndInputs) {
  std::string why;
  EXPECT_TRUE(ButterworthOptions().IsValid(&why)) << why;
  for (double cutoff : {0.0, -3.0, double(NAN), double(INFINITY)}) {
    ButterworthOptions o;
    o.cutoff_hz = cutoff;
    EXPECT_FALSE(o.IsValid(&why)) << cutoff;
  }
  for (int order : {0, 1, 3, 10, -2}) {
    ButterworthOptions o;
    o.order = order;
    EXPECT_FALSE(o.IsValid(&why)) << order;
  }
  ButterworthOptions o;
  o.min_run_samples = -1;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_FALSE(why.empty());

  MarkerTrajectories m = Signal(100, 100, [](double t) { return t; });
  EXPECT_FALSE(ButterworthFilter(o, &m).ok());
  EXPECT_FALSE(ButterworthFilter(ButterworthOptions(), nullptr).ok());
  ButterworthOptions nyquist;
  nyquist.cutoff_hz = 50;  // = half of 100 Hz
  const Status s = ButterworthFilter(nyquist, &m);
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(s.message().find('\n'), std::string::npos);
  m.positions[7] = Eigen::Vector3d::Constant(NAN);  // measured but not finite
  EXPECT_FALSE(ButterworthFilter(ButterworthOptions(), &m).ok());
  // Out-of-range designs are empty, not garbage.
  EXPECT_TRUE(DesignButterworthLowPass(3, 6, 120).empty());
  EXPECT_TRUE(DesignButterworthLowPass(2, 60, 120).empty());
  EXPECT_TRUE(DesignButterworthLowPass(2, 6, 0).empty());
}

// scipy.signal.butter(2, 0.1) (6 Hz at 120 Hz) and butter(4, 0.2) (20 Hz at
// 200 Hz), as printed by scipy; by hand for order 2: K = tan(pi 6/120) =
// 0.15838444, a0 = 1 + sqrt2 K + K^2 = 1.24907508, b0 = K^2 / a0 = 0.02008337,
// a1 = 2 (K^2 - 1) / a0 = -1.56101808, a2 = (1 - sqrt2 K + K^2) / a0 = 0.64135154.
TEST(Butterworth, CoefficientsMatchScipyButter) {
  std::vector<double> b, a;
  ToTransferFunction(DesignButterworthLowPass(2, 6, 120), &b, &a);
  const std::vector<double> b2 = {0.02008337, 0.04016673, 0.02008337}, a2 = {1, -1.56101808, 0.64135154};
  ASSERT_EQ(b.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(b[i], b2[i], 1e-8) << i;
    EXPECT_NEAR(a[i], a2[i], 1e-8) << i;
  }
  ToTransferFunction(DesignButterworthLowPass(4, 20, 200), &b, &a);
  const std::vector<double> b4 = {0.00482434, 0.01929737, 0.02894606, 0.01929737, 0.00482434};
  const std::vector<double> a4 = {1, -2.36951301, 2.31398841, -1.05466541, 0.18737949};
  ASSERT_EQ(b.size(), 5u);
  for (int i = 0; i < 5; ++i) {
    EXPECT_NEAR(b[i], b4[i], 1e-8) << i;
    EXPECT_NEAR(a[i], a4[i], 1e-8) << i;
  }
  // Winter's correction for 2 passes of order 2: C = (sqrt2 - 1)^(1/4) = 0.80224.
  ButterworthOptions o;
  o.cutoff_hz = 6;
  const double pass = ButterworthPassCutoffHz(o, 120);
  EXPECT_NEAR(std::tan(kPi * 6 / 120) / std::tan(kPi * pass / 120), 0.8022432629, 1e-9);
  o.correct_for_passes = false;
  EXPECT_DOUBLE_EQ(ButterworthPassCutoffHz(o, 120), 6);
}

// Gain of the forward-backward cascade on sinusoids = |H|^2 of one pass, with
// |H(f)|^2 = 1 / (1 + (tan(pi f/fs) / tan(pi fc'/fs))^(2 order)) for a bilinear
// Butterworth; with Winter's correction the cascade is -3 dB (1/sqrt2) at the
// requested cutoff. Phase stays 0.
TEST(Butterworth, FrequencyResponseAndZeroPhaseOnSinusoids) {
  const double rate = 120;
  for (int order : {2, 4}) {
    for (bool correct : {true, false}) {
      ButterworthOptions o;
      o.cutoff_hz = 6;
      o.order = order;
      o.correct_for_passes = correct;
      const double pass = ButterworthPassCutoffHz(o, rate);
      for (double hz : {0.5, 2.0, 4.0, 6.0, 8.0, 12.0, 24.0}) {
        static double freq;
        freq = hz;
        MarkerTrajectories m = Signal(2400, rate, [](double t) { return 0.05 * std::sin(2 * kPi * freq * t + 0.3); });
        int touched = 0;
        ASSERT_TRUE(ButterworthFilter(o, &m, &touched).ok());
        EXPECT_EQ(touched, 2400);
        double amplitude, phase;
        FitSine(m, hz, 400, 2000, &amplitude, &phase);
        const double ratio = std::tan(kPi * hz / rate) / std::tan(kPi * pass / rate);
        const double expected = 1 / (1 + std::pow(ratio, 2 * order));
        EXPECT_NEAR(amplitude / 0.05, expected, 1e-4) << "order " << order << " " << hz << " Hz";
        if (expected > 1e-3) {
          EXPECT_NEAR(phase, 0.3, 1e-4) << "order " << order << " " << hz << " Hz";
        }
        if (hz == 6.0) {
          EXPECT_NEAR(amplitude / 0.05, correct ? 1 / std::sqrt(2.0) : 0.5, 1e-6);
        }
        EXPECT_NEAR(m.position(1200, 0).y(), 1.0, 1e-9);  // constants pass unchanged
      }
    }
  }
}

// A 1 Hz sine's peaks stay on their frames (zero lag); a forward-only pass
// of the same filter would shift them by several frames.
TEST(Butterworth, PeaksStayOnTheirFrames) {
  MarkerTrajectories m = Signal(600, 120, [](double t) { return std::sin(2 * kPi * 1.0 * t); });
  ButterworthOptions o;
  ASSERT_TRUE(ButterworthFilter(o, &m).ok());
  // Peaks of sin(2 pi t) at t = 0.25 + k s: frames 30, 150, ..., 510.
  for (int peak = 30; peak < 600; peak += 120) {
    int best = peak - 10;
    for (int f = peak - 10; f <= peak + 10; ++f)
      if (m.position(f, 0).x() > m.position(best, 0).x()) best = f;
    EXPECT_EQ(best, peak);
    EXPECT_NEAR(m.position(peak, 0).x(), 1.0, 2e-3);  // 1 Hz gain at a 6 Hz cutoff: 0.99995
  }
  for (int i = 0; i < 600; ++i) EXPECT_EQ(m.state(i, 0), SampleState::kFiltered);
}

// Padding tames edge transients: a slow sine plus an offset and a ramp (well
// below cutoff) comes back within 0.5 mm everywhere, ends included.
TEST(Butterworth, EdgesStayCloseOnSlowSignals) {
  MarkerTrajectories m = Signal(240, 120, [](double t) { return 0.8 + 0.3 * t + 0.1 * std::sin(2 * kPi * 0.5 * t); });
  const MarkerTrajectories truth = m;
  ASSERT_TRUE(ButterworthFilter(ButterworthOptions(), &m).ok());
  double worst = 0;
  for (int i = 0; i < 240; ++i) worst = std::max(worst, std::abs(m.position(i, 0).x() - truth.position(i, 0).x()));
  std::printf("slow signal, worst deviation %.4f mm (ends included)\n", worst * 1e3);
  EXPECT_LT(worst, 5e-4);
}

// Runs of valid samples are filtered separately; short ones are untouched,
// missing samples stay missing, filled ones are smoothed but stay kFilled.
TEST(Butterworth, ShortRunsUntouchedAndStatesKept) {
  MarkerTrajectories m = Signal(100, 100, [](double t) { return std::sin(40 * t); });
  for (int f = 20; f < 25; ++f) {
    m.positions[f] = Eigen::Vector3d::Constant(NAN);
    m.states[f] = SampleState::kMissing;
  }
  for (int f = 30; f < 35; ++f) {
    m.positions[f] = Eigen::Vector3d::Constant(NAN);
    m.states[f] = SampleState::kMissing;
  }
  m.states[60] = SampleState::kFilled;
  const MarkerTrajectories before = m;
  ButterworthOptions o;  // auto min run: 3 (2 + 1) + 1 = 10 samples
  int touched = 0;
  ASSERT_TRUE(ButterworthFilter(o, &m, &touched).ok());
  EXPECT_EQ(touched, 20 + 65);  // runs [0, 20) and [35, 100); [25, 30) is too short
  for (int f = 25; f < 30; ++f) {
    EXPECT_EQ(m.state(f, 0), SampleState::kMeasured);
    EXPECT_EQ(m.position(f, 0), before.position(f, 0));
  }
  for (int f : {20, 24, 30, 34}) EXPECT_EQ(m.state(f, 0), SampleState::kMissing);
  for (int f : {0, 19, 35, 99}) EXPECT_EQ(m.state(f, 0), SampleState::kFiltered);
  EXPECT_EQ(m.state(60, 0), SampleState::kFilled);
  EXPECT_NE(m.position(60, 0), before.position(60, 0));
  EXPECT_TRUE(m.Validate().ok());
  // A raised minimum leaves the 20-sample run alone too.
  m = before;
  o.min_run_samples = 21;
  ASSERT_TRUE(ButterworthFilter(o, &m, &touched).ok());
  EXPECT_EQ(touched, 65);
  EXPECT_EQ(m.state(0, 0), SampleState::kMeasured);
}

}  // namespace
}  // namespace mocap
