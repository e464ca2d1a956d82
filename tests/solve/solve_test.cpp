#include "solve/solve.h"

#include <gtest/gtest.h>

#include <map>
#include <random>

#include "data/bvh.h"
#include "data/formats.h"
#include "data/joint_map.h"
#include "data/kinematics.h"
#include "data/model_files.h"
#include "data/rotation.h"
#include "solve/marker_cost.h"
#include "tests/solve/solve_fixtures.h"
#include "tests/support/test_paths.h"

namespace mocap {
namespace {

// RMS and max over frames of the angle between the world rotations of the
// segments the marker set observes, degrees. Not compared: the wrists (one
// marker: twist unobservable), the toes (no marker), and how a twist splits
// between spine and chest or neck and head (no marker on spine or neck):
// their world rotations, chest and head, are compared instead.
void RotationError(const Skeleton& sk, const Motion& a, const Motion& b, double* rms, double* max, int skip_from = -1,
                   int skip_to = -1) {
  double sum2 = 0;
  int n = 0;
  *max = 0;
  std::vector<Rigid3d> wa, wb;
  for (int f = 0; f < a.num_frames; ++f) {
    if (f >= skip_from && f < skip_to) continue;
    ForwardKinematics(sk, a, f, &wa);
    ForwardKinematics(sk, b, f, &wb);
    for (int j = 0; j < sk.num_joints(); ++j) {
      const std::string& name = sk.joints[j].name;
      if (name.rfind("wrist", 0) == 0 || name.rfind("toe", 0) == 0 || name == "spine" || name == "neck") continue;
      const double e = AngleBetween(wa[j].rotation, wb[j].rotation) * 180 / M_PI;
      sum2 += e * e;
      *max = std::max(*max, e);
      ++n;
    }
  }
  *rms = std::sqrt(sum2 / n);
}

TEST(Solve, RefusesInvalidInput) {
  std::string why;
  SolveOptions o;
  EXPECT_TRUE(o.IsValid(&why));
  o.robust_scale = 0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("robust_scale"), std::string::npos);
  o = {};
  o.max_iterations = 0;
  EXPECT_FALSE(o.IsValid(&why));
  SubjectCalibrationOptions c;
  EXPECT_TRUE(c.IsValid(&why));
  c.offset_prior_sigma = -1;
  EXPECT_FALSE(c.IsValid(&why));

  const Subject s = BuiltinSubject();
  MarkerTrajectories t;
  t.frame_rate = 100;
  t.labels = {"nobody", "knows"};
  t.Resize(3, 2);
  Motion m;
  SolveSummary summary;
  Status st = SolveMotion(s, t, SolveOptions{}, &m, &summary);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("no marker label matches"), std::string::npos) << st.message();
  Subject broken = s;
  broken.markers.markers[0].segment = "tail";
  EXPECT_FALSE(SolveMotion(broken, TruthMarkers(s, TruthWalk(s.skeleton, 2, 1)), SolveOptions{}, &m, &summary).ok());
  SolveOptions bad;
  bad.min_markers = 0;
  EXPECT_FALSE(SolveMotion(s, t, bad, &m, &summary).ok());
  bad = {};
  bad.gate.max_over_fraction = 1.5;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("max_over_fraction"), std::string::npos) << why;
  bad = {};
  bad.gate.frame_worst = 0;
  EXPECT_FALSE(bad.IsValid(&why));
}

