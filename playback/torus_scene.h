// Drawing the torus scene: the room (the inside of the torus of
// GroundSurface::TorusInside, tessellated from TorusFrame::Surface so its floor
// is the character's floor), the rolling ball and the two light markers, all
// shaded per pixel with Phong from two point lights:
//   colour = ka albedo + sum_i c_i / (1 + k d_i^2) * (kd max(N.L_i, 0) albedo + ks max(R_i.V, 0)^s)
// (R_i = reflect(-L_i, N), specular only where N.L_i > 0, linear RGB clamped to [0, 1]).
// Room albedo: an analytic tile pattern in the torus's (u, v) parameters times
// 3D value noise of the world position (no image files); pattern = 0 gives a
// plain albedo_a, which ShadeRoomReference reproduces on the CPU for tests.
// Ball albedo: octant checker + a band in the ball's own frame, so rolling shows.
// The character is drawn by Renderer::DrawSkinned (its one directional light is
// pointed from the body at the first light).
//
// Needs a current GL context; destroy before it.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <memory>
#include <string>
#include <vector>

#include "data/camera_rig.h"
#include "data/motion.h"
#include "data/skeleton.h"
#include "data/skinned_mesh.h"
#include "data/status.h"
#include "playback/camera_view.h"
#include "playback/follow_camera.h"
#include "playback/gpu_mesh.h"
#include "playback/render_target.h"
#include "playback/renderer.h"
#include "playback/shader.h"
#include "playback/spline.h"
#include "playback/torus_physics.h"

namespace mocap {

struct TorusLight {
  Eigen::Vector3f position = Eigen::Vector3f::Zero();  // world, m
  Eigen::Vector3f color = Eigen::Vector3f::Ones();     // linear RGB intensity
  float radius = 0.08f;                                // marker sphere, m
};

struct TorusShadingOptions {
  float ambient = 0.12f, diffuse = 0.85f, specular = 0.35f, shininess = 24.0f;
  float attenuation = 0.02f;  // k in 1 / (1 + k d^2), per m^2
  float pattern = 1.0f;       // 0: plain albedo_a; 1: tiles and noise
  Eigen::Vector3f albedo_a = Eigen::Vector3f(0.85f, 0.78f, 0.62f);
  Eigen::Vector3f albedo_b = Eigen::Vector3f(0.35f, 0.45f, 0.62f);
};

struct TorusSceneOptions {
  TorusFrame torus;
  int ring_segments = 256, tube_segments = 96;  // room tessellation, >= 8 each
  // The room is drawn in patches (4 ring x 24 tube segments at the defaults);
  // those whose bounding sphere lies outside the view frustum are skipped.
  bool cull_room = true;
  TorusShadingOptions shading;
  bool IsValid(std::string* error) const;
};

class TorusScene {
 public:
  Status Create(const TorusSceneOptions& options);
  void DrawRoom(const GlCamera& camera, const std::array<TorusLight, 2>& lights);
  void DrawBall(const GlCamera& camera, const Eigen::Vector3d& centre, const Eigen::Quaterniond& world_from_ball,
                double radius, const std::array<TorusLight, 2>& lights);
  void DrawLightMarkers(const GlCamera& camera, const std::array<TorusLight, 2>& lights);
  const TorusSceneOptions& options() const { return options_; }
  // Room patches drawn by the last DrawRoom, and in all.
  int room_patches_drawn() const { return patches_drawn_; }
  int room_patches() const { return static_cast<int>(patches_.size()); }

 private:
  struct Patch {
    int first_index = 0, count = 0;
    Eigen::Vector3f centre = Eigen::Vector3f::Zero();
    float radius = 0;
  };
  std::vector<Patch> patches_;
  int patches_drawn_ = 0;
  void Setup(const GlCamera& camera, const Eigen::Matrix4f& model, int mode, const std::array<TorusLight, 2>& lights);
  TorusSceneOptions options_;
  ShaderProgram program_;
  GpuMesh room_, sphere_;
  int loc_model_ = -1, loc_view_ = -1, loc_projection_ = -1, loc_mode_ = -1, loc_eye_ = -1, loc_terms_ = -1,
      loc_attenuation_ = -1, loc_pattern_ = -1, loc_albedo_a_ = -1, loc_albedo_b_ = -1, loc_color_ = -1;
  int loc_light_pos_[2] = {-1, -1}, loc_light_color_[2] = {-1, -1};
};

// The room's colour at a surface point for pattern = 0 (CPU, same formula as the shader).
Eigen::Vector3f ShadeRoomReference(const TorusShadingOptions& shading, const Eigen::Vector3f& point,
                                   const Eigen::Vector3f& normal, const Eigen::Vector3f& eye,
                                   const std::array<TorusLight, 2>& lights);

// A pinhole camera (no distortion) of horizontal field of view `hfov` (rad)
// at `eye` looking at `target` with `up` up in the image.
Camera LookAtCamera(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, const Eigen::Vector3d& up, int width,
                    int height, double hfov);

// The orbit camera's flight: a C2 cubic spline through keys in (u, v, r)
// (ring angle, tube angle, distance from the centre line), one lap per
// `period` seconds (looped) from ring angle `u0` at t = 0, weaving across the
// tube and breathing in r, always above head height (r <= 0.21 minor: the
// camera stays within 0.21 minor of the centre line);
// orientation from the path's tangent, tipped by `look_down` towards the
// tube's floor, with the explicit up = towards the centre line.
class OrbitPath {
 public:
  Status Create(const TorusFrame& torus, double period = 16.0, double look_down = 0.35, double u0 = 0.0);
  Eigen::Vector3d Position(double t) const;
  Eigen::Vector3d Tangent(double t) const;  // unit
  Camera CameraAt(double t, int width, int height, double hfov) const;

