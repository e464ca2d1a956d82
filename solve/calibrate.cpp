// Subject calibration: bone scales and marker offsets from many frames at once.
#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>

#include "data/rotation.h"
#include "solve/marker_cost.h"
#include "solve/solve.h"

namespace mocap {

bool SubjectCalibrationOptions::IsValid(std::string* error) const {
  auto fail = [&](const char* what) {
    if (error) *error = what;
    return false;
  };
  if (frames < 1) return fail("frames must be >= 1");
  if (!(min_present_fraction >= 0 && min_present_fraction <= 1)) return fail("min_present_fraction must be in [0, 1]");
  if (!(offset_prior_sigma > 0) || !std::isfinite(offset_prior_sigma)) return fail("offset_prior_sigma must be > 0");
  if (!(scale_prior_sigma > 0) || !std::isfinite(scale_prior_sigma)) return fail("scale_prior_sigma must be > 0");
  if (!(marker_sigma > 0) || !std::isfinite(marker_sigma)) return fail("marker_sigma must be > 0");
  if (!(robust_scale > 0) || !std::isfinite(robust_scale)) return fail("robust_scale must be > 0");
  if (max_iterations < 1) return fail("max_iterations must be >= 1");
  return pose.IsValid(error);
}

std::string SubjectCalibrationSummary::BriefReport() const {
  char line[256];
  std::snprintf(line, sizeof(line), "calibrate: %zu frames, marker RMS %.2f mm -> %.2f mm, %d iterations, %.2f s",
                frames_used.size(), 1000 * rms_before, 1000 * rms_after, iterations, seconds);
  return line;
}

std::string ScaleGroupOf(const std::string& segment, bool symmetric) {
  if (!symmetric) return segment;
  const size_t n = segment.size();
  if (n > 2 && segment[n - 2] == '_' && (segment[n - 1] == 'l' || segment[n - 1] == 'r'))
    return segment.substr(0, n - 2);
  std::string lower;
  for (char c : segment) lower += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (lower.rfind("left", 0) == 0) return segment.substr(4);
  if (lower.rfind("right", 0) == 0) return segment.substr(5);
  return segment;
}

namespace {

// One marker at one frame: (world_from_segment(pose, scales) * offset - measured) / sigma.
// Parameters: root translation, the chain's pose blocks, the chain's scale blocks, the offset.
struct CalibMarkerCost {
  const Skeleton* skeleton;
  std::vector<int> chain;        // root .. segment
  std::vector<int> pose_param;   // per chain entry: parameter index, -1 for kFixed
  std::vector<int> scale_param;  // per chain entry: parameter index of the parent segment's scale, -1 for the root
  int offset_param = 0;
  const Eigen::Quaterniond* ref = nullptr;  // this frame's reference rotations, per joint
  Eigen::Vector3d measured;
  double inv_sigma = 1.0;

