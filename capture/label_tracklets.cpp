#include "capture/label_tracklets.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <numeric>
#include <tuple>

namespace mocap {
namespace {

struct Tracklet {
  int column = 0;
  int first = 0, last = 0;  // inclusive frames
  int label = -1;
  float cost = 0;          // the misfit it was labelled with (normalised, squared)
  bool from_jump = false;  // its first frame was cut at a jump or by verification
  int length() const { return last - first + 1; }
};

double SignedVolume(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                    const Eigen::Vector3d& d) {
  return (b - a).dot((c - a).cross(d - a));
}

// Misfit of distance `d` for a pair, in units of its tolerance, squared; a
// negative value: outside the gate (cannot be).
double PairTerm(const LabelPairModel& p, double d) {
  if (p.rigid) {
    const double r = (d - p.mean) / p.tol;
    return std::abs(r) > 3 ? -1 : r * r;
  }
  if (p.hi > 1e8f) return 0;
  const double excess = d < p.lo ? p.lo - d : (d > p.hi ? d - p.hi : 0);
  if (excess > 0.15) return -1;
  const double r = excess / 0.03;
  return r * r;
}

// The working state of one labelling pass.
class Labeller {
 public:
  Labeller(const MarkerTrajectories& in, const LabelModel& model, const LabelTrackletsOptions& o,
           std::vector<Tracklet> tracklets)
      : in_(in), m_(model), o_(o), t_(std::move(tracklets)), n_(model.size()), nf_(in.num_frames) {
    occ_.assign(static_cast<size_t>(n_) * nf_, -1);
    for (int a = 0; a < n_; ++a) {
      std::vector<int> partners;
      for (int b = 0; b < n_; ++b)
        if (a != b && m_.pair(a, b).rigid) partners.push_back(b);
      std::sort(partners.begin(), partners.end(), [&](int x, int y) { return m_.pair(a, x).tol < m_.pair(a, y).tol; });
      if (partners.size() > 10) partners.resize(10);
      rigid_.push_back(partners);
    }
    quads_of_.resize(n_);
    for (size_t q = 0; q < m_.chiral.size(); ++q)
      for (int k : {m_.chiral[q].a, m_.chiral[q].b, m_.chiral[q].c, m_.chiral[q].d}) quads_of_[k].push_back(q);
    intervals_.resize(n_);
    anchors_of_.resize(n_);
    for (size_t i = 0; i < m_.anchors.size(); ++i) anchors_of_[m_.anchors[i].label].push_back(static_cast<int>(i));
  }

  std::vector<Tracklet>& tracklets() { return t_; }

  const Eigen::Vector3d& Pos(const Tracklet& t, int f) const { return in_.position(f, t.column); }
  // The position of label a at frame f, or null.
  const Eigen::Vector3d* LabelPos(int a, int f) const {
    const int k = occ_[static_cast<size_t>(a) * nf_ + f];
    return k < 0 ? nullptr : &in_.position(f, t_[k].column);
  }
  bool Free(int label, int first, int last, int except = -1) const {
    for (int k : intervals_[label])
      if (k != except && t_[k].first <= last && t_[k].last >= first) return false;
    return true;
  }
  // Scores of (tracklet, label) stay valid until a label changes near the tracklet.
  void Invalidate(int first, int last) {
    const int reach = static_cast<int>(0.5 * in_.frame_rate) + 2;
    cache_.resize(t_.size() * n_);
    for (size_t k = 0; k < t_.size(); ++k)
      if (t_[k].first <= last + reach && t_[k].last >= first - reach)
        for (int l = 0; l < n_; ++l) cache_[k * n_ + l].valid = false;
  }
  void Assign(int k, int label, float cost) {
    Invalidate(t_[k].first, t_[k].last);
    Tracklet& t = t_[k];
    t.label = label;
    t.cost = cost;
    for (int f = t.first; f <= t.last; ++f) occ_[static_cast<size_t>(label) * nf_ + f] = k;
    intervals_[label].push_back(k);
  }
  void Unassign(int k) {
    Tracklet& t = t_[k];
    if (t.label < 0) return;
    Invalidate(t.first, t.last);
    for (int f = t.first; f <= t.last; ++f) occ_[static_cast<size_t>(t.label) * nf_ + f] = -1;
    auto& iv = intervals_[t.label];
    iv.erase(std::remove(iv.begin(), iv.end(), k), iv.end());
    t.label = -1;
  }

  // --- Start frame: every label placed by distances alone. ---
  struct Hyp {
    std::vector<int> point;  // per label, index into pts or -1
    std::vector<char> used;
    double cost = 0;
    int placed = 0;
    std::vector<Eigen::Vector3d> anchor_pos;  // the trunk fit's joint centres (model.anchor_rest)
    double scale = 1;
  };

  double ChiralCost(const Hyp& h, int label, const std::vector<Eigen::Vector3d>& pts) const {
    double c = 0;
    for (size_t q : quads_of_[label]) {
      const ChiralQuad& cq = m_.chiral[q];
      const int pa = h.point[cq.a], pb = h.point[cq.b], pc = h.point[cq.c], pd = h.point[cq.d];
      if (pa < 0 || pb < 0 || pc < 0 || pd < 0) continue;
      const double v = SignedVolume(pts[pa], pts[pb], pts[pc], pts[pd]);
      if ((v > 0 ? 1 : -1) != cq.sign) c += o_.chiral_cost;
    }
    return c;
  }

  // How rigidly two of the frame's points moved together around it: the std
  // of their distance over +-1 s (m); < 0 when they overlap too little.
  float DataStd(int p, int q) const { return frame_std_[static_cast<size_t>(p) * frame_alive_.size() + q]; }

