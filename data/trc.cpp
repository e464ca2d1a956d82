#include "data/trc.h"

#include <cassert>
#include <cctype>
#include <charconv>
#include <climits>
#include <cmath>
#include <limits>
#include <map>
#include <string_view>
#include <vector>

#include "data/io.h"

namespace mocap {
namespace {

// File layout (Motion Analysis "track row column", as OpenSim reads and writes it):
//   1 PathFileType <3|4> (X/Y/Z) <file name>
//   2 header keys   (DataRate CameraRate NumFrames NumMarkers Units OrigDataRate ...)
//   3 header values (same order as line 2; the order itself is free)
//   4 Frame# Time <name1> "" "" <name2> "" "" ...
//   5 "" "" X1 Y1 Z1 X2 ...          (optional; skipped when it is not a data row)
//   6.. <frame number> <time s> x1 y1 z1 x2 ...   (blank lines anywhere are skipped)
// Cells are tab-separated, or whitespace-separated on a line without tabs (then a
// name cannot hold a space and a missing sample must be written NaN).
// A sample is missing when its three cells are all empty or all NaN; a sample
// with some but not all of its cells missing, or an infinite coordinate, is refused.

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> SplitLines(std::string_view text) {
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);  // UTF-8 BOM
  std::vector<std::string_view> lines;
  size_t start = 0;
  while (start < text.size()) {
    size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(start, end - start);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    lines.push_back(line);
    start = end + 1;
  }
  return lines;
}

void SplitCells(std::string_view line, std::vector<std::string_view>* cells) {
  cells->clear();
  if (line.find('\t') != std::string_view::npos) {
    size_t start = 0;
    while (true) {
      const size_t end = line.find('\t', start);
      cells->push_back(Trim(line.substr(start, end == std::string_view::npos ? end : end - start)));
      if (end == std::string_view::npos) break;
      start = end + 1;
    }
    return;
  }
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\r')) ++i;
    const size_t begin = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\r') ++i;
    if (i > begin) cells->push_back(line.substr(begin, i - begin));
  }
}

bool IsBlank(std::string_view line) { return Trim(line).empty(); }

// The whole cell must be a number (from_chars: locale-independent; accepts nan/inf).
bool ParseNumber(std::string_view cell, double* value) {
  if (!cell.empty() && cell.front() == '+') cell.remove_prefix(1);
  if (cell.empty()) return false;
  const auto [end, ec] = std::from_chars(cell.data(), cell.data() + cell.size(), *value);
  return ec == std::errc() && end == cell.data() + cell.size();
}

// A count in [0, INT_MAX], written as an integer ("151") or an integral float ("151.0").
bool ParseCount(std::string_view cell, int* value) {
  double v = 0;
  if (!ParseNumber(cell, &v) || !std::isfinite(v) || v < 0 || v > INT_MAX || v != std::floor(v)) return false;
  *value = static_cast<int>(v);
  return true;
}

std::string Lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

// Metres per file unit; 0 when the unit is unknown.
double MetresPerUnit(const std::string& units) {
  const std::string u = Lower(units);
  if (u == "mm" || u == "millimeters" || u == "millimetres") return 1e-3;
  if (u == "cm" || u == "centimeters" || u == "centimetres") return 1e-2;
  if (u == "m" || u == "meters" || u == "metres") return 1.0;
  return 0.0;
}

// Decimals that give 1 nm resolution in the file unit.
int DecimalsFor(double metres_per_unit) {
  if (metres_per_unit >= 1.0) return 9;
  if (metres_per_unit >= 1e-2) return 7;
  return 6;
}

void AppendFixed(std::string* out, double v, int decimals) {
  char buf[64];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed, decimals);
  if (ec == std::errc()) {
    out->append(buf, end);
  } else {
    out->append(std::to_string(v));  // |v| > 1e40 or so; Validate() keeps such values out of files
  }
}

void AppendShortest(std::string* out, double v) {
  char buf[64];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v);
  out->append(buf, ec == std::errc() ? end : buf);
}

