#include "capture/points2d.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "data/io.h"
#include "tests/support/test_paths.h"

namespace mocap {
namespace {
namespace fs = std::filesystem;

std::string Write(const std::string& name, const std::string& text) {
  const std::string path = (fs::path(testing::TempDir()) / name).string();
  EXPECT_TRUE(WriteFileAtomic(path, text).ok());
  return path;
}

TEST(Points2d, RoundTripWithAndWithoutConfidence) {
  for (bool confidence : {false, true}) {
    Points2d in;
    in.has_confidence = confidence;
    in.points = {{0, "LASI", 12.25, 1023.5, 0.75, true, 1},
                 {0, "", -3.125, 7, 1, true, 1},
                 {41, "R Knee", 640.000001, 0.5, 0, true, 1}};
    const std::string path = (fs::path(testing::TempDir()) / (confidence ? "c.csv" : "p.csv")).string();
    ASSERT_TRUE(WritePoints2dCsv(path, in).ok());
    Points2d out;
    const Status st = ReadPoints2dCsv(path, &out);
    ASSERT_TRUE(st.ok()) << st.message();
    EXPECT_EQ(out.kind, Points2d::Kind::kPoints);
    EXPECT_EQ(out.has_confidence, confidence);
    ASSERT_EQ(out.points.size(), 3u);
    for (size_t i = 0; i < 3; ++i) {
      EXPECT_EQ(out.points[i].frame, in.points[i].frame);
      EXPECT_EQ(out.points[i].label, in.points[i].label);
      EXPECT_NEAR(out.points[i].x, in.points[i].x, 5e-7);
      EXPECT_NEAR(out.points[i].y, in.points[i].y, 5e-7);
      EXPECT_EQ(out.points[i].confidence, confidence ? in.points[i].confidence : 1.0);
    }
  }
}

TEST(Points2d, ReadsStudioTruthAndRoundTripsIt) {
  // The layout RenderStudioTake writes (playback/studio.cpp), including a
  // marker behind the camera ("nan", invisible).
  const std::string path = Write("cam01.csv",
                                 "frame,label,x,y,visible,visible_fraction\n"
                                 "0,LFHD,612.503125,233.000100,1,1.000000\n"
                                 "0,RFHD,nan,nan,0,0.000000\n"
                                 "1,LFHD,613.000000,234.250000,0,0.421875\n");
  Points2d truth;
  const Status st = ReadPoints2dCsv(path, &truth);
  ASSERT_TRUE(st.ok()) << st.message();
  EXPECT_EQ(truth.kind, Points2d::Kind::kTruth);
  ASSERT_EQ(truth.points.size(), 3u);
  EXPECT_EQ(truth.points[0].label, "LFHD");
  EXPECT_DOUBLE_EQ(truth.points[0].x, 612.503125);
  EXPECT_TRUE(truth.points[0].visible);
  EXPECT_TRUE(std::isnan(truth.points[1].x));
  EXPECT_FALSE(truth.points[1].visible);
  EXPECT_EQ(truth.points[2].frame, 1);
  EXPECT_DOUBLE_EQ(truth.points[2].visible_fraction, 0.421875);
  const std::string again = (fs::path(testing::TempDir()) / "again.csv").string();
  ASSERT_TRUE(WritePoints2dCsv(again, truth).ok());
  std::string a, b;
  ASSERT_TRUE(ReadFileText(path, &a).ok());
  ASSERT_TRUE(ReadFileText(again, &b).ok());
  EXPECT_EQ(a, b);
}

TEST(Points2d, HeaderlessBlankLinesAndCrlf) {
  const std::string path = Write("bare.csv", "3,A,1.5,2.5,0.9\r\n\r\n4, B ,1e2,-2,1\r\n");
  Points2d p;
  const Status st = ReadPoints2dCsv(path, &p);
  ASSERT_TRUE(st.ok()) << st.message();
  ASSERT_EQ(p.points.size(), 2u);
  EXPECT_TRUE(p.has_confidence);
  EXPECT_EQ(p.points[1].label, "B");
  EXPECT_EQ(p.points[1].x, 100);
  EXPECT_EQ(p.points[0].confidence, 0.9);
}

TEST(Points2d, BadLinesNameFileLineAndCause) {
  struct Case {
    std::string text, line, cause;
  };
  const std::vector<Case> cases = {
      {"frame,label,x,y\n0,A,1,2\n0,A,1\n", "line 3", "3 columns"},
      {"frame,label,x,y\n-1,A,1,2\n", "line 2", "frame '-1'"},
      {"frame,label,x,y\n1.5,A,1,2\n", "line 2", "frame '1.5'"},
      {"frame,label,x,y\n0,A,abc,2\n", "line 2", "not a number"},
      {"frame,label,x,y\n0,A,inf,2\n", "line 2", "infinite"},
      {"frame,label,x,y\n0,A,nan,2\n", "line 2", "NaN"},
      {"frame,label,x,y,confidence\n0,A,1,2,1.5\n", "line 2", "confidence '1.5'"},
      {"frame,label,x,y,visible,visible_fraction\n0,A,1,2,2,1\n", "line 2", "visible '2'"},
      {"frame,label,x,y,visible,visible_fraction\n0,A,nan,2,1,1\n", "line 2", "visible marker"},
      {"frame,label,x,y,visible,visible_fraction\n0,A,1,2,1,-0.5\n", "line 2", "visible_fraction"},
      {"frame,name,x,y\n", "line 1", "unknown header"},
      {"0,A,1,2,3,4\n", "line 1", "4 or 5 columns"},
      {"0,\"A\",1,2\n", "line 1", "quoted"},
      {"", "", "no header and no points"},
      {"frame,label,x,y\n0,A,1,2\n\n5,B,1,2x\n", "line 4", "not a number"},
      {"frame,label,x,y\n99999999999,A,1,2\n", "line 2", "frame"},
  };
  for (size_t i = 0; i < cases.size(); ++i) {
    const std::string path = Write("bad" + std::to_string(i) + ".csv", cases[i].text);
    Points2d p;
    const Status st = ReadPoints2dCsv(path, &p);
    ASSERT_FALSE(st.ok()) << cases[i].text;
    EXPECT_EQ(st.message().find(path), 0u) << st.message();
    EXPECT_NE(st.message().find(cases[i].line), std::string::npos) << st.message();
    EXPECT_NE(st.message().find(cases[i].cause), std::string::npos) << st.message();
    EXPECT_EQ(st.message().find('\n'), std::string::npos);
  }
  Points2d p;
  const Status missing = ReadPoints2dCsv((fs::path(testing::TempDir()) / "absent.csv").string(), &p);
  EXPECT_FALSE(missing.ok());
  EXPECT_NE(missing.message().find("absent.csv"), std::string::npos);
}

TEST(Points2d, EveryPrefixReadsOrFailsCleanly) {
  const std::string text =
      "frame,label,x,y,confidence\n0,LASI,12.250000,1023.500000,0.750000\n1,RASI,3.000000,4.000000,1.000000\n";
  int ok = 0;
  for (size_t n = 0; n <= text.size(); ++n) {
    const std::string path = Write("prefix.csv", text.substr(0, n));
    Points2d p;
    const Status st = ReadPoints2dCsv(path, &p);
    if (st.ok()) {
      ++ok;
      EXPECT_LE(p.points.size(), 2u);
    } else {
      EXPECT_NE(st.message().find("prefix.csv"), std::string::npos) << st.message();
    }
  }
  EXPECT_GT(ok, 0);
}

TEST(Points2d, BlobsBecomeAnonymousPointsWithConfidence) {
  Blob a, b;
  a.x = 10.125, a.y = 20.5, a.quality = 0.5;
  b.x = 300, b.y = 1.75, b.quality = 1;
  Points2d points;
  AppendBlobs(7, {a, b}, &points);
  AppendBlobs(8, {}, &points);
  ASSERT_EQ(points.points.size(), 2u);
  const std::string path = (fs::path(testing::TempDir()) / "blobs.csv").string();
  ASSERT_TRUE(WritePoints2dCsv(path, points).ok());
  std::string text;
  ASSERT_TRUE(ReadFileText(path, &text).ok());
  EXPECT_EQ(text, "frame,label,x,y,confidence\n7,,10.125000,20.500000,0.500000\n7,,300.000000,1.750000,1.000000\n");
  Points2d back;
  ASSERT_TRUE(ReadPoints2dCsv(path, &back).ok());
  ASSERT_EQ(back.points.size(), 2u);
  EXPECT_EQ(back.points[0].label, "");
  EXPECT_EQ(back.points[0].confidence, 0.5);
}

TEST(Points2d, WriterRefusesWhatTheReaderCannotRead) {
  const std::string path = (fs::path(testing::TempDir()) / "w.csv").string();
  Points2d p;
  p.points = {{0, "a,b", 1, 2, 1, true, 1}};
  EXPECT_FALSE(WritePoints2dCsv(path, p).ok());
  p.points = {{0, "a", NAN, 2, 1, true, 1}};
  EXPECT_FALSE(WritePoints2dCsv(path, p).ok());
  p.points = {{-1, "a", 1, 2, 1, true, 1}};
  EXPECT_FALSE(WritePoints2dCsv(path, p).ok());
  p.has_confidence = true;
  p.points = {{0, "a", 1, 2, 2, true, 1}};
  EXPECT_FALSE(WritePoints2dCsv(path, p).ok());
  EXPECT_FALSE(fs::exists(path));
  p.kind = Points2d::Kind::kTruth;
  p.points = {{0, "a", NAN, NAN, 1, false, 0}};
  EXPECT_TRUE(WritePoints2dCsv(path, p).ok());
  p.points = {{0, "a", NAN, NAN, 1, true, 0}};
  EXPECT_FALSE(WritePoints2dCsv(path, p).ok());
}

}  // namespace
}  // namespace mocap
