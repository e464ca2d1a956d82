#include "data/board.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>

#include "tests/support/test_paths.h"

namespace mocap {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// A failed status whose single line starts with `prefix` and contains `cause`.
void ExpectError(const Status& status, const std::string& prefix, const std::string& cause) {
  ASSERT_FALSE(status.ok()) << "expected an error containing: " << cause;
  EXPECT_EQ(status.message().rfind(prefix, 0), 0u) << status.message();
  EXPECT_NE(status.message().find(cause), std::string::npos) << status.message();
  EXPECT_EQ(status.message().find('\n'), std::string::npos) << status.message();
}

TEST(Board, InvalidLayoutsAreRefused) {
  auto refused = [](auto edit, const std::string& cause) {
    BoardLayout b = DefaultBoard();
    edit(b);
    ExpectError(b.Validate(), "", cause);
  };
  refused([](BoardLayout& b) { b.family = "tag36h10"; }, "unsupported tag family 'tag36h10'");
  refused([](BoardLayout& b) { b.family = ""; }, "unsupported tag family");
  refused([](BoardLayout& b) { b.tag_size = 0; }, "tag_size_m");
  refused([](BoardLayout& b) { b.tag_size = -0.1; }, "tag_size_m");
  refused([](BoardLayout& b) { b.tag_size = kNaN; }, "tag_size_m");
  refused([](BoardLayout& b) { b.cols = 0; }, "at least 1");
  refused([](BoardLayout& b) { b.rows = -3; }, "at least 1");
  refused([](BoardLayout& b) { b.cols = 100, b.rows = 100; }, "at most 1000 tags");
  refused([](BoardLayout& b) { b.spacing = 0.02; }, "spacing_m");  // < 2 cells of 0.015 m
  refused([](BoardLayout& b) { b.spacing = kNaN; }, "spacing_m");
  refused([](BoardLayout& b) { b.margin = 0.01; }, "margin_m");  // < 1 cell
  refused([](BoardLayout& b) { b.first_id = 570; }, "id 587 is outside tag36h11's 0..586");
  refused([](BoardLayout& b) { b.first_id = -1; }, "id -1 is outside");
  refused([](BoardLayout& b) { b.first_id = std::numeric_limits<int>::max(); }, "is outside");
  refused([](BoardLayout& b) { b.ids = {1, 2, 3}; }, "3 ids for a 6 x 4 grid");
  refused(
      [](BoardLayout& b) {
        for (int i = 0; i < 24; ++i) b.ids.push_back(100 + i);
        b.ids[17] = 105;
      },
      "ids[17]: duplicate id 105");
  refused(
      [](BoardLayout& b) {
        b.family = "tag25h9";  // 35 codes, 7-cell border: 0.12/7 m cells
        b.rows = 6;
      },
      "id 35 is outside tag25h9's 0..34");
}

TEST(Board, DefaultBoardGeometry) {
  const BoardLayout b = DefaultBoard();
  ASSERT_TRUE(b.Validate().ok()) << b.Validate().message();
  EXPECT_EQ(b.family, "tag36h11");
  EXPECT_EQ(b.num_tags(), 24);
  EXPECT_DOUBLE_EQ(b.cell_size(), 0.015);
  // Hand-worked: 6 * 0.12 + 5 * 0.04 = 0.92 m by 4 * 0.12 + 3 * 0.04 = 0.60 m of
  // tags; the sheet adds 0.04 m each side: 1.00 m x 0.68 m.
  EXPECT_NEAR(b.width(), 0.92, 1e-12);
  EXPECT_NEAR(b.height(), 0.60, 1e-12);
  EXPECT_NEAR(b.width() + 2 * b.margin, 1.00, 1e-12);
  EXPECT_NEAR(b.height() + 2 * b.margin, 0.68, 1e-12);

  // Tag 0 at the origin, in detector order: bottom-left, bottom-right, top-right, top-left.
  const auto c0 = b.TagCorners(0);
  EXPECT_TRUE(c0[0].isApprox(Eigen::Vector3d(0, 0, 0.12)));
  EXPECT_TRUE(c0[1].isApprox(Eigen::Vector3d(0.12, 0, 0.12)));
  EXPECT_TRUE(c0[2].isApprox(Eigen::Vector3d(0.12, 0, 0)));
  EXPECT_LT(c0[3].norm(), 1e-15);
  // Tag 7: row 1, col 1, its black square from (0.16, 0.16) to (0.28, 0.28).
  EXPECT_EQ(b.IdAt(7), 7);
  const auto c7 = b.TagCorners(7);
  EXPECT_TRUE(c7[0].isApprox(Eigen::Vector3d(0.16, 0, 0.28)));
  EXPECT_TRUE(c7[2].isApprox(Eigen::Vector3d(0.28, 0, 0.16)));
  // The last tag ends at the grid's extent.
  EXPECT_TRUE(b.TagCorners(23)[1].isApprox(Eigen::Vector3d(0.92, 0, 0.60)));
  EXPECT_EQ(b.AllTagCorners().size(), 24u);
  for (const auto& corners : b.AllTagCorners())
    for (const auto& c : corners) EXPECT_EQ(c.y(), 0.0);

  // The IPPE_SQUARE / apriltag-pose tag frame maps its square onto the corners.
  const double h = b.tag_size / 2;
  const Eigen::Vector3d square[4] = {{-h, h, 0}, {h, h, 0}, {h, -h, 0}, {-h, -h, 0}};
  for (int t : {0, 7, 23}) {
    const Rigid3d board_from_tag = b.BoardFromTag(t);
    EXPECT_NEAR(board_from_tag.rotation.norm(), 1.0, 1e-12);
    for (int k = 0; k < 4; ++k)
      EXPECT_LT((board_from_tag * square[k] - b.TagCorners(t)[k]).norm(), 1e-12) << "tag " << t << " corner " << k;
    // z into the sheet (-Y): the tag's normal towards a viewer is +Y.
    EXPECT_LT((board_from_tag.rotation * Eigen::Vector3d::UnitZ() + Eigen::Vector3d::UnitY()).norm(), 1e-12);
  }
}

TEST(Board, IdsAndIndices) {
  BoardLayout b = DefaultBoard();
  b.first_id = 100;
  ASSERT_TRUE(b.Validate().ok());
  EXPECT_EQ(b.IdAt(0), 100);
  EXPECT_EQ(b.IndexOf(123), 23);
  EXPECT_EQ(b.IndexOf(99), -1);
  EXPECT_EQ(b.IndexOf(124), -1);
  b.ids.clear();
  for (int i = 0; i < 24; ++i) b.ids.push_back(300 - 7 * i);
  ASSERT_TRUE(b.Validate().ok());
  EXPECT_EQ(b.IdAt(5), 265);
  EXPECT_EQ(b.IndexOf(265), 5);
  EXPECT_EQ(b.IndexOf(100), -1);
}

TEST(Board, JsonRoundTrip) {
  const std::string dir = testing::TempDir();
  BoardLayout explicit_ids = DefaultBoard();
  explicit_ids.cols = 3, explicit_ids.rows = 2, explicit_ids.tag_size = 0.0815, explicit_ids.spacing = 0.0213;
  explicit_ids.margin = 0.0111;
  explicit_ids.ids = {586, 4, 0, 77, 13, 12};
  BoardLayout small = DefaultBoard();
  small.family = "tag16h5", small.cols = 5, small.rows = 6, small.first_id = 0, small.spacing = 0.05;
  for (const BoardLayout& in : {DefaultBoard(), explicit_ids, small}) {
    ASSERT_TRUE(in.Validate().ok()) << in.Validate().message();
    const std::string path = dir + "/board.json";
    ASSERT_TRUE(WriteBoardJson(path, in).ok());
    BoardLayout out;
    out.cols = 99;
    const Status s = ReadBoardJson(path, &out);
    ASSERT_TRUE(s.ok()) << s.message();
    EXPECT_EQ(out.family, in.family);
    EXPECT_EQ(out.tag_size, in.tag_size);  // exact: JSON doubles round-trip
    EXPECT_EQ(out.cols, in.cols);
    EXPECT_EQ(out.rows, in.rows);
    EXPECT_EQ(out.spacing, in.spacing);
    EXPECT_EQ(out.margin, in.margin);
    for (int i = 0; i < in.num_tags(); ++i) EXPECT_EQ(out.IdAt(i), in.IdAt(i));
    EXPECT_EQ(SerializeBoardJson(out), SerializeBoardJson(in));
  }
  // The documented example reads as the built-in board.
  BoardLayout doc;
  ASSERT_TRUE(ParseBoardJson("doc.json",
                             R"({"format": "mocap-board", "family": "tag36h11", "tag_size_m": 0.12,
                                 "cols": 6, "rows": 4, "spacing_m": 0.04, "margin_m": 0.04, "first_id": 0})",
                             &doc)
                  .ok());
  EXPECT_EQ(SerializeBoardJson(doc), SerializeBoardJson(DefaultBoard()));
}

