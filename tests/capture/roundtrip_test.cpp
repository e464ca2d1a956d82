// Capture round trip: a studio take (rendered marker footage of the built-in
// humanoid walking, with static ghost reflections) -> blobs -> matching ->
// labelling -> gap fill, compared with the take's own truth
// (truth/markers.c3d, truth/cameras.yaml, truth/points2d/camNN.csv).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <random>

#include "capture/gap_fill.h"
#include "capture/points2d.h"
#include "capture/track_pipeline.h"
#include "data/camera_files.h"
#include "data/formats.h"
#include "data/model_files.h"
#include "playback/studio.h"
#include "solve/model_fill.h"
#include "tests/support/test_paths.h"

namespace mocap {
namespace {

namespace fs = std::filesystem;

constexpr double kFps = 60;

struct Take {
  std::string dir;
  CameraRig rig;
  MarkerTrajectories truth;
  Skeleton skeleton;
  MarkerSet marker_set;
  std::vector<Points2d> truth2d;  // per camera
  Status status = Status::Ok();
};

// 8 cameras at 1280x1024, 1.2 s at 60 Hz of the start of CMU 131_01 (standing,
// then walking), default (zero) centroid noise, 4 static ghost reflections per
// camera.
const Take& StudioTake() {
  static const Take take = [] {
    Take t;
    StudioOptions o;
    o.motion_path = testing::SourceFile("data/assets/cmu_131_01_start_walk_stop.bvh");
    o.take_dir = testing::TempDir() + "/roundtrip_take";
    o.num_cameras = 8;
    o.fps = kFps;
    o.seconds = 1.2;
    o.ghosts = 4;
    o.calibration = false;
    o.threads = 2;
    t.dir = o.take_dir;
    t.status = RenderStudioTake(o);
    if (!t.status.ok()) return t;
    t.status = ReadCameraRig(t.dir + "/truth/cameras.yaml", &t.rig);
    if (t.status.ok()) t.status = ReadMarkerFile(t.dir + "/truth/markers.c3d", &t.truth);
    if (t.status.ok()) t.status = LoadBuiltinSkeleton(&t.skeleton);
    if (t.status.ok()) t.status = ReadMarkerSetJson(t.dir + "/markerset.json", t.skeleton, &t.marker_set);
    t.truth2d.resize(t.rig.cameras.size());
    for (size_t c = 0; t.status.ok() && c < t.rig.cameras.size(); ++c)
      t.status = ReadPoints2dCsv(t.dir + "/truth/points2d/" + t.rig.cameras[c].name + ".csv", &t.truth2d[c]);
    return t;
  }();
  return take;
}

// Per camera, the truth blobs (exact projections of the visible markers) with
// N(0, noise^2) per axis; markers in `hide` dropped in every camera over their
// frame ranges [first, last].
struct Hidden {
  std::string label;
  int first, last;
};
std::vector<FrameBlobs> TruthBlobs(const Take& t, const std::vector<int>& cameras, double noise,
                                   const std::vector<Hidden>& hide, uint64_t seed) {
  std::mt19937 rng(static_cast<unsigned>(seed));
  std::normal_distribution<double> gauss(0, noise);
  std::vector<FrameBlobs> frames(t.truth.num_frames, FrameBlobs(cameras.size()));
  for (size_t i = 0; i < cameras.size(); ++i)
    for (const Point2d& p : t.truth2d[cameras[i]].points) {
      if (!p.visible || p.frame >= t.truth.num_frames) continue;
      bool hidden = false;
      for (const Hidden& h : hide) hidden = hidden || (p.label == h.label && p.frame >= h.first && p.frame <= h.last);
      if (hidden) continue;
      frames[p.frame][i].emplace_back(p.x + gauss(rng), p.y + gauss(rng));
    }
  return frames;
}

CameraRig SubRig(const CameraRig& rig, const std::vector<int>& cameras) {
  CameraRig sub;
  for (int c : cameras) sub.cameras.push_back(rig.cameras[c]);
  return sub;
}

struct Comparison {
  int measured = 0, mislabelled = 0, filled = 0;
  double rms_mm = 0, filled_rms_mm = 0, worst_mm = 0;
};

// Every valid sample against the truth marker of the same label; a sample
// nearer another truth marker than its own counts as mislabelled.
Comparison Compare(const MarkerTrajectories& got, const MarkerTrajectories& truth) {
  Comparison c;
  double sum2 = 0, filled2 = 0;
  EXPECT_EQ(got.num_frames, truth.num_frames);
  for (int k = 0; k < got.num_markers(); ++k) {
    const int tk = truth.Find(got.labels[k]);
    EXPECT_GE(tk, 0) << got.labels[k];
    if (tk < 0) continue;
    for (int f = 0; f < std::min(got.num_frames, truth.num_frames); ++f) {
      if (!got.valid(f, k)) continue;
      const double e = (got.position(f, k) - truth.position(f, tk)).norm();
      int nearest = tk;
      for (int o = 0; o < truth.num_markers(); ++o)
        if ((got.position(f, k) - truth.position(f, o)).norm() < e) nearest = o;
      if (nearest != tk) {
        if (c.mislabelled++ < 6)
          std::printf("  frame %d: %s is nearest %s (%.1f mm from its own)\n", f, got.labels[k].c_str(),
                      truth.labels[nearest].c_str(), 1e3 * e);
      }
      if (got.state(f, k) == SampleState::kFilled) {
        filled2 += e * e;
        ++c.filled;
      } else {
        sum2 += e * e;
        ++c.measured;
        c.worst_mm = std::max(c.worst_mm, 1e3 * e);
      }
    }
  }
  c.rms_mm = c.measured ? 1e3 * std::sqrt(sum2 / c.measured) : NAN;
  c.filled_rms_mm = c.filled ? 1e3 * std::sqrt(filled2 / c.filled) : NAN;
  return c;
}

TrackOptions Options() {
  TrackOptions o;
  o.frame_rate = kFps;
  o.threads = 2;
  return o;
}

TEST(Roundtrip, InvalidOptionsAndInputsAreRefused) {
  TrackOptions o = Options();
  o.threads = 0;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("threads"), std::string::npos);
  o = Options();
  o.matching.min_cameras = 1;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("matching: min_cameras"), std::string::npos) << why;
  o = Options();
  o.blobs.threshold = 300;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("blobs:"), std::string::npos) << why;

  const Take& t = StudioTake();
  ASSERT_TRUE(t.status.ok()) << t.status.message();
  MarkerTrajectories markers;
  TrackSummary summary;
  // No footage for a camera of the rig.
  CameraRig more = t.rig;
  more.cameras.push_back(t.rig.cameras[0]);
  more.cameras.back().name = "cam99";
  Status s = TrackTake(t.dir, "", more, t.skeleton, t.marker_set, Options(), {}, &markers, &summary);
  EXPECT_NE(s.message().find("no footage for camera 'cam99'"), std::string::npos) << s.message();
  // Footage for a camera the rig lacks.
  s = TrackTake(t.dir, "", SubRig(t.rig, {0, 1, 2}), t.skeleton, t.marker_set, Options(), {}, &markers, &summary);
  EXPECT_NE(s.message().find("no camera named 'cam04'"), std::string::npos) << s.message();
  // A CSV folder without a rate, and one without a camera's file.
  TrackOptions no_rate = Options();
  no_rate.frame_rate = 0;
  s = TrackTake(t.dir, t.dir + "/truth/points2d", t.rig, t.skeleton, t.marker_set, no_rate, {}, &markers, &summary);
  EXPECT_NE(s.message().find("frame rate"), std::string::npos) << s.message();
  s = TrackTake(t.dir, t.dir, t.rig, t.skeleton, t.marker_set, Options(), {}, &markers, &summary);
  EXPECT_NE(s.message().find("cam01.csv"), std::string::npos) << s.message();
  // One camera's footage shorter than the other's (PNG folders of 12 and 10 frames).
  const std::string cut = testing::TempDir() + "/cut";
  fs::create_directories(cut + "/videos/cam01");
  fs::create_directories(cut + "/videos/cam02");
  const cv::Mat dark(3, 4, CV_8UC1, cv::Scalar(8));
  for (int f = 0; f < 12; ++f) {
    char name[32];
    std::snprintf(name, sizeof name, "/%06d.png", f);
    ASSERT_TRUE(cv::imwrite(cut + "/videos/cam01" + name, dark));
    if (f < 10) {
      ASSERT_TRUE(cv::imwrite(cut + "/videos/cam02" + name, dark));
    }
  }
  CameraRig two = SubRig(t.rig, {0, 1});
  for (Camera& c : two.cameras) c.width = 4, c.height = 3;
  s = TrackTake(cut, "", two, t.skeleton, t.marker_set, Options(), {}, &markers, &summary);
  EXPECT_NE(s.message().find("10 frames"), std::string::npos) << s.message();
}

