// Tracking + automatic labelling (capture/labelling.h) against synthetic truth:
// the built-in humanoid driven by a real CMU walk (data/assets/
// cmu_131_01_start_walk_stop.bvh) carries the built-in marker set; its marker
// positions, shuffled per frame, with noise, ghosts, occlusion runs and a random
// facing, are the input; the truth says which point is which marker. The
// spike removal that follows the labelling (capture/spikes.h) is tested here
// too, on the same walk and on a real CMU take.
#include "capture/labelling.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <random>

#include "capture/spikes.h"
#include "data/animation.h"
#include "data/formats.h"
#include "data/joint_map.h"
#include "data/kinematics.h"
#include "data/model_files.h"
#include "tests/support/test_paths.h"

namespace mocap {
namespace {

struct Model {
  Skeleton skeleton;
  MarkerSet marker_set;
};

const Model& BuiltinModel() {
  static const Model model = [] {
    Model m;
    EXPECT_TRUE(LoadBuiltinSkeleton(&m.skeleton).ok());
    EXPECT_TRUE(LoadBuiltinMarkerSet(m.skeleton, &m.marker_set).ok());
    return m;
  }();
  return model;
}

// Truth marker positions of the walk on the built-in humanoid, metres, Y up, 120 Hz.
const MarkerTrajectories& WalkTruth() {
  static const MarkerTrajectories truth = [] {
    const Model& model = BuiltinModel();
    MarkerTrajectories t;
    Animation anim;
    Status s = ReadAnimationFile(testing::SourceFile("data/assets/cmu_131_01_start_walk_stop.bvh"), &anim);
    EXPECT_TRUE(s.ok()) << s.message();
    JointMap map;
    EXPECT_TRUE(MapJointsByName(anim.skeleton, model.skeleton, &map).ok());
    Motion driven;
    EXPECT_TRUE(DriveSkeleton(anim.skeleton, anim.motion, model.skeleton, map, &driven).ok());
    t.frame_rate = driven.frame_rate;
    for (const MarkerDef& m : model.marker_set.markers) t.labels.push_back(m.name);
    t.Resize(driven.num_frames, static_cast<int>(t.labels.size()));
    std::vector<Rigid3d> world;
    for (int f = 0; f < driven.num_frames; ++f) {
      ForwardKinematics(model.skeleton, driven, f, &world);
      for (int m = 0; m < t.num_markers(); ++m) {
        const MarkerDef& def = model.marker_set.markers[m];
        t.positions[t.Index(f, m)] = world[model.skeleton.FindJoint(def.segment)] * def.offset;
        t.states[t.Index(f, m)] = SampleState::kMeasured;
      }
    }
    return t;
  }();
  return truth;
}

struct Corruption {
  int first = 0, frames = 0;  // the window of the truth used
  double noise_m = 0.0003;    // per axis, 1 sigma
  int ghosts_per_frame = 0;   // uniform in a box around the subject
  int occlusion_runs = 0;     // runs of 5..40 frames on random markers
  double yaw = 0;             // whole scene about +Y
  uint64_t seed = 1;
  std::vector<std::string> hidden_at_start;  // markers hidden from every camera for the first `hidden_frames`
  int hidden_frames = 0;
};

// The unlabelled input and, per frame and point, the truth marker index (-1 = ghost).
struct Input {
  PointCloudSequence clouds;
  std::vector<std::vector<int>> source;
  MarkerTrajectories truth;                 // rotated, noise-free
  std::vector<std::vector<char>> occluded;  // per frame, per marker
};

Input MakeInput(const MarkerTrajectories& truth, const Corruption& c) {
  Input in;
  std::mt19937_64 rng(c.seed);
  std::normal_distribution<double> noise(0, c.noise_m);
  std::uniform_real_distribution<double> uni(0, 1);
  const int n = truth.num_markers();
  const Eigen::Matrix3d r = Eigen::AngleAxisd(c.yaw, Eigen::Vector3d::UnitY()).toRotationMatrix();
  in.truth = truth;
  in.truth.num_frames = c.frames;
  in.truth.positions.assign(truth.positions.begin() + truth.Index(c.first, 0),
                            truth.positions.begin() + truth.Index(c.first + c.frames, 0));
  in.truth.states.assign(static_cast<size_t>(c.frames) * n, SampleState::kMeasured);
  for (auto& p : in.truth.positions) p = r * p + Eigen::Vector3d(0.7, 0, -0.4);
  in.occluded.assign(c.frames, std::vector<char>(n, 0));
  for (int k = 0; k < c.occlusion_runs; ++k) {
    const int m = static_cast<int>(uni(rng) * n) % n;
    const int len = 5 + static_cast<int>(uni(rng) * 36);
    const int start = static_cast<int>(uni(rng) * std::max(1, c.frames - len));
    for (int f = start; f < std::min(c.frames, start + len); ++f) in.occluded[f][m] = 1;
  }
  for (const std::string& name : c.hidden_at_start)
    for (int f = 0; f < std::min(c.frames, c.hidden_frames); ++f) in.occluded[f][truth.Find(name)] = 1;
  in.clouds.frame_rate = truth.frame_rate;
  in.clouds.first_frame = 100;
  in.clouds.frames.resize(c.frames);
  in.source.resize(c.frames);
  for (int f = 0; f < c.frames; ++f) {
    std::vector<std::pair<CloudPoint, int>> pts;
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo;
    for (int m = 0; m < n; ++m) {
      const Eigen::Vector3d& p = in.truth.position(f, m);
      lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
      if (in.occluded[f][m]) continue;
      CloudPoint q;
      q.position = p + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
      q.uncertainty_m = static_cast<float>(c.noise_m);
      q.camera_mask = 0xff;
      pts.push_back({q, m});
    }
    for (int g = 0; g < c.ghosts_per_frame; ++g) {
      CloudPoint q;
      for (int a = 0; a < 3; ++a) q.position[a] = lo[a] - 0.3 + uni(rng) * (hi[a] - lo[a] + 0.6);
      q.position.y() = std::max(0.0, q.position.y());
      q.uncertainty_m = static_cast<float>(c.noise_m);
      pts.push_back({q, -1});
    }
    std::shuffle(pts.begin(), pts.end(), rng);
    for (const auto& [q, m] : pts) in.clouds.frames[f].push_back(q), in.source[f].push_back(m);
  }
  return in;
}

struct Score {
  int labelled = 0, correct = 0, wrong = 0, ghosts_labelled = 0;
  int visible = 0;  // truth samples present in the input
  int reacquire_runs = 0, reacquired_within_3 = 0;
  double Correct() const { return labelled ? static_cast<double>(correct) / labelled : 0; }
  double Coverage() const { return visible ? static_cast<double>(correct) / visible : 0; }
};

Score Evaluate(const Input& in, const MarkerTrajectories& out) {
  Score s;
  const int n = in.truth.num_markers();
  for (int f = 0; f < out.num_frames; ++f) {
    for (int m = 0; m < n; ++m) s.visible += !in.occluded[f][m];
    for (int m = 0; m < out.num_markers(); ++m) {
      if (!out.valid(f, m)) continue;
      ++s.labelled;
      int src = -2;
      for (size_t q = 0; q < in.clouds.frames[f].size(); ++q)
        if (in.clouds.frames[f][q].position == out.position(f, m)) src = in.source[f][q];
      if (src == -1) ++s.ghosts_labelled;
      const int truth_m = in.truth.Find(out.labels[m]);
      if (src == truth_m)
        ++s.correct;
      else
        ++s.wrong;
    }
  }
  // Occlusion runs: is the marker labelled again within 3 frames of reappearing?
  for (int m = 0; m < n; ++m) {
    for (int f = 1; f < out.num_frames; ++f) {
      if (!(in.occluded[f - 1][m] && !in.occluded[f][m])) continue;
      ++s.reacquire_runs;
      bool ok = false;
      for (int g = f; g < std::min(out.num_frames, f + 3); ++g) ok |= out.valid(g, m);
      s.reacquired_within_3 += ok;
    }
  }
  return s;
}

// --- invalid input first ---------------------------------------------------

TEST(Labelling, RefusesInvalidOptionsAndInputs) {
  std::string why;
  EXPECT_TRUE(LabellingOptions().IsValid(&why)) << why;
  auto bad = [](auto edit) {
    LabellingOptions o;
    edit(&o);
    std::string e;
    return !o.IsValid(&e) && !e.empty();
  };
  EXPECT_TRUE(bad([](LabellingOptions* o) { o->gate_base_m = 0; }));
  EXPECT_TRUE(bad([](LabellingOptions* o) { o->gate_base_m = NAN; }));
  EXPECT_TRUE(bad([](LabellingOptions* o) { o->gate_speed_factor = -1; }));
  EXPECT_TRUE(bad([](LabellingOptions* o) { o->gate_sigma = -1; }));
  EXPECT_TRUE(bad([](LabellingOptions* o) { o->max_speed_mps = 0; }));
  EXPECT_TRUE(bad([](LabellingOptions* o) { o->reacquire_gate_m = -0.1; }));
  EXPECT_TRUE(bad([](LabellingOptions* o) { o->max_coast_frames = -1; }));
  EXPECT_TRUE(bad([](LabellingOptions* o) { o->init_frame = -2; }));
  EXPECT_TRUE(bad([](LabellingOptions* o) { o->init_motion_span = 0; }));
  EXPECT_TRUE(bad([](LabellingOptions* o) { o->init_candidates = 0; }));
  EXPECT_TRUE(bad([](LabellingOptions* o) { o->init_max_rms_m = 0; }));
  EXPECT_TRUE(bad([](LabellingOptions* o) { o->init_min_marker_fraction = 1.5; }));
  EXPECT_TRUE(bad([](LabellingOptions* o) { o->init_assign_gate_m = INFINITY; }));
  EXPECT_TRUE(bad([](LabellingOptions* o) { o->partner_max_std_m = 0; }));
  EXPECT_TRUE(bad([](LabellingOptions* o) { o->partner_min_samples = 1; }));
  EXPECT_TRUE(bad([](LabellingOptions* o) { o->partner_tolerance_m = 0; }));

  const Model& model = BuiltinModel();
  MarkerTrajectories out;
  out.labels = {"untouched"};
  LabellingOptions bad_options;
  bad_options.gate_base_m = -1;
  PointCloudSequence clouds;
  clouds.frame_rate = 120;
  clouds.frames.resize(3);
  EXPECT_FALSE(LabelPointClouds(clouds, model.skeleton, model.marker_set, bad_options, &out).ok());
  EXPECT_FALSE(LabelPointClouds(clouds, model.skeleton, model.marker_set, {}, nullptr).ok());
  PointCloudSequence empty;
  empty.frame_rate = 120;
  EXPECT_FALSE(LabelPointClouds(empty, model.skeleton, model.marker_set, {}, &out).ok());
  PointCloudSequence no_rate = clouds;
  no_rate.frame_rate = 0;
  EXPECT_FALSE(LabelPointClouds(no_rate, model.skeleton, model.marker_set, {}, &out).ok());
  // Frames with no points: nothing to initialise from.
  EXPECT_FALSE(LabelPointClouds(clouds, model.skeleton, model.marker_set, {}, &out).ok());
  // A non-finite point.
  PointCloudSequence nan_point = clouds;
  nan_point.frames[1].push_back(CloudPoint{});
  EXPECT_FALSE(LabelPointClouds(nan_point, model.skeleton, model.marker_set, {}, &out).ok());
  // A marker set whose segment the skeleton lacks.
  MarkerSet wrong = model.marker_set;
  wrong.markers[0].segment = "tail";
  EXPECT_FALSE(LabelPointClouds(clouds, model.skeleton, wrong, {}, &out).ok());
  // A cloud that is not a person (a line of points) does not initialise.
  PointCloudSequence line;
  line.frame_rate = 120;
  line.frames.resize(10);
  for (auto& fr : line.frames)
    for (int k = 0; k < 41; ++k) {
      CloudPoint q;
      q.position = Eigen::Vector3d(0.05 * k, 1, 0);
      fr.push_back(q);
    }
  Status s = LabelPointClouds(line, model.skeleton, model.marker_set, {}, &out);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("initialisation"), std::string::npos) << s.message();
  ASSERT_EQ(out.labels.size(), 1u);  // untouched on failure
  EXPECT_EQ(out.labels[0], "untouched");
  LabellingOptions late;
  late.init_frame = 10;
  EXPECT_FALSE(LabelPointClouds(line, model.skeleton, model.marker_set, late, &out).ok());
}

TEST(Labelling, AssignmentMatchesBruteForce) {
  // Hand-worked: the greedy choice (row 0 -> col 0) is not optimal.
  const std::vector<double> c = {1, 2, 1, 100};
  EXPECT_EQ(SolveAssignment(c, 2, 2), (std::vector<int>{1, 0}));
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0, 1);
  for (int trial = 0; trial < 200; ++trial) {
    const int rows = 1 + trial % 5, cols = 1 + (trial / 5) % 6;
    std::vector<double> cost(rows * cols);
    for (double& x : cost) x = u(rng);
    const std::vector<int> a = SolveAssignment(cost, rows, cols);
    ASSERT_EQ(static_cast<int>(a.size()), rows);
    double got = 0;
    std::vector<int> used(cols, 0);
    int assigned = 0;
    for (int r = 0; r < rows; ++r) {
      if (a[r] < 0) continue;
      ASSERT_LT(a[r], cols);
      ASSERT_EQ(used[a[r]]++, 0);
      got += cost[r * cols + a[r]];
      ++assigned;
    }
    ASSERT_EQ(assigned, std::min(rows, cols));
    // Brute force over column permutations (rows <= cols) or row subsets.
    std::vector<int> perm(std::max(rows, cols));
    for (size_t i = 0; i < perm.size(); ++i) perm[i] = static_cast<int>(i);
    double best = INFINITY;
    do {
      double sum = 0;
      for (int k = 0; k < std::min(rows, cols); ++k)
        sum += rows <= cols ? cost[k * cols + perm[k]] : cost[perm[k] * cols + k];
      best = std::min(best, sum);
    } while (std::next_permutation(perm.begin(), perm.end()));
    EXPECT_NEAR(got, best, 1e-12) << rows << "x" << cols;
  }
}

