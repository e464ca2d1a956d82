#include "data/model_files.h"

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "data/io.h"

namespace mocap {

namespace {

using nlohmann::json;
constexpr double kDeg = M_PI / 180.0;

// Reads a 3-vector field; false (with *why) when absent, mis-shaped or not finite.
bool GetVec3(const json& object, const char* key, Eigen::Vector3d* out, std::string* why, bool required) {
  if (!object.contains(key)) {
    if (required) *why = std::string("missing \"") + key + "\"";
    return !required;
  }
  const json& v = object[key];
  if (!v.is_array() || v.size() != 3) {
    *why = std::string("\"") + key + "\" must be an array of 3 numbers";
    return false;
  }
  for (int i = 0; i < 3; ++i) {
    if (!v[i].is_number()) {
      *why = std::string("\"") + key + "\" must be an array of 3 numbers";
      return false;
    }
    (*out)[i] = v[i].get<double>();
  }
  if (!out->allFinite()) {
    *why = std::string("\"") + key + "\" is not finite";
    return false;
  }
  return true;
}

Status ParseJson(const std::string& name, const std::string& text, json* doc) {
  try {
    *doc = json::parse(text);
  } catch (const json::parse_error& e) {
    return FileError(name, "byte " + std::to_string(e.byte), "not valid JSON");
  } catch (const json::exception& e) {  // out_of_range: a number beyond double (found by fuzz/model_json_fuzz)
    return FileError(name, "", std::string("not valid JSON: ") + e.what());
  }
  if (!doc->is_object()) return FileError(name, "", "the top level must be a JSON object");
  return Status::Ok();
}

// doc[key] as a string, `fallback` when absent; "" and false when it is there
// but not a string (json::value would throw: found by fuzz/model_json_fuzz).
bool StringField(const json& doc, const char* key, const std::string& fallback, std::string* out) {
  if (!doc.contains(key)) {
    *out = fallback;
    return true;
  }
  if (!doc[key].is_string()) {
    out->clear();
    return false;
  }
  *out = doc[key].get<std::string>();
  return true;
}

}  // namespace

Status ParseSkeletonJson(const std::string& name, const std::string& text, Skeleton* skeleton) {
  json doc;
  MOCAP_RETURN_IF_ERROR(ParseJson(name, text, &doc));
  std::string format;
  if (!StringField(doc, "format", "", &format) || format != "mocap-skeleton")
    return FileError(name, "\"format\"", "expected \"mocap-skeleton\"");
  if (!doc.contains("joints") || !doc["joints"].is_array()) return FileError(name, "", "missing the \"joints\" array");
  Skeleton out;
  const json& joints = doc["joints"];
  for (size_t i = 0; i < joints.size(); ++i) {
    const json& jj = joints[i];
    const std::string place = "joints[" + std::to_string(i) + "]";
    if (!jj.is_object() || !jj.contains("name") || !jj["name"].is_string())
      return FileError(name, place, "each joint needs a \"name\" string");
    Joint joint;
    joint.name = jj["name"].get<std::string>();
    const std::string where = place + " '" + joint.name + "'";
    if (jj.contains("parent") && !jj["parent"].is_null()) {
      if (!jj["parent"].is_string()) return FileError(name, where, "\"parent\" must be a joint name or null");
      joint.parent = out.FindJoint(jj["parent"].get<std::string>());
      if (joint.parent < 0)
        return FileError(name, where, "parent '" + jj["parent"].get<std::string>() + "' is not an earlier joint");
    }
    std::string why;
    if (!GetVec3(jj, "offset", &joint.rest_translation, &why, true)) return FileError(name, where, why);
    if (jj.contains("rotation")) {
      const json& r = jj["rotation"];
      if (!r.is_array() || r.size() != 4 || !r[0].is_number() || !r[1].is_number() || !r[2].is_number() ||
          !r[3].is_number())
        return FileError(name, where, "\"rotation\" must be a quaternion [w, x, y, z]");
      joint.rest_rotation =
          Eigen::Quaterniond(r[0].get<double>(), r[1].get<double>(), r[2].get<double>(), r[3].get<double>());
      if (!joint.rest_rotation.coeffs().allFinite() || std::abs(joint.rest_rotation.norm() - 1.0) > 1e-6)
        return FileError(name, where, "\"rotation\" must be a unit quaternion");
    }
    std::string type;
    if (!StringField(jj, "type", "ball", &type)) return FileError(name, where, "\"type\" must be a string");
    if (!ParseJointType(type, &joint.type))
      return FileError(name, where, "unknown type '" + type + "' (free, ball, hinge, fixed)");
    if (!GetVec3(jj, "axis", &joint.axis, &why, joint.type == JointType::kHinge)) return FileError(name, where, why);
    if (joint.type == JointType::kHinge) {
      if (joint.axis.norm() < 1e-9) return FileError(name, where, "hinge axis is zero");
      joint.axis.normalize();
    }
    if (jj.contains("limits_deg")) {
      const json& lim = jj["limits_deg"];
      if (!lim.is_object()) return FileError(name, where, "\"limits_deg\" must be {\"min\": [..], \"max\": [..]}");
      if (!GetVec3(lim, "min", &joint.limit_min, &why, true) || !GetVec3(lim, "max", &joint.limit_max, &why, true))
        return FileError(name, where + " limits_deg", why);
      joint.limit_min *= kDeg;
      joint.limit_max *= kDeg;
      joint.has_limits = true;
    }
    out.joints.push_back(joint);
  }
  const Status valid = out.Validate();
  if (!valid.ok()) return FileError(name, "", valid.message());
  *skeleton = std::move(out);
  return Status::Ok();
}

Status ReadSkeletonJson(const std::string& path, Skeleton* skeleton) {
  std::string text;
  MOCAP_RETURN_IF_ERROR(ReadFileText(path, &text, 64 << 20));
  return ParseSkeletonJson(path, text, skeleton);
}

namespace {
json Vec(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }
}  // namespace

std::string SerializeSkeletonJson(const Skeleton& skeleton) {
  json joints = json::array();
  for (const Joint& j : skeleton.joints) {
    json o;
    o["name"] = j.name;
    o["parent"] = j.parent < 0 ? json(nullptr) : json(skeleton.joints[j.parent].name);
    o["type"] = JointTypeName(j.type);
    o["offset"] = Vec(j.rest_translation);
    if (!j.rest_rotation.isApprox(Eigen::Quaterniond::Identity(), 0.0))
      o["rotation"] = json::array({j.rest_rotation.w(), j.rest_rotation.x(), j.rest_rotation.y(), j.rest_rotation.z()});
    if (j.type == JointType::kHinge) o["axis"] = Vec(j.axis);
    if (j.has_limits) o["limits_deg"] = {{"min", Vec(j.limit_min / kDeg)}, {"max", Vec(j.limit_max / kDeg)}};
    joints.push_back(o);
  }
  json doc = {{"format", "mocap-skeleton"}, {"version", 1}, {"joints", joints}};
  return doc.dump(1) + "\n";
}

Status ParseMarkerSetJson(const std::string& name, const std::string& text, const Skeleton& skeleton,
                          MarkerSet* markers) {
  json doc;
  MOCAP_RETURN_IF_ERROR(ParseJson(name, text, &doc));
  std::string format;
  if (!StringField(doc, "format", "", &format) || format != "mocap-markerset")
    return FileError(name, "\"format\"", "expected \"mocap-markerset\"");
  if (!doc.contains("markers") || !doc["markers"].is_array())
    return FileError(name, "", "missing the \"markers\" array");
  MarkerSet out;
  if (!StringField(doc, "name", "", &out.name)) return FileError(name, "\"name\"", "must be a string");
  const json& list = doc["markers"];
  for (size_t i = 0; i < list.size(); ++i) {
    const json& mj = list[i];
    const std::string place = "markers[" + std::to_string(i) + "]";
    if (!mj.is_object() || !mj.contains("name") || !mj["name"].is_string() || !mj.contains("segment") ||
        !mj["segment"].is_string())
      return FileError(name, place, "each marker needs \"name\" and \"segment\" strings");
    MarkerDef m;
    m.name = mj["name"].get<std::string>();
    m.segment = mj["segment"].get<std::string>();
    std::string why;
    if (!GetVec3(mj, "offset", &m.offset, &why, true)) return FileError(name, place + " '" + m.name + "'", why);
    if (mj.contains("weight")) {
      if (!mj["weight"].is_number()) return FileError(name, place + " '" + m.name + "'", "\"weight\" must be a number");
      m.weight = mj["weight"].get<double>();
    }
    if (mj.contains("offset_sigma")) {
      if (!mj["offset_sigma"].is_number())
        return FileError(name, place + " '" + m.name + "'", "\"offset_sigma\" must be a number");
      m.offset_sigma = mj["offset_sigma"].get<double>();
    }
    if (mj.contains("aliases")) {
      if (!mj["aliases"].is_array())
        return FileError(name, place + " '" + m.name + "'", "\"aliases\" must be an array");
      for (const json& a : mj["aliases"]) {
        if (!a.is_string()) return FileError(name, place + " '" + m.name + "'", "aliases must be strings");
        m.aliases.push_back(a.get<std::string>());
      }
    }
    out.markers.push_back(m);
  }
  const Status valid = out.Validate(skeleton);
  if (!valid.ok()) return FileError(name, "", valid.message());
  *markers = std::move(out);
  return Status::Ok();
}

Status ReadMarkerSetJson(const std::string& path, const Skeleton& skeleton, MarkerSet* markers) {
  std::string text;
  MOCAP_RETURN_IF_ERROR(ReadFileText(path, &text, 64 << 20));
  return ParseMarkerSetJson(path, text, skeleton, markers);
}

std::string SerializeMarkerSetJson(const MarkerSet& markers) {
  json list = json::array();
  for (const MarkerDef& m : markers.markers) {
    json o = {{"name", m.name}, {"segment", m.segment}, {"offset", Vec(m.offset)}, {"weight", m.weight}};
    if (m.offset_sigma > 0) o["offset_sigma"] = m.offset_sigma;
    if (!m.aliases.empty()) o["aliases"] = m.aliases;
    list.push_back(o);
  }
  json doc = {{"format", "mocap-markerset"}, {"version", 1}, {"name", markers.name}, {"markers", list}};
  return doc.dump(1) + "\n";
}

std::string AssetPath(const std::string& relative) {
  // MOCAP_ASSET_DIR (set by CMake) is the source tree's data/assets; an
  // override lets an installed or relocated binary find its assets.
  if (const char* dir = std::getenv("MOCAP_ASSET_DIR"); dir && *dir) return std::string(dir) + "/" + relative;
  return std::string(MOCAP_ASSET_DIR) + "/" + relative;
}

Status LoadBuiltinSkeleton(Skeleton* skeleton) { return ReadSkeletonJson(AssetPath("humanoid.json"), skeleton); }

Status LoadBuiltinMarkerSet(const Skeleton& skeleton, MarkerSet* markers) {
  return ReadMarkerSetJson(AssetPath("markerset_fullbody.json"), skeleton, markers);
}

}  // namespace mocap
