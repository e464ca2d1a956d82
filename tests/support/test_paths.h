// Where test inputs live. Real shared files are read from ../shared/data/real
// (never copied when their licence forbids); tests that need one skip with a
// message when it is absent.
#pragma once

#include <gtest/gtest.h>

#include <string>

namespace mocap::testing {

// Path under ../shared/data/real, or "" when that file does not exist.
std::string SharedFile(const std::string& relative);
// Path under tests/ (fixtures copied into the repo).
std::string TestFile(const std::string& relative);
// Path under the source tree.
std::string SourceFile(const std::string& relative);
// A fresh empty directory for this test's outputs (under the build tree's tmp).
std::string TempDir();
// Writes `bytes` to `path` as they are (creating its folder); reads a whole
// file back ("" when it cannot be read). For fixtures made on the fly.
void WriteBytes(const std::string& path, const std::string& bytes);
std::string ReadBytes(const std::string& path);

}  // namespace mocap::testing

// Skips the current test when a shared real file is absent.
#define MOCAP_SHARED_OR_SKIP(var, relative)                                              \
  const std::string var = ::mocap::testing::SharedFile(relative);                        \
  if (var.empty()) GTEST_SKIP() << "shared data file absent: ../shared/data/real/" << (relative)
