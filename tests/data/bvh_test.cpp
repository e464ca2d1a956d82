#include "data/bvh.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <random>
#include <sstream>

#include "data/io.h"
#include "data/kinematics.h"
#include "data/rotation.h"
#include "tests/support/test_paths.h"

namespace mocap {
namespace {

constexpr double kDeg = M_PI / 180.0;

std::string ReadText(const std::string& path) {
  std::string text;
  EXPECT_TRUE(ReadFileText(path, &text).ok()) << path;
  return text;
}

std::string Replace(std::string s, const std::string& from, const std::string& to) {
  for (size_t at = s.find(from); at != std::string::npos; at = s.find(from, at + to.size()))
    s.replace(at, from.size(), to);
  return s;
}

BvhReadOptions Units(double metres_per_unit) {
  BvhReadOptions o;
  o.metres_per_unit = metres_per_unit;
  return o;
}

Eigen::Vector3d WorldPosition(const BvhClip& clip, int frame, const std::string& joint) {
  std::vector<Rigid3d> world;
  ForwardKinematics(clip.animation.skeleton, clip.animation.motion, frame, &world);
  const int j = clip.animation.skeleton.FindJoint(joint);
  EXPECT_GE(j, 0) << joint;
  return j < 0 ? Eigen::Vector3d::Constant(NAN) : world[j].translation;
}

// Degrees of a joint's rotation at a frame, as Euler angles in `order`.
Eigen::Vector3d EulerDegrees(const BvhClip& clip, int frame, const std::string& joint, const std::string& order) {
  const int j = clip.animation.skeleton.FindJoint(joint);
  EXPECT_GE(j, 0) << joint;
  return EulerFromQuaternion(clip.animation.motion.rotation(frame, j), order) / kDeg;
}

std::string ChannelList(const std::vector<BvhChannel>& channels) {
  std::string s;
  for (BvhChannel c : channels) s += (s.empty() ? "" : " ") + std::string(BvhChannelName(c));
  return s;
}

// Largest differences between two animations of the same joints (matched by
// name): world positions in metres, local rotations in radians, every frame.
struct Difference {
  double position = 0.0;
  double rotation = 0.0;
};
Difference Compare(const Animation& a, const Animation& b) {
  Difference d;
  EXPECT_EQ(a.skeleton.num_joints(), b.skeleton.num_joints());
  EXPECT_EQ(a.motion.num_frames, b.motion.num_frames);
  EXPECT_NEAR(a.motion.frame_rate, b.motion.frame_rate, 1e-6 * a.motion.frame_rate);
  if (a.skeleton.num_joints() != b.skeleton.num_joints() || a.motion.num_frames != b.motion.num_frames) {
    d.position = d.rotation = INFINITY;
    return d;
  }
  std::vector<int> b_of_a(a.skeleton.num_joints());
  for (int j = 0; j < a.skeleton.num_joints(); ++j) {
    b_of_a[j] = b.skeleton.FindJoint(a.skeleton.joints[j].name);
    EXPECT_GE(b_of_a[j], 0) << "joint '" << a.skeleton.joints[j].name << "' lost";
    if (b_of_a[j] < 0) {
      d.position = d.rotation = INFINITY;
      return d;
    }
  }
  std::vector<Rigid3d> wa, wb;
  for (int f = 0; f < a.motion.num_frames; ++f) {
    ForwardKinematics(a.skeleton, a.motion, f, &wa);
    ForwardKinematics(b.skeleton, b.motion, f, &wb);
    for (int j = 0; j < a.skeleton.num_joints(); ++j) {
      d.position = std::max(d.position, (wa[j].translation - wb[b_of_a[j]].translation).norm());
      d.rotation = std::max(d.rotation, AngleBetween(a.motion.rotation(f, j), b.motion.rotation(f, b_of_a[j])));
    }
  }
  return d;
}

// ------------------------------------------------------------ hand-worked

TEST(Bvh, HandWorkedTwoJoints) {
  // fixtures/bvh/two_joints.bvh, in cm: Pelvis at (10, 20, 30) with ZXY
  // rotations, Spine 10 up, End Site 5 further.
  BvhClip clip;
  ASSERT_TRUE(ReadBvh(testing::TestFile("data/fixtures/bvh/two_joints.bvh"), &clip, Units(0.01)).ok());
  const Skeleton& s = clip.animation.skeleton;
  ASSERT_EQ(s.num_joints(), 3);
  EXPECT_EQ(s.joints[0].name, "Pelvis");
  EXPECT_EQ(s.joints[1].name, "Spine");
  EXPECT_EQ(s.joints[2].name, "Spine_End");
  EXPECT_EQ(s.joints[0].type, JointType::kFree);
  EXPECT_EQ(s.joints[1].type, JointType::kBall);
  EXPECT_EQ(s.joints[2].type, JointType::kFixed);
  EXPECT_EQ(s.joints[2].parent, 1);
  EXPECT_TRUE(s.joints[0].rest_translation.isApprox(Eigen::Vector3d(0.01, 0.02, 0.03), 1e-15));
  EXPECT_TRUE(s.joints[1].rest_translation.isApprox(Eigen::Vector3d(0, 0.10, 0), 1e-15));
  EXPECT_TRUE(s.joints[2].rest_translation.isApprox(Eigen::Vector3d(0, 0.05, 0), 1e-15));
  EXPECT_TRUE(s.joints[1].rest_rotation.coeffs().isApprox(Eigen::Quaterniond::Identity().coeffs()));
  EXPECT_EQ(clip.unit_name, "cm");
  EXPECT_FALSE(clip.unit_guessed);
  EXPECT_EQ(clip.animation.source_units, "cm");
  EXPECT_EQ(clip.animation.name, "two_joints");
  EXPECT_DOUBLE_EQ(clip.frame_time, 0.04);
  EXPECT_DOUBLE_EQ(clip.animation.motion.frame_rate, 25.0);
  ASSERT_EQ(clip.animation.motion.num_frames, 3);
  ASSERT_EQ(clip.channels.size(), 3u);
  EXPECT_EQ(ChannelList(clip.channels[0]), "Xposition Yposition Zposition Zrotation Xrotation Yrotation");
  EXPECT_EQ(ChannelList(clip.channels[1]), "Zrotation Xrotation Yrotation");
  EXPECT_TRUE(clip.channels[2].empty());

  // Frame 0: Rz(90) turns +Y into -X. Spine = (10,20,30) + (-10,0,0).
  EXPECT_TRUE(WorldPosition(clip, 0, "Pelvis").isApprox(Eigen::Vector3d(0.10, 0.20, 0.30), 1e-12));
  EXPECT_LT((WorldPosition(clip, 0, "Spine") - Eigen::Vector3d(0.0, 0.20, 0.30)).norm(), 1e-12);
  EXPECT_LT((WorldPosition(clip, 0, "Spine_End") - Eigen::Vector3d(-0.05, 0.20, 0.30)).norm(), 1e-12);
  // Frame 1: Rz(90) * Rx(90): Rx first turns +Y into +Z, which Rz keeps. The
  // other composition order (Rx * Rz) would give (0, 20, 30) again.
  EXPECT_LT((WorldPosition(clip, 1, "Spine") - Eigen::Vector3d(0.10, 0.20, 0.40)).norm(), 1e-12);
  EXPECT_LT((WorldPosition(clip, 1, "Spine_End") - Eigen::Vector3d(0.10, 0.20, 0.45)).norm(), 1e-12);
  // Frame 2: Spine's Rz(-90) undoes the root's, then Ry(0.25) keeps +Y.
  EXPECT_LT((WorldPosition(clip, 2, "Spine_End") - Eigen::Vector3d(0.0, 0.25, 0.30)).norm(), 1e-12);
  const Eigen::Vector3d spine = EulerDegrees(clip, 2, "Spine", "ZXY");
  EXPECT_NEAR(spine[0], -90.0, 1e-9);
  EXPECT_NEAR(spine[1], 0.0, 1e-9);
  EXPECT_NEAR(spine[2], 0.25, 1e-9);
  // Root OFFSET (1,2,3) is replaced by the position channels, not added.
  EXPECT_TRUE(clip.animation.motion.root_translation(0).isApprox(Eigen::Vector3d(0.10, 0.20, 0.30), 1e-15));
}

TEST(Bvh, PositionChannelsReplaceTheirAxisOfTheOffset) {
  // B has OFFSET (4,5,6) and one position channel, Yposition = 7: its local
  // translation is (4,7,6). Xrotation 90 turns End's +Z into -Y.
  const std::string text =
      "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n"
      "JOINT B\n{\nOFFSET 4 5 6\nCHANNELS 2 Yposition Xrotation\nEnd Site\n{\nOFFSET 0 0 1\n}\n}\n}\n"
      "MOTION\nFrames: 1\nFrame Time: 0.5\n1 2 3 7 90\n";
  BvhClip clip;
  ASSERT_TRUE(ParseBvh("pos.bvh", text, &clip, Units(1.0)).ok());
  EXPECT_EQ(clip.unit_name, "m");
  EXPECT_EQ(clip.animation.skeleton.joints[0].type, JointType::kFree);
  EXPECT_EQ(clip.animation.skeleton.joints[1].type, JointType::kBall);
  EXPECT_TRUE(clip.animation.motion.translation(0, 1).isApprox(Eigen::Vector3d(4, 7, 6), 1e-15));
  EXPECT_LT((WorldPosition(clip, 0, "B") - Eigen::Vector3d(5, 9, 9)).norm(), 1e-12);
  EXPECT_LT((WorldPosition(clip, 0, "B_End") - Eigen::Vector3d(5, 8, 9)).norm(), 1e-12);
}

TEST(Bvh, OneOrTwoRotationChannelsComposeInListedOrder) {
  // Yrotation 90 then Xrotation 90: Ry(90) * Rx(90). Rx(90) takes the End
  // Site's +Y to +Z, then Ry(90) takes +Z to +X.
  const std::string text =
      "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 2 Yrotation Xrotation\n"
      "End Site\n{\nOFFSET 0 1 0\n}\n}\nMOTION\nFrames: 1\nFrame Time: 1\n90 90\n";
  BvhClip clip;
  ASSERT_TRUE(ParseBvh("two.bvh", text, &clip, Units(1.0)).ok());
  EXPECT_LT((WorldPosition(clip, 0, "A_End") - Eigen::Vector3d(1, 0, 0)).norm(), 1e-12);
}

TEST(Bvh, LineEndingsWhitespaceAndCaseDoNotMatter) {
  const std::string lf = ReadText(testing::TestFile("data/fixtures/bvh/two_joints.bvh"));
  const size_t motion = lf.find("MOTION");
  ASSERT_NE(motion, std::string::npos);
  const std::string crlf = Replace(lf, "\n", "\r\n");
  const std::string cr = Replace(lf, "\n", "\r");
  // CMU style: CRLF hierarchy, LF motion; and tabs after the labels, blank
  // padding, lower-case keywords, a brace on the JOINT line.
  const std::string mixed = Replace(lf.substr(0, motion), "\n", "\r\n") + lf.substr(motion);
  std::string odd = Replace(Replace(lf, "Frames: ", "Frames:\t"), "Frame Time: ", "Frame Time:\t");
  odd = Replace(Replace(odd, "JOINT Spine\n\t{", "joint Spine {"), "End Site", "end   site");
  odd = Replace(Replace(odd, "OFFSET", "offset"), " ", " \t ");
  odd = "\xEF\xBB\xBF" + Replace(odd, "\n", "  \n\n");

  BvhClip reference;
  ASSERT_TRUE(ParseBvh("lf.bvh", lf, &reference, Units(0.01)).ok());
  for (const auto& [label, text] :
       std::map<std::string, std::string>{{"crlf", crlf}, {"cr", cr}, {"mixed", mixed}, {"odd", odd}}) {
    BvhClip clip;
    const Status s = ParseBvh(label, text, &clip, Units(0.01));
    ASSERT_TRUE(s.ok()) << label << ": " << s.message();
    const Difference d = Compare(reference.animation, clip.animation);
    EXPECT_EQ(d.position, 0.0) << label;
    EXPECT_EQ(d.rotation, 0.0) << label;
    EXPECT_EQ(clip.animation.skeleton.joints[2].name, "Spine_End") << label;
  }
}

// ------------------------------------------------------------ units

Skeleton Chain(double height) {
  // Root, a leg down and a spine up: the extent along y is `height`.
  Skeleton s;
  s.joints.resize(3);
  s.joints[0].name = "Hips";
  s.joints[0].type = JointType::kFree;
  s.joints[1].name = "Foot";
  s.joints[1].parent = 0;
  s.joints[1].rest_translation = Eigen::Vector3d(0.05 * height, -0.55 * height, 0);
  s.joints[2].name = "Head";
  s.joints[2].parent = 0;
  s.joints[2].rest_translation = Eigen::Vector3d(0, 0.45 * height, 0);
  return s;
}

TEST(Bvh, GuessesUnitsFromTheSkeletonSize) {
  struct Case {
    double height;
    double metres_per_unit;
    const char* name;
  };
  const Case cases[] = {{1.7, 1.0, "m"},
                        {1.0, 1.0, "m"},
                        {2.1, 1.0, "m"},
                        {30.0, 0.056444, "CMU (0.056444 m)"},
                        {20.0, 0.056444, "CMU (0.056444 m)"},
                        {67.0, 0.0254, "in"},
                        {45.0, 0.0254, "in"},
                        {170.0, 0.01, "cm"},
                        {110.0, 0.01, "cm"},
                        {1700.0, 0.001, "mm"},
                        {0.0, 0.01, "cm"}};
  for (const Case& c : cases) {
    std::string name;
    EXPECT_DOUBLE_EQ(GuessBvhUnits(Chain(c.height), &name), c.metres_per_unit) << c.height;
    EXPECT_EQ(name, c.name) << c.height;
  }
  // A T-pose lying along x counts the same as standing.
  Skeleton lying = Chain(170.0);
  for (Joint& j : lying.joints) j.rest_translation = Eigen::Vector3d(j.rest_translation.y(), 0, 0);
  EXPECT_DOUBLE_EQ(GuessBvhUnits(lying, nullptr), 0.01);
}

TEST(Bvh, GivenUnitsAreNamed) {
  const std::string text = ReadText(testing::TestFile("data/fixtures/bvh/two_joints.bvh"));
  BvhClip clip;
  ASSERT_TRUE(ParseBvh("u.bvh", text, &clip, Units(0.056444)).ok());
  EXPECT_EQ(clip.unit_name, "CMU (0.056444 m)");
  ASSERT_TRUE(ParseBvh("u.bvh", text, &clip, Units(0.025)).ok());
  EXPECT_EQ(clip.unit_name, "0.025 m per unit");
  EXPECT_FALSE(clip.unit_guessed);
  EXPECT_NEAR(clip.animation.motion.root_translation(0).x(), 0.25, 1e-15);
  // The guess: this skeleton is 15 units tall, which reads as CMU units.
  ASSERT_TRUE(ParseBvh("u.bvh", text, &clip).ok());
  EXPECT_TRUE(clip.unit_guessed);
  EXPECT_EQ(clip.unit_name, "CMU (0.056444 m)");
  EXPECT_FALSE(ParseBvh("u.bvh", text, &clip, Units(INFINITY)).ok());
}

// ------------------------------------------------------------ real files

TEST(Bvh, CmuWalkMatchesManifest) {
  MOCAP_REAL_FILE(path, "bvh/cmu_131_01_start_walk_stop.bvh");
  BvhClip clip;
  const Status s = ReadBvh(path, &clip);
  ASSERT_TRUE(s.ok()) << s.message();
  // Parse time from memory, best of 5 (the machine is shared).
  const std::string text = ReadText(path);
  double ms = INFINITY;
  for (int i = 0; i < 5; ++i) {
    BvhClip again;
    const auto start = std::chrono::steady_clock::now();
    ASSERT_TRUE(ParseBvh(path, text, &again).ok());
    ms = std::min(ms, std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
  }
  std::cout << "[ info ] parsed the 716 KB CMU file in " << ms << " ms\n";
  EXPECT_LT(ms, 1000.0);  // milliseconds expected; this only catches pathologies

  const Skeleton& sk = clip.animation.skeleton;
  int joints = 0, end_sites = 0, channels = 0, zyx = 0, zxy = 0;
  std::vector<std::string> names;
  for (int j = 0; j < sk.num_joints(); ++j) {
    channels += static_cast<int>(clip.channels[j].size());
    if (clip.channels[j].empty()) {
      ++end_sites;
      EXPECT_EQ(sk.joints[j].type, JointType::kFixed);
      continue;
    }
    ++joints;
    names.push_back(sk.joints[j].name);
    const std::string list = ChannelList(clip.channels[j]);
    if (j == 0) {
      EXPECT_EQ(list, "Xposition Yposition Zposition Zrotation Yrotation Xrotation");
    } else {
      zyx += list == "Zrotation Yrotation Xrotation";
      zxy += list == "Zrotation Xrotation Yrotation";
    }
  }
  EXPECT_EQ(joints, 31);
  EXPECT_EQ(end_sites, 7);
  EXPECT_EQ(channels, 96);
  EXPECT_EQ(zyx, 18);
  EXPECT_EQ(zxy, 12);
  const std::vector<std::string> expected = {
      "Hips",        "LHipJoint",     "LeftHip",      "LeftKnee",   "LeftAnkle", "LeftToe",  "RHipJoint", "RightHip",
      "RightKnee",   "RightAnkle",    "RightToe",     "lowerback",  "Chest",     "Chest2",   "lowerneck", "Neck",
      "Head",        "LeftCollar",    "LeftShoulder", "LeftElbow",  "LeftWrist", "lhand",    "LFingers",  "LThumb",
      "RightCollar", "RightShoulder", "RightElbow",   "RightWrist", "rhand",     "RFingers", "RThumb"};
  EXPECT_EQ(names, expected);
  EXPECT_EQ(sk.joints[sk.FindJoint("LeftToe_End")].parent, sk.FindJoint("LeftToe"));

  const Motion& m = clip.animation.motion;
  EXPECT_EQ(m.num_frames, 994);
  EXPECT_DOUBLE_EQ(clip.frame_time, 0.0083333);
  EXPECT_NEAR(m.frame_rate, 120.0, 0.001);
  EXPECT_NEAR(m.num_frames * clip.frame_time, 8.28, 0.005);  // the manifest's frames x frame time

  EXPECT_TRUE(clip.unit_guessed);
  EXPECT_EQ(clip.unit_name, "CMU (0.056444 m)");
  EXPECT_DOUBLE_EQ(clip.metres_per_unit, 0.056444);
  EXPECT_EQ(clip.animation.source_units, "CMU (0.056444 m)");
  // First motion line: 5.2300 16.9002 -33.8986 (root height 16.9 units = 0.954 m).
  EXPECT_NEAR(m.root_translation(0).x() / 0.056444, 5.2300, 1e-9);
  EXPECT_NEAR(m.root_translation(0).y() / 0.056444, 16.9002, 1e-9);
  EXPECT_NEAR(m.root_translation(0).y(), 0.954, 0.001);
  double zmin = INFINITY, zmax = -INFINITY;
  for (int f = 0; f < m.num_frames; ++f) {
    zmin = std::min(zmin, m.root_translation(f).z() / 0.056444);
    zmax = std::max(zmax, m.root_translation(f).z() / 0.056444);
  }
  EXPECT_NEAR(zmin, -33.9, 0.05);
  EXPECT_NEAR(zmax, 13.1, 0.05);
  EXPECT_NEAR((zmax - zmin) * 0.056444, 2.65, 0.01);
  // First frame, Hips "Zrotation Yrotation Xrotation" = -5.4029 9.8098 10.4956.
  const Eigen::Vector3d hips = EulerDegrees(clip, 0, "Hips", "ZYX");
  EXPECT_NEAR(hips[0], -5.4029, 1e-9);
  EXPECT_NEAR(hips[1], 9.8098, 1e-9);
  EXPECT_NEAR(hips[2], 10.4956, 1e-9);
}

TEST(Bvh, MocapBankMatchesBvhPythonExpectations) {
  MOCAP_REAL_FILE(path, "bvh/bvhpython_test_mocapbank.bvh");
  BvhClip clip;
  const Status s = ReadBvh(path, &clip);
  ASSERT_TRUE(s.ok()) << s.message();
  const Skeleton& sk = clip.animation.skeleton;
  EXPECT_TRUE(clip.unit_guessed);
  EXPECT_EQ(clip.unit_name, "cm");
  const double cm = clip.metres_per_unit;
  EXPECT_DOUBLE_EQ(cm, 0.01);

  std::vector<std::string> names;
  int end_sites = 0, channels = 0;
  for (int j = 0; j < sk.num_joints(); ++j) {
    channels += static_cast<int>(clip.channels[j].size());
    if (clip.channels[j].empty()) {
      ++end_sites;
    } else {
      names.push_back(sk.joints[j].name);
      if (j > 0) {
        EXPECT_EQ(ChannelList(clip.channels[j]), "Zrotation Xrotation Yrotation") << sk.joints[j].name;
      }
    }
  }
  EXPECT_EQ(names.size(), 19u);
  EXPECT_EQ(end_sites, 5);
  EXPECT_EQ(channels, 60);
  ASSERT_GT(names.size(), 17u);
  EXPECT_EQ(names[0], "Hips");
  EXPECT_EQ(names[17], "RightKnee");
  EXPECT_EQ(ChannelList(clip.channels[0]), "Xposition Yposition Zposition Zrotation Xrotation Yrotation");
  EXPECT_EQ(ChannelList(clip.channels[sk.FindJoint("LeftElbow")]), "Zrotation Xrotation Yrotation");
  EXPECT_TRUE(sk.joints[0].rest_translation.isZero());
  const Eigen::Vector3d elbow = sk.joints[sk.FindJoint("RightElbow")].rest_translation / cm;
  EXPECT_NEAR(elbow.x(), -2.6865, 1e-12);
  EXPECT_NEAR(elbow.y(), -25.0857, 1e-12);
  EXPECT_NEAR(elbow.z(), 1.2959, 1e-12);

  const Motion& m = clip.animation.motion;
  EXPECT_EQ(m.num_frames, 455);
  EXPECT_DOUBLE_EQ(clip.frame_time, 0.033333);
  EXPECT_NEAR(m.num_frames * clip.frame_time, 15.17, 0.005);  // the manifest's frames x frame time
  EXPECT_NEAR(EulerDegrees(clip, 22, "Hips", "ZXY")[1], -20.98, 1e-9);
  EXPECT_NEAR(EulerDegrees(clip, 22, "Chest", "ZXY")[1], 17.65, 1e-9);
  EXPECT_NEAR(EulerDegrees(clip, 22, "Neck", "ZXY")[1], -6.77, 1e-9);
  EXPECT_NEAR(EulerDegrees(clip, 22, "Head", "ZXY")[2], 8.47, 1e-9);
  double sum = 0.0;
  for (int f = 0; f < m.num_frames; ++f) sum += m.root_translation(f).x() / cm;
  EXPECT_NEAR(sum, -19735.9027, 1e-4);
  // First motion line starts -44.0003 93.5663 229.0256.
  EXPECT_NEAR(m.root_translation(0).z() / cm, 229.0256, 1e-9);
}

// read -> write -> read keeps every world position and local rotation.
void ExpectSharedRoundTrip(const std::string& path) {
  BvhClip first;
  ASSERT_TRUE(ReadBvh(path, &first).ok());
  // As read (same channels and units), then with the writer's defaults (ZXY, cm).
  BvhWriteOptions same;
  same.channels = first.channels;
  same.metres_per_unit = first.metres_per_unit;
  for (const BvhWriteOptions& options : {same, BvhWriteOptions()}) {
    const std::string out = testing::TempDir() + "/round.bvh";
    ASSERT_TRUE(WriteBvh(out, first.animation, options).ok());
    BvhClip second;
    const Status s = ReadBvh(out, &second, Units(options.metres_per_unit));
    ASSERT_TRUE(s.ok()) << s.message();
    const Difference d = Compare(first.animation, second.animation);
    std::cout << "[ info ] " << std::filesystem::path(path).filename().string() << " at " << options.metres_per_unit
              << " m/unit: max position error " << d.position << " m, rotation " << d.rotation << " rad\n";
    EXPECT_LT(d.position, 1e-6);
    EXPECT_LT(d.rotation, 1e-6);
    for (int j = 0; j < first.animation.skeleton.num_joints(); ++j) {
      EXPECT_EQ(second.animation.skeleton.joints[j].name, first.animation.skeleton.joints[j].name);
      EXPECT_LT(
          (second.animation.skeleton.joints[j].rest_translation - first.animation.skeleton.joints[j].rest_translation)
              .norm(),
          1e-9);
    }
    if (options.channels.empty()) {
      // Writing what was read back gives the same bytes.
      EXPECT_EQ(SerializeBvh(second.animation, options), SerializeBvh(first.animation, options));
    } else {
      EXPECT_EQ(second.channels, first.channels);
    }
    // The default guess reads our cm file back as cm.
    if (options.metres_per_unit == 0.01) {
      BvhClip guessed;
      ASSERT_TRUE(ReadBvh(out, &guessed).ok());
      EXPECT_EQ(guessed.unit_name, "cm");
    }
  }
}

TEST(Bvh, CmuWalkRoundTrips) {
  MOCAP_REAL_FILE(path, "bvh/cmu_131_01_start_walk_stop.bvh");
  ExpectSharedRoundTrip(path);
}

TEST(Bvh, MocapBankRoundTrips) {
  MOCAP_REAL_FILE(path, "bvh/bvhpython_test_mocapbank.bvh");
  ExpectSharedRoundTrip(path);
}

// ------------------------------------------------------------ random round trips

Eigen::Quaterniond RandomRotation(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  return Canonical(Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)));
}

// A random tree (parents before children, not depth-first) with every kind
// of joint the writer distinguishes, and a motion that uses all of them.
Animation RandomAnimation(std::mt19937& rng, const std::string& gimbal_order) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Animation a;
  Skeleton& s = a.skeleton;
  const int n = 14;
  s.joints.resize(n);
  for (int j = 0; j < n; ++j) {
    Joint& joint = s.joints[j];
    joint.name = "J" + std::to_string(j);
    joint.parent = j == 0 ? -1 : std::uniform_int_distribution<int>(0, j - 1)(rng);
    joint.type = j == 0 ? JointType::kFree : JointType::kBall;
    joint.rest_translation = Eigen::Vector3d(u(rng), u(rng), u(rng)) * 0.3;
    if (j % 3 == 0) joint.rest_rotation = RandomRotation(rng);  // BVH drops it; motion is absolute
  }
  // Leaves under distinct parents become kFixed end sites named as the reader names them.
  std::vector<int> fixed_leaves;
  for (int p : {1, 2, 3}) {
    Joint leaf;
    leaf.name = s.joints[p].name + "_End";
    leaf.parent = p;
    leaf.type = JointType::kFixed;
    leaf.rest_translation = Eigen::Vector3d(u(rng), u(rng), u(rng)) * 0.2;
    fixed_leaves.push_back(s.num_joints());
    s.joints.push_back(leaf);
  }
  s.joints[5].parent = 4;                // so J4 is not a leaf
  s.joints[4].type = JointType::kFixed;  // fixed, possibly mid-tree, never rotated: CHANNELS 0
  s.joints[5].type = JointType::kFixed;  // fixed but rotated by the motion: gets rotation channels
  EXPECT_TRUE(s.Validate().ok());

