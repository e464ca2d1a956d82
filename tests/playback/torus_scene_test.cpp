// The torus scene's frames against independent expectations: the room's
// per-pixel Phong against the analytic value at the exact torus point each
// pixel's ray hits; the POV camera's centre ray through the ball; determinism.
#include "playback/torus_scene.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "data/pman.h"
#include "data/procedural_body.h"
#include "tests/support/gl_test_context.h"
#include "tests/support/test_paths.h"

namespace mocap {
namespace {

TEST(TorusScene, RefusesInvalidOptions) {
  TorusSceneOptions o;
  o.torus.major = 1;
  o.torus.minor = 2;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  o = TorusSceneOptions();
  o.ring_segments = 3;
  EXPECT_FALSE(o.IsValid(&why));
  TorusPlayerOptions p;
  p.light_positions[0] = Eigen::Vector3d(0, 10, 0);  // outside the tube
  EXPECT_FALSE(p.IsValid(&why));
  p = TorusPlayerOptions();
  p.width = 0;
  EXPECT_FALSE(p.IsValid(&why));
}

// First crossing of the ray with the torus wall, from inside (bisection on HeightAbove).
bool HitTorus(const GroundSurface& g, const Eigen::Vector3d& o, const Eigen::Vector3d& d, Eigen::Vector3d* hit) {
  double lo = 0, hi = -1;
  for (double s = 0.01; s < 30; s += 0.01)
    if (g.HeightAbove(o + s * d) < 0) {
      lo = s - 0.01;
      hi = s;
      break;
    }
  if (hi < 0) return false;
  for (int i = 0; i < 60; ++i) {
    const double m = 0.5 * (lo + hi);
    (g.HeightAbove(o + m * d) < 0 ? hi : lo) = m;
  }
  *hit = o + lo * d;
  return true;
}

TEST(TorusScene, RoomPixelsMatchAnalyticPhong) {
  ASSERT_NE(testing::TestGlContext(), nullptr);
  TorusSceneOptions so;
  so.shading.pattern = 0;
  TorusScene scene;
  ASSERT_TRUE(scene.Create(so).ok());
  RenderTargetOptions ro;
  ro.width = 320;
  ro.height = 240;
  RenderTarget target;
  ASSERT_TRUE(target.Create(ro).ok());
  std::array<TorusLight, 2> lights;
  lights[0].position = Eigen::Vector3f(-5.5f, 1.2f, 0.8f);
  lights[0].color = Eigen::Vector3f(1.0f, 0.9f, 0.8f);
  lights[1].position = Eigen::Vector3f(-6.3f, 3.5f, -1.2f);
  lights[1].color = Eigen::Vector3f(0.5f, 0.6f, 1.0f);
  const Eigen::Vector3d eye(-6.4, 2.2, -1.5);
  const Camera cam = LookAtCamera(eye, Eigen::Vector3d(-5.6, 0.3, 1.0), Eigen::Vector3d::UnitY(), 320, 240, 1.3);
  GlCamera gl;
  ASSERT_TRUE(MakeGlCamera(cam, 0.03, 40, &gl).ok());
  target.Begin(Eigen::Vector4f(0, 0, 0, 1));
  scene.DrawRoom(gl, lights);
  std::vector<unsigned char> rgba(320 * 240 * 4);
  ASSERT_TRUE(target.ReadRgba(rgba.data(), rgba.size()).ok());
  const GroundSurface g = so.torus.Ground();
  const Rigid3d world_from_cam = cam.cam_from_world.Inverse();
  std::vector<double> errors;
  for (int v = 5; v < 240; v += 10)
    for (int u = 5; u < 320; u += 10) {
      const Eigen::Vector3d ray_cam((u - cam.K(0, 2)) / cam.K(0, 0), (v - cam.K(1, 2)) / cam.K(1, 1), 1.0);
      const Eigen::Vector3d dir = (world_from_cam.rotation * ray_cam).normalized();
      Eigen::Vector3d hit;
      ASSERT_TRUE(HitTorus(g, eye, dir, &hit)) << u << "," << v;
      const Eigen::Vector3f expect =
          ShadeRoomReference(so.shading, hit.cast<float>(), g.Up(hit).cast<float>(), eye.cast<float>(), lights);
      const unsigned char* px = &rgba[(v * 320 + u) * 4];
      for (int c = 0; c < 3; ++c) errors.push_back(std::abs(px[c] / 255.0 - expect[c]));
    }
  std::sort(errors.begin(), errors.end());
  const double median = errors[errors.size() / 2], p99 = errors[errors.size() * 99 / 100];
  std::printf("[ figures  ] room vs analytic Phong: median %.4f, 99%% %.4f, max %.4f (of 1)\n", median, p99,
              errors.back());
  EXPECT_LT(median, 2.0 / 255);
  EXPECT_LT(p99, 6.0 / 255);
  // And the image is lit, not flat: the two lights make a range of values.
  EXPECT_GT(*std::max_element(rgba.begin(), rgba.end()), 150);
}

TEST(TorusScene, PovCameraLooksAtTheBallAndFramesAreDeterministic) {
  ASSERT_NE(testing::TestGlContext(), nullptr);
  Skeleton s;
  Motion m;
  PmanWalkOptions w;
  w.seconds = 3;
  ASSERT_TRUE(PmanWalk(w, &s, &m, nullptr).ok());
  TorusPlayerOptions po;
  po.width = 160;
  po.height = 96;
  ASSERT_TRUE(WrapMotionOntoRing(po.scene.torus, po.character_u0, &m).ok());
  const auto run = [&](std::vector<unsigned char>* last, double* miss, double* centre_pixel_redness) {
    TorusPlayer player;
    ASSERT_TRUE(player.Create(po, s, m).ok());
    std::vector<unsigned char> rgba(160 * 96 * 4);
    *miss = 0;
    for (int f = 0; f < 10; ++f) {
      player.Advance(1.0 / 10);
      ASSERT_TRUE(player.Render(rgba.data(), rgba.size()).ok());
      const Camera cam = player.CurrentCamera();
      const Rigid3d world_from_cam = cam.cam_from_world.Inverse();
      const Eigen::Vector3d o = world_from_cam.translation;
      const Eigen::Vector3d d = world_from_cam.rotation * Eigen::Vector3d::UnitZ();
      const Eigen::Vector3d to_ball = player.ball().centre() - o;
      const double off_axis = (to_ball - to_ball.dot(d) * d).norm();
      EXPECT_GT(to_ball.dot(d), 0);
      *miss = std::max(*miss, off_axis / player.ball().radius());
    }
    // The centre pixel shows the ball (its colours are red, white or blue; the room is beige/blue-grey tiles under warm
    // light).
    const unsigned char* px = &rgba[(48 * 160 + 80) * 4];
    *centre_pixel_redness = px[0] - 0.5 * (px[1] + px[2]);
    *last = rgba;
  };
  std::vector<unsigned char> a, b;
  double miss_a = 0, miss_b = 0, red_a = 0, red_b = 0;
  run(&a, &miss_a, &red_a);
  run(&b, &miss_b, &red_b);
  EXPECT_LT(miss_a, 1e-6);  // the centre ray passes within 1e-6 radii of the ball's centre
  EXPECT_TRUE(a == b);
}

// A click: floor points chosen here (on the torus's own surface, a metre or
// two around the character) are projected by the current camera; the point
// seen at that pixel is the chosen one, and a click there makes the
// character jump to it: its centre of mass comes down over the point.
TEST(TorusScene, ClickOnTheFloorJumpsTowardsIt) {
  ASSERT_NE(testing::TestGlContext(), nullptr);
  Skeleton s;
  Motion m;
  PmanWalkOptions w;
  w.seconds = 6;
  ASSERT_TRUE(PmanWalk(w, &s, &m, nullptr).ok());
  TorusPlayerOptions po;
  po.width = 320;
  po.height = 180;
  po.camera = TorusCameraKind::kOrbit;
  po.jump.enabled = false;  // only clicks jump
  ASSERT_TRUE(WrapMotionOntoRing(po.scene.torus, po.character_u0, &m).ok());
  TorusPlayer player;
  ASSERT_TRUE(player.Create(po, s, m).ok());
  player.Advance(0.5);
  const TorusFrame& t = po.scene.torus;
  int checked = 0;
  double worst = 0;
  Eigen::Vector2d click_pixel(-1, -1);
  Eigen::Vector3d click_point = Eigen::Vector3d::Constant(NAN);  // set with click_pixel
  for (const TorusCameraKind kind : {TorusCameraKind::kPov, TorusCameraKind::kOrbit}) {
    player.SetCamera(kind);
    const Camera cam = player.CurrentCamera();
    const GroundSurface g = t.Ground();
    const Eigen::Vector3d eye = cam.center_in_world();
    for (double u = -M_PI; u <= M_PI; u += 0.05)
      for (double v = -2.0; v <= 2.0; v += 0.25) {
        const Eigen::Vector3d q = t.Surface(u, v);
        Eigen::Vector2d px;
        if (!cam.Project(q, &px) || px.x() < 0 || px.y() < 0 || px.x() > cam.width - 1 || px.y() > cam.height - 1)
          continue;
        if ((cam.cam_from_world * q).z() <= 0) continue;
        bool visible = true;  // the sight line stays inside the tube up to q
        for (int k = 1; k < 1000 && visible; ++k) visible = g.HeightAbove(eye + (q - eye) * (k / 1000.0)) > 0;
        if (!visible) continue;
        Eigen::Vector3d seen;
        ASSERT_TRUE(player.SurfacePointAt(px.x(), px.y(), &seen));
        worst = std::max(worst, (seen - q).norm());
        ++checked;
        if (kind == TorusCameraKind::kOrbit && click_pixel.x() < 0 && std::abs(v) < 0.3 && (q - eye).norm() < 4.0) {
          click_pixel = px;
          click_point = q;
        }
      }
  }
  EXPECT_GT(checked, 40);
  EXPECT_LT(worst, 1e-6) << "over " << checked << " points";
  Eigen::Vector3d none;
  EXPECT_FALSE(player.SurfacePointAt(-5, 10, &none));
  ASSERT_GE(click_pixel.x(), 0) << "the chosen click point is in the orbit camera's view";

  std::vector<Rigid3d> pose;
  player.character().Pose(&pose);
  Eigen::Vector3d expected = click_point - pose[0].translation;
  expected.y() = 0;
  expected.normalize();
  Eigen::Vector3d seen;
  ASSERT_TRUE(player.JumpTowardsPixel(click_pixel.x(), click_pixel.y(), &seen));
  EXPECT_LT((seen - click_point).norm(), 1e-6);
  player.Advance(1.0 / 60);
  ASSERT_TRUE(player.character().in_flight());
  EXPECT_EQ(player.character().requested_jumps(), 1);
  while (player.character().in_flight()) player.Advance(1.0 / 240);
  // Landed over the clicked point: along the floor within 1 cm (the point is within max_jump_distance).
  Eigen::Vector3d across = player.character().body().position - click_point;
  across.y() = 0;
  EXPECT_LT(across.norm(), 0.01) << player.character().body().position.transpose() << " vs " << click_point.transpose();
  Eigen::Vector3d travelled = player.character().body().position - pose[0].translation;
  travelled.y() = 0;
  EXPECT_GT(travelled.normalized().dot(expected), std::cos(5.0 * M_PI / 180));
}

// Frames of the pman walk in the torus from the three cameras (pov, orbit, follow), `frames` steps of 1/10 s.
std::vector<std::vector<unsigned char>> TorusFrames(TorusPlayerOptions po, int frames, int* drawn, int* patches) {
  Skeleton s;
  Motion m;
  PmanWalkOptions w;
  w.seconds = 4;
  EXPECT_TRUE(PmanWalk(w, &s, &m, nullptr).ok());
  EXPECT_TRUE(WrapMotionOntoRing(po.scene.torus, po.character_u0, &m).ok());
  std::vector<std::vector<unsigned char>> out;
  for (const TorusCameraKind kind : {TorusCameraKind::kPov, TorusCameraKind::kOrbit, TorusCameraKind::kFollow}) {
    po.camera = kind;
    TorusPlayer player;
    EXPECT_TRUE(player.Create(po, s, m).ok());
    std::vector<unsigned char> rgba(static_cast<size_t>(po.width) * po.height * 4);
    for (int f = 0; f < frames; ++f) {
      player.Advance(1.0 / 10);
      EXPECT_TRUE(player.Render(rgba.data(), rgba.size()).ok());
      out.push_back(rgba);
      if (drawn) *drawn += player.scene().room_patches_drawn();
      if (patches) *patches += player.scene().room_patches();
    }
  }
  return out;
}

// The room is drawn in patches and those outside the view frustum are
// skipped: that changes no pixel of any frame, and does skip most patches.
TEST(TorusScene, RoomCullingChangesNoPixel) {
  ASSERT_NE(testing::TestGlContext(), nullptr);
  TorusPlayerOptions po;
  po.width = 320;
  po.height = 180;
  int drawn = 0, patches = 0;
  const auto culled = TorusFrames(po, 25, &drawn, &patches);
  po.scene.cull_room = false;
  const auto all = TorusFrames(po, 25, nullptr, nullptr);
  ASSERT_EQ(culled.size(), all.size());
  int different = 0;
  for (size_t i = 0; i < culled.size(); ++i) different += culled[i] != all[i];
  EXPECT_EQ(different, 0) << "of " << culled.size() << " frames";
  EXPECT_LT(drawn, patches / 2);
  std::printf("[ figures  ] %zu frames identical with culling; %.1f %% of the room's patches drawn\n", culled.size(),
              100.0 * drawn / patches);
}

// Golden frames: the scene after 2.5 s from the three cameras at 320x180 against
// PNGs in tests/playback/golden/ (written by this test with MOCAP_UPDATE_GOLDEN=1
// and looked at by eye). Another Mesa or CPU may round differently: each
// frame's mean |difference| within 1/255 and 99.5 % of its pixels within 12/255.
TEST(TorusScene, GoldenFrames) {
  ASSERT_NE(testing::TestGlContext(), nullptr);
  TorusPlayerOptions po;
  po.width = 320;
  po.height = 180;
  const auto frames = TorusFrames(po, 25, nullptr, nullptr);
  const bool update = std::getenv("MOCAP_UPDATE_GOLDEN") != nullptr;
  const char* names[3] = {"torus_pov.png", "torus_orbit.png", "torus_follow.png"};
  for (int k = 0; k < 3; ++k) {
    const std::vector<unsigned char>& rgba = frames[25 * k + 24];
    cv::Mat rgb;
    cv::cvtColor(cv::Mat(po.height, po.width, CV_8UC4, const_cast<unsigned char*>(rgba.data())), rgb,
                 cv::COLOR_RGBA2BGR);
    const std::string path = testing::TestFile(std::string("playback/golden/") + names[k]);
    if (update) {
      ASSERT_TRUE(cv::imwrite(path, rgb));
    }
    const cv::Mat golden = cv::imread(path, cv::IMREAD_COLOR);
    ASSERT_FALSE(golden.empty()) << path;
    ASSERT_EQ(golden.size(), rgb.size());
    cv::Mat diff;
    cv::absdiff(golden, rgb, diff);
    const double mean = cv::mean(diff.reshape(1))[0];
    const int off = cv::countNonZero(diff.reshape(1) > 12);
    EXPECT_LE(mean, 1.0) << names[k];
    EXPECT_LE(off, 0.005 * diff.total() * 3) << names[k];
    std::printf("[ figures  ] %s: mean |difference| %.3f / 255, %d channel values beyond 12\n", names[k], mean, off);
  }
}

// The orbit camera: its view direction is the path's tangent tipped by
// look_down towards the floor, its image up is the explicit up (towards the
// centre line), it stays above head height, and the walking character starts
// in its view.
TEST(TorusScene, OrbitCameraFollowsItsPathAndSeesTheWalker) {
  const TorusFrame t;
  OrbitPath orbit;
  ASSERT_TRUE(orbit.Create(t, 30.0, 0.35, -0.45).ok());
  const GroundSurface g = t.Ground();
  double worst_forward = 0, worst_up = 0, lowest = 1e9;
  for (double time = 0; time < 60; time += 0.37) {
    const Camera cam = orbit.CameraAt(time, 320, 180, 1.3);
    const Rigid3d world_from_cam = cam.cam_from_world.Inverse();
    const Eigen::Vector3d eye = orbit.Position(time);
    EXPECT_LT((world_from_cam.translation - eye).norm(), 1e-9);
    const Eigen::Vector3d d = -g.Up(eye);  // towards the floor under the camera
    const Eigen::Vector3d forward = (orbit.Tangent(time) + 0.35 * d).normalized();
    worst_forward = std::max(worst_forward, (world_from_cam.rotation * Eigen::Vector3d::UnitZ() - forward).norm());
    // OpenCV camera: image up is -y; it lies in the plane of forward and the explicit up -d.
    const Eigen::Vector3d image_up = world_from_cam.rotation * -Eigen::Vector3d::UnitY();
    worst_up = std::max(worst_up, std::abs(image_up.dot(forward.cross(-d).normalized())));
    EXPECT_GT(image_up.dot(-d), 0);
    lowest = std::min(lowest, g.HeightAbove(eye));
  }
  EXPECT_LT(worst_forward, 1e-6);
  EXPECT_LT(worst_up, 1e-6);
  EXPECT_GT(lowest, 1.9);  // the walker's head is at 1.8 m at most

  ASSERT_NE(testing::TestGlContext(), nullptr);
  Skeleton s;
  Motion m;
  PmanWalkOptions w;
  w.seconds = 6;
  ASSERT_TRUE(PmanWalk(w, &s, &m, nullptr).ok());
  TorusPlayerOptions po;
  po.width = 320;
  po.height = 180;
  po.camera = TorusCameraKind::kOrbit;
  po.jump.enabled = false;
  ASSERT_TRUE(WrapMotionOntoRing(po.scene.torus, po.character_u0, &m).ok());
  TorusPlayer player;
  ASSERT_TRUE(player.Create(po, s, m).ok());
  int seen = 0, steps = 0;
  for (; player.time() < 5.0; ++steps) {
    player.Advance(0.25);
    std::vector<Rigid3d> pose;
    player.character().Pose(&pose);
    Eigen::Vector2d px;
    const Camera cam = player.CurrentCamera();
    seen += cam.Project(pose[0].translation, &px) && (cam.cam_from_world * pose[0].translation).z() > 0 &&
            px.x() >= 0 && px.y() >= 0 && px.x() < 320 && px.y() < 180;
  }
  EXPECT_EQ(seen, steps) << "the walker's root in the orbit camera's image for the first 5 s";
}

}  // namespace
}  // namespace mocap