 private:
  Eigen::Vector3d FromParameters(const Eigen::VectorXd& uvr) const;
  TorusFrame torus_;
  CubicSpline path_;
  double period_ = 16.0, look_down_ = 0.35;
};

// kPov: from the character's eyes towards the ball (its own body is not drawn);
// kOrbit: OrbitPath's lap of the ring; kFollow: FollowCamera, third person.
enum class TorusCameraKind { kPov, kOrbit, kFollow };

// "pov", "orbit", "follow"; false for anything else.
bool ParseTorusCamera(const std::string& name, TorusCameraKind* kind);
const char* TorusCameraName(TorusCameraKind kind);

struct TorusPlayerOptions {
  int width = 640, height = 360;
  int msaa_samples = 0, supersample = 1;
  TorusCameraKind camera = TorusCameraKind::kPov;
  double hfov = 1.3;        // rad
  double dt = 1.0 / 240.0;  // engine step, s
  TorusSceneOptions scene;
  RollingBallOptions ball;
  TorusJumpOptions jump;
  double character_u0 = 0.0;  // where the clip starts on the ring (WrapMotionOntoRing is the caller's)
  // The orbit camera: one lap per orbit_period s, starting orbit_behind rad
  // of ring behind the character, so a walker at ~1.2 m/s stays in its view
  // for the first laps' seconds.
  double orbit_period = 30.0, orbit_behind = 0.45;
  // The follow camera's springs and framing (its width, height and hfov are the player's).
  FollowCameraOptions follow;
  // A picture-in-picture of the POV camera in the top right corner, a quarter
  // of the width and height (at least 16 px), framed by a 2 px white border.
  bool inset_pov = false;
  std::array<Eigen::Vector3d, 2> light_positions{Eigen::Vector3d(-5.4, 3.2, 1.0), Eigen::Vector3d(-4.0, 2.0, -3.9)};
  std::array<Eigen::Vector3d, 2> light_velocities{Eigen::Vector3d(0.6, 0.0, 1.1), Eigen::Vector3d(-0.9, 1.5, 0.4)};
  double light_restitution = 1.0;
  bool IsValid(std::string* error) const;
};

// Everything for `mocap play` and the bench: engine, objects, scene, character
// and render target. `skeleton`/`motion` are in the world already (wrapped onto
// the ring). Step with Advance(seconds), then Render().
class TorusPlayer {
 public:
  // Every mesh is drawn (each with its own skin over `skeleton`'s joints,
  // its base colour factor and texture); none: the procedural body.
  Status Create(const TorusPlayerOptions& options, const Skeleton& skeleton, const Motion& motion,
                const std::vector<SkinnedMesh>& meshes);
  Status Create(const TorusPlayerOptions& options, const Skeleton& skeleton, const Motion& motion,
                const SkinnedMesh* mesh = nullptr);  // null: procedural body
  void Advance(double seconds) { engine_.Advance(seconds); }
  // Draws the current state; rgba holds width*height*4 bytes (top row first).
  Status Render(unsigned char* rgba, size_t bytes);
  Camera CurrentCamera() const;
  void SetCamera(TorusCameraKind kind) { options_.camera = kind; }
  // The camera of `kind` at the current time, whichever is shown.
  Camera CameraOf(TorusCameraKind kind) const;
  const FollowCamera& follow_camera() const { return follow_; }
  TorusCameraKind camera() const { return options_.camera; }
  // The point of the torus's inside seen at pixel (x, y) of the current
  // camera (pixel centres at integers, top row 0), to 1e-9 m; false outside the image.
  bool SurfacePointAt(double x, double y, Eigen::Vector3d* point) const;
  // A click at pixel (x, y): the character jumps (at the next step, once on
  // the ground) to land over the surface point seen there (at most
  // TorusJumpOptions::max_jump_distance away). False when there is no such
  // direction (the point is straight above or below it).
  bool JumpTowardsPixel(double x, double y, Eigen::Vector3d* point = nullptr);
  double time() const { return engine_.time(); }
  const RollingBall& ball() const { return ball_; }
  const TorusCharacter& character() const { return character_; }
  const BouncingLight& light(int i) const { return *lights_[i]; }
  const TorusScene& scene() const { return scene_; }

 private:
  TorusPlayerOptions options_;
  Engine engine_;
  std::unique_ptr<BouncingLight> lights_[2];
  RollingBall ball_;
  TorusCharacter character_;
  OrbitPath orbit_;
  FollowCamera follow_;
  std::vector<SkinnedMesh> body_meshes_;
  int num_joints_ = 0;
  int head_ = 0;
  RenderTarget target_, inset_target_;
  std::vector<unsigned char> inset_rgba_;
  Status DrawView(const Camera& camera, bool draw_body, const std::array<TorusLight, 2>& lights);
  Renderer renderer_;
  TorusScene scene_;
  std::vector<std::unique_ptr<GpuSkinnedMesh>> bodies_;
  std::vector<Rigid3d> pose_;
  std::vector<std::vector<Eigen::Matrix4f>> skins_;  // per mesh
};

}  // namespace mocap