  Motion& m = a.motion;
  m.InitRest(s, 25, 30.0);
  for (int f = 0; f < m.num_frames; ++f) {
    m.translation(f, 0) = Eigen::Vector3d(u(rng), 0.9 + 0.1 * u(rng), u(rng));
    for (int j = 0; j < n; ++j) {
      if (j == 4) {
        m.rotation(f, j) = Eigen::Quaterniond::Identity();
        continue;
      }
      m.rotation(f, j) = RandomRotation(rng);
      if (j == 6 && f % 2 == 0) {
        // Gimbal lock of the written order: middle angle exactly +-90 degrees.
        const Eigen::Vector3d e(u(rng) * M_PI, (f % 4 == 0 ? 0.5 : -0.5) * M_PI, u(rng) * M_PI);
        m.rotation(f, j) = QuaternionFromEuler(e, gimbal_order);
      }
    }
    m.translation(f, 7) = s.joints[7].rest_translation + Eigen::Vector3d(u(rng), u(rng), u(rng)) * 0.05;
  }
  for (int leaf : fixed_leaves)
    for (int f = 0; f < m.num_frames; ++f) m.rotation(f, leaf) = Eigen::Quaterniond::Identity();
  EXPECT_TRUE(a.Validate().ok());
  return a;
}

TEST(Bvh, RandomRoundTripEveryRotationOrder) {
  std::mt19937 rng(20240611);
  for (const std::string order : {"XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"}) {
    const Animation a = RandomAnimation(rng, order);
    BvhWriteOptions options;
    options.rotation_order = order;
    options.metres_per_unit = 0.001;
    const std::string text = SerializeBvh(a, options);
    ASSERT_FALSE(text.empty());
    BvhClip back;
    const Status s = ParseBvh("random.bvh", text, &back, Units(0.001));
    ASSERT_TRUE(s.ok()) << order << ": " << s.message();
    const Difference d = Compare(a, back.animation);
    EXPECT_LT(d.position, 1e-6) << order;
    EXPECT_LT(d.rotation, 1e-6) << order;
    const Skeleton& sk = back.animation.skeleton;
    // What the writer chose per kind of joint.
    EXPECT_EQ(ChannelList(back.channels[0]),
              "Xposition Yposition Zposition " +
                  ChannelList({static_cast<BvhChannel>(3 + order[0] - 'X'), static_cast<BvhChannel>(3 + order[1] - 'X'),
                               static_cast<BvhChannel>(3 + order[2] - 'X')}));
    EXPECT_TRUE(back.channels[sk.FindJoint("J4")].empty());
    EXPECT_EQ(sk.joints[sk.FindJoint("J4")].type, JointType::kFixed);
    EXPECT_EQ(back.channels[sk.FindJoint("J5")].size(), 3u);
    EXPECT_EQ(back.channels[sk.FindJoint("J7")].size(), 6u);
    EXPECT_EQ(back.channels[sk.FindJoint("J8")].size(), 3u);
    EXPECT_TRUE(back.channels[sk.FindJoint("J1_End")].empty());
    EXPECT_NE(text.find("End Site"), std::string::npos);
    EXPECT_NE(text.find("CHANNELS 0"), std::string::npos);
  }
}

