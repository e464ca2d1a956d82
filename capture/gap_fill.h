// Gap filling of labelled marker trajectories, per marker, per gap.
//
// A gap is a run of kMissing samples of one marker with a valid (kMeasured or
// kFiltered) sample on both sides; its length is the number of missing frames
// divided by the frame rate (a 12-frame hole at 120 Hz = 0.1 s). Runs touching
// the first or last frame are not gaps: they stay missing (never extrapolated).
// By length:
//
//  - <= max_spline_gap_s: cubic spline. The one implementation is
//    FillShortGaps (capture/triangulation.h): the not-a-knot cubic spline
//    through all of the marker's kMeasured samples (scipy interp1d 'cubic',
//    what Pose2Sim does); linear when the marker has 2-3 measured samples.
//  - <= max_fill_gap_s, rigid-body fill: the segment (MarkerSet's segment of the
//    marker) has >= min_rigid_neighbours other markers valid at both gap ends
//    and at every frame inside. At the last frame before the gap (a) and the
//    first after it (b) the marker's offset in the neighbours' frame is known:
//    Kabsch (SVD, no scaling, det = +1) maps the neighbours at a / b onto them
//    at each gap frame f, giving two predictions p_a(f) = R_a p(a) + t_a and
//    p_b(f); the fill is (1 - s) p_a(f) + s p_b(f), s = (f - a) / (b - a), so it
//    meets both ends exactly and absorbs skin motion linearly.
//  - else, pattern fill: one donor marker of the same segment valid at a, b and
//    through the gap (the one whose distance to the marker varies least over
//    the frames around the gap); fill = donor(f) + (1 - s) (p(a) - donor(a)) +
//    s (p(b) - donor(b)): the donor's shape, offset blended to meet both ends.
//    Exact when the segment translates; it does not follow a turn, so on fast
//    limbs it can be worse than the spline (see tests/capture/gap_fill_test.cpp).
//  - curved pattern fill, where no rigid fill applies (a segment with fewer
//    than three other markers in view: a thigh's LTHI-LKNE, a shank's
//    LSHN-LANK): the same donor; the marker's offset from it is splined over
//    the frames around the gap (the local window below), scaled to the length
//    blended between the two ends (the mates keep their distance; a spline
//    through a turning vector shortens it), and added to the donor. It follows
//    the limb's turn about its mate, which the straight blend cannot (the
//    8-camera round trip's 0.2 s LKNE gap: 2.9 mm against 6.8 by the best of
//    the others).
//  - between the two limits the method is not fixed by the rules above: each
//    one that applies (rigid, pattern, curved pattern, or the spline over a
//    local window) is tried on pretend holes of the same length in the
//    marker's own measured samples beside the gap, and the least trial error
//    wins; a gap whose best
//    trial error is above max_trial_error_m stays missing (see GapFillOptions).
//    A pretend hole reads no more context than its gap has, and the spline
//    fills need two anchored samples beyond each end (a gap with one sample
//    between it and the end of the take would be extrapolated).
//  - longer gaps, gaps whose marker is not in `marker_set` (no segment: only
//    the spline applies), or gaps no method covers stay kMissing.
//
// Filled samples: state kFilled, uncertainty NaN (when the vector is present).
// Only kMeasured / kFiltered samples act as ends, neighbours and donors, so the
// result does not depend on marker order. Labels match `marker_set` under the
// contract's label rule (MarkerSet::Find).
#pragma once

#include <string>

#include "data/marker_set.h"
#include "data/marker_trajectories.h"
#include "data/status.h"

namespace mocap {

struct GapFillOptions {
  double max_spline_gap_s = 0.1;  // >= 0; 0 = no spline fill
  double max_fill_gap_s = 0.3;    // >= max_spline_gap_s; longer gaps stay missing
  int min_rigid_neighbours = 3;   // >= 3 (a rigid frame needs three points)
  bool use_rigid = true;
  bool use_pattern = true;
  bool use_curved_pattern = true;  // the pattern fill with a splined offset (below)
  // Gaps longer than max_spline_gap_s: each applicable method (rigid, pattern,
  // and the spline itself) is tried on pretend holes of the same length in the
  // marker's own measured samples just before and after the gap; the least
  // trial RMS wins, and above this (metres) the gap stays missing. A gap with
  // no room for a pretend hole stays missing: its fill could not be checked.
  double max_trial_error_m = 0.01;
  bool IsValid(std::string* error) const;
};

struct GapFillSummary {
  int gaps_found = 0;  // interior gaps (ends excluded)
  int gaps_filled_spline = 0;
  int gaps_filled_rigid = 0;
  int gaps_filled_pattern = 0;     // straight or curved
  int gaps_left = 0;               // interior gaps left missing (too long, no method, or untrusted)
  int gaps_left_untrusted = 0;     // of those: every method's trial error was above max_trial_error_m
  double worst_trial_error_m = 0;  // largest trial error of a gap that was filled (beyond the spline limit)
  int samples_filled = 0;
  int samples_left_missing = 0;  // all missing samples after the fill, ends included
  std::string OneLine() const;
};

// Fills `markers` in place. Fails (one line, nothing changed) on invalid
// options or trajectories that fail MarkerTrajectories::Validate.
Status FillGaps(const MarkerSet& marker_set, const GapFillOptions& options, MarkerTrajectories* markers,
                GapFillSummary* summary = nullptr);

}  // namespace mocap
