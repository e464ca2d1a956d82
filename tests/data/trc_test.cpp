#include "data/trc.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "data/io.h"
#include "tests/support/test_paths.h"

namespace mocap {
namespace {

using ::mocap::testing::TempDir;

std::string Slurp(const std::string& path) {
  std::string text;
  EXPECT_TRUE(ReadFileText(path, &text).ok()) << path;
  return text;
}

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

// Position equality in metres, NaN == NaN for missing samples.
void ExpectSameMarkers(const MarkerTrajectories& a, const MarkerTrajectories& b, double tolerance) {
  ASSERT_EQ(a.num_frames, b.num_frames);
  ASSERT_EQ(a.labels, b.labels);
  EXPECT_DOUBLE_EQ(a.frame_rate, b.frame_rate);
  double worst = 0;
  for (int f = 0; f < a.num_frames; ++f)
    for (int m = 0; m < a.num_markers(); ++m) {
      ASSERT_EQ(a.valid(f, m), b.valid(f, m)) << "frame " << f << " marker " << m;
      if (a.valid(f, m)) worst = std::max(worst, (a.position(f, m) - b.position(f, m)).cwiseAbs().maxCoeff());
    }
  EXPECT_LE(worst, tolerance);
}

// A small hand-made file: 3 markers (one name with a space), 4 frames, the last
// marker missing in the last row, so every truncation changes the cell count.
std::string SmallTrc() {
  return "PathFileType\t4\t(X/Y/Z)\tsmall.trc\n"
         "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n"
         "100\t100\t4\t3\tmm\t100\t1\t4\n"
         "Frame#\tTime\tHead Top\t\t\tLHip\t\t\tRHip\t\t\n"
         "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\tX3\tY3\tZ3\n"
         "\n"
         "1\t0.00\t1.5\t1700\t-2.25\t100\t900\t0\t-100\t900\t0\n"
         "2\t0.01\t1.5\t1701\t-2.25\t\t\t\t-100\t901\t0\n"
         "3\t0.02\t1.5\t1702\t-2.25\tNaN\tNaN\tNaN\t-100\t902\t0\n"
         "4\t0.03\t1.5\t1703\t-2.25\t100\t903\t0\t\t\t\n";
}

std::string ReplaceOnce(std::string text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

void ExpectRefused(const std::string& text, const std::string& cause_fragment) {
  MarkerTrajectories m;
  const Status s = ParseTrc("bad.trc", text, &m);
  ASSERT_FALSE(s.ok()) << "accepted; expected an error containing: " << cause_fragment;
  EXPECT_EQ(s.message().rfind("bad.trc: ", 0), 0u) << s.message();
  EXPECT_NE(s.message().find(cause_fragment), std::string::npos) << s.message();
  EXPECT_EQ(s.message().find('\n'), std::string::npos) << s.message();
}

TEST(Trc, ReadsOpenSimWalk) {
  MOCAP_REAL_FILE(path, "opensim_gait2354_subject01/subject01_walk1.trc");
  MarkerTrajectories m;
  TrcInfo info;
  ASSERT_TRUE(ReadTrc(path, &m, &info).ok());
  EXPECT_EQ(m.num_frames, 151);
  EXPECT_EQ(info.num_frames, 151);
  EXPECT_EQ(info.num_markers, 41);
  EXPECT_DOUBLE_EQ(m.frame_rate, 60.0);
  EXPECT_DOUBLE_EQ(info.camera_rate, 60.0);
  EXPECT_DOUBLE_EQ(info.first_time, 0.0);
  EXPECT_EQ(info.units, "mm");
  EXPECT_EQ(m.source_units, "mm");
  EXPECT_EQ(m.source_up_axis, "Y");
  EXPECT_EQ(m.first_frame, 1);
  EXPECT_NEAR(m.duration(), 2.5, 1e-12);
  const std::vector<std::string> names = {
      "R.ASIS",        "L.ASIS",        "V.Sacral",      "R.Thigh.Upper", "R.Thigh.Front", "R.Thigh.Rear",
      "L.Thigh.Upper", "L.Thigh.Front", "L.Thigh.Rear",  "R.Shank.Upper", "R.Shank.Front", "R.Shank.Rear",
      "L.Shank.Upper", "L.Shank.Front", "L.Shank.Rear",  "R.Heel",        "R.Midfoot.Sup", "R.Midfoot.Lat",
      "R.Toe.Tip",     "L.Heel",        "L.Midfoot.Sup", "L.Midfoot.Lat", "L.Toe.Tip",     "Sternum",
      "R.Acromium",    "L.Acromium",    "R.Bicep",       "L.Bicep",       "R.Elbow",       "L.Elbow",
      "R.Wrist.Med",   "R.Wrist.Lat",   "L.Wrist.Med",   "L.Wrist.Lat",   "R.Toe.Lat",     "R.Toe.Med",
      "L.Toe.Lat",     "L.Toe.Med",     "R.Temple",      "L.Temple",      "Top.Head"};
  EXPECT_EQ(m.labels, names);
  EXPECT_EQ(m.CountValid(), 151 * 41);  // MANIFEST: no empty values

  // Independent truth: the row of frame 77 parsed here with a regex over the raw text.
  const std::vector<std::string> lines = Lines(Slurp(path));
  const std::regex row_start("^77\\t([-0-9.]+)\\t");
  int checked = 0;
  for (const std::string& line : lines) {
    std::smatch match;
    if (!std::regex_search(line, match, row_start)) continue;
    EXPECT_NEAR(std::stod(match[1]), 76.0 / 60.0, 5e-4);
    std::vector<double> values;
    const std::regex number("[-+]?[0-9]*\\.?[0-9]+([eE][-+]?[0-9]+)?");
    for (auto it = std::sregex_iterator(line.begin(), line.end(), number); it != std::sregex_iterator(); ++it)
      values.push_back(std::stod(it->str()));
    ASSERT_EQ(values.size(), 2u + 3 * 41);
    for (int marker : {0, 23, 40}) {
      for (int k = 0; k < 3; ++k)
        EXPECT_NEAR(m.position(76, marker)[k], values[2 + 3 * marker + k] / 1000.0, 1e-12)
            << names[marker] << " axis " << k;
      ++checked;
    }
  }
  EXPECT_EQ(checked, 3);
  // A hand-read value: frame 1 R.ASIS = (617.247620, 1055.275020, 170.781980) mm.
  EXPECT_NEAR(m.position(0, 0).x(), 0.61724762, 1e-12);
  EXPECT_NEAR(m.position(0, 0).y(), 1.05527502, 1e-12);
  EXPECT_NEAR(m.position(0, 0).z(), 0.17078198, 1e-12);
}

TEST(Trc, ReadsOpenSimStatic) {
  MOCAP_REAL_FILE(path, "opensim_gait2354_subject01/subject01_static.trc");
  MarkerTrajectories m;
  TrcInfo info;
  ASSERT_TRUE(ReadTrc(path, &m, &info).ok());
  EXPECT_EQ(m.num_frames, 300);
  EXPECT_EQ(m.num_markers(), 49);
  EXPECT_NEAR(m.duration(), 4.983, 1e-3);
  for (const char* label : {"R.Knee.Lat", "R.Knee.Med", "L.Knee.Lat", "L.Knee.Med", "R.Ankle.Lat", "R.Ankle.Med",
                            "L.Ankle.Lat", "L.Ankle.Med", "Top.Head"})
    EXPECT_GE(m.Find(label), 0) << label;
}

TEST(Trc, ReadsPose2SimMetres) {
  MOCAP_REAL_FILE(path, "multicam_pose2sim_demo/expected/S00_P00_T01_BalancingTrial_0-100.trc");
  MarkerTrajectories m;
  TrcInfo info;
  ASSERT_TRUE(ReadTrc(path, &m, &info).ok());
  EXPECT_EQ(m.num_frames, 100);
  EXPECT_EQ(m.num_markers(), 21);
  EXPECT_EQ(info.units, "m");
  EXPECT_NEAR(info.first_time, 1.0 / 60.0, 1e-15);
  const std::vector<std::string> names = {"RHip",      "RKnee",  "RAnkle", "RBigToe",   "RSmallToe", "RHeel",
                                          "LHip",      "LKnee",  "LAnkle", "LBigToe",   "LSmallToe", "LHeel",
                                          "Neck",      "Head",   "Nose",   "RShoulder", "RElbow",    "RWrist",
                                          "LShoulder", "LElbow", "LWrist"};
  EXPECT_EQ(m.labels, names);
  EXPECT_EQ(m.CountValid(), 100 * 21);
  const Eigen::Vector3d rhip = m.position(0, m.Find("RHip"));
  EXPECT_NEAR(rhip.x(), -0.064972, 1e-6);
  EXPECT_NEAR(rhip.y(), 0.901505, 1e-6);
  EXPECT_NEAR(rhip.z(), -1.400589, 1e-6);
}

TEST(Trc, ZUpOptionRotatesToYUp) {
  MarkerTrajectories y_up, z_up;
  ASSERT_TRUE(ParseTrc("small.trc", SmallTrc(), &y_up).ok());
  TrcReadOptions options;
  options.up_axis = "Z";
  ASSERT_TRUE(ParseTrc("small.trc", SmallTrc(), &z_up, nullptr, options).ok());
  EXPECT_EQ(z_up.source_up_axis, "Z");
  // File (1.5, 1700, -2.25) mm, Z up -> ours (x, z, -y) = (0.0015, -0.00225, -1.7) m.
  EXPECT_NEAR(z_up.position(0, 0).x(), 0.0015, 1e-15);
  EXPECT_NEAR(z_up.position(0, 0).y(), -0.00225, 1e-15);
  EXPECT_NEAR(z_up.position(0, 0).z(), -1.7, 1e-15);
  EXPECT_NEAR(y_up.position(0, 0).y(), 1.7, 1e-15);
  MarkerTrajectories m;
  options.up_axis = "X";
  const Status s = ParseTrc("small.trc", SmallTrc(), &m, nullptr, options);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("up_axis"), std::string::npos) << s.message();
}

TEST(Trc, SmallFileMissingSamplesAndNames) {
  MarkerTrajectories m;
  TrcInfo info;
  ASSERT_TRUE(ParseTrc("small.trc", SmallTrc(), &m, &info).ok());
  EXPECT_EQ(m.labels, (std::vector<std::string>{"Head Top", "LHip", "RHip"}));
  EXPECT_EQ(m.num_frames, 4);
  EXPECT_DOUBLE_EQ(m.frame_rate, 100.0);
  EXPECT_TRUE(m.valid(0, 1));
  EXPECT_FALSE(m.valid(1, 1));  // empty cells
  EXPECT_FALSE(m.valid(2, 1));  // NaN literals
  EXPECT_FALSE(m.valid(3, 2));  // empty trailing cells
  EXPECT_TRUE(std::isnan(m.position(1, 1).x()));
  EXPECT_EQ(m.CountValid(), 12 - 3);
  EXPECT_NEAR(m.position(3, 0).y(), 1.703, 1e-15);
  EXPECT_NEAR(m.position(2, 2).y(), 0.902, 1e-15);
}

TEST(Trc, ToleratesLayoutVariants) {
  MarkerTrajectories reference;
  ASSERT_TRUE(ParseTrc("small.trc", SmallTrc(), &reference).ok());
  std::vector<std::pair<std::string, std::string>> variants;
  // CRLF line ends.
  std::string crlf;
  for (char c : SmallTrc()) crlf += c == '\n' ? std::string("\r\n") : std::string(1, c);
  variants.emplace_back("CRLF", crlf);
  // Name row without its trailing tabs; no blank line after the axis row.
  variants.emplace_back("no trailing tab",
                        ReplaceOnce(ReplaceOnce(SmallTrc(), "RHip\t\t\n", "RHip\n"), "Z3\n\n", "Z3\n"));
  // Header keys in another order, padded values, no CameraRate, cm units with values / 10.
  std::string reordered = ReplaceOnce(
      SmallTrc(),
      "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n"
      "100\t100\t4\t3\tmm\t100\t1\t4\n",
      "Units\tNumMarkers\tNumFrames\tDataRate\nmm\t 3\t      4\t100.00\n");
  variants.emplace_back("reordered keys", reordered);
  // Extra columns after the last marker and a trailing blank line.
  std::string extra = SmallTrc();
  extra = ReplaceOnce(extra, "-100\t900\t0\n", "-100\t900\t0\t\t\n");
  extra += "\n\n";
  variants.emplace_back("extra cells", extra);
  for (const auto& [what, text] : variants) {
    MarkerTrajectories m;
    const Status s = ParseTrc("variant.trc", text, &m);
    ASSERT_TRUE(s.ok()) << what << ": " << s.message();
    ExpectSameMarkers(reference, m, 0.0);
  }

  // Space-separated, no tabs at all (names cannot hold spaces; missing samples are NaN).
  const std::string spaces =
      "PathFileType 4 (X/Y/Z) s.trc\n"
      "DataRate CameraRate NumFrames NumMarkers Units\n"
      "50 50 2 2 m\n"
      "Frame# Time A B\n"
      "X1 Y1 Z1 X2 Y2 Z2\n"
      "1 0.00 0.1 0.2 0.3 NaN NaN NaN\n"
      "2 0.02 0.4 0.5 0.6 1 2 3\n";
  MarkerTrajectories m;
  ASSERT_TRUE(ParseTrc("s.trc", spaces, &m).ok());
  EXPECT_EQ(m.labels, (std::vector<std::string>{"A", "B"}));
  EXPECT_FALSE(m.valid(0, 1));
  EXPECT_NEAR(m.position(1, 1).z(), 3.0, 0);
  EXPECT_NEAR(m.position(0, 0).y(), 0.2, 0);

  // Centimetres.
  MarkerTrajectories cm;
  ASSERT_TRUE(ParseTrc("cm.trc", ReplaceOnce(SmallTrc(), "\tmm\t", "\tcm\t"), &cm).ok());
  EXPECT_NEAR(cm.position(0, 0).y(), 17.0, 1e-12);
}

TEST(Trc, RoundTripsRealFile) {
  MOCAP_REAL_FILE(path, "opensim_gait2354_subject01/subject01_walk1.trc");
  MarkerTrajectories original;
  ASSERT_TRUE(ReadTrc(path, &original).ok());
  for (const char* units : {"mm", "m", "cm"}) {
    for (const char* axis : {"Y", "Z"}) {
      TrcWriteOptions write;
      write.units = units;
      write.up_axis = axis;
      const std::string out = TempDir() + "/walk.trc";
      ASSERT_TRUE(WriteTrc(out, original, write).ok());
      MarkerTrajectories again;
      TrcInfo info;
      TrcReadOptions read;
      read.up_axis = axis;
      ASSERT_TRUE(ReadTrc(out, &again, &info, read).ok()) << units << axis;
      EXPECT_EQ(info.units, units);
      EXPECT_EQ(again.first_frame, 1);
      ExpectSameMarkers(original, again, 1e-9);
    }
  }
}

TEST(Trc, RoundTripsMissingSamplesAndTime) {
  MarkerTrajectories m;
  m.frame_rate = 120.0;
  m.first_frame = 7;
  m.Resize(5, 3);
  m.labels = {"Left Knee", "RKNE", "Sub:LASI"};
  for (int f = 0; f < 5; ++f)
    for (int k = 0; k < 3; ++k) {
      if ((f + k) % 3 == 0) continue;  // leave missing
      m.positions[m.Index(f, k)] = Eigen::Vector3d(0.1234567891 * f - k, 1.0 / 3.0 + f, -2.0 / 7.0 * k);
      m.states[m.Index(f, k)] = SampleState::kMeasured;
    }
  TrcWriteOptions write;
  write.first_time = 0.5;
  const std::string text = SerializeTrc(m, "synthetic.trc", write);
  MarkerTrajectories again;
  TrcInfo info;
  ASSERT_TRUE(ParseTrc("synthetic.trc", text, &again, &info).ok()) << text;
  EXPECT_EQ(again.first_frame, 7);
  EXPECT_DOUBLE_EQ(info.first_time, 0.5);
  EXPECT_DOUBLE_EQ(info.data_rate, 120.0);
  ExpectSameMarkers(m, again, 1e-9);
  // The printed resolution is 1e-6 mm: the error must be below it, and not zero
  // (the values above are not representable in 6 decimals).
  double worst = 0;
  for (size_t i = 0; i < m.positions.size(); ++i)
    if (m.states[i] != SampleState::kMissing)
      worst = std::max(worst, (m.positions[i] - again.positions[i]).cwiseAbs().maxCoeff());
  EXPECT_GT(worst, 0.0);
  EXPECT_LE(worst, 0.5e-9 + 1e-15);
  // Missing samples are empty cells, not NaN.
  EXPECT_EQ(text.find("nan"), std::string::npos);
  EXPECT_EQ(text.find("NaN"), std::string::npos);
}

TEST(Trc, WriteRefusesBadInput) {
  MarkerTrajectories m;
  m.frame_rate = 60;
  m.Resize(1, 1);
  m.labels = {"A\tB"};
  const std::string out = TempDir() + "/bad.trc";
  Status s = WriteTrc(out, m);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("label"), std::string::npos) << s.message();
  m.labels = {"A"};
  TrcWriteOptions options;
  options.units = "inch";
  s = WriteTrc(out, m, options);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("units"), std::string::npos) << s.message();
  m.frame_rate = 0;
  EXPECT_FALSE(WriteTrc(out, m).ok());
  std::string dummy;
  EXPECT_FALSE(ReadFileText(out, &dummy).ok());  // nothing was written
}

