#include "retarget/foot_contacts.h"

#include <algorithm>
#include <cmath>

namespace mocap {

bool FootContactOptions::IsValid(std::string* error) const {
  auto fail = [error](const char* why) {
    if (error) *error = why;
    return false;
  };
  if (!(std::isfinite(height_on) && std::isfinite(height_off) && height_on >= 0 && height_off >= height_on))
    return fail("contact heights: need 0 <= height_on <= height_off");
  if (!(std::isfinite(speed_on) && std::isfinite(speed_off) && speed_on >= 0 && speed_off >= speed_on))
    return fail("contact speeds: need 0 <= speed_on <= speed_off");
  if (min_frames < 1) return fail("min_frames must be >= 1");
  if (!(floor_percentile >= 0 && floor_percentile < 1)) return fail("floor_percentile must be in [0, 1)");
  return true;
}

Status DetectFootContacts(const GroundSurface& ground, double frame_rate,
                          const std::vector<std::vector<Eigen::Vector3d>>& points, const FootContactOptions& options,
                          FootContactTrack* out) {
  std::string why;
  if (!options.IsValid(&why)) return Status::Error("foot contacts: " + why);
  if (!ground.IsValid(&why)) return Status::Error("foot contacts: ground: " + why);
  if (!(frame_rate > 0) || !std::isfinite(frame_rate)) return Status::Error("foot contacts: frame rate must be > 0");
  const int n = static_cast<int>(points.size());
  if (n == 0 || points[0].empty()) return Status::Error("foot contacts: no frames or no foot points");
  for (const auto& p : points)
    if (p.size() != points[0].size()) return Status::Error("foot contacts: foot point count varies between frames");

  FootContactTrack track;
  const size_t np = points[0].size();
  std::vector<std::vector<double>> h(np, std::vector<double>(n));
  track.lowest.assign(n, 1e300);
  for (int f = 0; f < n; ++f)
    for (size_t i = 0; i < np; ++i) {
      h[i][f] = ground.HeightAbove(points[f][i]);
      track.lowest[f] = std::min(track.lowest[f], h[i][f]);
    }
  track.height.assign(n, -1e300);
  track.speed.assign(n, 0.0);
  track.floor_level = 1e300;
  for (size_t i = 0; i < np; ++i) {
    std::vector<double> sorted = h[i];
    const size_t k = std::min(sorted.size() - 1, static_cast<size_t>(options.floor_percentile * sorted.size()));
    std::nth_element(sorted.begin(), sorted.begin() + k, sorted.end());
    const double level = sorted[k];
    track.floor_level = std::min(track.floor_level, level);
    track.point_floor_levels.push_back(level);
    for (int f = 0; f < n; ++f) {
      track.height[f] = std::max(track.height[f], h[i][f] - level);
      const int a = std::max(0, f - 1), b = std::min(n - 1, f + 1);
      if (b > a) track.speed[f] = std::max(track.speed[f], (points[b][i] - points[a][i]).norm() * frame_rate / (b - a));
    }
  }
  bool in = false;
  int start = 0;
  auto close = [&](int last) {
    if (last - start + 1 >= options.min_frames) track.contacts.push_back({start, last});
  };
  for (int f = 0; f < n; ++f) {
    const double hf = track.height[f], v = track.speed[f];
    if (!in && hf < options.height_on && v < options.speed_on) {
      in = true;
      start = f;
    } else if (in && (hf > options.height_off || v > options.speed_off)) {
      in = false;
      close(f - 1);
    }
  }
  if (in) close(n - 1);
  *out = std::move(track);
  return Status::Ok();
}

}  // namespace mocap
