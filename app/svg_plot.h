// Small inline-SVG charts for report.html: a line chart, a bar chart and a
// heatmap / timeline. Each Render* returns one self-contained <svg> element
// (no scripts, no external fonts or files) sized in CSS pixels. Values are in
// whatever unit the caller labels; NaN marks a missing value (a break in a
// line, a blank bar, a grey cell). Text is XML-escaped here.
#pragma once

#include <limits>
#include <string>
#include <utility>
#include <vector>

namespace mocap::app {

// "#1f77b4", ...: the colour of series i (cycles).
std::string SeriesColor(int i);

// Escapes & < > " ' for XML text and attribute values.
std::string XmlEscape(const std::string& text);

// About `target` round tick values (1, 2, 5 x 10^k steps) covering [lo, hi].
std::vector<double> NiceTicks(double lo, double hi, int target = 5);

struct LineSeries {
  std::string name;
  std::vector<double> x, y;  // same length; NaN y breaks the line
  std::string color;         // empty: SeriesColor(index)
  bool dashed = false;
};

struct LineChart {
  std::string title, x_label, y_label;
  int width = 900, height = 230;
  std::vector<LineSeries> series;
  // Shaded x ranges drawn behind the lines (e.g. foot contacts), with the colour of each.
  std::vector<std::pair<double, double>> bands;
  std::vector<std::string> band_colors;  // one per band; empty: light grey
  // A horizontal budget line; NaN: none.
  double hline = std::numeric_limits<double>::quiet_NaN();
  std::string hline_label;
  // Fixed y range; NaN: from the data (and the budget line), padded.
  double y_min = std::numeric_limits<double>::quiet_NaN(), y_max = std::numeric_limits<double>::quiet_NaN();
};
std::string RenderLineChart(const LineChart& chart);

struct BarChart {
  std::string title, y_label;
  int width = 640, height = 220;
  std::vector<std::string> categories;
  // Grouped bars: one value per category in each series.
  std::vector<LineSeries> series;                           // only name, y and color are used
  double hline = std::numeric_limits<double>::quiet_NaN();  // budget line; NaN: none
  std::string hline_label;
};
std::string RenderBarChart(const BarChart& chart);

// Rows x columns of cells. Categorical when `legend` is given: cell values are
// indices into it (NaN or out of range: blank). Continuous otherwise: values
// in [v_min, v_max] map to a dark-blue..yellow ramp, NaN to grey, with a colour
// bar labelled `unit`. Equal neighbouring cells are merged into one rectangle
// per run, so a clip of thousands of frames stays small.
struct Heatmap {
  std::string title, x_label, unit;
  int width = 900;
  int row_height = 11;
  std::vector<std::string> rows;
  int columns = 0;
  std::vector<double> values;                               // row-major, rows.size() * columns
  double x0 = 0, x_step = 1;                                // x value of column c: x0 + c * x_step (for the axis)
  std::vector<std::pair<std::string, std::string>> legend;  // (name, colour) for categorical
  double v_min = 0, v_max = 1;
};
std::string RenderHeatmap(const Heatmap& map);

}  // namespace mocap::app
