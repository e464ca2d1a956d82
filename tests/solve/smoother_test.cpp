// The whole-clip smoother (SolveOptions::smoother_weight) and the Plug-in Gait
// static calibration.
#include <gtest/gtest.h>

#include <fstream>
#include <random>
#include <regex>
#include <sstream>

#include "data/bvh.h"
#include "data/formats.h"
#include "data/joint_map.h"
#include "data/kinematics.h"
#include "data/model_files.h"
#include "data/rotation.h"
#include "solve/banded.h"
#include "solve/solve.h"
#include "tests/solve/solve_fixtures.h"
#include "tests/support/test_paths.h"

namespace mocap {
namespace {

// Per-joint world rotation angle between two motions, degrees: RMS and max over
// frames outside [skip_from, skip_to) and the segments the markers observe
// (toes have no marker; spine and neck split a twist with chest and head).
void Compare(const Skeleton& sk, const Motion& a, const Motion& b, double* rms, double* max, int skip_from = -1,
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
      if (name.rfind("toe", 0) == 0 || name == "spine" || name == "neck") continue;
      const double e = AngleBetween(wa[j].rotation, wb[j].rotation) * 180 / M_PI;
      sum2 += e * e, *max = std::max(*max, e), ++n;
    }
  }
  *rms = std::sqrt(sum2 / n);
}

TEST(Smoother, RefusesInvalidOptions) {
  std::string why;
  SolveOptions o;
  o.smoother_weight = -1;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("smoother_weight"), std::string::npos);
  o = {};
  o.smoother_iterations = 0;
  EXPECT_FALSE(o.IsValid(&why));
  o = {};
  o.smoother_tolerance = 0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("smoother_tolerance"), std::string::npos);
  o = {};
  o.reinit_threshold = -0.1;
  EXPECT_FALSE(o.IsValid(&why));
  const Subject s = BuiltinSubject();
  Motion m;
  SolveSummary summary;
  EXPECT_FALSE(SolveMotion(s, TruthMarkers(s, TruthWalk(s.skeleton, 5, 1), 0, 1), o, &m, &summary).ok());
}

// Noise-free truth: the smoother costs no accuracy (the 0.5 degrees,
// 0.5 mm); with 4 mm of marker noise it brings the joints closer to the truth
// than the per-frame solve alone.
TEST(Smoother, KeepsTruthAndHelpsWithNoise) {
  const Subject s = BuiltinSubject();
  const Motion truth = TruthWalk(s.skeleton, 240, 2);
  SolveOptions off;
  off.smoother_weight = 0;
  const SolveOptions on;
  ASSERT_GT(on.smoother_weight, 0);
  Motion a, b;
  SolveSummary sa, sb;
  const MarkerTrajectories clean = TruthMarkers(s, truth, 0.0, 1);
  ASSERT_TRUE(SolveMotion(s, clean, on, &a, &sa).ok());
  double rms = 0, max = 0;
  Compare(s.skeleton, truth, a, &rms, &max);
  std::printf("noise-free, smoother on: %s; joints RMS %.4f deg, max %.3f deg\n", sa.BriefReport().c_str(), rms, max);
  EXPECT_GT(sa.smoother_iterations, 0);
  EXPECT_LT(rms, 0.5);
  EXPECT_LE(sa.rms, 0.0005);

  const MarkerTrajectories noisy = TruthMarkers(s, truth, 0.004, 2);
  ASSERT_TRUE(SolveMotion(s, noisy, off, &a, &sa).ok());
  ASSERT_TRUE(SolveMotion(s, noisy, on, &b, &sb).ok());
  double rms_off = 0, rms_on = 0;
  Compare(s.skeleton, truth, a, &rms_off, &max);
  Compare(s.skeleton, truth, b, &rms_on, &max);
  std::printf("4 mm noise: joints RMS %.3f deg per-frame, %.3f deg smoothed (%s)\n", rms_off, rms_on,
              sb.BriefReport().c_str());
  EXPECT_LT(rms_on, 0.8 * rms_off);
}