std::string CleanLabel(const std::string& label, int index) {
  std::string out = label;
  for (char& c : out)
    if (c == '\t' || c == '\n' || c == '\r') c = ' ';
  const std::string_view trimmed = Trim(out);
  if (trimmed.empty()) return "marker_" + std::to_string(index + 1);
  return std::string(trimmed);
}

}  // namespace

Status ParseTrc(const std::string& name, const std::string& text, MarkerTrajectories* out, TrcInfo* info,
                const TrcReadOptions& options) {
  if (options.up_axis != "Y" && options.up_axis != "Z")
    return FileError(name, "options", "up_axis must be \"Y\" or \"Z\", got \"" + options.up_axis + "\"");
  const std::vector<std::string_view> lines = SplitLines(text);
  auto line_place = [](size_t index) { return "line " + std::to_string(index + 1); };
  if (lines.empty() || IsBlank(lines[0])) return FileError(name, "line 1", "empty file, not a TRC file");
  std::vector<std::string_view> cells;
  SplitCells(lines[0], &cells);
  if (cells.empty() || cells[0] != "PathFileType")
    return FileError(name, "line 1", "does not start with PathFileType: not a TRC file");
  if (cells.size() < 2 || (cells[1] != "3" && cells[1] != "4"))
    return FileError(name, "line 1", "unsupported PathFileType (expected 3 or 4)");
  if (lines.size() < 4) return FileError(name, "header", "file ends inside the header (fewer than 4 lines)");

  // Lines 2 and 3: key/value pairs, in whatever order the writer chose.
  std::vector<std::string_view> keys;
  SplitCells(lines[1], &keys);
  SplitCells(lines[2], &cells);
  std::map<std::string, std::string> header;
  for (size_t i = 0; i < keys.size() && i < cells.size(); ++i)
    if (!keys[i].empty()) header[std::string(keys[i])] = std::string(cells[i]);
  auto require = [&](const char* key, std::string* value) -> Status {
    auto it = header.find(key);
    if (it == header.end() || it->second.empty())
      return FileError(name, "header (lines 2-3)", std::string("no value for ") + key);
    *value = it->second;
    return Status::Ok();
  };
  std::string value;
  TrcInfo parsed;
  MOCAP_RETURN_IF_ERROR(require("DataRate", &value));
  if (!ParseNumber(value, &parsed.data_rate) || !std::isfinite(parsed.data_rate) || !(parsed.data_rate > 0))
    return FileError(name, "header (lines 2-3)", "DataRate '" + value + "' is not a positive number");
  parsed.camera_rate = parsed.data_rate;
  if (auto it = header.find("CameraRate"); it != header.end() && !it->second.empty()) {
    if (!ParseNumber(it->second, &parsed.camera_rate) || !std::isfinite(parsed.camera_rate))
      return FileError(name, "header (lines 2-3)", "CameraRate '" + it->second + "' is not a number");
  }
  MOCAP_RETURN_IF_ERROR(require("NumFrames", &value));
  if (!ParseCount(value, &parsed.num_frames))
    return FileError(name, "header (lines 2-3)", "NumFrames '" + value + "' is not a frame count");
  MOCAP_RETURN_IF_ERROR(require("NumMarkers", &value));
  if (!ParseCount(value, &parsed.num_markers))
    return FileError(name, "header (lines 2-3)", "NumMarkers '" + value + "' is not a marker count");
  MOCAP_RETURN_IF_ERROR(require("Units", &parsed.units));
  const double metres_per_unit = MetresPerUnit(parsed.units);
  if (metres_per_unit == 0.0)
    return FileError(name, "header (lines 2-3)", "unknown Units '" + parsed.units + "' (expected mm, cm or m)");

  // Line 4: names, each followed by two empty cells in the usual layout; any
  // run of empty cells (or none, or a missing trailing tab) is accepted.
  SplitCells(lines[3], &cells);
  if (cells.size() < 2 || Lower(cells[0]).rfind("frame", 0) != 0)
    return FileError(name, "line 4", "expected the name row (Frame# Time <marker names>)");
  std::vector<std::string> labels;
  for (size_t i = 2; i < cells.size(); ++i)
    if (!cells[i].empty()) labels.emplace_back(cells[i]);
  if (static_cast<int>(labels.size()) != parsed.num_markers)
    return FileError(name, "line 4",
                     "NumMarkers says " + std::to_string(parsed.num_markers) + ", the name row has " +
                         std::to_string(labels.size()) + " names");

  // Line 5 is the X1 Y1 Z1 row; a file without it goes straight to the data.
  size_t first_data = 4;
  if (first_data < lines.size()) {
    SplitCells(lines[first_data], &cells);
    double number = 0;
    const bool looks_like_data = !cells.empty() && ParseNumber(cells[0], &number);
    if (!looks_like_data) ++first_data;
  }

  const int markers = parsed.num_markers;
  const size_t expected_cells = 2 + 3 * static_cast<size_t>(markers);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  // Rows are bounded by the lines present, never by NumFrames.
  std::vector<Eigen::Vector3d> positions;
  std::vector<SampleState> states;
  int rows = 0;
  int first_frame_number = 0;
  for (size_t li = first_data; li < lines.size(); ++li) {
    if (IsBlank(lines[li])) continue;
    SplitCells(lines[li], &cells);
    if (cells.size() < expected_cells)
      return FileError(name, line_place(li),
                       "frame row has " + std::to_string(cells.size()) + " cells, expected " +
                           std::to_string(expected_cells) + " (Frame#, Time, 3 per marker)");
    double frame_number = 0, time = 0;
    if (!ParseNumber(cells[0], &frame_number) || !std::isfinite(frame_number))
      return FileError(name, line_place(li), "Frame# '" + std::string(cells[0]) + "' is not a number");
    if (!ParseNumber(cells[1], &time) || !std::isfinite(time))
      return FileError(name, line_place(li), "Time '" + std::string(cells[1]) + "' is not a finite number");
    if (rows == 0) {
      parsed.first_time = time;
      first_frame_number = std::abs(frame_number) < INT_MAX ? static_cast<int>(frame_number) : 0;
    }
    for (int m = 0; m < markers; ++m) {
      Eigen::Vector3d p;
      int present = 0;
      for (int k = 0; k < 3; ++k) {
        const std::string_view cell = cells[2 + 3 * static_cast<size_t>(m) + k];
        if (cell.empty()) {
          p[k] = nan;
          continue;
        }
        if (!ParseNumber(cell, &p[k]))
          return FileError(name, line_place(li),
                           "marker '" + labels[m] + "': '" + std::string(cell) + "' is not a number");
        if (std::isinf(p[k])) return FileError(name, line_place(li), "marker '" + labels[m] + "': infinite coordinate");
        if (!std::isnan(p[k])) ++present;
      }
      if (present != 0 && present != 3)
        return FileError(name, line_place(li),
                         "marker '" + labels[m] + "': sample is partly missing (some of x, y, z empty or NaN)");
      if (present == 3) {
        Eigen::Vector3d q = p * metres_per_unit;
        if (options.up_axis == "Z") q = Eigen::Vector3d(q.x(), q.z(), -q.y());
        positions.push_back(q);
        states.push_back(SampleState::kMeasured);
      } else {
        positions.push_back(Eigen::Vector3d::Constant(nan));
        states.push_back(SampleState::kMissing);
      }
    }
    ++rows;
  }
  if (rows != parsed.num_frames)
    return FileError(
        name, "data",
        "NumFrames says " + std::to_string(parsed.num_frames) + ", the file has " + std::to_string(rows) + " rows");

  MarkerTrajectories result;
  result.frame_rate = parsed.data_rate;
  result.first_frame = first_frame_number;
  result.num_frames = rows;
  result.labels = std::move(labels);
  result.positions = std::move(positions);
  result.states = std::move(states);
  result.source_units = parsed.units;
  result.source_up_axis = options.up_axis;
  if (Status s = result.Validate(); !s.ok()) return FileError(name, "", s.message());
  *out = std::move(result);
  if (info) *info = parsed;
  return Status::Ok();
}

