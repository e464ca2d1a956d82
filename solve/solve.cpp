#include "solve/solve.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>

#include "data/kinematics.h"
#include "data/rotation.h"
#include "solve/donor_fill.h"
#include "solve/marker_cost.h"
#include "solve/smoother.h"

namespace mocap {

using solve_internal::PoseState;

Status Subject::Validate() const {
  MOCAP_RETURN_IF_ERROR(skeleton.Validate());
  MOCAP_RETURN_IF_ERROR(markers.Validate(skeleton));
  if (markers.markers.empty()) return Status::Error("subject: the marker set has no markers");
  return Status::Ok();
}

bool SolveOptions::IsValid(std::string* error) const {
  auto fail = [&](const char* what) {
    if (error) *error = what;
    return false;
  };
  if (!(robust_scale > 0) || !std::isfinite(robust_scale)) return fail("robust_scale must be > 0");
  if (!(limit_weight >= 0) || !std::isfinite(limit_weight)) return fail("limit_weight must be >= 0");
  if (!(tracking_limit_weight >= 0) || !std::isfinite(tracking_limit_weight))
    return fail("tracking_limit_weight must be >= 0");
  if (!(smoothness_weight >= 0) || !std::isfinite(smoothness_weight)) return fail("smoothness_weight must be >= 0");
  if (!(reference_sigma > 0) || !std::isfinite(reference_sigma)) return fail("reference_sigma must be > 0");
  if (max_iterations < 1) return fail("max_iterations must be >= 1");
  if (!(struggle_threshold > 0)) return fail("struggle_threshold must be > 0");
  if (!(outlier_threshold > 0)) return fail("outlier_threshold must be > 0");
  if (!(smoother_weight >= 0) || !std::isfinite(smoother_weight)) return fail("smoother_weight must be >= 0");
  if (smoother_iterations < 1) return fail("smoother_iterations must be >= 1");
  if (!(smoother_tolerance > 0) || !(smoother_tolerance < 1)) return fail("smoother_tolerance must be in (0, 1)");
  if (smoother_overlap < 8) return fail("smoother_overlap must be >= 8 frames");
  if (smoother_window < 2 * smoother_overlap) return fail("smoother_window must be >= 2 x smoother_overlap");
  if (smoother_threads < 1 || smoother_threads > 256) return fail("smoother_threads must be in 1..256");
  if (!(reinit_threshold >= 0) || !std::isfinite(reinit_threshold)) return fail("reinit_threshold must be >= 0");
  if (min_markers < 1) return fail("min_markers must be >= 1");
  if (!gate.IsValid(error)) return false;
  return true;
}

bool SolveGateOptions::IsValid(std::string* error) const {
  auto fail = [&](const char* m) {
    if (error) *error = m;
    return false;
  };
  if (!(max_rms > 0) || !std::isfinite(max_rms)) return fail("gate max_rms must be > 0");
  if (!(frame_worst > 0) || !std::isfinite(frame_worst)) return fail("gate frame_worst must be > 0");
  if (!(max_over_fraction >= 0 && max_over_fraction <= 1)) return fail("gate max_over_fraction must be in [0, 1]");
  return true;
}

void EvaluateSolveGates(const SolveGateOptions& options, SolveSummary* s) {
  s->frames_over.clear();
  s->frames_over_count = 0;
  s->frames_over_in_pattern_fills = 0;
  std::vector<int> count(s->markers.size(), 0);
  auto close = [&] {
    FrameRun& run = s->frames_over.back();
    for (size_t m = 0; m < count.size(); ++m)
      if (count[m] > 0) run.markers.push_back(static_cast<int>(m));
    std::stable_sort(run.markers.begin(), run.markers.end(), [&](int a, int b) { return count[a] > count[b]; });
    std::fill(count.begin(), count.end(), 0);
  };
  bool open = false;
  for (int f = 0; f < static_cast<int>(s->frame_fits.size()); ++f) {
    const FrameFit& ff = s->frame_fits[f];
    if (!(ff.worst_error > options.frame_worst)) {
      if (open) close();
      open = false;
      continue;
    }
    if (!open) s->frames_over.push_back(FrameRun{f, f, f, ff.worst_error, {}});
    open = true;
    FrameRun& run = s->frames_over.back();
    run.last_frame = f;
    if (ff.worst_error > run.peak) run.peak = ff.worst_error, run.peak_frame = f;
    if (ff.worst_marker >= 0 && ff.worst_marker < static_cast<int>(count.size())) ++count[ff.worst_marker];
    ++s->frames_over_count;
    for (const PatternFill& fill : s->pattern_fills)
      if (fill.marker == ff.worst_marker && fill.first_frame <= f && f <= fill.last_frame) {
        ++s->frames_over_in_pattern_fills;
        break;
      }
  }
  if (open) close();
  const double fraction = s->frames > 0 ? static_cast<double>(s->frames_over_count) / s->frames : 0.0;
  char over[96];
  std::snprintf(over, sizeof over, "frames with the worst marker above %.0f mm", 1000 * options.frame_worst);
  s->gates = {Gate{"marker RMS", 1000 * s->rms, 1000 * options.max_rms, "mm"},
              Gate{over, 100 * fraction, 100 * options.max_over_fraction, "%"}};
}

bool SolveSummary::passed() const {
  return std::all_of(gates.begin(), gates.end(), [](const Gate& g) { return g.passed(); });
}

std::string SolveSummary::GateReport() const {
  std::string failed, ok;
  for (const Gate& g : gates) {
    char one[192];
    std::snprintf(one, sizeof one, "%s %.2f %s (budget %.4g)", g.name.c_str(), g.value, g.unit.c_str(), g.budget);
    std::string& to = g.passed() ? ok : failed;
    to += (to.empty() ? "" : ", ") + std::string(one);
  }
  if (failed.empty()) return "passed: " + ok;
  return "failed: " + failed + (ok.empty() ? "" : "; passed: " + ok);
}

std::string SolveSummary::BriefReport() const {
  char line[256];
  std::snprintf(line, sizeof(line),
                "solve: %d frames, %d labels matched, marker RMS %.2f mm, max %.2f mm, %zu frames struggled, %d solved "
                "backwards (%d kept), %.3f ms/frame",
                frames, matched_labels, 1000 * rms, 1000 * max, struggled_frames.size(), backward_frames, backward_kept,
                ms_per_frame());
  return line;
}

namespace {

// SolveSummary::pattern_fills: the donor fills between matched markers; of
// each pair, the marker that fits its segment worse over the stretch is the
// fill. Marks the outlying runs that overlap one.
void FindPatternFills(const Subject& subject, const MarkerTrajectories& markers,
                      const std::vector<int>& file_to_subject, const Motion& motion, SolveSummary* s) {
  std::vector<Rigid3d> world;
  for (const DonorFill& fill : FindDonorFills(markers, DonorFillOptions{})) {
    const int ma = file_to_subject[fill.a], mb = file_to_subject[fill.b];
    if (ma < 0 || mb < 0) continue;
    double sum2[2] = {0.0, 0.0};
    const int file[2] = {fill.a, fill.b}, m[2] = {ma, mb};
    for (int f = fill.first_frame; f <= fill.last_frame; ++f) {
      ForwardKinematics(subject.skeleton, motion, f, &world);
      for (int k = 0; k < 2; ++k) {
        const MarkerDef& def = subject.markers.markers[m[k]];
        sum2[k] +=
            (world[subject.skeleton.FindJoint(def.segment)] * def.offset - markers.position(f, file[k])).squaredNorm();
      }
    }
    const int filled = sum2[1] > sum2[0] ? 1 : 0;
    const int n = fill.last_frame - fill.first_frame + 1;
    s->pattern_fills.push_back(
        {m[filled], m[1 - filled], fill.first_frame, fill.last_frame, std::sqrt(sum2[filled] / n)});
  }
  std::sort(s->pattern_fills.begin(), s->pattern_fills.end(), [](const PatternFill& a, const PatternFill& b) {
    return a.marker != b.marker ? a.marker < b.marker : a.first_frame < b.first_frame;
  });
  for (OutlyingRun& run : s->outlying_runs)
    for (const PatternFill& fill : s->pattern_fills)
      if (fill.marker == run.marker && fill.first_frame <= run.last_frame && run.first_frame <= fill.last_frame)
        run.donor = fill.donor;
}

}  // namespace

std::vector<double> BoneLengths(const Skeleton& skeleton) {
  std::vector<double> lengths(skeleton.num_joints(), 0.0);
  for (int j = 1; j < skeleton.num_joints(); ++j) lengths[j] = skeleton.joints[j].rest_translation.norm();
  return lengths;
}

double PigLegLength(const Subject& subject, bool left) {
  const Skeleton& sk = subject.skeleton;
  const int asis = subject.markers.Find(left ? "LFWT" : "RFWT");
  const int knee = sk.FindJoint(left ? "knee_l" : "knee_r");
  const int ankle = sk.FindJoint(left ? "ankle_l" : "ankle_r");
  if (asis < 0 || knee < 0 || ankle < 0) return 0.0;
  const MarkerDef& m = subject.markers.markers[asis];
  const int segment = sk.FindJoint(m.segment);
  if (segment < 0) return 0.0;
  std::vector<Rigid3d> rest;
  RestPose(sk, &rest);
  const Eigen::Vector3d asis_at = rest[segment] * m.offset;
  return (asis_at - rest[knee].translation).norm() + (rest[knee].translation - rest[ankle].translation).norm();
}

namespace {

// Chain root .. joint, root first.
std::vector<int> ChainTo(const Skeleton& skeleton, int joint) {
  std::vector<int> chain;
  for (int j = joint; j >= 0; j = skeleton.joints[j].parent) chain.push_back(j);
  std::reverse(chain.begin(), chain.end());
  return chain;
}

// Kabsch: the rotation R and translation t minimising sum |R a_i + t - b_i|^2.
bool RigidFit(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b, Eigen::Quaterniond* r,
              Eigen::Vector3d* t) {
  const size_t n = a.size();
  if (n < 3) return false;
  Eigen::Vector3d ca = Eigen::Vector3d::Zero(), cb = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < n; ++i) ca += a[i], cb += b[i];
  ca /= n;
  cb /= n;
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < n; ++i) h += (a[i] - ca) * (b[i] - cb).transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  if ((svd.matrixV() * svd.matrixU().transpose()).determinant() < 0) d(2, 2) = -1;
  const Eigen::Matrix3d rot = svd.matrixV() * d * svd.matrixU().transpose();
  *r = Eigen::Quaterniond(rot).normalized();
  *t = cb - rot * ca;
  return true;
}

