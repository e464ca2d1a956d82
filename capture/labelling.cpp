#include "capture/labelling.h"

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "data/kinematics.h"

namespace mocap {

namespace {

constexpr double kBlocked = 1e9;  // assignment cost of a forbidden pair

double Sq(double x) { return x * x; }

// Rotation R minimising sum |R a_i - b_i|^2 (vectors about a fixed pivot).
Eigen::Matrix3d RotationOnly(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b) {
  if (a.size() == 1) {
    return Eigen::Quaterniond::FromTwoVectors(a[0], b[0]).toRotationMatrix();
  }
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < a.size(); ++i) h += a[i] * b[i].transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1 : 1;
  return svd.matrixV() * d * svd.matrixU().transpose();
}

// Rigid (optionally similarity) transform dst ~ c R src + t.
struct Similarity {
  double c = 1;
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  Eigen::Vector3d operator*(const Eigen::Vector3d& p) const { return c * (r * p) + t; }
};

Similarity FitSimilarity(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst, bool scale) {
  Similarity s;
  const int n = static_cast<int>(src.size());
  Eigen::Vector3d ms = Eigen::Vector3d::Zero(), md = Eigen::Vector3d::Zero();
  for (int i = 0; i < n; ++i) ms += src[i], md += dst[i];
  ms /= n, md /= n;
  std::vector<Eigen::Vector3d> a(n), b(n);
  double var = 0;
  for (int i = 0; i < n; ++i) a[i] = src[i] - ms, b[i] = dst[i] - md, var += a[i].squaredNorm();
  if (n >= 2) s.r = RotationOnly(a, b);
  if (scale && var > 0) {
    double num = 0;
    for (int i = 0; i < n; ++i) num += b[i].dot(s.r * a[i]);
    s.c = std::clamp(num / var, 0.3, 3.0);
  }
  s.t = md - s.c * (s.r * ms);
  return s;
}

// ------------------------------------------------------------ the template

// The skeleton posed by world rotations and a scale; markers ride on segments.
struct PosedTemplate {
  const Skeleton* skeleton = nullptr;
  const MarkerSet* markers = nullptr;
  std::vector<int> segment;              // per marker
  std::vector<Eigen::Vector3d> local_t;  // rest parent-to-joint translation (parent frame, rest)
  std::vector<Eigen::Quaterniond> local_q;
  std::vector<std::vector<int>> subtree;  // joints in each joint's subtree (itself first)
  std::vector<bool> trunk;                // on the path root -> highest rest joint
  double scale = 1;
  std::vector<Eigen::Matrix3d> w;       // world rotation per joint
  std::vector<Eigen::Vector3d> p;       // world position per joint
  std::vector<Eigen::Vector3d> marker;  // world marker positions

  void Init(const Skeleton& sk, const MarkerSet& ms) {
    skeleton = &sk;
    markers = &ms;
    const int nj = sk.num_joints();
    for (const MarkerDef& m : ms.markers) segment.push_back(sk.FindJoint(m.segment));
    local_t.resize(nj);
    local_q.resize(nj);
    subtree.assign(nj, {});
    for (int j = 0; j < nj; ++j) {
      local_t[j] = sk.joints[j].rest_translation;
      local_q[j] = sk.joints[j].rest_rotation;
    }
    for (int j = nj - 1; j >= 0; --j) {
      subtree[j].insert(subtree[j].begin(), j);
      const int par = sk.joints[j].parent;
      if (par >= 0) subtree[par].insert(subtree[par].end(), subtree[j].begin(), subtree[j].end());
    }
    std::vector<Rigid3d> rest;
    RestPose(sk, &rest);
    w.resize(nj);
    p.resize(nj);
    for (int j = 0; j < nj; ++j) w[j] = rest[j].rotation.toRotationMatrix(), p[j] = rest[j].translation;
    int top = 0;
    for (int j = 0; j < nj; ++j)
      if (p[j].y() > p[top].y()) top = j;
    trunk.assign(nj, false);
    for (int j = top; j >= 0; j = sk.joints[j].parent) trunk[j] = true;
    Update();
  }
  void Update() {
    const int nj = skeleton->num_joints();
    for (int j = 1; j < nj; ++j) {
      const int par = skeleton->joints[j].parent;
      p[j] = p[par] + w[par] * (scale * local_t[j]);
    }
    marker.resize(segment.size());
    for (size_t m = 0; m < segment.size(); ++m)
      marker[m] = p[segment[m]] + w[segment[m]] * (scale * markers->markers[m].offset);
  }
  void RotateSubtree(int j, const Eigen::Matrix3d& d) {
    for (int k : subtree[j]) w[k] = d * w[k];
    Update();
  }
  void Transform(const Similarity& s) {
    for (auto& r : w) r = s.r * r;
    p[0] = s * p[0];
    scale *= s.c;
    Update();
  }
  // Limbs hanging down instead of the rest T-pose: every limb (a non-trunk
  // child of the trunk) whose rest direction is mostly horizontal is rotated
  // about its second joint (the shoulder, after the clavicle) to point down,
  // slightly outwards.
  void HangLimbs() {
    const Skeleton& sk = *skeleton;
    for (int j = 1; j < sk.num_joints(); ++j) {
      if (trunk[j] || !trunk[sk.joints[j].parent]) continue;
      int end = j;
      for (int k : subtree[j])
        if ((p[k] - p[j]).norm() > (p[end] - p[j]).norm()) end = k;
      Eigen::Vector3d dir = p[end] - p[j];
      if (dir.norm() < 1e-6 || std::abs(dir.y()) > 0.5 * dir.norm()) continue;
      const std::vector<int> kids = sk.Children(j);
      const int pivot = kids.size() == 1 ? kids[0] : j;
      Eigen::Vector3d d2 = p[end] - p[pivot];
      Eigen::Vector3d out(d2.x(), 0, d2.z());
      Eigen::Vector3d target = Eigen::Vector3d(0, -1, 0) + 0.15 * out.normalized();
      RotateSubtree(pivot, Eigen::Quaterniond::FromTwoVectors(d2, target).toRotationMatrix());
    }
  }
};

// Robust vertical extent and centre of a set of points (ghost-tolerant).
struct Extent {
  double lo = 0, hi = 0;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
};

Extent RobustExtent(const std::vector<Eigen::Vector3d>& pts) {
  Extent e;
  std::vector<double> xs, zs;
  for (const auto& q : pts) xs.push_back(q.x()), zs.push_back(q.z());
  std::nth_element(xs.begin(), xs.begin() + xs.size() / 2, xs.end());
  std::nth_element(zs.begin(), zs.begin() + zs.size() / 2, zs.end());
  const double cx = xs[xs.size() / 2], cz = zs[zs.size() / 2];
  std::vector<double> ys;
  for (const auto& q : pts)
    if (Sq(q.x() - cx) + Sq(q.z() - cz) < 1.0) ys.push_back(q.y());
  if (ys.empty()) ys.push_back(0);
  std::sort(ys.begin(), ys.end());
  const size_t k = std::min<size_t>(2, ys.size() - 1);
  e.lo = ys[k];
  e.hi = ys[ys.size() - 1 - k];
  e.centre = Eigen::Vector3d(cx, 0.5 * (e.lo + e.hi), cz);
  return e;
}

// One-to-one assignment of template markers to points; cost squared distance,
// a marker farther than `gate` from every point stays unassigned.
std::vector<int> AssignNearest(const std::vector<Eigen::Vector3d>& marker, const std::vector<Eigen::Vector3d>& pts,
                               double gate) {
  const int n = static_cast<int>(marker.size()), np = static_cast<int>(pts.size());
  const int cols = np + n;
  std::vector<double> cost(static_cast<size_t>(n) * cols, kBlocked);
  const double g2 = gate * gate;
  for (int m = 0; m < n; ++m) {
    for (int q = 0; q < np; ++q) {
      const double d2 = (marker[m] - pts[q]).squaredNorm();
      if (d2 < g2) cost[static_cast<size_t>(m) * cols + q] = d2;
    }
    cost[static_cast<size_t>(m) * cols + np + m] = g2;
  }
  std::vector<int> a = SolveAssignment(cost, n, cols);
  for (int& x : a)
    if (x >= np) x = -1;
  return a;
}

struct InitFit {
  PosedTemplate pose;
  double cost = INFINITY;  // mean over markers of min(d^2, gate^2)
  double rms = INFINITY;   // over assigned markers
  int assigned = 0;
  double scale = 0, yaw = 0;
  std::vector<int> assign;                    // per marker: point index or -1
  std::vector<Eigen::Vector3d> template_pos;  // fitted marker positions
};

void Iterate(PosedTemplate* t, const std::vector<Eigen::Vector3d>& pts, int first, int last, int total, double gate0,
             double gate1, const std::vector<int>* fixed = nullptr) {
  const int nj = t->skeleton->num_joints();
  const int n = static_cast<int>(t->segment.size());
  for (int it = first; it < last; ++it) {
    const double frac = std::min(1.0, it / (0.6 * total));
    const double gate = gate0 * std::pow(gate1 / gate0, frac);
    const std::vector<int> a = fixed ? *fixed : AssignNearest(t->marker, pts, gate);
    std::vector<Eigen::Vector3d> src, dst;
    for (int m = 0; m < n; ++m)
      if (a[m] >= 0 && t->trunk[t->segment[m]]) src.push_back(t->marker[m]), dst.push_back(pts[a[m]]);
    if (src.size() >= 3) t->Transform(FitSimilarity(src, dst, true));
    for (int j = 1; j < nj; ++j) {
      std::vector<Eigen::Vector3d> va, vb;
      for (int m = 0; m < n; ++m) {
        if (a[m] < 0) continue;
        const int s = t->segment[m];
        if (t->trunk[j] && !t->trunk[s]) continue;
        if (std::find(t->subtree[j].begin(), t->subtree[j].end(), s) == t->subtree[j].end()) continue;
        const Eigen::Vector3d u = t->marker[m] - t->p[j], v = pts[a[m]] - t->p[j];
        if (u.norm() < 1e-3 || v.norm() < 1e-3) continue;
        va.push_back(u), vb.push_back(v);
      }
      if (va.empty()) continue;
      t->RotateSubtree(j, RotationOnly(va, vb));
    }
  }
}

InitFit Evaluate(const PosedTemplate& t, const std::vector<Eigen::Vector3d>& pts, double gate) {
  InitFit f;
  f.assign = AssignNearest(t.marker, pts, gate);
  double sum = 0, sum_assigned = 0;
  for (size_t m = 0; m < f.assign.size(); ++m) {
    if (f.assign[m] < 0) {
      sum += gate * gate;
      continue;
    }
    const double d2 = (t.marker[m] - pts[f.assign[m]]).squaredNorm();
    sum += d2, sum_assigned += d2, ++f.assigned;
  }
  f.cost = sum / std::max<size_t>(1, f.assign.size());
  f.rms = f.assigned ? std::sqrt(sum_assigned / f.assigned) : INFINITY;
  f.scale = t.scale;
  f.template_pos = t.marker;
  return f;
}

InitFit FitTemplate(const PosedTemplate& standing, const std::vector<Eigen::Vector3d>& pts, const LabellingOptions& o) {
  InitFit best;
  if (pts.size() < 4) return best;
  const Extent ec = RobustExtent(pts), et = RobustExtent(standing.marker);
  const double s0 = (ec.hi - ec.lo) / std::max(1e-3, et.hi - et.lo);
  struct Cand {
    PosedTemplate t;
    InitFit f;
  };
  std::vector<Cand> cands;
  const int kYaws = 12, kCoarse = 12, kFine = 40;
  for (int k = 0; k < kYaws; ++k) {
    const double yaw = 2 * M_PI * k / kYaws;
    Cand c{standing, {}};
    Similarity s;
    s.c = s0;
    s.r = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()).toRotationMatrix();
    s.t = ec.centre - s0 * (s.r * et.centre);
    c.t.Transform(s);
    Iterate(&c.t, pts, 0, kCoarse, kFine, 0.3, o.init_assign_gate_m);
    c.f = Evaluate(c.t, pts, o.init_assign_gate_m);
    c.f.yaw = yaw;
    cands.push_back(std::move(c));
  }
  std::sort(cands.begin(), cands.end(), [](const Cand& a, const Cand& b) { return a.f.cost < b.f.cost; });
  for (int k = 0; k < std::min<int>(3, cands.size()); ++k) {
    Iterate(&cands[k].t, pts, kCoarse, kFine, kFine, 0.3, o.init_assign_gate_m);
    InitFit f = Evaluate(cands[k].t, pts, o.init_assign_gate_m);
    f.pose = cands[k].t;
    // Facing of the fitted root: its +Z in the horizontal plane.
    const Eigen::Vector3d fwd = cands[k].t.w[0] * Eigen::Vector3d::UnitZ();
    f.yaw = std::atan2(fwd.x(), fwd.z());
    if (f.cost < best.cost) best = f;
  }
  return best;
}

