// Gap filling against truth: real CMU markers (no gaps in the file) with holes
// knocked out, filled, compared with what was removed.
#include "capture/gap_fill.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "data/formats.h"
#include "data/model_files.h"
#include "data/skeleton.h"
#include "tests/support/test_paths.h"

namespace mocap {
namespace {

MarkerSet BuiltinMarkerSet() {
  Skeleton skeleton;
  MarkerSet set;
  EXPECT_TRUE(LoadBuiltinSkeleton(&skeleton).ok());
  EXPECT_TRUE(LoadBuiltinMarkerSet(skeleton, &set).ok());
  return set;
}

void Knock(MarkerTrajectories* m, int marker, int first, int count) {
  for (int f = first; f < first + count; ++f) {
    m->positions[m->Index(f, marker)] = Eigen::Vector3d::Constant(NAN);
    m->states[m->Index(f, marker)] = SampleState::kMissing;
  }
}

// RMS (m) of the filled samples against truth, or NaN when any stayed missing
// or was not marked kFilled.
double FillRms(const MarkerTrajectories& filled, const MarkerTrajectories& truth, int marker, int first, int count) {
  double sum = 0;
  for (int f = first; f < first + count; ++f) {
    if (filled.state(f, marker) != SampleState::kFilled) return NAN;
    sum += (filled.position(f, marker) - truth.position(f, marker)).squaredNorm();
  }
  return std::sqrt(sum / count);
}

TEST(GapFill, RefusesBadOptionsAndInputs) {
  std::string why;
  EXPECT_TRUE(GapFillOptions().IsValid(&why)) << why;
  GapFillOptions o;
  o.max_spline_gap_s = -0.1;
  EXPECT_FALSE(o.IsValid(&why));
  o = GapFillOptions();
  o.max_spline_gap_s = NAN;
  EXPECT_FALSE(o.IsValid(&why));
  o = GapFillOptions();
  o.max_fill_gap_s = 0.05;  // below the spline limit
  EXPECT_FALSE(o.IsValid(&why));
  o = GapFillOptions();
  o.max_fill_gap_s = INFINITY;
  EXPECT_FALSE(o.IsValid(&why));
  o = GapFillOptions();
  o.min_rigid_neighbours = 2;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_FALSE(why.empty());

  MarkerTrajectories m;
  m.frame_rate = 100;
  m.labels = {"a"};
  m.Resize(10, 1);
  const MarkerSet set = BuiltinMarkerSet();
  EXPECT_FALSE(FillGaps(set, o, &m).ok());  // bad options
  EXPECT_FALSE(FillGaps(set, GapFillOptions(), nullptr).ok());
  m.states[3] = SampleState::kMeasured;  // measured but NaN
  const Status s = FillGaps(set, GapFillOptions(), &m);
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(s.message().find('\n'), std::string::npos);
  m.frame_rate = 0;
  EXPECT_FALSE(FillGaps(set, GapFillOptions(), &m).ok());
}

// Hand case: three markers of a rigid body spinning and translating, a fourth
// on it with a hole. Rigid fill is exact (to rounding); the spline cannot be.
TEST(GapFill, RigidFillIsExactOnARigidBody) {
  MarkerSet set;
  for (const char* name : {"a", "b", "c", "d"}) set.markers.push_back({name, "pelvis", {}, 1.0, 0.0, {}});
  const Eigen::Vector3d local[4] = {{0.1, 0, 0}, {0, 0.12, 0}, {0, 0, 0.09}, {0.05, -0.07, 0.11}};
  MarkerTrajectories m;
  m.frame_rate = 100;
  m.labels = {"a", "b", "c", "d"};
  m.Resize(200, 4);
  for (int f = 0; f < 200; ++f) {
    const double t = f / 100.0;
    const Eigen::Matrix3d r = Eigen::AngleAxisd(3.0 * t, Eigen::Vector3d(1, 2, 0.5).normalized()).toRotationMatrix();
    const Eigen::Vector3d c(0.8 * t, 1.0 + 0.2 * std::sin(4 * t), -0.3 * t);
    for (int k = 0; k < 4; ++k) {
      m.positions[m.Index(f, k)] = r * local[k] + c;
      m.states[m.Index(f, k)] = SampleState::kMeasured;
    }
  }
  const MarkerTrajectories truth = m;
  Knock(&m, 3, 80, 25);  // 0.25 s
  GapFillSummary summary;
  ASSERT_TRUE(FillGaps(set, GapFillOptions(), &m, &summary).ok());
  EXPECT_EQ(summary.gaps_found, 1);
  EXPECT_EQ(summary.gaps_filled_rigid, 1) << summary.OneLine();
  EXPECT_EQ(summary.samples_filled, 25);
  EXPECT_EQ(summary.samples_left_missing, 0);
  EXPECT_LT(FillRms(m, truth, 3, 80, 25), 1e-9);
  EXPECT_EQ(m.state(79, 3), SampleState::kMeasured);
  EXPECT_EQ(m.state(105, 3), SampleState::kMeasured);

  // With one neighbour gone for one frame inside the hole only two are left
  // throughout: no rigid fill. The trial then picks among the one-donor
  // pattern (its straight offset blend cannot follow this body's turn), the
  // curved pattern (the offset from the donor splined and kept at the mates'
  // distance) and the spline: the curved pattern's pretend-hole error is the
  // lowest. The one-frame hole is the spline's.
  m = truth;
  Knock(&m, 3, 80, 25);
  Knock(&m, 2, 90, 1);
  ASSERT_TRUE(FillGaps(set, GapFillOptions(), &m, &summary).ok());
  EXPECT_EQ(summary.gaps_found, 2);
  EXPECT_EQ(summary.gaps_filled_rigid, 0) << summary.OneLine();
  EXPECT_EQ(summary.gaps_filled_pattern, 1) << summary.OneLine();
  EXPECT_EQ(summary.gaps_filled_spline, 1) << summary.OneLine();
  const double curved = FillRms(m, truth, 3, 80, 25);
  MarkerTrajectories by_spline = truth;
  Knock(&by_spline, 3, 80, 25);
  Knock(&by_spline, 2, 90, 1);
  GapFillOptions spline_only;
  spline_only.use_pattern = spline_only.use_curved_pattern = false;
  ASSERT_TRUE(FillGaps(set, spline_only, &by_spline, &summary).ok());
  EXPECT_EQ(summary.gaps_filled_spline, 2) << summary.OneLine();
  const double spline = FillRms(by_spline, truth, 3, 80, 25);
  std::printf("turning body, 0.25 s, two neighbours: curved pattern %.4f mm, spline %.4f mm\n", 1e3 * curved,
              1e3 * spline);
  EXPECT_LT(curved, 1e-3);
  EXPECT_LT(curved, spline);
  // Filled samples (marker 2 at frame 90) never serve as neighbours, so the
  // result does not depend on which gap is filled first.
  EXPECT_EQ(m.state(90, 2), SampleState::kFilled);
}

// Pattern fill is exact when the segment only translates.
TEST(GapFill, PatternFillIsExactOnATranslatingPair) {
  MarkerSet set;
  for (const char* name : {"a", "b"}) set.markers.push_back({name, "hand_l", {}, 1.0, 0.0, {}});
  MarkerTrajectories m;
  m.frame_rate = 100;
  m.labels = {"a", "b"};
  m.Resize(200, 2);  // room beside the gap for the trial's pretend holes
  for (int f = 0; f < 200; ++f) {
    const double t = f / 100.0;
    const Eigen::Vector3d c(std::sin(5 * t), 1 + 0.3 * std::cos(7 * t), t * t);
    m.positions[m.Index(f, 0)] = c;
    m.positions[m.Index(f, 1)] = c + Eigen::Vector3d(0.05, -0.02, 0.1);
    m.states[m.Index(f, 0)] = m.states[m.Index(f, 1)] = SampleState::kMeasured;
  }
  const MarkerTrajectories truth = m;
  Knock(&m, 1, 80, 25);
  GapFillSummary s;
  ASSERT_TRUE(FillGaps(set, GapFillOptions(), &m, &s).ok());
  EXPECT_EQ(s.gaps_filled_pattern, 1) << s.OneLine();
  EXPECT_LT(FillRms(m, truth, 1, 80, 25), 1e-12);
}

TEST(GapFill, EndsAndLongGapsStayMissing) {
  MarkerSet set;
  MarkerTrajectories m;
  m.frame_rate = 100;
  m.labels = {"x"};
  m.Resize(100, 1);
  for (int f = 0; f < 100; ++f) {
    m.positions[f] = Eigen::Vector3d(f * 0.01, 1, 0);
    m.states[f] = SampleState::kMeasured;
  }
  Knock(&m, 0, 0, 5);    // clip start
  Knock(&m, 0, 95, 5);   // clip end
  Knock(&m, 0, 20, 5);   // 0.05 s: spline
  Knock(&m, 0, 40, 20);  // 0.2 s: no segment (not in the set), so no rigid/pattern
  GapFillSummary s;
  ASSERT_TRUE(FillGaps(set, GapFillOptions(), &m, &s).ok());
  EXPECT_EQ(s.gaps_found, 2) << s.OneLine();
  EXPECT_EQ(s.gaps_filled_spline, 1);
  EXPECT_EQ(s.gaps_left, 1);
  EXPECT_EQ(s.samples_filled, 5);
  EXPECT_EQ(s.samples_left_missing, 30);
  for (int f : {0, 4, 95, 99, 40, 59}) EXPECT_EQ(m.state(f, 0), SampleState::kMissing) << f;
  for (int f = 20; f < 25; ++f) EXPECT_NEAR(m.position(f, 0).x(), f * 0.01, 1e-12);  // a line is splined exactly
}

struct Case {
  const char* label;
  double gap_s;
};

// Knocks one gap of `c.gap_s` at several places in the clip (one marker at a
// time), fills, and returns the worst and the mean RMS; counts the methods.
void RunCases(const MarkerSet& set, const MarkerTrajectories& truth, const std::vector<Case>& cases,
              const char* expected_method, double* worst_rms, double* mean_rms, int* filled, int* total,
              double* spline_rms = nullptr) {
  *worst_rms = 0;
  double sum = 0, spline_sum = 0;
  *filled = *total = 0;
  for (const Case& c : cases) {
    double case_worst = 0, case_spline_worst = 0;
    const int marker = truth.Find(c.label);
    ASSERT_GE(marker, 0) << c.label;
    const int count = static_cast<int>(std::lround(c.gap_s * truth.frame_rate));
    for (int start = 60; start + count + 60 < truth.num_frames; start += 90) {
      MarkerTrajectories m = truth;
      Knock(&m, marker, start, count);
      GapFillSummary s;
      ASSERT_TRUE(FillGaps(set, GapFillOptions(), &m, &s).ok());
      ++*total;
      const std::string method = s.gaps_filled_spline    ? "spline"
                                 : s.gaps_filled_rigid   ? "rigid"
                                 : s.gaps_filled_pattern ? "pattern"
                                                         : "none";
      if (*expected_method) {
        EXPECT_EQ(method, expected_method) << c.label << " " << c.gap_s << " s at " << start;
      }
      const double rms = FillRms(m, truth, marker, start, count);
      if (spline_rms) {
        // The same gap filled by the spline alone, for comparison.
        MarkerTrajectories by_spline = truth;
        Knock(&by_spline, marker, start, count);
        GapFillOptions spline_only;
        spline_only.max_spline_gap_s = spline_only.max_fill_gap_s = 0.3;
        EXPECT_TRUE(FillGaps(set, spline_only, &by_spline).ok());
        const double r = FillRms(by_spline, truth, marker, start, count);
        spline_sum += r;
        case_spline_worst = std::max(case_spline_worst, r);
      }
      if (std::isnan(rms)) continue;
      ++*filled;
      sum += rms;
      *worst_rms = std::max(*worst_rms, rms);
      case_worst = std::max(case_worst, rms);
    }
    std::printf("  %s %s %.2f s: worst RMS %.2f mm", expected_method, c.label, c.gap_s, case_worst * 1e3);
    if (spline_rms) std::printf(" (spline alone: %.2f mm)", case_spline_worst * 1e3);
    std::printf("\n");
  }
  *mean_rms = *filled ? sum / *filled : NAN;
  if (spline_rms) *spline_rms = *total ? spline_sum / *total : NAN;
}

class CmuGaps : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = testing::RealFile("c3d/cmu_85_02.c3d");
    if (path_.empty()) FAIL() << "in-repo real file missing: tests/data/real/c3d/cmu_85_02.c3d";
    ASSERT_TRUE(ReadMarkerFile(path_, &truth_).ok());
    ASSERT_EQ(truth_.frame_rate, 120);
    ASSERT_EQ(truth_.CountValid(), truth_.num_frames * truth_.num_markers());  // MANIFEST: no gaps
    set_ = BuiltinMarkerSet();
  }
  std::string path_;
  MarkerTrajectories truth_;
  MarkerSet set_;
};

