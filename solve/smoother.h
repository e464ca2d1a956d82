// Internal to solve/: the whole-clip smoother that refines the per-frame
// solution (see SolveOptions::smoother_weight in solve/solve.h).
#pragma once

#include <cmath>
#include <vector>

#include "data/marker_trajectories.h"
#include "data/motion.h"
#include "solve/solve.h"

namespace mocap::solve_internal {

// sqrt(w_m) c_fm, the scale of present sample (frame f, file marker i) feeding
// subject marker m, as the per-frame solve and the smoother weigh it: the
// marker set's weight, and c = min(1, reference_sigma / sigma) when the
// trajectories carry the sample's uncertainty sigma.
inline double SampleScale(const Subject& subject, const MarkerTrajectories& t, const SolveOptions& options, int f,
                          int i, int m) {
  double c = 1.0;
  if (!t.uncertainty.empty()) {
    const double sigma = t.uncertainty[t.Index(f, i)];
    if (std::isfinite(sigma) && sigma > options.reference_sigma) c = options.reference_sigma / sigma;
  }
  return std::sqrt(subject.markers.markers[m].weight) * c;
}

// One sparse Ceres problem over every frame of `motion` (which holds the
// per-frame solution and is overwritten with the refined one):
//   sum_f sum_m rho(|sqrt(w_m) c_fm (p_m(pose_f) - x_fm)|^2)           markers, as the per-frame solve
//   + sum_f sum_j |smoother_weight * a_fj|^2                           a_fj: joint j's acceleration at f,
//                                                                      rad/s^2 (m/s^2 for the root translation)
//   + sum_f sum_j |1e-6 * delta_fj|^2                                  keeps DOFs no marker sees determined
// a_fj is the second difference of the local rotation in the tangent space,
// Log(q_f^-1 q_f+1) - Log(q_f-1^-1 q_f), over dt^2; rotations are
// parameterised as in the per-frame solve (q_f = R_f Exp(delta_f) around the
// per-frame solution R_f), so no flip can enter. `file_to_subject` maps each
// file marker to its subject marker (-1: none). Clips longer than
// options.smoother_window are smoothed in overlapping windows (solve/solve.h).
// Returns the LM iterations (the most any window took).
int SmoothMotion(const Subject& subject, const MarkerTrajectories& markers, const std::vector<int>& file_to_subject,
                 const SolveOptions& options, Motion* motion);

}  // namespace mocap::solve_internal