TEST(Trc, RefusesTruncatedFiles) {
  const std::string full = SmallTrc();
  MarkerTrajectories m;
  ASSERT_TRUE(ParseTrc("t.trc", full, &m).ok());
  // Every prefix but the one that only drops the final newline must be refused.
  for (size_t n = 0; n + 1 < full.size(); ++n) {
    const Status s = ParseTrc("t.trc", full.substr(0, n), &m);
    EXPECT_FALSE(s.ok()) << "prefix " << n << " accepted";
    if (!s.ok()) {
      EXPECT_EQ(s.message().rfind("t.trc: ", 0), 0u) << s.message();
    }
  }
  EXPECT_TRUE(ParseTrc("t.trc", full.substr(0, full.size() - 1), &m).ok());
}

TEST(Trc, RefusesTruncatedRealFile) {
  MOCAP_REAL_FILE(path, "opensim_gait2354_subject01/subject01_walk1.trc");
  const std::string full = Slurp(path);
  // A cut inside the very last number can leave a shorter valid number ("169.86432"):
  // undetectable in a text format. Every cut before the last cell must be refused.
  const size_t last_cell = full.find_last_of('\t') + 1;
  MarkerTrajectories m;
  int tried = 0;
  for (size_t n = 0; n < last_cell; n += 1 + n / 50) {
    const Status s = ParseTrc("walk.trc", full.substr(0, n), &m);
    EXPECT_FALSE(s.ok()) << "prefix " << n << " accepted";
    ++tried;
  }
  EXPECT_GT(tried, 200);
  for (size_t n = last_cell; n < full.size(); ++n) {
    const Status s = ParseTrc("walk.trc", full.substr(0, n), &m);
    if (s.ok()) {
      EXPECT_EQ(m.num_frames, 151);  // only the last coordinate can differ
    }
  }
}