// The per-frame solver: a Ceres problem built once over a PoseState, whose
// measured positions, scales, predictions and references change per frame.
class Tracker {
 public:
  Tracker(const Subject& subject, const SolveOptions& options) : subject_(subject), options_(options) {
    const Skeleton& sk = subject.skeleton;
    const int nj = sk.num_joints();
    const int nm = static_cast<int>(subject.markers.markers.size());
    state_.ref.resize(nj);
    state_.offset.assign(nj, -1);
    state_.size.assign(nj, 0);
    int total = 3;
    for (int j = 0; j < nj; ++j) {
      const JointType type = sk.joints[j].type;
      state_.size[j] = (type == JointType::kFree || type == JointType::kBall) ? 3 : type == JointType::kHinge ? 1 : 0;
      if (state_.size[j] > 0) state_.offset[j] = total;
      total += state_.size[j];
      state_.ref[j] = sk.joints[j].rest_rotation;
    }
    state_.params.assign(total, 0.0);
    predicted_.assign(total, 0.0);
    measured_.assign(nm, Eigen::Vector3d::Zero());
    scale_.assign(nm, 0.0);
    segment_.resize(nm);
    previous_hinge_.assign(nj, 0.0);
    loss_ = std::make_unique<ceres::CauchyLoss>(options.robust_scale);

    ceres::Problem::Options po;
    po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    po.enable_fast_removal = false;
    problem_ = std::make_unique<ceres::Problem>(po);
    double* root_t = state_.params.data();
    problem_->AddParameterBlock(root_t, 3);
    for (int j = 0; j < nj; ++j)
      if (state_.size[j] > 0) problem_->AddParameterBlock(block(j), state_.size[j]);
    chain_.resize(nm);
    offset_.resize(nm);
    for (int m = 0; m < nm; ++m) {
      const MarkerDef& def = subject.markers.markers[m];
      segment_[m] = sk.FindJoint(def.segment);
      const std::vector<int> chain = ChainTo(sk, segment_[m]);
      chain_[m] = chain;
      offset_[m] = def.offset;
      std::vector<double*> blocks{root_t};
      for (int j : chain)
        if (state_.size[j] > 0) blocks.push_back(block(j));
      problem_->AddResidualBlock(
          new solve_internal::MarkerCost(&sk, chain, &state_, def.offset, &measured_[m], &scale_[m]), loss_.get(),
          blocks);
    }
    for (int j = 0; j < nj; ++j) {
      const Joint& joint = sk.joints[j];
      if ((options.limit_weight > 0 || options.tracking_limit_weight > 0) && joint.has_limits) {
        const bool gimbal_free = joint.limit_min.y() > -80 * M_PI / 180 && joint.limit_max.y() < 80 * M_PI / 180;
        if (joint.type == JointType::kBall && gimbal_free) {
          problem_->AddResidualBlock(solve_internal::BallLimitCost::Create(&joint, &state_.ref[j], &limit_), nullptr,
                                     block(j));
          ball_limits_.push_back({j, std::unique_ptr<ceres::CostFunction>(
                                         solve_internal::BallLimitCost::Create(&joint, &state_.ref[j], &limit_))});
        }
        if (joint.type == JointType::kHinge) {
          problem_->AddResidualBlock(
              solve_internal::HingeLimitCost::Create(joint.limit_min.x(), joint.limit_max.x(), &limit_), nullptr,
              block(j));
          hinge_limits_.push_back(j);
        }
      }
      if (options.smoothness_weight > 0 && state_.size[j] == 3)
        problem_->AddResidualBlock(solve_internal::SmoothnessCost<3>::Create(&predicted_[state_.offset[j]], &smooth_),
                                   nullptr, block(j));
      if (options.smoothness_weight > 0 && state_.size[j] == 1)
        problem_->AddResidualBlock(solve_internal::SmoothnessCost<1>::Create(&predicted_[state_.offset[j]], &smooth_),
                                   nullptr, block(j));
    }
    if (options.smoothness_weight > 0)
      problem_->AddResidualBlock(solve_internal::SmoothnessCost<3>::Create(&predicted_[0], &smooth_), nullptr, root_t);

    // The Ceres reference (SolveOptions::use_ceres): dense normal Cholesky once
    // the constant-velocity prior weighs every DOF, QR before (Minimise).
    solver_.linear_solver_type = ceres::DENSE_QR;
    solver_.minimizer_type = ceres::TRUST_REGION;
    solver_.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
    solver_.max_num_iterations = options.max_iterations;
    // Tolerances near the solve's resolution (sub-micrometre), not machine precision.
    solver_.function_tolerance = 1e-9;
    solver_.gradient_tolerance = 1e-12;
    solver_.parameter_tolerance = 1e-9;
    solver_.num_threads = 1;
    solver_.logging_type = ceres::SILENT;
    solver_.minimizer_progress_to_stdout = false;
  }

