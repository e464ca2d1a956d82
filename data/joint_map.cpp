#include "data/joint_map.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>

#include "data/kinematics.h"
#include "data/rotation.h"

namespace mocap {
namespace {

// Candidate source keys per canonical (humanoid) joint, best first. Left side
// only; the right side is derived by RightKey. "leftshoulder" is resolved per
// skeleton (see the header).
struct Candidates {
  const char* target;
  std::vector<std::string> keys;
};

const std::vector<Candidates>& CentreCandidates() {
  static const std::vector<Candidates> table = {
      {"pelvis", {"hips", "pelvis", "root", "hip"}},
      {"spine", {"spine", "chest", "lowerback", "abdomen", "spine01"}},
      {"chest", {"spine2", "chest2", "spine1", "thorax", "upperback", "chest", "spine02"}},
      {"neck", {"neck", "lowerneck", "neck01"}},
      {"head", {"head"}},
  };
  return table;
}

const std::vector<Candidates>& LeftCandidates() {
  static const std::vector<Candidates> table = {
      {"clavicle_l", {"leftcollar", "leftclavicle", "lclavicle", "lcollar", "claviclel"}},
      {"shoulder_l", {"leftarm", "leftuparm", "lhumerus", "lshoulder", "upperarml"}},
      {"elbow_l", {"leftforearm", "leftelbow", "lradius", "lelbow", "lowerarml"}},
      {"wrist_l", {"leftwrist", "lefthand", "lwrist", "lhand", "handl"}},
      {"hip_l", {"leftupleg", "lefthip", "lfemur", "leftthigh", "lthigh", "thighl"}},
      {"knee_l", {"leftleg", "leftknee", "ltibia", "leftshin", "lshin", "calfl"}},
      {"ankle_l", {"leftfoot", "leftankle", "lfoot", "footl"}},
      {"toe_l", {"lefttoebase", "lefttoe", "ltoes", "lefttoes", "ltoe", "toel"}},
  };
  return table;
}

std::string RightKey(const std::string& left) {
  if (left.rfind("left", 0) == 0) return "right" + left.substr(4);
  if (!left.empty() && left.front() == 'l') return "r" + left.substr(1);
  if (!left.empty() && left.back() == 'l') return left.substr(0, left.size() - 1) + "r";
  return left;
}

std::string RightTarget(const std::string& left) { return left.substr(0, left.size() - 1) + "r"; }

bool IsAncestor(const Skeleton& s, int ancestor, int joint) {
  for (int j = joint; j >= 0; j = s.joints[j].parent)
    if (j == ancestor) return true;
  return false;
}

}  // namespace

int JointMap::num_mapped() const {
  return static_cast<int>(
      std::count_if(source_of_target.begin(), source_of_target.end(), [](int s) { return s >= 0; }));
}

std::string JointNameKey(const std::string& name) {
  std::string base = name.substr(name.find_last_of(':') == std::string::npos ? 0 : name.find_last_of(':') + 1);
  std::string key;
  for (char c : base)
    if (std::isalnum(static_cast<unsigned char>(c)))
      key += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (key.rfind("mixamorig", 0) == 0 && key.size() > 9) key = key.substr(9);
  return key;
}

Status MapJointsByName(const Skeleton& source, const Skeleton& target, JointMap* map) {
  std::map<std::string, int> by_key;
  for (int j = source.num_joints() - 1; j >= 0; --j) by_key[JointNameKey(source.joints[j].name)] = j;
  std::vector<bool> used(source.num_joints(), false);
  JointMap result;
  result.source_of_target.assign(target.num_joints(), -1);
  auto take = [&](int t, const std::string& key) {
    auto it = by_key.find(key);
    if (it == by_key.end() || used[it->second]) return false;
    result.source_of_target[t] = it->second;
    used[it->second] = true;
    return true;
  };
  // Dialects, for canonical target names, each list led by the target's own
  // name (the same rig maps one to one). Lists before exact names elsewhere,
  // because CMU's "Chest" is our spine, not our chest.
  const bool arm_dialect = by_key.count("leftarm") > 0;  // LeftShoulder is then the clavicle
  auto run = [&](const std::string& target_name, std::vector<std::string> keys) {
    const int t = target.FindJoint(target_name);
    if (t < 0 || result.source_of_target[t] >= 0) return;
    if (take(t, JointNameKey(target_name))) return;
    for (const std::string& k : keys)
      if (take(t, k)) return;
  };
  for (const Candidates& c : CentreCandidates()) run(c.target, c.keys);
  for (const Candidates& c : LeftCandidates()) {
    std::vector<std::string> keys = c.keys;
    const std::string name = c.target;
    if (name == "clavicle_l" && arm_dialect) keys.insert(keys.begin() + 1, "leftshoulder");
    if (name == "shoulder_l" && !arm_dialect) keys.insert(keys.begin() + 1, "leftshoulder");
    std::vector<std::string> right;
    for (const std::string& k : keys) right.push_back(RightKey(k));
    run(name, keys);
    run(RightTarget(name), right);
  }
  // Any other target joint: the source joint of the same name.
  for (int t = 0; t < target.num_joints(); ++t)
    if (result.source_of_target[t] < 0) take(t, JointNameKey(target.joints[t].name));
  if (target.num_joints() == 0 || result.source_of_target[0] < 0)
    return Status::Error("joint map: no source joint matches the target root '" +
                         (target.num_joints() ? target.joints[0].name : std::string()) + "'");
  *map = std::move(result);
  return Status::Ok();
}

double LegLengthRatio(const Skeleton& source, const Skeleton& target, const JointMap& map) {
  std::vector<Rigid3d> src_rest, tgt_rest;
  RestPose(source, &src_rest);
  RestPose(target, &tgt_rest);
  double src_len = 0, tgt_len = 0;
  for (const char* side : {"_l", "_r"}) {
    const int hip = target.FindJoint(std::string("hip") + side), knee = target.FindJoint(std::string("knee") + side),
              ankle = target.FindJoint(std::string("ankle") + side);
    if (hip < 0 || knee < 0 || ankle < 0) continue;
    const int sh = map.source_of_target[hip], sk = map.source_of_target[knee], sa = map.source_of_target[ankle];
    if (sh < 0 || sk < 0 || sa < 0) continue;
    src_len += (src_rest[sk].translation - src_rest[sh].translation).norm() +
               (src_rest[sa].translation - src_rest[sk].translation).norm();
    tgt_len += (tgt_rest[knee].translation - tgt_rest[hip].translation).norm() +
               (tgt_rest[ankle].translation - tgt_rest[knee].translation).norm();
  }
  if (src_len > 1e-9 && tgt_len > 1e-9) return tgt_len / src_len;
  auto height = [](const std::vector<Rigid3d>& rest) {
    double lo = 1e300, hi = -1e300;
    for (const Rigid3d& r : rest) lo = std::min(lo, r.translation.y()), hi = std::max(hi, r.translation.y());
    return hi - lo;
  };
  const double hs = height(src_rest), ht = height(tgt_rest);
  return hs > 1e-9 && ht > 1e-9 ? ht / hs : 1.0;
}

Status DriveSkeleton(const Skeleton& source, const Motion& source_motion, const Skeleton& target, const JointMap& map,
                     Motion* out, const DriveOptions& options) {
  if (static_cast<int>(map.source_of_target.size()) != target.num_joints())
    return Status::Error("joint map: has " + std::to_string(map.source_of_target.size()) + " entries for " +
                         std::to_string(target.num_joints()) + " target joints");
  for (int s : map.source_of_target)
    if (s >= source.num_joints()) return Status::Error("joint map: source joint index out of range");
  MOCAP_RETURN_IF_ERROR(source_motion.Validate(source));
  if (target.num_joints() == 0 || map.source_of_target[0] < 0)
    return Status::Error("joint map: the target root has no source joint");

  std::vector<Rigid3d> src_rest, tgt_rest;
  RestPose(source, &src_rest);
  RestPose(target, &tgt_rest);
  const auto& m = map.source_of_target;
  const int n = target.num_joints();

  // Y: the target's left-right line at rest onto the source's, about world Y.
  Eigen::Quaterniond yaw = Eigen::Quaterniond::Identity();
  for (const auto& pair : {std::pair<const char*, const char*>{"hip_l", "hip_r"}, {"shoulder_l", "shoulder_r"}}) {
    const int l = target.FindJoint(pair.first), r = target.FindJoint(pair.second);
    if (l < 0 || r < 0 || m[l] < 0 || m[r] < 0) continue;
    Eigen::Vector3d dt = tgt_rest[l].translation - tgt_rest[r].translation;
    Eigen::Vector3d ds = src_rest[m[l]].translation - src_rest[m[r]].translation;
    dt.y() = 0;
    ds.y() = 0;
    if (dt.norm() < 1e-9 || ds.norm() < 1e-9) continue;
    const double angle = std::atan2(dt.cross(ds).y(), dt.dot(ds));
    yaw = Eigen::Quaterniond(Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitY()));
    break;
  }

