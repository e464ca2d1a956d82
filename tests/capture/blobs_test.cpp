#include "capture/blobs.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <iostream>
#include <random>
#include <vector>

#include "capture/frame_source.h"
#include "capture/points2d.h"
#include "playback/studio.h"
#include "tests/support/test_paths.h"

namespace mocap {
namespace {

constexpr int kW = 1280, kH = 1024;

// A synthetic grey image: `bg` everywhere, uniform discs / rectangles added
// with 8 x 8 supersampled coverage (independent of the studio's renderer).
struct Image {
  int width = 0, height = 0;
  std::vector<uint8_t> pixels;
  Image(int w, int h, int bg) : width(w), height(h), pixels(static_cast<size_t>(w) * h, static_cast<uint8_t>(bg)) {}
  uint8_t& at(int x, int y) { return pixels[static_cast<size_t>(y) * width + x]; }
  template <typename Inside>
  void Add(double x0, double y0, double x1, double y1, double value, double bg, Inside inside) {
    for (int y = std::max(0, static_cast<int>(std::floor(y0)) - 1); y <= std::min(height - 1, static_cast<int>(y1) + 1);
         ++y)
      for (int x = std::max(0, static_cast<int>(std::floor(x0)) - 1);
           x <= std::min(width - 1, static_cast<int>(x1) + 1); ++x) {
        int hits = 0;
        for (int sy = 0; sy < 8; ++sy)
          for (int sx = 0; sx < 8; ++sx) hits += inside(x - 0.5 + (sx + 0.5) / 8, y - 0.5 + (sy + 0.5) / 8);
        if (hits == 0) continue;
        const double v = bg + (value - bg) * hits / 64.0;
        at(x, y) = static_cast<uint8_t>(std::max<double>(at(x, y), std::lround(v)));
      }
  }
  void Disc(double cx, double cy, double r, double value = 235, double bg = 8) {
    Add(cx - r, cy - r, cx + r, cy + r, value, bg,
        [&](double x, double y) { return (x - cx) * (x - cx) + (y - cy) * (y - cy) <= r * r; });
  }
  void Rect(double x0, double y0, double x1, double y1, double value = 235, double bg = 8) {
    Add(x0, y0, x1, y1, value, bg, [&](double x, double y) { return x >= x0 && x <= x1 && y >= y0 && y <= y1; });
  }
};

std::vector<Blob> DetectAll(const Image& img, const BlobOptions& options = {}, BlobStats* stats = nullptr) {
  BlobDetector detector;
  EXPECT_TRUE(detector.Create(options).ok());
  std::vector<Blob> blobs;
  EXPECT_TRUE(detector.Detect(img.pixels.data(), img.width, img.height, img.width, &blobs, stats).ok());
  return blobs;
}

const Blob* Nearest(const std::vector<Blob>& blobs, double x, double y, double within) {
  const Blob* best = nullptr;
  double best_d = within;
  for (const Blob& b : blobs) {
    const double d = std::hypot(b.x - x, b.y - y);
    if (d < best_d) best_d = d, best = &b;
  }
  return best;
}

TEST(Blobs, RefusesInvalidOptions) {
  std::string error;
  EXPECT_TRUE(BlobOptions{}.IsValid(&error)) << error;
  auto refused = [](auto edit) {
    BlobOptions o;
    edit(o);
    std::string e;
    BlobDetector d;
    return !o.IsValid(&e) && !e.empty() && !d.Create(o).ok();
  };
  EXPECT_TRUE(refused([](BlobOptions& o) { o.threshold = -1; }));
  EXPECT_TRUE(refused([](BlobOptions& o) { o.threshold = 255; }));
  EXPECT_TRUE(refused([](BlobOptions& o) { o.background = NAN; }));
  EXPECT_TRUE(refused([](BlobOptions& o) { o.background = 60; }));  // above the threshold
  EXPECT_TRUE(refused([](BlobOptions& o) { o.min_area = 0; }));
  EXPECT_TRUE(refused([](BlobOptions& o) { o.max_area = 2; }));
  EXPECT_TRUE(refused([](BlobOptions& o) { o.min_circularity = 1.5; }));
  EXPECT_TRUE(refused([](BlobOptions& o) { o.min_circularity = NAN; }));
  EXPECT_TRUE(refused([](BlobOptions& o) { o.margin = 0; }));
  EXPECT_TRUE(refused([](BlobOptions& o) { o.window_pad = 0.2; }));
  EXPECT_TRUE(refused([](BlobOptions& o) { o.window_pad = 3; }));  // beyond the ring
  EXPECT_TRUE(refused([](BlobOptions& o) { o.saturation = 40; }));

  BlobDetector detector;
  std::vector<Blob> blobs;
  Image img(16, 16, 0);
  EXPECT_FALSE(detector.Detect(img.pixels.data(), 16, 16, 16, &blobs).ok());  // not created
  ASSERT_TRUE(detector.Create(BlobOptions{}).ok());
  EXPECT_FALSE(detector.Detect(nullptr, 16, 16, 16, &blobs).ok());
  EXPECT_FALSE(detector.Detect(img.pixels.data(), 16, 16, 8, &blobs).ok());  // stride < width
  EXPECT_FALSE(detector.Detect(img.pixels.data(), 0, 16, 16, &blobs).ok());
  EXPECT_FALSE(detector.Detect(img.pixels.data(), 16, 16, 16, nullptr).ok());
  ASSERT_TRUE(detector.SetStaticMask(img.pixels.data(), 8, 8, 8).ok());
  const Status mismatch = detector.Detect(img.pixels.data(), 16, 16, 16, &blobs);
  EXPECT_FALSE(mismatch.ok());
  EXPECT_NE(mismatch.message().find("8x8"), std::string::npos) << mismatch.message();
  EXPECT_FALSE(detector.SetStaticMask(nullptr, 8, 8, 8).ok());
  std::vector<uint8_t> mask;
  EXPECT_FALSE(StaticMaskFromFrames({}, 16, 16, 16, 50, 1, &mask).ok());
  EXPECT_FALSE(StaticMaskFromFrames({img.pixels.data()}, 16, 16, 8, 50, 1, &mask).ok());
}

TEST(Blobs, SyntheticDiscsExactAndRadius) {
  // Discs at random sub-pixel positions, radius 1.5..8 px; 8x8 supersampling
  // puts the true grey-weighted centre within ~0.005 px of the disc centre.
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0, 1);
  Image img(640, 480, 8);
  struct Truth {
    double x, y, r;
  };
  std::vector<Truth> truth;
  for (int gy = 0; gy < 6; ++gy)
    for (int gx = 0; gx < 8; ++gx) {
      const Truth t{40 + gx * 75 + u(rng) * 10, 40 + gy * 75 + u(rng) * 10, 1.5 + u(rng) * 6.5};
      img.Disc(t.x, t.y, t.r);
      truth.push_back(t);
    }
  const std::vector<Blob> blobs = DetectAll(img);
  ASSERT_EQ(blobs.size(), truth.size());
  double sum2 = 0;
  for (const Truth& t : truth) {
    const Blob* b = Nearest(blobs, t.x, t.y, 1.0);
    ASSERT_NE(b, nullptr) << t.x << "," << t.y;
    sum2 += (b->x - t.x) * (b->x - t.x) + (b->y - t.y) * (b->y - t.y);
    EXPECT_NEAR(b->radius, t.r, 0.05 * t.r + 0.1);
    EXPECT_NEAR(b->background, 8, 1e-9);
    EXPECT_GT(b->circularity, 0.95);
    EXPECT_GT(b->quality, 0.9);
    EXPECT_FALSE(b->saturated || b->border || b->crowded);
  }
  const double rms = std::sqrt(sum2 / truth.size());
  std::cout << "synthetic discs r 1.5-8 px: centroid " << rms << " px RMS (2D) over " << truth.size() << "\n";
  EXPECT_LT(rms, 0.01);
}

// Studio markers seen by one camera of a studio rig: random positions 2..5 m
// away spread over the whole (distorted) image.
struct StudioScene {
  Camera camera;
  std::vector<Eigen::Vector3d> markers;
  std::vector<MarkerView> views;
  std::vector<uint8_t> image;
};

StudioScene RenderScene(const Camera& camera, int count, uint32_t seed, const std::vector<Eigen::Vector2d>& jitter = {},
                        const std::vector<Eigen::Vector3d>* fixed = nullptr) {
  StudioScene s;
  s.camera = camera;
  if (fixed) {
    s.markers = *fixed;
  } else {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> ux(20, camera.width - 20), uy(20, camera.height - 20), depth(2, 5);
    const Rigid3d world_from_cam = camera.cam_from_world.Inverse();
    for (int i = 0; i < count; ++i) {
      Eigen::Vector2d n;
      EXPECT_TRUE(UndistortPixel(camera, Eigen::Vector2d(ux(rng), uy(rng)), &n));
      const double z = depth(rng);
      s.markers.push_back(world_from_cam * Eigen::Vector3d(n.x() * z, n.y() * z, z));
    }
  }
  MarkerImager imager;
  MarkerImageOptions options;
  EXPECT_TRUE(imager.Create(camera, options).ok());
  s.image.assign(static_cast<size_t>(camera.width) * camera.height, static_cast<uint8_t>(options.background));
  imager.Render({s.markers}, s.markers, {}, jitter, s.image.data(), &s.views);
  return s;
}

// Markers fully visible, away from the edge and with no other marker within 25 px.
std::vector<int> Isolated(const StudioScene& s) {
  std::vector<int> out;
  for (size_t i = 0; i < s.views.size(); ++i) {
    const Eigen::Vector2d& p = s.views[i].pixel;
    if (!s.views[i].visible || s.views[i].visible_fraction < 1 || p.x() < 10 || p.y() < 10 ||
        p.x() > s.camera.width - 11 || p.y() > s.camera.height - 11)
      continue;
    bool alone = true;
    for (size_t k = 0; k < s.views.size(); ++k)
      if (k != i && s.views[k].pixel.allFinite() && (s.views[k].pixel - p).norm() < 25) alone = false;
    if (alone) out.push_back(static_cast<int>(i));
  }
  return out;
}

CameraRig StudioRig(int cameras) {
  CameraRig rig;
  const Eigen::AlignedBox3d box(Eigen::Vector3d(-1.5, 0, -1.5), Eigen::Vector3d(1.5, 1.9, 1.5));
  EXPECT_TRUE(PlaceStudioCameras(box, cameras, kW, kH, 60, 3, &rig).ok());
  return rig;
}

TEST(Blobs, StudioMarkersMatchTruth) {
  const CameraRig rig = StudioRig(4);
  BlobDetector detector;
  ASSERT_TRUE(detector.Create(BlobOptions{}).ok());
  std::vector<Blob> blobs;
  double sum2 = 0, worst = 0;
  int n = 0;
  for (size_t c = 0; c < rig.cameras.size(); ++c)
    for (int frame = 0; frame < 3; ++frame) {
      const StudioScene s = RenderScene(rig.cameras[c], 40, 100 * c + frame);
      BlobStats stats;
      ASSERT_TRUE(detector.Detect(s.image.data(), kW, kH, kW, &blobs, &stats).ok());
      EXPECT_LE(blobs.size(), s.markers.size());
      // Every blob is one of the markers (no spurious detections).
      for (const Blob& b : blobs) {
        bool near = false;
        for (const MarkerView& v : s.views)
          near |= v.pixel.allFinite() && (v.pixel - Eigen::Vector2d(b.x, b.y)).norm() < 8;
        EXPECT_TRUE(near) << b.x << "," << b.y;
      }
      for (int i : Isolated(s)) {
        const Eigen::Vector2d& p = s.views[i].pixel;
        const Blob* b = Nearest(blobs, p.x(), p.y(), 2.0);
        ASSERT_NE(b, nullptr) << "camera " << c << " marker at " << p.transpose();
        const double e2 = (Eigen::Vector2d(b->x, b->y) - p).squaredNorm();
        sum2 += e2;
        worst = std::max(worst, std::sqrt(e2));
        // A sphere seen at angle theta off the optical axis images as an ellipse of
        // axis ratio ~cos(theta) (0.8 in the corners here): that much is not a defect.
        const Eigen::Vector3d in_cam = s.camera.cam_from_world * s.markers[i];
        const double cos_theta = in_cam.z() / in_cam.norm();
        EXPECT_GT(b->quality, 0.95 * cos_theta) << "radius " << b->radius << " circularity " << b->circularity;
        ++n;
      }
    }
  ASSERT_GT(n, 300);
  const double rms = std::sqrt(sum2 / n);
  std::cout << "studio markers (4 cameras x 3 frames, 1280x1024): centroid " << rms << " px RMS (2D), worst " << worst
            << " px, over " << n << " isolated visible markers\n";
  RecordProperty("centroid_rms_px", std::to_string(rms));
  EXPECT_LE(rms, 0.03);
}

TEST(Blobs, SensorNoiseAgainstCramerRaoBound) {
  // Grey-level noise sigma = 2 over the noise-free studio image. The bound for
  // a spot of known shape in white Gaussian noise: var(x) >= sigma^2 /
  // sum_pixels (dI/dx)^2, with dI/dx the derivative of the expected image with
  // respect to the spot's position, measured here by rendering every marker
  // shifted by +-0.25 px.
  const double sigma = 2, delta = 0.25;
  const CameraRig rig = StudioRig(2);
  BlobDetector detector;
  ASSERT_TRUE(detector.Create(BlobOptions{}).ok());
  std::vector<Blob> blobs;
  std::mt19937 rng(17);
  std::normal_distribution<double> noise(0, sigma);
  double err2 = 0, crb2 = 0;
  int n = 0;
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    const StudioScene s = RenderScene(rig.cameras[c], 40, 7 + c);
    const std::vector<int> isolated = Isolated(s);
    std::vector<double> fisher_x(s.markers.size(), 0), fisher_y(s.markers.size(), 0);
    for (int axis = 0; axis < 2; ++axis) {
      const Eigen::Vector2d d = axis == 0 ? Eigen::Vector2d(delta, 0) : Eigen::Vector2d(0, delta);
      const StudioScene plus =
          RenderScene(s.camera, 0, 0, std::vector<Eigen::Vector2d>(s.markers.size(), d), &s.markers);
      const StudioScene minus =
          RenderScene(s.camera, 0, 0, std::vector<Eigen::Vector2d>(s.markers.size(), -d), &s.markers);
      for (int i : isolated) {
        const Eigen::Vector2d& p = s.views[i].pixel;
        double sum = 0;
        for (int y = static_cast<int>(p.y()) - 10; y <= static_cast<int>(p.y()) + 10; ++y)
          for (int x = static_cast<int>(p.x()) - 10; x <= static_cast<int>(p.x()) + 10; ++x) {
            const size_t at = static_cast<size_t>(y) * kW + x;
            const double g = (plus.image[at] - minus.image[at]) / (2 * delta);
            sum += g * g;
          }
        (axis == 0 ? fisher_x : fisher_y)[i] = sum;
      }
    }
    std::vector<uint8_t> noisy(s.image.size());
    for (int trial = 0; trial < 10; ++trial) {
      for (size_t k = 0; k < noisy.size(); ++k)
        noisy[k] = static_cast<uint8_t>(std::clamp<long>(std::lround(s.image[k] + noise(rng)), 0, 255));
      ASSERT_TRUE(detector.Detect(noisy.data(), kW, kH, kW, &blobs).ok());
      for (const Blob& b : blobs) {
        bool near = false;
        for (const MarkerView& v : s.views)
          near |= v.pixel.allFinite() && (v.pixel - Eigen::Vector2d(b.x, b.y)).norm() < 8;
        EXPECT_TRUE(near) << "spurious blob at " << b.x << "," << b.y;
      }
      for (int i : isolated) {
        const Eigen::Vector2d& p = s.views[i].pixel;
        const Blob* b = Nearest(blobs, p.x(), p.y(), 2.0);
        ASSERT_NE(b, nullptr);
        ASSERT_GT(fisher_x[i], 0);
        err2 += (Eigen::Vector2d(b->x, b->y) - p).squaredNorm();
        crb2 += sigma * sigma / fisher_x[i] + sigma * sigma / fisher_y[i];
        ++n;
      }
    }
  }
  ASSERT_GT(n, 400);
  const double rms = std::sqrt(err2 / n), crb = std::sqrt(crb2 / n);
  std::cout << "sensor noise sigma " << sigma << " grey: centroid " << rms << " px RMS (2D) vs Cramer-Rao bound " << crb
            << " px (2D): " << rms / crb << " x the bound, over " << n << " marker detections\n";
  RecordProperty("noisy_centroid_rms_px", std::to_string(rms));
  RecordProperty("cramer_rao_px", std::to_string(crb));
  EXPECT_LE(rms, 0.03);
  EXPECT_GE(rms, crb);  // no estimator beats the bound: a check on the bound itself
  EXPECT_LE(rms / crb, 5.0);
}