// The gate on a hand-made summary: 200 frames, frames 10-12 over 30 mm (worst
// RFWT twice, T10 once), 50 over (C7): 4 of 200 = 2 %.
TEST(Solve, GateCountsFramesOverTheLevelAsRuns) {
  SolveSummary s;
  s.frames = 200;
  s.rms = 0.006;
  s.markers = {{"RFWT", 200, 0, 0}, {"T10", 200, 0, 0}, {"C7", 200, 0, 0}};
  s.frame_fits.resize(200);
  for (FrameFit& f : s.frame_fits) f.worst_marker = 2, f.worst_error = 0.01;
  s.frame_fits[10] = {41, 0, 0.035, 0.01, 1};
  s.frame_fits[11] = {41, 1, 0.052, 0.01, 1};
  s.frame_fits[12] = {41, 0, 0.031, 0.01, 1};
  s.frame_fits[13].worst_error = 0.030;  // at the level: not over
  s.frame_fits[50] = {41, 2, 0.040, 0.01, 1};
  SolveGateOptions gate;
  EvaluateSolveGates(gate, &s);
  ASSERT_EQ(s.frames_over.size(), 2u);
  EXPECT_EQ(s.frames_over_count, 4);
  EXPECT_EQ(s.frames_over[0].first_frame, 10);
  EXPECT_EQ(s.frames_over[0].last_frame, 12);
  EXPECT_EQ(s.frames_over[0].peak_frame, 11);
  EXPECT_DOUBLE_EQ(s.frames_over[0].peak, 0.052);
  EXPECT_EQ(s.frames_over[0].markers, (std::vector<int>{0, 1}));  // RFWT twice, then T10
  EXPECT_EQ(s.frames_over[1].first_frame, 50);
  EXPECT_EQ(s.frames_over[1].markers, (std::vector<int>{2}));
  ASSERT_EQ(s.gates.size(), 2u);
  EXPECT_EQ(s.gates[0].name, "marker RMS");
  EXPECT_DOUBLE_EQ(s.gates[0].value, 6.0);
  EXPECT_DOUBLE_EQ(s.gates[0].budget, 10.0);
  EXPECT_EQ(s.gates[0].unit, "mm");
  EXPECT_EQ(s.gates[1].name, "frames with the worst marker above 30 mm");
  EXPECT_DOUBLE_EQ(s.gates[1].value, 2.0);
  EXPECT_DOUBLE_EQ(s.gates[1].budget, 1.0);
  EXPECT_EQ(s.gates[1].unit, "%");
  EXPECT_TRUE(s.gates[0].passed());
  EXPECT_FALSE(s.passed());
  EXPECT_EQ(s.GateReport().rfind("failed: frames with the worst marker above 30 mm 2.00 % (budget 1)", 0), 0u)
      << s.GateReport();
  gate.max_over_fraction = 0.02;  // 2 % allowed: passes at exactly 2 %
  EvaluateSolveGates(gate, &s);
  EXPECT_TRUE(s.passed()) << s.GateReport();
  gate.frame_worst = 0.05;  // only frame 11 over
  gate.max_over_fraction = 0;
  EvaluateSolveGates(gate, &s);
  EXPECT_EQ(s.frames_over_count, 1);
  EXPECT_FALSE(s.passed());
}

// The analytic Jacobians of the marker residual against central differences,
// at random poses around random references.
TEST(Solve, MarkerCostJacobiansMatchFiniteDifferences) {
  const Subject s = BuiltinSubject();
  const Skeleton& sk = s.skeleton;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  solve_internal::PoseState state;
  int total = 3;
  for (const Joint& j : sk.joints) {
    const int size = (j.type == JointType::kBall || j.type == JointType::kFree) ? 3 : j.type == JointType::kHinge;
    state.size.push_back(size);
    state.offset.push_back(size ? total : -1);
    total += size;
    state.ref.push_back(ExpMap(Eigen::Vector3d(u(rng), u(rng), u(rng))));
  }
  for (int trial = 0; trial < 5; ++trial) {
    state.params.resize(total);
    for (double& p : state.params) p = u(rng);
    for (const char* name : {"LFIN", "RTOE", "LFWT", "RFHD"}) {
      const MarkerDef& d = s.markers.markers[s.markers.Find(name)];
      std::vector<int> chain;
      for (int j = sk.FindJoint(d.segment); j >= 0; j = sk.joints[j].parent) chain.insert(chain.begin(), j);
      const Eigen::Vector3d measured(0.1, 0.2, 0.3);
      const double scale = 1.7;
      solve_internal::MarkerCost cost(&sk, chain, &state, d.offset, &measured, &scale);
      std::vector<double*> blocks{state.params.data()};
      for (int j : chain)
        if (state.size[j]) blocks.push_back(state.params.data() + state.offset[j]);
      const auto& sizes = cost.parameter_block_sizes();
      ASSERT_EQ(sizes.size(), blocks.size());
      std::vector<std::vector<double>> jac(blocks.size());
      std::vector<double*> jac_ptr;
      for (size_t b = 0; b < blocks.size(); ++b) jac[b].resize(3 * sizes[b]), jac_ptr.push_back(jac[b].data());
      double r[3];
      ASSERT_TRUE(cost.Evaluate(blocks.data(), r, jac_ptr.data()));
      for (size_t b = 0; b < blocks.size(); ++b)
        for (int i = 0; i < sizes[b]; ++i) {
          const double h = 1e-6, keep = blocks[b][i];
          double rp[3], rm[3];
          blocks[b][i] = keep + h;
          cost.Evaluate(blocks.data(), rp, nullptr);
          blocks[b][i] = keep - h;
          cost.Evaluate(blocks.data(), rm, nullptr);
          blocks[b][i] = keep;
          for (int k = 0; k < 3; ++k)
            EXPECT_NEAR(jac[b][k * sizes[b] + i], (rp[k] - rm[k]) / (2 * h), 1e-6) << name << " block " << b;
        }
    }
  }
}

