// `mocap solve MARKERS --model MODEL.osim --setup Setup_IK.xml --out OUT.mot`:
// OpenSim inverse kinematics from OpenSim's own files (solve/opensim_ik.h).
//
// The setup XML (an OpenSim InverseKinematicsTool document) gives the marker
// and coordinate tasks, their weights, the time range and the marker file; a
// non-empty `markers` overrides the setup's marker file, a non-empty `model`
// its model file (paths in the setup are relative to the setup's folder).
// Writes:
//   OUT.mot                        Coordinates, inDegrees=yes, the model's
//                                  coordinates in model order (as OpenSim).
//   OUT_marker_errors.sto          per frame: total_squared_error,
//                                  marker_error_RMS, marker_error_max (m),
//                                  like OpenSim's _ik_marker_errors.sto.
//   report.json beside OUT         stage "solve" (app/report.h).
#pragma once

#include <string>

namespace mocap::app {

struct OpenSimSolveArgs {
  std::string markers;  // TRC/C3D; empty = the setup's <marker_file>
  std::string model;    // .osim; empty = the setup's <model_file>
  std::string setup;    // IK setup XML (required)
  std::string out;      // .mot/.sto to write; empty = the setup's <output_motion_file>
  // Quality gate: exit 1 when any solved frame's marker RMS exceeds this (m).
  double max_rms_m = 0.05;
};

// Returns the exit code: 0 ok, 1 quality gate failed (files still written),
// 2 bad input (one line on stderr via ReportError).
int RunOpenSimSolve(const OpenSimSolveArgs& args);

}  // namespace mocap::app
