// A whole frame as the studio will draw it (a lit skinned body, 40 marker
// spheres, MSAA + supersampling): deterministic, and reusing objects changes nothing.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <memory>

#include "data/kinematics.h"
#include "data/model_files.h"
#include "data/procedural_body.h"
#include "playback/camera_view.h"
#include "playback/gl_context.h"
#include "playback/render_target.h"
#include "playback/renderer.h"
#include "playback/skinning.h"
#include "tests/support/gl_test_context.h"

namespace mocap {
namespace {

GlContext* Context() { return testing::TestGlContext(); }

struct Scene {
  Skeleton skeleton;
  SkinnedMesh body;
  std::vector<Rigid3d> world_from_joint;
  std::vector<SphereInstance> markers;
  Camera camera;
};

Scene MakeScene() {
  Scene s;
  EXPECT_TRUE(LoadBuiltinSkeleton(&s.skeleton).ok());
  EXPECT_TRUE(BuildProceduralBody(s.skeleton, {}, &s.body).ok());
  RestPose(s.skeleton, &s.world_from_joint);
  // 40 markers spread over the joints, 14 mm diameter, a little off each joint.
  for (int i = 0; i < 40; ++i) {
    const Eigen::Vector3d p =
        s.world_from_joint[i % s.skeleton.num_joints()] * Eigen::Vector3d(0.03, 0.01 * (i % 3), 0.04);
    SphereInstance m;
    m.center_in_world = {static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())};
    m.radius = 0.007f;
    m.color = {1, 1, 1, 1};
    s.markers.push_back(m);
  }
  s.camera.name = "cam";
  s.camera.width = 320;
  s.camera.height = 256;
  s.camera.K << 300, 0, 159.5, 0, 300, 127.5, 0, 0, 1;
  s.camera.cam_from_world = CamFromWorldLookAt(Eigen::Vector3d(0.8, 1.3, 2.6), Eigen::Vector3d(0, 0.9, 0));
  return s;
}

// Renders with freshly made GL objects, `frames` times into the same target; returns every frame.
std::vector<std::vector<unsigned char>> Render(const Scene& s, int frames) {
  GlCamera cam;
  EXPECT_TRUE(MakeGlCamera(s.camera, 0.1, 20, &cam).ok());
  RenderTargetOptions o;
  o.width = s.camera.width;
  o.height = s.camera.height;
  o.msaa_samples = 4;
  o.supersample = 2;
  RenderTarget target;
  Renderer renderer;
  GpuSkinnedMesh body;
  SphereBatch markers;
  EXPECT_TRUE(target.Create(o).ok());
  EXPECT_TRUE(renderer.Create().ok());
  EXPECT_TRUE(body.Upload(s.body, s.skeleton.num_joints()).ok());
  EXPECT_TRUE(markers.Create().ok());
  std::vector<Eigen::Matrix4f> skin;
  ComputeSkinMatrices(s.world_from_joint, s.body, &skin);
  std::vector<std::vector<unsigned char>> out;
  for (int f = 0; f < frames; ++f) {
    EXPECT_TRUE(markers.Update(s.markers).ok());
    target.Begin(Eigen::Vector4f(0.1f, 0.1f, 0.15f, 1));
    EXPECT_TRUE(renderer.DrawSkinned(cam, body, skin).ok());
    renderer.DrawSpheres(cam, markers);
    out.emplace_back(static_cast<size_t>(o.width) * o.height * 4);
    EXPECT_TRUE(target.ReadRgba(out.back().data(), out.back().size()).ok());
  }
  return out;
}

TEST(Scene, RendersAreByteIdentical) {
  ASSERT_NE(Context(), nullptr);
  const Scene s = MakeScene();
  const auto first = Render(s, 3);
  const auto again = Render(s, 1);
  ASSERT_EQ(first.size(), 3u);
  EXPECT_TRUE(first[0] == first[1]);
  EXPECT_TRUE(first[0] == first[2]);
  EXPECT_TRUE(first[0] == again[0]);
  // And the frame is not trivially empty: the body and bright markers are in it.
  int bright = 0, background = 0;
  for (size_t i = 0; i < first[0].size(); i += 4) {
    bright += first[0][i] > 200 && first[0][i + 1] > 200 && first[0][i + 2] > 200;
    background += first[0][i] == 26 && first[0][i + 1] == 26 && first[0][i + 2] == 38;
  }
  EXPECT_GT(bright, 40);
  if (const char* dump = std::getenv("MOCAP_DUMP_PPM")) {  // for a look by eye
    FILE* f = std::fopen(dump, "wb");
    std::fprintf(f, "P6 %d %d 255\n", s.camera.width, s.camera.height);
    for (size_t i = 0; i < first[0].size(); i += 4) std::fwrite(&first[0][i], 1, 3, f);
    std::fclose(f);
  }
  EXPECT_GT(background, 320 * 256 / 2);
  EXPECT_LT(background, 320 * 256 - 2000);
}

}  // namespace
}  // namespace mocap