TEST(Blobs, ShapeAndSizeGates) {
  Image img(400, 300, 8);
  img.Disc(50.3, 60.7, 4);             // kept
  img.Rect(100, 50, 140, 53);          // a 41x4 bar: not circular
  img.Disc(250, 150, 45);              // ~6400 px > max_area
  img.Rect(330.6, 40.6, 331.4, 41.4);  // one pixel: < min_area
  img.Rect(40, 200, 120, 201);         // a 1-pixel-thin line
  BlobStats stats;
  const std::vector<Blob> blobs = DetectAll(img, BlobOptions{}, &stats);
  ASSERT_EQ(blobs.size(), 1u);
  EXPECT_NEAR(blobs[0].x, 50.3, 0.02);
  EXPECT_NEAR(blobs[0].y, 60.7, 0.02);
  EXPECT_EQ(stats.components, 5);
  EXPECT_EQ(stats.rejected_shape, 2);
  EXPECT_EQ(stats.rejected_area, 2);
  // With the gates opened the bar and the big disc come back.
  BlobOptions open;
  open.min_circularity = 0;
  open.max_area = 10000;
  EXPECT_EQ(DetectAll(img, open).size(), 4u);
  const std::vector<Blob> with_bar = DetectAll(img, open);
  const Blob* bar = Nearest(with_bar, 120, 51.5, 2);
  ASSERT_NE(bar, nullptr);
  // The grey moments see the bar only inside the centroid disc (radius ~8 px),
  // so they measure ~0.2; the binary gate above saw all of it (~0.1).
  EXPECT_LT(bar->circularity, 0.3);
  EXPECT_LT(bar->quality, 0.3);
  const Blob* big = Nearest(with_bar, 250, 150, 0.05);
  ASSERT_NE(big, nullptr);
  EXPECT_NEAR(big->radius, 45, 0.5);
}