TEST(Bvh, RandomRoundTripWithShuffledChannelsPerJoint) {
  std::mt19937 rng(7);
  const Animation a = RandomAnimation(rng, "YXZ");
  BvhWriteOptions options;
  options.metres_per_unit = 0.0254;
  const int n = a.skeleton.num_joints();
  for (int j = 0; j < n; ++j) {
    const std::string& name = a.skeleton.joints[j].name;
    if (name.size() > 4 && name.substr(name.size() - 4) == "_End") {
      options.channels.emplace_back();  // an End Site, named as the reader will name it
      continue;
    }
    std::vector<BvhChannel> c = {BvhChannel::kXposition, BvhChannel::kYposition, BvhChannel::kZposition,
                                 BvhChannel::kXrotation, BvhChannel::kYrotation, BvhChannel::kZrotation};
    std::shuffle(c.begin(), c.end(), rng);  // positions interleaved with rotations
    options.channels.push_back(c);
  }
  std::string why;
  ASSERT_TRUE(options.IsValid(&why)) << why;
  const std::string path = testing::TempDir() + "/shuffled.bvh";
  ASSERT_TRUE(WriteBvh(path, a, options).ok());
  BvhClip back;
  const Status s = ReadBvh(path, &back, Units(0.0254));
  ASSERT_TRUE(s.ok()) << s.message();
  const Difference d = Compare(a, back.animation);
  EXPECT_LT(d.position, 1e-6);
  EXPECT_LT(d.rotation, 1e-6);
  for (int j = 0; j < n; ++j) {
    const int k = back.animation.skeleton.FindJoint(a.skeleton.joints[j].name);
    ASSERT_GE(k, 0);
    EXPECT_EQ(back.channels[k], options.channels[j]) << a.skeleton.joints[j].name;
  }
}

