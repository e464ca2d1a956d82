#include "retarget/retarget.h"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>

#include "data/kinematics.h"
#include "data/rotation.h"
#include "data/two_bone_ik.h"
#include "retarget/joint_mapping.h"

namespace mocap {
namespace {

using Vec3 = Eigen::Vector3d;
using Quat = Eigen::Quaterniond;

bool IsAncestor(const Skeleton& s, int ancestor, int joint) {
  for (int j = joint; j >= 0; j = s.joints[j].parent)
    if (j == ancestor) return true;
  return false;
}

// The leg of one side: hip (thigh), knee (shin), ankle (foot) joints and the
// points of the foot (the ankle and every joint below it), and the sole points
// the caller gave (RetargetOptions::target_soles) on those joints.
struct Leg {
  int thigh = -1, shin = -1, foot = -1;
  std::vector<int> points;
  std::vector<std::pair<int, Eigen::Vector3d>> soles;  // index into points, offset in that joint's frame (m)
  bool ok() const { return thigh >= 0 && shin >= 0 && foot >= 0; }
};

// Attaches the sole points that lie on a joint of the leg's foot.
void AttachSoles(const Skeleton& s, const std::vector<RetargetOptions::SolePoint>& soles, Leg* leg) {
  for (const RetargetOptions::SolePoint& sole : soles) {
    const int j = s.FindJoint(sole.joint);
    const auto it = std::find(leg->points.begin(), leg->points.end(), j);
    if (j >= 0 && it != leg->points.end())
      leg->soles.emplace_back(static_cast<int>(it - leg->points.begin()), sole.in_joint);
  }
}

Leg FindLeg(const Skeleton& s, const std::vector<BodyRole>& roles, bool left) {
  Leg leg;
  leg.thigh = FindRole(roles, left ? BodyRole::kThighL : BodyRole::kThighR);
  leg.shin = FindRole(roles, left ? BodyRole::kShinL : BodyRole::kShinR);
  leg.foot = FindRole(roles, left ? BodyRole::kFootL : BodyRole::kFootR);
  if (leg.foot >= 0)
    for (int j = leg.foot; j < s.num_joints(); ++j)
      if (IsAncestor(s, leg.foot, j)) leg.points.push_back(j);
  return leg;
}

double LegLength(const std::vector<Rigid3d>& rest, const Leg& leg) {
  return (rest[leg.shin].translation - rest[leg.thigh].translation).norm() +
         (rest[leg.foot].translation - rest[leg.shin].translation).norm();
}

double MinY(const std::vector<Rigid3d>& rest) {
  double lo = 1e300;
  for (const Rigid3d& r : rest) lo = std::min(lo, r.translation.y());
  return lo;
}

// Rotation R minimising sum |R a_i - b_i|^2 over unit directions (Kabsch).
Quat BestRotation(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < a.size(); ++i) h += a[i].normalized() * b[i].normalized().transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  if ((svd.matrixV() * svd.matrixU().transpose()).determinant() < 0) d(2, 2) = -1;
  return Quat(Eigen::Matrix3d(svd.matrixV() * d * svd.matrixU().transpose())).normalized();
}

// Nearest mapped descendants of j (one per branch), each mapped below m[j] in the source.
std::vector<int> MappedBranches(const Skeleton& target, const Skeleton& source, const std::vector<int>& m, int j) {
  std::vector<int> out, stack = target.Children(j);
  while (!stack.empty()) {
    const int k = stack.back();
    stack.pop_back();
    if (m[k] >= 0) {
      if (IsAncestor(source, m[j], m[k]) && m[k] != m[j]) out.push_back(k);
      continue;
    }
    for (int c : target.Children(k)) stack.push_back(c);
  }
  return out;
}

double Smooth(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3 - 2 * x);
}

void FkFrame(const Skeleton& s, const Motion& motion, int f, std::vector<Rigid3d>* world) {
  ForwardKinematics(s, motion, f, world);
}

}  // namespace

bool RetargetOptions::IsValid(std::string* error) const {
  std::string why;
  if (!ground.IsValid(&why)) {
    if (error) *error = "ground: " + why;
    return false;
  }
  if (!source_ground.IsValid(&why)) {
    if (error) *error = "source_ground: " + why;
    return false;
  }
  if (!contacts.IsValid(&why)) {
    if (error) *error = "contacts: " + why;
    return false;
  }
  if (blend_frames < 0 || blend_frames > 1000) {
    if (error) *error = "blend_frames must be in [0, 1000]";
    return false;
  }
  if (!std::isnan(target_floor_height) && !(std::abs(target_floor_height) < 1e3)) {
    if (error) *error = "target_floor_height must be NaN (unknown) or finite, |h| < 1000 m";
    return false;
  }
  if (!std::isfinite(horizontal_scale) || !std::isfinite(vertical_scale) || horizontal_scale > 1e3 ||
      vertical_scale > 1e3) {
    if (error) *error = "root scales must be finite and <= 1000 (<= 0: automatic)";
    return false;
  }
  return true;
}

