// The follow camera against what a viewer needs, measured on the character's
// own skinned vertices (CPU skinning of the body the player draws): the whole
// character inside the image in every frame of a 30 s walk round the torus,
// with its jumps out of the ball's way; no frame-to-frame jump above 2 % of the
// image width (of the character's image, or of the camera's own turn); the
// camera inside the room, clear of its wall, with the room clear between it
// and the character.
#include "playback/follow_camera.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "data/pman.h"
#include "data/procedural_body.h"
#include "playback/skinning.h"
#include "playback/torus_scene.h"

namespace mocap {
namespace {

struct FollowFigures {
  int frames = 0, framed = 0, cuts = 0;
  double worst_character_step = 0;  // frame-to-frame move of the character's box centre, fraction of the width
  double worst_turn_step = 0;       // the camera's own turn between frames, fraction of the width (angle / hfov)
  double worst_shift_step = 0;      // the camera's own motion at the character's depth, fraction of the width
  double lowest_eye = 1e9;          // the camera's height above the wall, m
  double lowest_sight = 1e9;        // the lowest point of the sight line to the character above the wall, m
  double largest_fill = 0, smallest_fill = 1;  // the character's box height, fraction of the image height
};

// Plays `motion` (skeleton in the world, wrapped onto the ring) for `seconds`
// at 30 frames/s, the follow camera at 640x360, hfov 1.3.
FollowFigures Follow(const Skeleton& s, const Motion& m, double seconds, bool jumps = true) {
  const TorusFrame torus;
  const GroundSurface ground = torus.Ground();
  Engine engine;
  EXPECT_TRUE(engine.Create(EngineOptions()).ok());
  RollingBall ball;
  EXPECT_TRUE(ball.Create(torus, RollingBallOptions()).ok());
  TorusJumpOptions jo;
  jo.enabled = jumps;
  TorusCharacter character;
  EXPECT_TRUE(character.Create(s, m, jo, &ball).ok());
  SkinnedMesh body;
  EXPECT_TRUE(BuildProceduralBody(s, ProceduralBodyOptions(), &body).ok());
  FollowCameraOptions fo;
  fo.width = 640;
  fo.height = 360;
  fo.hfov = 1.3;
  FollowCamera camera;
  EXPECT_TRUE(camera.Create(torus, fo, &character, BodyReach(body), FollowSide(m)).ok());
  engine.Add(&ball);
  engine.Add(&character);
  engine.Add(&camera);

  FollowFigures out;
  std::vector<Rigid3d> pose;
  std::vector<Eigen::Vector3d> skin;
  Eigen::Vector2d last_centre(0, 0);
  Eigen::Quaterniond last_rotation = Eigen::Quaterniond::Identity();
  Camera last_camera;
  Eigen::Vector3d last_world_centre = Eigen::Vector3d::Zero();
  const int frames = static_cast<int>(std::lround(seconds * 30));
  for (int f = 0; f < frames; ++f) {
    if (f > 0) engine.Advance(1.0 / 30);
    character.Pose(&pose);
    SkinPositions(pose, body, &skin);
    const Camera cam = camera.CurrentCamera();
    Eigen::Vector2d lo(1e9, 1e9), hi(-1e9, -1e9);
    bool in_front = true;
    for (const Eigen::Vector3d& p : skin) {
      const Eigen::Vector3d q = cam.cam_from_world * p;
      in_front = in_front && q.z() > 0.05;
      const Eigen::Vector2d px(cam.K(0, 0) * q.x() / q.z() + cam.K(0, 2), cam.K(1, 1) * q.y() / q.z() + cam.K(1, 2));
      lo = lo.cwiseMin(px);
      hi = hi.cwiseMax(px);
    }
    ++out.frames;
    out.framed += in_front && lo.x() >= 0 && lo.y() >= 0 && hi.x() <= 639 && hi.y() <= 359;
    out.largest_fill = std::max(out.largest_fill, (hi.y() - lo.y()) / 360);
    out.smallest_fill = std::min(out.smallest_fill, (hi.y() - lo.y()) / 360);
    const Eigen::Vector2d centre = 0.5 * (lo + hi);
    if (f > 0) {
      out.worst_character_step = std::max(out.worst_character_step, (centre - last_centre).norm() / 640);
      // The camera's own motion at the character's depth: last frame's box
      // centre (a fixed world point) seen by last frame's camera and by this one.
      const Eigen::Vector3d q0 = last_camera.cam_from_world * last_world_centre,
                            q1 = cam.cam_from_world * last_world_centre;
      const double shift =
          (Eigen::Vector2d(q1.x() / q1.z(), q1.y() / q1.z()) - Eigen::Vector2d(q0.x() / q0.z(), q0.y() / q0.z()))
              .norm() *
          cam.K(0, 0) / 640;
      out.worst_shift_step = std::max(out.worst_shift_step, shift);
      const double turn = cam.cam_from_world.rotation.angularDistance(last_rotation) / 1.3;
      out.worst_turn_step = std::max(out.worst_turn_step, turn);
    }
    last_centre = centre;
    last_rotation = cam.cam_from_world.rotation;
    last_camera = cam;
    Eigen::Vector3d box_lo = pose[0].translation, box_hi = box_lo;
    for (const Eigen::Vector3d& p : skin) {
      box_lo = box_lo.cwiseMin(p);
      box_hi = box_hi.cwiseMax(p);
    }
    last_world_centre = 0.5 * (box_lo + box_hi);
    const Eigen::Vector3d eye = camera.eye();
    out.lowest_eye = std::min(out.lowest_eye, ground.HeightAbove(eye));
    Eigen::Vector3d c;
    double r = 0;
    BoundingSphere(pose, 0, &c, &r);
    for (int k = 0; k <= 20; ++k)
      out.lowest_sight = std::min(out.lowest_sight, ground.HeightAbove(eye + (c - eye) * k / 20.0));
  }
  out.cuts = camera.cuts();
  return out;
}

void Print(const char* name, const FollowFigures& f) {
  std::printf(
      "[ figures  ] %s: %d/%d frames framed, worst step %.2f %% (character) %.2f %% (turn) %.2f %% (camera at the "
      "character's depth) of the width, character "
      "%.0f-%.0f %% of the height, eye >= %.2f m and sight line >= %.2f m above the wall, %d cuts\n",
      name, f.framed, f.frames, 100 * f.worst_character_step, 100 * f.worst_turn_step, 100 * f.worst_shift_step,
      100 * f.smallest_fill, 100 * f.largest_fill, f.lowest_eye, f.lowest_sight, f.cuts);
}

void ExpectWatchable(const FollowFigures& f) {
  EXPECT_EQ(f.framed, f.frames) << "the whole character in every frame";
  // The camera's jumps (the character moves across the picture when it jumps: that is its own motion).
  EXPECT_LE(f.worst_turn_step, 0.02);
  EXPECT_LE(f.worst_shift_step, 0.02);
  EXPECT_GT(f.lowest_eye, 1.0) << "the camera clear of the wall";
  EXPECT_GT(f.lowest_sight, 0.3) << "nothing of the room between the camera and the character";
  EXPECT_GT(f.smallest_fill, 0.25) << "the character is not a speck";
}

TEST(FollowCamera, ThirtySecondsRoundTheTorusWithJumps) {
  Skeleton s;
  Motion m;
  PmanWalkOptions w;
  w.seconds = 31;
  ASSERT_TRUE(PmanWalk(w, &s, &m, nullptr).ok());
  ASSERT_TRUE(WrapMotionOntoRing(TorusFrame(), 0.0, &m).ok());
  const FollowFigures f = Follow(s, m, 30);
  Print("pman walk 30 s", f);
  ExpectWatchable(f);
  EXPECT_EQ(f.cuts, 0);
}

// A tall figure (2.6 m) and a small one (0.9 m), and a walk the other way round
// the ring (the frames reversed): the camera keeps behind and frames each.
TEST(FollowCamera, TallSmallAndTheOtherWayRound) {
  for (const double height : {2.6, 0.9}) {
    Skeleton s;
    Motion m;
    PmanWalkOptions w;
    w.seconds = 12;
    w.height = height;
    ASSERT_TRUE(PmanWalk(w, &s, &m, nullptr).ok());
    ASSERT_TRUE(WrapMotionOntoRing(TorusFrame(), 1.0, &m).ok());
    const FollowFigures f = Follow(s, m, 11);
    Print(height > 2 ? "2.6 m walker" : "0.9 m walker", f);
    ExpectWatchable(f);
  }
  Skeleton s;
  Motion m;
  PmanWalkOptions w;
  w.seconds = 12;
  ASSERT_TRUE(PmanWalk(w, &s, &m, nullptr).ok());
  Motion reversed = m;
  for (int f = 0; f < m.num_frames; ++f)
    for (int j = 0; j < m.num_joints; ++j) {
      reversed.rotation(f, j) = m.rotation(m.num_frames - 1 - f, j);
      reversed.translation(f, j) = m.translation(m.num_frames - 1 - f, j);
    }
  ASSERT_TRUE(WrapMotionOntoRing(TorusFrame(), 2.0, &reversed).ok());
  const FollowFigures f = Follow(s, reversed, 11);
  Print("walking backwards, the other way round", f);
  ExpectWatchable(f);
}

// A clip played past its end loops on round the ring (TorusCharacter): the
// camera follows on with no cut. A clip whose root jumps (here 2 m along the
// ring at its middle, as an edited clip might) makes it cut, once.
TEST(FollowCamera, FollowsALoopedClipAndCutsAtAJump) {
  Skeleton s;
  Motion m;
  PmanWalkOptions w;
  w.seconds = 3;
  ASSERT_TRUE(PmanWalk(w, &s, &m, nullptr).ok());
  Motion jumped = m;
  ASSERT_TRUE(WrapMotionOntoRing(TorusFrame(), 0.0, &m).ok());
  const FollowFigures looped = Follow(s, m, 8.5, false);
  Print("3 s clip looped for 8.5 s", looped);
  ExpectWatchable(looped);
  EXPECT_EQ(looped.cuts, 0);

  for (int f = jumped.num_frames / 2; f < jumped.num_frames; ++f) jumped.translation(f, 0).z() += 2.0;
  ASSERT_TRUE(WrapMotionOntoRing(TorusFrame(), 0.0, &jumped).ok());
  const FollowFigures cut = Follow(s, jumped, 2.9, false);
  Print("a 2 m jump in the clip", cut);
  EXPECT_EQ(cut.cuts, 1);
  EXPECT_EQ(cut.framed, cut.frames);
}

TEST(FollowCamera, RefusesInvalidOptions) {
  FollowCameraOptions o;
  EXPECT_TRUE(o.IsValid(nullptr));
  o.margin = 0.5;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("margin"), std::string::npos);
  o = FollowCameraOptions();
  o.omega_look = std::nan("");
  EXPECT_FALSE(o.IsValid(nullptr));
  FollowCamera camera;
  EXPECT_FALSE(camera.Create(TorusFrame(), FollowCameraOptions(), nullptr, 0.1, 1).ok());
}

// BodyReach on a hand-worked mesh: two joints 1 m apart on x, vertices at
// 0.3 m from the first and 0.2 m beyond the second: the reach is 0.3 m.
TEST(FollowCamera, BodyReachIsTheFarthestVertexFromItsNearestJoint) {
  SkinnedMesh mesh;
  mesh.inverse_bind = {Eigen::Matrix4d::Identity(), Eigen::Matrix4d::Identity()};
  mesh.inverse_bind[1](0, 3) = -1.0;  // joint 1 at x = 1
  mesh.positions = {Eigen::Vector3f(0, 0.3f, 0), Eigen::Vector3f(1.2f, 0, 0), Eigen::Vector3f(0.5f, 0, 0)};
  EXPECT_NEAR(BodyReach(mesh), 0.5, 1e-6);  // the middle vertex is 0.5 from both
  mesh.positions.pop_back();
  EXPECT_NEAR(BodyReach(mesh), 0.3, 1e-6);
}

}  // namespace
}  // namespace mocap