TEST(Blobs, StaticMaskRemovesAFixedSpot) {
  // Five frames: a fixed reflection at (200, 100) and a marker moving across.
  std::vector<Image> frames;
  for (int f = 0; f < 5; ++f) {
    Image img(320, 240, 8);
    img.Disc(200.2, 100.4, 3, 250);
    img.Disc(40 + 50 * f + 0.3, 150.6, 3);
    frames.push_back(img);
  }
  std::vector<const uint8_t*> ptrs;
  for (const Image& f : frames) ptrs.push_back(f.pixels.data());
  std::vector<uint8_t> mask;
  ASSERT_TRUE(StaticMaskFromFrames(ptrs, 320, 240, 320, 30, 2, &mask).ok());
  EXPECT_EQ(mask[100 * 320 + 200], 255);
  EXPECT_EQ(mask[150 * 320 + 40], 0);  // the marker moved: not static

  BlobDetector detector;
  ASSERT_TRUE(detector.Create(BlobOptions{}).ok());
  std::vector<Blob> blobs;
  ASSERT_TRUE(detector.Detect(frames[2].pixels.data(), 320, 240, 320, &blobs).ok());
  EXPECT_EQ(blobs.size(), 2u);
  EXPECT_NE(Nearest(blobs, 200.2, 100.4, 0.1), nullptr);
  ASSERT_TRUE(detector.SetStaticMask(mask.data(), 320, 240, 320).ok());
  ASSERT_TRUE(detector.Detect(frames[2].pixels.data(), 320, 240, 320, &blobs).ok());
  ASSERT_EQ(blobs.size(), 1u);
  EXPECT_NEAR(blobs[0].x, 140.3, 0.02);
  EXPECT_NEAR(blobs[0].y, 150.6, 0.02);
  detector.ClearStaticMask();
  ASSERT_TRUE(detector.Detect(frames[2].pixels.data(), 320, 240, 320, &blobs).ok());
  EXPECT_EQ(blobs.size(), 2u);
}

