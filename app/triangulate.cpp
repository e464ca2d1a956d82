// `mocap triangulate CALIB --points2d SRC [--points2d SRC ...] [--keypoints body25b]
//   [--min-confidence C] [--out OUT.trc]`: labelled 2D tracks (OpenPose JSON folders
// or points2d CSV files, one per camera) -> robust 3D (capture/triangulation.h).
#include <filesystem>
#include <iostream>
#include <memory>

#include "app/commands.h"
#include "capture/openpose_json.h"
#include "capture/points2d.h"
#include "capture/triangulation.h"
#include "data/camera_files.h"
#include "data/formats.h"
#include "data/io.h"

namespace mocap::app {
namespace {

struct Args {
  std::string calib;
  std::vector<std::string> sources;
  std::string keypoints = "body25b";
  std::string out = "triangulated.trc";
  std::string search = "all";
  double min_confidence = 0.3;
  double max_error_px = 15;
  int min_cameras = 2;
  double fps = 30;
  int max_gap = 9;
  bool undistort = false;
  int refine = 0;
};

int Run(const Args& a) {
  if (KindOfFile(a.out) != FileKind::kMarkers) return ReportError(a.out + ": output must be .trc or .c3d");
  CameraRig rig;
  Status status = ReadCameraRig(a.calib, &rig);
  if (!status.ok()) return ReportError(status.message());
  if (a.sources.size() != rig.cameras.size())
    return ReportError("--points2d: " + std::to_string(a.sources.size()) + " sources given, but " + a.calib + " has " +
                       std::to_string(rig.cameras.size()) +
                       " cameras: give one per camera, in the calibration's order");
  std::vector<std::string> layout;
  if (!KeypointLayout(a.keypoints, &layout)) {
    std::string names;
    for (const std::string& n : KeypointLayoutNames()) names += (names.empty() ? "" : ", ") + n;
    return ReportError("--keypoints: unknown layout '" + a.keypoints + "' (known: " + names + ")");
  }
  TrackTriangulationOptions options;
  std::vector<LabelledView> views(a.sources.size());
  for (size_t i = 0; i < a.sources.size(); ++i) {
    const std::string& src = a.sources[i];
    views[i].source = src;
    std::error_code ec;
    if (std::filesystem::is_directory(src, ec)) {
      status = ReadOpenPoseFolder(src, layout, &views[i].points);
      options.labels = layout;  // the layout's order, as Pose2Sim keeps it
    } else if (FileExtension(src) == ".csv") {
      status = ReadPoints2dCsv(src, &views[i].points);
    } else if (!std::filesystem::exists(src, ec)) {
      status = FileError(src, "", "no such file or folder");
    } else {
      status = FileError(src, "", "not a folder of OpenPose JSON frames or a .csv of 2D points");
    }
    if (!status.ok()) return ReportError(status.message());
  }
  options.min_confidence = a.min_confidence;
  options.frame_rate = a.fps;
  options.max_gap_frames = a.max_gap;
  options.point.max_reprojection_error_px = a.max_error_px;
  options.point.min_cameras = a.min_cameras;
  options.point.use_distortion = a.undistort;
  options.point.refine_iterations = a.refine;
  options.point.search =
      a.search == "greedy" ? TriangulationOptions::Search::kGreedy : TriangulationOptions::Search::kAllSubsets;
  MarkerTrajectories markers;
  TrackTriangulationSummary summary;
  status = TriangulateTracks(rig, views, options, &markers, &summary);
  if (!status.ok()) return ReportError(status.message());
  if (summary.measured == 0) {
    // The work ran but produced nothing: the quality-gate exit code.
    ReportError("no point could be triangulated within " + std::to_string(a.max_error_px) + " px from at least " +
                std::to_string(a.min_cameras) + " cameras: " + summary.OneLine());
    return 1;
  }
  status = WriteMarkerFile(a.out, markers);
  if (!status.ok()) return ReportError(status.message());
  std::cout << summary.OneLine() << "\nwrote " << a.out << " (" << markers.num_markers() << " markers, "
            << markers.num_frames << " frames)\n";
  return 0;
}

}  // namespace

void RegisterTriangulate(CLI::App& app, int* exit_code) {
  auto* cmd = app.add_subcommand("triangulate",
                                 "Labelled 2D tracks (OpenPose JSON folders or points2d CSVs, one per camera) -> "
                                 "robust 3D markers (TRC or C3D)");
  auto a = std::make_shared<Args>();
  cmd->add_option("CALIB", a->calib, "Calibration: our cameras.yaml, a Pose2Sim/Qualisys .toml or a .qca.txt")
      ->required();
  cmd->add_option("--points2d", a->sources,
                  "One per camera, in the calibration's order: a folder of OpenPose JSON frames or a CSV "
                  "(frame,label,x,y[,confidence])")
      ->required()
      ->take_all();
  cmd->add_option("--keypoints", a->keypoints, "Keypoint layout of OpenPose JSON: body25b or body25")
      ->capture_default_str();
  cmd->add_option("--min-confidence", a->min_confidence, "2D points below this likelihood are ignored")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--max-error", a->max_error_px,
                  "Mean reprojection error (px) above which cameras are dropped, then the point")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--min-cameras", a->min_cameras, "Fewest cameras for a point")
      ->capture_default_str()
      ->check(CLI::Range(2, 64));
  cmd->add_option("--fps", a->fps, "Frame rate of the 2D frames (Hz)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--max-gap", a->max_gap, "Fill gaps up to this many frames by cubic interpolation (0: none)")
      ->capture_default_str()
      ->check(CLI::Range(0, 1000000));
  cmd->add_flag("--undistort", a->undistort,
                "Use the calibration's lens distortion (default: pinhole, as Pose2Sim's undistort_points false)");
  cmd->add_option("--refine", a->refine, "Gauss-Newton steps on the reprojection error after the DLT")
      ->capture_default_str()
      ->check(CLI::Range(0, 100));
  cmd->add_option("--search", a->search, "Camera exclusion: all (every subset, as Pose2Sim) or greedy")
      ->capture_default_str()
      ->check(CLI::IsMember({"all", "greedy"}));
  cmd->add_option("--out", a->out, "Output markers, .trc or .c3d (written atomically)")->capture_default_str();
  cmd->callback([=]() { *exit_code = Run(*a); });
}

}  // namespace mocap::app