// Two markers swapped for 20 frames: with the smoother on, no joint outside
// those frames moves by more than 2 degrees from the solve of the clean input.
TEST(Smoother, SwapStaysLocal) {
  const Subject s = BuiltinSubject();
  const Motion truth = TruthWalk(s.skeleton, 150, 2);
  const MarkerTrajectories clean = TruthMarkers(s, truth, 0.0, 1);
  MarkerTrajectories t = clean;
  const int a = t.Find("LKNE"), b = t.Find("RKNE");
  for (int f = 60; f < 80; ++f) std::swap(t.positions[t.Index(f, a)], t.positions[t.Index(f, b)]);
  const SolveOptions on;
  Motion ref, solved;
  SolveSummary sr, ss;
  ASSERT_TRUE(SolveMotion(s, clean, on, &ref, &sr).ok());
  ASSERT_TRUE(SolveMotion(s, t, on, &solved, &ss).ok());
  EXPECT_GT(ss.smoother_iterations, 0);
  double rms = 0, max = 0;
  Compare(s.skeleton, ref, solved, &rms, &max, 60, 80);
  std::printf("swap, smoother on: outside the swap joints within %.3f deg (RMS %.4f)\n", max, rms);
  EXPECT_LT(max, 2.0);
}

// A clip longer than the smoother's window is smoothed in overlapping
// windows: on a 4 mm-noise walk of 500 frames, windows of 160 frames (4 of
// them, overlapping by 40) put every model marker within 1 mm of where the
// one-problem solve puts it, on every frame, are as close to the truth, and
// two threads give the same result as one. (Joint angles are not compared
// directly: the spine/chest and neck/head twist splits and the clavicles carry
// no marker, only the 1e-6 regulariser holds them, and the two solves leave
// them degrees apart with the same fit.)
TEST(Smoother, WindowsAgreeWithTheWholeClip) {
  const Subject s = BuiltinSubject();
  const Motion truth = TruthWalk(s.skeleton, 500, 2);
  const MarkerTrajectories noisy = TruthMarkers(s, truth, 0.004, 3);
  SolveOptions whole;
  whole.smoother_window = 1000;
  SolveOptions windowed;
  windowed.smoother_window = 160;
  windowed.smoother_overlap = 40;
  Motion a, b, c;
  SolveSummary sa, sb, sc;
  ASSERT_TRUE(SolveMotion(s, noisy, whole, &a, &sa).ok());
  ASSERT_TRUE(SolveMotion(s, noisy, windowed, &b, &sb).ok());
  windowed.smoother_threads = 2;
  ASSERT_TRUE(SolveMotion(s, noisy, windowed, &c, &sc).ok());
  EXPECT_GT(sb.smoother_iterations, 0);
  const MarkerTrajectories ma = TruthMarkers(s, a), mb = TruthMarkers(s, b);
  double worst = 0, sum2 = 0;
  int worst_frame = -1;
  for (size_t k = 0; k < ma.positions.size(); ++k) {
    const double d = (ma.positions[k] - mb.positions[k]).norm();
    sum2 += d * d;
    if (d > worst) worst = d, worst_frame = static_cast<int>(k / ma.num_markers());
  }
  std::printf("windows of 160 vs the whole clip: model markers within %.3f mm (frame %d), RMS %.4f mm\n", 1e3 * worst,
              worst_frame, 1e3 * std::sqrt(sum2 / ma.positions.size()));
  EXPECT_LT(worst, 0.001);
  double rms = 0, max = 0, truth_whole = 0, truth_windowed = 0;
  Compare(s.skeleton, truth, a, &truth_whole, &max);
  Compare(s.skeleton, truth, b, &truth_windowed, &max);
  std::printf("against the truth: whole %.4f deg RMS, windowed %.4f deg RMS\n", truth_whole, truth_windowed);
  EXPECT_LT(truth_windowed, truth_whole * 1.01);
  Compare(s.skeleton, b, c, &rms, &max);
  EXPECT_EQ(max, 0.0) << "threads changed the result";

  SolveOptions bad;
  bad.smoother_overlap = 4;
  std::string why;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("smoother_overlap"), std::string::npos) << why;
  bad = {};
  bad.smoother_window = 50;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("smoother_window"), std::string::npos) << why;
}

