#include "solve/smoother.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <memory>
#include <thread>
#include <utility>

#include "data/rotation.h"
#include "solve/marker_cost.h"

namespace mocap::solve_internal {

namespace {

// Rotation acceleration of a ball/free joint at frame f from the deltas of
// f-1, f, f+1 around their references: weight * (Log(q0^-1 q1) - Log(q_-1^-1 q0)) / dt^2.
struct RotationAccelerationCost {
  Eigen::Quaterniond ref[3];
  double scale;  // weight / dt^2
  template <typename T>
  bool operator()(const T* d0, const T* d1, const T* d2, T* residual) const {
    const T* d[3] = {d0, d1, d2};
    Eigen::Quaternion<T> q[3];
    for (int k = 0; k < 3; ++k) {
      T e[4];
      ceres::AngleAxisToQuaternion(d[k], e);
      q[k] = ref[k].cast<T>() * Eigen::Quaternion<T>(e[0], e[1], e[2], e[3]);
    }
    T w[2][3];
    for (int k = 0; k < 2; ++k) {
      Eigen::Quaternion<T> rel = q[k].conjugate() * q[k + 1];
      if (rel.w() < T(0)) rel.coeffs() = -rel.coeffs();
      const T r[4] = {rel.w(), rel.x(), rel.y(), rel.z()};
      ceres::QuaternionToAngleAxis(r, w[k]);
    }
    for (int i = 0; i < 3; ++i) residual[i] = T(scale) * (w[1][i] - w[0][i]);
    return true;
  }
};

// Second difference of a block of N plain values (hinge angle, root translation) over dt^2, weighted.
template <int N>
struct LinearAccelerationCost {
  double scale;
  template <typename T>
  bool operator()(const T* a, const T* b, const T* c, T* residual) const {
    for (int i = 0; i < N; ++i) residual[i] = T(scale) * (a[i] - T(2.0) * b[i] + c[i]);
    return true;
  }
};

// weight * (x - prior), N values.
template <int N>
struct NearCost {
  double prior[N];
  double weight;
  template <typename T>
  bool operator()(const T* x, T* residual) const {
    for (int i = 0; i < N; ++i) residual[i] = T(weight) * (x[i] - T(prior[i]));
    return true;
  }
};


// The refined poses of one window of frames [begin, end): rotations [f][j]
// and root translations, f counted from begin.
struct WindowResult {
  std::vector<Eigen::Quaterniond> rotations;
  std::vector<Eigen::Vector3d> translations;
  int iterations = 0;
  bool usable = false;
};

// One sparse problem over frames [begin, end) of `initial` (the per-frame solution).
WindowResult SmoothWindow(const Subject& subject, const MarkerTrajectories& markers,
                          const std::vector<int>& file_to_subject, const SolveOptions& options, const Motion& initial,
                          int begin, int end) {
  const Skeleton& sk = subject.skeleton;
  const int nj = sk.num_joints();
  const int nm = static_cast<int>(subject.markers.markers.size());
  const int nf = end - begin;
  WindowResult result;

  // Per frame: a PoseState around that frame's per-frame solution.
  std::vector<PoseState> states(nf);
  int total = 3;
  std::vector<int> size(nj, 0), offset(nj, -1);
  for (int j = 0; j < nj; ++j) {
    const JointType type = sk.joints[j].type;
    size[j] = (type == JointType::kFree || type == JointType::kBall) ? 3 : type == JointType::kHinge ? 1 : 0;
    if (size[j] > 0) offset[j] = total;
    total += size[j];
  }
  for (int k = 0; k < nf; ++k) {
    const int f = begin + k;
    PoseState& s = states[k];
    s.size = size;
    s.offset = offset;
    s.ref.resize(nj);
    s.params.assign(total, 0.0);
    for (int i = 0; i < 3; ++i) s.params[i] = initial.translation(f, 0)[i];
    for (int j = 0; j < nj; ++j) {
      s.ref[j] = initial.rotation(f, j);
      if (size[j] == 1) s.params[offset[j]] = HingeAngle(sk.joints[j], initial.rotation(f, j));
    }
  }
  std::vector<Eigen::Vector3d> measured(static_cast<size_t>(nf) * nm);
  std::vector<double> scale(static_cast<size_t>(nf) * nm, 0.0);
  std::vector<int> segment(nm);
  std::vector<std::vector<int>> chain(nm);
  for (int m = 0; m < nm; ++m) {
    segment[m] = sk.FindJoint(subject.markers.markers[m].segment);
    for (int j = segment[m]; j >= 0; j = sk.joints[j].parent) chain[m].insert(chain[m].begin(), j);
  }

  ceres::Problem::Options po;
  po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  ceres::CauchyLoss loss(options.robust_scale);
  for (int k = 0; k < nf; ++k) {
    const int f = begin + k;
    PoseState& s = states[k];
    for (int i = 0; i < markers.num_markers(); ++i) {
      const int m = file_to_subject[i];
      if (m < 0 || !markers.valid(f, i)) continue;
      const size_t idx = static_cast<size_t>(k) * nm + m;
      measured[idx] = markers.position(f, i);
      double c = 1.0;
      if (!markers.uncertainty.empty()) {
        const double sigma = markers.uncertainty[markers.Index(f, i)];
        if (std::isfinite(sigma) && sigma > options.reference_sigma) c = options.reference_sigma / sigma;
      }
      scale[idx] = std::sqrt(subject.markers.markers[m].weight) * c;
      std::vector<double*> blocks{s.params.data()};
      for (int j : chain[m])
        if (size[j] > 0) blocks.push_back(s.params.data() + offset[j]);
      problem.AddResidualBlock(
          new MarkerCost(&sk, chain[m], &s, subject.markers.markers[m].offset, &measured[idx], &scale[idx]), &loss,
          blocks);
    }
  }
  const double dt = 1.0 / initial.frame_rate;
  const double accel_scale = options.smoother_weight / (dt * dt);
  constexpr double kNear = 1e-6;
  for (int f = 0; f < nf; ++f) {
    double* p = states[f].params.data();
    for (int j = 0; j < nj; ++j) {
      if (size[j] == 3) {
        auto* near = new NearCost<3>{{0, 0, 0}, kNear};
        problem.AddResidualBlock(new ceres::AutoDiffCostFunction<NearCost<3>, 3, 3>(near), nullptr, p + offset[j]);
      } else if (size[j] == 1) {
        auto* near = new NearCost<1>{{p[offset[j]]}, kNear};
        problem.AddResidualBlock(new ceres::AutoDiffCostFunction<NearCost<1>, 1, 1>(near), nullptr, p + offset[j]);
      }
    }
    if (f == 0 || f == nf - 1) continue;
    double* a = states[f - 1].params.data();
    double* c = states[f + 1].params.data();
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<LinearAccelerationCost<3>, 3, 3, 3, 3>(
                                 new LinearAccelerationCost<3>{accel_scale}),
                             nullptr, a, p, c);
    for (int j = 0; j < nj; ++j) {
      if (size[j] == 3) {
        auto* cost = new RotationAccelerationCost{
            {states[f - 1].ref[j], states[f].ref[j], states[f + 1].ref[j]}, accel_scale};
        problem.AddResidualBlock(new ceres::AutoDiffCostFunction<RotationAccelerationCost, 3, 3, 3, 3>(cost), nullptr,
                                 a + offset[j], p + offset[j], c + offset[j]);
      } else if (size[j] == 1) {
        problem.AddResidualBlock(new ceres::AutoDiffCostFunction<LinearAccelerationCost<1>, 1, 1, 1, 1>(
                                     new LinearAccelerationCost<1>{accel_scale}),
                                 nullptr, a + offset[j], p + offset[j], c + offset[j]);
      }
    }
  }