  void ComputeFrameStd(int f) {
    const size_t np = frame_alive_.size();
    frame_std_.assign(np * np, -1.0f);
    const int w = static_cast<int>(in_.frame_rate);
    for (size_t i = 0; i < np; ++i)
      for (size_t j = i + 1; j < np; ++j) {
        const Tracklet &a = t_[frame_alive_[i]], &b = t_[frame_alive_[j]];
        const int lo = std::max({a.first, b.first, f - w}), hi = std::min({a.last, b.last, f + w});
        if (hi - lo < 20) continue;
        double s = 0, s2 = 0;
        int n = 0;
        for (int g = lo; g <= hi; g += 2) {
          const double d = (Pos(a, g) - Pos(b, g)).norm();
          s += d, s2 += d * d, ++n;
        }
        const double mean = s / n;
        frame_std_[i * np + j] = frame_std_[j * np + i] =
            static_cast<float>(std::sqrt(std::max(0.0, s2 / n - mean * mean)));
      }
  }

  // Cost of point q for label l given the labels placed in h; < 0: gated out.
  // Rigid pairs: squared misfit in tolerances, +2 when the two points did not
  // move together (the data's own rigidity); other pairs: outside their range,
  // and a weak pull towards their typical distance.
  double PointCost(const Hyp& h, int l, int q, const std::vector<Eigen::Vector3d>& pts) const {
    double rigid = 0, bounds = 0, pref = 0;
    int n_pref = 0;
    for (int a = 0; a < n_; ++a) {
      const int pa = h.point[a];
      if (pa < 0 || a == l) continue;
      const LabelPairModel& pm = m_.pair(a, l);
      const double d = (pts[pa] - pts[q]).norm();
      const double t = PairTerm(pm, d);
      if (t < 0) return -1;
      if (pm.rigid) {
        const float sd = DataStd(pa, q);
        rigid += t + (sd > 0.012f ? 2.0 : 0.0);
      } else if (pm.hi < 1e8f) {
        bounds += t;
        const double r = (d - pm.mean) / (pm.hi - pm.lo + 0.05);
        pref += r * r;
        ++n_pref;
      }
    }
    double anchored = 0;
    if (!h.anchor_pos.empty())
      for (int i : anchors_of_[l]) {
        const LabelModel::Anchor& an = m_.anchors[i];
        const double d = (pts[q] - h.anchor_pos[an.joint]).norm() / h.scale;
        if (an.exact) {
          const double r = (d - an.mean) / an.tol;
          if (std::abs(r) > 3) return -1;
          anchored += r * r;
        } else {
          const double excess = d < an.lo ? an.lo - d : (d > an.hi ? d - an.hi : 0);
          if (excess > 0.1) return -1;
          anchored += (excess / an.tol) * (excess / an.tol);
        }
      }
    return rigid + anchored + 0.3 * bounds + (n_pref > 0 ? 2.0 * pref / n_pref : 0.0);
  }

  // Order of the labels after the seed cluster: the most rigid partners placed first.
  std::vector<int> GrowthOrder(const std::vector<int>& seed) const {
    std::vector<int> order = seed;
    std::vector<char> in(n_, 0);
    for (int s : seed) in[s] = 1;
    while (static_cast<int>(order.size()) < n_) {
      int best = -1;
      double best_score = -1;
      for (int l = 0; l < n_; ++l) {
        if (in[l]) continue;
        double score = 0;
        for (int a : order) {
          const LabelPairModel& p = m_.pair(a, l);
          score += p.rigid ? 10 : (p.hi < 1e8f ? 1.0 / (0.1 + p.hi - p.lo) * 0.1 : 0);
        }
        if (score > best_score) best_score = score, best = l;
      }
      order.push_back(best);
      in[best] = 1;
    }
    return order;
  }

  // The seed cluster's consistent assignments (depth first), best first.
  void SeedHyps(const std::vector<int>& seed, const std::vector<Eigen::Vector3d>& pts, std::vector<Hyp>* out,
                int keep) const {
    Hyp h;
    h.point.assign(n_, -1);
    h.used.assign(pts.size(), 0);
    std::vector<Hyp> found;
    const int max_skip = seed.size() >= 4 ? 1 : 0;
    std::function<void(size_t, int)> dfs = [&](size_t i, int skipped) {
      if (found.size() > 20000) return;
      if (i == seed.size()) {
        found.push_back(h);
        return;
      }
      const int l = seed[i];
      for (size_t q = 0; q < pts.size(); ++q) {
        if (h.used[q]) continue;
        double c = 0;
        bool okq = true;
        for (size_t j = 0; j < i && okq; ++j) {
          const int a = seed[j];
          if (h.point[a] < 0) continue;
          const double t = PairTerm(m_.pair(a, l), (pts[h.point[a]] - pts[q]).norm());
          if (t < 0) okq = false;
          c += t;
        }
        if (!okq) continue;
        h.point[l] = static_cast<int>(q);
        h.used[q] = 1;
        const double before = h.cost;
        h.cost += c;
        h.cost += ChiralCost(h, l, pts);
        ++h.placed;
        dfs(i + 1, skipped);
        --h.placed;
        h.cost = before;
        h.used[q] = 0;
        h.point[l] = -1;
      }
      if (skipped < max_skip) {
        h.cost += o_.miss_cost;
        dfs(i + 1, skipped + 1);
        h.cost -= o_.miss_cost;
      }
    };
    dfs(0, 0);
    std::sort(found.begin(), found.end(), [](const Hyp& x, const Hyp& y) { return x.cost < y.cost; });
    if (found.size() > static_cast<size_t>(keep)) found.resize(keep);
    *out = std::move(found);
  }

