// Labelling of unlabelled marker exports (C3D/TRC columns such as `*12`,
// `Unlabeled 1003`) by a marker set, per sample. World frame, metres, Y up.
//
// The input's columns hold tracklets: a column may hold several, separated by
// gaps, and an exporter may have joined two markers' tracklets in one column.
// So the labeller works on pieces, not columns:
//  1. Tracklets: each column is cut at gaps and at jumps (a sample whose
//     second difference exceeds jump_m: a tail exchanged between two markers).
//  2. Start (no standing frame needed): candidate frames with the most long
//     tracklets in view are labelled on their own by matching pairwise
//     distances. The largest rigid clusters (head, pelvis, chest) are tried as
//     seeds: every assignment of the cluster's points consistent with its
//     distances, then a beam search grows the labelling label by label, each
//     point scored by its distances to the labels placed (rigid pairs: within
//     their tolerance; other pairs: inside their range) and by chirality
//     (signed volumes of marker quadruples that keep their sign: a mirror image
//     has the same distances but the opposite volumes). A marker set on a
//     skeleton (rest positions known) places its whole trunk from each seed by
//     a similarity fit of the rest positions (any rotation, uniform scale), so
//     the trunk's shape settles front/back, and the joint centres that fit
//     predicts (hips, clavicles, shoulders) bound the limb markers' distances;
//     its template distances alone can fit a subject's front/back flip. Each
//     candidate's distances also pay when its points did not move together
//     over +-1 s where the set says they should (the data's own rigidity). The
//     frame and seed with the best score win, then its left/right mirror
//     labelling is tried (chirality decides) and the subject's size is taken
//     from the start's rigid distances.
//  3. Growth along the take: a labelled tracklet's label holds over its whole
//     span; an unlabelled tracklet takes a label free over its span when its
//     distances to that label's rigid partners (and its continuity with the
//     label's previous and next samples) fit, best pairs first, an ambiguous
//     one only once its rivals are settled; the acceptable misfit grows in
//     levels, a loose fit only when no other label comes close. A label with
//     few rigid partners may be supported by three narrow distance ranges.
//     Ghosts and unnamed extra points fit no label and stay unlabelled.
//  4. Verification: a labelled tracklet whose first or last frames break its
//     rigid partners' distances is split there (a jump too small for 1.).
//  5. Self-learning: the subject's own pairwise distances (and which pairs are
//     rigid, which quadruples keep their sign) are learnt from the confidently
//     labelled frames, and the take is labelled again with them.
//
// The model (LabelModel) comes from a marker set on a skeleton (rest-pose
// distances within segments, joint-centred bounds between adjacent segments,
// chain-length bounds elsewhere) or is learnt from a labelled take of any set
// (LearnLabelModel). Failure: invalid options or model, NaN/inf coordinates,
// no points, fewer than 4 (or fewer than half the) model labels placed at the
// best start frame: the set does not fit the take. Everything
// else degrades to unlabelled samples.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <string>
#include <vector>

#include "data/marker_set.h"
#include "data/marker_trajectories.h"
#include "data/skeleton.h"
#include "data/status.h"

namespace mocap {

// Pairwise-distance model of a marker set. Distances in metres.
struct LabelPairModel {
  float mean = 0;  // expected distance
  float tol = 0;   // rigid pairs: |d - mean| within tol is a fit
  float lo = 0;    // every pair: d outside [lo, hi] does not fit
  float hi = 1e9f;
  bool rigid = false;
};

struct ChiralQuad {
  int a = 0, b = 0, c = 0, d = 0;  // label indices
  int sign = 1;                    // sign of det[b - a, c - a, d - a]
};

struct LabelModel {
  std::string name;
  std::vector<std::string> labels;
  std::vector<int> cluster;           // per label: rigid cluster (segment) index
  std::vector<std::string> clusters;  // cluster names
  std::vector<int> mirror;            // per label: its left/right counterpart by name, -1 none
  std::vector<LabelPairModel> pairs;  // labels x labels, symmetric
  std::vector<ChiralQuad> chiral;
  // Rest-pose positions (m), one per label, when the model comes from a marker
  // set on a skeleton; empty for a learnt model. The start frame then fits the
  // trunk (the three largest clusters) to them, any rotation, uniform scale.
  std::vector<Eigen::Vector3d> rest;
  // Joint centres the trunk fit predicts (rest positions, m), and per label
  // its distance to them at rest: constant for a marker on the segment the
  // joint moves (exact), a range through the chain otherwise.
  struct Anchor {
    int label = 0, joint = 0;  // joint: index into anchor_rest
    bool exact = false;
    float mean = 0, tol = 0, lo = 0, hi = 0;  // rest units (m at scale 1)
  };
  std::vector<Eigen::Vector3d> anchor_rest;
  std::vector<Anchor> anchors;

