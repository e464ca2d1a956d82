// The bad-input matrix across the commands: each case is a broken input or
// setting that a user can give. Each must exit 2 with exactly one line on
// stderr naming the offending file (or option) and the cause, must not crash,
// must leave an existing output byte for byte as it was and no temporary beside it.
//
// Adding a case: one entry in Cases() (a name, the files to create, the command
// line, what the error line must name, the output that must survive).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include "data/camera_files.h"
#include "data/camera_rig.h"
#include "tests/support/cli_runner.h"
#include "tests/support/test_paths.h"

namespace mocap {
namespace {

namespace fs = std::filesystem;
using testing::ReadBytes;
using testing::RunMocap;
using testing::WriteBytes;

// A valid N-camera rig looking at the origin from a ring of radius 4 m.
CameraRig RingRig(int n) {
  CameraRig rig;
  for (int i = 0; i < n; ++i) {
    Camera c;
    c.name = "cam" + std::string(i < 10 ? "0" : "") + std::to_string(i);
    c.width = 640;
    c.height = 480;
    c.K << 500, 0, 319.5, 0, 500, 239.5, 0, 0, 1;
    const double a = 2 * M_PI * i / n;
    const Eigen::Vector3d centre(4 * std::sin(a), 1.5, 4 * std::cos(a));
    const Eigen::Vector3d z = (-centre).normalized();  // looks at the origin
    const Eigen::Vector3d x = Eigen::Vector3d::UnitY().cross(z).normalized() * -1;
    const Eigen::Vector3d y = z.cross(x);
    Eigen::Matrix3d r;  // rows: camera axes in the world
    r.row(0) = x;
    r.row(1) = y;
    r.row(2) = z;
    c.cam_from_world = Rigid3d(Eigen::Quaterniond(r), -r * centre);
    rig.cameras.push_back(c);
  }
  return rig;
}

struct Case {
  std::string name;
  std::vector<std::pair<std::string, std::string>> files;  // relative path -> bytes, in the case's folder
  std::function<void(const std::string& dir)> setup;       // more set-up (valid rigs...), may be empty
  std::vector<std::string> args;                           // "@" is replaced by the case's folder
  std::string names;                                       // the error line must contain this ("@" -> folder)
  std::string output;  // pre-seeded output that must survive ("@" -> folder), "" = none
};

std::string Sub(std::string s, const std::string& dir) {
  for (size_t p = s.find('@'); p != std::string::npos; p = s.find('@', p + dir.size())) s.replace(p, 1, dir);
  return s;
}

const std::string kBvhHeader =
    "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation "
    "Yrotation\n End Site\n {\n OFFSET 0 1 0\n }\n}\n";
const std::string kTrc =
    "PathFileType\t4\t(X/Y/Z)\tm.trc\nDataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\t"
    "OrigDataStartFrame\tOrigNumFrames\n100\t100\t2\t1\tmm\t100\t1\t2\nFrame#\tTime\tLFWT\t\t\n\t\tX1\tY1\tZ1\n"
    "1\t0\t1\t2\t3\n2\t0.01\t1\t2\t3\n";

void WriteRig(const std::string& path, int n) { ASSERT_TRUE(WriteCameraRig(path, RingRig(n)).ok()) << path; }

std::vector<Case> Cases() {
  const std::string walk = testing::SourceFile("data/assets/cmu_131_01_start_walk_stop.bvh");
  std::vector<Case> c;
  // --- info: every reader, through the file it is given.
  c.push_back({"info missing file", {}, {}, {"info", "@/absent.c3d"}, "@/absent.c3d", ""});
  c.push_back({"info empty c3d", {{"e.c3d", ""}}, {}, {"info", "@/e.c3d"}, "@/e.c3d", ""});
  c.push_back({"info text under .c3d", {{"t.c3d", std::string(2048, 'a')}}, {}, {"info", "@/t.c3d"}, "@/t.c3d", ""});
  c.push_back({"info folder as file", {{"d.trc/x", "x"}}, {}, {"info", "@/d.trc"}, "@/d.trc", ""});
  c.push_back({"info unknown extension", {{"x.xyz", "x"}}, {}, {"info", "@/x.xyz"}, "@/x.xyz", ""});
  c.push_back({"info trc without header", {{"h.trc", "1\t2\t3\n"}}, {}, {"info", "@/h.trc"}, "@/h.trc", ""});
  c.push_back({"info trc frame count lies",
               {{"l.trc",
                 [] {
                   std::string s = kTrc;
                   s.replace(s.find("\t2\t1\tmm"), 7, "\t9\t1\tmm");
                   return s;
                 }()}},
               {},
               {"info", "@/l.trc"},
               "@/l.trc",
               ""});
  c.push_back({"info bvh truncated motion",
               {{"t.bvh", kBvhHeader + "MOTION\nFrames: 3\nFrame Time: 0.1\n0 0 0 0 0 0\n"}},
               {},
               {"info", "@/t.bvh"},
               "@/t.bvh",
               ""});
  c.push_back({"info bvh NaN",
               {{"n.bvh", kBvhHeader + "MOTION\nFrames: 1\nFrame Time: 0.1\n0 nan 0 0 0 0\n"}},
               {},
               {"info", "@/n.bvh"},
               "@/n.bvh",
               ""});
  c.push_back({"info bvh zero frame time",
               {{"z.bvh", kBvhHeader + "MOTION\nFrames: 1\nFrame Time: 0\n0 0 0 0 0 0\n"}},
               {},
               {"info", "@/z.bvh"},
               "@/z.bvh",
               ""});
  c.push_back({"info glb wrong version",
               {{"v.glb", std::string("glTF\x01\x00\x00\x00\x0c\x00\x00\x00", 12)}},
               {},
               {"info", "@/v.glb"},
               "@/v.glb",
               ""});
  c.push_back({"info gltf json garbage", {{"g.gltf", "{\"asset\": "}}, {}, {"info", "@/g.gltf"}, "@/g.gltf", ""});
  c.push_back({"info cameras NaN focal",
               {{"n.yaml", ""}},
               [](const std::string& dir) {
                 WriteRig(dir + "/n.yaml", 2);
                 std::string s = ReadBytes(dir + "/n.yaml");
                 const size_t k = s.find("500.");
                 ASSERT_NE(k, std::string::npos) << s;
                 s.replace(k, 4, ".nan");
                 WriteBytes(dir + "/n.yaml", s);
               },
               {"info", "@/n.yaml"},
               "@/n.yaml",
               ""});
  c.push_back({"info toml without matrix",
               {{"c.toml", "[cam_01]\nname = \"c\"\nsize = [ 640.0, 480.0]\n"}},
               {},
               {"info", "@/c.toml"},
               "@/c.toml",
               ""});
  // --- convert: inputs and outputs.
  c.push_back({"convert missing input", {}, {}, {"convert", "@/absent.bvh", "@/out.glb"}, "@/absent.bvh", "@/out.glb"});
  c.push_back({"convert truncated bvh onto an old output",
               {{"t.bvh", kBvhHeader.substr(0, 40)}},
               {},
               {"convert", "@/t.bvh", "@/out.glb"},
               "@/t.bvh",
               "@/out.glb"});
  c.push_back(
      {"convert across kinds", {{"m.trc", kTrc}}, {}, {"convert", "@/m.trc", "@/out.glb"}, "out.glb", "@/out.glb"});
  c.push_back({"convert into a missing folder",
               {{"m.trc", kTrc}},
               {},
               {"convert", "@/m.trc", "@/no/such/dir/x.c3d"},
               "@/no/such/dir",
               ""});
  c.push_back({"convert below a regular file",
               {{"m.trc", kTrc}, {"file", "x"}},
               {},
               {"convert", "@/m.trc", "@/file/x.c3d"},
               "@/file",
               ""});
  // --- studio.
  c.push_back(
      {"studio missing motion", {}, {}, {"studio", "--motion", "@/absent.bvh", "--out", "@/take"}, "@/absent.bvh", ""});
  c.push_back({"studio corrupt motion",
               {{"bad.bvh", "HIERARCHY\n"}},
               {},
               {"studio", "--motion", "@/bad.bvh", "--out", "@/take"},
               "@/bad.bvh",
               ""});
  c.push_back({"studio zero cameras",
               {},
               {},
               {"studio", "--motion", walk, "--out", "@/take", "--cameras", "0"},
               "--cameras",
               ""});
  c.push_back(
      {"studio bad size", {}, {}, {"studio", "--motion", walk, "--out", "@/take", "--size", "640x"}, "--size", ""});
  c.push_back(
      {"studio negative fps", {}, {}, {"studio", "--motion", walk, "--out", "@/take", "--fps", "-5"}, "--fps", ""});
  c.push_back({"studio marker set naming an unknown segment",
               {{"set.json", R"({"markers": [{"name": "LFWT", "segment": "tail", "offset": [0, 0, 0]}]})"}},
               {},
               {"studio", "--motion", walk, "--out", "@/take", "--markerset", "@/set.json", "--seconds", "0.1"},
               "@/set.json",
               ""});
  // --- calibrate.
  c.push_back({"calibrate missing take", {}, {}, {"calibrate", "@/absent"}, "@/absent", ""});
  c.push_back(
      {"calibrate take without footage", {{"take/videos/.keep", ""}}, {}, {"calibrate", "@/take"}, "@/take", ""});
  c.push_back({"calibrate board file garbage",
               {{"take/calibration/cam00/000000.png", "not a png"}, {"board.json", "{"}},
               {},
               {"calibrate", "@/take", "--board", "@/board.json"},
               "@/board.json",
               ""});
  c.push_back({"calibrate unreadable PNG",
               {{"take/calibration/cam00/000000.png", "not a png"}},
               {},
               {"calibrate", "@/take", "--out", "@/cams.yaml"},
               "000000.png",
               "@/cams.yaml"});
  // --- solve.
  c.push_back(
      {"solve missing markers", {}, {}, {"solve", "@/absent.c3d", "--out", "@/m.glb"}, "@/absent.c3d", "@/m.glb"});
  c.push_back({"solve markers of another marker set",
               {{"m.trc",
                 [] {
                   std::string s = kTrc;
                   s.replace(s.find("LFWT"), 4, "XXXX");
                   return s;
                 }()}},
               {},
               {"solve", "@/m.trc", "--out", "@/m.glb"},
               "@/m.trc",
               "@/m.glb"});
  c.push_back(
      {"solve marker set naming an unknown segment",
       {{"m.trc", kTrc}, {"set.json", R"({"markers": [{"name": "LFWT", "segment": "tail", "offset": [0, 0, 0]}]})"}},
       {},
       {"solve", "@/m.trc", "--markerset", "@/set.json", "--out", "@/m.glb"},
       "@/set.json",
       "@/m.glb"});
  c.push_back({"solve corrupt static trial",
               {{"m.trc", kTrc}, {"s.c3d", std::string(700, '\0')}},
               {},
               {"solve", "@/m.trc", "--static", "@/s.c3d", "--out", "@/m.glb"},
               "@/s.c3d",
               "@/m.glb"});
  c.push_back({"solve corrupt subject",
               {{"m.trc", kTrc}, {"subject.json", "[1, 2"}},
               {},
               {"solve", "@/m.trc", "--subject", "@/subject.json", "--out", "@/m.glb"},
               "@/subject.json",
               "@/m.glb"});
  c.push_back(
      {"solve unknown output format", {{"m.trc", kTrc}}, {}, {"solve", "@/m.trc", "--out", "@/m.fbx"}, "@/m.fbx", ""});
  // --- triangulate.
  c.push_back({"triangulate fewer sources than cameras",
               {{"a.csv", "frame,label,x,y\n0,LFWT,1,2\n"}},
               [](const std::string& dir) { WriteRig(dir + "/cams.yaml", 4); },
               {"triangulate", "@/cams.yaml", "--points2d", "@/a.csv", "--out", "@/t.trc"},
               "--points2d",
               "@/t.trc"});
  c.push_back({"triangulate NaN camera",
               {{"a.csv", "frame,label,x,y\n0,LFWT,1,2\n"}},
               [](const std::string& dir) {
                 WriteRig(dir + "/cams.yaml", 2);
                 std::string s = ReadBytes(dir + "/cams.yaml");
                 const std::string cx = "3.1950000000000000e+02";  // how FileStorage writes 319.5
                 const size_t k = s.find(cx);
                 ASSERT_NE(k, std::string::npos) << s;
                 s.replace(k, cx.size(), ".nan");
                 WriteBytes(dir + "/cams.yaml", s);
               },
               {"triangulate", "@/cams.yaml", "--points2d", "@/a.csv", "--points2d", "@/a.csv", "--out", "@/t.trc"},
               "@/cams.yaml",
               "@/t.trc"});
  c.push_back({"triangulate CSV garbage",
               {{"a.csv", "frame,label,x,y\n0,LFWT,one,2\n"}},
               [](const std::string& dir) { WriteRig(dir + "/cams.yaml", 2); },
               {"triangulate", "@/cams.yaml", "--points2d", "@/a.csv", "--points2d", "@/a.csv", "--out", "@/t.trc"},
               "@/a.csv",
               "@/t.trc"});
  c.push_back({"triangulate missing JSON folder",
               {},
               [](const std::string& dir) { WriteRig(dir + "/cams.yaml", 2); },
               {"triangulate", "@/cams.yaml", "--points2d", "@/absent", "--points2d", "@/absent", "--out", "@/t.trc"},
               "@/absent",
               "@/t.trc"});
  c.push_back({"triangulate label twice in a frame",
               {{"a.csv", "frame,label,x,y\n0,LFWT,1,2\n0,LFWT,3,4\n"}},
               [](const std::string& dir) { WriteRig(dir + "/cams.yaml", 2); },
               {"triangulate", "@/cams.yaml", "--points2d", "@/a.csv", "--points2d", "@/a.csv", "--out", "@/t.trc"},
               "@/a.csv",
               "@/t.trc"});
  // --- label: both sets, a template with too few markers, NaN / inf, no points at all.
  c.push_back({"label both markerset and template",
               {{"in.trc", kTrc}, {"s.json", "{}"}, {"t.trc", kTrc}},
               {},
               {"label", "@/in.trc", "--markerset", "@/s.json", "--template", "@/t.trc", "--out", "@/out.c3d"},
               "--template",
               "@/out.c3d"});
  c.push_back({"label template of fewer than 4 markers",
               {{"in.trc", kTrc}, {"t.trc", kTrc}},
               {},
               {"label", "@/in.trc", "--template", "@/t.trc", "--out", "@/out.c3d"},
               "@/t.trc",
               "@/out.c3d"});
  c.push_back({"label NaN coordinate",
               {{"n.trc",
                 [] {
                   std::string s = kTrc;
                   s.replace(s.rfind("\t1\t2\t3"), 6, "\tnan\t2\t3");
                   return s;
                 }()}},
               {},
               {"label", "@/n.trc", "--out", "@/out.c3d"},
               "@/n.trc",
               "@/out.c3d"});
  c.push_back({"label inf coordinate",
               {{"i.trc",
                 [] {
                   std::string s = kTrc;
                   s.replace(s.rfind("\t1\t2\t3"), 6, "\t1e999\t2\t3");
                   return s;
                 }()}},
               {},
               {"label", "@/i.trc", "--out", "@/out.c3d"},
               "@/i.trc",
               "@/out.c3d"});
  c.push_back({"label no points at all",
               {{"e.trc",
                 [] {
                   std::string s = kTrc;
                   s.replace(s.find("1\t0\t1\t2\t3"), 9, "1\t0\t\t\t");
                   s.replace(s.find("2\t0.01\t1\t2\t3"), 12, "2\t0.01\t\t\t");
                   return s;
                 }()}},
               {},
               {"label", "@/e.trc", "--out", "@/out.c3d"},
               "@/e.trc",
               "@/out.c3d"});
  return c;
}

TEST(BadInput, EveryCaseExitsTwoWithOneLineAndLosesNothing) {
  const std::vector<Case> cases = Cases();
  EXPECT_GE(cases.size(), 40u) << "the matrix should cover at least 40 cases";
  const std::string root = testing::TempDir();
  int index = 0;
  for (const Case& k : cases) {
    SCOPED_TRACE(k.name);
    const std::string dir = root + "/case" + std::to_string(index++);
    fs::create_directories(dir);
    for (const auto& [rel, bytes] : k.files) WriteBytes(dir + "/" + rel, bytes);
    if (k.setup) k.setup(dir);
    const std::string output = Sub(k.output, dir);
    if (!output.empty()) WriteBytes(output, "previous result");
    std::vector<std::string> args;
    for (const std::string& a : k.args) args.push_back(Sub(a, dir));
    const auto r = RunMocap(args);
    EXPECT_EQ(r.exit_code, 2) << r.out << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_NE(r.err.find(Sub(k.names, dir)), std::string::npos)
        << "the line should name " << Sub(k.names, dir) << ": " << r.err;
    if (!output.empty()) {
      EXPECT_EQ(ReadBytes(output), "previous result");
    }
    for (const auto& entry : fs::recursive_directory_iterator(dir)) {
      EXPECT_EQ(entry.path().filename().string().find(".tmp"), std::string::npos) << entry.path();
    }
  }
}

}  // namespace
}  // namespace mocap
