#include "app/svg_plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace mocap::app {
namespace {

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", v);
  return buf;
}

// A tick label: as few digits as the step needs.
std::string TickLabel(double v, double step) {
  char buf[32];
  const int digits = step >= 1 ? 0 : std::min(6, static_cast<int>(std::ceil(-std::log10(step) - 1e-9)));
  std::snprintf(buf, sizeof buf, "%.*f", digits, std::abs(v) < 1e-12 * std::max(1.0, step) ? 0.0 : v);
  return buf;
}

struct Frame {  // the plot area inside the margins, in SVG pixels (title row, legend row, then the plot)
  double left = 56, right = 0, top = 42, bottom = 0;
  double x0 = 0, x1 = 1, y0 = 0, y1 = 1;
  double X(double x) const { return left + (x - x0) / (x1 - x0) * (right - left); }
  double Y(double y) const { return bottom - (y - y0) / (y1 - y0) * (bottom - top); }
};

std::string Open(int width, int height, const std::string& title) {
  std::string s = "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + std::to_string(width) + "\" height=\"" +
                  std::to_string(height) + "\" viewBox=\"0 0 " + std::to_string(width) + " " + std::to_string(height) +
                  "\" font-family=\"sans-serif\" font-size=\"11\" role=\"img\">";
  s += "<title>" + XmlEscape(title) + "</title>";
  s += "<text x=\"8\" y=\"16\" font-size=\"13\" font-weight=\"bold\">" + XmlEscape(title) + "</text>";
  return s;
}

// Axes, grid and tick labels; returns the y range actually used.
std::string Axes(Frame* f, const std::string& x_label, const std::string& y_label, bool x_ticks) {
  std::string s;
  const std::vector<double> yt = NiceTicks(f->y0, f->y1);
  if (yt.size() >= 2) {
    f->y0 = std::min(f->y0, yt.front());
    f->y1 = std::max(f->y1, yt.back());
  }
  const double ystep = yt.size() >= 2 ? yt[1] - yt[0] : 1;
  for (double v : yt) {
    s += "<line x1=\"" + Num(f->left) + "\" x2=\"" + Num(f->right) + "\" y1=\"" + Num(f->Y(v)) + "\" y2=\"" +
         Num(f->Y(v)) + "\" stroke=\"#e4e4e4\"/>";
    s += "<text x=\"" + Num(f->left - 4) + "\" y=\"" + Num(f->Y(v) + 4) + "\" text-anchor=\"end\">" +
         TickLabel(v, ystep) + "</text>";
  }
  if (x_ticks) {
    const std::vector<double> xt = NiceTicks(f->x0, f->x1, 8);
    const double xstep = xt.size() >= 2 ? xt[1] - xt[0] : 1;
    for (double v : xt) {
      if (v < f->x0 - 1e-9 || v > f->x1 + 1e-9) continue;
      s += "<line x1=\"" + Num(f->X(v)) + "\" x2=\"" + Num(f->X(v)) + "\" y1=\"" + Num(f->bottom) + "\" y2=\"" +
           Num(f->bottom + 4) + "\" stroke=\"#444\"/>";
      s += "<text x=\"" + Num(f->X(v)) + "\" y=\"" + Num(f->bottom + 15) + "\" text-anchor=\"middle\">" +
           TickLabel(v, xstep) + "</text>";
    }
  }
  s += "<rect x=\"" + Num(f->left) + "\" y=\"" + Num(f->top) + "\" width=\"" + Num(f->right - f->left) +
       "\" height=\"" + Num(f->bottom - f->top) + "\" fill=\"none\" stroke=\"#444\"/>";
  if (!x_label.empty())
    s += "<text x=\"" + Num(0.5 * (f->left + f->right)) + "\" y=\"" + Num(f->bottom + 29) +
         "\" text-anchor=\"middle\">" + XmlEscape(x_label) + "</text>";
  if (!y_label.empty())
    s += "<text transform=\"translate(12 " + Num(0.5 * (f->top + f->bottom)) +
         ") rotate(-90)\" text-anchor=\"middle\">" + XmlEscape(y_label) + "</text>";
  return s;
}

std::string Legend(const std::vector<LineSeries>& series, double x, double y) {
  std::string s;
  for (size_t i = 0; i < series.size(); ++i) {
    const std::string c = series[i].color.empty() ? SeriesColor(static_cast<int>(i)) : series[i].color;
    s += "<line x1=\"" + Num(x) + "\" x2=\"" + Num(x + 18) + "\" y1=\"" + Num(y - 4) + "\" y2=\"" + Num(y - 4) +
         "\" stroke=\"" + c + "\" stroke-width=\"2\"" + (series[i].dashed ? " stroke-dasharray=\"4 3\"" : "") + "/>";
    s += "<text x=\"" + Num(x + 22) + "\" y=\"" + Num(y) + "\">" + XmlEscape(series[i].name) + "</text>";
    x += 30 + 6.5 * series[i].name.size();
  }
  return s;
}