bool TargetSolesFromMeshes(const Skeleton& rig, const std::vector<SkinnedMesh>& meshes, double* floor_height,
                           std::vector<RetargetOptions::SolePoint>* soles) {
  const std::vector<BodyRole> roles = ClassifyJoints(rig);
  const Quat upright = UprightRotation(rig, roles);
  const int n = rig.num_joints();
  std::vector<char> in_foot(n, 0);
  for (int j = 0; j < n; ++j) {
    const int p = rig.joints[j].parent;
    in_foot[j] = roles[j] == BodyRole::kFootL || roles[j] == BodyRole::kFootR || (p >= 0 && in_foot[p]);
  }
  std::vector<Rigid3d> rest;
  RestPose(rig, &rest);
  struct Candidate {
    Vec3 upright;  // rest position, upright frame
    Vec3 world;    // rest position, the rig's own frame
    int joint;     // carries most of it
  };
  std::vector<Candidate> feet;
  for (const SkinnedMesh& mesh : meshes) {
    if (static_cast<int>(mesh.inverse_bind.size()) != n) continue;
    for (int v = 0; v < mesh.num_vertices(); ++v) {
      double carried = 0, most = -1;
      int joint = -1;
      Eigen::Vector4d p = Eigen::Vector4d::Zero();
      for (int k = 0; k < 4; ++k) {
        const int j = mesh.joints[v][k];
        const double w = mesh.weights[v][k];
        if (j >= n || !(w > 0)) continue;
        if (in_foot[j]) carried += w;
        if (in_foot[j] && w > most) most = w, joint = j;
        p += w * (rest[j].Matrix() * mesh.inverse_bind[j] * mesh.positions[v].cast<double>().homogeneous());
      }
      if (carried < 0.5 || joint < 0 || !p.allFinite()) continue;
      feet.push_back({upright * Vec3(p.head<3>()), Vec3(p.head<3>()), joint});
    }
  }
  if (feet.empty()) return false;
  // Any part of the foot can meet the floor (the toes' top edge when they bend
  // at toe-off): the whole foot, thinned to the lowest vertex per cell of an
  // 8 x 8 x 8 grid over its extent.
  double lowest = feet[0].upright.y();
  Vec3 lo = feet[0].upright, hi = feet[0].upright;
  for (const Candidate& c : feet) {
    lowest = std::min(lowest, c.upright.y());
    lo = lo.cwiseMin(c.upright);
    hi = hi.cwiseMax(c.upright);
  }
  constexpr int kCells = 8;
  std::map<int, const Candidate*> cell_lowest;
  const Vec3 size = (hi - lo).cwiseMax(Vec3::Constant(1e-9));
  for (const Candidate& c : feet) {
    int cell = 0;
    for (int axis = 0; axis < 3; ++axis)
      cell = cell * kCells + std::min(kCells - 1, static_cast<int>(kCells * (c.upright[axis] - lo[axis]) / size[axis]));
    const Candidate*& best = cell_lowest[cell];
    if (best == nullptr || c.upright.y() < best->upright.y()) best = &c;
  }
  soles->clear();
  for (const auto& [cell, c] : cell_lowest)
    soles->push_back({rig.joints[c->joint].name, rest[c->joint].Inverse() * c->world});
  *floor_height = lowest;
  return true;
}

std::string RetargetSummary::OneLine() const {
  char buf[320];
  std::snprintf(buf, sizeof(buf),
                "retarget: %d joints mapped, root scale %.3f/%.3f, %zu contacts, skate mean %.2f max %.2f mm, "
                "penetration %.2f mm, deviation outside IK %.3f deg, root speed ratio %.3f",
                num_mapped, horizontal_scale, vertical_scale, contacts.size(), mean_skate_mm, max_skate_mm,
                max_penetration_mm, max_deviation_outside_ik_deg, root_speed_ratio);
  return buf;
}