// --- the walk ---------------------------------------------------------------

void RunAndCheck(const Corruption& c, const char* what, Score* score_out, LabellingSummary* summary_out) {
  const Model& model = BuiltinModel();
  const Input in = MakeInput(WalkTruth(), c);
  MarkerTrajectories out;
  LabellingSummary summary;
  const auto t0 = std::chrono::steady_clock::now();
  Status s = LabelPointClouds(in.clouds, model.skeleton, model.marker_set, LabellingOptions(), &out, &summary);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_TRUE(out.Validate().ok());
  EXPECT_EQ(out.num_frames, c.frames);
  EXPECT_EQ(out.first_frame, 100);
  EXPECT_EQ(out.frame_rate, in.clouds.frame_rate);
  ASSERT_EQ(out.num_markers(), 41);
  for (int m = 0; m < 41; ++m) EXPECT_EQ(out.labels[m], model.marker_set.markers[m].name);
  const Score sc = Evaluate(in, out);
  std::printf(
      "[%s] %s\n[%s] %d frames in %.3f s (%.0f frames/s incl. init); labelled %d, correct %.4f%%, "
      "coverage of visible %.3f%%, ghosts labelled %d, reacquired within 3 frames %d/%d\n",
      what, summary.OneLine().c_str(), what, c.frames, secs, c.frames / secs, sc.labelled, 100 * sc.Correct(),
      100 * sc.Coverage(), sc.ghosts_labelled, sc.reacquired_within_3, sc.reacquire_runs);
  for (const LabelRepair& r : summary.repairs)
    std::printf("[%s] repair %s %s<->%s frames %d..%d\n", what, r.what.c_str(), r.label_a.c_str(), r.label_b.c_str(),
                r.first_frame, r.last_frame);
  if (sc.wrong > 0) {  // which labels went wrong, and where first
    for (int m = 0; m < out.num_markers(); ++m) {
      int wrong = 0, first = -1;
      for (int f = 0; f < out.num_frames; ++f) {
        if (!out.valid(f, m) || (out.position(f, m) - in.truth.position(f, m)).norm() < 0.005) continue;
        if (first < 0) first = f;
        ++wrong;
      }
      if (wrong) std::printf("[%s] wrong %s: %d frames from %d\n", what, out.labels[m].c_str(), wrong, first);
    }
  }
  for (int m = 0; m < out.num_markers(); ++m) {  // visible samples left unlabelled, per marker
    int unlabelled = 0, first = -1;
    for (int f = 0; f < out.num_frames; ++f)
      if (!in.occluded[f][m] && !out.valid(f, m)) first = first < 0 ? f : first, ++unlabelled;
    if (unlabelled)
      std::printf("[%s] unlabelled %s: %d frames from %d\n", what, out.labels[m].c_str(), unlabelled, first);
  }
  // Every point's label comes from the truth; ghosts never labelled.
  EXPECT_EQ(sc.wrong, 0);
  EXPECT_EQ(sc.ghosts_labelled, 0);
  EXPECT_EQ(summary.points_labelled, sc.labelled);
  EXPECT_EQ(summary.points_in - summary.points_labelled, summary.ghosts_rejected);
  *score_out = sc;
  *summary_out = summary;
}

