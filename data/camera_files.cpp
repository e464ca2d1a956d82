#include "data/camera_files.h"

#include <toml++/toml.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <exception>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <pugixml.hpp>
#include <set>
#include <vector>

#include "data/io.h"
#include "data/rotation.h"

// Adding a calibration format: a Read<Format> here, its extension in
// ReadCameraRig and in formats.cpp KindOfFile, a test in
// tests/data/camera_files_test.cpp, and the format list in camera_files.h.

namespace mocap {
namespace {

constexpr uint64_t kMaxCalibrationBytes = uint64_t{64} << 20;

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// A rotation matrix (orthonormal within 1e-6, det +1) as a unit quaternion.
bool RotationFromMatrix(const Eigen::Matrix3d& r, Eigen::Quaterniond* q) {
  if (!r.allFinite()) return false;
  if ((r * r.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-6) return false;
  if (r.determinant() < 0) return false;
  *q = Canonical(Eigen::Quaterniond(r).normalized());
  return true;
}

// cam_from_world for our Y-up world, given cam_from_world of a Z-up world.
Rigid3d FromZupWorld(const Rigid3d& cam_from_zup_world) {
  Rigid3d out = cam_from_zup_world * YupFromZup().Inverse();
  out.rotation = Canonical(out.rotation.normalized());
  return out;
}

// --- OpenCV FileStorage YAML / XML (ours) ----------------------------------
// Layout:
//   units: m            (or mm: translations in millimetres)
//   up_axis: Y          (or Z: the world of the file is Z up, converted at the reader)
//   camera_names: [ ... ]   the order of the cameras; names as they are
//   <key>:              one map per camera; key = name made a valid FileStorage key
//     name, image_width, image_height,
//     camera_matrix 3x3, distortion_coefficients 1x5 (k1 k2 p1 p2 k3; 1x4 accepted),
//     rotation 3x1 Rodrigues vector of cam_from_world (a 3x3 matrix accepted),
//     translation 3x1 of cam_from_world.

// FileStorage keys: [A-Za-z_][A-Za-z0-9_-]*.
std::string SanitisedKey(const std::string& name) {
  std::string key;
  for (char c : name) key += std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' ? c : '_';
  if (key.empty() || !(std::isalpha(static_cast<unsigned char>(key[0])) || key[0] == '_')) key = "cam_" + key;
  return key;
}

// Reserved top-level keys of our layout.
bool IsReservedKey(const std::string& key) { return key == "units" || key == "up_axis" || key == "camera_names"; }

// Numbers of a node: an opencv-matrix, a plain sequence, or a scalar.
Status ReadNumbers(const std::string& path, const std::string& place, const cv::FileNode& node,
                   std::vector<double>* values, int* rows, int* cols) {
  values->clear();
  if (node.empty() || node.isNone()) return FileError(path, place, "missing");
  if (node.isMap()) {
    cv::Mat m;
    node >> m;
    if (m.empty() || m.channels() != 1) return FileError(path, place, "not a matrix of numbers");
    m.convertTo(m, CV_64F);
    *rows = m.rows;
    *cols = m.cols;
    for (int r = 0; r < m.rows; ++r)
      for (int c = 0; c < m.cols; ++c) values->push_back(m.at<double>(r, c));
  } else if (node.isSeq()) {
    for (const cv::FileNode& item : node) {
      if (!item.isReal() && !item.isInt()) return FileError(path, place, "a sequence item is not a number");
      values->push_back(static_cast<double>(item));
    }
    *rows = 1;
    *cols = static_cast<int>(values->size());
  } else if (node.isReal() || node.isInt()) {
    values->push_back(static_cast<double>(node));
    *rows = *cols = 1;
  } else {
    return FileError(path, place, "not a number or matrix");
  }
  for (double v : *values)
    if (!std::isfinite(v)) return FileError(path, place, "holds a value that is not finite");
  return Status::Ok();
}

Status ReadSize(const std::string& path, const std::string& place, const cv::FileNode& node, int* value) {
  if (node.empty() || node.isNone()) return FileError(path, place, "missing");
  if (!node.isInt() && !node.isReal()) return FileError(path, place, "not a number");
  const double v = static_cast<double>(node);
  if (!(v >= 1 && v <= 1 << 20) || v != std::floor(v))
    return FileError(path, place, "must be a positive whole number of pixels");
  *value = static_cast<int>(v);
  return Status::Ok();
}

Status CheckIntrinsics(const std::string& path, const std::string& place, const Eigen::Matrix3d& k) {
  if (!k.allFinite()) return FileError(path, place, "camera matrix is not finite");
  if (!(k(0, 0) > 0) || !(k(1, 1) > 0)) return FileError(path, place, "focal lengths must be positive");
  if (k(1, 0) != 0 || k(2, 0) != 0 || k(2, 1) != 0 || k(2, 2) != 1)
    return FileError(path, place, "camera matrix must have the form [fx s cx; 0 fy cy; 0 0 1]");
  return Status::Ok();
}

Status ReadYamlCamera(const std::string& path, const std::string& key, const cv::FileNode& node, double metres_per_unit,
                      bool z_up, Camera* camera) {
  const std::string where = "camera '" + key + "'";
  const cv::FileNode name = node["name"];
  if (name.empty() || name.isNone()) {
    camera->name = key;
  } else if (name.isString()) {
    camera->name = static_cast<std::string>(name);
  } else {
    return FileError(path, where + ", name", "not a string");
  }
  MOCAP_RETURN_IF_ERROR(ReadSize(path, where + ", image_width", node["image_width"], &camera->width));
  MOCAP_RETURN_IF_ERROR(ReadSize(path, where + ", image_height", node["image_height"], &camera->height));

  std::vector<double> v;
  int rows = 0, cols = 0;
  MOCAP_RETURN_IF_ERROR(ReadNumbers(path, where + ", camera_matrix", node["camera_matrix"], &v, &rows, &cols));
  if (rows != 3 || cols != 3) return FileError(path, where + ", camera_matrix", "must be 3x3");
  for (int i = 0; i < 9; ++i) camera->K(i / 3, i % 3) = v[i];
  MOCAP_RETURN_IF_ERROR(CheckIntrinsics(path, where + ", camera_matrix", camera->K));

  MOCAP_RETURN_IF_ERROR(
      ReadNumbers(path, where + ", distortion_coefficients", node["distortion_coefficients"], &v, &rows, &cols));
  if ((rows != 1 && cols != 1) || (v.size() != 4 && v.size() != 5))
    return FileError(path, where + ", distortion_coefficients", "must be 1x5 (k1 k2 p1 p2 k3) or 1x4");
  camera->distortion = {};
  std::copy(v.begin(), v.end(), camera->distortion.begin());

  MOCAP_RETURN_IF_ERROR(ReadNumbers(path, where + ", rotation", node["rotation"], &v, &rows, &cols));
  Rigid3d cam_from_file;
  if (v.size() == 3 && (rows == 1 || cols == 1)) {
    cam_from_file.rotation = ExpMap(Eigen::Vector3d(v[0], v[1], v[2]));
  } else if (rows == 3 && cols == 3) {
    Eigen::Matrix3d r;
    for (int i = 0; i < 9; ++i) r(i / 3, i % 3) = v[i];
    if (!RotationFromMatrix(r, &cam_from_file.rotation))
      return FileError(path, where + ", rotation", "3x3 matrix is not a rotation");
  } else {
    return FileError(path, where + ", rotation", "must be a 3x1 Rodrigues vector or a 3x3 matrix");
  }
  MOCAP_RETURN_IF_ERROR(ReadNumbers(path, where + ", translation", node["translation"], &v, &rows, &cols));
  if (v.size() != 3 || (rows != 1 && cols != 1)) return FileError(path, where + ", translation", "must be 3x1");
  cam_from_file.translation = Eigen::Vector3d(v[0], v[1], v[2]) * metres_per_unit;
  camera->cam_from_world = z_up ? FromZupWorld(cam_from_file) : cam_from_file;
  return Status::Ok();
}

Status ReadYaml(const std::string& path, const std::string& text, CameraRig* rig) {
  // OpenCV picks its parser from the text (XML, JSON or YAML) and its XML and
  // JSON parsers can crash on malformed input (found by fuzz/camera_fuzz): a
  // text with NUL bytes is refused, and XML / JSON must be well formed first.
  if (const size_t nul = text.find('\0'); nul != std::string::npos)
    return FileError(path, "byte " + std::to_string(nul), "a NUL byte: not a text file");
  const size_t first = text.find_first_not_of(" \t\r\n");
  if (first != std::string::npos && text[first] == '<') {
    pugi::xml_document doc;
    const pugi::xml_parse_result ok = doc.load_buffer(text.data(), text.size());
    if (!ok)
      return FileError(path, "byte " + std::to_string(ok.offset),
                       std::string("not well-formed XML: ") + ok.description());
  } else if (first != std::string::npos && text[first] == '{') {
    if (nlohmann::json::parse(text, nullptr, false).is_discarded()) return FileError(path, "", "not well-formed JSON");
  }
  try {
    cv::FileStorage fs(text, cv::FileStorage::READ | cv::FileStorage::MEMORY);
    if (!fs.isOpened()) return FileError(path, "", "not an OpenCV FileStorage file");
    const cv::FileNode root = fs.root();
    if (!root.isMap()) return FileError(path, "", "the top level is not a map of named nodes");

    double metres_per_unit = 1.0;
    const cv::FileNode units = root["units"];
    if (!units.empty() && !units.isNone()) {
      const std::string u = units.isString() ? static_cast<std::string>(units) : std::string();
      if (u == "m") {
        metres_per_unit = 1.0;
      } else if (u == "mm") {
        metres_per_unit = 1e-3;
      } else {
        return FileError(path, "units", "must be \"m\" or \"mm\"");
      }
    }
    bool z_up = false;
    const cv::FileNode up = root["up_axis"];
    if (!up.empty() && !up.isNone()) {
      const std::string u = up.isString() ? static_cast<std::string>(up) : std::string();
      if (u != "Y" && u != "Z") return FileError(path, "up_axis", "must be \"Y\" or \"Z\"");
      z_up = u == "Z";
    }

    CameraRig result;
    for (const cv::FileNode& node : root) {
      const std::string key = node.name();
      if (IsReservedKey(key)) continue;
      if (!node.isMap()) return FileError(path, key, "expected a camera node (a map)");
      Camera camera;
      MOCAP_RETURN_IF_ERROR(ReadYamlCamera(path, key, node, metres_per_unit, z_up, &camera));
      result.cameras.push_back(std::move(camera));
    }
    if (result.cameras.empty()) return FileError(path, "", "no camera nodes");

    // camera_names, when present, fixes the order (FileStorage keys are sanitised names).
    const cv::FileNode names = root["camera_names"];
    if (!names.empty() && !names.isNone()) {
      if (!names.isSeq() || names.size() != result.cameras.size())
        return FileError(path, "camera_names", "must list every camera node once");
      CameraRig ordered;
      for (const cv::FileNode& item : names) {
        if (!item.isString()) return FileError(path, "camera_names", "an item is not a string");
        const int index = result.Find(static_cast<std::string>(item));
        if (index < 0)
          return FileError(path, "camera_names", "'" + static_cast<std::string>(item) + "' has no camera node");
        ordered.cameras.push_back(result.cameras[index]);
      }
      result = std::move(ordered);
    }
    if (Status s = result.Validate(); !s.ok()) return FileError(path, "", s.message());
    *rig = std::move(result);
    return Status::Ok();
  } catch (const cv::Exception& e) {
    std::string what = e.msg.empty() ? std::string(e.what()) : e.msg;
    std::replace(what.begin(), what.end(), '\n', ' ');
    return FileError(path, "", "OpenCV FileStorage: " + what);
  } catch (const std::exception& e) {
    return FileError(path, "", std::string("cannot read: ") + e.what());
  }
}

// --- Pose2Sim TOML -----------------------------------------------------------
// [cam_NN] (any section name; [metadata] is skipped):
//   name = "cam_01", size = [w, h], matrix = [[fx,0,cx],[0,fy,cy],[0,0,1]],
//   distortions = [k1, k2, p1, p2] (k3 accepted as a fifth), rotation = Rodrigues
//   vector of cam_from_world, translation = metres, fisheye = false.
// Its world is the Qualisys world, Z up: X_cam = R X_world + t.

Status TomlNumbers(const std::string& path, const std::string& place, const toml::node* node, size_t count,
                   std::vector<double>* values) {
  values->clear();
  if (!node) return FileError(path, place, "missing");
  const toml::array* array = node->as_array();
  if (!array) return FileError(path, place, "not an array");
  for (const toml::node& item : *array) {
    const std::optional<double> v = item.value<double>();
    if (!v) return FileError(path, place, "an item is not a number");
    if (!std::isfinite(*v)) return FileError(path, place, "holds a value that is not finite");
    values->push_back(*v);
  }
  if (count && values->size() != count)
    return FileError(path, place,
                     "expected " + std::to_string(count) + " numbers, got " + std::to_string(values->size()));
  return Status::Ok();
}

Status ReadTomlCamera(const std::string& path, const std::string& section, const toml::table& table, Camera* camera) {
  const std::string where = "[" + section + "]";
  if (const toml::node* name = table.get("name")) {
    const std::optional<std::string> s = name->value<std::string>();
    if (!s || s->empty()) return FileError(path, where + " name", "not a non-empty string");
    camera->name = *s;
  } else {
    camera->name = section;
  }
  if (const toml::node* fisheye = table.get("fisheye")) {
    const std::optional<bool> b = fisheye->value<bool>();
    if (!b) return FileError(path, where + " fisheye", "not a boolean");
    if (*b)
      return FileError(path, where + " fisheye",
                       "fisheye cameras are not supported (only pinhole + Brown-Conrady distortion)");
  }
  std::vector<double> v;
  MOCAP_RETURN_IF_ERROR(TomlNumbers(path, where + " size", table.get("size"), 2, &v));
  for (int i = 0; i < 2; ++i)
    if (!(v[i] >= 1 && v[i] <= 1 << 20) || v[i] != std::floor(v[i]))
      return FileError(path, where + " size", "must be two positive whole numbers of pixels [width, height]");
  camera->width = static_cast<int>(v[0]);
  camera->height = static_cast<int>(v[1]);

  const toml::node* matrix = table.get("matrix");
  if (!matrix) return FileError(path, where + " matrix", "missing");
  const toml::array* rows = matrix->as_array();
  if (!rows || rows->size() != 3) return FileError(path, where + " matrix", "must be 3 rows of 3 numbers");
  for (int r = 0; r < 3; ++r) {
    Status s = TomlNumbers(path, where + " matrix", rows->get(r), 3, &v);
    if (!s.ok()) return FileError(path, where + " matrix", "must be 3 rows of 3 numbers");
    for (int c = 0; c < 3; ++c) camera->K(r, c) = v[c];
  }
  MOCAP_RETURN_IF_ERROR(CheckIntrinsics(path, where + " matrix", camera->K));

  MOCAP_RETURN_IF_ERROR(TomlNumbers(path, where + " distortions", table.get("distortions"), 0, &v));
  if (v.size() != 4 && v.size() != 5)
    return FileError(path, where + " distortions", "expected 4 numbers (k1 k2 p1 p2) or 5 (k3 last)");
  camera->distortion = {};
  std::copy(v.begin(), v.end(), camera->distortion.begin());

  Rigid3d cam_from_file;
  MOCAP_RETURN_IF_ERROR(TomlNumbers(path, where + " rotation", table.get("rotation"), 3, &v));
  cam_from_file.rotation = ExpMap(Eigen::Vector3d(v[0], v[1], v[2]));
  MOCAP_RETURN_IF_ERROR(TomlNumbers(path, where + " translation", table.get("translation"), 3, &v));
  cam_from_file.translation = Eigen::Vector3d(v[0], v[1], v[2]);
  camera->cam_from_world = FromZupWorld(cam_from_file);
  return Status::Ok();
}

Status ReadToml(const std::string& path, const std::string& text, CameraRig* rig) {
  toml::table root;
  try {
    root = toml::parse(text, path);
  } catch (const toml::parse_error& e) {
    std::string what(e.description());
    std::replace(what.begin(), what.end(), '\n', ' ');
    return FileError(path, "line " + std::to_string(e.source().begin.line), what);
  } catch (const std::exception& e) {
    return FileError(path, "", std::string("cannot parse TOML: ") + e.what());
  }
  // toml::table is ordered by key; the file's order is the order of the sections.
  std::vector<std::pair<uint32_t, std::string>> sections;
  for (const auto& [key, node] : root) {
    if (!node.is_table() || key.str() == "metadata") continue;
    sections.emplace_back(node.source().begin.line, std::string(key.str()));
  }
  std::sort(sections.begin(), sections.end());
  CameraRig result;
  for (const auto& [line, key] : sections) {
    Camera camera;
    MOCAP_RETURN_IF_ERROR(ReadTomlCamera(path, key, *root.get_as<toml::table>(key), &camera));
    result.cameras.push_back(std::move(camera));
  }
  if (result.cameras.empty()) return FileError(path, "", "no camera sections (expected [cam_01] ...)");
  if (Status s = result.Validate(); !s.ok()) return FileError(path, "", s.message());
  *rig = std::move(result);
  return Status::Ok();
}

// --- Qualisys QTM .qca.txt ---------------------------------------------------
// <calibration><cameras><camera serial=.. active=.. viewrotation=..>
//   <fov_video left top right bottom/>      inclusive pixel bounds of the video image
//   <transform r11..r33 x y z/>             x y z = camera centre in world, mm (Z up)
//   <intrinsic focalLengthU/V centerPointU/V (1/64 px) radialDistortion1..3
//              tangentalDistortion1..2 skew/>
// Conventions, fixed numerically against Calib_qualisys.toml (Pose2Sim's
// conversion of the same file, whose projection of its triangulated points lands
// on the 2D detections): with Q = [r11 r12 r13; r21 r22 r23; r31 r32 r33],
//   cam_from_world (OpenCV axes) = diag(1, -1, -1) * Q,   t = -R * (x, y, z) / 1000,
// i.e. Q maps world into a QTM camera frame whose y points up the image and which
// looks down its -z axis. Principal point = centerPoint / 64 minus the fov_video
// origin; focal length = focalLength / 64.
// Distortion: the coefficients are taken as they are, in OpenCV's model on
// normalised coordinates (k1 k2 p1 p2 k3 = radial1 radial2 tangental1 tangental2
// radial3). Pose2Sim divides them by 64; that is not a unit change (a pixel scale
// would change k1 by 64^2 and k2 by 64^4), and on cam01's seven checkerboard
// images the raw coefficients straighten the board (homography RMS 0.12-0.55 px)
// where /64 is no better than no distortion at all (0.14-0.60 px).

Status XmlNumber(const std::string& path, const std::string& place, const pugi::xml_node& node, const char* attribute,
                 double* value) {
  const pugi::xml_attribute a = node.attribute(attribute);
  if (!a) return FileError(path, place, std::string("no attribute ") + attribute);
  std::string_view s = a.value();
  while (!s.empty() && s.front() == ' ') s.remove_prefix(1);
  while (!s.empty() && s.back() == ' ') s.remove_suffix(1);
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), *value);
  if (s.empty() || ec != std::errc() || end != s.data() + s.size())
    return FileError(path, place, std::string(attribute) + " '" + a.value() + "' is not a number");
  if (!std::isfinite(*value)) return FileError(path, place, std::string(attribute) + " is not finite");
  return Status::Ok();
}

Status ReadQcaCamera(const std::string& path, const std::string& where, const pugi::xml_node& node, Camera* camera) {
  double view_rotation = 0;
  if (node.attribute("viewrotation")) {
    MOCAP_RETURN_IF_ERROR(XmlNumber(path, where, node, "viewrotation", &view_rotation));
    if (view_rotation != 0) return FileError(path, where, "viewrotation other than 0 is not supported");
  }
  const pugi::xml_node fov = node.child("fov_video");
  if (!fov) return FileError(path, where, "no fov_video element");
  double left, top, right, bottom;
  MOCAP_RETURN_IF_ERROR(XmlNumber(path, where + ", fov_video", fov, "left", &left));
  MOCAP_RETURN_IF_ERROR(XmlNumber(path, where + ", fov_video", fov, "top", &top));
  MOCAP_RETURN_IF_ERROR(XmlNumber(path, where + ", fov_video", fov, "right", &right));
  MOCAP_RETURN_IF_ERROR(XmlNumber(path, where + ", fov_video", fov, "bottom", &bottom));
  const double width = right - left + 1, height = bottom - top + 1;
  if (!(width >= 1 && height >= 1 && width <= 1 << 20 && height <= 1 << 20) || width != std::floor(width) ||
      height != std::floor(height))
    return FileError(path, where + ", fov_video", "bounds do not give a positive whole image size");
  camera->width = static_cast<int>(width);
  camera->height = static_cast<int>(height);

  const pugi::xml_node in = node.child("intrinsic");
  if (!in) return FileError(path, where, "no intrinsic element");
  const std::string at = where + ", intrinsic";
  double fu, fv, cu, cv, k1, k2, k3 = 0, p1, p2, skew = 0;
  MOCAP_RETURN_IF_ERROR(XmlNumber(path, at, in, "focalLengthU", &fu));
  MOCAP_RETURN_IF_ERROR(XmlNumber(path, at, in, "focalLengthV", &fv));
  MOCAP_RETURN_IF_ERROR(XmlNumber(path, at, in, "centerPointU", &cu));
  MOCAP_RETURN_IF_ERROR(XmlNumber(path, at, in, "centerPointV", &cv));
  MOCAP_RETURN_IF_ERROR(XmlNumber(path, at, in, "radialDistortion1", &k1));
  MOCAP_RETURN_IF_ERROR(XmlNumber(path, at, in, "radialDistortion2", &k2));
  if (in.attribute("radialDistortion3")) MOCAP_RETURN_IF_ERROR(XmlNumber(path, at, in, "radialDistortion3", &k3));
  MOCAP_RETURN_IF_ERROR(XmlNumber(path, at, in, "tangentalDistortion1", &p1));
  MOCAP_RETURN_IF_ERROR(XmlNumber(path, at, in, "tangentalDistortion2", &p2));
  if (in.attribute("skew")) MOCAP_RETURN_IF_ERROR(XmlNumber(path, at, in, "skew", &skew));
  if (skew != 0) return FileError(path, at, "non-zero skew is not supported");
  if (!(fu > 0) || !(fv > 0)) return FileError(path, at, "focal lengths must be positive");
  constexpr double kSubpixels = 64.0;  // QTM sensor coordinates are 1/64 px
  camera->K << fu / kSubpixels, 0, cu / kSubpixels - left, 0, fv / kSubpixels, cv / kSubpixels - top, 0, 0, 1;
  camera->distortion = {k1, k2, p1, p2, k3};

  const pugi::xml_node tr = node.child("transform");
  if (!tr) return FileError(path, where, "no transform element");
  const std::string tat = where + ", transform";
  Eigen::Matrix3d q;
  const char* names[3][3] = {{"r11", "r12", "r13"}, {"r21", "r22", "r23"}, {"r31", "r32", "r33"}};
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) MOCAP_RETURN_IF_ERROR(XmlNumber(path, tat, tr, names[r][c], &q(r, c)));
  Eigen::Vector3d centre_mm;
  MOCAP_RETURN_IF_ERROR(XmlNumber(path, tat, tr, "x", &centre_mm.x()));
  MOCAP_RETURN_IF_ERROR(XmlNumber(path, tat, tr, "y", &centre_mm.y()));
  MOCAP_RETURN_IF_ERROR(XmlNumber(path, tat, tr, "z", &centre_mm.z()));
  Rigid3d cam_from_file;
  const Eigen::Matrix3d r = Eigen::Vector3d(1, -1, -1).asDiagonal() * q;
  if (!RotationFromMatrix(r, &cam_from_file.rotation)) return FileError(path, tat, "r11..r33 is not a rotation matrix");
  cam_from_file.translation = -(cam_from_file.rotation * (centre_mm * 1e-3));
  camera->cam_from_world = FromZupWorld(cam_from_file);
  return Status::Ok();
}