  template <typename T>
  bool operator()(T const* const* p, T* residual) const {
    Eigen::Quaternion<T> r = Eigen::Quaternion<T>::Identity();
    Eigen::Matrix<T, 3, 1> t(p[0][0], p[0][1], p[0][2]);
    for (size_t k = 0; k < chain.size(); ++k) {
      const Joint& joint = skeleton->joints[chain[k]];
      if (k > 0) t = r * (joint.rest_translation.cast<T>() * p[scale_param[k]][0]) + t;
      Eigen::Quaternion<T> local = joint.rest_rotation.cast<T>();
      if (joint.type == JointType::kFree || joint.type == JointType::kBall) {
        T q[4];
        ceres::AngleAxisToQuaternion(p[pose_param[k]], q);
        local = ref[chain[k]].cast<T>() * Eigen::Quaternion<T>(q[0], q[1], q[2], q[3]);
      } else if (joint.type == JointType::kHinge) {
        using std::cos;
        using std::sin;
        const T half = p[pose_param[k]][0] * 0.5;
        const Eigen::Vector3d a = joint.axis.normalized();
        local = joint.rest_rotation.cast<T>() *
                Eigen::Quaternion<T>(cos(half), sin(half) * a.x(), sin(half) * a.y(), sin(half) * a.z());
      }
      r = r * local;
    }
    const Eigen::Matrix<T, 3, 1> offset(p[offset_param][0], p[offset_param][1], p[offset_param][2]);
    const Eigen::Matrix<T, 3, 1> e = (r * offset + t - measured.cast<T>()) * inv_sigma;
    for (int i = 0; i < 3; ++i) residual[i] = e[i];
    return true;
  }
};

// (x - prior) / sigma for a block of N values.
template <int N>
struct PriorCost {
  Eigen::Matrix<double, N, 1> prior;
  double inv_sigma;
  template <typename T>
  bool operator()(const T* x, T* residual) const {
    for (int i = 0; i < N; ++i) residual[i] = (x[i] - prior[i]) * inv_sigma;
    return true;
  }
};

// (x - scale * prior) / sigma: a marker's prior offset moves with its
// segment's scale, as OpenSim's scale tool moves markers with a scaled body, so
// a knee marker set at the knee's level stays at the knee's level.
struct ScaledPriorCost {
  Eigen::Vector3d prior;
  double inv_sigma;
  template <typename T>
  bool operator()(const T* x, const T* scale, T* residual) const {
    for (int i = 0; i < 3; ++i) residual[i] = (x[i] - scale[0] * prior[i]) * inv_sigma;
    return true;
  }
};

}  // namespace

Status CalibrateSubject(const Subject& initial, const MarkerTrajectories& markers,
                        const SubjectCalibrationOptions& options, Subject* calibrated,
                        SubjectCalibrationSummary* summary) {
  std::string why;
  if (!options.IsValid(&why)) return Status::Error("calibration options: " + why);
  solve_internal::QuietCeresLogging(options.pose.verbose);
  const auto start = std::chrono::steady_clock::now();
  // Initial poses: the per-frame solve with the initial subject.
  Motion motion;
  SolveSummary solved;
  MOCAP_RETURN_IF_ERROR(SolveMotion(initial, markers, options.pose, &motion, &solved));
  const Skeleton& sk = initial.skeleton;
  const int nj = sk.num_joints();
  const int nm = static_cast<int>(initial.markers.markers.size());
  std::vector<int> file_of(nm, -1);
  for (int i = 0; i < markers.num_markers(); ++i) {
    const int m = initial.markers.Find(markers.labels[i]);
    if (m >= 0 && file_of[m] < 0) file_of[m] = i;
  }

  // Usable frames, then `frames` of them evenly spread.
  std::vector<int> usable;
  for (int f = 0; f < markers.num_frames; ++f) {
    int present = 0;
    for (int m = 0; m < nm; ++m) present += file_of[m] >= 0 && markers.valid(f, file_of[m]);
    if (present >= 3 && present >= options.min_present_fraction * solved.matched_labels) usable.push_back(f);
  }
  if (usable.empty()) return Status::Error("calibration: no frame has enough markers present");
  SubjectCalibrationSummary s;
  const int k = std::min<int>(options.frames, static_cast<int>(usable.size()));
  for (int i = 0; i < k; ++i) {
    const int pick = k == 1 ? static_cast<int>(usable.size()) / 2
                            : static_cast<int>(std::lround(i * (usable.size() - 1.0) / (k - 1)));
    if (s.frames_used.empty() || s.frames_used.back() != usable[pick]) s.frames_used.push_back(usable[pick]);
  }
  const int nf = static_cast<int>(s.frames_used.size());

  // Scale groups: one per segment that has children (its child offsets scale).
  std::map<std::string, int> group_index;
  std::vector<int> group_of_parent(nj, -1);
  for (int j = 1; j < nj; ++j) {
    const std::string g = ScaleGroupOf(sk.joints[sk.joints[j].parent].name, options.symmetric);
    auto it = group_index.find(g);
    if (it == group_index.end()) {
      it = group_index.emplace(g, static_cast<int>(s.scale_groups.size())).first;
      s.scale_groups.push_back(g);
    }
    group_of_parent[j] = it->second;
  }
  std::vector<double> scales(s.scale_groups.size(), 1.0);
  std::vector<Eigen::Vector3d> offsets(nm);
  for (int m = 0; m < nm; ++m) offsets[m] = initial.markers.markers[m].offset;

  // Per-frame pose: reference rotations from the solve; blocks start at 0 (hinges at their angle).
  std::vector<int> block_size(nj, 0), block_start(nj, -1);
  int per_frame = 3;
  for (int j = 0; j < nj; ++j) {
    const JointType type = sk.joints[j].type;
    block_size[j] = (type == JointType::kFree || type == JointType::kBall) ? 3 : type == JointType::kHinge ? 1 : 0;
    if (block_size[j] > 0) block_start[j] = per_frame;
    per_frame += block_size[j];
  }
  std::vector<double> pose(static_cast<size_t>(nf) * per_frame, 0.0);
  std::vector<Eigen::Quaterniond> refs(static_cast<size_t>(nf) * nj);
  for (int i = 0; i < nf; ++i) {
    const int f = s.frames_used[i];
    double* base = pose.data() + static_cast<size_t>(i) * per_frame;
    for (int a = 0; a < 3; ++a) base[a] = motion.translation(f, 0)[a];
    for (int j = 0; j < nj; ++j) {
      refs[static_cast<size_t>(i) * nj + j] = motion.rotation(f, j);
      if (sk.joints[j].type == JointType::kHinge)
        base[block_start[j]] = solve_internal::HingeAngle(sk.joints[j], motion.rotation(f, j));
    }
  }

  ceres::Problem::Options po;
  po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  ceres::CauchyLoss loss(options.robust_scale / options.marker_sigma);
  std::vector<CalibMarkerCost*> costs;  // owned by the problem's cost functions
  std::vector<std::vector<double*>> cost_blocks;
  for (int i = 0; i < nf; ++i) {
    const int f = s.frames_used[i];
    double* base = pose.data() + static_cast<size_t>(i) * per_frame;
    for (int m = 0; m < nm; ++m) {
      if (file_of[m] < 0 || !markers.valid(f, file_of[m])) continue;
      auto* c = new CalibMarkerCost;
      c->skeleton = &sk;
      for (int j = sk.FindJoint(initial.markers.markers[m].segment); j >= 0; j = sk.joints[j].parent)
        c->chain.push_back(j);
      std::reverse(c->chain.begin(), c->chain.end());
      auto* fn = new ceres::DynamicAutoDiffCostFunction<CalibMarkerCost, 8>(c);
      std::vector<double*> blocks{base};
      fn->AddParameterBlock(3);
      c->pose_param.assign(c->chain.size(), -1);
      c->scale_param.assign(c->chain.size(), -1);
      for (size_t q = 0; q < c->chain.size(); ++q) {
        const int j = c->chain[q];
        if (block_size[j] == 0) continue;
        c->pose_param[q] = static_cast<int>(blocks.size());
        blocks.push_back(base + block_start[j]);
        fn->AddParameterBlock(block_size[j]);
      }
      for (size_t q = 1; q < c->chain.size(); ++q) {
        double* sb = &scales[group_of_parent[c->chain[q]]];
        auto found = std::find(blocks.begin(), blocks.end(), sb);
        if (found != blocks.end()) {
          c->scale_param[q] = static_cast<int>(found - blocks.begin());
          continue;
        }
        c->scale_param[q] = static_cast<int>(blocks.size());
        blocks.push_back(sb);
        fn->AddParameterBlock(1);
      }
      c->offset_param = static_cast<int>(blocks.size());
      blocks.push_back(offsets[m].data());
      fn->AddParameterBlock(3);
      fn->SetNumResiduals(3);
      c->ref = refs.data() + static_cast<size_t>(i) * nj;
      c->measured = markers.position(f, file_of[m]);
      c->inv_sigma = std::sqrt(initial.markers.markers[m].weight) / options.marker_sigma;
      problem.AddResidualBlock(fn, &loss, blocks);
      costs.push_back(c);
      cost_blocks.push_back(blocks);
    }
  }
  for (int m = 0; m < nm; ++m) {
    if (!problem.HasParameterBlock(offsets[m].data())) continue;
    const MarkerDef& def = initial.markers.markers[m];
    const double inv_sigma = 1.0 / (def.offset_sigma > 0 ? def.offset_sigma : options.offset_prior_sigma);
    // The scale of the marker's segment: that of its child offsets (none for a leaf segment).
    const auto g = group_index.find(ScaleGroupOf(def.segment, options.symmetric));
    if (!sk.Children(sk.FindJoint(def.segment)).empty() && g != group_index.end()) {
      problem.AddResidualBlock(
          new ceres::AutoDiffCostFunction<ScaledPriorCost, 3, 3, 1>(new ScaledPriorCost{def.offset, inv_sigma}),
          nullptr, offsets[m].data(), &scales[g->second]);
    } else {
      problem.AddResidualBlock(
          new ceres::AutoDiffCostFunction<PriorCost<3>, 3, 3>(new PriorCost<3>{def.offset, inv_sigma}), nullptr,
          offsets[m].data());
    }
  }
  for (double& sc : scales) {
    if (!problem.HasParameterBlock(&sc)) continue;
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PriorCost<1>, 1, 1>(
                                 new PriorCost<1>{Eigen::Matrix<double, 1, 1>(1.0), 1.0 / options.scale_prior_sigma}),
                             nullptr, &sc);
    problem.SetParameterLowerBound(&sc, 0, 0.5);
    problem.SetParameterUpperBound(&sc, 0, 2.0);
  }