TEST(Blobs, HalfOccludedMarkerScoresLower) {
  // The studio's occlusion scene: a body capsule whose edge runs through the
  // line of sight of marker 2, hiding about half of it; marker 1 in the clear.
  const CameraRig rig = StudioRig(1);
  const Camera& c = rig.cameras[0];
  MarkerImager imager;
  MarkerImageOptions options;
  options.marker_radius = 0.02;
  ASSERT_TRUE(imager.Create(c, options).ok());
  const Rigid3d world_from_cam = c.cam_from_world.Inverse();
  const std::vector<Eigen::Vector3d> markers = {world_from_cam * Eigen::Vector3d(0.3, 0, 2.0),
                                                world_from_cam * Eigen::Vector3d(0.3, 0.3, 2.0)};
  const std::vector<Capsule> body = {
      {world_from_cam * Eigen::Vector3d(0.275, 0.1, 1.5), world_from_cam * Eigen::Vector3d(0.275, 0.5, 1.5), 0.05}};
  std::vector<uint8_t> img(static_cast<size_t>(c.width) * c.height, 8);
  std::vector<MarkerView> views;
  imager.Render({markers}, markers, body, {}, img.data(), &views);
  ASSERT_GT(views[1].visible_fraction, 0.3);
  ASSERT_LT(views[1].visible_fraction, 0.7);
  BlobDetector detector;
  ASSERT_TRUE(detector.Create(BlobOptions{}).ok());
  std::vector<Blob> blobs;
  ASSERT_TRUE(detector.Detect(img.data(), c.width, c.height, c.width, &blobs).ok());
  const Blob* clear = Nearest(blobs, views[0].pixel.x(), views[0].pixel.y(), 0.1);
  ASSERT_NE(clear, nullptr);
  EXPECT_GT(clear->quality, 0.9);
  // The half-disc either fails the shape gate or comes back with a low quality
  // (its centroid is biased away from the hidden half, by design of the truth).
  const Blob* half = Nearest(blobs, views[1].pixel.x(), views[1].pixel.y(), 15);
  if (half) {
    std::cout << "half-occluded marker: quality " << half->quality << " (clear " << clear->quality << "), offset "
              << std::hypot(half->x - views[1].pixel.x(), half->y - views[1].pixel.y()) << " px\n";
    EXPECT_LT(half->quality, 0.65 * clear->quality);
  }
  // Opening the shape gate must return it, flagged.
  BlobOptions open;
  open.min_circularity = 0;
  ASSERT_TRUE(detector.Create(open).ok());
  ASSERT_TRUE(detector.Detect(img.data(), c.width, c.height, c.width, &blobs).ok());
  const Blob* half_open = Nearest(blobs, views[1].pixel.x(), views[1].pixel.y(), 15);
  ASSERT_NE(half_open, nullptr);
  EXPECT_LT(half_open->quality, 0.65);
}