Status ReadQca(const std::string& path, const std::string& text, CameraRig* rig) {
  pugi::xml_document doc;
  const pugi::xml_parse_result parsed = doc.load_buffer(text.data(), text.size());
  if (!parsed)
    return FileError(path, "byte " + std::to_string(parsed.offset), std::string("XML: ") + parsed.description());
  const pugi::xml_node cameras = doc.child("calibration").child("cameras");
  if (!cameras) return FileError(path, "", "no <calibration><cameras> element: not a Qualisys calibration");
  CameraRig result;
  int index = 0;
  for (const pugi::xml_node& node : cameras.children("camera")) {
    ++index;
    const std::string serial = node.attribute("serial").value();
    const std::string where = "camera " + std::to_string(index) + (serial.empty() ? "" : " '" + serial + "'");
    if (std::string(node.attribute("active").as_string("1")) == "0") continue;
    Camera camera;
    camera.name = serial.empty() ? "cam_" + std::to_string(index) : serial;
    MOCAP_RETURN_IF_ERROR(ReadQcaCamera(path, where, node, &camera));
    result.cameras.push_back(std::move(camera));
  }
  if (result.cameras.empty()) return FileError(path, "cameras", "no active camera");
  if (Status s = result.Validate(); !s.ok()) return FileError(path, "", s.message());
  *rig = std::move(result);
  return Status::Ok();
}

