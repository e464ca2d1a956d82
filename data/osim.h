// OpenSim model (.osim, OpenSimDocument Version >= 40000) and Inverse
// Kinematics setup (InverseKinematicsTool XML) as plain value types, plus the
// model's forward kinematics. Units as OpenSim's: metres and radians, world =
// OpenSim ground (Y up, like ours), so no axis conversion is needed.
//
// Kinematics (what OpenSim/Simbody compute for these joints):
//   ground_from_child = ground_from_parent * parent_from_P * P_from_M(q) * inverse(child_from_M)
// where P is the joint's parent frame and M its child frame (a body, ground, or
// a PhysicalOffsetFrame with translation t and body-fixed X-Y-Z orientation
// angles (a,b,c): R = Rx(a) Ry(b) Rz(c)). For a CustomJoint's SpatialTransform
// of six TransformAxis (three rotations then three translations), with
// v_i = f_i(q of its coordinate) (or f_i() with no coordinate):
//   P_from_M.R = Rot(axis_1, v_1) Rot(axis_2, v_2) Rot(axis_3, v_3)   (body-fixed)
//   P_from_M.t = v_4 axis_4 + v_5 axis_5 + v_6 axis_6                 (in P)
// Axes are normalised. Pin = rotation about P's Z; Weld = identity; Slider =
// translation along P's X; Universal = body-fixed X then Y; Ball = body-fixed
// X-Y-Z of its three coordinates (OpenSim stores a quaternion but reports
// these angles; we solve them as Euler angles, so a ball near gimbal lock is
// weak). Free = body-fixed X-Y-Z rotations, then translation in P.
//
// Functions: Constant; LinearFunction (coefficients slope, intercept);
// PolynomialFunction (coefficients highest power first, as SimTK);
// SimmSpline (cubic interpolation through its points with the Forsythe-
// Malcolm-Moler end conditions SIMM/OpenSim use, which reproduce a cubic
// exactly; linear extrapolation outside); NaturalCubicSpline (natural end
// conditions, second derivative 0 at both ends; linear extrapolation);
// MultiplierFunction (scale * inner function).
//
// Numbers: decimal, or Inf / Infinity (any case, either sign) where OpenSim
// writes an unbounded value (coordinate ranges, the IK setup's time_range and
// constraint_weight); NaN and infinities elsewhere are refused.
//
// Refused, with one line "FILE: ELEMENT: CAUSE": OpenSimDocument versions
// below 40000 (3.x layout), an unknown joint or function type, an enforced
// constraint other than a CoordinateCouplerConstraint of one independent
// coordinate (or one whose coordinates are coupled twice or in a chain), a
// coordinate named twice, a frame,
// body or coordinate a joint or marker names that does not exist, a body that
// is the child of two joints or never reached from ground, a number that is
// not finite, a spline whose x are not strictly increasing, a coupled
// coordinate (prescribed / a function of two coordinates), more than 10000
// bodies/coordinates/markers. Elements that do not change kinematics
// (forces, geometry, inertia, probes, controllers, wrap objects) are ignored
// by design: IK does not depend on them.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <limits>
#include <string>
#include <vector>

#include "data/status.h"

namespace mocap {

enum class OsimFunctionType { kConstant, kLinear, kPolynomial, kSimmSpline, kNaturalSpline, kMultiplier };

struct OsimFunction {
  OsimFunctionType type = OsimFunctionType::kConstant;
  double value = 0.0;                // kConstant
  std::vector<double> coefficients;  // kLinear (slope, intercept), kPolynomial (highest power first)
  std::vector<double> x, y;          // splines: knots (x strictly increasing)
  // Splines: per-interval cubic y + b dx + c dx^2 + d dx^3, filled by Prepare().
  std::vector<double> b, c, d;
  double scale = 1.0;               // kMultiplier
  std::vector<OsimFunction> inner;  // kMultiplier: exactly one

