#include "capture/triangulation.h"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdio>
#include <map>
#include <utility>

namespace mocap {
namespace {

using Matrix34d = Eigen::Matrix<double, 3, 4>;

Matrix34d ProjectionMatrix(const Camera& camera) {
  Matrix34d rt;
  rt.leftCols<3>() = camera.cam_from_world.rotation.toRotationMatrix();
  rt.col(3) = camera.cam_from_world.translation;
  return camera.K * rt;
}

// Pixel of a world point under the chosen camera model; false behind the camera.
bool Reproject(const Camera& camera, const Eigen::Vector3d& point_in_world, bool use_distortion,
               Eigen::Vector2d* pixel) {
  if (use_distortion) return camera.Project(point_in_world, pixel);
  const Eigen::Vector3d p = camera.K * (camera.cam_from_world * point_in_world);
  if (!(p.z() > 0)) return false;
  *pixel = p.head<2>() / p.z();
  return true;
}

// Unweighted mean pixel distance (Pose2Sim's error); infinite when behind a camera.
double MeanError(const CameraRig& rig, const std::vector<Observation2d>& obs, const Eigen::Vector3d& x,
                 bool use_distortion) {
  double sum = 0;
  for (const Observation2d& o : obs) {
    Eigen::Vector2d pixel;
    if (!Reproject(rig.cameras[o.camera], x, use_distortion, &pixel)) return INFINITY;
    sum += (pixel - o.pixel).norm();
  }
  return obs.empty() ? INFINITY : sum / obs.size();
}

// 2n x 3 Jacobian of the reprojections (pixels per metre), central differences:
// the model is smooth and a 1e-6 m step is far below any scale in it.
bool ReprojectionJacobian(const CameraRig& rig, const std::vector<Observation2d>& obs, const Eigen::Vector3d& x,
                          bool use_distortion, Eigen::MatrixXd* jacobian) {
  constexpr double kStep = 1e-6;
  jacobian->resize(2 * obs.size(), 3);
  for (size_t i = 0; i < obs.size(); ++i) {
    const Camera& camera = rig.cameras[obs[i].camera];
    for (int k = 0; k < 3; ++k) {
      Eigen::Vector3d plus = x, minus = x;
      plus[k] += kStep;
      minus[k] -= kStep;
      Eigen::Vector2d p, m;
      if (!Reproject(camera, plus, use_distortion, &p) || !Reproject(camera, minus, use_distortion, &m)) return false;
      jacobian->block<2, 1>(2 * i, k) = (p - m) / (2 * kStep);
    }
  }
  return true;
}

// Weighted squared reprojection error; infinite behind a camera.
double WeightedCost(const CameraRig& rig, const std::vector<Observation2d>& obs, const Eigen::Vector3d& x,
                    bool use_distortion, Eigen::VectorXd* residual) {
  residual->resize(2 * obs.size());
  for (size_t i = 0; i < obs.size(); ++i) {
    Eigen::Vector2d pixel;
    if (!Reproject(rig.cameras[obs[i].camera], x, use_distortion, &pixel)) return INFINITY;
    residual->segment<2>(2 * i) = obs[i].weight * (pixel - obs[i].pixel);
  }
  return residual->squaredNorm();
}

void Refine(const CameraRig& rig, const std::vector<Observation2d>& obs, bool use_distortion, int iterations,
            Eigen::Vector3d* x) {
  Eigen::VectorXd residual, trial_residual;
  double cost = WeightedCost(rig, obs, *x, use_distortion, &residual);
  Eigen::MatrixXd jacobian;
  for (int it = 0; it < iterations && std::isfinite(cost); ++it) {
    if (!ReprojectionJacobian(rig, obs, *x, use_distortion, &jacobian)) return;
    for (size_t i = 0; i < obs.size(); ++i) jacobian.middleRows<2>(2 * i) *= obs[i].weight;
    const Eigen::Matrix3d jtj = jacobian.transpose() * jacobian;
    const Eigen::Vector3d step = jtj.ldlt().solve(-jacobian.transpose() * residual);
    if (!step.allFinite()) return;
    const Eigen::Vector3d trial = *x + step;
    const double trial_cost = WeightedCost(rig, obs, trial, use_distortion, &trial_residual);
    if (!(trial_cost < cost)) return;  // converged (or a step that does not help): keep the best
    *x = trial;
    cost = trial_cost;
    residual = trial_residual;
  }
}

struct Candidate {
  uint64_t mask = 0;  // bits over the indices of the observations vector
  Eigen::Vector3d x = Eigen::Vector3d::Constant(NAN);
  double error = INFINITY;
};

Candidate Solve(const CameraRig& rig, const std::vector<Observation2d>& all, uint64_t mask, bool use_distortion,
                std::vector<Observation2d>* scratch) {
  Candidate c;
  c.mask = mask;
  scratch->clear();
  for (size_t i = 0; i < all.size(); ++i)
    if (mask >> i & 1) scratch->push_back(all[i]);
  if (TriangulateDlt(rig, *scratch, use_distortion, &c.x)) c.error = MeanError(rig, *scratch, c.x, use_distortion);
  return c;
}

// Calls f(mask) for every subset of `of` with `size` bits set.
template <typename F>
void ForEachSubset(uint64_t of, int size, F&& f) {
  std::vector<int> bits;
  for (int i = 0; i < 64; ++i)
    if (of >> i & 1) bits.push_back(i);
  const int n = static_cast<int>(bits.size());
  if (size > n || size < 0) return;
  std::vector<int> pick(size);
  for (int i = 0; i < size; ++i) pick[i] = i;
  while (true) {
    uint64_t mask = 0;
    for (int i : pick) mask |= uint64_t{1} << bits[i];
    f(mask);
    int i = size - 1;
    while (i >= 0 && pick[i] == n - size + i) --i;
    if (i < 0) return;
    ++pick[i];
    for (int j = i + 1; j < size; ++j) pick[j] = pick[j - 1] + 1;
  }
}

int PopCount(uint64_t m) { return __builtin_popcountll(m); }

}  // namespace

bool TriangulationOptions::IsValid(std::string* error) const {
  if (!(max_reprojection_error_px > 0)) return *error = "max_reprojection_error_px must be > 0", false;
  if (min_cameras < 2) return *error = "min_cameras must be >= 2", false;
  if (refine_iterations < 0 || refine_iterations > 100) return *error = "refine_iterations must be in [0, 100]", false;
  if (!(pixel_noise_px > 0) || !std::isfinite(pixel_noise_px))
    return *error = "pixel_noise_px must be positive and finite", false;
  return true;
}

bool TrackTriangulationOptions::IsValid(std::string* error) const {
  if (!point.IsValid(error)) return false;
  if (!(min_confidence >= 0 && min_confidence <= 1)) return *error = "min_confidence must be in [0, 1]", false;
  if (!(frame_rate > 0) || !std::isfinite(frame_rate)) return *error = "frame_rate must be positive", false;
  if (max_gap_frames < 0) return *error = "max_gap_frames must be >= 0", false;
  return true;
}

Eigen::Vector2d UndistortPixel(const Camera& camera, const Eigen::Vector2d& pixel) {
  Eigen::Vector2d n;
  if (!camera.Undistort(pixel, &n)) return pixel;  // outside the lens model's invertible region: as measured
  return Eigen::Vector2d(camera.K(0, 0) * n.x() + camera.K(0, 1) * n.y() + camera.K(0, 2),
                         camera.K(1, 1) * n.y() + camera.K(1, 2));
}

bool TriangulateDlt(const CameraRig& rig, const std::vector<Observation2d>& observations, bool use_distortion,
                    Eigen::Vector3d* point_in_world) {
  if (observations.size() < 2) return false;
  Eigen::Matrix<double, Eigen::Dynamic, 4> a(2 * observations.size(), 4);
  for (size_t i = 0; i < observations.size(); ++i) {
    const Observation2d& o = observations[i];
    assert(o.camera >= 0 && o.camera < static_cast<int>(rig.cameras.size()));
    const Camera& camera = rig.cameras[o.camera];
    const Matrix34d p = ProjectionMatrix(camera);
    const Eigen::Vector2d uv = use_distortion ? UndistortPixel(camera, o.pixel) : o.pixel;
    a.row(2 * i) = o.weight * (p.row(0) - uv.x() * p.row(2));
    a.row(2 * i + 1) = o.weight * (p.row(1) - uv.y() * p.row(2));
  }
  const Eigen::JacobiSVD<Eigen::Matrix<double, Eigen::Dynamic, 4>> svd(a, Eigen::ComputeFullV);
  const Eigen::Vector4d h = svd.matrixV().col(3);
  if (!h.allFinite() || std::abs(h[3]) < 1e-12 * h.head<3>().norm() || h[3] == 0) return false;
  *point_in_world = h.head<3>() / h[3];
  return point_in_world->allFinite();
}

TriangulatedPoint TriangulatePoint(const CameraRig& rig, const std::vector<Observation2d>& observations,
                                   const TriangulationOptions& options) {
  TriangulatedPoint out;
  const int n = static_cast<int>(observations.size());
  if (n < options.min_cameras || n > 64) return out;
  const bool distortion = options.use_distortion;
  std::vector<Observation2d> scratch;
  scratch.reserve(n);
  const uint64_t all = n == 64 ? ~uint64_t{0} : (uint64_t{1} << n) - 1;
  Candidate best = Solve(rig, observations, all, distortion, &scratch);
  const bool subsets = options.search == TriangulationOptions::Search::kAllSubsets && n <= 12;
  // Each level has one camera fewer; Pose2Sim keeps the best of the level.
  for (int size = n - 1; best.error > options.max_reprojection_error_px && size >= options.min_cameras; --size) {
    Candidate level;
    auto consider = [&](uint64_t mask) {
      Candidate c = Solve(rig, observations, mask, distortion, &scratch);
      if (c.error < level.error) level = c;
    };
    if (subsets) {
      ForEachSubset(all, size, consider);
    } else {
      for (int i = 0; i < n; ++i)
        if (best.mask >> i & 1) consider(best.mask & ~(uint64_t{1} << i));
    }
    if (level.mask == 0) break;  // nothing at this level could be solved
    best = level;
  }
  out.point_in_world = best.x;
  out.reprojection_error_px = best.error;
  scratch.clear();
  for (int i = 0; i < n; ++i)
    if (best.mask >> i & 1) {
      scratch.push_back(observations[i]);
      out.cameras.push_back(observations[i].camera);
    }
  std::sort(out.cameras.begin(), out.cameras.end());
  out.cameras_excluded = n - PopCount(best.mask);
  if (!(best.error <= options.max_reprojection_error_px)) return out;
  if (options.refine_iterations > 0) {
    Refine(rig, scratch, distortion, options.refine_iterations, &out.point_in_world);
    out.reprojection_error_px = MeanError(rig, scratch, out.point_in_world, distortion);
  }
  out.ok = std::isfinite(out.reprojection_error_px);
  Eigen::MatrixXd jacobian;
  if (out.ok && ReprojectionJacobian(rig, scratch, out.point_in_world, distortion, &jacobian)) {
    const Eigen::Matrix3d information = jacobian.transpose() * jacobian;
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(information);
    if (eigen.info() == Eigen::Success && eigen.eigenvalues()[0] > 1e-12 * eigen.eigenvalues()[2]) {
      const double s2 = options.pixel_noise_px * options.pixel_noise_px;
      out.covariance = s2 * information.inverse();
      out.uncertainty_m = std::sqrt(s2 / eigen.eigenvalues()[0]);
    }
  }
  return out;
}

std::string TrackTriangulationSummary::OneLine() const {
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "%d of %d samples triangulated (median reprojection error %.2f px, %d camera observations "
                "excluded), %d gap-filled, %d above the error threshold, %d seen by too few cameras",
                measured, samples, median_reprojection_error_px, cameras_excluded, filled, failed, too_few_cameras);
  return buf;
}

