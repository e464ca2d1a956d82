// Pattern ("donor") fills in labelled marker data. Vicon Nexus's pattern fill
// writes an occluded marker's gap as another marker's trajectory (the donor)
// plus an offset that changes linearly in time from one end of the gap to the
// other: the filled marker follows the donor's translation but not its
// segment's turn, so in fast rotation it drifts off its segment. Such samples
// are not measurements, and many files do not flag them (C3D residual 0):
// cmu_85_02 carries RFWT's frames 557..589, a fill from RBWT, as measured.
//
// Signature: marker a's samples minus marker b's are linear in time, to a
// tolerance far below measurement noise (two measured markers' difference
// jitters by ~0.1 mm a frame), over a stretch that starts and ends inside the
// data (bounded by frames where the relation breaks), while the markers
// accelerate (two still or uniformly moving markers are trivially linear).
// The relation is symmetric: the detector names the pair; which of the two is
// the fill is for a model to tell (SolveMotion: the one that fits its segment
// worse over the stretch).
#pragma once

#include <string>
#include <vector>

#include "data/marker_trajectories.h"

namespace mocap {

struct DonorFillOptions {
  // m; |second difference in time of (a - b)| at or below this is "linear".
  // C3D float storage in mm keeps ~1e-4 mm at 1 m; integer storage rounds to
  // its scale (often 0.1 mm), too coarse for this test: such fills go unseen.
  double tolerance = 2e-6;
  int min_frames = 8;  // filled frames, at least
  // m per frame^2: mean |second difference| of marker a over the stretch, at
  // least (cmu_85_02's fill: 1.6 mm/frame^2 at 120 Hz).
  double min_acceleration = 2e-4;
  bool IsValid(std::string* error) const;
};

// Frames first_frame..last_frame (inclusive) of marker `a` are marker `b`'s
// plus a linearly changing offset (and so are b's of a's). The bounding frames
// first_frame - 1 and last_frame + 1, the gap's measured ends, lie on the same
// line. Indices into MarkerTrajectories::labels; a < b.
struct DonorFill {
  int a = -1, b = -1;
  int first_frame = 0, last_frame = 0;
};

// Every such stretch of every pair of markers, by (a, b, first_frame).
// `markers` must be valid (MarkerTrajectories::Validate).
std::vector<DonorFill> FindDonorFills(const MarkerTrajectories& markers, const DonorFillOptions& options);

}  // namespace mocap