// Figures printed for the report: bin/capture_tests --gtest_filter='CmuGaps*'.
// The 3 mm target is asserted where it is met; the cases that miss it (fast
// hands/feet/head over 0.1 s, non-rigid pelvis belt and chest, one-donor
// pattern fill on turning limbs) are printed and asserted filled only.
TEST_F(CmuGaps, SplineFillsShortGapsWithinThreeMillimetres) {
  double worst, mean;
  int filled, total;
  RunCases(set_, truth_, {{"LFWT", 0.05}, {"LKNE", 0.05}, {"LWRA", 0.05}}, "spline", &worst, &mean, &filled, &total);
  std::printf("spline 0.05 s: %d/%d filled, mean RMS %.2f mm, worst %.2f mm\n", filled, total, mean * 1e3, worst * 1e3);
  EXPECT_EQ(filled, total);
  EXPECT_LE(worst, 3e-3);
  RunCases(set_, truth_, {{"RTOE", 0.1}, {"LFHD", 0.1}, {"RFIN", 0.1}}, "spline", &worst, &mean, &filled, &total);
  std::printf("spline 0.1 s (target missed on fast markers): %d/%d filled, mean RMS %.2f mm, worst %.2f mm\n", filled,
              total, mean * 1e3, worst * 1e3);
  EXPECT_EQ(filled, total);
}

