// `mocap solve MARKERS [--static S] [--markerset SET.json] [--subject SUBJECT.json] [--out MOTION.glb]`:
// calibrates the subject (from the static trial, else from the take itself,
// unless --subject gives one), solves the motion (solve/solve.h), and writes
// the motion (GLB with the procedural body, or BVH, by extension), the subject
// (reusable with --subject) and the solve's entry in report.json.
// Exit 0 when the solve's gate (solve/solve.h SolveGateOptions, from --gate-rms,
// --gate-max and --gate-max-fraction) passes; 1 when it fails, with the files
// written and report.json's `gates` and `frames_over_gate` saying why.
// With `--model MODEL.osim [--setup SETUP.xml]` the solve is OpenSim's inverse
// kinematics on that model instead (app/solve_opensim.h), writing a .mot.
#include "solve/solve.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <thread>

#include "app/commands.h"
#include "app/json_fields.h"
#include "app/report.h"
#include "app/solve_opensim.h"
#include "data/formats.h"
#include "data/io.h"
#include "data/model_files.h"
#include "data/procedural_body.h"

namespace mocap::app {

namespace {

using Json = nlohmann::ordered_json;

struct SolveCommand {
  std::string markers_path;
  std::string static_path;
  std::string markerset_path;
  std::string subject_path;
  std::string out_path;
  std::string report_path;
  std::string subject_out_path;
  std::string model_path;  // OpenSim .osim: dispatch to RunOpenSimSolve
  std::string setup_path;  // OpenSim IK setup XML
  int calibration_frames = 30;
  std::string calibration_selection = "spread";
  double calibration_trim_mm = 30.0;
  bool no_calibration = false;
  double gate_rms_mm = 10.0;  // SolveGateOptions, in the flags' units
  double gate_max_mm = 30.0;
  double gate_max_fraction = 0.01;
  SolveOptions solve;
};

// A subject file: {"format": "mocap-subject", "version": 1, "skeleton": {...}, "markerset": {...}},
// the two objects in the forms of data/model_files.h.
std::string SerializeSubject(const Subject& s) {
  Json j;
  j["format"] = "mocap-subject";
  j["version"] = 1;
  j["skeleton"] = Json::parse(SerializeSkeletonJson(s.skeleton));
  j["markerset"] = Json::parse(SerializeMarkerSetJson(s.markers));
  return j.dump(1) + "\n";
}

Status ReadSubject(const std::string& path, Subject* s) {
  std::string text;
  MOCAP_RETURN_IF_ERROR(ReadFileText(path, &text, uint64_t{64} << 20));
  Json j;
  try {
    j = Json::parse(text);
  } catch (const std::exception& e) {
    return FileError(path, "", std::string("not JSON: ") + e.what());
  }
  if (!j.is_object() || StringField(j, "format") != "mocap-subject" || !j.contains("skeleton") ||
      !j.contains("markerset"))
    return FileError(path, "", "not a mocap-subject file (needs format, skeleton, markerset)");
  MOCAP_RETURN_IF_ERROR(ParseSkeletonJson(path + ": skeleton", j["skeleton"].dump(), &s->skeleton));
  MOCAP_RETURN_IF_ERROR(ParseMarkerSetJson(path + ": markerset", j["markerset"].dump(), s->skeleton, &s->markers));
  return Status::Ok();
}

Json SolveReport(const SolveCommand& c, const Subject& subject, const SolveSummary& s,
                 const SubjectCalibrationSummary* cal, const std::string& subject_source) {
  Json r;
  r["stage"] = "solve";
  r["markers"] = c.markers_path;
  std::error_code ec;
  const std::filesystem::path absolute = std::filesystem::absolute(c.markers_path, ec);
  r["markers_file"] = ec ? c.markers_path : absolute.lexically_normal().string();  // what report.html reads
  r["output"] = c.out_path;
  r["subject"] = subject_source;
  r["frames"] = s.frames;
  r["matched_labels"] = s.matched_labels;
  r["unmatched_labels"] = s.unmatched_labels;
  r["marker_rms_mm"] = 1000 * s.rms;
  r["marker_max_mm"] = 1000 * s.max;
  r["ms_per_frame"] = s.ms_per_frame();
  Json per_marker = Json::object();
  for (const MarkerFit& m : s.markers)
    per_marker[m.name] = {{"samples", m.samples}, {"rms_mm", 1000 * m.rms}, {"max_mm", 1000 * m.max}};
  r["per_marker"] = per_marker;
  Json worst = Json::array();
  for (const FrameFit& f : s.frame_fits)
    worst.push_back({{"marker", f.worst_marker >= 0 ? s.markers[f.worst_marker].name : std::string()},
                     {"error_mm", 1000 * f.worst_error}});
  r["per_frame_worst"] = worst;
  r["struggled_threshold_mm"] = 1000 * c.solve.struggle_threshold;
  r["struggled_frames"] = s.struggled_frames;
  r["backward_pass"] = {{"frames", s.backward_frames}, {"kept", s.backward_kept}};
  r["outlier_threshold_mm"] = 1000 * c.solve.outlier_threshold;
  Json runs = Json::array();
  for (const OutlyingRun& run : s.outlying_runs)
    runs.push_back({{"marker", s.markers[run.marker].name},
                    {"first_frame", run.first_frame},
                    {"last_frame", run.last_frame},
                    {"peak_frame", run.peak_frame},
                    {"peak_mm", 1000 * run.peak},
                    {"pattern_fill_from", run.donor >= 0 ? s.markers[run.donor].name : std::string()}});
  r["outlying_runs"] = runs;
  Json fills = Json::array();
  for (const PatternFill& fill : s.pattern_fills)
    fills.push_back({{"marker", s.markers[fill.marker].name},
                     {"donor", s.markers[fill.donor].name},
                     {"first_frame", fill.first_frame},
                     {"last_frame", fill.last_frame},
                     {"rms_mm", 1000 * fill.rms}});
  r["pattern_fills"] = fills;
  // The gate as the library measured it; `status` follows from it.
  Json gates = Json::array();
  for (const Gate& g : s.gates)
    gates.push_back(
        {{"name", g.name}, {"value", g.value}, {"budget", g.budget}, {"unit", g.unit}, {"passed", g.passed()}});
  r["gates"] = gates;
  r["gate_rms_mm"] = 1000 * c.solve.gate.max_rms;
  r["gate_max_mm"] = 1000 * c.solve.gate.frame_worst;
  r["gate_max_fraction"] = c.solve.gate.max_over_fraction;
  Json over = Json::array();
  for (const FrameRun& run : s.frames_over) {
    Json names = Json::array();
    for (int m : run.markers) names.push_back(s.markers[m].name);
    over.push_back({{"first_frame", run.first_frame},
                    {"last_frame", run.last_frame},
                    {"peak_frame", run.peak_frame},
                    {"peak_mm", 1000 * run.peak},
                    {"markers", names}});
  }
  r["frames_over_gate"] = {{"threshold_mm", 1000 * c.solve.gate.frame_worst},
                           {"frames", s.frames_over_count},
                           {"frames_worst_in_pattern_fills", s.frames_over_in_pattern_fills},
                           {"runs", over}};
  Json bones = Json::object();
  const std::vector<double> lengths = BoneLengths(subject.skeleton);
  for (int j = 1; j < subject.skeleton.num_joints(); ++j) bones[subject.skeleton.joints[j].name] = lengths[j];
  r["bone_lengths_m"] = bones;  // distance of each joint from its parent
  if (cal) {
    Json scales = Json::object();
    for (size_t g = 0; g < cal->scale_groups.size(); ++g) scales[cal->scale_groups[g]] = cal->scales[g];
    r["calibration"] = {{"frames", cal->frames_used.size()},
                        {"samples", cal->samples},
                        {"samples_trimmed", cal->samples_trimmed},
                        {"iterations", cal->iterations},
                        {"rms_before_mm", 1000 * cal->rms_before},
                        {"rms_after_mm", 1000 * cal->rms_after},
                        {"segment_scales", scales},
                        {"seconds", cal->seconds},
                        {"pose_seconds", cal->pose_seconds}};
  }
  return r;
}

int RunSolve(const SolveCommand& c) {
  const bool tty = ::isatty(2);
  MarkerTrajectories markers;
  Status st = ReadMarkerFile(c.markers_path, &markers);
  if (!st.ok()) return ReportError(st.message());
  Subject subject;
  std::string subject_source;
  if (!c.subject_path.empty()) {
    st = ReadSubject(c.subject_path, &subject);
    subject_source = c.subject_path;
  } else {
    st = LoadBuiltinSkeleton(&subject.skeleton);
    if (st.ok())
      st = c.markerset_path.empty() ? LoadBuiltinMarkerSet(subject.skeleton, &subject.markers)
                                    : ReadMarkerSetJson(c.markerset_path, subject.skeleton, &subject.markers);
    subject_source = c.markerset_path.empty() ? "built-in" : c.markerset_path;
  }
  if (!st.ok()) return ReportError(st.message());

  SubjectCalibrationSummary cal;
  const bool calibrate = c.subject_path.empty() && !c.no_calibration;
  if (calibrate) {
    MarkerTrajectories static_trial;
    const MarkerTrajectories* source = &markers;
    if (!c.static_path.empty()) {
      st = ReadMarkerFile(c.static_path, &static_trial);
      if (!st.ok()) return ReportError(st.message());
      source = &static_trial;
    }
    SubjectCalibrationOptions options;
    options.frames = c.calibration_frames;
    options.selection = c.calibration_selection == "spread" ? SubjectCalibrationOptions::Selection::kSpread
                                                            : SubjectCalibrationOptions::Selection::kCoverage;
    options.trim_threshold = c.calibration_trim_mm / 1000;
    options.pose = c.solve;
    Subject calibrated;
    st = CalibrateSubject(subject, *source, options, &calibrated, &cal);
    if (!st.ok()) return ReportError((c.static_path.empty() ? c.markers_path : c.static_path) + ": " + st.message());
    subject = std::move(calibrated);
    subject_source += c.static_path.empty() ? " (calibrated on the take)" : " (calibrated on " + c.static_path + ")";
    if (tty) std::fprintf(stderr, "%s\n", cal.BriefReport().c_str());
  }

  Motion motion;
  SolveSummary summary;
  st = SolveMotion(subject, markers, c.solve, &motion, &summary);
  if (!st.ok()) return ReportError(c.markers_path + ": " + st.message());
  if (tty) std::fprintf(stderr, "%s\n", summary.BriefReport().c_str());

  Animation animation;
  animation.name = std::filesystem::path(c.markers_path).stem().string();
  animation.skeleton = subject.skeleton;
  animation.motion = std::move(motion);
  animation.source_units = "m";
  const std::string ext = FileExtension(c.out_path);
  if (ext == ".glb" || ext == ".gltf") {
    SkinnedMesh body;
    st = BuildProceduralBody(subject.skeleton, ProceduralBodyOptions{}, &body);
    if (!st.ok()) return ReportError(st.message());
    animation.meshes.push_back(std::move(body));
  }
  st = WriteAnimationFile(c.out_path, animation);
  if (!st.ok()) return ReportError(st.message());

  const std::filesystem::path out_dir = std::filesystem::path(c.out_path).parent_path();
  const std::string subject_out =
      !c.subject_out_path.empty() ? c.subject_out_path : (out_dir / "subject.json").string();
  if (calibrate) {
    st = WriteFileAtomic(subject_out, SerializeSubject(subject));
    if (!st.ok()) return ReportError(st.message());
  }
  const std::string report = !c.report_path.empty() ? c.report_path : (out_dir / "report.json").string();
  Json entry = SolveReport(c, subject, summary, calibrate ? &cal : nullptr, subject_source);
  if (calibrate) entry["subject_file"] = subject_out;
  const bool pass = summary.passed();
  entry["status"] = pass ? "ok" : "failed gate";
  st = UpdateReportStage(report, entry);
  if (!st.ok()) return ReportError(st.message());
  if (!pass) {
    std::fprintf(stderr, "mocap: solve: quality gate %s; see %s\n", summary.GateReport().c_str(), report.c_str());
    return 1;
  }
  return 0;
}

}  // namespace

void RegisterSolve(CLI::App& app, int* exit_code) {
  auto* cmd = app.add_subcommand("solve",
                                 "Fit the skeleton to labelled markers (C3D or TRC): subject calibration, "
                                 "then the motion (GLB or BVH by extension)");
  auto c = std::make_shared<SolveCommand>();
  cmd->add_option("MARKERS", c->markers_path, "Labelled markers: .c3d or .trc")->required();
  cmd->add_option("--static", c->static_path,
                  "Static trial (.c3d/.trc) to calibrate the subject on "
                  "(default: calibrate on the take itself)");
  cmd->add_option("--markerset", c->markerset_path, "Marker-set JSON (default: the built-in full-body set)");
  cmd->add_option("--subject", c->subject_path,
                  "A calibrated subject (subject.json from an earlier solve): "
                  "no calibration");
  cmd->add_option("--out", c->out_path,
                  "Motion to write: .glb (with a procedural body), .gltf or .bvh "
                  "(default: motion.glb beside MARKERS)");
  cmd->add_option("--report", c->report_path, "report.json to add the solve's entry to (default: beside --out)");
  cmd->add_option("--subject-out", c->subject_out_path,
                  "Where to write the calibrated subject "
                  "(default: subject.json beside --out)");
  cmd->add_option("--calibration-frames", c->calibration_frames, "Frames the calibration uses (default 30)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--calibration-selection", c->calibration_selection,
                  "How the calibration's frames are chosen: spread (evenly over the whole take, the default) or "
                  "coverage (the most different poses of the take)")
      ->check(CLI::IsMember({"coverage", "spread"}));
  cmd->add_option("--calibration-trim", c->calibration_trim_mm,
                  "Calibration samples further than this many mm from the first fit are left out (default 30; 0 = "
                  "keep all)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--robust-scale", c->solve.robust_scale, "Cauchy loss scale in metres (default 0.015)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--smoothness", c->solve.smoothness_weight,
                  "Weight of the constant-velocity prior, m per radian (default 0.001)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--smoother", c->solve.smoother_weight,
                  "Whole-clip smoother weight, m per rad/s^2 of joint acceleration (default 2e-6; 0 = off)")
      ->check(CLI::NonNegativeNumber);
  c->solve.smoother_threads = static_cast<int>(std::clamp(std::thread::hardware_concurrency(), 1u, 256u));
  cmd->add_option(
         "--smoother-window", c->solve.smoother_window,
         "Clips longer than this many frames are smoothed in overlapping windows (default 600, at least 160; memory "
         "stays at one window per thread)")
      ->check(CLI::Range(160, 1000000));
  cmd->add_option("--threads", c->solve.smoother_threads, "Windows smoothed at once (default: all cores)")
      ->check(CLI::Range(1, 256));
  cmd->add_flag("--verbose", c->solve.verbose, "Let Ceres log to stderr");
  cmd->add_option("--model", c->model_path,
                  "OpenSim model (.osim): solve with OpenSim-style IK on it instead (writes .mot)");
  cmd->add_option("--setup", c->setup_path, "OpenSim IK setup XML (tasks, weights, time range); with --model");
  cmd->add_flag("--no-calibration", c->no_calibration, "Use the marker set's offsets and the skeleton as they are");
  cmd->add_option("--gate-rms", c->gate_rms_mm, "Quality gate: marker RMS in mm (default 10; exit 1 above)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--gate-max", c->gate_max_mm,
                  "Quality gate: a frame whose worst marker is above this many mm is over the gate (default 30)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--gate-max-fraction", c->gate_max_fraction,
                  "Quality gate: fraction of frames allowed over --gate-max (default 0.01; 0 = none; exit 1 above)")
      ->check(CLI::Range(0.0, 1.0));
  cmd->callback([=]() {
    SolveCommand command = *c;
    command.solve.gate.max_rms = command.gate_rms_mm / 1000;
    command.solve.gate.frame_worst = command.gate_max_mm / 1000;
    command.solve.gate.max_over_fraction = command.gate_max_fraction;
    if (!command.model_path.empty() || !command.setup_path.empty()) {
      if (command.setup_path.empty()) {
        *exit_code = ReportError("--model: needs --setup SETUP.xml (the OpenSim IK tasks)");
        return;
      }
      OpenSimSolveArgs args;
      args.markers = command.markers_path;
      args.model = command.model_path;
      args.setup = command.setup_path;
      args.out = command.out_path;
      if (!args.out.empty() && FileExtension(args.out) != ".mot" && FileExtension(args.out) != ".sto") {
        *exit_code = ReportError("--out: '" + args.out + "' is not .mot or .sto (an OpenSim solve writes coordinates)");
        return;
      }
      *exit_code = RunOpenSimSolve(args);
      return;
    }
    if (command.out_path.empty())
      command.out_path = (std::filesystem::path(command.markers_path).parent_path() / "motion.glb").string();
    if (KindOfFile(command.out_path) != FileKind::kAnimation) {
      *exit_code = ReportError("--out: '" + command.out_path + "' is not .glb, .gltf or .bvh");
      return;
    }
    *exit_code = RunSolve(command);
  });
}

}  // namespace mocap::app
