// `mocap retarget MOTION --to RIG.glb [--map MAP.json] [--out OUT.glb]`: moves a
// clip onto another rig with its feet planted (retarget/retarget.h). Writes the
// rig's own file with the new animation in its own node tree (GLB/glTF;
// --fresh-node-tree: one node per joint), or BVH by extension, and the stage "retarget" of report.json beside the
// output. Exit 1 when the result misses its gate (skate > 3 mm or penetration > 1 mm).
#include "retarget/retarget.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>

#include "app/commands.h"
#include "app/report.h"
#include "data/formats.h"
#include "data/gltf.h"
#include "data/io.h"
#include "retarget/joint_mapping.h"

namespace mocap::app {
namespace {

// {"target joint": "source joint" | null, ...}, or the same under "map".
Status ReadJointMapJson(const std::string& path, std::vector<std::pair<std::string, std::string>>* out) {
  std::string text;
  MOCAP_RETURN_IF_ERROR(ReadFileText(path, &text));
  nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded()) return FileError(path, "", "not valid JSON");
  if (j.is_object() && j.contains("map")) j = j["map"];
  if (!j.is_object()) return FileError(path, "", "expected an object {\"target joint\": \"source joint\"}");
  out->clear();
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (it.value().is_null())
      out->emplace_back(it.key(), "");
    else if (it.value().is_string())
      out->emplace_back(it.key(), it.value().get<std::string>());
    else
      return FileError(path, it.key(), "value must be a source joint name or null");
  }
  return Status::Ok();
}

// The map used, one line per mapped target joint, with the body part the
// automatic map saw in it: "  leg_joint_L_1 <- LeftHip  (hip_l)".
void PrintJointMap(const Skeleton& target, const RetargetSummary& summary) {
  const std::vector<BodyRole> roles = ClassifyJoints(target);
  size_t width = 0;
  for (const auto& [t, s] : summary.joint_map) width = std::max(width, t.size());
  std::printf("joint map (target <- source), %d of %d target joints mapped:\n", summary.num_mapped,
              target.num_joints());
  for (const auto& [t, s] : summary.joint_map) {
    if (s.empty()) continue;
    const int j = target.FindJoint(t);
    const char* role = j >= 0 ? BodyRoleName(roles[j]) : "";
    std::printf("  %-*s <- %s%s%s%s\n", static_cast<int>(width), t.c_str(), s.c_str(), *role ? "  (" : "", role,
                *role ? ")" : "");
  }
}

}  // namespace

