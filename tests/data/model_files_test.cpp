#include "data/model_files.h"

#include <gtest/gtest.h>

#include "data/kinematics.h"

namespace mocap {
namespace {

TEST(BuiltinSkeleton, HasTheAnatomyTheIssueAsksFor) {
  Skeleton s;
  ASSERT_TRUE(LoadBuiltinSkeleton(&s).ok());
  ASSERT_TRUE(s.Validate().ok());
  EXPECT_EQ(s.joints[0].name, "pelvis");
  EXPECT_EQ(s.joints[0].type, JointType::kFree);
  for (const char* name : {"spine", "chest", "neck", "head", "clavicle_l", "clavicle_r", "shoulder_l", "shoulder_r",
                           "wrist_l", "wrist_r", "hip_l", "hip_r", "ankle_l", "ankle_r"}) {
    const int j = s.FindJoint(name);
    ASSERT_GE(j, 0) << name;
    EXPECT_EQ(s.joints[j].type, JointType::kBall) << name;
    EXPECT_TRUE(s.joints[j].has_limits) << name;
  }
  for (const char* name : {"elbow_l", "elbow_r", "knee_l", "knee_r", "toe_l", "toe_r"}) {
    const int j = s.FindJoint(name);
    ASSERT_GE(j, 0) << name;
    EXPECT_EQ(s.joints[j].type, JointType::kHinge) << name;
  }
  // Elbows and knees bend one way only.
  EXPECT_DOUBLE_EQ(s.joints[s.FindJoint("knee_l")].limit_min.x(), 0.0);
  EXPECT_NEAR(s.joints[s.FindJoint("knee_l")].limit_max.x(), 150 * M_PI / 180, 1e-12);
  // Proportions of a 1.75 m adult standing on y = 0, left side at +X.
  std::vector<Rigid3d> rest;
  RestPose(s, &rest);
  const auto at = [&](const char* name) { return rest[s.FindJoint(name)].translation; };
  EXPECT_NEAR(at("head").y(), 1.61, 1e-9);
  EXPECT_GT(at("toe_l").y(), 0.0);
  EXPECT_LT(at("ankle_l").y(), 0.12);
  EXPECT_GT(at("wrist_l").x(), 0.5);
  EXPECT_LT(at("wrist_r").x(), -0.5);
  EXPECT_NEAR((at("hip_l") - at("knee_l")).norm(), (at("hip_r") - at("knee_r")).norm(), 1e-12);
}

TEST(BuiltinSkeleton, JsonRoundTrips) {
  Skeleton s, back;
  ASSERT_TRUE(LoadBuiltinSkeleton(&s).ok());
  ASSERT_TRUE(ParseSkeletonJson("rt.json", SerializeSkeletonJson(s), &back).ok());
  ASSERT_EQ(back.num_joints(), s.num_joints());
  for (int j = 0; j < s.num_joints(); ++j) {
    EXPECT_EQ(back.joints[j].name, s.joints[j].name);
    EXPECT_EQ(back.joints[j].parent, s.joints[j].parent);
    EXPECT_EQ(back.joints[j].type, s.joints[j].type);
    EXPECT_TRUE(back.joints[j].rest_translation.isApprox(s.joints[j].rest_translation, 1e-15));
    EXPECT_TRUE(back.joints[j].limit_max.isApprox(s.joints[j].limit_max, 1e-12));
  }
}

TEST(SkeletonJson, RefusesBadFiles) {
  Skeleton s;
  const auto fails = [&](const std::string& text, const std::string& expect) {
    const Status st = ParseSkeletonJson("bad.json", text, &s);
    EXPECT_FALSE(st.ok()) << text;
    EXPECT_NE(st.message().find("bad.json"), std::string::npos) << st.message();
    EXPECT_NE(st.message().find(expect), std::string::npos) << st.message();
  };
  fails("{", "not valid JSON");
  fails("[]", "object");
  fails(R"({"format":"other","joints":[]})", "mocap-skeleton");
  fails(R"({"format":"mocap-skeleton","joints":[{"name":"a","offset":[0,0]}]})", "3 numbers");
  fails(
      R"({"format":"mocap-skeleton","joints":[{"name":"a","offset":[0,0,0]},{"name":"b","parent":"zz","offset":[0,0,0]}]})",
      "not an earlier joint");
  fails(R"({"format":"mocap-skeleton","joints":[{"name":"a","offset":[0,0,0],"type":"slider"}]})", "unknown type");
  fails(
      R"({"format":"mocap-skeleton","joints":[{"name":"a","offset":[0,0,0]},{"name":"b","parent":"a","type":"hinge","offset":[0,0,0]}]})",
      "axis");
  fails(R"({"format":"mocap-skeleton","joints":[]})", "no joints");
}

// The CMU 41-marker set and the Plug-in Gait static trial's 35 markers, as
// listed in ../shared/data/real/c3d/MANIFEST.md (file order).
const char* kCmuLabels[] = {"LFWT", "RFWT", "LBWT", "RBWT", "LTHI", "LKNE", "LSHN", "LANK", "LHEE", "LMT5", "LTOE",
                            "RTHI", "RKNE", "RSHN", "RANK", "RHEE", "RMT5", "RTOE", "CLAV", "STRN", "C7",   "T10",
                            "RBAC", "LFHD", "RFHD", "LBHD", "RBHD", "LSHO", "LUPA", "LELB", "LFRM", "LWRA", "LWRB",
                            "LFIN", "RSHO", "RUPA", "RELB", "RFRM", "RWRA", "RWRB", "RFIN"};
const char* kPigLabels[] = {"LFHD", "RFHD", "LBHD", "RBHD", "C7",   "T10",  "CLAV", "STRN", "RBAK",
                            "LSHO", "LELB", "LWRA", "LWRB", "LFIN", "RSHO", "RELB", "RWRA", "RWRB",
                            "RFIN", "LASI", "RASI", "LPSI", "RPSI", "LTHI", "LKNE", "LTIB", "LANK",
                            "LHEE", "LTOE", "RTHI", "RKNE", "RTIB", "RANK", "RHEE", "RTOE"};

TEST(BuiltinMarkerSet, CoversCmuAndPluginGaitNames) {
  Skeleton s;
  MarkerSet m;
  ASSERT_TRUE(LoadBuiltinSkeleton(&s).ok());
  ASSERT_TRUE(LoadBuiltinMarkerSet(s, &m).ok());
  EXPECT_EQ(m.markers.size(), 41u);
  std::set<int> cmu;
  for (const char* label : kCmuLabels) {
    const int i = m.Find(std::string("Male:") + label);  // CMU files prefix the subject
    EXPECT_GE(i, 0) << label;
    cmu.insert(i);
  }
  EXPECT_EQ(cmu.size(), 41u);  // one marker per label, none shared
  std::set<int> pig;
  for (const char* label : kPigLabels) {
    const int i = m.Find(label);
    EXPECT_GE(i, 0) << label;
    pig.insert(i);
  }
  EXPECT_EQ(pig.size(), 35u);
  EXPECT_EQ(m.Find("lasi"), m.Find("LFWT"));  // alias, case-insensitive
  EXPECT_EQ(m.Find("nonsense"), -1);
  // Left markers sit at +X at rest, right ones at -X (left = +X, facing +Z).
  std::vector<Rigid3d> rest;
  RestPose(s, &rest);
  for (const MarkerDef& d : m.markers) {
    const Eigen::Vector3d p = rest[s.FindJoint(d.segment)] * d.offset;
    if (d.name[0] == 'L') {
      EXPECT_GT(p.x(), 0.0) << d.name;
    } else if (d.name[0] == 'R' && d.name != "RBAC") {
      EXPECT_LT(p.x(), 0.0) << d.name;
    }
    EXPECT_GT(p.y(), 0.0) << d.name;
    // Skin markers sit within a torso half-width (0.18 m) of their segment's bones (joint to each child).
    const int seg = s.FindJoint(d.segment);
    double nearest = (p - rest[seg].translation).norm();
    for (int c : s.Children(seg)) {
      const Eigen::Vector3d a = rest[seg].translation, b = rest[c].translation;
      const double t = std::clamp((p - a).dot(b - a) / (b - a).squaredNorm(), 0.0, 1.0);
      nearest = std::min(nearest, (p - (a + t * (b - a))).norm());
    }
    EXPECT_LT(nearest, 0.18) << d.name << " sits far from its segment";
  }
}

TEST(MarkerSetJson, RefusesUnknownSegmentAndDuplicates) {
  Skeleton s;
  ASSERT_TRUE(LoadBuiltinSkeleton(&s).ok());
  MarkerSet m;
  Status st = ParseMarkerSetJson(
      "m.json", R"({"format":"mocap-markerset","markers":[{"name":"A","segment":"tail","offset":[0,0,0]}]})", s, &m);
  EXPECT_NE(st.message().find("tail"), std::string::npos) << st.message();
  st = ParseMarkerSetJson("m.json",
                          R"({"format":"mocap-markerset","markers":[{"name":"A","segment":"head","offset":[0,0,0]},
                             {"name":"a","segment":"head","offset":[0,0,0]}]})",
                          s, &m);
  EXPECT_NE(st.message().find("duplicate"), std::string::npos) << st.message();
  st = ParseMarkerSetJson(
      "m.json",
      R"({"format":"mocap-markerset","markers":[{"name":"A","segment":"head","offset":[0,0,0],"weight":-1}]})", s, &m);
  EXPECT_NE(st.message().find("weight"), std::string::npos) << st.message();
  for (const char* bad : {"-0.001", "\"5mm\""}) {
    st = ParseMarkerSetJson("m.json",
                            std::string(R"({"format":"mocap-markerset","markers":[{"name":"A","segment":"head",)") +
                                R"("offset":[0,0,0],"offset_sigma":)" + bad + "}]}",
                            s, &m);
    EXPECT_NE(st.message().find("offset_sigma"), std::string::npos) << bad << ": " << st.message();
  }
}

