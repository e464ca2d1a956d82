#include "capture/gap_fill.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "capture/triangulation.h"

namespace mocap {

bool GapFillOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& why) {
    if (error) *error = why;
    return false;
  };
  if (!std::isfinite(max_spline_gap_s) || max_spline_gap_s < 0) return fail("max_spline_gap_s must be finite and >= 0");
  if (!std::isfinite(max_fill_gap_s) || max_fill_gap_s < max_spline_gap_s)
    return fail("max_fill_gap_s must be finite and >= max_spline_gap_s");
  if (max_fill_gap_s > 60) return fail("max_fill_gap_s above 60 s is not a gap fill");
  if (min_rigid_neighbours < 3) return fail("min_rigid_neighbours must be >= 3");
  if (!(max_trial_error_m > 0) || !std::isfinite(max_trial_error_m))
    return fail("max_trial_error_m must be finite and > 0");
  return true;
}

std::string GapFillSummary::OneLine() const {
  char buf[256];
  std::snprintf(buf, sizeof(buf),
                "gaps %d: spline %d, rigid %d, pattern %d, left %d (%d untrusted); samples filled %d, still "
                "missing %d; worst trial error %.1f mm",
                gaps_found, gaps_filled_spline, gaps_filled_rigid, gaps_filled_pattern, gaps_left, gaps_left_untrusted,
                samples_filled, samples_left_missing, 1000 * worst_trial_error_m);
  return buf;
}

