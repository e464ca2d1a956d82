// `mocap studio --motion M --out TAKE ...`: synthetic marker footage + truth (playback/studio.h).
#include "playback/studio.h"

#include <unistd.h>

#include <cstdio>
#include <iostream>

#include "app/commands.h"

namespace mocap::app {

void RegisterStudio(CLI::App& app, int* exit_code) {
  auto* cmd =
      app.add_subcommand("studio",
                         "Render synthetic marker footage of a motion (BVH, GLB, or C3D/TRC markers) from N cameras, "
                         "the AprilTag calibration footage and the ground truth, as a take folder");
  auto o = std::make_shared<StudioOptions>();
  auto size = std::make_shared<std::string>("1280x1024");
  auto no_calibration = std::make_shared<bool>(false);
  cmd->add_option("--motion", o->motion_path, "Motion: .bvh .glb .gltf (drives the built-in humanoid) or .c3d .trc")
      ->required();
  cmd->add_option("--out", o->take_dir, "Take folder to write (created if absent)")->required();
  cmd->add_option("--cameras", o->num_cameras, "Number of cameras (default 8)");
  cmd->add_option("--size", *size, "Image size WxH (default 1280x1024)");
  cmd->add_option("--fps", o->fps, "Camera rate in Hz (default: the motion's own rate; resampled by slerp)");
  cmd->add_option("--seconds", o->seconds, "Render at most this many seconds (default: all)");
  cmd->add_option("--noise", o->noise_px,
                  "2D centroid noise, pixels (1 sigma per axis): each blob is drawn displaced by it (default 0)");
  cmd->add_option("--seed", o->seed, "Random seed: cameras, noise, ghosts, board poses (default 1)");
  cmd->add_option("--sensor-noise", o->sensor_noise, "Gaussian image noise, grey levels (default 0)");
  cmd->add_option("--ghosts", o->ghosts, "Static ghost reflections per camera (default 0)");
  cmd->add_option("--exposure", o->exposure, "Exposure time in seconds for motion blur (default 0: none)");
  cmd->add_option("--marker-diameter", o->marker_diameter,
                  "Marker diameter in metres (default 0.014; a note says when they span under 3 px)");
  cmd->add_option("--markerset", o->markerset_path, "Marker-set JSON (default: the built-in full-body set)");
  cmd->add_option("--fov", o->fov_deg, "Horizontal field of view in degrees (default 60)");
  cmd->add_option("--threads", o->threads, "Worker threads (default: all cores)");
  cmd->add_flag("--png", o->png, "Write PNG folders (videos/camNN/000000.png) instead of FFV1 videos");
  cmd->add_flag("--no-calibration", *no_calibration, "Skip the AprilTag calibration footage");
  cmd->callback([=]() {
    StudioOptions options = *o;
    int w = 0, h = 0;
    char x = 0, extra = 0;
    if (std::sscanf(size->c_str(), "%d%c%d%c", &w, &x, &h, &extra) != 3 || (x != 'x' && x != 'X')) {
      *exit_code = ReportError("--size: '" + *size + "' is not WxH (e.g. 1280x1024)");
      return;
    }
    options.width = w;
    options.height = h;
    options.calibration = !*no_calibration;
    const bool tty = ::isatty(2);
    StudioProgress progress;
    if (tty)
      progress = [](const std::string& stage, int done, int total) {
        std::fprintf(stderr, "\rstudio: %s %d/%d camera-frames   ", stage.c_str(), done, total);
        if (done >= total) std::fprintf(stderr, "\n");
      };
    StudioSummary summary;
    const Status status = RenderStudioTake(options, progress, &summary);
    if (!status.ok()) {
      *exit_code = ReportError(status.message());
      return;
    }
    if (tty)
      std::fprintf(stderr,
                   "studio: %d cameras x %d frames at %g Hz, %.1f%% of markers visible, %.0f mm markers, %.0f mm "
                   "tags, %.1f s (+ %.1f s calibration)\n",
                   summary.cameras, summary.frames, summary.fps, 100 * summary.visible_fraction,
                   1000 * summary.marker_diameter, 1000 * summary.board.tag_size, summary.render_seconds,
                   summary.calibration_seconds);
    // What the studio could not make as asked is said whether or not on a TTY.
    for (const std::string& note : summary.notes) std::fprintf(stderr, "studio: note: %s\n", note.c_str());
    *exit_code = 0;
  });
}

}  // namespace mocap::app
