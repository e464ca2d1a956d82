// Spike removal: single measured samples that leave their own track for one
// frame while their segment does not (a point made of the wrong blobs, which
// with two rays nothing else can reject, labelled because it fell within the
// track's gate). Runs between labelling and gap filling; a removed sample
// becomes kMissing (a one-frame gap the gap fill then fills).
//
// A sample x(f) of marker a (kMeasured, with kMeasured neighbours at f - 1
// and f + 1) is a spike when all of these hold:
//  - it departs from its own track: r = |x(f) - x^(f)| above
//    floor_m + sigma * s_r, where x^ is the cubic through f - 2, f - 1, f + 1,
//    f + 2 (weights -1/6, 2/3, 2/3, -1/6), or the midpoint of f - 1 and f + 1
//    when f +- 2 are not measured; s_r = 1.4 u(f), u the sample's 1-sigma
//    uncertainty (0 when unknown);
//  - r is the largest of the marker's own departures over f - 2 .. f + 2 (a
//    spike at f also pulls its neighbours' cubics by 2/3 and 1/6 of itself);
//  - a same-segment partner b (the marker set's segment, measured at f - 1, f
//    and f + 1, departing less than a) sees the distance |a - b| jump: it
//    differs from the mean of its values at f - 1 and f + 1 by more than
//    floor_m + sigma * 1.22 sqrt(u_a^2 + u_b^2).
// The last condition keeps real fast motion: a hand whipping at 12 m/s
// departs 29 mm from its cubic at 120 Hz (the demo take's right finger
// marker), but its segment's distances hold.
//
// Not caught: a wrong point held two frames or more, and spikes of a marker
// with no same-segment partner in view.
#pragma once

#include <string>

#include "data/marker_set.h"
#include "data/marker_trajectories.h"
#include "data/status.h"

namespace mocap {

struct SpikeOptions {
  bool enabled = true;
  double floor_m = 0.005;  // > 0: the least departure and distance jump that count
  double sigma = 5.0;      // >= 0: times the samples' uncertainty, added to floor_m
  bool IsValid(std::string* error) const;
};

// Removes spikes from `markers` in place; `removed` (may be null) gets their
// count. Fails (nothing changed) on invalid options or trajectories that fail
// MarkerTrajectories::Validate. Labels not in `marker_set` have no partners
// and are left as they are.
Status RemoveSpikes(const MarkerSet& marker_set, const SpikeOptions& options, MarkerTrajectories* markers,
                    int* removed = nullptr);

}  // namespace mocap