  // Index of the subject marker each file marker feeds, -1 when none.
  void SetLabels(const std::vector<int>& file_to_subject) { file_to_subject_ = file_to_subject; }

  // Solves frame f of `t` and writes the pose into frame mf of `motion` (f
  // when mf < 0; the warm start comes from frames mf - 1 and mf). Returns the
  // iterations.
  int SolveFrame(const MarkerTrajectories& t, int f, Motion* motion, int mf = -1) {
    if (mf < 0) mf = f;
    const Skeleton& sk = subject_.skeleton;
    std::fill(scale_.begin(), scale_.end(), 0.0);
    int present = 0;
    for (int i = 0; i < t.num_markers(); ++i) {
      const int m = file_to_subject_[i];
      if (m < 0 || !t.valid(f, i)) continue;
      measured_[m] = t.position(f, i);
      scale_[m] = solve_internal::SampleScale(subject_, t, options_, f, i, m);
      ++present;
    }
    int iterations = 0;
    if (present >= options_.min_markers) {
      if (frames_done_ == 0) InitialiseFirstFrame();
      limit_ = frames_done_ == 0 ? options_.limit_weight : options_.tracking_limit_weight;
      smooth_ = frames_done_ >= 2 ? options_.smoothness_weight : 0.0;
      iterations = Minimise(frames_done_ == 0 ? 5 * options_.max_iterations : options_.max_iterations);
      if (frames_done_ > 0 && options_.reinit_threshold > 0 && WorstError() > options_.reinit_threshold)
        iterations += Reinitialise();
      ++frames_done_;
    }
    // Write the pose, then re-centre: R_ref <- R_ref * Exp(delta), delta <- prediction.
    for (int j = 0; j < sk.num_joints(); ++j) {
      const Joint& joint = sk.joints[j];
      const Eigen::Quaterniond local =
          Canonical(solve_internal::LocalRotation(joint, state_.ref[j], block(j)).normalized());
      motion->rotation(mf, j) = local;
      motion->translation(mf, j) =
          j == 0 ? Eigen::Vector3d(state_.params[0], state_.params[1], state_.params[2]) : joint.rest_translation;
    }
    Recentre(motion, mf);
    return iterations;
  }

