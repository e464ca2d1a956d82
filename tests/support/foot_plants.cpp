#include "tests/support/foot_plants.h"

#include <algorithm>

namespace mocap::testing {

std::vector<std::pair<int, int>> PlantedRuns(const std::vector<std::vector<Rigid3d>>& w, int ankle, int toe,
                                             double rate) {
  const int n = static_cast<int>(w.size());
  // Each joint's "floor": the 10th percentile of its height over the clip.
  auto level = [&](int j) {
    std::vector<double> y;
    for (int f = 0; f < n; ++f) y.push_back(w[f][j].translation.y());
    std::sort(y.begin(), y.end());
    return y[n / 10];
  };
  const double lo_a = level(ankle), lo_t = level(toe);
  std::vector<std::pair<int, int>> runs;
  int start = -1;
  for (int f = 0; f <= n; ++f) {
    bool planted = false;
    if (f > 0 && f + 1 < n) {
      const double va = (w[f + 1][ankle].translation - w[f - 1][ankle].translation).norm() * rate / 2;
      const double vt = (w[f + 1][toe].translation - w[f - 1][toe].translation).norm() * rate / 2;
      planted = va < 0.15 && vt < 0.15 && w[f][ankle].translation.y() < lo_a + 0.03 &&
                w[f][toe].translation.y() < lo_t + 0.03;
    }
    if (planted && start < 0) start = f;
    if (!planted && start >= 0) {
      if (f - start >= 5) runs.emplace_back(start, f - 1);
      start = -1;
    }
  }
  return runs;
}

}  // namespace mocap::testing
