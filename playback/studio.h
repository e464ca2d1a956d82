// The synthetic marker studio: what an optical motion-capture system records
// of a motion, with the ground truth, written as a take folder (CONTRACT.md).
//
//   TAKE/videos/camNN.mkv          marker footage, FFV1 8-bit grey, lossless (or camNN/000000.png with png)
//   TAKE/markerset.json            the marker set worn (skeleton motions only)
//   TAKE/truth/cameras.yaml        the cameras (OpenCV FileStorage, data/camera_files.h)
//   TAKE/truth/markers.c3d         3D truth, every marker every frame (mm, Z up in the file)
//   TAKE/truth/motion.glb          the humanoid's motion with the occluding body mesh (skeleton motions)
//   TAKE/truth/skeleton.json       the skeleton worn (skeleton motions)
//   TAKE/truth/points2d/camNN.csv  frame,label,x,y,visible,visible_fraction per marker per frame
//   + TAKE/calibration/, TAKE/board.json, TAKE/truth/board_poses.json (playback/studio_board.h)
//
// Model: a BVH / GLB motion drives the built-in humanoid through data/joint_map.h
// and the built-in marker set rides on it (the solve's own model, so the truth
// is exactly representable); a C3D / TRC file's markers are rendered as they
// are, without a body.
//
// Image formation (CPU, analytic; no GL): markers are spheres of uniform
// radiance ("peak" grey) on a dark background. For each marker, every pixel of
// a patch around its distorted projection is integrated with s x s stratified
// rays: the pixel's corners are mapped through the exact inverse of the
// Brown–Conrady distortion (Newton), sample rays are bilinear between them, and
// each ray is intersected with the sphere; a hit counts unless the segment from
// the camera to the hit passes through an occluder (another marker, or a
// capsule of the body: one per bone, radius per joint, the same capsules as the
// body mesh in truth/motion.glb, which is skinned rigidly). So distortion and
// occlusion are exact in the image and the blob's grey-weighted centroid is the
// distorted projection of the sphere centre to about 0.01 px (8 x 8 samples).
// Pixel centres at integer coordinates (OpenCV).
//
// Noise (all seeded; the same options give the same bytes, any thread count):
//  - noise_px: 2D centroid noise. Each blob is drawn displaced by an
//    independent Gaussian offset of noise_px per axis (pixels), per camera,
//    frame and marker: the measurement noise a tracker sees, whatever the blob
//    size. The truth CSV keeps the exact projection.
//  - sensor_noise: Gaussian grey-level noise over the whole image (sigma in
//    grey levels; a per-camera field shifted at random each frame). It makes
//    FFV1 files about 30x larger and encoding 2x slower, hence off by default.
//  - ghosts: static spurious reflections per camera (small bright discs).
//  - exposure: motion blur; the marker is integrated over the exposure (s)
//    centred on the frame time, from positions interpolated between frames.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "data/board.h"
#include "data/camera_rig.h"
#include "data/marker_set.h"
#include "data/marker_trajectories.h"
#include "data/motion.h"
#include "data/skeleton.h"
#include "data/skinned_mesh.h"
#include "data/status.h"

