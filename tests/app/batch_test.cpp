// `mocap batch`: a session of 6 small synthetic takes (one static trial, five
// walks, one walk's video truncated on purpose) through Snakemake. The bad take
// fails alone with its reason; the summary's figures are each take's own
// report.json; the motion takes solve with the static trial's subject; a rerun
// redoes nothing; after the fix only the fixed take is processed. The Slurm
// profile is dry-run here (and run for real on a single-node Slurm when
// slurm-wlm and munge are installed). Bad input exits 2 with one line.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "tests/support/cli_runner.h"
#include "tests/support/test_paths.h"

namespace mocap {
namespace {

namespace fs = std::filesystem;
using testing::ReadBytes;
using testing::RunMocap;
using testing::WriteBytes;

bool HaveSnakemake() { return std::system("command -v snakemake >/dev/null 2>&1") == 0; }

#define SNAKEMAKE_OR_SKIP() \
  if (!HaveSnakemake()) GTEST_SKIP() << "snakemake is not installed (apt-get install snakemake)"

size_t Lines(const std::string& s) { return static_cast<size_t>(std::count(s.begin(), s.end(), '\n')); }

// RFC 4180 rows (quoted fields with "" and commas).
std::vector<std::vector<std::string>> ParseCsv(const std::string& text) {
  std::vector<std::vector<std::string>> rows(1);
  std::string field;
  bool quoted = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (quoted) {
      if (c == '"' && i + 1 < text.size() && text[i + 1] == '"')
        field += text[++i];
      else if (c == '"')
        quoted = false;
      else
        field += c;
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      rows.back().push_back(field);
      field.clear();
    } else if (c == '\n') {
      rows.back().push_back(field);
      field.clear();
      rows.emplace_back();
    } else {
      field += c;
    }
  }
  if (rows.back().empty()) rows.pop_back();
  return rows;
}

// Summary rows by take name, each column by header name.
std::map<std::string, std::map<std::string, std::string>> ReadSummary(const std::string& path) {
  const auto rows = ParseCsv(ReadBytes(path));
  std::map<std::string, std::map<std::string, std::string>> out;
  if (rows.empty()) return out;
  for (size_t r = 1; r < rows.size(); ++r) {
    std::map<std::string, std::string> row;
    for (size_t c = 0; c < rows[0].size() && c < rows[r].size(); ++c) row[rows[0][c]] = rows[r][c];
    out[row["take"]] = row;
  }
  return out;
}

nlohmann::json Stage(const std::string& report_path, const std::string& stage) {
  std::ifstream in(report_path);
  const nlohmann::json report = nlohmann::json::parse(in, nullptr, false);
  if (report.is_discarded()) return nlohmann::json();
  for (const auto& s : report["stages"])
    if (s.value("stage", "") == stage) return s;
  return nlohmann::json();
}

// Every file under `dir` with its modification time.
std::map<std::string, fs::file_time_type> Mtimes(const std::string& dir) {
  std::map<std::string, fs::file_time_type> m;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) m[e.path().string()] = e.last_write_time();
  return m;
}

// The takes Snakemake ran a job for, from its log ("wildcards: take=NAME").
std::set<std::string> TakesRun(const std::string& log) {
  std::set<std::string> takes;
  std::stringstream in(ReadBytes(log));
  for (std::string line; std::getline(in, line);)
    if (const size_t p = line.find("wildcards: take="); p != std::string::npos) takes.insert(line.substr(p + 16));
  return takes;
}

