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

#include "capture/frame_source.h"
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
  if (!gap_fill.IsValid(&why)) return fail("gap_fill: " + why);
  if (filter && !butterworth.IsValid(&why)) return fail("butterworth: " + why);
  if (!(frame_rate >= 0) || !std::isfinite(frame_rate)) return fail("frame_rate must be >= 0");
  if (threads < 1 || threads > 256) return fail("threads must be in 1..256");
  return true;
}

std::string TrackSummary::OneLine() const {
  double coverage = 0;
  for (double v : valid_fraction) coverage += v;
  if (!valid_fraction.empty()) coverage /= valid_fraction.size();
  char buf[400];
  std::snprintf(buf, sizeof buf,
                "track: %d frames x %d cameras at %.6g Hz, %d blobs -> %d points (%d blobs unused), "
                "%d labelled, %d ghost points rejected, %d swaps repaired, %d gap samples filled, "
                "%.1f %% of samples valid",
                frames, cameras, frame_rate, blobs, matching.points, matching.blobs_unused,
                labelling.points_labelled, labelling.ghosts_rejected, labelling.swaps_repaired, gaps.samples_filled,
                100 * coverage);
  return buf;
}

Status DetectFootageBlobs(const std::string& footage_dir, const CameraRig& rig, const BlobOptions& options,
                          double min_quality, int threads, const TrackProgress& progress, std::vector<FrameBlobs>* frames,
                          double* frame_rate, int* blob_count) {
  std::string why;
  if (!options.IsValid(&why)) return Status::Error("blob options: " + why);
  std::vector<CameraFootage> footage;
  MOCAP_RETURN_IF_ERROR(ListCameraFootage(footage_dir, &footage));
  const int n = static_cast<int>(rig.cameras.size());
  std::vector<int> footage_of_camera(n, -1);
  for (size_t i = 0; i < footage.size(); ++i) {
    const int c = rig.Find(footage[i].name);
    if (c < 0)
      return FileError(footage[i].path, "", "no camera named '" + footage[i].name + "' in the calibration");
    footage_of_camera[c] = static_cast<int>(i);
  }
  for (int c = 0; c < n; ++c)
    if (footage_of_camera[c] < 0)
      return FileError(footage_dir, "", "no footage for camera '" + rig.cameras[c].name + "'");
  std::vector<FrameSource> sources(n);
  for (int c = 0; c < n; ++c) {
    MOCAP_RETURN_IF_ERROR(sources[c].Open(footage[footage_of_camera[c]].path));
    const Camera& cam = rig.cameras[c];
    if (sources[c].width() != cam.width || sources[c].height() != cam.height)
      return FileError(sources[c].path(), "frame 0",
                       std::to_string(sources[c].width()) + "x" + std::to_string(sources[c].height()) +
                           " pixels, but camera " + cam.name + " is calibrated at " + std::to_string(cam.width) +
                           "x" + std::to_string(cam.height));
    if (sources[c].frame_count() != sources[0].frame_count())
      return FileError(sources[c].path(), "",
                       std::to_string(sources[c].frame_count()) + " frames, but " + sources[0].path() + " has " +
                           std::to_string(sources[0].frame_count()) + ": every camera needs the same frames");
  }
  const int num_frames = sources[0].frame_count();
  if (num_frames <= 0) return FileError(sources[0].path(), "", "no frames");
  *frame_rate = VideoRate(sources[0].path());
  frames->assign(num_frames, FrameBlobs(n));
  std::vector<Status> status(n, Status::Ok());
  std::atomic<int> next_camera{0}, done{0};
  std::mutex progress_mutex;
  std::atomic<long> blobs{0};
  const int total = n * num_frames;
  auto work = [&]() {
    BlobDetector detector;
    std::vector<uint8_t> grey;
    std::vector<Blob> found;
    for (int c = next_camera++; c < n; c = next_camera++) {
      if (Status s = detector.Create(options); !s.ok()) {
        status[c] = s;
        return;
      }
      FrameSource& source = sources[c];
      grey.resize(static_cast<size_t>(source.width()) * source.height());
      for (int f = 0; f < num_frames; ++f) {
        Status s = source.Read(grey.data());
        if (s.ok()) s = detector.Detect(grey.data(), source.width(), source.height(), source.width(), &found);
        if (!s.ok()) {
          status[c] = s;
          break;
        }
        std::vector<Eigen::Vector2d>& out = (*frames)[f][c];
        out.reserve(found.size());
        for (const Blob& b : found)
          if (b.quality >= min_quality) out.emplace_back(b.x, b.y);
        blobs += static_cast<long>(out.size());
        const int d = ++done;
        if (progress && (d % 64 == 0 || d == total)) {
          std::lock_guard<std::mutex> lock(progress_mutex);
          progress("detect", d, total);
        }
      }
    }
  };
  const int workers = std::max(1, std::min(threads, n));
  if (workers == 1) {
    work();
  } else {
    std::vector<std::thread> pool;
    for (int t = 0; t < workers; ++t) pool.emplace_back(work);
    for (std::thread& t : pool) t.join();
  }
  for (const Status& s : status) MOCAP_RETURN_IF_ERROR(s);
  *blob_count = static_cast<int>(blobs);
  return Status::Ok();
}

