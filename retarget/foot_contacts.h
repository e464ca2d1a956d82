// Foot contacts of a clip: the frames during which a foot stands on the floor.
//
// Per frame the foot is described by a few world points (ankle as the heel,
// toe, toe tip). Each point's height above `ground` (GroundSurface::HeightAbove)
// is measured from that point's own floor level: the `floor_percentile` of its
// height over the clip (joints sit inside the foot, above the sole; this takes
// each one's offset out). The foot's height is the highest of its points'
// heights, its speed the fastest of their speeds (central differences, m/s):
// the whole foot must be down and still, heel and toe.
// A foot enters contact when height < height_on and speed < speed_on and
// leaves when height > height_off or speed > speed_off (hysteresis); contacts
// shorter than min_frames are dropped.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "data/ground_surface.h"
#include "data/status.h"

namespace mocap {

struct FootContactOptions {
  double height_on = 0.02, height_off = 0.03;  // metres above the foot's floor level
  double speed_on = 0.15, speed_off = 0.2;     // m/s
  int min_frames = 3;
  double floor_percentile = 0.25;  // in [0, 1): about the share of the clip a foot is surely down
  bool IsValid(std::string* error) const;
};

struct ContactInterval {
  int first = 0, last = 0;  // frames, inclusive
};

struct FootContactTrack {
  std::vector<ContactInterval> contacts;
  double floor_level = 0;                  // metres: the lowest of the points' floor levels (the sole's offset)
  std::vector<double> point_floor_levels;  // per point, metres
  std::vector<double> height;              // per frame: highest point height above its floor level, m
  std::vector<double> lowest;              // per frame: lowest point height above the ground (raw), m
  std::vector<double> speed;               // per frame, m/s
};

// points[frame] = the foot's points at that frame (same count every frame, >= 1).
// Fails on invalid options, a rate <= 0, or ragged / empty points.
Status DetectFootContacts(const GroundSurface& ground, double frame_rate,
                          const std::vector<std::vector<Eigen::Vector3d>>& points, const FootContactOptions& options,
                          FootContactTrack* out);

}  // namespace mocap