TEST(Blobs, BorderBlobsAreFlagged) {
  Image img(200, 100, 8);
  img.Disc(1.2, 50.3, 4);    // cut by the left edge
  img.Disc(197.0, 98.5, 3);  // in the bottom-right corner
  img.Disc(100.4, 50.6, 4);  // clear
  BlobStats stats;
  const std::vector<Blob> blobs = DetectAll(img, BlobOptions{}, &stats);
  ASSERT_EQ(blobs.size(), 3u);
  for (const Blob& b : blobs) {
    EXPECT_GE(b.x, 0);
    EXPECT_LE(b.x, 199);
    EXPECT_GE(b.y, 0);
    EXPECT_LE(b.y, 99);
  }
  const Blob* left = Nearest(blobs, 1.2, 50.3, 3);
  ASSERT_NE(left, nullptr);
  EXPECT_TRUE(left->border);
  EXPECT_GT(left->x, 1.2);  // biased inwards: the hidden part is missing
  EXPECT_NEAR(left->y, 50.3, 0.05);
  const Blob* clear = Nearest(blobs, 100.4, 50.6, 0.05);
  ASSERT_NE(clear, nullptr);
  EXPECT_FALSE(clear->border);
  EXPECT_LT(left->quality, 0.6 * clear->quality);
  BlobOptions strict;
  strict.reject_border = true;
  EXPECT_EQ(DetectAll(img, strict, &stats).size(), 1u);
  EXPECT_EQ(stats.rejected_border, 2);
}

