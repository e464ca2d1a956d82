// `mocap bench`: bad options refused with exit 2 and one line; short runs
// (tiny --min-time, a --filter) give every selected row with positive figures,
// ratio = ours / baseline, and a real-time factor that is its documented
// formula of the rows. No timing is asserted: the figures are whatever this
// machine gives.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "tests/support/cli_runner.h"
#include "tests/support/test_paths.h"

namespace mocap {
namespace {

using testing::RunMocap;
using testing::TempDir;

bool OneLine(const std::string& s) { return !s.empty() && s.find('\n') == s.size() - 1; }

// Checks the common shape of every row and returns them by id.
std::map<std::string, nlohmann::json> Rows(const nlohmann::json& j) {
  std::map<std::string, nlohmann::json> rows;
  EXPECT_TRUE(j.contains("rows") && j["rows"].is_array());
  if (!j.contains("rows")) return rows;
  for (const nlohmann::json& r : j["rows"]) {
    const std::string id = r.value("id", "");
    EXPECT_TRUE(r.value("ok", false)) << id << ": " << r.value("error", "");
    if (!r.value("ok", false)) continue;
    const double ours = r["ours"].get<double>(), baseline = r["baseline"].get<double>();
    EXPECT_GT(ours, 0) << id;
    EXPECT_GT(baseline, 0) << id;
    EXPECT_TRUE(std::isfinite(ours) && std::isfinite(baseline)) << id;
    EXPECT_NEAR(r["ratio"].get<double>(), ours / baseline, 1e-12 * ours / baseline) << id;
    EXPECT_FALSE(r.value("unit", "").empty()) << id;
    const std::string kind = r.value("kind", "");
    EXPECT_TRUE(kind == "floor" || kind == "rival") << id << ": " << kind;
    rows[id] = r;
  }
  return rows;
}

std::set<std::string> Keys(const std::map<std::string, nlohmann::json>& rows) {
  std::set<std::string> keys;
  for (const auto& [id, row] : rows) keys.insert(id);
  return keys;
}

TEST(BenchCli, RefusesBadOptions) {
  const std::string dir = TempDir();
  const std::vector<std::vector<std::string>> cases = {
      {"bench", "--min-time", "0"},
      {"bench", "--min-time", "-1"},
      {"bench", "--min-time", "61"},
      {"bench", "--min-time", "nan"},
      {"bench", "--min-time", "fast"},
      {"bench", "--filter", "(unclosed"},
      {"bench", "--filter", "^no-such-row$", "--min-time", "0.001"},
      {"bench", "--out", dir + "/no/such/folder/b.json", "--min-time", "0.001"},
      {"bench", "--no-such-flag"},
  };
  for (const std::vector<std::string>& args : cases) {
    const testing::CliResult r = RunMocap(args);
    std::string joined;
    for (const std::string& a : args) joined += a + " ";
    EXPECT_EQ(r.exit_code, 2) << joined << "\n" << r.err;
    EXPECT_TRUE(OneLine(r.err)) << joined << "\n[" << r.err << "]";
    EXPECT_TRUE(r.out.empty()) << joined << "\n" << r.out;
  }
  EXPECT_FALSE(std::filesystem::exists(dir + "/no"));
}

TEST(BenchCli, ListsEveryRow) {
  const testing::CliResult r = RunMocap({"bench", "--list"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* id : {"detection/threshold-floor", "detection/simple-blob", "matching/cv-triangulate",
                         "labelling/nearest-neighbour", "label/nearest-neighbour", "gapfill/spline",
                         "solve/plain-ceres", "solve/ceres-same-costs", "solve-real/plain-autodiff",
                         "retarget/plain-fk", "render/clear-readback", "playback/clear-readback", "c3d/plain-read"})
    EXPECT_NE(r.out.find(std::string(id) + ": "), std::string::npos) << id << "\n" << r.out;
}

// A row whose case cannot run (its assets absent) is reported with the reason
// and the run exits 1, with one line on stderr.
TEST(BenchCli, UnmeasurableRowExitsOne) {
  ::setenv("MOCAP_ASSET_DIR", "/nonexistent-mocap-assets", 1);
  const testing::CliResult r = RunMocap({"bench", "--json", "--min-time", "0.001", "--filter", "^retarget/"});
  ::unsetenv("MOCAP_ASSET_DIR");
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_TRUE(OneLine(r.err)) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out, nullptr, false);
  ASSERT_FALSE(j.is_discarded()) << r.out;
  ASSERT_EQ(j["rows"].size(), 1u);
  EXPECT_FALSE(j["rows"][0].value("ok", true));
  EXPECT_TRUE(j["rows"][0]["ours"].is_null());
  EXPECT_NE(j["rows"][0].value("error", "").find("BM_RetargetWalk"), std::string::npos) << j.dump();
}

// The stages of the real-time factor: their rows, and the factor recomputed
// here from the rows' own figures by the documented formula.
TEST(BenchCli, RealTimeFactorIsItsFormulaOfTheRows) {
  const testing::CliResult r = RunMocap({"bench", "--json", "--min-time", "0.001", "--filter",
                                         "^(detection|matching|labelling|gapfill|solve|retarget)/"});
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  const nlohmann::json j = nlohmann::json::parse(r.out, nullptr, false);
  ASSERT_FALSE(j.is_discarded()) << r.out;
  const auto rows = Rows(j);
  EXPECT_EQ(Keys(rows),
            (std::set<std::string>{"detection/threshold-floor", "detection/simple-blob", "matching/cv-triangulate",
                                   "labelling/nearest-neighbour", "gapfill/spline", "solve/plain-ceres",
                                   "solve/ceres-same-costs", "retarget/plain-fk"}));
  ASSERT_EQ(rows.size(), 8u);
  // Both detection rows share one measurement of ours.
  EXPECT_EQ(rows.at("detection/threshold-floor")["ours"], rows.at("detection/simple-blob")["ours"]);
  EXPECT_EQ(rows.at("solve/plain-ceres")["ours"], rows.at("solve/ceres-same-costs")["ours"]);
  const auto ours = [&](const char* id) { return rows.at(id)["ours"].get<double>(); };
  const double ms = 1000 * (8 / ours("detection/simple-blob") + 1 / ours("matching/cv-triangulate") +
                            1 / ours("labelling/nearest-neighbour") + 1 / ours("gapfill/spline") +
                            1 / ours("solve/plain-ceres") + 1 / ours("retarget/plain-fk"));
  const nlohmann::json& rt = j["realtime"];
  ASSERT_TRUE(rt.value("ok", false)) << rt.dump();
  EXPECT_EQ(rt["cameras"], 8);
  EXPECT_EQ(rt["take_fps"], 120.0);
  EXPECT_NEAR(rt["total_ms"].get<double>(), ms, 1e-9 * ms);
  EXPECT_NEAR(rt["frames_per_s"].get<double>(), 1000 / ms, 1e-9 * 1000 / ms);
  EXPECT_NEAR(rt["factor"].get<double>(), 1000 / ms / 120, 1e-9 * 1000 / ms / 120);
  double sum = 0;
  for (const auto& [name, term] : rt["per_frame_ms"].items()) sum += term.get<double>();
  EXPECT_EQ(rt["per_frame_ms"].size(), 6u);
  EXPECT_NEAR(sum, ms, 1e-9 * ms);
  EXPECT_NEAR(rt["per_frame_ms"]["detection x 8 cameras"].get<double>(), 8000 / ours("detection/simple-blob"),
              1e-9 * ms);
}

// The other rows, the text table on stdout and the same JSON written by --out;
// without the pipeline's stages no real-time factor is claimed.
TEST(BenchCli, TextTableAndJsonFile) {
  const std::string out = TempDir() + "/bench.json";
  const testing::CliResult r =
      RunMocap({"bench", "--min-time", "0.001", "--filter", "^(render|playback|c3d)/", "--out", out});
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  EXPECT_TRUE(r.err.empty()) << r.err;
  for (const char* id : {"render/clear-readback", "playback/clear-readback", "c3d/plain-read"})
    EXPECT_NE(r.out.find(std::string("| ") + id + " |"), std::string::npos) << id << "\n" << r.out;
  EXPECT_NE(r.out.find("| row | stage | ours | baseline | baseline figure | unit | ours / baseline | peak MB ours / "
                       "baseline |"),
            std::string::npos)
      << r.out;
  EXPECT_EQ(r.out.find("detection/"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("not computed"), std::string::npos) << r.out;
  std::ifstream in(out);
  std::stringstream text;
  text << in.rdbuf();
  const nlohmann::json j = nlohmann::json::parse(text.str(), nullptr, false);
  ASSERT_FALSE(j.is_discarded()) << text.str();
  const auto rows = Rows(j);
  EXPECT_EQ(Keys(rows), (std::set<std::string>{"render/clear-readback", "playback/clear-readback", "c3d/plain-read"}));
  // Peak memory against what the cases must hold: a plain read() of the 2.25 MB
  // Vicon file fills a buffer of its size, our reader reads it whole too; the
  // 1280x1024 render reads back a grey frame (1.25 MiB) at least.
  EXPECT_GT(j.value("rest_mb", 0.0), 1.0);
  if (rows.count("c3d/plain-read") && rows.at("c3d/plain-read").value("label", "") == "ezc3d_Vicon.c3d") {
    const nlohmann::json& c3d = rows.at("c3d/plain-read");
    const double file_mib = 2250816.0 / (1 << 20);
    EXPECT_GE(c3d.value("baseline_peak_mb", -1.0), 0.99 * file_mib) << c3d.dump();
    EXPECT_LT(c3d.value("baseline_peak_mb", -1.0), 4 * file_mib) << c3d.dump();
    EXPECT_GE(c3d.value("ours_peak_mb", -1.0), 0.99 * file_mib) << c3d.dump();
    EXPECT_LT(c3d.value("ours_peak_mb", -1.0), 64.0) << c3d.dump();
  }
  if (rows.count("render/clear-readback")) {
    const nlohmann::json& render = rows.at("render/clear-readback");
    EXPECT_GE(render.value("ours_peak_mb", -1.0), 1.25) << render.dump();
  }
  EXPECT_FALSE(j["realtime"].value("ok", true));
  EXPECT_FALSE(j["realtime"].value("missing", "").empty());
  EXPECT_GT(j["machine"].value("cores", 0), 0);
  EXPECT_EQ(j["min_time_s"], 0.001);
  for (const auto& entry : std::filesystem::directory_iterator(std::filesystem::path(out).parent_path()))
    EXPECT_EQ(entry.path().filename().string().find(".tmp"), std::string::npos) << entry.path();
}

}  // namespace
}  // namespace mocap