TEST(Batch, RefusesBadInput) {
  const std::string dir = testing::TempDir();
  const std::string rig = dir + "/rig.glb", out = dir + "/out";
  WriteBytes(rig, "x");  // never read before the takes run
  auto expect_refused = [&](const std::vector<std::string>& args, const std::string& names) {
    const auto r = RunMocap(args);
    EXPECT_EQ(r.exit_code, 2) << r.out << r.err;
    EXPECT_EQ(Lines(r.err), 1u) << r.err;
    EXPECT_NE(r.err.find(names), std::string::npos) << "wanted '" << names << "' in: " << r.err;
  };
  expect_refused({"batch", dir + "/absent", "--to", rig, "--out", out}, dir + "/absent");
  fs::create_directories(dir + "/empty/notatake");  // a folder without videos/ is not a take
  expect_refused({"batch", dir + "/empty", "--to", rig, "--out", out}, "no takes");

  const std::string session = dir + "/session";
  WriteBytes(session + "/S01_walk/videos/cam01.mkv", "not a video");
  WriteBytes(session + "/S01_walk/cameras.yaml", "%YAML:1.0\n");
  expect_refused({"batch", session, "--to", dir + "/norig.glb", "--out", out}, dir + "/norig.glb");
  expect_refused({"batch", session, "--to", rig, "--out", out, "--profile", dir + "/noprofile"}, dir + "/noprofile");
  expect_refused({"batch", session, "--to", rig, "--out", out, "--jobs", "-1"}, "--jobs");

  // session.json naming a take that is not there: the file and the place.
  WriteBytes(session + "/session.json",
             R"({"subjects": [{"name": "S01", "static": "S01_static", "takes": ["S01_walk"]}]})");
  expect_refused({"batch", session, "--to", rig, "--out", out}, session + "/session.json: subjects[0].static");
  WriteBytes(session + "/session.json", R"({"subjects": [{"name": "S01", "takes": ["S01_walk", 3]}]})");
  expect_refused({"batch", session, "--to", rig, "--out", out}, "subjects[0].takes[1]: not a string");
  WriteBytes(session + "/session.json", "{\"subjects\": [");
  expect_refused({"batch", session, "--to", rig, "--out", out}, session + "/session.json");
  fs::remove(session + "/session.json");

  // A take name that cannot be a file name in the workflow's rules.
  WriteBytes(session + "/bad name/videos/cam01.mkv", "x");
  expect_refused({"batch", session, "--to", rig, "--out", out}, session + "/bad name");
  fs::remove_all(session + "/bad name");

  // No snakemake: one line saying so.
  ASSERT_EQ(setenv("MOCAP_SNAKEMAKE", (dir + "/no/snakemake").c_str(), 1), 0);
  expect_refused({"batch", session, "--to", rig, "--out", out}, "snakemake");
  unsetenv("MOCAP_SNAKEMAKE");
  EXPECT_FALSE(fs::exists(out + "/summary.csv"));
}

