// OpenSim storage files (.mot / .sto, version 1 text): a header ending in
// "endheader", a tab-separated column row starting with "time", then one row
// per time. Values are kept as the file holds them (degrees stay degrees when
// inDegrees=yes); the caller converts.
//
// Reading refuses, with "NAME: line N: CAUSE": no "endheader", a first column
// that is not "time", nColumns / nRows disagreeing with the columns / rows
// present, a row with the wrong number of cells, a cell that is not a finite
// number, times that decrease. Allocation is bounded by the text size.
// Writing: OpenSim's layout (name line, version=1, nRows, nColumns, inDegrees,
// endheader), %.8f cells, through WriteFileAtomic. read(write(t)) == t to 1e-8.
#pragma once

#include <string>
#include <vector>

#include "data/status.h"

namespace mocap {

struct MotTable {
  std::string name = "Coordinates";  // the first header line
  bool in_degrees = false;
  std::vector<std::string> columns;  // without the leading "time"
  std::vector<double> times;         // s
  std::vector<double> values;        // row-major: times.size() x columns.size()

  int num_rows() const { return static_cast<int>(times.size()); }
  int num_columns() const { return static_cast<int>(columns.size()); }
  double at(int row, int column) const { return values[static_cast<size_t>(row) * columns.size() + column]; }
  int Find(const std::string& column) const;  // -1 if absent
};

Status ParseMot(const std::string& name, const std::string& text, MotTable* table);
Status ReadMot(const std::string& path, MotTable* table);
std::string SerializeMot(const MotTable& table);
// Refuses a table whose values do not match its rows x columns, or a column name with tabs/newlines.
Status WriteMot(const std::string& path, const MotTable& table);

}  // namespace mocap
