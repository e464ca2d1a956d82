// Context, shaders, render targets and the camera projection: refusals first,
// then exact read-backs and the projection convention against Camera::Project.
#include "playback/render_target.h"

#include <gtest/gtest.h>

#include <memory>
#include <random>

#include "playback/camera_view.h"
#include "playback/gl_context.h"
#include "playback/shader.h"
#include "tests/support/gl_test_context.h"

namespace mocap {
namespace {

GlContext* Context() { return testing::TestGlContext(); }

TEST(GlContext, RefusesBadSizes) {
  std::unique_ptr<GlContext> context;
  Status s = GlContext::Create(0, 16, &context);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("OSMesa"), std::string::npos) << s.message();
  EXPECT_EQ(context, nullptr);
  ASSERT_NE(Context(), nullptr);  // leave this thread with the shared context current
}

TEST(GlContext, IsCore33OrNewer) {
  GlContext* context = Context();
  ASSERT_NE(context, nullptr);
  EXPECT_TRUE(context->core_profile());
  EXPECT_GE(context->major_version() * 10 + context->minor_version(), 33) << context->version_string();
  EXPECT_FALSE(context->renderer_string().empty());
  EXPECT_GE(context->max_samples(), 4);
  std::printf("[ info     ] OpenGL %s on %s\n", context->version_string().c_str(), context->renderer_string().c_str());
}

TEST(ShaderProgram, CompileErrorIsOneLineNamingTheStage) {
  ASSERT_NE(Context(), nullptr);
  ShaderProgram p;
  Status s = ShaderProgram::Build("broken", "#version 330 core\nvoid main() { gl_Position = vec4(0); }\n",
                                  "#version 330 core\nout vec4 c;\nvoid main() { c = undefined_thing; }\n", &p);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("shader 'broken': fragment stage:"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("undefined_thing"), std::string::npos) << s.message();
  EXPECT_EQ(s.message().find('\n'), std::string::npos) << s.message();
  EXPECT_FALSE(p);
  EXPECT_EQ(FoldLog("0:1(2): error: a\n\n  0:3(4): error: b  \n"), "0:1(2): error: a; 0:3(4): error: b");
}

TEST(RenderTarget, RefusesBadOptionsAndSmallBuffers) {
  std::string error;
  RenderTargetOptions o;
  EXPECT_TRUE(o.IsValid(&error));
  o.msaa_samples = 2;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("msaa_samples"), std::string::npos);
  o = {};
  o.supersample = 9;
  EXPECT_FALSE(o.IsValid(&error));
  o = {};
  o.width = 0;
  EXPECT_FALSE(o.IsValid(&error));
  o = {};
  o.width = 4096;
  o.supersample = 5;
  EXPECT_FALSE(o.IsValid(&error));

  ASSERT_NE(Context(), nullptr);
  RenderTarget target;
  std::vector<unsigned char> buffer(100);
  EXPECT_FALSE(target.ReadRgba(buffer.data(), buffer.size()).ok());
  o = {};
  o.msaa_samples = 3;
  Status s = target.Create(o);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("render target: msaa_samples"), std::string::npos) << s.message();
  o = {};
  o.width = 20;
  o.height = 10;
  ASSERT_TRUE(target.Create(o).ok());
  target.Begin(Eigen::Vector4f(0, 0, 0, 1));
  s = target.ReadRgba(buffer.data(), 20 * 10 * 4 - 1);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("needs 800"), std::string::npos) << s.message();
  EXPECT_FALSE(target.ReadGrey(nullptr, 200).ok());
}

