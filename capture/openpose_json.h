// OpenPose JSON keypoint frames (one file per frame, as OpenPose's
// --write_json and Pose2Sim write them) read as labelled 2D tracks.
//
//   {"version": 1.3, "people": [{"pose_keypoints_2d": [x0, y0, c0, x1, y1, c1, ...], ...}, ...]}
//
// Only the first person is read (Pose2Sim's person association leaves one).
// Keypoint k is named by the layout's k-th name; pixels as written (OpenPose
// uses OpenCV's convention, pixel centres at integers); c = likelihood in [0, 1].
// A frame with no people, an empty person ({}), no pose_keypoints_2d or an
// all-zero triple (OpenPose's "not detected") gives no point for it.
// The frame number is the last run of digits in the file's stem
// ("cam01.0052.json" -> 52, "run_000000000052_keypoints.json" -> 52); a file
// without digits is refused.
//
// Adding a layout: a name list in openpose_json.cpp, KeypointLayoutNames(), the
// --keypoints help in app/triangulate.cpp and a test.
#pragma once

#include <string>
#include <vector>

#include "capture/points2d.h"
#include "data/status.h"

namespace mocap {

// "body25b" (the BODY_25B order of Pose2Sim's demo) or "body25" (OpenPose's
// BODY_25). False for an unknown name.
bool KeypointLayout(const std::string& name, std::vector<std::string>* labels);
std::vector<std::string> KeypointLayoutNames();

// Parses one frame's JSON text into `points` (appended, kind kPoints, with
// confidence; nothing appended on failure). `name` prefixes errors: not JSON, people not an array,
// pose_keypoints_2d not an array of numbers, its length not 3 x layout size,
// non-finite numbers, a likelihood outside [0, 1].
Status ParseOpenPoseFrame(const std::string& name, const std::string& text, int frame,
                          const std::vector<std::string>& layout, Points2d* points);

// Reads every *.json file of `folder` (sorted by frame number). Fails on a
// missing or empty folder, two files with the same frame number, a file over
// 64 MiB and any error of ParseOpenPoseFrame (naming the file).
Status ReadOpenPoseFolder(const std::string& folder, const std::vector<std::string>& layout, Points2d* points);

}  // namespace mocap
