#include "solve/opensim_ik.h"

#include <ceres/ceres.h>
#include <glog/logging.h>

#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>

namespace mocap {
namespace {

// One coordinate's effect through one TransformAxis, in ground: a rotation
// about `vec` through `origin`, or a translation along `vec`; scaled by f'(q).
struct AxisEntry {
  int coordinate;
  double fprime;
  bool rotation;
  Eigen::Vector3d vec;
  Eigen::Vector3d origin;
};

struct Kinematics {
  std::vector<Eigen::Isometry3d> pose;          // ground_from_body
  std::vector<std::vector<AxisEntry>> entries;  // per joint (sorted order)
};

void ComputeKinematics(const OsimModel& model, const std::vector<double>& q, Kinematics* k) {
  const size_t nj = model.joints.size();
  k->pose.assign(model.bodies.size(), Eigen::Isometry3d::Identity());
  k->entries.resize(nj);
  for (size_t ji = 0; ji < nj; ++ji) {
    const OsimJoint& j = model.joints[ji];
    auto& entries = k->entries[ji];
    entries.clear();
    const Eigen::Isometry3d ground_from_p =
        (j.parent.body < 0 ? Eigen::Isometry3d::Identity() : k->pose[j.parent.body]) * j.parent.body_from_frame;
    const Eigen::Matrix3d& r_gp = ground_from_p.linear();
    Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
    Eigen::Vector3d t = Eigen::Vector3d::Zero();
    for (int i = 0; i < 6; ++i) {
      const OsimTransformAxis& a = j.axes[i];
      const double x = a.coordinate >= 0 ? q[a.coordinate] : 0.0;
      const double v = a.function.Value(x);
      if (i < 3) {
        if (a.coordinate >= 0)
          entries.push_back(
              {a.coordinate, a.function.Derivative(x), true, r_gp * (r * a.axis), Eigen::Vector3d::Zero()});
        r = r * Eigen::AngleAxisd(v, a.axis).toRotationMatrix();
      } else {
        if (a.coordinate >= 0)
          entries.push_back({a.coordinate, a.function.Derivative(x), false, r_gp * a.axis, Eigen::Vector3d::Zero()});
        t += v * a.axis;
      }
    }
    const Eigen::Vector3d origin = ground_from_p * t;
    for (auto& e : entries) e.origin = origin;
    Eigen::Isometry3d p_from_m = Eigen::Isometry3d::Identity();
    p_from_m.linear() = r;
    p_from_m.translation() = t;
    k->pose[j.child_body] = ground_from_p * p_from_m * j.child.body_from_frame.inverse();
  }
}

// Index (sorted order) of the joint whose child is each body.
std::vector<int> BodyJoints(const OsimModel& model) {
  std::vector<int> bj(model.bodies.size(), -1);
  for (size_t j = 0; j < model.joints.size(); ++j) bj[model.joints[j].child_body] = static_cast<int>(j);
  return bj;
}

// d position / d parameter: coordinate c moves column column_of[c] (-1 none)
// by chain[c] per unit of that parameter (1, or an eliminated coupler's f').
void AddMarkerColumns(const OsimModel& model, const Kinematics& k, const std::vector<int>& body_joint, int body,
                      const Eigen::Vector3d& p, double scale, double* rows[3], const std::vector<int>& column_of,
                      const std::vector<double>& chain) {
  int j = body < 0 ? -1 : body_joint[body];
  while (j >= 0) {
    for (const AxisEntry& e : k.entries[j]) {
      const int col = column_of[e.coordinate];
      if (col < 0) continue;
      const Eigen::Vector3d d = e.rotation ? Eigen::Vector3d(e.vec.cross(p - e.origin)) : e.vec;
      const double s = scale * e.fprime * chain[e.coordinate];
      for (int a = 0; a < 3; ++a) rows[a][col] += s * d[a];
    }
    const int parent = model.joints[j].parent.body;
    j = parent < 0 ? -1 : body_joint[parent];
  }
}

// Per-frame data the cost functions read (set before each Solve).
struct FrameData {
  const OsimModel* model = nullptr;
  const OpenSimIkTasks* tasks = nullptr;
  std::vector<int> free;       // coordinate index per parameter
  std::vector<int> column_of;  // parameter index per coordinate, -1 locked (an eliminated one: its independent's)
  std::vector<double> q;       // full coordinates (locked at default)
  std::vector<Eigen::Vector3d> measured;  // per marker task
  std::vector<char> present;              // per marker task
  std::vector<int> body_joint;
  bool exact = true;  // couplers eliminated (infinite constraint weight), else penalised
  int num_residuals() const {
    return 3 * static_cast<int>(tasks->markers.size()) + static_cast<int>(tasks->coordinates.size()) +
           (exact ? 0 : static_cast<int>(model->couplers.size()));
  }
  // Full coordinates from the parameters; `chain` (may be null) gets
  // d q_c / d (its column's parameter): 1, or f' for an eliminated coupler.
  void Fill(const double* params, std::vector<double>* q_full, std::vector<double>* chain = nullptr) const {
    *q_full = q;
    for (size_t i = 0; i < free.size(); ++i) (*q_full)[free[i]] = params[i];
    if (chain) chain->assign(q.size(), 1.0);
    if (!exact) return;
    for (const OsimCoupler& k : model->couplers) {
      if (model->coordinates[k.dependent].locked) continue;
      const double x = (*q_full)[k.independent];
      (*q_full)[k.dependent] = k.Value(x);
      if (chain) (*chain)[k.dependent] = k.Derivative(x);
    }
  }
  void Residuals(const std::vector<double>& qf, const std::vector<Eigen::Vector3d>& pos, double* r) const {
    const auto& mt = tasks->markers;
    for (size_t i = 0; i < mt.size(); ++i) {
      const Eigen::Vector3d e = present[i]
                                    ? Eigen::Vector3d(std::sqrt(mt[i].weight) * (pos[mt[i].model_marker] - measured[i]))
                                    : Eigen::Vector3d::Zero();
      r[3 * i] = e.x();
      r[3 * i + 1] = e.y();
      r[3 * i + 2] = e.z();
    }
    const auto& ct = tasks->coordinates;
    for (size_t c = 0; c < ct.size(); ++c)
      r[3 * mt.size() + c] = std::sqrt(ct[c].weight) * (qf[ct[c].coordinate] - ct[c].value);
    if (exact) return;
    const double w = std::sqrt(tasks->constraint_weight);
    const auto& ks = model->couplers;
    for (size_t k = 0; k < ks.size(); ++k)
      r[3 * mt.size() + ct.size() + k] = w * (qf[ks[k].dependent] - ks[k].Value(qf[ks[k].independent]));
  }
};

class AnalyticCost : public ceres::CostFunction {
 public:
  explicit AnalyticCost(const FrameData* data) : data_(data) {
    set_num_residuals(data->num_residuals());
    mutable_parameter_block_sizes()->push_back(static_cast<int>(data->free.size()));
  }
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    const FrameData& d = *data_;
    d.Fill(parameters[0], &q_, &chain_);
    ComputeKinematics(*d.model, q_, &k_);
    const auto& markers = d.model->markers;
    pos_.resize(markers.size());
    for (size_t m = 0; m < markers.size(); ++m)
      pos_[m] = markers[m].body < 0 ? markers[m].location : k_.pose[markers[m].body] * markers[m].location;
    d.Residuals(q_, pos_, residuals);
    if (jacobians && jacobians[0]) {
      const int n = static_cast<int>(d.free.size());
      double* jac = jacobians[0];
      std::fill(jac, jac + static_cast<size_t>(num_residuals()) * n, 0.0);
      const auto& mt = d.tasks->markers;
      for (size_t i = 0; i < mt.size(); ++i) {
        if (!d.present[i]) continue;
        const OsimMarker& mk = markers[mt[i].model_marker];
        double* rows[3] = {jac + (3 * i) * n, jac + (3 * i + 1) * n, jac + (3 * i + 2) * n};
        AddMarkerColumns(*d.model, k_, d.body_joint, mk.body, pos_[mt[i].model_marker], std::sqrt(mt[i].weight), rows,
                         d.column_of, chain_);
      }
      const auto& ct = d.tasks->coordinates;
      for (size_t c = 0; c < ct.size(); ++c) {
        const int col = d.column_of[ct[c].coordinate];
        if (col >= 0) jac[(3 * mt.size() + c) * n + col] += std::sqrt(ct[c].weight) * chain_[ct[c].coordinate];
      }
      if (!d.exact) {
        const double w = std::sqrt(d.tasks->constraint_weight);
        const auto& ks = d.model->couplers;
        for (size_t k = 0; k < ks.size(); ++k) {
          double* row = jac + (3 * mt.size() + ct.size() + k) * n;
          if (const int col = d.column_of[ks[k].dependent]; col >= 0) row[col] += w;
          if (const int col = d.column_of[ks[k].independent]; col >= 0)
            row[col] -= w * ks[k].Derivative(q_[ks[k].independent]);
        }
      }
    }
    return true;
  }

