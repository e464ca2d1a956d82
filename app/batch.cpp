// `mocap batch SESSION --to RIG.glb --out DIR [--jobs N] [--profile local|slurm|FOLDER] [--dry-run]
//  [--seconds S] [--size WxH]`: every take of a session folder through the
// pipeline on Snakemake, then a summary of the session (DIR/summary.csv and
// DIR/summary.html).
//
// The session (documented in app/workflow/README.md):
//   SESSION/<take>/            a take folder (CONTRACT.md) is any sub-folder with videos/
//   SESSION/session.json       optional: {"subjects": [{"name": "S01", "static": "S01_static",
//                              "takes": ["S01_walk", ...]}, ...]}
//   SESSION/cameras.yaml or SESSION/calibration/camNN.*   optional session-wide camera calibration
// Without session.json a take whose name contains "static" is a static trial;
// its subject is the part of the name before "static" ("S01_static" -> "S01"),
// and the motion takes named "S01..." use it; a static trial with no prefix
// serves every take no prefixed one claims. Static trials run first (track and
// solve with subject calibration, writing DIR/<static>/subject.json); their
// subjects' motion takes solve with that subject file. Cameras per take: the
// take's cameras.yaml, else its calibration/ footage (calibrated into
// DIR/<take>/cameras.yaml), else the session's cameras.yaml, else the session's
// calibration/ footage (calibrated once into DIR/_session/cameras.yaml).
//
// This command discovers the takes, writes DIR/batch/config.json and runs the
// shipped workflow (app/workflow/Snakefile) with snakemake as a child process
// (argument vector, no shell), with --keep-going so a bad take fails alone:
// Snakemake gives the parallelism, incremental reruns (nothing is redone when
// up to date), resuming after a failure and per-stage logs (DIR/logs/<take>/).
// Exit: 0 every take passed; 1 some take failed (the summary says which and
// why); 2 bad input (no such session, no takes, no snakemake, a workflow error).
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "app/commands.h"
#include "app/json_fields.h"
#include "data/io.h"
#include "data/model_files.h"

extern char** environ;

namespace mocap::app {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;

struct BatchArgs {
  std::string session, rig, out, profile = "local", size = "640x360";
  int jobs = 0;        // 0: every core
  double seconds = 0;  // play: 0 = the whole motion
  bool dry_run = false;
};

struct Take {
  std::string name;
  std::string folder;  // absolute SESSION/<take>
  bool is_static = false;
  std::string static_take;               // the static trial whose subject this take solves with; "" = none
  std::string cameras;                   // absolute, or relative to DIR when a rule makes it
  std::vector<std::string> calibration;  // inputs of the take's calibrate rule
  std::vector<std::string> inputs;       // footage files (track reruns when one changes)
  std::string preflight_error;           // set: the take cannot run at all; not given to snakemake
};

// The pipeline stages of one take in order, each with the file it must leave
// (relative to DIR) and its log.
struct StageFile {
  std::string stage, output, log;
};

bool ValidTakeName(const std::string& n) {
  static const std::regex re("[A-Za-z0-9][A-Za-z0-9._-]*");
  return std::regex_match(n, re) && n != "logs" && n != "batch";
}

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// Regular files under `dir`, recursively, sorted (so the config is stable).
std::vector<std::string> FilesUnder(const fs::path& dir) {
  std::vector<std::string> files;
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(dir, ec); !ec && it != fs::recursive_directory_iterator();
       it.increment(ec))
    if (it->is_regular_file(ec)) files.push_back(it->path().string());
  std::sort(files.begin(), files.end());
  return files;
}

// "S01_static" -> "s01"; "static" -> "".
std::string StaticPrefix(const std::string& name) {
  std::string prefix = Lower(name).substr(0, Lower(name).find("static"));
  while (!prefix.empty() && (prefix.back() == '_' || prefix.back() == '-' || prefix.back() == '.')) prefix.pop_back();
  return prefix;
}

