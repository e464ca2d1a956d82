// Anonymous tracklets from unlabelled point clouds: what an optical system's
// export holds (columns `*N`, each a run of one marker's samples), made from
// capture/matching.h's points so that the tracklet labeller
// (capture/label_tracklets.h) can label a take that LabelPointClouds cannot
// start (no standing frame fits its template).
//
// Per frame, each open track predicts its point by constant velocity (by its
// last position when it has one sample); track-point pairs within the gate are
// taken greedily, nearest first, one point per track and one track per point.
// A track that finds no point ends; a point that no track takes starts a new
// one. A track goes into the first column that has been free for at least one
// frame before it starts (the labeller cuts columns at gaps), so the column
// count stays near the number of points in view at once. World frame, metres.
#pragma once

#include <string>

#include "capture/point_cloud.h"
#include "data/marker_trajectories.h"
#include "data/status.h"

namespace mocap {

struct CloudTrackletOptions {
  // Gates at 120 Hz (scaled by (120 / rate)^2 for the predicted point, whose
  // error is an acceleration, and 120 / rate for a track's second sample).
  double predicted_gate_m = 0.02;   // > 0
  double first_step_gate_m = 0.06;  // > 0
  bool IsValid(std::string* error) const;
};

struct CloudTrackletSummary {
  int tracklets = 0, columns = 0, points = 0;
};

// `out` gets columns "*0", "*1", ... at the clouds' rate, kMeasured where a
// track had a point. Fails on invalid options or a rate <= 0.
Status CloudsToTracklets(const PointCloudSequence& clouds, const CloudTrackletOptions& options, MarkerTrajectories* out,
                         CloudTrackletSummary* summary = nullptr);

}  // namespace mocap