  // Computes spline coefficients (recursively); readers call it. Asserts valid knots.
  void Prepare();
  // Value and first derivative at x (linear extrapolation outside a spline's knots).
  double Value(double x) const;
  double Derivative(double x) const;
};

// A spline-built function (Prepare()d).
OsimFunction MakeSimmSpline(std::vector<double> x, std::vector<double> y);
OsimFunction MakeNaturalSpline(std::vector<double> x, std::vector<double> y);

struct OsimCoordinate {
  std::string name;
  bool rotational = true;  // radians if true, metres otherwise
  double default_value = 0.0;
  double range_min = -1e300, range_max = 1e300;
  bool clamped = false;  // IK keeps the value inside [range_min, range_max]
  bool locked = false;   // IK keeps the value at default_value
};

// A frame a joint attaches to: `body` (-1 = ground) with a fixed offset.
struct OsimFrame {
  int body = -1;
  Eigen::Isometry3d body_from_frame = Eigen::Isometry3d::Identity();
};

struct OsimTransformAxis {
  Eigen::Vector3d axis = Eigen::Vector3d::UnitX();  // unit, in P (rotations: the rotated P)
  int coordinate = -1;                              // index into OsimModel::coordinates, -1 = none
  OsimFunction function;                            // of the coordinate (or of nothing)
};

struct OsimJoint {
  std::string name;
  std::string type;  // as in the file: CustomJoint, PinJoint, ...
  OsimFrame parent, child;
  int child_body = 0;  // index into OsimModel::bodies (== child.body)
  // Six axes: three rotations then three translations (every joint type is
  // expressed this way; absent axes have a Constant 0 function).
  OsimTransformAxis axes[6];
  std::vector<int> coordinates;  // owned, in file order
};

struct OsimMarker {
  std::string name;
  int body = -1;                                       // -1 = ground
  Eigen::Vector3d location = Eigen::Vector3d::Zero();  // in the body frame, m
};

// A CoordinateCouplerConstraint (the only constraint type read):
//   q[dependent] = scale * function(q[independent])
// in the coordinates' own units. How the IK respects it follows the setup's
// constraint_weight (solve/opensim_ik.h). Constraints that are not enforced
// (4.x isEnforced false, 3.x isDisabled true) are dropped when read.
struct OsimCoupler {
  std::string name;
  int dependent = -1, independent = -1;  // indices into OsimModel::coordinates
  OsimFunction function;
  double scale = 1.0;
  double Value(double independent_value) const { return scale * function.Value(independent_value); }
  double Derivative(double independent_value) const { return scale * function.Derivative(independent_value); }
};

struct OsimModel {
  std::string name;
  std::vector<std::string> bodies;          // Ground is not listed (index -1)
  std::vector<OsimCoordinate> coordinates;  // model order (joint order, as OpenSim reports)
  std::vector<OsimJoint> joints;            // topological: a joint's parent body precedes it
  std::vector<OsimMarker> markers;
  std::vector<OsimCoupler> couplers;  // enforced ones; no dependent is another's independent

  int FindCoordinate(const std::string& name) const;  // -1 if absent
  int FindMarker(const std::string& name) const;
  int FindBody(const std::string& name) const;  // -1 ground or absent
  std::vector<double> DefaultValues() const;
};

// Reads a .osim file / parses its text (`name` is used in messages).
Status ReadOsimModel(const std::string& path, OsimModel* model);
Status ParseOsimModel(const std::string& name, const std::string& text, OsimModel* model);

// ground_from_body for every body (index as OsimModel::bodies), at coordinate
// values q (model order, radians / metres). q.size() must equal the count.
std::vector<Eigen::Isometry3d> OsimBodyPoses(const OsimModel& model, const std::vector<double>& q);
// Marker positions in ground, m, in OsimModel::markers order.
std::vector<Eigen::Vector3d> OsimMarkerPositions(const OsimModel& model, const std::vector<double>& q);

// InverseKinematicsTool setup.
struct OsimIkMarkerTask {
  std::string name;
  bool apply = true;
  double weight = 1.0;
};
struct OsimIkCoordinateTask {
  std::string name;
  bool apply = true;
  double weight = 1.0;
  std::string value_type = "default_value";  // "default_value" or "manual_value"
  double value = 0.0;                        // manual_value, in the coordinate's unit (rad / m)
};
struct OsimIkSetup {
  std::string name;
  std::string model_file;  // as written in the file (relative to the setup's folder)
  std::string marker_file;
  std::string output_motion_file;
  std::string directory;  // folder of the setup file ("" for ParseOsimIkSetup)
  // The model's constraints: Inf (OpenSim's default) enforces them exactly,
  // a finite weight w adds w * error^2 per constraint to the objective.
  double constraint_weight = std::numeric_limits<double>::infinity();
  double accuracy = 1e-5;
  bool has_time_range = false;
  double time_start = 0.0, time_end = 0.0;  // s
  std::vector<OsimIkMarkerTask> marker_tasks;
  std::vector<OsimIkCoordinateTask> coordinate_tasks;
  // A path from the file resolved against `directory` (absolute paths kept).
  std::string Resolve(const std::string& file) const;
};

// OpenSim 3.x (Version 30000) and 4.x setups share these fields. The
// IKTaskSet is read inline (<IKTaskSet><objects>...) or from the file its
// `file` attribute names (3.x's <IKTaskSet file="tasks.xml"/>, resolved
// against the setup's folder; that file holds <OpenSimDocument><IKTaskSet> or
// a bare <IKTaskSet>). Refused: not an InverseKinematicsTool document, a task
// without a name or with a negative / non-finite weight, a coordinate task of
// value_type "from_file" (coordinate_file is not supported), a reversed time
// range, a negative constraint_weight, a task file that cannot be read.
Status ReadOsimIkSetup(const std::string& path, OsimIkSetup* setup);
Status ParseOsimIkSetup(const std::string& name, const std::string& text, OsimIkSetup* setup);

}  // namespace mocap
