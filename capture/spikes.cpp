#include "capture/spikes.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace mocap {

bool SpikeOptions::IsValid(std::string* error) const {
  if (!(floor_m > 0) || !std::isfinite(floor_m)) return *error = "spike floor_m must be finite and > 0", false;
  if (!(sigma >= 0) || !std::isfinite(sigma)) return *error = "spike sigma must be finite and >= 0", false;
  return true;
}

Status RemoveSpikes(const MarkerSet& marker_set, const SpikeOptions& options, MarkerTrajectories* markers,
                    int* removed) {
  std::string why;
  if (!options.IsValid(&why)) return Status::Error(why);
  MOCAP_RETURN_IF_ERROR(markers->Validate());
  if (removed) *removed = 0;
  if (!options.enabled) return Status::Ok();
  MarkerTrajectories& m = *markers;
  const int n = m.num_markers(), frames = m.num_frames;
  if (frames < 3) return Status::Ok();

  // Same-segment partners, by the marker set.
  std::vector<std::string> segment(n);
  for (int k = 0; k < n; ++k)
    if (const int d = marker_set.Find(m.labels[k]); d >= 0) segment[k] = marker_set.markers[d].segment;
  std::vector<std::vector<int>> partners(n);
  for (int a = 0; a < n; ++a)
    for (int b = 0; b < n; ++b)
      if (a != b && !segment[a].empty() && segment[a] == segment[b]) partners[a].push_back(b);

  auto measured = [&](int f, int k) { return f >= 0 && f < frames && m.state(f, k) == SampleState::kMeasured; };
  auto sigma_of = [&](int f, int k) {
    if (m.uncertainty.empty()) return 0.0;
    const double u = m.uncertainty[m.Index(f, k)];
    return std::isfinite(u) ? u : 0.0;
  };
  // Departure from the track's own cubic (or midpoint); NaN where undefined.
  std::vector<double> departure(static_cast<size_t>(frames) * n, NAN);
  for (int f = 1; f + 1 < frames; ++f)
    for (int k = 0; k < n; ++k) {
      if (!measured(f - 1, k) || !measured(f, k) || !measured(f + 1, k)) continue;
      Eigen::Vector3d expected;
      if (measured(f - 2, k) && measured(f + 2, k))
        expected =
            (-m.position(f - 2, k) + 4 * m.position(f - 1, k) + 4 * m.position(f + 1, k) - m.position(f + 2, k)) / 6;
      else
        expected = (m.position(f - 1, k) + m.position(f + 1, k)) / 2;
      departure[m.Index(f, k)] = (m.position(f, k) - expected).norm();
    }

  std::vector<size_t> spikes;
  for (int f = 1; f + 1 < frames; ++f)
    for (int a = 0; a < n; ++a) {
      const double r = departure[m.Index(f, a)];
      if (!std::isfinite(r) || partners[a].empty()) continue;
      const double ua = sigma_of(f, a);
      if (r <= options.floor_m + options.sigma * 1.4 * ua) continue;
      bool local_max = true;
      for (int g = std::max(0, f - 2); g <= std::min(frames - 1, f + 2) && local_max; ++g)
        if (g != f && departure[m.Index(g, a)] > r) local_max = false;
      if (!local_max) continue;
      bool jumped = false;
      for (int b : partners[a]) {
        if (jumped) break;
        if (!measured(f - 1, b) || !measured(f, b) || !measured(f + 1, b)) continue;
        if (!(departure[m.Index(f, b)] < r)) continue;  // b may be the one that left
        auto dist = [&](int g) { return (m.position(g, a) - m.position(g, b)).norm(); };
        const double jump = std::abs(dist(f) - (dist(f - 1) + dist(f + 1)) / 2);
        const double ub = sigma_of(f, b);
        jumped = jump > options.floor_m + options.sigma * 1.22 * std::sqrt(ua * ua + ub * ub);
      }
      if (jumped) spikes.push_back(m.Index(f, a));
    }
  for (size_t i : spikes) {
    m.states[i] = SampleState::kMissing;
    m.positions[i] = Eigen::Vector3d::Constant(NAN);
    if (!m.uncertainty.empty()) m.uncertainty[i] = NAN;
  }
  if (removed) *removed = static_cast<int>(spikes.size());
  return Status::Ok();
}

}  // namespace mocap
