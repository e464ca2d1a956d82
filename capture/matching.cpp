#include "capture/matching.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <queue>
#include <thread>

#include "capture/triangulation.h"

namespace mocap {
namespace {

constexpr double kPi = 3.14159265358979323846;

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d s;
  s << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return s;
}

// A camera off by more than this many times the RMS of the point's other
// cameras (and by more than consistency_sigmas pixel sigmas) is dropped.
constexpr double kConsistencyRatio = 3.0;

}  // namespace

bool MatchingOptions::IsValid(std::string* error) const {
  auto fail = [error](const std::string& why) {
    if (error) *error = why;
    return false;
  };
  if (!(epipolar_gate_px > 0) || !std::isfinite(epipolar_gate_px)) return fail("epipolar_gate_px must be > 0");
  if (!(reprojection_gate_px > 0) || !std::isfinite(reprojection_gate_px))
    return fail("reprojection_gate_px must be > 0");
  if (min_cameras < 2 || min_cameras > 64) return fail("min_cameras must be in 2..64");
  if (!(continuity_radius_m >= 0) || !std::isfinite(continuity_radius_m))
    return fail("continuity_radius_m must be >= 0");
  if (!(min_ray_angle_deg >= 0 && min_ray_angle_deg < 90)) return fail("min_ray_angle_deg must be in [0, 90)");
  if (!(pixel_noise_px > 0) || !std::isfinite(pixel_noise_px)) return fail("pixel_noise_px must be > 0");
  if (!(consistency_sigmas >= 0) || !std::isfinite(consistency_sigmas)) return fail("consistency_sigmas must be >= 0");
  if (refine_iterations < 0 || refine_iterations > 100) return fail("refine_iterations must be in 0..100");
  if (max_blobs_per_camera < 1) return fail("max_blobs_per_camera must be > 0");
  if (!volume.isEmpty() && !(volume.min().allFinite() && volume.max().allFinite()))
    return fail("volume must be empty or finite");
  if (threads < 1 || threads > 256) return fail("threads must be in 1..256");
  return true;
}

double CameraMatchStats::rms_px() const { return used > 0 ? std::sqrt(sum_squared_residual_px2 / used) : NAN; }

double MatchingSummary::mean_cameras_per_point() const {
  int used = 0;
  for (const CameraMatchStats& c : cameras) used += c.used;
  return points > 0 ? static_cast<double>(used) / points : 0;
}

std::string MatchingSummary::OneLine() const {
  double sum2 = 0;
  int used = 0;
  for (const CameraMatchStats& c : cameras) {
    sum2 += c.sum_squared_residual_px2;
    used += c.used;
  }
  char buf[320];
  std::snprintf(buf, sizeof buf,
                "matching: %d frames, %d points (%.2f a frame, %.2f cameras each, %d by continuity), "
                "%d of %d blobs unused, %d candidates rejected, reprojection %.3f px RMS",
                frames, points, frames > 0 ? static_cast<double>(points) / frames : 0.0, mean_cameras_per_point(),
                points_by_continuity, blobs_unused, blobs, candidates_rejected,
                used > 0 ? std::sqrt(sum2 / used) : 0.0);
  return buf;
}

void MatchingSummary::Add(const MatchingSummary& o) {
  frames += o.frames;
  points += o.points;
  points_by_continuity += o.points_by_continuity;
  seeds += o.seeds;
  candidates += o.candidates;
  candidates_rejected += o.candidates_rejected;
  blobs += o.blobs;
  blobs_unused += o.blobs_unused;
  if (cameras.size() < o.cameras.size()) cameras.resize(o.cameras.size());
  for (size_t c = 0; c < o.cameras.size(); ++c) {
    cameras[c].blobs += o.cameras[c].blobs;
    cameras[c].used += o.cameras[c].used;
    cameras[c].undistort_failed += o.cameras[c].undistort_failed;
    cameras[c].sum_squared_residual_px2 += o.cameras[c].sum_squared_residual_px2;
  }
}

