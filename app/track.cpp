// `mocap track TAKE [--out TAKE/markers.c3d] [--markerset SET.json] [--filter-hz F]
//   [--points2d DIR] [--fps F]`: footage -> blobs -> matched 3D points -> labelled,
// gap-filled markers (capture/track_pipeline.h), written atomically, with the
// "track" stage of TAKE/report.json.
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <thread>

#include "app/commands.h"
#include "app/report.h"
#include "capture/track_pipeline.h"
#include "data/camera_files.h"
#include "data/formats.h"
#include "data/model_files.h"
#include "solve/model_fill.h"

namespace mocap::app {
namespace {

struct Args {
  std::string cameras;  // default TAKE/cameras.yaml
  std::string report;   // default TAKE/report.json
  std::string take;
  std::string out;
  std::string markerset;
  std::string points2d;
  double filter_hz = 0;
  double fps = 0;
  int threads = 0;
  int threshold = 50;
  int min_cameras = 3;
  double epipolar_gate = 2, reprojection_gate = 2;
  double max_spline_gap = 0.1, max_fill_gap = 0.3;
  bool keep_spikes = false;
  bool model_fill = false;
  int init_frame = -1;
  std::string labeller = "clouds";
};

double Finite(double v) { return std::isfinite(v) ? v : 0; }

nlohmann::json ReportJson(const TrackSummary& s, const MarkerTrajectories* markers, const CameraRig& rig,
                          const std::vector<std::string>& labels, const std::string& out, const std::string& error) {
  nlohmann::json j;
  j["stage"] = "track";
  j["status"] = error.empty() ? "ok" : "failed";
  j["ok"] = error.empty();
  if (!error.empty()) j["error"] = error;
  if (!s.failed_stage.empty()) j["failed_stage"] = s.failed_stage;
  j["source"] = s.source;
  j["markers_file"] = error.empty() ? out : "";
  j["frames"] = s.frames;
  j["cameras"] = s.cameras;
  j["frame_rate"] = s.frame_rate;
  j["blobs"] = s.blobs;
  j["points"] = s.matching.points;
  j["points_per_frame"] = s.frames > 0 ? static_cast<double>(s.matching.points) / s.frames : 0.0;
  j["cameras_per_point"] = s.matching.mean_cameras_per_point();
  j["blobs_unused"] = s.matching.blobs_unused;
  j["candidates_rejected"] = s.matching.candidates_rejected;
  j["ghost_points_rejected"] = s.labelling.ghosts_rejected;
  j["points_labelled"] = s.labelling.points_labelled;
  j["swaps_repaired"] = s.labelling.swaps_repaired;
  j["swaps_unresolved"] = s.labelling.swaps_unresolved;
  j["spikes_removed"] = s.spikes_removed;
  j["labels_dropped"] = s.labelling.labels_dropped;
  // What the labelling repaired: swaps, relabels onto a missing marker, and
  // labels dropped for sitting on another segment's point (frames of the take).
  j["repairs"] = nlohmann::json::array();
  for (const LabelRepair& r : s.labelling.repairs)
    j["repairs"].push_back({{"what", r.what},
                            {"labels", r.label_a == r.label_b ? nlohmann::json::array({r.label_a})
                                                              : nlohmann::json::array({r.label_a, r.label_b})},
                            {"first_frame", r.first_frame},
                            {"last_frame", r.last_frame}});
  j["init_frame"] = s.labelling.init_frame;
  j["labeller"] = s.labeller;
  if (!s.first_labeller_error.empty()) {
    j["first_labeller_error"] = s.first_labeller_error;
    j["tracklets"] = {{"start_frame", s.tracklets.start_frame},
                      {"tracklets", s.tracklets.tracklets},
                      {"tracklets_labelled", s.tracklets.tracklets_labelled},
                      {"samples_labelled", s.tracklets.samples_labelled},
                      {"samples_in", s.tracklets.samples_in}};
  }
  j["gaps_found"] = s.gaps.gaps_found;
  j["gaps_filled"] = s.gaps.gaps_filled_spline + s.gaps.gaps_filled_rigid + s.gaps.gaps_filled_pattern;
  j["gaps_filled_spline"] = s.gaps.gaps_filled_spline;
  j["gaps_filled_rigid"] = s.gaps.gaps_filled_rigid;
  j["gaps_filled_pattern"] = s.gaps.gaps_filled_pattern;
  j["gaps_left"] = s.gaps.gaps_left;
  j["samples_filled"] = s.gaps.samples_filled;
  j["samples_left_missing"] = s.gaps.samples_left_missing;
  j["samples_filtered"] = s.samples_filtered;
  j["seconds"] = {
      {"detect", s.detect_seconds}, {"match", s.match_seconds}, {"label", s.label_seconds}, {"fill", s.fill_seconds}};
  j["per_camera"] = nlohmann::json::array();
  for (size_t c = 0; c < s.matching.cameras.size() && c < rig.cameras.size(); ++c) {
    const CameraMatchStats& m = s.matching.cameras[c];
    j["per_camera"].push_back({{"name", rig.cameras[c].name},
                               {"blobs", m.blobs},
                               {"used", m.used},
                               {"unused", m.blobs - m.used},
                               {"reprojection_rms_px", Finite(m.rms_px())}});
  }
  j["per_marker"] = nlohmann::json::array();
  for (size_t k = 0; k < s.valid_fraction.size(); ++k)
    j["per_marker"].push_back({{"label", k < labels.size() ? labels[k] : std::string()},
                               {"measured", s.measured_fraction[k]},
                               {"valid_after_fill", s.valid_fraction[k]}});
  (void)markers;
  return j;
}

int Run(const Args& a) {
  const std::string out = a.out.empty() ? a.take + "/markers.c3d" : a.out;
  if (KindOfFile(out) != FileKind::kMarkers) return ReportError(out + ": output must be .c3d or .trc");
  std::error_code ec;
  if (!std::filesystem::is_directory(a.take, ec)) return ReportError(a.take + ": not a take folder");
  const std::string cameras_path = a.cameras.empty() ? a.take + "/cameras.yaml" : a.cameras;
  if (!std::filesystem::exists(cameras_path, ec))
    return ReportError(cameras_path + ": no calibration: run mocap calibrate first");
  CameraRig rig;
  if (Status s = ReadCameraRig(cameras_path, &rig); !s.ok()) return ReportError(s.message());
  Skeleton skeleton;
  if (Status s = LoadBuiltinSkeleton(&skeleton); !s.ok()) return ReportError(s.message());
  MarkerSet marker_set;
  std::string set_path = a.markerset;
  if (set_path.empty() && std::filesystem::exists(a.take + "/markerset.json", ec))
    set_path = a.take + "/markerset.json";
  const Status set_status = set_path.empty() ? LoadBuiltinMarkerSet(skeleton, &marker_set)
                                             : ReadMarkerSetJson(set_path, skeleton, &marker_set);
  if (!set_status.ok()) return ReportError(set_status.message());

  TrackOptions options;
  options.blobs.threshold = a.threshold;
  options.matching.min_cameras = a.min_cameras;
  options.matching.epipolar_gate_px = a.epipolar_gate;
  options.matching.reprojection_gate_px = a.reprojection_gate;
  options.gap_fill.max_spline_gap_s = a.max_spline_gap;
  options.gap_fill.max_fill_gap_s = a.max_fill_gap;
  options.spikes.enabled = !a.keep_spikes;
  options.frame_rate = a.fps;
  options.labelling.init_frame = a.init_frame;
  options.labeller = a.labeller == "clouds"      ? TrackLabeller::kClouds
                     : a.labeller == "tracklets" ? TrackLabeller::kTracklets
                                                 : TrackLabeller::kAuto;
  options.threads = a.threads > 0 ? a.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  if (a.filter_hz > 0) {
    options.filter = true;
    options.butterworth.cutoff_hz = a.filter_hz;
  }
  std::string why;
  if (!options.IsValid(&why)) return ReportError("track: " + why);

  const bool tty = ::isatty(2);
  std::string last_stage;
  auto progress = [&](const std::string& stage, int done, int total) {
    if (!tty) return;
    if (stage != last_stage && !last_stage.empty()) std::fprintf(stderr, "\n");
    last_stage = stage;
    std::fprintf(stderr, "\r%s: %d / %d", stage.c_str(), done, total);
    std::fflush(stderr);
  };
  MarkerTrajectories markers;
  TrackSummary summary;
  const Status status = TrackTake(a.take, a.points2d, rig, skeleton, marker_set, options, progress, &markers, &summary);
  if (tty && !last_stage.empty()) std::fprintf(stderr, "\n");
  std::vector<std::string> labels;
  for (const MarkerDef& m : marker_set.markers) labels.push_back(m.name);
  const std::string report_path = a.report.empty() ? a.take + "/report.json" : a.report;
  if (!status.ok()) {
    if (a.init_frame >= summary.frames && summary.frames > 0)  // bad input, not a failed stage
      return ReportError(a.take + ": --init-frame " + std::to_string(a.init_frame) + ": the take has frames 0 to " +
                         std::to_string(summary.frames - 1));
    if (summary.failed_stage.empty()) return ReportError(status.message());
    // The input was good; a stage failed: the quality-gate exit code, with a report.
    (void)UpdateReportStage(report_path, ReportJson(summary, nullptr, rig, labels, out, status.message()));
    ReportError(status.message());
    return 1;
  }
  ModelFillSummary model_fill;
  if (a.model_fill) {
    ModelFillOptions mo;
    mo.max_gap_s = std::max(a.max_fill_gap, 1e-9);
    mo.solve.smoother_threads = options.threads;
    if (Status s = FillGapsFromModel(Subject{skeleton, marker_set}, mo, &markers, &model_fill); !s.ok()) {
      // Good input, a stage that could not run (the solve refused the take): a failed stage.
      (void)UpdateReportStage(report_path, ReportJson(summary, nullptr, rig, labels, out, s.message()));
      ReportError(a.take + ": " + s.message());
      return 1;
    }
  }
  nlohmann::json entry = ReportJson(summary, &markers, rig, labels, out, "");
  if (a.model_fill) {
    int missing = 0;
    for (SampleState state : markers.states) missing += state == SampleState::kMissing;
    entry["samples_left_missing"] = missing;
    entry["model_fill"] = {
        {"gaps_found", model_fill.gaps_found},         {"gaps_filled", model_fill.gaps_filled},
        {"gaps_replaced", model_fill.gaps_replaced},   {"gaps_untrusted", model_fill.gaps_untrusted},
        {"samples_filled", model_fill.samples_filled}, {"solve_rms_mm", 1000 * model_fill.solve_rms}};
  }
  if (Status s = WriteMarkerFile(out, markers); !s.ok()) return ReportError(s.message());
  if (Status s = UpdateReportStage(report_path, entry); !s.ok()) return ReportError(s.message());
  std::cout << summary.matching.OneLine() << "\n"
            << (summary.labeller == "tracklets"
                    ? "labelling by tracklets (" + summary.first_labeller_error + "): " + summary.tracklets.OneLine()
                    : summary.labelling.OneLine())
            << "\n"
            << summary.gaps.OneLine() << "\n"
            << (a.model_fill ? model_fill.OneLine() + "\n" : std::string()) << summary.OneLine() << "\nwrote " << out
            << " (" << markers.num_markers() << " markers, " << markers.num_frames << " frames) and " << report_path
            << "\n";
  return 0;
}

}  // namespace

void RegisterTrack(CLI::App& app, int* exit_code) {
  auto* cmd = app.add_subcommand(
      "track",
      "2D blobs -> matched, triangulated, labelled, gap-filled 3D markers. Reads TAKE/cameras.yaml (from mocap "
      "calibrate) and TAKE/videos/camNN.* (or --points2d CSVs); writes TAKE/markers.c3d (millimetres, Z up: our "
      "Y-up world as C3D files usually have it; .trc by extension, also mm) and the \"track\" stage of "
      "TAKE/report.json");
  auto a = std::make_shared<Args>();
  cmd->add_option("TAKE", a->take, "Take folder: cameras.yaml + videos/camNN.mkv (or camNN/ PNG folders)")->required();
  cmd->add_option("--cameras", a->cameras, "Calibration to use (default TAKE/cameras.yaml)");
  cmd->add_option("--report", a->report, "report.json to add the track stage to (default TAKE/report.json)");
  cmd->add_option("--out", a->out, "Markers to write, .c3d or .trc (default TAKE/markers.c3d; written atomically)");
  cmd->add_option("--markerset", a->markerset,
                  "Marker-set JSON (default: TAKE/markerset.json if present, else the built-in full-body set)");
  cmd->add_option("--filter-hz", a->filter_hz,
                  "Zero-lag Butterworth low-pass cutoff in Hz after gap filling (default 0: no filter)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--points2d", a->points2d,
                  "Read 2D points from DIR/camNN.csv (frame,label,x,y[,confidence]; labels ignored) instead of "
                  "detecting blobs in the footage");
  cmd->add_option("--fps", a->fps, "Frame rate in Hz (default: the videos' own; required for PNGs and CSVs)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--threads", a->threads, "Worker threads (default: all cores)")->check(CLI::Range(0, 256));
  cmd->add_option("--threshold", a->threshold, "Blob threshold, grey level")
      ->capture_default_str()
      ->check(CLI::Range(0, 254));
  cmd->add_option("--min-cameras", a->min_cameras, "Cameras a new 3D point needs (ghosts have two)")
      ->capture_default_str()
      ->check(CLI::Range(2, 64));
  cmd->add_option("--epipolar-gate", a->epipolar_gate, "Epipolar distance gate, pixels")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--reprojection-gate", a->reprojection_gate, "Per-camera reprojection gate, pixels")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--max-spline-gap", a->max_spline_gap, "Gaps up to this many seconds: cubic spline")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--max-fill-gap", a->max_fill_gap,
                  "Gaps up to this many seconds: rigid-body or pattern fill; longer stay missing")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  cmd->add_flag("--model-fill", a->model_fill,
                "After the capture's fills, fill gaps up to --max-fill-gap from the skeleton solved to the take "
                "(the subject calibrated first), where the solve follows the marker around the gap "
                "(solve/model_fill.h)");
  cmd->add_flag("--keep-spikes", a->keep_spikes,
                "Keep one-frame spikes (a sample off its own track while its segment's distances jump); by "
                "default they are removed and the one-frame gap filled");
  cmd->add_option("--init-frame", a->init_frame,
                  "Frame (from 0) the labelling starts from, the subject standing with every marker in view "
                  "(default: the stillest well-fitting frame, found automatically)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--labeller", a->labeller,
                  "clouds: the point-cloud labeller (default; it starts from a standing frame); tracklets: the "
                  "tracklet labeller (capture/label_tracklets.h; no standing frame needed, fewer labels right); "
                  "auto: clouds, and tracklets where clouds cannot start")
      ->check(CLI::IsMember({"auto", "clouds", "tracklets"}));
  cmd->callback([=]() { *exit_code = Run(*a); });
}

}  // namespace mocap::app
