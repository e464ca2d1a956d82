// `mocap report` (app/report_html.h): bad inputs refused with one line; on a
// real `mocap run` output the page has every section and its figures agree
// with report.json and with counts made here from the files; missing pieces
// become "not available" sections; headless Chromium renders it with no
// console errors.
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>
#include <vector>

#include "data/formats.h"
#include "tests/support/cli_runner.h"
#include "tests/support/test_paths.h"

namespace mocap {
namespace {

namespace fs = std::filesystem;
using testing::RunMocap;

std::string Slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

size_t Count(const std::string& text, const std::string& what) {
  size_t n = 0;
  for (size_t p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
  return n;
}

// data-figure="NAME">VALUE< cells of the page.
std::map<std::string, double> Figures(const std::string& html) {
  std::map<std::string, double> out;
  const std::regex re("data-figure=\"([^\"]+)\">([^<]*)<");
  for (auto it = std::sregex_iterator(html.begin(), html.end(), re); it != std::sregex_iterator(); ++it) {
    const std::string v = (*it)[2];
    out[(*it)[1]] = v == "—" ? NAN : std::strtod(v.c_str(), nullptr);
  }
  return out;
}

const nlohmann::json* Stage(const nlohmann::json& report, const std::string& name) {
  for (const auto& s : report["stages"])
    if (s.value("stage", "") == name) return &s;
  return nullptr;
}

std::vector<uint8_t> Base64Decode(const std::string& s) {
  std::vector<uint8_t> out;
  uint32_t acc = 0;
  int bits = 0;
  for (char c : s) {
    int v = c >= 'A' && c <= 'Z'   ? c - 'A'
            : c >= 'a' && c <= 'z' ? c - 'a' + 26
            : c >= '0' && c <= '9' ? c - '0' + 52
            : c == '+'             ? 62
            : c == '/'             ? 63
                                   : -1;
    if (v < 0) break;
    acc = (acc << 6) | v;
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(static_cast<uint8_t>(acc >> bits));
    }
  }
  return out;
}

TEST(ReportHtml, RefusesBadInput) {
  const std::string dir = testing::TempDir();
  auto one_line = [](const testing::CliResult& r) { return std::count(r.err.begin(), r.err.end(), '\n') == 1; };
  auto r = RunMocap({"report", dir + "/absent"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(one_line(r)) << r.err;
  EXPECT_NE(r.err.find(dir + "/absent"), std::string::npos) << r.err;
  // A folder without report.json.
  r = RunMocap({"report", dir});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(one_line(r)) << r.err;
  EXPECT_NE(r.err.find("report.json"), std::string::npos) << r.err;
  // JSON that is not a report; a report cut short; an entry without its stage name.
  for (const std::string text : {"{\"foo\": 1}", "[1, 2]", "{\"stages\": [{\"stage\": \"tr",
                                 "{\"stages\": [{\"x\": 1}]}", "\x01\x02not json at all"}) {
    std::ofstream(dir + "/report.json", std::ios::binary) << text;
    r = RunMocap({"report", dir});
    EXPECT_EQ(r.exit_code, 2) << text;
    EXPECT_TRUE(one_line(r)) << r.err;
    EXPECT_NE(r.err.find(dir + "/report.json"), std::string::npos) << r.err;
  }
  EXPECT_FALSE(fs::exists(dir + "/report.html"));
  // Invalid options.
  std::ofstream(dir + "/report.json") << "{\"stages\": []}";
  r = RunMocap({"report", dir, "--stills", "99"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(one_line(r)) << r.err;
  EXPECT_FALSE(fs::exists(dir + "/report.html"));
  // An empty report is a report: every section says why it is not available.
  r = RunMocap({"report", dir});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string html = Slurp(dir + "/report.html");
  for (const char* id : {"cameras", "coverage", "residuals", "angles", "feet", "stills"})
    EXPECT_NE(html.find("<section id=\"" + std::string(id) + "\" class=\"na\">"), std::string::npos) << id;
}

// The calibrate entry's coverage per camera becomes a table with its figures,
// the under-covered camera marked as such.
TEST(ReportHtml, CalibrationCoverageIsShownPerCamera) {
  const std::string dir = testing::TempDir();
  std::ofstream(dir + "/report.json") << R"({"stages": [{"stage": "calibrate", "ok": true, "max_rms_px": 1.0,
    "per_camera": [
      {"name": "cam01", "rms_px": 0.05, "coverage": 0.91, "corner_regions": [true, true, true, true],
       "radial_reach": 0.88, "under_covered": false, "distortion_terms": "k1 k2 p1 p2 k3"},
      {"name": "cam02", "rms_px": 0.07, "coverage": 0.28, "corner_regions": [false, true, false, false],
       "radial_reach": 0.39, "under_covered": true, "distortion_terms": "k1 k2 p1 p2"}]}]})";
  const auto r = RunMocap({"report", dir});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string html = Slurp(dir + "/report.html");
  const auto fig = Figures(html);
  ASSERT_TRUE(fig.count("cameras.calibration.cam01.coverage")) << html;
  EXPECT_EQ(fig.at("cameras.calibration.cam01.coverage"), 91);
  EXPECT_EQ(fig.at("cameras.calibration.cam02.coverage"), 28);
  EXPECT_NEAR(fig.at("cameras.calibration.cam02.radial_reach"), 0.39, 1e-9);
  EXPECT_NE(html.find("<td>cam02</td>"), std::string::npos);
  EXPECT_NE(html.find("1 of 4"), std::string::npos);
  EXPECT_NE(html.find("under-covered"), std::string::npos);
  EXPECT_NE(html.find("<td>k1 k2 p1 p2</td>"), std::string::npos);
}

// One short studio take through `mocap run`, shared by the tests below.
class ReportHtmlRun : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(testing::TempDir());
    const std::string take = *dir_ + "/take", rig = *dir_ + "/stocky.glb";
    auto r = RunMocap({"studio", "--motion", testing::SourceFile("data/assets/cmu_131_01_start_walk_stop.bvh"), "--out",
                       take, "--seconds", "1", "--size", "640x480", "--no-calibration"});
    if (r.exit_code != 0) return Fail("studio: " + r.err);
    fs::copy_file(take + "/truth/cameras.yaml", take + "/cameras.yaml");  // no calibrate stage
    r = RunMocap({"rig", "--preset", "stocky", "--out", rig});
    if (r.exit_code != 0) return Fail("rig: " + r.err);
    r = RunMocap({"run", take, "--to", rig, "--out", *dir_ + "/out", "--seconds", "0.5", "--size", "160x90"});
    if (r.exit_code != 0) return Fail("run: " + r.out + r.err);
    r = RunMocap({"report", *dir_ + "/out"});
    if (r.exit_code != 0) return Fail("report: " + r.err);
    *out_ = r.out;
  }
  static void Fail(const std::string& why) { *error_ = why; }
  void SetUp() override { ASSERT_TRUE(error_->empty()) << *error_; }
  static std::string Out() { return *dir_ + "/out"; }
  static inline std::string* dir_ = nullptr;
  static inline std::string* error_ = new std::string;
  static inline std::string* out_ = new std::string;
};

