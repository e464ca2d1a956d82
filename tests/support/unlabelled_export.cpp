#include "tests/support/unlabelled_export.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <string>

namespace mocap::testing {
namespace {

struct Builder {
  int frames = 0;
  std::vector<int> free_from;  // per column: first frame from which it is free

  int NewColumn() {
    free_from.push_back(0);
    return static_cast<int>(free_from.size()) - 1;
  }
  // A column free at frame f (its last tracklet ended before f - 1) or a new one.
  int ColumnFor(int f, bool reuse, std::mt19937_64& rng) {
    if (reuse) {
      std::vector<int> free;
      for (int c = 0; c < static_cast<int>(free_from.size()); ++c)
        if (free_from[c] + 1 < f) free.push_back(c);
      if (!free.empty()) return free[std::uniform_int_distribution<size_t>(0, free.size() - 1)(rng)];
    }
    return NewColumn();
  }
};

}  // namespace

UnlabelledExport MakeUnlabelledExport(const MarkerTrajectories& in, const UnlabelledExportOptions& o) {
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> uni(0, 1);
  const int nf = in.num_frames, nm = in.num_markers();
  const double dt = 1.0 / in.frame_rate;
  Builder b;
  b.frames = nf;
  UnlabelledExport out;
  // col[m][f]: the column marker m's sample of frame f goes to, -1 none.
  std::vector<std::vector<int>> col(nm, std::vector<int>(nf, -1));
  // Per-frame hazards.
  const double p_end = dt / o.mean_tracklet_s, p_gap = o.gap_rate * dt;
  for (int m = 0; m < nm; ++m) {
    int c = -1;
    for (int f = 0; f < nf; ++f) {
      if (!in.valid(f, m)) {
        if (c >= 0) b.free_from[c] = f;
        c = -1;
        continue;
      }
      if (c >= 0 && uni(rng) < p_gap) {  // occlusion
        const int len = std::uniform_int_distribution<int>(o.min_gap_frames, o.max_gap_frames)(rng);
        ++out.gaps;
        const bool join = uni(rng) < o.join_fraction;
        const int resume = f + len;
        b.free_from[c] = join ? resume + 1 : f;
        f = resume - 1;
        if (!join) c = -1;
        continue;
      }
      if (c >= 0 && uni(rng) < p_end) {  // the tracklet ends; the next starts now
        b.free_from[c] = f;
        c = -1;
      }
      if (c < 0) c = b.ColumnFor(f, uni(rng) < o.reuse_fraction, rng);
      col[m][f] = c;
      b.free_from[c] = f + 1;
    }
  }
  // Tail exchanges between markers within exchange_max_distance_m.
  const double p_exchange = o.exchange_rate * dt;
  for (int f = 1; f < nf; ++f) {
    if (uni(rng) >= p_exchange) continue;
    std::vector<std::pair<int, int>> near;
    for (int a = 0; a < nm; ++a)
      for (int c2 = a + 1; c2 < nm; ++c2)
        if (col[a][f] >= 0 && col[c2][f] >= 0 && col[a][f - 1] == col[a][f] && col[c2][f - 1] == col[c2][f] &&
            (in.position(f, a) - in.position(f, c2)).norm() < o.exchange_max_distance_m)
          near.push_back({a, c2});
    if (near.empty()) continue;
    const auto [a, c2] = near[std::uniform_int_distribution<size_t>(0, near.size() - 1)(rng)];
    const int ca = col[a][f], cb = col[c2][f];
    // Both tails change columns while both last; then the longer one keeps the
    // other column while that column is free.
    auto occupied = [&](int c, int g) {
      for (int m = 0; m < nm; ++m)
        if (col[m][g] == c) return true;
      return false;
    };
    int g = f;
    for (; g < nf && col[a][g] == ca && col[c2][g] == cb; ++g) std::swap(col[a][g], col[c2][g]);
    for (; g < nf && col[a][g] == ca && !occupied(cb, g); ++g) col[a][g] = cb;
    for (; g < nf && col[c2][g] == cb && !occupied(ca, g); ++g) col[c2][g] = ca;
    ++out.tail_exchanges;
  }
  // Ghosts: each its own column.
  struct Ghost {
    int column, first, last, marker;  // marker >= 0: a reflection of it
    Eigen::Vector3d offset;
  };
  std::vector<Ghost> ghosts;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo;
  for (int f = 0; f < nf; ++f)
    for (int m = 0; m < nm; ++m)
      if (in.valid(f, m)) lo = lo.cwiseMin(in.position(f, m)), hi = hi.cwiseMax(in.position(f, m));
  const double p_ghost = o.ghost_rate * dt;
  for (int f = 0; f < nf && nm > 0; ++f) {
    if (uni(rng) >= p_ghost) continue;
    Ghost g;
    g.first = f;
    if (uni(rng) < o.floor_fraction) {
      g.marker = -1;
      g.last = std::min(nf - 1, f + static_cast<int>(uni(rng) * o.floor_max_s * in.frame_rate));
      g.offset = Eigen::Vector3d(lo.x() - 0.3 + uni(rng) * (hi.x() - lo.x() + 0.6), 0.002 * uni(rng),
                                 lo.z() - 0.3 + uni(rng) * (hi.z() - lo.z() + 0.6));
    } else {
      g.marker = std::uniform_int_distribution<int>(0, nm - 1)(rng);
      g.last = std::min(nf - 1, f + static_cast<int>(uni(rng) * o.reflection_max_s * in.frame_rate));
      Eigen::Vector3d dir;
      do {
        dir = Eigen::Vector3d(uni(rng) * 2 - 1, uni(rng) * 2 - 1, uni(rng) * 2 - 1);
      } while (dir.norm() > 1 || dir.norm() < 0.1);
      g.offset = dir.normalized() * (o.reflection_min_m + uni(rng) * (o.reflection_max_m - o.reflection_min_m));
    }
    g.column = b.NewColumn();
    ghosts.push_back(g);
  }
  out.ghosts = static_cast<int>(ghosts.size());
  // Shuffled columns named *N.
  const int nc = static_cast<int>(b.free_from.size());
  std::vector<int> order(nc);
  std::iota(order.begin(), order.end(), 0);
  std::shuffle(order.begin(), order.end(), rng);
  MarkerTrajectories& mt = out.markers;
  mt.Resize(nf, nc);
  mt.frame_rate = in.frame_rate;
  mt.first_frame = in.first_frame;
  mt.source_units = in.source_units;
  mt.source_up_axis = in.source_up_axis;
  for (int c = 0; c < nc; ++c) mt.labels[order[c]] = "*" + std::to_string(order[c]);
  out.truth.assign(static_cast<size_t>(nf) * nc, -1);
  std::normal_distribution<double> noise(0, 0.0005);
  for (int m = 0; m < nm; ++m)
    for (int f = 0; f < nf; ++f) {
      if (col[m][f] < 0) continue;
      const size_t k = mt.Index(f, order[col[m][f]]);
      mt.positions[k] = in.position(f, m);
      mt.states[k] = SampleState::kMeasured;
      out.truth[k] = m;
    }
  for (const Ghost& g : ghosts)
    for (int f = g.first; f <= g.last; ++f) {
      if (g.marker >= 0 && !in.valid(f, g.marker)) continue;
      const size_t k = mt.Index(f, order[g.column]);
      const Eigen::Vector3d base = g.marker >= 0 ? in.position(f, g.marker) : Eigen::Vector3d::Zero();
      mt.positions[k] = base + g.offset + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
      mt.states[k] = SampleState::kMeasured;
    }
  return out;
}

MarkerTrajectories FrameRange(const MarkerTrajectories& m, int from, int to) {
  MarkerTrajectories o;
  o.Resize(to - from, m.num_markers());
  o.frame_rate = m.frame_rate;
  o.labels = m.labels;
  for (int f = from; f < to; ++f)
    for (int c = 0; c < m.num_markers(); ++c) {
      o.positions[o.Index(f - from, c)] = m.position(f, c);
      o.states[o.Index(f - from, c)] = m.state(f, c);
    }
  return o;
}

}  // namespace mocap::testing