// The banded factor against a dense Cholesky of the same matrix: random
// residuals that couple frames at most two apart, as the smoother's do.
TEST(Smoother, BandedCholeskyEqualsADenseSolve) {
  const int n = 4, frames = 9, size = n * frames;
  std::mt19937 rng(7);
  std::normal_distribution<double> normal;
  Eigen::MatrixXd j = Eigen::MatrixXd::Zero(6 * frames, size);
  for (int r = 0; r < j.rows(); ++r) {
    const int f = std::min(r / 6, frames - 3);
    for (int c = f * n; c < (f + 3) * n; ++c) j(r, c) = normal(rng);
  }
  const Eigen::MatrixXd h = j.transpose() * j;
  solve_internal::BandedSystem system;
  system.Reset(n, frames);
  for (int f = 0; f < frames; ++f) {
    system.d[f] = h.block(f * n, f * n, n, n).triangularView<Eigen::Lower>();
    if (f + 1 < frames) system.e1[f] = h.block((f + 1) * n, f * n, n, n);
    if (f + 2 < frames) system.e2[f] = h.block((f + 2) * n, f * n, n, n);
  }
  ASSERT_EQ(h.block(3 * n, 0, n, n).norm(), 0.0) << "frames three apart must not couple";
  const double lambda = 0.3;
  Eigen::MatrixXd a = h;
  for (int i = 0; i < size; ++i) a(i, i) += lambda * std::clamp(h(i, i), 1e-6, 1e32);
  const Eigen::VectorXd b = Eigen::VectorXd::NullaryExpr(size, [&] { return normal(rng); });
  const Eigen::VectorXd dense = a.llt().solve(b);
  solve_internal::BandedCholesky cholesky;
  ASSERT_TRUE(cholesky.Factor(system, lambda));
  std::vector<Eigen::VectorXd> rhs(frames), x;
  for (int f = 0; f < frames; ++f) rhs[f] = b.segment(f * n, n);
  cholesky.Solve(rhs, &x);
  double worst = 0;
  for (int f = 0; f < frames; ++f) worst = std::max(worst, (x[f] - dense.segment(f * n, n)).lpNorm<Eigen::Infinity>());
  EXPECT_LT(worst, 1e-10 * dense.lpNorm<Eigen::Infinity>());
  EXPECT_NEAR(system.Quadratic(rhs), b.dot(h * b), 1e-9 * b.dot(h * b));
  // Not positive definite: refused, not solved.
  system.d[4](1, 1) = -50;
  EXPECT_FALSE(cholesky.Factor(system, 0.0));
}