TEST(Blobs, BlackWhiteAndSaturatedFrames) {
  BlobStats stats;
  Image black(kW, kH, 0);
  EXPECT_TRUE(DetectAll(black, BlobOptions{}, &stats).empty());
  EXPECT_EQ(stats.runs, 0);
  Image white(kW, kH, 255);
  EXPECT_TRUE(DetectAll(white, BlobOptions{}, &stats).empty());
  EXPECT_EQ(stats.runs, kH);
  EXPECT_EQ(stats.components, 1);
  EXPECT_EQ(stats.rejected_area, 1);
  // A saturated marker: found, flagged; dropped on request.
  Image img(64, 64, 8);
  img.Disc(30.5, 31.25, 5, 255);
  std::vector<Blob> blobs = DetectAll(img);
  ASSERT_EQ(blobs.size(), 1u);
  EXPECT_TRUE(blobs[0].saturated);
  EXPECT_NEAR(blobs[0].x, 30.5, 0.02);
  EXPECT_NEAR(blobs[0].y, 31.25, 0.02);
  BlobOptions strict;
  strict.reject_saturated = true;
  EXPECT_TRUE(DetectAll(img, strict, &stats).empty());
  EXPECT_EQ(stats.rejected_saturated, 1);
}

TEST(Blobs, StrideAndOddWidthsGiveTheSameBlobs) {
  // Widths that are not multiples of 16 exercise the scalar tail of the row scan;
  // a padded copy checks the stride.
  for (int w : {17, 63, 64, 65, 127, 200}) {
    Image img(w, 40, 8);
    img.Disc(w - 4.3, 10.2, 2.5);
    img.Disc(3.7, 30.1, 2.5);
    img.Disc(w * 0.5, 20.0, 3);
    const std::vector<Blob> packed = DetectAll(img);
    ASSERT_EQ(packed.size(), 3u) << "width " << w;
    const int stride = w + 13;
    std::vector<uint8_t> padded(static_cast<size_t>(stride) * 40, 250);  // bright padding must be ignored
    for (int y = 0; y < 40; ++y)
      std::copy_n(&img.pixels[static_cast<size_t>(y) * w], w, &padded[static_cast<size_t>(y) * stride]);
    BlobDetector detector;
    ASSERT_TRUE(detector.Create(BlobOptions{}).ok());
    std::vector<Blob> strided;
    ASSERT_TRUE(detector.Detect(padded.data(), w, 40, stride, &strided).ok());
    ASSERT_EQ(strided.size(), packed.size());
    for (size_t i = 0; i < packed.size(); ++i) {
      EXPECT_EQ(strided[i].x, packed[i].x);
      EXPECT_EQ(strided[i].y, packed[i].y);
    }
  }
}

