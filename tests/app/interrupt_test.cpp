// Interruption: a long command stopped by SIGINT (Ctrl-C: the signal goes to
// its whole process group) or SIGKILL part-way through must leave, at every
// output's final name, either the old output byte for byte or a complete new
// one, never a truncated file; a rerun then completes normally and leaves no
// temporaries behind.
//
// Each command is run once uninterrupted into a reference folder (the complete
// new output and its wall time), then into a folder holding an older output
// and stopped at 15 %, 40 %, 70 % and 90 % of that time, alternating the two signals.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/videoio.hpp>
#include <string>
#include <thread>
#include <vector>

#include "data/camera_files.h"
#include "data/formats.h"
#include "tests/support/cli_runner.h"
#include "tests/support/test_paths.h"

extern char** environ;

namespace mocap {
namespace {

namespace fs = std::filesystem;
using testing::ReadBytes;
using testing::RunMocap;

using Files = std::map<std::string, std::string>;  // path relative to the folder -> bytes

// A temporary left by an atomic write: a ".tmp-" name or a dot-folder such as ".studio-tmp-PID".
bool IsTemporary(const std::string& rel) {
  return rel.find(".tmp-") != std::string::npos || rel.find("/.") != std::string::npos || rel[0] == '.';
}

Files Snapshot(const std::string& dir, std::vector<std::string>* temporaries = nullptr) {
  Files f;
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(dir, ec); it != fs::recursive_directory_iterator(); ++it) {
    const std::string rel = fs::relative(it->path(), dir).string();
    if (IsTemporary(rel)) {
      if (temporaries) temporaries->push_back(rel);
      if (it->is_directory()) it.disable_recursion_pending();
      continue;
    }
    if (it->is_regular_file()) f[rel] = ReadBytes(it->path().string());
  }
  return f;
}

int VideoFrames(const std::string& path) {
  cv::VideoCapture v(path, cv::CAP_FFMPEG);
  if (!v.isOpened()) return -1;
  int n = 0;
  cv::Mat m;
  while (v.read(m)) ++n;
  return n;
}

// Whether `path` (a finished file at its final name) is complete in the sense
// its format allows checking: it reads back, with as many frames as `reference`.
bool CompleteLike(const std::string& path, const std::string& reference, std::string* why) {
  const std::string ext = fs::path(path).extension().string();
  if (ext == ".mkv" || ext == ".mp4" || ext == ".avi") {
    const int a = VideoFrames(path), b = VideoFrames(reference);
    *why = "video has " + std::to_string(a) + " frames, the uninterrupted run's " + std::to_string(b);
    return a == b && a > 0;
  }
  if (ext == ".json") {
    const auto j = nlohmann::json::parse(ReadBytes(path), nullptr, false);
    *why = "JSON does not parse";
    return !j.is_discarded();
  }
  if (ext == ".c3d" || ext == ".trc") {
    MarkerTrajectories a, b;
    const Status s = ReadMarkerFile(path, &a);
    *why = s.ok() ? "markers: " + std::to_string(a.num_frames) + " frames" : s.message();
    return s.ok() && ReadMarkerFile(reference, &b).ok() && a.num_frames == b.num_frames &&
           a.num_markers() == b.num_markers();
  }
  if (ext == ".glb" || ext == ".gltf" || ext == ".bvh") {
    Animation a, b;
    const Status s = ReadAnimationFile(path, &a);
    *why = s.ok() ? "animation: " + std::to_string(a.motion.num_frames) + " frames" : s.message();
    return s.ok() && ReadAnimationFile(reference, &b).ok() && a.motion.num_frames == b.motion.num_frames;
  }
  if (ext == ".yaml") {
    CameraRig r;
    const Status s = ReadCameraRig(path, &r);
    *why = s.message();
    return s.ok();
  }
  if (ext == ".html") {
    const std::string s = ReadBytes(path);
    *why = "no closing </html>";
    return s.find("</html>") != std::string::npos;
  }
  *why = "differs from both the old and the uninterrupted run's bytes";
  return ReadBytes(path) == ReadBytes(reference);
}

// Starts `mocap args` in its own process group, stdout and stderr to /dev/null.
pid_t Spawn(const std::vector<std::string>& args) {
  const std::string bin = testing::MocapBinary();
  std::vector<std::string> full = {bin};
  full.insert(full.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : full) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETPGROUP);
  posix_spawnattr_setpgroup(&attr, 0);
  pid_t pid = -1;
  if (posix_spawn(&pid, bin.c_str(), &actions, &attr, argv.data(), environ) != 0) pid = -1;
  posix_spawn_file_actions_destroy(&actions);
  posix_spawnattr_destroy(&attr);
  return pid;
}

