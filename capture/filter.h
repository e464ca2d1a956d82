// Zero-lag Butterworth low-pass of marker trajectories (Winter's biomechanics
// filter).
//
// Design: a digital Butterworth low-pass of `order` (even, as second-order
// sections) by the bilinear transform with prewarping, Wc = 2 fs tan(pi fc' / fs),
// where fc' is the per-pass cutoff. Run forward then backward (filtfilt), the
// phase cancels (zero lag) and the magnitude squares: |H|^2, i.e. twice the
// order, and the -3 dB point of one pass (|H| = 1/sqrt2) becomes -6 dB. We
// correct as Winter does ("Biomechanics and Motor Control of Human Movement",
// 4th ed., sec. 3.4.4.3): the per-pass cutoff is fc' = fc / C with
// C = (2^(1/n) - 1)^(1/(2 order)), n = 2 passes (C = 0.802 for order 2), so the
// cascade's -3 dB point is at `cutoff_hz`. The correction is applied to the
// prewarped analogue cutoff, tan(pi fc' / fs) = tan(pi fc / fs) / C, so the
// combined gain at cutoff_hz is 1/sqrt2 exactly (to rounding) at any fc < fs/2.
//
// Application: per marker, per contiguous run of valid samples (anything but
// kMissing), each axis. Each run is padded at both ends by odd reflection
// (2 x[0] - x[k], scipy filtfilt's 'odd' padding) of max(3 (order + 1),
// 2 fs / fc') samples (scipy's default length, or two periods of the per-pass
// cutoff, whichever is longer), or run length - 1 if shorter, and each section
// starts in its steady state for the first padded value (scipy's sosfilt_zi),
// so edge transients stay small.
// Runs shorter than min_run_samples are left untouched. Touched kMeasured
// samples become kFiltered; kFilled samples are smoothed too (they lie inside
// runs) but stay kFilled, so a filled sample is never reported as measured;
// kFiltered samples are filtered again (the caller's choice).
#pragma once

#include <string>
#include <vector>

#include "data/marker_trajectories.h"
#include "data/status.h"

namespace mocap {

struct ButterworthOptions {
  double cutoff_hz = 6;            // the cascade's -3 dB frequency, Hz; > 0 and < half the frame rate
  int order = 2;                   // of one pass; even, 2..8
  bool correct_for_passes = true;  // Winter's correction (above); false: -3 dB of one pass at cutoff_hz
  int min_run_samples = 0;         // runs shorter are untouched; 0 = auto: 3 * (order + 1) + 1
  bool IsValid(std::string* error) const;
};

// One biquad section, difference equation
// y[k] = b0 x[k] + b1 x[k-1] + b2 x[k-2] - a1 y[k-1] - a2 y[k-2].
struct Biquad {
  double b0 = 1, b1 = 0, b2 = 0, a1 = 0, a2 = 0;
};

// The sections of one pass for sample rate `frame_rate_hz` and per-pass
// cutoff `pass_cutoff_hz` (no Winter correction here: it is applied by the
// caller). Unity gain at DC. Empty when the arguments are out of range.
std::vector<Biquad> DesignButterworthLowPass(int order, double pass_cutoff_hz, double frame_rate_hz);

// The per-pass cutoff that `options` uses at `frame_rate_hz` (fc / C, or fc).
double ButterworthPassCutoffHz(const ButterworthOptions& options, double frame_rate_hz);

// Zero-phase filtering of one signal in place, odd padding of `pad` samples
// each end (capped at size - 1). False (unchanged) for fewer than 2 samples.
bool FiltFilt(const std::vector<Biquad>& sections, int pad, std::vector<double>* signal);

// Filters `markers` in place. Fails (one line, nothing changed) on invalid
// options, invalid trajectories or a cutoff at or above half the frame rate.
Status ButterworthFilter(const ButterworthOptions& options, MarkerTrajectories* markers,
                         int* samples_touched = nullptr);

}  // namespace mocap