// The solve's own LM loops (per frame and the smoother) against Ceres on the
// same costs (SolveOptions::use_ceres): both minimise one objective, so the
// poses agree to the solvers' tolerances. The smoother is run to 1e-12 here:
// at its default 1e-6 the two stop at different points of a flat valley,
// 0.37 degrees apart at worst (0.014 RMS) and 4.3395 / 4.3375 degrees from
// the truth, against 4.3432 for both converged.
TEST(Smoother, OwnMinimiserAgreesWithCeres) {
  const Subject s = BuiltinSubject();
  const Motion truth = TruthWalk(s.skeleton, 240, 2);
  const MarkerTrajectories noisy = TruthMarkers(s, truth, 0.004, 5);
  for (const bool smooth : {false, true}) {
    SolveOptions own;
    if (!smooth) own.smoother_weight = 0;
    own.smoother_tolerance = 1e-12;
    SolveOptions ceres = own;
    ceres.use_ceres = true;
    Motion a, b;
    SolveSummary sa, sb;
    ASSERT_TRUE(SolveMotion(s, noisy, own, &a, &sa).ok());
    ASSERT_TRUE(SolveMotion(s, noisy, ceres, &b, &sb).ok());
    double rms = 0, max = 0, truth_a = 0, truth_b = 0, unused = 0;
    Compare(s.skeleton, a, b, &rms, &max);
    Compare(s.skeleton, truth, a, &truth_a, &unused);
    Compare(s.skeleton, truth, b, &truth_b, &unused);
    std::printf(
        "%s: own vs Ceres joints within %.4f deg (RMS %.5f); marker RMS %.4f / %.4f mm; against the truth "
        "%.4f / %.4f deg; %.3f / %.3f ms a frame\n",
        smooth ? "smoothed" : "per frame", max, rms, 1e3 * sa.rms, 1e3 * sb.rms, truth_a, truth_b, sa.ms_per_frame(),
        sb.ms_per_frame());
    // Per frame both stop at a cost change of 1e-9 of itself: 0.023 degrees apart at worst.
    EXPECT_LT(max, smooth ? 0.001 : 0.05);
    EXPECT_NEAR(sa.rms, sb.rms, 1e-4 * sb.rms);
    EXPECT_NEAR(truth_a, truth_b, 1e-3 * truth_b);
  }
}

double VskValue(const std::string& text, const std::string& name) {
  const std::regex re("NAME=\"" + name + "\"[^>]*VALUE=\"([0-9.]+)\"");
  std::smatch m;
  return std::regex_search(text, m, re) ? std::stod(m[1]) : 0.0;
}

// Mean position of a file point over the frames it is present, or NaN.
Eigen::Vector3d MeanOf(const MarkerTrajectories& t, const std::string& label) {
  const int i = t.Find(label);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  int n = 0;
  for (int f = 0; i >= 0 && f < t.num_frames; ++f)
    if (t.valid(f, i)) sum += t.position(f, i), ++n;
  return n > 0 ? Eigen::Vector3d(sum / n) : Eigen::Vector3d::Constant(NAN);
}

