// The whole pipeline on one take, as `mocap run` does it (app/run.cpp): shared
// with `mocap demo`, which synthesises a take first.
#pragma once

#include <string>

namespace mocap::app {

struct RunArgs {
  std::string take, rig, out;
  bool force = false;            // redo stages whose outputs are newer than their inputs
  double seconds = 0;            // play: 0 = play's own default (8 s)
  std::string size = "640x360";  // play: video size
  bool html = true;              // write out/report.html at the end
};

// Runs calibrate (when take/cameras.yaml is absent), track, solve, retarget and
// play as child processes of this executable, then writes report.html.
// Prints one progress line per stage on stdout. Returns the exit code: 0, 1
// (a stage failed its quality gate) or 2 (bad input; the stage said why).
int RunPipeline(const RunArgs& args);

}  // namespace mocap::app
