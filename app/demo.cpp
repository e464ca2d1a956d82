// `mocap demo [--out DIR]`: the built-in default job on the shipped clip.
// The formats (the shipped CMU walk is read, written as GLB and BVH, read back
// and summarised); the studio (a synthetic take of the walk's first seconds:
// marker videos, AprilTag calibration footage and the truth); a rig of other
// proportions (the `stocky` preset); then the whole pipeline on the take, as
// `mocap run` does it: calibrate -> track -> solve -> retarget -> play, and
// report.html. Prints where the time went.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "app/commands.h"
#include "app/run.h"
#include "data/bvh.h"
#include "data/formats.h"
#include "data/io.h"
#include "data/model_files.h"
#include "playback/studio.h"
#include "retarget/rig_presets.h"

namespace mocap::app {

namespace {

struct DemoArgs {
  std::string out = "out/demo";
  double seconds = 2.0;
  int cameras = 8;
  std::string size = "1280x1024";
  std::string rig = "stocky";
};

double SecondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Formats and studio; the take ends up in out_dir/take.
// `width` x `height`: the camera images, checked by the caller.
Status PrepareDemo(const DemoArgs& args, int width, int height, StudioSummary* studio_summary) {
  const std::string& out_dir = args.out;
  const double seconds = args.seconds;
  const int cameras = args.cameras;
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
  studio.width = width;
  studio.height = height;
  StudioProgress progress;
  if (::isatty(2))
    progress = [](const std::string& stage, int done, int total) {
      std::fprintf(stderr, "\rdemo: studio %s %d/%d camera-frames   ", stage.c_str(), done, total);
      if (done >= total) std::fprintf(stderr, "\n");
    };
  StudioSummary& summary = *studio_summary;
  MOCAP_RETURN_IF_ERROR(RenderStudioTake(studio, progress, &summary));

  int end_sites = 0;
  for (int j = 0; j < a.skeleton.num_joints(); ++j)
    end_sites += a.skeleton.joints[j].type == JointType::kFixed && a.skeleton.Children(j).empty();
  const Eigen::Vector3d start = a.motion.root_translation(0);
  const Eigen::Vector3d end = a.motion.root_translation(a.motion.num_frames - 1);
  std::cout << "demo: " << clip_path << "\n"
            << "  " << a.skeleton.num_joints() - end_sites << " joints + " << end_sites << " end sites, "
            << a.motion.num_frames << " frames at " << a.motion.frame_rate << " Hz (" << a.motion.duration()
            << " s), units " << clip.unit_name << (clip.unit_guessed ? " (guessed)" : "") << "\n"
            << "  root travels " << (end - start).norm() << " m, pelvis height " << start.y() << " m at frame 0\n"
            << "  wrote " << glb << " (" << from_glb.motion.num_frames << " frames read back)\n"
            << "  wrote " << bvh << " (" << from_bvh.motion.num_frames << " frames read back)\n"
            << "  studio: " << studio.take_dir << ": " << summary.cameras << " cameras x " << summary.frames
            << " frames at " << summary.fps << " Hz, " << 100 * summary.visible_fraction
            << "% of marker views visible, calibration footage and truth/\n";
  return Status::Ok();
}

int RunDemo(const DemoArgs& args) {
  // Every option checked before any work.
  int w = 0, h = 0;
  if (std::sscanf(args.size.c_str(), "%dx%d", &w, &h) != 2 || w < 64 || h < 64 || w > 7680 || h > 4320)
    return ReportError("--size: '" + args.size + "' is not WxH within 64x64 .. 7680x4320");
  Animation rig;
  if (Status st = BuildRigPreset(args.rig, 0, &rig); !st.ok()) return ReportError("--rig: " + st.message());
  const auto t0 = std::chrono::steady_clock::now();
  StudioSummary studio;
  if (Status st = PrepareDemo(args, w, h, &studio); !st.ok()) return ReportError(st.message());
  const double prepare_s = SecondsSince(t0);
  // A rig of other proportions than the walker's.
  const std::string rig_path = args.out + "/" + args.rig + ".glb";
  if (Status st = WriteAnimationFile(rig_path, rig); !st.ok()) return ReportError(st.message());
  std::cout << "  rig: " << args.rig << " (" << rig_path << ")\n  pipeline:\n";
  std::cout.flush();
  RunArgs run;
  run.take = args.out + "/take";
  run.rig = rig_path;
  run.out = args.out;
  run.force = true;  // a fresh take every time: every stage runs
  run.size = "640x360";
  const int code = RunPipeline(run);
  std::printf(
      "  where the time went: formats + studio %.1f s (marker footage %.1f s, calibration footage %.1f s), "
      "pipeline %.1f s; total %.1f s\n",
      prepare_s, studio.render_seconds, studio.calibration_seconds, SecondsSince(t0) - prepare_s, SecondsSince(t0));
  if (code == 0)
    std::printf("  open %s/report.html; the torus video is %s/torus.mp4\n", args.out.c_str(), args.out.c_str());
  return code;
}

}  // namespace

void RegisterDemo(CLI::App& app, int* exit_code) {
  auto* cmd =
      app.add_subcommand("demo", "The built-in default: a synthetic take of a shipped clip through every stage");
  auto args = std::make_shared<DemoArgs>();
  cmd->add_option("--out", args->out, "Output folder")->capture_default_str();
  cmd->add_option("--seconds", args->seconds, "Length of the synthetic take, s")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--cameras", args->cameras, "Cameras of the synthetic take")
      ->capture_default_str()
      ->check(CLI::Range(3, 64));
  cmd->add_option("--size", args->size, "Camera image size WxH")->capture_default_str();
  cmd->add_option("--rig", args->rig, "Target rig preset (tall, child, stocky, longarms, pman)")->capture_default_str();
  cmd->callback([=]() { *exit_code = RunDemo(*args); });
}

}  // namespace mocap::app
