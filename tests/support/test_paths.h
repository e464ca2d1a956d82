// Where test inputs live. Real public files are copied into tests/data/real/
// (the layout of ../shared/data/real, with its MANIFESTs) where their licence
// allows it (CMU, MIT, BSD, CC BY, CC BY-SA), so a fresh clone tests them. The
// GPL files (the ezc3d samples) stay out of the repo: they are read from
// ../shared/data/real, and a test that needs one skips, naming the file, when
// it is absent. tests/data/real/README.md lists what is copied.
#pragma once

#include <gtest/gtest.h>

#include <string>

namespace mocap::testing {

// A real file by its path in the shared layout ("c3d/cmu_85_02.c3d"): the
// in-repo copy under tests/data/real (permissive licences), "" when absent.
std::string RealFile(const std::string& relative);
// A GPL real file (the ezc3d samples), only ever read from
// ../shared/data/real; "" when the shared set is not beside the clone.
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

// An in-repo real file; the test fails (it never skips) when the copy is missing.
#define MOCAP_REAL_FILE(var, relative)                          \
  const std::string var = ::mocap::testing::RealFile(relative); \
  if (var.empty()) FAIL() << "in-repo real file missing: tests/data/real/" << (relative)

// Skips the current test when a GPL file is absent (../shared/data/real is
// not beside the clone): those are never copied into the repo.
#define MOCAP_SHARED_OR_SKIP(var, relative)                             \
  const std::string var = ::mocap::testing::SharedFile(relative);       \
  if (var.empty())                                                      \
  GTEST_SKIP() << "GPL file absent: ../shared/data/real/" << (relative) \
               << " (not copied into tests/data/real: put the shared set beside the clone)"