// The nearest-point assignment can settle on two markers exchanged (a hand by
// the hip marker, the two wrist markers of a twisted forearm), a local minimum
// of the ICP. Distances between markers of one segment do not depend on the
// pose: the sum of squared differences between the measured ones and the
// scaled template's is minimised by exchanging the points of two nearby
// markers (or moving one onto an unassigned marker), the best exchange first,
// until none helps by more than (2 mm)^2.
void ExchangeSearch(InitFit* fit, const std::vector<Eigen::Vector3d>& pts, const LabellingOptions& o) {
  const int n = static_cast<int>(fit->assign.size());
  const double gate = o.init_assign_gate_m;
  const PosedTemplate& t = fit->pose;
  std::vector<std::pair<int, int>> pairs;
  std::vector<double> ref;
  std::vector<double> weight;
  std::vector<Rigid3d> rest;
  RestPose(*t.skeleton, &rest);
  for (int a = 0; a < n; ++a)
    for (int b = a + 1; b < n; ++b) {
      const int sa = t.segment[a], sb = t.segment[b];
      if (sa == sb) {
        pairs.push_back({a, b});
        ref.push_back(t.scale * (t.markers->markers[a].offset - t.markers->markers[b].offset).norm());
        weight.push_back(1.0);
      } else if (t.skeleton->joints[sa].parent == sb || t.skeleton->joints[sb].parent == sa) {
        // Adjacent segments: the rest-pose distance, a weak prior that breaks
        // ties a symmetric segment leaves (two wrist markers either side of the joint).
        pairs.push_back({a, b});
        ref.push_back(t.scale *
                      (rest[sa] * t.markers->markers[a].offset - rest[sb] * t.markers->markers[b].offset).norm());
        weight.push_back(0.05);
      }
    }
  auto cost = [&](const std::vector<int>& as) {
    double c = 0;
    for (size_t i = 0; i < pairs.size(); ++i) {
      const int qa = as[pairs[i].first], qb = as[pairs[i].second];
      if (qa < 0 || qb < 0) continue;
      c += weight[i] * Sq((pts[qa] - pts[qb]).norm() - ref[i]);
    }
    return c;
  };
  double current = cost(fit->assign);

  // Moves: exchange the points of two markers (a hand hanging by the hip can
  // sit 0.3-0.5 m from the marker it was taken for), or move a marker onto a
  // point no marker holds (a ghost taken instead of the heel leaves the heel's
  // point free).
  const int np = static_cast<int>(pts.size());
  for (int round = 0; round < 2 * n; ++round) {
    double best = current - 4e-6;
    int best_a = -1, best_b = -1, best_q = -1;
    std::vector<char> used(np, 0);
    for (int m = 0; m < n; ++m)
      if (fit->assign[m] >= 0) used[fit->assign[m]] = 1;
    for (int a = 0; a < n; ++a) {
      const Eigen::Vector3d xa = fit->assign[a] >= 0 ? pts[fit->assign[a]] : t.marker[a];
      for (int b = a + 1; b < n; ++b) {
        if (fit->assign[a] < 0 && fit->assign[b] < 0) continue;
        const Eigen::Vector3d xb = fit->assign[b] >= 0 ? pts[fit->assign[b]] : t.marker[b];
        if ((xa - xb).norm() > 0.6) continue;
        std::swap(fit->assign[a], fit->assign[b]);
        const double c = cost(fit->assign);
        std::swap(fit->assign[a], fit->assign[b]);
        if (c < best) best = c, best_a = a, best_b = b, best_q = -1;
      }
      for (int q = 0; q < np; ++q) {
        if (used[q] || (pts[q] - t.marker[a]).norm() > 0.25) continue;
        const int old = fit->assign[a];
        fit->assign[a] = q;
        const double c = cost(fit->assign);
        fit->assign[a] = old;
        if (c < best) best = c, best_a = a, best_b = -1, best_q = q;
      }
    }
    if (best_a < 0) break;
    if (best_b >= 0)
      std::swap(fit->assign[best_a], fit->assign[best_b]);
    else
      fit->assign[best_a] = best_q;
    current = cost(fit->assign);
  }
  // Settle the pose on the held assignment; score it.
  Iterate(&fit->pose, pts, 0, 20, 20, gate, gate, &fit->assign);
  double sum = 0;
  fit->assigned = 0;
  for (int m = 0; m < n; ++m)
    if (fit->assign[m] >= 0) sum += (fit->pose.marker[m] - pts[fit->assign[m]]).squaredNorm(), ++fit->assigned;
  fit->rms = fit->assigned ? std::sqrt(sum / fit->assigned) : INFINITY;
  fit->scale = fit->pose.scale;
  fit->template_pos = fit->pose.marker;
}

