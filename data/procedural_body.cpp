#include "data/procedural_body.h"

#include <algorithm>
#include <cmath>

#include "data/kinematics.h"

namespace mocap {

bool ProceduralBodyOptions::IsValid(std::string* error) const {
  if (!(radius_fraction > 0) || !(min_radius > 0) || !(max_radius >= min_radius) || !std::isfinite(max_radius)) {
    *error = "radii must be positive, finite and min_radius <= max_radius";
    return false;
  }
  if (!(min_bone_length >= 0) || !(blend >= 0 && blend <= 0.5)) {
    *error = "min_bone_length must be >= 0 and blend within 0..0.5";
    return false;
  }
  for (double r : radius_by_joint)
    if (!(r >= 0) || !std::isfinite(r)) {
      *error = "radius_by_joint values must be finite and >= 0";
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

  const int seg = options.segments, rings = options.rings;
  for (int child = 1; child < skeleton.num_joints(); ++child) {
    const int joint = skeleton.joints[child].parent;
    const Eigen::Vector3d a = rest[joint].translation, b = rest[child].translation;
    const double length = (b - a).norm();
    if (length < options.min_bone_length || length == 0) continue;
    const bool given = joint < static_cast<int>(options.radius_by_joint.size()) && options.radius_by_joint[joint] > 0;
    const double radius = given ? options.radius_by_joint[joint]
                                : std::clamp(options.radius_fraction * length, options.min_radius, options.max_radius);
    const Eigen::Vector3d axis = (b - a) / length;
    // Any unit vector perpendicular to the axis, then the third of a right-handed frame.
    const Eigen::Vector3d helper = std::abs(axis.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
    const Eigen::Vector3d e1 = axis.cross(helper).normalized(), e2 = axis.cross(e1);
    const int grandparent = skeleton.joints[joint].parent;
    const double ramp = options.blend * length;

    // Rows of rings from the near pole (a - r axis) to the far pole (b + r axis):
    // cap rings around a, then cap rings around b. `t` is the position along the bone.
    struct Row { double along; double ring_radius; double normal_axial; };
    std::vector<Row> rows;
    for (int i = 0; i <= rings; ++i) {  // near cap: i = 0 is the pole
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
      if (ramp > 0 && t > length - ramp) {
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
  if (mesh.indices.empty())
    return Status::Error("procedural body: no bone is longer than " + std::to_string(options.min_bone_length) + " m");
  MOCAP_RETURN_IF_ERROR(mesh.Validate(skeleton.num_joints()));
  *out = std::move(mesh);
  return Status::Ok();
}

}  // namespace mocap
