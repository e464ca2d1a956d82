// Gap filling from the solved skeleton ("kinematic fill"): the take's markers
// are solved (the subject first calibrated to the take, by default), and a
// gap of up to max_gap_s in a marker the subject's marker set knows is filled
// with that marker's position on the solved skeleton, wherever the skeleton
// demonstrably follows the marker around the gap.
//
// Per gap (a run of samples that are neither kMeasured nor kFiltered, with
// one that is on each side; runs at the take's ends are not gaps): the
// marker's solve residual |model - measured| over the measured samples
// within max(n, 10) frames of the gap (n its length; at least 4 samples) must
// have an RMS <= max_residual_m, and the marker's place must be fixed without
// it (its segment's joint centre and other markers span a plane, or it lies
// on the line they span, or markers below the segment see its turn: a
// wrist's finger marker, off the line of the two wrist markers, is the only
// one that sees the hand turn about it, and fits itself); else the gap is
// left as it was (missing, or as the capture stage filled it) and counted
// untrusted. The fill is the model
// position plus the residual at the gap's two ends blended linearly across it,
// so it meets both ends. It replaces a capture fill (rigid, pattern or spline)
// of the same samples: the solve uses every other marker of the body, where
// those use one segment or one marker's own samples. Only measured samples
// enter the solve; filled samples never do.
//
// On studio takes (the solve's own model) it follows what the capture's fills
// cannot: a shank or foot in swing, every 0.3 s hole of the 8-camera round
// trip (tests/capture/roundtrip_test.cpp). On real takes a marker the rigid
// model fits worse than max_residual_m keeps the capture's fill.
#pragma once

#include <string>

#include "data/marker_trajectories.h"
#include "data/status.h"
#include "solve/solve.h"

namespace mocap {

struct ModelFillOptions {
  double max_gap_s = 0.3;         // > 0, <= 60; longer gaps are left as they are
  double max_residual_m = 0.002;  // > 0: the marker's solve residual RMS around the gap
  bool calibrate = true;          // calibrate the subject to the take first
  SubjectCalibrationOptions calibration;
  SolveOptions solve;
  bool IsValid(std::string* error) const;
};

struct ModelFillSummary {
  int gaps_found = 0;      // interior gaps up to max_gap_s in markers of the subject's set
  int gaps_filled = 0;     // of those, filled from the model
  int gaps_replaced = 0;   // of the filled, ones the capture stage had filled
  int gaps_untrusted = 0;  // left as they were: the residual around them above max_residual_m
  int samples_filled = 0;
  double solve_rms = 0.0;  // m, the solve's marker RMS over the measured samples
  std::string OneLine() const;
};

// Fills `markers` in place (nothing changed on failure: invalid options, a
// subject that does not validate, or a take the solve or calibration refuses).
Status FillGapsFromModel(const Subject& initial, const ModelFillOptions& options, MarkerTrajectories* markers,
                         ModelFillSummary* summary = nullptr);

}  // namespace mocap
