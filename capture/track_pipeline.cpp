#include "capture/track_pipeline.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <opencv2/videoio.hpp>
#include <thread>

#include "capture/cloud_tracklets.h"
#include "capture/frame_source.h"
#include "capture/label_tracklets.h"
#include "capture/points2d.h"

namespace mocap {
namespace {

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

// The container's frame rate of a video file; 0 when unknown or not a video.
double VideoRate(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) return 0;
  try {
    cv::VideoCapture video(path);
    const double fps = video.isOpened() ? video.get(cv::CAP_PROP_FPS) : 0;
    return std::isfinite(fps) && fps > 0 ? fps : 0;
  } catch (const cv::Exception&) {
    return 0;
  }
}

}  // namespace

bool TrackOptions::IsValid(std::string* error) const {
  std::string why;
  auto fail = [&](const std::string& what) {
    if (error) *error = what;
    return false;
  };
  if (!blobs.IsValid(&why)) return fail("blobs: " + why);
  if (!(min_blob_quality >= 0 && min_blob_quality <= 1)) return fail("min_blob_quality must be in [0, 1]");
  if (!matching.IsValid(&why)) return fail("matching: " + why);
  if (!labelling.IsValid(&why)) return fail("labelling: " + why);
  if (!spikes.IsValid(&why)) return fail("spikes: " + why);
  if (!gap_fill.IsValid(&why)) return fail("gap_fill: " + why);
  if (filter && !butterworth.IsValid(&why)) return fail("butterworth: " + why);
  if (!(frame_rate >= 0) || !std::isfinite(frame_rate)) return fail("frame_rate must be >= 0");
  if (threads < 1 || threads > 256) return fail("threads must be in 1..256");
  return true;
}

// The tracklet labeller on the clouds (capture/cloud_tracklets.h, then
// capture/label_tracklets.h with the marker set's model), its output in
// marker-set order, leftovers dropped.
Status LabelByTracklets(const PointCloudSequence& clouds, const Skeleton& skeleton, const MarkerSet& marker_set,
                        MarkerTrajectories* labelled, TrackSummary* s) {
  MarkerTrajectories anonymous;
  CloudTrackletSummary tracks;
  MOCAP_RETURN_IF_ERROR(CloudsToTracklets(clouds, CloudTrackletOptions(), &anonymous, &tracks));
  LabelModel model;
  MOCAP_RETURN_IF_ERROR(LabelModelFromMarkerSet(marker_set, skeleton, &model));
  LabelTrackletsResult result;
  MOCAP_RETURN_IF_ERROR(LabelTracklets(anonymous, model, LabelTrackletsOptions(), &result, &s->tracklets));
  MarkerTrajectories out;
  out.frame_rate = clouds.frame_rate;
  out.source_units = "m";
  out.source_up_axis = "Y";
  for (const MarkerDef& m : marker_set.markers) out.labels.push_back(m.name);
  out.Resize(clouds.num_frames(), static_cast<int>(out.labels.size()));
  int labelled_samples = 0;
  for (int k = 0; k < out.num_markers(); ++k) {
    const int from = result.markers.Find(out.labels[k]);
    if (from < 0) continue;
    for (int f = 0; f < out.num_frames; ++f)
      if (result.markers.valid(f, from)) {
        out.positions[out.Index(f, k)] = result.markers.position(f, from);
        out.states[out.Index(f, k)] = SampleState::kMeasured;
        ++labelled_samples;
      }
  }
  s->labelling.frames = clouds.num_frames();
  s->labelling.points_in = tracks.points;
  s->labelling.points_labelled = labelled_samples;
  s->labelling.ghosts_rejected = tracks.points - labelled_samples;
  s->labelling.init_frame = s->tracklets.start_frame;
  *labelled = std::move(out);
  return Status::Ok();
}

std::string TrackSummary::OneLine() const {
  double coverage = 0;
  for (double v : valid_fraction) coverage += v;
  if (!valid_fraction.empty()) coverage /= valid_fraction.size();
  char buf[400];
  std::snprintf(buf, sizeof buf,
                "track: %d frames x %d cameras at %.6g Hz, %d blobs -> %d points (%d blobs unused), "
                "%d labelled, %d ghost points rejected, %d swaps repaired, %d spikes removed, %d gap samples filled, "
                "%.1f %% of samples valid",
                frames, cameras, frame_rate, blobs, matching.points, matching.blobs_unused, labelling.points_labelled,
                labelling.ghosts_rejected, labelling.swaps_repaired, spikes_removed, gaps.samples_filled,
                100 * coverage);
  return buf;
}

