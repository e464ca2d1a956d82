// The tracking pipeline of `mocap track` (the controller layer; every step is a
// free function of its own module):
//
//   footage (TAKE/videos/camNN.*, one per camera of the rig; or 2D CSVs)
//     -> blobs per camera per frame   (capture/blobs.h: BlobDetector)
//     -> unlabelled 3D points          (capture/matching.h: MatchPointClouds)
//     -> labelled trajectories         (capture/labelling.h: LabelPointClouds)
//     -> gaps filled                   (capture/gap_fill.h: FillGaps)
//     -> optional zero-lag low-pass    (capture/filter.h: ButterworthFilter)
//
// World frame, metres, Y up throughout. Footage is matched to the rig's
// cameras by name (the file or folder stem, "cam01"); every camera of the rig
// needs footage and every footage a camera, and every camera the same frame
// count (a video that stops early fails, naming it).
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "capture/blobs.h"
#include "capture/filter.h"
#include "capture/gap_fill.h"
#include "capture/labelling.h"
#include "capture/matching.h"
#include "capture/point_cloud.h"
#include "data/camera_rig.h"
#include "data/marker_set.h"
#include "data/marker_trajectories.h"
#include "data/skeleton.h"
#include "data/status.h"

namespace mocap {

struct TrackOptions {
  BlobOptions blobs;
  // Blobs of lower Blob::quality are not matched: a partly occluded or merged
  // marker's centroid is biased by millimetres yet agrees across cameras, so no
  // gate downstream can tell it from a marker. In [0, 1]; 0 = keep all.
  double min_blob_quality = 0.8;
  MatchingOptions matching;
  LabellingOptions labelling;
  GapFillOptions gap_fill;
  bool filter = false;  // Butterworth after the gap fill
  ButterworthOptions butterworth;
  double frame_rate = 0;  // Hz; 0 = the first video's container rate (required for PNG folders and CSVs)
  int threads = 1;        // >= 1: cameras decoded in parallel, frames matched in chunks
  bool IsValid(std::string* error) const;
};

struct TrackSummary {
  std::string source;  // the footage folder or the 2D CSV folder
  int frames = 0, cameras = 0;
  double frame_rate = 0;
  int blobs = 0;  // detected (or read), all cameras and frames
  MatchingSummary matching;
  LabellingSummary labelling;
  GapFillSummary gaps;
  int samples_filtered = 0;
  // Per marker (labels in marker-set order): fraction of frames labelled from a
  // measurement, and valid after gap filling.
  std::vector<double> measured_fraction, valid_fraction;
  // The stage that failed after the input was read ("match", "label", "fill",
  // "filter"): the work ran but did not succeed; empty otherwise.
  std::string failed_stage;
  double detect_seconds = 0, match_seconds = 0, label_seconds = 0, fill_seconds = 0;
  std::string OneLine() const;
};

// done / total for a stage ("detect", "match", "label", "fill").
using TrackProgress = std::function<void(const std::string& stage, int done, int total)>;

// Blobs of every camera's footage in `footage_dir` (capture/frame_source.h
// layout), frames[f][c] in rig order, blobs of quality >= min_quality. *frame_rate receives the first video's
// container rate (0 for PNG folders).
Status DetectFootageBlobs(const std::string& footage_dir, const CameraRig& rig, const BlobOptions& options,
                          double min_quality, int threads, const TrackProgress& progress, std::vector<FrameBlobs>* frames,
                          double* frame_rate, int* blob_count);

// 2D points of DIR/<camera name>.csv for every rig camera (capture/points2d.h;
// labels ignored, studio truth rows with visible = 0 skipped), frames[f][c];
// frames run from 0 to the largest frame number in any file (at most 1e6).
Status ReadPoints2dFolder(const std::string& dir, const CameraRig& rig, std::vector<FrameBlobs>* frames,
                          int* blob_count);

// Matching -> labelling -> gap fill -> filter, on blobs already in memory.
// Fails with one line on invalid options, a rig that does not validate, or a
// stage's failure (labelling: no frame where the template fits); `markers` is
// written only on success.
Status TrackBlobs(const std::vector<FrameBlobs>& frames, const CameraRig& rig, const Skeleton& skeleton,
                  const MarkerSet& marker_set, const TrackOptions& options, const TrackProgress& progress,
                  MarkerTrajectories* markers, TrackSummary* summary);

// The whole take: DetectFootageBlobs(TAKE/videos) or, with points2d_dir not
// empty, ReadPoints2dFolder(points2d_dir); then TrackBlobs.
Status TrackTake(const std::string& take_dir, const std::string& points2d_dir, const CameraRig& rig,
                 const Skeleton& skeleton, const MarkerSet& marker_set, const TrackOptions& options,
                 const TrackProgress& progress, MarkerTrajectories* markers, TrackSummary* summary);

}  // namespace mocap