// Streaming: the take's truth 2D points, ping-ponged to 700 frames (almost
// three chunks of kTrackChunkFrames), through TrackTake (read a line at a time,
// matched chunk by chunk while the next is read) give exactly what the
// whole-take path gives (every frame read first, then one matcher in order).
TEST(TrackStreamed, ChunkedEqualsWholeAndRowsMustBeInFrameOrder) {
  const Take& t = StudioTake();
  ASSERT_TRUE(t.status.ok()) << t.status.message();
  const std::string dir = testing::TempDir() + "/points2d";
  fs::create_directories(dir);
  constexpr int kFrames = 700;
  static_assert(kFrames > 2 * kTrackChunkFrames);
  for (size_t c = 0; c < t.rig.cameras.size(); ++c) {
    std::vector<std::vector<Point2d>> by_frame;
    for (const Point2d& p : t.truth2d[c].points) {
      if (!p.visible) continue;
      if (p.frame >= static_cast<int>(by_frame.size())) by_frame.resize(p.frame + 1);
      by_frame[p.frame].push_back(p);
    }
    ASSERT_GT(by_frame.size(), 10u);
    const int period = 2 * (static_cast<int>(by_frame.size()) - 1);
    Points2d tiled;
    for (int f = 0; f < kFrames - static_cast<int>(c); ++f) {  // files of different lengths
      const int q = f % period, from = q < static_cast<int>(by_frame.size()) ? q : period - q;
      for (Point2d p : by_frame[from]) {
        p.frame = f;
        tiled.points.push_back(p);
      }
    }
    ASSERT_TRUE(WritePoints2dCsv(dir + "/" + t.rig.cameras[c].name + ".csv", tiled).ok());
  }
  TrackOptions o = Options();
  o.threads = 1;  // the whole-take matcher then sees every frame in order too
  MarkerTrajectories streamed, whole;
  TrackSummary streamed_summary, whole_summary;
  Status s = TrackTake(t.dir, dir, t.rig, t.skeleton, t.marker_set, Options(), {}, &streamed, &streamed_summary);
  ASSERT_TRUE(s.ok()) << s.message();
  std::vector<FrameBlobs> frames;
  ASSERT_TRUE(ReadPoints2dFolder(dir, t.rig, &frames, &whole_summary.blobs).ok());
  ASSERT_EQ(frames.size(), static_cast<size_t>(kFrames));
  s = TrackBlobs(frames, t.rig, t.skeleton, t.marker_set, o, {}, &whole, &whole_summary);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(streamed_summary.frames, kFrames);
  EXPECT_EQ(streamed_summary.blobs, whole_summary.blobs);
  EXPECT_EQ(streamed_summary.matching.points, whole_summary.matching.points);
  ASSERT_EQ(streamed.num_frames, whole.num_frames);
  ASSERT_EQ(streamed.labels, whole.labels);
  int differ = 0, valid = 0;
  for (int f = 0; f < whole.num_frames; ++f)
    for (int m = 0; m < whole.num_markers(); ++m) {
      valid += whole.valid(f, m);
      differ += streamed.valid(f, m) != whole.valid(f, m) ||
                (whole.valid(f, m) && streamed.position(f, m) != whole.position(f, m));
    }
  EXPECT_EQ(differ, 0) << "of " << valid << " valid samples";
  EXPECT_GT(valid, kFrames * 30);

  // A file whose rows go back in time is refused, naming the line.
  std::string text = testing::ReadBytes(dir + "/cam02.csv");
  text += "3,,10.0,20.0\n";
  testing::WriteBytes(dir + "/cam02.csv", text);
  s = TrackTake(t.dir, dir, t.rig, t.skeleton, t.marker_set, Options(), {}, &streamed, &streamed_summary);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find(dir + "/cam02.csv: line "), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("frame 3 comes after frame 698"), std::string::npos) << s.message();
}

