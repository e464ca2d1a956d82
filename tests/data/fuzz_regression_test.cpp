// Inputs the fuzzers (fuzz/*_fuzz.cpp, scripts/fuzz) once crashed on, replayed
// through the same readers: each must be refused with one line. The files
// live in tests/data/fuzz_regressions/<target>/ and seed the fuzz corpora too;
// their first byte is the target's selector where the fuzz target has one.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "data/board.h"
#include "data/c3d.h"
#include "data/camera_files.h"
#include "data/model_files.h"
#include "data/mot.h"
#include "data/osim.h"
#include "tests/support/test_paths.h"

namespace mocap {
namespace {

std::string Slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

void ExpectOneLineRefusal(const Status& s, const std::string& file) {
  ASSERT_FALSE(s.ok()) << file;
  EXPECT_FALSE(s.message().empty()) << file;
  EXPECT_EQ(s.message().find('\n'), std::string::npos) << file << ": " << s.message();
}

std::vector<std::string> Inputs(const std::string& target) {
  std::vector<std::string> out;
  for (const auto& e : std::filesystem::directory_iterator(testing::TestFile("data/fuzz_regressions/" + target)))
    out.push_back(e.path().string());
  EXPECT_FALSE(out.empty()) << target;
  return out;
}

TEST(FuzzRegression, CameraFiles) {
  for (const std::string& f : Inputs("camera_fuzz")) {
    const std::string bytes = Slurp(f);
    static const char* const kNames[] = {"fuzz.yaml", "fuzz.toml", "fuzz.qca.txt"};
    CameraRig rig;
    ExpectOneLineRefusal(ParseCameraRig(kNames[static_cast<uint8_t>(bytes[0]) % 3], bytes.substr(1), &rig), f);
  }
}

TEST(FuzzRegression, ModelJson) {
  for (const std::string& f : Inputs("model_json_fuzz")) {
    const std::string text = Slurp(f).substr(1);
    Skeleton skeleton;
    ExpectOneLineRefusal(ParseSkeletonJson("fuzz.json", text, &skeleton), f);
    BoardLayout board;
    ExpectOneLineRefusal(ParseBoardJson("fuzz.json", text, &board), f);
  }
}

TEST(FuzzRegression, OpenSimFiles) {
  for (const std::string& f : Inputs("osim_fuzz")) {
    const std::string bytes = Slurp(f);
    const std::string text = bytes.substr(1);
    switch (static_cast<uint8_t>(bytes[0]) % 3) {
      case 0: {
        OsimModel model;
        ExpectOneLineRefusal(ParseOsimModel("fuzz.osim", text, &model), f);
        break;
      }
      case 1: {
        OsimIkSetup setup;
        const Status s = ParseOsimIkSetup("fuzz.xml", text, &setup);
        ExpectOneLineRefusal(s, f);
        break;
      }
      default: {
        MotTable table;
        ExpectOneLineRefusal(ParseMot("fuzz.mot", text, &table), f);
      }
    }
  }
}

// Whole C3D files (no selector byte): frame counts in the hundreds of millions
// with no point or analog data, which took the reader minutes of empty loops.
TEST(FuzzRegression, C3dFramesWithoutData) {
  for (const std::string& f : Inputs("c3d_fuzz")) {
    const std::string bytes = Slurp(f);
    C3dFile file;
    const Status s = ParseC3d("fuzz.c3d", reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size(), &file);
    ExpectOneLineRefusal(s, f);
    EXPECT_NE(s.message().find("no point or analog data"), std::string::npos) << f << ": " << s.message();
  }
}

}  // namespace
}  // namespace mocap