TEST_F(ReportHtmlRun, EverySectionWithFiguresThatAgree) {
  const std::string html = Slurp(Out() + "/report.html");
  ASSERT_FALSE(html.empty());
  EXPECT_NE(out_->find("report.html: "), std::string::npos) << *out_;
  for (const char* id : {"gates", "cameras", "coverage", "residuals", "angles", "feet", "stills", "stages"})
    EXPECT_NE(html.find("<section id=\"" + std::string(id) + "\">"), std::string::npos) << id;
  // No calibrate stage ran (the take brought cameras.yaml): said so, not an error.
  EXPECT_NE(html.find("not available: calibration reprojection"), std::string::npos);
  EXPECT_EQ(html.find("<script"), std::string::npos);
  EXPECT_EQ(html.find("http://"), html.find("http://www.w3.org/2000/svg"));  // nothing fetched from outside

  const auto fig = Figures(html);
  std::ifstream in(Out() + "/report.json");
  const nlohmann::json report = nlohmann::json::parse(in);
  const nlohmann::json *track = Stage(report, "track"), *solve = Stage(report, "solve"),
                       *retarget = Stage(report, "retarget");
  ASSERT_TRUE(track && solve && retarget) << report;
  auto at = [&](const std::string& k) {
    auto it = fig.find(k);
    EXPECT_NE(it, fig.end()) << k;
    return it == fig.end() ? NAN : it->second;
  };

  // Coverage against a count made here from the markers file.
  MarkerTrajectories markers;
  ASSERT_TRUE(ReadMarkerFile(Out() + "/markers.c3d", &markers).ok());
  const double valid = static_cast<double>(markers.CountValid()) / (markers.num_frames * markers.num_markers());
  EXPECT_NEAR(at("coverage.valid_fraction"), valid, 0.5e-4);
  int gaps = 0;
  for (int m = 0; m < markers.num_markers(); ++m)
    for (int f = 0; f < markers.num_frames; ++f) gaps += !markers.valid(f, m) && (f == 0 || markers.valid(f - 1, m));
  EXPECT_EQ(at("coverage.gaps"), gaps);

  // The residual recomputed by FK of solved.glb equals the solve's own RMS and max.
  const double solve_rms = (*solve)["marker_rms_mm"].get<double>(), solve_max = (*solve)["marker_max_mm"].get<double>();
  EXPECT_NEAR(at("residual.rms_mm"), solve_rms, 0.002) << "solve entry " << solve_rms;
  EXPECT_NEAR(at("residual.max_mm"), solve_max, 0.002) << "solve entry " << solve_max;
  EXPECT_NEAR(at("gate.solve.marker_rms_mm"), solve_rms, 0.005);

  // Skate recomputed from retargeted.glb and the entry's contacts equals the retarget's.
  EXPECT_NEAR(at("feet.max_skate_mm"), (*retarget)["max_skate_mm"].get<double>(), 0.002);
  EXPECT_EQ(at("feet.contacts"), static_cast<double>((*retarget)["contacts"].size()));

  // Per-camera track reprojection RMS, one cell per camera of the entry.
  for (const auto& c : (*track)["per_camera"])
    EXPECT_NEAR(at("cameras.track." + c["name"].get<std::string>() + ".rms_px"), c["reprojection_rms_px"].get<double>(),
                0.0005);

  // Truth: the studio's own motion. The solved knees and hips follow it to a few
  // degrees (calibrated subject, tracked markers); a side exchange, a time shift
  // or a wrong angle definition gives tens of degrees.
  EXPECT_NE(html.find("truth: yes"), std::string::npos);
  for (const char* j : {"hip_l", "hip_r", "knee_l", "knee_r", "elbow_l", "elbow_r"}) {
    const double rms = at(std::string("angles.") + j + ".rms_deg");
    EXPECT_TRUE(std::isfinite(rms)) << j;
    EXPECT_LT(rms, 10.0) << j;
  }
  EXPECT_TRUE(std::isfinite(at("truth.marker_rms_mm")));

  // Gates: solve and retarget passed (the run exited 0).
  EXPECT_EQ(Count(html, "<td class=\"fail\">"), 0u);
  EXPECT_GE(Count(html, "<td class=\"pass\">"), 5u);

  // Three stills, PNGs of the asked size.
  // (std::regex recurses per character: a 50 kB base64 run would overflow the stack.)
  const std::string prefix = "src=\"data:image/png;base64,";
  int stills = 0;
  for (size_t p = html.find(prefix); p != std::string::npos; p = html.find(prefix, p + 1), ++stills) {
    const size_t start = p + prefix.size(), end = html.find('"', start);
    ASSERT_NE(end, std::string::npos);
    const std::vector<uint8_t> png = Base64Decode(html.substr(start, end - start));
    ASSERT_GT(png.size(), 24u);
    EXPECT_EQ(std::string(png.begin() + 1, png.begin() + 4), "PNG");
    const uint32_t w = png[16] << 24 | png[17] << 16 | png[18] << 8 | png[19];
    const uint32_t h = png[20] << 24 | png[21] << 16 | png[22] << 8 | png[23];
    EXPECT_EQ(w, 320u);
    EXPECT_EQ(h, 180u);
    EXPECT_GT(png.size(), 5000u) << "a blank frame compresses to almost nothing";
  }
  EXPECT_EQ(stills, 3);
}