// The footage itself, 8 cameras: blobs detected in the rendered videos. The
// left hand hangs by the hip here, its wrist markers hidden in 98 % of the
// views: the start-up names the one wrist point by its distance from the
// wrist joint (it named it LWRB before, 73 mislabelled samples).
TEST(Roundtrip, EightCamerasFromFootage) {
  const Take& t = StudioTake();
  ASSERT_TRUE(t.status.ok()) << t.status.message();
  std::vector<FrameBlobs> frames;
  double rate = 0;
  int blobs = 0;
  ASSERT_TRUE(DetectFootageBlobs(t.dir + "/videos", t.rig, BlobOptions(), Options().min_blob_quality, 2, {}, &frames,
                                 &rate, &blobs)
                  .ok());
  EXPECT_NEAR(rate, kFps, 1e-6);
  ASSERT_EQ(static_cast<int>(frames.size()), t.truth.num_frames);

  // Matching alone: every 3D point is a true marker (no ghost point), and every
  // marker seen by >= 3 cameras in the truth is found.
  PointCloudSequence clouds;
  MatchingSummary ms;
  ASSERT_TRUE(MatchPointClouds(t.rig, frames, kFps, 0, MatchingOptions(), &clouds, &ms).ok());
  // A ghost is a point 20 mm or more from every marker (a phantom); points 5 to
  // 20 mm off are biased measurements of a marker (counted, printed).
  int ghosts = 0, biased = 0, found = 0, recoverable = 0;
  double sum2 = 0;
  for (int f = 0; f < clouds.num_frames(); ++f) {
    for (const CloudPoint& p : clouds.frames[f]) {
      double nearest = INFINITY;
      for (int k = 0; k < t.truth.num_markers(); ++k)
        nearest = std::min(nearest, (p.position - t.truth.position(f, k)).norm());
      if (nearest > 0.005) {
        ++(nearest >= 0.02 ? ghosts : biased);
        std::printf("  ghost point, frame %d: %.1f mm from the nearest marker, %d cameras, %.3f px, sigma %.2f mm\n", f,
                    1e3 * nearest, p.num_cameras(), p.reprojection_error_px, 1e3 * p.uncertainty_m);
      } else {
        sum2 += nearest * nearest;
      }
    }
    // Recoverable: a marker fully visible (truth) in >= 3 cameras whose kept
    // blobs (after the quality gate) include one within 1 px of its projection.
    for (int k = 0; k < t.truth.num_markers(); ++k) {
      int seen = 0;
      for (size_t c = 0; c < t.truth2d.size(); ++c)
        for (const Point2d& p : t.truth2d[c].points)
          if (p.frame == f && p.label == t.truth.labels[k] && p.visible && p.visible_fraction >= 0.99) {
            bool kept = false;
            for (const Eigen::Vector2d& b : frames[f][c]) kept = kept || (b - Eigen::Vector2d(p.x, p.y)).norm() < 1;
            seen += kept;
          }
      if (seen < 3) continue;
      ++recoverable;
      for (const CloudPoint& p : clouds.frames[f])
        if ((p.position - t.truth.position(f, k)).norm() < 0.005) {
          ++found;
          break;
        }
    }
  }
  const int points = ms.points;
  std::printf(
      "8 cameras, footage: %s\n  %d ghost points, %d biased by 5-20 mm, %d/%d fully visible markers found, "
      "%.3f mm RMS (points within 5 mm)\n",
      ms.OneLine().c_str(), ghosts, biased, found, recoverable,
      1e3 * std::sqrt(sum2 / std::max(1, points - ghosts - biased)));
  EXPECT_EQ(ghosts, 0);
  EXPECT_EQ(found, recoverable);
  EXPECT_GT(ms.blobs_unused, 0);  // the ghost reflections are there, and unused

  MarkerTrajectories markers;
  TrackSummary summary;
  summary.source = "footage";
  const Status s = TrackBlobs(frames, t.rig, t.skeleton, t.marker_set, Options(), {}, &markers, &summary);
  ASSERT_TRUE(s.ok()) << s.message();
  const Comparison c = Compare(markers, t.truth);
  std::printf("  %s\n  %d measured samples, %.3f mm RMS (worst %.2f), %d mislabelled; %d filled, %.2f mm RMS\n",
              summary.OneLine().c_str(), c.measured, c.rms_mm, c.worst_mm, c.mislabelled, c.filled, c.filled_rms_mm);
  EXPECT_LE(c.rms_mm, 0.5);
  EXPECT_EQ(c.mislabelled, 0);
  EXPECT_GT(c.measured, t.truth.num_markers() * t.truth.num_frames * 8 / 10);
}