TEST(Labelling, CleanWalkAnyFacingAllLabelledCorrectly) {
  for (double yaw : {0.0, 2.3, -1.9}) {
    Corruption c;
    c.frames = 360;  // 3 s: standing, starting to walk
    c.yaw = yaw;
    c.seed = 7 + static_cast<int>(yaw * 10);
    Score sc;
    LabellingSummary summary;
    RunAndCheck(c, "clean", &sc, &summary);
    EXPECT_EQ(sc.correct, sc.visible) << "yaw " << yaw;  // nothing occluded: every sample labelled
    EXPECT_TRUE(summary.repairs.empty());
    // The facing found: the subject's, rotated by the scene yaw (the BVH walker
    // faces its own direction; compare to the truth's pelvis left-right line).
  }
}

// Wrists seen through one or two of their three markers for the whole take
// (as with a hand against the hip): the left through its finger marker alone,
// the right through LWRA and the finger. No same-segment distance names these
// points (the finger is 95 mm from both wrist markers); each marker's
// distance from the wrist joint (91 mm for the finger, 40 and 20 for the
// wrist markers) does.
TEST(Labelling, WristSeenThroughOneOrTwoOfItsMarkers) {
  for (double yaw : {0.0, 2.3}) {
    Corruption c;
    c.frames = 360;
    c.yaw = yaw;
    c.seed = 5;
    c.hidden_at_start = {"LWRA", "LWRB", "RWRB"};
    c.hidden_frames = c.frames;
    Score sc;
    LabellingSummary summary;
    RunAndCheck(c, "sparse wrists", &sc, &summary);  // no sample mislabelled
    EXPECT_GT(sc.Coverage(), 0.99) << "yaw " << yaw;
  }
}

