#include "capture/filter.h"

#include <algorithm>
#include <cmath>

namespace mocap {

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr int kPasses = 2;  // forward + backward

int PadLength(int order) { return 3 * (order + 1); }  // scipy filtfilt's default for these sections
}  // namespace

bool ButterworthOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& why) {
    if (error) *error = why;
    return false;
  };
  if (!std::isfinite(cutoff_hz) || cutoff_hz <= 0) return fail("cutoff_hz must be finite and > 0");
  if (order < 2 || order > 8 || order % 2 != 0) return fail("order must be even, 2..8");
  if (min_run_samples < 0) return fail("min_run_samples must be >= 0");
  return true;
}

std::vector<Biquad> DesignButterworthLowPass(int order, double pass_cutoff_hz, double frame_rate_hz) {
  if (order < 2 || order > 8 || order % 2 != 0) return {};
  if (!(frame_rate_hz > 0) || !std::isfinite(frame_rate_hz)) return {};
  if (!(pass_cutoff_hz > 0) || !(pass_cutoff_hz < 0.5 * frame_rate_hz)) return {};
  // Prewarped analogue cutoff over 2 fs (the bilinear transform's 2 fs cancels).
  const double k = std::tan(kPi * pass_cutoff_hz / frame_rate_hz), k2 = k * k;
  std::vector<Biquad> sections;
  for (int i = 0; i < order / 2; ++i) {
    // Analogue section 1 / (S^2 + c S + 1), conjugate poles at angle
    // (2i + 1) pi / (2 order) from the negative real axis.
    const double c = 2 * std::cos((2 * i + 1) * kPi / (2 * order));
    const double a0 = 1 + c * k + k2;
    Biquad q;
    q.b0 = k2 / a0;
    q.b1 = 2 * k2 / a0;
    q.b2 = k2 / a0;
    q.a1 = 2 * (k2 - 1) / a0;
    q.a2 = (1 - c * k + k2) / a0;
    sections.push_back(q);
  }
  return sections;
}

double ButterworthPassCutoffHz(const ButterworthOptions& options, double frame_rate_hz) {
  if (!options.correct_for_passes) return options.cutoff_hz;
  // Winter: C = (2^(1/passes) - 1)^(1/(2 order)); tan(pi fc'/fs) = tan(pi fc/fs) / C.
  const double c = std::pow(std::pow(2.0, 1.0 / kPasses) - 1, 1.0 / (2 * options.order));
  return frame_rate_hz / kPi * std::atan(std::tan(kPi * options.cutoff_hz / frame_rate_hz) / c);
}

namespace {

// Direct form II transposed, sections in cascade, each starting in its steady
// state for a constant input `x0` (every section has unity DC gain).
void Cascade(const std::vector<Biquad>& sections, std::vector<double>* signal) {
  if (signal->empty()) return;
  const double x0 = signal->front();
  for (const Biquad& q : sections) {
    double z1 = (1 - q.b0) * x0, z2 = (q.b2 - q.a2) * x0;
    for (double& v : *signal) {
      const double x = v, y = q.b0 * x + z1;
      z1 = q.b1 * x - q.a1 * y + z2;
      z2 = q.b2 * x - q.a2 * y;
      v = y;
    }
  }
}

}  // namespace

bool FiltFilt(const std::vector<Biquad>& sections, int pad_samples, std::vector<double>* signal) {
  const int n = static_cast<int>(signal->size());
  if (sections.empty() || n < 2) return false;
  const int pad = std::clamp(pad_samples, 0, n - 1);
  const std::vector<double>& x = *signal;
  std::vector<double> ext;
  ext.reserve(n + 2 * pad);
  // Odd reflection about the end samples keeps value and slope continuous.
  for (int i = pad; i >= 1; --i) ext.push_back(2 * x[0] - x[i]);
  ext.insert(ext.end(), x.begin(), x.end());
  for (int i = n - 2; i >= n - 1 - pad; --i) ext.push_back(2 * x[n - 1] - x[i]);
  Cascade(sections, &ext);
  std::reverse(ext.begin(), ext.end());
  Cascade(sections, &ext);
  std::reverse(ext.begin(), ext.end());
  std::copy(ext.begin() + pad, ext.begin() + pad + n, signal->begin());
  return true;
}

Status ButterworthFilter(const ButterworthOptions& options, MarkerTrajectories* markers, int* samples_touched) {
  std::string why;
  if (!options.IsValid(&why)) return Status::Error("butterworth filter: options: " + why);
  if (!markers) return Status::Error("butterworth filter: no trajectories given");
  MOCAP_RETURN_IF_ERROR(markers->Validate());
  MarkerTrajectories& m = *markers;
  if (!(options.cutoff_hz < 0.5 * m.frame_rate))
    return Status::Error("butterworth filter: cutoff " + std::to_string(options.cutoff_hz) +
                         " Hz is not below half the frame rate (" + std::to_string(m.frame_rate) + " Hz)");
  const double pass_cutoff_hz = ButterworthPassCutoffHz(options, m.frame_rate);
  const std::vector<Biquad> sections = DesignButterworthLowPass(options.order, pass_cutoff_hz, m.frame_rate);
  // Two periods of the cutoff: the transient of a step (the steady-state start
  // cannot match a slope) has died to well under 1% by then.
  const int pad =
      std::max(PadLength(options.order), static_cast<int>(std::min(1e6, std::ceil(2 * m.frame_rate / pass_cutoff_hz))));
  if (sections.empty()) return Status::Error("butterworth filter: no design for these options");
  const int min_run = options.min_run_samples > 0 ? options.min_run_samples : PadLength(options.order) + 1;
  int touched = 0;
  std::vector<double> axis;
  for (int k = 0; k < m.num_markers(); ++k) {
    int f = 0;
    while (f < m.num_frames) {
      if (!m.valid(f, k)) {
        ++f;
        continue;
      }
      const int begin = f;
      while (f < m.num_frames && m.valid(f, k)) ++f;
      const int length = f - begin;
      if (length < min_run || length < 2) continue;
      for (int d = 0; d < 3; ++d) {
        axis.resize(length);
        for (int i = 0; i < length; ++i) axis[i] = m.position(begin + i, k)[d];
        FiltFilt(sections, pad, &axis);
        for (int i = 0; i < length; ++i) m.positions[m.Index(begin + i, k)][d] = axis[i];
      }
      for (int i = 0; i < length; ++i) {
        SampleState& state = m.states[m.Index(begin + i, k)];
        if (state == SampleState::kMeasured) state = SampleState::kFiltered;
      }
      touched += length;
    }
  }
  if (samples_touched) *samples_touched = touched;
  return Status::Ok();
}

}  // namespace mocap
