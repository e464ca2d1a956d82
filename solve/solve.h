// The solve: fits a skeleton to labelled 3D markers (the motion) and estimates
// the subject's bone lengths and marker offsets (the calibration). Ceres stays
// inside solve/*.cpp; this header speaks data/ types only.
//
// Model. A Subject is a Skeleton plus a MarkerSet on it. Marker m lives on
// segment s(m) at offset o_m (marker_in_segment, metres); its predicted world
// position at a pose is world_from_joint[s(m)] * o_m (data/kinematics.h). A
// label in the marker file is matched to the set with MarkerSet::Find (the
// contract's label rule); labels the set does not know are ignored.
//
// Motion solve (SolveMotion): per frame, Levenberg–Marquardt over the pose:
//   root translation (3), a rotation per kFree/kBall joint (3), an angle per
//   kHinge joint (1, about its axis relative to rest); kFixed joints keep rest.
// Each rotation is a rotation vector delta around a reference R_ref (local =
// R_ref * Exp(delta)); R_ref is the previous frame's solution and is re-centred
// after every frame, so the parameterisation never meets an Euler singularity
// and cannot flip by 180 degrees. Warm start: the constant-velocity prediction.
// A warm-started frame whose worst marker exceeds reinit_threshold is solved
// again from the previous pose and from a fresh rigid-fit start; the lowest
// cost wins. A stretch of struggling frames (worst marker above
// struggle_threshold) followed by a frame that did not struggle is solved again
// backwards from that frame (backward_pass): a take that starts in a wrong
// basin, which the forward pass only leaves when the motion lets it, is found
// again from the right one; each frame keeps the pose of lower marker cost.
// Then (smoother_weight > 0) the whole clip is refined in one sparse
// problem with a joint-acceleration penalty (solve/smoother.h).
// Cost (all in metres):
//   sum_m rho( |sqrt(w_m) * c_m * (p_m(pose) - x_m)|^2 )     markers present this frame
//   + sum_j |limit_weight * excess_j|^2                        joint-limit penalties
//   + sum_j |smoothness_weight * (q_j - q_j,predicted)|^2      constant-velocity prior
// where rho is a Cauchy loss of scale robust_scale, w_m the marker set's weight
// and c_m = min(1, reference_sigma / sigma_m) when the trajectories carry
// per-sample uncertainty sigma_m (else 1). Missing samples contribute nothing.
// Joint limits (XYZ Euler from rest, data/skeleton.h) are smooth one-sided
// quadratic penalties; ball joints whose Y range reaches +-80 degrees (the
// shoulders) get none, since their Euler angles would pass gimbal lock.
//
// Calibration (CalibrateSubject): one Ceres problem over `frames` frames chosen
// across the take (SubjectCalibrationOptions::selection; their initial poses
// from a per-frame solve of those frames alone, in time order, with the initial
// subject): per-frame poses + shared per-segment scales (each segment's
// child offsets rest_translation = s_g * initial rest_translation; a left/right
// pair shares g by default) + each marker's offset. Priors:
// (o_m - s_g(m) * o_m,initial) / sigma_m and (s_g - 1) / scale_prior_sigma,
// so offsets and scales the frames do not observe stay near the initial
// subject (e.g. bones with no marker of their own, such as the neck). A
// marker's prior moves with its segment's scale s_g(m) (that of the segment's
// child offsets; 1 on a leaf segment), as OpenSim's scale tool moves markers;
// sigma_m is the marker's offset_sigma, else offset_prior_sigma. A static
// trial cannot tell a longer thigh from a knee marker placed lower: the knee
// and ankle markers' few-mm priors keep them at their joints' level.
#pragma once

#include <string>
#include <vector>

#include "data/marker_set.h"
#include "data/marker_trajectories.h"
#include "data/motion.h"
#include "data/skeleton.h"
#include "data/status.h"