  // Carries on from frame f of `motion` as if it had just been solved (no
  // velocity yet): the start of a backward pass.
  void Seed(const Motion& motion, int f) {
    frames_done_ = 1;
    Recentre(&motion, f);
  }

 private:
  double* block(int j) { return state_.offset[j] < 0 ? nullptr : state_.params.data() + state_.offset[j]; }

  // Worst present marker's error at the current parameters, m.
  double WorstError() {
    double worst = 0.0;
    Evaluate(state_.params, nullptr, nullptr, &worst);
    return worst;
  }

  // The tracking cost (marker terms under the robust loss, tracking limits,
  // smoothness) at the current parameters.
  double TrackingCost() {
    const double keep_limit = limit_;
    limit_ = options_.tracking_limit_weight;
    const double cost = Evaluate(state_.params, nullptr, nullptr, nullptr);
    limit_ = keep_limit;
    return cost;
  }

  // The frame's cost, 0.5 (sum_m rho(|r_m|^2) + |limits|^2 + |smoothness|^2)
  // as Ceres counts it, at values x around the current references; with h
  // and g also the normal equations there (h's lower half; the robust loss as
  // iteratively reweighted least squares, weight rho'), and with `worst` the
  // worst present marker's error (m).
  double Evaluate(const std::vector<double>& x, Eigen::MatrixXd* h, Eigen::VectorXd* g, double* worst) {
    const Skeleton& sk = subject_.skeleton;
    pose_.Compute(sk, state_.size, state_.offset, state_.ref.data(), x.data());
    if (h) h->setZero(), g->setZero();
    const double b = options_.robust_scale * options_.robust_scale;
    double total = 0.0;
    int index[solve_internal::PoseJacobian::kMaxColumns];
    Eigen::Vector3d column[solve_internal::PoseJacobian::kMaxColumns];
    for (size_t m = 0; m < scale_.size(); ++m) {
      if (scale_[m] <= 0) continue;
      const Eigen::Vector3d p = pose_.Point(segment_[m], offset_[m]);
      const Eigen::Vector3d e = p - measured_[m];
      if (worst) *worst = std::max(*worst, e.norm());
      const Eigen::Vector3d r = scale_[m] * e;
      const double s2 = r.squaredNorm();
      total += 0.5 * solve_internal::CauchyRho(s2, b);
      if (!h) continue;
      const int nc = pose_.Columns(chain_[m], p, scale_[m], index, column);
      solve_internal::AddNormal(nc, index, column, r, solve_internal::CauchyWeight(s2, b), h, g);
    }
    for (const BallLimit& limit : ball_limits_) {
      const int o = state_.offset[limit.joint];
      const double* block = x.data() + o;
      double r[3];
      Eigen::Matrix<double, 3, 3, Eigen::RowMajor> jac;
      double* jacobians[1] = {jac.data()};
      limit.cost->Evaluate(&block, r, h ? jacobians : nullptr);
      const Eigen::Map<const Eigen::Vector3d> rv(r);
      total += 0.5 * rv.squaredNorm();
      if (!h) continue;
      h->block<3, 3>(o, o) += jac.transpose() * jac;
      g->segment<3>(o) += jac.transpose() * rv;
    }
    for (int j : hinge_limits_) {
      const int o = state_.offset[j];
      const Joint& joint = sk.joints[j];
      const double r = solve_internal::PastLimit(x[o], joint.limit_min.x(), joint.limit_max.x(), limit_);
      total += 0.5 * r * r;
      if (h && r != 0.0) (*h)(o, o) += limit_ * limit_, (*g)[o] += limit_ * r;
    }
    if (options_.smoothness_weight > 0)
      for (size_t i = 0; i < x.size(); ++i) {
        const double r = smooth_ * (x[i] - predicted_[i]);
        total += 0.5 * r * r;
        if (h) (*h)(i, i) += smooth_ * smooth_, (*g)[i] += smooth_ * r;
      }
    return total;
  }

