// `mocap calibrate TAKE [--board BOARD.json] [--out TAKE/cameras.yaml]`:
// cameras from the AprilTag footage in TAKE/calibration/ (capture/calibration.h).
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>

#include "app/commands.h"
#include "app/report.h"
#include "capture/calibration.h"
#include "data/board.h"
#include "data/camera_files.h"
#include "data/io.h"

namespace mocap::app {
namespace {

nlohmann::json ReportJson(const CameraCalibrationSummary& s, const std::string& board_path, const std::string& out,
                          const CameraCalibrationOptions& o) {
  nlohmann::json j;
  j["stage"] = "calibrate";
  j["status"] = s.quality_error.empty() ? "ok" : "failed gate";
  j["ok"] = s.quality_error.empty();
  if (!s.quality_error.empty()) j["error"] = s.quality_error;
  j["board"] = board_path;
  j["cameras_file"] = out;
  j["frames"] = s.frames;
  j["floor_frames"] = s.floor_frames;
  j["rms_px"] = s.rms_px;
  j["max_rms_px"] = o.max_rms_px;
  j["tag_size_ratio"] = s.tag_size_ratio;
  j["unknown_ids_ignored"] = s.unknown_ids_ignored;
  j["tags_at_edge"] = s.tags_at_edge;
  j["iterations"] = s.iterations;
  j["detect_seconds"] = s.detect_seconds;
  j["solve_seconds"] = s.solve_seconds;
  j["per_camera"] = nlohmann::json::array();
  j["under_covered"] = nlohmann::json::array();
  for (const CameraCalibrationReport& c : s.cameras) {
    j["per_camera"].push_back({{"name", c.name},
                               {"views", c.views},
                               {"corners", c.corners},
                               {"rms_px", c.rms_px},
                               {"initial_rms_px", c.initial_rms_px},
                               {"coverage", c.coverage},
                               {"corner_regions", c.corner_regions},
                               {"radial_reach", c.radial_reach},
                               {"under_covered", c.under_covered},
                               {"distortion_terms", c.distortion_terms}});
    if (c.under_covered) j["under_covered"].push_back(c.name);
  }
  j["min_coverage"] = o.min_coverage;
  j["warnings"] = s.warnings;
  return j;
}

}  // namespace

void RegisterCalibrate(CLI::App& app, int* exit_code) {
  auto* cmd = app.add_subcommand(
      "calibrate", "Camera intrinsics + extrinsics + floor from the AprilTag board footage in TAKE/calibration/");
  auto take = std::make_shared<std::string>();
  auto board_path = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto report = std::make_shared<std::string>();
  auto o = std::make_shared<CameraCalibrationOptions>();
  cmd->add_option("TAKE", *take, "Take folder (calibration/camNN.mkv or camNN/ PNG folders)")->required();
  cmd->add_option("--board", *board_path, "Board layout JSON (default: TAKE/board.json, else the built-in board)");
  cmd->add_option("--out", *out, "Cameras file to write (default: TAKE/cameras.yaml)");
  cmd->add_option("--report", *report, "report.json to add the calibrate stage to (default: TAKE/report.json)");
  cmd->add_option("--decimate", o->detector.decimate, "AprilTag quad decimation (default 1: full resolution)");
  cmd->add_option("--max-rms", o->max_rms_px, "Quality gate: per-camera reprojection RMS in px (default 1)");
  cmd->add_option("--threads", o->threads, "Worker threads (default 1)");
  const std::map<std::string, DistortionTerms> terms = {{"auto", DistortionTerms::kAuto},
                                                        {"full", DistortionTerms::kFull},
                                                        {"no-k3", DistortionTerms::kNoK3},
                                                        {"k1", DistortionTerms::kK1}};
  cmd->add_option("--distortion", o->distortion,
                  "Distortion terms fitted: auto (by how far into each image the board reached; default), full "
                  "(k1 k2 p1 p2 k3), no-k3, k1 (k1 p1 p2)")
      ->transform(CLI::CheckedTransformer(terms, CLI::ignore_case));
  cmd->callback([=]() {
    CameraCalibrationOptions options = *o;
    options.detector.threads = options.threads;
    const std::string out_path = out->empty() ? *take + "/cameras.yaml" : *out;
    const std::string report_path = report->empty() ? *take + "/report.json" : *report;
    std::string board_file = *board_path;
    std::error_code ec;
    if (board_file.empty() && std::filesystem::exists(*take + "/board.json", ec)) board_file = *take + "/board.json";
    BoardLayout board = DefaultBoard();
    if (!board_file.empty()) {
      const Status s = ReadBoardJson(board_file, &board);
      if (!s.ok()) {
        *exit_code = ReportError(s.message());
        return;
      }
    }
    options.board_name = board_file.empty() ? "the built-in board" : board_file;
    if (::isatty(2))
      options.progress = [](int done, int total) {
        std::fprintf(stderr, "\rcalibrate: detecting tags %d/%d camera-frames   ", done, total);
        if (done >= total) std::fprintf(stderr, "\n");
      };
    CameraRig rig;
    CameraCalibrationSummary summary;
    Status s = CalibrateTake(*take, board, options, &rig, &summary);
    if (!s.ok()) {
      *exit_code = ReportError(s.message());
      return;
    }
    std::cout << summary.Report();
    // A studio take carries its true cameras: say how far off the result is
    // over each whole image (capture/calibration.h CompareWithTruth).
    nlohmann::json truth_json;
    const std::string truth_path = *take + "/truth/cameras.yaml";
    if (std::filesystem::exists(truth_path, ec)) {
      CameraRig truth;
      std::vector<GridError> errors;
      s = ReadCameraRig(truth_path, &truth);
      if (s.ok()) s = CompareWithTruth(truth, rig, &errors);
      if (!s.ok()) {
        *exit_code = ReportError(s.message());
        return;
      }
      truth_json["cameras_file"] = truth_path;
      truth_json["per_camera"] = nlohmann::json::array();
      for (size_t c = 0; c < errors.size(); ++c) {
        const GridError& e = errors[c];
        truth_json["per_camera"].push_back({{"name", rig.cameras[c].name},
                                            {"grid_rms_px", e.rms_px},
                                            {"grid_max_px", e.max_px},
                                            {"centre_mm", e.centre_mm},
                                            {"rotation_deg", e.rotation_deg},
                                            {"focal_fraction", e.focal_fraction}});
        char line[200];
        std::snprintf(line, sizeof(line),
                      "  %s against the truth: over 5-95%% of its image %.3f px RMS, %.3f px worst; centre %.2f mm, "
                      "rotation %.4f deg, focal %.4f%%\n",
                      rig.cameras[c].name.c_str(), e.rms_px, e.max_px, e.centre_mm, e.rotation_deg,
                      100 * e.focal_fraction);
        std::cout << line;
      }
    }
    // A failed quality gate writes the report but no cameras file.
    if (summary.quality_error.empty()) s = WriteCameraRig(out_path, rig);
    if (s.ok())
      s = UpdateReportStage(report_path, [&] {
        nlohmann::json j = ReportJson(summary, board_file.empty() ? "built-in" : board_file, out_path, options);
        if (!truth_json.is_null()) j["against_truth"] = truth_json;
        return j;
      }());
    if (!s.ok()) {
      *exit_code = ReportError(s.message());
      return;
    }
    if (!summary.quality_error.empty()) {
      std::cerr << "mocap: calibrate: " << summary.quality_error << "; no cameras file written\n";
      *exit_code = 1;
      return;
    }
    std::cout << "  wrote " << out_path << " and " << report_path << "\n";
    *exit_code = 0;
  });
}

}  // namespace mocap::app