TEST(Solve, KnownSubjectRecoversTheTruthMotion) {
  const Subject s = BuiltinSubject();
  const Motion truth = TruthWalk(s.skeleton, 250, 2);
  const MarkerTrajectories t = TruthMarkers(s, truth);
  Motion solved;
  SolveSummary summary;
  ASSERT_TRUE(SolveMotion(s, t, SolveOptions{}, &solved, &summary).ok());
  EXPECT_EQ(summary.matched_labels, 41);
  double rms = 0, max = 0;
  RotationError(s.skeleton, truth, solved, &rms, &max);
  std::printf("known subject: %s; joint rotation RMS %.4f deg, max %.3f deg\n", summary.BriefReport().c_str(), rms,
              max);
  EXPECT_LT(rms, 0.5);
  EXPECT_LE(summary.rms, 0.0005);
  EXPECT_TRUE(summary.struggled_frames.empty());
  EXPECT_EQ(summary.backward_frames, 0);  // nothing struggled: no backward pass
  EXPECT_TRUE(summary.outlying_runs.empty());
  EXPECT_TRUE(summary.frames_over.empty());
  EXPECT_EQ(summary.gates.size(), 2u);
  EXPECT_TRUE(summary.passed()) << summary.GateReport();
  ASSERT_TRUE(solved.Validate(s.skeleton).ok());
}

// 20% of samples dropped at random: the present markers still fit, and the
// dropped ones, predicted from the solved pose, land near where they were:
// those on segments that carry other markers (a lone marker's segment, a wrist
// or a clavicle, is undetermined while it is missing). (Joint angles are not compared: a segment that loses its markers
// on a frame, e.g. a clavicle with its one marker, is then genuinely undetermined.)
TEST(Solve, MissingMarkersStillSolve) {
  const Subject s = BuiltinSubject();
  const Motion truth = TruthWalk(s.skeleton, 150, 2);
  const MarkerTrajectories full = TruthMarkers(s, truth);
  MarkerTrajectories t = full;
  std::mt19937 rng(3);
  std::bernoulli_distribution drop(0.2);
  for (size_t i = 0; i < t.positions.size(); ++i)
    if (drop(rng)) t.states[i] = SampleState::kMissing, t.positions[i] = Eigen::Vector3d::Constant(std::nan(""));
  Motion solved;
  SolveSummary summary;
  ASSERT_TRUE(SolveMotion(s, t, SolveOptions{}, &solved, &summary).ok());
  double sum2 = 0, worst = 0;
  int n = 0;
  std::vector<Rigid3d> world;
  for (int f = 0; f < t.num_frames; ++f) {
    ForwardKinematics(s.skeleton, solved, f, &world);
    for (int m = 0; m < t.num_markers(); ++m) {
      if (t.valid(f, m)) continue;
      const MarkerDef& d = s.markers.markers[m];
      int on_segment = 0;
      for (const MarkerDef& other : s.markers.markers) on_segment += other.segment == d.segment;
      if (on_segment < 2) continue;
      const double e = (world[s.skeleton.FindJoint(d.segment)] * d.offset - full.position(f, m)).norm();
      sum2 += e * e, worst = std::max(worst, e), ++n;
    }
  }
  std::printf("20%% missing: %s; dropped markers predicted within RMS %.2f mm, max %.2f mm\n",
              summary.BriefReport().c_str(), 1000 * std::sqrt(sum2 / n), 1000 * worst);
  EXPECT_LE(summary.rms, 0.0005);
  EXPECT_LT(std::sqrt(sum2 / n), 0.005);
}