TEST_F(ReportHtmlRun, MissingFilesBecomeNotAvailable) {
  // The run's report.json with the markers file gone and no solve entry.
  const std::string dir = testing::TempDir();
  std::ifstream in(Out() + "/report.json");
  nlohmann::json report = nlohmann::json::parse(in);
  nlohmann::json stages = nlohmann::json::array();
  for (auto s : report["stages"]) {
    if (s["stage"] == "solve") continue;
    if (s["stage"] == "track") s["markers_file"] = dir + "/gone.c3d";
    stages.push_back(s);
  }
  report["stages"] = stages;
  std::ofstream(dir + "/report.json") << report.dump();
  const auto r = RunMocap({"report", dir, "--take", dir + "/no-take", "--stills", "0"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string html = Slurp(dir + "/report.html");
  EXPECT_NE(html.find("<section id=\"coverage\" class=\"na\">"), std::string::npos);
  EXPECT_NE(html.find(dir + "/gone.c3d"), std::string::npos) << "the section names the missing file";
  EXPECT_NE(html.find("<section id=\"residuals\" class=\"na\">"), std::string::npos);
  EXPECT_NE(html.find("<section id=\"feet\">"), std::string::npos) << "retargeted.glb is still there";
  EXPECT_NE(html.find("truth: none"), std::string::npos);
}

// report.json is ours but users edit it: every field of the run's report, in
// turn, given a value of another type (a number for a string, a string for a
// number, an object for an array ...). `mocap report` must then still write the
// page or refuse with one line naming report.json; never abort. A stage that
// adds its entry to such a report keeps every other entry as it was.
nlohmann::json OtherType(const nlohmann::json& v) {
  if (v.is_string()) return 7;
  if (v.is_number() || v.is_boolean()) return "seven";
  if (v.is_array()) return nlohmann::json::object({{"x", 1}});
  if (v.is_object()) return nlohmann::json::array({1, "x"});
  return nlohmann::json::array();
}

// Every field path of `j`, arrays represented by their first element only.
void FieldPaths(const nlohmann::json& j, const nlohmann::json::json_pointer& at,
                std::vector<nlohmann::json::json_pointer>* out) {
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it) {
      out->push_back(at / it.key());
      FieldPaths(it.value(), at / it.key(), out);
    }
  } else if (j.is_array() && !j.empty()) {
    out->push_back(at / 0);
    FieldPaths(j[0], at / 0, out);
  }
}