// Fit RMS over the assigned markers after settling the pose on `assign`.
double SettledRms(PosedTemplate pose, const std::vector<Eigen::Vector3d>& pts, const std::vector<int>& assign,
                  double gate) {
  Iterate(&pose, pts, 0, 20, 20, gate, gate, &assign);
  double sum = 0;
  int k = 0;
  for (size_t m = 0; m < assign.size(); ++m)
    if (assign[m] >= 0) sum += (pose.marker[m] - pts[assign[m]]).squaredNorm(), ++k;
  return k ? std::sqrt(sum / k) : INFINITY;
}

// A segment seen through one or two points only (its other markers hidden, a
// hand against the hip) has few or no same-segment distances to name them,
// and the wrist's (two markers either side of the joint, a finger 9.5 cm from
// both) name nothing: the joints above can bend until any of the segment's
// markers lands on a point. What does not bend is each marker's distance from
// its segment's joint: with the segment's points left out, the template
// settled on the rest of the body places that joint from the segments above
// (a forearm marker and the elbow place the wrist). The points are given to
// the segment's markers whose offset lengths (and, for two points, whose
// distance apart) match best, when that beats the labels held by
// kJointMarginM (RMS of the length errors; a finger 9 cm from the wrist, not
// a wrist marker 2 or 4 cm from it). When the held labels are not clearly
// best either, a single point whose label another marker of the segment could
// take as well (the whole template settled again, RMS within kAmbiguousRmsM)
// is not labelled at the initial frame: a wrong label would last the whole
// take, a missing one costs that marker until its segment is seen whole.
void ResolveSparseSegments(InitFit* fit, const std::vector<Eigen::Vector3d>& pts, const LabellingOptions& o) {
  constexpr double kAmbiguousRmsM = 0.002;
  constexpr double kJointMarginM = 0.02;
  const PosedTemplate& t = fit->pose;
  const MarkerSet& ms = *t.markers;
  const int n = static_cast<int>(fit->assign.size());
  std::vector<int> drop;
  std::vector<std::pair<std::vector<int>, std::vector<int>>> relabel;  // (markers, their new points)
  for (int seg = 0; seg < t.skeleton->num_joints(); ++seg) {
    std::vector<int> members, held, holder;  // the segment's markers; points held and by whom
    for (int m = 0; m < n; ++m) {
      if (t.segment[m] != seg) continue;
      members.push_back(m);
      if (fit->assign[m] >= 0) held.push_back(fit->assign[m]), holder.push_back(m);
    }
    if (held.empty() || held.size() > 2 || held.size() == members.size()) continue;
    std::vector<int> without = fit->assign;
    for (int m : members) without[m] = -1;
    PosedTemplate rest_of_body = t;
    Iterate(&rest_of_body, pts, 0, 20, 20, o.init_assign_gate_m, o.init_assign_gate_m, &without);
    const Eigen::Vector3d joint = rest_of_body.p[seg];
    auto rms = [&](const std::vector<int>& who) {  // who[i]: the marker given held[i]
      double c = 0;
      for (size_t i = 0; i < held.size(); ++i)
        c += Sq((pts[held[i]] - joint).norm() - t.scale * ms.markers[who[i]].offset.norm());
      if (held.size() == 2)
        c += Sq((pts[held[0]] - pts[held[1]]).norm() -
                t.scale * (ms.markers[who[0]].offset - ms.markers[who[1]].offset).norm());
      return std::sqrt(c / held.size());
    };
    const double current = rms(holder);
    double best = INFINITY, other = INFINITY;  // best over all; best over the labellings not held
    std::vector<int> best_who;
    for (int k0 : members)
      for (int k1 : held.size() == 2 ? members : std::vector<int>{-1}) {
        if (k0 == k1) continue;
        const std::vector<int> who = held.size() == 2 ? std::vector<int>{k0, k1} : std::vector<int>{k0};
        const double e = rms(who);
        if (who != holder) other = std::min(other, e);
        if (e < best) best = e, best_who = who;
      }
    if (current + kJointMarginM < other) continue;  // the held labels are named by their distances
    if (best + kJointMarginM < current) {
      std::vector<int> points(members.size(), -1);
      for (size_t i = 0; i < held.size(); ++i)
        points[std::find(members.begin(), members.end(), best_who[i]) - members.begin()] = held[i];
      relabel.push_back({members, points});
      continue;
    }
    if (held.size() != 1) continue;
    const int m = holder[0];
    for (int k : members) {
      if (k == m) continue;
      std::vector<int> alt = fit->assign;
      alt[k] = alt[m];
      alt[m] = -1;
      if (SettledRms(t, pts, alt, o.init_assign_gate_m) <= fit->rms + kAmbiguousRmsM) {
        drop.push_back(m);
        break;
      }
    }
  }
  if (drop.empty() && relabel.empty()) return;
  for (int m : drop) fit->assign[m] = -1;
  for (const auto& [members, points] : relabel)
    for (size_t i = 0; i < members.size(); ++i) fit->assign[members[i]] = points[i];
  if (!relabel.empty()) {
    Iterate(&fit->pose, pts, 0, 20, 20, o.init_assign_gate_m, o.init_assign_gate_m, &fit->assign);
    fit->template_pos = fit->pose.marker;
  }
  double sum = 0;
  fit->assigned = 0;
  for (int m = 0; m < n; ++m)
    if (fit->assign[m] >= 0) sum += (fit->pose.marker[m] - pts[fit->assign[m]]).squaredNorm(), ++fit->assigned;
  fit->rms = fit->assigned ? std::sqrt(sum / fit->assigned) : INFINITY;
}

// Frames ranked for initialisation: enough points, least motion.
std::vector<int> InitCandidates(const PointCloudSequence& clouds, int num_markers, const LabellingOptions& o) {
  const int nf = clouds.num_frames();
  int maxc = 0;
  for (const auto& fr : clouds.frames) maxc = std::max<int>(maxc, fr.size());
  const int need = static_cast<int>(std::ceil(0.9 * std::min(num_markers, maxc)));
  auto motion_to = [&](int f, int g) {
    std::vector<double> d;
    for (const CloudPoint& a : clouds.frames[f]) {
      double best = INFINITY;
      for (const CloudPoint& b : clouds.frames[g]) best = std::min(best, (a.position - b.position).squaredNorm());
      d.push_back(best);
    }
    if (d.empty()) return std::numeric_limits<double>::infinity();
    std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
    return std::sqrt(d[d.size() / 2]);
  };
  std::vector<std::pair<double, int>> scored;
  const int span = o.init_motion_span;
  const int stride = std::max(1, nf / 400);  // a bounded scan on long takes
  for (int f = 0; f < nf; f += stride) {
    if (static_cast<int>(clouds.frames[f].size()) < need) continue;
    double m = 0;
    int used = 0;
    if (f + span < nf) m = std::max(m, motion_to(f, f + span)), ++used;
    if (f - span >= 0) m = std::max(m, motion_to(f, f - span)), ++used;
    if (!used) m = 1.0;
    // A frame with fewer of the expected points is a little worse.
    const double missing = std::max(0, num_markers - static_cast<int>(clouds.frames[f].size()));
    scored.push_back({m + 0.002 * missing, f});
  }
  std::sort(scored.begin(), scored.end());
  std::vector<int> out;
  for (const auto& [score, f] : scored) {
    bool near = false;
    for (int g : out) near |= std::abs(g - f) < 2 * span;
    if (near) continue;
    out.push_back(f);
    if (static_cast<int>(out.size()) >= o.init_candidates) break;
  }
  return out;
}

// ------------------------------------------------------------ pair statistics

struct PairStats {
  int n = 0;
  std::vector<double> count, mean, m2;
  std::vector<char> same_segment;
  std::vector<double> template_dist;  // same-segment pairs: the scaled template's distance, m
  void Init(int markers) {
    n = markers;
    count.assign(static_cast<size_t>(n) * n, 0);
    mean = m2 = count;
    same_segment.assign(count.size(), 0);
    template_dist.assign(count.size(), NAN);
  }
  size_t I(int a, int b) const { return static_cast<size_t>(a) * n + b; }
  void Add(int a, int b, double d) {
    const size_t i = I(a, b);
    count[i] += 1;
    const double delta = d - mean[i];
    mean[i] += delta / count[i];
    m2[i] += delta * (d - mean[i]);
    count[I(b, a)] = count[i], mean[I(b, a)] = mean[i], m2[I(b, a)] = m2[i];
  }
  double Std(int a, int b) const {
    const size_t i = I(a, b);
    return count[i] > 1 ? std::sqrt(m2[i] / (count[i] - 1)) : 0.0;
  }
  // Partner with a usable reference distance.
  // `loose`: also pairs up to 4x the spread, for markers without a tight partner.
  bool Partner(int a, int b, const LabellingOptions& o, bool loose = false) const {
    if (a == b) return false;
    const size_t i = I(a, b);
    if (count[i] < 1) return false;
    if (count[i] >= o.partner_min_samples) return Std(a, b) < (same_segment[i] || loose ? 4 : 1) * o.partner_max_std_m;
    return same_segment[i];
  }
  double Tolerance(int a, int b, const LabellingOptions& o) const { return o.partner_tolerance_m + 3 * Std(a, b); }
};

