// TRC (OpenSim / Motion Analysis track row column) marker files.
// Reads the header variants real files have (PathFileType 3/4, tab or space
// separated, empty cells for missing samples, "Units" mm/m/cm, extra columns).
// TRC is Y up by OpenSim convention; the reader assumes so unless told.
#pragma once

#include <string>

#include "data/marker_trajectories.h"
#include "data/status.h"

namespace mocap {

struct TrcReadOptions {
  std::string up_axis = "Y";  // "Y" or "Z"
};
struct TrcInfo {
  std::string units;  // as the file says
  int num_markers = 0;
  int num_frames = 0;
  double data_rate = 0.0;
  double camera_rate = 0.0;
  double first_time = 0.0;  // seconds, the Time column of the first row
};

Status ParseTrc(const std::string& name, const std::string& text, MarkerTrajectories* out,
                TrcInfo* info = nullptr, const TrcReadOptions& options = {});
Status ReadTrc(const std::string& path, MarkerTrajectories* out, TrcInfo* info = nullptr,
               const TrcReadOptions& options = {});

struct TrcWriteOptions {
  std::string units = "mm";  // "mm" or "m"
  std::string up_axis = "Y";
};
std::string SerializeTrc(const MarkerTrajectories& markers, const std::string& file_name,
                         const TrcWriteOptions& options = {});
Status WriteTrc(const std::string& path, const MarkerTrajectories& markers,
                const TrcWriteOptions& options = {});

}  // namespace mocap