// Gaps: two markers hidden from every camera, one for 0.2 s (filled, <= 3 mm
// RMS) and one for 0.5 s (longer than max_fill_gap_s: left missing).
// LKNE shares its thigh segment with LTHI alone, so no rigid fill applies;
// the curved pattern fill (its offset from LTHI splined) gives 2.91 mm, where
// the straight one-donor pattern, which cannot follow the bending knee, gave
// 6.8 mm and kept this test disabled.
TEST(Roundtrip, GapsFilledUpToTheLimitAndNoFurther) {
  const Take& t = StudioTake();
  ASSERT_TRUE(t.status.ok()) << t.status.message();
  const int short_gap = static_cast<int>(0.2 * kFps), long_gap = static_cast<int>(0.5 * kFps);
  const std::vector<Hidden> hide = {{"LKNE", 40, 40 + short_gap - 1}, {"RELB", 30, 30 + long_gap - 1}};
  const std::vector<FrameBlobs> frames = TruthBlobs(t, {0, 1, 2, 3, 4, 5, 6, 7}, 0.02, hide, 3);
  MarkerTrajectories markers;
  TrackSummary summary;
  const Status s = TrackBlobs(frames, t.rig, t.skeleton, t.marker_set, Options(), {}, &markers, &summary);
  ASSERT_TRUE(s.ok()) << s.message();
  const int knee = markers.Find("LKNE"), elbow = markers.Find("RELB");
  ASSERT_GE(knee, 0);
  ASSERT_GE(elbow, 0);
  double sum2 = 0;
  int filled = 0;
  for (int f = 40; f < 40 + short_gap; ++f) {
    ASSERT_EQ(markers.state(f, knee), SampleState::kFilled) << "frame " << f;
    sum2 += (markers.position(f, knee) - t.truth.position(f, t.truth.Find("LKNE"))).squaredNorm();
    ++filled;
  }
  for (int f = 30; f < 30 + long_gap; ++f) EXPECT_FALSE(markers.valid(f, elbow)) << "frame " << f;
  const double rms_mm = 1e3 * std::sqrt(sum2 / filled);
  const Comparison c = Compare(markers, t.truth);
  std::printf("gaps: 0.2 s gap filled %.3f mm RMS; %s\n", rms_mm, summary.gaps.OneLine().c_str());
  EXPECT_LE(rms_mm, 3.0);
  EXPECT_EQ(c.mislabelled, 0);
}