// ------------------------------------------------------------ the tracker

struct Tracker {
  const PointCloudSequence& clouds;
  const LabellingOptions& o;
  int n = 0;
  PairStats stats;
  std::vector<std::vector<int>> label;            // per frame, per marker: point index or -1
  std::vector<std::vector<Eigen::Vector3d>> pos;  // per frame, per marker (NaN when unlabelled)
  // Per-marker track state.
  struct Track {
    int last_frame = -1;
    Eigen::Vector3d last = Eigen::Vector3d::Zero();
    Eigen::Vector3d vel = Eigen::Vector3d::Zero();  // per frame, along the direction of travel
    bool has_vel = false;
    bool virtual_ref = false;  // `last` is the fitted template, not a measurement
  };
  std::vector<Track> tracks;
  int reacquisitions = 0;

  Tracker(const PointCloudSequence& c, const LabellingOptions& opt, int markers) : clouds(c), o(opt), n(markers) {
    label.assign(c.num_frames(), std::vector<int>(n, -1));
    pos.assign(c.num_frames(), std::vector<Eigen::Vector3d>(n, Eigen::Vector3d::Constant(NAN)));
    stats.Init(n);
  }

  const Eigen::Vector3d& P(int f, int q) const { return clouds.frames[f][q].position; }

  void Set(int f, int m, int q) {
    label[f][m] = q;
    pos[f][m] = q >= 0 ? P(f, q) : Eigen::Vector3d::Constant(NAN);
  }

  void Learn(int f) {
    for (int a = 0; a < n; ++a) {
      if (label[f][a] < 0) continue;
      for (int b = a + 1; b < n; ++b)
        if (label[f][b] >= 0) stats.Add(a, b, (pos[f][a] - pos[f][b]).norm());
    }
  }

  // Violated / kept partner distances for point x as marker m, against the
  // markers labelled in frame f. With `learnt_veto` false only same-segment
  // partners can count against x: a partner learnt while the subject stood
  // still (every pair constant) must not keep a marker lost once walking starts.
  // `tight`: partners held to 3 mm + 4 std instead of
  // partner_tolerance_m (a point after a gap, where a ghost near the
  // prediction must not pass for the marker).
  void Check(int f, int m, const Eigen::Vector3d& x, bool loose, int* bad, int* good, bool learnt_veto = true,
             bool tight = false) const {
    *bad = *good = 0;
    for (int k = 0; k < n; ++k) {
      if (k == m || label[f][k] < 0 || !stats.Partner(m, k, o, loose)) continue;
      const size_t i = stats.I(m, k);
      const double e = std::abs((x - pos[f][k]).norm() - stats.mean[i]);
      double tol = stats.Tolerance(m, k, o);
      if (tight && stats.count[i] >= o.partner_min_samples) tol = std::min(tol, 0.003 + 4 * stats.Std(m, k));
      if (e > tol)
        *bad += learnt_veto || stats.same_segment[stats.I(m, k)];
      else
        ++*good;
    }
  }

  // Point x as marker m against the scaled template's distances to the
  // same-segment markers labelled in frame f: at least two of them, every one
  // within kTemplateToleranceM (the subject's own marker placement differs
  // from the template's by up to about a centimetre).
  // `worst`, when given: the largest error as a fraction of the tolerance.
  bool TemplateDistancesHold(int f, int m, const Eigen::Vector3d& x, double* worst = nullptr) const {
    constexpr double kTemplateToleranceM = 0.015;
    int held = 0;
    double w = 0;
    for (int k = 0; k < n; ++k) {
      const size_t i = stats.I(m, k);
      if (k == m || label[f][k] < 0 || !stats.same_segment[i] || !std::isfinite(stats.template_dist[i])) continue;
      const double e = std::abs((x - pos[f][k]).norm() - stats.template_dist[i]);
      if (e > kTemplateToleranceM) return false;
      w = std::max(w, e / kTemplateToleranceM);
      ++held;
    }
    if (worst) *worst = w;
    return held >= 2;
  }
  // At least one marker of m's own segment in view at frame f, and every such
  // distance within its learnt tolerance.
  bool SameSegmentDistanceHolds(int f, int m, const Eigen::Vector3d& x) const {
    int held = 0;
    for (int k = 0; k < n; ++k) {
      const size_t i = stats.I(m, k);
      if (k == m || label[f][k] < 0 || !stats.same_segment[i] || stats.count[i] < 2) continue;
      if (std::abs((x - pos[f][k]).norm() - stats.mean[i]) > stats.Tolerance(m, k, o)) return false;
      ++held;
    }
    return held > 0;
  }
  int TemplateMatesInView(int f, int m) const {
    int k_in_view = 0;
    for (int k = 0; k < n; ++k)
      k_in_view += k != m && label[f][k] >= 0 && stats.same_segment[stats.I(m, k)] &&
                   std::isfinite(stats.template_dist[stats.I(m, k)]);
    return k_in_view;
  }

  void StartAt(int f0, const std::vector<Eigen::Vector3d>& template_pos) {
    tracks.assign(n, Track{});
    for (int m = 0; m < n; ++m) {
      Track& t = tracks[m];
      t.last_frame = f0;
      if (label[f0][m] >= 0) {
        t.last = pos[f0][m];
      } else {
        t.last = template_pos[m];
        t.virtual_ref = true;
      }
    }
  }

