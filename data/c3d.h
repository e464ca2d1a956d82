// C3D (www.c3d.org): 3D point data with parameters. Reads Intel, DEC and
// SGI/MIPS processor types, integer and float storage; skips analog data;
// ignores events. Writes float, Intel.
//
// Axes and units are converted here and nowhere else: MarkerTrajectories are
// metres, Y up. The file's up axis comes from POINT:Y_SCREEN ("+Z" -> Z up;
// absent -> Z up, the common lab convention) unless C3dReadOptions overrides it.
// Z-up files map as world = (x, z, -y) (a right-handed rotation about X).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "data/marker_trajectories.h"
#include "data/status.h"

namespace mocap {

struct C3dParameter {
  std::string group;
  std::string name;
  std::string description;
  int type = 0;  // -1 char, 1 byte, 2 int16, 4 float (the C3D type codes)
  std::vector<int> dimensions;
  // Values converted to host order, flattened (first dimension fastest).
  std::vector<std::string> strings;  // type -1: one string per column (trailing blanks removed)
  std::vector<double> numbers;       // types 1, 2, 4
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
  int num_events = 0;
  std::string units;     // POINT:UNITS as found ("mm" when absent)
  std::string up_axis;   // "X", "Y" or "Z" as assumed
  std::vector<C3dParameter> parameters;

  const C3dParameter* Find(const std::string& group, const std::string& name) const;
};

struct C3dReadOptions {
  std::string up_axis;  // "", "Y" or "Z": empty = from POINT:Y_SCREEN
};

struct C3dFile {
  C3dInfo info;
  MarkerTrajectories markers;
};

// `name` is used in error messages (normally the path).
Status ParseC3d(const std::string& name, const uint8_t* data, size_t size, C3dFile* out,
                const C3dReadOptions& options = {});
Status ReadC3d(const std::string& path, C3dFile* out, const C3dReadOptions& options = {});

struct C3dWriteOptions {
  std::string units = "mm";  // "mm" or "m"
  std::string up_axis = "Z";  // "Y" or "Z"
};
// Float storage, Intel processor, POINT:LABELS (+LABELS2.. beyond 255), UNITS,
// RATE, USED, X_SCREEN/Y_SCREEN. Missing samples get residual -1.
std::string SerializeC3d(const MarkerTrajectories& markers, const C3dWriteOptions& options = {});
Status WriteC3d(const std::string& path, const MarkerTrajectories& markers,
                const C3dWriteOptions& options = {});

// The world-to-file axis mapping used above, for tests and tools:
// file coordinates (file units) of a world point (metres).
Eigen::Vector3d C3dFileFromWorld(const Eigen::Vector3d& point_in_world, const std::string& up_axis,
                                 double metres_per_unit);

}  // namespace mocap
