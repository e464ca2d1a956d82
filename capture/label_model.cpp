// LabelModel (capture/label_tracklets.h): from a marker set on a skeleton,
// learnt from a labelled take, and its JSON form.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <random>

#include "capture/label_tracklets.h"
#include "data/kinematics.h"

namespace mocap {
namespace {

using nlohmann::json;

// Left/right counterpart by name: LFWT/RFWT, L_IAS/R_IAS, ASISl/ASISr, Left*/Right*.
std::vector<int> MirrorByName(const std::vector<std::string>& labels, const LabelModel& model) {
  std::vector<int> mirror(labels.size(), -1);
  for (size_t i = 0; i < labels.size(); ++i) {
    const std::string k = LabelKey(labels[i]);
    std::vector<std::string> tries;
    auto swap_lr = [](char c) { return c == 'l' ? 'r' : 'l'; };
    if (k.rfind("left", 0) == 0) tries.push_back("right" + k.substr(4));
    if (k.rfind("right", 0) == 0) tries.push_back("left" + k.substr(5));
    if (k.size() > 1 && (k[0] == 'l' || k[0] == 'r')) tries.push_back(std::string(1, swap_lr(k[0])) + k.substr(1));
    if (k.size() > 1 && (k.back() == 'l' || k.back() == 'r'))
      tries.push_back(k.substr(0, k.size() - 1) + std::string(1, swap_lr(k.back())));
    for (const std::string& t : tries) {
      const int j = model.Find(t);
      if (j >= 0 && j != static_cast<int>(i)) {
        mirror[i] = j;
        break;
      }
    }
  }
  // Keep only mutual pairs.
  for (size_t i = 0; i < mirror.size(); ++i)
    if (mirror[i] >= 0 && mirror[mirror[i]] != static_cast<int>(i)) mirror[i] = -1;
  return mirror;
}

double SignedVolume(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                    const Eigen::Vector3d& d) {
  return (b - a).dot((c - a).cross(d - a));
}

// |volume| / (mean edge)^3: how far from coplanar a quadruple is, scale-free.
double NormalisedVolume(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                        const Eigen::Vector3d& d) {
  const double e =
      ((a - b).norm() + (a - c).norm() + (a - d).norm() + (b - c).norm() + (b - d).norm() + (c - d).norm()) / 6;
  return e > 1e-9 ? std::abs(SignedVolume(a, b, c, d)) / (e * e * e) : 0.0;
}

// Path between two joints of a tree: the joints whose origins a marker pivots
// about going from joint a to joint b (every joint on the path but the common ancestor).
std::vector<int> PivotJoints(const Skeleton& s, int a, int b) {
  std::vector<int> up_a, up_b;
  for (int j = a; j >= 0; j = s.joints[j].parent) up_a.push_back(j);
  for (int j = b; j >= 0; j = s.joints[j].parent) up_b.push_back(j);
  int lca = -1;
  for (int j : up_a)
    if (std::find(up_b.begin(), up_b.end(), j) != up_b.end()) {
      lca = j;
      break;
    }
  std::vector<int> path;
  for (int j : up_a) {
    if (j == lca) break;
    path.push_back(j);
  }
  std::vector<int> tail;
  for (int j : up_b) {
    if (j == lca) break;
    tail.push_back(j);
  }
  path.insert(path.end(), tail.rbegin(), tail.rend());
  return path;
}

// The trunk (the three largest segments) predicts the joint centres of the
// segments hanging from it (J0: a hip, a clavicle) and, when it sits within
// 0.2 m of J0, the next one (J1: a shoulder, moving a few cm with the clavicle).
void AddAnchors(const Skeleton& s, const std::vector<Rigid3d>& world, const std::vector<int>& joint, LabelModel* m) {
  std::vector<int> size(s.num_joints(), 0);
  for (int j : joint) ++size[j];
  std::vector<int> by_size(s.num_joints());
  for (int j = 0; j < s.num_joints(); ++j) by_size[j] = j;
  std::stable_sort(by_size.begin(), by_size.end(), [&](int a, int b) { return size[a] > size[b]; });
  std::vector<char> trunk(s.num_joints(), 0);
  for (int i = 0; i < 3 && i < s.num_joints(); ++i) trunk[by_size[i]] = size[by_size[i]] > 0;
  std::vector<int> anchor_of(s.num_joints(), -1);
  auto anchor = [&](int j) {
    if (anchor_of[j] < 0) {
      anchor_of[j] = static_cast<int>(m->anchor_rest.size());
      m->anchor_rest.push_back(world[j].translation);
    }
    return anchor_of[j];
  };
  for (int l = 0; l < m->size(); ++l) {
    if (trunk[joint[l]]) continue;
    std::vector<int> up;  // joint[l] ... the child of a trunk joint
    int j = joint[l];
    while (j >= 0 && !trunk[j]) {
      up.push_back(j);
      j = s.joints[j].parent;
    }
    if (j < 0) continue;  // not hanging from the trunk
    std::vector<std::pair<int, double>> pivots = {{up.back(), 0.03}};
    if (up.size() >= 2) {
      const double reach = (world[up[up.size() - 2]].translation - world[up.back()].translation).norm();
      if (reach <= 0.2) pivots.push_back({up[up.size() - 2], 0.02 + 0.35 * reach});
    }
    for (const auto& [pj, tol] : pivots) {
      LabelModel::Anchor a;
      a.label = l;
      a.joint = anchor(pj);
      const Eigen::Vector3d& c = world[pj].translation;
      const double r = (m->rest[l] - c).norm();
      a.mean = static_cast<float>(r);
      if (joint[l] == pj) {
        a.exact = true;
        a.tol = static_cast<float>(tol + 0.12 * r);
      } else {
        // Through the joints from pj down to the marker's segment.
        double chain = 0;
        Eigen::Vector3d from = c;
        std::vector<int> down;
        for (int k = joint[l]; k != pj; k = s.joints[k].parent) down.push_back(k);
        for (auto it = down.rbegin(); it != down.rend(); ++it) {
          chain += (world[*it].translation - from).norm();
          from = world[*it].translation;
        }
        chain += (m->rest[l] - from).norm();
        a.hi = static_cast<float>(1.2 * chain + tol);
        a.lo = 0;
        if (down.size() == 1) {
          const Eigen::Vector3d& k = world[down[0]].translation;
          a.lo = static_cast<float>(std::max(0.0, 0.8 * std::abs((k - c).norm() - (m->rest[l] - k).norm()) - tol));
        }
        a.tol = static_cast<float>(tol);
      }
      m->anchors.push_back(a);
    }
  }
}

}  // namespace

int LabelModel::Find(const std::string& label) const {
  const std::string key = LabelKey(label);
  for (int i = 0; i < size(); ++i)
    if (LabelKey(labels[i]) == key) return i;
  return -1;
}

Status LabelModel::Validate() const {
  const size_t n = labels.size();
  if (n < 4) return Status::Error("the marker set has " + std::to_string(n) + " markers; the labeller needs 4");
  if (cluster.size() != n || mirror.size() != n || pairs.size() != n * n)
    return Status::Error("the label model's tables do not match its " + std::to_string(n) + " labels");
  if (!rest.empty() && rest.size() != n)
    return Status::Error("the label model's rest positions do not match its labels");
  for (int c : cluster)
    if (c < 0 || c >= static_cast<int>(clusters.size())) return Status::Error("a label's cluster is out of range");
  for (int m : mirror)
    if (m < -1 || m >= static_cast<int>(n)) return Status::Error("a label's mirror is out of range");
  for (size_t i = 0; i < n; ++i)
    for (size_t j = i + 1; j < n; ++j)
      if (Find(labels[i]) != static_cast<int>(i)) return Status::Error("label '" + labels[i] + "' appears twice");
  for (const LabelPairModel& p : pairs)
    if (!std::isfinite(p.mean) || !std::isfinite(p.lo) || !(p.tol >= 0) || !(p.hi >= p.lo) || (p.rigid && !(p.tol > 0)))
      return Status::Error("a pair of the label model has invalid distances");
  for (const ChiralQuad& q : chiral)
    for (int k : {q.a, q.b, q.c, q.d})
      if (k < 0 || k >= static_cast<int>(n)) return Status::Error("a chirality quadruple is out of range");
  return Status::Ok();
}

Status LabelModelFromMarkerSet(const MarkerSet& set, const Skeleton& skeleton, LabelModel* model, double rigid_tol_m,
                               double rigid_tol_fraction) {
  LabelModel m;
  m.name = set.name;
  std::vector<Rigid3d> world;
  RestPose(skeleton, &world);
  std::vector<Eigen::Vector3d> rest;
  std::vector<int> joint;
  for (const MarkerDef& d : set.markers) {
    const int j = skeleton.FindJoint(d.segment);
    if (j < 0) return Status::Error("marker '" + d.name + "': segment '" + d.segment + "' is not in the skeleton");
    m.labels.push_back(d.name);
    joint.push_back(j);
    rest.push_back(world[j] * d.offset);
    auto it = std::find(m.clusters.begin(), m.clusters.end(), d.segment);
    if (it == m.clusters.end()) {
      m.clusters.push_back(d.segment);
      it = m.clusters.end() - 1;
    }
    m.cluster.push_back(static_cast<int>(it - m.clusters.begin()));
  }
  const int n = m.size();
  m.pairs.assign(static_cast<size_t>(n) * n, LabelPairModel());
  for (int a = 0; a < n; ++a)
    for (int b = 0; b < n; ++b) {
      if (a == b) continue;
      LabelPairModel& p = m.pair(a, b);
      const double d = (rest[a] - rest[b]).norm();
      p.mean = static_cast<float>(d);
      if (joint[a] == joint[b]) {
        p.rigid = true;
        p.tol = static_cast<float>(rigid_tol_m + rigid_tol_fraction * d);
        p.lo = std::max(0.0f, p.mean - 3 * p.tol);
        p.hi = p.mean + 3 * p.tol;
        continue;
      }
      // Through the pivots: d <= chain length; with one pivot J, d >= ||a - J| - |b - J||.
      const std::vector<int> pivots = PivotJoints(skeleton, joint[a], joint[b]);
      double chain = 0;
      Eigen::Vector3d from = rest[a];
      for (int j : pivots) {
        chain += (world[j].translation - from).norm();
        from = world[j].translation;
      }
      chain += (rest[b] - from).norm();
      p.hi = static_cast<float>(1.25 * chain + 0.03);
      p.lo = 0.005f;
      if (pivots.size() == 1) {
        const Eigen::Vector3d& c = world[pivots[0]].translation;
        p.lo = static_cast<float>(std::max(0.005, 0.8 * std::abs((rest[a] - c).norm() - (rest[b] - c).norm()) - 0.02));
      }
      p.tol = static_cast<float>(std::max(0.03, 0.25 * (p.hi - p.lo)));
    }
  // Chirality inside each segment (rigid, so its sign never changes).
  for (int a = 0; a < n; ++a)
    for (int b = a + 1; b < n; ++b)
      for (int c = b + 1; c < n; ++c)
        for (int d = c + 1; d < n; ++d) {
          if (joint[a] != joint[b] || joint[a] != joint[c] || joint[a] != joint[d]) continue;
          if (NormalisedVolume(rest[a], rest[b], rest[c], rest[d]) < 0.05) continue;
          m.chiral.push_back({a, b, c, d, SignedVolume(rest[a], rest[b], rest[c], rest[d]) > 0 ? 1 : -1});
        }
  // And a limb end (3+ markers on a segment outside the trunk: a foot) with a
  // marker of its parent segment when that segment has 2+ markers (the shank's
  // ankle and shin): the joint between them does not turn that far. A parent
  // with a single marker (a forearm) may turn about it, so it gives no sign.
  std::vector<int> count(skeleton.num_joints(), 0);
  for (int j : joint) ++count[j];
  std::vector<int> big(skeleton.num_joints());
  for (int j = 0; j < skeleton.num_joints(); ++j) big[j] = j;
  std::stable_sort(big.begin(), big.end(), [&](int x, int y) { return count[x] > count[y]; });
  auto in_trunk = [&](int j) { return j == big[0] || j == big[1] || j == big[2]; };
  for (int a = 0; a < n; ++a)
    for (int b = a + 1; b < n; ++b)
      for (int c = b + 1; c < n; ++c) {
        const int seg = joint[a];
        if (joint[b] != seg || joint[c] != seg || count[seg] < 3 || in_trunk(seg)) continue;
        const int parent = skeleton.joints[seg].parent;
        for (int d = 0; d < n; ++d) {
          if (parent < 0 || joint[d] != parent || count[parent] < 2) continue;
          if (NormalisedVolume(rest[a], rest[b], rest[c], rest[d]) < 0.1) continue;
          m.chiral.push_back({a, b, c, d, SignedVolume(rest[a], rest[b], rest[c], rest[d]) > 0 ? 1 : -1});
        }
      }
  m.mirror = MirrorByName(m.labels, m);
  m.rest = rest;
  AddAnchors(skeleton, world, joint, &m);
  MOCAP_RETURN_IF_ERROR(m.Validate());
  *model = std::move(m);
  return Status::Ok();
}

bool LearnModelOptions::IsValid(std::string* error) const {
  auto fail = [&](const char* what) {
    if (error) *error = what;
    return false;
  };
  if (min_samples < 2) return fail("min_samples must be >= 2");
  if (!(rigid_std_m > 0)) return fail("rigid_std_m must be > 0");
  if (!(rigid_tol_sigma > 0) || !(tol_floor_m > 0)) return fail("rigid tolerances must be > 0");
  if (!(range_margin >= 0)) return fail("range_margin must be >= 0");
  if (max_chiral < 0) return fail("max_chiral must be >= 0");
  return true;
}

Status LearnLabelModel(const MarkerTrajectories& in, const LearnModelOptions& o, LabelModel* model,
                       const std::vector<char>* use) {
  std::string why;
  if (!o.IsValid(&why)) return Status::Error("learning the marker set: " + why);
  const int nf = in.num_frames, nc = in.num_markers();
  auto ok = [&](int f, int c) {
    const size_t k = in.Index(f, c);
    return in.states[k] != SampleState::kMissing && (!use || use->empty() || (*use)[k]);
  };
  LabelModel m;
  m.name = "learnt";
  std::vector<int> column;
  for (int c = 0; c < nc; ++c) {
    int count = 0;
    for (int f = 0; f < nf; ++f) count += ok(f, c);
    if (count >= o.min_samples && m.Find(in.labels[c]) < 0) {
      m.labels.push_back(in.labels[c]);
      column.push_back(c);
    }
  }
  const int n = m.size();
  if (n < 4)
    return Status::Error("fewer than 4 labelled markers with " + std::to_string(o.min_samples) + " samples (" +
                         std::to_string(n) + ")");
  // Frames sampled: at most 1500, evenly.
  std::vector<int> frames;
  const int stride = std::max(1, nf / 1500);
  for (int f = 0; f < nf; f += stride) frames.push_back(f);
  m.pairs.assign(static_cast<size_t>(n) * n, LabelPairModel());
  std::vector<double> d;
  for (int a = 0; a < n; ++a)
    for (int b = a + 1; b < n; ++b) {
      d.clear();
      for (int f : frames)
        if (ok(f, column[a]) && ok(f, column[b]))
          d.push_back((in.position(f, column[a]) - in.position(f, column[b])).norm());
      LabelPairModel p;
      if (static_cast<int>(d.size()) < o.min_samples) {
        p.mean = 1;
        p.lo = 0;
        p.hi = 1e9f;
        p.tol = 1;
      } else {
        double sum = 0, sum2 = 0;
        for (double x : d) sum += x, sum2 += x * x;
        const double mean = sum / d.size(), sd = std::sqrt(std::max(0.0, sum2 / d.size() - mean * mean));
        std::sort(d.begin(), d.end());
        const double q_lo = d[d.size() / 200], q_hi = d[d.size() - 1 - d.size() / 200];
        p.mean = static_cast<float>(mean);
        if (sd < o.rigid_std_m) {
          p.rigid = true;
          p.tol = static_cast<float>(o.tol_floor_m + o.rigid_tol_sigma * sd);
          p.lo = std::max(0.0f, p.mean - 3 * p.tol);
          p.hi = p.mean + 3 * p.tol;
        } else {
          const double margin = o.range_margin * mean + 0.03;
          p.lo = static_cast<float>(std::max(0.0, q_lo - margin));
          p.hi = static_cast<float>(q_hi + margin);
          p.tol = static_cast<float>(std::max(0.03, 0.25 * (p.hi - p.lo)));
        }
      }
      m.pair(a, b) = p;
      m.pair(b, a) = p;
    }
  // Clusters: greedy cliques of rigid pairs, the most connected label first.
  std::vector<int> order(n), degree(n, 0);
  for (int a = 0; a < n; ++a)
    for (int b = 0; b < n; ++b) degree[a] += a != b && m.pair(a, b).rigid;
  for (int a = 0; a < n; ++a) order[a] = a;
  std::stable_sort(order.begin(), order.end(), [&](int x, int y) { return degree[x] > degree[y]; });
  m.cluster.assign(n, -1);
  for (int seed : order) {
    if (m.cluster[seed] >= 0) continue;
    const int id = static_cast<int>(m.clusters.size());
    m.clusters.push_back(m.labels[seed]);
    std::vector<int> members = {seed};
    m.cluster[seed] = id;
    for (int b : order) {
      if (m.cluster[b] >= 0) continue;
      bool all = true;
      for (int a : members) all = all && m.pair(a, b).rigid;
      if (all) {
        members.push_back(b);
        m.cluster[b] = id;
      }
    }
  }
  // Chirality: quadruples (random, fixed seed) whose signed volume keeps its
  // sign in 99.5 % of the frames and stays well away from coplanar.
  std::mt19937_64 rng(7);
  std::uniform_int_distribution<int> pick(0, n - 1);
  std::vector<int> quad_frames;
  for (int f = 0; f < nf; f += std::max(1, nf / 300)) quad_frames.push_back(f);
  for (int tries = 0; tries < 6000 && static_cast<int>(m.chiral.size()) < o.max_chiral; ++tries) {
    int q[4] = {pick(rng), pick(rng), pick(rng), pick(rng)};
    if (q[0] == q[1] || q[0] == q[2] || q[0] == q[3] || q[1] == q[2] || q[1] == q[3] || q[2] == q[3]) continue;
    int pos = 0, neg = 0;
    std::vector<double> vol;
    for (int f : quad_frames) {
      bool all = true;
      for (int k : q) all = all && ok(f, column[k]);
      if (!all) continue;
      const Eigen::Vector3d &a = in.position(f, column[q[0]]), &b = in.position(f, column[q[1]]),
                            &c = in.position(f, column[q[2]]), &e = in.position(f, column[q[3]]);
      (SignedVolume(a, b, c, e) > 0 ? pos : neg) += 1;
      vol.push_back(NormalisedVolume(a, b, c, e));
    }
    const int total = pos + neg;
    if (total < std::min(o.min_samples, static_cast<int>(quad_frames.size()) / 2)) continue;
    if (std::min(pos, neg) > total / 200) continue;
    std::sort(vol.begin(), vol.end());
    if (vol[vol.size() / 20] < 0.08) continue;  // the 5 % quantile still clearly non-planar
    m.chiral.push_back({q[0], q[1], q[2], q[3], pos > neg ? 1 : -1});
  }
  m.mirror = MirrorByName(m.labels, m);
  MOCAP_RETURN_IF_ERROR(m.Validate());
  *model = std::move(m);
  return Status::Ok();
}

std::string SerializeLabelModelJson(const LabelModel& m) {
  json j;
  j["format"] = "mocap-markerset";
  j["version"] = 1;
  j["name"] = m.name;
  j["doc"] =
      "A marker set learnt by mocap label: markers with their rigid cluster as segment; label_model holds the "
      "pairwise distances (m) and chirality the labeller uses. Read back with mocap label --markerset.";
  j["markers"] = json::array();
  for (int i = 0; i < m.size(); ++i)
    j["markers"].push_back({{"name", m.labels[i]}, {"segment", m.clusters[m.cluster[i]]}});
  json pairs = json::array();
  for (int a = 0; a < m.size(); ++a)
    for (int b = a + 1; b < m.size(); ++b) {
      const LabelPairModel& p = m.pair(a, b);
      if (p.hi > 1e8f) continue;  // never seen together
      pairs.push_back({m.labels[a], m.labels[b], p.mean, p.tol, p.lo, p.hi, p.rigid ? 1 : 0});
    }
  json chiral = json::array();
  for (const ChiralQuad& q : m.chiral)
    chiral.push_back({m.labels[q.a], m.labels[q.b], m.labels[q.c], m.labels[q.d], q.sign});
  json mirror = json::array();
  for (int i = 0; i < m.size(); ++i)
    if (m.mirror[i] > i) mirror.push_back({m.labels[i], m.labels[m.mirror[i]]});
  j["label_model"] = {
      {"pairs_doc", "[a, b, mean, tol, lo, hi, rigid]"}, {"pairs", pairs}, {"chiral", chiral}, {"mirror", mirror}};
  return j.dump(1) + "\n";
}

bool IsLabelModelJson(const std::string& text) {
  const json j = json::parse(text, nullptr, false);
  return j.is_object() && j.contains("label_model") && j["label_model"].is_object();
}

Status ParseLabelModelJson(const std::string& name, const std::string& text, LabelModel* model) {
  const json j = json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return FileError(name, "", "not JSON");
  if (!j.contains("markers") || !j["markers"].is_array()) return FileError(name, "markers", "missing");
  if (!IsLabelModelJson(text)) return FileError(name, "label_model", "missing");
  LabelModel m;
  m.name = j.value("name", std::string("learnt"));
  for (const json& mk : j["markers"]) {
    if (!mk.is_object() || !mk.contains("name") || !mk["name"].is_string())
      return FileError(name, "markers", "a marker has no name");
    if (m.Find(mk["name"].get<std::string>()) >= 0)
      return FileError(name, "markers", "'" + mk["name"].get<std::string>() + "' appears twice");
    m.labels.push_back(mk["name"].get<std::string>());
    const std::string seg =
        mk.contains("segment") && mk["segment"].is_string() ? mk["segment"].get<std::string>() : m.labels.back();
    auto it = std::find(m.clusters.begin(), m.clusters.end(), seg);
    if (it == m.clusters.end()) {
      m.clusters.push_back(seg);
      it = m.clusters.end() - 1;
    }
    m.cluster.push_back(static_cast<int>(it - m.clusters.begin()));
  }
  const int n = m.size();
  LabelPairModel unseen;
  unseen.mean = 1, unseen.tol = 1, unseen.lo = 0, unseen.hi = 1e9f;
  m.pairs.assign(static_cast<size_t>(n) * n, unseen);
  const json& lm = j["label_model"];
  auto label = [&](const json& v) { return v.is_string() ? m.Find(v.get<std::string>()) : -1; };
  if (lm.contains("pairs") && lm["pairs"].is_array())
    for (const json& p : lm["pairs"]) {
      if (!p.is_array() || p.size() != 7)
        return FileError(name, "label_model.pairs", "an entry is not [a, b, mean, tol, lo, hi, rigid]");
      const int a = label(p[0]), b = label(p[1]);
      if (a < 0 || b < 0) return FileError(name, "label_model.pairs", "names a marker not in markers");
      for (int k = 2; k < 7; ++k)
        if (!p[k].is_number()) return FileError(name, "label_model.pairs", "a value is not a number");
      LabelPairModel q;
      q.mean = p[2].get<float>(), q.tol = p[3].get<float>(), q.lo = p[4].get<float>(), q.hi = p[5].get<float>();
      q.rigid = p[6].get<double>() != 0;
      m.pair(a, b) = q;
      m.pair(b, a) = q;
    }
  if (lm.contains("chiral") && lm["chiral"].is_array())
    for (const json& q : lm["chiral"]) {
      if (!q.is_array() || q.size() != 5 || !q[4].is_number())
        return FileError(name, "label_model.chiral", "an entry is not [a, b, c, d, sign]");
      ChiralQuad c{label(q[0]), label(q[1]), label(q[2]), label(q[3]), q[4].get<double>() > 0 ? 1 : -1};
      if (c.a < 0 || c.b < 0 || c.c < 0 || c.d < 0)
        return FileError(name, "label_model.chiral", "names a marker not in markers");
      m.chiral.push_back(c);
    }
  m.mirror = MirrorByName(m.labels, m);
  if (Status s = m.Validate(); !s.ok()) return FileError(name, "label_model", s.message());
  *model = std::move(m);
  return Status::Ok();
}

}  // namespace mocap
