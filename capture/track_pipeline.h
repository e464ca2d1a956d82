// The tracking pipeline of `mocap track` (the controller layer; every step is a
// free function of its own module):
//
//   footage (TAKE/videos/camNN.*, one per camera of the rig; or 2D CSVs)
//     -> blobs per camera per frame   (capture/blobs.h: BlobDetector)
//     -> unlabelled 3D points          (capture/matching.h: MatchPointClouds)
//     -> labelled trajectories         (capture/labelling.h: LabelPointClouds; where it
//                                       cannot start, capture/cloud_tracklets.h and
//                                       capture/label_tracklets.h: LabelTracklets)
//     -> one-frame spikes removed      (capture/spikes.h: RemoveSpikes)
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
#include "capture/frame_source.h"
#include "capture/gap_fill.h"
#include "capture/label_tracklets.h"
#include "capture/labelling.h"
#include "capture/matching.h"
#include "capture/point_cloud.h"
#include "capture/points2d.h"
#include "capture/spikes.h"
#include "data/camera_rig.h"
#include "data/marker_set.h"
#include "data/marker_trajectories.h"
#include "data/skeleton.h"
#include "data/status.h"

namespace mocap {

// Which labeller turns the clouds into labelled markers: the point-cloud
// labeller (capture/labelling.h, the default), the tracklet labeller
// (capture/label_tracklets.h, which needs no standing frame), or the first
// with the second where it cannot start (kAuto). The tracklet labeller is not
// the default: on studio takes it labels fewer markers right (a mid-stride
// 8-camera walk 96.7 % against 100 %; docs/STATUS.md).
enum class TrackLabeller { kClouds, kTracklets, kAuto };

struct TrackOptions {
  BlobOptions blobs;
  TrackLabeller labeller = TrackLabeller::kClouds;
  // Blobs of lower Blob::quality are not matched: a partly occluded or merged
  // marker's centroid is biased by millimetres yet agrees across cameras, so no
  // gate downstream can tell it from a marker. In [0, 1]; 0 = keep all.
  double min_blob_quality = 0.8;
  MatchingOptions matching;
  LabellingOptions labelling;
  SpikeOptions spikes;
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
  // "point clouds" (capture/labelling.h), or "tracklets" where that could not
  // start (first_labeller_error says why) and capture/label_tracklets.h
  // labelled the take instead (tracklets holds its summary).
  std::string labeller = "point clouds";
  std::string first_labeller_error;
  LabelTrackletsSummary tracklets;
  int spikes_removed = 0;  // measured samples made missing by RemoveSpikes (then gap-filled)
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

// Frames of 2D blobs delivered a chunk at a time, so a long take is never held
// whole: TrackTake keeps only the chunk being matched and the one being read.
constexpr int kTrackChunkFrames = 256;

class BlobChunkSource {
 public:
  virtual ~BlobChunkSource() = default;
  // The next up to max_frames frames, chunk[i][c] in rig order; empty at the end.
  virtual Status Next(int max_frames, std::vector<FrameBlobs>* chunk) = 0;
  virtual long blob_count() const = 0;  // delivered so far
};

// Every camera's footage in a folder (capture/frame_source.h layout), decoded
// and detected chunk by chunk, cameras in parallel (threads). Open checks the
// footage against the rig (names, sizes, equal frame counts).
class FootageBlobChunks : public BlobChunkSource {
 public:
  Status Open(const std::string& footage_dir, const CameraRig& rig, const BlobOptions& options, double min_quality,
              int threads);
  Status Next(int max_frames, std::vector<FrameBlobs>* chunk) override;
  long blob_count() const override { return blob_count_; }
  int num_frames() const { return num_frames_; }
  double frame_rate() const { return frame_rate_; }  // the first video's container rate; 0 for PNG folders

 private:
  std::vector<FrameSource> sources_;
  std::vector<BlobDetector> detectors_;
  double min_quality_ = 0;
  int threads_ = 1, num_frames_ = 0, next_ = 0;
  double frame_rate_ = 0;
  long blob_count_ = 0;
};

// DIR/<camera name>.csv for every rig camera (capture/points2d.h; labels
// ignored, studio truth rows with visible = 0 skipped), read a line at a time:
// each file's rows must be in frame order. Frames run from 0 to the largest
// frame number in any file (at most 1e6).
class Points2dBlobChunks : public BlobChunkSource {
 public:
  Status Open(const std::string& dir, const CameraRig& rig);
  Status Next(int max_frames, std::vector<FrameBlobs>* chunk) override;
  long blob_count() const override { return blob_count_; }

 private:
  Status Advance(int camera);  // reads the camera's next row into pending_
  std::vector<Points2dReader> readers_;
  std::vector<Point2d> pending_;
  std::vector<bool> has_pending_;
  std::vector<int> last_frame_;
  int next_ = 0;
  long blob_count_ = 0;
};

// Blobs of every camera's footage in `footage_dir` (capture/frame_source.h
// layout), frames[f][c] in rig order, blobs of quality >= min_quality. *frame_rate receives the first video's
// container rate (0 for PNG folders).
Status DetectFootageBlobs(const std::string& footage_dir, const CameraRig& rig, const BlobOptions& options,
                          double min_quality, int threads, const TrackProgress& progress,
                          std::vector<FrameBlobs>* frames, double* frame_rate, int* blob_count);

// The same as Points2dBlobChunks, every frame at once: frames[f][c].
Status ReadPoints2dFolder(const std::string& dir, const CameraRig& rig, std::vector<FrameBlobs>* frames,
                          int* blob_count);

// Labelling -> gap fill -> filter, on matched points; summary holds what ran
// before (TrackBlobs, TrackTake fill it in).
Status TrackClouds(const PointCloudSequence& clouds, const Skeleton& skeleton, const MarkerSet& marker_set,
                   const TrackOptions& options, const TrackProgress& progress, MarkerTrajectories* markers,
                   TrackSummary* summary);

// Matching -> labelling -> gap fill -> filter, on blobs already in memory.
// Fails with one line on invalid options, a rig that does not validate, or a
// stage's failure (labelling: no frame where the template fits); `markers` is
// written only on success.
Status TrackBlobs(const std::vector<FrameBlobs>& frames, const CameraRig& rig, const Skeleton& skeleton,
                  const MarkerSet& marker_set, const TrackOptions& options, const TrackProgress& progress,
                  MarkerTrajectories* markers, TrackSummary* summary);

// The whole take: the footage of TAKE/videos or, with points2d_dir not empty,
// the 2D CSVs there, streamed chunk by chunk through one matcher (memory: the
// matched 3D points, not the footage or the blobs); then TrackClouds.
Status TrackTake(const std::string& take_dir, const std::string& points2d_dir, const CameraRig& rig,
                 const Skeleton& skeleton, const MarkerSet& marker_set, const TrackOptions& options,
                 const TrackProgress& progress, MarkerTrajectories* markers, TrackSummary* summary);

}  // namespace mocap