  // Goal rest orientation per mapped target joint: C_j * Y * q_tgt_rest_world.
  std::vector<Eigen::Quaterniond> goal(n, Eigen::Quaterniond::Identity());
  for (int j = 0; j < n; ++j) {
    if (m[j] < 0) continue;
    Eigen::Quaterniond c = Eigen::Quaterniond::Identity();
    std::vector<int> mapped_children;
    for (int k : target.Children(j))
      if (m[k] >= 0 && IsAncestor(source, m[j], m[k])) mapped_children.push_back(k);
    if (mapped_children.size() == 1) {
      const int k = mapped_children[0];
      const Eigen::Vector3d dt = yaw * (tgt_rest[k].translation - tgt_rest[j].translation);
      const Eigen::Vector3d ds = src_rest[m[k]].translation - src_rest[m[j]].translation;
      if (dt.norm() > 1e-9 && ds.norm() > 1e-9) c = Eigen::Quaterniond::FromTwoVectors(dt, ds);
    }
    goal[j] = (c * yaw * tgt_rest[j].rotation).normalized();
  }

  const double scale = options.translation_scale > 0 ? options.translation_scale : LegLengthRatio(source, target, map);
  Motion result;
  result.InitRest(target, source_motion.num_frames, source_motion.frame_rate);
  std::vector<Rigid3d> src_world;
  std::vector<Eigen::Quaterniond> world(n);
  for (int f = 0; f < source_motion.num_frames; ++f) {
    ForwardKinematics(source, source_motion, f, &src_world);
    for (int j = 0; j < n; ++j) {
      const Joint& joint = target.joints[j];
      const int p = joint.parent;
      const Eigen::Quaterniond parent_world = p < 0 ? Eigen::Quaterniond::Identity() : world[p];
      Eigen::Quaterniond local = joint.rest_rotation;
      if (m[j] >= 0 && joint.type != JointType::kFixed) {
        const Eigen::Quaterniond delta = src_world[m[j]].rotation * src_rest[m[j]].rotation.conjugate();
        local = (parent_world.conjugate() * (delta * goal[j])).normalized();
        if (joint.type == JointType::kHinge) {
          // Twist about the hinge axis of the rotation relative to rest.
          const Eigen::Quaterniond rel = joint.rest_rotation.conjugate() * local;
          const Eigen::Vector3d axis = joint.axis.normalized();
          double angle = 2.0 * std::atan2(rel.vec().dot(axis), rel.w());
          if (angle > M_PI) angle -= 2 * M_PI;
          if (angle < -M_PI) angle += 2 * M_PI;
          if (options.clamp_hinges && joint.has_limits)
            angle = std::clamp(angle, joint.limit_min.x(), joint.limit_max.x());
          local = joint.rest_rotation * Eigen::Quaterniond(Eigen::AngleAxisd(angle, axis));
        }
      }
      local = Canonical(local.normalized());
      world[j] = (parent_world * local).normalized();
      result.rotation(f, j) = local;
    }
    result.translation(f, 0) = scale * src_world[m[0]].translation;
  }
  MOCAP_RETURN_IF_ERROR(result.Validate(target));
  *out = std::move(result);
  return Status::Ok();
}

}  // namespace mocap
