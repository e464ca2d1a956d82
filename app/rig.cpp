// `mocap rig --preset NAME [--height M] [--out RIG.glb]`: writes a built-in
// skinned rig (retarget/rig_presets.h) as GLB/glTF (or BVH, skeleton only).
#include <memory>

#include "app/commands.h"
#include "data/formats.h"
#include "retarget/rig_presets.h"

namespace mocap::app {

void RegisterRig(CLI::App& app, int* exit_code) {
  CLI::App* cmd =
      app.add_subcommand("rig", "Writes a built-in skinned humanoid rig (tall, child, stocky, longarms, pman)");
  auto preset = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto height = std::make_shared<double>(0.0);
  cmd->add_option("--preset", *preset, "tall, child, stocky, longarms or pman")->required();
  cmd->add_option("--height", *height, "Standing height in metres (default: the preset's own)");
  cmd->add_option("--out", *out, "Output .glb/.gltf (default: NAME.glb); written atomically");
  cmd->callback([=]() {
    if (*height < 0 || *height > 4) {
      *exit_code = ReportError("--height: " + std::to_string(*height) + " m is outside (0, 4]");
      return;
    }
    Animation rig;
    Status st = BuildRigPreset(*preset, *height, &rig);
    const std::string path = out->empty() ? *preset + ".glb" : *out;
    if (st.ok() && KindOfFile(path) != FileKind::kAnimation)
      st = Status::Error(path + ": unsupported output (expected .glb, .gltf or .bvh)");
    if (st.ok()) st = WriteAnimationFile(path, rig);
    if (!st.ok()) {
      *exit_code = ReportError(st.message());
      return;
    }
    std::printf("rig: %s, %d joints, %d vertices -> %s\n", preset->c_str(), rig.skeleton.num_joints(),
                rig.meshes.empty() ? 0 : rig.meshes[0].num_vertices(), path.c_str());
    *exit_code = 0;
  });
}

}  // namespace mocap::app
