#include "solve/smoother.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <memory>
#include <thread>
#include <utility>

#include "data/rotation.h"
#include "solve/banded.h"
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

// The reference: the same objective as one Ceres problem (sparse normal
// Cholesky), for tests and the bench (SolveOptions::use_ceres).
WindowResult SmoothWindowCeres(const Subject& subject, const MarkerTrajectories& markers,
                               const std::vector<int>& file_to_subject, const SolveOptions& options,
                               const Motion& initial, int begin, int end) {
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
      if (size[j] == 1) {
        // Unwrapped over the window, as the own minimiser's (SmootherProblem).
        const double angle = HingeAngle(sk.joints[j], initial.rotation(f, j));
        const double before = k == 0 ? angle : states[k - 1].params[offset[j]];
        s.params[offset[j]] = before + WrapAngle(angle - before);
      }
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
      scale[idx] = SampleScale(subject, markers, options, f, i, m);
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
        auto* cost =
            new RotationAccelerationCost{{states[f - 1].ref[j], states[f].ref[j], states[f + 1].ref[j]}, accel_scale};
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
  so.function_tolerance = options.smoother_tolerance;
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
      result.rotations[static_cast<size_t>(f) * nj + j] =
          Canonical(LocalRotation(sk.joints[j], s.ref[j], b).normalized());
    }
    result.translations[f] = Eigen::Vector3d(s.params[0], s.params[1], s.params[2]);
  }
  return result;
}

// The window's unknowns, frame after frame: per frame n values laid out as a
// PoseState (root translation, then each joint's block) around the per-frame
// solution.
struct Layout {
  int n = 3;              // values per frame
  std::vector<int> size;  // per joint: 3, 1 or 0
  std::vector<int> offset;
};

Layout MakeLayout(const Skeleton& sk) {
  Layout l;
  const int nj = sk.num_joints();
  l.size.assign(nj, 0);
  l.offset.assign(nj, -1);
  for (int j = 0; j < nj; ++j) {
    const JointType type = sk.joints[j].type;
    l.size[j] = (type == JointType::kFree || type == JointType::kBall) ? 3 : type == JointType::kHinge ? 1 : 0;
    if (l.size[j] > 0) l.offset[j] = l.n;
    l.n += l.size[j];
  }
  return l;
}

// The smoother's objective over one window with its own Levenberg-Marquardt
// loop on the banded normal equations. The terms are the Ceres reference's
// (SmoothWindowCeres) one for one; the Cauchy loss enters as iteratively
// reweighted least squares (weight rho'(s) per marker), which has the same
// stationary points as Ceres' corrected residuals.
class BandedSmoother {
 public:
  BandedSmoother(const Subject& subject, const MarkerTrajectories& markers, const std::vector<int>& file_to_subject,
                 const SolveOptions& options, const Motion& initial, int begin, int end)
      : sk_(subject.skeleton), layout_(MakeLayout(subject.skeleton)), nf_(end - begin) {
    const int nj = sk_.num_joints();
    const int nm = static_cast<int>(subject.markers.markers.size());
    const int n = layout_.n;
    ref_.resize(static_cast<size_t>(nf_) * nj);
    x_.assign(nf_, Eigen::VectorXd::Zero(n));
    prior_.assign(nf_, Eigen::VectorXd::Zero(n));
    for (int k = 0; k < nf_; ++k) {
      const int f = begin + k;
      x_[k].head<3>() = initial.translation(f, 0);
      for (int j = 0; j < nj; ++j) {
        ref_[static_cast<size_t>(k) * nj + j] = initial.rotation(f, j);
        if (layout_.size[j] == 1) {
          // Unwrapped over the window, so the acceleration terms never see a 2 pi jump.
          const double angle = HingeAngle(sk_.joints[j], initial.rotation(f, j));
          const int o = layout_.offset[j];
          x_[k][o] = k == 0 ? angle : x_[k - 1][o] + WrapAngle(angle - x_[k - 1][o]);
        }
      }
      prior_[k] = x_[k];
      prior_[k].head<3>().setZero();  // the near term leaves the translation free
    }
    chain_.resize(nm);
    offset_.resize(nm);
    for (int m = 0; m < nm; ++m) {
      for (int j = sk_.FindJoint(subject.markers.markers[m].segment); j >= 0; j = sk_.joints[j].parent)
        chain_[m].insert(chain_[m].begin(), j);
      offset_[m] = subject.markers.markers[m].offset;
    }
    first_.assign(nf_ + 1, 0);
    for (int k = 0; k < nf_; ++k) {
      const int f = begin + k;
      for (int i = 0; i < markers.num_markers(); ++i) {
        const int m = file_to_subject[i];
        if (m < 0 || !markers.valid(f, i)) continue;
        obs_.push_back({m, markers.position(f, i), SampleScale(subject, markers, options, f, i, m)});
      }
      first_[k + 1] = static_cast<int>(obs_.size());
    }
    const double dt = 1.0 / initial.frame_rate;
    accel_scale_ = options.smoother_weight / (dt * dt);
    b_ = options.robust_scale * options.robust_scale;
    for (int k = 1; k + 1 < nf_; ++k)
      for (int j = 0; j < nj; ++j)
        if (layout_.size[j] == 3) {
          const size_t r = static_cast<size_t>(k) * nj + j;
          rotation_accel_.emplace_back(new ceres::AutoDiffCostFunction<RotationAccelerationCost, 3, 3, 3, 3>(
              new RotationAccelerationCost{{ref_[r - nj], ref_[r], ref_[r + nj]}, accel_scale_}));
        }
  }