void MultiViewMatcher::ClearSummary() {
  summary_ = MatchingSummary();
  summary_.cameras.assign(rig_.cameras.size(), CameraMatchStats());
}

Status MultiViewMatcher::Create(const CameraRig& rig, const MatchingOptions& options) {
  created_ = false;
  std::string why;
  if (!options.IsValid(&why)) return Status::Error("matching options: " + why);
  MOCAP_RETURN_IF_ERROR(rig.Validate());
  const int n = static_cast<int>(rig.cameras.size());
  if (n < 2 || n > 64) return Status::Error("matching: the rig has " + std::to_string(n) + " cameras (need 2..64)");
  rig_ = rig;
  options_ = options;
  cam_from_world_.resize(n);
  centre_.resize(n);
  for (int c = 0; c < n; ++c) {
    const Camera& cam = rig.cameras[c];
    cam_from_world_[c].leftCols<3>() = cam.cam_from_world.rotation.toRotationMatrix();
    cam_from_world_[c].col(3) = cam.cam_from_world.translation;
    centre_[c] = cam.center_in_world();
  }
  fundamental_.assign(static_cast<size_t>(n) * n, Eigen::Matrix3d::Zero());
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      if (i == j) continue;
      const Eigen::Matrix3d ri = cam_from_world_[i].leftCols<3>(), rj = cam_from_world_[j].leftCols<3>();
      const Eigen::Matrix3d r = rj * ri.transpose();  // j_from_i
      const Eigen::Vector3d t = cam_from_world_[j].col(3) - r * cam_from_world_[i].col(3);
      fundamental_[i * n + j] = rig.cameras[j].K.inverse().transpose() * Skew(t) * r * rig.cameras[i].K.inverse();
    }
  views_.assign(n, {});
  by_x_.assign(n, {});
  owners_.assign(n, {});
  previous_.clear();
  created_ = true;
  ClearSummary();
  return Status::Ok();
}

bool MultiViewMatcher::Project(int camera, const Eigen::Vector3d& x, Eigen::Vector2d* ideal) const {
  const Eigen::Vector3d p = cam_from_world_[camera] * x.homogeneous();
  if (!(p.z() > 1e-6)) return false;
  const Eigen::Matrix3d& k = rig_.cameras[camera].K;
  const double u = p.x() / p.z(), v = p.y() / p.z();
  *ideal = Eigen::Vector2d(k(0, 0) * u + k(0, 1) * v + k(0, 2), k(1, 1) * v + k(1, 2));
  return true;
}

void MultiViewMatcher::Gather(const Eigen::Vector3d& x, Candidate* c) const {
  const int n = static_cast<int>(rig_.cameras.size());
  const double gate = options_.reprojection_gate_px, gate2 = gate * gate;
  for (int k = 0; k < n; ++k) {
    c->view_of_camera[k] = -1;
    Eigen::Vector2d p;
    if (!Project(k, x, &p)) continue;
    const std::vector<View>& views = views_[k];
    const std::vector<int>& order = by_x_[k];
    // Binary search on the sorted x for the window [p.x - gate, p.x + gate].
    auto it = std::lower_bound(order.begin(), order.end(), p.x() - gate,
                               [&views](int v, double value) { return views[v].ideal.x() < value; });
    double best = gate2;
    for (; it != order.end() && views[*it].ideal.x() <= p.x() + gate; ++it) {
      if (used_[k][*it]) continue;
      const double d2 = (views[*it].ideal - p).squaredNorm();
      if (d2 <= best) {
        best = d2;
        c->view_of_camera[k] = *it;
      }
    }
  }
}