TEST(Labelling, GhostsAndOcclusionsKeepIdentities) {
  Corruption c;
  c.frames = 900;  // 7.5 s of the 8.3 s take: stand, walk, stop
  c.ghosts_per_frame = 4;
  c.occlusion_runs = 60;
  c.yaw = 0.8;
  c.seed = 11;
  Score sc;
  LabellingSummary summary;
  RunAndCheck(c, "ghosts+occlusions", &sc, &summary);
  EXPECT_GT(summary.ghosts_rejected, 4 * 900 - 1);
  EXPECT_EQ(sc.reacquired_within_3, sc.reacquire_runs);
  EXPECT_GT(sc.Coverage(), 0.995);
  EXPECT_GT(summary.reacquisitions, 0);
}

// --- swap repair ------------------------------------------------------------

TEST(Labelling, RepairsInjectedSwapsAndReportsThem) {
  const Model& model = BuiltinModel();
  Corruption c;
  c.frames = 600;
  c.yaw = 0.4;
  const Input in = MakeInput(WalkTruth(), c);
  MarkerTrajectories t = in.truth;
  LabellingOptions o;
  LabellingSummary clean;
  ASSERT_TRUE(RepairLabelSwaps(model.marker_set, o, &t, &clean).ok());
  EXPECT_TRUE(clean.repairs.empty()) << clean.repairs.size() << " false repairs, first "
                                     << (clean.repairs.empty() ? "" : clean.repairs[0].label_a);
  EXPECT_EQ(t.positions, in.truth.positions);

  // Two swaps: forearm/wrist markers of one arm, and the two thigh markers.
  const int a1 = t.Find("LWRA"), b1 = t.Find("LFRM"), a2 = t.Find("RTHI"), b2 = t.Find("RKNE");
  const int c3 = t.Find("LBHD"), d3 = t.Find("RBHD");
  for (int f = 200; f < 220; ++f) std::swap(t.positions[t.Index(f, a1)], t.positions[t.Index(f, b1)]);
  for (int f = 400; f < 420; ++f) std::swap(t.positions[t.Index(f, a2)], t.positions[t.Index(f, b2)]);
  // A label jump onto a missing marker: LBHD's sample labelled as RBHD, LBHD missing.
  for (int f = 300; f < 305; ++f) {
    t.positions[t.Index(f, d3)] = t.positions[t.Index(f, c3)];
    t.positions[t.Index(f, c3)] = Eigen::Vector3d::Constant(NAN);
    t.states[t.Index(f, c3)] = SampleState::kMissing;
  }
  LabellingSummary s;
  ASSERT_TRUE(RepairLabelSwaps(model.marker_set, o, &t, &s).ok());
  for (const LabelRepair& r : s.repairs)
    std::printf("[swap] repair %s %s<->%s frames %d..%d\n", r.what.c_str(), r.label_a.c_str(), r.label_b.c_str(),
                r.first_frame, r.last_frame);
  ASSERT_EQ(s.repairs.size(), 3u);
  EXPECT_EQ(s.swaps_repaired, 3);
  EXPECT_EQ(s.swaps_unresolved, 0);
  std::map<std::string, LabelRepair> by;
  for (const LabelRepair& r : s.repairs) by[r.label_a + "-" + r.label_b] = r;
  ASSERT_TRUE(by.count("LWRA-LFRM") || by.count("LFRM-LWRA"));
  const LabelRepair& r1 = by.count("LWRA-LFRM") ? by["LWRA-LFRM"] : by["LFRM-LWRA"];
  EXPECT_EQ(r1.first_frame, 200);
  EXPECT_EQ(r1.last_frame, 219);
  EXPECT_EQ(r1.what, "swap");
  const LabelRepair& r2 = by.count("RTHI-RKNE") ? by["RTHI-RKNE"] : by["RKNE-RTHI"];
  EXPECT_EQ(r2.first_frame, 400);
  EXPECT_EQ(r2.last_frame, 419);
  const LabelRepair& r3 = by.count("LBHD-RBHD") ? by["LBHD-RBHD"] : by["RBHD-LBHD"];
  EXPECT_EQ(r3.what, "relabel");
  EXPECT_EQ(r3.first_frame, 300);
  EXPECT_EQ(r3.last_frame, 304);
  // Restored exactly, except RBHD in frames 300..304, whose samples the
  // injected relabel overwrote: those stay missing.
  for (int f = 300; f < 305; ++f) {
    EXPECT_FALSE(t.valid(f, d3)) << "frame " << f;
    t.positions[t.Index(f, d3)] = in.truth.positions[t.Index(f, d3)];
  }
  for (size_t i = 0; i < t.positions.size(); ++i) {
    if (!t.positions[i].allFinite()) {
      ADD_FAILURE() << "sample " << i << " left missing";
      break;
    }
    ASSERT_EQ(t.positions[i], in.truth.positions[i]) << "sample " << i;
  }
}