  // Minimises the frame's cost from the current values; returns the
  // iterations as Ceres counts them (the starting point is the first).
  int Minimise(int max_iterations) {
    if (options_.use_ceres) {
      // 54 unknowns, ~130 residuals: dense. QR while a DOF no marker sees this
      // frame (a toe) could leave the normal equations singular: the first two
      // frames, before the constant-velocity prior weighs every DOF.
      solver_.linear_solver_type = smooth_ > 0 ? ceres::DENSE_NORMAL_CHOLESKY : ceres::DENSE_QR;
      solver_.max_num_iterations = max_iterations;
      ceres::Solver::Summary summary;
      ceres::Solve(solver_, problem_.get(), &summary);
      return static_cast<int>(summary.iterations.size());
    }
    // Levenberg-Marquardt as Ceres' (damping lambda * diag(H), the diagonal
    // clamped to [1e-6, 1e32]; the same tolerances) on the dense normal
    // equations, with the analytic Jacobians assembled per marker chain: no
    // general problem to walk each iteration (300-frame walk: 1.2-1.5k frames/s
    // through Ceres, BM_SolveMotionNoSmoother).
    std::vector<double>& x = state_.params;
    const int n = static_cast<int>(x.size());
    h_.resize(n, n);
    g_.resize(n);
    trial_.resize(n);
    double cost = Evaluate(x, &h_, &g_, nullptr);
    int iterations = 1;
    if (!std::isfinite(cost) || g_.lpNorm<Eigen::Infinity>() <= kGradientTolerance) return iterations;
    solve_internal::LmDamping damping;
    for (int it = 0; it < max_iterations; ++it) {
      ++iterations;
      a_ = h_.selfadjointView<Eigen::Lower>();
      for (int i = 0; i < n; ++i) a_(i, i) += damping.lambda * std::clamp(h_(i, i), 1e-6, 1e32);
      llt_.compute(a_);
      if (llt_.info() != Eigen::Success) {
        damping.Rejected();
        continue;
      }
      step_ = llt_.solve(-g_);
      const Eigen::Map<const Eigen::VectorXd> xv(x.data(), n);
      if (step_.norm() <= kParameterTolerance * (xv.norm() + kParameterTolerance)) break;
      const double model = -(g_.dot(step_) + 0.5 * step_.dot(h_.selfadjointView<Eigen::Lower>() * step_));
      for (int i = 0; i < n; ++i) trial_[i] = x[i] + step_[i];
      const double trial_cost = Evaluate(trial_, nullptr, nullptr, nullptr);
      if (std::isfinite(trial_cost) && model > 0 && trial_cost < cost) {
        damping.Accepted((cost - trial_cost) / model);
        const double change = (cost - trial_cost) / cost;
        x.swap(trial_);
        if (change <= kFunctionTolerance) break;
        cost = Evaluate(x, &h_, &g_, nullptr);
        if (g_.lpNorm<Eigen::Infinity>() <= kGradientTolerance) break;
      } else {
        damping.Rejected();
        if (damping.GaveUp()) break;
      }
    }
    return iterations;
  }

  // A warm start can leave a frame in a wrong basin after a fast motion: the
  // frame is solved again from the previous pose with no velocity and from a
  // fresh rigid-fit start (as the first frame), and the lowest tracking cost wins.
  int Reinitialise() {
    const Skeleton& sk = subject_.skeleton;
    struct Candidate {
      std::vector<double> params;
      std::vector<Eigen::Quaterniond> ref;
      double cost;
    };
    Candidate best{state_.params, state_.ref, TrackingCost()};
    const std::vector<double> warm = state_.params;
    const std::vector<Eigen::Quaterniond> warm_ref = state_.ref;
    int iterations = 0;
    for (int attempt = 0; attempt < 2; ++attempt) {
      state_.ref = warm_ref;
      if (attempt == 0) {
        // The previous pose itself: deltas 0, hinges at their previous angle, root where it was.
        state_.params = warm;
        for (int j = 0; j < sk.num_joints(); ++j) {
          double* b = block(j);
          if (state_.size[j] == 3) std::fill(b, b + 3, 0.0);
          if (state_.size[j] == 1) b[0] = previous_hinge_[j];
        }
        for (int i = 0; i < 3; ++i) state_.params[i] = previous_root_[i];
        limit_ = options_.tracking_limit_weight;
      } else {
        InitialiseFirstFrame();
        limit_ = options_.limit_weight;
      }
      iterations += Minimise(attempt == 0 ? 2 * options_.max_iterations : 5 * options_.max_iterations);
      // Re-express the candidate around the warm references so costs compare like for like.
      const double cost = TrackingCost();
      if (cost < best.cost) best = Candidate{state_.params, state_.ref, cost};
    }
    state_.params = best.params;
    state_.ref = best.ref;
    limit_ = options_.tracking_limit_weight;
    return iterations;
  }