 private:
  const FrameData* data_;
  mutable std::vector<double> q_, chain_;
  mutable Kinematics k_;
  mutable std::vector<Eigen::Vector3d> pos_;
};

struct NumericFunctor {
  const FrameData* data;
  bool operator()(double const* const* parameters, double* residuals) const {
    std::vector<double> q;
    data->Fill(parameters[0], &q);
    data->Residuals(q, OsimMarkerPositions(*data->model, q), residuals);
    return true;
  }
};

}  // namespace

bool OpenSimIkOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (max_iterations < 1) return fail("max_iterations must be >= 1");
  if (!(function_tolerance > 0) || !(parameter_tolerance > 0)) return fail("tolerances must be > 0");
  return true;
}

std::string OpenSimIkSummary::OneLine() const {
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "%d frames, marker RMS mean %.2f mm (worst %.2f mm), max error %.2f mm, %.1f iterations/frame, "
                "%.3f ms/frame",
                frames, 1e3 * mean_rms, 1e3 * worst_rms, 1e3 * worst_max, mean_iterations,
                frames > 0 ? 1e3 * seconds / frames : 0.0);
  return buf;
}

Status ResolveOpenSimIkTasks(const OsimModel& model, const OsimIkSetup& setup, const MarkerTrajectories& markers,
                             OpenSimIkTasks* tasks, std::vector<std::string>* dropped) {
  *tasks = OpenSimIkTasks();
  if (dropped) dropped->clear();
  for (const auto& t : setup.marker_tasks) {
    if (!t.apply || t.weight <= 0) continue;
    const int mm = model.FindMarker(t.name), dm = markers.Find(t.name);
    if (mm < 0 || dm < 0) {
      if (dropped) dropped->push_back(t.name + (mm < 0 ? " (not in the model)" : " (not in the marker file)"));
      continue;
    }
    tasks->markers.push_back({mm, dm, t.weight});
  }
  for (const auto& t : setup.coordinate_tasks) {
    if (!t.apply || t.weight <= 0) continue;
    const int c = model.FindCoordinate(t.name);
    if (c < 0) return Status::Error("IK setup: IKCoordinateTask '" + t.name + "': the model has no such coordinate");
    if (model.coordinates[c].locked) continue;
    tasks->coordinates.push_back(
        {c, t.weight, t.value_type == "manual_value" ? t.value : model.coordinates[c].default_value});
  }
  tasks->constraint_weight = setup.constraint_weight;
  if (tasks->markers.empty())
    return Status::Error("IK setup: no applied marker task names a marker in both the model and the marker file");
  return Status::Ok();
}