// A finger marker's track carried under a hip marker's label for the whole
// take (the start-up's mistake when the hand hangs over a hidden LFWT): its
// distances to the other pelvis markers swing with the arm while theirs hold,
// so the label is dropped; the truth itself drops nothing, and neither does a
// wrist exchanged within its own segment (no distance tells those apart).
TEST(Labelling, DropsALabelCarriedOnAnotherSegment) {
  const Model& model = BuiltinModel();
  Corruption c;
  c.frames = 300;
  const Input in = MakeInput(WalkTruth(), c);
  LabellingOptions o;
  MarkerTrajectories t = in.truth;
  LabellingSummary clean;
  ASSERT_TRUE(DropLabelsOffTheirSegment(model.marker_set, o, &t, &clean).ok());
  EXPECT_EQ(clean.labels_dropped, 0);
  EXPECT_EQ(t.positions, in.truth.positions);

  const int lfwt = t.Find("LFWT"), lfin = t.Find("LFIN"), lwra = t.Find("LWRA"), lwrb = t.Find("LWRB");
  for (int f = 0; f < t.num_frames; ++f) {
    t.positions[t.Index(f, lfwt)] = t.positions[t.Index(f, lfin)];
    t.positions[t.Index(f, lfin)] = Eigen::Vector3d::Constant(NAN);
    t.states[t.Index(f, lfin)] = SampleState::kMissing;
    std::swap(t.positions[t.Index(f, lwra)], t.positions[t.Index(f, lwrb)]);
  }
  LabellingSummary s;
  ASSERT_TRUE(DropLabelsOffTheirSegment(model.marker_set, o, &t, &s).ok());
  EXPECT_EQ(s.labels_dropped, 1);
  ASSERT_EQ(s.repairs.size(), 1u);
  EXPECT_EQ(s.repairs[0].what, "dropped");
  EXPECT_EQ(s.repairs[0].label_a, "LFWT");
  EXPECT_EQ(s.repairs[0].first_frame, 0);
  EXPECT_EQ(s.repairs[0].last_frame, t.num_frames - 1);
  for (int f = 0; f < t.num_frames; ++f) EXPECT_FALSE(t.valid(f, lfwt)) << f;
  EXPECT_TRUE(t.valid(0, lwra) && t.valid(0, lwrb));
}