Status FootageBlobChunks::Open(const std::string& footage_dir, const CameraRig& rig, const BlobOptions& options,
                               double min_quality, int threads) {
  std::string why;
  if (!options.IsValid(&why)) return Status::Error("blob options: " + why);
  std::vector<CameraFootage> footage;
  MOCAP_RETURN_IF_ERROR(ListCameraFootage(footage_dir, &footage));
  const int n = static_cast<int>(rig.cameras.size());
  std::vector<int> footage_of_camera(n, -1);
  for (size_t i = 0; i < footage.size(); ++i) {
    const int c = rig.Find(footage[i].name);
    if (c < 0) return FileError(footage[i].path, "", "no camera named '" + footage[i].name + "' in the calibration");
    footage_of_camera[c] = static_cast<int>(i);
  }
  for (int c = 0; c < n; ++c)
    if (footage_of_camera[c] < 0)
      return FileError(footage_dir, "", "no footage for camera '" + rig.cameras[c].name + "'");
  sources_.clear();
  sources_.resize(n);
  for (int c = 0; c < n; ++c) {
    MOCAP_RETURN_IF_ERROR(sources_[c].Open(footage[footage_of_camera[c]].path));
    const Camera& cam = rig.cameras[c];
    if (sources_[c].width() != cam.width || sources_[c].height() != cam.height)
      return FileError(sources_[c].path(), "frame 0",
                       std::to_string(sources_[c].width()) + "x" + std::to_string(sources_[c].height()) +
                           " pixels, but camera " + cam.name + " is calibrated at " + std::to_string(cam.width) + "x" +
                           std::to_string(cam.height));
    if (sources_[c].frame_count() != sources_[0].frame_count())
      return FileError(sources_[c].path(), "",
                       std::to_string(sources_[c].frame_count()) + " frames, but " + sources_[0].path() + " has " +
                           std::to_string(sources_[0].frame_count()) + ": every camera needs the same frames");
  }
  num_frames_ = sources_[0].frame_count();
  if (num_frames_ <= 0) return FileError(sources_[0].path(), "", "no frames");
  frame_rate_ = VideoRate(sources_[0].path());
  detectors_.clear();
  detectors_.resize(n);
  for (BlobDetector& d : detectors_) MOCAP_RETURN_IF_ERROR(d.Create(options));
  min_quality_ = min_quality;
  threads_ = std::max(1, std::min(threads, n));
  next_ = 0;
  return Status::Ok();
}

Status FootageBlobChunks::Next(int max_frames, std::vector<FrameBlobs>* chunk) {
  const int n = static_cast<int>(sources_.size());
  const int count = std::max(0, std::min(max_frames, num_frames_ - next_));
  chunk->assign(count, FrameBlobs(n));
  if (count == 0) return Status::Ok();
  std::vector<Status> status(n, Status::Ok());
  std::atomic<int> next_camera{0};
  std::atomic<long> blobs{0};
  auto work = [&]() {
    std::vector<uint8_t> grey;
    std::vector<Blob> found;
    for (int c = next_camera++; c < n; c = next_camera++) {
      FrameSource& source = sources_[c];
      grey.resize(static_cast<size_t>(source.width()) * source.height());
      for (int f = 0; f < count; ++f) {
        Status s = source.Read(grey.data());
        if (s.ok()) s = detectors_[c].Detect(grey.data(), source.width(), source.height(), source.width(), &found);
        if (!s.ok()) {
          status[c] = s;
          break;
        }
        std::vector<Eigen::Vector2d>& out = (*chunk)[f][c];
        out.reserve(found.size());
        for (const Blob& b : found)
          if (b.quality >= min_quality_) out.emplace_back(b.x, b.y);
        blobs += static_cast<long>(out.size());
      }
    }
  };
  if (threads_ == 1) {
    work();
  } else {
    std::vector<std::thread> pool;
    for (int t = 0; t < threads_; ++t) pool.emplace_back(work);
    for (std::thread& t : pool) t.join();
  }
  for (const Status& s : status) MOCAP_RETURN_IF_ERROR(s);
  next_ += count;
  blob_count_ += blobs;
  return Status::Ok();
}

