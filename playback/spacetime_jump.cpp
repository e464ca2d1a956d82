#include "playback/spacetime_jump.h"

#include <ceres/ceres.h>

#include <algorithm>
#include <cmath>
#include <memory>

namespace mocap {
namespace {

const Eigen::Vector3d kG(0, -9.81, 0);

// sqrt(h) ((c+ - 2 c + c-) / h^2 - g): its square summed is the effort.
struct AccelerationCost {
  explicit AccelerationCost(double step) : h(step) {}
  template <typename T>
  bool operator()(const T* prev, const T* cur, const T* next, T* r) const {
    const T s = T(std::sqrt(h)), inv = T(1.0 / (h * h));
    for (int k = 0; k < 3; ++k) r[k] = s * ((next[k] - T(2) * cur[k] + prev[k]) * inv - T(kG[k]));
    return true;
  }
  double h;
};

// The last push-off sample's acceleration, with c_{N+1} from the ballistic
// launch that c_N implies: v = (land - c_N) / T - g T / 2, c_{N+1} = c_N + v h + g h^2 / 2.
struct TakeOffCost {
  TakeOffCost(double step, double flight_time, const Eigen::Vector3d& target)
      : h(step), flight(flight_time), land(target) {}
  template <typename T>
  bool operator()(const T* prev, const T* cur, T* r) const {
    const T s = T(std::sqrt(h)), inv = T(1.0 / (h * h));
    for (int k = 0; k < 3; ++k) {
      const T v = (T(land[k]) - cur[k]) / T(flight) - T(0.5 * kG[k] * flight);
      const T next = cur[k] + v * T(h) + T(0.5 * kG[k] * h * h);
      r[k] = s * ((next - T(2) * cur[k] + prev[k]) * inv - T(kG[k]));
    }
    return true;
  }
  double h, flight;
  Eigen::Vector3d land;
};

struct HeightCost {
  HeightCost(double w, double y) : weight(w), height(y) {}
  template <typename T>
  bool operator()(const T* c, T* r) const {
    r[0] = T(weight) * (c[1] - T(height));
    return true;
  }
  double weight, height;
};

// weight * (max(0, d - reach) + max(0, min_reach - d)), d = |c + offset - ankle|.
struct ReachCost {
  ReachCost(double w, const Eigen::Vector3d& hip_from_com, const Eigen::Vector3d& planted, double limit, double least)
      : weight(w), offset(hip_from_com), ankle(planted), reach(limit), min_reach(least) {}
  template <typename T>
  bool operator()(const T* c, T* r) const {
    T d2 = T(0);
    for (int k = 0; k < 3; ++k) {
      const T e = c[k] + T(offset[k]) - T(ankle[k]);
      d2 += e * e;
    }
    const T d = ceres::sqrt(d2 + T(1e-12));
    r[0] = d > T(reach) ? T(weight) * (d - T(reach)) : d < T(min_reach) ? T(weight) * (T(min_reach) - d) : T(0);
    return true;
  }
  double weight;
  Eigen::Vector3d offset, ankle;
  double reach, min_reach;
};

// weight_k * (c_k - target_k): its height pulled hard, its place on the floor softly.
struct PullCost {
  PullCost(const Eigen::Vector3d& w, const Eigen::Vector3d& to) : weight(w), target(to) {}
  template <typename T>
  bool operator()(const T* c, T* r) const {
    for (int k = 0; k < 3; ++k) r[k] = T(weight[k]) * (c[k] - T(target[k]));
    return true;
  }
  Eigen::Vector3d weight, target;
};

// The reach penalties of every planted leg on samples first..last of c.
void AddReachCosts(const JumpPhase& phase, const SpaceTimeJumpOptions& options, int first, int last,
                   std::vector<Eigen::Vector3d>* c, ceres::Problem* problem) {
  for (int i = first; i <= last; ++i)
    for (size_t k = 0; k < phase.planted.size(); ++k)
      problem->AddResidualBlock(
          new ceres::AutoDiffCostFunction<ReachCost, 1, 3>(new ReachCost(
              options.reach_weight, phase.hip_from_com[k], phase.planted[k], phase.reach, phase.min_reach)),
          nullptr, (*c)[i].data());
}

double WorstReach(const JumpPhase& phase, const std::vector<Eigen::Vector3d>& samples) {
  double worst = 0;
  for (const Eigen::Vector3d& c : samples)
    for (size_t k = 0; k < phase.planted.size(); ++k)
      worst = std::max({worst, (c + phase.hip_from_com[k] - phase.planted[k]).norm() - phase.reach,
                        phase.min_reach - (c + phase.hip_from_com[k] - phase.planted[k]).norm()});
  return worst;
}

Status CheckPhase(const JumpPhase& phase, const SpaceTimeJumpOptions& options, double seconds) {
  std::string why;
  if (!options.IsValid(&why)) return Status::Error("space-time jump: options: " + why);
  if (!phase.start.allFinite() || !phase.start_velocity.allFinite() || !phase.end.allFinite() ||
      !phase.end_velocity.allFinite() || !phase.land.allFinite())
    return Status::Error("space-time jump: a non-finite state");
  if (phase.hip_from_com.size() != phase.planted.size())
    return Status::Error("space-time jump: one hip offset per planted ankle");
  for (size_t k = 0; k < phase.planted.size(); ++k)
    if (!phase.planted[k].allFinite() || !phase.hip_from_com[k].allFinite())
      return Status::Error("space-time jump: a non-finite planted ankle or hip");
  if (!(phase.reach > 0) || !std::isfinite(phase.reach) || !(phase.min_reach >= 0 && phase.min_reach < phase.reach))
    return Status::Error("space-time jump: reach must be > min_reach >= 0");
  if (!(seconds >= 2 * options.step)) return Status::Error("space-time jump: the phase is under two steps long");
  return Status::Ok();
}

Status Solve(ceres::Problem* problem) {
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = 50;
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(so, problem, &summary);
  if (!summary.IsSolutionUsable()) return Status::Error("space-time jump: " + summary.message);
  return Status::Ok();
}

}  // namespace

bool SpaceTimeJumpOptions::IsValid(std::string* error) const {
  std::string e;
  if (!(step > 1e-4 && step <= 0.05)) {
    e = "step must be in (1e-4, 0.05] s";
  } else if (!(push_seconds >= 2 * step && push_seconds <= 2) || !(land_seconds >= 2 * step && land_seconds <= 2)) {
    e = "push_seconds and land_seconds must be in [2 step, 2] s";
  } else if (!(height_weight >= 0 && reach_weight >= 0 && end_weight >= 0 && end_floor_weight >= 0) ||
             !std::isfinite(height_weight) || !std::isfinite(reach_weight) || !std::isfinite(end_weight) ||
             !std::isfinite(end_floor_weight)) {
    e = "the weights must be finite and >= 0";
  }
  if (error) *error = e;
  return e.empty();
}

Eigen::Vector3d JumpPath::At(double t) const {
  if (samples.empty()) return Eigen::Vector3d::Zero();
  const int n = static_cast<int>(samples.size());
  const double f = std::clamp(t / step, 0.0, static_cast<double>(n - 1));
  const int i = std::min(static_cast<int>(std::floor(f)), n - 2 < 0 ? 0 : n - 2);
  if (n == 1) return samples[0];
  const double u = f - i;
  const auto slope = [&](int k) {
    const int a = std::max(0, k - 1), b = std::min(n - 1, k + 1);
    return Eigen::Vector3d((samples[b] - samples[a]) / std::max(1, b - a));
  };
  const Eigen::Vector3d p0 = samples[i], p1 = samples[i + 1], m0 = slope(i), m1 = slope(i + 1);
  const double u2 = u * u, u3 = u2 * u;
  return (2 * u3 - 3 * u2 + 1) * p0 + (u3 - 2 * u2 + u) * m0 + (-2 * u3 + 3 * u2) * p1 + (u3 - u2) * m1;
}

double PathEffort(const std::vector<Eigen::Vector3d>& samples, double step) {
  double e = 0;
  for (size_t i = 1; i + 1 < samples.size(); ++i)
    e += step * ((samples[i + 1] - 2 * samples[i] + samples[i - 1]) / (step * step) - kG).squaredNorm();
  return e;
}

Status PlanPushOff(const JumpPhase& phase, const SpaceTimeJumpOptions& options, JumpPath* path) {
  MOCAP_RETURN_IF_ERROR(CheckPhase(phase, options, options.push_seconds));
  if (!(phase.flight_seconds > 0.05) || !std::isfinite(phase.flight_seconds))
    return Status::Error("space-time jump: flight_seconds must be > 0.05");
  const double h = options.step;
  const int n = static_cast<int>(std::lround(options.push_seconds / h));
  // c[0] = c_{-1}, c[1] = c_0, ..., c[n + 1] = c_N.
  std::vector<Eigen::Vector3d> c(n + 2);
  c[0] = phase.start - phase.start_velocity * h;
  Eigen::Vector3d guess_end = phase.start + phase.start_velocity * options.push_seconds;
  guess_end.y() = phase.takeoff_height;
  for (int i = 1; i <= n + 1; ++i) c[i] = phase.start + (guess_end - phase.start) * (i - 1.0) / n;
  ceres::Problem problem;
  for (Eigen::Vector3d& x : c) problem.AddParameterBlock(x.data(), 3);
  problem.SetParameterBlockConstant(c[0].data());
  problem.SetParameterBlockConstant(c[1].data());
  for (int i = 1; i <= n; ++i)
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<AccelerationCost, 3, 3, 3, 3>(new AccelerationCost(h)),
                             nullptr, c[i - 1].data(), c[i].data(), c[i + 1].data());
  problem.AddResidualBlock(
      new ceres::AutoDiffCostFunction<TakeOffCost, 3, 3, 3>(new TakeOffCost(h, phase.flight_seconds, phase.land)),
      nullptr, c[n].data(), c[n + 1].data());
  problem.AddResidualBlock(
      new ceres::AutoDiffCostFunction<HeightCost, 1, 3>(new HeightCost(options.height_weight, phase.takeoff_height)),
      nullptr, c[n + 1].data());
  AddReachCosts(phase, options, 2, n + 1, &c, &problem);
  MOCAP_RETURN_IF_ERROR(Solve(&problem));
  JumpPath out;
  out.step = h;
  out.samples.assign(c.begin() + 1, c.end());
  out.end_velocity = (phase.land - c[n + 1]) / phase.flight_seconds - 0.5 * kG * phase.flight_seconds;
  std::vector<Eigen::Vector3d> all = c;
  all.push_back(c[n + 1] + out.end_velocity * h + 0.5 * kG * h * h);
  out.effort = PathEffort(all, h);
  out.worst_reach = std::max(0.0, WorstReach(phase, out.samples));
  *path = std::move(out);
  return Status::Ok();
}

