// The jump's centre-of-mass path on the ground, by space-time optimisation
// (Witkin & Kass, "Spacetime constraints", 1988, the seed's lecture 001): over
// the push-off before take-off and the absorption after landing, the path that
// costs least effort while the feet stay where they stand.
//
// Discretised at `step` h: samples c_0 .. c_N of the centre of mass. Effort is
// the squared contact force per unit mass, F / m = c'' - g, summed over the
// samples:  E = sum_i h |(c_{i+1} - 2 c_i + c_{i-1}) / h^2 - g|^2  (m^2/s^3).
// Flight costs nothing (c'' = g), so E is the effort of the whole jump.
// Constraints:
//  - push-off: c_0 and c_{-1} = c_0 - v_0 h fixed (the walk's state at the
//    trigger); the take-off sample c_N free, the launch velocity that of the
//    ballistic flight from c_N to `land` in `flight_seconds`:
//      v(c_N) = (land - c_N) / T - g T / 2,   c_{N+1} = c_N + v h + g h^2 / 2;
//    the take-off height pulled to `takeoff_height` (standing: the legs extend).
//  - landing: c_0 = the touchdown point, c_{-1} = c_0 - v_land h (the flight's
//    velocity), c_N and c_{N+1} fixed (the clip's path and pace it returns to),
//    or with `free_end` pulled there (end_weight per metre of height,
//    end_floor_weight along the floor) as far as the reach allows.
//  - both: each planted leg's hip (c + hip_from_com) within [min_reach, reach]
//    of its planted ankle (hinge penalties, weight reach_weight per metre).
// Solved with Ceres (dense Schur-free normal equations; a few dozen samples).
// Units: metres, seconds; g = (0, -9.81, 0).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "data/status.h"

namespace mocap {

struct SpaceTimeJumpOptions {
  double push_seconds = 0.3;      // push-off before take-off
  double land_seconds = 0.3;      // absorption after landing
  double step = 1.0 / 120.0;      // h, s
  double height_weight = 30.0;    // on (c_N.y - takeoff_height), per metre, against the effort's scale
  double reach_weight = 1e3;      // per metre past reach
  double end_weight = 300.0;      // landing with free_end: per metre off the end state's height
  double end_floor_weight = 0.3;  // and along the floor (the settle after it closes that gap)
  bool IsValid(std::string* error) const;
};

struct JumpPhase {
  // Push-off: start and start_velocity are the walk's state; `land`,
  // flight_seconds and takeoff_height set the end. Landing: start and
  // start_velocity are the touchdown's; end and end_velocity the clip's.
  Eigen::Vector3d start = Eigen::Vector3d::Zero(), start_velocity = Eigen::Vector3d::Zero();
  Eigen::Vector3d end = Eigen::Vector3d::Zero(), end_velocity = Eigen::Vector3d::Zero();
  Eigen::Vector3d land = Eigen::Vector3d::Zero();
  double flight_seconds = 0.7, takeoff_height = 0.0;
  bool free_end = false;                      // landing: the end state a soft target
  std::vector<Eigen::Vector3d> planted;       // ankle points held during the phase
  std::vector<Eigen::Vector3d> hip_from_com;  // each planted leg's hip from the centre of mass (held)
  double reach = 1.0;                         // hip-to-ankle at most, m
  double min_reach = 0.0;                     // and at least (the knee folds so far), m
};

struct JumpPath {
  double step = 0;
  std::vector<Eigen::Vector3d> samples;                    // c_0 .. c_N (N = phase seconds / step)
  Eigen::Vector3d end_velocity = Eigen::Vector3d::Zero();  // push-off: the launch velocity
  double effort = 0;                                       // E above, m^2/s^3
  double worst_reach = 0;  // largest hip-to-planted-ankle distance outside [min_reach, reach], m (0: within)
  // The path at time t after the phase's start (cubic Hermite through the
  // samples with central-difference slopes), and its velocity.
  Eigen::Vector3d At(double t) const;
};

Status PlanPushOff(const JumpPhase& phase, const SpaceTimeJumpOptions& options, JumpPath* path);
Status PlanLanding(const JumpPhase& phase, const SpaceTimeJumpOptions& options, JumpPath* path);

// The effort E of any centre-of-mass path sampled every `step` s (the same sum,
// over its interior samples): the ballistic blend's, to set beside a plan's.
double PathEffort(const std::vector<Eigen::Vector3d>& samples, double step);

}  // namespace mocap