TEST(Solve, SwappedMarkersDoNotDragThePose) {
  const Subject s = BuiltinSubject();
  const Motion truth = TruthWalk(s.skeleton, 150, 2);
  MarkerTrajectories t = TruthMarkers(s, truth);
  const int a = t.Find("LKNE"), b = t.Find("RKNE");
  for (int f = 60; f < 80; ++f) std::swap(t.positions[t.Index(f, a)], t.positions[t.Index(f, b)]);
  Motion solved;
  SolveSummary summary;
  ASSERT_TRUE(SolveMotion(s, t, SolveOptions{}, &solved, &summary).ok());
  // The other markers' fitted positions stay on their truth within a few mm.
  double worst_other = 0;
  std::vector<Rigid3d> world;
  for (int f = 60; f < 80; ++f) {
    ForwardKinematics(s.skeleton, solved, f, &world);
    for (int m = 0; m < t.num_markers(); ++m) {
      if (m == a || m == b) continue;
      const MarkerDef& d = s.markers.markers[m];
      worst_other =
          std::max(worst_other, (world[s.skeleton.FindJoint(d.segment)] * d.offset - t.position(f, m)).norm());
    }
  }
  double rms = 0, max = 0;
  RotationError(s.skeleton, truth, solved, &rms, &max, 60, 82);
  std::printf("swap: other markers within %.2f mm during the swap; outside it joints within %.3f deg\n",
              1000 * worst_other, max);
  EXPECT_LT(worst_other, 0.005);
  EXPECT_LT(max, 2.0);
  // The report names the two knees as outlying over exactly the swapped frames
  // (the knees are ~0.2 m apart; nothing else is near the 45 mm threshold).
  ASSERT_EQ(summary.outlying_runs.size(), 2u);
  for (const OutlyingRun& run : summary.outlying_runs) {
    const std::string& name = summary.markers[run.marker].name;
    EXPECT_TRUE(name == "LKNE" || name == "RKNE") << name;
    EXPECT_EQ(run.first_frame, 60) << name;
    EXPECT_EQ(run.last_frame, 79) << name;
    EXPECT_GE(run.peak_frame, 60);
    EXPECT_LE(run.peak_frame, 79);
    EXPECT_GT(run.peak, 0.1) << name;
  }
  EXPECT_NE(summary.outlying_runs[0].marker, summary.outlying_runs[1].marker);
}