cv::Mat ToMat(const Eigen::MatrixXd& m) {
  cv::Mat out(static_cast<int>(m.rows()), static_cast<int>(m.cols()), CV_64F);
  for (int r = 0; r < out.rows; ++r)
    for (int c = 0; c < out.cols; ++c) out.at<double>(r, c) = m(r, c);
  return out;
}

}  // namespace

Rigid3d YupFromZup() {
  // Rows (1 0 0; 0 0 1; 0 -1 0): a -90 degree turn about x.
  Eigen::Matrix3d r;
  r << 1, 0, 0, 0, 0, 1, 0, -1, 0;
  return Rigid3d(Canonical(Eigen::Quaterniond(r)), Eigen::Vector3d::Zero());
}

namespace {
enum class RigFormat { kUnknown, kFileStorage, kToml, kQca };
RigFormat FormatOf(const std::string& path) {
  const std::string ext = FileExtension(path);
  if (ext == ".yaml" || ext == ".yml" || ext == ".xml") return RigFormat::kFileStorage;
  if (ext == ".toml") return RigFormat::kToml;
  if (ext == ".qca" || EndsWith(Lower(path), ".qca.txt")) return RigFormat::kQca;
  return RigFormat::kUnknown;
}
constexpr char kUnknownFormat[] = "not a camera file (expected .yaml, .yml, .xml, .toml, .qca or .qca.txt)";
}  // namespace

