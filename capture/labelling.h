// Tracking and automatic labelling of unlabelled 3D points (capture/point_cloud.h)
// into named marker trajectories (data/marker_trajectories.h). World frame,
// metres, Y up, floor y = 0, throughout.
//
// Three passes:
//  1. Initialisation (no clicking). A frame where the subject stands still is
//     chosen automatically: the frame with the most points and least motion
//     (sum of nearest-neighbour displacement to the frames init_motion_span
//     before and after). In that frame the template (the skeleton's rest pose
//     with the marker set's offsets) is fitted: height from the vertical extent
//     of the cloud scales it; facing from the horizontal principal axes (four
//     candidate yaws, the one whose fit is best wins); then an articulated ICP:
//     pelvis+trunk as one rigid body, then each limb chain from its root joint
//     outwards, each segment rotated about its joint to the points assigned to
//     it; then a one-to-one assignment (Hungarian, with a ghost cost) of points
//     to markers; then exchanges (two markers' points, or a marker onto a free
//     point) that lower the error of the same-segment distances against the
//     scaled template. A segment seen through a single point whose label
//     another marker of the segment would fit as well (the template settled
//     again, RMS within 2 mm) leaves that point unlabelled: a wrong label would
//     last the whole take. A marker not labelled at the initial frame is
//     picked up later only where its template distances to two or more of its
//     segment's markers in view hold within 15 mm. An initialisation whose fit RMS exceeds init_max_rms_m
//     fails the call. After tracking, two labels' whole tracks are exchanged
//     when that halves their same-segment distance error over the take (two
//     markers that touched in the initial frame, a hand by the hip, separate
//     once the subject moves).
//     Left/right come from the template (left = subject's left, +X at rest
//     facing +Z), so a mirror image cannot fit (the trunk's back markers
//     break the mirror symmetry; the four yaw candidates are all proper rotations).
//  2. Tracking forwards and backwards from the initial frame. Stage A: markers
//     seen within max_coast_frames get a constant-velocity prediction and a
//     gate = gate_base_m + gate_speed_factor * |predicted step| + gate_sigma *
//     point uncertainty; one global assignment per frame (Hungarian, cost =
//     squared distance / gate^2, a dummy column per marker so a point beyond
//     every gate stays unlabelled: a ghost). An assignment that violates more
//     of its rigid partners (below) than it satisfies is dropped. Stage B
//     (occluded markers): the rigid transform (Kabsch) of the marker's rigid
//     partners from the frame it was last seen to this frame, applied to its
//     last position, predicts where it must reappear (with fewer than 3
//     partners: their mean displacement and a wider gate); candidates must also
//     keep every same-segment partner distance at a tight tolerance (3 mm +
//     4 std) and, with two partners in view, two distances; a point beyond the
//     gate (within 0.3 m) only after the coasting window (max_coast_frames)
//     and when three partner distances hold, one of them to a marker of its
//     own segment (partners learnt while the subject stood still can all agree
//     on a passing hand); a second
//     assignment over the points left. Learnt partners support but do not veto
//     a re-acquisition (they were learnt while the subject may have stood still).
//  3. Swap repair (RepairLabelSwaps below): pair distances that jump reveal
//     two labels exchanged; the exchange is undone and recorded.
//
// Failure modes: invalid options, an empty sequence, a marker set that does not
// validate against the skeleton, or no frame where the template fits (not a
// standing subject, too few points) return a failed Status; the output is then
// untouched. Everything else degrades to kMissing samples.
#pragma once

#include <string>
#include <vector>

#include "capture/point_cloud.h"
#include "data/marker_set.h"
#include "data/marker_trajectories.h"
#include "data/skeleton.h"
#include "data/status.h"

namespace mocap {

struct LabellingOptions {
  // Tracking gates, metres. A point may continue a track when it lies within
  // gate_base_m + gate_speed_factor * |v| / rate + gate_sigma * uncertainty_m
  // of the constant-velocity prediction.
  double gate_base_m = 0.02;       // > 0
  double gate_speed_factor = 0.5;  // >= 0, times the predicted step length
  double gate_sigma = 4.0;         // >= 0, times the point's 1-sigma uncertainty (NaN counts as 0)
  double max_speed_mps = 15.0;     // > 0: a predicted step longer than this / rate is not trusted
  // Re-acquisition of an occluded marker from its segment's visible markers.
  double reacquire_gate_m = 0.04;  // > 0, distance to the rigid-partner prediction (>= 3 partners)
  int max_coast_frames = 3;        // >= 0: frames a constant-velocity prediction survives without a measurement

  // Initialisation.
  int init_frame = -1;                    // -1 = choose automatically; else an index into clouds.frames
  int init_motion_span = 5;               // >= 1 frames, for the stillness score
  int init_candidates = 8;                // >= 1 frames tried, best score first
  double init_max_rms_m = 0.03;           // > 0: per-marker RMS of the fitted template above this fails
  double init_min_marker_fraction = 0.8;  // (0, 1]: markers that must be labelled at the initial frame
  double init_assign_gate_m = 0.08;       // > 0: a point farther than this from every fitted marker is a ghost