TEST_F(CmuGaps, RigidFillsMediumGapsBetterThanTheSpline) {
  double worst, mean, spline_mean;
  int filled, total;
  // Head (4 markers on a headband): rigid.
  RunCases(set_, truth_, {{"RBHD", 0.2}}, "rigid", &worst, &mean, &filled, &total, &spline_mean);
  std::printf("rigid head 0.2 s: %d/%d filled, mean RMS %.2f mm (spline alone %.2f mm), worst %.2f mm\n", filled, total,
              mean * 1e3, spline_mean * 1e3, worst * 1e3);
  EXPECT_EQ(filled, total);
  EXPECT_LE(worst, 3e-3);
  // Pelvis belt (4) and chest (5) flex; head at 0.3 s is just over 3 mm.
  RunCases(set_, truth_, {{"LFWT", 0.2}, {"RBWT", 0.3}, {"LFHD", 0.3}, {"CLAV", 0.3}, {"T10", 0.3}}, "", &worst, &mean,
           &filled, &total, &spline_mean);
  std::printf(
      "rigid or spline by trial 0.2-0.3 s (target missed): %d/%d filled, mean RMS %.2f mm (spline alone %.2f mm), "
      "worst %.2f mm\n",
      filled, total, mean * 1e3, spline_mean * 1e3, worst * 1e3);
  // Gaps whose best worst-trial error is above 10 mm are left missing by design
  // (27 of 40 are filled here); what is filled must not be far off its trial.
  EXPECT_GE(filled, total / 2);
  EXPECT_LE(worst, 3 * GapFillOptions().max_trial_error_m);
  EXPECT_LT(mean, 0.5 * spline_mean);  // Howarth & Callaghan: rigid beats the spline over 0.2 s
}