namespace mocap {

struct StudioOptions {
  std::string motion_path;     // .bvh .glb .gltf (skeleton) or .c3d .trc (markers)
  std::string take_dir;        // created if absent
  std::string markerset_path;  // optional marker-set JSON; "" = the built-in full-body set
  int num_cameras = 8;         // 1..64
  int width = 1280, height = 1024;
  double fov_deg = 60;  // horizontal field of view, degrees
  double fps = 0;       // camera rate; 0 = the motion's own rate
  double seconds = 0;   // > 0: at most this long
  // m; where it spans under kMinMarkerPixels the studio says so (a note),
  // see StudioMarkerPixels.
  double marker_diameter = 0.014;
  double noise_px = 0;                // see above, pixels
  double sensor_noise = 0;            // grey levels
  int ghosts = 0;                     // per camera
  double exposure = 0;                // seconds, 0 = none
  uint64_t seed = 1;                  // cameras, noise, ghosts, calibration poses
  int supersample = 8;                // s x s rays per pixel, 1..16
  double background = 8, peak = 235;  // grey levels
  bool png = false;                   // PNG folders instead of FFV1 videos
  bool calibration = true;            // also render the AprilTag calibration footage
  int threads = 0;                    // 0 = hardware concurrency
  bool IsValid(std::string* error) const;
};

struct StudioSummary {
  int frames = 0, cameras = 0;
  double fps = 0;
  double visible_fraction = 0;  // of marker samples, over all cameras
  double render_seconds = 0;    // marker footage, wall clock
  double calibration_seconds = 0;
  double marker_diameter = 0;      // m, as rendered
  BoardLayout board;               // the calibration board (StudioBoardFor), as written to board.json
  std::vector<std::string> notes;  // what the studio could not make as asked (markers or tags too small)
};

// stage: "markers" or "calibration"; done/total camera-frames.
using StudioProgress = std::function<void(const std::string& stage, int done, int total)>;

// Everything above. Fails with one line (bad options, unreadable motion, a
// motion with no mappable root, unwritable folder); outputs are written under
// temporary names and renamed, so a failure leaves no half file.
Status RenderStudioTake(const StudioOptions& options, const StudioProgress& progress = {},
                        StudioSummary* summary = nullptr);

// --- The pieces, for tests and other callers -------------------------------

// N cameras on a ring around `volume` (world, m), alternately at 2.2 and 2.9 m
// (2.5 m below 6 cameras) plus the volume's centre height above 1 m, each
// looking at the volume's centre, each as far out as needed for all 8 corners
// of the volume to project inside its image with a 4% margin. Intrinsics:
// square pixels, horizontal FOV fov_deg +-2%, principal point within 8 px of
// the centre; distortion k1 in [-0.1, 0.05] s, k2 in [-0.02, 0.02] s^2 with
// s = 1 at 60 degrees and s = (corner radius^2 at 60 degrees) / (at fov_deg)
// otherwise (the same bend at the image corners), p1 p2 within 2e-4, k3 = 0;
// all drawn from `seed`. Names cam01.., ordered around the ring.
Status PlaceStudioCameras(const Eigen::AlignedBox3d& volume, int num_cameras, int width, int height, double fov_deg,
                          uint64_t seed, CameraRig* rig);

// Markers spanning fewer pixels than this get a note (StudioSummary::notes).
constexpr double kMinMarkerPixels = 3.0;

// How many pixels a marker of `diameter` (m) spans at the volume's centre in
// the median camera of `rig` (a marker is triangulated from several cameras;
// the farthest may see it smaller), and that camera's name. The studio does
// not enlarge markers to reach kMinMarkerPixels: on the 8-camera 640x480 rig
// 24 mm markers (3 px) merge at the wrist and put the solved left elbow 32
// degrees off, against 0.44 with 14 mm (1.7 px) markers; it says so instead.
double StudioMarkerPixels(const CameraRig& rig, const Eigen::AlignedBox3d& volume, double diameter,
                          std::string* camera = nullptr);

// Resamples at `rate` (slerp / lerp between neighbouring frames), keeping at
// most `seconds` (<= 0: all). At least one frame.
Motion ResampleMotion(const Motion& motion, double rate, double seconds);
MarkerTrajectories ResampleMarkers(const MarkerTrajectories& markers, double rate, double seconds);

// The normalized camera ray (x, y) of a distorted pixel: the exact inverse of
// Camera::Project's distortion (Newton). False when it does not converge.
bool UndistortPixel(const Camera& camera, const Eigen::Vector2d& pixel, Eigen::Vector2d* normalized);

struct Capsule {
  Eigen::Vector3d a = Eigen::Vector3d::Zero(), b = Eigen::Vector3d::Zero();  // world, m
  double radius = 0;
};

// The studio's body: the skeleton with end joints added (head top, hands, toe
// tips; kFixed, appended after the skeleton's own joints) and a capsule radius
// per joint of that augmented skeleton, each shrunk where needed so that every
// marker of `markers` sits outside the skin by at least `clearance` + the
// marker radius at rest. In other poses a capsule may reach a marker (a bent
// toe under the toe marker); MarkerImager then thins it, for that marker only,
// until it touches the marker's sphere, so no marker is ever partly inside it.
struct StudioBody {
  Skeleton augmented;
  std::vector<double> radius_by_joint;  // per augmented joint, m
  std::vector<int> end_of;              // per appended joint: the skeleton joint it hangs on
  // Capsules from joint to each child at the world transforms of augmented FK.
  void Capsules(const std::vector<Eigen::Quaterniond>& local_rotations,
                const std::vector<Eigen::Vector3d>& local_translations, std::vector<Capsule>* out) const;
};
Status BuildStudioBody(const Skeleton& skeleton, const MarkerSet& markers, double marker_radius, double clearance,
                       StudioBody* body);
// The body as a rigid capsule mesh skinned to `skeleton` (for truth/motion.glb).
Status StudioBodyMesh(const StudioBody& body, int num_skeleton_joints, SkinnedMesh* mesh);

// Where one marker landed in one camera's image.
struct MarkerView {
  Eigen::Vector2d pixel = Eigen::Vector2d::Constant(NAN);  // Camera::Project of the centre; NaN behind
  double visible_fraction = 0;                             // unoccluded / whole disc area, inside the image
  bool visible = false;                                    // visible_fraction >= 0.5
};

struct MarkerImageOptions {
  double marker_radius = 0.007;  // m
  int supersample = 8;
  double background = 8, peak = 235;
  bool IsValid(std::string* error) const;
};

// Renders marker frames of one camera into caller-owned grey images; holds its
// scratch buffers across frames (no allocation per frame once warm).
class MarkerImager {
 public:
  Status Create(const Camera& camera, const MarkerImageOptions& options);
  // positions[b][m]: marker m at blur sample b (world, m; NaN = absent); one
  // sample = no blur; the first sample that is not NaN is the reference for
  // visibility and the truth pixel... views are computed at `truth_positions`.
  // jitter_px: per-marker image offset (may be empty). `grey` holds the
  // background already (width*height bytes) and gets the markers added.
  void Render(const std::vector<std::vector<Eigen::Vector3d>>& positions,
              const std::vector<Eigen::Vector3d>& truth_positions, const std::vector<Capsule>& occluders,
              const std::vector<Eigen::Vector2d>& jitter_px, unsigned char* grey, std::vector<MarkerView>* views);
  const Camera& camera() const { return camera_; }

 private:
  // Accumulates coverage of marker m at `positions` into patch_ (weight per hit);
  // returns hits (unoccluded, occluded-or-not) counted over the whole disc.
  void Integrate(const std::vector<Eigen::Vector3d>& positions, int m, const std::vector<Capsule>& occluders,
                 const Eigen::Vector2d& jitter, double weight, bool accumulate, double* visible_hits, double* all_hits);

  Camera camera_;
  MarkerImageOptions options_;
  Eigen::Matrix3d R_;
  Eigen::Vector3d t_;
  // Scratch.
  int px0_ = 0, py0_ = 0, pw_ = 0, ph_ = 0;
  std::vector<float> patch_;
  std::vector<Eigen::Vector2d> corners_;
  std::vector<Eigen::Vector3d> centres_cam_;
  std::vector<int> near_markers_;
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> near_capsules_;
  std::vector<double> near_radii_;
};

}  // namespace mocap
