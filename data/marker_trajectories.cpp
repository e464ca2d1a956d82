#include "data/marker_trajectories.h"

#include <cmath>
#include <limits>

#include "data/marker_set.h"

namespace mocap {

void MarkerTrajectories::Resize(int frames, int markers) {
  num_frames = frames;
  labels.resize(markers);
  const size_t n = static_cast<size_t>(frames) * markers;
  positions.assign(n, Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN()));
  states.assign(n, SampleState::kMissing);
  uncertainty.clear();
}

int MarkerTrajectories::Find(const std::string& label) const {
  const std::string key = LabelKey(label);
  for (int i = 0; i < num_markers(); ++i)
    if (LabelKey(labels[i]) == key) return i;
  return -1;
}

int MarkerTrajectories::CountValid() const {
  int n = 0;
  for (SampleState s : states) n += s != SampleState::kMissing;
  return n;
}

Status MarkerTrajectories::Validate() const {
  if (!(frame_rate > 0.0) || !std::isfinite(frame_rate))
    return Status::Error("marker rate must be positive, got " + std::to_string(frame_rate));
  if (num_frames < 0) return Status::Error("negative frame count");
  const size_t n = static_cast<size_t>(num_frames) * labels.size();
  if (positions.size() != n || states.size() != n) return Status::Error("marker arrays do not match frames x markers");
  if (!uncertainty.empty() && uncertainty.size() != n)
    return Status::Error("uncertainty array does not match frames x markers");
  for (size_t i = 0; i < n; ++i) {
    const bool missing = states[i] == SampleState::kMissing;
    if (!missing && !positions[i].allFinite())
      return Status::Error("frame " + std::to_string(i / labels.size()) + " marker '" + labels[i % labels.size()] +
                           "': position is not finite");
  }
  return Status::Ok();
}

}  // namespace mocap