// The plan, without running anything, for both profiles: which rules run for
// which take, the static trial's subject given to its motion takes, the take's
// own calibration footage calibrated, a take without cameras left out (and
// failed alone in a real run).
TEST(Batch, DryRunPlansEveryTakeLocalAndSlurm) {
  SNAKEMAKE_OR_SKIP();
  const std::string dir = testing::TempDir();
  const std::string session = dir + "/session", rig = dir + "/rig.glb";
  WriteBytes(rig, "x");
  for (const char* take : {"S01_static", "S01_walk", "S02_run"}) {
    WriteBytes(session + "/" + take + "/videos/cam01.mkv", "x");
    WriteBytes(session + "/" + take + "/cameras.yaml", "%YAML:1.0\n");
  }
  WriteBytes(session + "/S03_jump/videos/cam01.mkv", "x");
  WriteBytes(session + "/S03_jump/calibration/cam01.mkv", "x");  // calibrated by the batch
  WriteBytes(session + "/nocams/videos/cam01.mkv", "x");         // no calibration anywhere
  for (const std::string profile : {"local", "slurm"}) {
    const std::string out = dir + "/out-" + profile;
    const auto r = RunMocap({"batch", session, "--to", rig, "--out", out, "--dry-run", "--profile", profile});
    ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
    const std::string& plan = r.out;
    EXPECT_NE(plan.find("rule solve_static:"), std::string::npos) << plan;
    EXPECT_NE(plan.find("wildcards: take=S03_jump"), std::string::npos) << plan;
    EXPECT_NE(plan.find("rule calibrate:"), std::string::npos) << plan;
    EXPECT_EQ(plan.find("take=nocams"), std::string::npos) << plan;
    EXPECT_NE(plan.find("nocams: cannot run: " + session + "/nocams: no cameras.yaml"), std::string::npos) << plan;
    // Job counts: track 4, solve_static 1, solve 3, retarget 3, play 3, calibrate 1.
    for (const auto& [rule, count] : std::vector<std::pair<std::string, int>>{
             {"track", 4}, {"solve_static", 1}, {"solve", 3}, {"retarget", 3}, {"play", 3}, {"calibrate", 1}}) {
      const std::string needle = "\n" + rule + " ";
      const size_t p = plan.find(needle);
      ASSERT_NE(p, std::string::npos) << rule << "\n" << plan;
      EXPECT_EQ(std::atoi(plan.c_str() + plan.find_first_not_of(' ', p + needle.size())), count) << rule;
    }
    if (profile == "slurm") {
      // The profile prints the shell commands: S01_walk solves with S01_static's subject, S02_run calibrates on itself.
      EXPECT_NE(plan.find("--subject S01_static/subject.json --out S01_walk/solved.glb"), std::string::npos) << plan;
      EXPECT_NE(plan.find("solve S02_run/markers.c3d  --out S02_run/solved.glb"), std::string::npos) << plan;
    }
    EXPECT_FALSE(fs::exists(out + "/summary.csv"));
  }
}

// One studio take (1 s, 8 cameras at 640x480; the solve's gate needs about a
// second of walking to label reliably) copied into six take folders.
class BatchSession : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!HaveSnakemake()) GTEST_SKIP() << "snakemake is not installed (apt-get install snakemake)";
    dir_ = testing::TempDir();
    session_ = dir_ + "/session";
    rig_ = dir_ + "/stocky.glb";
    const std::string take = take_ = dir_ + "/take";
    auto r = RunMocap({"studio", "--motion", testing::SourceFile("data/assets/cmu_131_01_start_walk_stop.bvh"), "--out",
                       take, "--seconds", "1", "--size", "640x480", "--no-calibration"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    fs::copy_file(take + "/truth/cameras.yaml", take + "/cameras.yaml");  // calibration is tested on its own
    fs::remove_all(take + "/truth");
    r = RunMocap({"rig", "--preset", "stocky", "--out", rig_});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    fs::create_directories(session_);
    for (const std::string& t : takes_) fs::copy(take, session_ + "/" + t, fs::copy_options::recursive);
    good_video_ = ReadBytes(take + "/videos/cam03.mkv");
    ASSERT_GT(good_video_.size(), 20000u);
  }

  std::string dir_, session_, rig_, take_, good_video_;
  const std::vector<std::string> takes_ = {"S01_static", "S01_walk1", "S01_walk2",
                                           "S01_walk3",  "S01_walk4", "S01_walk5"};
  const std::string bad_ = "S01_walk3";
};

