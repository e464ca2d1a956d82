// OpenSim inverse kinematics on an OpenSim model (data/osim.h): per frame,
// the weighted least squares OpenSim's InverseKinematicsTool minimises,
//   min_q  sum_m w_m |p_m(q) - x_m|^2  +  sum_c w_c (q_c - q_c,ref)^2
//          (+ sum_k w_k (q_dep,k - s_k f_k(q_ind,k))^2 for a finite constraint weight)
// over the model's unlocked coordinates q (radians / metres), with markers m
// that have an applied task, exist in the model and are present in this
// frame (x_m in metres, OpenSim ground = our world, Y up), coordinate tasks c
// (reference = the coordinate's default_value or the task's manual value),
// clamped coordinates bounded by their range, locked coordinates held at
// their default. Solved by Ceres Levenberg-Marquardt with an analytic
// Jacobian (OsimMarkerJacobian below), warm-started from the previous frame
// (the first frame from the model's default pose). Ceres stays in solve/.
//
// Marker errors are reported unweighted, as OpenSim's _ik_marker_errors.sto:
// total_squared_error = sum_m |e_m|^2 (m^2), RMS = sqrt(total / n), max |e_m|.
#pragma once

#include <Eigen/Core>
#include <limits>
#include <string>
#include <vector>

#include "data/marker_trajectories.h"
#include "data/osim.h"
#include "data/status.h"

namespace mocap {

struct OpenSimIkOptions {
  int max_iterations = 200;            // per frame
  double function_tolerance = 1e-12;   // Ceres, relative cost change
  double parameter_tolerance = 1e-10;  // Ceres, relative step
  // kAnalytic: our Jacobian; kNumeric: Ceres central differences of the same
  // FK (the plain baseline the bench compares against).
  enum class Jacobian { kAnalytic, kNumeric } jacobian = Jacobian::kAnalytic;
  bool IsValid(std::string* why) const;
};

// The tasks resolved against one model and one marker file.
struct OpenSimIkTasks {
  struct Marker {
    int model_marker = -1;  // index into OsimModel::markers
    int data_marker = -1;   // index into MarkerTrajectories labels
    double weight = 1.0;
  };
  struct Coordinate {
    int coordinate = -1;
    double weight = 1.0;
    double value = 0.0;  // radians / metres
  };
  std::vector<Marker> markers;
  std::vector<Coordinate> coordinates;
  // The model's couplers (OsimModel::couplers), as the setup weighs them:
  // infinite = enforced exactly (each dependent coordinate is eliminated, set
  // from its independent one; a lock on the independent one holds both);
  // finite w = the penalty w (q_dep - scale f(q_ind))^2 per coupler, the
  // dependent coordinate solved freely.
  double constraint_weight = std::numeric_limits<double>::infinity();
};

// Refused: a task naming a coordinate the model lacks, or no applied marker
// task that is both in the model and in the marker file. Marker tasks whose
// marker is missing from the model or the file are dropped (OpenSim warns and
// does the same); `dropped` (may be null) lists them.
Status ResolveOpenSimIkTasks(const OsimModel& model, const OsimIkSetup& setup, const MarkerTrajectories& markers,
                             OpenSimIkTasks* tasks, std::vector<std::string>* dropped = nullptr);

struct OpenSimIkFrame {
  int frame = 0;                     // index into the marker file
  double time = 0.0;                 // s
  std::vector<double> q;             // all coordinates, model order, radians / metres
  double total_squared_error = 0.0;  // m^2
  double marker_rms = 0.0;           // m
  double marker_max = 0.0;           // m
  int markers_used = 0;
  int iterations = 0;
};

struct OpenSimIkSummary {
  int frames = 0;
  double mean_rms = 0.0, worst_rms = 0.0, worst_max = 0.0;  // m
  double mean_iterations = 0.0;
  double seconds = 0.0;
  std::string OneLine() const;
};

// Solves frames first..last (inclusive) of `markers`. Refused: invalid
// options, a frame range outside the file, a frame with fewer than 3 usable
// markers is solved with coordinate tasks only and flagged by markers_used.
Status SolveOpenSimIk(const OsimModel& model, const OpenSimIkTasks& tasks, const MarkerTrajectories& markers, int first,
                      int last, const OpenSimIkOptions& options, std::vector<OpenSimIkFrame>* frames,
                      OpenSimIkSummary* summary = nullptr);

// The frames of `markers` inside [start, end] s (time of frame i =
// first_time + i / frame_rate, 1e-6 s slack); false when none.
bool OpenSimFrameRange(const MarkerTrajectories& markers, double first_time, double start, double end, int* first,
                       int* last);

// Marker errors of a given q (all coordinates) at one frame: fills
// total_squared_error, marker_rms, marker_max, markers_used of `out`.
void OpenSimMarkerErrors(const OsimModel& model, const OpenSimIkTasks& tasks, const MarkerTrajectories& markers,
                         int frame, const std::vector<double>& q, OpenSimIkFrame* out);

// Marker positions (ground, m) and d position / d q: jacobian is
// (3 * markers) x coordinates, row 3m + axis.
void OsimMarkerJacobian(const OsimModel& model, const std::vector<double>& q, std::vector<Eigen::Vector3d>* positions,
                        Eigen::MatrixXd* jacobian);

}  // namespace mocap