TEST(Trc, RefusesLyingCounts) {
  ExpectRefused(ReplaceOnce(SmallTrc(), "100\t100\t4\t3\t", "100\t100\t4\t4\t"),
                "NumMarkers says 4, the name row has 3 names");
  ExpectRefused(ReplaceOnce(SmallTrc(), "100\t100\t4\t3\t", "100\t100\t4\t2\t"),
                "NumMarkers says 2, the name row has 3 names");
  ExpectRefused(ReplaceOnce(SmallTrc(), "100\t100\t4\t3\t", "100\t100\t5\t3\t"),
                "NumFrames says 5, the file has 4 rows");
  ExpectRefused(ReplaceOnce(SmallTrc(), "100\t100\t4\t3\t", "100\t100\t3\t3\t"),
                "NumFrames says 3, the file has 4 rows");
  // Absurd counts in a tiny file: refused, and nothing is sized by them.
  ExpectRefused(ReplaceOnce(SmallTrc(), "100\t100\t4\t3\t", "100\t100\t2147483648\t3\t"),
                "NumFrames '2147483648' is not a frame count");
  ExpectRefused(ReplaceOnce(SmallTrc(), "100\t100\t4\t3\t", "100\t100\t2147483647\t3\t"),
                "NumFrames says 2147483647, the file has 4 rows");
  ExpectRefused(ReplaceOnce(SmallTrc(), "100\t100\t4\t3\t", "100\t100\t4\t2147483647\t"), "NumMarkers says 2147483647");
  ExpectRefused(ReplaceOnce(SmallTrc(), "100\t100\t4\t3\t", "100\t100\t-4\t3\t"), "NumFrames");

  MOCAP_REAL_FILE(path, "opensim_gait2354_subject01/subject01_walk1.trc");
  // Drop the last 11 rows of the 151.
  std::string text = Slurp(path);
  for (int i = 0; i < 11; ++i) text.erase(text.find_last_of('\n', text.size() - 2) + 1);
  ExpectRefused(text, "NumFrames says 151, the file has 140 rows");
}