namespace {

bool Anchor(SampleState s) { return s == SampleState::kMeasured || s == SampleState::kFiltered; }

struct Gap {
  int marker;
  int before;  // last valid frame before the hole
  int after;   // first valid frame after it
  int length() const { return after - before - 1; }
};

// Frames a gap of `seconds` spans at `rate`, rounding down (with a guard so
// 0.1 s at 120 Hz is 12 frames, not 11).
int FramesOf(double seconds, double rate) {
  const double frames = seconds * rate;
  if (frames >= std::numeric_limits<int>::max() / 2) return std::numeric_limits<int>::max() / 2;
  return static_cast<int>(std::floor(frames + 1e-9));
}

bool AnchoredThrough(const MarkerTrajectories& m, int marker, int from, int to) {
  for (int f = from; f <= to; ++f)
    if (!Anchor(m.state(f, marker))) return false;
  return true;
}

// Rigid transform (no scale) taking `from` points onto `to` points, Kabsch.
Eigen::Matrix4d Kabsch(const Eigen::Matrix3Xd& from, const Eigen::Matrix3Xd& to) {
  return Eigen::umeyama(from, to, false);
}

Eigen::Matrix3Xd Gather(const MarkerTrajectories& m, const std::vector<int>& markers, int frame) {
  Eigen::Matrix3Xd points(3, markers.size());
  for (size_t i = 0; i < markers.size(); ++i) points.col(i) = m.position(frame, markers[i]);
  return points;
}

// True and the fill when >= min_neighbours same-segment markers are anchored
// through [before, after].
bool RigidFill(const MarkerTrajectories& m, const Gap& gap, const std::vector<int>& segment_mates, int min_neighbours,
               std::vector<Eigen::Vector3d>* fill) {
  std::vector<int> neighbours;
  for (int k : segment_mates)
    if (AnchoredThrough(m, k, gap.before, gap.after)) neighbours.push_back(k);
  if (static_cast<int>(neighbours.size()) < min_neighbours) return false;
  const Eigen::Matrix3Xd at_before = Gather(m, neighbours, gap.before);
  const Eigen::Matrix3Xd at_after = Gather(m, neighbours, gap.after);
  // Degenerate (collinear) neighbours leave the rotation about their line free.
  for (const Eigen::Matrix3Xd* cloud : {&at_before, &at_after}) {
    const Eigen::Matrix3Xd centred = cloud->colwise() - cloud->rowwise().mean();
    Eigen::JacobiSVD<Eigen::Matrix3Xd> svd(centred);
    if (svd.singularValues()(1) < 1e-3 * std::max(svd.singularValues()(0), 1e-12)) return false;
  }
  const Eigen::Vector4d p_before = m.position(gap.before, gap.marker).homogeneous();
  const Eigen::Vector4d p_after = m.position(gap.after, gap.marker).homogeneous();
  const double span = gap.after - gap.before;
  fill->clear();
  for (int f = gap.before + 1; f < gap.after; ++f) {
    const Eigen::Matrix3Xd now = Gather(m, neighbours, f);
    const Eigen::Vector3d from_before = (Kabsch(at_before, now) * p_before).head<3>();
    const Eigen::Vector3d from_after = (Kabsch(at_after, now) * p_after).head<3>();
    const double s = (f - gap.before) / span;
    fill->push_back((1 - s) * from_before + s * from_after);
  }
  return true;
}

// Standard deviation of |p_marker - p_donor| over the frames near the gap where
// both are anchored (up to max(length, 10) frames each side), or +inf.
double DistanceSpread(const MarkerTrajectories& m, const Gap& gap, int donor) {
  const int window = std::max(gap.length(), 10);
  double sum = 0, sum2 = 0;
  int n = 0;
  auto take = [&](int f) {
    if (f < 0 || f >= m.num_frames) return;
    if (!Anchor(m.state(f, gap.marker)) || !Anchor(m.state(f, donor))) return;
    const double d = (m.position(f, gap.marker) - m.position(f, donor)).norm();
    sum += d;
    sum2 += d * d;
    ++n;
  };
  for (int f = gap.before - window + 1; f <= gap.before; ++f) take(f);
  for (int f = gap.after; f < gap.after + window; ++f) take(f);
  if (n < 2) return INFINITY;
  const double mean = sum / n;
  return std::sqrt(std::max(0.0, sum2 / n - mean * mean));
}

// The same-segment mate anchored through [before, after] whose distance to
// the marker varies least near the gap, or -1.
int Donor(const MarkerTrajectories& m, const Gap& gap, const std::vector<int>& segment_mates) {
  int best = -1;
  double best_spread = INFINITY;
  for (int k : segment_mates) {
    if (!AnchoredThrough(m, k, gap.before, gap.after)) continue;
    const double spread = DistanceSpread(m, gap, k);
    if (spread < best_spread) {
      best_spread = spread;
      best = k;
    }
  }
  return best;
}

bool PatternFill(const MarkerTrajectories& m, const Gap& gap, const std::vector<int>& segment_mates,
                 std::vector<Eigen::Vector3d>* fill) {
  const int best = Donor(m, gap, segment_mates);
  if (best < 0) return false;
  const Eigen::Vector3d offset_before = m.position(gap.before, gap.marker) - m.position(gap.before, best);
  const Eigen::Vector3d offset_after = m.position(gap.after, gap.marker) - m.position(gap.after, best);
  const double span = gap.after - gap.before;
  fill->clear();
  for (int f = gap.before + 1; f < gap.after; ++f) {
    const double s = (f - gap.before) / span;
    fill->push_back(m.position(f, best) + (1 - s) * offset_before + s * offset_after);
  }
  return true;
}

// Frames of context a spline fill reads on each side of a gap of n frames.
int SplineWindow(int n) { return std::max(2 * n, 12); }

// How much context a fill may read before and after its gap: a pretend hole is
// given no more than its real gap has, so a gap at the edge of the take (one
// sample after it, say) is judged by trials as short of context as itself.
struct Context {
  int before = std::numeric_limits<int>::max();
  int after = std::numeric_limits<int>::max();
};

// A gap's context: the anchored runs at its two ends, not counting the end
// samples themselves, up to SplineWindow frames.
Context GapContext(const MarkerTrajectories& m, const Gap& gap) {
  Context c;
  c.before = c.after = 0;
  const int w = SplineWindow(gap.length());
  while (c.before < w && gap.before - c.before - 1 >= 0 && Anchor(m.state(gap.before - c.before - 1, gap.marker)))
    ++c.before;
  while (c.after < w && gap.after + c.after + 1 < m.num_frames && Anchor(m.state(gap.after + c.after + 1, gap.marker)))
    ++c.after;
  return c;
}

// The spline fills need this much context on each side of a gap beyond its
// end samples: with less they extrapolate from one side (a 0.2 s knee gap
// with one sample after it, at the end of the take: 45 mm off).
constexpr int kMinSplineContext = 2;

// The spline over a local window: FillShortGaps on a copy of this marker's
// samples within SplineWindow(n) frames of the gap (no more than `context`),
// with the gap's own frames (and, for a trial, the pretended hole) missing.
// With a donor (>= 0, a same-segment mate anchored through the gap) the spline
// runs through the marker's offset from the donor at the frames where both are
// anchored, scaled to the length blended between the gap's two ends (the mates
// keep their distance; a spline through a turning vector shortens it), and the
// fill is the donor plus that offset: the pattern fill with a curved offset,
// which follows a limb's turn about its mate where the straight blend cannot.
// False when it could not fill.
bool LocalSplineFill(const MarkerTrajectories& m, const Gap& gap, int donor, const Context& context,
                     std::vector<Eigen::Vector3d>* fill) {
  const int n = gap.length();
  const int w = SplineWindow(n);
  const int from = std::max(0, gap.before - std::min(w, context.before));
  const int to = std::min(m.num_frames - 1, gap.after + std::min(w, context.after));
  MarkerTrajectories local;
  local.frame_rate = m.frame_rate;
  local.labels = {m.labels[gap.marker]};
  local.Resize(to - from + 1, 1);
  for (int f = from; f <= to; ++f) {
    const bool hole = f > gap.before && f < gap.after;
    if (hole || !Anchor(m.state(f, gap.marker))) continue;
    if (donor >= 0 && !Anchor(m.state(f, donor))) continue;
    local.positions[f - from] =
        m.position(f, gap.marker) - (donor >= 0 ? m.position(f, donor) : Eigen::Vector3d::Zero());
    local.states[f - from] = SampleState::kMeasured;
  }
  FillShortGaps(n, &local);
  fill->clear();
  const double len_a = donor >= 0 ? (m.position(gap.before, gap.marker) - m.position(gap.before, donor)).norm() : 0;
  const double len_b = donor >= 0 ? (m.position(gap.after, gap.marker) - m.position(gap.after, donor)).norm() : 0;
  for (int f = gap.before + 1; f < gap.after; ++f) {
    if (!local.valid(f - from, 0)) return false;
    Eigen::Vector3d offset = local.position(f - from, 0);
    if (donor >= 0 && offset.norm() > 0) {
      const double s = double(f - gap.before) / (gap.after - gap.before);
      offset *= ((1 - s) * len_a + s * len_b) / offset.norm();
    }
    fill->push_back(offset + (donor >= 0 ? m.position(f, donor) : Eigen::Vector3d::Zero()));
  }
  return true;
}

enum class Method { kRigid, kPattern, kPatternSpline, kSpline };

bool FillBy(Method method, const MarkerTrajectories& m, const Gap& gap, const std::vector<int>& mates,
            const GapFillOptions& options, const Context& context, std::vector<Eigen::Vector3d>* fill) {
  switch (method) {
    case Method::kRigid:
      return options.use_rigid && RigidFill(m, gap, mates, options.min_rigid_neighbours, fill);
    case Method::kPattern:
      return options.use_pattern && PatternFill(m, gap, mates, fill);
    case Method::kPatternSpline: {
      if (!options.use_curved_pattern || std::min(context.before, context.after) < kMinSplineContext) return false;
      const int donor = Donor(m, gap, mates);
      return donor >= 0 && LocalSplineFill(m, gap, donor, context, fill);
    }
    case Method::kSpline:
      return std::min(context.before, context.after) >= kMinSplineContext && LocalSplineFill(m, gap, -1, context, fill);
  }
  return false;
}

// The fill error a method would make on this gap, estimated by the same
// method on pretend holes of the same length in this marker's own measured
// samples before and after the real gap (up to four: one and two hole-lengths
// away on each side): the worst of their RMS errors, metres. +inf when no
// pretend hole fits or the method cannot fill one. The worst, not the mean,
// because one fast movement near the gap is what makes a fill go wrong.
double TrialError(Method method, const MarkerTrajectories& m, const Gap& gap, const std::vector<int>& mates,
                  const GapFillOptions& options) {
  const int n = gap.length();
  // Each pretend hole reads no more context than the real gap has.
  const Context context = GapContext(m, gap);
  double worst = -1;
  std::vector<Eigen::Vector3d> fill;
  for (const int before :
       {gap.before - 2 * (n + 1), gap.before - 3 * (n + 1), gap.after + (n + 1), gap.after + 2 * (n + 1)}) {
    const Gap trial{gap.marker, before, before + n + 1};
    if (trial.before < 0 || trial.after >= m.num_frames) continue;
    if (!AnchoredThrough(m, gap.marker, trial.before, trial.after)) continue;
    if (!FillBy(method, m, trial, mates, options, context, &fill)) continue;
    double sum2 = 0;
    for (int i = 0; i < n; ++i) sum2 += (fill[i] - m.position(trial.before + 1 + i, gap.marker)).squaredNorm();
    worst = std::max(worst, std::sqrt(sum2 / n));
  }
  return worst >= 0 ? worst : INFINITY;
}

}  // namespace