// Vicon's Plug-in Gait static trial (pyCGM's sample, PiG marker names) with
// its .vsk. The file also holds Nexus's own Plug-in Gait output for the same
// markers: each segment as points, its origin "O" and its proximal point "P".
// LFEP / LFEO / LTIO (RFEP ...) are Nexus's hip, knee and ankle joint centres
// (the knee 59.5 mm = KneeWidth / 2 + 7 mm from LKNE, the ankle 42 mm from
// LANK, the hips by the Davis regression): a peer's answer. We calibrate our
// subject on the trial (no .vsk input), solve it, and compare.
// - The gate: PigLegLength within 2 % of the .vsk's tape leg length
//   (940 mm both sides). The tape is a weak reference: the trial's own
//   markers put the left ASIS 967 mm from the left ankle marker in a straight
//   line (+2.9 %), and Nexus's joint centres give 969.8 / 955.7 mm.
// - Our leg (|ASIS - knee| + |knee - ankle|, in the trial's pose) within 2 %
//   of the same sum over Nexus's joint centres.
// - Knee centres within 40 mm and ankle centres within 20 mm of Nexus's. Before
//   the knee and ankle markers had their 7.5 mm priors (a free 20 mm offset
//   let a static pose put the knee anywhere along the leg): knees 44.5 / 37.6
//   mm, ankles 20.2 / 18.6 mm, the right leg 970.4 mm (+3.2 % of the tape).
//   Hips are printed, not gated: Davis's regression is itself 1-3 cm from
//   the functional or imaged centre, and our hips follow the pelvis's scale.
TEST(CalibrateReal, PlugInGaitStaticAgainstNexusJointCentres) {
  MOCAP_REAL_FILE(static_path, "c3d/pycgm_Sample_Static.c3d");
  MOCAP_REAL_FILE(vsk_path, "c3d/pycgm_Sample_SM.vsk");
  std::ifstream vsk(vsk_path);
  std::stringstream text;
  text << vsk.rdbuf();
  const double tape_mm[2] = {VskValue(text.str(), "LeftLegLength"), VskValue(text.str(), "RightLegLength")};
  ASSERT_GT(tape_mm[0], 500);
  ASSERT_GT(tape_mm[1], 500);
  MarkerTrajectories t;
  ASSERT_TRUE(ReadMarkerFile(static_path, &t).ok());
  const Subject s = BuiltinSubject();
  Subject calibrated;
  SubjectCalibrationSummary cs;
  ASSERT_TRUE(CalibrateSubject(s, t, SubjectCalibrationOptions{}, &calibrated, &cs).ok());
  Motion motion;
  SolveSummary summary;
  ASSERT_TRUE(SolveMotion(calibrated, t, SolveOptions{}, &motion, &summary).ok());
  std::printf("%s\n%s\n", cs.BriefReport().c_str(), summary.BriefReport().c_str());
  const Skeleton& sk = calibrated.skeleton;
  // Our joint centres and ASIS marker, averaged over the trial.
  const char* joints[2][3] = {{"hip_l", "knee_l", "ankle_l"}, {"hip_r", "knee_r", "ankle_r"}};
  const char* nexus[2][3] = {{"LFEP", "LFEO", "LTIO"}, {"RFEP", "RFEO", "RTIO"}};
  const char* asis[2] = {"LASI", "RASI"};
  Eigen::Vector3d ours[2][3], ours_asis[2];
  for (int side = 0; side < 2; ++side) {
    for (auto& v : ours[side]) v.setZero();
    ours_asis[side].setZero();
  }
  std::vector<Rigid3d> world;
  for (int f = 0; f < motion.num_frames; ++f) {
    ForwardKinematics(sk, motion, f, &world);
    for (int side = 0; side < 2; ++side) {
      for (int k = 0; k < 3; ++k) ours[side][k] += world[sk.FindJoint(joints[side][k])].translation / motion.num_frames;
      const MarkerDef& m = calibrated.markers.markers[calibrated.markers.Find(asis[side])];
      ours_asis[side] += world[sk.FindJoint(m.segment)] * m.offset / motion.num_frames;
    }
  }
  for (int side = 0; side < 2; ++side) {
    Eigen::Vector3d peer[3];
    for (int k = 0; k < 3; ++k) {
      peer[k] = MeanOf(t, nexus[side][k]);
      ASSERT_TRUE(peer[k].allFinite()) << nexus[side][k];
    }
    const Eigen::Vector3d a = MeanOf(t, asis[side]);
    const double peer_leg = (a - peer[1]).norm() + (peer[1] - peer[2]).norm();
    const double our_leg = (ours_asis[side] - ours[side][1]).norm() + (ours[side][1] - ours[side][2]).norm();
    std::printf(
        "%s: hip %.1f mm, knee %.1f mm, ankle %.1f mm from Nexus's; leg %.1f mm (rest pose %.1f), Nexus %.1f, "
        "tape %.0f\n",
        side == 0 ? "left" : "right", 1e3 * (ours[side][0] - peer[0]).norm(), 1e3 * (ours[side][1] - peer[1]).norm(),
        1e3 * (ours[side][2] - peer[2]).norm(), 1e3 * our_leg, 1e3 * PigLegLength(calibrated, side == 0),
        1e3 * peer_leg, tape_mm[side]);
    const char* name = side == 0 ? "left" : "right";
    EXPECT_NEAR(1e3 * PigLegLength(calibrated, side == 0), tape_mm[side], 0.02 * tape_mm[side]) << name;
    EXPECT_NEAR(our_leg, peer_leg, 0.02 * peer_leg) << name;
    EXPECT_LT((ours[side][1] - peer[1]).norm(), 0.040) << name;
    EXPECT_LT((ours[side][2] - peer[2]).norm(), 0.020) << name;
  }
}

}  // namespace
}  // namespace mocap