TEST(Trc, RefusesBadCells) {
  ExpectRefused(ReplaceOnce(SmallTrc(), "\t1701\t", "\t17o1\t"), "line 8: marker 'Head Top': '17o1' is not a number");
  ExpectRefused(ReplaceOnce(SmallTrc(), "\t1701\t", "\t1701abc\t"), "is not a number");
  ExpectRefused(ReplaceOnce(SmallTrc(), "\t1701\t", "\tinf\t"), "line 8: marker 'Head Top': infinite coordinate");
  ExpectRefused(ReplaceOnce(SmallTrc(), "\t1701\t", "\t-Infinity\t"), "infinite coordinate");
  // NaN in one cell of an otherwise valid sample: partly missing.
  ExpectRefused(ReplaceOnce(SmallTrc(), "\t1701\t", "\tNaN\t"), "partly missing");
  ExpectRefused(ReplaceOnce(SmallTrc(), "\t1701\t", "\t\t"), "partly missing");
  ExpectRefused(ReplaceOnce(SmallTrc(), "2\t0.01\t", "2\tsoon\t"), "line 8: Time 'soon'");
  ExpectRefused(ReplaceOnce(SmallTrc(), "2\t0.01\t", "two\t0.01\t"), "line 8: Frame# 'two'");
  ExpectRefused(ReplaceOnce(SmallTrc(), "\t-100\t901\t0\n", "\t-100\t901\n"), "line 8: frame row has 10 cells");
}

