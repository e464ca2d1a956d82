#include "data/mot.h"

#include <gtest/gtest.h>

#include <string>

#include "data/io.h"
#include "tests/support/test_paths.h"

namespace mocap {
namespace {

const char kGood[] =
    "Coordinates\nversion=1\nnRows=2\nnColumns=3\ninDegrees=yes\n\nUnits are S.I. units\n\nendheader\n"
    "time\tknee\tpelvis_tx\n      0.40000000\t    -54.91982332\t 0.60102028\n      0.41666667\t -50.0\t0.598\n";

TEST(Mot, RefusesBadFiles) {
  MotTable t;
  ASSERT_TRUE(ParseMot("a.mot", kGood, &t).ok());
  const std::string good = kGood;
  struct Case {
    std::string text, expect;
  } cases[] = {
      {"Coordinates\nversion=1\ntime\tq\n0 1\n", "no 'endheader'"},
      {good.substr(0, good.size() - 10), "cells, expected 3"},  // truncated mid-row
      {"x\nendheader\nframe\tq\n0\t1\n", "not 'time'"},
      {"x\nnColumns=4\nendheader\ntime\tq\n0\t1\n", "nColumns=4"},
      {"x\nnRows=3\nendheader\ntime\tq\n0\t1\n", "nRows=3"},
      {"x\nendheader\ntime\tq\n0\tabc\n", "'abc' is not a number"},
      {"x\nendheader\ntime\tq\n0\tnan\n", "non-finite"},
      {"x\nendheader\ntime\tq\n1\t0\n0\t0\n", "time decreases"},
      {"x\nendheader\n", "no column names"},
  };
  for (const auto& c : cases) {
    const Status s = ParseMot("a.mot", c.text, &t);
    EXPECT_FALSE(s.ok()) << c.expect;
    EXPECT_NE(s.message().find(c.expect), std::string::npos) << s.message();
    EXPECT_EQ(s.message().rfind("a.mot: ", 0), 0u) << s.message();
  }
  EXPECT_FALSE(ReadMot("/nonexistent/x.mot", &t).ok());
  MotTable bad;
  bad.columns = {"q"};
  bad.times = {0.0};
  EXPECT_FALSE(WriteMot(::mocap::testing::TempDir() + "/bad.mot", bad).ok());  // no values
  bad.values = {1.0};
  bad.columns = {"has space"};
  EXPECT_FALSE(WriteMot(::mocap::testing::TempDir() + "/bad.mot", bad).ok());
}

TEST(Mot, ParsesOpenSimLayout) {
  MotTable t;
  ASSERT_TRUE(ParseMot("a.mot", kGood, &t).ok());
  EXPECT_EQ(t.name, "Coordinates");
  EXPECT_TRUE(t.in_degrees);
  ASSERT_EQ(t.num_columns(), 2);
  ASSERT_EQ(t.num_rows(), 2);
  EXPECT_EQ(t.Find("pelvis_tx"), 1);
  EXPECT_DOUBLE_EQ(t.at(0, 0), -54.91982332);
  EXPECT_DOUBLE_EQ(t.times[1], 0.41666667);
}

TEST(Mot, RoundTripsAndKeepsOpenSimHeader) {
  MotTable t;
  t.in_degrees = true;
  t.columns = {"a", "b"};
  t.times = {0.0, 1.0 / 60};
  t.values = {1.234567891, -2.0, 3.0, 1e-9};
  const std::string path = ::mocap::testing::TempDir() + "/t.mot";
  ASSERT_TRUE(WriteMot(path, t).ok());
  std::string text;
  ASSERT_TRUE(ReadFileText(path, &text).ok());
  EXPECT_EQ(text.rfind("Coordinates\nversion=1\nnRows=2\nnColumns=3\ninDegrees=yes\n", 0), 0u) << text;
  EXPECT_NE(text.find("\nendheader\ntime\ta\tb\n"), std::string::npos);
  MotTable back;
  ASSERT_TRUE(ReadMot(path, &back).ok());
  EXPECT_EQ(back.columns, t.columns);
  ASSERT_EQ(back.values.size(), t.values.size());
  for (size_t i = 0; i < t.values.size(); ++i) EXPECT_NEAR(back.values[i], t.values[i], 1e-8);
  EXPECT_NEAR(back.times[1], t.times[1], 1e-8);
}

TEST(Mot, ReadsSharedOpenSimResult) {
  MOCAP_REAL_FILE(path, "opensim_gait2354_subject01/expected/subject01_walk1_ik.mot");
  MotTable t;
  ASSERT_TRUE(ReadMot(path, &t).ok()) << ReadMot(path, &t).message();
  EXPECT_EQ(t.num_rows(), 73);
  EXPECT_EQ(t.num_columns(), 23);
  EXPECT_TRUE(t.in_degrees);
  EXPECT_DOUBLE_EQ(t.at(0, t.Find("pelvis_tilt")), 4.84455933);
  EXPECT_DOUBLE_EQ(t.at(0, t.Find("knee_angle_r")), -54.91982332);
  EXPECT_NEAR(t.times.back(), 1.6, 1e-8);
}

}  // namespace
}  // namespace mocap
