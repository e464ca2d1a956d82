#include "capture/cloud_tracklets.h"

#include <gtest/gtest.h>

namespace mocap {
namespace {

TEST(CloudTracklets, InvalidInputsAreRefused) {
  CloudTrackletOptions bad;
  bad.predicted_gate_m = 0;
  std::string why;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("predicted_gate_m"), std::string::npos);
  PointCloudSequence clouds;
  clouds.frames.resize(3);
  MarkerTrajectories out;
  EXPECT_FALSE(CloudsToTracklets(clouds, CloudTrackletOptions(), &out).ok());  // no rate
  EXPECT_FALSE(CloudsToTracklets(clouds, bad, &out).ok());
}

// Two markers 0.5 m apart walking at 1.4 m/s (120 Hz); A is hidden over frames
// 40-49 and a ghost sits 5 mm off A at frame 20. Each run of A, B and the
// ghost is one tracklet; A's second run takes A's old column back (free since
// before the gap), the ghost a column of its own; every sample where it was.
TEST(CloudTracklets, RunsBecomeColumnsAndColumnsAreReusedAfterAGap) {
  PointCloudSequence clouds;
  clouds.frame_rate = 120;
  const int frames = 100;
  clouds.frames.resize(frames);
  auto a = [](int f) { return Eigen::Vector3d(1.4 * f / 120.0, 1.0, 0); };
  auto b = [](int f) { return Eigen::Vector3d(1.4 * f / 120.0, 1.0, 0.5); };
  for (int f = 0; f < frames; ++f) {
    if (f < 40 || f > 49) clouds.frames[f].push_back({a(f)});
    clouds.frames[f].push_back({b(f)});
    if (f == 20) clouds.frames[f].push_back({a(f) + Eigen::Vector3d(0, 0.005, 0)});
  }
  MarkerTrajectories out;
  CloudTrackletSummary s;
  ASSERT_TRUE(CloudsToTracklets(clouds, CloudTrackletOptions(), &out, &s).ok());
  EXPECT_EQ(s.tracklets, 4);  // A, B, the ghost, A again
  EXPECT_EQ(s.columns, 3);
  EXPECT_EQ(s.points, 2 * frames - 10 + 1);
  ASSERT_EQ(out.num_markers(), 3);
  EXPECT_EQ(out.labels[0], "*0");
  EXPECT_EQ(out.num_frames, frames);
  for (int f = 0; f < frames; ++f) {
    const bool hidden = f >= 40 && f <= 49;
    EXPECT_EQ(out.valid(f, 0), !hidden) << f;
    if (!hidden) {
      EXPECT_LT((out.position(f, 0) - a(f)).norm(), 1e-12) << f;
    }
    EXPECT_LT((out.position(f, 1) - b(f)).norm(), 1e-12) << f;
    EXPECT_EQ(out.valid(f, 2), f == 20) << f;
  }
}

}  // namespace
}  // namespace mocap