TEST_F(BatchSession, BadTakeFailsAloneRerunIsNoOpFixRunsOnlyIt) {
  const std::string out = dir_ + "/out", video = session_ + "/" + bad_ + "/videos/cam03.mkv";
  WriteBytes(video, good_video_.substr(0, good_video_.size() / 4));  // truncated mid-stream
  const std::vector<std::string> args = {"batch",  session_, "--to",      rig_,   "--out",  out,
                                         "--jobs", "2",      "--seconds", "0.25", "--size", "96x54"};
  auto r = RunMocap(args);
  ASSERT_EQ(r.exit_code, 1) << r.out << r.err;
  EXPECT_NE(r.out.find(bad_ + ": FAILED"), std::string::npos) << r.out;

  auto summary = ReadSummary(out + "/summary.csv");
  ASSERT_EQ(summary.size(), 6u) << ReadBytes(out + "/summary.csv");
  for (const std::string& t : takes_) {
    ASSERT_TRUE(summary.count(t)) << t;
    auto& row = summary[t];
    if (t == bad_) {
      EXPECT_EQ(row["status"], "failed");
      EXPECT_EQ(row["failed_stage"], "track");
      EXPECT_NE(row["reason"].find("track: " + video), std::string::npos) << row["reason"];
      EXPECT_EQ(row["solve_rms_mm"], "");
      continue;
    }
    EXPECT_EQ(row["status"], "ok") << t << ": " << row["reason"];
    EXPECT_EQ(row["kind"], t == "S01_static" ? "static" : "motion");
    // The figures are the take's own report entries.
    const std::string report = out + "/" + t + "/report.json";
    const auto track = Stage(report, "track"), solve = Stage(report, "solve");
    ASSERT_TRUE(track.is_object() && solve.is_object()) << t;
    EXPECT_NEAR(std::stod(row["duration_s"]), track["frames"].get<double>() / track["frame_rate"].get<double>(), 6e-4);
    EXPECT_NEAR(std::stod(row["duration_s"]), 1.0, 0.02) << t;  // the studio rendered 1 s
    int seen = 0;
    for (const auto& m : track["per_marker"]) seen += m["measured"].get<double>() > 0;
    EXPECT_EQ(std::stoi(row["markers"]), seen) << t;
    EXPECT_EQ(std::stoi(row["gaps_filled"]), track["gaps_filled"].get<int>()) << t;
    EXPECT_EQ(std::stoi(row["gaps_left"]), track["gaps_left"].get<int>()) << t;
    EXPECT_NEAR(std::stod(row["solve_rms_mm"]), solve["marker_rms_mm"].get<double>(), 6e-4) << t;
    EXPECT_NEAR(std::stod(row["solve_max_mm"]), solve["marker_max_mm"].get<double>(), 6e-4) << t;
    EXPECT_LE(std::stod(row["solve_rms_mm"]), 10.0) << t;  // the solve's own gate
    EXPECT_GT(std::stod(row["processing_s"]), 0.0) << t;
    if (t == "S01_static") {
      EXPECT_EQ(row["max_skate_mm"], "");
      EXPECT_TRUE(fs::is_regular_file(out + "/S01_static/subject.json"));
    } else {
      const auto retarget = Stage(report, "retarget");
      ASSERT_TRUE(retarget.is_object()) << t;
      EXPECT_NEAR(std::stod(row["max_skate_mm"]), retarget["max_skate_mm"].get<double>(), 6e-4) << t;
      EXPECT_TRUE(fs::is_regular_file(out + "/" + t + "/torus.mp4")) << t;
      // Solved with the static trial's subject, not recalibrated.
      EXPECT_EQ(solve.value("subject", ""), "S01_static/subject.json") << t;
      EXPECT_FALSE(solve.contains("calibration")) << t;
    }
    for (const char* stage : {"track", "solve"})
      EXPECT_TRUE(fs::is_regular_file(out + "/logs/" + t + "/" + stage + ".log"));
  }
  const std::string html = ReadBytes(out + "/summary.html");
  size_t rows = 0;
  for (size_t p = html.find("<tr class="); p != std::string::npos; p = html.find("<tr class=", p + 1)) ++rows;
  EXPECT_EQ(rows, 6u);
  EXPECT_NE(html.find("<tr class=\"failed\"><td class=\"t\">" + bad_ + "</td>"), std::string::npos);
  EXPECT_NE(html.find("cam03.mkv"), std::string::npos);

  // Rerun, nothing changed: no good take's file is touched (only the bad take is tried again).
  std::map<std::string, fs::file_time_type> before;
  for (const std::string& t : takes_)
    if (t != bad_) before.merge(Mtimes(out + "/" + t));
  r = RunMocap(args);
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  std::map<std::string, fs::file_time_type> after;
  for (const std::string& t : takes_)
    if (t != bad_) after.merge(Mtimes(out + "/" + t));
  EXPECT_EQ(after, before);
  EXPECT_EQ(TakesRun(out + "/logs/snakemake.log"), std::set<std::string>{bad_});

  // The take fixed: only it is processed, and every take passes.
  WriteBytes(video, good_video_);
  r = RunMocap(args);
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_EQ(TakesRun(out + "/logs/snakemake.log"), std::set<std::string>{bad_});
  after.clear();
  for (const std::string& t : takes_)
    if (t != bad_) after.merge(Mtimes(out + "/" + t));
  EXPECT_EQ(after, before);
  summary = ReadSummary(out + "/summary.csv");
  ASSERT_EQ(summary.size(), 6u);
  for (auto& [t, row] : summary) EXPECT_EQ(row["status"], "ok") << t << ": " << row["reason"];
  EXPECT_TRUE(fs::is_regular_file(out + "/" + bad_ + "/torus.mp4"));
  // The same footage as the other walks: the same figures.
  EXPECT_EQ(summary[bad_]["solve_rms_mm"], summary["S01_walk1"]["solve_rms_mm"]);

  // Up to date now: snakemake runs nothing at all.
  r = RunMocap(args);
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_TRUE(TakesRun(out + "/logs/snakemake.log").empty());
}