bool MultiViewMatcher::Solve(Candidate* c) const {
  const int n = static_cast<int>(rig_.cameras.size());
  const double gate = options_.reprojection_gate_px;
  Eigen::Vector3d x = c->x;
  uint64_t inconsistent = 0;  // cameras dropped by the consistency test: not gathered again
  for (int round = 0; round < 6; ++round) {
    // Linear least squares over the rays: rows (P0 - nx P2) X and (P1 - ny P2) X
    // with P = [R | t], scaled by focal / depth so that each row is in pixels.
    Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
    Eigen::Vector3d atb = Eigen::Vector3d::Zero();
    int count = 0;
    for (int k = 0; k < n; ++k) {
      const int v = c->view_of_camera[k];
      if (v < 0) continue;
      const Eigen::Matrix<double, 3, 4>& p = cam_from_world_[k];
      const Eigen::Vector2d& nrm = views_[k][v].normalized;
      const double depth = std::max(1e-3, p.row(2).dot(x.homogeneous()));
      const double w = rig_.cameras[k].K(0, 0) / depth;
      for (int r = 0; r < 2; ++r) {
        const Eigen::Matrix<double, 1, 4> row = w * (p.row(r) - nrm[r] * p.row(2));
        ata += row.head<3>().transpose() * row.head<3>();
        atb -= row.head<3>().transpose() * row[3];
      }
      ++count;
    }
    if (count < 2) return false;
    const Eigen::LDLT<Eigen::Matrix3d> ldlt(ata);
    const Eigen::Vector3d solved = ldlt.solve(atb);
    if (!solved.allFinite()) return false;
    x = solved;
    // Worst camera: drop it while above the gate (or behind the camera).
    int worst = -1;
    double worst_error = -1, sum = 0, sum2 = 0;
    for (int k = 0; k < n; ++k) {
      const int v = c->view_of_camera[k];
      if (v < 0) continue;
      Eigen::Vector2d p;
      const double e = Project(k, x, &p) ? (p - views_[k][v].ideal).norm() : INFINITY;
      sum += e;
      sum2 += e * e;
      if (e > worst_error) {
        worst_error = e;
        worst = k;
      }
    }
    if (worst_error > gate) {
      c->view_of_camera[worst] = -1;
      continue;
    }
    // Consistency: a camera well off both the consistency gate and the others'
    // RMS is a wrong blob inside the gate (a neighbouring marker's), not noise.
    if (count > 3 && options_.consistency_sigmas > 0 &&
        worst_error > options_.consistency_sigmas * options_.pixel_noise_px &&
        worst_error > kConsistencyRatio * std::sqrt(std::max(0.0, sum2 - worst_error * worst_error) / (count - 1))) {
      c->view_of_camera[worst] = -1;
      inconsistent |= uint64_t{1} << worst;
      continue;
    }
    c->x = x;
    c->num_cameras = count;
    c->mean_residual_px = sum / count;
    // Pick up cameras that now agree; done when nothing changes.
    Candidate regathered = *c;
    Gather(x, &regathered);
    int added = 0;
    for (int k = 0; k < n; ++k)
      if (c->view_of_camera[k] < 0 && regathered.view_of_camera[k] >= 0 && !(inconsistent >> k & 1)) {
        c->view_of_camera[k] = regathered.view_of_camera[k];
        ++added;
      }
    if (added == 0) break;
  }
  if (c->num_cameras < 2) return false;
  if (!options_.volume.isEmpty() && !options_.volume.contains(c->x)) return false;
  for (int k = 0; k < n; ++k)
    if (c->view_of_camera[k] >= 0 && !(cam_from_world_[k].row(2).dot(c->x.homogeneous()) > 0)) return false;
  return true;
}

