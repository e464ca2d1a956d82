// Instanced ray-cast spheres: the grey-weighted centroid of a rendered disc
// against the exact image of the sphere (the centre of its silhouette ellipse,
// from the tangent cone) and against Camera::Project of its centre.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>

#include "playback/camera_view.h"
#include "playback/gl_context.h"
#include "playback/render_target.h"
#include "playback/renderer.h"
#include "tests/support/gl_test_context.h"

namespace mocap {
namespace {

GlContext* Context() { return testing::TestGlContext(); }

Camera TestCamera() {
  Camera c;
  c.name = "cam";
  c.width = 640;
  c.height = 480;
  c.K << 1000, 0, 319.5, 0, 1000, 239.5, 0, 0, 1;
  // Looking down world -Z from z = 2 (rotated 180 degrees about Y), so world +X is image left.
  c.cam_from_world =
      Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitY())), Eigen::Vector3d(0, 0, 2));
  return c;
}

// The silhouette ellipse of a sphere (centre c in the camera frame, radius r),
// in pixels: the tangent cone's conic X^T M X = 0 with
// M = c c^T - (|c|^2 - r^2) I over X = (x, y, 1), positive inside. Writing
// A = M[0:2,0:2], b = M[0:2,2]: centre x0 = -A^-1 b, and inside
// (x - x0)^T (-A) (x - x0) < m22 - b^T A^-1 b = s, area pi s / sqrt(det(-A)).
// Mapped through K (affine: keeps the centre, which is also the centroid of
// the uniformly bright disc; scales the area by fx fy).
struct Ellipse {
  Eigen::Vector2d centre;
  double area;  // pixels^2
};
Ellipse ImageOfSphere(const Camera& cam, const Eigen::Vector3d& c, double r) {
  const Eigen::Matrix3d M = c * c.transpose() - (c.squaredNorm() - r * r) * Eigen::Matrix3d::Identity();
  const Eigen::Matrix2d A = M.topLeftCorner<2, 2>();
  const Eigen::Vector2d b = M.topRightCorner<2, 1>();
  const Eigen::Vector2d x0 = -A.inverse() * b;
  const double s = M(2, 2) - b.dot(A.inverse() * b);
  return {(cam.K * x0.homogeneous()).head<2>(), M_PI * s / std::sqrt((-A).determinant()) * cam.K(0, 0) * cam.K(1, 1)};
}

// Grey-weighted centroid over a window; also the total grey mass.
Eigen::Vector2d Centroid(const std::vector<unsigned char>& grey, int width, int height, const Eigen::Vector2d& around,
                         int half, double* mass) {
  double sx = 0, sy = 0, s = 0;
  for (int v = static_cast<int>(around.y()) - half; v <= static_cast<int>(around.y()) + half; ++v)
    for (int u = static_cast<int>(around.x()) - half; u <= static_cast<int>(around.x()) + half; ++u) {
      if (u < 0 || v < 0 || u >= width || v >= height) continue;
      const double g = grey[static_cast<size_t>(v) * width + u];
      sx += g * u;
      sy += g * v;
      s += g;
    }
  *mass = s;
  return s > 0 ? Eigen::Vector2d(sx / s, sy / s) : Eigen::Vector2d(NAN, NAN);
}

struct CentroidErrors {
  double rms_truth = 0, max_truth = 0, max_project = 0, max_bias = 0;
};

