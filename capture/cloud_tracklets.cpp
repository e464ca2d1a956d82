#include "capture/cloud_tracklets.h"

#include <algorithm>
#include <cmath>
#include <tuple>
#include <vector>

namespace mocap {

bool CloudTrackletOptions::IsValid(std::string* error) const {
  if (!(predicted_gate_m > 0) || !std::isfinite(predicted_gate_m))
    return *error = "predicted_gate_m must be > 0", false;
  if (!(first_step_gate_m > 0) || !std::isfinite(first_step_gate_m))
    return *error = "first_step_gate_m must be > 0", false;
  return true;
}

namespace {

struct Track {
  int column = 0;
  int samples = 0;
  Eigen::Vector3d last = Eigen::Vector3d::Zero(), velocity = Eigen::Vector3d::Zero();  // m, m per frame
};

}  // namespace

Status CloudsToTracklets(const PointCloudSequence& clouds, const CloudTrackletOptions& options, MarkerTrajectories* out,
                         CloudTrackletSummary* summary) {
  std::string why;
  if (!options.IsValid(&why)) return Status::Error("cloud tracklets: " + why);
  if (!(clouds.frame_rate > 0)) return Status::Error("cloud tracklets: the clouds have no frame rate");
  const int frames = clouds.num_frames();
  const double ratio = 120.0 / clouds.frame_rate;
  const double gate = options.predicted_gate_m * ratio * ratio, first_gate = options.first_step_gate_m * ratio;

  // Samples per column as (frame, position), and the last frame each column used.
  std::vector<std::vector<std::pair<int, Eigen::Vector3d>>> columns;
  std::vector<int> column_last;
  std::vector<Track> open, next;
  CloudTrackletSummary s;
  std::vector<std::tuple<double, int, int>> pairs;  // distance, track, point
  std::vector<char> point_taken, track_taken;
  for (int f = 0; f < frames; ++f) {
    const std::vector<CloudPoint>& points = clouds.frames[f];
    pairs.clear();
    for (int t = 0; t < static_cast<int>(open.size()); ++t) {
      const Track& tr = open[t];
      const Eigen::Vector3d predicted = tr.last + tr.velocity;
      const double g = tr.samples >= 2 ? gate : first_gate;
      for (int p = 0; p < static_cast<int>(points.size()); ++p) {
        if (!points[p].position.allFinite()) continue;
        const double d = (points[p].position - predicted).norm();
        if (d < g) pairs.emplace_back(d, t, p);
      }
    }
    std::sort(pairs.begin(), pairs.end());
    point_taken.assign(points.size(), 0);
    track_taken.assign(open.size(), 0);
    next.clear();
    auto add = [&](int column, const Eigen::Vector3d& x) {
      columns[column].emplace_back(f, x);
      column_last[column] = f;
      ++s.points;
    };
    for (const auto& [d, t, p] : pairs) {
      if (track_taken[t] || point_taken[p]) continue;
      track_taken[t] = point_taken[p] = 1;
      Track tr = open[t];
      const Eigen::Vector3d x = points[p].position;
      tr.velocity = x - tr.last;
      tr.last = x;
      ++tr.samples;
      add(tr.column, x);
      next.push_back(tr);
    }
    for (int p = 0; p < static_cast<int>(points.size()); ++p) {
      if (point_taken[p] || !points[p].position.allFinite()) continue;
      // The first column free since before the previous frame (so a gap separates tracks).
      int column = -1;
      for (int c = 0; c < static_cast<int>(columns.size()) && column < 0; ++c)
        if (column_last[c] < f - 1) column = c;
      if (column < 0) {
        column = static_cast<int>(columns.size());
        columns.emplace_back();
        column_last.push_back(-2);
      }
      Track tr;
      tr.column = column;
      tr.samples = 1;
      tr.last = points[p].position;
      add(column, tr.last);
      next.push_back(tr);
      ++s.tracklets;
    }
    std::swap(open, next);
  }

  MarkerTrajectories m;
  m.frame_rate = clouds.frame_rate;
  m.source_units = "m";
  m.source_up_axis = "Y";
  for (size_t c = 0; c < columns.size(); ++c) m.labels.push_back("*" + std::to_string(c));
  m.Resize(frames, static_cast<int>(columns.size()));
  for (size_t c = 0; c < columns.size(); ++c)
    for (const auto& [f, x] : columns[c]) {
      m.positions[m.Index(f, static_cast<int>(c))] = x;
      m.states[m.Index(f, static_cast<int>(c))] = SampleState::kMeasured;
    }
  s.columns = static_cast<int>(columns.size());
  *out = std::move(m);
  if (summary) *summary = s;
  return Status::Ok();
}

}  // namespace mocap