Status MultiViewMatcher::Match(const FrameBlobs& blobs, std::vector<CloudPoint>* points,
                               std::vector<std::vector<int>>* blob_of_point) {
  if (!created_) return Status::Error("matching: the matcher was not created (Create failed or was not called)");
  const int n = static_cast<int>(rig_.cameras.size());
  if (static_cast<int>(blobs.size()) != n)
    return Status::Error("matching: " + std::to_string(blobs.size()) + " cameras of blobs for a rig of " +
                         std::to_string(n));
  points->clear();
  if (blob_of_point) blob_of_point->clear();
  MatchingSummary& s = summary_;
  ++s.frames;

  // 1. Undistort.
  used_.resize(n);
  for (int c = 0; c < n; ++c) {
    const std::vector<Eigen::Vector2d>& in = blobs[c];
    if (static_cast<int>(in.size()) > options_.max_blobs_per_camera)
      return Status::Error("matching: camera " + rig_.cameras[c].name + " has " + std::to_string(in.size()) +
                           " blobs (max_blobs_per_camera " + std::to_string(options_.max_blobs_per_camera) + ")");
    const Camera& cam = rig_.cameras[c];
    const Eigen::Matrix3d rt = cam_from_world_[c].leftCols<3>().transpose();
    std::vector<View>& views = views_[c];
    views.clear();
    s.cameras[c].blobs += static_cast<int>(in.size());
    s.blobs += static_cast<int>(in.size());
    for (int b = 0; b < static_cast<int>(in.size()); ++b) {
      if (!in[b].allFinite())
        return Status::Error("matching: camera " + cam.name + ": blob " + std::to_string(b) +
                             " has a non-finite pixel");
      View v;
      if (!cam.Undistort(in[b], &v.normalized)) {
        ++s.cameras[c].undistort_failed;
        ++s.blobs_unused;
        continue;
      }
      v.ideal = Eigen::Vector2d(cam.K(0, 0) * v.normalized.x() + cam.K(0, 1) * v.normalized.y() + cam.K(0, 2),
                                cam.K(1, 1) * v.normalized.y() + cam.K(1, 2));
      v.ray = (rt * v.normalized.homogeneous()).normalized();
      v.blob = b;
      views.push_back(v);
    }
    std::vector<int>& order = by_x_[c];
    order.resize(views.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
    std::sort(order.begin(), order.end(), [&views](int a, int b) { return views[a].ideal.x() < views[b].ideal.x(); });
    used_[c].assign(views.size(), 0);
    owners_[c].resize(views.size());
    for (std::vector<int>& o : owners_[c]) o.clear();
  }

  // 2-3. Seeds from camera pairs, support, consensus.
  candidates_.clear();
  const double cos_min = std::cos(options_.min_ray_angle_deg * kPi / 180);
  const double epi = options_.epipolar_gate_px;
  Candidate c;
  c.view_of_camera.assign(n, -1);
  auto share_a_candidate = [this](int i, int a, int j, int b) {
    for (int x : owners_[i][a])
      for (int y : owners_[j][b])
        if (x == y) return true;
    return false;
  };
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      const Eigen::Matrix3d& f = fundamental_[i * n + j];
      const Eigen::Vector3d baseline = centre_[j] - centre_[i];
      if (!(baseline.norm() > 1e-6)) continue;
      for (int a = 0; a < static_cast<int>(views_[i].size()); ++a) {
        const View& va = views_[i][a];
        const Eigen::Vector3d line = f * va.ideal.homogeneous();
        const double norm = std::hypot(line.x(), line.y());
        if (!(norm > 0)) continue;
        const double limit = epi * norm;
        for (int b = 0; b < static_cast<int>(views_[j].size()); ++b) {
          const View& vb = views_[j][b];
          if (std::abs(line.dot(vb.ideal.homogeneous())) > limit) continue;
          if (share_a_candidate(i, a, j, b)) continue;
          // Midpoint of the two rays c_i + s d_i and c_j + t d_j.
          const double dd = va.ray.dot(vb.ray);
          if (std::abs(dd) > cos_min) continue;
          const Eigen::Vector3d w = centre_[i] - centre_[j];
          const double d = va.ray.dot(w), e = vb.ray.dot(w), denom = 1 - dd * dd;
          const double si = (dd * e - d) / denom, tj = (e - dd * d) / denom;
          if (!(si > 0 && tj > 0)) continue;
          ++s.seeds;
          c.x = 0.5 * (centre_[i] + si * va.ray + centre_[j] + tj * vb.ray);
          if (!options_.volume.isEmpty() && !options_.volume.contains(c.x)) continue;
          Gather(c.x, &c);
          c.view_of_camera[i] = a;  // the seed's own blobs stay in
          c.view_of_camera[j] = b;
          if (!Solve(&c)) continue;
          const int id = static_cast<int>(candidates_.size());
          candidates_.push_back(c);
          for (int k = 0; k < n; ++k)
            if (c.view_of_camera[k] >= 0) owners_[k][c.view_of_camera[k]].push_back(id);
          // A seed that drops one of its own blobs still registers the pair, so
          // the same disagreeing pair is not tried again through another candidate.
        }
      }
    }
  }
  s.candidates += static_cast<int>(candidates_.size());

  // 4-5. Greedy acceptance: most cameras first. Among equals, a candidate
  // that continues a point of the previous frame (within continuity_radius_m)
  // first; then, for two-ray candidates, the one nearest its predecessor (two
  // markers on nearly one epipolar plane of two cameras also pair crosswise,
  // into two points some centimetres off whose residuals are noise like
  // theirs; where the markers were a frame ago tells them apart), else the
  // smallest residual.
  struct Entry {
    int cameras;
    bool continues;
    double key;  // two rays: distance to the nearest previous point; more: mean residual
    int id;
    bool operator<(const Entry& o) const {  // priority_queue pops the largest
      if (cameras != o.cameras) return cameras < o.cameras;
      if (continues != o.continues) return !continues;
      if (key != o.key) return key > o.key;
      return id > o.id;
    }
  };
  const double continuity2 = options_.continuity_radius_m * options_.continuity_radius_m;
  // Squared distance to the nearest point of the previous frame; INFINITY when
  // none lies within continuity_radius_m.
  auto nearest_previous2 = [&](const Eigen::Vector3d& x) {
    double best = INFINITY;
    if (!(continuity2 > 0)) return best;
    for (const Eigen::Vector3d& p : previous_) best = std::min(best, (p - x).squaredNorm());
    return best <= continuity2 ? best : INFINITY;
  };
  auto entry = [&](const Candidate& candidate, int id) {
    const double near2 = nearest_previous2(candidate.x);
    const bool two_rays = candidate.num_cameras == 2 && std::isfinite(near2);
    return Entry{candidate.num_cameras, std::isfinite(near2), two_rays ? near2 : candidate.mean_residual_px, id};
  };
  std::priority_queue<Entry> queue;
  for (int id = 0; id < static_cast<int>(candidates_.size()); ++id) queue.push(entry(candidates_[id], id));
  std::vector<Eigen::Vector3d> accepted_x;
  std::vector<Observation2d> observations;
  TriangulationOptions refine;
  refine.use_distortion = true;
  refine.max_reprojection_error_px = options_.reprojection_gate_px;
  refine.min_cameras = 2;
  refine.search = TriangulationOptions::Search::kGreedy;
  refine.refine_iterations = options_.refine_iterations;
  refine.pixel_noise_px = options_.pixel_noise_px;
  while (!queue.empty()) {
    const Entry top = queue.top();
    queue.pop();
    Candidate& cand = candidates_[top.id];
    if (!cand.alive) continue;
    bool lost = false;
    for (int k = 0; k < n; ++k) {
      const int v = cand.view_of_camera[k];
      if (v >= 0 && used_[k][v]) {
        cand.view_of_camera[k] = -1;
        lost = true;
      }
    }
    if (lost) {
      // Re-solve with what is left (Solve's re-gathering skips used blobs).
      if (Solve(&cand)) {
        queue.push(entry(cand, top.id));
      } else {
        cand.alive = false;
        ++s.candidates_rejected;
      }
      continue;
    }
    bool accept = cand.num_cameras >= options_.min_cameras;
    bool by_continuity = false;
    // top.continues was found for cand.x as it is now (a re-solved candidate is re-queued).
    if (!accept && cand.num_cameras >= 2 && top.continues) accept = by_continuity = true;
    cand.alive = false;
    if (!accept) {
      ++s.candidates_rejected;
      continue;
    }
    // 6. Refinement with the lens model.
    observations.clear();
    for (int k = 0; k < n; ++k) {
      const int v = cand.view_of_camera[k];
      if (v >= 0) observations.push_back({k, blobs[k][views_[k][v].blob], 1.0});
    }
    const TriangulatedPoint t = TriangulatePoint(rig_, observations, refine);
    if (!t.ok || static_cast<int>(t.cameras.size()) != cand.num_cameras) {
      ++s.candidates_rejected;
      continue;
    }
    CloudPoint point;
    point.position = t.point_in_world;
    point.reprojection_error_px = t.reprojection_error_px;
    point.uncertainty_m = static_cast<float>(t.uncertainty_m);
    std::vector<int> used_blobs;
    if (blob_of_point) used_blobs.assign(n, -1);
    for (int k = 0; k < n; ++k) {
      const int v = cand.view_of_camera[k];
      if (v < 0) continue;
      used_[k][v] = 1;
      point.camera_mask |= uint64_t{1} << k;
      const int blob = views_[k][v].blob;
      if (blob_of_point) used_blobs[k] = blob;
      Eigen::Vector2d pixel;
      if (rig_.cameras[k].Project(t.point_in_world, &pixel)) {
        s.cameras[k].sum_squared_residual_px2 += (pixel - blobs[k][blob]).squaredNorm();
        ++s.cameras[k].used;
      }
    }
    points->push_back(point);
    accepted_x.push_back(point.position);
    if (blob_of_point) blob_of_point->push_back(std::move(used_blobs));
    ++s.points;
    if (by_continuity) ++s.points_by_continuity;
  }
  for (int k = 0; k < n; ++k)
    for (uint8_t u : used_[k])
      if (!u) ++s.blobs_unused;
  previous_.swap(accepted_x);
  return Status::Ok();
}