  // Levenberg-Marquardt as Ceres' (the damping lambda * diag(H), the diagonal
  // clamped to [1e-6, 1e32]); stops once a step changes the cost by
  // `tolerance` of itself or less. `iterations` counts as Ceres does (the start is
  // the first). False when the window's solve broke down.
  bool Run(int max_iterations, double tolerance, int* iterations) {
    system_.Reset(layout_.n, nf_);
    double cost = 0;
    *iterations = 1;
    if (!Accumulate(x_, &cost, &system_)) return false;
    LmDamping damping;
    std::vector<Eigen::VectorXd> step, trial(nf_), neg_g(nf_);
    for (int it = 0; it < max_iterations; ++it) {
      ++*iterations;
      for (int k = 0; k < nf_; ++k) neg_g[k] = -system_.g[k];
      if (!cholesky_.Factor(system_, damping.lambda)) {
        damping.Rejected();
        continue;
      }
      cholesky_.Solve(neg_g, &step);
      for (int k = 0; k < nf_; ++k) trial[k] = x_[k] + step[k];
      const double model = -PredictedChange(step);  // with the undamped H
      double trial_cost = 0;
      if (Cost(trial, &trial_cost) && model > 0 && trial_cost < cost) {
        damping.Accepted((cost - trial_cost) / model);
        const double change = (cost - trial_cost) / cost;
        x_.swap(trial);
        if (change <= tolerance) break;
        system_.Clear();
        if (!Accumulate(x_, &cost, &system_)) return false;
      } else {
        damping.Rejected();
        if (damping.GaveUp()) break;
      }
    }
    return true;
  }

  void Write(WindowResult* result) const {
    const int nj = sk_.num_joints();
    result->rotations.resize(static_cast<size_t>(nf_) * nj);
    result->translations.resize(nf_);
    for (int k = 0; k < nf_; ++k) {
      for (int j = 0; j < nj; ++j) {
        const double* b = layout_.size[j] > 0 ? x_[k].data() + layout_.offset[j] : nullptr;
        result->rotations[static_cast<size_t>(k) * nj + j] =
            Canonical(LocalRotation(sk_.joints[j], ref_[static_cast<size_t>(k) * nj + j], b).normalized());
      }
      result->translations[k] = x_[k].head<3>();
    }
  }

 private:
  struct Observation {
    int marker;
    Eigen::Vector3d measured;
    double scale;
  };

