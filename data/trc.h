// TRC (OpenSim / Motion Analysis track row column) marker files.
// Reads the header variants real files have (PathFileType 3/4, tab or space
// separated, empty cells for missing samples, "Units" mm/m/cm, extra columns).
// TRC is Y up by OpenSim convention; the reader assumes so unless told.
//
// Reading: positions are converted to metres (Units mm/cm/m) and, with
// up_axis "Z", from the file's Z-up axes to ours: (x, y, z)_file -> (x, z, -y).
// A sample is missing (kMissing, NaN) when its three cells are all empty or all
// "NaN"; every other sample is kMeasured. Refused, with one line "NAME: PLACE:
// CAUSE": a header without DataRate/NumFrames/NumMarkers/Units, unknown units,
// NumMarkers disagreeing with the name row, NumFrames disagreeing with the rows
// present (no allocation is sized by NumFrames), a row with too few cells or a
// cell that is not a number, a partly missing sample, an infinite coordinate.
// first_frame is the Frame# of the first row; the Time column is reported in
// TrcInfo::first_time and otherwise ignored (DataRate sets the timing).
//
// Writing: PathFileType 4, tab-separated, a blank line after the X1 Y1 Z1 row
// (as OpenSim's example files), coordinates printed with 1 nm resolution in the
// chosen unit, missing samples as empty cells, Frame# from max(first_frame, 1),
// Time = first_time + i / frame_rate. read(write(x)) == x within 1e-9 m.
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

Status ParseTrc(const std::string& name, const std::string& text, MarkerTrajectories* out, TrcInfo* info = nullptr,
                const TrcReadOptions& options = {});
Status ReadTrc(const std::string& path, MarkerTrajectories* out, TrcInfo* info = nullptr,
               const TrcReadOptions& options = {});

struct TrcWriteOptions {
  std::string units = "mm";   // "mm" or "m"
  std::string up_axis = "Y";  // "Y" or "Z": the inverse of the reader's mapping
  double first_time = 0.0;    // seconds, the Time of the first row
};
// Asserts valid options (WriteTrc checks them and refuses instead). Labels that
// hold tabs/newlines or are empty are cleaned (WriteTrc refuses them).
std::string SerializeTrc(const MarkerTrajectories& markers, const std::string& file_name,
                         const TrcWriteOptions& options = {});
Status WriteTrc(const std::string& path, const MarkerTrajectories& markers, const TrcWriteOptions& options = {});

}  // namespace mocap