TEST(Bvh, DeepChainRoundTripsWithoutRecursion) {
  // 900 levels: parsed iteratively; the end of the chain is the sum of the offsets.
  const int depth = 900;
  std::string text = "HIERARCHY\nROOT J0\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n";
  for (int j = 1; j < depth; ++j) text += "JOINT J" + std::to_string(j) + "\n{\nOFFSET 0 1 0\nCHANNELS 1 Zrotation\n";
  text += "End Site\n{\nOFFSET 0 1 0\n}\n";
  for (int j = 0; j < depth; ++j) text += "}\n";
  text += "MOTION\nFrames: 1\nFrame Time: 0.01\n0 0 0";
  for (int j = 1; j < depth; ++j) text += " 0";
  text += "\n";
  BvhClip clip;
  const Status s = ParseBvh("deep.bvh", text, &clip, Units(1.0));
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(clip.animation.skeleton.num_joints(), depth + 1);
  EXPECT_LT((WorldPosition(clip, 0, "J899_End") - Eigen::Vector3d(0, depth, 0)).norm(), 1e-9);
  BvhClip back;
  BvhWriteOptions options;
  options.metres_per_unit = 1.0;
  ASSERT_TRUE(ParseBvh("deep2.bvh", SerializeBvh(clip.animation, options), &back, Units(1.0)).ok());
  EXPECT_LT(Compare(clip.animation, back.animation).position, 1e-9);
}