// The slurm profile for real, on a single-node Slurm this test starts (and
// stops, by pid) with app/workflow/profiles/slurm/single-node.sh: every stage
// of a one-take session is an sbatch job. Skipped without root, slurm-wlm or munge.
TEST_F(BatchSession, SlurmProfileRunsEveryStageAsASlurmJob) {
  if (geteuid() != 0 || std::system("command -v slurmctld slurmd munged sbatch >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "needs root and slurm-wlm + munge (apt-get install slurm-wlm munge)";
  // A short scratch folder: slurmd's Unix sockets live under it (108-byte limit).
  const std::string slurm = "/tmp/mocap-slurm-" + std::to_string(getpid());
  const std::string script = testing::SourceFile("app/workflow/profiles/slurm/single-node.sh");
  fs::remove_all(slurm);
  const std::string port = std::to_string(20000 + 2 * (getpid() % 10000));
  ASSERT_EQ(std::system((script + " start " + slurm + " " + port + " >/dev/null").c_str()), 0)
      << ReadBytes(slurm + "/log/slurmctld.log");
  struct Stop {
    std::string cmd;
    ~Stop() {
      if (std::system(cmd.c_str()) != 0) ADD_FAILURE() << cmd;
    }
  } stop{script + " stop " + slurm + " && rm -rf " + slurm};
  ASSERT_EQ(setenv("SLURM_CONF", (slurm + "/slurm.conf").c_str(), 1), 0);
  const std::string session = dir_ + "/slurm-session", out = dir_ + "/slurm-out";
  fs::create_directories(session);
  fs::copy(take_, session + "/walk", fs::copy_options::recursive);
  const auto r = RunMocap(
      {"batch", session, "--to", rig_, "--out", out, "--profile", "slurm", "--seconds", "0.25", "--size", "96x54"});
  unsetenv("SLURM_CONF");
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err << ReadBytes(out + "/logs/snakemake.log");
  const auto summary = ReadSummary(out + "/summary.csv");
  ASSERT_EQ(summary.size(), 1u);
  EXPECT_EQ(summary.at("walk").at("status"), "ok") << summary.at("walk").at("reason");
  // Each stage ran as a Slurm job: sbatch's --output file per rule.
  std::set<std::string> rules;
  for (const auto& e : fs::directory_iterator(out + "/logs/slurm")) {
    const std::string name = e.path().filename().string();
    rules.insert(name.substr(0, name.find('-')));
  }
  EXPECT_EQ(rules, (std::set<std::string>{"track", "solve", "retarget", "play"}));
  EXPECT_NE(ReadBytes(out + "/logs/snakemake.log").find("Submitted job"), std::string::npos);
}

}  // namespace
}  // namespace mocap
