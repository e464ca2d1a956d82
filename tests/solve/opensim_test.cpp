#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <string>
#include <vector>

#include "data/io.h"
#include "data/mot.h"
#include "data/osim.h"
#include "data/trc.h"
#include "solve/opensim_ik.h"
#include "tests/support/test_paths.h"

namespace mocap {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

struct Shared {
  OsimModel model;
  OsimIkSetup setup;
  MarkerTrajectories markers;
  TrcInfo info;
  MotTable reference, alternative;
};

// Loads the gait2354 case (tests/data/real); false (test failed) when absent.
bool LoadShared(Shared* s) {
  const std::string dir = ::mocap::testing::RealFile("opensim_gait2354_subject01");
  if (dir.empty()) return false;
  EXPECT_TRUE(ReadOsimModel(dir + "/subject01_simbody.osim", &s->model).ok());
  EXPECT_TRUE(ReadOsimIkSetup(dir + "/subject01_Setup_IK.xml", &s->setup).ok());
  EXPECT_TRUE(ReadTrc(dir + "/subject01_walk1.trc", &s->markers, &s->info).ok());
  EXPECT_TRUE(ReadMot(dir + "/expected/subject01_walk1_ik.mot", &s->reference).ok());
  EXPECT_TRUE(ReadMot(dir + "/expected/alt_subject01_walk1_ik_tutorialcopy.mot", &s->alternative).ok());
  return true;
}

std::vector<double> ReferenceQ(const OsimModel& model, const MotTable& mot, int row) {
  std::vector<double> q(model.coordinates.size());
  for (size_t c = 0; c < q.size(); ++c) {
    const int col = mot.Find(model.coordinates[c].name);
    q[c] = mot.at(row, col) * (model.coordinates[c].rotational ? kDeg : 1.0);
  }
  return q;
}

// OpenSim's IK objective: sum w_m |e_m|^2 + sum w_c (q_c - ref)^2.
double Objective(const OsimModel& model, const OpenSimIkTasks& tasks, const MarkerTrajectories& markers, int frame,
                 const std::vector<double>& q) {
  const auto p = OsimMarkerPositions(model, q);
  double cost = 0;
  for (const auto& t : tasks.markers)
    if (markers.valid(frame, t.data_marker))
      cost += t.weight * (p[t.model_marker] - markers.position(frame, t.data_marker)).squaredNorm();
  for (const auto& t : tasks.coordinates) cost += t.weight * std::pow(q[t.coordinate] - t.value, 2);
  return cost;
}

TEST(OpenSimIk, RefusesInvalidOptionsAndInputs) {
  OpenSimIkOptions o;
  std::string why;
  EXPECT_TRUE(o.IsValid(&why));
  o.max_iterations = 0;
  EXPECT_FALSE(o.IsValid(&why));
  o = OpenSimIkOptions();
  o.function_tolerance = -1;
  EXPECT_FALSE(o.IsValid(&why));
  Shared s;
  if (!LoadShared(&s)) FAIL() << "in-repo tests/data/real/opensim_gait2354_subject01 missing";
  OpenSimIkTasks tasks;
  OsimIkSetup bad = s.setup;
  bad.coordinate_tasks.push_back({"no_such_coordinate", true, 1.0, "default_value", 0.0});
  EXPECT_FALSE(ResolveOpenSimIkTasks(s.model, bad, s.markers, &tasks).ok());
  bad = s.setup;
  for (auto& t : bad.marker_tasks) t.apply = false;
  EXPECT_FALSE(ResolveOpenSimIkTasks(s.model, bad, s.markers, &tasks).ok());
  ASSERT_TRUE(ResolveOpenSimIkTasks(s.model, s.setup, s.markers, &tasks).ok());
  std::vector<OpenSimIkFrame> frames;
  EXPECT_FALSE(SolveOpenSimIk(s.model, tasks, s.markers, 5, 4, OpenSimIkOptions(), &frames).ok());
  EXPECT_FALSE(SolveOpenSimIk(s.model, tasks, s.markers, 0, s.markers.num_frames, OpenSimIkOptions(), &frames).ok());
}

TEST(OpenSimIk, AnalyticJacobianMatchesFiniteDifferences) {
  Shared s;
  if (!LoadShared(&s)) FAIL() << "in-repo tests/data/real/opensim_gait2354_subject01 missing";
  const std::vector<double> q = ReferenceQ(s.model, s.reference, 10);
  std::vector<Eigen::Vector3d> pos;
  Eigen::MatrixXd jac;
  OsimMarkerJacobian(s.model, q, &pos, &jac);
  const auto fk = OsimMarkerPositions(s.model, q);
  for (size_t m = 0; m < fk.size(); ++m) EXPECT_LT((fk[m] - pos[m]).norm(), 1e-12);
  double worst = 0, largest = 0;
  for (size_t c = 0; c < q.size(); ++c) {
    const double h = 1e-6;
    std::vector<double> a = q, b = q;
    a[c] += h;
    b[c] -= h;
    const auto pa = OsimMarkerPositions(s.model, a), pb = OsimMarkerPositions(s.model, b);
    for (size_t m = 0; m < pa.size(); ++m) {
      const Eigen::Vector3d num = (pa[m] - pb[m]) / (2 * h);
      worst = std::max(worst, (num - jac.block<3, 1>(3 * m, c)).norm());
      largest = std::max(largest, num.norm());
    }
  }
  EXPECT_GT(largest, 0.5);
  EXPECT_LT(worst, 1e-7);
}

// Markers made by our FK at OpenSim's solution: IK must give that pose back.
TEST(OpenSimIk, RecoversSyntheticPoses) {
  Shared s;
  if (!LoadShared(&s)) FAIL() << "in-repo tests/data/real/opensim_gait2354_subject01 missing";
  OsimIkSetup setup = s.setup;
  setup.coordinate_tasks.clear();
  MarkerTrajectories synth;
  synth.frame_rate = 60;
  const int rows = 12;
  synth.Resize(rows, static_cast<int>(s.model.markers.size()));
  for (size_t m = 0; m < s.model.markers.size(); ++m) synth.labels[m] = s.model.markers[m].name;
  synth.Resize(rows, static_cast<int>(s.model.markers.size()));
  for (int r = 0; r < rows; ++r) {
    const auto p = OsimMarkerPositions(s.model, ReferenceQ(s.model, s.reference, r * 6));
    for (size_t m = 0; m < p.size(); ++m) {
      synth.positions[synth.Index(r, static_cast<int>(m))] = p[m];
      synth.states[synth.Index(r, static_cast<int>(m))] = SampleState::kMeasured;
    }
  }
  OpenSimIkTasks tasks;
  ASSERT_TRUE(ResolveOpenSimIkTasks(s.model, setup, synth, &tasks).ok());
  std::vector<OpenSimIkFrame> frames;
  OpenSimIkSummary summary;
  ASSERT_TRUE(SolveOpenSimIk(s.model, tasks, synth, 0, rows - 1, OpenSimIkOptions(), &frames, &summary).ok());
  double worst = 0;
  for (int r = 0; r < rows; ++r) {
    const auto truth = ReferenceQ(s.model, s.reference, r * 6);
    for (size_t c = 0; c < truth.size(); ++c) worst = std::max(worst, std::abs(frames[r].q[c] - truth[c]));
  }
  std::printf("synthetic: %s; worst coordinate error %.3g\n", summary.OneLine().c_str(), worst);
  EXPECT_LT(summary.worst_rms, 1e-6);
  EXPECT_LT(worst, 1e-4);
}

// The acceptance case: OpenSim's own result for subject01 walk1.
TEST(OpenSimIk, ReproducesOpenSimGait2354Walk) {
  Shared s;
  if (!LoadShared(&s)) FAIL() << "in-repo tests/data/real/opensim_gait2354_subject01 missing";
  OpenSimIkTasks tasks;
  ASSERT_TRUE(ResolveOpenSimIkTasks(s.model, s.setup, s.markers, &tasks).ok());
  int first = 0, last = 0;
  ASSERT_TRUE(OpenSimFrameRange(s.markers, s.info.first_time, s.setup.time_start, s.setup.time_end, &first, &last));
  ASSERT_EQ(last - first + 1, s.reference.num_rows());
  std::vector<OpenSimIkFrame> frames;
  OpenSimIkSummary summary;
  ASSERT_TRUE(SolveOpenSimIk(s.model, tasks, s.markers, first, last, OpenSimIkOptions(), &frames, &summary).ok());
  std::printf("ours: %s\n", summary.OneLine().c_str());
  // Tolerance per coordinate: the spread between the two OpenSim solutions
  // (MANIFEST), at most 1.5 deg for sagittal hip/knee/ankle and 3 mm for the
  // pelvis translations; 0.01 deg where the two agree exactly (mtp).
  auto tolerance = [](const OsimCoordinate& c, double spread) {
    const std::string& n = c.name;
    double t = std::max(spread, c.rotational ? 0.01 : 1e-5);
    if (n.rfind("hip_flexion", 0) == 0 || n.rfind("knee_angle", 0) == 0 || n.rfind("ankle_angle", 0) == 0)
      t = std::min(t, 1.5);
    if (n == "pelvis_tx" || n == "pelvis_ty" || n == "pelvis_tz") t = 0.003;
    return t;
  };
  double ours_sum = 0, theirs_sum = 0, worst_rms_excess = -1, ours_cost_sum = 0, theirs_cost_sum = 0;
  for (size_t c = 0; c < s.model.coordinates.size(); ++c) {
    const OsimCoordinate& coord = s.model.coordinates[c];
    const double unit = coord.rotational ? 1.0 / kDeg : 1.0;
    double worst = 0, spread = 0;
    for (int r = 0; r < s.reference.num_rows(); ++r) {
      worst = std::max(worst, std::abs(frames[r].q[c] * unit - s.reference.at(r, static_cast<int>(c))));
      spread =
          std::max(spread, std::abs(s.alternative.at(r, static_cast<int>(c)) - s.reference.at(r, static_cast<int>(c))));
    }
    std::printf("  %-18s max |ours - OpenSim| %8.4f %s (OpenSim vs OpenSim %8.4f)\n", coord.name.c_str(), worst,
                coord.rotational ? "deg" : "m  ", spread);
    EXPECT_LE(worst, tolerance(coord, spread)) << coord.name;
  }
  for (int r = 0; r < s.reference.num_rows(); ++r) {
    OpenSimIkFrame theirs;
    OpenSimMarkerErrors(s.model, tasks, s.markers, frames[r].frame, ReferenceQ(s.model, s.reference, r), &theirs);
    // We minimise OpenSim's weighted objective: ours must not be above its own.
    const double ours_cost = Objective(s.model, tasks, s.markers, frames[r].frame, frames[r].q);
    const double theirs_cost =
        Objective(s.model, tasks, s.markers, frames[r].frame, ReferenceQ(s.model, s.reference, r));
    EXPECT_LE(ours_cost, theirs_cost * (1 + 1e-9)) << "row " << r;
    // Unweighted RMS (what OpenSim reports): the same to 0.01 mm.
    EXPECT_LE(frames[r].marker_rms, theirs.marker_rms + 1e-5) << "row " << r;
    worst_rms_excess = std::max(worst_rms_excess, frames[r].marker_rms - theirs.marker_rms);
    ours_cost_sum += ours_cost;
    theirs_cost_sum += theirs_cost;
    ours_sum += frames[r].marker_rms;
    theirs_sum += theirs.marker_rms;
  }
  std::printf("marker RMS mean: ours %.2f mm, OpenSim's (our FK of its coordinates) %.2f mm\n",
              1e3 * ours_sum / frames.size(), 1e3 * theirs_sum / frames.size());
  std::printf("worst per-frame RMS excess over OpenSim's %.4f mm; weighted objective sum ours %.6g, OpenSim's %.6g\n",
              1e3 * worst_rms_excess, ours_cost_sum, theirs_cost_sum);
}

// A 3.x setup (Version 30000, the task set in its own file, constraint_weight
// Inf) of the same case: the model has no constraints, so the same answer.
TEST(OpenSimIk, OpenSim3SetupWithInfinityGivesTheSameMotion) {
  Shared s;
  if (!LoadShared(&s)) FAIL() << "in-repo tests/data/real/opensim_gait2354_subject01 missing";
  const std::string src = ::mocap::testing::RealFile("opensim_gait2354_subject01/subject01_Setup_IK.xml");
  std::string text;
  ASSERT_TRUE(ReadFileText(src, &text).ok());
  const size_t a = text.find("<IKTaskSet"), b = text.find("</IKTaskSet>");
  ASSERT_TRUE(a != std::string::npos && b != std::string::npos);
  const size_t end = b + std::string("</IKTaskSet>").size();
  const std::string dir = ::mocap::testing::TempDir();
  ::mocap::testing::WriteBytes(dir + "/subject01_IK_Tasks.xml",
                               "<?xml version=\"1.0\" encoding=\"UTF-8\" ?>\n"
                               "<OpenSimDocument Version=\"30000\">\n" +
                                   text.substr(a, end - a) + "\n</OpenSimDocument>\n");
  std::string setup3 = text.substr(0, a) + "<IKTaskSet file=\"subject01_IK_Tasks.xml\"/>" + text.substr(end);
  const std::string cw = "<constraint_weight>20</constraint_weight>";
  ASSERT_NE(setup3.find(cw), std::string::npos);
  setup3.replace(setup3.find(cw), cw.size(), "<constraint_weight>Inf</constraint_weight>");
  ASSERT_NE(setup3.find("Version=\"30000\""), std::string::npos);
  ::mocap::testing::WriteBytes(dir + "/subject01_Setup_IK_3x.xml", setup3);
  OsimIkSetup setup;
  const Status read = ReadOsimIkSetup(dir + "/subject01_Setup_IK_3x.xml", &setup);
  ASSERT_TRUE(read.ok()) << read.message();
  EXPECT_TRUE(std::isinf(setup.constraint_weight));
  ASSERT_EQ(setup.marker_tasks.size(), s.setup.marker_tasks.size());
  ASSERT_EQ(setup.coordinate_tasks.size(), s.setup.coordinate_tasks.size());
  for (size_t i = 0; i < setup.marker_tasks.size(); ++i) {
    EXPECT_EQ(setup.marker_tasks[i].name, s.setup.marker_tasks[i].name);
    EXPECT_EQ(setup.marker_tasks[i].weight, s.setup.marker_tasks[i].weight);
  }
  int first = 0, last = 0;
  ASSERT_TRUE(OpenSimFrameRange(s.markers, s.info.first_time, setup.time_start, setup.time_end, &first, &last));
  std::vector<OpenSimIkFrame> ours3, ours4;
  for (auto [st, out] : {std::pair{&setup, &ours3}, std::pair{&s.setup, &ours4}}) {
    OpenSimIkTasks tasks;
    ASSERT_TRUE(ResolveOpenSimIkTasks(s.model, *st, s.markers, &tasks).ok());
    ASSERT_TRUE(SolveOpenSimIk(s.model, tasks, s.markers, first, last, OpenSimIkOptions(), out).ok());
  }
  ASSERT_EQ(ours3.size(), ours4.size());
  ASSERT_EQ(static_cast<int>(ours3.size()), s.reference.num_rows());
  double worst = 0;
  for (size_t r = 0; r < ours3.size(); ++r)
    for (size_t c = 0; c < ours3[r].q.size(); ++c) worst = std::max(worst, std::abs(ours3[r].q[c] - ours4[r].q[c]));
  EXPECT_EQ(worst, 0.0);
}

// One body on a CustomJoint: rotation q about Z, then translation d along X,
// with the coupler d = 2 (0.5 q + 0.1) = q + 0.2; markers (1,0,0) and (0,1,0).
constexpr char kCoupledModel[] =
    "<?xml version=\"1.0\"?><OpenSimDocument Version=\"40000\"><Model name=\"coupled\"><Ground name=\"ground\"/>"
    "<BodySet><objects><Body name=\"b\"/></objects></BodySet><JointSet><objects>"
    "<CustomJoint name=\"j\"><socket_parent_frame>/ground</socket_parent_frame>"
    "<socket_child_frame>/bodyset/b</socket_child_frame><coordinates>"
    "<Coordinate name=\"q\"><range>-Inf Inf</range><clamped>true</clamped></Coordinate>"
    "<Coordinate name=\"d\"><range>-1 1</range></Coordinate></coordinates><SpatialTransform>"
    "<TransformAxis name=\"rotation1\"><coordinates>q</coordinates><axis>0 0 1</axis>"
    "<LinearFunction name=\"function\"><coefficients>1 0</coefficients></LinearFunction></TransformAxis>"
    "<TransformAxis name=\"translation1\"><coordinates>d</coordinates><axis>1 0 0</axis>"
    "<LinearFunction name=\"function\"><coefficients>1 0</coefficients></LinearFunction></TransformAxis>"
    "</SpatialTransform></CustomJoint></objects></JointSet>"
    "<ConstraintSet><objects><CoordinateCouplerConstraint name=\"k\"><isEnforced>true</isEnforced>"
    "<coupled_coordinates_function><LinearFunction name=\"function\"><coefficients>0.5 0.1</coefficients>"
    "</LinearFunction></coupled_coordinates_function><independent_coordinate_names>q</independent_coordinate_names>"
    "<dependent_coordinate_name>d</dependent_coordinate_name><scale_factor>2</scale_factor>"
    "</CoordinateCouplerConstraint></objects></ConstraintSet><MarkerSet><objects>"
    "<Marker name=\"m1\"><socket_parent_frame>/bodyset/b</socket_parent_frame><location>1 0 0</location></Marker>"
    "<Marker name=\"m2\"><socket_parent_frame>/bodyset/b</socket_parent_frame><location>0 1 0</location></Marker>"
    "</objects></MarkerSet></Model></OpenSimDocument>";

TEST(OpenSimIk, ConstraintWeightInfinityEnforcesCouplersExactlyAndFiniteIsAPenalty) {
  OsimModel model;
  ASSERT_TRUE(ParseOsimModel("coupled.osim", kCoupledModel, &model).ok());
  ASSERT_EQ(model.couplers.size(), 1u);
  // Markers from q = 0.3, d = 0.7: off the coupler (which wants d = 0.5).
  MarkerTrajectories markers;
  markers.frame_rate = 60;
  markers.labels = {"m1", "m2"};
  markers.Resize(1, 2);
  const auto truth = OsimMarkerPositions(model, {0.3, 0.7});
  for (int m = 0; m < 2; ++m) {
    markers.positions[markers.Index(0, m)] = truth[m];
    markers.states[markers.Index(0, m)] = SampleState::kMeasured;
  }
  OsimIkSetup setup;
  setup.marker_tasks = {{"m1", true, 1.0}, {"m2", true, 1.0}};
  auto solve = [&](double weight) {
    setup.constraint_weight = weight;
    OpenSimIkTasks tasks;
    EXPECT_TRUE(ResolveOpenSimIkTasks(model, setup, markers, &tasks).ok());
    std::vector<OpenSimIkFrame> frames;
    EXPECT_TRUE(SolveOpenSimIk(model, tasks, markers, 0, 0, OpenSimIkOptions(), &frames).ok());
    return frames.at(0);
  };
  // The marker cost along the coupler, E(q) = sum |p_m(q, q + 0.2) - x_m|^2.
  auto along = [&](double q) {
    const auto p = OsimMarkerPositions(model, {q, q + 0.2});
    return (p[0] - truth[0]).squaredNorm() + (p[1] - truth[1]).squaredNorm();
  };
  const OpenSimIkFrame exact = solve(std::numeric_limits<double>::infinity());
  EXPECT_NEAR(exact.q[1], exact.q[0] + 0.2, 1e-14);
  // The minimum of E along the coupler by golden-section search on [0, 1].
  double lo = 0.0, hi = 1.0;
  const double g = (std::sqrt(5.0) - 1) / 2;
  for (int i = 0; i < 100; ++i) {
    const double a = hi - g * (hi - lo), b = lo + g * (hi - lo);
    (along(a) < along(b) ? hi : lo) = along(a) < along(b) ? b : a;
  }
  EXPECT_NEAR(exact.q[0], 0.5 * (lo + hi), 1e-6);
  EXPECT_GT(exact.marker_rms, 0.05);  // the markers cannot be met on the coupler
  // A tiny weight barely holds the coupler: the markers' own pose comes back.
  const OpenSimIkFrame loose = solve(1e-10);
  EXPECT_NEAR(loose.q[0], 0.3, 1e-6);
  EXPECT_NEAR(loose.q[1], 0.7, 1e-6);
  // A large one nears the exact answer; the penalty's error falls as 1 / w.
  const OpenSimIkFrame stiff = solve(1e6), stiffer = solve(1e8);
  const double err6 = std::abs(stiff.q[1] - stiff.q[0] - 0.2), err8 = std::abs(stiffer.q[1] - stiffer.q[0] - 0.2);
  EXPECT_GT(err6, 0.0);
  EXPECT_LT(err6, 1e-5);
  EXPECT_NEAR(err8 / err6, 0.01, 0.002);
  EXPECT_NEAR(stiffer.q[0], exact.q[0], 1e-6);
  std::printf("coupler: exact q %.6f d %.6f RMS %.2f mm; w 1e6 error %.3g, 1e8 %.3g; w 1e-10 q %.6f d %.6f\n",
              exact.q[0], exact.q[1], 1e3 * exact.marker_rms, err6, err8, loose.q[0], loose.q[1]);
  // The analytic Jacobian with the coupler eliminated or penalised equals
  // Ceres' numeric one: both solves agree.
  OpenSimIkOptions numeric;
  numeric.jacobian = OpenSimIkOptions::Jacobian::kNumeric;
  for (double w : {std::numeric_limits<double>::infinity(), 1e2}) {
    setup.constraint_weight = w;
    OpenSimIkTasks tasks;
    ASSERT_TRUE(ResolveOpenSimIkTasks(model, setup, markers, &tasks).ok());
    std::vector<OpenSimIkFrame> a, n;
    ASSERT_TRUE(SolveOpenSimIk(model, tasks, markers, 0, 0, OpenSimIkOptions(), &a).ok());
    ASSERT_TRUE(SolveOpenSimIk(model, tasks, markers, 0, 0, numeric, &n).ok());
    EXPECT_NEAR(a[0].q[0], n[0].q[0], 1e-7) << w;
    EXPECT_NEAR(a[0].q[1], n[0].q[1], 1e-7) << w;
  }
  OpenSimIkTasks tasks;
  ASSERT_TRUE(ResolveOpenSimIkTasks(model, setup, markers, &tasks).ok());
  tasks.constraint_weight = -1;
  std::vector<OpenSimIkFrame> frames;
  EXPECT_FALSE(SolveOpenSimIk(model, tasks, markers, 0, 0, OpenSimIkOptions(), &frames).ok());
}

}  // namespace
}  // namespace mocap