// ------------------------------------------------------------ writer checks

TEST(Bvh, WriterRefusesInvalidOptionsAndAnimations) {
  BvhClip clip;
  ASSERT_TRUE(ReadBvh(testing::TestFile("data/fixtures/bvh/two_joints.bvh"), &clip, Units(0.01)).ok());
  const std::string dir = testing::TempDir();
  std::string why;
  BvhWriteOptions bad_units;
  bad_units.metres_per_unit = 0.0;
  EXPECT_FALSE(bad_units.IsValid(&why));
  EXPECT_NE(why.find("metres_per_unit"), std::string::npos);
  BvhWriteOptions bad_order;
  bad_order.rotation_order = "XXZ";
  EXPECT_FALSE(bad_order.IsValid(&why));
  BvhWriteOptions twice;
  twice.channels = {{BvhChannel::kXrotation, BvhChannel::kXrotation}, {}, {}};
  EXPECT_FALSE(twice.IsValid(&why));
  EXPECT_NE(why.find("twice"), std::string::npos);
  BvhWriteOptions wrong_size;
  wrong_size.channels = {{BvhChannel::kXrotation}};
  for (const BvhWriteOptions& o : {bad_units, bad_order, twice, wrong_size}) {
    const Status s = WriteBvh(dir + "/bad.bvh", clip.animation, o);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message().find("bad.bvh"), std::string::npos) << s.message();
    EXPECT_FALSE(std::filesystem::exists(dir + "/bad.bvh"));
  }
  Animation broken = clip.animation;
  broken.motion.rotations.pop_back();
  EXPECT_EQ(SerializeBvh(broken), "");
  EXPECT_FALSE(WriteBvh(dir + "/broken.bvh", broken).ok());
  EXPECT_FALSE(std::filesystem::exists(dir + "/broken.bvh"));
  EXPECT_STREQ(BvhChannelName(BvhChannel::kZrotation), "Zrotation");
}

