// Camera calibration files.
// - OpenCV FileStorage YAML (ours, the contract's cameras.yaml; read + write):
//   world in metres, Y up.
// - Pose2Sim / Qualisys-converted TOML (import): [cam_NN] sections with size,
//   matrix, distortions (k1 k2 p1 p2), rotation (Rodrigues, world->camera),
//   translation (m). Its world is Z up; converted to ours at the reader.
// - Qualisys QTM .qca.txt XML (import): camera pose in world (mm, Z up) and
//   intrinsics in sub-pixel units (1/64 px).
#pragma once

#include <string>

#include "data/camera_rig.h"
#include "data/status.h"

namespace mocap {

// By extension: .yaml/.yml/.xml -> FileStorage, .toml -> Pose2Sim, .qca/.qca.txt -> Qualisys.
// A failed read leaves *rig untouched and says "PATH: PLACE: CAUSE" (PLACE names
// the camera/section and key). Every rig returned passes CameraRig::Validate().
// The Qualisys conventions (pose, 1/64 px units, distortion taken as written,
// unlike Pose2Sim's /64) are worked out in camera_files.cpp.
Status ReadCameraRig(const std::string& path, CameraRig* rig);
// The same from text already in memory; `name` (a path or file name) picks the
// format by its extension and prefixes every error.
Status ParseCameraRig(const std::string& name, const std::string& text, CameraRig* rig);
// Writes our FileStorage layout (.yaml/.yml/.xml only; see camera_files.cpp):
// refuses an invalid rig or names FileStorage cannot keep (surrounding spaces,
// control characters). Atomic.
Status WriteCameraRig(const std::string& path, const CameraRig& rig);

// The rotation taking a Z-up world point into our Y-up world: (x, y, z) -> (x, z, -y).
Rigid3d YupFromZup();

}  // namespace mocap
