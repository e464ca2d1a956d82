// A character clip: skeleton + motion, and the skinned meshes when the source has them.
#pragma once

#include <string>
#include <vector>

#include "data/motion.h"
#include "data/skeleton.h"
#include "data/skinned_mesh.h"
#include "data/status.h"

namespace mocap {

struct Animation {
  std::string name;
  Skeleton skeleton;
  Motion motion;
  std::vector<SkinnedMesh> meshes;  // skinned to `skeleton`; may be empty
  // What the reader assumed about the source (reported by `mocap info`).
  std::string source_units;  // e.g. "cm", "CMU (0.056444 m)", "m"
  bool units_guessed = false;

  Status Validate() const;
};

}  // namespace mocap
