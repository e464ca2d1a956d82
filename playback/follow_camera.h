// The third-person camera of the torus scene: it rides the tube's centre line
// (the point of the room farthest from every wall) behind the character,
// looks at the character's bounding sphere and stands back far enough that the
// whole sphere fits the narrower field of view.
//
// Per engine step (it is a SimObject, added after the character):
//   sphere  c, r: the box around every joint, grown by `pad` (how far the mesh
//                 reaches from its nearest joint, BodyReach), c its centre,
//                 r its half diagonal;
//   look    a critically damped spring towards c + 2 v / omega_look, v the
//           sphere's horizontal velocity low-passed at omega_look: no lag in a
//           steady walk; a jump's rise and fall are smoothed, not led;
//   reach   r_eff = r + lag_weight |c - look| (part of the look's lag framed), held at
//           its largest and let down slowly (omega_reach), so the distance does not
//           pump with the arms;
//   distance d = max(r_eff / sin(half_fov / margin), drop / sin(max_pitch)),
//           half_fov the half of the narrower field of view, drop the height
//           of the centre line above c (a small character is not looked down on
//           from straight above);
//   ring angle u* = u(c) - side * du, du the ring angle at which the centre-line
//           point lies d from c (bisection, at most max_ring_angle);
//   camera  u follows u* by a critically damped spring (omega_position), and
//           is never nearer the character than u* (pushed back at u*'s pace).
// A spring x'' = -2 w x' - w^2 (x - target) is stepped exactly for a target held
// over the step: y = x - target, y(t) = (y0 + (v0 + w y0) t) e^-wt.
// When the sphere's centre moves faster than `cut_speed` (a clip whose root
// jumps) the camera cuts: it starts again at rest on target (steps in a row
// that are that fast make one cut).
// The image stays upright: its up is the world's +Y, the torus's axis.
// Units: metres, radians, seconds.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "data/motion.h"
#include "data/rigid.h"
#include "data/skinned_mesh.h"
#include "data/status.h"
#include "playback/camera_view.h"
#include "playback/engine.h"
#include "playback/torus_physics.h"

namespace mocap {

struct FollowCameraOptions {
  double hfov = 1.3;  // rad, horizontal
  int width = 640, height = 360;
  double margin = 1.15;     // the sphere fills at most 1/margin of the half field
  double lag_weight = 0.3;  // the share of the look's lag added to the framed radius
  double omega_position = 2.5, omega_look = 6.0, omega_reach = 0.5;  // rad/s
  double max_pitch = 0.8;       // rad: the camera looks down at the sphere's centre at most this steeply
  double max_ring_angle = 1.2;  // rad behind the character, at most
  double cut_speed = 15.0;      // m/s: the sphere's centre faster than this is a cut
  bool IsValid(std::string* error) const;
};

// The farthest any vertex lies from its nearest joint in the bind pose, m
// (0 for a mesh with no vertices): every skinned vertex stays about this close
// to some joint in any pose.
double BodyReach(const SkinnedMesh& mesh);

// The camera's side for a clip already on the ring: +1 when its root travels
// towards larger ring angles (its frame-to-frame turns summed), -1 otherwise.
int FollowSide(const Motion& motion);

// The sphere around `world_from_joint`'s joint positions grown by `pad`.
void BoundingSphere(const std::vector<Rigid3d>& world_from_joint, double pad, Eigen::Vector3d* centre, double* radius);

class FollowCamera : public SimObject {
 public:
  // `side` +1: the camera stays at smaller ring angles than the character
  // (behind a walker going towards larger u); -1 the other way.
  Status Create(const TorusFrame& torus, const FollowCameraOptions& options, const TorusCharacter* character,
                double pad, int side);
  void Control(double, double) override {}
  void Animate(double t, double dt) override;
  Camera CurrentCamera() const;
  Eigen::Vector3d eye() const { return torus_.Centre(u_); }
  int cuts() const { return cuts_; }

 private:
  // The ring angle the camera should be at for the sphere (centre, reach).
  double Target(const Eigen::Vector3d& centre, double reach) const;
  TorusFrame torus_;
  FollowCameraOptions options_;
  const TorusCharacter* character_ = nullptr;
  double pad_ = 0, half_fov_ = 0.4;
  int side_ = 1, cuts_ = 0;
  bool started_ = false, cutting_ = false;
  double u_ = 0, u_velocity_ = 0, u_target_ = 0, reach_ = 0;
  double ring_angle_ = 0;  // the sphere centre's, unwrapped (continuous over laps)
  Eigen::Vector3d look_ = Eigen::Vector3d::Zero(), look_velocity_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d last_centre_ = Eigen::Vector3d::Zero(), centre_velocity_ = Eigen::Vector3d::Zero();
  std::vector<Rigid3d> pose_;
};

}  // namespace mocap
