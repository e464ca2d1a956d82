// Subject calibration: bone scales and marker offsets from many frames at once.
#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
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
  if (!(trim_threshold >= 0) || !std::isfinite(trim_threshold)) return fail("trim_threshold must be >= 0");
  if (repose_rounds < 0) return fail("repose_rounds must be >= 0");
  if (initial_pose_frames < 1) return fail("initial_pose_frames must be >= 1");
  if (prior_frames < 1) return fail("prior_frames must be >= 1");
  if (!(rigid_tolerance > 0) || !std::isfinite(rigid_tolerance)) return fail("rigid_tolerance must be > 0");
  return pose.IsValid(error);
}

std::string SubjectCalibrationSummary::BriefReport() const {
  char line[256];
  std::snprintf(line, sizeof(line),
                "calibrate: %zu frames, marker RMS %.2f mm -> %.2f mm, %d of %d samples trimmed, %d iterations, %.2f s",
                frames_used.size(), 1000 * rms_before, 1000 * rms_after, samples_trimmed, samples, iterations, seconds);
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

// Kabsch: the rotation R and translation t minimising sum |R a_i + t - b_i|^2 (n >= 3).
void FitRigid(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b, Eigen::Matrix3d* r,
              Eigen::Vector3d* t) {
  const size_t n = a.size();
  Eigen::Vector3d ca = Eigen::Vector3d::Zero(), cb = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < n; ++i) ca += a[i], cb += b[i];
  ca /= static_cast<double>(n);
  cb /= static_cast<double>(n);
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < n; ++i) h += (a[i] - ca) * (b[i] - cb).transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  if ((svd.matrixV() * svd.matrixU().transpose()).determinant() < 0) d(2, 2) = -1;
  *r = svd.matrixV() * d * svd.matrixU().transpose();
  *t = cb - *r * ca;
}

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Every matched marker of frame f in the frame of the root segment's markers,
// as a rigid fit of them onto `reference` (NaN where missing). A root marker
// further than 20 mm from the fit (RFWT pushed by the thigh) is left out of
// it while three others remain. False when fewer than three root markers are
// present.
bool RootFrameConfiguration(const MarkerTrajectories& t, int f, const std::vector<int>& file_of,
                            const std::vector<int>& root, const std::vector<Eigen::Vector3d>& reference,
                            std::vector<Eigen::Vector3d>* out) {
  std::vector<int> used;
  for (int m : root)
    if (t.valid(f, file_of[m]) && std::isfinite(reference[m].x())) used.push_back(m);
  Eigen::Matrix3d r;
  Eigen::Vector3d tr;
  for (;;) {
    if (used.size() < 3) return false;
    std::vector<Eigen::Vector3d> a, b;
    for (int m : used) a.push_back(t.position(f, file_of[m])), b.push_back(reference[m]);
    FitRigid(a, b, &r, &tr);
    size_t worst = 0;
    double worst_e = 0.0;
    for (size_t i = 0; i < used.size(); ++i) {
      const double e = (r * a[i] + tr - b[i]).norm();
      if (e > worst_e) worst_e = e, worst = i;
    }
    if (worst_e <= 0.02 || used.size() == 3) break;
    used.erase(used.begin() + static_cast<long>(worst));
  }
  out->assign(file_of.size(), Eigen::Vector3d::Constant(kNaN));
  for (size_t m = 0; m < file_of.size(); ++m)
    if (file_of[m] >= 0 && t.valid(f, file_of[m])) (*out)[m] = r * t.position(f, file_of[m]) + tr;
  return true;
}

// RMS distance between two configurations over the markers both have, m.
double ConfigurationDistance(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b) {
  double sum2 = 0.0;
  int n = 0;
  for (size_t m = 0; m < a.size(); ++m)
    if (std::isfinite(a[m].x()) && std::isfinite(b[m].x())) sum2 += (a[m] - b[m]).squaredNorm(), ++n;
  return n > 0 ? std::sqrt(sum2 / n) : 0.0;
}

std::vector<int> SpreadFrames(const std::vector<int>& usable, int k) {
  std::vector<int> out;
  k = std::min<int>(k, static_cast<int>(usable.size()));
  for (int i = 0; i < k; ++i) {
    const int pick = k == 1 ? static_cast<int>(usable.size()) / 2
                            : static_cast<int>(std::lround(i * (usable.size() - 1.0) / (k - 1)));
    if (out.empty() || out.back() != usable[pick]) out.push_back(usable[pick]);
  }
  return out;
}