// Subjects from SESSION/session.json: sets is_static / static_take.
Status ReadSessionJson(const std::string& path, std::map<std::string, Take>* takes) {
  std::string text;
  MOCAP_RETURN_IF_ERROR(ReadFileText(path, &text, uint64_t{16} << 20));
  const Json j = Json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return FileError(path, "", "not a JSON object");
  if (!j.contains("subjects") || !j["subjects"].is_array())
    return FileError(path, "subjects", "missing or not an array ({\"subjects\": [{\"name\", \"static\", \"takes\"}]})");
  const Json& subjects = j["subjects"];
  for (size_t i = 0; i < subjects.size(); ++i) {
    const std::string where = "subjects[" + std::to_string(i) + "]";
    const Json& s = subjects[i];
    if (!s.is_object()) return FileError(path, where, "not an object");
    std::string static_take;
    if (s.contains("static")) {
      if (!s["static"].is_string()) return FileError(path, where + ".static", "not a string");
      static_take = s["static"].get<std::string>();
      if (!takes->count(static_take))
        return FileError(path, where + ".static", "no take folder '" + static_take + "' (with videos/) in the session");
      (*takes)[static_take].is_static = true;
    }
    if (s.contains("takes") && !s["takes"].is_array()) return FileError(path, where + ".takes", "not an array");
    const Json list = s.value("takes", Json::array());
    for (size_t k = 0; k < list.size(); ++k) {
      const std::string at = where + ".takes[" + std::to_string(k) + "]";
      if (!list[k].is_string()) return FileError(path, at, "not a string");
      const std::string name = list[k].get<std::string>();
      if (!takes->count(name))
        return FileError(path, at, "no take folder '" + name + "' (with videos/) in the session");
      if (name == static_take) return FileError(path, at, "'" + name + "' is this subject's static trial");
      (*takes)[name].static_take = static_take;
    }
  }
  for (const auto& [name, t] : *takes)
    if (t.is_static && !t.static_take.empty())
      return FileError(path, "", "'" + name + "' is both a static trial and a motion take");
  return Status::Ok();
}

// Without session.json: names decide (see the file comment).
void AssignStaticsByName(std::map<std::string, Take>* takes) {
  std::vector<std::pair<std::string, std::string>> statics;  // (prefix, take)
  for (auto& [name, t] : *takes)
    if (Lower(name).find("static") != std::string::npos) {
      t.is_static = true;
      statics.emplace_back(StaticPrefix(name), name);
    }
  for (auto& [name, t] : *takes) {
    if (t.is_static) continue;
    size_t best = 0;
    bool found = false;
    for (const auto& [prefix, st] : statics) {
      const std::string lower = Lower(name);
      if (lower.compare(0, prefix.size(), prefix) != 0) continue;
      if (!found || prefix.size() > best) {
        best = prefix.size();
        t.static_take = st;
        found = true;
      }
    }
  }
}

Status DiscoverSession(const BatchArgs& a, std::map<std::string, Take>* takes, std::vector<std::string>* session_cal) {
  std::error_code ec;
  const fs::path session = fs::absolute(a.session, ec);
  if (!fs::is_directory(session, ec)) return Status::Error(a.session + ": no such session folder");
  for (auto it = fs::directory_iterator(session, ec); !ec && it != fs::directory_iterator(); it.increment(ec)) {
    if (!it->is_directory(ec) || !fs::is_directory(it->path() / "videos", ec)) continue;
    const std::string name = it->path().filename().string();
    if (!ValidTakeName(name))
      return FileError(it->path().string(), "",
                       "take names must be letters, digits, '.', '_', '-' (not starting with one of the last "
                       "three, and not 'logs' or 'batch'): rename the folder");
    Take t;
    t.name = name;
    t.folder = it->path().string();
    t.inputs = FilesUnder(it->path() / "videos");
    if (fs::is_regular_file(it->path() / "markerset.json", ec))
      t.inputs.push_back((it->path() / "markerset.json").string());
    (*takes)[name] = std::move(t);
  }
  if (ec) return Status::Error(a.session + ": cannot list the folder: " + ec.message());
  if (takes->empty()) return Status::Error(a.session + ": no takes (sub-folders with videos/) in the session");

  const std::string session_json = (session / "session.json").string();
  if (fs::exists(session_json, ec)) {
    MOCAP_RETURN_IF_ERROR(ReadSessionJson(session_json, takes));
  } else {
    AssignStaticsByName(takes);
  }

  // Cameras: the take's own, else the session's (see the file comment).
  std::string session_cameras;
  if (fs::is_regular_file(session / "cameras.yaml", ec)) {
    session_cameras = (session / "cameras.yaml").string();
  } else if (fs::is_directory(session / "calibration", ec)) {
    *session_cal = FilesUnder(session / "calibration");
    if (fs::is_regular_file(session / "board.json", ec)) session_cal->push_back((session / "board.json").string());
    session_cameras = "_session/cameras.yaml";
  }
  for (auto& [name, t] : *takes) {
    const fs::path folder(t.folder);
    if (fs::is_regular_file(folder / "cameras.yaml", ec)) {
      t.cameras = (folder / "cameras.yaml").string();
    } else if (fs::is_directory(folder / "calibration", ec)) {
      t.calibration = FilesUnder(folder / "calibration");
      if (fs::is_regular_file(folder / "board.json", ec)) t.calibration.push_back((folder / "board.json").string());
      t.cameras = name + "/cameras.yaml";
    } else if (!session_cameras.empty()) {
      t.cameras = session_cameras;
    } else {
      t.preflight_error = t.folder + ": no cameras.yaml and no calibration/ footage, in the take or the session";
    }
    if (t.preflight_error.empty() && t.inputs.empty()) t.preflight_error = t.folder + "/videos: no footage files";
  }
  // A motion take whose static trial cannot run cannot run either.
  for (auto& [name, t] : *takes)
    if (t.preflight_error.empty() && !t.static_take.empty() && !(*takes)[t.static_take].preflight_error.empty())
      t.preflight_error = "static trial " + t.static_take + " cannot run";
  return Status::Ok();
}