// Spheres at a 5 x 4 grid across the image (corners within ~15 px of the edge)
// with random sub-pixel offsets, one at a time, flat white on black.
CentroidErrors MeasureCentroids(int msaa, int k, double radius, double area_tolerance) {
  const Camera cam = TestCamera();
  GlCamera gl_cam;
  EXPECT_TRUE(MakeGlCamera(cam, 0.1, 10, &gl_cam).ok());
  RenderTargetOptions o;
  o.width = cam.width;
  o.height = cam.height;
  o.msaa_samples = msaa;
  o.supersample = k;
  RenderTarget target;
  Renderer renderer;
  SphereBatch batch;
  EXPECT_TRUE(target.Create(o).ok());
  EXPECT_TRUE(renderer.Create().ok());
  EXPECT_TRUE(batch.Create().ok());
  Shading flat;
  flat.lit = false;
  std::vector<unsigned char> grey(static_cast<size_t>(cam.width) * cam.height);
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> jitter(0.0, 1.0);
  const Rigid3d world_from_cam = cam.cam_from_world.Inverse();
  CentroidErrors e;
  int n = 0;
  for (int gy = 0; gy < 4; ++gy)
    for (int gx = 0; gx < 5; ++gx) {
      // Pick the pixel first, then the world point on its ray at depth 2 m.
      const double u = 15 + gx * (cam.width - 31) / 4.0 + jitter(rng),
                   v = 15 + gy * (cam.height - 31) / 3.0 + jitter(rng);
      const Eigen::Vector3d ray((u - cam.K(0, 2)) / cam.K(0, 0), (v - cam.K(1, 2)) / cam.K(1, 1), 1.0);
      const Eigen::Vector3d centre_in_world = world_from_cam * (2.0 * ray);
      SphereInstance s;
      s.center_in_world = {static_cast<float>(centre_in_world.x()), static_cast<float>(centre_in_world.y()),
                           static_cast<float>(centre_in_world.z())};
      s.radius = static_cast<float>(radius);
      EXPECT_TRUE(batch.Update(&s, 1).ok());
      target.Begin(Eigen::Vector4f(0, 0, 0, 1));
      renderer.DrawSpheres(gl_cam, batch, flat);
      EXPECT_TRUE(target.ReadGrey(grey.data(), grey.size()).ok());
      // Truth from the float centre actually drawn.
      const Eigen::Vector3d drawn(s.center_in_world[0], s.center_in_world[1], s.center_in_world[2]);
      Eigen::Vector2d projected;
      EXPECT_TRUE(cam.Project(drawn, &projected));
      const Ellipse ellipse = ImageOfSphere(cam, cam.cam_from_world * drawn, s.radius);
      const Eigen::Vector2d truth = ellipse.centre;
      double mass = 0;
      const Eigen::Vector2d centroid = Centroid(grey, cam.width, cam.height, projected, 14, &mass);
      // The disc's area from the grey mass (the disc is whole: no clipping at the edges).
      EXPECT_NEAR(mass / 255.0, ellipse.area, area_tolerance * ellipse.area) << u << ", " << v;
      const double err = (centroid - truth).norm();
      e.rms_truth += err * err;
      e.max_truth = std::max(e.max_truth, err);
      e.max_project = std::max(e.max_project, (centroid - projected).norm());
      e.max_bias = std::max(e.max_bias, (truth - projected).norm());
      ++n;
    }
  e.rms_truth = std::sqrt(e.rms_truth / n);
  std::printf(
      "[ info     ] msaa %d, supersample %d, radius %.0f px: centroid - ellipse centre RMS %.4f px, max %.4f px;"
      " centroid - Project(centre) max %.4f px (perspective bias up to %.4f px)\n",
      msaa, k, 1000 * radius / 2.0, e.rms_truth, e.max_truth, e.max_project, e.max_bias);
  return e;
}

TEST(Spheres, RefusesBadInstances) {
  ASSERT_NE(Context(), nullptr);
  SphereBatch batch;
  SphereInstance s;
  EXPECT_FALSE(batch.Update(&s, 1).ok());  // before Create
  ASSERT_TRUE(batch.Create().ok());
  s.radius = 0;
  EXPECT_FALSE(batch.Update(&s, 1).ok());
  s.radius = 0.01f;
  s.center_in_world[1] = INFINITY;
  Status st = batch.Update(&s, 1);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("sphere 0"), std::string::npos) << st.message();
  EXPECT_FALSE(batch.Update(nullptr, 3).ok());
  EXPECT_TRUE(batch.Update(nullptr, 0).ok());
}