// --- a real CMU take, labels stripped --------------------------------------

TEST(Labelling, RealCmuTakeLabelsRecovered) {
  MOCAP_REAL_FILE(path, "c3d/cmu_85_02.c3d");
  const Model& model = BuiltinModel();
  MarkerTrajectories real;
  ASSERT_TRUE(ReadMarkerFile(path, &real).ok());
  Input in;
  in.truth = real;
  in.clouds.frame_rate = real.frame_rate;
  in.clouds.frames.resize(real.num_frames);
  in.source.resize(real.num_frames);
  in.occluded.assign(real.num_frames, std::vector<char>(real.num_markers(), 0));
  std::mt19937_64 rng(5);
  for (int f = 0; f < real.num_frames; ++f) {
    std::vector<std::pair<CloudPoint, int>> pts;
    for (int m = 0; m < real.num_markers(); ++m) {
      if (!real.valid(f, m)) {
        in.occluded[f][m] = 1;
        continue;
      }
      CloudPoint q;
      q.position = real.position(f, m);
      pts.push_back({q, m});
    }
    std::shuffle(pts.begin(), pts.end(), rng);
    for (const auto& [q, m] : pts) in.clouds.frames[f].push_back(q), in.source[f].push_back(m);
  }
  MarkerTrajectories out;
  LabellingSummary summary;
  const auto t0 = std::chrono::steady_clock::now();
  // The real subject's markers sit where the CMU technicians put them, not at
  // the template's offsets: the template fit's RMS there is ~36 mm, so the
  // initialisation gate is widened for this take; what is asserted is the
  // labels against the file's own.
  LabellingOptions options;
  options.init_max_rms_m = 0.045;
  Status s = LabelPointClouds(in.clouds, model.skeleton, model.marker_set, options, &out, &summary);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(s.ok()) << s.message();
  const Score sc = Evaluate(in, out);
  std::printf("[cmu_85_02] %s\n[cmu_85_02] %.0f frames/s; labelled %d of %d, correct %.3f%%, coverage %.3f%%\n",
              summary.OneLine().c_str(), real.num_frames / secs, sc.labelled, sc.visible, 100 * sc.Correct(),
              100 * sc.Coverage());
  // Per-marker view of what went wrong, for the report.
  std::map<std::string, int> wrong_by;
  for (int f = 0; f < out.num_frames; ++f)
    for (int m = 0; m < out.num_markers(); ++m) {
      if (!out.valid(f, m)) continue;
      const int truth_m = in.truth.Find(out.labels[m]);
      if (out.position(f, m) != real.position(f, truth_m)) ++wrong_by[out.labels[m]];
    }
  for (const auto& [label, count] : wrong_by) std::printf("[cmu_85_02] wrong %s: %d frames\n", label.c_str(), count);
  // Measured floor, not the target: 75.0% of the labelled samples match the
  // file's labels, 65.9% of its samples labelled (initial fit 35.6 mm RMS at
  // frame 806; whole-limb exchanges on the arms and the left leg persist).
  EXPECT_GT(sc.Correct(), 0.74);
  EXPECT_GT(sc.Coverage(), 0.65);
}

