#include "solve/donor_fill.h"

#include <gtest/gtest.h>

#include "data/formats.h"
#include "solve/solve.h"
#include "tests/solve/solve_fixtures.h"
#include "tests/support/test_paths.h"

namespace mocap {
namespace {

// Marker `filled`'s frames first..last overwritten as Nexus's pattern fill
// writes a gap: the donor's samples plus the offset between them at the
// gap's measured ends, blended linearly across the gap.
void InjectPatternFill(MarkerTrajectories* t, int filled, int donor, int first, int last) {
  const Eigen::Vector3d before = t->position(first - 1, filled) - t->position(first - 1, donor);
  const Eigen::Vector3d after = t->position(last + 1, filled) - t->position(last + 1, donor);
  for (int f = first; f <= last; ++f) {
    const double u = static_cast<double>(f - first + 1) / (last - first + 2);
    t->positions[t->Index(f, filled)] = t->position(f, donor) + (1 - u) * before + u * after;
  }
}

TEST(DonorFill, RefusesInvalidOptions) {
  std::string why;
  DonorFillOptions o;
  EXPECT_TRUE(o.IsValid(&why));
  o.tolerance = 0;
  EXPECT_FALSE(o.IsValid(&why));
  o = {};
  o.min_frames = 0;
  EXPECT_FALSE(o.IsValid(&why));
  o = {};
  o.min_acceleration = -1;
  EXPECT_FALSE(o.IsValid(&why));
}

// The studio walk's markers, exact and with 0.5 mm noise: nothing is a fill,
// though the walk starts and ends standing (still markers are trivially
// linear in each other; they do not accelerate).
TEST(DonorFill, NoneInTruthOrNoisyMarkers) {
  const Subject s = BuiltinSubject();
  const Motion walk = TruthWalk(s.skeleton, 2000, 1);
  ASSERT_GT(walk.num_frames, 900);  // the whole clip (994 frames)
  for (double sigma : {0.0, 0.0005}) {
    const std::vector<DonorFill> fills = FindDonorFills(TruthMarkers(s, walk, sigma), DonorFillOptions{});
    EXPECT_TRUE(fills.empty()) << "sigma " << sigma << ": " << fills.size() << " fills, the first markers "
                               << (fills.empty() ? -1 : fills[0].a) << "/" << (fills.empty() ? -1 : fills[0].b);
  }
}

// A 41-frame pattern fill of LTHI from LKNE injected into the noisy walk
// (the truth: which frames were overwritten) is found exactly, and the solve
// names LTHI the fill: over the gap its fill slides along the turning thigh;
// frames over the gate because of it are counted as such.
TEST(DonorFill, FindsAnInjectedPatternFillAndTheSolveNamesTheFilledMarker) {
  const Subject s = BuiltinSubject();
  const Motion walk = TruthWalk(s.skeleton, 300, 1);
  MarkerTrajectories t = TruthMarkers(s, walk, 0.0005);
  const int lthi = t.Find("LTHI"), lkne = t.Find("LKNE");
  ASSERT_GE(lthi, 0);
  ASSERT_GE(lkne, 0);
  InjectPatternFill(&t, lthi, lkne, 150, 190);
  const std::vector<DonorFill> fills = FindDonorFills(t, DonorFillOptions{});
  ASSERT_EQ(fills.size(), 1u);
  EXPECT_EQ(fills[0].a, std::min(lthi, lkne));
  EXPECT_EQ(fills[0].b, std::max(lthi, lkne));
  EXPECT_EQ(fills[0].first_frame, 150);
  EXPECT_EQ(fills[0].last_frame, 190);

  Motion solved;
  SolveSummary summary;
  SolveOptions o;
  o.smoother_weight = 0;
  ASSERT_TRUE(SolveMotion(s, t, o, &solved, &summary).ok());
  ASSERT_EQ(summary.pattern_fills.size(), 1u);
  const PatternFill& p = summary.pattern_fills[0];
  EXPECT_EQ(summary.markers[p.marker].name, "LTHI");
  EXPECT_EQ(summary.markers[p.donor].name, "LKNE");
  EXPECT_EQ(p.first_frame, 150);
  EXPECT_EQ(p.last_frame, 190);
  std::printf("injected fill: LTHI %.1f mm RMS over frames 150-190\n", 1000 * p.rms);
  // With a 5 mm frame gate, the frames over are the fill's (the walk's
  // 0.5 mm noise stays under it), and each is counted as one.
  SolveGateOptions gate;
  gate.frame_worst = 0.005;
  EvaluateSolveGates(gate, &summary);
  EXPECT_GT(summary.frames_over_count, 0);
  EXPECT_EQ(summary.frames_over_in_pattern_fills, summary.frames_over_count);
  for (const FrameRun& run : summary.frames_over) {
    EXPECT_GE(run.first_frame, 150);
    EXPECT_LE(run.last_frame, 190);
  }
}

// Real data. cmu_85_02's RFWT over frames 557..589 is RBWT plus a linearly
// changing offset (second difference 0.000 mm while both accelerate 1-3
// mm/frame^2 in the tumble): the one fill in the file (a one-off check over
// every pair at 0.001 mm agrees). The Plug-in Gait static's model outputs
// (virtual points of one segment, exactly rigid over the whole trial) are no
// fill.
TEST(DonorFill, RealFiles) {
  {
    MOCAP_REAL_FILE(path, "c3d/cmu_85_02.c3d");
    MarkerTrajectories t;
    ASSERT_TRUE(ReadMarkerFile(path, &t).ok());
    const std::vector<DonorFill> fills = FindDonorFills(t, DonorFillOptions{});
    ASSERT_EQ(fills.size(), 1u);
    EXPECT_EQ(t.labels[fills[0].a], "Male:RFWT");
    EXPECT_EQ(t.labels[fills[0].b], "Male:RBWT");
    EXPECT_EQ(fills[0].first_frame, 557);
    EXPECT_EQ(fills[0].last_frame, 589);
  }
  {
    MOCAP_REAL_FILE(path, "c3d/pycgm_Sample_Static.c3d");
    MarkerTrajectories t;
    ASSERT_TRUE(ReadMarkerFile(path, &t).ok());
    EXPECT_TRUE(FindDonorFills(t, DonorFillOptions{}).empty());
  }
}

}  // namespace
}  // namespace mocap