Status Points2dBlobChunks::Open(const std::string& dir, const CameraRig& rig) {
  const int n = static_cast<int>(rig.cameras.size());
  readers_.clear();
  readers_.resize(n);
  pending_.assign(n, Point2d());
  has_pending_.assign(n, false);
  last_frame_.assign(n, -1);
  next_ = 0;
  blob_count_ = 0;
  bool any = false;
  for (int c = 0; c < n; ++c) {
    const std::string path = dir + "/" + rig.cameras[c].name + ".csv";
    std::error_code ec;
    if (!std::filesystem::exists(path, ec))
      return FileError(path, "", "no 2D points for camera '" + rig.cameras[c].name + "'");
    MOCAP_RETURN_IF_ERROR(readers_[c].Open(path));
    MOCAP_RETURN_IF_ERROR(Advance(c));
    any = any || has_pending_[c];
  }
  if (!any) return FileError(dir, "", "no 2D points in any camera's file");
  return Status::Ok();
}

Status Points2dBlobChunks::Advance(int c) {
  Points2dReader& r = readers_[c];
  has_pending_[c] = r.Next(&pending_[c]);
  MOCAP_RETURN_IF_ERROR(r.status());
  if (!has_pending_[c]) return Status::Ok();
  const int frame = pending_[c].frame;
  if (frame >= 1000000) return FileError(r.path(), "line " + std::to_string(r.line()), "frame numbers beyond 1e6");
  if (frame < last_frame_[c])
    return FileError(r.path(), "line " + std::to_string(r.line()),
                     "frame " + std::to_string(frame) + " comes after frame " + std::to_string(last_frame_[c]) +
                         ": the rows must be in frame order");
  last_frame_[c] = frame;
  return Status::Ok();
}

Status Points2dBlobChunks::Next(int max_frames, std::vector<FrameBlobs>* chunk) {
  const int n = static_cast<int>(readers_.size());
  const bool more = std::find(has_pending_.begin(), has_pending_.end(), true) != has_pending_.end();
  // Frames run up to the largest frame number of any file; a chunk ends at
  // max_frames or where every file has ended.
  const int end = more ? next_ + max_frames : next_;
  chunk->assign(std::max(0, end - next_), FrameBlobs(n));
  int used = 0;
  for (int c = 0; c < n; ++c) {
    while (has_pending_[c] && pending_[c].frame < end) {
      const Point2d& p = pending_[c];
      if (p.visible && std::isfinite(p.x) && std::isfinite(p.y)) {
        (*chunk)[p.frame - next_][c].emplace_back(p.x, p.y);
        ++blob_count_;
      }
      used = std::max(used, p.frame - next_ + 1);
      MOCAP_RETURN_IF_ERROR(Advance(c));
    }
  }
  if (std::find(has_pending_.begin(), has_pending_.end(), true) == has_pending_.end())
    chunk->resize(used);  // the last chunk ends at the last frame of any file
  next_ += static_cast<int>(chunk->size());
  return Status::Ok();
}

namespace {

// Reads every chunk of `source` into one vector.
Status ReadAllChunks(BlobChunkSource* source, std::vector<FrameBlobs>* frames) {
  frames->clear();
  std::vector<FrameBlobs> chunk;
  for (;;) {
    MOCAP_RETURN_IF_ERROR(source->Next(kTrackChunkFrames, &chunk));
    if (chunk.empty()) return Status::Ok();
    for (FrameBlobs& f : chunk) frames->push_back(std::move(f));
  }
}

}  // namespace

Status DetectFootageBlobs(const std::string& footage_dir, const CameraRig& rig, const BlobOptions& options,
                          double min_quality, int threads, const TrackProgress& progress,
                          std::vector<FrameBlobs>* frames, double* frame_rate, int* blob_count) {
  FootageBlobChunks source;
  MOCAP_RETURN_IF_ERROR(source.Open(footage_dir, rig, options, min_quality, threads));
  if (progress) progress("detect", 0, source.num_frames());
  MOCAP_RETURN_IF_ERROR(ReadAllChunks(&source, frames));
  if (progress) progress("detect", source.num_frames(), source.num_frames());
  *frame_rate = source.frame_rate();
  *blob_count = static_cast<int>(source.blob_count());
  return Status::Ok();
}