bool OpenSimFrameRange(const MarkerTrajectories& markers, double first_time, double start, double end, int* first,
                       int* last) {
  *first = -1;
  *last = -1;
  for (int f = 0; f < markers.num_frames; ++f) {
    const double t = first_time + f / markers.frame_rate;
    if (t < start - 1e-6 || t > end + 1e-6) continue;
    if (*first < 0) *first = f;
    *last = f;
  }
  return *first >= 0;
}

void OpenSimMarkerErrors(const OsimModel& model, const OpenSimIkTasks& tasks, const MarkerTrajectories& markers,
                         int frame, const std::vector<double>& q, OpenSimIkFrame* out) {
  const std::vector<Eigen::Vector3d> pos = OsimMarkerPositions(model, q);
  double sq = 0.0, mx = 0.0;
  int n = 0;
  for (const auto& t : tasks.markers) {
    if (!markers.valid(frame, t.data_marker)) continue;
    const double e = (pos[t.model_marker] - markers.position(frame, t.data_marker)).norm();
    sq += e * e;
    mx = std::max(mx, e);
    ++n;
  }
  out->total_squared_error = sq;
  out->marker_rms = n > 0 ? std::sqrt(sq / n) : 0.0;
  out->marker_max = mx;
  out->markers_used = n;
}