namespace mocap {
namespace {

// The pman walk of `seconds` on the ring, for a 320x180 player from the follow camera, no jumps.
Status FollowedWalk(double seconds, Skeleton* s, Motion* m, TorusPlayerOptions* po) {
  PmanWalkOptions w;
  w.seconds = seconds;
  MOCAP_RETURN_IF_ERROR(PmanWalk(w, s, m, nullptr));
  *po = TorusPlayerOptions();
  po->width = 320;
  po->height = 180;
  po->camera = TorusCameraKind::kFollow;
  po->jump.enabled = false;
  return WrapMotionOntoRing(po->scene.torus, po->character_u0, m);
}

// The follow camera shows the character: pixels of the (green) body in every
// frame of a 3 s walk, and the POV
// inset, top right inside a white border, is the POV camera's own frame made
// small (its mean colour within 6/255 of the full-size POV frame box-filtered
// to the inset's size).
TEST(TorusScene, FollowCameraShowsTheCharacterAndTheInsetIsThePov) {
  ASSERT_NE(testing::TestGlContext(), nullptr);
  Skeleton s;
  Motion m;
  TorusPlayerOptions po;
  ASSERT_TRUE(FollowedWalk(4, &s, &m, &po).ok());
  TorusPlayerOptions with_inset = po;
  with_inset.inset_pov = true;
  SkinnedMesh green;
  ProceduralBodyOptions bo;
  bo.color = {0.1f, 0.9f, 0.1f, 1.0f};
  ASSERT_TRUE(BuildProceduralBody(s, bo, &green).ok());
  TorusPlayer player, inset_player, pov_player;
  ASSERT_TRUE(player.Create(po, s, m, &green).ok());
  ASSERT_TRUE(inset_player.Create(with_inset, s, m, &green).ok());
  TorusPlayerOptions pov = po;
  pov.camera = TorusCameraKind::kPov;
  ASSERT_TRUE(pov_player.Create(pov, s, m, &green).ok());
  std::vector<unsigned char> rgba(320 * 180 * 4), inset(320 * 180 * 4), full_pov(320 * 180 * 4);
  int frames_with_body = 0;
  double worst_inset = 0;
  for (int f = 0; f < 30; ++f) {
    for (TorusPlayer* p : {&player, &inset_player, &pov_player}) p->Advance(0.1);
    ASSERT_TRUE(player.Render(rgba.data(), rgba.size()).ok());
    ASSERT_TRUE(inset_player.Render(inset.data(), inset.size()).ok());
    ASSERT_TRUE(pov_player.Render(full_pov.data(), full_pov.size()).ok());
    // The body is green, a colour nothing else in the scene has.
    int body = 0;
    for (size_t i = 0; i < rgba.size(); i += 4) body += rgba[i + 1] > rgba[i] + 40 && rgba[i + 1] > rgba[i + 2] + 40;
    frames_with_body += body > 200;
    // Outside the inset the two frames are the same picture.
    const int iw = 80, ih = 45, x0 = 320 - iw - 4, y0 = 4;
    size_t differ = 0;
    for (int y = 0; y < 180; ++y)
      for (int x = 0; x < 320; ++x) {
        if (x >= x0 - 2 && x < x0 + iw + 2 && y >= y0 - 2 && y < y0 + ih + 2) continue;
        const size_t k = (static_cast<size_t>(y) * 320 + x) * 4;
        differ += rgba[k] != inset[k] || rgba[k + 1] != inset[k + 1] || rgba[k + 2] != inset[k + 2];
      }
    EXPECT_EQ(differ, 0u) << "frame " << f;
    // The border is white; the inset's mean colour is the POV frame's.
    EXPECT_EQ(inset[(static_cast<size_t>(y0 - 1) * 320 + x0 + 10) * 4], 255);
    double mean_inset[3] = {0, 0, 0}, mean_pov[3] = {0, 0, 0};
    for (int y = 0; y < ih; ++y)
      for (int x = 0; x < iw; ++x)
        for (int c = 0; c < 3; ++c) mean_inset[c] += inset[(static_cast<size_t>(y0 + y) * 320 + x0 + x) * 4 + c];
    for (size_t i = 0; i < full_pov.size(); i += 4)
      for (int c = 0; c < 3; ++c) mean_pov[c] += full_pov[i + c];
    for (int c = 0; c < 3; ++c)
      worst_inset = std::max(worst_inset, std::abs(mean_inset[c] / (iw * ih) - mean_pov[c] / (320 * 180)));
  }
  EXPECT_EQ(frames_with_body, 30);
  EXPECT_LT(worst_inset, 6.0);
  std::printf("[ figures  ] follow: the body in %d/30 frames; inset mean colour within %.2f/255 of the POV frame's\n",
              frames_with_body, worst_inset);
}

}  // namespace
}  // namespace mocap

