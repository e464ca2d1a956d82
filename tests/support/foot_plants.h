// Planted runs of a foot, found on a clip by the tests' own rule (independent of
// retarget/foot_contacts.h): a frame is planted when the ankle and the toe both
// move slower than 0.15 m/s (central difference) and both sit within 3 cm of
// their own 10th-percentile height over the clip; runs shorter than 5 frames
// are dropped. `world`: world_from_joint per frame (ForwardKinematics), m.
#pragma once

#include <utility>
#include <vector>

#include "data/rigid.h"

namespace mocap::testing {

// Inclusive [first, last] frame ranges.
std::vector<std::pair<int, int>> PlantedRuns(const std::vector<std::vector<Rigid3d>>& world, int ankle, int toe,
                                             double rate);

}  // namespace mocap::testing
