// BVH (Biovision hierarchy): skeleton + motion. Any channel order per joint,
// position channels on any joint, End Site, CRLF / LF / mixed line endings.
//
// BVH has no unit field: the reader guesses metres per unit from the
// skeleton's size (m, cm, mm, inches, CMU's 0.056444 m) unless told, and says
// what it assumed. End Sites become kFixed joints named "<parent>_End".
#pragma once

#include <string>
#include <vector>

#include "data/animation.h"
#include "data/status.h"

namespace mocap {

enum class BvhChannel { kXposition, kYposition, kZposition, kXrotation, kYrotation, kZrotation };
const char* BvhChannelName(BvhChannel channel);

struct BvhClip {
  Animation animation;
  std::vector<std::vector<BvhChannel>> channels;  // per skeleton joint (empty for end sites)
  double metres_per_unit = 1.0;
  std::string unit_name;  // "m", "cm", "mm", "in", "CMU (0.056444 m)", or "given"
  bool unit_guessed = true;
  double frame_time = 0.0;  // seconds, exactly as written in the file
};

struct BvhReadOptions {
  double metres_per_unit = 0.0;  // > 0 overrides the guess
};

Status ParseBvh(const std::string& name, const std::string& text, BvhClip* out,
                const BvhReadOptions& options = {});
Status ReadBvh(const std::string& path, BvhClip* out, const BvhReadOptions& options = {});

// Guess metres per unit from a skeleton whose translations are in file units.
// Returns the factor and sets *unit_name.
double GuessBvhUnits(const Skeleton& skeleton_in_file_units, std::string* unit_name);

struct BvhWriteOptions {
  double metres_per_unit = 0.01;  // the file is written in these units
  std::string rotation_order = "ZXY";  // for joints without explicit channels
  // Optional per-joint channels (as from BvhClip::channels); empty = root gets
  // positions + rotations, other joints rotations only (plus positions where
  // the motion animates a joint's translation).
  std::vector<std::vector<BvhChannel>> channels;
};
std::string SerializeBvh(const Animation& animation, const BvhWriteOptions& options = {});
Status WriteBvh(const std::string& path, const Animation& animation,
                const BvhWriteOptions& options = {});

}  // namespace mocap
