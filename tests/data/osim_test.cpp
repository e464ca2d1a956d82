#include "data/osim.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "data/mot.h"
#include "data/trc.h"
#include "tests/support/test_paths.h"

namespace mocap {
namespace {

constexpr double kPi = 3.14159265358979323846;

// A minimal OpenSim 4 model: ground -> `joint_xml` -> body "b", one marker on b.
std::string TinyModel(const std::string& joint_xml, const std::string& extra = "",
                      const std::string& version = "40000") {
  return "<?xml version=\"1.0\"?><OpenSimDocument Version=\"" + version +
         "\"><Model name=\"tiny\"><Ground name=\"ground\"/>"
         "<BodySet><objects><Body name=\"b\"/></objects></BodySet>"
         "<JointSet><objects>" +
         joint_xml + "</objects></JointSet>" + extra +
         "<MarkerSet><objects><Marker name=\"m\"><socket_parent_frame>/bodyset/b</socket_parent_frame>"
         "<location>1 0 0</location></Marker></objects></MarkerSet></Model></OpenSimDocument>";
}

std::string Coord(const std::string& name, const std::string& def = "0") {
  return "<Coordinate name=\"" + name + "\"><default_value>" + def +
         "</default_value><range>-3 3</range><clamped>true</clamped><locked>false</locked></Coordinate>";
}

std::string Axis(const std::string& name, const std::string& coord, const std::string& axis, const std::string& fn) {
  return "<TransformAxis name=\"" + name + "\"><coordinates>" + coord + "</coordinates><axis>" + axis + "</axis>" + fn +
         "</TransformAxis>";
}
const std::string kLinear = "<LinearFunction name=\"function\"><coefficients>1 0</coefficients></LinearFunction>";
std::string ConstantFn(const std::string& v) {
  return "<Constant name=\"function\"><value>" + v + "</value></Constant>";
}

// A CustomJoint: rotation1 about Z by q, translation1 along X by Constant 0.5,
// parent offset frame at (0, 1, 0) rotated +90 degrees about X (body-fixed XYZ).
std::string CustomJointXml(const std::string& fn_r1 = kLinear) {
  return "<CustomJoint name=\"j\"><socket_parent_frame>g_off</socket_parent_frame>"
         "<socket_child_frame>b_off</socket_child_frame><coordinates>" +
         Coord("q") +
         "</coordinates><frames>"
         "<PhysicalOffsetFrame name=\"g_off\"><socket_parent>/ground</socket_parent>"
         "<translation>0 1 0</translation><orientation>1.5707963267948966 0 0</orientation></PhysicalOffsetFrame>"
         "<PhysicalOffsetFrame name=\"b_off\"><socket_parent>/bodyset/b</socket_parent>"
         "<translation>0 0 0</translation><orientation>0 0 0</orientation></PhysicalOffsetFrame>"
         "</frames><SpatialTransform>" +
         Axis("rotation1", "q", "0 0 1", fn_r1) + Axis("rotation2", "", "1 0 0", ConstantFn("0")) +
         Axis("rotation3", "", "0 1 0", ConstantFn("0")) + Axis("translation1", "", "1 0 0", ConstantFn("0.5")) +
         Axis("translation2", "", "0 1 0", ConstantFn("0")) + Axis("translation3", "", "0 0 1", ConstantFn("0")) +
         "</SpatialTransform></CustomJoint>";
}

Status Parse(const std::string& text, OsimModel* m) { return ParseOsimModel("tiny.osim", text, m); }

// A ConstraintSet with one CoordinateCouplerConstraint: dep = 2 (0.5 ind + 0.1).
std::string Coupler(const std::string& independent, const std::string& dependent, const std::string& enforced = "") {
  return "<ConstraintSet><objects><CoordinateCouplerConstraint name=\"k\">" + enforced +
         "<coupled_coordinates_function><LinearFunction name=\"function\"><coefficients>0.5 0.1</coefficients>"
         "</LinearFunction></coupled_coordinates_function><independent_coordinate_names>" +
         independent + "</independent_coordinate_names><dependent_coordinate_name>" + dependent +
         "</dependent_coordinate_name><scale_factor>2</scale_factor></CoordinateCouplerConstraint></objects>"
         "</ConstraintSet>";
}

// A CustomJoint of two coordinates: rotation1 about Z by q, translation1 along X by d.
std::string TwoCoordinateJointXml(const std::string& range = "-3 3") {
  return "<CustomJoint name=\"j\"><socket_parent_frame>/ground</socket_parent_frame>"
         "<socket_child_frame>/bodyset/b</socket_child_frame><coordinates>"
         "<Coordinate name=\"q\"><range>" +
         range +
         "</range><clamped>true</clamped></Coordinate>"
         "<Coordinate name=\"d\"><range>-1 1</range></Coordinate>"
         "</coordinates><SpatialTransform>" +
         Axis("rotation1", "q", "0 0 1", kLinear) + Axis("translation1", "d", "1 0 0", kLinear) +
         "</SpatialTransform></CustomJoint>";
}

// ------------------------------------------------------------ bad input first

TEST(OsimModel, RefusesBadDocuments) {
  OsimModel m;
  const std::string good = TinyModel(CustomJointXml());
  ASSERT_TRUE(Parse(good, &m).ok()) << Parse(good, &m).message();
  struct Case {
    std::string text, expect;
  } cases[] = {
      {good.substr(0, good.size() / 2), "XML"},
      {"<html/>", "not an OpenSim document"},
      {TinyModel(CustomJointXml(), "", "30000"), "Version 30000"},
      {TinyModel("<GimbalJointX name=\"j\"/>"), "unsupported joint type 'GimbalJointX'"},
      {TinyModel("<PinJoint name=\"j\"><socket_parent_frame>/ground</socket_parent_frame>"
                 "<socket_child_frame>/bodyset/nobody</socket_child_frame><coordinates>" +
                 Coord("q") + "</coordinates></PinJoint>"),
       "frame '/bodyset/nobody' does not exist"},
      {TinyModel(CustomJointXml("<GCVSpline name=\"function\"/>")), "unsupported function type 'GCVSpline'"},
      {TinyModel(
           CustomJointXml("<LinearFunction name=\"function\"><coefficients>nan 0</coefficients></LinearFunction>")),
       "non-finite"},
      {TinyModel(CustomJointXml(),
                 "<ConstraintSet><objects><CoordinateCouplerConstraint name=\"c\"/></objects></ConstraintSet>"),
       "needs one independent coordinate, has 0"},
      {TinyModel(CustomJointXml(), "<ConstraintSet><objects><WeldConstraint name=\"w\"/></objects></ConstraintSet>"),
       "constraint type 'WeldConstraint' is not supported"},
      {TinyModel(CustomJointXml(), Coupler("q", "q")), "coupled to itself"},
      {TinyModel(CustomJointXml(), Coupler("q", "nope")), "no coordinate 'nope'"},
      {TinyModel(
           CustomJointXml("<LinearFunction name=\"function\"><coefficients>Inf 0</coefficients></LinearFunction>")),
       "infinite number where a finite one is needed"},
      {TinyModel(CustomJointXml(
           "<LinearFunction name=\"function\"><coefficients>infinite 0</coefficients></LinearFunction>")),
       "not a number"},
      {TinyModel(CustomJointXml("<SimmSpline name=\"function\"><x>0 0 1</x><y>0 1 2</y></SimmSpline>")),
       "not strictly increasing"},
      {TinyModel("<WeldJoint name=\"j\"><socket_parent_frame>/ground</socket_parent_frame>"
                 "<socket_child_frame>/bodyset/b</socket_child_frame></WeldJoint>"
                 "<WeldJoint name=\"j2\"><socket_parent_frame>/ground</socket_parent_frame>"
                 "<socket_child_frame>/bodyset/b</socket_child_frame></WeldJoint>"),
       "child of two joints"},
      {TinyModel(""), "not connected to ground"},
  };
  for (const auto& c : cases) {
    const Status s = Parse(c.text, &m);
    EXPECT_FALSE(s.ok()) << c.expect;
    EXPECT_NE(s.message().find(c.expect), std::string::npos) << s.message();
    EXPECT_EQ(s.message().find('\n'), std::string::npos);
    EXPECT_EQ(s.message().rfind("tiny.osim: ", 0), 0u) << s.message();
  }
  EXPECT_FALSE(ReadOsimModel("/nonexistent/model.osim", &m).ok());
}

TEST(OsimIkSetup, RefusesBadSetups) {
  OsimIkSetup s;
  auto doc = [](const std::string& body) {
    return "<OpenSimDocument Version=\"30000\"><InverseKinematicsTool name=\"t\">" + body +
           "</InverseKinematicsTool></OpenSimDocument>";
  };
  const std::string good =
      doc("<IKTaskSet><objects><IKMarkerTask name=\"a\"><apply>true</apply><weight>2</weight>"
          "</IKMarkerTask></objects></IKTaskSet><time_range>0.4 1.6</time_range>");
  ASSERT_TRUE(ParseOsimIkSetup("s.xml", good, &s).ok());
  EXPECT_FALSE(ParseOsimIkSetup("s.xml", good.substr(0, 60), &s).ok());
  EXPECT_FALSE(ParseOsimIkSetup("s.xml", "<OpenSimDocument/>", &s).ok());
  EXPECT_FALSE(ParseOsimIkSetup("s.xml", doc("<time_range>2 1</time_range>"), &s).ok());
  EXPECT_FALSE(ParseOsimIkSetup("s.xml", doc("<time_range>nan 1</time_range>"), &s).ok());
  EXPECT_FALSE(ParseOsimIkSetup("s.xml",
                                doc("<IKTaskSet><objects><IKMarkerTask name=\"a\"><weight>-1</weight>"
                                    "</IKMarkerTask></objects></IKTaskSet>"),
                                &s)
                   .ok());
  const Status ff = ParseOsimIkSetup("s.xml",
                                     doc("<IKTaskSet><objects><IKCoordinateTask name=\"a\">"
                                         "<value_type>from_file</value_type></IKCoordinateTask></objects></IKTaskSet>"),
                                     &s);
  EXPECT_NE(ff.message().find("from_file is not supported"), std::string::npos) << ff.message();
  EXPECT_FALSE(
      ParseOsimIkSetup("s.xml", doc("<IKTaskSet><objects><IKFooTask name=\"a\"/></objects></IKTaskSet>"), &s).ok());
}

TEST(OsimModel, ReadsInfinityAndCouplers) {
  OsimModel m;
  // OpenSim writes unbounded ranges as Inf, in any case and with either sign.
  for (const char* range : {"-Inf Inf", "-infinity INFINITY", "-inf +Inf"}) {
    const Status s = Parse(TinyModel(TwoCoordinateJointXml(range), Coupler("q", "d")), &m);
    ASSERT_TRUE(s.ok()) << range << ": " << s.message();
    EXPECT_TRUE(std::isinf(m.coordinates[0].range_min) && m.coordinates[0].range_min < 0) << range;
    EXPECT_TRUE(std::isinf(m.coordinates[0].range_max) && m.coordinates[0].range_max > 0) << range;
  }
  ASSERT_EQ(m.couplers.size(), 1u);
  const OsimCoupler& k = m.couplers[0];
  EXPECT_EQ(k.independent, m.FindCoordinate("q"));
  EXPECT_EQ(k.dependent, m.FindCoordinate("d"));
  EXPECT_DOUBLE_EQ(k.Value(0.4), 2 * (0.5 * 0.4 + 0.1));
  EXPECT_DOUBLE_EQ(k.Derivative(0.4), 1.0);
  // Switched off (4.x isEnforced false, 3.x isDisabled true): dropped.
  ASSERT_TRUE(Parse(TinyModel(TwoCoordinateJointXml(), Coupler("q", "d", "<isEnforced>false</isEnforced>")), &m).ok());
  EXPECT_TRUE(m.couplers.empty());
  ASSERT_TRUE(Parse(TinyModel(TwoCoordinateJointXml(), Coupler("q", "d", "<isDisabled>true</isDisabled>")), &m).ok());
  EXPECT_TRUE(m.couplers.empty());
  ASSERT_TRUE(Parse(TinyModel(TwoCoordinateJointXml(),
                              "<ConstraintSet><objects><WeldConstraint name=\"w\"><isEnforced>false</isEnforced>"
                              "</WeldConstraint></objects></ConstraintSet>"),
                    &m)
                  .ok());
  const Status nan = Parse(TinyModel(TwoCoordinateJointXml("nan 3")), &m);
  EXPECT_NE(nan.message().find("non-finite number (NaN)"), std::string::npos) << nan.message();
}

TEST(OsimIkSetup, ReadsInfinityAndOpenSim3TaskFiles) {
  OsimIkSetup s;
  auto doc = [](const std::string& body) {
    return "<?xml version=\"1.0\"?><OpenSimDocument Version=\"30000\"><InverseKinematicsTool name=\"t\">" + body +
           "</InverseKinematicsTool></OpenSimDocument>";
  };
  const std::string tasks =
      "<objects><IKMarkerTask name=\"a\"><apply>true</apply><weight>2</weight></IKMarkerTask>"
      "<IKCoordinateTask name=\"c\"><apply>true</apply><weight>0.5</weight>"
      "<value_type>manual_value</value_type><value>0.25</value></IKCoordinateTask></objects>";
  // OpenSim's default: no constraint_weight means Infinity.
  ASSERT_TRUE(ParseOsimIkSetup("s.xml", doc("<IKTaskSet>" + tasks + "</IKTaskSet>"), &s).ok());
  EXPECT_TRUE(std::isinf(s.constraint_weight));
  for (const char* inf : {"Inf", "Infinity", "inf", "+INF"}) {
    const Status st = ParseOsimIkSetup(
        "s.xml",
        doc(std::string("<constraint_weight>") + inf + "</constraint_weight><time_range> -Inf Inf</time_range>"), &s);
    ASSERT_TRUE(st.ok()) << inf << ": " << st.message();
    EXPECT_TRUE(std::isinf(s.constraint_weight) && s.constraint_weight > 0) << inf;
    EXPECT_TRUE(s.has_time_range && std::isinf(s.time_start) && s.time_start < 0 && s.time_end > 0);
  }
  ASSERT_TRUE(ParseOsimIkSetup("s.xml", doc("<constraint_weight>20</constraint_weight>"), &s).ok());
  EXPECT_EQ(s.constraint_weight, 20.0);
  const Status neg = ParseOsimIkSetup("s.xml", doc("<constraint_weight>-inf</constraint_weight>"), &s);
  EXPECT_NE(neg.message().find("constraint_weight must be >= 0"), std::string::npos) << neg.message();
  const Status inf_weight = ParseOsimIkSetup(
      "s.xml",
      doc("<IKTaskSet><objects><IKMarkerTask name=\"a\"><weight>Inf</weight></IKMarkerTask></objects></IKTaskSet>"),
      &s);
  EXPECT_NE(inf_weight.message().find("infinite number where a finite one is needed"), std::string::npos)
      << inf_weight.message();

  // 3.x: the task set in a file of its own, named relative to the setup.
  const std::string dir = ::mocap::testing::TempDir();
  using ::mocap::testing::WriteBytes;
  WriteBytes(dir + "/tasks.xml",
             "<?xml version=\"1.0\"?><OpenSimDocument Version=\"30000\">"
             "<IKTaskSet name=\"ts\">" +
                 tasks + "</IKTaskSet></OpenSimDocument>");
  WriteBytes(dir + "/bare_tasks.xml", "<IKTaskSet name=\"ts\">" + tasks + "</IKTaskSet>");
  for (const char* file : {"tasks.xml", "bare_tasks.xml"}) {
    WriteBytes(dir + "/setup.xml",
               doc(std::string("<IKTaskSet file=\"") + file + "\"/>" + "<constraint_weight>Inf</constraint_weight>"));
    const Status st = ReadOsimIkSetup(dir + "/setup.xml", &s);
    ASSERT_TRUE(st.ok()) << file << ": " << st.message();
    ASSERT_EQ(s.marker_tasks.size(), 1u) << file;
    EXPECT_EQ(s.marker_tasks[0].weight, 2.0);
    ASSERT_EQ(s.coordinate_tasks.size(), 1u);
    EXPECT_EQ(s.coordinate_tasks[0].value_type, "manual_value");
    EXPECT_EQ(s.coordinate_tasks[0].value, 0.25);
  }
  WriteBytes(dir + "/setup.xml", doc("<IKTaskSet file=\"missing.xml\"/>"));
  const Status missing = ReadOsimIkSetup(dir + "/setup.xml", &s);
  EXPECT_FALSE(missing.ok());
  EXPECT_NE(missing.message().find("missing.xml"), std::string::npos) << missing.message();
  WriteBytes(dir + "/not_tasks.xml", "<OpenSimDocument Version=\"30000\"><Model/></OpenSimDocument>");
  WriteBytes(dir + "/setup.xml", doc("<IKTaskSet file=\"not_tasks.xml\"/>"));
  const Status wrong = ReadOsimIkSetup(dir + "/setup.xml", &s);
  EXPECT_NE(wrong.message().find("no <IKTaskSet>"), std::string::npos) << wrong.message();
}

// ------------------------------------------------------------ functions

TEST(OsimFunction, ClosedFormFunctions) {
  OsimFunction c;
  c.value = 2.5;
  EXPECT_EQ(c.Value(7.0), 2.5);
  EXPECT_EQ(c.Derivative(7.0), 0.0);
  OsimFunction lin;
  lin.type = OsimFunctionType::kLinear;
  lin.coefficients = {2.0, -1.0};  // 2x - 1
  EXPECT_DOUBLE_EQ(lin.Value(3.0), 5.0);
  EXPECT_DOUBLE_EQ(lin.Derivative(3.0), 2.0);
  OsimFunction poly;
  poly.type = OsimFunctionType::kPolynomial;
  poly.coefficients = {1.0, -2.0, 3.0};  // x^2 - 2x + 3 (highest power first)
  EXPECT_DOUBLE_EQ(poly.Value(2.0), 3.0);
  EXPECT_DOUBLE_EQ(poly.Derivative(2.0), 2.0);
  OsimFunction mul;
  mul.type = OsimFunctionType::kMultiplier;
  mul.scale = 1.5;
  mul.inner = {poly};
  EXPECT_DOUBLE_EQ(mul.Value(2.0), 4.5);
  EXPECT_DOUBLE_EQ(mul.Derivative(2.0), 3.0);
}

TEST(OsimFunction, SimmSplineReproducesACubicAndExtrapolatesLinearly) {
  // FMM end conditions are exact for cubics: y = x^3 - 2x^2 + 0.5 on uneven knots.
  auto f = [](double x) { return x * x * x - 2 * x * x + 0.5; };
  auto df = [](double x) { return 3 * x * x - 4 * x; };
  std::vector<double> xs = {-1.0, -0.3, 0.2, 0.9, 1.4, 2.5}, ys;
  for (double x : xs) ys.push_back(f(x));
  const OsimFunction s = MakeSimmSpline(xs, ys);
  for (double x = -1.0; x <= 2.5; x += 0.05) {
    EXPECT_NEAR(s.Value(x), f(x), 1e-12) << x;
    EXPECT_NEAR(s.Derivative(x), df(x), 1e-11) << x;
  }
  EXPECT_NEAR(s.Value(3.0), f(2.5) + 0.5 * df(2.5), 1e-12);
  EXPECT_NEAR(s.Value(-2.0), f(-1.0) - 1.0 * df(-1.0), 1e-12);
  // Three points: a parabola (zero third derivative at the ends): 0,1,0 at 0,1,2 -> 2x - x^2.
  const OsimFunction p = MakeSimmSpline({0, 1, 2}, {0, 1, 0});
  EXPECT_NEAR(p.Value(0.5), 0.75, 1e-12);
  EXPECT_NEAR(p.Value(1.5), 0.75, 1e-12);
  // Two points: a line.
  const OsimFunction l = MakeSimmSpline({0, 2}, {1, 5});
  EXPECT_NEAR(l.Value(0.5), 2.0, 1e-12);
  EXPECT_NEAR(l.Value(3.0), 7.0, 1e-12);
}

TEST(OsimFunction, NaturalSplineHandWorked) {
  // Knots (0,0) (1,1) (2,0): M0 = M2 = 0, 4 M1 / 6 ... M1 = -3; S(0.5) = -3 * 0.125 / 6 + 1.5 * 0.5 = 0.6875.
  const OsimFunction s = MakeNaturalSpline({0, 1, 2}, {0, 1, 0});
  EXPECT_NEAR(s.Value(0.5), 0.6875, 1e-12);
  EXPECT_NEAR(s.Value(1.5), 0.6875, 1e-12);
  EXPECT_NEAR(s.Value(1.0), 1.0, 1e-12);
  EXPECT_NEAR(s.Derivative(0.0), 1.5, 1e-12);  // b0 = 1 - (2*0 + -3)/6
  // Natural spline through points of a line is that line (the FMM spline too).
  const OsimFunction line = MakeNaturalSpline({0, 0.5, 2, 3}, {1, 2, 5, 7});
  EXPECT_NEAR(line.Value(1.3), 3.6, 1e-12);
  EXPECT_NEAR(line.Value(4.0), 9.0, 1e-12);
}

// ------------------------------------------------------------ kinematics

TEST(OsimModel, HandWorkedCustomJoint) {
  OsimModel m;
  ASSERT_TRUE(Parse(TinyModel(CustomJointXml()), &m).ok());
  ASSERT_EQ(m.coordinates.size(), 1u);
  EXPECT_TRUE(m.coordinates[0].rotational);
  EXPECT_TRUE(m.coordinates[0].clamped);
  EXPECT_EQ(m.coordinates[0].range_min, -3.0);
  // q = 90 deg about P's Z; P = ground rotated +90 about X, at (0,1,0).
  // In P: marker (1,0,0) -> Rz(90) -> (0,1,0), plus translation (0.5,0,0) -> (0.5,1,0).
  // P to ground: Rx(90) maps (x,y,z) -> (x,-z,y): (0.5,0,1), plus (0,1,0) -> (0.5,1,1).
  const auto p = OsimMarkerPositions(m, {kPi / 2});
  EXPECT_NEAR((p[0] - Eigen::Vector3d(0.5, 1.0, 1.0)).norm(), 0.0, 1e-12) << p[0].transpose();
}

TEST(OsimModel, HandWorkedPinAndUniversal) {
  OsimModel m;
  const std::string pin =
      "<PinJoint name=\"j\"><socket_parent_frame>/ground</socket_parent_frame>"
      "<socket_child_frame>/bodyset/b</socket_child_frame><coordinates>" +
      Coord("q") + "</coordinates></PinJoint>";
  ASSERT_TRUE(Parse(TinyModel(pin), &m).ok());
  auto p = OsimMarkerPositions(m, {kPi / 2});  // about Z: (1,0,0) -> (0,1,0)
  EXPECT_NEAR((p[0] - Eigen::Vector3d(0, 1, 0)).norm(), 0.0, 1e-12);
  const std::string uni =
      "<UniversalJoint name=\"j\"><socket_parent_frame>/ground</socket_parent_frame>"
      "<socket_child_frame>/bodyset/b</socket_child_frame><coordinates>" +
      Coord("a") + Coord("c") + "</coordinates></UniversalJoint>";
  ASSERT_TRUE(Parse(TinyModel(uni), &m).ok());
  // Rx(90) Ry(90) (1,0,0): Ry(90) -> (0,0,-1); Rx(90) -> (0,1,0).
  p = OsimMarkerPositions(m, {kPi / 2, kPi / 2});
  EXPECT_NEAR((p[0] - Eigen::Vector3d(0, 1, 0)).norm(), 0.0, 1e-12) << p[0].transpose();
}

// FK of OpenSim's own IK answer must put the model's markers on the measured
// ones: checks the whole model reading and kinematics against OpenSim.
TEST(OsimModel, SharedGait2354ForwardKinematicsMatchesOpenSimSolution) {
  MOCAP_REAL_FILE(osim, "opensim_gait2354_subject01/subject01_simbody.osim");
  MOCAP_REAL_FILE(mot, "opensim_gait2354_subject01/expected/subject01_walk1_ik.mot");
  MOCAP_REAL_FILE(trc, "opensim_gait2354_subject01/subject01_walk1.trc");
  MOCAP_REAL_FILE(setup_path, "opensim_gait2354_subject01/subject01_Setup_IK.xml");
  OsimModel model;
  ASSERT_TRUE(ReadOsimModel(osim, &model).ok()) << ReadOsimModel(osim, &model).message();
  EXPECT_EQ(model.bodies.size(), 12u);
  EXPECT_EQ(model.coordinates.size(), 23u);
  EXPECT_EQ(model.markers.size(), 39u);
  MotTable ref;
  ASSERT_TRUE(ReadMot(mot, &ref).ok());
  ASSERT_EQ(ref.num_columns(), 23);
  for (int c = 0; c < 23; ++c) EXPECT_EQ(ref.columns[c], model.coordinates[c].name);
  EXPECT_FALSE(model.coordinates[model.FindCoordinate("pelvis_tx")].rotational);
  EXPECT_TRUE(model.coordinates[model.FindCoordinate("knee_angle_r")].rotational);
  OsimIkSetup setup;
  ASSERT_TRUE(ReadOsimIkSetup(setup_path, &setup).ok());
  EXPECT_EQ(setup.marker_tasks.size(), 31u);
  EXPECT_EQ(setup.coordinate_tasks.size(), 4u);
  EXPECT_DOUBLE_EQ(setup.time_start, 0.4);
  MarkerTrajectories markers;
  TrcInfo info;
  ASSERT_TRUE(ReadTrc(trc, &markers, &info).ok());
  double worst_rms = 0, worst = 0, sum_rms = 0, worst_distal = 0, sum_distal = 0;
  int n_distal = 0;
  for (int r = 0; r < ref.num_rows(); ++r) {
    std::vector<double> q(23);
    for (int c = 0; c < 23; ++c) q[c] = ref.at(r, c) * (model.coordinates[c].rotational ? kPi / 180 : 1.0);
    const auto pred = OsimMarkerPositions(model, q);
    const int frame = static_cast<int>(std::lround((ref.times[r] - info.first_time) * markers.frame_rate));
    double sq = 0;
    int n = 0;
    for (const auto& task : setup.marker_tasks) {
      const int mi = model.FindMarker(task.name), ti = markers.Find(task.name);
      if (!task.apply || mi < 0 || ti < 0 || task.weight == 0) continue;
      const double e = (pred[mi] - markers.position(frame, ti)).norm();
      sq += e * e;
      ++n;
      worst = std::max(worst, e);
      const std::string& body = model.bodies[model.markers[mi].body];
      if (body != "femur_r" && body != "femur_l" && body != "torso") {
        worst_distal = std::max(worst_distal, e);
        sum_distal += e;
        ++n_distal;
      }
    }
    const double rms = std::sqrt(sq / n);
    worst_rms = std::max(worst_rms, rms);
    sum_rms += rms;
  }
  std::printf(
      "FK of OpenSim's solution: marker RMS mean %.2f mm, worst %.2f mm, max marker error %.2f mm, "
      "pelvis/shank/foot markers mean %.2f mm, max %.2f mm\n",
      1e3 * sum_rms / ref.num_rows(), 1e3 * worst_rms, 1e3 * worst, 1e3 * sum_distal / n_distal, 1e3 * worst_distal);
  // The thigh and torso markers sit 2-8 cm off in OpenSim's own solution too
  // (solve/opensim_test.cpp reproduces it); markers on the pelvis, shanks and
  // feet, whose poses chain through every leg joint, must sit close: mean
  // under 10 mm (7.4 measured). (Space-fixed instead of body-fixed axes puts the right foot
  // markers 4 cm off: mean 17.8 mm.)
  EXPECT_LT(sum_distal / n_distal, 0.010);
  EXPECT_LT(worst_distal, 0.05);
  EXPECT_LT(worst_rms, 0.03);
}

}  // namespace
}  // namespace mocap
