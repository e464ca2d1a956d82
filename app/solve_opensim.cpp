#include "app/solve_opensim.h"

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>

#include "app/commands.h"
#include "app/report.h"
#include "data/formats.h"
#include "data/io.h"
#include "data/mot.h"
#include "data/osim.h"
#include "data/trc.h"
#include "solve/opensim_ik.h"

namespace mocap::app {
namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

// "dir/walk_ik.mot" -> "dir/walk_ik_marker_errors.sto".
std::string MarkerErrorsPath(const std::string& out) {
  std::filesystem::path p(out);
  return (p.parent_path() / (p.stem().string() + "_marker_errors.sto")).string();
}

}  // namespace

int RunOpenSimSolve(const OpenSimSolveArgs& args) {
  if (args.setup.empty()) return ReportError("solve: an OpenSim solve needs --setup SETUP.xml");
  if (!(args.max_rms_m > 0)) return ReportError("solve: the marker RMS gate must be > 0");
  OsimIkSetup setup;
  if (Status s = ReadOsimIkSetup(args.setup, &setup); !s.ok()) return ReportError(s.message());
  const std::string model_path = !args.model.empty() ? args.model : setup.Resolve(setup.model_file);
  const std::string markers_path = !args.markers.empty() ? args.markers : setup.Resolve(setup.marker_file);
  const std::string out = !args.out.empty() ? args.out : setup.Resolve(setup.output_motion_file);
  if (model_path.empty()) return ReportError(args.setup + ": InverseKinematicsTool: no <model_file> and no --model");
  if (markers_path.empty()) return ReportError(args.setup + ": InverseKinematicsTool: no <marker_file> and no MARKERS");
  if (out.empty()) return ReportError(args.setup + ": InverseKinematicsTool: no <output_motion_file> and no --out");

  OsimModel model;
  if (Status s = ReadOsimModel(model_path, &model); !s.ok()) return ReportError(s.message());
  MarkerTrajectories markers;
  double first_time = 0.0;  // s; a TRC's Time column, else frame 0 at t = 0
  if (FileExtension(markers_path) == ".trc") {
    TrcInfo info;
    if (Status s = ReadTrc(markers_path, &markers, &info); !s.ok()) return ReportError(s.message());
    first_time = info.first_time;
  } else if (Status s = ReadMarkerFile(markers_path, &markers); !s.ok()) {
    return ReportError(s.message());
  }
  int first = 0, last = markers.num_frames - 1;
  if (setup.has_time_range &&
      !OpenSimFrameRange(markers, first_time, setup.time_start, setup.time_end, &first, &last)) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "time_range %.4g..%.4g s holds no frame of %s (%.4g..%.4g s)", setup.time_start,
                  setup.time_end, markers_path.c_str(), first_time, first_time + markers.duration());
    return ReportError(args.setup + ": " + buf);
  }
  if (markers.num_frames == 0) return ReportError(markers_path + ": no frames");

  OpenSimIkTasks tasks;
  std::vector<std::string> dropped;
  if (Status s = ResolveOpenSimIkTasks(model, setup, markers, &tasks, &dropped); !s.ok())
    return ReportError(args.setup + ": " + s.message());
  for (const auto& d : dropped) std::cerr << "mocap: solve: marker task " << d << ": not used\n";

  std::vector<OpenSimIkFrame> frames;
  OpenSimIkSummary summary;
  if (Status s = SolveOpenSimIk(model, tasks, markers, first, last, OpenSimIkOptions(), &frames, &summary); !s.ok())
    return ReportError(s.message());

  MotTable mot;
  mot.name = "Coordinates";
  mot.in_degrees = true;
  for (const auto& c : model.coordinates) mot.columns.push_back(c.name);
  MotTable errors;
  errors.name = "Model Marker Errors from IK";
  errors.columns = {"total_squared_error", "marker_error_RMS", "marker_error_max"};
  int starved = 0;
  for (auto& f : frames) {
    f.time = first_time + f.frame / markers.frame_rate;
    mot.times.push_back(f.time);
    for (size_t c = 0; c < model.coordinates.size(); ++c)
      mot.values.push_back(f.q[c] * (model.coordinates[c].rotational ? kRadToDeg : 1.0));
    errors.times.push_back(f.time);
    errors.values.insert(errors.values.end(), {f.total_squared_error, f.marker_rms, f.marker_max});
    if (f.markers_used < 3) ++starved;
  }
  if (Status s = WriteMot(out, mot); !s.ok()) return ReportError(s.message());
  const std::string errors_path = MarkerErrorsPath(out);
  if (Status s = WriteMot(errors_path, errors); !s.ok()) return ReportError(s.message());

  const bool pass = summary.worst_rms <= args.max_rms_m && starved == 0;
  nlohmann::ordered_json entry;
  entry["stage"] = "solve";
  entry["status"] = pass ? "ok" : "failed gate";
  entry["method"] = "opensim_ik";
  entry["model"] = model_path;
  entry["setup"] = args.setup;
  entry["markers"] = markers_path;
  entry["output"] = out;
  entry["marker_errors"] = errors_path;
  entry["frames"] = summary.frames;
  entry["time_start_s"] = frames.front().time;
  entry["time_end_s"] = frames.back().time;
  entry["marker_tasks"] = tasks.markers.size();
  entry["coordinate_tasks"] = tasks.coordinates.size();
  entry["dropped_tasks"] = dropped;
  entry["marker_rms_mean_mm"] = 1e3 * summary.mean_rms;
  entry["marker_rms_worst_mm"] = 1e3 * summary.worst_rms;
  entry["marker_error_max_mm"] = 1e3 * summary.worst_max;
  entry["frames_under_3_markers"] = starved;
  entry["gate_rms_mm"] = 1e3 * args.max_rms_m;
  entry["gates"] = nlohmann::ordered_json::array({{{"name", "worst frame's marker RMS"},
                                                   {"value", 1e3 * summary.worst_rms},
                                                   {"budget", 1e3 * args.max_rms_m},
                                                   {"unit", "mm"},
                                                   {"passed", summary.worst_rms <= args.max_rms_m}},
                                                  {{"name", "frames with fewer than 3 markers"},
                                                   {"value", starved},
                                                   {"budget", 0},
                                                   {"unit", "count"},
                                                   {"passed", starved == 0}}});
  entry["ms_per_frame"] = summary.frames > 0 ? 1e3 * summary.seconds / summary.frames : 0.0;
  const std::string report = (std::filesystem::path(out).parent_path() / "report.json").string();
  if (Status s = UpdateReportStage(report, entry); !s.ok()) return ReportError(s.message());

  std::printf("solve (OpenSim IK, %s): %s\n  wrote %s, %s, %s\n", model.name.c_str(), summary.OneLine().c_str(),
              out.c_str(), errors_path.c_str(), report.c_str());
  if (!pass) {
    std::fprintf(stderr,
                 "mocap: solve: quality gate failed: worst frame marker RMS %.2f mm (gate %.2f mm), %d frames "
                 "with fewer than 3 markers\n",
                 1e3 * summary.worst_rms, 1e3 * args.max_rms_m, starved);
    return 1;
  }
  return 0;
}

}  // namespace mocap::app
