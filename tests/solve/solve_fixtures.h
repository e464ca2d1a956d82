// Fixtures shared by the solve tests: the built-in subject and the shipped CMU
// walk driving it (the truth the studio films).
#pragma once

#include <gtest/gtest.h>

#include <algorithm>

#include "data/bvh.h"
#include "data/joint_map.h"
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

}  // namespace mocap