Status ParseCameraRig(const std::string& name, const std::string& text, CameraRig* rig) {
  switch (FormatOf(name)) {
    case RigFormat::kFileStorage:
      return ReadYaml(name, text, rig);
    case RigFormat::kToml:
      return ReadToml(name, text, rig);
    case RigFormat::kQca:
      return ReadQca(name, text, rig);
    case RigFormat::kUnknown:
      break;
  }
  return FileError(name, "", kUnknownFormat);
}

Status ReadCameraRig(const std::string& path, CameraRig* rig) {
  if (FormatOf(path) == RigFormat::kUnknown) return FileError(path, "", kUnknownFormat);
  std::string text;
  MOCAP_RETURN_IF_ERROR(ReadFileText(path, &text, kMaxCalibrationBytes));
  return ParseCameraRig(path, text, rig);
}

Status WriteCameraRig(const std::string& path, const CameraRig& rig) {
  const std::string ext = FileExtension(path);
  if (ext != ".yaml" && ext != ".yml" && ext != ".xml")
    return FileError(path, "", "cameras are written as OpenCV FileStorage (.yaml, .yml or .xml)");
  if (Status s = rig.Validate(); !s.ok()) return FileError(path, "cameras", s.message());
  for (const Camera& c : rig.cameras) {
    const bool control =
        std::any_of(c.name.begin(), c.name.end(), [](char ch) { return static_cast<unsigned char>(ch) < 0x20; });
    if (control || std::isspace(static_cast<unsigned char>(c.name.front())) ||
        std::isspace(static_cast<unsigned char>(c.name.back())))
      return FileError(
          path, "cameras",
          "camera name '" + c.name + "' has surrounding spaces or control characters (FileStorage drops them)");
  }
  std::string text;
  try {
    cv::FileStorage fs(ext == ".xml" ? ".xml" : ".yaml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
    fs << "units"
       << "m";
    fs << "up_axis"
       << "Y";
    fs << "camera_names"
       << "[";
    for (const Camera& c : rig.cameras) fs << c.name;
    fs << "]";
    std::set<std::string> used = {"units", "up_axis", "camera_names"};
    for (const Camera& c : rig.cameras) {
      std::string key = SanitisedKey(c.name);
      for (int n = 2; used.count(key); ++n) key = SanitisedKey(c.name) + "_" + std::to_string(n);
      used.insert(key);
      Eigen::Matrix<double, 1, 5> d;
      for (int i = 0; i < 5; ++i) d(i) = c.distortion[i];
      fs << key << "{";
      fs << "name" << c.name;
      fs << "image_width" << c.width << "image_height" << c.height;
      fs << "camera_matrix" << ToMat(c.K);
      fs << "distortion_coefficients" << ToMat(d);
      fs << "rotation" << ToMat(LogMap(c.cam_from_world.rotation));
      fs << "translation" << ToMat(c.cam_from_world.translation);
      fs << "}";
    }
    text = fs.releaseAndGetString();
  } catch (const cv::Exception& e) {
    std::string what = e.msg;
    std::replace(what.begin(), what.end(), '\n', ' ');
    return FileError(path, "", "OpenCV FileStorage: " + what);
  }
  return WriteFileAtomic(path, text);
}

}  // namespace mocap