// Per frame of `frames`: the largest change, against its median over those
// frames, of the distance between two markers of one segment (m; 0 when no
// pair is present). A rigid segment keeps its distances; soft tissue pushed
// about (cmu_85_02's RFWT in the tuck, its chest in the tumble) does not.
std::vector<double> RigidityDeviation(const Subject& subject, const MarkerTrajectories& t,
                                      const std::vector<int>& file_of, const std::vector<int>& frames) {
  const int nm = static_cast<int>(file_of.size());
  std::vector<double> deviation(frames.size(), 0.0);
  std::vector<double> d(frames.size()), present;
  for (int a = 0; a < nm; ++a)
    for (int b = a + 1; b < nm; ++b) {
      if (file_of[a] < 0 || file_of[b] < 0 || subject.markers.markers[a].segment != subject.markers.markers[b].segment)
        continue;
      present.clear();
      for (size_t i = 0; i < frames.size(); ++i) {
        const int f = frames[i];
        d[i] = t.valid(f, file_of[a]) && t.valid(f, file_of[b])
                   ? (t.position(f, file_of[a]) - t.position(f, file_of[b])).norm()
                   : kNaN;
        if (std::isfinite(d[i])) present.push_back(d[i]);
      }
      if (present.empty()) continue;
      std::nth_element(present.begin(), present.begin() + static_cast<long>(present.size() / 2), present.end());
      const double median = present[present.size() / 2];
      for (size_t i = 0; i < frames.size(); ++i)
        if (std::isfinite(d[i])) deviation[i] = std::max(deviation[i], std::abs(d[i] - median));
    }
  return deviation;
}

// SubjectCalibrationOptions::kCoverage: farthest-point sampling of the usable
// frames' root-frame configurations, from the one nearest the median. Falls
// back to kSpread when the root segment carries fewer than three markers.
std::vector<int> CoverageFrames(const Subject& subject, const MarkerTrajectories& t, const std::vector<int>& file_of,
                                const std::vector<int>& usable, int k, double rigid_tolerance) {
  const int nm = static_cast<int>(file_of.size());
  const std::string& root_name = subject.skeleton.joints[0].name;
  std::vector<int> root;
  for (int m = 0; m < nm; ++m)
    if (file_of[m] >= 0 && subject.markers.markers[m].segment == root_name) root.push_back(m);
  if (root.size() < 3 || static_cast<int>(usable.size()) <= k) return SpreadFrames(usable, k);
  // The reference: the root markers' median place in a frame with all of them, centred.
  std::vector<Eigen::Vector3d> reference(nm, Eigen::Vector3d::Constant(kNaN));
  {
    std::vector<int> full;
    for (int f : usable) {
      bool all = true;
      for (int m : root) all = all && t.valid(f, file_of[m]);
      if (all) full.push_back(f);
    }
    if (full.empty()) return SpreadFrames(usable, k);
    const int f0 = full[full.size() / 2];
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    for (int m : root) centre += t.position(f0, file_of[m]);
    centre /= static_cast<double>(root.size());
    for (int m : root) reference[m] = t.position(f0, file_of[m]) - centre;
  }
  // Candidates: frames whose segments keep their shape (within
  // rigid_tolerance; the tolerance doubles until half the frames qualify), so
  // the extremes the sampling seeks are poses, not soft tissue or glitches.
  const std::vector<double> deviation = RigidityDeviation(subject, t, file_of, usable);
  double tolerance = rigid_tolerance;
  for (;;) {
    const auto ok = std::count_if(deviation.begin(), deviation.end(), [&](double v) { return v <= tolerance; });
    if (2 * ok >= static_cast<long>(usable.size())) break;
    tolerance *= 2;
  }
  std::vector<int> candidates;
  std::vector<std::vector<Eigen::Vector3d>> config;
  std::vector<Eigen::Vector3d> c;
  for (size_t i = 0; i < usable.size(); ++i)
    if (deviation[i] <= tolerance && RootFrameConfiguration(t, usable[i], file_of, root, reference, &c))
      candidates.push_back(usable[i]), config.push_back(c);
  const int n = static_cast<int>(candidates.size());
  if (n <= k) return SpreadFrames(usable, k);
  // The median configuration (per marker and axis), and the frame nearest it.
  std::vector<Eigen::Vector3d> median(nm, Eigen::Vector3d::Constant(kNaN));
  std::vector<double> values;
  for (int m = 0; m < nm; ++m)
    for (int a = 0; a < 3; ++a) {
      values.clear();
      for (const auto& cf : config)
        if (std::isfinite(cf[m][a])) values.push_back(cf[m][a]);
      if (values.empty()) continue;
      std::nth_element(values.begin(), values.begin() + static_cast<long>(values.size() / 2), values.end());
      median[m][a] = values[values.size() / 2];
    }
  std::vector<double> nearest(n);
  for (int i = 0; i < n; ++i) nearest[i] = ConfigurationDistance(config[i], median);
  int pick = static_cast<int>(std::min_element(nearest.begin(), nearest.end()) - nearest.begin());
  std::vector<int> out;
  std::fill(nearest.begin(), nearest.end(), std::numeric_limits<double>::infinity());
  for (int round = 0; round < k; ++round) {
    out.push_back(candidates[pick]);
    for (int i = 0; i < n; ++i) nearest[i] = std::min(nearest[i], ConfigurationDistance(config[i], config[pick]));
    pick = static_cast<int>(std::max_element(nearest.begin(), nearest.end()) - nearest.begin());
    if (!(nearest[pick] > 0)) break;
  }
  std::sort(out.begin(), out.end());
  return out;
}