  // Root pose from a rigid fit of the root segment's markers (all markers when
  // the root has fewer than 3 present) in the rest pose; every joint at rest.
  void InitialiseFirstFrame() {
    const Skeleton& sk = subject_.skeleton;
    std::vector<Rigid3d> rest;
    RestPose(sk, &rest);
    std::vector<Eigen::Vector3d> a_root, b_root, a_all, b_all;
    for (size_t m = 0; m < scale_.size(); ++m) {
      if (scale_[m] <= 0) continue;
      const Eigen::Vector3d at_rest = rest[segment_[m]] * subject_.markers.markers[m].offset;
      a_all.push_back(at_rest);
      b_all.push_back(measured_[m]);
      if (segment_[m] == 0) a_root.push_back(at_rest), b_root.push_back(measured_[m]);
    }
    Eigen::Quaterniond r = Eigen::Quaterniond::Identity();
    Eigen::Vector3d t = Eigen::Vector3d::Zero();
    if (!RigidFit(a_root, b_root, &r, &t) && !RigidFit(a_all, b_all, &r, &t)) {
      Eigen::Vector3d c = Eigen::Vector3d::Zero(), c0 = Eigen::Vector3d::Zero();
      for (size_t i = 0; i < a_all.size(); ++i) c += b_all[i], c0 += a_all[i];
      if (!a_all.empty()) t = (c - c0) / static_cast<double>(a_all.size());
    }
    std::fill(state_.params.begin(), state_.params.end(), 0.0);
    const Eigen::Vector3d root_t = r * rest[0].translation + t;
    for (int i = 0; i < 3; ++i) state_.params[i] = root_t[i];
    for (int j = 0; j < sk.num_joints(); ++j) state_.ref[j] = sk.joints[j].rest_rotation;
    state_.ref[0] = (r * sk.joints[0].rest_rotation).normalized();
    for (int j = 0; j < sk.num_joints(); ++j)
      if (sk.joints[j].type == JointType::kHinge) {
        // Start hinges inside their range (a knee at exactly 0 sits on its limit).
        const Joint& joint = sk.joints[j];
        block(j)[0] = joint.has_limits ? std::clamp(0.1, joint.limit_min.x(), joint.limit_max.x()) : 0.0;
      }
  }

  // After frame f: references become frame f's rotations; the warm start and
  // the smoothness target become the constant-velocity prediction from f-1, f.
  void Recentre(const Motion* motion, int f) {
    const Skeleton& sk = subject_.skeleton;
    const bool have_previous = f > 0 && frames_done_ >= 2;
    for (int j = 0; j < sk.num_joints(); ++j) {
      const Joint& joint = sk.joints[j];
      const Eigen::Quaterniond now = motion->rotation(f, j);
      double* b = block(j);
      if (state_.size[j] == 3) {
        state_.ref[j] = now;
        Eigen::Vector3d step = Eigen::Vector3d::Zero();
        if (have_previous) step = LogMap(motion->rotation(f - 1, j).conjugate() * now);
        for (int i = 0; i < 3; ++i) b[i] = predicted_[state_.offset[j] + i] = step[i];
      } else if (state_.size[j] == 1) {
        // The angle as written, in (-pi, pi], and the step as the shorter way
        // round: an angle that went once past +-pi (a hinge in a wrong basin)
        // otherwise made a step of ~2 pi, which the next frame doubled, and so
        // on until the angle's size stopped every LM step (its parameter
        // tolerance is relative to |x|) and the whole body drifted away.
        const double angle = solve_internal::HingeAngle(joint, motion->rotation(f, j));
        const double step = have_previous ? solve_internal::WrapAngle(angle - previous_hinge_[j]) : 0.0;
        previous_hinge_[j] = angle;
        b[0] = predicted_[state_.offset[j]] = angle + step;
      }
    }
    const Eigen::Vector3d now = motion->translation(f, 0);
    previous_root_ = now;
    const Eigen::Vector3d step =
        have_previous ? Eigen::Vector3d(now - motion->translation(f - 1, 0)) : Eigen::Vector3d::Zero();
    for (int i = 0; i < 3; ++i) state_.params[i] = predicted_[i] = now[i] + step[i];
  }