TEST(Blobs, NeighbouringBlobs) {
  // 13 px apart: separate and clear.
  Image img(100, 60, 8);
  img.Disc(40.2, 30.3, 3.5);
  img.Disc(53.2, 30.3, 3.5);
  std::vector<Blob> blobs = DetectAll(img);
  ASSERT_EQ(blobs.size(), 2u);
  for (const Blob& b : blobs) EXPECT_FALSE(b.crowded);
  // 9 px apart (a 2 px gap): two components, each within the other's margin:
  // flagged, and still accurate (the centroid discs do not overlap).
  Image near(100, 60, 8);
  near.Disc(40.2, 30.3, 3.5);
  near.Disc(49.2, 30.3, 3.5);
  blobs = DetectAll(near);
  ASSERT_EQ(blobs.size(), 2u);
  EXPECT_NEAR(blobs[0].x, 40.2, 0.02);
  EXPECT_NEAR(blobs[1].x, 49.2, 0.02);
  for (const Blob& b : blobs) {
    EXPECT_NEAR(b.y, 30.3, 0.02);
    EXPECT_TRUE(b.crowded);
    EXPECT_LT(b.quality, 0.55);
  }
  // 8 px apart: their rims touch, one component, refused as not round.
  Image touching(100, 60, 8);
  touching.Disc(40.2, 30.3, 3.5);
  touching.Disc(48.2, 30.3, 3.5);
  BlobStats stats;
  EXPECT_TRUE(DetectAll(touching, BlobOptions{}, &stats).empty());
  EXPECT_EQ(stats.components, 1);
  EXPECT_EQ(stats.rejected_shape, 1);
  // With the shape gate open: one elongated blob between them.
  BlobOptions open;
  open.min_circularity = 0;
  blobs = DetectAll(touching, open);
  ASSERT_EQ(blobs.size(), 1u);
  EXPECT_NEAR(blobs[0].x, 44.2, 0.05);
  EXPECT_LT(blobs[0].circularity, 0.6);
}

}  // namespace
}  // namespace mocap

