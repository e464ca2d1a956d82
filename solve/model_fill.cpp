#include "solve/model_fill.h"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "data/kinematics.h"

namespace mocap {

bool ModelFillOptions::IsValid(std::string* error) const {
  auto fail = [&](const char* why) {
    if (error) *error = why;
    return false;
  };
  if (!(max_gap_s > 0) || !(max_gap_s <= 60)) return fail("max_gap_s must be in (0, 60] seconds");
  if (!(max_residual_m > 0) || !std::isfinite(max_residual_m)) return fail("max_residual_m must be finite and > 0");
  if (!calibration.IsValid(error) || !solve.IsValid(error)) return false;
  return true;
}

std::string ModelFillSummary::OneLine() const {
  char line[256];
  std::snprintf(line, sizeof(line),
                "model fill: gaps %d: filled %d (%d replacing a capture fill), untrusted %d; samples filled %d; "
                "solve RMS %.2f mm",
                gaps_found, gaps_filled, gaps_replaced, gaps_untrusted, samples_filled, 1000 * solve_rms);
  return line;
}

namespace {

bool Anchor(SampleState s) { return s == SampleState::kMeasured || s == SampleState::kFiltered; }

}  // namespace

Status FillGapsFromModel(const Subject& initial, const ModelFillOptions& options, MarkerTrajectories* markers,
                         ModelFillSummary* summary) {
  std::string why;
  if (!options.IsValid(&why)) return Status::Error("model fill: options: " + why);
  if (!markers) return Status::Error("model fill: no trajectories given");
  MOCAP_RETURN_IF_ERROR(markers->Validate());
  MarkerTrajectories& m = *markers;

  // The solve sees the measured (and filtered) samples only.
  MarkerTrajectories measured = m;
  for (size_t i = 0; i < measured.states.size(); ++i)
    if (!Anchor(measured.states[i])) measured.states[i] = SampleState::kMissing;
  Subject subject = initial;
  if (options.calibrate) {
    SubjectCalibrationSummary cs;
    const Status s = CalibrateSubject(initial, measured, options.calibration, &subject, &cs);
    if (!s.ok()) return Status::Error("model fill: " + s.message());
  }
  Motion motion;
  SolveSummary solved;
  if (Status s = SolveMotion(subject, measured, options.solve, &motion, &solved); !s.ok())
    return Status::Error("model fill: " + s.message());

  // Each file marker's position on the solved skeleton, every frame.
  const int nk = m.num_markers();
  std::vector<int> def(nk, -1), segment(nk, -1);
  for (int k = 0; k < nk; ++k) {
    def[k] = subject.markers.Find(m.labels[k]);
    if (def[k] >= 0) segment[k] = subject.skeleton.FindJoint(subject.markers.markers[def[k]].segment);
  }
  std::vector<Eigen::Vector3d> model(static_cast<size_t>(m.num_frames) * nk, Eigen::Vector3d::Zero());
  std::vector<Rigid3d> world;
  for (int f = 0; f < m.num_frames; ++f) {
    ForwardKinematics(subject.skeleton, motion, f, &world);
    for (int k = 0; k < nk; ++k)
      if (segment[k] >= 0) model[m.Index(f, k)] = world[segment[k]] * subject.markers.markers[def[k]].offset;
  }

  // Is each marker's place fixed without it? Its segment's turn is fixed by
  // the joint centre and the segment's other markers when those span a plane;
  // when they span only a line (a wrist's two markers on its axis), a marker
  // off that line is the only one that sees the turn about it, unless markers
  // below the segment do (a thigh's turn through the knee and the shank). Such
  // a marker fits itself in the solve, so its residual says nothing; its gaps
  // are left to the capture's fills.
  const Skeleton& sk = subject.skeleton;
  std::vector<bool> placed_without(nk, false);
  for (int k = 0; k < nk; ++k) {
    if (segment[k] < 0) continue;
    std::vector<Eigen::Vector3d> points{Eigen::Vector3d::Zero()};
    bool below = false;
    for (int o = 0; o < nk; ++o) {
      if (o == k || segment[o] < 0) continue;
      if (segment[o] == segment[k]) points.push_back(subject.markers.markers[def[o]].offset);
      for (int j = sk.joints[segment[o]].parent; j >= 0 && !below; j = sk.joints[j].parent) below = j == segment[k];
    }
    Eigen::Matrix3Xd centred(3, points.size());
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const Eigen::Vector3d& p : points) mean += p;
    mean /= static_cast<double>(points.size());
    for (size_t i = 0; i < points.size(); ++i) centred.col(i) = points[i] - mean;
    const Eigen::JacobiSVD<Eigen::Matrix3Xd> svd(centred, Eigen::ComputeFullU);
    const bool plane = points.size() >= 3 && svd.singularValues()(1) > 0.005;
    const Eigen::Vector3d axis = svd.matrixU().col(0);
    const Eigen::Vector3d rel = subject.markers.markers[def[k]].offset - mean;
    const bool on_line = points.size() >= 2 && (rel - rel.dot(axis) * axis).norm() <= 0.01;
    placed_without[k] = plane || on_line || below;
  }

  ModelFillSummary s;
  s.solve_rms = solved.rms;
  const int max_frames = static_cast<int>(std::floor(options.max_gap_s * m.frame_rate + 1e-9));
  MarkerTrajectories out = m;
  const bool had_uncertainty = !m.uncertainty.empty();
  for (int k = 0; k < nk; ++k) {
    if (segment[k] < 0) continue;
    int last = -1;
    for (int f = 0; f < m.num_frames; ++f) {
      if (!Anchor(m.state(f, k))) continue;
      const int a = last, b = f;
      last = f;
      const int n = b - a - 1;
      if (a < 0 || n < 1 || n > max_frames) continue;
      ++s.gaps_found;
      // The model's residual on this marker's measured samples around the gap.
      const int w = std::max(n, 10);
      double sum2 = 0;
      int count = 0;
      for (int g = std::max(0, a - w + 1); g < std::min(m.num_frames, b + w); ++g) {
        if (g > a && g < b) continue;
        if (!Anchor(m.state(g, k))) continue;
        sum2 += (model[m.Index(g, k)] - m.position(g, k)).squaredNorm();
        ++count;
      }
      if (!placed_without[k] || count < 4 || !(std::sqrt(sum2 / count) <= options.max_residual_m)) {
        ++s.gaps_untrusted;
        continue;
      }
      const Eigen::Vector3d at_a = m.position(a, k) - model[m.Index(a, k)];
      const Eigen::Vector3d at_b = m.position(b, k) - model[m.Index(b, k)];
      bool replaced = false;
      for (int g = a + 1; g < b; ++g) {
        const double t = static_cast<double>(g - a) / (b - a);
        const size_t i = out.Index(g, k);
        replaced = replaced || out.states[i] == SampleState::kFilled;
        out.positions[i] = model[i] + (1 - t) * at_a + t * at_b;
        out.states[i] = SampleState::kFilled;
        if (had_uncertainty) out.uncertainty[i] = NAN;
      }
      ++s.gaps_filled;
      s.gaps_replaced += replaced;
      s.samples_filled += n;
    }
  }
  *markers = std::move(out);
  if (summary) *summary = s;
  return Status::Ok();
}

}  // namespace mocap