TEST(Bvh, WriterOutputIsPlainBvh) {
  BvhClip clip;
  ASSERT_TRUE(ReadBvh(testing::TestFile("data/fixtures/bvh/two_joints.bvh"), &clip, Units(0.01)).ok());
  const std::string text = SerializeBvh(clip.animation);  // cm, ZXY
  EXPECT_EQ(text.rfind("HIERARCHY\nROOT Pelvis\n{\n\tOFFSET 1 2 3\n"
                       "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n",
                       0),
            0u)
      << text;
  EXPECT_NE(text.find("\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 5 0\n\t\t}\n"), std::string::npos) << text;
  EXPECT_NE(text.find("MOTION\nFrames: 3\nFrame Time: 0.04\n10 20 30 90 0 0 0 0 0\n"), std::string::npos) << text;
  EXPECT_EQ(text.find('\r'), std::string::npos);
}

TEST(Bvh, WrittenAnglesAreContinuousThroughWholeTurns) {
  // The root turns 10 degrees a frame about Y for two full turns: the Yrotation
  // column must climb 0, 10, ..., 710 rather than wrap at 180.
  Animation a;
  a.skeleton.joints.resize(1);
  a.skeleton.joints[0].name = "Root";
  a.skeleton.joints[0].type = JointType::kFree;
  a.motion.InitRest(a.skeleton, 72, 30.0);
  for (int f = 0; f < 72; ++f)
    a.motion.rotation(f, 0) = Eigen::Quaterniond(Eigen::AngleAxisd(10.0 * f * kDeg, Eigen::Vector3d::UnitY()));
  BvhWriteOptions options;
  options.rotation_order = "XZY";  // Yrotation is the last column
  const std::string text = SerializeBvh(a, options);
  const size_t first_line = text.find('\n', text.find("Frame Time:")) + 1;
  std::istringstream lines(text.substr(first_line));
  std::string line;
  for (int f = 0; std::getline(lines, line); ++f) {
    const double y = std::stod(line.substr(line.find_last_of(' ') + 1));
    EXPECT_NEAR(y, 10.0 * f, 1e-6) << "frame " << f;
  }
  BvhClip back;
  ASSERT_TRUE(ParseBvh("turns.bvh", text, &back, Units(0.01)).ok());
  EXPECT_LT(Compare(a, back.animation).rotation, 1e-9);
}

