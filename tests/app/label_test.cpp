// `mocap label` (app/label.cpp) end to end on a real take prepared as an
// unlabelled export (tests/support/unlabelled_export.h).
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "data/formats.h"
#include "tests/support/cli_runner.h"
#include "tests/support/test_paths.h"
#include "tests/support/unlabelled_export.h"

namespace mocap {
namespace {

namespace fs = std::filesystem;
using testing::RunMocap;

TEST(LabelCommand, TemplateOfTheFirstThreeSecondsLabelsTheRest) {
  MOCAP_REAL_FILE(path, "c3d/cmu_85_02.c3d");
  MarkerTrajectories take;
  ASSERT_TRUE(ReadMarkerFile(path, &take).ok());
  const std::string dir = testing::TempDir();
  const int split = static_cast<int>(3 * take.frame_rate);
  ASSERT_TRUE(WriteMarkerFile(dir + "/template.c3d", testing::FrameRange(take, 0, split)).ok());
  const testing::UnlabelledExport ex = testing::MakeUnlabelledExport(testing::FrameRange(take, split, take.num_frames),
                                                                     testing::UnlabelledExportOptions());
  ASSERT_TRUE(WriteMarkerFile(dir + "/export.c3d", ex.markers).ok());

  const testing::CliResult r = RunMocap({"label", dir + "/export.c3d", "--template", dir + "/template.c3d", "--out",
                                         dir + "/labelled.c3d", "--write-markerset", dir + "/set.json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  MarkerTrajectories out;
  ASSERT_TRUE(ReadMarkerFile(dir + "/labelled.c3d", &out).ok());
  ASSERT_GE(out.num_markers(), 41);
  EXPECT_EQ(out.Find("LFWT"), 0);
  // Every labelled sample sits where the take has that marker.
  int checked = 0;
  for (int f = 0; f < out.num_frames; ++f)
    for (int c = 0; c < 41; ++c) {
      if (!out.valid(f, c)) continue;
      const int truth = take.Find(out.labels[c]);
      ASSERT_GE(truth, 0);
      EXPECT_LT((out.position(f, c) - take.position(split + f, truth)).norm(), 1e-3) << out.labels[c] << " " << f;
      ++checked;
    }
  EXPECT_GT(checked, ex.markers.CountValid() * 9 / 10);
  for (int c = 41; c < out.num_markers(); ++c) EXPECT_EQ(out.labels[c][0], '*');

  std::string text = testing::ReadBytes(dir + "/report.json");
  const nlohmann::json report = nlohmann::json::parse(text, nullptr, false);
  ASSERT_TRUE(report.is_object()) << text;
  const nlohmann::json* label = nullptr;
  for (const nlohmann::json& s : report["stages"])
    if (s["stage"] == "label") label = &s;
  ASSERT_NE(label, nullptr);
  EXPECT_EQ((*label)["per_marker"].size(), 41u);
  EXPECT_TRUE((*label)["decisions"].is_array());
  EXPECT_GT((*label)["runs"].size(), 41u);
  EXPECT_GE((*label)["labelled_fraction"].get<double>(), 0.95);

  // `mocap report` shows the entry: its figures in the page are the entry's,
  // and the labelled markers' coverage is drawn from its output.
  const testing::CliResult page = RunMocap({"report", dir, "--take", dir + "/no-take", "--stills", "0"});
  ASSERT_EQ(page.exit_code, 0) << page.err;
  const std::string html = testing::ReadBytes(dir + "/report.html");
  EXPECT_NE(html.find("id=\"label\""), std::string::npos);
  const auto figure = [&](const std::string& name) {
    const std::string key = "data-figure=\"" + name + "\">";
    const size_t at = html.find(key);
    return at == std::string::npos ? -1.0 : std::atof(html.c_str() + at + key.size());
  };
  EXPECT_EQ(figure("label.samples_labelled"), (*label)["samples_labelled"].get<double>());
  EXPECT_NEAR(figure("label.labelled_fraction"), 100 * (*label)["labelled_fraction"].get<double>(), 0.006);
  EXPECT_EQ(figure("label.tracklets"), (*label)["tracklets"].get<double>());
  EXPECT_NE(html.find("samples labelled per marker"), std::string::npos);
  EXPECT_NE(html.find("id=\"coverage\""), std::string::npos);

  // The set it saved labels the same export again.
  const testing::CliResult again =
      RunMocap({"label", dir + "/export.c3d", "--markerset", dir + "/set.json", "--out", dir + "/again.trc"});
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_TRUE(fs::exists(dir + "/again.trc"));
}

TEST(LabelCommand, TemplateOfAnotherBodyIsRefusedAndNothingWritten) {
  MOCAP_REAL_FILE(path, "c3d/cmu_85_02.c3d");
  MOCAP_SHARED_OR_SKIP(box, "c3d/ezc3d_Vicon.c3d");
  MarkerTrajectories take;
  ASSERT_TRUE(ReadMarkerFile(path, &take).ok());
  const std::string dir = testing::TempDir();
  const testing::UnlabelledExport ex = testing::MakeUnlabelledExport(take, testing::UnlabelledExportOptions());
  ASSERT_TRUE(WriteMarkerFile(dir + "/export.c3d", ex.markers).ok());
  const testing::CliResult r =
      RunMocap({"label", dir + "/export.c3d", "--template", box, "--out", dir + "/labelled.c3d"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(box), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("markers in common with"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_FALSE(fs::exists(dir + "/labelled.c3d"));
  EXPECT_FALSE(fs::exists(dir + "/report.json"));
}

}  // namespace
}  // namespace mocap
