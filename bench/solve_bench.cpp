// The motion solve's speed per frame (41 markers, the built-in humanoid, the
// shipped CMU walk driven onto it, noise-free truth markers), beside:
//  - a plain per-frame Ceres AutoDiff solve of the same problem written here
//    (one functor, every marker, all 54 DOF in one block, rotation vectors
//    relative to rest, warm-started from the previous frame), and
//  - the same costs minimised by Ceres (per frame dense, the smoother one
//    general sparse problem), the baseline of the solve's own LM loops,
//  - a plain FK evaluation of one frame plus its 41 markers: the floor;
// and the smoother's linear solve alone, its banded block Cholesky beside
// Eigen's general sparse LDLT (AMD ordering) of the same matrix.
// Reports frames per second (items/s) on one core. OpenSim publishes ~2 ms per
// frame for an unconstrained full-body model. The real-take row: cmu_85_02
// (shared) calibrated and solved as `mocap solve` does, beside the plain
// per-frame AutoDiff solve of the same take.
#include <benchmark/benchmark.h>
#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/SparseCholesky>
#include <algorithm>
#include <random>

#include "data/bvh.h"
#include "data/formats.h"
#include "data/joint_map.h"
#include "data/kinematics.h"
#include "data/model_files.h"
#include "solve/banded.h"
#include "solve/solve.h"

namespace {

using namespace mocap;

struct Fixture {
  Subject subject;
  Motion truth;
  MarkerTrajectories markers;
  bool ok = false;
};

const Fixture& Walk() {
  static const Fixture fixture = [] {
    Fixture f;
    BvhClip clip;
    JointMap map;
    Motion driven;
    if (!LoadBuiltinSkeleton(&f.subject.skeleton).ok() ||
        !LoadBuiltinMarkerSet(f.subject.skeleton, &f.subject.markers).ok() ||
        !ReadBvh(AssetPath("cmu_131_01_start_walk_stop.bvh"), &clip).ok() ||
        !MapJointsByName(clip.animation.skeleton, f.subject.skeleton, &map).ok() ||
        !DriveSkeleton(clip.animation.skeleton, clip.animation.motion, f.subject.skeleton, map, &driven).ok())
      return f;
    const int n = std::min(300, driven.num_frames);
    f.truth.InitRest(f.subject.skeleton, n, driven.frame_rate);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < f.subject.skeleton.num_joints(); ++j) {
        f.truth.rotation(i, j) = driven.rotation(i, j);
        f.truth.translation(i, j) = driven.translation(i, j);
      }
    MarkerTrajectories& t = f.markers;
    t.frame_rate = f.truth.frame_rate;
    for (const MarkerDef& m : f.subject.markers.markers) t.labels.push_back(m.name);
    t.Resize(n, t.num_markers());
    std::vector<Rigid3d> world;
    for (int i = 0; i < n; ++i) {
      ForwardKinematics(f.subject.skeleton, f.truth, i, &world);
      for (int m = 0; m < t.num_markers(); ++m) {
        const MarkerDef& d = f.subject.markers.markers[m];
        t.positions[t.Index(i, m)] = world[f.subject.skeleton.FindJoint(d.segment)] * d.offset;
        t.states[t.Index(i, m)] = SampleState::kMeasured;
      }
    }
    f.ok = true;
    return f;
  }();
  return fixture;
}

void BM_SolveMotion(benchmark::State& state) {
  const Fixture& f = Walk();
  if (!f.ok) return state.SkipWithError("cannot build the walk fixture");
  for (auto _ : state) {
    Motion motion;
    SolveSummary summary;
    if (!SolveMotion(f.subject, f.markers, SolveOptions{}, &motion, &summary).ok())
      return state.SkipWithError("solve failed");
    state.counters["rms_mm"] = 1000 * summary.rms;
    double iterations = 0;
    for (const FrameFit& fit : summary.frame_fits) iterations += fit.iterations;
    state.counters["frame_iters"] = iterations / std::max<size_t>(1, summary.frame_fits.size());
    state.counters["smoother_iters"] = summary.smoother_iterations;
    state.counters["struggled"] = static_cast<double>(summary.struggled_frames.size());
  }
  state.SetItemsProcessed(state.iterations() * f.markers.num_frames);
}
BENCHMARK(BM_SolveMotion)->Unit(benchmark::kMillisecond)->UseRealTime();