  ceres::Solver::Options so;
  UseSparseCholesky(&so);
  so.max_num_iterations = options.smoother_iterations;
  // Converged once the cost moves by under 1e-6 of itself: on the 300-frame
  // walk the cost settles in 3 iterations (6.696e-4 -> 4.9377e-4) and then
  // crawls by 4e-7 of itself per iteration to the 20-iteration limit (1e-9
  // here before): 5x the time, and the joints' RMS error against the truth
  // moved by at most 0.005 degrees (4 mm noise: 4.330 before, 4.325 now;
  // tests/solve/smoother_test.cpp).
  so.function_tolerance = 1e-6;
  so.gradient_tolerance = 1e-12;
  so.parameter_tolerance = 1e-9;
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  result.iterations = static_cast<int>(summary.iterations.size());
  result.usable = summary.IsSolutionUsable();
  if (!result.usable) return result;  // the caller keeps the per-frame solution

  result.rotations.resize(static_cast<size_t>(nf) * nj);
  result.translations.resize(nf);
  for (int f = 0; f < nf; ++f) {
    const PoseState& s = states[f];
    for (int j = 0; j < nj; ++j) {
      const double* b = size[j] > 0 ? s.params.data() + offset[j] : nullptr;
      result.rotations[static_cast<size_t>(f) * nj + j] = Canonical(LocalRotation(sk.joints[j], s.ref[j], b).normalized());
    }
    result.translations[f] = Eigen::Vector3d(s.params[0], s.params[1], s.params[2]);
  }
  return result;
}

}  // namespace