  void Step(int f, int dir) {
    const std::vector<CloudPoint>& pts = clouds.frames[f];
    const int np = static_cast<int>(pts.size());
    std::vector<char> taken(np, 0);
    const double max_step = o.max_speed_mps / clouds.frame_rate;

    // Stage A: kinematic prediction for recently seen markers.
    std::vector<int> rows;
    std::vector<Eigen::Vector3d> pred;
    std::vector<double> gate;
    for (int m = 0; m < n; ++m) {
      const Track& t = tracks[m];
      if (t.virtual_ref) continue;
      const int k = std::abs(f - t.last_frame);
      if (k > o.max_coast_frames + 1) continue;
      Eigen::Vector3d v = t.has_vel ? t.vel : Eigen::Vector3d::Zero();
      if (v.norm() > max_step) v.setZero();
      const double step = v.norm() * k;
      double g = o.gate_base_m * (1 + 0.5 * (k - 1)) + o.gate_speed_factor * step;
      if (!t.has_vel) g += o.gate_base_m;
      rows.push_back(m);
      pred.push_back(t.last + v * k);
      gate.push_back(g);
    }
    if (!rows.empty() && np > 0) {
      const int nr = static_cast<int>(rows.size()), cols = np + nr;
      std::vector<double> cost(static_cast<size_t>(nr) * cols, kBlocked);
      for (int i = 0; i < nr; ++i) {
        for (int q = 0; q < np; ++q) {
          const float u = pts[q].uncertainty_m;
          const double g = gate[i] + (std::isfinite(u) ? o.gate_sigma * u : 0.0);
          const double d2 = (pts[q].position - pred[i]).squaredNorm();
          if (d2 < g * g) cost[static_cast<size_t>(i) * cols + q] = d2 / (g * g);
        }
        cost[static_cast<size_t>(i) * cols + np + i] = 1.0;
      }
      const std::vector<int> a = SolveAssignment(cost, nr, cols);
      for (int i = 0; i < nr; ++i)
        if (a[i] >= 0 && a[i] < np) Set(f, rows[i], a[i]);
      // Drop assignments that break more partner distances than they keep.
      std::vector<int> drop;
      for (int i = 0; i < nr; ++i) {
        const int m = rows[i];
        if (label[f][m] < 0) continue;
        int bad, good;
        Check(f, m, pos[f][m], false, &bad, &good);
        if (bad >= 1 && bad > good) drop.push_back(m);
        if (std::abs(f - tracks[m].last_frame) > 1) {  // after a gap: no same-segment partner broken
          Check(f, m, pos[f][m], false, &bad, &good, false, true);
          if (bad >= 1) drop.push_back(m);
        }
      }
      for (int m : drop) Set(f, m, -1);
      for (int m = 0; m < n; ++m)
        if (label[f][m] >= 0) taken[label[f][m]] = 1;
    }

    // Stage B: occluded (or lost) markers from their rigid partners (loose
    // ones for a marker without a tight partner).
    rows.clear(), pred.clear(), gate.clear();
    std::vector<char> loose(n, 0);
    for (int m = 0; m < n; ++m) {
      if (label[f][m] >= 0) continue;
      const Track& t = tracks[m];
      if (t.last_frame < 0) continue;
      const int r = t.last_frame;
      std::vector<Eigen::Vector3d> a, b;
      double far = 0;
      // Fewer than three tight partners (a heel whose toe markers are the only
      // ones on its segment): loose ones join them, so that the segment's
      // rotation over the gap, not only its displacement, moves the prediction.
      for (int pass = 0; pass < 2 && a.size() < 3; ++pass) {
        if (pass == 1 && t.virtual_ref) break;
        const size_t before = a.size();
        for (int k = 0; k < n; ++k) {
          if (k == m || label[f][k] < 0 || label[r][k] < 0) continue;
          if (pass == 1 && stats.Partner(m, k, o, false)) continue;  // already in
          const bool partner =
              t.virtual_ref ? stats.same_segment[stats.I(m, k)] != 0 : stats.Partner(m, k, o, pass == 1);
          if (!partner) continue;
          a.push_back(pos[r][k]), b.push_back(pos[f][k]);
          far = std::max(far, (t.last - pos[r][k]).norm());
        }
        if (pass == 1 && a.size() > before) loose[m] = 1;
      }
      Eigen::Vector3d x;
      double g;
      if (a.size() >= 3) {
        const Similarity s = FitSimilarity(a, b, false);
        double res = 0;
        for (size_t i = 0; i < a.size(); ++i) res = std::max(res, (s * a[i] - b[i]).norm());
        x = s * t.last;
        g = o.reacquire_gate_m + res + (t.virtual_ref ? o.init_assign_gate_m : 0.0);
      } else if (!a.empty() && !t.virtual_ref) {
        Eigen::Vector3d d = Eigen::Vector3d::Zero();
        for (size_t i = 0; i < a.size(); ++i) d += b[i] - a[i];
        x = t.last + d / a.size();
        g = o.reacquire_gate_m + 0.7 * far;
      } else if (t.virtual_ref && TemplateMatesInView(f, m) >= 2) {
        // Never seen, two of its segment's markers in view: the template's
        // distances to them place it (on a circle; TemplateDistancesHold below
        // picks the point). No position to be near.
        x = Eigen::Vector3d::Constant(NAN);
        g = 0;
      } else {
        continue;
      }
      rows.push_back(m), pred.push_back(x), gate.push_back(g);
    }
    if (!rows.empty()) {
      const int nr = static_cast<int>(rows.size()), cols = np + nr;
      std::vector<double> cost(static_cast<size_t>(nr) * cols, kBlocked);
      std::vector<int> visible_partners(nr, 0);
      for (int i = 0; i < nr; ++i)
        for (int k = 0; k < n; ++k)
          visible_partners[i] += k != rows[i] && label[f][k] >= 0 && stats.Partner(rows[i], k, o, loose[rows[i]]);
      for (int i = 0; i < nr; ++i) {
        const int m = rows[i];
        for (int q = 0; q < np; ++q) {
          if (taken[q]) continue;
          if (!pred[i].allFinite()) {  // placed by template distances only
            double err = 0;
            if (!TemplateDistancesHold(f, m, pts[q].position, &err)) continue;
            cost[static_cast<size_t>(i) * cols + q] = 0.5 + 0.5 * err;
            continue;
          }
          const double d2 = (pts[q].position - pred[i]).squaredNorm();
          // Beyond the gate (a prediction from partners on two segments that
          // bent over the gap) but within 0.3 m: taken only when at least three
          // partner distances hold at the tight tolerance (three spheres meet
          // in two points, the mirror one far from the prediction).
          const bool wide = d2 >= gate[i] * gate[i];
          // Not within the coasting window either: a marker seen a frame or
          // three ago cannot have left its kinematic prediction that far.
          if (wide && (tracks[m].virtual_ref || loose[m] || d2 > 0.09 ||
                       std::abs(f - tracks[m].last_frame) <= o.max_coast_frames + 1))
            continue;
          int bad, good;
          Check(f, m, pts[q].position, loose[m], &bad, &good, false, true);
          if (bad > 0) continue;
          // Never seen yet: nothing learnt to check the point against but the
          // template's own same-segment distances (pose-independent).
          if (tracks[m].virtual_ref && !TemplateDistancesHold(f, m, pts[q].position)) continue;
          if (wide) {
            // Three kept distances, one at least to a marker of its own
            // segment: partners learnt while the subject stood still can all
            // agree on a passing hand.
            if (good < 3 || !SameSegmentDistanceHolds(f, m, pts[q].position)) continue;
            cost[static_cast<size_t>(i) * cols + q] = 0.99;
            continue;
          }
          if (good == 0 && !tracks[m].virtual_ref && gate[i] > o.reacquire_gate_m * 1.5) continue;
          // One kept distance is a sphere a ghost can lie on: two at least
          // when two partners are in view.
          if (good < 2 && !tracks[m].virtual_ref && visible_partners[i] >= 2) continue;
          cost[static_cast<size_t>(i) * cols + q] = d2 / (gate[i] * gate[i]);
        }
        cost[static_cast<size_t>(i) * cols + np + i] = 1.0;
      }
      const std::vector<int> a = SolveAssignment(cost, nr, cols);
      for (int i = 0; i < nr; ++i) {
        if (a[i] < 0 || a[i] >= np) continue;
        Set(f, rows[i], a[i]);
        taken[a[i]] = 1;
        if (std::abs(f - tracks[rows[i]].last_frame) > 1 || tracks[rows[i]].virtual_ref) ++reacquisitions;
      }
    }

    for (int m = 0; m < n; ++m) {
      if (label[f][m] < 0) continue;
      Track& t = tracks[m];
      const bool consecutive = !t.virtual_ref && t.last_frame == f - dir;
      t.has_vel = consecutive;
      if (consecutive) t.vel = pos[f][m] - t.last;
      t.last = pos[f][m];
      t.last_frame = f;
      t.virtual_ref = false;
    }
    Learn(f);
  }
};

// An exchange made at the initial frame persists for the whole take (two
// markers that stood within a few millimetres of each other there, a hand by
// the hip, cannot be told apart in that frame). Over the take the segments
// move apart: exchanging the two labels' whole tracks is kept when it lowers
// the error of their same-segment distances against the scaled template, over
// a sample of frames, to less than half.
void ExchangeWholeTracks(Tracker* tr, const PosedTemplate& t, double scale) {
  const int n = tr->n, nf = static_cast<int>(tr->label.size());
  const MarkerSet& ms = *t.markers;
  std::vector<double> ref(static_cast<size_t>(n) * n, NAN);
  for (int a = 0; a < n; ++a)
    for (int b = 0; b < n; ++b)
      if (a != b && t.segment[a] == t.segment[b])
        ref[static_cast<size_t>(a) * n + b] = scale * (ms.markers[a].offset - ms.markers[b].offset).norm();
  const int stride = std::max(1, nf / 200);
  constexpr double kCap2 = 0.1 * 0.1;
  // Error of marker m's track against its segment partners, with column
  // `as_m` standing in for m and `other`/`as_other` exchanged likewise.
  auto err = [&](int m, int as_m, int other, int as_other, int* samples) {
    double e = 0;
    *samples = 0;
    for (int f = 0; f < nf; f += stride) {
      const Eigen::Vector3d& x = tr->pos[f][as_m];
      if (!x.allFinite()) continue;
      for (int k = 0; k < n; ++k) {
        const double r = ref[static_cast<size_t>(m) * n + k];
        if (!std::isfinite(r)) continue;
        const Eigen::Vector3d& y = tr->pos[f][k == other ? as_other : k];
        if (!y.allFinite()) continue;
        e += std::min(kCap2, Sq((x - y).norm() - r));
        ++*samples;
      }
    }
    return e;
  };
  for (int round = 0; round < n; ++round) {
    double best_ratio = 0.5;
    int best_a = -1, best_b = -1;
    for (int a = 0; a < n; ++a) {
      int sa, sb, sa2, sb2;
      const double ea = err(a, a, -1, -1, &sa);
      for (int b = a + 1; b < n; ++b) {
        if (t.segment[a] == t.segment[b]) continue;
        const double before = ea + err(b, b, -1, -1, &sb);
        if (before < 1e-6 * (sa + sb)) continue;  // both already fit to 1 mm
        const double after = err(a, b, b, a, &sa2) + err(b, a, a, b, &sb2);
        if (sa2 + sb2 < (sa + sb) / 2) continue;
        const double ratio = (after / std::max(1, sa2 + sb2)) / (before / std::max(1, sa + sb));
        if (ratio < best_ratio) best_ratio = ratio, best_a = a, best_b = b;
      }
    }
    if (best_a < 0) break;
    for (int f = 0; f < nf; ++f) {
      std::swap(tr->label[f][best_a], tr->label[f][best_b]);
      std::swap(tr->pos[f][best_a], tr->pos[f][best_b]);
    }
  }
}