// The 8-camera take tracked once (0.02 px centroid noise, nothing hidden),
// for the gap-fill tests that knock holes into it; empty when it fails.
const MarkerTrajectories& TrackedStudioTake() {
  static const MarkerTrajectories tracked = [] {
    const Take& t = StudioTake();
    MarkerTrajectories m;
    if (!t.status.ok()) return m;
    const std::vector<FrameBlobs> frames = TruthBlobs(t, {0, 1, 2, 3, 4, 5, 6, 7}, 0.02, {}, 3);
    TrackSummary summary;
    if (!TrackBlobs(frames, t.rig, t.skeleton, t.marker_set, Options(), {}, &m, &summary).ok())
      return MarkerTrajectories();
    return m;
  }();
  return tracked;
}

// Every 0.2 s hole that fits in the tracked 8-camera take (each marker, a hole
// every 6 frames where the marker was measured throughout), filled and
// compared with the truth: the curved pattern fill against the same fill
// without it (GapFillOptions::use_curved_pattern).
TEST(Roundtrip, ShortGapsAcrossTheTakeAgainstTheTruth) {
  const Take& t = StudioTake();
  ASSERT_TRUE(t.status.ok()) << t.status.message();
  const MarkerTrajectories& tracked = TrackedStudioTake();
  ASSERT_GT(tracked.num_frames, 0) << "the 8-camera take did not track";
  const int n = static_cast<int>(0.2 * kFps);
  struct Sweep {
    int gaps = 0, left = 0, within_3mm = 0;
    double sum2 = 0;
    long samples = 0;
    double rms_mm() const { return 1e3 * std::sqrt(sum2 / std::max<long>(samples, 1)); }
  };
  auto sweep = [&](const GapFillOptions& options) {
    Sweep w;
    for (int k = 0; k < tracked.num_markers(); ++k) {
      const int truth_k = t.truth.Find(tracked.labels[k]);
      for (int start = 6; start + n + 6 <= tracked.num_frames; start += 6) {
        bool measured = true;
        for (int f = start - 1; f <= start + n; ++f)
          measured = measured && tracked.state(f, k) == SampleState::kMeasured;
        if (!measured) continue;
        MarkerTrajectories m = tracked;
        for (int f = start; f < start + n; ++f) m.states[m.Index(f, k)] = SampleState::kMissing;
        GapFillSummary gs;
        EXPECT_TRUE(FillGaps(t.marker_set, options, &m, &gs).ok());
        ++w.gaps;
        if (m.state(start, k) != SampleState::kFilled) {
          ++w.left;
          continue;
        }
        double sum2 = 0;
        for (int f = start; f < start + n; ++f) sum2 += (m.position(f, k) - t.truth.position(f, truth_k)).squaredNorm();
        w.sum2 += sum2;
        w.samples += n;
        w.within_3mm += std::sqrt(sum2 / n) <= 0.003;
      }
    }
    return w;
  };
  GapFillOptions straight;
  straight.use_curved_pattern = false;
  const Sweep with = sweep(GapFillOptions()), without = sweep(straight);
  for (const auto& [name, w] :
       {std::pair<const char*, const Sweep&>{"with the curved pattern", with}, {"without it", without}})
    std::printf("0.2 s holes, %s: %d holes, %d left missing, %d filled within 3 mm, filled RMS %.2f mm\n", name, w.gaps,
                w.left, w.within_3mm, w.rms_mm());
  ASSERT_GT(with.gaps, 300);
  EXPECT_LT(with.rms_mm(), 0.85 * without.rms_mm());
  EXPECT_GT(with.within_3mm, without.within_3mm);
  EXPECT_LE(with.left, without.left);
}