TEST(Trc, RefusesBadHeaders) {
  ExpectRefused("", "empty file");
  ExpectRefused("PathFileType\t4\n", "fewer than 4 lines");
  ExpectRefused(ReplaceOnce(SmallTrc(), "PathFileType", "PathFile"), "does not start with PathFileType");
  ExpectRefused(ReplaceOnce(SmallTrc(), "PathFileType\t4", "PathFileType\t9"), "unsupported PathFileType");
  ExpectRefused(ReplaceOnce(SmallTrc(), "\tmm\t", "\tfeet\t"), "unknown Units 'feet'");
  ExpectRefused(ReplaceOnce(SmallTrc(), "100\t100\t4", "0\t100\t4"), "DataRate '0' is not a positive number");
  ExpectRefused(ReplaceOnce(SmallTrc(), "100\t100\t4", "nan\t100\t4"), "DataRate");
  ExpectRefused(ReplaceOnce(SmallTrc(), "DataRate\t", "Rate\t"), "no value for DataRate");
  ExpectRefused(ReplaceOnce(SmallTrc(), "Frame#\tTime", "Time\tFrame#"), "line 4: expected the name row");
}

TEST(Trc, ReadReportsMissingFile) {
  MarkerTrajectories m;
  const Status s = ReadTrc(TempDir() + "/absent.trc", &m);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("absent.trc"), std::string::npos);
}

}  // namespace
}  // namespace mocap
