// `mocap demo [--out DIR]`: the built-in default job on the shipped clip.
// The stages that exist today: the formats (the shipped CMU walk is read,
// written as GLB and BVH, read back and summarised) and the studio (a synthetic
// take of the walk's first seconds: marker videos, calibration footage and the
// truth). Each later stage adds itself here (calibrate -> track -> solve ->
// retarget -> play).
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>

#include "app/commands.h"
#include "data/bvh.h"
#include "data/formats.h"
#include "data/io.h"
#include "data/model_files.h"
#include "playback/studio.h"

namespace mocap::app {

namespace {

Status RunDemo(const std::string& out_dir, double seconds, int cameras) {
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) return FileError(out_dir, "", "cannot create the output folder: " + ec.message());
  const std::string clip_path = AssetPath("cmu_131_01_start_walk_stop.bvh");
  BvhClip clip;
  MOCAP_RETURN_IF_ERROR(ReadBvh(clip_path, &clip));
  const Animation& a = clip.animation;
  const std::string glb = out_dir + "/walk.glb", bvh = out_dir + "/walk.bvh";
  MOCAP_RETURN_IF_ERROR(WriteAnimationFile(glb, a));
  BvhWriteOptions bvh_options;
  bvh_options.metres_per_unit = clip.metres_per_unit;  // keep the file's own units
  bvh_options.channels = clip.channels;
  MOCAP_RETURN_IF_ERROR(WriteBvh(bvh, a, bvh_options));

  // Read both back: the demo checks its own output.
  Animation from_glb, from_bvh;
  MOCAP_RETURN_IF_ERROR(ReadAnimationFile(glb, &from_glb));
  MOCAP_RETURN_IF_ERROR(ReadAnimationFile(bvh, &from_bvh, clip.metres_per_unit));

  // Studio: a synthetic take of the clip's first seconds.
  StudioOptions studio;
  studio.motion_path = clip_path;
  studio.take_dir = out_dir + "/take";
  studio.seconds = seconds;
  studio.num_cameras = cameras;
  StudioProgress progress;
  if (::isatty(2))
    progress = [](const std::string& stage, int done, int total) {
      std::fprintf(stderr, "\rdemo: studio %s %d/%d camera-frames   ", stage.c_str(), done, total);
      if (done >= total) std::fprintf(stderr, "\n");
    };
  StudioSummary summary;
  MOCAP_RETURN_IF_ERROR(RenderStudioTake(studio, progress, &summary));

  nlohmann::ordered_json report;
  report["clip"] = clip_path;
  report["joints"] = a.skeleton.num_joints();  // end sites included
  report["frames"] = a.motion.num_frames;
  report["rate_hz"] = a.motion.frame_rate;
  report["duration_s"] = a.motion.duration();
  report["units"] = clip.unit_name + (clip.unit_guessed ? " (guessed)" : "");
  report["outputs"] = {glb, bvh};
  report["stages"] = nlohmann::ordered_json::array(
      {{{"stage", "formats"}, {"status", "ok"}},
       {{"stage", "studio"},
        {"status", "ok"},
        {"take", studio.take_dir},
        {"cameras", summary.cameras},
        {"frames", summary.frames},
        {"fps", summary.fps},
        {"visible_fraction", summary.visible_fraction},
        {"render_s", summary.render_seconds},
        {"calibration_s", summary.calibration_seconds}}});
  MOCAP_RETURN_IF_ERROR(WriteFileAtomic(out_dir + "/report.json", report.dump(2) + "\n"));

  int end_sites = 0;
  for (int j = 0; j < a.skeleton.num_joints(); ++j)
    end_sites += a.skeleton.joints[j].type == JointType::kFixed && a.skeleton.Children(j).empty();
  const Eigen::Vector3d start = a.motion.root_translation(0);
  const Eigen::Vector3d end = a.motion.root_translation(a.motion.num_frames - 1);
  std::cout << "demo: " << clip_path << "\n"
            << "  " << a.skeleton.num_joints() - end_sites << " joints + " << end_sites << " end sites, "
            << a.motion.num_frames << " frames at "
            << a.motion.frame_rate << " Hz (" << a.motion.duration() << " s), units " << clip.unit_name
            << (clip.unit_guessed ? " (guessed)" : "") << "\n"
            << "  root travels " << (end - start).norm() << " m, pelvis height " << start.y() << " m at frame 0\n"
            << "  wrote " << glb << " (" << from_glb.motion.num_frames << " frames read back)\n"
            << "  wrote " << bvh << " (" << from_bvh.motion.num_frames << " frames read back)\n"
            << "  studio: " << studio.take_dir << ": " << summary.cameras << " cameras x " << summary.frames
            << " frames at " << summary.fps << " Hz, " << 100 * summary.visible_fraction
            << "% of marker views visible, calibration footage and truth/\n"
            << "  wrote " << out_dir << "/report.json\n";
  return Status::Ok();
}

}  // namespace

void RegisterDemo(CLI::App& app, int* exit_code) {
  auto* cmd = app.add_subcommand("demo", "The built-in default: runs every stage that exists on a shipped clip");
  auto out = std::make_shared<std::string>("out/demo");
  auto seconds = std::make_shared<double>(2.0);
  auto cameras = std::make_shared<int>(8);
  cmd->add_option("--out", *out, "Output folder")->capture_default_str();
  cmd->add_option("--seconds", *seconds, "Length of the synthetic take, s")->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--cameras", *cameras, "Cameras of the synthetic take")->capture_default_str()->check(CLI::Range(1, 64));
  cmd->callback([=]() {
    const Status status = RunDemo(*out, *seconds, *cameras);
    *exit_code = status.ok() ? 0 : ReportError(status.message());
  });
}

}  // namespace mocap::app