// The fill from the solved skeleton (solve/model_fill.h) on 0.3 s holes, the
// longest the capture fills: one hole in every marker at once (at staggered
// places), three rounds, against the truth; beside the capture's own fill of
// the same holes (which leaves most of them missing or fills them far off).
// Gives 115 of 117 holes within 3 mm, 0.72 mm RMS; the capture alone leaves
// 73 of them missing and fills 15 within 3 mm.
TEST(Roundtrip, ModelFillsPointThreeSecondHolesWithinThreeMillimetres) {
  const Take& t = StudioTake();
  ASSERT_TRUE(t.status.ok()) << t.status.message();
  const MarkerTrajectories& tracked = TrackedStudioTake();
  ASSERT_GT(tracked.num_frames, 0) << "the 8-camera take did not track";
  const int n = static_cast<int>(0.3 * kFps);
  const int span = tracked.num_frames - n - 8;
  ASSERT_GT(span, 20);
  int holes = 0, within = 0, capture_within = 0, capture_left = 0;
  double sum2 = 0, capture_sum2 = 0;
  long samples = 0, capture_samples = 0;
  for (int round = 0; round < 3; ++round) {
    MarkerTrajectories m = tracked;
    std::vector<int> start(m.num_markers(), -1);
    for (int k = 0; k < m.num_markers(); ++k) {
      const int s0 = 4 + (k * 7 + round * 13) % span;
      bool measured = true;
      for (int f = s0 - 1; f <= s0 + n; ++f) measured = measured && m.state(f, k) == SampleState::kMeasured;
      if (!measured) continue;
      start[k] = s0;
      for (int f = s0; f < s0 + n; ++f) m.states[m.Index(f, k)] = SampleState::kMissing;
    }
    // As `mocap track --model-fill` does: the capture's fill first, the model's over it.
    GapFillSummary gs;
    ASSERT_TRUE(FillGaps(t.marker_set, GapFillOptions(), &m, &gs).ok());
    const MarkerTrajectories by_capture = m;
    ModelFillSummary ms;
    const Status fill = FillGapsFromModel(Subject{t.skeleton, t.marker_set}, ModelFillOptions(), &m, &ms);
    ASSERT_TRUE(fill.ok()) << fill.message();
    std::printf("round %d: %s\n", round, ms.OneLine().c_str());
    // The wrists' finger markers are left to the capture: the two wrist
    // markers lie on the wrist's axis, so nothing else sees the hand turn.
    EXPECT_EQ(ms.gaps_untrusted, 2);
    for (int k = 0; k < m.num_markers(); ++k) {
      if (start[k] < 0) continue;
      const int truth_k = t.truth.Find(m.labels[k]);
      double hole2 = 0, capture2 = 0;
      bool filled = true, capture_filled = true;
      for (int f = start[k]; f < start[k] + n; ++f) {
        filled = filled && m.state(f, k) == SampleState::kFilled;
        capture_filled = capture_filled && by_capture.state(f, k) == SampleState::kFilled;
        hole2 += (m.position(f, k) - t.truth.position(f, truth_k)).squaredNorm();
        capture2 += (by_capture.position(f, k) - t.truth.position(f, truth_k)).squaredNorm();
      }
      const int mid = start[k] + n / 2;
      const bool by_model = m.state(mid, k) != by_capture.state(mid, k) ||
                            (m.valid(mid, k) && m.position(mid, k) != by_capture.position(mid, k));
      if (!by_model) {
        EXPECT_NE(m.labels[k].find("FIN"), std::string::npos) << m.labels[k] << " left to the capture";
        continue;
      }
      ++holes;
      EXPECT_TRUE(filled) << m.labels[k] << " at " << start[k];
      if (!filled) continue;
      sum2 += hole2, samples += n;
      within += std::sqrt(hole2 / n) <= 0.003;
      if (!capture_filled) {
        ++capture_left;
        continue;
      }
      capture_sum2 += capture2, capture_samples += n;
      capture_within += std::sqrt(capture2 / n) <= 0.003;
    }
  }
  const double rms_mm = 1e3 * std::sqrt(sum2 / std::max<long>(samples, 1));
  std::printf(
      "0.3 s holes: %d; from the model %d within 3 mm, RMS %.2f mm; the capture's fill: %d left missing, "
      "%d within 3 mm, RMS %.2f mm over the ones it filled\n",
      holes, within, rms_mm, capture_left, capture_within,
      1e3 * std::sqrt(capture_sum2 / std::max<long>(capture_samples, 1)));
  ASSERT_GT(holes, 80);
  EXPECT_LE(rms_mm, 3.0);
  EXPECT_GE(within, holes * 9 / 10);
}