  int size() const { return static_cast<int>(labels.size()); }
  const LabelPairModel& pair(int a, int b) const { return pairs[static_cast<size_t>(a) * labels.size() + b]; }
  LabelPairModel& pair(int a, int b) { return pairs[static_cast<size_t>(a) * labels.size() + b]; }
  int Find(const std::string& label) const;  // contract's label rule, or -1
  Status Validate() const;
};

// The model of a marker set on the rest pose of `skeleton`: segments are the
// rigid clusters (tolerance rigid_tol_m + rigid_tol_fraction x distance for
// subjects of other proportions), adjacent segments bound their markers'
// distance through the joint centre, others by the chain length (x 1.25).
Status LabelModelFromMarkerSet(const MarkerSet& marker_set, const Skeleton& skeleton, LabelModel* model,
                               double rigid_tol_m = 0.02, double rigid_tol_fraction = 0.15);

struct LearnModelOptions {
  int min_samples = 20;        // >= 2 frames with both markers for a pair to be learnt
  double rigid_std_m = 0.006;  // > 0: pairs whose distance std is below this are rigid
  double rigid_tol_sigma = 4;  // > 0: tol = tol_floor_m + rigid_tol_sigma x std
  double tol_floor_m = 0.006;  // > 0
  double range_margin = 0.15;  // >= 0: non-rigid range widened by this fraction of the mean + 0.03 m
  int max_chiral = 200;        // >= 0 quadruples kept
  bool IsValid(std::string* error) const;
};

// Learns a model from a labelled take (its labels as they are; `use` per
// sample, frame-major like markers.states, may be empty: every valid sample).
// Fails with fewer than 4 labels that have samples.
Status LearnLabelModel(const MarkerTrajectories& labelled, const LearnModelOptions& options, LabelModel* model,
                       const std::vector<char>* use = nullptr);

// The model as JSON: the marker-set format's header ("format":
// "mocap-markerset") and a "markers" list (name, segment = cluster), plus the
// "label_model" object (pairs, chirality) only this labeller reads.
std::string SerializeLabelModelJson(const LabelModel& model);
Status ParseLabelModelJson(const std::string& name, const std::string& text, LabelModel* model);
bool IsLabelModelJson(const std::string& text);  // has a "label_model" object

struct LabelTrackletsOptions {
  double jump_m = 0.02;           // > 0: second difference that cuts a tracklet
  int min_tracklet_frames = 2;    // >= 1: shorter pieces are never labelled
  int start_candidates = 6;       // >= 1 start frames tried
  int beam_width = 24;            // >= 1
  double miss_cost = 10.0;        // > 0: cost of leaving a label unplaced at the start frame
  double chiral_cost = 6.0;       // >= 0: cost of a quadruple of the wrong sign
  double accept_cost = 1.0;       // > 0: mean squared normalised misfit a label may have
  double ambiguity_margin = 0.5;  // >= 0: second-best label this much worse before a tracklet is settled
  int max_score_frames = 40;      // >= 1 frames of a tracklet scored
  int relearn_passes = 1;         // >= 0 self-learning passes
  bool IsValid(std::string* error) const;
};

struct LabelDecision {
  std::string what;                     // "tracklet split", "swap repaired", "relabel"
  std::string label;                    // the label concerned ("" for a split of an unlabelled piece)
  int column = -1;                      // input column
  int first_frame = 0, last_frame = 0;  // indices into the take, inclusive
};

struct LabelTrackletsSummary {
  int frames = 0;
  int columns_in = 0;
  int tracklets = 0;
  int tracklets_labelled = 0;
  int samples_in = 0;
  int samples_labelled = 0;
  int jump_splits = 0;    // cuts at a jump (1.)
  int verify_splits = 0;  // cuts by the rigid partners (4.)
  int start_frame = -1;
  int start_labels = 0;  // labels placed at the start frame
  double start_cost = 0;
  int leftover_columns = 0;  // `*N` columns written
  std::vector<int> samples_per_label;
  std::vector<LabelDecision> decisions;
  std::string OneLine() const;
};

struct LabelTrackletsResult {
  MarkerTrajectories markers;  // model labels in model order, then the leftovers `*N`
  // Per input sample (frame-major over the input's columns): the model label
  // it was given, -1 unlabelled.
  std::vector<int> sample_label;
  // Per input sample: confidence in [0, 1] of its label (0 when unlabelled).
  std::vector<float> sample_confidence;
  LabelModel learnt;  // the model after self-learning (what --write-markerset can save)
};

// Called with a pass number (1 = the labelling by `model`, 2.. the passes
// after self-learning) and the number of passes.
using LabelProgress = std::function<void(int pass, int passes)>;

// Labels `input` (any labels; treated as anonymous) with `model`. `result` is
// written only on success; `progress` may be empty.
Status LabelTracklets(const MarkerTrajectories& input, const LabelModel& model, const LabelTrackletsOptions& options,
                      LabelTrackletsResult* result, LabelTrackletsSummary* summary = nullptr,
                      const LabelProgress& progress = {});

}  // namespace mocap