  const Subject& subject_;
  SolveOptions options_;
  PoseState state_;
  std::vector<double> predicted_;
  std::vector<Eigen::Vector3d> measured_;
  std::vector<double> scale_;
  std::vector<int> segment_;
  std::vector<std::vector<int>> chain_;  // per marker: root .. its segment
  std::vector<Eigen::Vector3d> offset_;  // per marker, in its segment
  struct BallLimit {
    int joint;
    std::unique_ptr<ceres::CostFunction> cost;  // BallLimitCost, evaluated by Evaluate
  };
  std::vector<BallLimit> ball_limits_;
  std::vector<int> hinge_limits_;
  std::vector<int> file_to_subject_;
  std::vector<double> previous_hinge_;  // per joint: the last solved hinge angle
  Eigen::Vector3d previous_root_ = Eigen::Vector3d::Zero();
  double smooth_ = 0.0;
  double limit_ = 0.0;
  int frames_done_ = 0;
  std::unique_ptr<ceres::LossFunction> loss_;
  std::unique_ptr<ceres::Problem> problem_;  // the same cost for Ceres (SolveOptions::use_ceres)
  ceres::Solver::Options solver_;
  // The own LM's workspace.
  static constexpr double kFunctionTolerance = 1e-9, kGradientTolerance = 1e-12, kParameterTolerance = 1e-9;
  solve_internal::PoseJacobian pose_;
  Eigen::MatrixXd h_, a_;
  Eigen::VectorXd g_, step_;
  std::vector<double> trial_;
  Eigen::LLT<Eigen::MatrixXd> llt_;
};

// Copies frame `from` of `a` into frame `to` of `b` (same skeleton).
void CopyFrame(const Motion& a, int from, Motion* b, int to) {
  for (int j = 0; j < a.num_joints; ++j) {
    b->rotation(to, j) = a.rotation(from, j);
    b->translation(to, j) = a.translation(from, j);
  }
}

// The robust marker part of a frame's cost, as the tracker weighs it, and the
// model's marker places (every subject marker, present or not).
class FrameScore {
 public:
  FrameScore(const Subject& subject, const MarkerTrajectories& t, const std::vector<int>& file_to_subject,
             const SolveOptions& options)
      : subject_(subject), t_(t), file_to_subject_(file_to_subject), options_(options) {
    for (const MarkerDef& def : subject.markers.markers) segment_.push_back(subject.skeleton.FindJoint(def.segment));
  }

  // Cost of frame mf of `motion` against frame f of the trajectories; marker
  // places in `points`, and (when not null) the worst present marker's error
  // (m) in `worst`.
  double Cost(const Motion& motion, int mf, int f, std::vector<Eigen::Vector3d>* points, double* worst = nullptr) {
    ForwardKinematics(subject_.skeleton, motion, mf, &world_);
    points->resize(segment_.size());
    for (size_t m = 0; m < segment_.size(); ++m)
      (*points)[m] = world_[segment_[m]] * subject_.markers.markers[m].offset;
    const double b = options_.robust_scale * options_.robust_scale;
    double cost = 0.0;
    if (worst) *worst = 0.0;
    for (int i = 0; i < t_.num_markers(); ++i) {
      const int m = file_to_subject_[i];
      if (m < 0 || !t_.valid(f, i)) continue;
      const Eigen::Vector3d e = (*points)[m] - t_.position(f, i);
      const double scale = solve_internal::SampleScale(subject_, t_, options_, f, i, m);
      cost += 0.5 * solve_internal::CauchyRho(scale * scale * e.squaredNorm(), b);
      if (worst) *worst = std::max(*worst, e.norm());
    }
    return cost;
  }

 private:
  const Subject& subject_;
  const MarkerTrajectories& t_;
  const std::vector<int>& file_to_subject_;
  const SolveOptions& options_;
  std::vector<int> segment_;
  std::vector<Rigid3d> world_;
};

// SolveOptions::backward_pass over the forward pass's `motion`. Stretches are
// taken from the clip's end back; each pass starts at the good frame after its
// stretch and stops, past the stretch, where both passes agree (every marker
// within 1 mm), so no frame is solved backwards twice.
void SolveBackwards(const Subject& subject, const MarkerTrajectories& t, const std::vector<int>& file_to_subject,
                    const SolveOptions& options, Motion* motion, SolveSummary* s) {
  const int n = t.num_frames;
  FrameScore score(subject, t, file_to_subject, options);
  std::vector<Eigen::Vector3d> points, other;
  std::vector<char> struggled(n);
  for (int f = 0; f < n; ++f) {
    double worst = 0.0;
    score.Cost(*motion, f, f, &points, &worst);
    struggled[f] = worst > options.struggle_threshold;
  }
  Tracker tracker(subject, options);
  tracker.SetLabels(file_to_subject);
  Motion scratch;  // frame 0: the pose solved last, frame 1: the one being solved
  scratch.InitRest(subject.skeleton, 2, motion->frame_rate);
  constexpr double kAgree = 0.001;  // m
  for (int b = n - 2; b >= 0;) {
    if (!struggled[b] || struggled[b + 1]) {
      --b;
      continue;
    }
    int a = b;
    while (a > 0 && struggled[a - 1]) --a;
    CopyFrame(*motion, b + 1, &scratch, 1);
    tracker.Seed(scratch, 1);
    int f = b;
    for (; f >= 0; --f) {
      CopyFrame(scratch, 1, &scratch, 0);
      tracker.SolveFrame(t, f, &scratch, 1);
      ++s->backward_frames;
      const double forward = score.Cost(*motion, f, f, &points);
      const double backward = score.Cost(scratch, 1, f, &other);
      double apart = 0.0;
      for (size_t m = 0; m < points.size(); ++m) apart = std::max(apart, (points[m] - other[m]).norm());
      if (backward < forward) {
        CopyFrame(scratch, 1, motion, f);
        ++s->backward_kept;
      }
      if (f < a && apart < kAgree) break;
    }
    b = f - 1;
  }
}

}  // namespace