// A marker's calibration prior spread (offset_sigma) reads, writes back, and
// is absent (0: the calibration's default) unless given.
TEST(MarkerSetJson, OffsetSigmaRoundTrips) {
  Skeleton s;
  ASSERT_TRUE(LoadBuiltinSkeleton(&s).ok());
  MarkerSet m;
  ASSERT_TRUE(ParseMarkerSetJson("m.json",
                                 R"({"format":"mocap-markerset","markers":[
                                     {"name":"A","segment":"head","offset":[0,0.1,0],"offset_sigma":0.004},
                                     {"name":"B","segment":"head","offset":[0,0.2,0]}]})",
                                 s, &m)
                  .ok());
  ASSERT_EQ(m.markers.size(), 2u);
  EXPECT_EQ(m.markers[0].offset_sigma, 0.004);
  EXPECT_EQ(m.markers[1].offset_sigma, 0.0);
  MarkerSet back;
  const std::string text = SerializeMarkerSetJson(m);
  ASSERT_TRUE(ParseMarkerSetJson("back.json", text, s, &back).ok()) << text;
  EXPECT_EQ(back.markers[0].offset_sigma, 0.004);
  EXPECT_EQ(back.markers[1].offset_sigma, 0.0);
  EXPECT_EQ(text.find("offset_sigma", text.find("\"B\"")), std::string::npos) << text;
  // The built-in set: the knee and ankle markers (bony landmarks at their joints' level) have their own.
  MarkerSet builtin;
  ASSERT_TRUE(LoadBuiltinMarkerSet(s, &builtin).ok());
  for (const MarkerDef& d : builtin.markers) {
    const bool landmark = d.name.find("KNE") != std::string::npos || d.name.find("ANK") != std::string::npos;
    EXPECT_EQ(d.offset_sigma, landmark ? 0.0075 : 0.0) << d.name;
  }
}

TEST(LabelKey, StripsSubjectPrefixAndCase) {
  EXPECT_EQ(LabelKey("Male:LFWT"), "lfwt");
  EXPECT_EQ(LabelKey("  RBAK "), "rbak");
  EXPECT_EQ(LabelKey("Daphnee:ASISr"), "asisr");
}

}  // namespace
}  // namespace mocap