int SmoothMotion(const Subject& subject, const MarkerTrajectories& markers, const std::vector<int>& file_to_subject,
                 const SolveOptions& options, Motion* motion) {
  const int nj = subject.skeleton.num_joints();
  const int nf = motion->num_frames;
  if (nf < 3 || !(options.smoother_weight > 0)) return 0;
  // Windows [begin, end): one for a clip that fits, else a step of window - overlap.
  std::vector<std::pair<int, int>> windows;
  const int window = std::max(options.smoother_window, 2 * options.smoother_overlap);
  const int step = window - options.smoother_overlap;
  if (nf <= window) {
    windows.emplace_back(0, nf);
  } else {
    for (int begin = 0;; begin += step) {
      const int end = std::min(nf, begin + window);
      // A last window shorter than the overlap would be all blend: let the one before reach the end.
      if (nf - end < options.smoother_overlap) {
        windows.emplace_back(begin, nf);
        break;
      }
      windows.emplace_back(begin, end);
    }
  }
  const Motion initial = windows.size() == 1 ? Motion() : *motion;  // windows read the per-frame solution
  const Motion& from = windows.size() == 1 ? *motion : initial;
  const int n = static_cast<int>(windows.size());
  std::vector<WindowResult> results(n);
  std::atomic<int> next{0};
  // Each window's result is its frames' poses (the size of the output); the
  // Ceres problems, the large part, exist one per thread at a time.
  auto work = [&]() {
    for (int w = next++; w < n; w = next++)
      results[w] = SmoothWindow(subject, markers, file_to_subject, options, from, windows[w].first, windows[w].second);
  };
  const int threads = std::max(1, std::min(options.smoother_threads, n));
  if (threads == 1) {
    work();
  } else {
    std::vector<std::thread> pool;
    for (int t = 0; t < threads; ++t) pool.emplace_back(work);
    for (std::thread& t : pool) t.join();
  }

  // Frame f's pose from window w (the per-frame one when w's solve failed).
  auto rotation = [&](int w, int f, int j) {
    const WindowResult& r = results[w];
    return r.usable ? r.rotations[static_cast<size_t>(f - windows[w].first) * nj + j] : from.rotation(f, j);
  };
  auto translation = [&](int w, int f) {
    const WindowResult& r = results[w];
    return r.usable ? r.translations[f - windows[w].first] : from.translation(f, 0);
  };
  int iterations = 0;
  for (int w = 0; w < n; ++w) {
    iterations = std::max(iterations, results[w].iterations);
    const auto [begin, end] = windows[w];
    // Frames this window owns alone: from its start (or the previous overlap's
    // end) to the next window's start.
    const int own_begin = w == 0 ? begin : windows[w - 1].second;
    const int own_end = w + 1 < n ? windows[w + 1].first : end;
    for (int f = own_begin; f < own_end; ++f) {
      for (int j = 0; j < nj; ++j) motion->rotation(f, j) = rotation(w, f, j);
      motion->translation(f, 0) = translation(w, f);
    }
    if (w + 1 == n) break;
    // The overlap with the next window: this one's first quarter kept, the
    // next one's last quarter, a linear blend across the middle half.
    const int o_begin = windows[w + 1].first, o_end = end, length = o_end - o_begin;
    const double lo = o_begin + 0.25 * length, hi = o_begin + 0.75 * length;
    for (int f = o_begin; f < o_end; ++f) {
      const double t = std::clamp((f + 0.5 - lo) / (hi - lo), 0.0, 1.0);
      for (int j = 0; j < nj; ++j)
        motion->rotation(f, j) = Canonical(rotation(w, f, j).slerp(t, rotation(w + 1, f, j)).normalized());
      motion->translation(f, 0) = (1 - t) * translation(w, f) + t * translation(w + 1, f);
    }
  }
  return iterations;
}

}  // namespace mocap::solve_internal