// ------------------------------------------------------------ bad input

void ExpectError(const std::string& text, const std::string& cause, const char* label) {
  BvhClip clip;
  const Status s = ParseBvh("bad.bvh", text, &clip);
  ASSERT_FALSE(s.ok()) << label;
  EXPECT_EQ(s.message().rfind("bad.bvh: ", 0), 0u) << label << ": " << s.message();
  EXPECT_NE(s.message().find(cause), std::string::npos) << label << ": " << s.message();
  EXPECT_EQ(s.message().find('\n'), std::string::npos) << label;
}

TEST(Bvh, BadInputGivesOneLineErrorsWithFileAndLine) {
  const std::string good = ReadText(testing::TestFile("data/fixtures/bvh/two_joints.bvh"));
  BvhClip clip;
  ASSERT_TRUE(ParseBvh("good.bvh", good, &clip).ok());
  struct Case {
    const char* label;
    std::string text;
    std::string cause;
  };
  const Case cases[] = {
      {"empty", "", "line 1: empty file"},
      {"blank", " \r\n\t\n", "empty file"},
      {"magic", "HIERARCHX\n" + good.substr(10), "line 1: expected HIERARCHY"},
      {"binary", std::string("\x00\x01\x02\x03", 4), "expected HIERARCHY"},
      {"unknown channel", Replace(good, "3 Zrotation Xrotation", "3 Zrotation Wrotation"),
       "line 9: unknown channel 'Wrotation' in joint 'Spine'"},
      {"too few names", Replace(good, "3 Zrotation Xrotation Yrotation", "4 Zrotation Xrotation Yrotation"),
       "line 9: CHANNELS of joint 'Spine' says 4 but lists 3 names"},
      {"too many names", Replace(good, "3 Zrotation Xrotation Yrotation", "2 Zrotation Xrotation Yrotation"),
       "line 9: CHANNELS of joint 'Spine' says 2 but lists more names"},
      {"seven channels", Replace(good, "CHANNELS 6", "CHANNELS 7"), "line 5: CHANNELS count '7'"},
      {"channel twice",
       Replace(good, "Zrotation Xrotation Yrotation\n\t\tEnd", "Zrotation Xrotation Zrotation\n\t\tEnd"),
       "line 9: channel Zrotation listed twice"},
      {"missing close brace", Replace(good, "\t\t}\n\t}\n", "\t\t}\n"),
       "line 15: 'MOTION' inside joint 'Pelvis': a '}' is missing"},
      {"missing open brace", Replace(good, "JOINT Spine\n\t{\n", "JOINT Spine\n"),
       "line 7: expected '{' after JOINT 'Spine', found 'OFFSET'"},
      {"no offset", Replace(good, "\t\tOFFSET 0 10 0\n", ""), "joint 'Spine' has no OFFSET"},
      {"bad offset", Replace(good, "OFFSET 0 10 0", "OFFSET 0 ten 0"), "line 8: OFFSET: 'ten' is not a number"},
      {"nan offset", Replace(good, "OFFSET 0 10 0", "OFFSET 0 nan 0"), "line 8: OFFSET: 'nan' is not a finite number"},
      {"frames too many", Replace(good, "Frames: 3", "Frames: 4"), "line 22: the motion ends before frame 4 of 4"},
      {"frames far too many", Replace(good, "Frames: 3", "Frames: 40"),
       "line 17: Frames: 40 but the file holds at most 4"},
      {"absurd frames", Replace(good, "Frames: 3", "Frames: 999999999"),
       "Frames: 999999999 but the file holds at most"},
      {"frames overflow", Replace(good, "Frames: 3", "Frames: 99999999999"),
       "line 17: Frames: '99999999999' is not a frame count"},
      {"negative frames", Replace(good, "Frames: 3", "Frames: -1"), "is not a frame count"},
      {"frames missing", Replace(good, "Frames: 3", "Frames:"), "line 17: 'Frames:' without a value"},
      {"frame time zero", Replace(good, "Frame Time: 0.04", "Frame Time: 0"),
       "line 18: Frame Time: '0' is not a positive"},
      {"frame time junk", Replace(good, "Frame Time: 0.04", "Frame Time: 0.04 x"), "line 18: unexpected 'x'"},
      {"no frame time", Replace(good, "Frame Time: 0.04", "Frame Rate: 25"), "expected 'Frame Time:'"},
      {"too few values", Replace(good, "10 20 30 90 90 0 0 0 0", "10 20 30 90 90 0 0 0"),
       "line 20: frame 2 of 3 has 8 values, the hierarchy declares 9 channels"},
      {"too many values", Replace(good, "10 20 30 90 90 0 0 0 0", "10 20 30 90 90 0 0 0 0 0"),
       "line 20: frame 2 of 3 has more than the 9 values"},
      {"word value", Replace(good, "10 20 30 90 90", "10 20 abc 90 90"),
       "line 20: frame 2 of 3, value 3: 'abc' is not a number"},
      {"nan value", Replace(good, "10 20 30 90 90", "10 20 NaN 90 90"), "value 3: 'NaN' is not a finite number"},
      {"inf value", Replace(good, "10 20 30 90 90", "10 20 -inf 90 90"), "value 3: '-inf' is not a finite number"},
      {"huge value", Replace(good, "10 20 30 90 90", "10 20 1e999 90 90"), "value 3: '1e999' is not a finite number"},
      {"hex value", Replace(good, "10 20 30 90 90", "10 20 0x1 90 90"), "'0x1' is not a number"},
      {"extra lines", good + "1 2 3 4 5 6 7 8 9\n", "line 22: more motion lines than Frames: 3"},
      {"no motion", good.substr(0, good.find("MOTION")), "line 16: the file ends after the hierarchy: no MOTION"},
      {"two roots", Replace(good, "MOTION", "ROOT Other\n{\n}\nMOTION"), "line 16: a second ROOT"},
      {"duplicate", Replace(good, "JOINT Spine", "JOINT Pelvis"),
       "line 6: duplicate joint name 'Pelvis' (first at line 2)"},
      {"nameless", Replace(good, "JOINT Spine", "JOINT "), "line 6: JOINT without a name"},
      {"end site channels", Replace(good, "\t\t\tOFFSET 0 5 0", "\t\t\tOFFSET 0 5 0 CHANNELS 1 Xrotation"),
       "line 12: an End Site has no CHANNELS"},
      {"end site child", Replace(good, "\t\t\tOFFSET 0 5 0", "\t\t\tOFFSET 0 5 0\nJOINT X"),
       "line 13: an End Site cannot have children"},
      {"end without site", Replace(good, "End Site", "End Sight"), "line 10: expected 'Site' after 'End'"},
      {"stray word", Replace(good, "\tJOINT Spine", "\tBONE Spine\n\tJOINT Spine"),
       "line 6: unexpected 'BONE' in joint 'Pelvis'"},
  };
  for (const Case& c : cases) ExpectError(c.text, c.cause, c.label);
}