Status ReadPoints2dFolder(const std::string& dir, const CameraRig& rig, std::vector<FrameBlobs>* frames,
                          int* blob_count) {
  Points2dBlobChunks source;
  MOCAP_RETURN_IF_ERROR(source.Open(dir, rig));
  MOCAP_RETURN_IF_ERROR(ReadAllChunks(&source, frames));
  *blob_count = static_cast<int>(source.blob_count());
  return Status::Ok();
}

Status TrackBlobs(const std::vector<FrameBlobs>& frames, const CameraRig& rig, const Skeleton& skeleton,
                  const MarkerSet& marker_set, const TrackOptions& options, const TrackProgress& progress,
                  MarkerTrajectories* markers, TrackSummary* summary) {
  std::string why;
  if (!options.IsValid(&why)) return Status::Error("track options: " + why);
  if (!(options.frame_rate > 0)) return Status::Error("track: the frame rate is unknown (give it)");
  if (frames.empty()) return Status::Error("track: no frames");
  TrackSummary s = *summary;
  s.frames = static_cast<int>(frames.size());
  s.cameras = static_cast<int>(rig.cameras.size());
  s.frame_rate = options.frame_rate;
  if (s.blobs == 0)
    for (const FrameBlobs& f : frames)
      for (const std::vector<Eigen::Vector2d>& c : f) s.blobs += static_cast<int>(c.size());

  const auto start = std::chrono::steady_clock::now();
  if (progress) progress("match", 0, s.frames);
  MatchingOptions matching = options.matching;
  matching.threads = options.threads;
  PointCloudSequence clouds;
  if (Status st = MatchPointClouds(rig, frames, options.frame_rate, 0, matching, &clouds, &s.matching); !st.ok()) {
    *summary = s;
    summary->failed_stage = "match";
    return st;
  }
  s.match_seconds = Seconds(start);
  if (progress) progress("match", s.frames, s.frames);
  *summary = s;
  return TrackClouds(clouds, skeleton, marker_set, options, progress, markers, summary);
}

Status TrackClouds(const PointCloudSequence& clouds, const Skeleton& skeleton, const MarkerSet& marker_set,
                   const TrackOptions& options, const TrackProgress& progress, MarkerTrajectories* markers,
                   TrackSummary* summary) {
  TrackSummary s = *summary;
  auto failed = [&](const char* stage, const Status& st) {
    *summary = s;  // what ran, for the report
    summary->failed_stage = stage;
    return st;
  };
  auto start = std::chrono::steady_clock::now();
  if (progress) progress("label", 0, s.frames);
  MarkerTrajectories labelled;
  if (s.matching.points == 0)
    return failed("match",
                  Status::Error("track: matching found no 3D point in any frame (" + s.matching.OneLine() + ")"));
  const Status first = options.labeller == TrackLabeller::kTracklets
                           ? Status::Error("the tracklet labeller was asked for")
                           : LabelPointClouds(clouds, skeleton, marker_set, options.labelling, &labelled, &s.labelling);
  if (!first.ok()) {
    if (options.labeller == TrackLabeller::kClouds)
      return failed("label", Status::Error("labelling: " + first.message() +
                                           " (--labeller tracklets or auto label without a standing frame)"));
    // No standing frame fits the template (a take that starts mid-stride, a
    // subject unlike it): the tracklet labeller needs none.
    s.labeller = "tracklets";
    s.first_labeller_error = first.message();
    if (Status t = LabelByTracklets(clouds, skeleton, marker_set, &labelled, &s); !t.ok())
      return failed("label",
                    Status::Error("labelling: " + first.message() + "; the tracklet labeller too: " + t.message()));
  }
  if (Status st = RemoveSpikes(marker_set, options.spikes, &labelled, &s.spikes_removed); !st.ok())
    return failed("label", st);
  s.label_seconds = Seconds(start);
  if (progress) progress("label", s.frames, s.frames);

  const int m = labelled.num_markers();
  s.measured_fraction.assign(m, 0);
  for (int f = 0; f < labelled.num_frames; ++f)
    for (int k = 0; k < m; ++k)
      if (labelled.valid(f, k)) s.measured_fraction[k] += 1.0 / labelled.num_frames;

  start = std::chrono::steady_clock::now();
  if (Status st = FillGaps(marker_set, options.gap_fill, &labelled, &s.gaps); !st.ok()) return failed("fill", st);
  if (options.filter)
    if (Status st = ButterworthFilter(options.butterworth, &labelled, &s.samples_filtered); !st.ok())
      return failed("filter", st);
  s.fill_seconds = Seconds(start);
  s.valid_fraction.assign(m, 0);
  for (int f = 0; f < labelled.num_frames; ++f)
    for (int k = 0; k < m; ++k)
      if (labelled.valid(f, k)) s.valid_fraction[k] += 1.0 / labelled.num_frames;
  *markers = std::move(labelled);
  *summary = std::move(s);
  return Status::Ok();
}