Status TriangulateTracks(const CameraRig& rig, const std::vector<LabelledView>& views,
                         const TrackTriangulationOptions& options, MarkerTrajectories* markers,
                         TrackTriangulationSummary* summary) {
  std::string error;
  if (!options.IsValid(&error)) return Status::Error("triangulation options: " + error);
  if (views.size() != rig.cameras.size())
    return Status::Error(std::to_string(views.size()) + " 2D sources for " + std::to_string(rig.cameras.size()) +
                         " cameras: give one per camera, in the calibration's order");
  if (rig.cameras.size() > 64) return Status::Error("more than 64 cameras");
  // Labels: the requested order, then new ones as they appear.
  std::vector<std::string> labels = options.labels;
  std::map<std::string, int> label_index;
  for (size_t i = 0; i < labels.size(); ++i) label_index.emplace(labels[i], static_cast<int>(i));
  int first = 0, last = -1;
  bool any = false;
  for (const LabelledView& view : views)
    for (const Point2d& p : view.points.points) {
      if (view.points.kind == Points2d::Kind::kTruth && !p.visible) continue;
      if (p.label.empty())
        return FileError(view.source, "frame " + std::to_string(p.frame),
                         "an unlabelled point (triangulate needs labels)");
      if (label_index.emplace(p.label, static_cast<int>(labels.size())).second) labels.push_back(p.label);
      if (!any || p.frame < first) first = p.frame;
      if (!any || p.frame > last) last = p.frame;
      any = true;
    }
  const int64_t span = any ? int64_t{last} - first + 1 : 0;
  if (span > 1000000)
    return Status::Error("2D frames " + std::to_string(first) + " to " + std::to_string(last) +
                         ": more than 1e6 frames");
  const int num_frames = static_cast<int>(span);
  const int num_markers = static_cast<int>(labels.size());
  if (int64_t{num_frames} * num_markers > 200000000) return Status::Error("more than 2e8 samples");

  // obs[sample] = observations in camera order.
  std::vector<std::vector<Observation2d>> obs(static_cast<size_t>(num_frames) * num_markers);
  for (size_t c = 0; c < views.size(); ++c) {
    const LabelledView& view = views[c];
    for (const Point2d& p : view.points.points) {
      if (view.points.kind == Points2d::Kind::kTruth && !p.visible) continue;
      const size_t sample = static_cast<size_t>(p.frame - first) * num_markers + label_index.at(p.label);
      auto& list = obs[sample];
      if (!list.empty() && list.back().camera == static_cast<int>(c))
        return FileError(view.source, "frame " + std::to_string(p.frame), "label '" + p.label + "' appears twice");
      if (!std::isfinite(p.x) || !std::isfinite(p.y)) continue;
      if (p.confidence < options.min_confidence || p.confidence <= 0) {
        // Remember the camera so a duplicate below the threshold is caught too.
        list.push_back({static_cast<int>(c), Eigen::Vector2d(p.x, p.y), -1.0});
        continue;
      }
      list.push_back(
          {static_cast<int>(c), Eigen::Vector2d(p.x, p.y), options.weight_by_confidence ? p.confidence : 1.0});
    }
  }
  MarkerTrajectories out;
  out.frame_rate = options.frame_rate;
  out.first_frame = first;
  out.labels = labels;
  out.Resize(num_frames, num_markers);
  out.uncertainty.assign(obs.size(), NAN);
  out.source_units = "px";
  TrackTriangulationSummary s;
  s.samples = static_cast<int>(obs.size());
  s.reprojection_error_px.assign(obs.size(), NAN);
  s.cameras_used.assign(obs.size(), 0);
  std::vector<double> errors;
  std::vector<Observation2d> usable;
  for (size_t i = 0; i < obs.size(); ++i) {
    usable.clear();
    for (const Observation2d& o : obs[i])
      if (o.weight > 0) usable.push_back(o);
    if (static_cast<int>(usable.size()) < options.point.min_cameras) {
      if (!obs[i].empty()) ++s.too_few_cameras;
      continue;
    }
    const TriangulatedPoint t = TriangulatePoint(rig, usable, options.point);
    if (!t.ok) {
      ++s.failed;
      continue;
    }
    out.positions[i] = t.point_in_world;
    out.states[i] = SampleState::kMeasured;
    out.uncertainty[i] = static_cast<float>(t.uncertainty_m);
    s.reprojection_error_px[i] = static_cast<float>(t.reprojection_error_px);
    s.cameras_used[i] = static_cast<uint8_t>(t.cameras.size());
    s.cameras_excluded += t.cameras_excluded;
    errors.push_back(t.reprojection_error_px);
    ++s.measured;
  }
  if (!errors.empty()) {
    std::nth_element(errors.begin(), errors.begin() + errors.size() / 2, errors.end());
    s.median_reprojection_error_px = errors[errors.size() / 2];
  }
  s.filled = FillShortGaps(options.max_gap_frames, &out);
  *markers = std::move(out);
  if (summary) *summary = std::move(s);
  return Status::Ok();
}

