// `mocap play MOTION --out VIDEO.mp4|FOLDER ...`: the motion played in the torus
// scene (playback/torus_scene.h). app composes: the clip's root path is wrapped
// onto the torus ring, retargeted onto its own skeleton with the torus as the
// ground (retarget/retarget.h: foot IK against the curved floor), then played
// by TorusPlayer offscreen (OSMesa) into an H.264 .mp4 (mp4v when the FFmpeg
// build lacks H.264), an FFV1 .mkv, an MJPG .avi, or a folder of PNGs.
// Every output goes to a temporary name first and is renamed into place.
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>
#include <thread>

#include "app/commands.h"
#include "app/report.h"
#include "data/animation.h"
#include "data/formats.h"
#include "data/io.h"
#include "data/kinematics.h"
#include "data/pman.h"
#include "playback/gl_context.h"
#include "playback/torus_scene.h"
#include "playback/torus_video.h"
#include "playback/window.h"
#include "retarget/joint_mapping.h"
#include "retarget/retarget.h"
#include "retarget/rig_presets.h"

namespace mocap::app {
namespace {

struct PlayArgs {
  std::string motion, out, size = "640x360", camera = "follow", inset, jump = "space-time";
  std::string report;  // report.json to add the play entry to; empty: none
  double seconds = 8.0, fps = 30.0, major = 6.0, minor = 2.5, lane = 0.0, jump_spin = 0.0;
  std::vector<double> jump_direction;
  int msaa = 0, threads = 0;
  bool window = false, no_jump = false, no_foot_ik = false;
};

// `truth` gets the walk's analytic contacts for the builtin clip, and stays
// empty for files.
Status LoadMotion(const PlayArgs& a, Animation* anim, PmanWalkTruth* truth) {
  if (a.motion == "builtin:pman-walk") {
    PmanWalkOptions o;
    o.seconds = std::min(600.0, a.seconds + 1.0);
    anim->name = "pman-walk";
    return PmanWalk(o, &anim->skeleton, &anim->motion, truth);
  }
  if (a.motion.rfind("builtin:", 0) == 0)
    return Status::Error(a.motion + ": unknown builtin (have: builtin:pman-walk)");
  return ReadAnimationFile(a.motion, anim);
}

// Worst |height above the floor| of the lowest foot point over the planted
// frames, mm. Planted frames: the builtin walk's analytic stance phases when
// known (independent of the retarget), else the retarget's detected contacts;
// `skip` frames at each end of a contact (the IK's fade in and out) are left out.
double PlantedFootError(const Skeleton& s, const Motion& m, const GroundSurface& g, const RetargetSummary& summary,
                        const PmanWalkTruth& truth, int skip, int* frames) {
  const char* names[2][2] = {{"toe_l", "ankle_l"}, {"toe_r", "ankle_r"}};
  std::vector<std::pair<int, std::pair<int, int>>> contacts;  // foot, [first, last]
  if (!truth.planted[0].empty()) {
    for (int foot = 0; foot < 2; ++foot) {
      const std::vector<uint8_t>& p = truth.planted[foot];
      for (int f = 0; f < static_cast<int>(p.size());) {
        if (!p[f]) {
          ++f;
          continue;
        }
        int e = f;
        while (e + 1 < static_cast<int>(p.size()) && p[e + 1]) ++e;
        contacts.push_back({foot, {f, e}});
        f = e + 1;
      }
    }
  } else {
    for (const auto& c : summary.contacts)
      contacts.push_back({std::clamp(c.foot, 0, 1), {c.first_frame, c.last_frame}});
  }
  double worst = 0;
  *frames = 0;
  std::vector<Rigid3d> w;
  for (const auto& [foot, span] : contacts) {
    int j = s.FindJoint(names[foot][0]);
    if (j < 0) j = s.FindJoint(names[foot][1]);
    if (j < 0) continue;
    for (int f = span.first + skip; f <= span.second - skip && f < m.num_frames; ++f) {
      ForwardKinematics(s, m, f, &w);
      worst = std::max(worst, std::abs(g.HeightAbove(w[j].translation)) * 1000.0);
      ++*frames;
    }
  }
  return worst;
}

int Run(const PlayArgs& a, bool seconds_given) {
  if (a.window && !PlaybackWindow::Available())
    return ReportError(
        "play: --window: this build has no window support (configure with libsdl2-dev installed); "
        "render offscreen with --out VIDEO.mp4");
  if (a.window) {
    const char* x11 = std::getenv("DISPLAY");
    const char* wayland = std::getenv("WAYLAND_DISPLAY");
    if ((!x11 || !*x11) && (!wayland || !*wayland))
      return ReportError("play: --window: no display (DISPLAY is not set); render offscreen with --out VIDEO.mp4");
  }
  if (a.out.empty() && !a.window) return ReportError("play: --out is required (or --window where a display exists)");
  int w = 0, h = 0;
  char x = 0, extra = 0;
  if (std::sscanf(a.size.c_str(), "%d%c%d%c", &w, &x, &h, &extra) != 3 || (x != 'x' && x != 'X') || w < 16 || h < 16 ||
      w > 7680 || h > 4320)
    return ReportError("--size: '" + a.size + "' is not WxH within 16x16 .. 7680x4320");
  if (!(a.fps >= 1 && a.fps <= 240)) return ReportError("--fps: must be in [1, 240]");
  if (!(a.seconds > 0 && a.seconds <= 600)) return ReportError("--seconds: must be in (0, 600]");
  TorusCameraKind camera = TorusCameraKind::kFollow;
  if (!ParseTorusCamera(a.camera, &camera))
    return ReportError("--camera: '" + a.camera + "' must be follow, pov or orbit");
  if (!a.inset.empty() && a.inset != "pov") return ReportError("--inset: '" + a.inset + "' must be pov");
  if (a.jump != "space-time" && a.jump != "ballistic")
    return ReportError("--jump: '" + a.jump + "' must be space-time or ballistic");
  if (!a.jump_direction.empty() && a.jump_direction.size() != 3)
    return ReportError("--jump-direction: needs three numbers X,Y,Z");

  TorusPlayerOptions po;
  po.width = w;
  po.height = h;
  po.msaa_samples = a.msaa;
  po.camera = camera;
  po.inset_pov = a.inset == "pov";
  po.scene.torus.major = a.major;
  po.scene.torus.minor = a.minor;
  po.jump.enabled = !a.no_jump;
  po.jump.space_time = a.jump == "space-time";
  po.jump.spin = a.jump_spin;
  if (a.jump_direction.size() == 3)
    po.jump.scripted_direction = Eigen::Vector3d(a.jump_direction[0], a.jump_direction[1], a.jump_direction[2]);
  std::string why;
  if (!po.IsValid(&why)) return ReportError("play: " + why);

  Animation anim;
  PmanWalkTruth truth;
  Status st = LoadMotion(a, &anim, &truth);
  if (!st.ok()) return ReportError(st.message());
  Motion wrapped = anim.motion;
  st = WrapMotionOntoRing(po.scene.torus, po.character_u0, &wrapped, a.lane);
  if (!st.ok()) return ReportError(a.motion + ": " + st.message());
  {  // the legs whose feet the space-time jump holds, by body part whatever the names
    const std::vector<BodyRole> roles = ClassifyJoints(anim.skeleton);
    const BodyRole parts[2][3] = {{BodyRole::kThighL, BodyRole::kShinL, BodyRole::kFootL},
                                  {BodyRole::kThighR, BodyRole::kShinR, BodyRole::kFootR}};
    for (int leg = 0; leg < 2; ++leg)
      for (int k = 0; k < 3; ++k) po.jump.legs[leg][k] = FindRole(roles, parts[leg][k]);
  }
  RetargetOptions ro;
  ro.ground = po.scene.torus.Ground();
  ro.foot_ik = !a.no_foot_ik;
  Motion played;
  RetargetSummary rs;
  st = RetargetMotion(anim.skeleton, wrapped, anim.skeleton, ro, &played, &rs);
  if (!st.ok()) return ReportError(a.motion + ": retarget onto the torus: " + st.message());
  int planted = 0;
  const double foot_mm = PlantedFootError(anim.skeleton, played, ro.ground, rs, truth, ro.blend_frames / 2, &planted);

  if (a.threads > 0) ::setenv("LP_NUM_THREADS", std::to_string(a.threads).c_str(), 1);
  std::unique_ptr<GlContext> context;
  st = GlContext::Create(16, 16, &context);
  if (!st.ok()) return ReportError(st.message());
  int code = 0;
  {
    TorusPlayer player;
    // Every mesh of the character is drawn; a clip with no skin (BVH, a solved
    // take) gets a person's volume.
    std::vector<SkinnedMesh> meshes;
    st = CharacterMeshes(anim, &meshes);
    if (!st.ok()) return ReportError(a.motion + ": " + st.message());
    st = player.Create(po, anim.skeleton, played, meshes);
    if (!st.ok()) return ReportError(st.message());

    TorusFrameWriter writer;
    if (!a.out.empty()) {
      st = writer.Open(a.out, w, h, a.fps);
      if (!st.ok()) return ReportError(st.message());
    }
    PlaybackWindow window;
    if (a.window) {
      st = window.Open("mocap play: " + a.motion, w, h);
      if (!st.ok()) return ReportError("play: --window: " + st.message());
      std::printf("play: window %dx%d: click the floor to jump there, C switches camera, space pauses, Esc quits\n", w,
                  h);
      std::fflush(stdout);
    }
    // A window without --seconds plays until it is closed.
    const bool until_closed = a.window && !seconds_given;
    // Without --seconds a clip plays once, for its own length (its last frame
    // included); the builtin walk is made as long as asked (8 s by default).
    const bool builtin = a.motion.rfind("builtin:", 0) == 0;
    const double clip_seconds = anim.motion.duration();
    const int clip_frames = static_cast<int>(std::floor(clip_seconds * a.fps + 1e-9)) + 1;
    const int frames = seconds_given || builtin ? static_cast<int>(std::lround(a.seconds * a.fps)) : clip_frames;
    std::vector<unsigned char> rgba(static_cast<size_t>(w) * h * 4);
    const auto t0 = std::chrono::steady_clock::now();
    const auto frame_period = std::chrono::duration<double>(1.0 / a.fps);
    int shown = 0, clicks = 0;
    bool paused = false;
    for (int f = 0; st.ok() && (until_closed || shown < frames); ++f) {
      if (f > 0 && !paused) player.Advance(1.0 / a.fps);
      st = player.Render(rgba.data(), rgba.size());
      if (st.ok() && !a.out.empty() && !paused) st = writer.Write(rgba.data());
      if (!paused) ++shown;
      if (!st.ok() || !a.window) continue;
      st = window.Present(rgba.data());
      const WindowInput in = window.Poll();
      for (const WindowInput::Click& c : in.clicks) {
        ++clicks;
        Eigen::Vector3d p;
        const bool ok = player.JumpTowardsPixel(c.x, c.y, &p);
        if (ok)
          std::printf("play: click at (%d, %d), t=%.3f s: jump towards (%.3f, %.3f, %.3f)\n", c.x, c.y, player.time(),
                      p.x(), p.y(), p.z());
        else
          std::printf("play: click at (%d, %d), t=%.3f s: no floor direction there\n", c.x, c.y, player.time());
        std::fflush(stdout);
      }
      if (in.toggle_camera)  // follow -> pov -> orbit -> follow
        player.SetCamera(player.camera() == TorusCameraKind::kFollow ? TorusCameraKind::kPov
                         : player.camera() == TorusCameraKind::kPov  ? TorusCameraKind::kOrbit
                                                                     : TorusCameraKind::kFollow);
      if (in.toggle_pause) paused = !paused;
      if (in.quit) break;
      // Real time: each frame waits for its slot; a slow frame delays the rest (no frames are skipped).
      const auto due = t0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(frame_period * (f + 1));
      if (std::chrono::steady_clock::now() < due) std::this_thread::sleep_until(due);
    }
    if (st.ok() && !a.out.empty()) st = writer.Finish();
    if (!st.ok()) return ReportError(st.message());
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const std::string codec = writer.codec();
    if (!a.report.empty()) {
      nlohmann::json entry = {{"stage", "play"},
                              {"status", "ok"},
                              {"motion", a.motion},
                              {"output", a.out},
                              {"frames", shown},
                              {"window", a.window},
                              {"clicks", clicks},
                              {"click_jumps", player.character().requested_jumps()},
                              {"width", w},
                              {"height", h},
                              {"fps", a.fps},
                              {"codec", codec},
                              {"camera", a.camera},
                              {"inset", a.inset},
                              {"seconds", shown / a.fps},
                              {"clip_seconds", clip_seconds},
                              {"looped", !builtin && shown > clip_frames},
                              {"camera_cuts", player.follow_camera().cuts()},
                              {"jumps", player.character().jumps()},
                              {"jump_model", a.jump},
                              {"jump_effort", player.character().last_effort()},
                              {"jump_effort_ballistic_blend", player.character().last_ballistic_effort()},
                              {"render_seconds", secs},
                              {"render_fps", secs > 0 ? shown / secs : 0.0},
                              {"feet_planted_max_mm", foot_mm},
                              {"planted_frames", planted},
                              {"torus_major_m", a.major},
                              {"torus_minor_m", a.minor},
                              {"foot_ik", ro.foot_ik}};
      if (Status rs_st = UpdateReportStage(a.report, entry); !rs_st.ok()) return ReportError(rs_st.message());
    }
    std::printf("play: %s: %d frames %dx%d at %g fps (%s), camera %s, jumps %d (%d from clicks), %.1f frames/s\n",
                a.out.empty() ? "window" : a.out.c_str(), shown, w, h, a.fps, a.out.empty() ? "shown" : codec.c_str(),
                a.camera.c_str(), player.character().jumps(), player.character().requested_jumps(),
                secs > 0 ? shown / secs : 0.0);
    std::printf("play: retarget: %s\n", rs.OneLine().c_str());
    std::printf("play: feet_planted_max_mm=%.3f over %d contact frames (torus %g/%g m, lane %g m, foot IK %s)\n",
                foot_mm, planted, a.major, a.minor, a.lane, ro.foot_ik ? "on" : "off");
  }
  context.reset();
  return code;
}

}  // namespace

void RegisterPlay(CLI::App& app, int* exit_code) {
  CLI::App* cmd = app.add_subcommand(
      "play", "Play a motion in the torus scene: offscreen to a video or PNG folder, or in a window");
  auto a = std::make_shared<PlayArgs>();
  cmd->add_option("MOTION", a->motion, "Motion: .bvh .glb .gltf, or builtin:pman-walk")->required();
  cmd->add_option(
      "--out", a->out,
      "Output (optional with --window): VIDEO.mp4 (H.264, else mp4v), .mkv (FFV1), .avi (MJPG), or a PNG folder");
  cmd->add_option("--size", a->size, "Image size WxH (default 640x360)");
  CLI::Option* seconds = cmd->add_option(
      "--seconds", a->seconds,
      "Length in seconds (default: the clip's own length, once; 8 for builtin:pman-walk; longer than the clip "
      "loops it, walking on round the ring; a window without it plays until closed)");
  cmd->add_option("--camera", a->camera,
                  "follow (third person, the whole character in frame), pov (the character's view of the ball) or "
                  "orbit (a lap of the ring); default follow");
  cmd->add_option("--inset", a->inset, "pov: the character's view as a picture-in-picture, top right");
  cmd->add_option("--jump", a->jump,
                  "space-time (a crouch, take-off, flight and landing of least effort, feet held; default) or "
                  "ballistic (launched at once, the offset faded after)");
  cmd->add_option("--fps", a->fps, "Frames per second (default 30)");
  cmd->add_option("--msaa", a->msaa, "0 or 4 samples (default 0)");
  cmd->add_option("--threads", a->threads, "llvmpipe render threads (LP_NUM_THREADS; default all cores)");
  cmd->add_option("--torus", a->major, "Torus ring radius, metres (default 6)");
  cmd->add_option("--tube", a->minor, "Torus tube radius, metres (default 2.5)");
  cmd->add_option("--lane", a->lane, "Walk this far off the tube's bottom line, metres (default 0)");
  cmd->add_option("--jump-spin", a->jump_spin, "Spin about the up axis at take-off, rad/s (default 0)");
  cmd->add_option("--jump-direction", a->jump_direction, "Scripted jump direction X,Y,Z (default: away from the ball)")
      ->delimiter(',');
  cmd->add_flag("--no-jump", a->no_jump, "No automatic jump out of the ball's way (a click in the window still jumps)");
  cmd->add_flag("--no-foot-ik", a->no_foot_ik, "Skip the retarget's foot IK on the torus floor");
  cmd->add_flag(
      "--window", a->window,
      "Play in a window as well (needs a display): click the floor to jump there, C camera, space pause, Esc quit");
  cmd->add_option("--report", a->report, "report.json to add the play entry to (default: none)");
  cmd->callback([a, exit_code, seconds]() { *exit_code = Run(*a, seconds->count() > 0); });
}

}  // namespace mocap::app