  auto rms = [&]() {
    double sum2 = 0.0;
    for (size_t c = 0; c < costs.size(); ++c) {
      double r[3];
      std::vector<const double*> p(cost_blocks[c].begin(), cost_blocks[c].end());
      (*costs[c])(p.data(), r);
      sum2 += (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]) / (costs[c]->inv_sigma * costs[c]->inv_sigma);
    }
    return costs.empty() ? 0.0 : std::sqrt(sum2 / costs.size());
  };
  s.rms_before = rms();

  ceres::Solver::Options so;
  solve_internal::UseSparseCholesky(&so);
  so.max_num_iterations = options.max_iterations;
  so.function_tolerance = 1e-12;
  so.gradient_tolerance = 1e-14;
  so.parameter_tolerance = 1e-12;
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;
  ceres::Solver::Summary cs;
  ceres::Solve(so, &problem, &cs);
  s.iterations = static_cast<int>(cs.iterations.size());
  s.rms_after = rms();
  if (!cs.IsSolutionUsable()) return Status::Error("calibration: the solver failed: " + cs.message);

  Subject out = initial;
  for (int j = 1; j < nj; ++j) out.skeleton.joints[j].rest_translation *= scales[group_of_parent[j]];
  for (int m = 0; m < nm; ++m) out.markers.markers[m].offset = offsets[m];
  s.scales = scales;
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  *calibrated = std::move(out);
  if (summary) *summary = std::move(s);
  return Status::Ok();
}

}  // namespace mocap