  // Beam search over the labels in `order` (the seed's already placed).
  Hyp Grow(std::vector<Hyp> beam, const std::vector<int>& order, size_t from,
           const std::vector<Eigen::Vector3d>& pts) const {
    std::vector<Hyp> next;
    std::vector<std::pair<double, int>> cand;
    for (size_t i = from; i < order.size(); ++i) {
      const int l = order[i];
      next.clear();
      for (const Hyp& h : beam) {
        if (h.point[l] >= 0) {
          next.push_back(h);
          continue;
        }
        cand.clear();
        for (size_t q = 0; q < pts.size(); ++q) {
          if (h.used[q]) continue;
          const double c = PointCost(h, l, static_cast<int>(q), pts);
          if (c >= 0) cand.push_back({c, static_cast<int>(q)});
        }
        const size_t keep = std::min<size_t>(3, cand.size());
        std::partial_sort(cand.begin(), cand.begin() + keep, cand.end());
        for (size_t k = 0; k < keep; ++k) {
          if (cand[k].first > o_.miss_cost * 3) break;
          Hyp g = h;
          g.point[l] = cand[k].second;
          g.used[cand[k].second] = 1;
          g.cost += cand[k].first + ChiralCost(g, l, pts);
          ++g.placed;
          next.push_back(std::move(g));
        }
        Hyp skip = h;
        skip.cost += o_.miss_cost;
        next.push_back(std::move(skip));
      }
      std::sort(next.begin(), next.end(), [](const Hyp& x, const Hyp& y) { return x.cost < y.cost; });
      if (next.size() > static_cast<size_t>(o_.beam_width)) next.resize(o_.beam_width);
      beam.swap(next);
    }
    return beam.front();
  }

  // The trunk of a model with rest positions, placed from a seed hypothesis:
  // the rest positions fitted (rotation, translation, uniform scale) to the
  // seed's points, the other trunk labels on the nearest free points, twice;
  // the hypothesis then costs the fit's residuals (in 3 cm at the rest scale)
  // instead of its distances: the trunk's shape, not only its distances,
  // which a subject of other proportions can make fit a front/back flip.
  void PlaceTrunk(Hyp* h, const std::vector<int>& trunk, const std::vector<Eigen::Vector3d>& pts) const {
    Eigen::Matrix4d t = Eigen::Matrix4d::Identity();
    double scale = 1;
    auto fit = [&]() {
      std::vector<int> placed;
      for (int l : trunk)
        if (h->point[l] >= 0) placed.push_back(l);
      if (placed.size() < 3) return false;
      Eigen::Matrix3Xd src(3, placed.size()), dst(3, placed.size());
      for (size_t i = 0; i < placed.size(); ++i) src.col(i) = m_.rest[placed[i]], dst.col(i) = pts[h->point[placed[i]]];
      t = Eigen::umeyama(src, dst, true);
      scale = std::cbrt(std::abs(t.block<3, 3>(0, 0).determinant()));
      return scale > 0.5 && scale < 2.0;
    };
    auto predict = [&](int l) -> Eigen::Vector3d { return t.block<3, 3>(0, 0) * m_.rest[l] + t.block<3, 1>(0, 3); };
    for (int pass = 0; pass < 2; ++pass) {
      if (!fit()) {
        h->cost = 1e30;
        return;
      }
      std::vector<std::tuple<double, int, int>> near;
      for (int l : trunk) {
        if (h->point[l] >= 0) continue;
        const Eigen::Vector3d p = predict(l);
        for (size_t q = 0; q < pts.size(); ++q)
          if (!h->used[q] && (pts[q] - p).norm() < 0.1 * scale)
            near.push_back({(pts[q] - p).norm(), l, static_cast<int>(q)});
      }
      std::sort(near.begin(), near.end());
      for (const auto& [d, l, q] : near) {
        if (h->point[l] >= 0 || h->used[q]) continue;
        if (PointCost(*h, l, q, pts) < 0) continue;
        h->point[l] = q;
        h->used[q] = 1;
        ++h->placed;
      }
    }
    if (!fit()) {
      h->cost = 1e30;
      return;
    }
    double cost = 0;
    for (int l : trunk) {
      if (h->point[l] < 0) {
        cost += o_.miss_cost;
        continue;
      }
      const double r = (pts[h->point[l]] - predict(l)).norm() / (0.03 * scale);
      cost += std::min(r * r, 9.0) + ChiralCost(*h, l, pts) * 0.25;
    }
    h->cost = cost;
    h->scale = scale;
    h->anchor_pos.clear();
    for (const Eigen::Vector3d& a : m_.anchor_rest)
      h->anchor_pos.push_back(t.block<3, 3>(0, 0) * a + t.block<3, 1>(0, 3));
  }

  // The best labelling of frame f's points (tracklets alive there).
  Hyp LabelFrame(int f, std::vector<int>* alive) {
    alive->clear();
    std::vector<Eigen::Vector3d> pts;
    for (int k = 0; k < static_cast<int>(t_.size()); ++k)
      if (t_[k].first <= f && t_[k].last >= f && t_[k].length() >= o_.min_tracklet_frames) {
        alive->push_back(k);
        pts.push_back(Pos(t_[k], f));
      }
    frame_alive_ = *alive;
    ComputeFrameStd(f);
    // Seeds: the three largest clusters with 3+ markers.
    std::vector<std::vector<int>> members(m_.clusters.size());
    for (int l = 0; l < n_; ++l) members[m_.cluster[l]].push_back(l);
    std::sort(members.begin(), members.end(), [](const auto& x, const auto& y) { return x.size() > y.size(); });
    std::vector<int> trunk;
    for (size_t s = 0; s < members.size() && s < 3; ++s)
      trunk.insert(trunk.end(), members[s].begin(), members[s].end());
    Hyp best;
    best.cost = 1e300;
    for (size_t s = 0; s < members.size() && s < 3; ++s) {
      if (members[s].size() < 3 && s > 0) break;
      std::vector<Hyp> beam;
      if (members[s].size() > 5) {
        // A large cluster (a box, a static template): its first label and the 4 nearest of it.
        const int c = members[s][0];
        std::sort(members[s].begin() + 1, members[s].end(),
                  [&](int x, int y) { return m_.pair(c, x).mean < m_.pair(c, y).mean; });
        members[s].resize(5);
      }
      SeedHyps(members[s], pts, &beam, m_.rest.empty() ? o_.beam_width : 8 * o_.beam_width);
      if (beam.empty()) continue;
      std::vector<int> seed = members[s];
      if (!m_.rest.empty()) {
        for (Hyp& h : beam) PlaceTrunk(&h, trunk, pts);
        std::sort(beam.begin(), beam.end(), [](const Hyp& x, const Hyp& y) { return x.cost < y.cost; });
        if (beam.size() > static_cast<size_t>(o_.beam_width)) beam.resize(o_.beam_width);
        seed = trunk;
      }
      const std::vector<int> order = GrowthOrder(seed);
      Hyp h = Grow(std::move(beam), order, 0, pts);
      if (h.cost < best.cost) best = std::move(h);
    }
    if (!best.point.empty()) MirrorCheck(&best, pts);
    return best;
  }