Status RetargetMotion(const Skeleton& source, const Motion& source_motion, const Skeleton& target_rig,
                      const RetargetOptions& options, Motion* target_motion, RetargetSummary* summary) {
  std::string why;
  if (!options.IsValid(&why)) return Status::Error("retarget: options: " + why);
  if (Status s = source.Validate(); !s.ok()) return Status::Error("retarget: source skeleton: " + s.message());
  if (Status s = target_rig.Validate(); !s.ok()) return Status::Error("retarget: target skeleton: " + s.message());
  // Stand the target upright: its roots turned, everything below follows.
  Skeleton target = target_rig;
  const Quat upright = UprightRotation(target, ClassifyJoints(target));
  for (Joint& j : target.joints)
    if (j.parent < 0) {
      j.rest_rotation = (upright * j.rest_rotation).normalized();
      j.rest_translation = upright * j.rest_translation;
      // A known floor (the skin's soles) becomes y = 0 of the rest pose.
      if (!std::isnan(options.target_floor_height)) j.rest_translation.y() -= options.target_floor_height;
    }
  if (Status s = source_motion.Validate(source); !s.ok())
    return Status::Error("retarget: source motion: " + s.message());
  if (source_motion.num_frames < 1) return Status::Error("retarget: source motion has no frames");

  std::vector<int> m;
  MOCAP_RETURN_IF_ERROR(MapJoints(source, target, options.joint_map, &m));
  const std::vector<BodyRole> rs = ClassifyJoints(source), rt = ClassifyJoints(target);
  const int nt = target.num_joints(), ns = source.num_joints();
  const int frames = source_motion.num_frames;
  std::vector<Rigid3d> src_rest, tgt_rest;
  RestPose(source, &src_rest);
  RestPose(target, &tgt_rest);

  Leg tgt_leg[2] = {FindLeg(target, rt, true), FindLeg(target, rt, false)};
  for (Leg& leg : tgt_leg) AttachSoles(target, options.target_soles, &leg);
  Leg src_leg[2];
  for (int side = 0; side < 2; ++side) {
    const Leg& t = tgt_leg[side];
    if (!t.ok() || m[t.thigh] < 0 || m[t.shin] < 0 || m[t.foot] < 0) continue;
    src_leg[side].thigh = m[t.thigh];
    src_leg[side].shin = m[t.shin];
    src_leg[side].foot = m[t.foot];
    for (int j = src_leg[side].foot; j < ns; ++j)
      if (IsAncestor(source, src_leg[side].foot, j)) src_leg[side].points.push_back(j);
  }
  const bool legs_ok = src_leg[0].ok() && src_leg[1].ok();

  // Facing: turn the target about world Y so its left-right line at rest
  // (thighs, else upper arms) lies along the source's.
  Quat yaw = Quat::Identity();
  Vec3 src_left = Vec3::UnitX();
  for (auto [l_role, r_role] :
       {std::pair{BodyRole::kThighL, BodyRole::kThighR}, std::pair{BodyRole::kUpperArmL, BodyRole::kUpperArmR}}) {
    const int l = FindRole(rt, l_role), r = FindRole(rt, r_role);
    if (l < 0 || r < 0 || m[l] < 0 || m[r] < 0) continue;
    Vec3 dt = tgt_rest[l].translation - tgt_rest[r].translation,
         ds = src_rest[m[l]].translation - src_rest[m[r]].translation;
    dt.y() = 0;
    ds.y() = 0;
    if (dt.norm() < 1e-9 || ds.norm() < 1e-9) continue;
    yaw = Quat(Eigen::AngleAxisd(std::atan2(dt.cross(ds).y(), dt.dot(ds)), Vec3::UnitY()));
    src_left = ds.normalized();
    break;
  }
  const Vec3 src_forward = src_left.cross(Vec3::UnitY()).normalized();

  // Rest alignment: goal[j] = C_j * Y * q_tgt_rest_world(j), C_j taking the
  // target's rest bones (to the nearest mapped descendants) onto the source's.
  std::vector<Quat> goal(nt, Quat::Identity());
  for (int j = 0; j < nt; ++j) {
    if (m[j] < 0) continue;
    std::vector<Vec3> a, b;
    for (int k : MappedBranches(target, source, m, j)) {
      const Vec3 dt = yaw * (tgt_rest[k].translation - tgt_rest[j].translation);
      const Vec3 ds = src_rest[m[k]].translation - src_rest[m[j]].translation;
      if (dt.norm() > 1e-6 && ds.norm() > 1e-6) a.push_back(dt), b.push_back(ds);
    }
    Quat c = Quat::Identity();
    if (a.size() == 1)
      c = Quat::FromTwoVectors(a[0], b[0]);
    else if (a.size() >= 2)
      c = BestRotation(a, b);
    goal[j] = (c * yaw * tgt_rest[j].rotation).normalized();
  }

  // Foot contacts on the source, and the ankle heights that tie the two rigs to
  // the floor: a_s, the source ankle's floor level (its height during
  // contacts); a_t, the target ankle's height at rest when the target stands on
  // y = 0 (else V * a_s). The pelvis is placed at a_t + V * (h_s - a_s) and
  // the locked ankles at a_t + V * (source ankle height - a_s).
  std::vector<std::vector<Rigid3d>> src_world(frames);
  for (int f = 0; f < frames; ++f) FkFrame(source, source_motion, f, &src_world[f]);
  const bool do_ik = options.foot_ik && legs_ok;
  FootContactTrack track[2];
  double a_s = 0, a_t = 0, floor_clear = 0;
  bool target_on_floor = false;
  if (do_ik) {
    double lowest_rest = 1e300;
    for (int side = 0; side < 2; ++side) {
      std::vector<std::vector<Vec3>> pts(frames);
      // Heel (the ankle) and toe (its children); tips further out swing with the toes.
      std::vector<int> detect = {src_leg[side].foot};
      for (int c : source.Children(src_leg[side].foot)) detect.push_back(c);
      for (int f = 0; f < frames; ++f)
        for (int j : detect) pts[f].push_back(src_world[f][j].translation);
      MOCAP_RETURN_IF_ERROR(
          DetectFootContacts(options.source_ground, source_motion.frame_rate, pts, options.contacts, &track[side]));
      a_s += 0.5 * track[side].point_floor_levels[0];
      for (int j : tgt_leg[side].points) lowest_rest = std::min(lowest_rest, tgt_rest[j].translation.y());
      for (const auto& [i, o] : tgt_leg[side].soles)
        lowest_rest = std::min(lowest_rest, (tgt_rest[tgt_leg[side].points[i]] * o).y());
    }
    target_on_floor = !std::isnan(options.target_floor_height) || (lowest_rest > -1e-3 && lowest_rest < 0.25);
    floor_clear = target_on_floor ? std::max(0.0, lowest_rest) : 0.0;
  }

  // Root scaling.
  const int tp = std::max(0, FindRole(rt, BodyRole::kPelvis));
  const int sp = m[tp];
  double h_scale = options.horizontal_scale, v_scale = options.vertical_scale;
  if (h_scale <= 0) {
    double ls = 0, lt = 0;
    for (int side = 0; side < 2; ++side)
      if (src_leg[side].ok()) ls += LegLength(src_rest, src_leg[side]), lt += LegLength(tgt_rest, tgt_leg[side]);
    h_scale = ls > 1e-9 && lt > 1e-9 ? lt / ls : 1.0;
  }
  if (v_scale <= 0) {
    // Pelvis heights above the ankles at rest, plus the ankles' heights.
    double hs = 0, ht = 0;
    if (legs_ok) {
      for (int side = 0; side < 2; ++side) {
        // Standing height of the pelvis above the ankles: its rest offset above
        // the hip plus the straightened leg (rest legs need not be vertical:
        // CMU's splay out and forward).
        hs += 0.5 * (src_rest[sp].translation.y() - src_rest[src_leg[side].thigh].translation.y() +
                     LegLength(src_rest, src_leg[side]));
        ht += 0.5 * (tgt_rest[tp].translation.y() - tgt_rest[tgt_leg[side].thigh].translation.y() +
                     LegLength(tgt_rest, tgt_leg[side]));
      }
      if (do_ik && target_on_floor)
        hs += a_s, ht += 0.5 * (tgt_rest[tgt_leg[0].foot].translation.y() + tgt_rest[tgt_leg[1].foot].translation.y());
    } else {
      hs = src_rest[sp].translation.y() - MinY(src_rest);
      ht = tgt_rest[tp].translation.y() - MinY(tgt_rest);
    }
    v_scale = hs > 1e-9 && ht > 1e-9 ? ht / hs : h_scale;
  }
  if (do_ik)
    a_t = target_on_floor
              ? 0.5 * (tgt_rest[tgt_leg[0].foot].translation.y() + tgt_rest[tgt_leg[1].foot].translation.y())
              : v_scale * a_s;

  // Pass 1: rotations in the common world frame + the scaled pelvis path.
  Motion out;
  out.InitRest(target, frames, source_motion.frame_rate);
  std::vector<Rigid3d> tw;
  std::vector<Quat> world(nt);
  Vec3 foot0 = Vec3::Zero();
  for (int f = 0; f < frames; ++f) {
    for (int j = 0; j < nt; ++j) {
      const Joint& joint = target.joints[j];
      const Quat parent = joint.parent < 0 ? Quat::Identity() : world[joint.parent];
      Quat local = joint.rest_rotation;
      if (m[j] >= 0 && joint.type != JointType::kFixed) {
        const Quat delta = src_world[f][m[j]].rotation * src_rest[m[j]].rotation.conjugate();
        local = (parent.conjugate() * (delta * goal[j])).normalized();
      }
      local = Canonical(local);
      world[j] = (parent * local).normalized();
      out.rotation(f, j) = local;
    }
    const Vec3 ps = src_world[f][sp].translation;
    const Vec3 fs = options.source_ground.Project(ps);
    const double hs = options.source_ground.HeightAbove(ps);
    if (f == 0) foot0 = fs;
    const Vec3 ft = options.ground.Project(foot0 + h_scale * (fs - foot0));
    const Vec3 pt = ft + (a_t + v_scale * (hs - a_s)) * options.ground.Up(ft);
    FkFrame(target, out, f, &tw);
    out.translation(f, 0) += pt - tw[tp].translation;
  }

  // Pass 2: foot locking with two-bone IK.
  std::vector<std::vector<Rigid3d>> tgt_world(frames);
  for (int f = 0; f < frames; ++f) FkFrame(target, out, f, &tgt_world[f]);
  RetargetSummary sum;
  std::vector<ContactInterval> contacts[2];
  if (do_ik) {
    struct LegState {
      double l1 = 0, l2 = 0;
      std::vector<Vec3> lock_pos;
      std::vector<Quat> lock_rot;
      std::vector<std::vector<Quat>> lock_locals;  // local rotations of the joints below the foot at the lock
      std::vector<double> weight;
      std::vector<int> contact;
    } st[2];
    // Offsets of a leg's foot points in the foot's frame at frame f, and the
    // lowest of them above the floor with the ankle at `ankle`, oriented `q`.
    auto offsets_at = [&](int f, const Leg& tl) {
      const Rigid3d& foot = tgt_world[f][tl.foot];
      std::vector<Vec3> o;
      for (int j : tl.points) o.push_back(foot.rotation.conjugate() * (tgt_world[f][j].translation - foot.translation));
      for (const auto& [i, in_joint] : tl.soles)
        o.push_back(foot.rotation.conjugate() * (tgt_world[f][tl.points[i]] * in_joint - foot.translation));
      return o;
    };
    auto lowest_height = [&](const std::vector<Vec3>& offsets, const Vec3& ankle, const Quat& q) {
      double lo = 1e300;
      for (const Vec3& o : offsets) lo = std::min(lo, options.ground.HeightAbove(ankle + q * o));
      return lo;
    };
    for (int side = 0; side < 2; ++side) {
      const Leg& tl = tgt_leg[side];
      const Leg& sl = src_leg[side];
      LegState& s = st[side];
      // Two contacts closer than blend_frames are one stance (a foot takes no
      // step in a tenth of a second): one lock, rather than a hurried release
      // and re-lock of a standing foot.
      for (const ContactInterval& ci : track[side].contacts) {
        if (!contacts[side].empty() && ci.first - contacts[side].back().last <= options.blend_frames)
          contacts[side].back().last = ci.last;
        else
          contacts[side].push_back(ci);
      }
      s.l1 = (tgt_rest[tl.shin].translation - tgt_rest[tl.thigh].translation).norm();
      s.l2 = (tgt_rest[tl.foot].translation - tgt_rest[tl.shin].translation).norm();
      const int nc = static_cast<int>(contacts[side].size());
      for (int k = 0; k < nc; ++k) {
        // Lock: the transferred foot at the contact's stillest frame, its ankle
        // set to the source ankle's height (scaled), then raised until no
        // foot point is under the floor.
        const ContactInterval& ci = contacts[side][k];
        // The stillest frame of the contact.
        int r = ci.first;
        for (int f = ci.first; f <= ci.last; ++f)
          if (track[side].speed[f] < track[side].speed[r]) r = f;
        const Rigid3d& foot = tgt_world[r][tl.foot];
        const Vec3 src_ankle = src_world[r][sl.foot].translation;
        const Quat q = (Quat::FromTwoVectors(options.source_ground.Up(src_ankle), options.ground.Up(foot.translation)) *
                        foot.rotation)
                           .normalized();
        const double want = a_t + v_scale * (options.source_ground.HeightAbove(src_ankle) - a_s);
        // Position: the transferred ankle's mean over the contact, so the
        // source's own slide is split between the contact's two ends (the leg
        // takes up half of it each way, not all of it at toe-off).
        Vec3 p = Vec3::Zero();
        for (int f = ci.first; f <= ci.last; ++f) p += tgt_world[f][tl.foot].translation;
        p /= ci.last - ci.first + 1;
        for (int iter = 0; iter < 3; ++iter) p += (want - options.ground.HeightAbove(p)) * options.ground.Up(p);
        for (int iter = 0; iter < 3; ++iter) {
          const double below = floor_clear - lowest_height(offsets_at(r, tl), p, q);
          if (below <= 0) break;
          p += below * options.ground.Up(p);
        }
        std::vector<Quat> locals;
        for (int j : tl.points) locals.push_back(out.rotation(r, j));
        s.lock_locals.push_back(locals);
        s.lock_pos.push_back(p);
        s.lock_rot.push_back(q);
      }
      // Weight of the lock of contact k at frame f: 1 inside, smooth ramps over
      // blend_frames outside, ending half-way to the neighbouring contact.
      s.weight.assign(frames, 0.0);
      s.contact.assign(frames, -1);
      for (int f = 0; f < frames; ++f) {
        for (int k = 0; k < nc; ++k) {
          const ContactInterval& ci = contacts[side][k];
          double wk = 0;
          if (f >= ci.first && f <= ci.last) {
            wk = 1;
          } else if (f < ci.first) {
            const int gap = k > 0 ? ci.first - contacts[side][k - 1].last : 1 << 20;
            const double span = std::min<double>(options.blend_frames, gap / 2.0);
            wk = span > 0 ? Smooth(1.0 - (ci.first - f) / (span + 1.0)) : 0.0;
          } else {
            const int gap = k + 1 < nc ? contacts[side][k + 1].first - ci.last : 1 << 20;
            const double span = std::min<double>(options.blend_frames, gap / 2.0);
            wk = span > 0 ? Smooth(1.0 - (f - ci.last) / (span + 1.0)) : 0.0;
          }
          if (wk > s.weight[f]) s.weight[f] = wk, s.contact[f] = k;
        }
      }
    }
    auto raw_goal = [&](int side, int f, Vec3* pos, Quat* rot, double* need) {
      const Leg& tl = tgt_leg[side];
      const LegState& s = st[side];
      const Rigid3d& fk = tgt_world[f][tl.foot];
      *pos = fk.translation;
      *rot = fk.rotation;
      const double w = s.weight[f];
      // The foot points as the output will pose them: the joints below the foot
      // with their local rotations blended towards the lock's.
      const int k = s.contact[f];
      std::vector<Rigid3d> rel(tl.points.size());
      std::vector<Vec3> offsets(tl.points.size(), Vec3::Zero());
      for (size_t i = 1; i < tl.points.size(); ++i) {
        const int j = tl.points[i];
        Quat local = out.rotation(f, j);
        if (k >= 0 && w > 0) local = Slerp(local, s.lock_locals[k][i], w);
        size_t pi = 0;
        for (size_t q = 0; q < i; ++q)
          if (tl.points[q] == target.joints[j].parent) pi = q;
        rel[i] = rel[pi] * Rigid3d(local, out.translation(f, j));
        offsets[i] = rel[i].translation;
      }
      for (const auto& [i, in_joint] : tl.soles) offsets.push_back(rel[i] * in_joint);
      if (k >= 0 && w > 0) {
        *pos = (1 - w) * fk.translation + w * s.lock_pos[k];
        *rot = Slerp(fk.rotation, s.lock_rot[k], w);
      }
      *need = 0;
      Vec3 lifted = *pos;
      for (int iter = 0; iter < 3; ++iter) {
        const double below = floor_clear - lowest_height(offsets, lifted, *rot);
        if (below <= 0) break;
        lifted += below * options.ground.Up(lifted);
        *need += below;
      }
    };
    // Goals of both feet at every frame. The lift that keeps a free foot off
    // the floor is spread over time (max filter, then a moving average over
    // blend_frames) so it does not switch on and off between two frames; it
    // fades with the lock's weight, as the lock itself is clear of the floor.
    std::vector<Vec3> goal_pos_all[2];
    std::vector<Quat> goal_rot_all[2];
    auto compute_goals = [&]() {
      const int r = std::max(1, options.blend_frames);
      for (int side = 0; side < 2; ++side) {
        goal_pos_all[side].resize(frames);
        goal_rot_all[side].resize(frames);
        std::vector<double> need(frames), wide(frames, 0.0);
        for (int f = 0; f < frames; ++f) raw_goal(side, f, &goal_pos_all[side][f], &goal_rot_all[side][f], &need[f]);
        for (int f = 0; f < frames; ++f)
          for (int g = std::max(0, f - r); g <= std::min(frames - 1, f + r); ++g) wide[f] = std::max(wide[f], need[g]);
        for (int f = 0; f < frames; ++f) {
          double total = 0;
          int count = 0;
          for (int g = std::max(0, f - r); g <= std::min(frames - 1, f + r); ++g) total += wide[g], ++count;
          const double lift = std::max(need[f], (1 - st[side].weight[f]) * total / count);
          goal_pos_all[side][f] += lift * options.ground.Up(goal_pos_all[side][f]);
        }
      }
    };
    // Lower the pelvis where a goal is out of the leg's reach, smoothed (max
    // filter, then a moving average over blend_frames) so it never pops.
    // The free part of a goal moves down with the pelvis and is then lifted
    // clear of the floor, so one lowering can call for more: repeat until the
    // goals are in reach.
    std::vector<double> total_drop(frames, 0.0);
    for (int pass = 0; pass < 6; ++pass) {
      compute_goals();
      std::vector<double> drop(frames, 0.0);
      for (int f = 0; f < frames; ++f) {
        for (int side = 0; side < 2; ++side) {
          const Vec3 g = goal_pos_all[side][f];
          const Vec3 hip = tgt_world[f][tgt_leg[side].thigh].translation;
          // As far as the transferred leg itself reached at this frame (never
          // further than the IK's own limit), and at least 99.5 % of the leg.
          const double length = st[side].l1 + st[side].l2;
          const double fk_reach = (tgt_world[f][tgt_leg[side].foot].translation - hip).norm();
          const double reach = std::max(0.995 * length, std::min(fk_reach, (1 - 2e-4) * length));
          const Vec3 v = g - hip;
          if (v.norm() <= reach) continue;
          const Vec3 up = options.ground.Up(hip);
          // |v + d up| = reach, smallest d > 0 (v.up < 0: the foot is below the hip).
          const double b = v.dot(up), disc = b * b - v.squaredNorm() + reach * reach;
          const double d = disc >= 0 ? -b - std::sqrt(disc) : -b;
          drop[f] = std::max(drop[f], std::max(0.0, d));
        }
      }
      const int radius = std::max(1, options.blend_frames * 3 / 4);  // the drop ramps over 1.5 blends
      std::vector<double> widened(frames, 0.0), smooth(frames, 0.0);
      for (int f = 0; f < frames; ++f)
        for (int g = std::max(0, f - radius); g <= std::min(frames - 1, f + radius); ++g)
          widened[f] = std::max(widened[f], drop[g]);
      for (int f = 0; f < frames; ++f) {
        double total = 0;
        int count = 0;
        for (int g = std::max(0, f - radius); g <= std::min(frames - 1, f + radius); ++g) total += widened[g], ++count;
        smooth[f] = total / count;
      }
      for (int f = 0; f < frames; ++f) {
        if (smooth[f] <= 0) continue;
        out.translation(f, 0) -= smooth[f] * options.ground.Up(tgt_world[f][tp].translation);
        total_drop[f] += smooth[f];
        FkFrame(target, out, f, &tgt_world[f]);
      }
      if (*std::max_element(drop.begin(), drop.end()) < 1e-5) break;
    }
    const std::vector<double>& smooth = total_drop;
    sum.max_pelvis_drop_mm = 1000 * *std::max_element(smooth.begin(), smooth.end());

    compute_goals();
    const Quat identity = Quat::Identity();
    for (int side = 0; side < 2; ++side) {
      const Leg& tl = tgt_leg[side];
      const LegState& s = st[side];
      const Quat thigh_to_src = goal[tl.thigh].conjugate();
      for (int f = 0; f < frames; ++f) {
        const std::vector<Rigid3d>& W = tgt_world[f];
        const Vec3 goal_pos = goal_pos_all[side][f];
        const Quat goal_rot = goal_rot_all[side][f];
        if (s.weight[f] <= 0 && (goal_pos - W[tl.foot].translation).norm() == 0.0) continue;  // FK as transferred

        const Vec3 hip = W[tl.thigh].translation, knee = W[tl.shin].translation, ankle = W[tl.foot].translation;
        // Knee direction from the source: the forward axis carried by the thigh,
        // plus the transferred knee's own offset from the hip-goal line.
        const Vec3 thigh_forward = W[tl.thigh].rotation * (thigh_to_src * src_forward);
        Vec3 axis = goal_pos - hip;
        if (axis.norm() > 1e-9) axis.normalize();
        Vec3 off = knee - hip;
        off -= axis * axis.dot(off);
        const Vec3 bend = thigh_forward + 2.0 * off / std::max(s.l1, 1e-9);
        const TwoBoneIkSolution<double> sol = SolveTwoBoneIk<double>(hip, s.l1, s.l2, goal_pos, bend, thigh_forward);
        Quat d_root, d_mid;
        TwoBoneIkRotations<double>(hip, knee, ankle, sol, &d_root, &d_mid);
        auto parent_world = [&](int j) {
          return target.joints[j].parent < 0 ? identity : W[target.joints[j].parent].rotation;
        };
        const Quat thigh_world = d_root * W[tl.thigh].rotation;
        out.rotation(f, tl.thigh) = Canonical((parent_world(tl.thigh).conjugate() * thigh_world).normalized());
        const Quat shin_parent = d_root * parent_world(tl.shin);
        const Quat shin_world = d_mid * d_root * W[tl.shin].rotation;
        out.rotation(f, tl.shin) = Canonical((shin_parent.conjugate() * shin_world).normalized());
        const Quat foot_parent = d_mid * d_root * parent_world(tl.foot);
        out.rotation(f, tl.foot) = Canonical((foot_parent.conjugate() * goal_rot).normalized());
        // The toes hold their lock pose too (the foot is one rigid piece on the floor).
        if (s.contact[f] >= 0 && s.weight[f] > 0)
          for (size_t i = 1; i < tl.points.size(); ++i)
            out.rotation(f, tl.points[i]) =
                Canonical(Slerp(out.rotation(f, tl.points[i]), s.lock_locals[s.contact[f]][i], s.weight[f]));
      }
    }
  }

  // Summary from the output's own FK.
  sum.upright_turn_deg = Eigen::AngleAxisd(upright).angle() * 180 / M_PI;
  sum.num_mapped = 0;
  for (int j = 0; j < nt; ++j) {
    sum.joint_map.emplace_back(target.joints[j].name, m[j] >= 0 ? source.joints[m[j]].name : std::string());
    sum.num_mapped += m[j] >= 0;
  }
  sum.horizontal_scale = h_scale;
  sum.vertical_scale = v_scale;
  std::vector<std::vector<Rigid3d>> final_world(frames);
  for (int f = 0; f < frames; ++f) FkFrame(target, out, f, &final_world[f]);
  double skate_total = 0;
  int skate_frames = 0;
  for (int side = 0; side < 2; ++side) {
    for (const ContactInterval& ci : contacts[side]) {
      RetargetSummary::Contact c;
      c.foot = side;
      c.first_frame = ci.first;
      c.last_frame = ci.last;
      const Vec3 p0 = final_world[ci.first][tgt_leg[side].foot].translation;
      for (int f = ci.first; f <= ci.last; ++f) {
        const double d = 1000 * (final_world[f][tgt_leg[side].foot].translation - p0).norm();
        c.skate_mm = std::max(c.skate_mm, d);
        skate_total += d;
        ++skate_frames;
      }
      sum.max_skate_mm = std::max(sum.max_skate_mm, c.skate_mm);
      sum.contacts.push_back(c);
    }
  }
  sum.mean_skate_mm = skate_frames ? skate_total / skate_frames : 0.0;
  std::vector<bool> in_leg(nt, false);
  for (int side = 0; side < 2; ++side)
    if (tgt_leg[side].thigh >= 0)
      for (int j = 0; j < nt; ++j) in_leg[j] = in_leg[j] || IsAncestor(target, tgt_leg[side].thigh, j);
  double src_path = 0, tgt_path = 0;
  for (int f = 0; f < frames; ++f) {
    for (int side = 0; side < 2; ++side) {
      for (int j : tgt_leg[side].points)
        sum.max_penetration_mm =
            std::max(sum.max_penetration_mm, -1000 * options.ground.HeightAbove(final_world[f][j].translation));
      for (const auto& [i, in_joint] : tgt_leg[side].soles)
        sum.max_penetration_mm =
            std::max(sum.max_penetration_mm,
                     -1000 * options.ground.HeightAbove(final_world[f][tgt_leg[side].points[i]] * in_joint));
    }
    for (int j = 0; j < nt; ++j) {
      if (m[j] < 0 || in_leg[j] || target.joints[j].type == JointType::kFixed) continue;
      const Quat dt = final_world[f][j].rotation * final_world[0][j].rotation.conjugate();
      const Quat ds = src_world[f][m[j]].rotation * src_world[0][m[j]].rotation.conjugate();
      sum.max_deviation_outside_ik_deg = std::max(sum.max_deviation_outside_ik_deg, AngleBetween(dt, ds) * 180 / M_PI);
    }
    if (f > 0) {
      Vec3 a = final_world[f][tp].translation - final_world[f - 1][tp].translation;
      Vec3 b = src_world[f][sp].translation - src_world[f - 1][sp].translation;
      a -= a.dot(Vec3::UnitY()) * Vec3::UnitY();
      b -= b.dot(Vec3::UnitY()) * Vec3::UnitY();
      tgt_path += a.norm();
      src_path += b.norm();
    }
  }
  sum.max_penetration_mm = std::max(0.0, sum.max_penetration_mm);
  sum.root_speed_ratio = src_path > 1e-12 ? tgt_path / src_path : 1.0;
  MOCAP_RETURN_IF_ERROR(out.Validate(target));
  *target_motion = std::move(out);
  if (summary) *summary = std::move(sum);
  return Status::Ok();
}

}  // namespace mocap