Status PlanLanding(const JumpPhase& phase, const SpaceTimeJumpOptions& options, JumpPath* path) {
  MOCAP_RETURN_IF_ERROR(CheckPhase(phase, options, options.land_seconds));
  const double h = options.step;
  const int n = static_cast<int>(std::lround(options.land_seconds / h));
  // c[0] = c_{-1}, c[1] = c_0 (touchdown), ..., c[n + 1] = c_N, c[n + 2] = c_{N+1}.
  std::vector<Eigen::Vector3d> c(n + 3);
  c[0] = phase.start - phase.start_velocity * h;
  c[n + 1] = phase.end;
  c[n + 2] = phase.end + phase.end_velocity * h;
  for (int i = 1; i <= n; ++i) c[i] = phase.start + (phase.end - phase.start) * (i - 1.0) / n;
  ceres::Problem problem;
  for (Eigen::Vector3d& x : c) problem.AddParameterBlock(x.data(), 3);
  for (int i : {0, 1}) problem.SetParameterBlockConstant(c[i].data());
  if (phase.free_end) {
    // Pulled to the end state and its pace; the reach holds the last samples too.
    const Eigen::Vector3d end_next = phase.end + phase.end_velocity * h;
    const Eigen::Vector3d w(options.end_floor_weight, options.end_weight, options.end_floor_weight);
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PullCost, 3, 3>(new PullCost(w, phase.end)), nullptr,
                             c[n + 1].data());
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PullCost, 3, 3>(new PullCost(w, end_next)), nullptr,
                             c[n + 2].data());
    AddReachCosts(phase, options, n + 1, n + 2, &c, &problem);
  } else {
    for (int i : {n + 1, n + 2}) problem.SetParameterBlockConstant(c[i].data());
  }
  for (int i = 1; i <= n + 1; ++i)
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<AccelerationCost, 3, 3, 3, 3>(new AccelerationCost(h)),
                             nullptr, c[i - 1].data(), c[i].data(), c[i + 1].data());
  AddReachCosts(phase, options, 2, n, &c, &problem);
  MOCAP_RETURN_IF_ERROR(Solve(&problem));
  JumpPath out;
  out.step = h;
  out.samples.assign(c.begin() + 1, c.begin() + n + 2);
  out.end_velocity = (c[n + 2] - c[n + 1]) / h;
  out.effort = PathEffort(c, h);
  out.worst_reach = std::max(0.0, WorstReach(phase, out.samples));
  *path = std::move(out);
  return Status::Ok();
}

}  // namespace mocap
