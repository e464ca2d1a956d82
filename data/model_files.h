// The JSON forms of the skeleton and the marker set (documented in
// data/assets/README.md), so users can copy and edit the built-in ones.
// Lengths in metres, angles in degrees in the file (radians in memory).
#pragma once

#include <string>

#include "data/marker_set.h"
#include "data/skeleton.h"
#include "data/status.h"

namespace mocap {

Status ParseSkeletonJson(const std::string& name, const std::string& text, Skeleton* skeleton);
Status ReadSkeletonJson(const std::string& path, Skeleton* skeleton);
std::string SerializeSkeletonJson(const Skeleton& skeleton);

// The marker set is validated against `skeleton` (segments must exist).
Status ParseMarkerSetJson(const std::string& name, const std::string& text, const Skeleton& skeleton,
                          MarkerSet* markers);
Status ReadMarkerSetJson(const std::string& path, const Skeleton& skeleton, MarkerSet* markers);
std::string SerializeMarkerSetJson(const MarkerSet& markers);

// The shipped assets (data/assets/): the built-in humanoid and full-body marker set.
std::string AssetPath(const std::string& relative);  // e.g. AssetPath("humanoid.json")
Status LoadBuiltinSkeleton(Skeleton* skeleton);
Status LoadBuiltinMarkerSet(const Skeleton& skeleton, MarkerSet* markers);

}  // namespace mocap