TEST(Solve, FullTurnHasNoFlips) {
  const Subject s = BuiltinSubject();
  Motion truth = TruthWalk(s.skeleton, 200, 2);
  // Yaw the whole body about the vertical through 1.2 turns over the clip.
  for (int f = 0; f < truth.num_frames; ++f) {
    const Eigen::Quaterniond yaw(Eigen::AngleAxisd(2.4 * M_PI * f / (truth.num_frames - 1), Eigen::Vector3d::UnitY()));
    truth.rotation(f, 0) = Canonical(yaw * truth.rotation(f, 0));
    truth.translation(f, 0) = yaw * truth.translation(f, 0);
  }
  Motion solved;
  SolveSummary summary;
  ASSERT_TRUE(SolveMotion(s, truth.num_frames ? TruthMarkers(s, truth) : MarkerTrajectories{}, SolveOptions{}, &solved,
                          &summary)
                  .ok());
  double rms = 0, max = 0;
  RotationError(s.skeleton, truth, solved, &rms, &max);
  std::printf("full turn: %s; joint rotation RMS %.4f deg, max %.3f deg\n", summary.BriefReport().c_str(), rms, max);
  EXPECT_LT(max, 5.0);
  EXPECT_LE(summary.rms, 0.0005);
}

}  // namespace
}  // namespace mocap
namespace mocap {
namespace {

// A hinge that turns on past half a turn (here the left elbow, a whole turn and
// a fifth over the clip, as a wheel or a hinge in a wrong basin does): its
// warm start must go on from the angle it has, not run away. The step from
// frame to frame was once taken between the unwrapped angle and the wrapped
// one of the frame before: past +-pi it was ~2 pi, the next frame doubled it,
// and once the angle was ~1e10 every LM step counted as converged (its
// parameter tolerance is relative to |x|) and the whole body drifted off.
TEST(Solve, HingePastHalfATurnKeepsTracking) {
  const Subject s = BuiltinSubject();
  Motion truth = TruthWalk(s.skeleton, 200, 2);
  const int elbow = s.skeleton.FindJoint("elbow_l");
  ASSERT_GE(elbow, 0);
  const Joint& joint = s.skeleton.joints[elbow];
  for (int f = 0; f < truth.num_frames; ++f) {
    const double angle = 0.3 + 2.4 * M_PI * f / (truth.num_frames - 1);
    truth.rotation(f, elbow) =
        Canonical(joint.rest_rotation * Eigen::Quaterniond(Eigen::AngleAxisd(angle, joint.axis.normalized())));
  }
  for (const bool smoother : {false, true}) {
    SolveOptions options;
    if (!smoother) options.smoother_weight = 0;
    Motion solved;
    SolveSummary summary;
    ASSERT_TRUE(SolveMotion(s, TruthMarkers(s, truth), options, &solved, &summary).ok());
    double worst = 0;
    for (int f = 0; f < truth.num_frames; ++f)
      worst = std::max(worst, AngleBetween(solved.rotation(f, elbow), truth.rotation(f, elbow)) * 180 / M_PI);
    std::printf("elbow turning 1.2 turns, smoother %s: %s; elbow worst %.4f deg\n", smoother ? "on" : "off",
                summary.BriefReport().c_str(), worst);
    // The elbow against the truth: 0.0006 / 0.03 degrees (the smoother's
    // acceleration terms cost 0.03); before the fix the per-frame solve ran
    // hundreds of mm off from frame 101 and the smoother had the elbow 0.69
    // degrees off where the angle passed pi (its hinge values were not unwrapped).
    EXPECT_LT(worst, 0.1);
    if (smoother) {
      // The walk's own frames 116-119 are 2.5 mm off with the smoother, elbow or no elbow.
      EXPECT_LE(summary.rms, 0.0001);
    } else {
      EXPECT_LE(summary.max, 0.0005);
    }
  }
}

// Calibration from a subject whose scales are off by up to 5% and offsets by up
// to 1 cm: the limb and pelvis bones come back within 1 mm of the truth.
TEST(Calibrate, RecoversBoneLengthsFromPerturbedSubject) {
  const Subject truth_subject = BuiltinSubject();
  const Motion truth = TruthWalk(truth_subject.skeleton, 300, 2);
  const MarkerTrajectories t = TruthMarkers(truth_subject, truth);
  Subject start = truth_subject;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  std::map<std::string, double> group_scale;
  for (int j = 1; j < start.skeleton.num_joints(); ++j) {
    const std::string g = ScaleGroupOf(start.skeleton.joints[start.skeleton.joints[j].parent].name, true);
    if (!group_scale.count(g)) group_scale[g] = 1.0 + 0.05 * u(rng);
    start.skeleton.joints[j].rest_translation *= group_scale[g];
  }
  for (MarkerDef& m : start.markers.markers) m.offset += 0.01 * Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized();
  Subject calibrated;
  SubjectCalibrationSummary cs;
  ASSERT_TRUE(CalibrateSubject(start, t, SubjectCalibrationOptions{}, &calibrated, &cs).ok());
  std::printf("%s\n", cs.BriefReport().c_str());
  const std::vector<double> want = BoneLengths(truth_subject.skeleton), got = BoneLengths(calibrated.skeleton),
                            before = BoneLengths(start.skeleton);
  for (const char* name : {"knee_l", "ankle_l", "knee_r", "ankle_r", "elbow_l", "elbow_r", "hip_l", "hip_r"}) {
    const int j = truth_subject.skeleton.FindJoint(name);
    std::printf("  %s: truth %.4f start %.4f calibrated %.4f m\n", name, want[j], before[j], got[j]);
    EXPECT_NEAR(got[j], want[j], 0.001) << name;
  }
  Motion solved;
  SolveSummary summary;
  ASSERT_TRUE(SolveMotion(calibrated, t, SolveOptions{}, &solved, &summary).ok());
  std::printf("after calibration: %s\n", summary.BriefReport().c_str());
  EXPECT_LE(summary.rms, 0.0005);
}

// A take that stands still for 300 frames, then walks for 100: frames chosen
// evenly in time sit mostly in the stand; farthest-point sampling of the
// marker configurations puts them in the walk, where the joints move.
TEST(Calibrate, CoverageFramesSpanThePosesNotTheTime) {
  const Subject truth_subject = BuiltinSubject();
  const Motion walk = TruthWalk(truth_subject.skeleton, 300, 2);
  ASSERT_GE(walk.num_frames, 250);
  Motion take;
  take.InitRest(truth_subject.skeleton, 400, walk.frame_rate);
  for (int f = 0; f < 400; ++f) {
    const int from = f < 300 ? 0 : 100 + (f - 300);
    for (int j = 0; j < truth_subject.skeleton.num_joints(); ++j) {
      take.rotation(f, j) = walk.rotation(from, j);
      take.translation(f, j) = walk.translation(from, j);
    }
  }
  const MarkerTrajectories t = TruthMarkers(truth_subject, take, 0.0005);
  SubjectCalibrationOptions options;
  options.frames = 20;
  int in_walk[2] = {0, 0};
  for (auto selection :
       {SubjectCalibrationOptions::Selection::kSpread, SubjectCalibrationOptions::Selection::kCoverage}) {
    options.selection = selection;
    Subject calibrated;
    SubjectCalibrationSummary cs;
    ASSERT_TRUE(CalibrateSubject(truth_subject, t, options, &calibrated, &cs).ok());
    const int k = selection == SubjectCalibrationOptions::Selection::kCoverage;
    for (int f : cs.frames_used) in_walk[k] += f >= 300;
    EXPECT_TRUE(std::is_sorted(cs.frames_used.begin(), cs.frames_used.end()));
    std::printf("%s: %d of %zu frames in the walk; %s\n", k ? "coverage" : "spread", in_walk[k], cs.frames_used.size(),
                cs.BriefReport().c_str());
  }
  EXPECT_LE(in_walk[0], 6);   // a quarter of the take, a quarter of the frames
  EXPECT_GE(in_walk[1], 18);  // the stand is one pose: one or two frames of it
}

// RFWT pushed 60 mm off the pelvis for frames 100-159 of the walk (soft
// tissue, as cmu_85_02's in the tuck): the trim leaves those samples out, and
// the marker's calibrated offset stays where the other 240 frames put it.
TEST(Calibrate, TrimsASlidingMarker) {
  const Subject truth_subject = BuiltinSubject();
  const Motion walk = TruthWalk(truth_subject.skeleton, 300, 2);
  MarkerTrajectories t = TruthMarkers(truth_subject, walk);
  const int rfwt = t.Find("RFWT");
  ASSERT_GE(rfwt, 0);
  for (int f = 100; f < 160; ++f) t.positions[t.Index(f, rfwt)] += Eigen::Vector3d(0.0, -0.06, 0.0);
  const Eigen::Vector3d want = truth_subject.markers.markers[truth_subject.markers.Find("RFWT")].offset;
  double off[2] = {0, 0};
  for (double trim : {0.0, 0.03}) {
    SubjectCalibrationOptions options;
    options.selection = SubjectCalibrationOptions::Selection::kSpread;  // frames in the slide too
    options.trim_threshold = trim;
    Subject calibrated;
    SubjectCalibrationSummary cs;
    ASSERT_TRUE(CalibrateSubject(truth_subject, t, options, &calibrated, &cs).ok());
    int slid = 0;
    for (int f : cs.frames_used) slid += f >= 100 && f < 160;
    const int k = trim > 0;
    off[k] = (calibrated.markers.markers[calibrated.markers.Find("RFWT")].offset - want).norm();
    std::printf("trim %.0f mm: %d chosen frames in the slide, RFWT offset %.2f mm off; %s\n", 1000 * trim, slid,
                1000 * off[k], cs.BriefReport().c_str());
    if (k) {
      EXPECT_GE(cs.samples_trimmed, slid);
      EXPECT_LE(cs.samples_trimmed, slid + 2);
    }
  }
  EXPECT_LT(off[1], 0.001);
  EXPECT_LT(off[1], off[0]);
}

}  // namespace
}  // namespace mocap
namespace mocap {
namespace {

// The first `frames` frames of `all`.
MarkerTrajectories FirstFrames(const MarkerTrajectories& all, int frames) {
  MarkerTrajectories t = all;
  t.num_frames = std::min(frames, all.num_frames);
  const size_t n = static_cast<size_t>(t.num_frames) * t.num_markers();
  t.positions.resize(n);
  t.states.resize(n);
  if (!t.uncertainty.empty()) t.uncertainty.resize(n);
  return t;
}

// Real capture (CMU 85_02, jumps and crouches, 810 frames; labels Male:XXX).
// The first 400 frames (walking, the first jumps): calibrate on them, solve
// them with the smoother, the gate (RMS <= 10 mm, no frame's worst
// marker above 30 mm), and nothing printed by Ceres (glog) on the way.
TEST(SolveReal, Cmu85_02First400Frames) {
  MOCAP_REAL_FILE(path, "c3d/cmu_85_02.c3d");
  MarkerTrajectories all;
  ASSERT_TRUE(ReadMarkerFile(path, &all).ok());
  const MarkerTrajectories t = FirstFrames(all, 400);
  const Subject s = BuiltinSubject();
  Subject calibrated;
  SubjectCalibrationSummary cs;
  Motion solved;
  SolveSummary summary;
  ::testing::internal::CaptureStderr();
  ::testing::internal::CaptureStdout();
  const Status cal = CalibrateSubject(s, t, SubjectCalibrationOptions{}, &calibrated, &cs);
  const Status st = cal.ok() ? SolveMotion(calibrated, t, SolveOptions{}, &solved, &summary) : cal;
  const std::string err = ::testing::internal::GetCapturedStderr(), out = ::testing::internal::GetCapturedStdout();
  ASSERT_TRUE(st.ok()) << st.message();
  EXPECT_EQ(err, "");
  EXPECT_EQ(out, "");
  std::printf("%s\n%s\n", cs.BriefReport().c_str(), summary.BriefReport().c_str());
  EXPECT_GE(summary.matched_labels, 41);
  EXPECT_GT(summary.smoother_iterations, 0);
  EXPECT_LE(summary.rms, 0.010);
  EXPECT_LE(summary.max, 0.030);
}

// A take whose first frame lands in a wrong basin: at a Cauchy scale of 30 mm
// the solve from the rest pose twists the left upper arm on cmu_85_02's first
// frame (LFRM 49 mm, LUPA 41 mm off), and warm starts keep it there until the
// motion lets it go at frame 421. The backward pass solves frames 421..0 again
// from the first good frame after them: the arm is in place from the start.
TEST(SolveReal, Cmu85_02WrongStartBasinIsLeftBackwards) {
  MOCAP_REAL_FILE(path, "c3d/cmu_85_02.c3d");
  MarkerTrajectories all;
  ASSERT_TRUE(ReadMarkerFile(path, &all).ok());
  Subject calibrated;
  SubjectCalibrationSummary cs;
  // The subject this case was found with: calibrated without trim or re-pose,
  // fitted to 100 iterations (the defaults find a subject whose first frame
  // lands in the right basin, which leaves nothing to test here).
  SubjectCalibrationOptions calibration;
  calibration.trim_threshold = 0;
  calibration.repose_rounds = 0;
  calibration.max_iterations = 100;
  ASSERT_TRUE(CalibrateSubject(BuiltinSubject(), all, calibration, &calibrated, &cs).ok());
  const MarkerTrajectories t = FirstFrames(all, 480);
  SolveOptions options;
  options.robust_scale = 0.03;
  options.smoother_weight = 0;
  auto arm_worst = [&](const SolveSummary& s) {
    double worst = 0;
    for (const MarkerFit& m : s.markers)
      if (m.name == "LFRM" || m.name == "LUPA") worst = std::max(worst, m.max);
    return worst;
  };
  Motion solved;
  SolveSummary forward, both;
  options.backward_pass = false;
  ASSERT_TRUE(SolveMotion(calibrated, t, options, &solved, &forward).ok());
  options.backward_pass = true;
  ASSERT_TRUE(SolveMotion(calibrated, t, options, &solved, &both).ok());
  std::printf("forward only: %s; left arm worst %.1f mm\nwith the backward pass: %s; left arm worst %.1f mm\n",
              forward.BriefReport().c_str(), 1000 * arm_worst(forward), both.BriefReport().c_str(),
              1000 * arm_worst(both));
  // The case itself: the forward pass alone starts in the wrong basin.
  ASSERT_GT(arm_worst(forward), 0.040) << "the first frame no longer lands in the wrong basin: this test tests nothing";
  EXPECT_LT(arm_worst(both), 0.025);
  EXPECT_GT(both.backward_kept, 400);
  EXPECT_LT(both.struggled_frames.size(), forward.struggled_frames.size() / 4);
  EXPECT_LT(both.rms, forward.rms);
}

// The whole clip against the solve's gate (marker RMS <= 10 mm, <= 1 % of
// frames with the worst marker above 30 mm): FAILS today, 91 of 810 frames
// (11.2 %; RMS 6.49 mm, worst 84.5 mm, RFWT at 580), all inside the tumble
// (450-600), so it is disabled (it takes 10 s); run it with
// --gtest_also_run_disabled_tests for the per-frame worst-marker table. The
// causes are in the data, measured (notes of issue 29's body-model work):
// RFWT 557-589 is a pattern fill from RBWT, not a measurement (>= 16 frames
// over 30 mm at any robust scale, SolveSummary::pattern_fills); the
// hip-to-knee-marker distances grow 15-30 mm in the tucks (a functional hip
// centre's sphere fit), which a rigid thigh can only meet by moving the
// pelvis off its markers (RFWT 504-530, LFWT 542-553); the chest's markers
// are not one rigid body (left out of a rigid fit of the others, T10 is over
// 30 mm in 140 frames, C7 in 129, RBAC in 61).
TEST(SolveReal, DISABLED_Cmu85_02WholeClip) {
  MOCAP_REAL_FILE(path, "c3d/cmu_85_02.c3d");
  MarkerTrajectories t;
  ASSERT_TRUE(ReadMarkerFile(path, &t).ok());
  const Subject s = BuiltinSubject();
  Subject calibrated;
  SubjectCalibrationSummary cs;
  Motion solved;
  SolveSummary summary;
  ::testing::internal::CaptureStderr();
  ::testing::internal::CaptureStdout();
  const Status cal = CalibrateSubject(s, t, SubjectCalibrationOptions{}, &calibrated, &cs);
  const Status st = cal.ok() ? SolveMotion(calibrated, t, SolveOptions{}, &solved, &summary) : cal;
  const std::string err = ::testing::internal::GetCapturedStderr(), out = ::testing::internal::GetCapturedStdout();
  ASSERT_TRUE(st.ok()) << st.message();
  EXPECT_EQ(err, "");
  EXPECT_EQ(out, "");
  std::printf("%s\n%s\n", cs.BriefReport().c_str(), summary.BriefReport().c_str());
  // The per-frame worst-marker table, every 30th frame and every struggling one.
  for (int f = 0; f < summary.frames; ++f) {
    const FrameFit& ff = summary.frame_fits[f];
    if (f % 30 == 0 || ff.worst_error > 0.02)
      std::printf("  frame %3d: worst %s %.1f mm, RMS %.1f mm\n", f,
                  ff.worst_marker >= 0 ? summary.markers[ff.worst_marker].name.c_str() : "-", 1000 * ff.worst_error,
                  1000 * ff.rms);
  }
  for (const OutlyingRun& run : summary.outlying_runs)
    std::printf("  outlying: %s frames %d-%d, peak %.1f mm at %d\n", summary.markers[run.marker].name.c_str(),
                run.first_frame, run.last_frame, 1000 * run.peak, run.peak_frame);
  for (const PatternFill& fill : summary.pattern_fills)
    std::printf("  pattern fill: %s from %s frames %d-%d, %.1f mm RMS\n", summary.markers[fill.marker].name.c_str(),
                summary.markers[fill.donor].name.c_str(), fill.first_frame, fill.last_frame, 1000 * fill.rms);
  std::printf("%s; %d of the frames over have their worst marker in a pattern fill\n", summary.GateReport().c_str(),
              summary.frames_over_in_pattern_fills);
  EXPECT_EQ(summary.frames, 810);
  EXPECT_GE(summary.matched_labels, 41);
  EXPECT_LE(summary.rms, 0.010);
  EXPECT_LE(summary.frames_over_count, 8);  // 1 % of 810
  EXPECT_TRUE(summary.passed()) << summary.GateReport();
}

}  // namespace
}  // namespace mocap
