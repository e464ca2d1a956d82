// `mocap run TAKE --to RIG.glb --out DIR [--force] [--seconds S]`: every stage,
// one after another: calibrate (when TAKE/cameras.yaml is absent), track,
// solve, retarget, play. Each stage runs as a child process of this same
// executable with the stage's own command line, so `run` does exactly what the
// single commands do (and a crash in one stage cannot take the runner down).
// Each stage writes its entry into DIR/report.json; DIR/report.html is drawn
// from it at the end (app/report_html.h). A stage whose outputs are
// all newer than its inputs is skipped unless --force. Exit: 0, or the first
// failing stage's code (1: its quality gate, said why; 2: bad input).
#include "app/run.h"

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "app/commands.h"
#include "app/report.h"
#include "app/report_html.h"

extern char** environ;

namespace mocap::app {
namespace {

namespace fs = std::filesystem;

struct Stage {
  std::string name;
  std::vector<std::string> args;     // after the executable
  std::vector<std::string> inputs;   // files whose change makes the stage stale
  std::vector<std::string> outputs;  // files the stage must leave
};

// True when every output exists and is newer than every input that exists.
bool UpToDate(const Stage& s) {
  std::error_code ec;
  fs::file_time_type oldest_out = fs::file_time_type::max();
  for (const std::string& o : s.outputs) {
    if (!fs::is_regular_file(o, ec)) return false;
    oldest_out = std::min(oldest_out, fs::last_write_time(o, ec));
  }
  for (const std::string& i : s.inputs) {
    if (!fs::exists(i, ec)) continue;
    if (fs::is_directory(i, ec)) {
      for (const auto& e : fs::recursive_directory_iterator(i, ec))
        if (e.is_regular_file(ec) && e.last_write_time(ec) > oldest_out) return false;
    } else if (fs::last_write_time(i, ec) > oldest_out) {
      return false;
    }
  }
  return true;
}

// Runs this executable with `args`; returns its exit code (128 + signal when
// killed). Its stdout and stderr are the runner's.
int RunChild(const std::vector<std::string>& args) {
  std::vector<std::string> full = {"/proc/self/exe"};
  full.insert(full.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : full) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  if (posix_spawn(&pid, "/proc/self/exe", nullptr, nullptr, argv.data(), environ) != 0) return 127;
  int status = 0;
  if (waitpid(pid, &status, 0) < 0) return 127;
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  return 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
}

}  // namespace

int RunPipeline(const RunArgs& a) {
  std::error_code ec;
  if (!fs::is_directory(a.take, ec)) return ReportError(a.take + ": not a take folder");
  if (!fs::is_regular_file(a.rig, ec)) return ReportError(a.rig + ": no such rig file (--to)");
  fs::create_directories(a.out, ec);
  if (ec) return ReportError(a.out + ": cannot create the output folder: " + ec.message());
  const std::string d = a.out, report = d + "/report.json";
  std::string cameras = a.take + "/cameras.yaml";
  std::vector<Stage> stages;
  if (!fs::is_regular_file(cameras, ec)) {
    const std::string made = d + "/cameras.yaml";
    stages.push_back(
        {"calibrate", {"calibrate", a.take, "--out", made, "--report", report}, {a.take + "/calibration"}, {made}});
    cameras = made;
  }
  stages.push_back({"track",
                    {"track", a.take, "--cameras", cameras, "--out", d + "/markers.c3d", "--report", report},
                    {cameras, a.take + "/videos"},
                    {d + "/markers.c3d"}});
  stages.push_back({"solve",
                    {"solve", d + "/markers.c3d", "--out", d + "/solved.glb", "--report", report},
                    {d + "/markers.c3d"},
                    {d + "/solved.glb"}});
  stages.push_back(
      {"retarget",
       {"retarget", d + "/solved.glb", "--to", a.rig, "--out", d + "/retargeted.glb"},  // report beside --out
       {d + "/solved.glb", a.rig},
       {d + "/retargeted.glb"}});
  std::vector<std::string> play = {
      "play", d + "/retargeted.glb", "--out", d + "/torus.mp4", "--size", a.size, "--report", report};
  if (a.seconds > 0) {
    play.push_back("--seconds");
    play.push_back(std::to_string(a.seconds));
  }
  stages.push_back({"play", play, {d + "/retargeted.glb"}, {d + "/torus.mp4"}});

  const bool tty = isatty(STDERR_FILENO);
  double total = 0;
  nlohmann::json timing = nlohmann::json::array();
  for (size_t i = 0; i < stages.size(); ++i) {
    const Stage& s = stages[i];
    if (!a.force && UpToDate(s)) {
      std::cout << "  [" << i + 1 << "/" << stages.size() << "] " << s.name << ": up to date\n";
      continue;
    }
    if (tty) std::cerr << "[" << i + 1 << "/" << stages.size() << "] " << s.name << " ...\n";
    const auto t0 = std::chrono::steady_clock::now();
    const int code = RunChild(s.args);
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    total += secs;
    timing.push_back({{"stage", s.name}, {"seconds", secs}, {"exit_code", code}});
    std::printf("  [%zu/%zu] %-9s %7.1f s%s\n", i + 1, stages.size(), s.name.c_str(), secs,
                code == 0   ? ""
                : code == 1 ? "  FAILED its quality gate"
                            : "  FAILED");
    std::fflush(stdout);
    if (code != 0) {
      // The stage has printed its one line on stderr; the progress line on
      // stdout above says which stage stopped.
      (void)UpdateReportStage(report, {{"stage", "run"},
                                       {"status", "failed"},
                                       {"take", a.take},
                                       {"failed_stage", s.name},
                                       {"stages", timing},
                                       {"seconds", total}});
      return code == 1 ? 1 : 2;
    }
  }
  if (Status st = UpdateReportStage(
          report, {{"stage", "run"}, {"status", "ok"}, {"take", a.take}, {"stages", timing}, {"seconds", total}});
      !st.ok())
    return ReportError(st.message());
  if (a.html) {
    // The report is a view of what ran: a failure to draw it is said, but
    // does not undo the stages.
    ReportHtmlOptions ho;
    ho.out_dir = d;
    ho.take_dir = a.take;
    ReportHtmlSummary hs;
    if (Status st = WriteReportHtml(ho, &hs); !st.ok()) {
      std::printf("  done in %.1f s; report: %s (report.html not written: %s)\n", total, report.c_str(),
                  st.message().c_str());
      return 0;
    }
    std::printf("  done in %.1f s; report: %s, %s (%.1f s)\n", total, report.c_str(), hs.path.c_str(), hs.seconds);
    return 0;
  }
  std::printf("  done in %.1f s; report: %s\n", total, report.c_str());
  return 0;
}

void RegisterRun(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<RunArgs>();
  CLI::App* cmd =
      app.add_subcommand("run", "Every stage of a take: calibrate (if needed), track, solve, retarget, play");
  cmd->add_option("TAKE", args->take, "Take folder (CONTRACT.md layout)")->required();
  cmd->add_option("--to", args->rig, "Target rig (.glb), e.g. from `mocap rig --preset stocky`")->required();
  cmd->add_option("--out", args->out, "Output folder: every stage's output and report.json")->required();
  cmd->add_flag("--force", args->force, "Redo stages whose outputs are newer than their inputs");
  cmd->add_option("--seconds", args->seconds, "Play this many seconds (default: play's own, 8)");
  cmd->add_option("--size", args->size, "Playback video size WxH (default 640x360)");
  cmd->add_flag("!--no-html", args->html, "Do not write report.html");
  cmd->callback([args, exit_code]() { *exit_code = RunPipeline(*args); });
}

}  // namespace mocap::app
