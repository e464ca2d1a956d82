// The command line as a user meets it: exit codes, one-line errors, outputs
// that are complete or absent, and the facts `info` prints for real files.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "tests/support/cli_runner.h"
#include "tests/support/test_paths.h"

namespace mocap {
namespace {

using testing::ReadBytes;
using testing::RunMocap;
using testing::WriteBytes;
namespace fs = std::filesystem;

int CountLines(const std::string& s) { return static_cast<int>(std::count(s.begin(), s.end(), '\n')); }

TEST(Cli, VersionNamesTheLibraries) {
  const auto r = RunMocap({"--version"});
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.out.find("mocap "), std::string::npos);
  EXPECT_NE(r.out.find("OpenCV 4."), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("Ceres 2."), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("Mesa"), std::string::npos) << r.out;
}

TEST(Cli, EverySubcommandHasHelp) {
  for (const char* sub : {"info", "convert", "demo", "studio", "calibrate", "solve", "triangulate", "label"}) {
    const auto r = RunMocap({sub, "--help"});
    EXPECT_EQ(r.exit_code, 0) << sub;
    EXPECT_NE(r.out.find("Usage"), std::string::npos) << sub << ": " << r.out;
  }
}

TEST(Cli, UsageErrorsExitTwoWithOneLine) {
  for (const std::vector<std::string>& args : std::vector<std::vector<std::string>>{
           {"info"}, {"frobnicate"}, {"convert", "a.c3d"}, {"info", "x.bvh", "--units", "furlongs"}, {"label"}}) {
    const auto r = RunMocap(args);
    EXPECT_EQ(r.exit_code, 2) << args[0];
    EXPECT_EQ(CountLines(r.err), 1) << r.err;
  }
}

struct InfoCase {
  const char* file;
  std::vector<std::pair<const char*, nlohmann::json>> facts;  // from the MANIFESTs
};

TEST(Cli, InfoPrintsTheManifestFactsOfEveryRealFile) {
  const std::vector<InfoCase> cases = {
      {"c3d/cmu_85_02.c3d", {{"markers", 41}, {"frames", 810}, {"rate_hz", 120.0}, {"processor", "Intel"}}},
      {"c3d/ezc3d_Vicon.c3d", {{"markers", 51}, {"frames", 580}, {"rate_hz", 100.0}, {"analog_channels", 38}}},
      {"c3d/ezc3d_Qualisys.c3d",
       {{"markers", 55},
        {"frames", 340},
        {"rate_hz", 200.0},
        {"analog_channels", 69},
        {"first_frame", 705},
        {"last_frame", 1044},
        {"valid_samples", 18700}}},
      {"c3d/pycgm_Sample_Static.c3d", {{"markers", 141}, {"frames", 275}, {"rate_hz", 100.0}}},
      {"opensim_gait2354_subject01/subject01_walk1.trc", {{"markers", 41}, {"frames", 151}, {"rate_hz", 60.0}}},
      {"bvh/cmu_131_01_start_walk_stop.bvh", {{"joints", 31}, {"end_sites", 7}, {"channels", 96}, {"frames", 994}}},
      {"bvh/bvhpython_test_mocapbank.bvh", {{"joints", 19}, {"end_sites", 5}, {"channels", 60}, {"frames", 455}}},
      {"gltf/CesiumMan.glb", {{"joints", 19}, {"vertices", 3273}, {"triangles", 4672}, {"keys", 48}}},
      {"gltf/RiggedFigure_blender_reexport.glb", {{"joints", 19}, {"vertices", 372}, {"triangles", 256}}},
      {"multicam_pose2sim_demo/calibration/Calib_qualisys.toml", {{"cameras", 4}}},
  };
  for (const InfoCase& c : cases) {
    // The GPL ezc3d files stay in ../shared; the rest are in the repo.
    const std::string path = std::string(c.file).find("ezc3d_") != std::string::npos ? testing::SharedFile(c.file)
                                                                                     : testing::RealFile(c.file);
    if (path.empty()) {
      std::cout << "skipping absent GPL file " << c.file << "\n";
      continue;
    }
    const auto r = RunMocap({"info", path, "--json"});
    ASSERT_EQ(r.exit_code, 0) << c.file << ": " << r.err;
    const nlohmann::json j = nlohmann::json::parse(r.out);
    for (const auto& [key, value] : c.facts) EXPECT_EQ(j[key], value) << c.file << " " << key;
    const auto text = RunMocap({"info", path});
    EXPECT_EQ(text.exit_code, 0);
    EXPECT_NE(text.out.find("frames: ") == std::string::npos && text.out.find("cameras: ") == std::string::npos, true)
        << text.out;
  }
}

TEST(Cli, ConvertC3dToTrcAndBack) {
  MOCAP_REAL_FILE(c3d, "c3d/cmu_85_02.c3d");
  const std::string dir = testing::TempDir();
  ASSERT_EQ(RunMocap({"convert", c3d, dir + "/a.trc"}).exit_code, 0);
  ASSERT_EQ(RunMocap({"convert", dir + "/a.trc", dir + "/b.c3d"}).exit_code, 0);
  const auto a = nlohmann::json::parse(RunMocap({"info", c3d, "--json"}).out);
  const auto b = nlohmann::json::parse(RunMocap({"info", dir + "/b.c3d", "--json"}).out);
  EXPECT_EQ(a["labels"], b["labels"]);
  EXPECT_EQ(a["frames"], b["frames"]);
  EXPECT_EQ(a["valid_samples"], b["valid_samples"]);
}

TEST(Cli, ConvertBvhToGlbAndBack) {
  MOCAP_REAL_FILE(bvh, "bvh/bvhpython_test_mocapbank.bvh");
  const std::string dir = testing::TempDir();
  ASSERT_EQ(RunMocap({"convert", bvh, dir + "/a.glb"}).exit_code, 0);
  ASSERT_EQ(RunMocap({"convert", dir + "/a.glb", dir + "/b.bvh"}).exit_code, 0);
  const auto a = nlohmann::json::parse(RunMocap({"info", bvh, "--json"}).out);
  // Our BVH is written in centimetres; reading it back guesses so, and --units cm agrees.
  const auto b = nlohmann::json::parse(RunMocap({"info", dir + "/b.bvh", "--json"}).out);
  EXPECT_EQ(b["units"], "cm (guessed; override with --units)");
  const auto c = nlohmann::json::parse(RunMocap({"info", dir + "/b.bvh", "--json", "--units", "cm"}).out);
  EXPECT_EQ(c["rest_height_m"], b["rest_height_m"]);
  EXPECT_EQ(a["joint_names"], b["joint_names"]);
  EXPECT_EQ(a["frames"], b["frames"]);
  EXPECT_NEAR(a["rest_height_m"].get<double>(), b["rest_height_m"].get<double>(), 1e-6);
  EXPECT_NEAR(a["root_travel_m"].get<double>(), b["root_travel_m"].get<double>(), 1e-6);
}

TEST(Cli, ConvertRefusesCrossKindAndUnknownFormats) {
  MOCAP_REAL_FILE(c3d, "c3d/cmu_85_02.c3d");
  const std::string dir = testing::TempDir();
  for (const std::string& out : {dir + "/x.glb", dir + "/x.png"}) {
    const auto r = RunMocap({"convert", c3d, out});
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_EQ(CountLines(r.err), 1) << r.err;
    EXPECT_FALSE(fs::exists(out));
  }
}

// The bad-input matrix: each malformed file gives exit 2, one line on stderr
// naming the file, and leaves an existing output untouched with no temporary beside it.
TEST(Cli, BadInputsExitTwoAndLoseNothing) {
  // A GLB header (version 2, 32 bytes) whose JSON chunk claims 65535 bytes and holds 2.
  static constexpr char kLyingChunk[] = "glTF\x02\x00\x00\x00\x20\x00\x00\x00\xff\xff\x00\x00JSON{}";
  static_assert(sizeof kLyingChunk - 1 == 22);
  const std::string dir = testing::TempDir();
  std::vector<std::pair<std::string, std::string>> bad = {
      {"empty.c3d", ""},
      {"magic.c3d", std::string(512, 'x')},
      {"empty.trc", ""},
      {"garbage.trc", "PathFileType\t4\t(X/Y/Z)\tx.trc\nnot a header\n"},
      {"brace.bvh", "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition Zposition\n"},
      {"channel.bvh",
       "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 1 Wrotation\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n0\n"},
      {"nan.bvh",
       "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 1 Xrotation\n End Site\n {\n OFFSET 0 1 0\n }\n}\n"
       "MOTION\nFrames: 1\nFrame Time: 0.1\nnan\n"},
      {"chunk.glb", std::string(kLyingChunk, sizeof kLyingChunk - 1)},
      {"not.glb", "hello"},
      {"cams.toml", "[cam_01]\nname = \"c\"\n"},
  };
  if (const std::string real = testing::RealFile("c3d/cmu_85_02.c3d"); !real.empty()) {
    const std::string bytes = ReadBytes(real);
    bad.push_back({"truncated.c3d", bytes.substr(0, bytes.size() / 2)});
    bad.push_back({"header_only.c3d", bytes.substr(0, 512)});
  }
  for (const auto& [name, bytes] : bad) {
    const std::string path = dir + "/" + name;
    WriteBytes(path, bytes);
    const auto r = RunMocap({"info", path});
    EXPECT_EQ(r.exit_code, 2) << name << ": " << r.out << r.err;
    EXPECT_EQ(CountLines(r.err), 1) << name << ": " << r.err;
    EXPECT_NE(r.err.find(path), std::string::npos) << name << ": " << r.err;
    const std::string ext = name.substr(name.rfind('.'));
    if (ext != ".toml") {
      // convert onto an existing output: the old output survives untouched.
      const std::string target = dir + "/old" +
                                 (ext == ".c3d"   ? ".trc"
                                  : ext == ".trc" ? ".c3d"
                                  : ext == ".glb" ? ".bvh"
                                                  : ".glb");
      WriteBytes(target, "previous result");
      const auto c = RunMocap({"convert", path, target});
      EXPECT_EQ(c.exit_code, 2) << name;
      EXPECT_EQ(ReadBytes(target), "previous result") << name;
    }
  }
  for (const auto& entry : fs::directory_iterator(dir))
    EXPECT_EQ(entry.path().string().find(".tmp-"), std::string::npos) << entry.path();
}

}  // namespace
}  // namespace mocap
