// `mocap info FILE [--json]`: the facts of a C3D / TRC / BVH / glTF / GLB / camera file.
#include <cmath>
#include <iostream>
#include <nlohmann/json.hpp>
#include <set>

#include "app/commands.h"
#include "app/units.h"
#include "data/bvh.h"
#include "data/c3d.h"
#include "data/camera_files.h"
#include "data/formats.h"
#include "data/gltf.h"
#include "data/io.h"
#include "data/kinematics.h"
#include "data/trc.h"

namespace mocap::app {

namespace {

using Facts = nlohmann::ordered_json;

void AddMarkerFacts(const MarkerTrajectories& m, Facts* f) {
  (*f)["markers"] = m.num_markers();
  (*f)["frames"] = m.num_frames;
  (*f)["rate_hz"] = m.frame_rate;
  (*f)["duration_s"] = m.num_frames / m.frame_rate;
  (*f)["valid_samples"] = m.CountValid();
  long filled = 0;
  for (SampleState s : m.states) filled += s == SampleState::kFilled;
  (*f)["filled_samples"] = filled;  // of the valid: interpolated (a C3D residual of 0; TRC cannot say)
  (*f)["labels"] = m.labels;
}

Status C3dFacts(const std::string& path, Facts* f) {
  C3dFile file;
  MOCAP_RETURN_IF_ERROR(ReadC3d(path, &file));
  const C3dInfo& i = file.info;
  (*f)["format"] = "C3D";
  (*f)["processor"] = i.processor;
  (*f)["storage"] = i.float_storage ? "float" : "integer";
  (*f)["units"] = i.units;
  (*f)["up_axis"] = i.up_axis;
  (*f)["first_frame"] = i.first_frame;
  (*f)["last_frame"] = i.last_frame;
  (*f)["analog_channels"] = i.analog_channels;
  (*f)["analog_rate_hz"] = i.analog_rate;
  (*f)["events"] = i.num_events;
  std::set<std::string> groups;
  for (const C3dParameter& p : i.parameters) groups.insert(p.group);
  (*f)["parameter_groups"] = groups.size();
  (*f)["parameters"] = i.parameters.size();
  AddMarkerFacts(file.markers, f);
  return Status::Ok();
}

Status TrcFacts(const std::string& path, Facts* f) {
  MarkerTrajectories m;
  TrcInfo info;
  MOCAP_RETURN_IF_ERROR(ReadTrc(path, &m, &info));
  (*f)["format"] = "TRC";
  (*f)["units"] = info.units;
  (*f)["up_axis"] = m.source_up_axis;
  (*f)["first_time_s"] = info.first_time;
  AddMarkerFacts(m, f);
  return Status::Ok();
}

void AddAnimationFacts(const Animation& a, Facts* f) {
  int end_sites = 0;
  std::vector<std::string> names;
  for (const Joint& j : a.skeleton.joints) {
    const bool leaf_fixed = j.type == JointType::kFixed && a.skeleton.Children(&j - a.skeleton.joints.data()).empty();
    end_sites += leaf_fixed;
    if (!leaf_fixed) names.push_back(j.name);
  }
  (*f)["joints"] = names.size();
  (*f)["end_sites"] = end_sites;
  (*f)["frames"] = a.motion.num_frames;
  (*f)["rate_hz"] = a.motion.frame_rate;
  (*f)["duration_s"] = a.motion.duration();
  if (!a.source_units.empty()) (*f)["units"] = a.source_units + (a.units_guessed ? " (guessed)" : "");
  // The height of the rest skeleton and the root's travel, in metres: the
  // quickest sanity check of a unit guess.
  std::vector<Rigid3d> rest;
  RestPose(a.skeleton, &rest);
  double lo = INFINITY, hi = -INFINITY;
  for (const Rigid3d& t : rest) lo = std::min(lo, t.translation.y()), hi = std::max(hi, t.translation.y());
  (*f)["rest_height_m"] = hi - lo;
  if (a.motion.num_frames > 0) {
    const Eigen::Vector3d first = a.motion.root_translation(0);
    const Eigen::Vector3d last = a.motion.root_translation(a.motion.num_frames - 1);
    (*f)["root_start_m"] = {first.x(), first.y(), first.z()};
    (*f)["root_travel_m"] = (last - first).norm();
  }
  int vertices = 0, triangles = 0;
  for (const SkinnedMesh& m : a.meshes) vertices += m.num_vertices(), triangles += m.indices.size() / 3;
  if (!a.meshes.empty()) {
    (*f)["meshes"] = a.meshes.size();
    (*f)["vertices"] = vertices;
    (*f)["triangles"] = triangles;
  }
  (*f)["joint_names"] = names;
}

Status BvhFacts(const std::string& path, double metres_per_unit, Facts* f) {
  BvhClip clip;
  BvhReadOptions options;
  options.metres_per_unit = metres_per_unit;
  MOCAP_RETURN_IF_ERROR(ReadBvh(path, &clip, options));
  (*f)["format"] = "BVH";
  int channels = 0;
  for (const auto& c : clip.channels) channels += c.size();
  (*f)["channels"] = channels;
  (*f)["frame_time_s"] = clip.frame_time;
  (*f)["metres_per_unit"] = clip.metres_per_unit;
  AddAnimationFacts(clip.animation, f);
  (*f)["units"] = clip.unit_name + (clip.unit_guessed ? " (guessed; override with --units)" : " (given)");
  return Status::Ok();
}

Status GltfFacts(const std::string& path, Facts* f) {
  Animation a;
  GltfInfo info;
  MOCAP_RETURN_IF_ERROR(ReadGltf(path, &a, &info));
  (*f)["format"] = FileExtension(path) == ".glb" ? "GLB (glTF 2.0 binary)" : "glTF 2.0";
  (*f)["generator"] = info.generator;
  (*f)["nodes"] = info.num_nodes;
  (*f)["skins"] = info.num_skins;
  (*f)["animations"] = info.num_animations;
  (*f)["channels"] = info.num_channels;
  (*f)["keys"] = info.num_keys;
  (*f)["interpolations"] = info.interpolations;
  (*f)["start_time_s"] = info.start_time;
  (*f)["end_time_s"] = info.end_time;
  AddAnimationFacts(a, f);
  return Status::Ok();
}

Status CameraFacts(const std::string& path, Facts* f) {
  CameraRig rig;
  MOCAP_RETURN_IF_ERROR(ReadCameraRig(path, &rig));
  (*f)["format"] = "cameras";
  (*f)["cameras"] = rig.cameras.size();
  Facts list = Facts::array();
  for (const Camera& c : rig.cameras) {
    const Eigen::Vector3d centre = c.center_in_world();
    list.push_back({{"name", c.name},
                    {"size", {c.width, c.height}},
                    {"fx", c.K(0, 0)},
                    {"fy", c.K(1, 1)},
                    {"cx", c.K(0, 2)},
                    {"cy", c.K(1, 2)},
                    {"distortion", c.distortion},
                    {"centre_m", {centre.x(), centre.y(), centre.z()}}});
  }
  (*f)["camera_list"] = list;
  return Status::Ok();
}

std::string Plain(const Facts& v) {
  if (v.is_string()) return v.get<std::string>();
  if (v.is_array()) {
    std::string s;
    for (const Facts& e : v) s += (s.empty() ? "" : " ") + Plain(e);
    return s;
  }
  return v.dump();
}

void PrintText(const Facts& f) {
  for (const auto& [key, value] : f.items()) {
    if (key == "camera_list") {
      for (const Facts& c : value) {
        std::cout << "camera " << c["name"].get<std::string>() << ": " << Plain(c["size"][0]) << "x"
                  << Plain(c["size"][1]) << " px, f = (" << Plain(c["fx"]) << ", " << Plain(c["fy"]) << ") px, c = ("
                  << Plain(c["cx"]) << ", " << Plain(c["cy"]) << ") px, centre = (" << Plain(c["centre_m"]) << ") m\n";
      }
      continue;
    }
    std::cout << key << ": " << Plain(value) << "\n";
  }
}

}  // namespace

void RegisterInfo(CLI::App& app, int* exit_code) {
  auto* cmd = app.add_subcommand("info", "Summary of a C3D / TRC / BVH / glTF / GLB / camera file");
  auto file = std::make_shared<std::string>();
  auto json = std::make_shared<bool>(false);
  auto units = std::make_shared<std::string>();
  cmd->add_option("FILE", *file, "The file to describe")->required();
  cmd->add_flag("--json", *json, "Print the facts as one JSON object (for scripts)");
  cmd->add_option("--units", *units, kUnitsHelp);
  cmd->callback([=]() {
    double metres_per_unit = 0.0;
    if (!ParseMetresPerUnit(*units, &metres_per_unit)) {
      *exit_code = ReportError("--units: '" + *units + "' is not m, cm, mm, in, cmu or a positive number");
      return;
    }
    Facts facts;
    facts["file"] = *file;
    const std::string ext = FileExtension(*file);
    Status status;
    if (ext == ".c3d")
      status = C3dFacts(*file, &facts);
    else if (ext == ".trc")
      status = TrcFacts(*file, &facts);
    else if (ext == ".bvh")
      status = BvhFacts(*file, metres_per_unit, &facts);
    else if (ext == ".glb" || ext == ".gltf")
      status = GltfFacts(*file, &facts);
    else if (KindOfFile(*file) == FileKind::kCameras)
      status = CameraFacts(*file, &facts);
    else
      status = FileError(*file, "", "unknown file type (expected .c3d .trc .bvh .glb .gltf .yaml .toml .qca.txt)");
    if (!status.ok()) {
      *exit_code = ReportError(status.message());
      return;
    }
    if (*json)
      std::cout << facts.dump(2) << "\n";
    else
      PrintText(facts);
    *exit_code = 0;
  });
}

}  // namespace mocap::app