std::string HLine(const Frame& f, double v, const std::string& label) {
  if (!std::isfinite(v)) return "";
  return "<line x1=\"" + Num(f.left) + "\" x2=\"" + Num(f.right) + "\" y1=\"" + Num(f.Y(v)) + "\" y2=\"" + Num(f.Y(v)) +
         "\" stroke=\"#c00\" stroke-dasharray=\"6 3\"/><text x=\"" + Num(f.right - 4) + "\" y=\"" + Num(f.Y(v) - 4) +
         "\" text-anchor=\"end\" fill=\"#c00\">" + XmlEscape(label) + "</text>";
}

void Range(double v, double* lo, double* hi) {
  if (!std::isfinite(v)) return;
  *lo = std::min(*lo, v);
  *hi = std::max(*hi, v);
}

void PadRange(double* lo, double* hi) {
  if (!(*lo <= *hi)) *lo = 0, *hi = 1;
  if (*hi - *lo < 1e-12) {
    const double d = std::max(1e-3, std::abs(*hi) * 0.1);
    *lo -= d, *hi += d;
  }
}

// Dark blue -> teal -> yellow, t in [0, 1].
std::string Ramp(double t) {
  t = std::clamp(t, 0.0, 1.0);
  const double stops[3][3] = {{48, 18, 100}, {33, 145, 140}, {253, 231, 37}};
  const double u = t * 2;
  const int k = std::min(1, static_cast<int>(u));
  const double w = u - k;
  char buf[16];
  std::snprintf(buf, sizeof buf, "#%02x%02x%02x", static_cast<int>(stops[k][0] + w * (stops[k + 1][0] - stops[k][0])),
                static_cast<int>(stops[k][1] + w * (stops[k + 1][1] - stops[k][1])),
                static_cast<int>(stops[k][2] + w * (stops[k + 1][2] - stops[k][2])));
  return buf;
}

}  // namespace

std::string SeriesColor(int i) {
  static const char* kColors[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
                                  "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"};
  return kColors[((i % 10) + 10) % 10];
}

std::string XmlEscape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&#39;";
        break;
      default:
        // Control characters are not allowed in XML 1.0 text.
        out += (static_cast<unsigned char>(c) < 0x20 && c != '\n' && c != '\t') ? ' ' : c;
    }
  }
  return out;
}

std::vector<double> NiceTicks(double lo, double hi, int target) {
  std::vector<double> ticks;
  if (!std::isfinite(lo) || !std::isfinite(hi) || target < 1) return ticks;
  if (hi < lo) std::swap(lo, hi);
  if (hi - lo < 1e-12) {
    ticks.push_back(lo);
    return ticks;
  }
  const double raw = (hi - lo) / target;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * mag >= raw) {
      step = m * mag;
      break;
    }
  const double first = std::floor(lo / step + 1e-9) * step;
  for (double v = first; v <= hi + step * (1 - 1e-9) && ticks.size() < 64; v += step) ticks.push_back(v);
  return ticks;
}