void RegisterRetarget(CLI::App& app, int* exit_code) {
  CLI::App* cmd = app.add_subcommand("retarget", "Moves a motion onto another rig, feet planted");
  auto motion_path = std::make_shared<std::string>();
  auto rig_path = std::make_shared<std::string>();
  auto map_path = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto no_ik = std::make_shared<bool>(false);
  auto fresh_tree = std::make_shared<bool>(false);
  cmd->add_option("MOTION", *motion_path, "The clip (.bvh, .glb, .gltf)")->required();
  cmd->add_option("--to", *rig_path, "The target rig: a skinned .glb/.gltf (e.g. from `mocap rig`)")->required();
  cmd->add_option("--map", *map_path,
                  "JSON object {\"TARGET joint\": \"SOURCE joint\" | null}, keys the rig's joints, values the "
                  "motion's (null: leave that joint at rest); it overrides the automatic map for the joints it names. "
                  "The map used is printed");
  cmd->add_option("--out", *out, "Output .glb/.gltf/.bvh (default: retargeted.glb beside the motion)");
  cmd->add_flag("--no-ik", *no_ik, "Rotation transfer and root scaling only (no foot locking)");
  cmd->add_flag("--fresh-node-tree", *fresh_tree,
                "Write a fresh file, one node per joint (scales and in-between nodes baked into the joints), instead "
                "of the default for .glb/.gltf output: the motion in a copy of the rig file itself (its node tree, "
                "scales, meshes, materials and extensions as they are)");
  cmd->callback([=]() {
    auto fail = [exit_code](const Status& s) { *exit_code = ReportError(s.message()); };
    RetargetOptions options;
    options.foot_ik = !*no_ik;
    if (!map_path->empty())
      if (Status s = ReadJointMapJson(*map_path, &options.joint_map); !s.ok()) return fail(s);
    Animation clip, rig;
    if (Status s = ReadAnimationFile(*motion_path, &clip); !s.ok()) return fail(s);
    const std::string rig_ext = FileExtension(*rig_path);
    if (rig_ext != ".glb" && rig_ext != ".gltf")
      return fail(FileError(*rig_path, "", "the target rig must be a skinned .glb or .gltf"));
    // The rig's rest pose matters, not its own animation's scale keys.
    GltfReadOptions rig_options;
    rig_options.skeleton_from_rest = true;
    GltfInfo rig_info;
    if (Status s = ReadGltf(*rig_path, &rig, &rig_info, rig_options); !s.ok()) return fail(s);
    if (rig.meshes.empty()) return fail(FileError(*rig_path, "", "no skinned mesh (a rig needs a skin)"));
    const std::string path =
        !out->empty() ? *out : (std::filesystem::path(*motion_path).parent_path() / "retargeted.glb").string();
    if (KindOfFile(path) != FileKind::kAnimation)
      return fail(FileError(path, "", "unsupported output (expected .glb, .gltf or .bvh)"));

    Animation result;
    result.name = clip.name.empty() ? "retargeted" : clip.name;
    result.skeleton = rig.skeleton;
    result.meshes = rig.meshes;
    result.source_units = "m";
    // The rig stands on its skin's soles, which may sit well below its foot joints.
    TargetSolesFromMeshes(rig.skeleton, rig.meshes, &options.target_floor_height, &options.target_soles);
    RetargetSummary summary;
    if (Status s = RetargetMotion(clip.skeleton, clip.motion, rig.skeleton, options, &result.motion, &summary); !s.ok())
      return fail(Status::Error(*rig_path + ": " + s.message()));
    const std::string out_ext = FileExtension(path);
    // glTF output: the rig's own file with the new motion, valid for its own node tree.
    const bool into_rig = !*fresh_tree && (out_ext == ".glb" || out_ext == ".gltf");
    GltfWriteOptions write_options;
    write_options.binary = out_ext == ".glb";
    if (Status s = into_rig ? WriteGltfIntoSource(*rig_path, rig_info, result.motion, result.name, path, write_options)
                            : WriteAnimationFile(path, result);
        !s.ok())
      return fail(s);

    const bool gate = summary.max_skate_mm <= 3.0 && summary.max_penetration_mm <= 1.0;
    nlohmann::json entry;
    entry["stage"] = "retarget";
    entry["status"] = gate ? "ok" : "failed";
    entry["motion"] = *motion_path;
    entry["rig"] = *rig_path;
    entry["output"] = path;
    entry["foot_ik"] = options.foot_ik;
    nlohmann::json map = nlohmann::json::object();
    for (const auto& [t, s] : summary.joint_map) map[t] = s.empty() ? nlohmann::json() : nlohmann::json(s);
    entry["joint_map"] = map;
    entry["joints_mapped"] = summary.num_mapped;
    entry["horizontal_scale"] = summary.horizontal_scale;
    entry["vertical_scale"] = summary.vertical_scale;
    nlohmann::json contacts = nlohmann::json::array();
    for (const auto& c : summary.contacts)
      contacts.push_back({{"foot", c.foot == 0 ? "left" : "right"},
                          {"first_frame", c.first_frame},
                          {"last_frame", c.last_frame},
                          {"skate_mm", c.skate_mm}});
    entry["contacts"] = contacts;
    entry["mean_skate_mm"] = summary.mean_skate_mm;
    entry["max_skate_mm"] = summary.max_skate_mm;
    entry["max_penetration_mm"] = summary.max_penetration_mm;
    entry["max_deviation_outside_ik_deg"] = summary.max_deviation_outside_ik_deg;
    entry["max_pelvis_drop_mm"] = summary.max_pelvis_drop_mm;
    entry["upright_turn_deg"] = summary.upright_turn_deg;
    entry["root_speed_ratio"] = summary.root_speed_ratio;
    const std::string report = (std::filesystem::path(path).parent_path() / "report.json").string();
    if (Status s = UpdateReportStage(report, entry); !s.ok()) return fail(s);
    PrintJointMap(rig.skeleton, summary);
    std::printf("%s -> %s\n", summary.OneLine().c_str(), path.c_str());
    if (!gate) {
      std::fprintf(stderr, "retarget: quality gate failed: max skate %.2f mm (<= 3), penetration %.2f mm (<= 1)\n",
                   summary.max_skate_mm, summary.max_penetration_mm);
      *exit_code = 1;
      return;
    }
    *exit_code = 0;
  });
}

}  // namespace mocap::app
