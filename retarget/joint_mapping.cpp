#include "retarget/joint_mapping.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>
#include <set>

#include "data/joint_map.h"

namespace mocap {
namespace {

enum class Side { kNone, kLeft, kRight };

struct NameParts {
  Side side = Side::kNone;
  std::string base;  // tokens without side and noise, joined
};

std::vector<std::string> Tokens(const std::string& name) {
  const size_t colon = name.find_last_of(':');
  const std::string s = colon == std::string::npos ? name : name.substr(colon + 1);
  std::vector<std::string> out;
  std::string cur;
  auto flush = [&] {
    if (!cur.empty()) out.push_back(cur);
    cur.clear();
  };
  for (size_t i = 0; i < s.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    if (!std::isalnum(c)) {
      flush();
      continue;
    }
    if (std::isupper(c) && !cur.empty()) {
      const unsigned char prev = static_cast<unsigned char>(s[i - 1]);
      const bool next_lower = i + 1 < s.size() && std::islower(static_cast<unsigned char>(s[i + 1]));
      // "upLeg" -> up|Leg; "LHip" -> L|Hip; "Spine1" stays one token.
      if (std::islower(prev) || std::isdigit(prev) || (std::isupper(prev) && next_lower)) flush();
    }
    cur += static_cast<char>(std::tolower(c));
  }
  flush();
  return out;
}

const std::set<std::string>& KnownWords() {
  static const std::set<std::string> words = {
      "hips",     "pelvis",  "hip",     "head",     "collar",   "clavicle", "shoulder", "arm",  "uparm",
      "upperarm", "humerus", "forearm", "lowerarm", "elbow",    "radius",   "wrist",    "hand", "upleg",
      "upperleg", "thigh",   "femur",   "leg",      "lowerleg", "knee",     "shin",     "calf", "tibia",
      "foot",     "ankle",   "toebase", "toe",      "toes",     "ball"};
  return words;
}

NameParts Parse(const std::string& name) {
  static const std::set<std::string> noise = {"def", "org", "mch", "bip",  "bip01",
                                              "j",   "jnt", "bn",  "bone", "mixamorig"};
  NameParts parts;
  std::vector<std::string> kept;
  for (const std::string& t : Tokens(name)) {
    if (noise.count(t)) continue;
    if (t == "left" || t == "l") {
      parts.side = Side::kLeft;
      continue;
    }
    if (t == "right" || t == "r") {
      parts.side = Side::kRight;
      continue;
    }
    kept.push_back(t);
  }
  // Glued side letters: "lfemur", "rhand", "lefthand" (one token).
  if (parts.side == Side::kNone && kept.size() == 1) {
    std::string& t = kept[0];
    for (const auto& [prefix, side] : std::vector<std::pair<std::string, Side>>{
             {"left", Side::kLeft}, {"right", Side::kRight}, {"l", Side::kLeft}, {"r", Side::kRight}}) {
      if (t.size() > prefix.size() && t.rfind(prefix, 0) == 0) {
        const std::string rest = t.substr(prefix.size());
        if (KnownWords().count(rest) || rest.rfind("hipjoint", 0) == 0) {
          parts.side = side;
          t = rest;
          break;
        }
      }
    }
  }
  for (const std::string& t : kept) parts.base += t;
  return parts;
}

bool IsAncestor(const Skeleton& s, int ancestor, int joint) {
  for (int j = joint; j >= 0; j = s.joints[j].parent)
    if (j == ancestor) return true;
  return false;
}

std::vector<int> PathFromRoot(const Skeleton& s, int joint) {
  std::vector<int> path;
  for (int j = joint; j >= 0; j = s.joints[j].parent) path.push_back(j);
  std::reverse(path.begin(), path.end());
  return path;
}

int CommonAncestor(const Skeleton& s, const std::vector<int>& joints) {
  std::vector<int> common;
  for (int j : joints) {
    if (j < 0) continue;
    const std::vector<int> path = PathFromRoot(s, j);
    if (common.empty()) {
      common = path;
      continue;
    }
    size_t k = 0;
    while (k < common.size() && k < path.size() && common[k] == path[k]) ++k;
    common.resize(k);
  }
  return common.empty() ? -1 : common.back();
}

// Joints strictly between `from` and its descendant `to`, top-down.
std::vector<int> Between(const Skeleton& s, int from, int to) {
  std::vector<int> out;
  if (from < 0 || to < 0 || !IsAncestor(s, from, to)) return out;
  for (int j = s.joints[to].parent; j >= 0 && j != from; j = s.joints[j].parent) out.push_back(j);
  std::reverse(out.begin(), out.end());
  return out;
}

// A fixed joint with children is a node between joints (a glTF socket or
// offset node that nothing animates): it carries a transform, not a body part.
bool PassThrough(const Skeleton& s, int j) { return s.joints[j].type == JointType::kFixed && !s.Children(j).empty(); }

// Between(), without the pass-through joints.
std::vector<int> BetweenMoving(const Skeleton& s, int from, int to) {
  std::vector<int> out = Between(s, from, to);
  out.erase(std::remove_if(out.begin(), out.end(), [&](int j) { return PassThrough(s, j); }), out.end());
  return out;
}

// Rest world positions of every joint.
std::vector<Eigen::Vector3d> RestPositions(const Skeleton& s) {
  const int n = s.num_joints();
  std::vector<Eigen::Vector3d> p(n);
  for (int j = 0; j < n; ++j) {
    const Joint& joint = s.joints[j];
    if (joint.parent < 0) {
      p[j] = joint.rest_translation;
      continue;
    }
    Eigen::Quaterniond r = Eigen::Quaterniond::Identity();
    // World rotation of the parent at rest (recomputed: n is small).
    std::vector<int> chain;
    for (int k = joint.parent; k >= 0; k = s.joints[k].parent) chain.push_back(k);
    for (auto it = chain.rbegin(); it != chain.rend(); ++it) r = r * s.joints[*it].rest_rotation;
    p[j] = p[joint.parent] + r * joint.rest_translation;
  }
  return p;
}

// Roles from the shape of the rest pose alone, for rigs whose names say nothing
// (CesiumMan's "leg_joint_L_1"), with `up` as the rig's up: the feet are the
// two lowest leaves, the pelvis their common ancestor, the head the highest
// leaf, the hands the two leaves farthest from the line through the pelvis
// along `up`; forward is where the toes point, left = up x forward. *level: how far apart the feet stand in height, as
// a fraction of the feet-to-head height (about 0 on the rig's true up; large on a wrong axis, where a hand or the head
// comes out as a foot).
std::vector<BodyRole> ClassifyByShapeAlong(const Skeleton& s, const std::vector<Eigen::Vector3d>& pos,
                                           const Eigen::Vector3d& up, double* level) {
  const int n = s.num_joints();
  std::vector<BodyRole> roles(n, BodyRole::kNone);
  *level = 1e300;
  // Positions in a frame whose y is `up`.
  const Eigen::Quaterniond to_y = Eigen::Quaterniond::FromTwoVectors(up, Eigen::Vector3d::UnitY());
  std::vector<Eigen::Vector3d> p(n);
  for (int j = 0; j < n; ++j) p[j] = to_y * pos[j];
  std::vector<int> leaves;
  for (int j = 0; j < n; ++j)
    if (s.Children(j).empty()) leaves.push_back(j);
  if (leaves.size() < 5) return roles;
  std::vector<int> by_height = leaves;
  std::sort(by_height.begin(), by_height.end(), [&](int a, int b) { return p[a].y() < p[b].y(); });
  const int foot_a = by_height[0], foot_b = by_height[1], head = by_height.back();
  const int pelvis = CommonAncestor(s, {foot_a, foot_b});
  if (pelvis < 0 || pelvis == foot_a || pelvis == foot_b || !IsAncestor(s, pelvis, head)) return roles;
  const double tall = p[head].y() - std::min(p[foot_a].y(), p[foot_b].y());
  if (!(tall > 1e-6) || p[pelvis].y() <= std::max(p[foot_a].y(), p[foot_b].y()) || p[pelvis].y() >= p[head].y())
    return roles;
  std::vector<int> rest_leaves;
  for (int j : leaves)
    if (j != foot_a && j != foot_b && j != head) rest_leaves.push_back(j);
  auto lateral = [&](int j) { return std::hypot(p[j].x() - p[pelvis].x(), p[j].z() - p[pelvis].z()); };
  std::sort(rest_leaves.begin(), rest_leaves.end(), [&](int a, int b) { return lateral(a) > lateral(b); });
  const int hand_a = rest_leaves[0], hand_b = rest_leaves[1];
  // A humanoid's hands hang above its knees; a quadruped's other two feet stand on the floor.
  const double foot_level = std::max(p[foot_a].y(), p[foot_b].y());
  const double knee_level = foot_level + 0.5 * (p[pelvis].y() - foot_level);
  if (p[hand_a].y() < knee_level || p[hand_b].y() < knee_level) return roles;
  // Leg: skip short offset bones below the pelvis, then thigh, shin, foot, toe.
  auto leg = [&](int leaf) {
    std::vector<int> path = BetweenMoving(s, pelvis, leaf);
    path.push_back(leaf);
    double total = 0;
    for (size_t i = 0; i + 1 < path.size(); ++i) total += (p[path[i + 1]] - p[path[i]]).norm();
    size_t i = 0;
    while (i + 3 < path.size() && (p[path[i + 1]] - p[path[i]]).norm() < 0.2 * total) ++i;
    std::vector<int> out(path.begin() + std::min(i, path.size()), path.end());
    return out;
  };
  const std::vector<int> leg_a = leg(foot_a), leg_b = leg(foot_b);
  if (leg_a.size() < 3 || leg_b.size() < 3) return roles;
  Eigen::Vector3d forward = Eigen::Vector3d::Zero();
  // Along the foot: ankle (l[1] or l[2]) to the toe, not to whatever leaf hangs below it.
  for (const std::vector<int>* l : {&leg_a, &leg_b})
    forward += p[(*l)[std::min<size_t>(3, l->size() - 1)]] - p[(*l)[2]];
  forward.y() = 0;
  if (forward.norm() < 1e-9) forward = Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d left = Eigen::Vector3d::UnitY().cross(forward.normalized());
  const bool a_left = (p[foot_a] - p[foot_b]).dot(left) > 0;
  roles[pelvis] = BodyRole::kPelvis;
  roles[head] = BodyRole::kHead;
  auto set_leg = [&](const std::vector<int>& l, bool is_left) {
    const BodyRole r[4] = {is_left ? BodyRole::kThighL : BodyRole::kThighR,
                           is_left ? BodyRole::kShinL : BodyRole::kShinR, is_left ? BodyRole::kFootL : BodyRole::kFootR,
                           is_left ? BodyRole::kToeL : BodyRole::kToeR};
    for (size_t i = 0; i < 4 && i < l.size(); ++i) roles[l[i]] = r[i];
  };
  set_leg(leg_a, a_left);
  set_leg(leg_b, !a_left);
  const int chest = CommonAncestor(s, {head, hand_a, hand_b});
  if (chest >= 0 && chest != head && IsAncestor(s, pelvis, chest)) {
    const bool ha_left = (p[hand_a] - p[hand_b]).dot(left) > 0;
    for (int hand : {hand_a, hand_b}) {
      const bool is_left = hand == hand_a ? ha_left : !ha_left;
      std::vector<int> path = BetweenMoving(s, chest, hand);
      path.push_back(hand);
      // Upper arm and forearm: the two consecutive bones of greatest length.
      int best = -1;
      double best_len = -1;
      for (size_t i = 0; i + 2 < path.size(); ++i) {
        const double len = (p[path[i + 1]] - p[path[i]]).norm() + (p[path[i + 2]] - p[path[i + 1]]).norm();
        if (len > best_len) best_len = len, best = static_cast<int>(i);
      }
      if (best < 0) continue;
      roles[path[best]] = is_left ? BodyRole::kUpperArmL : BodyRole::kUpperArmR;
      roles[path[best + 1]] = is_left ? BodyRole::kForearmL : BodyRole::kForearmR;
      roles[path[best + 2]] = is_left ? BodyRole::kHandL : BodyRole::kHandR;
      if (best > 0) roles[path[best - 1]] = is_left ? BodyRole::kClavicleL : BodyRole::kClavicleR;
    }
  }
  *level = std::abs(p[foot_a].y() - p[foot_b].y()) / tall;
  return roles;
}

// Roles from the rest shape. The rig's up is world +Y when the shape fits it;
// otherwise the world axis it fits best, so rigs exported Z up, or lying down,
// are recognised as well. A fit: feet level (within a tenth of the height) and
// the pelvis between them and the head. A T-pose's hands are level along its
// forward axis too, so of the axes that fit, the tallest wins (+Y unless
// another is a quarter taller).
std::vector<BodyRole> ClassifyByShape(const Skeleton& s) {
  const std::vector<Eigen::Vector3d> p = RestPositions(s);
  std::vector<BodyRole> best(s.num_joints(), BodyRole::kNone);
  double best_tall = 0;
  for (int axis : {1, 0, 2})
    for (double sign : {1.0, -1.0}) {
      Eigen::Vector3d up = Eigen::Vector3d::Zero();
      up[axis] = sign;
      double level = 0;
      std::vector<BodyRole> r = ClassifyByShapeAlong(s, p, up, &level);
      if (FindRole(r, BodyRole::kPelvis) < 0 || level >= 0.1) continue;
      double lo = 1e300, hi = -1e300;
      for (int j = 0; j < s.num_joints(); ++j)
        if (r[j] == BodyRole::kHead || r[j] == BodyRole::kFootL || r[j] == BodyRole::kFootR)
          lo = std::min(lo, p[j].dot(up)), hi = std::max(hi, p[j].dot(up));
      const double tall = hi - lo;
      if (best_tall == 0 ? tall > 0 : tall > 1.25 * best_tall) best = std::move(r), best_tall = tall;
    }
  return best;
}

}  // namespace

std::vector<BodyRole> ClassifyChains(const Skeleton& skeleton, std::vector<BodyRole> roles);

const char* BodyRoleName(BodyRole role) {
  switch (role) {
    case BodyRole::kNone:
      return "";
    case BodyRole::kPelvis:
      return "pelvis";
    case BodyRole::kSpine:
      return "spine";
    case BodyRole::kChest:
      return "chest";
    case BodyRole::kNeck:
      return "neck";
    case BodyRole::kHead:
      return "head";
    case BodyRole::kClavicleL:
      return "clavicle_l";
    case BodyRole::kUpperArmL:
      return "shoulder_l";
    case BodyRole::kForearmL:
      return "elbow_l";
    case BodyRole::kHandL:
      return "wrist_l";
    case BodyRole::kThighL:
      return "hip_l";
    case BodyRole::kShinL:
      return "knee_l";
    case BodyRole::kFootL:
      return "ankle_l";
    case BodyRole::kToeL:
      return "toe_l";
    case BodyRole::kClavicleR:
      return "clavicle_r";
    case BodyRole::kUpperArmR:
      return "shoulder_r";
    case BodyRole::kForearmR:
      return "elbow_r";
    case BodyRole::kHandR:
      return "wrist_r";
    case BodyRole::kThighR:
      return "hip_r";
    case BodyRole::kShinR:
      return "knee_r";
    case BodyRole::kFootR:
      return "ankle_r";
    case BodyRole::kToeR:
      return "toe_r";
  }
  return "";
}

int FindRole(const std::vector<BodyRole>& roles, BodyRole role) {
  for (size_t j = 0; j < roles.size(); ++j)
    if (roles[j] == role) return static_cast<int>(j);
  return -1;
}

std::vector<BodyRole> ClassifyJoints(const Skeleton& skeleton) {
  const int n = skeleton.num_joints();
  std::vector<NameParts> parts(n);
  for (int j = 0; j < n; ++j) parts[j] = Parse(skeleton.joints[j].name);
  std::vector<BodyRole> roles(n, BodyRole::kNone);

  // Best joint for a list of words (earlier word wins, then lower index).
  auto pick = [&](Side side, const std::vector<std::string>& words) {
    for (const std::string& w : words)
      for (int j = 0; j < n; ++j)
        if (roles[j] == BodyRole::kNone && parts[j].side == side && parts[j].base == w && !PassThrough(skeleton, j))
          return j;
    return -1;
  };
  auto assign = [&](int j, BodyRole role) {
    if (j >= 0) roles[j] = role;
  };
  assign(pick(Side::kNone, {"hips", "pelvis", "hip", "root"}), BodyRole::kPelvis);
  assign(pick(Side::kNone, {"head"}), BodyRole::kHead);
  for (Side side : {Side::kLeft, Side::kRight}) {
    const bool left = side == Side::kLeft;
    const bool has_arm_word = pick(side, {"arm", "uparm", "upperarm", "humerus"}) >= 0;
    assign(pick(side, has_arm_word ? std::vector<std::string>{"collar", "clavicle", "shoulder"}
                                   : std::vector<std::string>{"collar", "clavicle"}),
           left ? BodyRole::kClavicleL : BodyRole::kClavicleR);
    assign(pick(side, {"upperarm", "uparm", "arm", "humerus", "shoulder"}),
           left ? BodyRole::kUpperArmL : BodyRole::kUpperArmR);
    assign(pick(side, {"forearm", "lowerarm", "elbow", "radius"}), left ? BodyRole::kForearmL : BodyRole::kForearmR);
    assign(pick(side, {"wrist", "hand"}), left ? BodyRole::kHandL : BodyRole::kHandR);
    assign(pick(side, {"upleg", "upperleg", "thigh", "femur", "hip"}), left ? BodyRole::kThighL : BodyRole::kThighR);
    assign(pick(side, {"leg", "lowerleg", "shin", "calf", "tibia", "knee"}),
           left ? BodyRole::kShinL : BodyRole::kShinR);
    assign(pick(side, {"foot", "ankle"}), left ? BodyRole::kFootL : BodyRole::kFootR);
    assign(pick(side, {"toebase", "toe", "toes", "ball"}), left ? BodyRole::kToeL : BodyRole::kToeR);
  }
  // Drop limb parts that are not below the pelvis (a stray "hand" prop) and
  // chains out of order (a foot that is no descendant of its shin, ...).
  const int pelvis = FindRole(roles, BodyRole::kPelvis);
  auto chain = [&](std::vector<BodyRole> order) {
    int above = pelvis;
    for (BodyRole r : order) {
      const int j = FindRole(roles, r);
      if (j < 0) continue;
      if (above >= 0 && !IsAncestor(skeleton, above, j)) {
        roles[j] = BodyRole::kNone;
        continue;
      }
      above = j;
    }
  };
  chain({BodyRole::kClavicleL, BodyRole::kUpperArmL, BodyRole::kForearmL, BodyRole::kHandL});
  chain({BodyRole::kClavicleR, BodyRole::kUpperArmR, BodyRole::kForearmR, BodyRole::kHandR});
  chain({BodyRole::kThighL, BodyRole::kShinL, BodyRole::kFootL, BodyRole::kToeL});
  chain({BodyRole::kThighR, BodyRole::kShinR, BodyRole::kFootR, BodyRole::kToeR});

  bool legs = true;
  for (BodyRole r :
       {BodyRole::kThighL, BodyRole::kShinL, BodyRole::kFootL, BodyRole::kThighR, BodyRole::kShinR, BodyRole::kFootR})
    legs = legs && FindRole(roles, r) >= 0;
  if (pelvis < 0 || !legs) {
    std::vector<BodyRole> shape = ClassifyByShape(skeleton);
    if (FindRole(shape, BodyRole::kPelvis) >= 0) roles = shape;
  }
  return ClassifyChains(skeleton, std::move(roles));
}

std::vector<BodyRole> ClassifyChains(const Skeleton& skeleton, std::vector<BodyRole> roles) {
  const int pelvis = FindRole(roles, BodyRole::kPelvis);
  // Spine and neck by structure.
  const int head = FindRole(roles, BodyRole::kHead);
  const int arm_l = FindRole(roles, BodyRole::kUpperArmL), arm_r = FindRole(roles, BodyRole::kUpperArmR);
  if (pelvis >= 0 && head >= 0 && IsAncestor(skeleton, pelvis, head)) {
    int chest = CommonAncestor(skeleton, {head, arm_l, arm_r});
    if (chest == head || chest < 0 || !IsAncestor(skeleton, pelvis, chest)) chest = -1;
    if (chest >= 0 && chest != pelvis) {
      for (int j : BetweenMoving(skeleton, pelvis, chest))
        if (roles[j] == BodyRole::kNone) roles[j] = BodyRole::kSpine;
      roles[chest] = BodyRole::kChest;
      for (int j : BetweenMoving(skeleton, chest, head))
        if (roles[j] == BodyRole::kNone) roles[j] = BodyRole::kNeck;
    } else {
      for (int j : BetweenMoving(skeleton, pelvis, head))
        if (roles[j] == BodyRole::kNone) roles[j] = BodyRole::kSpine;
    }
  }
  return roles;
}

Eigen::Quaterniond UprightRotation(const Skeleton& skeleton, const std::vector<BodyRole>& roles) {
  const std::vector<Eigen::Vector3d> p = RestPositions(skeleton);
  const int pelvis = FindRole(roles, BodyRole::kPelvis);
  if (pelvis < 0) return Eigen::Quaterniond::Identity();
  Eigen::Vector3d up = Eigen::Vector3d::Zero();
  for (BodyRole top : {BodyRole::kHead, BodyRole::kChest}) {
    const int j = FindRole(roles, top);
    if (j >= 0 && (p[j] - p[pelvis]).norm() > 1e-6) {
      up = p[j] - p[pelvis];
      break;
    }
  }
  if (up.norm() == 0) {
    const int fl = FindRole(roles, BodyRole::kFootL), fr = FindRole(roles, BodyRole::kFootR);
    if (fl >= 0 && fr >= 0) up = p[pelvis] - 0.5 * (p[fl] + p[fr]);
  }
  if (up.norm() < 1e-6) return Eigen::Quaterniond::Identity();
  int axis = 0;
  for (int a = 1; a < 3; ++a)
    if (std::abs(up[a]) > std::abs(up[axis])) axis = a;
  if (axis == 1 && up.y() > 0) return Eigen::Quaterniond::Identity();
  if (axis == 1) return Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ()));  // upside down
  Eigen::Vector3d from = Eigen::Vector3d::Zero();
  from[axis] = up[axis] > 0 ? 1 : -1;
  return Eigen::Quaterniond::FromTwoVectors(from, Eigen::Vector3d::UnitY());  // a quarter turn
}