bool SameSegmentKnown(const MarkerSet& set, const std::string& a, const std::string& b) {
  const int i = set.Find(a), j = set.Find(b);
  return i >= 0 && j >= 0 && set.markers[i].segment == set.markers[j].segment;
}

}  // namespace

// ------------------------------------------------------------ public

bool LabellingOptions::IsValid(std::string* error) const {
  auto fail = [&](const char* what) {
    if (error) *error = what;
    return false;
  };
  auto pos = [](double x) { return std::isfinite(x) && x > 0; };
  if (!pos(gate_base_m)) return fail("gate_base_m must be > 0");
  if (!(gate_speed_factor >= 0) || !std::isfinite(gate_speed_factor)) return fail("gate_speed_factor must be >= 0");
  if (!(gate_sigma >= 0) || !std::isfinite(gate_sigma)) return fail("gate_sigma must be >= 0");
  if (!pos(max_speed_mps)) return fail("max_speed_mps must be > 0");
  if (!pos(reacquire_gate_m)) return fail("reacquire_gate_m must be > 0");
  if (max_coast_frames < 0) return fail("max_coast_frames must be >= 0");
  if (init_frame < -1) return fail("init_frame must be -1 (automatic) or a frame index");
  if (init_motion_span < 1) return fail("init_motion_span must be >= 1");
  if (init_candidates < 1) return fail("init_candidates must be >= 1");
  if (!pos(init_max_rms_m)) return fail("init_max_rms_m must be > 0");
  if (!(init_min_marker_fraction > 0 && init_min_marker_fraction <= 1))
    return fail("init_min_marker_fraction must be in (0, 1]");
  if (!pos(init_assign_gate_m)) return fail("init_assign_gate_m must be > 0");
  if (!pos(partner_max_std_m)) return fail("partner_max_std_m must be > 0");
  if (partner_min_samples < 2) return fail("partner_min_samples must be >= 2");
  if (!pos(partner_tolerance_m)) return fail("partner_tolerance_m must be > 0");
  return true;
}

std::string LabellingSummary::OneLine() const {
  char buf[360];
  std::snprintf(
      buf, sizeof(buf),
      "labelling: %d frames, %d of %d points labelled, %d ghosts rejected, %d swaps repaired (%d "
      "unresolved), %d labels dropped, %d reacquisitions, init frame %d (rms %.1f mm, scale %.3f, facing %.0f deg)",
      frames, points_labelled, points_in, ghosts_rejected, swaps_repaired, swaps_unresolved, labels_dropped,
      reacquisitions, init_frame, 1000 * init_rms_m, init_scale, init_yaw_rad * 180 / M_PI);
  return buf;
}

std::vector<int> SolveAssignment(const std::vector<double>& cost, int rows, int cols) {
  std::vector<int> result(std::max(0, rows), -1);
  if (rows <= 0 || cols <= 0) return result;
  const bool transposed = rows > cols;
  const int n = transposed ? cols : rows, m = transposed ? rows : cols;
  auto a = [&](int i, int j) {  // 1-based, n rows <= m columns
    return transposed ? cost[static_cast<size_t>(j - 1) * cols + (i - 1)]
                      : cost[static_cast<size_t>(i - 1) * cols + (j - 1)];
  };
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> u(n + 1, 0), v(m + 1, 0), minv(m + 1);
  std::vector<int> p(m + 1, 0), way(m + 1, 0);
  std::vector<char> used(m + 1);
  for (int i = 1; i <= n; ++i) {
    p[0] = i;
    int j0 = 0;
    std::fill(minv.begin(), minv.end(), inf);
    std::fill(used.begin(), used.end(), 0);
    do {
      used[j0] = 1;
      const int i0 = p[j0];
      double delta = inf;
      int j1 = 0;
      for (int j = 1; j <= m; ++j) {
        if (used[j]) continue;
        const double cur = a(i0, j) - u[i0] - v[j];
        if (cur < minv[j]) minv[j] = cur, way[j] = j0;
        if (minv[j] < delta) delta = minv[j], j1 = j;
      }
      for (int j = 0; j <= m; ++j) {
        if (used[j])
          u[p[j]] += delta, v[j] -= delta;
        else
          minv[j] -= delta;
      }
      j0 = j1;
    } while (p[j0] != 0);
    do {
      const int j1 = way[j0];
      p[j0] = p[j1];
      j0 = j1;
    } while (j0);
  }
  for (int j = 1; j <= m; ++j) {
    if (p[j] == 0) continue;
    if (transposed)
      result[j - 1] = p[j] - 1;
    else
      result[p[j] - 1] = j - 1;
  }
  return result;
}

