#include "solve/donor_fill.h"

#include <cmath>

namespace mocap {

bool DonorFillOptions::IsValid(std::string* error) const {
  auto fail = [&](const char* why) {
    if (error) *error = why;
    return false;
  };
  if (!(tolerance > 0) || !std::isfinite(tolerance)) return fail("donor fill tolerance must be > 0");
  if (min_frames < 1) return fail("donor fill min_frames must be >= 1");
  if (!(min_acceleration >= 0) || !std::isfinite(min_acceleration))
    return fail("donor fill min_acceleration must be >= 0");
  return true;
}

std::vector<DonorFill> FindDonorFills(const MarkerTrajectories& markers, const DonorFillOptions& options) {
  std::vector<DonorFill> fills;
  const int nf = markers.num_frames, nm = markers.num_markers();
  if (nf < 3) return fills;
  // Second difference of marker k at frame f (f in 1..nf-2); NaN when a sample is missing.
  auto second = [&](int k, int f) -> Eigen::Vector3d {
    if (!markers.valid(f - 1, k) || !markers.valid(f, k) || !markers.valid(f + 1, k))
      return Eigen::Vector3d::Constant(NAN);
    return markers.position(f + 1, k) - 2 * markers.position(f, k) + markers.position(f - 1, k);
  };
  std::vector<Eigen::Vector3d> acc(static_cast<size_t>(nf) * nm, Eigen::Vector3d::Constant(NAN));
  for (int k = 0; k < nm; ++k)
    for (int f = 1; f + 1 < nf; ++f) acc[static_cast<size_t>(f) * nm + k] = second(k, f);
  for (int a = 0; a < nm; ++a)
    for (int b = a + 1; b < nm; ++b) {
      // Runs of frames f whose second difference of (a - b) is within tolerance:
      // the samples f - 1 .. f + 1 lie on one line, so the filled frames are the
      // run itself, bounded by the gap's measured ends.
      int start = -1;
      double acc_sum = 0.0;
      auto close = [&](int end) {  // run start..end (inclusive)
        const int len = end - start + 1;
        // Bounded inside the data: a run that reaches the take's first or last
        // second difference is no gap between measured ends (e.g. two virtual
        // points of one segment, exact over the whole take).
        if (len >= options.min_frames && start > 1 && end < nf - 2 && acc_sum / len >= options.min_acceleration)
          fills.push_back({a, b, start, end});
        start = -1;
        acc_sum = 0.0;
      };
      for (int f = 1; f + 1 < nf; ++f) {
        const Eigen::Vector3d& da = acc[static_cast<size_t>(f) * nm + a];
        const Eigen::Vector3d& db = acc[static_cast<size_t>(f) * nm + b];
        const bool linear = da.allFinite() && db.allFinite() && (da - db).norm() <= options.tolerance;
        if (linear) {
          if (start < 0) start = f;
          acc_sum += da.norm();
        } else if (start >= 0) {
          close(f - 1);
        }
      }
      if (start >= 0) close(nf - 2);
    }
  return fills;
}

}  // namespace mocap