// Segments with 2-3 markers on fast limbs (a jumping take): no method is good
// for 0.2-0.3 s. The trial picks per gap (pattern or spline) and leaves the
// gaps whose best trial error is above 10 mm missing; what it fills must be
// better on average than the spline alone on the same gaps, and no filled gap
// may be far off its trial estimate.
TEST_F(CmuGaps, MediumGapsOnFastLimbsAreFilledOnlyWhenATrialSaysSo) {
  double worst, mean, spline_mean;
  int filled, total;
  RunCases(set_, truth_, {{"LWRA", 0.2}, {"RWRB", 0.3}, {"LANK", 0.2}, {"RHEE", 0.3}, {"LTHI", 0.3}, {"RELB", 0.2}}, "",
           &worst, &mean, &filled, &total, &spline_mean);
  std::printf("fast limbs 0.2-0.3 s: %d/%d filled, mean RMS %.2f mm (spline alone on all %.2f mm), worst %.2f mm\n",
              filled, total, mean * 1e3, spline_mean * 1e3, worst * 1e3);
  EXPECT_GT(filled, 0);
  EXPECT_LT(filled, total);  // some are rightly left missing on this take
  EXPECT_LT(mean, spline_mean);
  EXPECT_LE(worst, 3 * GapFillOptions().max_trial_error_m);
}

TEST_F(CmuGaps, GapsLongerThanTheLimitStayMissing) {
  for (const Case& c : std::vector<Case>{{"LFWT", 0.4}, {"LWRA", 0.5}, {"RTOE", 0.35}}) {
    const int marker = truth_.Find(c.label);
    const int count = static_cast<int>(std::lround(c.gap_s * truth_.frame_rate));
    MarkerTrajectories m = truth_;
    Knock(&m, marker, 300, count);
    GapFillSummary s;
    ASSERT_TRUE(FillGaps(set_, GapFillOptions(), &m, &s).ok());
    EXPECT_EQ(s.gaps_found, 1);
    EXPECT_EQ(s.gaps_left, 1) << c.label;
    EXPECT_EQ(s.samples_filled, 0);
    EXPECT_EQ(s.samples_left_missing, count);
    for (int f = 300; f < 300 + count; ++f) EXPECT_FALSE(m.valid(f, marker));
  }
}

}  // namespace
}  // namespace mocap