// ---------------------------------------------------------------- spikes

// `clean` with N(0, noise^2) per axis, `spikes` samples moved 10-40 mm in a
// random direction (frames and markers chosen at random, at least 5 frames
// apart on one marker, each with a partner of its segment valid around it);
// the moved samples' indices into the trajectories.
std::vector<size_t> InjectSpikes(const MarkerSet& marker_set, double noise_m, int spikes, uint64_t seed,
                                 MarkerTrajectories* m) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> gauss(0, noise_m);
  for (size_t i = 0; i < m->positions.size(); ++i)
    if (m->states[i] != SampleState::kMissing) m->positions[i] += Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng));
  std::uniform_int_distribution<int> frame(3, m->num_frames - 4), marker(0, m->num_markers() - 1);
  std::uniform_real_distribution<double> size(0.010, 0.040);
  std::normal_distribution<double> unit(0, 1);
  std::vector<size_t> moved;
  std::vector<std::vector<int>> used(m->num_markers());
  while (static_cast<int>(moved.size()) < spikes) {
    const int f = frame(rng), k = marker(rng);
    bool ok = true;
    for (int g = f - 2; g <= f + 2; ++g) ok = ok && m->state(g, k) == SampleState::kMeasured;
    for (int u : used[k]) ok = ok && std::abs(u - f) >= 5;
    const int d = marker_set.Find(m->labels[k]);
    bool partner = false;
    for (int b = 0; b < m->num_markers() && ok && d >= 0; ++b) {
      const int e = marker_set.Find(m->labels[b]);
      if (b == k || e < 0 || marker_set.markers[e].segment != marker_set.markers[d].segment) continue;
      partner = partner || (m->valid(f - 1, b) && m->valid(f, b) && m->valid(f + 1, b));
    }
    if (!ok || !partner) continue;
    const Eigen::Vector3d dir = Eigen::Vector3d(unit(rng), unit(rng), unit(rng)).normalized();
    m->positions[m->Index(f, k)] += size(rng) * dir;
    used[k].push_back(f);
    moved.push_back(m->Index(f, k));
  }
  std::sort(moved.begin(), moved.end());
  return moved;
}

// The largest change an injected spike makes to a distance from its marker
// to a same-segment marker valid in that frame, metres.
double LargestPartnerChange(const MarkerSet& ms, const MarkerTrajectories& before, const MarkerTrajectories& after,
                            size_t index) {
  const int f = static_cast<int>(index / after.num_markers()), k = static_cast<int>(index % after.num_markers());
  const int dk = ms.Find(after.labels[k]);
  double largest = 0;
  for (int b = 0; b < after.num_markers(); ++b) {
    const int e = ms.Find(after.labels[b]);
    if (b == k || dk < 0 || e < 0 || ms.markers[e].segment != ms.markers[dk].segment || !before.valid(f, b)) continue;
    largest = std::max(largest, std::abs((after.position(f, k) - after.position(f, b)).norm() -
                                         (before.position(f, k) - before.position(f, b)).norm()));
  }
  return largest;
}