// The same costs minimised by Ceres (SolveOptions::use_ceres: per frame dense,
// the smoother one general sparse problem): the baseline of the solve's own
// LM loops.
void BM_SolveMotionCeres(benchmark::State& state) {
  const Fixture& f = Walk();
  if (!f.ok) return state.SkipWithError("cannot build the walk fixture");
  SolveOptions options;
  options.use_ceres = true;
  for (auto _ : state) {
    Motion motion;
    SolveSummary summary;
    if (!SolveMotion(f.subject, f.markers, options, &motion, &summary).ok()) return state.SkipWithError("solve failed");
    state.counters["rms_mm"] = 1000 * summary.rms;
    state.counters["smoother_iters"] = summary.smoother_iterations;
  }
  state.SetItemsProcessed(state.iterations() * f.markers.num_frames);
}
BENCHMARK(BM_SolveMotionCeres)->Unit(benchmark::kMillisecond)->UseRealTime();

// The same without the whole-clip smoother (smoother_weight 0): the per-frame part alone.
void BM_SolveMotionNoSmoother(benchmark::State& state) {
  const Fixture& f = Walk();
  if (!f.ok) return state.SkipWithError("cannot build the walk fixture");
  SolveOptions options;
  options.smoother_weight = 0;
  for (auto _ : state) {
    Motion motion;
    SolveSummary summary;
    if (!SolveMotion(f.subject, f.markers, options, &motion, &summary).ok()) return state.SkipWithError("solve failed");
    state.counters["rms_mm"] = 1000 * summary.rms;
  }
  state.SetItemsProcessed(state.iterations() * f.markers.num_frames);
}
BENCHMARK(BM_SolveMotionNoSmoother)->Unit(benchmark::kMillisecond)->UseRealTime();

// The plain baseline: every marker in one AutoDiff functor over all DOF.
struct PlainPose {
  const Skeleton* skeleton;
  const MarkerSet* markers;
  std::vector<int> segment, block;
  const MarkerTrajectories* t;
  int frame = 0;
  template <typename T>
  bool operator()(const T* x, T* residual) const {
    const int n = skeleton->num_joints();
    std::vector<Eigen::Quaternion<T>> r(n);
    std::vector<Eigen::Matrix<T, 3, 1>> tr(n);
    for (int j = 0; j < n; ++j) {
      const Joint& joint = skeleton->joints[j];
      tr[j] = j == 0 ? Eigen::Matrix<T, 3, 1>(x[0], x[1], x[2]) : joint.rest_translation.cast<T>();
      r[j] = joint.rest_rotation.cast<T>();
      if (joint.type == JointType::kBall || joint.type == JointType::kFree) {
        T q[4];
        ceres::AngleAxisToQuaternion(x + block[j], q);
        r[j] = r[j] * Eigen::Quaternion<T>(q[0], q[1], q[2], q[3]);
      } else if (joint.type == JointType::kHinge) {
        const Eigen::Vector3d a = joint.axis.normalized();
        using std::cos;
        using std::sin;
        const T h = x[block[j]] * 0.5;
        r[j] = r[j] * Eigen::Quaternion<T>(cos(h), sin(h) * a.x(), sin(h) * a.y(), sin(h) * a.z());
      }
    }
    std::vector<Rigid3<T>> world(n);
    ForwardKinematics<T>(*skeleton, r.data(), tr.data(), world.data());
    for (size_t m = 0; m < markers->markers.size(); ++m) {
      if (!t->valid(frame, static_cast<int>(m))) {  // a real take's missing sample
        for (int k = 0; k < 3; ++k) residual[3 * m + k] = T(0.0);
        continue;
      }
      const Eigen::Matrix<T, 3, 1> p = world[segment[m]] * markers->markers[m].offset.cast<T>();
      for (int k = 0; k < 3; ++k) residual[3 * m + k] = p[k] - T(t->position(frame, static_cast<int>(m))[k]);
    }
    return true;
  }
};

// The plain per-frame AutoDiff solve of `f` (markers in the subject's order),
// from `start` (root translation) at frame 0, warm-started frame to frame.
void PlainAutoDiffSolve(benchmark::State& state, const Fixture& f, const Eigen::Vector3d& t0) {
  const Skeleton& sk = f.subject.skeleton;
  constexpr int kDof = 54, kResiduals = 123;
  auto* functor = new PlainPose{&sk, &f.subject.markers, {}, {}, &f.markers, 0};
  int total = 3;
  for (const Joint& j : sk.joints) {
    const int size = (j.type == JointType::kBall || j.type == JointType::kFree) ? 3 : j.type == JointType::kHinge;
    functor->block.push_back(total);
    total += size;
  }
  for (const MarkerDef& m : f.subject.markers.markers) functor->segment.push_back(sk.FindJoint(m.segment));
  if (total != kDof || f.markers.num_markers() * 3 != kResiduals) return state.SkipWithError("unexpected model size");
  std::vector<double> x(kDof, 0.0);
  ceres::Problem problem;
  problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PlainPose, kResiduals, kDof>(functor), nullptr, x.data());
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = 20;
  options.logging_type = ceres::SILENT;
  for (auto _ : state) {
    std::fill(x.begin(), x.end(), 0.0);
    for (int k = 0; k < 3; ++k) x[k] = t0[k];
    for (int i = 0; i < f.markers.num_frames; ++i) {
      functor->frame = i;
      ceres::Solver::Summary summary;
      ceres::Solve(options, &problem, &summary);
    }
  }
  state.SetItemsProcessed(state.iterations() * f.markers.num_frames);
}

