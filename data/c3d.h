// C3D (www.c3d.org): 3D point data with parameters. Reads Intel, DEC and
// SGI/MIPS processor types, integer and float storage; skips analog data;
// ignores events. Writes float, Intel.
//
// Axes and units are converted here and nowhere else: MarkerTrajectories are
// metres, Y up. The file's up axis comes from POINT:Y_SCREEN ("+Z" -> Z up;
// absent -> Z up, the common lab convention) unless C3dReadOptions overrides it.
// Only the axis letter of Y_SCREEN counts, not its sign: Qualisys writes "-Z"
// for files whose Z axis points up.
// Z-up files map as world = (x, z, -y) (a right-handed rotation about X).
// Y-up files map as world = (x, y, z); X-up files as world = (y, x, -z).
// Units (POINT:UNITS, case-insensitive): mm, cm, dm, m, in; absent = mm;
// anything else is refused.
//
// What the reader takes from where (parameters win over the header):
//   markers     POINT:USED, labels POINT:LABELS + LABELS2, LABELS3, ...
//   rate        POINT:RATE;  storage: POINT:SCALE < 0 float, > 0 integer
//               (integer coordinates are multiplied by the scale, in float
//               precision, so that a write -> read round trip is exact)
//   frames      POINT:FRAMES (int16 read as unsigned, or float); when it is
//               absent or the long count exceeds 65535, TRIAL:ACTUAL_START_FIELD
//               /ACTUAL_END_FIELD (two uint16 words, low first, 32-bit) or else
//               POINT:LONG_FRAMES. First frame: TRIAL:ACTUAL_START_FIELD, else
//               header word 4 (1-based).
//   data start  POINT:DATA_START, else header word 9.
//   analog      ANALOG:USED channels x ANALOG:RATE / POINT:RATE samples per
//               frame, 2 (integer) or 4 (float) bytes each, after each frame's
//               points; skipped.
// A sample is missing when its residual word is negative (integer storage:
// the int16 word; float storage: the 4th float); missing samples are kMissing
// with NaN positions. A valid sample whose residual is 0 (integer storage: its
// low byte) is kFilled, the C3D convention for interpolated or computed
// points (Qualisys writes its gap fills so), unless no valid sample of the
// file has a positive residual: then the file does not use the convention
// and every valid sample is kMeasured. A valid float sample with a non-finite coordinate is
// refused ("frame F marker 'L': coordinate is not finite", F counted from 0).
// Every count is checked against the file size before anything is allocated.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "data/marker_trajectories.h"
#include "data/status.h"

namespace mocap {

struct C3dParameter {
  std::string group;  // "" when the file names no group with this parameter's id
  std::string name;
  std::string description;
  int type = 0;  // -1 char, 1 byte, 2 int16, 4 float (the C3D type codes)
  std::vector<int> dimensions;
  // Values converted to host order, flattened (first dimension fastest).
  std::vector<std::string> strings;  // type -1: one string per column (trailing blanks removed)
  std::vector<double> numbers;       // types 1, 2, 4 (int8 and int16 as signed)
};

struct C3dInfo {
  std::string processor;  // "Intel", "DEC" or "SGI/MIPS"
  bool float_storage = true;
  double point_scale = 0.0;  // POINT:SCALE (negative means float)
  int point_count = 0;       // POINT:USED
  double point_rate = 0.0;   // Hz
  int first_frame = 0;       // 1-based as in the header
  int last_frame = 0;
  int num_frames = 0;
  int analog_channels = 0;   // ANALOG:USED
  double analog_rate = 0.0;  // Hz
  int analog_samples_per_frame = 0;
  int num_events = 0;   // EVENT:USED, else the header's event count
  std::string units;    // POINT:UNITS as found ("mm" when absent)
  std::string up_axis;  // "X", "Y" or "Z" as assumed
  std::vector<C3dParameter> parameters;

  // First parameter with this group and name (case-insensitive), or nullptr.
  const C3dParameter* Find(const std::string& group, const std::string& name) const;
};

struct C3dReadOptions {
  std::string up_axis;  // "", "X", "Y" or "Z": empty = from POINT:Y_SCREEN
};

struct C3dFile {
  C3dInfo info;
  MarkerTrajectories markers;
};

// `name` is used in error messages (normally the path). On failure *out is
// left in an unspecified state and the status says "NAME: PLACE: CAUSE".
Status ParseC3d(const std::string& name, const uint8_t* data, size_t size, C3dFile* out,
                const C3dReadOptions& options = {});
Status ReadC3d(const std::string& path, C3dFile* out, const C3dReadOptions& options = {});

struct C3dWriteOptions {
  std::string units = "mm";   // "mm", "cm", "dm", "m" or "in"
  std::string up_axis = "Z";  // "X", "Y" or "Z"
};
// Float storage, Intel processor, 512-byte blocks, parameter section at block
// 2. POINT: USED, SCALE (-1), RATE, FRAMES (65535 when more; the exact count
// is in TRIAL:ACTUAL_START_FIELD/ACTUAL_END_FIELD and POINT:LONG_FRAMES),
// DATA_START, UNITS, LABELS (+LABELS2.. beyond 255), DESCRIPTIONS (blank),
// X_SCREEN/Y_SCREEN; ANALOG: USED 0. Missing samples are written as (0, 0, 0)
// with residual -1, filled ones with residual 0, measured (and filtered) ones
// with residual 1 (x |POINT:SCALE|: 1 mm), so a read gives back the states
// (filtered reads as measured). The header's first frame is
// markers.first_frame (at least 1).
// Data read from any C3D reads back as the same doubles after a write.
// Refuses (the Status form) invalid trajectories (MarkerTrajectories::Validate),
// unknown units or axes, more than 65535 markers, labels over 255 characters,
// coordinates beyond float range, and a parameter section over 255 blocks.
Status SerializeC3d(const std::string& name, const MarkerTrajectories& markers, const C3dWriteOptions& options,
                    std::string* bytes);
// As above; returns "" where the Status form would refuse.
std::string SerializeC3d(const MarkerTrajectories& markers, const C3dWriteOptions& options = {});
// SerializeC3d + WriteFileAtomic.
Status WriteC3d(const std::string& path, const MarkerTrajectories& markers, const C3dWriteOptions& options = {});

// The world-to-file axis mapping used above, for tests and tools:
// file coordinates (file units) of a world point (metres). up_axis "X", "Y",
// or anything else for Z.
Eigen::Vector3d C3dFileFromWorld(const Eigen::Vector3d& point_in_world, const std::string& up_axis,
                                 double metres_per_unit);

}  // namespace mocap