  // The labelling's distances and chirality, all pairs (the beam only saw each
  // label against the ones placed before it).
  double FullCost(const Hyp& h, const std::vector<Eigen::Vector3d>& pts) const {
    double c = 0;
    for (int a = 0; a < n_; ++a) {
      if (h.point[a] < 0) {
        c += o_.miss_cost;
        continue;
      }
      for (int b = a + 1; b < n_; ++b) {
        if (h.point[b] < 0 || !m_.pair(a, b).rigid) continue;
        const double t = PairTerm(m_.pair(a, b), (pts[h.point[a]] - pts[h.point[b]]).norm());
        c += t < 0 ? 9 : t;
      }
    }
    for (const ChiralQuad& q : m_.chiral) {
      const int pa = h.point[q.a], pb = h.point[q.b], pc = h.point[q.c], pd = h.point[q.d];
      if (pa >= 0 && pb >= 0 && pc >= 0 && pd >= 0 &&
          (SignedVolume(pts[pa], pts[pb], pts[pc], pts[pd]) > 0 ? 1 : -1) != q.sign)
        c += o_.chiral_cost;
    }
    return c;
  }

  // Left/right exchanged (every L* label with its R* partner): a mirror image
  // keeps every distance, so only chirality tells them apart; the better stays.
  void MirrorCheck(Hyp* h, const std::vector<Eigen::Vector3d>& pts) const {
    Hyp mirrored = *h;
    bool any = false;
    for (int l = 0; l < n_; ++l)
      if (m_.mirror[l] >= 0) mirrored.point[l] = h->point[m_.mirror[l]], any = true;
    if (!any) return;
    const double cost = FullCost(*h, pts), cost_mirrored = FullCost(mirrored, pts);
    if (cost_mirrored + 1e-9 < cost) {
      h->point = mirrored.point;
      h->cost += cost_mirrored - cost;
    }
  }

  // Candidate start frames: most tracklets of 0.5 s or more alive, spread out.
  std::vector<int> StartFrames() const {
    const int min_len = std::max(o_.min_tracklet_frames, static_cast<int>(0.5 * in_.frame_rate));
    std::vector<int> count(nf_, 0);
    for (const Tracklet& t : t_)
      if (t.length() >= min_len)
        for (int f = t.first; f <= t.last; ++f) ++count[f];
    std::vector<int> frames(nf_);
    std::iota(frames.begin(), frames.end(), 0);
    std::stable_sort(frames.begin(), frames.end(), [&](int a, int b) { return count[a] > count[b]; });
    std::vector<int> chosen;
    const int spread = std::max(1, static_cast<int>(0.5 * in_.frame_rate));
    for (int f : frames) {
      bool far = true;
      for (int c : chosen) far = far && std::abs(c - f) >= spread;
      if (far) chosen.push_back(f);
      if (static_cast<int>(chosen.size()) >= o_.start_candidates) break;
    }
    return chosen;
  }

  // --- Growth along the take. ---
  struct Score {
    double cost = 1e300;
    int support = 0;
  };

  // Continuity of tracklet t with label l's sample nearest before (dir -1) or after (+1).
  bool Continuity(const Tracklet& t, int l, int dir, double* term, int* gap) const {
    const int limit = static_cast<int>(0.5 * in_.frame_rate) + 1;
    const int edge = dir < 0 ? t.first : t.last;
    for (int g = 1; g <= limit; ++g) {
      const int f = edge + dir * g;
      if (f < 0 || f >= nf_) return false;
      const Eigen::Vector3d* p = LabelPos(l, f);
      if (!p) continue;
      Eigen::Vector3d v = Eigen::Vector3d::Zero();
      const int f2 = f + dir;  // the sample beyond, for the velocity
      if (f2 >= 0 && f2 < nf_ && occ_[static_cast<size_t>(l) * nf_ + f2] == occ_[static_cast<size_t>(l) * nf_ + f])
        v = *p - in_.position(f2, t_[occ_[static_cast<size_t>(l) * nf_ + f]].column);
      const Eigen::Vector3d predicted = *p + v * g;
      const double allowed = 0.01 + 3.0 * g / in_.frame_rate;
      const double r = (Pos(t, edge) - predicted).norm() / allowed;
      *term = r * r;
      *gap = g;
      return true;
    }
    return false;
  }

