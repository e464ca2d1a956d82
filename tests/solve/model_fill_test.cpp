// The fill from the solved skeleton (solve/model_fill.h) on the synthetic walk.
#include "solve/model_fill.h"

#include <gtest/gtest.h>

#include <cmath>

#include "tests/solve/solve_fixtures.h"

namespace mocap {
namespace {

void Hide(MarkerTrajectories* m, int marker, int first, int count, SampleState state = SampleState::kMissing) {
  for (int f = first; f < first + count; ++f) m->states[m->Index(f, marker)] = state;
}

double HoleRms(const MarkerTrajectories& m, const MarkerTrajectories& truth, int marker, int first, int count) {
  double sum2 = 0;
  for (int f = first; f < first + count; ++f) sum2 += (m.position(f, marker) - truth.position(f, marker)).squaredNorm();
  return std::sqrt(sum2 / count);
}

// 0.3 s holes (18 frames; the walk at 60 Hz) in a foot, a shank, a hand and the head
// of a walk with 0.5 mm marker noise: filled within 3 mm of the truth; a hole
// longer than max_gap_s and the take's ends are left alone; a hole already
// filled (as by the capture stage) is replaced; a marker the model cannot
// follow (20 mm off its place on the body around the hole) and the hand's one
// marker (with it gone the hand's turn is the smoother's guess: 6.2 mm on
// RFIN here) are left as they were.
TEST(ModelFill, FillsHolesTheSkeletonFollows) {
  const Subject s = BuiltinSubject();
  const MarkerTrajectories truth = TruthMarkers(s, TruthWalk(s.skeleton, 240, 2), 0.0, 1);
  MarkerTrajectories m = TruthMarkers(s, TruthWalk(s.skeleton, 240, 2), 0.0005, 4);
  const int n = 18;
  ASSERT_NEAR(m.frame_rate, 60.0, 0.01);
  struct Hole {
    const char* label;
    int first;
  };
  const Hole holes[] = {{"LTOE", 40}, {"RANK", 90}, {"LSHN", 150}, {"RWRB", 60}, {"LFHD", 120}};
  for (const Hole& h : holes) Hide(&m, m.Find(h.label), h.first, n);
  const int filled_before = m.Find("RKNE");
  Hide(&m, filled_before, 100, n, SampleState::kFilled);  // filled by the capture (its positions kept: wrong is fine)
  for (int f = 100; f < 100 + n; ++f) m.positions[m.Index(f, filled_before)] += Eigen::Vector3d(0.05, 0, 0);
  const int too_long = m.Find("LELB");
  Hide(&m, too_long, 50, 20);  // 0.33 s
  const int at_end = m.Find("RTOE");
  Hide(&m, at_end, 220, 20);  // runs to the last frame: not a gap
  const int drifting = m.Find("RWRA");
  Hide(&m, drifting, 170, 10);
  for (int f = 150; f < 210; ++f)
    if (m.state(f, drifting) == SampleState::kMeasured)
      m.positions[m.Index(f, drifting)] += Eigen::Vector3d(0, 0.02, 0);

  const int alone = m.Find("LFIN");  // the hand's only marker: nothing else sees the hand turn
  Hide(&m, alone, 65, 10);

  ModelFillSummary summary;
  ModelFillOptions options;
  options.calibrate = false;  // the walk's own subject
  const Status st = FillGapsFromModel(s, options, &m, &summary);
  ASSERT_TRUE(st.ok()) << st.message();
  std::printf("%s\n", summary.OneLine().c_str());
  for (const Hole& h : holes) {
    const int k = m.Find(h.label);
    for (int f = h.first; f < h.first + n; ++f) ASSERT_EQ(m.state(f, k), SampleState::kFilled) << h.label << " " << f;
    const double rms = HoleRms(m, truth, k, h.first, n);
    std::printf("  %s 0.3 s at %d: %.2f mm\n", h.label, h.first, 1e3 * rms);
    EXPECT_LT(rms, 0.003) << h.label;
  }
  EXPECT_LT(HoleRms(m, truth, filled_before, 100, n), 0.003);
  EXPECT_EQ(m.state(50, too_long), SampleState::kMissing);
  EXPECT_EQ(m.state(239, at_end), SampleState::kMissing);
  EXPECT_EQ(m.state(175, drifting), SampleState::kMissing);
  EXPECT_EQ(m.state(70, alone), SampleState::kMissing);
  EXPECT_EQ(summary.gaps_found, 8);
  EXPECT_EQ(summary.gaps_filled, 6);
  EXPECT_EQ(summary.gaps_replaced, 1);
  EXPECT_EQ(summary.gaps_untrusted, 2);
  EXPECT_EQ(summary.samples_filled, 6 * n);
}

TEST(ModelFill, RefusesBadOptionsAndInputs) {
  const Subject s = BuiltinSubject();
  MarkerTrajectories m = TruthMarkers(s, TruthWalk(s.skeleton, 20, 2), 0.0, 1);
  const MarkerTrajectories before = m;
  ModelFillOptions o;
  o.max_gap_s = 0;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("max_gap_s"), std::string::npos);
  Status st = FillGapsFromModel(s, o, &m);
  EXPECT_FALSE(st.ok());
  EXPECT_EQ(st.message().find('\n'), std::string::npos);
  o = {};
  o.max_residual_m = NAN;
  EXPECT_FALSE(FillGapsFromModel(s, o, &m).ok());
  EXPECT_FALSE(FillGapsFromModel(s, ModelFillOptions(), nullptr).ok());
  m.states[5] = SampleState::kMeasured;
  m.positions[5] = Eigen::Vector3d(NAN, 0, 0);  // measured but NaN
  EXPECT_FALSE(FillGapsFromModel(s, ModelFillOptions(), &m).ok());
  m = before;
  m.labels.assign(m.labels.size(), "nobody");  // no label the marker set knows
  st = FillGapsFromModel(s, ModelFillOptions(), &m);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("model fill"), std::string::npos) << st.message();
}

}  // namespace
}  // namespace mocap