Status ReadTrc(const std::string& path, MarkerTrajectories* out, TrcInfo* info, const TrcReadOptions& options) {
  std::string text;
  MOCAP_RETURN_IF_ERROR(ReadFileText(path, &text));
  return ParseTrc(path, text, out, info, options);
}

std::string SerializeTrc(const MarkerTrajectories& markers, const std::string& file_name,
                         const TrcWriteOptions& options) {
  const double metres_per_unit = MetresPerUnit(options.units);
  assert(metres_per_unit > 0 && "TrcWriteOptions::units must be mm, cm or m");
  assert((options.up_axis == "Y" || options.up_axis == "Z") && "TrcWriteOptions::up_axis must be Y or Z");
  const double unit_scale = metres_per_unit > 0 ? 1.0 / metres_per_unit : 1000.0;
  const int decimals = DecimalsFor(metres_per_unit > 0 ? metres_per_unit : 1e-3);
  const int first_frame = markers.first_frame >= 1 ? markers.first_frame : 1;
  const int n = markers.num_markers();

  std::string out;
  out.reserve(256 + static_cast<size_t>(markers.num_frames) * (24 + 3 * 16 * static_cast<size_t>(n)));
  out += "PathFileType\t4\t(X/Y/Z)\t" + CleanLabel(file_name, 0) + "\n";
  out += "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n";
  AppendShortest(&out, markers.frame_rate);
  out += '\t';
  AppendShortest(&out, markers.frame_rate);
  out += '\t' + std::to_string(markers.num_frames) + '\t' + std::to_string(n) + '\t' + options.units + '\t';
  AppendShortest(&out, markers.frame_rate);
  out += '\t' + std::to_string(first_frame) + '\t' + std::to_string(markers.num_frames) + '\n';
  out += "Frame#\tTime";
  for (int m = 0; m < n; ++m) out += '\t' + CleanLabel(markers.labels[m], m) + "\t\t";
  out += "\n\t";
  for (int m = 1; m <= n; ++m) {
    const std::string i = std::to_string(m);
    out += "\tX" + i + "\tY" + i + "\tZ" + i;
  }
  out += "\n\n";
  for (int f = 0; f < markers.num_frames; ++f) {
    out += std::to_string(first_frame + f);
    out += '\t';
    AppendShortest(&out, options.first_time + f / markers.frame_rate);
    for (int m = 0; m < n; ++m) {
      if (!markers.valid(f, m)) {
        out += "\t\t\t";
        continue;
      }
      const Eigen::Vector3d& p = markers.position(f, m);
      // Inverse of the reader's Z-up mapping (x, y, z)_file -> (x, z, -y)_ours.
      const Eigen::Vector3d q = options.up_axis == "Z" ? Eigen::Vector3d(p.x(), -p.z(), p.y()) : p;
      for (int k = 0; k < 3; ++k) {
        out += '\t';
        AppendFixed(&out, q[k] * unit_scale, decimals);
      }
    }
    out += '\n';
  }
  return out;
}