  Score ScoreTracklet(const Tracklet& t, int l) const {
    Score s;
    double sum = 0;
    int count = 0;
    std::vector<char> seen(n_, 0);
    int distinct = 0;
    const int stride = std::max(1, t.length() / o_.max_score_frames);
    for (int f = t.first; f <= t.last; f += stride) {
      const Eigen::Vector3d& p = Pos(t, f);
      for (int a : rigid_[l]) {
        const Eigen::Vector3d* q = LabelPos(a, f);
        if (!q) continue;
        const LabelPairModel& pm = m_.pair(a, l);
        const double r = ((p - *q).norm() - pm.mean) / pm.tol;
        sum += std::min(r * r, 16.0);
        ++count;
        if (!seen[a]) seen[a] = 1, ++distinct;
      }
    }
    // Bounds to every label at three frames: a gross misfit (the wrong limb).
    std::vector<char> near(n_, 0);
    int in_range = 0;
    for (int f : {t.first, (t.first + t.last) / 2, t.last}) {
      const Eigen::Vector3d& p = Pos(t, f);
      for (int a = 0; a < n_; ++a) {
        if (a == l || m_.pair(a, l).rigid) continue;
        const Eigen::Vector3d* q = LabelPos(a, f);
        if (!q) continue;
        const LabelPairModel& pm = m_.pair(a, l);
        if (pm.hi > 1e8f) continue;
        const double d = (p - *q).norm();
        const double excess = d < pm.lo ? pm.lo - d : (d > pm.hi ? d - pm.hi : 0);
        if (excess > 0) {
          sum += std::min(16.0, (excess / 0.03) * (excess / 0.03));
          ++count;
        } else if (pm.hi - pm.lo < 0.2f && !near[a]) {
          near[a] = 1;  // inside a narrow range: weak evidence for a label with few rigid partners
          ++in_range;
        }
      }
    }
    int support = distinct + in_range / 3;
    for (int dir : {-1, 1}) {
      double term;
      int gap;
      if (Continuity(t, l, dir, &term, &gap)) {
        sum += 2 * std::min(term, 16.0);
        count += 2;
        if (gap <= 3 && term < 1) support += 2;
      }
    }
    if (count == 0) return s;
    s.cost = sum / count;
    s.support = support;
    return s;
  }

  // One round: every unlabelled tracklet's best free label; the clear ones assigned.
  int GrowRound(double accept, bool need_ratio) {
    struct Cand {
      double cost, second;
      int k, label;
    };
    std::vector<Cand> cands;
    for (int k = 0; k < static_cast<int>(t_.size()); ++k) {
      const Tracklet& t = t_[k];
      if (t.label >= 0 || t.length() < o_.min_tracklet_frames) continue;
      double best = 1e300, second = 1e300;
      int best_l = -1;
      for (int l = 0; l < n_; ++l) {
        if (!Free(l, t.first, t.last)) continue;
        if (cache_.size() < t_.size() * n_) cache_.resize(t_.size() * n_);
        Cached& cached = cache_[static_cast<size_t>(k) * n_ + l];
        if (!cached.valid) cached.score = ScoreTracklet(t, l), cached.valid = true;
        const Score& sc = cached.score;
        if (sc.support < 2) continue;
        if (sc.cost < best) {
          second = best;
          best = sc.cost;
          best_l = l;
        } else if (sc.cost < second) {
          second = sc.cost;
        }
      }
      if (best_l < 0 || best > accept) continue;
      if (need_ratio && second < 2.5 * best + o_.ambiguity_margin) continue;
      cands.push_back({best, second, k, best_l});
    }
    std::sort(cands.begin(), cands.end(), [&](const Cand& a, const Cand& b) {
      return a.cost != b.cost ? a.cost < b.cost : t_[a.k].length() > t_[b.k].length();
    });
    int now = 0;
    for (const Cand& c : cands) {
      const bool ambiguous = c.second < c.cost + o_.ambiguity_margin;
      if (ambiguous && now > 0) continue;  // settle the clear ones first
      const Tracklet& t = t_[c.k];
      if (!Free(c.label, t.first, t.last)) continue;
      Assign(c.k, c.label, static_cast<float>(c.cost));
      ++now;
      if (ambiguous) break;  // an ambiguous one alone per round
    }
    return now;
  }

  // Rounds of best-first assignment of unlabelled tracklets to free labels.
  // Levels: the acceptable misfit grows (x1, x2.5, x6, x12 accept_cost) once
  // a level settles nothing more; above the first level the second-best label
  // must be clearly worse (2.5 x the best), so a loose fit is taken only when
  // it is the only one.
  int GrowAll() {
    int assigned = 0;
    const double levels[] = {1, 2.5, 6, 12};
    for (int level = 0; level < 4; ++level) {
      const double accept = o_.accept_cost * levels[level];
      for (int round = 0; round < 400; ++round) {
        const int now = GrowRound(accept, level > 0);
        assigned += now;
        if (now == 0) break;
        if (level > 0) level = -1;  // something new: the strict level first again
        if (level < 0) break;
      }
    }
    return assigned;
  }