void OsimMarkerJacobian(const OsimModel& model, const std::vector<double>& q, std::vector<Eigen::Vector3d>* positions,
                        Eigen::MatrixXd* jacobian) {
  Kinematics k;
  ComputeKinematics(model, q, &k);
  const std::vector<int> bj = BodyJoints(model);
  const size_t nm = model.markers.size(), nc = model.coordinates.size();
  positions->resize(nm);
  // Row-major scratch, copied into the (column-major) Eigen matrix.
  std::vector<double> rows(3 * nm * nc, 0.0);
  std::vector<int> column_of(nc);
  for (size_t c = 0; c < nc; ++c) column_of[c] = static_cast<int>(c);
  const std::vector<double> chain(nc, 1.0);
  for (size_t m = 0; m < nm; ++m) {
    const OsimMarker& mk = model.markers[m];
    (*positions)[m] = mk.body < 0 ? mk.location : k.pose[mk.body] * mk.location;
    double* r[3] = {&rows[(3 * m) * nc], &rows[(3 * m + 1) * nc], &rows[(3 * m + 2) * nc]};
    AddMarkerColumns(model, k, bj, mk.body, (*positions)[m], 1.0, r, column_of, chain);
  }
  jacobian->resize(3 * nm, nc);
  for (size_t i = 0; i < 3 * nm; ++i)
    for (size_t c = 0; c < nc; ++c) (*jacobian)(i, c) = rows[i * nc + c];
}