Status TrackTake(const std::string& take_dir, const std::string& points2d_dir, const CameraRig& rig,
                 const Skeleton& skeleton, const MarkerSet& marker_set, const TrackOptions& options,
                 const TrackProgress& progress, MarkerTrajectories* markers, TrackSummary* summary) {
  std::string why;
  if (!options.IsValid(&why)) return Status::Error("track options: " + why);
  MOCAP_RETURN_IF_ERROR(rig.Validate());
  TrackSummary s;
  double rate = options.frame_rate;
  FootageBlobChunks footage;
  Points2dBlobChunks points;
  BlobChunkSource* source = nullptr;
  int expected_frames = 0;  // for the progress display; 0 when unknown (2D CSVs)
  if (!points2d_dir.empty()) {
    s.source = points2d_dir;
    MOCAP_RETURN_IF_ERROR(points.Open(points2d_dir, rig));
    if (!(rate > 0)) return FileError(points2d_dir, "", "2D point files carry no frame rate: give it (--fps)");
    source = &points;
  } else {
    s.source = take_dir + "/videos";
    MOCAP_RETURN_IF_ERROR(footage.Open(s.source, rig, options.blobs, options.min_blob_quality, options.threads));
    if (!(rate > 0)) rate = footage.frame_rate();
    if (!(rate > 0)) return FileError(s.source, "", "the footage carries no frame rate (PNG folders): give it (--fps)");
    source = &footage;
    expected_frames = footage.num_frames();
  }
  s.cameras = static_cast<int>(rig.cameras.size());
  s.frame_rate = rate;

  // Chunk k is matched while chunk k + 1 is read (decoded and detected): the
  // footage is never held whole, and one matcher sees every frame in order,
  // so the continuity rule links across chunks and the result does not depend
  // on the thread count.
  MultiViewMatcher matcher;
  MOCAP_RETURN_IF_ERROR(matcher.Create(rig, options.matching));
  PointCloudSequence clouds;
  clouds.frame_rate = rate;
  std::vector<FrameBlobs> current, next;
  double read_seconds = 0;
  auto read = [&](std::vector<FrameBlobs>* chunk) {
    const auto t0 = std::chrono::steady_clock::now();
    const Status st = source->Next(kTrackChunkFrames, chunk);
    read_seconds += Seconds(t0);
    return st;
  };
  MOCAP_RETURN_IF_ERROR(read(&current));
  if (current.empty()) return FileError(s.source, "", "no frames");
  double match_seconds = 0;
  while (!current.empty()) {
    Status next_status = Status::Ok();
    std::thread reader([&]() { next_status = read(&next); });
    const auto t0 = std::chrono::steady_clock::now();
    Status match_status = Status::Ok();
    for (const FrameBlobs& f : current) {
      clouds.frames.emplace_back();
      match_status = matcher.Match(f, &clouds.frames.back());
      if (!match_status.ok()) {
        match_status =
            Status::Error("frame " + std::to_string(clouds.num_frames() - 1) + ": " + match_status.message());
        break;
      }
    }
    match_seconds += Seconds(t0);
    reader.join();
    if (!match_status.ok()) {
      s.frames = clouds.num_frames();
      *summary = s;
      summary->failed_stage = "match";
      return match_status;
    }
    MOCAP_RETURN_IF_ERROR(next_status);
    if (progress) {
      const int done = clouds.num_frames();
      progress("detect + match", done, std::max(expected_frames, done));
    }
    std::swap(current, next);
  }
  s.frames = clouds.num_frames();
  s.blobs = static_cast<int>(source->blob_count());
  s.matching = MatchingSummary();
  s.matching.cameras.assign(rig.cameras.size(), CameraMatchStats());
  s.matching.Add(matcher.summary());
  s.detect_seconds = read_seconds;
  s.match_seconds = match_seconds;
  TrackOptions o = options;
  o.frame_rate = rate;
  *summary = s;
  return TrackClouds(clouds, skeleton, marker_set, o, progress, markers, summary);
}

}  // namespace mocap