  // A labelled tracklet whose frames at one end break its rigid partners is cut there.
  int VerifySplit() {
    int splits = 0;
    const int n_tracklets = static_cast<int>(t_.size());
    for (int k = 0; k < n_tracklets; ++k) {
      if (t_[k].label < 0 || t_[k].length() < 4) continue;
      const int l = t_[k].label;
      std::vector<int> bad;  // per frame: +1 bad, -1 good, 0 no evidence
      for (int f = t_[k].first; f <= t_[k].last; ++f) {
        int good = 0, poor = 0;
        const Eigen::Vector3d& p = Pos(t_[k], f);
        for (int a : rigid_[l]) {
          const Eigen::Vector3d* q = LabelPos(a, f);
          if (!q) continue;
          const LabelPairModel& pm = m_.pair(a, l);
          const double r = std::abs((p - *q).norm() - pm.mean) / pm.tol;
          (r > 3 ? poor : good) += 1;
        }
        bad.push_back(poor >= 2 && poor > good ? 1 : (good > poor ? -1 : 0));
      }
      // The best cut: frames on one side mostly good, on the other mostly bad.
      const int len = static_cast<int>(bad.size());
      std::vector<int> prefix(len + 1, 0);
      for (int i = 0; i < len; ++i) prefix[i + 1] = prefix[i] + bad[i];
      int best_cut = -1, best_gain = 3;
      bool bad_tail = true;
      for (int c = 1; c < len; ++c) {
        const int head = prefix[c], tail = prefix[len] - prefix[c];
        if (head <= -1 && tail - head > best_gain && tail >= 3) best_gain = tail - head, best_cut = c, bad_tail = true;
        if (tail <= -1 && head - tail > best_gain && head >= 3) best_gain = head - tail, best_cut = c, bad_tail = false;
      }
      if (best_cut < 0) {
        if (prefix[len] >= 3 && prefix[len] * 2 > len) Unassign(k);  // bad throughout
        continue;
      }
      Tracklet rest = t_[k];
      const float cost = t_[k].cost;
      Unassign(k);
      rest.first = t_[k].first + best_cut;
      rest.label = -1;
      rest.from_jump = true;
      t_[k].last = rest.first - 1;
      t_.push_back(rest);
      const int keep = bad_tail ? k : static_cast<int>(t_.size()) - 1;
      Assign(keep, l, cost);
      ++splits;
    }
    return splits;
  }