TEST(Board, BadFilesGiveOneLineNamingTheFileAndCause) {
  const std::string good = SerializeBoardJson(DefaultBoard());
  auto with = [&](const std::string& from, const std::string& to) {
    std::string text = good;
    const size_t at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return text.replace(at, from.size(), to);
  };
  struct Case {
    std::string text, cause;
  };
  const std::vector<Case> cases = {
      {"", "not valid JSON"},
      {"[1, 2]", "top level must be a JSON object"},
      {with("mocap-board", "mocap-skeleton"), "\"format\": expected \"mocap-board\""},
      {with("\"family\": \"tag36h11\"", "\"family\": \"tag36h10\""), "family: unsupported tag family 'tag36h10'"},
      {with("\"family\": \"tag36h11\"", "\"family\": 36"), "\"family\": must be a string"},
      {with("\"tag_size_m\": 0.12", "\"tag_size_m\": -0.12"), "tag_size_m: must be a positive number"},
      {with("\"tag_size_m\": 0.12", "\"tag_size_m\": 0"), "tag_size_m: must be a positive number"},
      {with("\"tag_size_m\": 0.12", "\"tag_size_m\": \"12 cm\""), "\"tag_size_m\": must be a number"},
      {with("\"tag_size_m\": 0.12", "\"tag_size\": 0.12"), "\"tag_size\": unknown key"},
      {with("\"cols\": 6,", ""), "\"cols\": missing"},
      {with("\"cols\": 6", "\"cols\": 6.5"), "\"cols\": must be an integer"},
      {with("\"cols\": 6", "\"cols\": 1e300"), "\"cols\": must be an integer"},
      {with("\"rows\": 4", "\"rows\": 4000000000"), "\"rows\": integer out of range"},
      {with("\"rows\": 4", "\"rows\": 0"), "cols, rows: must be at least 1"},
      {with("\"spacing_m\": 0.04", "\"spacing_m\": 0.001"), "spacing_m: must be at least 2 bit cells"},
      {with("\"first_id\": 0", "\"first_id\": 580"), "first_id: id 587 is outside tag36h11's 0..586"},
      {with("\"first_id\": 0", "\"ids\": [0, 1]"), "ids: 2 ids for a 6 x 4 grid"},
      {with("\"first_id\": 0", "\"ids\": [0,1,2,3,4,5,6,7,8,9,10,11,12,13,14,15,16,17,18,19,20,21,22,3]"),
       "ids[23]: duplicate id 3"},
      {with("\"first_id\": 0", "\"ids\": [0,1,2,3,4,5,6,7,8,9,10,11,12,13,14,15,16,17,18,19,20,21,22,\"x\"]"),
       "\"ids\"[23]: must be an integer"},
      {with("\"first_id\": 0", "\"ids\": 5"), "\"ids\": must be an array"},
      {with("\"first_id\": 0", "\"first_id\": 0, \"ids\": [0]"), "exactly one of \"first_id\" and \"ids\""},
      {with("\"first_id\": 0", "\"id\": 0"), "\"id\": unknown key"},
  };
  for (const Case& c : cases) {
    BoardLayout board;
    ExpectError(ParseBoardJson("bad.json", c.text, &board), "bad.json: ", c.cause);
  }
  // Every truncation of a good file fails cleanly (and never half-fills the output).
  for (size_t n = 0; n + 1 < good.size(); ++n) {
    BoardLayout board;
    board.cols = 77;
    const Status s = ParseBoardJson("cut.json", good.substr(0, n), &board);
    EXPECT_FALSE(s.ok()) << "prefix " << n;
    EXPECT_EQ(s.message().rfind("cut.json: ", 0), 0u) << s.message();
    EXPECT_EQ(board.cols, 77);
  }
  BoardLayout board;
  const std::string absent = testing::TempDir() + "/absent.json";
  ExpectError(ReadBoardJson(absent, &board), absent + ": ", "No such file");
}

}  // namespace
}  // namespace mocap
