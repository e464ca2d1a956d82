// data/io: atomic writes and the sweep of temporaries that stopped runs left.
#include "data/io.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include "tests/support/test_paths.h"

namespace mocap {
namespace {

namespace fs = std::filesystem;

// The pid of a process that has exited and been reaped.
pid_t DeadPid() {
  const pid_t pid = fork();
  if (pid == 0) _exit(0);
  int status = 0;
  waitpid(pid, &status, 0);
  return pid;
}

TEST(Io, WriteFileAtomicReplacesTheOldFileAndLeavesNoTemporary) {
  const std::string dir = testing::TempDir(), path = dir + "/out.json";
  testing::WriteBytes(path, "old");
  ASSERT_TRUE(WriteFileAtomic(path, "new").ok());
  EXPECT_EQ(testing::ReadBytes(path), "new");
  int entries = 0;
  for (const auto& e : fs::directory_iterator(dir)) entries += e.exists();
  EXPECT_EQ(entries, 1);
  const Status s = WriteFileAtomic(dir + "/no/such/folder/x.json", "x");
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find(dir + "/no/such/folder/x.json"), std::string::npos) << s.message();
}

TEST(Io, RemoveStaleTemporariesTakesOnlyThoseOfDeadProcesses) {
  const std::string dir = testing::TempDir();
  const std::string dead = std::to_string(DeadPid()), self = std::to_string(::getpid());
  // What stopped runs leave: WriteFileAtomic's, the video writer's (file and PNG
  // folder), the studio's folder.
  for (const std::string& name :
       {"out.glb.tmp-" + dead + "-0", ".torus.tmp-" + dead + ".mp4", "png.tmp-" + dead, ".studio-tmp-" + dead})
    testing::WriteBytes(
        dir + "/" + name + (name.find("png") == 0 || name.find("studio") != std::string::npos ? "/inner.png" : ""),
        "x");
  // What must stay: a running process's temporaries (this one's, pid 1's) and
  // files that only look similar.
  const std::vector<std::string> kept = {"out.glb.tmp-" + self + "-3", ".video.tmp-1.mp4", "notes.tmp-draft",
                                         "attempt-tmp-.txt",           "stmp-" + dead,     "out.glb"};
  for (const std::string& name : kept) testing::WriteBytes(dir + "/" + name, "k");
  RemoveStaleTemporaries(dir);
  std::vector<std::string> left;
  for (const auto& e : fs::directory_iterator(dir)) left.push_back(e.path().filename().string());
  std::sort(left.begin(), left.end());
  std::vector<std::string> expected = kept;
  std::sort(expected.begin(), expected.end());
  EXPECT_EQ(left, expected);
  RemoveStaleTemporaries(dir + "/absent");  // no folder: nothing to do, no throw
}

}  // namespace
}  // namespace mocap