std::vector<StageFile> StagesOf(const Take& t) {
  std::vector<StageFile> s;
  const std::string d = t.name + "/", logs = "logs/" + t.name + "/";
  if (t.cameras == "_session/cameras.yaml")
    s.push_back({"calibrate (session)", t.cameras, "logs/_session/calibrate.log"});
  if (t.cameras == d + "cameras.yaml") s.push_back({"calibrate", t.cameras, logs + "calibrate.log"});
  s.push_back({"track", d + "markers.c3d", logs + "track.log"});
  s.push_back({"solve", d + "solved.glb", logs + "solve.log"});
  if (t.is_static) {
    s.push_back({"solve", d + "subject.json", logs + "solve.log"});
  } else {
    s.push_back({"retarget", d + "retargeted.glb", logs + "retarget.log"});
    s.push_back({"play", d + "torus.mp4", logs + "play.log"});
  }
  return s;
}

// The workflow folder: $MOCAP_WORKFLOW_DIR, else EXE/../share/mocap/workflow
// (an install), else the source tree's app/workflow (found from the asset
// folder, data/assets, the way AssetPath finds assets).
std::string WorkflowDir() {
  std::error_code ec;
  if (const char* dir = std::getenv("MOCAP_WORKFLOW_DIR"); dir && *dir) return dir;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path installed = exe.parent_path().parent_path() / "share/mocap/workflow";
    if (fs::is_regular_file(installed / "Snakefile", ec)) return installed.string();
  }
  return (fs::path(AssetPath("Snakefile")).parent_path().parent_path().parent_path() / "app/workflow").string();
}

// An executable named `name` on $PATH ($MOCAP_SNAKEMAKE overrides), or "".
std::string FindSnakemake() {
  std::error_code ec;
  if (const char* p = std::getenv("MOCAP_SNAKEMAKE"); p && *p) return access(p, X_OK) == 0 ? p : "";
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path ? path : "/usr/bin:/bin");
  for (std::string dir; std::getline(dirs, dir, ':');) {
    const fs::path candidate = fs::path(dir.empty() ? "." : dir) / "snakemake";
    if (fs::is_regular_file(candidate, ec) && access(candidate.c_str(), X_OK) == 0) return candidate.string();
  }
  return "";
}

// The running child, so that a SIGTERM sent to `mocap batch` alone reaches
// snakemake too (it then stops its jobs and releases its lock). A terminal's
// Ctrl-C already reaches both: batch waits for snakemake to stop and still
// writes the summary.
volatile sig_atomic_t g_child = 0;
extern "C" void ForwardSignal(int sig) {
  if (g_child > 0 && sig == SIGTERM) kill(static_cast<pid_t>(g_child), sig);
}