Status WriteTrc(const std::string& path, const MarkerTrajectories& markers, const TrcWriteOptions& options) {
  if (MetresPerUnit(options.units) == 0.0)
    return FileError(path, "options", "units must be mm, cm or m, got \"" + options.units + "\"");
  if (options.up_axis != "Y" && options.up_axis != "Z")
    return FileError(path, "options", "up_axis must be \"Y\" or \"Z\", got \"" + options.up_axis + "\"");
  if (!std::isfinite(options.first_time)) return FileError(path, "options", "first_time is not finite");
  if (Status s = markers.Validate(); !s.ok()) return FileError(path, "markers", s.message());
  for (int m = 0; m < markers.num_markers(); ++m)
    if (CleanLabel(markers.labels[m], m) != markers.labels[m])
      return FileError(path, "markers",
                       "label '" + markers.labels[m] + "' is empty, has surrounding spaces, or holds a tab or newline");
  for (size_t i = 0; i < markers.positions.size(); ++i)
    if (markers.states[i] != SampleState::kMissing && markers.positions[i].cwiseAbs().maxCoeff() > 1e9)
      return FileError(path, "markers", "a position is farther than 1e9 m from the origin");
  const size_t slash = path.find_last_of('/');
  return WriteFileAtomic(path,
                         SerializeTrc(markers, slash == std::string::npos ? path : path.substr(slash + 1), options));
}

}  // namespace mocap
