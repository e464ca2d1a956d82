// BVH (Biovision hierarchy): skeleton + motion. Any channel order per joint,
// position channels on any joint, End Site, CRLF / LF / CR / mixed line endings,
// any whitespace between tokens, keywords in any letter case.
//
// BVH has no unit field: the reader guesses metres per unit from the
// skeleton's size (m, cm, mm, inches, CMU's 0.056444 m) unless told, and says
// what it assumed. End Sites become kFixed joints named "<parent>_End".
//
// Conventions of the file, converted here and nowhere else:
// - Angles are degrees. A joint's rotation channels compose in the order
//   listed, the first listed outermost: CHANNELS 3 Zrotation Xrotation Yrotation
//   with values (z, x, y) gives parent_from_joint = Rz(z) * Rx(x) * Ry(y), i.e.
//   QuaternionFromEuler((z, x, y), "ZXY") of data/rotation.h. One or two
//   rotation channels compose the same way.
// - Translation: a joint's local translation is its OFFSET, with each position
//   channel present *replacing* that axis (Blender's importer and exporter,
//   MotionBuilder). three.js and bvh11 add the channels to the OFFSET instead;
//   the two agree whenever joints with position channels have OFFSET 0, as in
//   CMU and most capture exports (both shared test files). Files written here
//   keep OFFSET = rest translation, so Blender reads them exactly.
// - Skeleton: rest rotations are identity (BVH has none), rest translation =
//   OFFSET * metres_per_unit. The root is kFree; other joints with rotation
//   channels kBall; joints without rotation channels and End Sites kFixed.
//   Joints are numbered in file order (depth-first, parents first).
#pragma once

#include <string>
#include <vector>

#include "data/animation.h"
#include "data/status.h"

namespace mocap {

enum class BvhChannel { kXposition, kYposition, kZposition, kXrotation, kYrotation, kZrotation };
const char* BvhChannelName(BvhChannel channel);  // "Xposition", ...

struct BvhClip {
  Animation animation;                            // SI units, see above
  std::vector<std::vector<BvhChannel>> channels;  // per skeleton joint (empty for end sites)
  double metres_per_unit = 1.0;
  // "m", "cm", "mm", "in", "CMU (0.056444 m)"; a given factor that is none of
  // these reads "<factor> m per unit".
  std::string unit_name;
  bool unit_guessed = true;
  double frame_time = 0.0;  // seconds, exactly as written in the file
};

struct BvhReadOptions {
  double metres_per_unit = 0.0;  // > 0 overrides the guess
};

// Parses BVH text; `name` (usually the path) only labels error messages.
// Fails, with "NAME: line N: CAUSE", on any malformed or truncated input: an
// unknown keyword or channel, a CHANNELS count that does not match its names,
// a missing brace, a non-finite number, fewer or more motion lines or values
// than declared, several ROOTs, duplicate joint names, nesting deeper than
// kBvhMaxDepth. Frame counts are checked against the text before anything is
// allocated for them. On failure *out is unspecified.
Status ParseBvh(const std::string& name, const std::string& text, BvhClip* out, const BvhReadOptions& options = {});
Status ReadBvh(const std::string& path, BvhClip* out, const BvhReadOptions& options = {});

// Deeper hierarchies are refused: real skeletons are a few tens of levels
// deep, and a cap keeps every recursive consumer downstream safe.
constexpr int kBvhMaxDepth = 1000;

// Guess metres per unit from a skeleton whose translations are in file units.
// Measures the rest pose's largest extent along x, y or z (a standing or
// T-posed human's height or arm span, about 1.7 m) and picks the unit that
// makes it human-sized:
//   extent <    6  -> m                  (a 1.0-2.0 m human: 1.0-2.0)
//   extent <   37  -> CMU, 0.056444 m    (18-35; CMU 131_01's rest pose spans 24.3)
//   extent <   88  -> in                 (39-79)
//   extent <  450  -> cm                 (100-200)
//   otherwise      -> mm                 (1000-2000)
// A skeleton with no extent at all gets cm, the commonest BVH unit.
// Returns the factor and sets *unit_name (may be null).
double GuessBvhUnits(const Skeleton& skeleton_in_file_units, std::string* unit_name);

struct BvhWriteOptions {
  double metres_per_unit = 0.01;       // the file is written in these units
  std::string rotation_order = "ZXY";  // for joints without explicit channels
  // Optional per-joint channels (as from BvhClip::channels); used only when it
  // has one entry per skeleton joint (WriteBvh refuses any other non-empty
  // size; SerializeBvh falls back to the defaults). Empty = the root gets positions +
  // rotations, other joints rotations only (none for kFixed joints whose
  // motion never rotates), plus positions where the motion moves a joint away
  // from its rest translation on some frame. Given channels are written as
  // given: what they cannot express (a missing axis) is lost.
  std::vector<std::vector<BvhChannel>> channels;

  // metres_per_unit > 0 and finite, a valid Euler order, no channel listed
  // twice for one joint.
  bool IsValid(std::string* error) const;
};

// The file text. Joints are written depth-first (the order the reader gives
// back); OFFSET = rest_translation / metres_per_unit; position channels carry
// the local translation (replacing the OFFSET, see above); rotations are
// EulerFromQuaternion in each joint's channel order, in degrees; numbers have
// 10 significant digits, so world positions and rotations survive a round
// trip to about 1e-8 m and rad. A leaf joint without channels becomes an End
// Site (its name is lost: the reader calls it "<parent>_End"); a leaf with
// channels stays a JOINT without children, which Blender and three.js accept;
// a joint without channels inside the tree is a JOINT with CHANNELS 0.
// Euler angles are continuous from frame to frame (whole turns added). Every
// order has a singularity at a middle angle of +-90 degrees (ZXY: a knee bent
// 90 degrees); the numbers stay exact there for this reader, but float32
// importers lose about 1e-4 rad near it (Blender: 0.08 mm on CMU 131_01 in
// ZXY), so re-write a BVH with its own channels (BvhClip::channels) when known.
// Expects options.IsValid() and animation.Validate(); returns "" otherwise.
std::string SerializeBvh(const Animation& animation, const BvhWriteOptions& options = {});
// SerializeBvh + WriteFileAtomic; invalid options or animation give an error.
Status WriteBvh(const std::string& path, const Animation& animation, const BvhWriteOptions& options = {});

}  // namespace mocap