Status MapJoints(const Skeleton& source, const Skeleton& target,
                 const std::vector<std::pair<std::string, std::string>>& overrides,
                 std::vector<int>* source_of_target) {
  const int nt = target.num_joints(), ns = source.num_joints();
  std::vector<int> map(nt, -1);
  std::vector<bool> used(ns, false);
  std::vector<bool> fixed(nt, false);
  for (const auto& [t_name, s_name] : overrides) {
    const int t = target.FindJoint(t_name);
    if (t < 0) return Status::Error("joint map: override names target joint '" + t_name + "', which the target lacks");
    fixed[t] = true;
    if (s_name.empty()) continue;
    const int s = source.FindJoint(s_name);
    if (s < 0) return Status::Error("joint map: override names source joint '" + s_name + "', which the source lacks");
    if (used[s]) return Status::Error("joint map: source joint '" + s_name + "' is mapped twice");
    map[t] = s;
    used[s] = true;
  }
  auto take = [&](int t, int s) {
    if (t < 0 || s < 0 || fixed[t] || map[t] >= 0 || used[s]) return;
    map[t] = s;
    used[s] = true;
  };
  // The same rig: identical names map one to one before anything else.
  std::map<std::string, int> source_by_name;
  for (int s = 0; s < ns; ++s) source_by_name[source.joints[s].name] = s;
  int same = 0;
  for (int t = 0; t < nt; ++t) same += source_by_name.count(target.joints[t].name) > 0;
  if (same == nt && nt == ns)
    for (int t = 0; t < nt; ++t) take(t, source_by_name[target.joints[t].name]);

  const std::vector<BodyRole> rs = ClassifyJoints(source), rt = ClassifyJoints(target);
  for (int t = 0; t < nt; ++t) {
    if (rt[t] == BodyRole::kNone || rt[t] == BodyRole::kSpine || rt[t] == BodyRole::kNeck) continue;
    take(t, FindRole(rs, rt[t]));
  }
  for (BodyRole chain_role : {BodyRole::kSpine, BodyRole::kNeck}) {
    std::vector<int> cs, ct;
    for (int s = 0; s < ns; ++s)
      if (rs[s] == chain_role) cs.push_back(s);
    for (int t = 0; t < nt; ++t)
      if (rt[t] == chain_role) ct.push_back(t);
    if (cs.empty() || ct.empty()) continue;
    const size_t m = cs.size(), k = ct.size();
    for (size_t i = 0; i < k && i < m; ++i) {
      // first->first, last->last, the rest spread evenly; never two targets on one source.
      const size_t si = k == 1 ? 0 : (i * (m - 1) + (k - 1) / 2) / (k - 1);
      take(ct[i], cs[std::min(si, m - 1)]);
    }
  }
  std::map<std::string, int> by_key;
  for (int s = ns - 1; s >= 0; --s) by_key[JointNameKey(source.joints[s].name)] = s;
  for (int t = 0; t < nt; ++t) {
    if (map[t] >= 0 || fixed[t]) continue;
    auto it = by_key.find(JointNameKey(target.joints[t].name));
    if (it != by_key.end()) take(t, it->second);
  }
  const int pelvis = FindRole(rt, BodyRole::kPelvis);
  std::string missing;
  for (BodyRole role : {BodyRole::kPelvis, BodyRole::kThighL, BodyRole::kShinL, BodyRole::kFootL, BodyRole::kThighR,
                        BodyRole::kShinR, BodyRole::kFootR})
    if (FindRole(rt, role) < 0) missing += std::string(missing.empty() ? "" : ", ") + BodyRoleName(role);
  if (!missing.empty())
    return Status::Error("joint map: no humanoid chain found in the target (no " + missing +
                         " by name or by shape): it needs a pelvis and two legs");
  const int anchor = pelvis >= 0 ? pelvis : 0;
  if (nt == 0 || map[anchor] < 0)
    return Status::Error("joint map: no source joint matches the target's pelvis '" +
                         (nt ? target.joints[anchor].name : std::string()) + "' (not a humanoid rig?)");
  *source_of_target = std::move(map);
  return Status::Ok();
}

}  // namespace mocap