  // The cost at x (0.5 sum rho(|r|^2) as Ceres counts it) and, when `h` is
  // given, the reweighted normal equations there. False on a non-finite value.
  bool Accumulate(const std::vector<Eigen::VectorXd>& x, double* cost, BandedSystem* h) const {
    const int nj = sk_.num_joints();
    PoseJacobian pose;
    double total = 0;
    int index[PoseJacobian::kMaxColumns];
    Eigen::Vector3d column[PoseJacobian::kMaxColumns];
    for (int k = 0; k < nf_; ++k) {
      pose.Compute(sk_, layout_.size, layout_.offset, &ref_[static_cast<size_t>(k) * nj], x[k].data());
      for (int o = first_[k]; o < first_[k + 1]; ++o) {
        const Observation& ob = obs_[o];
        const std::vector<int>& chain = chain_[ob.marker];
        const Eigen::Vector3d p = pose.Point(chain.back(), offset_[ob.marker]);
        const Eigen::Vector3d r = ob.scale * (p - ob.measured);
        const double s2 = r.squaredNorm();
        total += 0.5 * CauchyRho(s2, b_);
        if (!h) continue;
        const int nc = pose.Columns(chain, p, ob.scale, index, column);
        AddNormal(nc, index, column, r, CauchyWeight(s2, b_), &h->d[k], &h->g[k]);
      }
      // Near terms: every rotation value 1e-6 from its per-frame solution.
      constexpr double kNear = 1e-6;
      for (int j = 0; j < nj; ++j)
        for (int c = 0; c < layout_.size[j]; ++c) {
          const int i = layout_.offset[j] + c;
          const double r = kNear * (x[k][i] - prior_[k][i]);
          total += 0.5 * r * r;
          if (h) h->d[k](i, i) += kNear * kNear, h->g[k][i] += kNear * r;
        }
    }
    // Second differences: the root translation and hinges linear, balls in the tangent space.
    int rot_index = 0;
    for (int k = 1; k + 1 < nf_; ++k) {
      auto linear = [&](int i) {
        const double r = accel_scale_ * (x[k - 1][i] - 2 * x[k][i] + x[k + 1][i]);
        total += 0.5 * r * r;
        if (!h) return;
        const double s = accel_scale_, s2 = s * s;
        h->d[k - 1](i, i) += s2, h->d[k](i, i) += 4 * s2, h->d[k + 1](i, i) += s2;
        h->e1[k - 1](i, i) += -2 * s2, h->e1[k](i, i) += -2 * s2, h->e2[k - 1](i, i) += s2;
        h->g[k - 1][i] += s * r, h->g[k][i] += -2 * s * r, h->g[k + 1][i] += s * r;
      };
      for (int i = 0; i < 3; ++i) linear(i);
      for (int j = 0; j < nj; ++j) {
        if (layout_.size[j] == 1) linear(layout_.offset[j]);
        if (layout_.size[j] != 3) continue;
        const int o = layout_.offset[j];
        const double* params[3] = {x[k - 1].data() + o, x[k].data() + o, x[k + 1].data() + o};
        double r[3];
        Eigen::Matrix<double, 3, 3, Eigen::RowMajor> jac[3];
        double* jacobians[3] = {jac[0].data(), jac[1].data(), jac[2].data()};
        if (!rotation_accel_[rot_index++]->Evaluate(params, r, h ? jacobians : nullptr)) return false;
        const Eigen::Map<const Eigen::Vector3d> rv(r);
        total += 0.5 * rv.squaredNorm();
        if (!h) continue;
        for (int a = 0; a < 3; ++a) {
          h->g[k - 1 + a].segment<3>(o) += jac[a].transpose() * rv;
          for (int b = 0; b <= a; ++b) {
            const Eigen::Matrix3d jtj = jac[a].transpose() * jac[b];  // rows frame k-1+a, columns k-1+b
            if (a == b) {
              h->d[k - 1 + a].block<3, 3>(o, o) += jtj;
            } else if (a - b == 1) {
              h->e1[k - 1 + b].block<3, 3>(o, o) += jtj;
            } else {
              h->e2[k - 1 + b].block<3, 3>(o, o) += jtj;
            }
          }
        }
      }
    }
    // The d blocks are read through their lower half (the ball joints' 3x3 terms went in whole).
    *cost = total;
    return std::isfinite(total);
  }

  bool Cost(const std::vector<Eigen::VectorXd>& x, double* cost) const { return Accumulate(x, cost, nullptr); }

  // g.dx + dx.H dx / 2 with the current (undamped) system.
  double PredictedChange(const std::vector<Eigen::VectorXd>& dx) const {
    double lin = 0;
    for (int k = 0; k < nf_; ++k) lin += system_.g[k].dot(dx[k]);
    return lin + 0.5 * system_.Quadratic(dx);
  }

  const Skeleton& sk_;
  Layout layout_;
  int nf_;
  std::vector<Eigen::Quaterniond> ref_;  // [frame][joint]
  std::vector<Eigen::VectorXd> x_, prior_;
  std::vector<std::vector<int>> chain_;
  std::vector<Eigen::Vector3d> offset_;
  std::vector<Observation> obs_;
  std::vector<int> first_;  // obs_ of frame k: [first_[k], first_[k + 1])
  std::vector<std::unique_ptr<ceres::CostFunction>> rotation_accel_;
  double accel_scale_ = 0, b_ = 0;
  BandedSystem system_;
  BandedCholesky cholesky_;
};

WindowResult SmoothWindow(const Subject& subject, const MarkerTrajectories& markers,
                          const std::vector<int>& file_to_subject, const SolveOptions& options, const Motion& initial,
                          int begin, int end) {
  if (options.use_ceres) return SmoothWindowCeres(subject, markers, file_to_subject, options, initial, begin, end);
  WindowResult result;
  BandedSmoother smoother(subject, markers, file_to_subject, options, initial, begin, end);
  result.usable = smoother.Run(options.smoother_iterations, options.smoother_tolerance, &result.iterations);
  if (result.usable) smoother.Write(&result);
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