Status SolveOpenSimIk(const OsimModel& model, const OpenSimIkTasks& tasks, const MarkerTrajectories& markers, int first,
                      int last, const OpenSimIkOptions& options, std::vector<OpenSimIkFrame>* frames,
                      OpenSimIkSummary* summary) {
  std::string why;
  if (!options.IsValid(&why)) return Status::Error("OpenSimIkOptions: " + why);
  if (first < 0 || last >= markers.num_frames || first > last)
    return Status::Error("OpenSim IK: frame range " + std::to_string(first) + ".." + std::to_string(last) +
                         " outside the marker file's " + std::to_string(markers.num_frames) + " frames");
  if (tasks.markers.empty()) return Status::Error("OpenSim IK: no marker tasks");
  for (const auto& t : tasks.markers)
    if (t.model_marker < 0 || t.model_marker >= static_cast<int>(model.markers.size()) || t.data_marker < 0 ||
        t.data_marker >= markers.num_markers())
      return Status::Error("OpenSim IK: a marker task indexes outside the model or marker file");
  for (const auto& t : tasks.coordinates)
    if (t.coordinate < 0 || t.coordinate >= static_cast<int>(model.coordinates.size()))
      return Status::Error("OpenSim IK: a coordinate task indexes outside the model");
  if (!(tasks.constraint_weight >= 0)) return Status::Error("OpenSim IK: the constraint weight must be >= 0");
  FLAGS_minloglevel = google::GLOG_FATAL;
  FLAGS_logtostderr = true;

  const auto t0 = std::chrono::steady_clock::now();
  FrameData data;
  data.model = &model;
  data.tasks = &tasks;
  data.q = model.DefaultValues();
  data.exact = std::isinf(tasks.constraint_weight);
  // An eliminated dependent coordinate is no parameter: it moves with its
  // independent one's column (through f', AnalyticCost's chain).
  std::vector<int> eliminated_by(model.coordinates.size(), -1);
  if (data.exact)
    for (const OsimCoupler& k : model.couplers)
      if (!model.coordinates[k.dependent].locked) eliminated_by[k.dependent] = k.independent;
  data.column_of.assign(model.coordinates.size(), -1);
  for (size_t c = 0; c < model.coordinates.size(); ++c) {
    if (model.coordinates[c].locked || eliminated_by[c] >= 0) continue;
    data.column_of[c] = static_cast<int>(data.free.size());
    data.free.push_back(static_cast<int>(c));
  }
  for (size_t c = 0; c < model.coordinates.size(); ++c)
    if (eliminated_by[c] >= 0) data.column_of[c] = data.column_of[eliminated_by[c]];
  data.measured.assign(tasks.markers.size(), Eigen::Vector3d::Zero());
  data.present.assign(tasks.markers.size(), 0);
  data.body_joint = BodyJoints(model);
  std::vector<double> params(data.free.size());
  for (size_t i = 0; i < data.free.size(); ++i) {
    const OsimCoordinate& c = model.coordinates[data.free[i]];
    params[i] = c.clamped ? std::clamp(c.default_value, c.range_min, c.range_max) : c.default_value;
  }
  frames->clear();
  if (params.empty()) return Status::Error("OpenSim IK: every coordinate is locked");

  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  ceres::CostFunction* cost = nullptr;
  if (options.jacobian == OpenSimIkOptions::Jacobian::kAnalytic) {
    cost = new AnalyticCost(&data);
  } else {
    auto* dyn = new ceres::DynamicNumericDiffCostFunction<NumericFunctor, ceres::CENTRAL>(new NumericFunctor{&data});
    dyn->AddParameterBlock(static_cast<int>(params.size()));
    dyn->SetNumResiduals(data.num_residuals());
    cost = dyn;
  }
  problem.AddResidualBlock(cost, nullptr, params.data());
  for (size_t i = 0; i < data.free.size(); ++i) {
    const OsimCoordinate& c = model.coordinates[data.free[i]];
    if (!c.clamped) continue;
    if (std::isfinite(c.range_min)) problem.SetParameterLowerBound(params.data(), static_cast<int>(i), c.range_min);
    if (std::isfinite(c.range_max)) problem.SetParameterUpperBound(params.data(), static_cast<int>(i), c.range_max);
  }
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  so.max_num_iterations = options.max_iterations;
  so.function_tolerance = options.function_tolerance;
  so.parameter_tolerance = options.parameter_tolerance;
  so.gradient_tolerance = 1e-14;
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;

  OpenSimIkSummary sum;
  for (int f = first; f <= last; ++f) {
    for (size_t i = 0; i < tasks.markers.size(); ++i) {
      data.present[i] = markers.valid(f, tasks.markers[i].data_marker) ? 1 : 0;
      if (data.present[i]) data.measured[i] = markers.position(f, tasks.markers[i].data_marker);
    }
    ceres::Solver::Summary s;
    ceres::Solve(so, &problem, &s);
    OpenSimIkFrame out;
    out.frame = f;
    out.iterations = static_cast<int>(s.iterations.size());
    data.Fill(params.data(), &out.q);
    OpenSimMarkerErrors(model, tasks, markers, f, out.q, &out);
    sum.mean_rms += out.marker_rms;
    sum.worst_rms = std::max(sum.worst_rms, out.marker_rms);
    sum.worst_max = std::max(sum.worst_max, out.marker_max);
    sum.mean_iterations += out.iterations;
    frames->push_back(std::move(out));
  }
  sum.frames = static_cast<int>(frames->size());
  sum.mean_rms /= sum.frames;
  sum.mean_iterations /= sum.frames;
  sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (summary) *summary = sum;
  return Status::Ok();
}

}  // namespace mocap