std::string RenderLineChart(const LineChart& c) {
  Frame f;
  f.right = c.width - 12;
  f.bottom = c.height - 40;
  double xlo = 1e300, xhi = -1e300, ylo = 1e300, yhi = -1e300;
  for (const LineSeries& s : c.series)
    for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i)
      if (std::isfinite(s.y[i])) Range(s.x[i], &xlo, &xhi), Range(s.y[i], &ylo, &yhi);
  Range(c.hline, &ylo, &yhi);
  PadRange(&xlo, &xhi);
  PadRange(&ylo, &yhi);
  if (std::isfinite(c.y_min)) ylo = c.y_min;
  if (std::isfinite(c.y_max)) yhi = c.y_max;
  f.x0 = xlo, f.x1 = xhi, f.y0 = ylo, f.y1 = yhi;
  std::string s = Open(c.width, c.height, c.title);
  s += Axes(&f, c.x_label, c.y_label, true);
  for (size_t b = 0; b < c.bands.size(); ++b) {
    const double a = std::max(f.x0, c.bands[b].first), e = std::min(f.x1, c.bands[b].second);
    if (!(e >= a)) continue;
    const std::string col = b < c.band_colors.size() ? c.band_colors[b] : "#000";
    s += "<rect x=\"" + Num(f.X(a)) + "\" y=\"" + Num(f.top) + "\" width=\"" + Num(std::max(1.0, f.X(e) - f.X(a))) +
         "\" height=\"" + Num(f.bottom - f.top) + "\" fill=\"" + col + "\" fill-opacity=\"0.12\"/>";
  }
  for (size_t k = 0; k < c.series.size(); ++k) {
    const LineSeries& ls = c.series[k];
    const std::string col = ls.color.empty() ? SeriesColor(static_cast<int>(k)) : ls.color;
    std::string d;
    bool pen = false;
    for (size_t i = 0; i < ls.x.size() && i < ls.y.size(); ++i) {
      if (!std::isfinite(ls.y[i]) || !std::isfinite(ls.x[i])) {
        pen = false;
        continue;
      }
      const double y = std::clamp(ls.y[i], f.y0, f.y1);
      d += (pen ? "L" : "M") + Num(f.X(ls.x[i])) + " " + Num(f.Y(y));
      pen = true;
    }
    if (d.empty()) continue;
    s += "<path d=\"" + d + "\" fill=\"none\" stroke=\"" + col + "\" stroke-width=\"1.5\"" +
         (ls.dashed ? " stroke-dasharray=\"5 3\"" : "") + "/>";
  }
  s += HLine(f, c.hline, c.hline_label);
  s += Legend(c.series, f.left, 32);
  return s + "</svg>";
}

std::string RenderBarChart(const BarChart& c) {
  Frame f;
  f.right = c.width - 12;
  f.bottom = c.height - 48;
  double ylo = 0, yhi = -1e300;
  for (const LineSeries& s : c.series)
    for (double v : s.y) Range(v, &ylo, &yhi);
  Range(c.hline, &ylo, &yhi);
  PadRange(&ylo, &yhi);
  f.x0 = 0, f.x1 = std::max<size_t>(1, c.categories.size());
  f.y0 = ylo, f.y1 = yhi;
  std::string s = Open(c.width, c.height, c.title);
  s += Axes(&f, "", c.y_label, false);
  const double slot = (f.right - f.left) / f.x1;
  const size_t ns = std::max<size_t>(1, c.series.size());
  const double bar = 0.8 * slot / ns;
  const bool rotate = slot < 40;
  for (size_t i = 0; i < c.categories.size(); ++i) {
    for (size_t k = 0; k < c.series.size(); ++k) {
      if (i >= c.series[k].y.size() || !std::isfinite(c.series[k].y[i])) continue;
      const double v = c.series[k].y[i];
      const std::string col = c.series[k].color.empty() ? SeriesColor(static_cast<int>(k)) : c.series[k].color;
      const double x = f.left + i * slot + 0.1 * slot + k * bar;
      const double y = f.Y(std::max(0.0, v)), y0 = f.Y(std::min(0.0, v));
      s += "<rect x=\"" + Num(x) + "\" y=\"" + Num(y) + "\" width=\"" + Num(std::max(1.0, bar - 1)) + "\" height=\"" +
           Num(std::max(0.5, y0 - y)) + "\" fill=\"" + col + "\"><title>" + XmlEscape(c.categories[i]) + " " +
           XmlEscape(c.series[k].name) + ": " + TickLabel(v, 0.001) + "</title></rect>";
    }
    const double cx = f.left + (i + 0.5) * slot;
    if (rotate)
      s += "<text transform=\"translate(" + Num(cx + 3) + " " + Num(f.bottom + 6) + ") rotate(60)\" font-size=\"9\">" +
           XmlEscape(c.categories[i]) + "</text>";
    else
      s += "<text x=\"" + Num(cx) + "\" y=\"" + Num(f.bottom + 15) + "\" text-anchor=\"middle\">" +
           XmlEscape(c.categories[i]) + "</text>";
  }
  s += HLine(f, c.hline, c.hline_label);
  if (c.series.size() > 1 || (!c.series.empty() && !c.series[0].name.empty())) s += Legend(c.series, f.left, 32);
  return s + "</svg>";
}