// Runs argv[0] with argv; stdout and stderr to `log` (appended to, "" = ours);
// stdin from /dev/null. Returns the exit code, 128 + signal, or -1 when it
// could not start.
int Spawn(const std::vector<std::string>& args, const std::string& log) {
  std::vector<std::string> copy = args;
  std::vector<char*> argv;
  for (std::string& s : copy) argv.push_back(s.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  if (!log.empty()) {
    posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  } else {
    posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);  // one stream, in order
  }
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) return -1;
  g_child = pid;
  struct sigaction forward = {}, old_int = {}, old_term = {};
  forward.sa_handler = ForwardSignal;
  sigaction(SIGINT, &forward, &old_int);
  sigaction(SIGTERM, &forward, &old_term);
  int status = 0;
  pid_t waited = 0;
  while ((waited = waitpid(pid, &status, 0)) < 0 && errno == EINTR) {
  }
  sigaction(SIGINT, &old_int, nullptr);
  sigaction(SIGTERM, &old_term, nullptr);
  g_child = 0;
  if (waited < 0) return -1;
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  return 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
}

std::vector<std::string> ReadLines(const std::string& path, uint64_t max_bytes = uint64_t{4} << 20) {
  std::string text;
  std::vector<std::string> lines;
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return lines;
  // A log can be large; its start and end say what happened.
  if (fs::file_size(path, ec) > max_bytes) return lines;
  if (!ReadFileText(path, &text, max_bytes).ok()) return lines;
  std::stringstream in(text);
  for (std::string line; std::getline(in, line);)
    if (!line.empty() && line.find_first_not_of(" \t\r") != std::string::npos) lines.push_back(line);
  return lines;
}

// The first error line a stage printed: our one-line "mocap: ..." (without
// the prefix), else the first line that says error, else the last line.
std::string FirstErrorLine(const std::string& log) {
  const std::vector<std::string> lines = ReadLines(log);
  for (const std::string& l : lines)
    if (l.rfind("mocap: ", 0) == 0) return OneLineExcerpt(l.substr(7));
  for (const std::string& l : lines)
    if (Lower(l).find("error") != std::string::npos || Lower(l).find("fail") != std::string::npos)
      return OneLineExcerpt(l);
  return lines.empty() ? "it printed nothing" : OneLineExcerpt(lines.back());
}

Json ReadJson(const std::string& path) {
  std::string text;
  if (!ReadFileText(path, &text, uint64_t{256} << 20).ok()) return Json();
  Json j = Json::parse(text, nullptr, false);
  return j.is_discarded() ? Json() : j;
}

Json StageEntry(const Json& report, const std::string& stage) {
  if (!report.is_object() || !report.contains("stages") || !report["stages"].is_array()) return Json();
  for (const Json& s : report["stages"])
    if (StringField(s, "stage") == stage) return s;
  return Json();
}

std::optional<double> Number(const Json& entry, const char* key) {
  if (entry.is_object() && entry.contains(key) && entry[key].is_number()) return entry[key].get<double>();
  return std::nullopt;
}

// Wall seconds of a Snakemake benchmark file (a header line, then "s\t...").
std::optional<double> BenchmarkSeconds(const std::string& path) {
  const std::vector<std::string> lines = ReadLines(path, 1 << 20);
  if (lines.size() < 2) return std::nullopt;
  char* end = nullptr;
  const double s = std::strtod(lines[1].c_str(), &end);
  return end != lines[1].c_str() ? std::optional<double>(s) : std::nullopt;
}

struct Row {
  std::string take, kind, status, failed_stage, reason;
  std::optional<double> duration_s, markers, gaps_filled, gaps_left, rms_mm, max_mm, skate_mm, processing_s;
};

