// report.html (app/report_html.h) and `mocap report DIR [--take TAKE] [--out FILE]`.
#include "app/report_html.h"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "app/commands.h"
#include "app/json_fields.h"
#include "app/svg_plot.h"
#include "data/animation.h"
#include "data/formats.h"
#include "data/ground_surface.h"
#include "data/io.h"
#include "data/kinematics.h"
#include "data/model_files.h"
#include "playback/gl_context.h"
#include "playback/torus_physics.h"
#include "playback/torus_scene.h"
#include "retarget/joint_mapping.h"
#include "retarget/retarget.h"
#include "retarget/rig_presets.h"

namespace mocap::app {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kRadToDeg = 180.0 / M_PI;

std::string Fmt(double v, int digits = 2) {
  if (!std::isfinite(v)) return "—";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

// A table cell carrying a machine-checkable figure.
std::string FigureCell(const std::string& name, double v, int digits = 2) {
  return "<td class=\"num\" data-figure=\"" + XmlEscape(name) + "\">" + Fmt(v, digits) + "</td>";
}

std::string Cell(const std::string& text, const std::string& cls = "") {
  return (cls.empty() ? "<td>" : "<td class=\"" + cls + "\">") + XmlEscape(text) + "</td>";
}

const Json* FindStage(const Json& report, const std::string& name) {
  for (const Json& s : report["stages"])
    if (s.is_object() && StringField(s, "stage") == name) return &s;
  return nullptr;
}

double Number(const Json* entry, const char* key, double fallback = kNaN) {
  if (!entry || !entry->contains(key) || !(*entry)[key].is_number()) return fallback;
  return (*entry)[key].get<double>();
}

std::string String(const Json* entry, const char* key) {
  if (!entry || !entry->contains(key) || !(*entry)[key].is_string()) return "";
  return (*entry)[key].get<std::string>();
}

// Relative paths in report.json are as the stage saw them (relative to the
// working directory of the run); try them as written, then beside report.json.
std::string Resolve(const std::string& path, const std::string& dir) {
  if (path.empty()) return "";
  std::error_code ec;
  if (fs::exists(path, ec)) return path;
  const std::string beside = (fs::path(dir) / fs::path(path).filename()).string();
  return fs::exists(beside, ec) ? beside : path;
}

struct Page {
  std::string body;
  ReportHtmlSummary* summary;
  void Section(const std::string& id, const std::string& title, const std::string& html) {
    body += "<section id=\"" + id + "\"><h2>" + XmlEscape(title) + "</h2>\n" + html + "</section>\n";
    ++summary->sections;
  }
  void NotAvailable(const std::string& id, const std::string& title, const std::string& why) {
    body += "<section id=\"" + id + "\" class=\"na\"><h2>" + XmlEscape(title) +
            "</h2>\n<p class=\"na\">not available: " + XmlEscape(why) + "</p></section>\n";
    ++summary->sections_not_available;
  }
  std::string Chart(const std::string& svg) {
    ++summary->charts;
    return "<div class=\"chart\">" + svg + "</div>\n";
  }
};

// The calibrate entry's coverage per camera (capture/calibration.h): how much
// of each image the board reached, and the distortion terms that supports.
// Empty when the entry predates coverage.
std::string CoverageTable(const Json& calibrate) {
  if (!calibrate.contains("per_camera") || !calibrate["per_camera"].is_array()) return "";
  std::string rows;
  for (const Json& c : calibrate["per_camera"]) {
    if (!c.is_object() || !c.contains("coverage")) continue;
    const std::string name = StringField(c, "name", "?");
    int regions = 0;
    if (c.contains("corner_regions") && c["corner_regions"].is_array())
      for (const Json& b : c["corner_regions"]) regions += b.is_boolean() && b.get<bool>();
    const bool under = c.contains("under_covered") && c["under_covered"].is_boolean() && c["under_covered"].get<bool>();
    rows += "<tr>" + Cell(name) +
            FigureCell("cameras.calibration." + name + ".coverage", 100 * NumberField(c, "coverage", kNaN), 0) +
            Cell(std::to_string(regions) + " of 4", "num") +
            FigureCell("cameras.calibration." + name + ".radial_reach", NumberField(c, "radial_reach", kNaN), 2) +
            Cell(StringField(c, "distortion_terms", "?")) + Cell(under ? "under-covered" : "ok", under ? "fail" : "") +
            "</tr>\n";
  }
  if (rows.empty()) return "";
  return "<h3>Board coverage</h3>\n<p>The share of each image the board's corners reached (a grid of cells), the "
         "image corners it reached (the outer fifth on both axes), and the least radial reach over the four "
         "quadrants. Distortion is only known where the board went, so an under-covered camera gets fewer "
         "distortion terms.</p>\n<table><tr><th>camera</th><th>coverage, %</th><th>corner regions</th>"
         "<th>radial reach</th><th>distortion terms</th><th>verdict</th></tr>\n" +
         rows + "</table>\n";
}

// ---- gates -------------------------------------------------------------------

struct GateRow {
  std::string stage, figure, unit;
  double value = kNaN, budget = kNaN;
  std::string source;  // where the budget comes from
  std::string key;     // data-figure name
  int verdict = -1;    // 1 pass, 0 fail, -1 not available / information
  std::string note;
};

std::string GateTable(const std::vector<GateRow>& rows, ReportHtmlSummary* summary) {
  std::string s =
      "<table class=\"gates\"><tr><th>stage</th><th>figure</th><th>value</th><th>budget</th><th>unit</th>"
      "<th>budget from</th><th>verdict</th></tr>\n";
  for (const GateRow& g : rows) {
    std::string verdict = g.verdict == 1 ? "PASS" : g.verdict == 0 ? "FAIL" : g.note.empty() ? "info" : "n/a";
    if (g.verdict == 1) ++summary->gates_passed;
    if (g.verdict == 0) ++summary->gates_failed;
    s += "<tr>" + Cell(g.stage) + Cell(g.figure) +
         (g.key.empty() ? Cell(Fmt(g.value), "num") : FigureCell(g.key, g.value, g.unit == "count" ? 0 : 2)) +
         Cell(std::isfinite(g.budget) ? "≤ " + Fmt(g.budget) : "—", "num") + Cell(g.unit) +
         Cell(g.note.empty() ? g.source : g.note) + "<td class=\"" +
         (g.verdict == 1   ? "pass"
          : g.verdict == 0 ? "fail"
                           : "info") +
         "\">" + verdict + "</td></tr>\n";
  }
  return s + "</table>\n";
}

GateRow Budget(const std::string& stage, const std::string& figure, const std::string& unit, double value,
               double budget, const std::string& source, const std::string& key) {
  GateRow g;
  g.stage = stage, g.figure = figure, g.unit = unit, g.value = value, g.budget = budget, g.source = source, g.key = key;
  if (std::isfinite(value) && std::isfinite(budget)) g.verdict = value <= budget ? 1 : 0;
  return g;
}

// The gates a stage measured itself (its entry's `gates`: name, value, budget,
// unit), one row each; the data-figure key is made from the name and unit
// ("marker RMS", "mm" -> gate.STAGE.marker_rms_mm). No list: one n/a row.
void EntryGates(const std::string& stage, const Json* entry, std::vector<GateRow>* rows) {
  if (!entry || !entry->contains("gates") || !(*entry)["gates"].is_array()) {
    GateRow g;
    g.stage = stage;
    g.figure = "gates";
    g.note = entry ? "the " + stage + " entry lists no gates" : "no " + stage + " entry in report.json";
    rows->push_back(g);
    return;
  }
  for (const Json& gate : (*entry)["gates"]) {
    if (!gate.is_object()) continue;
    const std::string name = String(&gate, "name"), unit = String(&gate, "unit");
    std::string key = "gate." + stage + ".";
    for (char ch : name + "_" + (unit == "%" ? std::string("pct") : unit))
      key += std::isalnum(static_cast<unsigned char>(ch)) ? static_cast<char>(std::tolower(ch)) : '_';
    rows->push_back(Budget(stage, name, unit, Number(&gate, "value"), Number(&gate, "budget"), stage + " entry", key));
  }
}

GateRow StatusRow(const std::string& stage, const Json* entry) {
  GateRow g;
  g.stage = stage;
  g.figure = "stage status";
  g.source = "the stage's report entry";
  if (!entry) {
    g.note = "no " + stage + " entry in report.json";
    return g;
  }
  const std::string st = String(entry, "status");
  g.figure = "stage status: " + (st.empty() ? std::string("?") : st);
  g.verdict = st == "ok" ? 1 : 0;
  return g;
}

// ---- coverage ----------------------------------------------------------------

// Per marker and frame: 0 present (measured), 1 gap-filled, 2 missing.
int CoverageState(SampleState s) {
  switch (s) {
    case SampleState::kMissing:
      return 2;
    case SampleState::kFilled:
      return 1;
    default:
      return 0;
  }
}

// Columns of a heatmap over `frames` frames: at most `max_columns`, each
// covering `per` frames (the cell keeps the worst value of its frames).
int BinFrames(int frames, int max_columns) { return std::max(1, (frames + max_columns - 1) / max_columns); }

std::string CoverageSection(Page* page, const MarkerTrajectories& t, const Json* track, int max_columns) {
  const int nm = t.num_markers(), nf = t.num_frames;
  const int per = BinFrames(nf, max_columns), cols = (nf + per - 1) / per;
  Heatmap map;
  map.title = "Marker coverage (" + std::to_string(nm) + " markers x " + std::to_string(nf) + " frames)";
  map.x_label = "time (s)";
  map.rows = t.labels;
  map.columns = cols;
  map.values.assign(static_cast<size_t>(nm) * cols, 0);
  map.x_step = per / t.frame_rate;
  map.legend = {{"present", "#3a9d5d"}, {"gap-filled", "#f0a030"}, {"missing", "#d03030"}};
  long present = 0, filled = 0, missing = 0;
  int gaps = 0, longest = 0;
  for (int m = 0; m < nm; ++m) {
    int run = 0;
    for (int f = 0; f < nf; ++f) {
      const int s = CoverageState(t.state(f, m));
      present += s == 0, filled += s == 1, missing += s == 2;
      double& cell = map.values[static_cast<size_t>(m) * cols + f / per];
      cell = std::max(cell, static_cast<double>(s));
      if (s == 2) {
        if (run == 0) ++gaps;
        longest = std::max(longest, ++run);
      } else {
        run = 0;
      }
    }
  }
  const double total = std::max(1.0, static_cast<double>(nm) * nf);
  std::string h = "<table><tr><th>figure</th><th>value</th><th>unit</th></tr>\n";
  h += "<tr>" + Cell("samples present or filled / all") +
       FigureCell("coverage.valid_fraction", (present + filled) / total, 4) + Cell("fraction") + "</tr>\n";
  h += "<tr>" + Cell("samples gap-filled (as flagged in the file)") +
       FigureCell("coverage.filled_fraction", filled / total, 4) + Cell("fraction") + "</tr>\n";
  h += "<tr>" + Cell("gaps left (runs of missing samples)") + FigureCell("coverage.gaps", gaps, 0) + Cell("count") +
       "</tr>\n";
  h += "<tr>" + Cell("longest gap left") + FigureCell("coverage.longest_gap_s", longest / t.frame_rate, 3) + Cell("s") +
       "</tr>\n</table>\n";
  if (filled == 0)
    h += "<p class=\"note\">The markers file flags no sample as gap-filled (our C3D writer keeps only valid / "
         "missing), so filled samples show as present; the track stage's own counts are below.</p>\n";
  h += page->Chart(RenderHeatmap(map));
  if (track && track->contains("per_marker") && (*track)["per_marker"].is_array() && !(*track)["per_marker"].empty()) {
    BarChart bars;
    bars.title = "Track: fraction of frames per marker, measured and after gap filling";
    bars.y_label = "fraction of frames";
    bars.width = 900;
    bars.series = {{"measured", {}, {}, "#3a9d5d"}, {"after gap filling", {}, {}, "#f0a030"}};
    for (const Json& m : (*track)["per_marker"]) {
      if (!m.is_object()) continue;
      bars.categories.push_back(StringField(m, "label"));
      bars.series[0].y.push_back(NumberField(m, "measured", kNaN));
      bars.series[1].y.push_back(NumberField(m, "valid_after_fill", kNaN));
    }
    h += page->Chart(RenderBarChart(bars));
    auto count = [&](const char* key) { return Fmt(NumberField(*track, key, 0), 0); };
    h += "<p>track: " + count("gaps_found") + " gaps found, " + count("gaps_filled") + " filled (spline " +
         count("gaps_filled_spline") + ", rigid " + count("gaps_filled_rigid") + ", pattern " +
         count("gaps_filled_pattern") + "), " + count("samples_filled") + " samples filled, " +
         count("samples_left_missing") + " left missing.</p>\n";
  }
  return h;
}

// ---- the solve's residuals ---------------------------------------------------

Status ReadSubjectFile(const std::string& path, Skeleton* skeleton, MarkerSet* markers) {
  std::string text;
  MOCAP_RETURN_IF_ERROR(ReadFileText(path, &text, uint64_t{64} << 20));
  const Json j = Json::parse(text, nullptr, false);
  if (!j.is_object() || StringField(j, "format") != "mocap-subject" || !j.contains("skeleton") ||
      !j.contains("markerset"))
    return FileError(path, "", "not a mocap-subject file (needs format, skeleton, markerset)");
  MOCAP_RETURN_IF_ERROR(ParseSkeletonJson(path + ": skeleton", j["skeleton"].dump(), skeleton));
  return ParseMarkerSetJson(path + ": markerset", j["markerset"].dump(), *skeleton, markers);
}

struct Residuals {
  std::vector<std::string> labels;
  int frames = 0;
  std::vector<double> mm;  // labels.size() x frames, NaN where the marker is missing
  double rms = 0, max = 0;
  long samples = 0;
};

Status ComputeResiduals(const Animation& solved, const MarkerSet& set, const MarkerTrajectories& t, Residuals* r) {
  std::vector<int> marker_of, segment_of;
  for (int m = 0; m < t.num_markers(); ++m) {
    const int k = set.Find(t.labels[m]);
    const int seg = k >= 0 ? solved.skeleton.FindJoint(set.markers[k].segment) : -1;
    if (seg < 0) continue;
    r->labels.push_back(t.labels[m]);
    marker_of.push_back(m);
    segment_of.push_back(k);
  }
  if (r->labels.empty()) return Status::Error("no marker of the markers file is in the subject's marker set");
  r->frames = std::min(solved.motion.num_frames, t.num_frames);
  r->mm.assign(r->labels.size() * r->frames, kNaN);
  std::vector<Rigid3d> world;
  double sum2 = 0;
  for (int f = 0; f < r->frames; ++f) {
    ForwardKinematics(solved.skeleton, solved.motion, f, &world);
    for (size_t i = 0; i < r->labels.size(); ++i) {
      if (!t.valid(f, marker_of[i])) continue;
      const MarkerDef& def = set.markers[segment_of[i]];
      const Eigen::Vector3d predicted = world[solved.skeleton.FindJoint(def.segment)] * def.offset;
      const double e = 1000 * (predicted - t.position(f, marker_of[i])).norm();
      r->mm[i * r->frames + f] = e;
      sum2 += e * e;
      r->max = std::max(r->max, e);
      ++r->samples;
    }
  }
  r->rms = r->samples ? std::sqrt(sum2 / r->samples) : 0;
  return Status::Ok();
}

std::string ResidualSection(Page* page, const Residuals& r, const Json* solve, double rate, int max_columns) {
  const double gate_max = Number(solve, "gate_max_mm");  // the per-frame level of the solve's own gate
  const int nm = static_cast<int>(r.labels.size());
  const int per = BinFrames(r.frames, max_columns), cols = (r.frames + per - 1) / per;
  std::vector<double> sorted;
  for (double v : r.mm)
    if (std::isfinite(v)) sorted.push_back(v);
  std::sort(sorted.begin(), sorted.end());
  const double p99 = sorted.empty() ? 1 : sorted[static_cast<size_t>(0.99 * (sorted.size() - 1))];
  Heatmap map;
  map.title = "Solve residual per marker over time (|FK marker - measured|, mm; grey: missing)";
  map.x_label = "time (s)";
  map.unit = "mm";
  map.rows = r.labels;
  map.columns = cols;
  map.x_step = per / rate;
  map.v_min = 0;
  map.v_max = std::max(5.0, std::ceil(p99));
  map.values.assign(static_cast<size_t>(nm) * cols, kNaN);
  LineChart line;
  line.title = "Solve residual per frame: RMS and worst marker";
  line.x_label = "time (s)";
  line.y_label = "mm";
  line.series = {{"RMS over markers", {}, {}, "#1f77b4"}, {"worst marker", {}, {}, "#d62728"}};
  if (std::isfinite(gate_max)) {
    line.hline = gate_max;
    line.hline_label = "gate " + Fmt(gate_max, 0) + " mm";
  }
  std::vector<std::pair<double, std::string>> per_marker;  // rms, label
  for (int m = 0; m < nm; ++m) {
    double s2 = 0;
    int n = 0;
    for (int f = 0; f < r.frames; ++f) {
      const double v = r.mm[static_cast<size_t>(m) * r.frames + f];
      if (!std::isfinite(v)) continue;
      double& cell = map.values[static_cast<size_t>(m) * cols + f / per];
      cell = std::isfinite(cell) ? std::max(cell, v) : v;
      s2 += v * v, ++n;
    }
    per_marker.push_back({n ? std::sqrt(s2 / n) : kNaN, r.labels[m]});
  }
  for (int f = 0; f < r.frames; ++f) {
    double s2 = 0, worst = kNaN;
    int n = 0;
    for (int m = 0; m < nm; ++m) {
      const double v = r.mm[static_cast<size_t>(m) * r.frames + f];
      if (!std::isfinite(v)) continue;
      s2 += v * v, ++n;
      worst = std::isfinite(worst) ? std::max(worst, v) : v;
    }
    line.series[0].x.push_back(f / rate);
    line.series[0].y.push_back(n ? std::sqrt(s2 / n) : kNaN);
    line.series[1].x.push_back(f / rate);
    line.series[1].y.push_back(worst);
  }
  std::string h =
      "<table><tr><th>figure</th><th>this report (FK of the solved motion)</th><th>solve's "
      "entry</th><th>unit</th></tr>\n";
  h += "<tr>" + Cell("marker RMS over every present sample") + FigureCell("residual.rms_mm", r.rms, 3) +
       FigureCell("solve.marker_rms_mm", Number(solve, "marker_rms_mm"), 3) + Cell("mm") + "</tr>\n";
  h += "<tr>" + Cell("worst sample") + FigureCell("residual.max_mm", r.max, 3) +
       FigureCell("solve.marker_max_mm", Number(solve, "marker_max_mm"), 3) + Cell("mm") + "</tr>\n";
  h += "<tr>" + Cell("samples") + FigureCell("residual.samples", static_cast<double>(r.samples), 0) + Cell("") +
       Cell("") + "</tr>\n</table>\n";
  h += page->Chart(RenderHeatmap(map));
  h += page->Chart(RenderLineChart(line));
  std::sort(per_marker.begin(), per_marker.end(), [](const auto& a, const auto& b) {
    return (std::isfinite(a.first) ? a.first : -1) > (std::isfinite(b.first) ? b.first : -1);
  });
  h += "<p>Worst markers (RMS mm): ";
  for (size_t i = 0; i < per_marker.size() && i < 5; ++i)
    h += (i ? ", " : "") + XmlEscape(per_marker[i].second) + " " + Fmt(per_marker[i].first, 1);
  h += ".</p>\n";
  // The frames over the solve's per-frame gate, as runs (report.json frames_over_gate).
  if (solve && solve->contains("frames_over_gate") && solve->at("frames_over_gate").is_object()) {
    const Json& over = solve->at("frames_over_gate");
    const Json* runs = over.contains("runs") && over.at("runs").is_array() ? &over.at("runs") : nullptr;
    h += "<p>Frames whose worst marker is above " + Fmt(Number(&over, "threshold_mm"), 0) +
         " mm: " + Fmt(Number(&over, "frames"), 0);
    for (size_t i = 0; runs && i < runs->size() && i < 12; ++i) {
      const Json& run = (*runs)[i];
      if (!run.is_object()) continue;
      std::string names;
      if (run.contains("markers") && run.at("markers").is_array())
        for (const Json& n : run.at("markers"))
          if (n.is_string()) names += (names.empty() ? "" : ", ") + n.get<std::string>();
      h += std::string(i ? "; " : " (") + "frames " + Fmt(Number(&run, "first_frame"), 0) + "-" +
           Fmt(Number(&run, "last_frame"), 0) + " " + XmlEscape(names) + ", peak " + Fmt(Number(&run, "peak_mm"), 1) +
           " mm at " + Fmt(Number(&run, "peak_frame"), 0);
    }
    if (runs && !runs->empty()) h += runs->size() > 12 ? "; ...)" : ")";
    h += ".</p>\n";
  }
  // The solve's outlying runs: where a marker was mostly left out of the fit.
  if (solve && solve->contains("outlying_runs") && solve->at("outlying_runs").is_array() &&
      !solve->at("outlying_runs").empty()) {
    const Json& runs = solve->at("outlying_runs");
    h += "<p>Outlying samples (further than " + Fmt(Number(solve, "outlier_threshold_mm"), 0) +
         " mm from the model; they weigh under a tenth in the fit): ";
    for (size_t i = 0; i < runs.size() && i < 12; ++i) {
      const Json& run = runs[i];
      if (!run.is_object()) continue;
      h += (i ? "; " : "") + XmlEscape(String(&run, "marker")) + " frames " + Fmt(Number(&run, "first_frame"), 0) +
           "-" + Fmt(Number(&run, "last_frame"), 0) + " (peak " + Fmt(Number(&run, "peak_mm"), 1) + " mm at " +
           Fmt(Number(&run, "peak_frame"), 0) + ")";
      // A run inside a pattern fill: the samples copy another marker's path, not a measurement.
      if (const std::string donor = String(&run, "pattern_fill_from"); !donor.empty())
        h += ", in a pattern fill from " + XmlEscape(donor);
    }
    if (runs.size() > 12) h += "; and " + std::to_string(runs.size() - 12) + " more";
    h += ".</p>\n";
  }
  return h;
}

// ---- joint angles ------------------------------------------------------------

// Degrees per frame for: hip L/R (sagittal, signed: + = thigh forward of the
// trunk's down line), knee L/R and elbow L/R (included-angle flexion, 0 =
// straight), from FK joint positions, so any humanoid's rest conventions drop out.
struct JointAngles {
  static constexpr int kCount = 6;
  static constexpr const char* kNames[kCount] = {"hip_l", "hip_r", "knee_l", "knee_r", "elbow_l", "elbow_r"};
  std::vector<double> deg[kCount];
  double rate = 0;
};

double Bend(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d u = b - a, v = c - b;
  if (u.norm() < 1e-9 || v.norm() < 1e-9) return kNaN;
  return kRadToDeg * std::atan2(u.cross(v).norm(), u.dot(v));
}

Status ComputeJointAngles(const Animation& anim, JointAngles* out) {
  const std::vector<BodyRole> roles = ClassifyJoints(anim.skeleton);
  auto j = [&](BodyRole r) { return FindRole(roles, r); };
  const int pelvis = j(BodyRole::kPelvis), chest = j(BodyRole::kChest);
  const int legs[2][3] = {{j(BodyRole::kThighL), j(BodyRole::kShinL), j(BodyRole::kFootL)},
                          {j(BodyRole::kThighR), j(BodyRole::kShinR), j(BodyRole::kFootR)}};
  const int arms[2][3] = {{j(BodyRole::kUpperArmL), j(BodyRole::kForearmL), j(BodyRole::kHandL)},
                          {j(BodyRole::kUpperArmR), j(BodyRole::kForearmR), j(BodyRole::kHandR)}};
  if (pelvis < 0 || legs[0][1] < 0 || legs[1][1] < 0) return Status::Error("the skeleton has no recognisable legs");
  out->rate = anim.motion.frame_rate;
  std::vector<Rigid3d> w;
  for (int f = 0; f < anim.motion.num_frames; ++f) {
    ForwardKinematics(anim.skeleton, anim.motion, f, &w);
    auto p = [&](int k) { return w[k].translation; };
    for (int side = 0; side < 2; ++side) {
      const int* leg = legs[side];
      double hip = kNaN, knee = kNaN, elbow = kNaN;
      if (leg[0] >= 0 && leg[1] >= 0 && leg[2] >= 0) knee = Bend(p(leg[0]), p(leg[1]), p(leg[2]));
      if (chest >= 0 && legs[0][0] >= 0 && legs[1][0] >= 0 && leg[0] >= 0 && leg[1] >= 0) {
        const Eigen::Vector3d lateral = (p(legs[0][0]) - p(legs[1][0])).normalized();  // towards the left
        Eigen::Vector3d down = p(pelvis) - p(chest);
        down = (down - down.dot(lateral) * lateral).normalized();
        const Eigen::Vector3d forward = down.cross(lateral);
        const Eigen::Vector3d thigh = p(leg[1]) - p(leg[0]);
        hip = kRadToDeg * std::atan2(thigh.dot(forward), thigh.dot(down));
      }
      const int* arm = arms[side];
      if (arm[0] >= 0 && arm[1] >= 0 && arm[2] >= 0) elbow = Bend(p(arm[0]), p(arm[1]), p(arm[2]));
      out->deg[0 + side].push_back(hip);
      out->deg[2 + side].push_back(knee);
      out->deg[4 + side].push_back(elbow);
    }
  }
  return Status::Ok();
}

// The truth's value at time t (nearest frame), NaN beyond its ends.
double AtTime(const JointAngles& a, int k, double t) {
  const long f = std::lround(t * a.rate);
  if (f < 0 || f >= static_cast<long>(a.deg[k].size())) return kNaN;
  return a.deg[k][f];
}

std::string AngleSection(Page* page, const JointAngles& solved, const JointAngles* truth) {
  std::string h;
  const char* titles[3] = {"Hip flexion (sagittal, + = thigh forward)", "Knee flexion (0 = straight)",
                           "Elbow flexion (0 = straight)"};
  double rms[JointAngles::kCount];
  for (int g = 0; g < 3; ++g) {
    LineChart c;
    c.title = std::string(titles[g]) + (truth ? ", solved against truth" : "");
    c.x_label = "time (s)";
    c.y_label = "degrees";
    c.height = 200;
    for (int side = 0; side < 2; ++side) {
      const int k = 2 * g + side;
      LineSeries s{std::string(side ? "right" : "left") + " solved", {}, {}, side ? "#ff7f0e" : "#1f77b4"};
      LineSeries ts{std::string(side ? "right" : "left") + " truth", {}, {}, side ? "#8c3a00" : "#0b3a6a", true};
      double s2 = 0;
      int n = 0;
      for (size_t f = 0; f < solved.deg[k].size(); ++f) {
        const double t = f / solved.rate;
        s.x.push_back(t);
        s.y.push_back(solved.deg[k][f]);
        if (truth) {
          const double v = AtTime(*truth, k, t);
          ts.x.push_back(t);
          ts.y.push_back(v);
          if (std::isfinite(v) && std::isfinite(solved.deg[k][f]))
            s2 += (v - solved.deg[k][f]) * (v - solved.deg[k][f]), ++n;
        }
      }
      rms[k] = n ? std::sqrt(s2 / n) : kNaN;
      c.series.push_back(std::move(s));
      if (truth) c.series.push_back(std::move(ts));
    }
    h += page->Chart(RenderLineChart(c));
  }
  if (truth) {
    h += "<table><tr><th>joint</th><th>RMS solved - truth</th><th>unit</th></tr>\n";
    for (int k = 0; k < JointAngles::kCount; ++k)
      h += "<tr>" + Cell(JointAngles::kNames[k]) +
           FigureCell(std::string("angles.") + JointAngles::kNames[k] + ".rms_deg", rms[k], 2) + Cell("degrees") +
           "</tr>\n";
    h += "</table>\n";
  } else {
    h += "<p class=\"na\">not available: truth angles (the take has no truth/motion.glb)</p>\n";
  }
  return h;
}

// ---- feet --------------------------------------------------------------------

struct FootTrack {
  std::vector<double> height_mm[2];  // lowest foot joint above y = 0, per frame
  std::vector<double> skate_mm[2];   // during contacts: ankle distance from the contact's first frame; NaN outside
  double max_skate_mm = 0, min_height_mm = 1e300;
  std::vector<std::pair<int, std::pair<int, int>>> contacts;  // foot, first, last
};

Status ComputeFeet(const Animation& anim, const Json& retarget, FootTrack* out) {
  const std::vector<BodyRole> roles = ClassifyJoints(anim.skeleton);
  int foot[2] = {FindRole(roles, BodyRole::kFootL), FindRole(roles, BodyRole::kFootR)};
  if (foot[0] < 0 || foot[1] < 0) return Status::Error("the rig has no recognisable feet");
  std::vector<int> points[2];
  for (int side = 0; side < 2; ++side)
    for (int j = 0; j < anim.skeleton.num_joints(); ++j)
      for (int a = j; a >= 0; a = anim.skeleton.joints[a].parent)
        if (a == foot[side]) {
          points[side].push_back(j);
          break;
        }
  const int nf = anim.motion.num_frames;
  std::vector<std::vector<Eigen::Vector3d>> ankle(2, std::vector<Eigen::Vector3d>(nf));
  std::vector<Rigid3d> w;
  const GroundSurface floor = GroundSurface::Plane();  // the retarget's default floor (app/retarget.cpp)
  for (int f = 0; f < nf; ++f) {
    ForwardKinematics(anim.skeleton, anim.motion, f, &w);
    for (int side = 0; side < 2; ++side) {
      double lo = 1e300;
      for (int j : points[side]) lo = std::min(lo, floor.HeightAbove(w[j].translation));
      out->height_mm[side].push_back(1000 * lo);
      out->min_height_mm = std::min(out->min_height_mm, 1000 * lo);
      ankle[side][f] = w[foot[side]].translation;
    }
  }
  for (int side = 0; side < 2; ++side) out->skate_mm[side].assign(nf, kNaN);
  if (retarget.contains("contacts") && retarget["contacts"].is_array())
    for (const Json& c : retarget["contacts"]) {
      if (!c.is_object()) continue;
      const int side = StringField(c, "foot") == "right" ? 1 : 0;
      const double first = NumberField(c, "first_frame", -1), last = NumberField(c, "last_frame", -1);
      if (!(first >= 0 && last >= first && last < nf)) continue;
      const int a = static_cast<int>(first), b = static_cast<int>(last);
      out->contacts.push_back({side, {a, b}});
      for (int f = a; f <= b; ++f) {
        const double d = 1000 * (ankle[side][f] - ankle[side][a]).norm();
        out->skate_mm[side][f] = d;
        out->max_skate_mm = std::max(out->max_skate_mm, d);
      }
    }
  return Status::Ok();
}

std::string FeetSection(Page* page, const FootTrack& ft, const Json& retarget, double rate) {
  LineChart heights;
  heights.title = "Retargeted feet: lowest foot joint above the floor (shaded: the retarget's contacts)";
  heights.x_label = "time (s)";
  heights.y_label = "mm";
  LineChart skate;
  skate.title = "Skate during contacts: ankle drift from the contact's first frame";
  skate.x_label = "time (s)";
  skate.y_label = "mm";
  skate.hline = 3.0;
  skate.hline_label = "budget 3 mm";
  for (int side = 0; side < 2; ++side) {
    const std::string col = side ? "#ff7f0e" : "#1f77b4";
    LineSeries h{side ? "right" : "left", {}, {}, col}, s{side ? "right" : "left", {}, {}, col};
    for (size_t f = 0; f < ft.height_mm[side].size(); ++f) {
      h.x.push_back(f / rate), h.y.push_back(ft.height_mm[side][f]);
      s.x.push_back(f / rate), s.y.push_back(ft.skate_mm[side][f]);
    }
    heights.series.push_back(std::move(h));
    skate.series.push_back(std::move(s));
  }
  for (const auto& [side, span] : ft.contacts) {
    heights.bands.push_back({span.first / rate, span.second / rate});
    heights.band_colors.push_back(side ? "#ff7f0e" : "#1f77b4");
  }
  skate.y_min = 0;
  std::string h =
      "<table><tr><th>figure</th><th>this report (FK of retargeted.glb)</th><th>retarget's "
      "entry</th><th>unit</th></tr>\n";
  h += "<tr>" + Cell("max skate over the contacts") + FigureCell("feet.max_skate_mm", ft.max_skate_mm, 3) +
       FigureCell("retarget.max_skate_mm", Number(&retarget, "max_skate_mm"), 3) + Cell("mm") + "</tr>\n";
  h += "<tr>" + Cell("lowest foot joint (negative: below the floor)") +
       FigureCell("feet.min_height_mm", ft.min_height_mm, 2) +
       FigureCell("retarget.max_penetration_mm", Number(&retarget, "max_penetration_mm"), 3) + Cell("mm") + "</tr>\n";
  h += "<tr>" + Cell("contacts") + FigureCell("feet.contacts", static_cast<double>(ft.contacts.size()), 0) + Cell("") +
       Cell("") + "</tr>\n</table>\n";
  h += "<p class=\"note\">Heights are of the foot joints (inside the foot, above the sole), so a planted foot "
       "reads its joints' own height, not 0.</p>\n";
  h += page->Chart(RenderLineChart(heights));
  h += page->Chart(RenderLineChart(skate));
  return h;
}

// ---- stills ------------------------------------------------------------------

std::string Base64(const std::vector<uint8_t>& bytes) {
  static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  for (size_t i = 0; i < bytes.size(); i += 3) {
    const uint32_t n = (uint32_t{bytes[i]} << 16) | (i + 1 < bytes.size() ? uint32_t{bytes[i + 1]} << 8 : 0) |
                       (i + 2 < bytes.size() ? uint32_t{bytes[i + 2]} : 0);
    out += k[(n >> 18) & 63];
    out += k[(n >> 12) & 63];
    out += i + 1 < bytes.size() ? k[(n >> 6) & 63] : '=';
    out += i + 2 < bytes.size() ? k[n & 63] : '=';
  }
  return out;
}

// The retargeted clip in the torus scene at `count` times spread over it, as
// PNG bytes: `mocap play`'s defaults (ring wrap, torus-floor foot IK, orbit
// or POV camera, or the follow camera by default).
Status RenderStills(const Animation& anim, const ReportHtmlOptions& o, std::vector<std::vector<uint8_t>>* pngs,
                    std::vector<double>* times) {
  TorusPlayerOptions po;
  po.width = o.still_width;
  po.height = o.still_height;
  if (!ParseTorusCamera(o.still_camera, &po.camera)) return Status::Error("stills: unknown camera " + o.still_camera);
  po.jump.enabled = false;
  const double duration = std::max(0.0, anim.motion.duration());
  if (po.camera == TorusCameraKind::kOrbit) {
    // The orbit camera laps the ring once per 16 s (OrbitPath's default),
    // looking ahead along it: start the clip so that, mid-clip, the character
    // stands ahead of the camera, in view (the character's path keeps its
    // length; only where it starts on the ring changes).
    constexpr double kOrbitPeriod = 16.0, kAhead = 0.5;  // s, rad of ring angle
    po.character_u0 = 2 * M_PI * (0.5 * duration) / kOrbitPeriod + kAhead;
    po.hfov = 1.9;  // rad: wide enough for the whole figure from the camera's height
  }
  std::string why;
  if (!po.IsValid(&why)) return Status::Error("stills: " + why);
  Motion wrapped = anim.motion;
  MOCAP_RETURN_IF_ERROR(WrapMotionOntoRing(po.scene.torus, po.character_u0, &wrapped, 0.0));
  RetargetOptions ro;
  ro.ground = po.scene.torus.Ground();
  Motion played;
  MOCAP_RETURN_IF_ERROR(RetargetMotion(anim.skeleton, wrapped, anim.skeleton, ro, &played));
  std::unique_ptr<GlContext> context;
  MOCAP_RETURN_IF_ERROR(GlContext::Create(16, 16, &context));
  Status st;
  {
    TorusPlayer player;
    std::vector<SkinnedMesh> meshes;  // as `mocap play` draws them
    st = CharacterMeshes(anim, &meshes);
    if (st.ok()) st = player.Create(po, anim.skeleton, played, meshes);
    std::vector<unsigned char> rgba(static_cast<size_t>(po.width) * po.height * 4);
    for (int i = 0; i < o.stills && st.ok(); ++i) {
      const double t = duration * (i + 0.5) / o.stills;
      if (t > player.time()) player.Advance(t - player.time());
      st = player.Render(rgba.data(), rgba.size());
      if (!st.ok()) break;
      cv::Mat image(po.height, po.width, CV_8UC4, rgba.data()), bgr;
      std::vector<uint8_t> png;
      try {
        cv::cvtColor(image, bgr, cv::COLOR_RGBA2BGR);
        if (!cv::imencode(".png", bgr, png)) st = Status::Error("stills: PNG encoding failed");
      } catch (const cv::Exception& e) {
        st = Status::Error(std::string("stills: OpenCV: ") + e.what());
      }
      pngs->push_back(std::move(png));
      times->push_back(player.time());
    }
  }
  context.reset();
  return st;
}

// ---- stages ------------------------------------------------------------------

// `mocap label`'s entry: what came in and what was labelled, the samples each
// marker got (a bar per marker), the identity decisions, and the runs of
// lowest confidence. Every figure is read from the entry.
std::string LabelSection(Page* page, const Json& label) {
  std::string h = "<table><tr><th>figure</th><th>value</th></tr>\n";
  const auto row = [&](const std::string& name, const char* key, int digits, double scale = 1.0) {
    h += "<tr>" + Cell(name) + FigureCell(std::string("label.") + key, scale * Number(&label, key), digits) + "</tr>\n";
  };
  row("frames", "frames", 0);
  row("input columns", "columns_in", 0);
  row("tracklets", "tracklets", 0);
  row("tracklets labelled", "tracklets_labelled", 0);
  row("samples in", "samples_in", 0);
  row("samples labelled", "samples_labelled", 0);
  row("samples labelled, %", "labelled_fraction", 2, 100.0);
  row("start frame", "start_frame", 0);
  row("labels at the start", "start_labels", 0);
  row("columns split at a jump", "jump_splits", 0);
  row("columns split by the check", "verify_splits", 0);
  row("input columns left unlabelled", "leftover_columns", 0);
  h += "</table>\n<p>marker set: " + XmlEscape(String(&label, "marker_set")) + "; source " +
       XmlEscape(String(&label, "source")) + "</p>\n";
  if (label.contains("per_marker") && label["per_marker"].is_array() && !label["per_marker"].empty()) {
    BarChart bars;
    bars.title = "samples labelled per marker";
    bars.y_label = "samples";
    bars.width = 900;
    LineSeries series{"samples", {}, {}, "#1f77b4"};
    for (const Json& m : label["per_marker"]) {
      if (!m.is_object()) continue;
      bars.categories.push_back(String(&m, "label"));
      series.y.push_back(Number(&m, "samples"));
    }
    bars.series.push_back(std::move(series));
    bars.hline = Number(&label, "frames");
    bars.hline_label = "frames in the take";
    h += page->Chart(RenderBarChart(bars));
  }
  if (label.contains("decisions") && label["decisions"].is_array() && !label["decisions"].empty()) {
    constexpr size_t kMaxRows = 40;
    h += "<h3>identity decisions</h3><table><tr><th>what</th><th>label</th><th>column</th><th>frames</th></tr>\n";
    size_t shown = 0;
    for (const Json& d : label["decisions"]) {
      if (!d.is_object() || shown == kMaxRows) continue;
      ++shown;
      h += "<tr>" + Cell(String(&d, "what")) + Cell(String(&d, "label")) + Cell(String(&d, "column")) +
           Cell(Fmt(Number(&d, "first_frame"), 0) + "-" + Fmt(Number(&d, "last_frame"), 0), "num") + "</tr>\n";
    }
    h += "</table>\n";
    if (label["decisions"].size() > shown)
      h += "<p>" + std::to_string(label["decisions"].size() - shown) + " more in report.json</p>\n";
  }
  if (label.contains("runs") && label["runs"].is_array()) {
    // The ten labelled runs of lowest confidence, longest first among equals.
    std::vector<const Json*> runs;
    for (const Json& r : label["runs"])
      if (r.is_object() && std::isfinite(Number(&r, "confidence"))) runs.push_back(&r);
    std::stable_sort(runs.begin(), runs.end(),
                     [](const Json* a, const Json* b) { return Number(a, "confidence") < Number(b, "confidence"); });
    if (runs.size() > 10) runs.resize(10);
    if (!runs.empty()) {
      h += "<h3>least confident runs</h3><table><tr><th>column</th><th>label</th><th>frames</th>"
           "<th>confidence</th></tr>\n";
      for (const Json* r : runs)
        h += "<tr>" + Cell(String(r, "column")) + Cell(String(r, "label")) +
             Cell(Fmt(Number(r, "first_frame"), 0) + "-" + Fmt(Number(r, "last_frame"), 0), "num") +
             Cell(Fmt(Number(r, "confidence"), 3), "num") + "</tr>\n";
      h += "</table>\n";
    }
  }
  return h;
}

std::string StagesSection(const Json& report) {
  std::string h;
  for (const Json& s : report["stages"]) {
    if (!s.is_object()) continue;
    h += "<details><summary>" + XmlEscape(StringField(s, "stage", "?")) + ": " +
         XmlEscape(s.contains("status") && s["status"].is_string() ? s["status"].get<std::string>() : "?") +
         "</summary><table>\n";
    for (auto it = s.begin(); it != s.end(); ++it) {
      const Json& v = it.value();
      std::string text;
      if (v.is_number_float()) {
        text = Fmt(v.get<double>(), 4);
      } else if (v.is_number() || v.is_boolean()) {
        text = v.dump();
      } else if (v.is_string()) {
        text = v.get<std::string>();
      } else if (v.is_array()) {
        text = "[" + std::to_string(v.size()) + " entries]";
      } else if (v.is_object()) {
        text = "{" + std::to_string(v.size()) + " fields}";
      } else {
        text = "null";
      }
      h += "<tr>" + Cell(it.key()) + Cell(text) + "</tr>\n";
    }
    h += "</table></details>\n";
  }
  return h;
}

constexpr const char* kStyle =
    "body{font-family:sans-serif;margin:24px;max-width:1000px;color:#222}"
    "h1{font-size:22px}h2{font-size:17px;border-bottom:1px solid #ccc;padding-bottom:3px;margin-top:28px}"
    "table{border-collapse:collapse;margin:8px 0}td,th{border:1px solid #ccc;padding:2px 8px;font-size:13px;"
    "text-align:left}td.num{text-align:right;font-variant-numeric:tabular-nums}"
    "td.pass{background:#d8f0d8;font-weight:bold}td.fail{background:#f6d0d0;font-weight:bold}"
    "td.info{color:#666}p.na{color:#8a5a00;background:#fff4dc;padding:4px 8px}p.note{color:#555;font-size:12px}"
    ".chart{margin:8px 0}.stills figure{display:inline-block;margin:0 6px 6px 0}.stills img{border:1px solid "
    "#999;display:block}"
    ".verdict-pass{color:#1a7a1a}.verdict-fail{color:#b01010}";

Status LoadReport(const std::string& path, Json* report) {
  std::string text;
  MOCAP_RETURN_IF_ERROR(ReadFileText(path, &text, uint64_t{256} << 20));
  *report = Json::parse(text, nullptr, false);
  if (report->is_discarded())
    return FileError(path, "", "not JSON (truncated or malformed); expected a mocap report {\"stages\": [...]}");
  if (!report->is_object() || !report->contains("stages") || !(*report)["stages"].is_array())
    return FileError(path, "", "not a mocap report (expected {\"stages\": [...]})");
  for (size_t i = 0; i < (*report)["stages"].size(); ++i) {
    const Json& s = (*report)["stages"][i];
    if (!s.is_object() || !s.contains("stage") || !s["stage"].is_string())
      return FileError(path, "stages[" + std::to_string(i) + "]", "an entry without a \"stage\" name");
  }
  return Status::Ok();
}

}  // namespace

bool ReportHtmlOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& why) {
    if (error) *error = why;
    return false;
  };
  if (out_dir.empty()) return fail("out_dir is empty");
  if (stills < 0 || stills > 12) return fail("stills must be in [0, 12]");
  if (still_width < 16 || still_width > 1920 || still_height < 16 || still_height > 1080)
    return fail("still size must be within 16x16 .. 1920x1080");
  TorusCameraKind kind;
  if (!ParseTorusCamera(still_camera, &kind)) return fail("still_camera must be follow, orbit or pov");
  if (max_heatmap_columns < 10 || max_heatmap_columns > 10000)
    return fail("max_heatmap_columns must be in [10, 10000]");
  return true;
}