// Frames `frames` of `t` (in that order) as a take of their own.
MarkerTrajectories PickFrames(const MarkerTrajectories& t, const std::vector<int>& frames) {
  MarkerTrajectories out = t;
  out.Resize(static_cast<int>(frames.size()), t.num_markers());
  if (!t.uncertainty.empty()) out.uncertainty.assign(out.positions.size(), 0.0f);
  for (size_t i = 0; i < frames.size(); ++i)
    for (int m = 0; m < t.num_markers(); ++m) {
      const size_t to = out.Index(static_cast<int>(i), m), from = t.Index(frames[i], m);
      out.positions[to] = t.positions[from];
      out.states[to] = t.states[from];
      if (!t.uncertainty.empty()) out.uncertainty[to] = t.uncertainty[from];
    }
  return out;
}

}  // namespace

Status CalibrateSubject(const Subject& initial, const MarkerTrajectories& markers,
                        const SubjectCalibrationOptions& options, Subject* calibrated,
                        SubjectCalibrationSummary* summary) {
  std::string why;
  if (!options.IsValid(&why)) return Status::Error("calibration options: " + why);
  solve_internal::QuietCeresLogging(options.pose.verbose);
  const auto start = std::chrono::steady_clock::now();
  MOCAP_RETURN_IF_ERROR(initial.Validate());
  MOCAP_RETURN_IF_ERROR(markers.Validate());
  const Skeleton& sk = initial.skeleton;
  const int nj = sk.num_joints();
  const int nm = static_cast<int>(initial.markers.markers.size());
  std::vector<int> file_of(nm, -1);
  int matched = 0;
  {
    std::vector<char> taken(nm, 0);
    for (int i = 0; i < markers.num_markers(); ++i) {
      const int m = initial.markers.Find(markers.labels[i]);
      if (m < 0 || taken[m]) continue;
      taken[m] = 1;
      file_of[m] = i;
      ++matched;
    }
  }
  if (matched == 0)
    return Status::Error("calibration: no marker label matches the marker set '" + initial.markers.name + "'");

  // Usable frames, then `frames` of them (options.selection).
  std::vector<int> usable;
  for (int f = 0; f < markers.num_frames; ++f) {
    int present = 0;
    for (int m = 0; m < nm; ++m) present += file_of[m] >= 0 && markers.valid(f, file_of[m]);
    if (present >= 3 && present >= options.min_present_fraction * matched) usable.push_back(f);
  }
  if (usable.empty()) return Status::Error("calibration: no frame has enough markers present");
  SubjectCalibrationSummary s;
  // The pose grid: every k-th usable frame, at most initial_pose_frames of
  // them, solved in time order with the initial subject (warm starts, the
  // backward pass; no smoother). The chosen frames come from the grid and
  // take their initial poses from that solve.
  const int step = std::max<int>(
      1, static_cast<int>((usable.size() + options.initial_pose_frames - 1) / options.initial_pose_frames));
  std::vector<int> grid;
  for (size_t i = 0; i < usable.size(); i += static_cast<size_t>(step)) grid.push_back(usable[i]);
  s.frames_used = options.selection == SubjectCalibrationOptions::Selection::kCoverage
                      ? CoverageFrames(initial, markers, file_of, grid, options.frames, options.rigid_tolerance)
                      : SpreadFrames(grid, options.frames);
  const int nf = static_cast<int>(s.frames_used.size());
  const MarkerTrajectories grid_take = PickFrames(markers, grid);
  SolveOptions pose_options = options.pose;
  pose_options.smoother_weight = 0.0;
  // Poses of the chosen frames (frame i of *out = frames_used[i]) from the grid solved on `subject`.
  auto pose_chosen = [&](const Subject& subject, Motion* out) -> Status {
    Motion solved;
    const auto t0 = std::chrono::steady_clock::now();
    MOCAP_RETURN_IF_ERROR(SolveMotion(subject, grid_take, pose_options, &solved, nullptr));
    s.pose_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    out->InitRest(subject.skeleton, nf, markers.frame_rate);
    for (int i = 0; i < nf; ++i) {
      const int g = static_cast<int>(std::lower_bound(grid.begin(), grid.end(), s.frames_used[i]) - grid.begin());
      for (int j = 0; j < nj; ++j) {
        out->rotation(i, j) = solved.rotation(g, j);
        out->translation(i, j) = solved.translation(g, j);
      }
    }
    return Status::Ok();
  };
  Motion motion;
  MOCAP_RETURN_IF_ERROR(pose_chosen(initial, &motion));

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
  auto set_poses = [&](const Motion& from) {
    std::fill(pose.begin(), pose.end(), 0.0);
    for (int i = 0; i < nf; ++i) {
      double* base = pose.data() + static_cast<size_t>(i) * per_frame;
      for (int a = 0; a < 3; ++a) base[a] = from.translation(i, 0)[a];
      for (int j = 0; j < nj; ++j) {
        refs[static_cast<size_t>(i) * nj + j] = from.rotation(i, j);
        if (sk.joints[j].type == JointType::kHinge)
          base[block_start[j]] = solve_internal::HingeAngle(sk.joints[j], from.rotation(i, j));
      }
    }
  };
  set_poses(motion);
  auto current = [&]() {
    Subject out = initial;
    for (int j = 1; j < nj; ++j) out.skeleton.joints[j].rest_translation *= scales[group_of_parent[j]];
    for (int m = 0; m < nm; ++m) out.markers.markers[m].offset = offsets[m];
    return out;
  };

  // The samples: (chosen frame, marker) pairs present in the take.
  struct Sample {
    int frame, marker;  // index into frames_used, subject marker
  };
  std::vector<Sample> samples;
  for (int i = 0; i < nf; ++i)
    for (int m = 0; m < nm; ++m)
      if (file_of[m] >= 0 && markers.valid(s.frames_used[i], file_of[m])) samples.push_back({i, m});
  s.samples = static_cast<int>(samples.size());
  std::vector<char> keep(samples.size(), 1);

  // One fit over the kept samples, from the current poses, scales and offsets.
  // Returns the marker RMS over the kept samples before (*before) and after it.
  ceres::CauchyLoss loss(options.robust_scale / options.marker_sigma);
  std::vector<std::unique_ptr<CalibMarkerCost>> evaluators;  // per sample, to measure errors (not owned by Ceres)
  std::vector<std::vector<double*>> sample_blocks(samples.size());
  std::vector<std::vector<int>> sample_sizes(samples.size());
  auto make_cost = [&](size_t k) {
    const Sample& smp = samples[k];
    const int f = s.frames_used[smp.frame];
    double* base = pose.data() + static_cast<size_t>(smp.frame) * per_frame;
    auto c = std::make_unique<CalibMarkerCost>();
    c->skeleton = &sk;
    for (int j = sk.FindJoint(initial.markers.markers[smp.marker].segment); j >= 0; j = sk.joints[j].parent)
      c->chain.push_back(j);
    std::reverse(c->chain.begin(), c->chain.end());
    std::vector<double*>& blocks = sample_blocks[k];
    std::vector<int>& sizes = sample_sizes[k];
    blocks = {base};
    sizes = {3};
    c->pose_param.assign(c->chain.size(), -1);
    c->scale_param.assign(c->chain.size(), -1);
    for (size_t q = 0; q < c->chain.size(); ++q) {
      const int j = c->chain[q];
      if (block_size[j] == 0) continue;
      c->pose_param[q] = static_cast<int>(blocks.size());
      blocks.push_back(base + block_start[j]);
      sizes.push_back(block_size[j]);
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
      sizes.push_back(1);
    }
    c->offset_param = static_cast<int>(blocks.size());
    blocks.push_back(offsets[smp.marker].data());
    sizes.push_back(3);
    c->ref = refs.data() + static_cast<size_t>(smp.frame) * nj;
    c->measured = markers.position(f, file_of[smp.marker]);
    c->inv_sigma = std::sqrt(initial.markers.markers[smp.marker].weight) / options.marker_sigma;
    return c;
  };
  for (size_t k = 0; k < samples.size(); ++k) evaluators.push_back(make_cost(k));
  // |model - measured| of sample k at the current parameters, m.
  auto error = [&](size_t k) {
    double r[3];
    std::vector<const double*> p(sample_blocks[k].begin(), sample_blocks[k].end());
    (*evaluators[k])(p.data(), r);
    return Eigen::Vector3d(r[0], r[1], r[2]).norm() / evaluators[k]->inv_sigma;
  };
  auto rms = [&]() {
    double sum2 = 0.0;
    long n = 0;
    for (size_t k = 0; k < samples.size(); ++k)
      if (keep[k]) sum2 += std::pow(error(k), 2), ++n;
    return n > 0 ? std::sqrt(sum2 / n) : 0.0;
  };
  // The priors weigh as much against the data whatever the number of frames:
  // their sigmas are set for prior_frames frames, and the data term grows
  // with the frames. Without this, more frames of a take whose soft tissue
  // moves (cmu_85_02's tumble) outweigh the priors that hold the scales the
  // markers barely see (pelvis against chest, the markerless spine and neck)
  // and drag them off.
  const double prior_gain = std::sqrt(std::max(1.0, static_cast<double>(nf) / options.prior_frames));
  auto fit = [&]() -> Status {
    ceres::Problem::Options po;
    po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem problem(po);
    for (size_t k = 0; k < samples.size(); ++k) {
      if (!keep[k]) continue;
      std::unique_ptr<CalibMarkerCost> c = make_cost(k);
      auto* fn = new ceres::DynamicAutoDiffCostFunction<CalibMarkerCost, 8>(c.release());
      for (int size : sample_sizes[k]) fn->AddParameterBlock(size);
      fn->SetNumResiduals(3);
      problem.AddResidualBlock(fn, &loss, sample_blocks[k]);
    }
    for (int m = 0; m < nm; ++m) {
      if (!problem.HasParameterBlock(offsets[m].data())) continue;
      const MarkerDef& def = initial.markers.markers[m];
      const double inv_sigma = prior_gain / (def.offset_sigma > 0 ? def.offset_sigma : options.offset_prior_sigma);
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
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PriorCost<1>, 1, 1>(new PriorCost<1>{
                                   Eigen::Matrix<double, 1, 1>(1.0), prior_gain / options.scale_prior_sigma}),
                               nullptr, &sc);
      problem.SetParameterLowerBound(&sc, 0, 0.5);
      problem.SetParameterUpperBound(&sc, 0, 2.0);
    }
    ceres::Solver::Options so;
    solve_internal::UseSparseCholesky(&so);
    so.max_num_iterations = options.max_iterations;
    // Converged when an iteration changes the cost by under 1e-7 of itself:
    // the offsets and scales then move by well under a micrometre (1e-12 ran
    // every fit of cmu_85_02 to the 100-iteration cap for no change).
    so.function_tolerance = 1e-7;
    so.gradient_tolerance = 1e-12;
    so.parameter_tolerance = 1e-9;
    so.num_threads = 1;
    so.logging_type = ceres::SILENT;
    ceres::Solver::Summary cs;
    ceres::Solve(so, &problem, &cs);
    s.iterations += static_cast<int>(cs.iterations.size());
    if (!cs.IsSolutionUsable()) return Status::Error("calibration: the solver failed: " + cs.message);
    return Status::Ok();
  };

  s.rms_before = rms();
  MOCAP_RETURN_IF_ERROR(fit());
  // Trim: samples the fitted model leaves far off are left out, and the fit
  // repeated from where it stopped.
  if (options.trim_threshold > 0) {
    for (size_t k = 0; k < samples.size(); ++k)
      if (error(k) > options.trim_threshold) keep[k] = 0, ++s.samples_trimmed;
    if (s.samples_trimmed > 0) MOCAP_RETURN_IF_ERROR(fit());
  }
  // Re-pose: the chosen frames solved again with the subject as fitted (a
  // better subject finds better basins than the initial one did), then fit
  // again from those poses, as long as that lowers the fit's marker RMS.
  for (int round = 0; round < options.repose_rounds; ++round) {
    const double before = rms();
    const std::vector<double> keep_pose = pose, keep_scales = scales;
    const std::vector<Eigen::Vector3d> keep_offsets = offsets;
    const std::vector<Eigen::Quaterniond> keep_refs = refs;
    Motion reposed;
    MOCAP_RETURN_IF_ERROR(pose_chosen(current(), &reposed));
    set_poses(reposed);
    MOCAP_RETURN_IF_ERROR(fit());
    if (rms() < before) continue;
    pose = keep_pose, scales = keep_scales, offsets = keep_offsets, refs = keep_refs;
    break;
  }
  s.rms_after = rms();

  Subject out = current();
  s.scales = scales;
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  *calibrated = std::move(out);
  if (summary) *summary = std::move(s);
  return Status::Ok();
}

}  // namespace mocap