// Every antialiasing mode reads back the clear colour exactly, in both formats.
TEST(RenderTarget, ClearColourReadsBackExactly) {
  ASSERT_NE(Context(), nullptr);
  const struct { int msaa, k; } modes[] = {{0, 1}, {4, 1}, {0, 4}, {4, 2}};
  const Eigen::Vector4f clear(51 / 255.f, 102 / 255.f, 204 / 255.f, 1.f);  // exact in 8 bits
  const unsigned char grey = static_cast<unsigned char>(std::lround(0.299 * 51 + 0.587 * 102 + 0.114 * 204));
  for (const auto& mode : modes) {
    RenderTargetOptions o;
    o.width = 37;  // odd sizes catch row-alignment and flip mistakes
    o.height = 23;
    o.msaa_samples = mode.msaa;
    o.supersample = mode.k;
    RenderTarget target;
    ASSERT_TRUE(target.Create(o).ok());
    std::vector<unsigned char> rgba(37 * 23 * 4, 7), g(37 * 23, 7);
    for (int frame = 0; frame < 2; ++frame) {  // the second frame reuses every object
      target.Begin(clear);
      ASSERT_TRUE(target.ReadRgba(rgba.data(), rgba.size()).ok());
      ASSERT_TRUE(target.ReadGrey(g.data(), g.size()).ok());
      for (size_t i = 0; i < rgba.size(); i += 4) {
        ASSERT_EQ(rgba[i], 51) << "msaa " << mode.msaa << " k " << mode.k;
        ASSERT_EQ(rgba[i + 1], 102);
        ASSERT_EQ(rgba[i + 2], 204);
        ASSERT_EQ(rgba[i + 3], 255);
      }
      for (unsigned char v : g) ASSERT_EQ(v, grey) << "msaa " << mode.msaa << " k " << mode.k;
    }
  }
}

Camera TestCamera() {
  Camera c;
  c.name = "cam";
  c.width = 640;
  c.height = 480;
  c.K << 700, 0.5, 331.25, 0, 710, 228.75, 0, 0, 1;  // skew and off-centre principal point on purpose
  c.cam_from_world = Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized())),
                             Eigen::Vector3d(0.2, -0.1, 3.0));
  return c;
}

TEST(GlCamera, RefusesBadCameras) {
  GlCamera g;
  Camera c = TestCamera();
  EXPECT_TRUE(MakeGlCamera(c, 0.1, 50, &g).ok());
  EXPECT_FALSE(MakeGlCamera(c, 0.0, 50, &g).ok());
  EXPECT_FALSE(MakeGlCamera(c, 2.0, 1.0, &g).ok());
  c.K(0, 0) = -1;
  Status s = MakeGlCamera(c, 0.1, 50, &g);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("camera 'cam'"), std::string::npos);
  c = TestCamera();
  c.width = 0;
  EXPECT_FALSE(MakeGlCamera(c, 0.1, 50, &g).ok());
  c = TestCamera();
  c.cam_from_world.translation.x() = NAN;
  EXPECT_FALSE(MakeGlCamera(c, 0.1, 50, &g).ok());
}

// The GL pipeline's window coordinates (u_win, v_win bottom-up) for a point, in
// double, against Camera::Project: u = u_win - 0.5, v = H - v_win - 0.5. Also
// near -> depth -1 and far -> +1.
TEST(GlCamera, ProjectionMatchesCameraProject) {
  const Camera c = TestCamera();
  const Eigen::Matrix4d P = ProjectionFromIntrinsics(c.K, c.width, c.height, 0.1, 20.0);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> xy(-1.0, 1.0);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d p_world(xy(rng), xy(rng), xy(rng) - 1);
    Eigen::Vector2d px;
    ASSERT_TRUE(c.Project(p_world, &px));
    const Eigen::Vector4d clip = P * (c.cam_from_world * p_world).homogeneous();
    const Eigen::Vector3d ndc = clip.head<3>() / clip.w();
    const double u_win = (ndc.x() + 1) / 2 * c.width, v_win = (ndc.y() + 1) / 2 * c.height;
    EXPECT_NEAR(u_win - 0.5, px.x(), 1e-9);
    EXPECT_NEAR(c.height - v_win - 0.5, px.y(), 1e-9);
  }
  for (double z : {0.1, 20.0}) {
    const Eigen::Vector4d clip = P * Eigen::Vector4d(0.3, -0.2, z, 1);
    EXPECT_NEAR(clip.z() / clip.w(), z == 0.1 ? -1 : 1, 1e-12);
    EXPECT_NEAR(clip.w(), z, 1e-12);
  }
}

}  // namespace
}  // namespace mocap