Status SolveMotion(const Subject& subject, const MarkerTrajectories& markers, const SolveOptions& options,
                   Motion* motion, SolveSummary* summary) {
  std::string why;
  if (!options.IsValid(&why)) return Status::Error("solve options: " + why);
  solve_internal::QuietCeresLogging(options.verbose);
  MOCAP_RETURN_IF_ERROR(subject.Validate());
  MOCAP_RETURN_IF_ERROR(markers.Validate());
  if (markers.num_frames < 1) return Status::Error("solve: the marker trajectories have no frames");
  const int nm = static_cast<int>(subject.markers.markers.size());
  SolveSummary s;
  std::vector<int> file_to_subject(markers.num_markers(), -1);
  std::vector<bool> taken(nm, false);
  for (int i = 0; i < markers.num_markers(); ++i) {
    const int m = subject.markers.Find(markers.labels[i]);
    if (m >= 0 && !taken[m]) {
      file_to_subject[i] = m;
      taken[m] = true;
      ++s.matched_labels;
    } else {
      s.unmatched_labels.push_back(markers.labels[i]);
    }
  }
  if (s.matched_labels == 0)
    return Status::Error("solve: no marker label matches the marker set '" + subject.markers.name + "'");

  motion->InitRest(subject.skeleton, markers.num_frames, markers.frame_rate);
  Tracker tracker(subject, options);
  tracker.SetLabels(file_to_subject);
  s.frames = markers.num_frames;
  s.frame_fits.resize(markers.num_frames);
  const auto start = std::chrono::steady_clock::now();
  for (int f = 0; f < markers.num_frames; ++f) s.frame_fits[f].iterations = tracker.SolveFrame(markers, f, motion);
  if (options.backward_pass) SolveBackwards(subject, markers, file_to_subject, options, motion, &s);
  if (options.smoother_weight > 0)
    s.smoother_iterations = solve_internal::SmoothMotion(subject, markers, file_to_subject, options, motion);
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  // Errors of the final poses, by plain FK.
  s.markers.resize(nm);
  std::vector<double> sum2(nm, 0.0);
  std::vector<int> segment(nm);
  for (int m = 0; m < nm; ++m) {
    s.markers[m].name = subject.markers.markers[m].name;
    segment[m] = subject.skeleton.FindJoint(subject.markers.markers[m].segment);
  }
  double total2 = 0.0;
  long total_n = 0;
  std::vector<Rigid3d> world;
  std::vector<OutlyingRun> running(nm);  // per marker: the run going on (marker -1: none)
  auto close = [&](int m) {
    if (running[m].marker >= 0) s.outlying_runs.push_back(running[m]);
    running[m] = OutlyingRun{};
  };
  for (int f = 0; f < markers.num_frames; ++f) {
    ForwardKinematics(subject.skeleton, *motion, f, &world);
    FrameFit& ff = s.frame_fits[f];
    double frame2 = 0.0;
    for (int i = 0; i < markers.num_markers(); ++i) {
      const int m = file_to_subject[i];
      if (m < 0 || !markers.valid(f, i)) continue;
      const double e = (world[segment[m]] * subject.markers.markers[m].offset - markers.position(f, i)).norm();
      ++ff.markers;
      frame2 += e * e;
      if (e > ff.worst_error || ff.worst_marker < 0) ff.worst_error = e, ff.worst_marker = m;
      MarkerFit& mf = s.markers[m];
      ++mf.samples;
      sum2[m] += e * e;
      mf.max = std::max(mf.max, e);
      if (e > options.outlier_threshold) {
        OutlyingRun& run = running[m];
        if (run.marker < 0) run = OutlyingRun{m, f, f, f, e};
        run.last_frame = f;
        if (e > run.peak) run.peak = e, run.peak_frame = f;
      }
    }
    for (int m = 0; m < nm; ++m)
      if (running[m].marker >= 0 && running[m].last_frame != f) close(m);
    if (ff.markers > 0) ff.rms = std::sqrt(frame2 / ff.markers);
    total2 += frame2;
    total_n += ff.markers;
    s.max = std::max(s.max, ff.worst_error);
    if (ff.worst_error > options.struggle_threshold) s.struggled_frames.push_back(f);
  }
  for (int m = 0; m < nm; ++m) close(m);
  std::sort(s.outlying_runs.begin(), s.outlying_runs.end(), [](const OutlyingRun& a, const OutlyingRun& b) {
    return a.marker != b.marker ? a.marker < b.marker : a.first_frame < b.first_frame;
  });
  for (int m = 0; m < nm; ++m)
    if (s.markers[m].samples > 0) s.markers[m].rms = std::sqrt(sum2[m] / s.markers[m].samples);
  s.rms = total_n > 0 ? std::sqrt(total2 / total_n) : 0.0;
  FindPatternFills(subject, markers, file_to_subject, *motion, &s);
  EvaluateSolveGates(options.gate, &s);
  if (summary) *summary = std::move(s);
  return Status::Ok();
}

}  // namespace mocap