void BM_PlainAutoDiffPerFrame(benchmark::State& state) {
  const Fixture& f = Walk();
  if (!f.ok) return state.SkipWithError("cannot build the walk fixture");
  // Start from the truth at frame 0 (the baseline has no initialisation of its own).
  PlainAutoDiffSolve(state, f, f.truth.translation(0, 0));
}
BENCHMARK(BM_PlainAutoDiffPerFrame)->Unit(benchmark::kMillisecond)->UseRealTime();

// A real take: cmu_85_02 (shared; 810 frames at 120 Hz, 41 markers, jumps and
// a tumble), its markers in the built-in set's order (missing samples kept
// missing). ok = false when the shared file is absent.
const Fixture& RealTake() {
  static const Fixture fixture = [] {
    Fixture f;
    MarkerTrajectories file;
    if (!LoadBuiltinSkeleton(&f.subject.skeleton).ok() ||
        !LoadBuiltinMarkerSet(f.subject.skeleton, &f.subject.markers).ok() ||
        !ReadMarkerFile(std::string(MOCAP_REPO_REAL_DATA) + "/c3d/cmu_85_02.c3d", &file).ok())
      return f;
    MarkerTrajectories& t = f.markers;
    t.frame_rate = file.frame_rate;
    for (const MarkerDef& m : f.subject.markers.markers) t.labels.push_back(m.name);
    t.Resize(file.num_frames, t.num_markers());
    for (int m = 0; m < t.num_markers(); ++m) {
      const int i = file.Find(t.labels[m]);
      if (i < 0) continue;
      for (int fr = 0; fr < file.num_frames; ++fr) {
        t.positions[t.Index(fr, m)] = file.position(fr, i);
        t.states[t.Index(fr, m)] = file.state(fr, i);
      }
    }
    f.ok = true;
    return f;
  }();
  return fixture;
}

// The real-take solve as `mocap solve` runs it: the subject calibrated on the
// take, then the motion (smoother and backward pass on), one core.
void BM_RealTakeCalibrateAndSolve(benchmark::State& state) {
  const Fixture& f = RealTake();
  if (!f.ok) return state.SkipWithError("shared c3d/cmu_85_02.c3d absent");
  for (auto _ : state) {
    Subject calibrated;
    SubjectCalibrationSummary cs;
    Motion motion;
    SolveSummary summary;
    if (!CalibrateSubject(f.subject, f.markers, SubjectCalibrationOptions{}, &calibrated, &cs).ok() ||
        !SolveMotion(calibrated, f.markers, SolveOptions{}, &motion, &summary).ok())
      return state.SkipWithError("calibration or solve failed");
    state.counters["rms_mm"] = 1000 * summary.rms;
    state.counters["calibration_s"] = cs.seconds;
  }
  state.SetItemsProcessed(state.iterations() * f.markers.num_frames);
}
BENCHMARK(BM_RealTakeCalibrateAndSolve)->Unit(benchmark::kMillisecond)->UseRealTime();

// The plain per-frame AutoDiff solve of the same take on the uncalibrated
// subject, from the pelvis markers' centroid at frame 0.
void BM_RealTakePlainAutoDiff(benchmark::State& state) {
  const Fixture& f = RealTake();
  if (!f.ok) return state.SkipWithError("shared c3d/cmu_85_02.c3d absent");
  Eigen::Vector3d start = Eigen::Vector3d::Zero();
  int n = 0;
  for (int m = 0; m < f.markers.num_markers(); ++m)
    if (f.subject.markers.markers[m].segment == f.subject.skeleton.joints[0].name && f.markers.valid(0, m))
      start += f.markers.position(0, m), ++n;
  PlainAutoDiffSolve(state, f, n > 0 ? Eigen::Vector3d(start / n) : Eigen::Vector3d::Zero());
}
BENCHMARK(BM_RealTakePlainAutoDiff)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_ForwardKinematicsFloor(benchmark::State& state) {
  const Fixture& f = Walk();
  if (!f.ok) return state.SkipWithError("cannot build the walk fixture");
  std::vector<Rigid3d> world;
  std::vector<int> segment;
  for (const MarkerDef& m : f.subject.markers.markers) segment.push_back(f.subject.skeleton.FindJoint(m.segment));
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (auto _ : state) {
    for (int i = 0; i < f.truth.num_frames; ++i) {
      ForwardKinematics(f.subject.skeleton, f.truth, i, &world);
      for (size_t m = 0; m < segment.size(); ++m) sum += world[segment[m]] * f.subject.markers.markers[m].offset;
    }
    benchmark::DoNotOptimize(sum);
  }
  state.SetItemsProcessed(state.iterations() * f.truth.num_frames);
}
BENCHMARK(BM_ForwardKinematicsFloor)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

