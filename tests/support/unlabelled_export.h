// Test data for the labeller (capture/label_tracklets.h): turns a labelled
// take into what an optical system's unlabelled export looks like, with a
// fixed seed, keeping the truth so a test can score a labelling.
//
// What an export does (rates per second of the take, or per marker-second):
//  1. Each marker's track is cut into tracklets that end at random (exponential
//     lengths, mean mean_tracklet_s); the next tracklet is a new column, or
//     (reuse_fraction) a column another tracklet has left free.
//  2. Occlusion gaps of 1-40 frames, gap_rate per marker-second; after a gap the
//     marker continues in the same column (join_fraction) or a new one.
//  3. The tails of two tracklets are exchanged between markers within
//     exchange_max_distance_m of each other, exchange_rate per second.
//  4. Ghost tracklets, ghost_rate per second: reflections 15-80 mm off a marker
//     (moving with it) for up to 0.5 s, and (floor_fraction) still spots on the
//     floor near the subject.
//  5. Columns shuffled and named `*N`.
// Units as MarkerTrajectories (metres, Y up). Lives in tests/ (and is linked
// into the bench), never in the product.
#pragma once

#include <cstdint>
#include <vector>

#include "data/marker_trajectories.h"

namespace mocap::testing {

struct UnlabelledExportOptions {
  uint64_t seed = 1;
  double mean_tracklet_s = 4.0;
  double reuse_fraction = 0.3;
  double gap_rate = 0.05;  // per marker-second
  int min_gap_frames = 1, max_gap_frames = 40;
  double join_fraction = 0.5;
  double exchange_rate = 0.05;  // per second
  double exchange_max_distance_m = 0.12;
  double ghost_rate = 0.5;  // per second
  double floor_fraction = 0.3;
  double reflection_min_m = 0.015, reflection_max_m = 0.08;
  double reflection_max_s = 0.5;
  double floor_max_s = 2.0;
};

struct UnlabelledExport {
  MarkerTrajectories markers;  // columns `*N`, kMeasured where a point was exported
  // Frame-major like markers.positions: the labelled take's marker index each
  // sample came from, -1 for a ghost or no sample.
  std::vector<int> truth;
  int tail_exchanges = 0;
  int ghosts = 0;
  int gaps = 0;
};

UnlabelledExport MakeUnlabelledExport(const MarkerTrajectories& labelled, const UnlabelledExportOptions& options);

// Frames [from, to) of a take (a template's first seconds, the rest to label).
MarkerTrajectories FrameRange(const MarkerTrajectories& m, int from, int to);

}  // namespace mocap::testing