std::string RenderHeatmap(const Heatmap& m) {
  const int n_rows = static_cast<int>(m.rows.size());
  const double left = 64, right = m.width - (m.legend.empty() ? 70 : 12), top = m.legend.empty() ? 28 : 42;
  const double bottom = top + n_rows * m.row_height;
  const int height = static_cast<int>(bottom + 44);
  std::string s = Open(m.width, height, m.title);
  const int cols = std::max(1, m.columns);
  const double cw = (right - left) / cols;
  const bool categorical = !m.legend.empty();
  const double span = m.v_max > m.v_min ? m.v_max - m.v_min : 1.0;
  constexpr int kSteps = 24;  // continuous values are drawn in this many colour steps
  auto key = [&](double v) -> int {
    if (!std::isfinite(v)) return -1;
    if (categorical) {
      const int k = static_cast<int>(v);
      return k >= 0 && k < static_cast<int>(m.legend.size()) ? k : -1;
    }
    return std::clamp(static_cast<int>((v - m.v_min) / span * kSteps), 0, kSteps - 1);
  };
  auto color = [&](int k) -> std::string {
    if (k < 0) return categorical ? "" : "#d0d0d0";
    return categorical ? m.legend[k].second : Ramp((k + 0.5) / kSteps);
  };
  for (int r = 0; r < n_rows; ++r) {
    const double y = top + r * m.row_height;
    s += "<text x=\"" + Num(left - 4) + "\" y=\"" + Num(y + m.row_height - 1) + "\" text-anchor=\"end\" font-size=\"" +
         std::to_string(std::min(10, m.row_height - 2)) + "\">" + XmlEscape(m.rows[r]) + "</text>";
    for (int c = 0; c < m.columns;) {
      const size_t idx = static_cast<size_t>(r) * m.columns + c;
      const int k = idx < m.values.size() ? key(m.values[idx]) : -1;
      int e = c + 1;
      while (e < m.columns) {
        const size_t j = static_cast<size_t>(r) * m.columns + e;
        if ((j < m.values.size() ? key(m.values[j]) : -1) != k) break;
        ++e;
      }
      const std::string col = color(k);
      if (!col.empty())
        s += "<rect x=\"" + Num(left + c * cw) + "\" y=\"" + Num(y) + "\" width=\"" + Num((e - c) * cw + 0.3) +
             "\" height=\"" + std::to_string(m.row_height - 1) + "\" fill=\"" + col + "\"/>";
      c = e;
    }
  }
  s += "<rect x=\"" + Num(left) + "\" y=\"" + Num(top) + "\" width=\"" + Num(right - left) + "\" height=\"" +
       Num(bottom - top) + "\" fill=\"none\" stroke=\"#444\"/>";
  // x axis in the caller's units
  const double x_end = m.x0 + cols * m.x_step;
  const std::vector<double> xt = NiceTicks(m.x0, x_end, 8);
  const double xstep = xt.size() >= 2 ? xt[1] - xt[0] : 1;
  for (double v : xt) {
    if (v < m.x0 - 1e-9 || v > x_end + 1e-9) continue;
    const double x = left + (v - m.x0) / (x_end - m.x0) * (right - left);
    s += "<line x1=\"" + Num(x) + "\" x2=\"" + Num(x) + "\" y1=\"" + Num(bottom) + "\" y2=\"" + Num(bottom + 4) +
         "\" stroke=\"#444\"/><text x=\"" + Num(x) + "\" y=\"" + Num(bottom + 15) + "\" text-anchor=\"middle\">" +
         TickLabel(v, xstep) + "</text>";
  }
  if (!m.x_label.empty())
    s += "<text x=\"" + Num(0.5 * (left + right)) + "\" y=\"" + Num(bottom + 30) + "\" text-anchor=\"middle\">" +
         XmlEscape(m.x_label) + "</text>";
  if (categorical) {
    double x = left;
    for (const auto& [name, col] : m.legend) {
      s += "<rect x=\"" + Num(x) + "\" y=\"23\" width=\"12\" height=\"10\" fill=\"" + col + "\"/><text x=\"" +
           Num(x + 16) + "\" y=\"32\">" + XmlEscape(name) + "</text>";
      x += 28 + 6.5 * name.size();
    }
  } else {
    // colour bar at the right
    const double bx = right + 10, bh = std::max(40.0, bottom - top);
    for (int k = 0; k < kSteps; ++k)
      s += "<rect x=\"" + Num(bx) + "\" y=\"" + Num(top + bh * (kSteps - 1 - k) / kSteps) +
           "\" width=\"12\" height=\"" + Num(bh / kSteps + 0.5) + "\" fill=\"" + Ramp((k + 0.5) / kSteps) + "\"/>";
    s += "<text x=\"" + Num(bx + 15) + "\" y=\"" + Num(top + 9) + "\">" + TickLabel(m.v_max, span / 10) + "</text>";
    s += "<text x=\"" + Num(bx + 15) + "\" y=\"" + Num(top + bh) + "\">" + TickLabel(m.v_min, span / 10) + "</text>";
    s += "<text x=\"" + Num(bx) + "\" y=\"" + Num(top + bh + 14) + "\">" + XmlEscape(m.unit) + "</text>";
  }
  return s + "</svg>";
}

}  // namespace mocap::app
