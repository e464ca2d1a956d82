// Format dispatch by file extension: the one place that knows which reader
// serves which kind. Adding a format: its header + .cpp in data/, a branch
// here, a case in app/info.cpp, tests in tests/data/<format>_test.cpp.
#pragma once

#include <string>

#include "data/animation.h"
#include "data/marker_trajectories.h"
#include "data/status.h"

namespace mocap {

enum class FileKind { kUnknown, kMarkers, kAnimation, kCameras };
FileKind KindOfFile(const std::string& path);  // by extension

// Markers: .c3d, .trc
Status ReadMarkerFile(const std::string& path, MarkerTrajectories* markers);
Status WriteMarkerFile(const std::string& path, const MarkerTrajectories& markers);

// Skeleton + motion: .bvh, .glb, .gltf. `metres_per_unit` > 0 overrides the BVH unit guess.
Status ReadAnimationFile(const std::string& path, Animation* animation, double metres_per_unit = 0.0);
Status WriteAnimationFile(const std::string& path, const Animation& animation);

}  // namespace mocap