std::string ReportHtmlSummary::OneLine() const {
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "report.html: %d sections (%d not available), %d charts, %d stills, gates %d passed %d failed, "
                "truth %s, %.2f s -> %s",
                sections, sections_not_available, charts, stills, gates_passed, gates_failed, truth ? "yes" : "no",
                seconds, path.c_str());
  return buf;
}

Status WriteReportHtml(const ReportHtmlOptions& o, ReportHtmlSummary* summary_out) {
  const auto t0 = std::chrono::steady_clock::now();
  ReportHtmlSummary local;
  ReportHtmlSummary& sum = summary_out ? *summary_out : local;
  sum = ReportHtmlSummary{};
  std::string why;
  if (!o.IsValid(&why)) return Status::Error("report: " + why);
  std::error_code ec;
  if (!fs::is_directory(o.out_dir, ec)) return FileError(o.out_dir, "", "no such output folder");
  const std::string report_path = (fs::path(o.out_dir) / "report.json").string();
  if (!fs::is_regular_file(report_path, ec))
    return FileError(report_path, "", "no report.json here (run `mocap run` first)");
  Json report;
  MOCAP_RETURN_IF_ERROR(LoadReport(report_path, &report));
  sum.path = o.out_file.empty() ? (fs::path(o.out_dir) / "report.html").string() : o.out_file;

  const Json *calibrate = FindStage(report, "calibrate"), *track = FindStage(report, "track"),
             *solve = FindStage(report, "solve"), *retarget = FindStage(report, "retarget"),
             *run = FindStage(report, "run"), *label = FindStage(report, "label");
  std::string take = o.take_dir;
  if (take.empty()) {
    const std::string source = String(track, "source");
    if (!source.empty() && fs::path(source).filename() == "videos") take = fs::path(source).parent_path().string();
    if (take.empty()) take = String(run, "take");
  }
  const std::string truth_dir = take.empty() ? "" : (fs::path(take) / "truth").string();
  const bool has_truth = !truth_dir.empty() && fs::is_directory(truth_dir, ec);

  Page page{"", &sum};
  std::vector<GateRow> gates;

  // Cameras.
  {
    std::string h;
    BarChart bars;
    bars.title = "Per-camera reprojection RMS";
    bars.y_label = "px";
    std::vector<std::string> names;
    auto add = [&](const Json* entry, const std::string& series, const std::string& color) {
      if (!entry || !entry->contains("per_camera") || !(*entry)["per_camera"].is_array()) return false;
      LineSeries s{series, {}, {}, color};
      for (const Json& c : (*entry)["per_camera"]) {
        if (!c.is_object()) continue;
        const std::string name = StringField(c, "name", "?");
        auto it = std::find(names.begin(), names.end(), name);
        const size_t k = it - names.begin();
        if (it == names.end()) names.push_back(name);
        if (s.y.size() <= k) s.y.resize(k + 1, kNaN);
        s.y[k] = NumberField(c, "rms_px", NumberField(c, "reprojection_rms_px", kNaN));
      }
      bars.series.push_back(std::move(s));
      return true;
    };
    const bool have_cal = add(calibrate, "calibration (board corners)", "#9467bd");
    const bool have_track = add(track, "track (marker blobs)", "#2ca02c");
    for (LineSeries& s : bars.series) s.y.resize(names.size(), kNaN);
    bars.categories = names;
    if (have_cal) {
      bars.hline = Number(calibrate, "max_rms_px");
      bars.hline_label = "calibration gate " + Fmt(bars.hline) + " px";
    }
    if (have_cal || have_track) {
      h += page.Chart(RenderBarChart(bars));
      h += "<table><tr><th>camera</th>";
      for (const LineSeries& s : bars.series) h += "<th>" + XmlEscape(s.name) + ", px</th>";
      h += "</tr>\n";
      for (size_t i = 0; i < names.size(); ++i) {
        h += "<tr>" + Cell(names[i]);
        for (size_t k = 0; k < bars.series.size(); ++k)
          h += FigureCell(
              "cameras." + std::string(k == 0 && have_cal ? "calibration." : "track.") + names[i] + ".rms_px",
              bars.series[k].y[i], 3);
        h += "</tr>\n";
      }
      h += "</table>\n";
      if (have_cal) h += CoverageTable(*calibrate);
      if (!have_cal)
        h += "<p class=\"na\">not available: calibration reprojection (no calibrate entry: the take's "
             "cameras.yaml was used as given)</p>\n";
      page.Section("cameras", "Cameras", h);
    } else {
      page.NotAvailable("cameras", "Cameras", "no calibrate or track entry with per-camera figures");
    }
    if (calibrate) {
      double worst = kNaN;
      if (calibrate->contains("per_camera") && (*calibrate)["per_camera"].is_array())
        for (const Json& c : (*calibrate)["per_camera"])
          if (c.is_object() && c.contains("rms_px") && c["rms_px"].is_number())
            worst = std::isfinite(worst) ? std::max(worst, c["rms_px"].get<double>()) : c["rms_px"].get<double>();
      gates.push_back(Budget("calibrate", "worst camera reprojection RMS", "px", worst, Number(calibrate, "max_rms_px"),
                             "calibrate entry (max_rms_px)", "gate.calibrate.worst_rms_px"));
    } else {
      GateRow g;
      g.stage = "calibrate";
      g.figure = "worst camera reprojection RMS";
      g.note = "no calibrate stage (cameras.yaml came with the take)";
      gates.push_back(g);
    }
  }

  // Coverage and residuals (both need the markers).
  MarkerTrajectories markers;
  // The track's output, else (a solve run on its own, e.g. on a real C3D) the
  // markers the solve read.
  Status markers_status = Status::Error("no track, solve or label entry names a markers file");
  std::string markers_file = Resolve(track ? String(track, "markers_file") : "", o.out_dir);
  if (markers_file.empty()) markers_file = Resolve(solve ? String(solve, "markers_file") : "", o.out_dir);
  if (markers_file.empty()) markers_file = Resolve(label ? String(label, "markers_file") : "", o.out_dir);
  if (label) {
    page.Section("label", "Labelling", LabelSection(&page, *label));
    gates.push_back(StatusRow("label", label));
  }
  if (!markers_file.empty()) markers_status = ReadMarkerFile(markers_file, &markers);
  gates.push_back(StatusRow("track", track));
  if (markers_status.ok())
    page.Section("coverage", "Marker coverage and gaps", CoverageSection(&page, markers, track, o.max_heatmap_columns));
  else
    page.NotAvailable("coverage", "Marker coverage and gaps", markers_status.message());

  Animation solved;
  Status solved_status = Status::Error("no solve entry in report.json");
  if (solve) {
    const std::string solved_file = Resolve(String(solve, "output"), o.out_dir);
    solved_status = solved_file.empty() ? Status::Error("the solve entry names no output")
                                        : ReadAnimationFile(solved_file, &solved);
  }
  {
    Status st = solved_status.ok() ? markers_status : solved_status;
    Residuals res;
    if (st.ok()) {
      Skeleton skeleton;
      MarkerSet set;
      const std::string subject_file = Resolve(String(solve, "subject_file"), o.out_dir);
      if (!subject_file.empty()) {
        st = ReadSubjectFile(subject_file, &skeleton, &set);
      } else {
        st = LoadBuiltinSkeleton(&skeleton);
        if (st.ok()) st = LoadBuiltinMarkerSet(skeleton, &set);
      }
      if (st.ok()) st = ComputeResiduals(solved, set, markers, &res);
    }
    if (st.ok())
      page.Section("residuals", "Solve residuals",
                   ResidualSection(&page, res, solve, markers.frame_rate, o.max_heatmap_columns));
    else
      page.NotAvailable("residuals", "Solve residuals", st.message());
    EntryGates("solve", solve, &gates);
  }

  // Joint angles.
  if (solved_status.ok()) {
    JointAngles angles, truth_angles;
    Status st = ComputeJointAngles(solved, &angles);
    bool truth_ok = false;
    std::string truth_why;
    if (st.ok() && has_truth) {
      Animation truth;
      Status ts = ReadAnimationFile((fs::path(truth_dir) / "motion.glb").string(), &truth);
      if (ts.ok()) ts = ComputeJointAngles(truth, &truth_angles);
      truth_ok = ts.ok();
      truth_why = ts.message();
    }
    if (st.ok()) {
      std::string h = AngleSection(&page, angles, truth_ok ? &truth_angles : nullptr);
      if (has_truth && !truth_ok) h += "<p class=\"na\">not available: truth: " + XmlEscape(truth_why) + "</p>\n";
      page.Section("angles", "Joint angles", h);
      if (truth_ok) sum.truth = true;
    } else {
      page.NotAvailable("angles", "Joint angles", st.message());
    }
  } else {
    page.NotAvailable("angles", "Joint angles", solved_status.message());
  }

  // Markers against the truth (synthetic takes).
  if (has_truth && markers_status.ok()) {
    MarkerTrajectories truth;
    Status ts = ReadMarkerFile((fs::path(truth_dir) / "markers.c3d").string(), &truth);
    double s2 = 0, worst = 0;
    long n = 0;
    int far = 0;  // samples more than 50 mm off: mislabelled or swapped
    if (ts.ok())
      for (int m = 0; m < markers.num_markers(); ++m) {
        const int k = truth.Find(markers.labels[m]);
        if (k < 0) continue;
        for (int f = 0; f < markers.num_frames && f < truth.num_frames; ++f) {
          if (!markers.valid(f, m) || !truth.valid(f, k)) continue;
          const double e = 1000 * (markers.position(f, m) - truth.position(f, k)).norm();
          s2 += e * e, worst = std::max(worst, e), ++n, far += e > 50;
        }
      }
    if (ts.ok() && n > 0) {
      sum.truth = true;
      const std::string info = "information (no budget)";
      gates.push_back(Budget("track vs truth", "marker RMS (tracked - truth/markers.c3d)", "mm", std::sqrt(s2 / n),
                             kNaN, info, "truth.marker_rms_mm"));
      gates.push_back(Budget("track vs truth", "worst marker sample", "mm", worst, kNaN, info, "truth.marker_max_mm"));
      gates.push_back(
          Budget("track vs truth", "samples > 50 mm off (mislabelled)", "count", far, kNaN, info, "truth.samples_far"));
    }
  }

  // Feet.
  Animation retargeted;
  Status retargeted_status = Status::Error("no retarget entry in report.json");
  if (retarget) {
    const std::string file = Resolve(String(retarget, "output"), o.out_dir);
    retargeted_status =
        file.empty() ? Status::Error("the retarget entry names no output") : ReadAnimationFile(file, &retargeted);
  }
  {
    FootTrack ft;
    Status st = retargeted_status;
    if (st.ok()) st = ComputeFeet(retargeted, *retarget, &ft);
    if (st.ok())
      page.Section("feet", "Foot contacts and skate", FeetSection(&page, ft, *retarget, retargeted.motion.frame_rate));
    else
      page.NotAvailable("feet", "Foot contacts and skate", st.message());
    gates.push_back(Budget("retarget", "max skate", "mm", Number(retarget, "max_skate_mm"), 3.0,
                           "app/retarget.cpp gate (not in the entry)", "gate.retarget.max_skate_mm"));
    gates.push_back(Budget("retarget", "max penetration", "mm", Number(retarget, "max_penetration_mm"), 1.0,
                           "app/retarget.cpp gate (not in the entry)", "gate.retarget.max_penetration_mm"));
    if (!retarget) gates.back().note = gates[gates.size() - 2].note = "no retarget entry in report.json";
  }

  // Stills.
  if (o.stills == 0) {
    page.NotAvailable("stills", "Torus playback stills", "stills were not asked for (stills = 0)");
  } else if (!retargeted_status.ok()) {
    page.NotAvailable("stills", "Torus playback stills", retargeted_status.message());
  } else {
    std::vector<std::vector<uint8_t>> pngs;
    std::vector<double> times;
    const Status st = RenderStills(retargeted, o, &pngs, &times);
    if (st.ok()) {
      std::string h = "<div class=\"stills\">";
      for (size_t i = 0; i < pngs.size(); ++i) {
        h += "<figure><img width=\"" + std::to_string(o.still_width) + "\" height=\"" + std::to_string(o.still_height) +
             "\" alt=\"torus still at " + Fmt(times[i], 2) + " s\" src=\"data:image/png;base64," + Base64(pngs[i]) +
             "\"><figcaption>t = " + Fmt(times[i], 2) + " s</figcaption></figure>";
        ++sum.stills;
      }
      h += "</div>\n<p class=\"note\">The retargeted motion wrapped onto the torus ring with the floor's foot IK, "
           "as `mocap play` does (" +
           o.still_camera + " camera; no jump).</p>\n";
      page.Section("stills", "Torus playback stills", h);
    } else {
      page.NotAvailable("stills", "Torus playback stills", st.message());
    }
  }

  gates.push_back(StatusRow("run", run));
  // The gate table goes first on the page; it is built last because the
  // sections above add its rows.
  std::string gate_html = GateTable(gates, &sum);
  ++sum.sections;

  page.Section("stages", "Stage entries (report.json)", StagesSection(report));

  const bool all_pass = sum.gates_failed == 0;
  std::string html =
      "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>mocap report: " + XmlEscape(o.out_dir) +
      "</title><link rel=\"icon\" href=\"data:,\"><style>" + kStyle + "</style></head><body>\n";
  html += "<h1>mocap report</h1>\n<p>Output folder: <code>" + XmlEscape(o.out_dir) + "</code>; take: <code>" +
          XmlEscape(take.empty() ? "unknown" : take) + "</code>; truth: " +
          (sum.truth   ? "yes (synthetic take)"
           : has_truth ? "folder found, unreadable"
                       : "none") +
          ".</p>\n";
  html += "<p class=\"" + std::string(all_pass ? "verdict-pass" : "verdict-fail") + "\"><b>" +
          std::to_string(sum.gates_passed) + " gates passed, " + std::to_string(sum.gates_failed) +
          " failed.</b></p>\n";
  html += "<section id=\"gates\"><h2>Error budgets</h2>\n" + gate_html + "</section>\n";
  html += page.body;
  html += "</body></html>\n";
  MOCAP_RETURN_IF_ERROR(WriteFileAtomic(sum.path, html));
  sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return Status::Ok();
}

void RegisterReport(CLI::App& app, int* exit_code) {
  auto* cmd = app.add_subcommand(
      "report", "Write DIR/report.html: the quality report of a `mocap run` output folder (self-contained, offline)");
  auto o = std::make_shared<ReportHtmlOptions>();
  cmd->add_option("DIR", o->out_dir, "Output folder of `mocap run` (holds report.json)")->required();
  cmd->add_option("--take", o->take_dir, "Take folder, for its truth/ (default: found from report.json)");
  cmd->add_option("--out", o->out_file, "HTML file to write (default DIR/report.html; written atomically)");
  cmd->add_option("--stills", o->stills, "Torus playback stills to embed (default 3, 0 = none)");
  cmd->add_option("--still-camera", o->still_camera,
                  "follow (third person), orbit or pov (the character's view); default follow");
  cmd->callback([o, exit_code]() {
    ReportHtmlSummary summary;
    if (Status st = WriteReportHtml(*o, &summary); !st.ok()) {
      *exit_code = ReportError(st.message());
      return;
    }
    std::cout << summary.OneLine() << "\n";
    *exit_code = 0;
  });
}

}  // namespace mocap::app