namespace {

// Second derivatives of the not-a-knot cubic spline through (x_i, y_i), n >= 4,
// x strictly increasing (scipy's make_interp_spline(k=3), which interp1d
// 'cubic' uses). The not-a-knot rows M_0 = ((h0+h1) M_1 - h0 M_2) / h1 (and the
// mirror at the end) are substituted into the first and last interior rows,
// leaving a tridiagonal system solved by the Thomas algorithm.
std::vector<Eigen::Vector3d> NotAKnotSecondDerivatives(const std::vector<double>& x,
                                                       const std::vector<Eigen::Vector3d>& y) {
  const size_t n = x.size(), m = n - 2;
  std::vector<double> h(n - 1), lower(m), diag(m), upper(m);
  for (size_t i = 0; i + 1 < n; ++i) h[i] = x[i + 1] - x[i];
  std::vector<Eigen::Vector3d> rhs(m);
  for (size_t r = 0; r < m; ++r) {
    const size_t i = r + 1;
    lower[r] = h[i - 1];
    diag[r] = 2 * (h[i - 1] + h[i]);
    upper[r] = h[i];
    rhs[r] = 6 * ((y[i + 1] - y[i]) / h[i] - (y[i] - y[i - 1]) / h[i - 1]);
  }
  diag[0] = (h[0] + h[1]) * (2 + h[0] / h[1]);
  upper[0] = h[1] - h[0] * h[0] / h[1];
  lower[0] = 0;
  const double a = h[n - 3], b = h[n - 2];
  diag[m - 1] = (a + b) * (2 + b / a);
  lower[m - 1] = a - b * b / a;
  upper[m - 1] = 0;
  if (m == 1) {
    // n == 3 cannot happen (callers need 4); kept total for safety.
    return {Eigen::Vector3d::Zero(), rhs[0] / diag[0], Eigen::Vector3d::Zero()};
  }
  for (size_t r = 1; r < m; ++r) {
    const double w = lower[r] / diag[r - 1];
    diag[r] -= w * upper[r - 1];
    rhs[r] -= w * rhs[r - 1];
  }
  std::vector<Eigen::Vector3d> second(n);
  second[m] = rhs[m - 1] / diag[m - 1];
  for (size_t r = m - 1; r-- > 0;) second[r + 1] = (rhs[r] - upper[r] * second[r + 2]) / diag[r];
  second[0] = ((h[0] + h[1]) * second[1] - h[0] * second[2]) / h[1];
  second[n - 1] = ((a + b) * second[n - 2] - b * second[n - 3]) / a;
  return second;
}

}  // namespace