Status FillGaps(const MarkerSet& marker_set, const GapFillOptions& options, MarkerTrajectories* markers,
                GapFillSummary* summary) {
  std::string why;
  if (!options.IsValid(&why)) return Status::Error("gap fill: options: " + why);
  if (!markers) return Status::Error("gap fill: no trajectories given");
  MOCAP_RETURN_IF_ERROR(markers->Validate());
  MarkerTrajectories& m = *markers;
  const int num_markers = m.num_markers();
  GapFillSummary s;

  // Segment of every marker, via the marker set (-1: not in the set).
  std::vector<std::string> segment(num_markers);
  for (int k = 0; k < num_markers; ++k) {
    const int def = marker_set.Find(m.labels[k]);
    if (def >= 0) segment[k] = marker_set.markers[def].segment;
  }
  std::vector<std::vector<int>> mates(num_markers);
  for (int k = 0; k < num_markers; ++k)
    for (int j = 0; j < num_markers; ++j)
      if (j != k && !segment[k].empty() && segment[j] == segment[k]) mates[k].push_back(j);

  // The interior gaps, found before any fill so that filled samples never act
  // as anchors.
  std::vector<Gap> gaps;
  for (int k = 0; k < num_markers; ++k) {
    int last_valid = -1;
    for (int f = 0; f < m.num_frames; ++f) {
      if (!m.valid(f, k)) continue;
      if (last_valid >= 0 && f - last_valid > 1) gaps.push_back({k, last_valid, f});
      last_valid = f;
    }
  }
  s.gaps_found = static_cast<int>(gaps.size());
  const int spline_frames = FramesOf(options.max_spline_gap_s, m.frame_rate);
  const int fill_frames = FramesOf(options.max_fill_gap_s, m.frame_rate);

  // Longer gaps first (they read only anchors, which the spline pass does not
  // create), written into a copy so that no fill feeds another.
  MarkerTrajectories out = m;
  const bool had_uncertainty = !m.uncertainty.empty();
  std::vector<Eigen::Vector3d> fill;
  for (const Gap& gap : gaps) {
    const int n = gap.length();
    if (n <= spline_frames) continue;
    if (n > fill_frames) {
      ++s.gaps_left;
      continue;
    }
    // Every method that can fill this gap is tried on pretend holes of the
    // same length beside it; the one with the least trial error fills it,
    // unless even that error is above max_trial_error_m (then it stays missing).
    // The curved pattern fill only where no rigid frame exists (a segment
    // with fewer than three markers in view): where one does, the rigid fill
    // is the physical model, and on the real jumping take the curved one won
    // some pelvis trials only to miss by 27 mm where the rigid one left the
    // gap missing.
    Method best = Method::kSpline;
    double best_error = INFINITY;
    const Context context = GapContext(m, gap);
    bool rigid = false;
    for (Method method : {Method::kRigid, Method::kPattern, Method::kPatternSpline, Method::kSpline}) {
      if (method == Method::kPatternSpline && rigid) continue;
      if (method != Method::kSpline && mates[gap.marker].empty()) continue;
      if (!FillBy(method, m, gap, mates[gap.marker], options, context, &fill)) continue;
      if (method == Method::kRigid) rigid = true;
      const double error = TrialError(method, m, gap, mates[gap.marker], options);
      if (error < best_error) {
        best_error = error;
        best = method;
      }
    }
    if (!(best_error <= options.max_trial_error_m) ||
        !FillBy(best, m, gap, mates[gap.marker], options, context, &fill)) {
      ++s.gaps_left;
      if (std::isfinite(best_error)) ++s.gaps_left_untrusted;
      continue;
    }
    (best == Method::kRigid    ? s.gaps_filled_rigid
     : best == Method::kSpline ? s.gaps_filled_spline
                               : s.gaps_filled_pattern)++;
    s.worst_trial_error_m = std::max(s.worst_trial_error_m, best_error);
    for (int i = 0; i < n; ++i) {
      const size_t at = out.Index(gap.before + 1 + i, gap.marker);
      out.positions[at] = fill[i];
      out.states[at] = SampleState::kFilled;
      if (had_uncertainty) out.uncertainty[at] = NAN;
    }
    s.samples_filled += n;
  }

  // Short gaps: FillShortGaps, the one spline, which takes kMeasured samples as
  // knots; kFiltered samples are anchors here too, so they are shown to it as
  // measured and restored after. Samples the pass above filled are kFilled and
  // so neither knots nor filled again; only gaps of <= spline_frames are touched.
  if (spline_frames > 0) {
    std::vector<size_t> filtered;
    for (size_t i = 0; i < out.states.size(); ++i)
      if (out.states[i] == SampleState::kFiltered) {
        filtered.push_back(i);
        out.states[i] = SampleState::kMeasured;
      }
    const int spline_filled = FillShortGaps(spline_frames, &out);
    for (size_t i : filtered) out.states[i] = SampleState::kFiltered;
    s.samples_filled += spline_filled;
    for (const Gap& gap : gaps)
      if (gap.length() <= spline_frames) {
        if (out.valid(gap.before + 1, gap.marker))
          ++s.gaps_filled_spline;
        else
          ++s.gaps_left;
      }
    if (!had_uncertainty) out.uncertainty.clear();
  }
  for (SampleState state : out.states)
    if (state == SampleState::kMissing) ++s.samples_left_missing;
  *markers = std::move(out);
  if (summary) *summary = s;
  return Status::Ok();
}

}  // namespace mocap