Row SummariseTake(const std::string& dir, const Take& t, const std::map<std::string, Row>& done) {
  Row r;
  r.take = t.name;
  r.kind = t.is_static ? "static" : "motion";
  const fs::path d(dir);
  std::error_code ec;
  if (!t.preflight_error.empty()) {
    r.status = "failed";
    r.failed_stage = "discover";
    r.reason = t.preflight_error;
    return r;
  }
  std::string failed;
  for (const StageFile& s : StagesOf(t)) {
    if (fs::is_regular_file(d / s.output, ec)) continue;
    failed = s.stage;
    r.status = "failed";
    r.failed_stage = s.stage;
    if (fs::is_regular_file(d / s.log, ec)) {
      r.reason = s.stage + ": " + FirstErrorLine((d / s.log).string());
    } else if (s.stage == "solve" && !t.static_take.empty() &&
               (!done.count(t.static_take) || done.at(t.static_take).status != "ok")) {
      r.reason = "static trial " + t.static_take + " failed";
    } else {
      r.reason = s.stage + ": not run (see " + dir + "/logs/snakemake.log)";
    }
    break;
  }
  if (failed.empty()) r.status = "ok";
  // Figures of the stages that finished (an entry of a failed stage is not its output's).
  const Json report = ReadJson((d / t.name / "report.json").string());
  auto finished = [&](const std::string& stage) {
    for (const StageFile& s : StagesOf(t)) {
      if (s.stage == failed) return false;
      if (s.stage == stage) return true;
    }
    return false;
  };
  if (finished("track")) {
    const Json track = StageEntry(report, "track");
    const auto frames = Number(track, "frames"), rate = Number(track, "frame_rate");
    if (frames && rate && *rate > 0) r.duration_s = *frames / *rate;
    if (track.contains("per_marker") && track["per_marker"].is_array()) {
      double seen = 0;
      for (const Json& m : track["per_marker"])
        if (NumberField(m, "measured", 0.0) > 0) seen += 1;
      r.markers = seen;
    }
    r.gaps_filled = Number(track, "gaps_filled");
    r.gaps_left = Number(track, "gaps_left");
  }
  if (finished("solve")) {
    const Json solve = StageEntry(report, "solve");
    r.rms_mm = Number(solve, "marker_rms_mm");
    r.max_mm = Number(solve, "marker_max_mm");
  }
  if (finished("retarget")) r.skate_mm = Number(StageEntry(report, "retarget"), "max_skate_mm");
  double total = 0;
  bool any = false;
  for (const char* stage : {"calibrate", "track", "solve", "retarget", "play"})
    if (auto s = BenchmarkSeconds((d / "logs" / t.name / (std::string(stage) + ".tsv")).string())) {
      total += *s;
      any = true;
    }
  if (any) r.processing_s = total;
  return r;
}

std::string Fixed(const std::optional<double>& v, int decimals) {
  if (!v) return "";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, *v);
  return buf;
}

std::string CsvField(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

std::string HtmlEscape(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '&':
        o += "&amp;";
        break;
      case '<':
        o += "&lt;";
        break;
      case '>':
        o += "&gt;";
        break;
      case '"':
        o += "&quot;";
        break;
      default:
        o += c;
    }
  }
  return o;
}

const char* kColumns[] = {"take",         "kind",         "status",       "duration_s",   "markers",
                          "gaps_filled",  "gaps_left",    "solve_rms_mm", "solve_max_mm", "max_skate_mm",
                          "processing_s", "failed_stage", "reason"};

std::vector<std::string> Cells(const Row& r) {
  return {r.take,
          r.kind,
          r.status,
          Fixed(r.duration_s, 3),
          Fixed(r.markers, 0),
          Fixed(r.gaps_filled, 0),
          Fixed(r.gaps_left, 0),
          Fixed(r.rms_mm, 3),
          Fixed(r.max_mm, 3),
          Fixed(r.skate_mm, 3),
          Fixed(r.processing_s, 1),
          r.failed_stage,
          r.reason};
}

std::string SummaryCsv(const std::vector<Row>& rows) {
  std::string csv;
  for (const char* c : kColumns) csv += std::string(csv.empty() ? "" : ",") + c;
  csv += "\n";
  for (const Row& r : rows) {
    const std::vector<std::string> cells = Cells(r);
    for (size_t i = 0; i < cells.size(); ++i) csv += (i ? "," : "") + CsvField(cells[i]);
    csv += "\n";
  }
  return csv;
}