namespace mocap {
namespace {

// A character of two meshes (the procedural body's triangles split in two, one
// half green, one half magenta (colours nothing else in the scene has), each
// with its own copy of the skin): the player draws both, from the follow camera.
TEST(TorusScene, EveryMeshOfTheCharacterIsDrawn) {
  ASSERT_NE(testing::TestGlContext(), nullptr);
  Skeleton s;
  Motion m;
  TorusPlayerOptions po;
  ASSERT_TRUE(FollowedWalk(2, &s, &m, &po).ok());
  SkinnedMesh whole;
  ASSERT_TRUE(BuildProceduralBody(s, ProceduralBodyOptions(), &whole).ok());
  std::vector<SkinnedMesh> halves(2, whole);
  const size_t cut = (whole.indices.size() / 6) * 3;
  halves[0].indices.assign(whole.indices.begin(), whole.indices.begin() + cut);
  halves[1].indices.assign(whole.indices.begin() + cut, whole.indices.end());
  halves[0].base_color_factor = {0.1f, 0.9f, 0.1f, 1.0f};
  halves[1].base_color_factor = {0.9f, 0.1f, 0.9f, 1.0f};
  TorusPlayer player;
  ASSERT_TRUE(player.Create(po, s, m, halves).ok());
  player.Advance(1.0);
  std::vector<unsigned char> rgba(320 * 180 * 4);
  ASSERT_TRUE(player.Render(rgba.data(), rgba.size()).ok());
  const auto count = [&](int* green, int* magenta) {
    *green = *magenta = 0;
    for (size_t i = 0; i < rgba.size(); i += 4) {
      *green += rgba[i + 1] > rgba[i] + 40 && rgba[i + 1] > rgba[i + 2] + 40;
      *magenta += rgba[i] > rgba[i + 1] + 40 && rgba[i + 2] > rgba[i + 1] + 40;
    }
  };
  int green = 0, magenta = 0;
  count(&green, &magenta);
  std::printf("[ figures  ] two meshes: %d green and %d magenta pixels\n", green, magenta);
  EXPECT_GT(green, 100);
  EXPECT_GT(magenta, 100);
  // The first mesh alone: no magenta anywhere (the count sees only the second mesh).
  TorusPlayer first_only;
  ASSERT_TRUE(first_only.Create(po, s, m, std::vector<SkinnedMesh>{halves[0]}).ok());
  first_only.Advance(1.0);
  ASSERT_TRUE(first_only.Render(rgba.data(), rgba.size()).ok());
  count(&green, &magenta);
  EXPECT_EQ(magenta, 0);
  // A mesh whose skin does not fit the skeleton is refused, not drawn wrong.
  halves[1].inverse_bind.pop_back();
  TorusPlayer refused;
  const Status st = refused.Create(po, s, m, halves);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("mesh"), std::string::npos) << st.message();
}

}  // namespace
}  // namespace mocap