TEST(Bvh, AbsurdFrameCountIsRefusedBeforeAllocating) {
  // 999999999 frames x 3 joints would be 168 GB of samples; refused at once.
  const std::string good = ReadText(testing::TestFile("data/fixtures/bvh/two_joints.bvh"));
  const auto start = std::chrono::steady_clock::now();
  ExpectError(Replace(good, "Frames: 3", "Frames: 999999999"), "line 17: Frames: 999999999", "absurd");
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 0.5);
  // Many joints and as many blank lines as frames, with no channels: the
  // frames x joints bound refuses what the line bound lets through.
  std::string text = "HIERARCHY\nROOT R\n{\nOFFSET 0 0 0\nCHANNELS 0\n";
  for (int j = 0; j < 40; ++j) text += "JOINT J" + std::to_string(j) + "\n{\nOFFSET 0 0 0\n}\n";
  text += "}\nMOTION\nFrames: 900000\nFrame Time: 1\n" + std::string(900001, '\n');
  ExpectError(text, "more than this reader holds", "samples");
}

TEST(Bvh, NestingDeeperThanTheCapIsAnError) {
  std::string text = "HIERARCHY\nROOT J0\n{\nOFFSET 0 0 0\n";
  for (int j = 1; j < 10000; ++j) text += "JOINT J" + std::to_string(j) + "\n{\nOFFSET 0 1 0\n";
  ExpectError(text, "line 3002: joints nested deeper than 1000 levels", "deep");
}

TEST(Bvh, EveryTruncationFails) {
  // Every prefix that ends before the last value must fail; a cut inside the
  // last value ("0.25" -> "0.2") is indistinguishable from a shorter number.
  const std::string good = ReadText(testing::TestFile("data/fixtures/bvh/two_joints.bvh"));
  const size_t last_value = good.rfind(' ') + 1;
  for (size_t n = 0; n < good.size(); ++n) {
    BvhClip clip;
    const Status s = ParseBvh("cut.bvh", good.substr(0, n), &clip);
    if (n < last_value) {
      EXPECT_FALSE(s.ok()) << "prefix of " << n << " bytes parsed";
      EXPECT_EQ(s.message().rfind("cut.bvh: line ", 0), 0u) << s.message();
    }
  }
}

TEST(Bvh, RandomByteEditsNeverGiveAnInvalidAnimation) {
  // Fixed-seed byte edits (replace, insert, delete) of the fixture: each must
  // either fail with a one-line message naming the file or give an animation
  // that validates. Under ASan this is also a crash and UB check.
  const std::string good = ReadText(testing::TestFile("data/fixtures/bvh/two_joints.bvh"));
  const std::string alphabet = "0123456789.-+eE{} \t\r\nXYZrotationposiJOINTEndSiteOFFSETCHANNELSMOTIONFrames:";
  std::mt19937 rng(11);
  int failed = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    std::string text = good;
    const int edits = 1 + trial % 4;
    for (int e = 0; e < edits && !text.empty(); ++e) {
      const size_t at = std::uniform_int_distribution<size_t>(0, text.size() - 1)(rng);
      const char c = alphabet[std::uniform_int_distribution<size_t>(0, alphabet.size() - 1)(rng)];
      switch (rng() % 3) {
        case 0:
          text[at] = c;
          break;
        case 1:
          text.insert(text.begin() + at, c);
          break;
        default:
          text.erase(at, 1);
          break;
      }
    }
    BvhClip clip;
    const Status s = ParseBvh("edit.bvh", text, &clip);
    if (s.ok()) {
      EXPECT_TRUE(clip.animation.Validate().ok()) << text;
      EXPECT_EQ(clip.channels.size(), static_cast<size_t>(clip.animation.skeleton.num_joints()));
    } else {
      ++failed;
      EXPECT_EQ(s.message().rfind("edit.bvh: ", 0), 0u) << s.message();
      EXPECT_EQ(s.message().find('\n'), std::string::npos) << s.message();
    }
  }
  EXPECT_GT(failed, 1000);  // most edits break the file
}

TEST(Bvh, TruncatedCmuFileFails) {
  MOCAP_REAL_FILE(path, "bvh/cmu_131_01_start_walk_stop.bvh");
  const std::string text = ReadText(path);
  const size_t last_value = text.find_last_not_of(" \t\r\n");
  const size_t last_start = text.find_last_of(" \t", last_value) + 1;
  std::mt19937 rng(3);
  std::vector<size_t> cuts;
  for (size_t n = 0; n < 6000; n += 7) cuts.push_back(n);  // all through the hierarchy
  for (int i = 0; i < 150; ++i) cuts.push_back(std::uniform_int_distribution<size_t>(0, last_start - 1)(rng));
  for (size_t n = text.find('\n', 7000); n < last_start; n = text.find('\n', n + 40000)) cuts.push_back(n + 1);
  for (size_t n : cuts) {
    BvhClip clip;
    const Status s = ParseBvh("cmu.bvh", text.substr(0, n), &clip);
    EXPECT_FALSE(s.ok()) << "prefix of " << n << " bytes parsed";
  }
}

}  // namespace
}  // namespace mocap