int FillShortGaps(int max_gap_frames, MarkerTrajectories* markers) {
  MarkerTrajectories& m = *markers;
  if (max_gap_frames <= 0) return 0;
  if (m.uncertainty.size() != m.positions.size()) m.uncertainty.assign(m.positions.size(), NAN);
  const int frames = m.num_frames;
  int filled = 0;
  std::vector<double> x;
  std::vector<Eigen::Vector3d> y;
  for (int k = 0; k < m.num_markers(); ++k) {
    x.clear();
    y.clear();
    for (int f = 0; f < frames; ++f)
      if (m.state(f, k) == SampleState::kMeasured) {
        x.push_back(f);
        y.push_back(m.position(f, k));
      }
    if (x.size() < 2) continue;
    const bool spline = x.size() >= 4;
    const std::vector<Eigen::Vector3d> second =
        spline ? NotAKnotSecondDerivatives(x, y) : std::vector<Eigen::Vector3d>(x.size(), Eigen::Vector3d::Zero());
    // Each interval between consecutive measured samples with a short gap inside.
    for (size_t i = 0; i + 1 < x.size(); ++i) {
      const int a = static_cast<int>(x[i]), b = static_cast<int>(x[i + 1]);
      if (b - a - 1 < 1 || b - a - 1 > max_gap_frames) continue;
      const double h = b - a;
      for (int g = a + 1; g < b; ++g) {
        if (m.state(g, k) != SampleState::kMissing) continue;  // e.g. a sample already kFilled
        const double u = b - g, v = g - a;
        const Eigen::Vector3d p = second[i] * (u * u * u / (6 * h)) + second[i + 1] * (v * v * v / (6 * h)) +
                                  (y[i] / h - second[i] * (h / 6)) * u + (y[i + 1] / h - second[i + 1] * (h / 6)) * v;
        m.positions[m.Index(g, k)] = p;
        m.states[m.Index(g, k)] = SampleState::kFilled;
        m.uncertainty[m.Index(g, k)] = NAN;
        ++filled;
      }
    }
  }
  return filled;
}

}  // namespace mocap