namespace mocap {

// A skeleton with the markers placed on it; the calibration's output and the
// motion solve's input. Reusable for the subject's other takes.
struct Subject {
  Skeleton skeleton;
  MarkerSet markers;
  Status Validate() const;  // skeleton, marker set against it, at least one marker
};

// The solve's quality gate (SolveSummary::gates): the marker RMS over every
// sample, and the fraction of frames whose worst marker is above frame_worst.
// A real take's soft tissue slides (cmu_85_02's RFWT in the tuck) are a few
// frames' worth; the fraction lets them pass while a lost limb fails.
struct SolveGateOptions {
  double max_rms = 0.010;           // m
  double frame_worst = 0.030;       // m; a frame whose worst marker is above this is "over"
  double max_over_fraction = 0.01;  // of the frames, in [0, 1]; 0 = no frame may be over
  bool IsValid(std::string* error) const;
};

struct SolveOptions {
  double robust_scale = 0.015;  // Cauchy scale, m (an error well above this barely pulls)
  // m per radian past a joint limit: on the first frame (the solve from the
  // rest pose, where limits keep the arms out of wrong minima) and on the
  // frames after it (warm-started, already in the right basin). Tracking
  // limits are off by default: the built-in humanoid's limits are tighter than
  // real motion (the CMU walk's ankles reach -56 degrees about Y, limit -30).
  double limit_weight = 0.1;
  double tracking_limit_weight = 0.0;
  double smoothness_weight = 0.001;  // m per radian (or per m of root travel) off the prediction
  double reference_sigma = 0.002;    // m; samples with uncertainty above this weigh less
  int max_iterations = 20;           // LM iterations per frame (the first frame gets 5x)
  // Whole-clip smoother after the per-frame solve (solve/smoother.h): one sparse
  // problem over every frame, the same robust marker terms plus
  // |smoother_weight * joint acceleration|^2, acceleration in rad/s^2 (root:
  // m/s^2), so the weight is m per rad/s^2. 0 = per-frame solve only.
  double smoother_weight = 2e-6;
  int smoother_iterations = 20;
  // The smoother stops once an iteration changes its cost by this fraction of
  // itself or less. On the 300-frame walk the cost settles in 3 iterations
  // (6.696e-4 -> 4.9377e-4) and then crawls by 4e-7 of itself an iteration;
  // 1e-9 took 5x the time and moved the joints' error against the truth by
  // 0.005 degrees (4 mm noise, Smoother.KeepsTruthAndHelpsWithNoise: 4.330
  // at 1e-9, 4.325 at 1e-6).
  double smoother_tolerance = 1e-6;
  // Clips longer than smoother_window frames are smoothed in windows of that
  // many frames overlapping by smoother_overlap, each its own problem from the
  // per-frame solution, blended across the middle half of each overlap (the
  // quarter at each end, where a window's boundary frames lack one side of
  // their acceleration terms, is not used). Memory then stays at one window per
  // thread whatever the clip's length; smoother_threads windows run at once.
  int smoother_window = 600;
  int smoother_overlap = 80;
  int smoother_threads = 1;
  // Which minimiser: false (the default) the solve's own Levenberg-Marquardt
  // loops (per frame on the dense normal equations, the smoother on banded
  // ones, a block Cholesky two frames wide); true Ceres on the same costs (per
  // frame dense, the smoother one general sparse problem), the reference for
  // tests and the bench.
  bool use_ceres = false;
  // m; a warm-started frame whose worst marker is above this is solved again
  // from the previous pose and from a fresh start (the lower cost wins); 0 = never.
  double reinit_threshold = 0.05;
  double struggle_threshold = 0.03;  // m; a frame whose worst marker is above this "struggled"
  // Struggling stretches solved again backwards from the good frame after
  // them (see the header comment); the backward pass goes on past the stretch
  // until both passes agree (every marker within 1 mm) or the clip starts.
  bool backward_pass = true;
  // m; a sample further than this from its marker's place on the solved
  // skeleton is reported as outlying (SolveSummary::outlying_runs). The
  // default is 3 Cauchy scales: such a sample weighs under a tenth of a fitted
  // one, so the pose mostly follows the other markers there (a slipped or
  // pushed marker, a wrong label).
  double outlier_threshold = 0.045;
  int min_markers = 3;    // frames with fewer matched markers keep the prediction
  SolveGateOptions gate;  // what SolveSummary::gates measure against
  bool verbose = false;   // let Ceres log (glog) to stderr; off: the solve prints nothing
  bool IsValid(std::string* error) const;
};

struct MarkerFit {
  std::string name;  // marker set name
  int samples = 0;   // frames where it was present
  double rms = 0.0;  // m, over those frames
  double max = 0.0;  // m
};

struct FrameFit {
  int markers = 0;           // present this frame
  int worst_marker = -1;     // index into SolveSummary::markers, -1 if none present
  double worst_error = 0.0;  // m
  double rms = 0.0;          // m
  int iterations = 0;
};

// A stretch of consecutive frames in which one marker's samples are all
// outlying (further than SolveOptions::outlier_threshold from the model).
struct OutlyingRun {
  int marker = -1;      // index into SolveSummary::markers
  int first_frame = 0;  // inclusive
  int last_frame = 0;   // inclusive
  int peak_frame = 0;   // where the error is largest
  double peak = 0.0;    // m
  int donor = -1;       // the run overlaps a pattern fill of this marker from it (SolveSummary::pattern_fills)
};

// A stretch in which a marker's samples are another marker's plus a linearly
// changing offset: a pattern fill (solve/donor_fill.h), not a measurement. Of
// the pair the detector finds, `marker` is the one that fits its segment
// worse over the stretch. The solve fits these samples as any other; the
// report names them so that a run they cause is not read as the model's.
struct PatternFill {
  int marker = -1;      // index into SolveSummary::markers
  int donor = -1;       // index into SolveSummary::markers
  int first_frame = 0;  // inclusive
  int last_frame = 0;   // inclusive
  double rms = 0.0;     // m, the marker's error over the stretch
};

// One quality figure against its budget; passes when value <= budget. Both in
// `unit` ("mm", "%"), as report.json stores them.
struct Gate {
  std::string name;  // what is measured, for people ("marker RMS")
  double value = 0.0;
  double budget = 0.0;
  std::string unit;
  bool passed() const { return value <= budget; }
};

// A stretch of consecutive frames whose worst marker is above
// SolveGateOptions::frame_worst.
struct FrameRun {
  int first_frame = 0, last_frame = 0;  // inclusive
  int peak_frame = 0;                   // the stretch's largest worst-marker error
  double peak = 0.0;                    // m
  std::vector<int> markers;             // the frames' worst markers (SolveSummary::markers), most frequent first
};

struct SolveSummary {
  int frames = 0;
  int matched_labels = 0;  // file labels that found a marker in the set
  std::vector<std::string> unmatched_labels;
  double rms = 0.0;                        // m, over every present sample
  double max = 0.0;                        // m
  std::vector<MarkerFit> markers;          // one per subject marker
  std::vector<FrameFit> frame_fits;        // one per frame
  std::vector<int> struggled_frames;       // worst marker above SolveOptions::struggle_threshold
  int backward_frames = 0;                 // frames solved again by the backward pass
  int backward_kept = 0;                   // of those, frames whose backward pose was kept
  std::vector<OutlyingRun> outlying_runs;  // by marker, then frame; a missing sample ends a run
  std::vector<PatternFill> pattern_fills;  // by marker, then frame
  std::vector<FrameRun> frames_over;       // frames whose worst marker is above the gate's frame_worst
  int frames_over_count = 0;               // frames in frames_over
  // Of those, frames whose worst marker is a sample of a pattern fill
  // (pattern_fills): over because of a fill, not a measurement. Reported
  // only; the gate counts them.
  int frames_over_in_pattern_fills = 0;
  std::vector<Gate> gates;      // SolveOptions::gate's figures (EvaluateSolveGates)
  int smoother_iterations = 0;  // LM iterations of the whole-clip smoother (0: off)
  double seconds = 0.0;         // wall time of the per-frame solves and the smoother
  double ms_per_frame() const { return frames > 0 ? 1000.0 * seconds / frames : 0.0; }
  std::string BriefReport() const;  // one line
  bool passed() const;              // every gate passed
  std::string GateReport() const;   // one line: each gate's value and budget, the failed ones first
};

// Fills summary->frames_over, frames_over_count, frames_over_in_pattern_fills
// and gates from its frame_fits, rms, markers and pattern_fills (SolveMotion
// calls it with SolveOptions::gate).
void EvaluateSolveGates(const SolveGateOptions& options, SolveSummary* summary);

// Solves every frame of `markers` on `subject`. The output motion has the
// trajectories' rate and frame count, on subject.skeleton. Fails (one line)
// when the options or subject are invalid, the trajectories are invalid or
// empty, or no label matches the marker set.
Status SolveMotion(const Subject& subject, const MarkerTrajectories& markers, const SolveOptions& options,
                   Motion* motion, SolveSummary* summary);

struct SubjectCalibrationOptions {
  int frames = 30;                    // chosen from the usable frames of the take (selection)
  double min_present_fraction = 0.8;  // a usable frame has this fraction of the matched markers
  // kSpread (the default): evenly in time over the whole take. kCoverage:
  // farthest-point sampling of the usable frames' marker configurations, each
  // seen from its root segment's markers (a rigid fit onto their places in a
  // frame mid-take), so the chosen frames span the poses, not the time;
  // the first pick is the most typical frame (nearest the median). On a take
  // that stands, then moves, coverage puts the frames where the joints move;
  // on a tumbling take (cmu_85_02) it fits the clip worse than kSpread: its
  // extremes are the tumble's, where the chest is not rigid (docs/STATUS.md).
  enum class Selection { kCoverage, kSpread } selection = Selection::kSpread;
  // m; kCoverage only samples frames in which every pair of markers on one
  // segment is within this of its median distance over the take (doubled
  // until half the frames qualify): the extremes it seeks are then poses,
  // not soft tissue slides or glitches.
  double rigid_tolerance = 0.015;
  // m; after the first fit, samples further than this from the fitted model
  // (soft tissue sliding, a marker knocked, a wrong basin) are left out and
  // the fit repeated from where it stopped; 0 = keep every sample.
  double trim_threshold = 0.03;
  // Rounds of: solve the chosen frames' poses again with the subject as
  // fitted so far, fit again from them (kept while the fit's RMS falls).
  int repose_rounds = 1;
  // The chosen frames are picked from a grid of every k-th usable frame, at
  // most this many, whose initial poses come from one warm-started solve of
  // the grid in time order (k = 1, every frame, on takes up to this long).
  int initial_pose_frames = 1000;
  bool symmetric = true;             // left/right segments share one scale
  double offset_prior_sigma = 0.02;  // m
  double scale_prior_sigma = 0.1;    // relative
  // The prior sigmas hold for this many frames; with more, the priors'
  // weights grow with the frames as the data term does (sigmas / sqrt(frames /
  // prior_frames)), so more frames sharpen the data's say, not its balance.
  int prior_frames = 30;
  double marker_sigma = 0.002;  // m, the data term's unit
  double robust_scale = 0.02;   // m, Cauchy
  int max_iterations = 25;
  SolveOptions pose;  // the initial per-frame solve
  bool IsValid(std::string* error) const;
};

struct SubjectCalibrationSummary {
  std::vector<int> frames_used;  // frame indices of the take, in time order
  int samples = 0;               // marker samples in the fit
  int samples_trimmed = 0;       // of those, left out by trim_threshold
  double rms_before = 0.0;       // m, marker RMS over those frames with the initial subject
  double rms_after = 0.0;        // m, with the calibrated subject
  std::vector<std::string> scale_groups;
  std::vector<double> scales;  // one per group, relative to the initial subject
  int iterations = 0;
  double seconds = 0.0;
  double pose_seconds = 0.0;        // of those, the per-frame solves of the pose grid (initial poses, re-pose)
  std::string BriefReport() const;  // one line
};

// Calibrates `initial` to the take: see the header comment. `initial` is also
// the prior. Fails when the options or subject are invalid or the take has
// fewer usable frames than 1.
Status CalibrateSubject(const Subject& initial, const MarkerTrajectories& markers,
                        const SubjectCalibrationOptions& options, Subject* calibrated,
                        SubjectCalibrationSummary* summary);

// Distance of each joint from its parent (0 for the root), m: the bone lengths.
std::vector<double> BoneLengths(const Skeleton& skeleton);

// Plug-in Gait's leg length (the .vsk's LeftLegLength / RightLegLength, a tape
// measurement from the ASIS to the medial malleolus, passing over the knee) on
// a subject at its rest pose, m: |ASIS marker - knee joint centre| + |knee
// joint centre - ankle joint centre|. The ankle joint centre stands in for the
// medial malleolus (same height; half an ankle width, ~35 mm, to the side,
// which lengthens a 410 mm shank by ~1.5 mm). `left` picks the side; the ASIS
// marker is LFWT/LASI (RFWT/RASI) and the joints knee_l/ankle_l (_r). Returns
// 0 when the marker or joints are missing.
double PigLegLength(const Subject& subject, bool left);

// The scale group of a segment: its name with a trailing _l / _r (or a leading
// left / right) dropped when `symmetric`, else the name itself.
std::string ScaleGroupOf(const std::string& segment, bool symmetric);

}  // namespace mocap
