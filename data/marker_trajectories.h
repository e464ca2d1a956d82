// Labelled 3D marker tracks, world frame (metres, Y up), at a fixed rate.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "data/status.h"

namespace mocap {

enum class SampleState : uint8_t {
  kMissing = 0,   // no data; the position is NaN
  kMeasured = 1,  // straight from the measurement
  kFilled = 2,    // gap-filled (interpolated)
  kFiltered = 3,  // measured, then smoothed
};

struct MarkerTrajectories {
  double frame_rate = 0.0;  // Hz, > 0
  int first_frame = 0;      // number of the first frame in the source (C3D header), for reporting
  int num_frames = 0;
  std::vector<std::string> labels;  // one per marker, as in the source file
  // Frame-major: index frame * num_markers() + marker.
  std::vector<Eigen::Vector3d> positions;
  std::vector<SampleState> states;
  // Optional per-sample 1-sigma uncertainty in metres; empty when unknown.
  std::vector<float> uncertainty;
  // What the reader assumed about the source file, for reporting ("mm", "Z").
  std::string source_units;
  std::string source_up_axis;

  int num_markers() const { return static_cast<int>(labels.size()); }
  void Resize(int frames, int markers);  // all samples kMissing, NaN positions
  size_t Index(int frame, int marker) const { return static_cast<size_t>(frame) * labels.size() + marker; }
  const Eigen::Vector3d& position(int frame, int marker) const { return positions[Index(frame, marker)]; }
  SampleState state(int frame, int marker) const { return states[Index(frame, marker)]; }
  bool valid(int frame, int marker) const { return state(frame, marker) != SampleState::kMissing; }
  // Index of the marker whose label matches under the contract's rule, or -1.
  int Find(const std::string& label) const;
  int CountValid() const;
  double duration() const { return num_frames > 1 ? (num_frames - 1) / frame_rate : 0.0; }
  // Sizes agree, rate > 0, valid samples finite, missing samples NaN.
  Status Validate() const;
};

}  // namespace mocap