std::string SummaryHtml(const std::string& session, const std::vector<Row>& rows) {
  size_t ok = 0;
  for (const Row& r : rows) ok += r.status == "ok";
  std::string h =
      "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>mocap batch: " + HtmlEscape(session) +
      "</title>\n<style>body{font-family:sans-serif;margin:2em}table{border-collapse:collapse}"
      "th,td{border:1px solid #ccc;padding:4px 8px;text-align:right}td.t{text-align:left}"
      "tr.failed td{background:#fdd}tr.ok td.s{color:#070}</style></head><body>\n<h1>Session " +
      HtmlEscape(session) + "</h1>\n<p>" + std::to_string(ok) + " of " + std::to_string(rows.size()) +
      " takes ok.</p>\n<table>\n<tr>";
  for (const char* c : kColumns) h += std::string("<th>") + c + "</th>";
  h += "</tr>\n";
  for (const Row& r : rows) {
    h += "<tr class=\"" + std::string(r.status == "ok" ? "ok" : "failed") + "\">";
    const std::vector<std::string> cells = Cells(r);
    for (size_t i = 0; i < cells.size(); ++i) {
      const bool text = i < 3 || i >= 11;
      h += std::string("<td") +
           (i == 2 ? " class=\"t s\""
            : text ? " class=\"t\""
                   : "") +
           ">" + HtmlEscape(cells[i]) + "</td>";
    }
    h += "</tr>\n";
  }
  return h + "</table>\n</body></html>\n";
}

Json ConfigJson(const BatchArgs& a, const std::map<std::string, Take>& takes,
                const std::vector<std::string>& session_cal) {
  std::error_code ec;
  Json c;
  c["mocap"] = fs::read_symlink("/proc/self/exe", ec).string();
  c["session"] = fs::absolute(a.session, ec).string();
  c["rig"] = fs::absolute(a.rig, ec).string();
  c["session_calibration"] = session_cal;
  Json play = Json::array({"--size", a.size});
  if (a.seconds > 0) {
    play.push_back("--seconds");
    play.push_back(std::to_string(a.seconds));
  }
  c["play_args"] = play;
  Json list = Json::object();
  for (const auto& [name, t] : takes) {
    if (!t.preflight_error.empty()) continue;
    list[name] = {{"kind", t.is_static ? "static" : "motion"},
                  {"folder", t.folder},
                  {"cameras", t.cameras},
                  {"calibration", t.calibration},
                  {"inputs", t.inputs},
                  {"static", t.static_take}};
  }
  c["takes"] = list;
  return c;
}