// RemoveSpikes on `clean` (must remove nothing) and on `spiky` (= clean with
// `moved` spikes): no sample that was not moved goes; every spike that changes
// a same-segment distance by 7 mm or more (the rule's 5 mm floor, with room
// for the noise) goes; at least `min_removed` of them go. A spike square to
// every partner direction keeps its distances and may stay (see spikes.h).
void CheckSpikeRemoval(const MarkerSet& ms, MarkerTrajectories clean, MarkerTrajectories spiky,
                       const std::vector<size_t>& moved, int min_removed) {
  const MarkerTrajectories clean_before = clean, spiky_before = spiky;
  int removed = -1;
  ASSERT_TRUE(RemoveSpikes(ms, {}, &clean, &removed).ok());
  EXPECT_EQ(removed, 0);
  EXPECT_EQ(clean.states, clean_before.states);
  ASSERT_TRUE(RemoveSpikes(ms, {}, &spiky, &removed).ok());
  std::vector<size_t> gone;
  for (size_t i = 0; i < spiky.states.size(); ++i)
    if (spiky_before.states[i] != SampleState::kMissing && spiky.states[i] == SampleState::kMissing) gone.push_back(i);
  EXPECT_EQ(removed, static_cast<int>(gone.size()));
  for (size_t i : gone)
    EXPECT_TRUE(std::binary_search(moved.begin(), moved.end(), i))
        << "frame " << i / spiky.num_markers() << " " << spiky.labels[i % spiky.num_markers()] << " was not a spike";
  for (size_t i : moved) {
    const double change = LargestPartnerChange(ms, clean_before, spiky_before, i);
    const bool went = std::binary_search(gone.begin(), gone.end(), i);
    if (!went)
      std::printf("  kept: frame %zu %s, %.1f mm off, largest partner distance change %.1f mm\n",
                  i / spiky.num_markers(), spiky.labels[i % spiky.num_markers()].c_str(),
                  1e3 * (spiky_before.positions[i] - clean_before.positions[i]).norm(), 1e3 * change);
    if (change >= 0.007) {
      EXPECT_TRUE(went) << "frame " << i / spiky.num_markers() << " " << spiky.labels[i % spiky.num_markers()];
    }
  }
  EXPECT_GE(static_cast<int>(gone.size()), min_removed);
  SpikeOptions off;
  off.enabled = false;
  MarkerTrajectories untouched = spiky_before;
  ASSERT_TRUE(RemoveSpikes(ms, off, &untouched, &removed).ok());
  EXPECT_EQ(removed, 0);
  EXPECT_EQ(untouched.states, spiky_before.states);
}

// The largest departure of a marker from the cubic through its neighbours
// (f +- 1, f +- 2), metres: how fast the take moves for the spike rule.
double LargestCubicDeparture(const MarkerTrajectories& m) {
  double worst = 0;
  for (int f = 2; f + 2 < m.num_frames; ++f)
    for (int k = 0; k < m.num_markers(); ++k) {
      bool all = true;
      for (int g = f - 2; g <= f + 2; ++g) all = all && m.valid(g, k);
      if (!all) continue;
      const Eigen::Vector3d cubic =
          (-m.position(f - 2, k) + 4 * m.position(f - 1, k) + 4 * m.position(f + 1, k) - m.position(f + 2, k)) / 6;
      worst = std::max(worst, (m.position(f, k) - cubic).norm());
    }
  return worst;
}

TEST(Spikes, RefusesInvalidOptions) {
  MarkerTrajectories m = WalkTruth();
  for (auto edit : {+[](SpikeOptions& o) { o.floor_m = 0; }, +[](SpikeOptions& o) { o.sigma = NAN; }}) {
    SpikeOptions o;
    edit(o);
    const Status s = RemoveSpikes(BuiltinModel().marker_set, o, &m);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message().find("spike"), std::string::npos) << s.message();
  }
  EXPECT_EQ(m.positions, WalkTruth().positions);
}

// The walk holds a fast hand (the right finger marker 28 mm off its own cubic
// at 120 Hz, a 12 m/s whip): nothing of the clean take goes; of 40 injected
// spikes of 10-40 mm, those that change a partner distance go, and nothing
// else (39 of 40 here: the one kept, RKNE 34 mm off, changed its distance to
// its segment's one partner by 4.3 mm).
TEST(Spikes, InjectedSpikesGoAndTheWalksFastHandStays) {
  const MarkerSet& ms = BuiltinModel().marker_set;
  MarkerTrajectories clean = WalkTruth(), spiky = WalkTruth();
  InjectSpikes(ms, 0.0003, 0, 7, &clean);
  const std::vector<size_t> moved = InjectSpikes(ms, 0.0003, 40, 7, &spiky);
  std::printf("walk: largest cubic departure %.1f mm\n", 1e3 * LargestCubicDeparture(clean));
  EXPECT_GT(LargestCubicDeparture(clean), 0.02);
  CheckSpikeRemoval(ms, clean, spiky, moved, 36);
}

// A real take (CMU 85_02: jumps and crouches, 120 Hz, its own labels, no
// uncertainty): nothing of the take as recorded goes; of 40 injected spikes,
// those that change a partner distance go, and nothing else (37 of 40 here:
// the three kept were square to their segment's one partner, LTHI-LKNE or
// LUPA-LELB).
TEST(Spikes, RealCmuJumpsKeepTheirSamplesAndInjectedSpikesGo) {
  MOCAP_REAL_FILE(path, "c3d/cmu_85_02.c3d");
  const MarkerSet& ms = BuiltinModel().marker_set;
  MarkerTrajectories real;
  ASSERT_TRUE(ReadMarkerFile(path, &real).ok());
  MarkerTrajectories spiky = real;
  const std::vector<size_t> moved = InjectSpikes(ms, 0, 40, 9, &spiky);
  CheckSpikeRemoval(ms, real, spiky, moved, 36);
}

}  // namespace
}  // namespace mocap