namespace {

// A smoother-shaped system: 300 frames of 54 values, each frame dense, each
// value coupled to itself one and two frames away (second differences).
struct BandedFixture {
  mocap::solve_internal::BandedSystem system;
  // The same H, both halves. Indices are long, not Ceres' int, so this
  // instantiation of Eigen's sparse Cholesky stays apart from the one inside
  // statically linked Ceres, which is built with other flags (no sanitizers).
  Eigen::SparseMatrix<double, Eigen::ColMajor, long> sparse;
  std::vector<Eigen::VectorXd> b;
  Eigen::VectorXd b_flat;
};

const BandedFixture& Banded() {
  static const BandedFixture fixture = [] {
    BandedFixture f;
    const int n = 54, frames = 300;
    std::mt19937 rng(3);
    std::normal_distribution<double> normal;
    f.system.Reset(n, frames);
    for (int k = 0; k < frames; ++k) {
      Eigen::MatrixXd j(3 * 41, n);
      for (int r = 0; r < j.rows(); ++r)
        for (int c = 0; c < n; ++c) j(r, c) = normal(rng);
      f.system.d[k] = (j.transpose() * j).triangularView<Eigen::Lower>();
    }
    const double s = 0.03;
    for (int k = 1; k + 1 < frames; ++k)
      for (int i = 0; i < n; ++i) {
        f.system.d[k - 1](i, i) += s * s, f.system.d[k](i, i) += 4 * s * s, f.system.d[k + 1](i, i) += s * s;
        f.system.e1[k - 1](i, i) -= 2 * s * s, f.system.e1[k](i, i) -= 2 * s * s, f.system.e2[k - 1](i, i) += s * s;
      }
    std::vector<Eigen::Triplet<double, long>> t;
    auto add = [&](int row_frame, int col_frame, const Eigen::MatrixXd& m, bool lower_only) {
      for (int r = 0; r < n; ++r)
        for (int c = 0; c < (lower_only ? r + 1 : n); ++c) {
          if (m(r, c) == 0) continue;
          t.emplace_back(row_frame * n + r, col_frame * n + c, m(r, c));
          if (row_frame != col_frame || r != c) t.emplace_back(col_frame * n + c, row_frame * n + r, m(r, c));
        }
    };
    for (int k = 0; k < frames; ++k) {
      add(k, k, f.system.d[k], true);
      if (k + 1 < frames) add(k + 1, k, f.system.e1[k], false);
      if (k + 2 < frames) add(k + 2, k, f.system.e2[k], false);
    }
    f.sparse.resize(n * frames, n * frames);
    f.sparse.setFromTriplets(t.begin(), t.end());
    f.b.resize(frames);
    f.b_flat.resize(n * frames);
    for (int k = 0; k < frames; ++k) {
      f.b[k] = Eigen::VectorXd::NullaryExpr(n, [&] { return normal(rng); });
      f.b_flat.segment(k * n, n) = f.b[k];
    }
    return f;
  }();
  return fixture;
}

void BM_SmootherBandedCholesky(benchmark::State& state) {
  const BandedFixture& f = Banded();
  mocap::solve_internal::BandedCholesky cholesky;
  std::vector<Eigen::VectorXd> x;
  for (auto _ : state) {
    if (!cholesky.Factor(f.system, 1e-4)) return state.SkipWithError("not positive definite");
    cholesky.Solve(f.b, &x);
    benchmark::DoNotOptimize(x.data());
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_SmootherBandedCholesky)->Unit(benchmark::kMillisecond)->UseRealTime();

// Baseline: Eigen's simplicial LDLT (AMD ordering), as Ceres' EIGEN_SPARSE uses, on the same matrix.
void BM_SmootherSparseLdltBaseline(benchmark::State& state) {
  const BandedFixture& f = Banded();
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double, Eigen::ColMajor, long>, Eigen::Lower, Eigen::AMDOrdering<long>>
      ldlt;
  ldlt.analyzePattern(f.sparse);
  for (auto _ : state) {
    ldlt.factorize(f.sparse);
    if (ldlt.info() != Eigen::Success) return state.SkipWithError("factorisation failed");
    Eigen::VectorXd x = ldlt.solve(f.b_flat);
    benchmark::DoNotOptimize(x.data());
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_SmootherSparseLdltBaseline)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