  // Rigid partners: two markers whose mutual distance stays constant (the same
  // segment by the marker set, or learnt: std below partner_max_std_m over at
  // least partner_min_samples frames, e.g. a knee marker on the knee axis and
  // the ankle marker). A distance off its mean by more than
  // partner_tolerance_m + 3 std violates the pair.
  double partner_max_std_m = 0.006;    // > 0
  int partner_min_samples = 30;        // >= 2
  double partner_tolerance_m = 0.012;  // > 0

  // Swap detection and repair (RepairLabelSwaps, run at the end).
  bool repair_swaps = true;

  bool IsValid(std::string* error) const;
};

struct LabelRepair {
  int first_frame = 0;  // indices into the sequence (add first_frame of the sequence for footage numbers)
  int last_frame = 0;   // inclusive
  std::string label_a, label_b;
  std::string what;  // e.g. "swap"
};

struct LabellingSummary {
  int frames = 0;
  int points_in = 0;        // all points of all frames
  int points_labelled = 0;  // kMeasured samples written
  int ghosts_rejected = 0;  // points left unlabelled
  int swaps_repaired = 0;
  int swaps_unresolved = 0;  // inconsistent runs the exchange did not fix
  int labels_dropped = 0;    // labels on another segment's point for the whole take (DropLabelsOffTheirSegment)
  int reacquisitions = 0;    // markers picked up again after an occlusion
  int init_frame = -1;       // index into the sequence
  double init_rms_m = 0;     // template fit RMS at the initial frame
  double init_scale = 0;     // template scale (subject height / template height)
  double init_yaw_rad = 0;   // facing at the initial frame, about +Y from +Z
  std::vector<LabelRepair> repairs;
  std::string OneLine() const;
};

// Labels `clouds` with the names of `marker_set` (markers on `skeleton`).
// Output: labels in marker_set order, kMeasured samples where a point was
// labelled (its position and uncertainty_m copied), kMissing elsewhere (gap
// filling is a later stage); frame_rate and first_frame from the sequence.
// `markers` is overwritten only on success; `summary` may be null.
Status LabelPointClouds(const PointCloudSequence& clouds, const Skeleton& skeleton, const MarkerSet& marker_set,
                        const LabellingOptions& options, MarkerTrajectories* markers,
                        LabellingSummary* summary = nullptr);

// Swap detection and repair on labelled trajectories (the last pass of
// LabelPointClouds, exposed for tests and for trajectories from elsewhere).
// Reference distance per marker pair: the median over (a sample of) the frames
// where both are valid, its spread 1.4826 * MAD; partners as in
// LabellingOptions. Per frame, a marker that violates any partner distance is
// a suspect; greedily, the exchange that removes the most violations is made
// while one exists: two markers whose samples, exchanged, violate none of
// their partners (position, state, uncertainty exchanged back: "swap"; when
// only one of them was a suspect, its violation must exceed 3x the tolerance
// and the run must last 5 frames, else it is undone), or a
// suspect whose position violates none of (and keeps at least two of) the
// partners of a marker missing in that frame (moved there: "relabel").
// Consecutive frames with the same repair make one LabelRepair; runs that
// stay inconsistent (a same-segment distance broken) count in swaps_unresolved.
// A learnt partner must also keep its distance within tolerance in 95% of the
// sampled frames.
// Labels not in `marker_set` take part through learnt partners only.
Status RepairLabelSwaps(const MarkerSet& marker_set, const LabellingOptions& options, MarkerTrajectories* markers,
                        LabellingSummary* summary = nullptr);

// Labels that left their segment for the whole take: a label whose distance
// to every same-segment marker (two or more, each pair seen together in
// partner_min_samples frames or more) spreads (1.4826 MAD over the take) by
// more than partner_max_std_m and by more than 10x the widest spread of those
// markers' own pairs that hold (spread <= 4 partner_max_std_m; one at least),
// is on another segment's point (a finger marker taken for a hidden hip marker at the
// start-up: the hand swings, the pelvis does not bend). Its samples become
// missing (gap filling may then rebuild it from its segment) and it is
// reported as a LabelRepair with what = "dropped". Runs after RepairLabelSwaps
// in LabelPointClouds; counts in LabellingSummary::labels_dropped.
Status DropLabelsOffTheirSegment(const MarkerSet& marker_set, const LabellingOptions& options,
                                 MarkerTrajectories* markers, LabellingSummary* summary = nullptr);

// A global minimum-cost one-to-one assignment (Hungarian / Jonker–Volgenant
// shortest augmenting paths, O(n^3)) for a rows x cols cost matrix, row-major,
// finite costs. Returns for each row the assigned column or -1 (when rows >
// cols some rows stay unassigned). Exposed for tests.
std::vector<int> SolveAssignment(const std::vector<double>& cost, int rows, int cols);

}  // namespace mocap