Status MatchPointClouds(const CameraRig& rig, const std::vector<FrameBlobs>& frames, double frame_rate, int first_frame,
                        const MatchingOptions& options, PointCloudSequence* clouds, MatchingSummary* summary) {
  if (!(frame_rate > 0) || !std::isfinite(frame_rate)) return Status::Error("matching: frame_rate must be > 0");
  const int num_frames = static_cast<int>(frames.size());
  const int threads = std::max(1, std::min(options.threads, num_frames / 8 + 1));
  std::vector<MultiViewMatcher> matchers(threads);
  for (MultiViewMatcher& m : matchers) MOCAP_RETURN_IF_ERROR(m.Create(rig, options));
  PointCloudSequence out;
  out.frame_rate = frame_rate;
  out.first_frame = first_frame;
  out.frames.resize(num_frames);
  std::vector<Status> status(threads, Status::Ok());
  auto work = [&](int t) {
    const int begin = static_cast<int>(static_cast<int64_t>(num_frames) * t / threads);
    const int end = static_cast<int>(static_cast<int64_t>(num_frames) * (t + 1) / threads);
    for (int f = begin; f < end; ++f) {
      const Status st = matchers[t].Match(frames[f], &out.frames[f]);
      if (!st.ok()) {
        status[t] = Status::Error("frame " + std::to_string(first_frame + f) + ": " + st.message());
        return;
      }
    }
  };
  if (threads == 1) {
    work(0);
  } else {
    std::vector<std::thread> pool;
    for (int t = 0; t < threads; ++t) pool.emplace_back(work, t);
    for (std::thread& th : pool) th.join();
  }
  for (const Status& st : status) MOCAP_RETURN_IF_ERROR(st);
  if (summary) {
    *summary = MatchingSummary();
    summary->cameras.assign(rig.cameras.size(), CameraMatchStats());
    for (const MultiViewMatcher& m : matchers) summary->Add(m.summary());
  }
  *clouds = std::move(out);
  return Status::Ok();
}

}  // namespace mocap