// 4 of the 8 cameras (every other one around the ring), centroid noise 0.3 px.
// Looser bounds: with half the rays and 0.3 px noise the per-point uncertainty
// is about 0.3 / 0.01 x sqrt(2) ~ 40x the noise-free case; stated bound 1.5 mm
// RMS for measured samples, still no mislabelled sample.
// Gives 1.489 mm RMS, worst 11.1 mm, 0 mislabelled, no spike. The studio's
// markers no longer sink into the body's capsules, so the wrists by the hip
// are seen whole more often: before the matcher ranked two-ray candidates by
// the distance to their predecessor, LBWT and LWRB (on one epipolar plane of
// cameras 2 and 4) paired crosswise into points 20 mm off in frames 50-57
// (1.854 mm), and a ghost took LBWT's blob in the first frames (2.837 mm).
TEST(Roundtrip, FourCamerasHeavierNoise) {
  const Take& t = StudioTake();
  ASSERT_TRUE(t.status.ok()) << t.status.message();
  const std::vector<int> cams = {0, 2, 4, 6};
  const std::vector<FrameBlobs> frames = TruthBlobs(t, cams, 0.3, {}, 5);
  TrackOptions o = Options();
  o.matching.pixel_noise_px = 0.3;
  // With 4 cameras most markers are seen by 2 or 3 of them: a point may start
  // from two rays (two-ray ghosts become possible; labelling must drop them).
  o.matching.min_cameras = 2;
  MarkerTrajectories markers;
  TrackSummary summary;
  const Status s = TrackBlobs(frames, SubRig(t.rig, cams), t.skeleton, t.marker_set, o, {}, &markers, &summary);
  ASSERT_TRUE(s.ok()) << s.message();
  const Comparison c = Compare(markers, t.truth);
  std::printf("4 cameras, 0.3 px: %s\n  %d measured, %.3f mm RMS (worst %.2f), %d mislabelled; %d filled %.2f mm\n",
              summary.OneLine().c_str(), c.measured, c.rms_mm, c.worst_mm, c.mislabelled, c.filled, c.filled_rms_mm);
  EXPECT_LE(c.rms_mm, 1.5);
  EXPECT_EQ(c.mislabelled, 0);
}

}  // namespace
}  // namespace mocap
