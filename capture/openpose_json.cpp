#include "capture/openpose_json.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <iterator>
#include <nlohmann/json.hpp>
#include <utility>

#include "data/io.h"

namespace mocap {
namespace {

const std::vector<std::string>& Body25b() {
  // Pose2Sim's BODY_25B order (MANIFEST of multicam_pose2sim_demo).
  static const std::vector<std::string> names = {
      "Nose",   "LEye",    "REye",      "LEar",  "REar",    "LShoulder", "RShoulder", "LElbow", "RElbow",
      "LWrist", "RWrist",  "LHip",      "RHip",  "LKnee",   "RKnee",     "LAnkle",    "RAnkle", "Neck",
      "Head",   "LBigToe", "LSmallToe", "LHeel", "RBigToe", "RSmallToe", "RHeel"};
  return names;
}

const std::vector<std::string>& Body25() {
  // OpenPose's BODY_25 (output_formats doc, pose/poseParameters.cpp).
  static const std::vector<std::string> names = {
      "Nose", "Neck",    "RShoulder", "RElbow", "RWrist",  "LShoulder", "LElbow", "LWrist", "MidHip",
      "RHip", "RKnee",   "RAnkle",    "LHip",   "LKnee",   "LAnkle",    "REye",   "LEye",   "REar",
      "LEar", "LBigToe", "LSmallToe", "LHeel",  "RBigToe", "RSmallToe", "RHeel"};
  return names;
}

// Last run of digits in the stem, or -1 (none, or more than fits an int).
int FrameNumber(const std::string& stem) {
  size_t end = stem.find_last_of("0123456789");
  if (end == std::string::npos) return -1;
  size_t begin = end;
  while (begin > 0 && std::isdigit(static_cast<unsigned char>(stem[begin - 1]))) --begin;
  long long v = 0;
  for (size_t i = begin; i <= end; ++i) {
    v = v * 10 + (stem[i] - '0');
    if (v > 1000000000) return -1;
  }
  return static_cast<int>(v);
}

}  // namespace

bool KeypointLayout(const std::string& name, std::vector<std::string>* labels) {
  std::string lower = name;
  std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return std::tolower(c); });
  lower.erase(std::remove(lower.begin(), lower.end(), '_'), lower.end());
  if (lower == "body25b") return *labels = Body25b(), true;
  if (lower == "body25") return *labels = Body25(), true;
  return false;
}

std::vector<std::string> KeypointLayoutNames() { return {"body25b", "body25"}; }

Status ParseOpenPoseFrame(const std::string& name, const std::string& text, int frame,
                          const std::vector<std::string>& layout, Points2d* points) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const std::exception& e) {  // parse_error, or bad_alloc on a huge document
    return FileError(name, "", std::string("not JSON (") + e.what() + ")");
  }
  if (!j.is_object()) return FileError(name, "", "not a JSON object");
  const auto people = j.find("people");
  if (people == j.end() || people->is_null()) return Status::Ok();
  if (!people->is_array()) return FileError(name, "people", "not an array");
  if (people->empty()) return Status::Ok();
  const nlohmann::json& person = (*people)[0];
  if (!person.is_object()) return FileError(name, "people[0]", "not an object");
  const auto keypoints = person.find("pose_keypoints_2d");
  if (keypoints == person.end() || keypoints->is_null()) return Status::Ok();
  if (!keypoints->is_array()) return FileError(name, "people[0].pose_keypoints_2d", "not an array");
  if (keypoints->size() != 3 * layout.size())
    return FileError(name, "people[0].pose_keypoints_2d",
                     std::to_string(keypoints->size()) + " numbers, expected " + std::to_string(3 * layout.size()) +
                         " (3 per keypoint of the layout; is --keypoints right?)");
  // Built aside and appended only when the whole frame is good.
  std::vector<Point2d> frame_points;
  for (size_t k = 0; k < layout.size(); ++k) {
    double v[3];
    for (int i = 0; i < 3; ++i) {
      const nlohmann::json& item = (*keypoints)[3 * k + i];
      if (!item.is_number())
        return FileError(name, "people[0].pose_keypoints_2d[" + std::to_string(3 * k + i) + "]", "not a number");
      v[i] = item.get<double>();
    }
    if (!std::isfinite(v[0]) || !std::isfinite(v[1]) || !(v[2] >= 0 && v[2] <= 1))
      return FileError(name, "keypoint " + std::to_string(k) + " (" + layout[k] + ")",
                       "likelihood outside [0, 1] or a coordinate not finite");
    if (v[0] == 0 && v[1] == 0 && v[2] == 0) continue;
    Point2d p;
    p.frame = frame;
    p.label = layout[k];
    p.x = v[0];
    p.y = v[1];
    p.confidence = v[2];
    frame_points.push_back(std::move(p));
  }
  points->kind = Points2d::Kind::kPoints;
  points->has_confidence = true;
  points->points.insert(points->points.end(), std::make_move_iterator(frame_points.begin()),
                        std::make_move_iterator(frame_points.end()));
  return Status::Ok();
}

Status ReadOpenPoseFolder(const std::string& folder, const std::vector<std::string>& layout, Points2d* points) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) return FileError(folder, "", "not a folder of OpenPose JSON files");
  std::vector<std::pair<int, std::string>> files;
  for (fs::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec)) {
    const fs::path& path = it->path();
    if (FileExtension(path.string()) != ".json") continue;
    const int frame = FrameNumber(path.stem().string());
    if (frame < 0) return FileError(path.string(), "", "no frame number in the file name");
    files.emplace_back(frame, path.string());
  }
  if (ec) return FileError(folder, "", "cannot list the folder: " + ec.message());
  if (files.empty()) return FileError(folder, "", "no .json files");
  std::sort(files.begin(), files.end());
  for (size_t i = 1; i < files.size(); ++i)
    if (files[i].first == files[i - 1].first)
      return FileError(files[i].second, "",
                       "same frame number " + std::to_string(files[i].first) + " as " +
                           fs::path(files[i - 1].second).filename().string());
  Points2d out;
  out.kind = Points2d::Kind::kPoints;
  out.has_confidence = true;
  std::string text;
  for (const auto& [frame, path] : files) {
    MOCAP_RETURN_IF_ERROR(ReadFileText(path, &text, uint64_t{64} << 20));
    MOCAP_RETURN_IF_ERROR(ParseOpenPoseFrame(path, text, frame, layout, &out));
  }
  *points = std::move(out);
  return Status::Ok();
}

}  // namespace mocap
