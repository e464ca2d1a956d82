// Where markers sit on a skeleton: marker -> segment (joint) + offset.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "data/status.h"

namespace mocap {

struct Skeleton;

struct MarkerDef {
  std::string name;
  std::string segment;                               // joint name in the skeleton
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();  // marker_in_segment, m
  double weight = 1.0;                               // relative weight in the solve, > 0
  // Spread of the subject calibration's prior on `offset`, m; 0: the
  // calibration's default (SubjectCalibrationOptions::offset_prior_sigma). A
  // marker on a bony landmark at a joint's level (a femoral epicondyle, a
  // malleolus) sits a known distance from the joint centre and gets a few mm;
  // one on soft tissue or a wand keeps the default.
  double offset_sigma = 0.0;
  std::vector<std::string> aliases;  // other names the marker goes by (e.g. Plug-in Gait)
};

struct MarkerSet {
  std::string name;
  std::vector<MarkerDef> markers;

  // Index of the marker whose name or alias matches `label` under the
  // contract's label rule (case-insensitive, `Subject:` prefix stripped), or -1.
  int Find(const std::string& label) const;
  // Unique names, known segments, positive finite weights, finite offsets.
  Status Validate(const Skeleton& skeleton) const;
};

// "Male:LFWT" -> "lfwt": the contract's comparison key for marker labels.
std::string LabelKey(const std::string& label);

}  // namespace mocap
