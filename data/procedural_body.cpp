#include "data/procedural_body.h"

#include <algorithm>
#include <cmath>

#include "data/kinematics.h"
#include "data/model_files.h"

namespace mocap {

namespace {

// One capsule from `a` to `b` (rest, bind space) of `radius`, skinned to
// `joint`; within options.blend of either end its weights ramp to 50/50 with
// `child` (at b) or `grandparent` (at a); -1: no ramp at that end.
void AddCapsule(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double radius, int joint, int child,
                int grandparent, const ProceduralBodyOptions& options, SkinnedMesh* out) {
  SkinnedMesh& mesh = *out;
  const double length = (b - a).norm();
  if (length < options.min_bone_length || length == 0) return;
  const int seg = options.segments, rings = options.rings;
  const Eigen::Vector3d axis = (b - a) / length;
  // Any unit vector perpendicular to the axis, then the third of a right-handed frame.
  const Eigen::Vector3d helper = std::abs(axis.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d e1 = axis.cross(helper).normalized(), e2 = axis.cross(e1);
  const double ramp = options.blend * length;

  // Rows of rings from the near pole (a - r axis) to the far pole (b + r axis):
  // cap rings around a, then cap rings around b. `t` is the position along the bone.
  struct Row {
    double along;
    double ring_radius;
    double normal_axial;
  };
  std::vector<Row> rows;
  for (int i = 0; i <= rings; ++i) {                                       // near cap: i = 0 is the pole
    const double phi = M_PI / 2 * (1.0 - static_cast<double>(i) / rings);  // pi/2 at the pole, 0 at the equator
    rows.push_back({-radius * std::sin(phi), radius * std::cos(phi), -std::sin(phi)});
  }
  for (int i = 0; i <= rings; ++i) {
    const double phi = M_PI / 2 * static_cast<double>(i) / rings;
    rows.push_back({length + radius * std::sin(phi), radius * std::cos(phi), std::sin(phi)});
  }
  const uint32_t first = static_cast<uint32_t>(mesh.positions.size());
  for (const Row& row : rows) {
    // Weights: 1 on `joint` in the middle, ramping to 0.5 at either end.
    const double t = std::clamp(row.along, 0.0, length);
    std::array<uint16_t, 4> joints{static_cast<uint16_t>(joint), 0, 0, 0};
    std::array<float, 4> weights{1, 0, 0, 0};
    if (ramp > 0 && child >= 0 && t > length - ramp) {
      const float w = static_cast<float>(0.5 * (t - (length - ramp)) / ramp);
      joints[1] = static_cast<uint16_t>(child);
      weights = {1 - w, w, 0, 0};
    } else if (ramp > 0 && t < ramp && grandparent >= 0) {
      const float w = static_cast<float>(0.5 * (ramp - t) / ramp);
      joints[1] = static_cast<uint16_t>(grandparent);
      weights = {1 - w, w, 0, 0};
    }
    for (int s = 0; s < seg; ++s) {
      const double theta = 2 * M_PI * s / seg;
      const Eigen::Vector3d radial = std::cos(theta) * e1 + std::sin(theta) * e2;
      const double radial_part = std::sqrt(std::max(0.0, 1 - row.normal_axial * row.normal_axial));
      const Eigen::Vector3d normal = radial_part * radial + row.normal_axial * axis;
      const Eigen::Vector3d p = a + row.along * axis + row.ring_radius * radial;
      mesh.positions.push_back(p.cast<float>());
      mesh.normals.push_back(normal.normalized().cast<float>());
      mesh.joints.push_back(joints);
      mesh.weights.push_back(weights);
    }
  }
  // Quads between consecutive rows, wound counter-clockwise seen from outside
  // (rows advance along +axis, segments turn from e1 to e2 = right-handed about the axis).
  const int num_rows = static_cast<int>(rows.size());
  for (int r = 0; r + 1 < num_rows; ++r) {
    for (int s = 0; s < seg; ++s) {
      const uint32_t i00 = first + r * seg + s, i01 = first + r * seg + (s + 1) % seg;
      const uint32_t i10 = first + (r + 1) * seg + s, i11 = first + (r + 1) * seg + (s + 1) % seg;
      // A pole row is one point repeated: skip the triangle that would collapse there.
      if (rows[r].ring_radius > 1e-9 * radius) mesh.indices.insert(mesh.indices.end(), {i00, i01, i11});
      if (rows[r + 1].ring_radius > 1e-9 * radius) mesh.indices.insert(mesh.indices.end(), {i00, i11, i10});
    }
  }
}

// A 1.75 m adult's radius for the capsules starting at each part's joint, and
// the end length of the parts a rig may stop at, metres.
struct PartShape {
  const char* role;
  double radius, end_length;
};
constexpr PartShape kParts[] = {
    {"pelvis", 0.115, 0},   {"spine", 0.11, 0},     {"chest", 0.125, 0}, {"neck", 0.05, 0},      {"head", 0.095, 0.2},
    {"clavicle", 0.055, 0}, {"shoulder", 0.05, 0},  {"elbow", 0.04, 0},  {"wrist", 0.035, 0.09}, {"hip", 0.075, 0},
    {"knee", 0.053, 0},     {"ankle", 0.042, 0.13}, {"toe", 0.032, 0.05}};

const PartShape* PartOf(const std::string& role) {
  if (role.empty()) return nullptr;
  for (const PartShape& p : kParts) {
    const std::string r = p.role;
    if (role == r || role == r + "_l" || role == r + "_r") return &p;
  }
  return nullptr;
}

// Head-to-left-ankle distance of the rest pose, or 0 when a role is missing.
double HeadToAnkle(const Skeleton& skeleton, const std::vector<std::string>& roles) {
  int head = -1, ankle = -1;
  for (int j = 0; j < skeleton.num_joints() && j < static_cast<int>(roles.size()); ++j) {
    if (roles[j] == "head") head = j;
    if (roles[j] == "ankle_l") ankle = j;
  }
  if (head < 0 || ankle < 0) return 0;
  std::vector<Rigid3d> rest;
  RestPose(skeleton, &rest);
  return (rest[head].translation - rest[ankle].translation).norm();
}

}  // namespace

Status HumanBodyOptions(const Skeleton& skeleton, const std::vector<std::string>& roles, double girth,
                        ProceduralBodyOptions* options) {
  if (static_cast<int>(roles.size()) != skeleton.num_joints())
    return Status::Error("human body: " + std::to_string(roles.size()) + " roles for " +
                         std::to_string(skeleton.num_joints()) + " joints");
  if (!(girth >= 0.3 && girth <= 3)) return Status::Error("human body: girth must be in [0.3, 3]");
  MOCAP_RETURN_IF_ERROR(skeleton.Validate());
  // Size against the built-in humanoid (an adult of 1.75 m); its asset is read once a process.
  static const double reference_head_to_ankle = [] {
    Skeleton reference;
    if (!LoadBuiltinSkeleton(&reference).ok()) return 0.0;
    std::vector<std::string> names;
    for (const Joint& j : reference.joints) names.push_back(j.name);
    return HeadToAnkle(reference, names);
  }();
  double scale = 0;
  const double ours = HeadToAnkle(skeleton, roles);
  if (ours > 0 && reference_head_to_ankle > 0) scale = ours / reference_head_to_ankle;
  if (!(scale > 0)) {
    std::vector<Rigid3d> rest;
    RestPose(skeleton, &rest);
    Eigen::Vector3d lo = rest[0].translation, hi = lo;
    for (const Rigid3d& r : rest) {
      lo = lo.cwiseMin(r.translation);
      hi = hi.cwiseMax(r.translation);
    }
    scale = std::max(0.05, (hi - lo).maxCoeff() / 1.6);  // joints span ~1.6 m of a 1.75 m adult
  }
  ProceduralBodyOptions o = *options;
  const int n = skeleton.num_joints();
  o.radius_by_joint.assign(n, 0.0);
  o.end_length_by_joint.assign(n, 0.0);
  std::vector<bool> finger_joint(n, false);
  for (int j = 0; j < n; ++j) {  // parents come first
    const PartShape* part = PartOf(roles[j]);
    const int parent = skeleton.joints[j].parent;
    if (part) {
      o.radius_by_joint[j] = part->radius * scale * girth;
      o.end_length_by_joint[j] = part->end_length * scale;
    } else if (parent >= 0) {
      // A finger (under a hand) is 12 mm at 1.75 m; anything else is as its parent.
      const PartShape* above = PartOf(roles[parent]);
      const bool finger = (above && std::string(above->role) == "wrist") || finger_joint[parent];
      finger_joint[j] = finger;
      o.radius_by_joint[j] =
          finger ? std::min(o.radius_by_joint[parent], 0.012 * scale * girth) : o.radius_by_joint[parent];
    }
  }
  o.min_radius = std::min(o.min_radius, 0.02 * scale);
  o.ends_at_leaves = true;
  *options = std::move(o);
  return Status::Ok();
}

bool ProceduralBodyOptions::IsValid(std::string* error) const {
  if (!(radius_fraction > 0) || !(min_radius > 0) || !(max_radius >= min_radius) || !std::isfinite(max_radius)) {
    *error = "radii must be positive, finite and min_radius <= max_radius";
    return false;
  }
  if (!(min_bone_length >= 0) || !(blend >= 0 && blend <= 0.5)) {
    *error = "min_bone_length must be >= 0 and blend within 0..0.5";
    return false;
  }
  for (const std::vector<double>* v : {&radius_by_joint, &end_length_by_joint})
    for (double r : *v)
      if (!(r >= 0) || !std::isfinite(r)) {
        *error = "radius_by_joint and end_length_by_joint values must be finite and >= 0";
        return false;
      }
  if (segments < 3 || segments > 256 || rings < 1 || rings > 64) {
    *error = "segments must be 3..256 and rings 1..64";
    return false;
  }
  return true;
}

Status BuildProceduralBody(const Skeleton& skeleton, const ProceduralBodyOptions& options, SkinnedMesh* out) {
  std::string error;
  if (!options.IsValid(&error)) return Status::Error("procedural body: " + error);
  MOCAP_RETURN_IF_ERROR(skeleton.Validate());
  if (skeleton.num_joints() > 65535)
    return Status::Error("procedural body: " + std::to_string(skeleton.num_joints()) +
                         " joints do not fit 16-bit joint indices");
  std::vector<Rigid3d> rest;
  RestPose(skeleton, &rest);

  SkinnedMesh mesh;
  mesh.name = "procedural body";
  mesh.base_color_factor = options.color;
  mesh.inverse_bind.resize(skeleton.num_joints());
  for (int j = 0; j < skeleton.num_joints(); ++j) mesh.inverse_bind[j] = rest[j].Inverse().Matrix();

  for (int child = 1; child < skeleton.num_joints(); ++child) {
    const int joint = skeleton.joints[child].parent;
    const bool given = joint < static_cast<int>(options.radius_by_joint.size()) && options.radius_by_joint[joint] > 0;
    const double length = (rest[child].translation - rest[joint].translation).norm();
    const double radius = given ? options.radius_by_joint[joint]
                                : std::clamp(options.radius_fraction * length, options.min_radius, options.max_radius);
    Eigen::Vector3d a = rest[joint].translation, b = rest[child].translation;
    // An end joint (a leaf: the top of the head, a fingertip, a toe tip) is
    // where the skin ends: the capsule's far pole on it, not a radius beyond.
    if (options.ends_at_leaves && skeleton.Children(child).empty() && length > 2e-3)
      b -= (b - a).normalized() * std::min(radius, length - 1e-3);
    AddCapsule(a, b, radius, joint, child, skeleton.joints[joint].parent, options, &mesh);
  }
  // End volumes: a leaf joint with an end length gets a capsule carrying its
  // parent bone on that far, rigid on the leaf (the head, a hand, a toe).
  for (int leaf = 0; leaf < skeleton.num_joints(); ++leaf) {
    if (leaf >= static_cast<int>(options.end_length_by_joint.size()) || !(options.end_length_by_joint[leaf] > 0))
      continue;
    const int parent = skeleton.joints[leaf].parent;
    if (parent < 0 || !skeleton.Children(leaf).empty()) continue;
    const Eigen::Vector3d a = rest[leaf].translation, d = a - rest[parent].translation;
    if (d.norm() < 1e-9) continue;
    const bool given = leaf < static_cast<int>(options.radius_by_joint.size()) && options.radius_by_joint[leaf] > 0;
    const double radius = given ? options.radius_by_joint[leaf] : options.min_radius;
    AddCapsule(a, a + d.normalized() * options.end_length_by_joint[leaf], radius, leaf, -1, -1, options, &mesh);
  }
  if (mesh.indices.empty())
    return Status::Error("procedural body: no bone is longer than " + std::to_string(options.min_bone_length) + " m");
  MOCAP_RETURN_IF_ERROR(mesh.Validate(skeleton.num_joints()));
  *out = std::move(mesh);
  return Status::Ok();
}

}  // namespace mocap