Status RepairLabelSwaps(const MarkerSet& marker_set, const LabellingOptions& options, MarkerTrajectories* markers,
                        LabellingSummary* summary) {
  std::string why;
  if (!options.IsValid(&why)) return Status::Error("RepairLabelSwaps: options: " + why);
  if (!markers) return Status::Error("RepairLabelSwaps: no trajectories");
  MOCAP_RETURN_IF_ERROR(markers->Validate());
  MarkerTrajectories& t = *markers;
  const int n = t.num_markers(), nf = t.num_frames;
  if (n < 2 || nf < 1) return Status::Ok();
  const bool has_unc = t.uncertainty.size() == t.positions.size();

  // Reference distances: median and MAD over a bounded sample of frames.
  const int stride = std::max(1, nf / 400);
  std::vector<double> ref(static_cast<size_t>(n) * n, NAN), tol(ref.size(), NAN);
  std::vector<char> partner(ref.size(), 0);
  std::vector<double> d;
  for (int a = 0; a < n; ++a) {
    for (int b = a + 1; b < n; ++b) {
      d.clear();
      for (int f = 0; f < nf; f += stride)
        if (t.valid(f, a) && t.valid(f, b)) d.push_back((t.position(f, a) - t.position(f, b)).norm());
      if (static_cast<int>(d.size()) < std::min(options.partner_min_samples, std::max(2, nf / stride / 2))) continue;
      std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
      const double med = d[d.size() / 2];
      for (double& x : d) x = std::abs(x - med);
      std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
      const double sigma = 1.4826 * d[d.size() / 2];
      const bool same = SameSegmentKnown(marker_set, t.labels[a], t.labels[b]);
      if (sigma > (same ? 4 : 1) * options.partner_max_std_m) continue;
      if (!same) {
        // A learnt partner must keep its distance in nearly every frame, not
        // only in most (a heel and the knee: constant until the ankle flexes).
        // 95%: a swap run of a few percent of the take does not hide a true one.
        const size_t k95 = std::min(d.size() - 1, static_cast<size_t>(0.95 * d.size()));
        std::nth_element(d.begin(), d.begin() + k95, d.end());
        if (d[k95] > options.partner_tolerance_m + 3 * sigma) continue;
      }
      for (size_t i : {static_cast<size_t>(a) * n + b, static_cast<size_t>(b) * n + a}) {
        ref[i] = med, tol[i] = options.partner_tolerance_m + 3 * sigma, partner[i] = 1;
      }
    }
  }
  // Score of position x as marker m in frame f, the others as labelled except
  // that marker `other` sits at `other_x`.
  auto score = [&](int f, int m, const Eigen::Vector3d& x, int other, const Eigen::Vector3d* other_x, int* bad,
                   int* good, double slack = 1.0) {
    *bad = *good = 0;
    for (int k = 0; k < n; ++k) {
      if (k == m || !partner[static_cast<size_t>(m) * n + k]) continue;
      const Eigen::Vector3d* y = nullptr;
      if (k == other)
        y = other_x;
      else if (t.valid(f, k))
        y = &t.position(f, k);
      if (!y) continue;
      const size_t i = static_cast<size_t>(m) * n + k;
      if (std::abs((x - *y).norm() - ref[i]) > slack * tol[i])
        ++*bad;
      else
        ++*good;
    }
  };
  auto exchange = [&](int f, int a, int b) {
    std::swap(t.positions[t.Index(f, a)], t.positions[t.Index(f, b)]);
    std::swap(t.states[t.Index(f, a)], t.states[t.Index(f, b)]);
    if (has_unc) std::swap(t.uncertainty[t.Index(f, a)], t.uncertainty[t.Index(f, b)]);
  };

  struct Action {
    int a, b;
    bool relabel;
    bool weak;  // only a violated a partner, or learnt partners alone: kept only in a lasting run
  };
  // A one-sided exchange (b broke no partner) is ambiguous in a single frame
  // (two markers symmetric about their segment's third satisfy the same
  // distances); a run of them is kept only when it lasts kMinOneSidedRun frames
  // or joins a run where both sides were violated.
  constexpr int kMinOneSidedRun = 5;
  std::vector<LabelRepair> repairs;
  std::vector<char> two_sided;  // per repair
  int unresolved = 0;
  std::vector<Action> open_runs;  // actions applied in the previous frame
  std::vector<int> open_index;    // their index in `repairs`
  bool prev_unresolved = false;
  std::vector<int> bad(n), good(n);
  for (int f = 0; f < nf; ++f) {
    std::vector<Action> done;
    std::vector<char> fixed(n, 0);
    bool still_bad = false;
    // Greedy: the exchange that removes the most violations, until none does.
    for (int round = 0; round < n; ++round) {
      std::vector<int> suspects;
      for (int m = 0; m < n; ++m) {
        bad[m] = good[m] = 0;
        if (!t.valid(f, m)) continue;
        score(f, m, t.position(f, m), -1, nullptr, &bad[m], &good[m]);
        if (bad[m] >= 1 && !fixed[m]) suspects.push_back(m);
      }
      int best_a = -1, best_b = -1, best_gain = 0;
      for (int a : suspects) {
        const Eigen::Vector3d xa = t.position(f, a);
        for (int b = 0; b < n; ++b) {
          if (b == a || fixed[b]) continue;
          int bad1, good1, bad2 = 0, good2 = 0, before = bad[a];
          if (t.valid(f, b)) {
            // b need not be a suspect itself: two markers whose only rigid
            // partner is each other (a thigh wand and the knee) keep that
            // distance when exchanged; the violation shows on one side only.
            const Eigen::Vector3d xb = t.position(f, b);
            score(f, b, xa, a, &xb, &bad1, &good1);  // a's sample as b, b's as a
            score(f, a, xb, b, &xa, &bad2, &good2);
            if (bad1 > 0 || bad2 > 0 || good1 + good2 == 0) continue;
            if (bad[b] < 1) {
              // One-sided: a's violation must be gross (a sample 20 cm off,
              // not a learnt partner that a bending joint stretches a little).
              int gross, unused;
              score(f, a, xa, -1, nullptr, &gross, &unused, 3.0);
              if (good1 == 0 || good2 == 0 || gross == 0) continue;
            }
            before += bad[b];
          } else {
            score(f, b, xa, a, nullptr, &bad1, &good1);
            if (bad1 > 0 || good1 < 2) continue;
          }
          // Two-sided exchanges first (their gain counts double).
          const int gain = 2 * before + (t.valid(f, b) && bad[b] >= 1 ? 1 : 0);
          if (gain > best_gain) best_gain = gain, best_a = a, best_b = b;
        }
      }
      if (best_a < 0) {
        // Unresolved: a sample that breaks more partners than it keeps, one of
        // them on its own segment (learnt partners alone stretch when a joint
        // bends beyond what the take showed before: no evidence of a wrong label).
        for (int a : suspects) {
          if (bad[a] <= good[a]) continue;
          for (int k = 0; k < n && !still_bad; ++k) {
            const size_t i = static_cast<size_t>(a) * n + k;
            still_bad = partner[i] && k != a && t.valid(f, k) &&
                        SameSegmentKnown(marker_set, t.labels[a], t.labels[k]) &&
                        std::abs((t.position(f, a) - t.position(f, k)).norm() - ref[i]) > tol[i];
          }
        }
        break;
      }
      const bool relabel = !t.valid(f, best_b);
      // Weak as a one-sided one: an exchange whose evidence is learnt partners
      // alone, on other segments (a forearm marker's distance to a wrist
      // marker stretches a little as the forearm turns; two wrist markers
      // equidistant from their finger marker exchange without a trace).
      auto own_segment_violated = [&](int m) {
        for (int k = 0; k < n; ++k) {
          const size_t i = static_cast<size_t>(m) * n + k;
          if (k != m && partner[i] && t.valid(f, k) && SameSegmentKnown(marker_set, t.labels[m], t.labels[k]) &&
              std::abs((t.position(f, m) - t.position(f, k)).norm() - ref[i]) > tol[i])
            return true;
        }
        return false;
      };
      const bool weak = !relabel && (bad[best_a] * bad[best_b] == 0 ||
                                     (!own_segment_violated(best_a) && !own_segment_violated(best_b)));
      exchange(f, best_a, best_b);
      fixed[best_a] = fixed[best_b] = 1;
      done.push_back({std::min(best_a, best_b), std::max(best_a, best_b), relabel, weak});
    }
    if (still_bad && !prev_unresolved) ++unresolved;
    prev_unresolved = still_bad;
    // Extend runs that continue, open new ones.
    std::vector<Action> next_runs;
    std::vector<int> next_index;
    for (const Action& act : done) {
      int idx = -1;
      for (size_t i = 0; i < open_runs.size(); ++i)
        if (open_runs[i].a == act.a && open_runs[i].b == act.b && open_runs[i].relabel == act.relabel)
          idx = open_index[i];
      if (idx >= 0) {
        repairs[idx].last_frame = f;
        two_sided[idx] |= !act.weak;
      } else {
        LabelRepair r;
        r.first_frame = r.last_frame = f;
        r.label_a = t.labels[act.a], r.label_b = t.labels[act.b];
        r.what = act.relabel ? "relabel" : "swap";
        idx = static_cast<int>(repairs.size());
        repairs.push_back(r);
        two_sided.push_back(!act.weak);
      }
      next_runs.push_back(act), next_index.push_back(idx);
    }
    open_runs.swap(next_runs), open_index.swap(next_index);
  }
  std::vector<LabelRepair> kept;
  for (size_t i = 0; i < repairs.size(); ++i) {
    const LabelRepair& r = repairs[i];
    if (two_sided[i] || r.last_frame - r.first_frame + 1 >= kMinOneSidedRun) {
      kept.push_back(r);
      continue;
    }
    const int a = t.Find(r.label_a), b = t.Find(r.label_b);
    for (int f = r.first_frame; f <= r.last_frame; ++f) exchange(f, a, b);  // undone
  }
  repairs.swap(kept);
  if (summary) {
    summary->swaps_repaired += static_cast<int>(repairs.size());
    summary->swaps_unresolved += unresolved;
    summary->repairs.insert(summary->repairs.end(), repairs.begin(), repairs.end());
  }
  return Status::Ok();
}

Status DropLabelsOffTheirSegment(const MarkerSet& marker_set, const LabellingOptions& options,
                                 MarkerTrajectories* markers, LabellingSummary* summary) {
  std::string why;
  if (!options.IsValid(&why)) return Status::Error("DropLabelsOffTheirSegment: options: " + why);
  if (!markers) return Status::Error("DropLabelsOffTheirSegment: no trajectories");
  MOCAP_RETURN_IF_ERROR(markers->Validate());
  MarkerTrajectories& t = *markers;
  const int n = t.num_markers(), nf = t.num_frames;
  if (n < 3 || nf < 1) return Status::Ok();
  // Spread (1.4826 MAD) of each same-segment pair's distance over the take; NaN: unknown.
  std::vector<double> spread(static_cast<size_t>(n) * n, NAN);
  std::vector<double> d;
  for (int a = 0; a < n; ++a)
    for (int b = a + 1; b < n; ++b) {
      if (!SameSegmentKnown(marker_set, t.labels[a], t.labels[b])) continue;
      d.clear();
      for (int f = 0; f < nf; ++f)
        if (t.valid(f, a) && t.valid(f, b)) d.push_back((t.position(f, a) - t.position(f, b)).norm());
      if (static_cast<int>(d.size()) < options.partner_min_samples) continue;
      std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
      const double med = d[d.size() / 2];
      for (double& x : d) x = std::abs(x - med);
      std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
      spread[static_cast<size_t>(a) * n + b] = spread[static_cast<size_t>(b) * n + a] = 1.4826 * d[d.size() / 2];
    }
  const double limit = 4 * options.partner_max_std_m;
  std::vector<int> drop;
  for (int m = 0; m < n; ++m) {
    std::vector<int> partners;
    double closest = INFINITY;  // m's most rigid same-segment distance
    for (int k = 0; k < n; ++k) {
      const double sp = spread[static_cast<size_t>(m) * n + k];
      if (k == m || std::isnan(sp)) continue;
      partners.push_back(k);
      closest = std::min(closest, sp);
    }
    if (partners.size() < 2) continue;
    // How rigid the segment is without m: the widest spread of its pairs that hold (<= limit).
    double segment = -1;
    for (size_t i = 0; i < partners.size(); ++i)
      for (size_t j = i + 1; j < partners.size(); ++j) {
        const double sp = spread[static_cast<size_t>(partners[i]) * n + partners[j]];
        if (!std::isnan(sp) && sp <= limit) segment = std::max(segment, sp);
      }
    if (segment < 0) continue;
    if (closest > std::max(options.partner_max_std_m, 10 * segment)) drop.push_back(m);
  }
  for (const int m : drop) {
    int first = -1, last = -1;
    for (int f = 0; f < nf; ++f) {
      if (!t.valid(f, m)) continue;
      if (first < 0) first = f;
      last = f;
      t.positions[t.Index(f, m)] = Eigen::Vector3d::Constant(NAN);
      t.states[t.Index(f, m)] = SampleState::kMissing;
    }
    if (summary) {
      LabelRepair r;
      r.first_frame = first;
      r.last_frame = last;
      r.label_a = r.label_b = t.labels[m];
      r.what = "dropped";
      summary->repairs.push_back(r);
      ++summary->labels_dropped;
    }
  }
  return Status::Ok();
}