int Batch(const BatchArgs& a) {
  std::error_code ec;
  std::map<std::string, Take> takes;
  std::vector<std::string> session_cal;
  if (Status s = DiscoverSession(a, &takes, &session_cal); !s.ok()) return ReportError(s.message());
  if (!fs::is_regular_file(a.rig, ec)) return ReportError(a.rig + ": no such rig file (--to)");
  if (a.jobs < 0) return ReportError("--jobs: must be 0 (every core) or more");
  const std::string workflow = WorkflowDir();
  const std::string snakefile = workflow + "/Snakefile";
  if (!fs::is_regular_file(snakefile, ec))
    return ReportError(snakefile + ": the batch workflow is missing (set MOCAP_WORKFLOW_DIR to app/workflow)");
  std::string profile;
  if (a.profile == "slurm") {
    profile = workflow + "/profiles/slurm";
  } else if (a.profile != "local") {
    if (!fs::is_regular_file(fs::path(a.profile) / "config.yaml", ec))
      return ReportError(a.profile + ": --profile is local, slurm or a Snakemake profile folder with config.yaml");
    profile = fs::absolute(a.profile, ec).string();
  }
  const std::string snakemake = FindSnakemake();
  if (snakemake.empty())
    return ReportError("snakemake: not found on PATH (apt-get install snakemake; or set MOCAP_SNAKEMAKE)");

  const fs::path dir = fs::absolute(a.out, ec);
  for (const fs::path& p : {dir / "batch", dir / "logs" / "slurm"}) {
    fs::create_directories(p, ec);
    if (ec) return ReportError(p.string() + ": cannot create the folder: " + ec.message());
  }
  const std::string config_path = (dir / "batch" / "config.json").string();
  if (Status s = WriteFileAtomic(config_path, ConfigJson(a, takes, session_cal).dump(1) + "\n"); !s.ok())
    return ReportError(s.message());

  size_t runnable = 0;
  for (const auto& [name, t] : takes) runnable += t.preflight_error.empty();
  const int cores = a.jobs > 0 ? a.jobs : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  std::vector<std::string> argv = {snakemake,      "--snakefile", snakefile,      "--directory",        dir.string(),
                                   "--configfile", config_path,   "--keep-going", "--rerun-incomplete", "--nocolor"};
  if (profile.empty()) {
    argv.insert(argv.end(), {"--cores", std::to_string(cores)});
  } else {
    argv.insert(argv.end(), {"--profile", profile});
    if (a.jobs > 0) argv.insert(argv.end(), {"--jobs", std::to_string(a.jobs)});
  }
  if (a.dry_run) {
    argv.push_back("--dry-run");
    if (runnable == 0) return ReportError(a.session + ": no take can run (each lacks cameras or footage)");
    for (const auto& [name, t] : takes)
      if (!t.preflight_error.empty()) std::printf("%s: cannot run: %s\n", name.c_str(), t.preflight_error.c_str());
    std::fflush(stdout);
    const int rc = Spawn(argv, "");
    if (rc == 0) return 0;
    return ReportError(rc < 0 ? snakemake + ": cannot start"
                              : "snakemake --dry-run failed (exit " + std::to_string(rc) + ")");
  }

  const std::string log = (dir / "logs" / "snakemake.log").string();
  const bool tty = isatty(STDERR_FILENO);
  if (tty) std::cerr << "batch: " << runnable << " takes on snakemake; log: " << log << "\n";
  int rc = 0;
  if (runnable > 0) {
    rc = Spawn(argv, log);
    if (rc < 0) return ReportError(snakemake + ": cannot start");
  }

  // Static trials first, so a motion take can name its static trial's outcome.
  std::vector<Row> rows;
  std::map<std::string, Row> done;
  for (int pass = 0; pass < 2; ++pass)
    for (const auto& [name, t] : takes)
      if (t.is_static == (pass == 0)) {
        Row r = SummariseTake(dir.string(), t, done);
        done[name] = r;
      }
  for (const auto& [name, t] : takes) rows.push_back(done[name]);
  if (Status s = WriteFileAtomic((dir / "summary.csv").string(), SummaryCsv(rows)); !s.ok())
    return ReportError(s.message());
  if (Status s = WriteFileAtomic((dir / "summary.html").string(), SummaryHtml(a.session, rows)); !s.ok())
    return ReportError(s.message());

  size_t ok = 0, ran = 0;
  for (const Row& r : rows) {
    ok += r.status == "ok";
    ran += r.status == "ok" || r.reason.find("not run") == std::string::npos;
  }
  std::printf("batch: %zu of %zu takes ok; summary: %s\n", ok, rows.size(), (dir / "summary.csv").c_str());
  for (const Row& r : rows)
    if (r.status != "ok") std::printf("  %s: FAILED: %s\n", r.take.c_str(), r.reason.c_str());
  std::fflush(stdout);
  // Snakemake failed without any take's stage failing: the workflow itself
  // (a lock, a syntax error): bad input, with its first error line.
  if (rc != 0 && ran == 0)
    return ReportError(log + ": snakemake failed (exit " + std::to_string(rc) + "): " + FirstErrorLine(log));
  return ok == rows.size() ? 0 : 1;
}

}  // namespace

void RegisterBatch(CLI::App& app, int* exit_code) {
  auto a = std::make_shared<BatchArgs>();
  CLI::App* cmd = app.add_subcommand(
      "batch",
      "Every take of a session folder through the pipeline on Snakemake (parallel, incremental, resumable), "
      "then DIR/summary.csv and DIR/summary.html. Session layout: app/workflow/README.md");
  cmd->add_option("SESSION", a->session, "Session folder: one take folder per sub-folder (with videos/)")->required();
  cmd->add_option("--to", a->rig, "Target rig (.glb), e.g. from `mocap rig --preset stocky`")->required();
  cmd->add_option("--out", a->out, "Output folder: DIR/<take>/ per take, DIR/logs/, the summaries")->required();
  cmd->add_option("--jobs", a->jobs, "Jobs at once (local: cores; default every core; slurm: the profile's 100)");
  cmd->add_option("--profile", a->profile, "local (default), slurm, or a Snakemake profile folder");
  cmd->add_flag("--dry-run", a->dry_run, "Print what would run (snakemake -n); writes only DIR/batch/config.json");
  cmd->add_option("--seconds", a->seconds, "Play at most this many seconds of each take (default: all)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--size", a->size, "Playback video size WxH (default 640x360)");
  cmd->callback([a, exit_code]() { *exit_code = Batch(*a); });
}

}  // namespace mocap::app
