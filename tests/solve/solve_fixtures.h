// Fixtures shared by the solve tests: the built-in subject and the shipped CMU
// walk driving it (the truth the studio films).
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "data/bvh.h"
#include "data/joint_map.h"
#include "data/kinematics.h"
#include "data/model_files.h"
#include "solve/solve.h"

namespace mocap {

inline Subject BuiltinSubject() {
  Subject s;
  EXPECT_TRUE(LoadBuiltinSkeleton(&s.skeleton).ok());
  EXPECT_TRUE(LoadBuiltinMarkerSet(s.skeleton, &s.markers).ok());
  return s;
}

// The shipped CMU walk driving the humanoid: every `stride`-th frame, at most `frames`.
inline Motion TruthWalk(const Skeleton& humanoid, int frames, int stride) {
  BvhClip clip;
  EXPECT_TRUE(ReadBvh(AssetPath("cmu_131_01_start_walk_stop.bvh"), &clip).ok());
  JointMap map;
  EXPECT_TRUE(MapJointsByName(clip.animation.skeleton, humanoid, &map).ok());
  Motion driven;
  EXPECT_TRUE(DriveSkeleton(clip.animation.skeleton, clip.animation.motion, humanoid, map, &driven).ok());
  const int n = std::min(frames, driven.num_frames / stride);
  Motion out;
  out.InitRest(humanoid, n, driven.frame_rate / stride);
  for (int f = 0; f < n; ++f)
    for (int j = 0; j < humanoid.num_joints(); ++j) {
      out.rotation(f, j) = driven.rotation(f * stride, j);
      out.translation(f, j) = driven.translation(f * stride, j);
    }
  return out;
}

// Markers by FK + offsets, as the studio makes its truth/markers.c3d, plus
// optional isotropic Gaussian noise of `sigma` m per axis.
inline MarkerTrajectories TruthMarkers(const Subject& s, const Motion& motion, double sigma = 0, unsigned seed = 1) {
  MarkerTrajectories t;
  t.frame_rate = motion.frame_rate;
  for (const MarkerDef& m : s.markers.markers) t.labels.push_back(m.name);
  t.Resize(motion.num_frames, t.num_markers());
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma);
  std::vector<Rigid3d> world;
  for (int f = 0; f < motion.num_frames; ++f) {
    ForwardKinematics(s.skeleton, motion, f, &world);
    for (int m = 0; m < t.num_markers(); ++m) {
      const MarkerDef& d = s.markers.markers[m];
      Eigen::Vector3d p = world[s.skeleton.FindJoint(d.segment)] * d.offset;
      if (sigma > 0) p += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
      t.positions[t.Index(f, m)] = p;
      t.states[t.Index(f, m)] = SampleState::kMeasured;
    }
  }
  return t;
}

}  // namespace mocap