// The solve's outlying runs: none on the clean studio take, whose pattern
// fills are the tracker's flagged gap fills; a run in the entry is listed under the residual charts with its
// marker, frames and peak, and the donor when it lies in a pattern fill.
TEST_F(ReportHtmlRun, OutlyingRunsAreListed) {
  std::ifstream in(Out() + "/report.json");
  nlohmann::json report = nlohmann::json::parse(in);
  nlohmann::json* solve = nullptr;
  for (auto& s : report["stages"])
    if (s.is_object() && s.value("stage", "") == "solve") solve = &s;
  ASSERT_NE(solve, nullptr);
  ASSERT_TRUE((*solve)["outlying_runs"].is_array());
  EXPECT_TRUE((*solve)["outlying_runs"].empty()) << (*solve)["outlying_runs"].dump();
  EXPECT_EQ((*solve)["outlier_threshold_mm"], 45.0);
  // The pattern fills the solve names on the tracked take are the tracker's
  // own gap fills: every one lies in samples markers.c3d flags as filled.
  ASSERT_TRUE((*solve)["pattern_fills"].is_array());
  MarkerTrajectories tracked;
  ASSERT_TRUE(ReadMarkerFile(Out() + "/markers.c3d", &tracked).ok());
  for (const auto& fill : (*solve)["pattern_fills"]) {
    const int k = tracked.Find(fill.value("marker", ""));
    ASSERT_GE(k, 0) << fill.dump();
    for (int f = fill.value("first_frame", -1); f <= fill.value("last_frame", -2); ++f)
      EXPECT_EQ(tracked.state(f, k), SampleState::kFilled) << fill.dump() << " frame " << f;
  }
  EXPECT_EQ(Slurp(Out() + "/report.html").find("Outlying samples"), std::string::npos);

  const std::string dir = testing::TempDir() + "/outlying";
  fs::remove_all(dir);
  fs::copy(Out(), dir, fs::copy_options::recursive);
  (*solve)["outlying_runs"] = nlohmann::json::array(
      {{{"marker", "RFWT"}, {"first_frame", 12}, {"last_frame", 20}, {"peak_frame", 17}, {"peak_mm", 83.4}},
       {{"marker", "RFWT"},
        {"first_frame", 30},
        {"last_frame", 40},
        {"peak_frame", 35},
        {"peak_mm", 60.0},
        {"pattern_fill_from", "RBWT"}}});
  std::ofstream(dir + "/report.json") << report.dump();
  const auto r = RunMocap({"report", dir, "--stills", "0"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string html = Slurp(dir + "/report.html");
  EXPECT_NE(html.find("Outlying samples (further than 45 mm from the model; they weigh under a tenth in the fit): "
                      "RFWT frames 12-20 (peak 83.4 mm at 17); RFWT frames 30-40 (peak 60.0 mm at 35), in a pattern "
                      "fill from RBWT."),
            std::string::npos);
}

TEST_F(ReportHtmlRun, HandEditedReportNeverAborts) {
  std::ifstream in(Out() + "/report.json");
  const nlohmann::json report = nlohmann::json::parse(in);
  std::vector<nlohmann::json::json_pointer> paths;
  FieldPaths(report, nlohmann::json::json_pointer(), &paths);
  ASSERT_GT(paths.size(), 40u) << "the run's report has its stages' figures";
  const std::string dir = testing::TempDir();
  int written = 0, refused = 0;
  for (const auto& p : paths) {
    nlohmann::json edited = report;
    edited[p] = OtherType(edited[p]);
    std::ofstream(dir + "/report.json") << edited.dump();
    const auto r = RunMocap({"report", dir, "--take", dir + "/no-take", "--stills", "0"});
    ASSERT_TRUE(r.exit_code == 0 || r.exit_code == 2) << p.to_string() << ": exit " << r.exit_code << "\n" << r.err;
    if (r.exit_code == 2) {
      ++refused;
      EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << p.to_string() << ": " << r.err;
      EXPECT_NE(r.err.find(dir + "/report.json"), std::string::npos) << p.to_string() << ": " << r.err;
    } else {
      ++written;
      EXPECT_NE(Slurp(dir + "/report.html").find("</html>"), std::string::npos) << p.to_string();
    }
  }
  std::printf("%zu edits: %d pages written, %d refused with their place\n", paths.size(), written, refused);
  EXPECT_GT(written, refused) << "a wrong figure costs its own section, not the page";

  // The solve adds its entry to a report whose other entries are broken.
  nlohmann::json broken = report;
  broken["stages"].push_back({{"stage", 5}, {"status", nullptr}});
  broken["stages"].push_back("not an entry");
  std::ofstream(dir + "/report.json") << broken.dump();
  const auto r =
      RunMocap({"solve", Out() + "/markers.c3d", "--out", dir + "/solved.glb", "--report", dir + "/report.json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ifstream again(dir + "/report.json");
  const nlohmann::json after = nlohmann::json::parse(again);
  nlohmann::json kept = nlohmann::json::array();
  for (const auto& s : broken["stages"])
    if (!(s.is_object() && s.contains("stage") && s["stage"] == "solve")) kept.push_back(s);
  ASSERT_EQ(after["stages"].size(), kept.size() + 1);
  for (size_t i = 0; i < kept.size(); ++i) EXPECT_EQ(after["stages"][i], kept[i]) << i;
  EXPECT_EQ(after["stages"].back()["stage"], "solve");
}

// `mocap solve` on a real C3D by itself (no track entry): the report draws
// the solve residual charts from the markers file the solve's entry names,
// and lists the solve's own gates and the frames over its per-frame level.
TEST(ReportHtml, SolveOfARealC3dShowsItsResiduals) {
  MOCAP_REAL_FILE(c3d, "c3d/cmu_85_02.c3d");
  const std::string dir = testing::TempDir();
  auto r = RunMocap({"solve", c3d, "--out", dir + "/motion.glb"});
  ASSERT_TRUE(r.exit_code == 0 || r.exit_code == 1) << r.err;
  std::ifstream in(dir + "/report.json");
  const nlohmann::json report = nlohmann::json::parse(in);
  const nlohmann::json* solve = Stage(report, "solve");
  ASSERT_NE(solve, nullptr);
  EXPECT_EQ(Stage(report, "track"), nullptr);
  EXPECT_EQ((*solve)["markers_file"], fs::absolute(c3d).lexically_normal().string());
  // The exit code follows the entry's gates.
  bool passed = true;
  size_t failed = 0;
  for (const auto& g : (*solve)["gates"])
    passed = passed && g["passed"].get<bool>(), failed += !g["passed"].get<bool>();
  EXPECT_EQ(r.exit_code, passed ? 0 : 1) << r.err;
  EXPECT_EQ((*solve)["status"], passed ? "ok" : "failed gate");
  if (!passed) {
    EXPECT_NE(r.err.find("quality gate failed: "), std::string::npos) << r.err;
  }
  int over = 0;
  for (const auto& f : (*solve)["per_frame_worst"]) over += f["error_mm"].get<double>() > 30.0;
  EXPECT_EQ((*solve)["frames_over_gate"]["frames"], over);
  int in_runs = 0;
  for (const auto& run : (*solve)["frames_over_gate"]["runs"])
    in_runs += run["last_frame"].get<int>() - run["first_frame"].get<int>() + 1;
  EXPECT_EQ(in_runs, over);

  // The same take against a budget it meets: 0 (and the gate's fraction as given).
  const double fraction = (*solve)["gates"][1]["value"].get<double>() / 100;
  const std::string again = dir + "/again";
  fs::create_directories(again);
  const auto ok = RunMocap({"solve", c3d, "--subject", dir + "/subject.json", "--out", again + "/motion.glb",
                            "--gate-max-fraction", std::to_string(std::min(1.0, fraction + 0.01))});
  EXPECT_EQ(ok.exit_code, (*solve)["marker_rms_mm"].get<double>() <= 10.0 ? 0 : 1) << ok.err;

  r = RunMocap({"report", dir, "--stills", "0"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string html = Slurp(dir + "/report.html");
  EXPECT_NE(html.find("<section id=\"residuals\">"), std::string::npos);
  EXPECT_EQ(html.find("no track entry names a markers file"), std::string::npos);
  EXPECT_NE(html.find("Solve residual per marker over time"), std::string::npos);
  EXPECT_NE(html.find("Solve residual per frame"), std::string::npos);
  EXPECT_NE(html.find("<section id=\"coverage\">"), std::string::npos);
  const auto fig = Figures(html);
  ASSERT_TRUE(fig.count("residual.rms_mm"));
  EXPECT_NEAR(fig.at("residual.rms_mm"), (*solve)["marker_rms_mm"].get<double>(), 0.002);
  EXPECT_NEAR(fig.at("residual.max_mm"), (*solve)["marker_max_mm"].get<double>(), 0.002);
  ASSERT_TRUE(fig.count("gate.solve.marker_rms_mm"));
  EXPECT_NEAR(fig.at("gate.solve.marker_rms_mm"), (*solve)["marker_rms_mm"].get<double>(), 0.005);
  EXPECT_NE(html.find("Frames whose worst marker is above 30 mm: " + std::to_string(over)), std::string::npos);
  EXPECT_EQ(Count(html, "<td class=\"fail\">"), failed);  // the solve's own failed gates, nothing else
}

// Runs headless Chromium on `url`; returns its exit status, stderr in *log and the DOM in *dom.
int Chromium(const std::string& url, const std::string& dir, std::string* log, std::string* dom) {
  const std::string cmd =
      "/usr/bin/chromium --headless=new --no-sandbox --disable-gpu --disable-background-networking "
      "--disable-component-update --disable-sync --no-first-run --user-data-dir=" +
      dir + "/profile --enable-logging=stderr --v=0 --virtual-time-budget=3000 --dump-dom '" + url + "' >" + dir +
      "/dom 2>" + dir + "/log </dev/null";
  const int status = std::system(cmd.c_str());
  *log = Slurp(dir + "/log");
  *dom = Slurp(dir + "/dom");
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// Console errors and uncaught exceptions in Chromium's log.
int PageErrors(const std::string& log, std::string* lines) {
  int n = 0;
  std::istringstream in(log);
  for (std::string line; std::getline(in, line);)
    if (line.find("CONSOLE") != std::string::npos || line.find("Uncaught") != std::string::npos ||
        line.find("Failed to load resource") != std::string::npos) {
      ++n;
      *lines += line + "\n";
    }
  return n;
}

TEST_F(ReportHtmlRun, ChromiumRendersWithoutConsoleErrors) {
  if (!fs::exists("/usr/bin/chromium")) GTEST_SKIP() << "/usr/bin/chromium absent (apt-get install chromium)";
  const std::string dir = testing::TempDir();
  // The check itself: a page with an error is caught.
  std::ofstream(dir + "/bad.html") << "<!DOCTYPE html><html><body><script>console.error('boom');"
                                      "undefined_function();</script></body></html>";
  std::string log, dom, lines;
  ASSERT_EQ(Chromium("file://" + dir + "/bad.html", dir, &log, &dom), 0) << log;
  EXPECT_GE(PageErrors(log, &lines), 1) << "the log check would miss an error:\n" << log;

  lines.clear();
  ASSERT_EQ(Chromium("file://" + Out() + "/report.html", dir, &log, &dom), 0) << log;
  EXPECT_EQ(PageErrors(log, &lines), 0) << lines;
  const std::string html = Slurp(Out() + "/report.html");
  EXPECT_GE(Count(html, "<svg "), 8u);
  EXPECT_EQ(Count(dom, "<svg "), Count(html, "<svg ")) << "every chart reached the DOM";
  EXPECT_EQ(Count(dom, "<img "), 3u);
  EXPECT_NE(dom.find("Error budgets"), std::string::npos);
}

}  // namespace
}  // namespace mocap