namespace {

// The whole take labelled from one start (a fitted frame).
Status LabelFrom(const PointCloudSequence& clouds, const MarkerSet& marker_set, const LabellingOptions& options,
                 const InitFit& best, int best_frame, MarkerTrajectories* result, LabellingSummary* summary) {
  const int n = static_cast<int>(marker_set.markers.size());
  Tracker tr(clouds, options, n);
  for (int a = 0; a < n; ++a)
    for (int b = 0; b < n; ++b) {
      const bool same = a != b && marker_set.markers[a].segment == marker_set.markers[b].segment;
      tr.stats.same_segment[tr.stats.I(a, b)] = same;
      if (same)
        tr.stats.template_dist[tr.stats.I(a, b)] =
            best.scale * (marker_set.markers[a].offset - marker_set.markers[b].offset).norm();
    }
  for (int m = 0; m < n; ++m) tr.Set(best_frame, m, best.assign[m]);
  tr.Learn(best_frame);
  tr.StartAt(best_frame, best.template_pos);
  for (int f = best_frame + 1; f < clouds.num_frames(); ++f) tr.Step(f, +1);
  tr.StartAt(best_frame, best.template_pos);
  for (int f = best_frame - 1; f >= 0; --f) tr.Step(f, -1);
  ExchangeWholeTracks(&tr, best.pose, best.scale);

  MarkerTrajectories out;
  out.frame_rate = clouds.frame_rate;
  out.first_frame = clouds.first_frame;
  out.source_units = "m";
  out.source_up_axis = "Y";
  for (const MarkerDef& m : marker_set.markers) out.labels.push_back(m.name);
  out.Resize(clouds.num_frames(), n);
  out.uncertainty.assign(out.positions.size(), NAN);
  LabellingSummary s;
  s.frames = clouds.num_frames();
  for (int f = 0; f < clouds.num_frames(); ++f) {
    s.points_in += static_cast<int>(clouds.frames[f].size());
    for (int m = 0; m < n; ++m) {
      const int q = tr.label[f][m];
      if (q < 0) continue;
      const size_t i = out.Index(f, m);
      out.positions[i] = clouds.frames[f][q].position;
      out.states[i] = SampleState::kMeasured;
      out.uncertainty[i] = clouds.frames[f][q].uncertainty_m;
      ++s.points_labelled;
    }
  }
  s.ghosts_rejected = s.points_in - s.points_labelled;
  s.reacquisitions = tr.reacquisitions;
  s.init_frame = best_frame;
  s.init_rms_m = best.rms;
  s.init_scale = best.scale;
  s.init_yaw_rad = best.yaw;
  if (options.repair_swaps) {
    MOCAP_RETURN_IF_ERROR(RepairLabelSwaps(marker_set, options, &out, &s));
    const int labelled = out.CountValid();
    MOCAP_RETURN_IF_ERROR(DropLabelsOffTheirSegment(marker_set, options, &out, &s));
    s.points_labelled -= labelled - out.CountValid();
    s.ghosts_rejected = s.points_in - s.points_labelled;
  }
  *result = std::move(out);
  *summary = std::move(s);
  return Status::Ok();
}

}  // namespace

Status LabelPointClouds(const PointCloudSequence& clouds, const Skeleton& skeleton, const MarkerSet& marker_set,
                        const LabellingOptions& options, MarkerTrajectories* markers, LabellingSummary* summary) {
  std::string why;
  if (!options.IsValid(&why)) return Status::Error("LabelPointClouds: options: " + why);
  if (!markers) return Status::Error("LabelPointClouds: no output trajectories");
  if (!(clouds.frame_rate > 0) || !std::isfinite(clouds.frame_rate))
    return Status::Error("LabelPointClouds: point clouds: frame rate must be > 0");
  if (clouds.num_frames() < 1) return Status::Error("LabelPointClouds: point clouds: no frames");
  MOCAP_RETURN_IF_ERROR(skeleton.Validate());
  MOCAP_RETURN_IF_ERROR(marker_set.Validate(skeleton));
  const int n = static_cast<int>(marker_set.markers.size());
  if (n < 1) return Status::Error("LabelPointClouds: marker set has no markers");
  for (int f = 0; f < clouds.num_frames(); ++f)
    for (const CloudPoint& q : clouds.frames[f])
      if (!q.position.allFinite())
        return Status::Error("LabelPointClouds: point clouds: frame " + std::to_string(f) + ": non-finite point");
  if (options.init_frame >= clouds.num_frames())
    return Status::Error("LabelPointClouds: options: init_frame " + std::to_string(options.init_frame) +
                         " beyond the last frame (" + std::to_string(clouds.num_frames() - 1) + ")");

  PosedTemplate standing;
  standing.Init(skeleton, marker_set);
  standing.HangLimbs();

  // Initialisation: template fits over the candidate frames.
  std::vector<int> candidates =
      options.init_frame >= 0 ? std::vector<int>{options.init_frame} : InitCandidates(clouds, n, options);
  std::vector<std::pair<InitFit, int>> fits;
  for (int f : candidates) {
    std::vector<Eigen::Vector3d> pts;
    for (const CloudPoint& q : clouds.frames[f]) pts.push_back(q.position);
    InitFit fit = FitTemplate(standing, pts, options);
    if (std::isfinite(fit.cost)) fits.emplace_back(std::move(fit), f);
  }
  if (fits.empty()) return Status::Error("LabelPointClouds: no frame has enough points to initialise the labels");
  // Every fit's assignment is corrected (ExchangeSearch, ResolveSparseSegments) and
  // the fit scored again on the corrected one: the mean over markers of the
  // settled template's squared distance, gate^2 for a marker left out. The
  // first fits' costs lie within about 1 % of each other (the subject stands
  // still in all of them), so a start whose corrected labels still strain the
  // template (a hand against the hip, its points taken by the wrong markers)
  // must not win on the first fit's cost; the 2 s demo take: the start that
  // exchanges a wrist's markers scores 412 mm^2 after correction against 367
  // and 371 for the starts that label it right, where the first fits gave
  // 440, 435 and 439, and 13th-digit differences reordered them.
  for (auto& [fit, f] : fits) {
    std::vector<Eigen::Vector3d> pts;
    for (const CloudPoint& q : clouds.frames[f]) pts.push_back(q.position);
    ExchangeSearch(&fit, pts, options);
    ResolveSparseSegments(&fit, pts, options);
    const double g2 = Sq(options.init_assign_gate_m);
    double sum = 0;
    for (int m = 0; m < n; ++m)
      sum += fit.assign[m] >= 0 ? std::min(g2, (fit.pose.marker[m] - pts[fit.assign[m]]).squaredNorm()) : g2;
    fit.cost = sum / n;
  }
  size_t pick = 0;
  for (size_t i = 1; i < fits.size(); ++i)
    if (fits[i].first.cost < fits[pick].first.cost) pick = i;
  InitFit& best = fits[pick].first;
  const int best_frame = fits[pick].second;
  if (best.rms > options.init_max_rms_m || best.assigned < options.init_min_marker_fraction * n) {
    char msg[200];
    std::snprintf(msg, sizeof(msg),
                  "LabelPointClouds: initialisation: the marker set does not fit any standing frame (best: frame %d, "
                  "%d of %d markers, rms %.1f mm)",
                  best_frame, best.assigned, n, 1000 * best.rms);
    return Status::Error(msg);
  }
  MarkerTrajectories out;
  LabellingSummary s;
  MOCAP_RETURN_IF_ERROR(LabelFrom(clouds, marker_set, options, best, best_frame, &out, &s));
  *markers = std::move(out);
  if (summary) *summary = std::move(s);
  return Status::Ok();
}

}  // namespace mocap