namespace mocap {
namespace {

// End to end on a studio take: the PNG footage read with FrameSource, the
// truth with ReadPoints2dCsv, every fully visible marker with no other marker
// within 20 px matched to a blob. Noise-free, then with the studio's own
// sensor noise of 2 grey levels.
TEST(Blobs, StudioTakeFootageMatchesTruthCsv) {
  MOCAP_REAL_FILE(bvh, "bvh/cmu_131_01_start_walk_stop.bvh");
  for (double sensor_noise : {0.0, 2.0}) {
    StudioOptions o;
    o.motion_path = bvh;
    o.take_dir = (std::filesystem::path(testing::TempDir()) / ("take" + std::to_string(sensor_noise))).string();
    o.num_cameras = 4;
    o.fps = 30;
    o.seconds = 0.1;
    o.calibration = false;
    o.png = true;
    o.sensor_noise = sensor_noise;
    const Status rendered = RenderStudioTake(o);
    ASSERT_TRUE(rendered.ok()) << rendered.message();
    std::vector<CameraFootage> footage;
    ASSERT_TRUE(ListCameraFootage(o.take_dir + "/videos", &footage).ok());
    ASSERT_EQ(footage.size(), 4u);
    BlobDetector detector;
    ASSERT_TRUE(detector.Create(BlobOptions{}).ok());
    std::vector<Blob> blobs;
    double sum2 = 0;
    int n = 0, frames = 0;
    for (const CameraFootage& cam : footage) {
      Points2d truth;
      const Status read = ReadPoints2dCsv(o.take_dir + "/truth/points2d/" + cam.name + ".csv", &truth);
      ASSERT_TRUE(read.ok()) << read.message();
      ASSERT_EQ(truth.kind, Points2d::Kind::kTruth);
      FrameSource source;
      ASSERT_TRUE(source.Open(cam.path).ok());
      std::vector<uint8_t> grey(static_cast<size_t>(source.width()) * source.height());
      for (int f = 0; f < source.frame_count(); ++f, ++frames) {
        ASSERT_TRUE(source.Read(grey.data()).ok());
        ASSERT_TRUE(detector.Detect(grey.data(), source.width(), source.height(), source.width(), &blobs).ok());
        for (const Point2d& p : truth.points) {
          if (p.frame != f || !p.visible || p.visible_fraction < 1 || p.x < 10 || p.y < 10 ||
              p.x > source.width() - 11 || p.y > source.height() - 11)
            continue;
          bool alone = true;
          for (const Point2d& q : truth.points)
            if (q.frame == f && &q != &p && std::isfinite(q.x) && std::hypot(q.x - p.x, q.y - p.y) < 20) alone = false;
          if (!alone) continue;
          const Blob* b = Nearest(blobs, p.x, p.y, 2.0);
          ASSERT_NE(b, nullptr) << cam.name << " frame " << f << " " << p.label;
          sum2 += (b->x - p.x) * (b->x - p.x) + (b->y - p.y) * (b->y - p.y);
          ++n;
        }
      }
    }
    ASSERT_GT(n, 100);
    const double rms = std::sqrt(sum2 / n);
    std::cout << "studio take, sensor noise " << sensor_noise << " grey: centroid " << rms << " px RMS (2D) over " << n
              << " isolated visible markers in " << frames << " camera frames\n";
    EXPECT_LE(rms, 0.03);
  }
}

}  // namespace
}  // namespace mocap