// 4x4 supersampling: the brief's figure (within 0.05 px of Camera::Project).
TEST(Spheres, SupersampledCentroidLandsOnProjectedCentre) {
  ASSERT_NE(Context(), nullptr);
  const CentroidErrors e = MeasureCentroids(0, 4, 0.01, 0.01);  // 5 px radius discs
  EXPECT_LT(e.max_truth, 0.03);
  EXPECT_LT(e.rms_truth, 0.015);
  EXPECT_LT(e.max_project, 0.05);
}

TEST(Spheres, MsaaCentroidFigures) {
  ASSERT_NE(Context(), nullptr);
  const CentroidErrors e = MeasureCentroids(4, 1, 0.01, 0.03);
  EXPECT_LT(e.rms_truth, 0.05);
  EXPECT_LT(e.max_truth, 0.1);
}

TEST(Spheres, NoAntialiasingCentroidFigures) {
  ASSERT_NE(Context(), nullptr);
  const CentroidErrors e = MeasureCentroids(0, 1, 0.01, 0.08);
  EXPECT_LT(e.rms_truth, 0.15);
}

// Depth is the sphere's own, not its cube's: of two overlapping spheres the
// nearer one wins wherever both cover a pixel, whatever the draw order.
TEST(Spheres, NearerSphereOccludes) {
  ASSERT_NE(Context(), nullptr);
  const Camera cam = TestCamera();
  GlCamera gl_cam;
  ASSERT_TRUE(MakeGlCamera(cam, 0.1, 10, &gl_cam).ok());
  RenderTargetOptions o;
  o.width = cam.width;
  o.height = cam.height;
  RenderTarget target;
  Renderer renderer;
  SphereBatch batch;
  ASSERT_TRUE(target.Create(o).ok());
  ASSERT_TRUE(renderer.Create().ok());
  ASSERT_TRUE(batch.Create().ok());
  // Big red sphere (r 10 cm) at the origin, 2 m away; a small green one (r 1 cm) at x 8 cm,
  // z 7 cm: in front of the red surface there (z 6 cm) but behind the red sphere's
  // cube, whose near face is at z 10 cm. Cube depth would hide green.
  SphereInstance red, green;
  red.center_in_world = {0, 0, 0};
  red.radius = 0.1f;
  red.color = {1, 0, 0, 1};
  green.center_in_world = {0.08f, 0, 0.07f};
  green.radius = 0.01f;
  green.color = {0, 1, 0, 1};
  Shading flat;
  flat.lit = false;
  std::vector<unsigned char> rgba(static_cast<size_t>(cam.width) * cam.height * 4);
  Eigen::Vector2d green_px;
  ASSERT_TRUE(cam.Project(Eigen::Vector3d(0.08, 0, 0.07), &green_px));
  for (bool green_first : {false, true}) {
    const std::vector<SphereInstance> spheres = green_first ? std::vector{green, red} : std::vector{red, green};
    ASSERT_TRUE(batch.Update(spheres).ok());
    target.Begin(Eigen::Vector4f(0, 0, 0, 1));
    renderer.DrawSpheres(gl_cam, batch, flat);
    ASSERT_TRUE(target.ReadRgba(rgba.data(), rgba.size()).ok());
    const size_t at = (static_cast<size_t>(std::lround(green_px.y())) * cam.width + std::lround(green_px.x())) * 4;
    EXPECT_EQ(rgba[at], 0);
    EXPECT_EQ(rgba[at + 1], 255);
    // Image centre (the red sphere's centre) stays red; world +x is image left (camera turned about Y).
    const size_t centre = (240 * static_cast<size_t>(cam.width) + 320) * 4;
    EXPECT_EQ(rgba[centre], 255);
    EXPECT_EQ(rgba[centre + 1], 0);
    EXPECT_LT(green_px.x(), 319.5);
  }
}

}  // namespace
}  // namespace mocap