// Runs `args` and signals its process group after `delay`; returns whether it was still running then.
bool RunAndStop(const std::vector<std::string>& args, std::chrono::milliseconds delay, int sig) {
  const pid_t pid = Spawn(args);
  if (pid < 0) return false;
  const auto until = std::chrono::steady_clock::now() + delay;
  int status = 0;
  bool finished = false;
  while (std::chrono::steady_clock::now() < until) {
    if (waitpid(pid, &status, WNOHANG) == pid) {
      finished = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  if (!finished) {
    ::kill(-pid, sig);
    waitpid(pid, &status, 0);
    // Children it spawned (mocap run's stages) share the group and got the signal too;
    // wait until none is left so the next run does not race them.
    for (int i = 0; i < 400 && ::kill(-pid, 0) == 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return !finished;
}

// One command: `args` with "@" standing for the output folder; `seed` writes
// the older output into a fresh folder.
struct Command {
  std::string name;
  std::vector<std::string> args;
  std::function<void(const std::string& dir)> seed;
};

std::vector<std::string> Sub(std::vector<std::string> args, const std::string& dir) {
  for (std::string& a : args)
    for (size_t p = a.find('@'); p != std::string::npos; p = a.find('@', p + dir.size())) a.replace(p, 1, dir);
  return args;
}

class Interrupt : public ::testing::Test {
 protected:
  // A 1 s studio take (8 cameras at 640x480, with its true cameras), its
  // markers and solved motion, and a rig: the inputs of the commands below.
  static void SetUpTestSuite() {
    dir_ = new std::string(testing::TempDir());
    const std::string take = Take(), walk = testing::SourceFile("data/assets/cmu_131_01_start_walk_stop.bvh");
    auto r = RunMocap(
        {"studio", "--motion", walk, "--out", take, "--seconds", "1", "--size", "640x480", "--no-calibration"});
    if (r.exit_code != 0) return Fail("studio: " + r.err);
    fs::copy_file(take + "/truth/cameras.yaml", take + "/cameras.yaml");
    r = RunMocap({"rig", "--preset", "stocky", "--out", *dir_ + "/stocky.glb"});
    if (r.exit_code != 0) return Fail("rig: " + r.err);
    r = RunMocap({"track", take, "--out", *dir_ + "/markers.c3d", "--report", *dir_ + "/r.json"});
    if (r.exit_code != 0) return Fail("track: " + r.err);
    r = RunMocap({"solve", *dir_ + "/markers.c3d", "--out", *dir_ + "/solved.glb"});
    if (r.exit_code != 0) return Fail("solve: " + r.err);
  }
  static void Fail(const std::string& why) { *error_ = why; }
  void SetUp() override { ASSERT_TRUE(error_->empty()) << *error_; }
  static std::string Take() { return *dir_ + "/take"; }
  static std::string Dir() { return *dir_; }

  // The check described at the top of the file.
  void Check(const Command& c) {
    const std::string ref = testing::TempDir(), work = testing::TempDir();
    const auto t0 = std::chrono::steady_clock::now();
    auto r = RunMocap(Sub(c.args, ref));
    const auto wall = std::chrono::steady_clock::now() - t0;
    ASSERT_EQ(r.exit_code, 0) << c.name << ": " << r.out << r.err;
    const Files reference = Snapshot(ref);
    ASSERT_FALSE(reference.empty()) << c.name;

    c.seed(work);
    Files old = Snapshot(work);
    ASSERT_FALSE(old.empty()) << c.name << ": nothing seeded";
    int stopped = 0;
    const double fractions[] = {0.15, 0.4, 0.7, 0.9};
    for (int k = 0; k < 4; ++k) {
      const int sig = k % 2 == 0 ? SIGINT : SIGKILL;
      const auto delay = std::chrono::duration_cast<std::chrono::milliseconds>(wall * fractions[k]);
      stopped += RunAndStop(Sub(c.args, work), delay, sig);
      const Files now = Snapshot(work);
      for (const auto& [rel, bytes] : old)
        EXPECT_TRUE(now.count(rel)) << c.name << ", stopped at " << fractions[k] << ": the old " << rel << " is gone";
      for (const auto& [rel, bytes] : now) {
        if (old.count(rel) && old.at(rel) == bytes) continue;
        std::string why;
        EXPECT_TRUE(reference.count(rel) && CompleteLike(work + "/" + rel, ref + "/" + rel, &why))
            << c.name << ", " << (sig == SIGINT ? "SIGINT" : "SIGKILL") << " at " << fractions[k] * 100 << " %: " << rel
            << " is neither the old output nor a complete new one (" << why << ")";
      }
      old = now;  // what a later stop must keep
    }
    EXPECT_GE(stopped, 2) << c.name << ": too few stops landed while it ran";

    r = RunMocap(Sub(c.args, work));
    ASSERT_EQ(r.exit_code, 0) << c.name << " rerun: " << r.out << r.err;
    std::vector<std::string> temporaries;
    const Files done = Snapshot(work, &temporaries);
    for (const auto& [rel, bytes] : reference) {
      std::string why;
      EXPECT_TRUE(done.count(rel) && CompleteLike(work + "/" + rel, ref + "/" + rel, &why))
          << c.name << " rerun: " << rel << " (" << why << ")";
    }
    EXPECT_TRUE(temporaries.empty()) << c.name << ": the rerun left " << temporaries.size()
                                     << " temporaries, the first " << temporaries.front();
  }

  static inline std::string* dir_ = nullptr;
  static inline std::string* error_ = new std::string;
};

// The older output of a command writing one file: another valid file of its kind.
std::function<void(const std::string&)> SeedWith(std::vector<std::pair<std::string, std::string>> copies) {
  return [copies](const std::string& dir) {
    for (const auto& [from, to] : copies) fs::copy_file(from, dir + "/" + to, fs::copy_options::overwrite_existing);
  };
}

TEST_F(Interrupt, Studio) {
  const std::string walk = testing::SourceFile("data/assets/cmu_131_01_start_walk_stop.bvh");
  const std::vector<std::string> base = {"studio", "--motion",         walk,    "--size", "320x240", "--cameras",
                                         "4",      "--no-calibration", "--out", "@/take"};
  std::vector<std::string> args = base, older = base;
  args.insert(args.end(), {"--seconds", "1.5"});
  older.insert(older.end(), {"--seconds", "0.5"});
  Check({"studio", args, [older](const std::string& dir) {
           const auto r = RunMocap(Sub(older, dir));
           ASSERT_EQ(r.exit_code, 0) << r.err;
         }});
}

TEST_F(Interrupt, Track) {
  Check({"track",
         {"track", Take(), "--out", "@/markers.c3d", "--report", "@/report.json"},
         SeedWith({{Take() + "/truth/markers.c3d", "markers.c3d"}, {Dir() + "/r.json", "report.json"}})});
}

TEST_F(Interrupt, Solve) {
  Check({"solve",
         {"solve", Dir() + "/markers.c3d", "--out", "@/solved.glb"},
         SeedWith({{Dir() + "/stocky.glb", "solved.glb"}, {Dir() + "/r.json", "report.json"}})});
}

TEST_F(Interrupt, Play) {
  const std::string older = testing::TempDir();
  const auto r =
      RunMocap({"play", "builtin:pman-walk", "--out", older + "/torus.mp4", "--size", "160x90", "--seconds", "1"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  Check({"play",
         {"play", Dir() + "/solved.glb", "--out", "@/torus.mp4", "--size", "320x180", "--seconds", "3"},
         SeedWith({{older + "/torus.mp4", "torus.mp4"}})});
}

TEST_F(Interrupt, Run) {
  Check({"run",
         {"run", Take(), "--to", Dir() + "/stocky.glb", "--out", "@", "--seconds", "1", "--size", "160x90", "--force"},
         [](const std::string& dir) {
           const auto r = RunMocap({"run", Take(), "--to", Dir() + "/stocky.glb", "--out", dir, "--seconds", "0.5",
                                    "--size", "96x54", "--no-html"});
           ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
         }});
}

}  // namespace
}  // namespace mocap