Status ReadPoints2dFolder(const std::string& dir, const CameraRig& rig, std::vector<FrameBlobs>* frames,
                          int* blob_count) {
  const int n = static_cast<int>(rig.cameras.size());
  std::vector<Points2d> views(n);
  int last = -1;
  for (int c = 0; c < n; ++c) {
    const std::string path = dir + "/" + rig.cameras[c].name + ".csv";
    std::error_code ec;
    if (!std::filesystem::exists(path, ec))
      return FileError(path, "", "no 2D points for camera '" + rig.cameras[c].name + "'");
    MOCAP_RETURN_IF_ERROR(ReadPoints2dCsv(path, &views[c]));
    for (const Point2d& p : views[c].points) last = std::max(last, p.frame);
    if (last >= 1000000) return FileError(path, "", "frame numbers beyond 1e6");
  }
  if (last < 0) return FileError(dir, "", "no 2D points in any camera's file");
  frames->assign(last + 1, FrameBlobs(n));
  int count = 0;
  for (int c = 0; c < n; ++c)
    for (const Point2d& p : views[c].points) {
      if (!p.visible || !std::isfinite(p.x) || !std::isfinite(p.y)) continue;
      (*frames)[p.frame][c].emplace_back(p.x, p.y);
      ++count;
    }
  *blob_count = count;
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

  auto start = std::chrono::steady_clock::now();
  if (progress) progress("match", 0, s.frames);
  MatchingOptions matching = options.matching;
  matching.threads = options.threads;
  PointCloudSequence clouds;
  auto failed = [&](const char* stage, const Status& st) {
    *summary = s;  // what ran, for the report
    summary->failed_stage = stage;
    return st;
  };
  if (Status st = MatchPointClouds(rig, frames, options.frame_rate, 0, matching, &clouds, &s.matching); !st.ok())
    return failed("match", st);
  s.match_seconds = Seconds(start);
  if (progress) progress("match", s.frames, s.frames);

  start = std::chrono::steady_clock::now();
  if (progress) progress("label", 0, s.frames);
  MarkerTrajectories labelled;
  if (s.matching.points == 0)
    return failed("match", Status::Error("track: matching found no 3D point in any frame (" + s.matching.OneLine() + ")"));
  if (Status st = LabelPointClouds(clouds, skeleton, marker_set, options.labelling, &labelled, &s.labelling); !st.ok())
    return failed("label", Status::Error("labelling: " + st.message()));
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
  std::vector<FrameBlobs> frames;
  double rate = options.frame_rate;
  const auto start = std::chrono::steady_clock::now();
  if (!points2d_dir.empty()) {
    s.source = points2d_dir;
    MOCAP_RETURN_IF_ERROR(ReadPoints2dFolder(points2d_dir, rig, &frames, &s.blobs));
    if (!(rate > 0))
      return FileError(points2d_dir, "", "2D point files carry no frame rate: give it (--fps)");
  } else {
    s.source = take_dir + "/videos";
    double video_rate = 0;
    MOCAP_RETURN_IF_ERROR(
        DetectFootageBlobs(s.source, rig, options.blobs, options.min_blob_quality, options.threads, progress, &frames, &video_rate, &s.blobs));
    if (!(rate > 0)) rate = video_rate;
    if (!(rate > 0)) return FileError(s.source, "", "the footage carries no frame rate (PNG folders): give it (--fps)");
  }
  s.detect_seconds = Seconds(start);
  TrackOptions o = options;
  o.frame_rate = rate;
  *summary = s;
  return TrackBlobs(frames, rig, skeleton, marker_set, o, progress, markers, summary);
}

}  // namespace mocap