 private:
  const MarkerTrajectories& in_;
  const LabelModel& m_;
  const LabelTrackletsOptions& o_;
  std::vector<Tracklet> t_;
  int n_, nf_;
  std::vector<int> occ_;                 // label x frame -> tracklet
  std::vector<std::vector<int>> rigid_;  // per label: rigid partners, tightest first
  std::vector<std::vector<size_t>> quads_of_;
  std::vector<std::vector<int>> intervals_;  // per label: its tracklets
  struct Cached {
    Score score;
    bool valid = false;
  };
  std::vector<Cached> cache_;                 // tracklet x label
  std::vector<std::vector<int>> anchors_of_;  // per label: its model.anchors
  std::vector<int> frame_alive_;              // the start frame being labelled: its tracklets
  std::vector<float> frame_std_;              // and their pairwise DataStd
};

// Columns cut into tracklets at gaps and jumps.
std::vector<Tracklet> CutTracklets(const MarkerTrajectories& in, double jump_m, int* jumps) {
  std::vector<Tracklet> out;
  *jumps = 0;
  const double max_step = std::max(3 * jump_m, 10.0 / in.frame_rate);  // 10 m/s
  for (int c = 0; c < in.num_markers(); ++c) {
    int start = -1;
    for (int f = 0; f <= in.num_frames; ++f) {
      const bool v = f < in.num_frames && in.valid(f, c);
      bool jump = false;
      if (v && start >= 0) {
        const Eigen::Vector3d& p = in.position(f, c);
        jump = f - start >= 2 ? (p - 2 * in.position(f - 1, c) + in.position(f - 2, c)).norm() > jump_m
                              : (p - in.position(f - 1, c)).norm() > max_step;
      }
      if ((!v || jump) && start >= 0) {
        Tracklet t;
        t.column = c;
        t.first = start;
        t.last = f - 1;
        out.push_back(t);
        start = -1;
      }
      if (jump) ++*jumps;
      if (v && start < 0) start = f;
    }
  }
  // Pieces that begin right after another piece of the same column began at a jump.
  for (size_t i = 1; i < out.size(); ++i)
    if (out[i].column == out[i - 1].column && out[i].first == out[i - 1].last + 1) out[i].from_jump = true;
  return out;
}

}  // namespace

bool LabelTrackletsOptions::IsValid(std::string* error) const {
  auto fail = [&](const char* what) {
    if (error) *error = what;
    return false;
  };
  if (!(jump_m > 0)) return fail("jump_m must be > 0");
  if (min_tracklet_frames < 1) return fail("min_tracklet_frames must be >= 1");
  if (start_candidates < 1) return fail("start_candidates must be >= 1");
  if (beam_width < 1) return fail("beam_width must be >= 1");
  if (!(miss_cost > 0)) return fail("miss_cost must be > 0");
  if (!(chiral_cost >= 0)) return fail("chiral_cost must be >= 0");
  if (!(accept_cost > 0)) return fail("accept_cost must be > 0");
  if (!(ambiguity_margin >= 0)) return fail("ambiguity_margin must be >= 0");
  if (max_score_frames < 1) return fail("max_score_frames must be >= 1");
  if (relearn_passes < 0) return fail("relearn_passes must be >= 0");
  return true;
}

std::string LabelTrackletsSummary::OneLine() const {
  char buf[320];
  std::snprintf(buf, sizeof buf,
                "label: %d frames, %d columns -> %d tracklets (%d cut at jumps, %d by verification), %d labelled; "
                "%d of %d samples labelled (%.2f %%); start frame %d (%d labels); %d leftover columns",
                frames, columns_in, tracklets, jump_splits, verify_splits, tracklets_labelled, samples_labelled,
                samples_in, samples_in > 0 ? 100.0 * samples_labelled / samples_in : 0.0, start_frame, start_labels,
                leftover_columns);
  return buf;
}

namespace {

struct PassResult {
  std::vector<Tracklet> tracklets;
  int start_frame = -1, start_labels = 0;
  double start_cost = 0;
  double scale = 1;
  int verify_splits = 0;
};

// Every distance times `s` (a subject of another size).
LabelModel Scaled(const LabelModel& m, double s) {
  LabelModel w = m;
  const float f = static_cast<float>(s);
  for (LabelPairModel& p : w.pairs) {
    p.mean *= f, p.tol *= f, p.lo *= f;
    if (p.hi < 1e8f) p.hi *= f;
  }
  return w;
}

Status RunPass(const MarkerTrajectories& in, const LabelModel& model, const LabelTrackletsOptions& o,
               const std::vector<Tracklet>& cut, PassResult* out) {
  Labeller::Hyp best;
  best.cost = 1e300;
  std::vector<int> best_alive;
  int best_frame = -1;
  {
    Labeller start(in, model, o, cut);
    for (int f : start.StartFrames()) {
      std::vector<int> alive;
      Labeller::Hyp h = start.LabelFrame(f, &alive);
      if (h.point.empty()) continue;
      if (h.cost < best.cost) best = std::move(h), best_alive = alive, best_frame = f;
    }
  }
  if (best_frame < 0 || best.placed < 4)
    return Status::Error("fewer than 4 of the marker set's " + std::to_string(model.size()) +
                         " markers found in the take (best start: " + std::to_string(std::max(0, best.placed)) + ")");
  if (2 * best.placed < model.size())
    return Status::Error("only " + std::to_string(best.placed) + " of the marker set's " +
                         std::to_string(model.size()) + " markers found at the best start frame (" +
                         std::to_string(in.first_frame + best_frame) + "); half are needed");
  // The subject's size against the model's: the median ratio of the rigid distances at the start.
  std::vector<double> ratio;
  for (int a = 0; a < model.size(); ++a)
    for (int b = a + 1; b < model.size(); ++b)
      if (best.point[a] >= 0 && best.point[b] >= 0 && model.pair(a, b).rigid && model.pair(a, b).mean > 0.03f)
        ratio.push_back((in.position(best_frame, cut[best_alive[best.point[a]]].column) -
                         in.position(best_frame, cut[best_alive[best.point[b]]].column))
                            .norm() /
                        model.pair(a, b).mean);
  double scale = 1;
  if (ratio.size() >= 3) {
    std::nth_element(ratio.begin(), ratio.begin() + ratio.size() / 2, ratio.end());
    scale = std::clamp(ratio[ratio.size() / 2], 0.7, 1.4);
  }
  out->scale = scale;
  const LabelModel grow_model = Scaled(model, scale);
  Labeller lab(in, grow_model, o, cut);
  for (int l = 0; l < model.size(); ++l)
    if (best.point[l] >= 0) lab.Assign(best_alive[best.point[l]], l, 0.0f);
  out->start_frame = best_frame;
  out->start_labels = best.placed;
  out->start_cost = best.cost;
  lab.GrowAll();
  for (int iter = 0; iter < 3; ++iter) {
    const int s = lab.VerifySplit();
    out->verify_splits += s;
    if (s == 0) break;
    lab.GrowAll();
  }
  out->tracklets = lab.tracklets();
  return Status::Ok();
}

// The model refined by the subject's own distances from the confident tracklets.
LabelModel Relearn(const MarkerTrajectories& in, const LabelModel& model, const std::vector<Tracklet>& tracklets) {
  MarkerTrajectories labelled;
  labelled.Resize(in.num_frames, model.size());
  labelled.frame_rate = in.frame_rate;
  labelled.labels = model.labels;
  for (const Tracklet& t : tracklets) {
    if (t.label < 0 || t.cost > 0.5 || t.length() < 10) continue;
    for (int f = t.first; f <= t.last; ++f) {
      const size_t k = labelled.Index(f, t.label);
      labelled.positions[k] = in.position(f, t.column);
      labelled.states[k] = SampleState::kMeasured;
    }
  }
  LabelModel learnt;
  LearnModelOptions lo;
  if (!LearnLabelModel(labelled, lo, &learnt).ok()) return model;
  LabelModel merged = model;
  for (int a = 0; a < model.size(); ++a)
    for (int b = 0; b < model.size(); ++b) {
      if (a == b) continue;
      const int la = learnt.Find(model.labels[a]), lb = learnt.Find(model.labels[b]);
      if (la < 0 || lb < 0) continue;
      const LabelPairModel& p = learnt.pair(la, lb);
      if (p.hi > 1e8f) continue;  // not seen together often enough
      merged.pair(a, b) = p;
    }
  if (learnt.chiral.size() >= 10) {
    merged.chiral.clear();
    for (const ChiralQuad& q : learnt.chiral)
      merged.chiral.push_back({model.Find(learnt.labels[q.a]), model.Find(learnt.labels[q.b]),
                               model.Find(learnt.labels[q.c]), model.Find(learnt.labels[q.d]), q.sign});
  }
  return merged;
}

// The labelled markers, the per-sample labels and confidences, the counts.
void WriteResult(const MarkerTrajectories& in, const LabelModel& model, const PassResult& pass, int samples, int jumps,
                 LabelTrackletsResult* result, LabelTrackletsSummary* summary) {
  LabelTrackletsResult& res = *result;
  LabelTrackletsSummary& sum = *summary;
  const int nf = in.num_frames, nc = in.num_markers(), n = model.size();
  res.sample_label.assign(static_cast<size_t>(nf) * nc, -1);
  res.sample_confidence.assign(static_cast<size_t>(nf) * nc, 0.0f);
  sum.frames = nf;
  sum.columns_in = nc;
  sum.tracklets = static_cast<int>(pass.tracklets.size());
  sum.samples_in = samples;
  sum.jump_splits = jumps;
  sum.verify_splits = pass.verify_splits;
  sum.start_frame = pass.start_frame;
  sum.start_labels = pass.start_labels;
  sum.start_cost = pass.start_cost;
  sum.samples_per_label.assign(n, 0);
  // Leftover tracklets packed first-fit into `*N` columns.
  std::vector<const Tracklet*> leftovers;
  for (const Tracklet& t : pass.tracklets) {
    if (t.label < 0) {
      leftovers.push_back(&t);
      continue;
    }
    ++sum.tracklets_labelled;
    const float conf = static_cast<float>(1.0 / (1.0 + t.cost));
    for (int f = t.first; f <= t.last; ++f) {
      res.sample_label[in.Index(f, t.column)] = t.label;
      res.sample_confidence[in.Index(f, t.column)] = conf;
    }
    sum.samples_per_label[t.label] += t.length();
    sum.samples_labelled += t.length();
  }
  std::sort(leftovers.begin(), leftovers.end(),
            [](const Tracklet* a, const Tracklet* b) { return a->first < b->first; });
  std::vector<int> column_end;  // per leftover column: its last frame
  std::vector<int> leftover_column(leftovers.size());
  for (size_t i = 0; i < leftovers.size(); ++i) {
    int c = -1;
    for (size_t k = 0; k < column_end.size(); ++k)
      if (column_end[k] < leftovers[i]->first) {
        c = static_cast<int>(k);
        break;
      }
    if (c < 0) {
      c = static_cast<int>(column_end.size());
      column_end.push_back(0);
    }
    column_end[c] = leftovers[i]->last;
    leftover_column[i] = c;
  }
  sum.leftover_columns = static_cast<int>(column_end.size());
  MarkerTrajectories& out = res.markers;
  out.Resize(nf, n + sum.leftover_columns);
  out.frame_rate = in.frame_rate;
  out.first_frame = in.first_frame;
  out.source_units = in.source_units;
  out.source_up_axis = in.source_up_axis;
  for (int l = 0; l < n; ++l) out.labels[l] = model.labels[l];
  for (int c = 0; c < sum.leftover_columns; ++c) out.labels[n + c] = "*" + std::to_string(c);
  auto copy = [&](const Tracklet& t, int column) {
    for (int f = t.first; f <= t.last; ++f) {
      const size_t k = out.Index(f, column);
      out.positions[k] = in.position(f, t.column);
      out.states[k] = in.state(f, t.column);
    }
  };
  for (const Tracklet& t : pass.tracklets)
    if (t.label >= 0) copy(t, t.label);
  for (size_t i = 0; i < leftovers.size(); ++i) copy(*leftovers[i], n + leftover_column[i]);
}

// The identity decisions: pieces of one column with different labels (a tail
// exchange repaired, or a column holding several markers), labels changed by relearning.
void AuditDecisions(const LabelModel& model, const PassResult& pass, const std::vector<Tracklet>& first_labels,
                    LabelTrackletsSummary* summary) {
  LabelTrackletsSummary& sum = *summary;
  std::vector<const Tracklet*> by_column;
  for (const Tracklet& t : pass.tracklets) by_column.push_back(&t);
  std::sort(by_column.begin(), by_column.end(), [](const Tracklet* a, const Tracklet* b) {
    return a->column != b->column ? a->column < b->column : a->first < b->first;
  });
  for (size_t i = 1; i < by_column.size(); ++i) {
    const Tracklet &a = *by_column[i - 1], &b = *by_column[i];
    if (a.column != b.column || a.label == b.label) continue;
    LabelDecision d;
    d.what = b.first == a.last + 1 ? "swap repaired" : "tracklet split";
    d.label = b.label >= 0 ? model.labels[b.label] : "";
    d.column = b.column;
    d.first_frame = b.first;
    d.last_frame = b.last;
    sum.decisions.push_back(d);
  }
  for (const Tracklet& t : pass.tracklets) {
    if (t.label < 0) continue;
    for (const Tracklet& u : first_labels)
      if (u.column == t.column && u.first <= t.first && u.last >= t.first && u.label != t.label) {
        sum.decisions.push_back({"relabel", model.labels[t.label], t.column, t.first, t.last});
        break;
      }
  }
}

}  // namespace

Status LabelTracklets(const MarkerTrajectories& in, const LabelModel& model, const LabelTrackletsOptions& o,
                      LabelTrackletsResult* result, LabelTrackletsSummary* summary, const LabelProgress& progress) {
  std::string why;
  if (!o.IsValid(&why)) return Status::Error("label: " + why);
  MOCAP_RETURN_IF_ERROR(model.Validate());
  if (!(in.frame_rate > 0)) return Status::Error("the frame rate is not positive");
  int samples = 0;
  for (int f = 0; f < in.num_frames; ++f)
    for (int c = 0; c < in.num_markers(); ++c) {
      if (!in.valid(f, c)) continue;
      if (!in.position(f, c).allFinite())
        return Status::Error("frame " + std::to_string(in.first_frame + f) + ", column '" + in.labels[c] +
                             "': coordinate is not finite");
      ++samples;
    }
  if (samples == 0) return Status::Error("no points at all");

  int jumps = 0;
  const std::vector<Tracklet> cut = CutTracklets(in, o.jump_m, &jumps);
  PassResult pass;
  if (progress) progress(1, 1 + o.relearn_passes);
  MOCAP_RETURN_IF_ERROR(RunPass(in, model, o, cut, &pass));
  LabelModel current = model;
  std::vector<Tracklet> first_labels = pass.tracklets;
  for (int r = 0; r < o.relearn_passes; ++r) {
    if (progress) progress(2 + r, 1 + o.relearn_passes);
    current = Relearn(in, current, pass.tracklets);
    PassResult again;
    if (!RunPass(in, current, o, cut, &again).ok()) break;
    pass = std::move(again);
  }

  LabelTrackletsResult res;
  LabelTrackletsSummary sum;
  WriteResult(in, model, pass, samples, jumps, &res, &sum);
  AuditDecisions(model, pass, first_labels, &sum);
  res.learnt = current;
  *result = std::move(res);
  if (summary) *summary = std::move(sum);
  return Status::Ok();
}

}  // namespace mocap
