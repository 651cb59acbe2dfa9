#pragma once
// Learning curves as a standalone SVG (no GUI or plotting library): one line per series
// with an optional shaded band (min-max or +-std over seeds), axes with "nice" ticks, grid,
// and a legend. Also histograms of several groups on shared bins (render_histogram_svg).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "otdf/core/atomic_file.hpp"
#include "otdf/core/error.hpp"

namespace otdf::io {

struct Series {
  std::string label;
  std::vector<double> x, y;
  std::vector<double> lo, hi;  // band around y (both empty = no band)
};

struct PlotOptions {
  std::string title = "Learning curves";
  std::string x_label = "gradient step";
  std::string y_label = "normalized target score";
  int width = 860, height = 520;
  std::vector<double> hlines;  // dashed horizontal reference lines (e.g. a target return)
};

namespace detail {

inline std::string xml_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&apos;"; break;
      default: out += c;
    }
  }
  return out;
}

inline std::string fmt(double v, int digits = 6) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

// Tick positions at 1, 2 or 5 x 10^k covering [lo, hi] with about `target` intervals.
inline std::vector<double> nice_ticks(double lo, double hi, int target = 6) {
  if (!(hi > lo)) {
    lo -= 1;
    hi += 1;
  }
  const double raw = (hi - lo) / target;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * mag >= raw) {
      step = m * mag;
      break;
    }
  std::vector<double> t;
  for (double v = std::ceil(lo / step - 1e-9) * step; v <= hi + 1e-9 * step; v += step)
    t.push_back(std::fabs(v) < 1e-12 * step ? 0.0 : v);
  return t;
}

inline const char* palette(std::size_t i) {
  static const char* colors[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd",
                                 "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"};
  return colors[i % 10];
}

// The XML declaration, the <svg> element, a white background and the title centred at title_x.
inline std::string svg_open(double W, double H, double title_x, const std::string& title) {
  std::string o = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  o += "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + fmt(W) + "\" height=\"" + fmt(H) + "\" viewBox=\"0 0 " +
       fmt(W) + " " + fmt(H) + "\" font-family=\"sans-serif\" font-size=\"12\">\n";
  o += "<rect x=\"0\" y=\"0\" width=\"" + fmt(W) + "\" height=\"" + fmt(H) + "\" fill=\"white\"/>\n";
  o += "<text x=\"" + fmt(title_x) + "\" y=\"24\" text-anchor=\"middle\" font-size=\"15\">" + xml_escape(title) +
       "</text>\n";
  return o;
}

// The plot area of a figure and its y range.
struct Frame {
  double left, top, width, height, figure_height, y_lo, y_hi;
};

// Tick labels (y ticks outside the range skipped), the frame and the axis titles: what the
// curve and the histogram writers draw alike.
template <class PX, class PY>
void axes(std::string& o, const Frame& f, const std::vector<double>& xt, const std::vector<double>& yt, PX px, PY py,
          const std::string& x_label, const std::string& y_label) {
  o += "<g fill=\"#333\">\n";
  for (double t : xt)
    o += "<text x=\"" + fmt(px(t)) + "\" y=\"" + fmt(f.top + f.height + 18) + "\" text-anchor=\"middle\">" +
         fmt(t, 4) + "</text>\n";
  for (double t : yt)
    if (t >= f.y_lo && t <= f.y_hi)
      o += "<text x=\"" + fmt(f.left - 8) + "\" y=\"" + fmt(py(t) + 4) + "\" text-anchor=\"end\">" + fmt(t, 4) +
           "</text>\n";
  o += "</g>\n";
  o += "<rect x=\"" + fmt(f.left) + "\" y=\"" + fmt(f.top) + "\" width=\"" + fmt(f.width) + "\" height=\"" +
       fmt(f.height) + "\" fill=\"none\" stroke=\"#333\"/>\n";
  o += "<text x=\"" + fmt(f.left + f.width / 2) + "\" y=\"" + fmt(f.figure_height - 16) + "\" text-anchor=\"middle\">" +
       xml_escape(x_label) + "</text>\n";
  o += "<text x=\"18\" y=\"" + fmt(f.top + f.height / 2) + "\" text-anchor=\"middle\" transform=\"rotate(-90 18 " +
       fmt(f.top + f.height / 2) + ")\">" + xml_escape(y_label) + "</text>\n";
}

}  // namespace detail

inline std::string render_svg(const std::vector<Series>& series, const PlotOptions& opt = {}) {
  using detail::fmt;
  double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, y0 = x0, y1 = -x0;
  auto widen = [](double v, double& a, double& b) {
    if (std::isfinite(v)) {
      a = std::min(a, v);
      b = std::max(b, v);
    }
  };
  for (const auto& s : series) {
    if (s.x.size() != s.y.size() || (!s.lo.empty() && s.lo.size() != s.x.size()) ||
        (!s.hi.empty() && s.hi.size() != s.x.size()) || s.lo.size() != s.hi.size())
      throw InvalidArgument("plot series '" + s.label + "': x, y, lo and hi must have equal lengths");
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      widen(s.x[i], x0, x1);
      widen(s.y[i], y0, y1);
      if (!s.lo.empty()) {
        widen(s.lo[i], y0, y1);
        widen(s.hi[i], y0, y1);
      }
    }
  }
  for (double h : opt.hlines) widen(h, y0, y1);
  if (!std::isfinite(x0)) x0 = 0, x1 = 1, y0 = 0, y1 = 1;
  const auto xt = detail::nice_ticks(x0, x1), yt = detail::nice_ticks(y0, y1);
  const double xa = std::min(x0, xt.front()), xb = std::max(x1, xt.back());
  const double ya = std::min(y0, yt.front()), yb = std::max(y1, yt.back());

  const double W = opt.width, H = opt.height, left = 78, right = 220, top = 44, bottom = 60;
  const double pw = W - left - right, ph = H - top - bottom;
  auto px = [&](double x) { return left + (xb > xa ? (x - xa) / (xb - xa) : 0.5) * pw; };
  auto py = [&](double y) { return top + ph - (yb > ya ? (y - ya) / (yb - ya) : 0.5) * ph; };

  std::string o = detail::svg_open(W, H, left + pw / 2, opt.title);
  // grid and ticks
  o += "<g stroke=\"#e0e0e0\" stroke-width=\"1\">\n";
  for (double t : xt) o += "<line x1=\"" + fmt(px(t)) + "\" y1=\"" + fmt(top) + "\" x2=\"" + fmt(px(t)) + "\" y2=\"" + fmt(top + ph) + "\"/>\n";
  for (double t : yt) o += "<line x1=\"" + fmt(left) + "\" y1=\"" + fmt(py(t)) + "\" x2=\"" + fmt(left + pw) + "\" y2=\"" + fmt(py(t)) + "\"/>\n";
  o += "</g>\n";
  detail::axes(o, {left, top, pw, ph, H, ya, yb}, xt, yt, px, py, opt.x_label, opt.y_label);
  for (double h : opt.hlines)
    if (std::isfinite(h))
      o += "<line x1=\"" + fmt(left) + "\" y1=\"" + fmt(py(h)) + "\" x2=\"" + fmt(left + pw) + "\" y2=\"" + fmt(py(h)) +
           "\" stroke=\"#777\" stroke-dasharray=\"6,4\"/>\n";
  // bands first, then lines on top
  for (std::size_t k = 0; k < series.size(); ++k) {
    const auto& s = series[k];
    if (s.lo.empty() || s.x.size() < 2) continue;
    std::string pts;
    for (std::size_t i = 0; i < s.x.size(); ++i) pts += fmt(px(s.x[i])) + "," + fmt(py(s.hi[i])) + " ";
    for (std::size_t i = s.x.size(); i-- > 0;) pts += fmt(px(s.x[i])) + "," + fmt(py(s.lo[i])) + " ";
    o += "<polygon points=\"" + pts + "\" fill=\"" + detail::palette(k) + "\" fill-opacity=\"0.18\" stroke=\"none\"/>\n";
  }
  for (std::size_t k = 0; k < series.size(); ++k) {
    const auto& s = series[k];
    std::string pts;
    for (std::size_t i = 0; i < s.x.size(); ++i)
      if (std::isfinite(s.y[i])) pts += fmt(px(s.x[i])) + "," + fmt(py(s.y[i])) + " ";
    o += "<polyline points=\"" + pts + "\" fill=\"none\" stroke=\"" + detail::palette(k) + "\" stroke-width=\"2\"/>\n";
    if (s.x.size() == 1 && std::isfinite(s.y[0]))
      o += "<circle cx=\"" + fmt(px(s.x[0])) + "\" cy=\"" + fmt(py(s.y[0])) + "\" r=\"3\" fill=\"" + detail::palette(k) + "\"/>\n";
  }
  // legend
  o += "<g font-size=\"12\">\n";
  for (std::size_t k = 0; k < series.size(); ++k) {
    const double ly = top + 10 + 20.0 * static_cast<double>(k), lx = left + pw + 14;
    o += "<line x1=\"" + fmt(lx) + "\" y1=\"" + fmt(ly) + "\" x2=\"" + fmt(lx + 22) + "\" y2=\"" + fmt(ly) +
         "\" stroke=\"" + detail::palette(k) + "\" stroke-width=\"3\"/>\n";
    o += "<text x=\"" + fmt(lx + 28) + "\" y=\"" + fmt(ly + 4) + "\">" + detail::xml_escape(series[k].label) + "</text>\n";
  }
  o += "</g>\n</svg>\n";
  return o;
}

inline void write_svg(const std::vector<Series>& series, const PlotOptions& opt, const std::filesystem::path& path) {
  write_file_atomically(path, render_svg(series, opt));
}

// ---- histograms ------------------------------------------------------------------------
struct HistogramGroup {
  std::string label;
  std::vector<double> values;  // non-finite values are left out
};

struct HistogramOptions {
  std::string title = "Histogram";
  std::string x_label = "value";
  std::string y_label = "fraction of the group's values";
  int bins = 40;
  bool normalize = true;  // bar height = fraction of the group's values (else counts)
  int width = 860, height = 520;
};

// One translucent bar set per group on bins shared by all groups (equal widths over the
// range of all finite values), axes, grid and a legend, like render_svg.
inline std::string render_histogram_svg(const std::vector<HistogramGroup>& groups, const HistogramOptions& opt = {}) {
  using detail::fmt;
  if (opt.bins < 1) throw InvalidArgument("histogram: bins must be >= 1, got " + std::to_string(opt.bins));
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const auto& g : groups)
    for (double v : g.values)
      if (std::isfinite(v)) {
        lo = std::min(lo, v);
        hi = std::max(hi, v);
      }
  if (!std::isfinite(lo)) {
    lo = 0;
    hi = 1;
  }
  if (!(hi > lo)) {
    lo -= 0.5;
    hi += 0.5;
  }
  const auto nb = static_cast<std::size_t>(opt.bins);
  const double width = (hi - lo) / static_cast<double>(nb);
  std::vector<std::vector<double>> heights(groups.size(), std::vector<double>(nb, 0.0));
  double top_value = 0;
  for (std::size_t k = 0; k < groups.size(); ++k) {
    double n = 0;
    for (double v : groups[k].values) {
      if (!std::isfinite(v)) continue;
      const auto b = std::min(nb - 1, static_cast<std::size_t>((v - lo) / width));
      heights[k][b] += 1;
      n += 1;
    }
    for (double& h : heights[k]) {
      if (opt.normalize && n > 0) h /= n;
      top_value = std::max(top_value, h);
    }
  }
  if (!(top_value > 0)) top_value = 1;
  const auto xt = detail::nice_ticks(lo, hi), yt = detail::nice_ticks(0, top_value);
  const double xa = std::min(lo, xt.front()), xb = std::max(hi, xt.back());
  const double ya = 0, yb = std::max(top_value, yt.back());

  const double W = opt.width, H = opt.height, left = 78, right = 220, top = 44, bottom = 60;
  const double pw = W - left - right, ph = H - top - bottom;
  auto px = [&](double x) { return left + (x - xa) / (xb - xa) * pw; };
  auto py = [&](double y) { return top + ph - (y - ya) / (yb - ya) * ph; };

  std::string o = detail::svg_open(W, H, left + pw / 2, opt.title);
  o += "<g stroke=\"#e0e0e0\" stroke-width=\"1\">\n";
  for (double t : yt)
    if (t >= ya && t <= yb)
      o += "<line x1=\"" + fmt(left) + "\" y1=\"" + fmt(py(t)) + "\" x2=\"" + fmt(left + pw) + "\" y2=\"" + fmt(py(t)) + "\"/>\n";
  o += "</g>\n";
  for (std::size_t k = 0; k < groups.size(); ++k) {
    o += "<g fill=\"" + std::string(detail::palette(k)) + "\" fill-opacity=\"0.45\" stroke=\"" + detail::palette(k) +
         "\" stroke-width=\"0.8\">\n";
    for (std::size_t b = 0; b < nb; ++b) {
      if (heights[k][b] <= 0) continue;
      const double x0 = px(lo + width * static_cast<double>(b)), x1 = px(lo + width * static_cast<double>(b + 1));
      o += "<rect x=\"" + fmt(x0) + "\" y=\"" + fmt(py(heights[k][b])) + "\" width=\"" + fmt(x1 - x0) + "\" height=\"" +
           fmt(py(0) - py(heights[k][b])) + "\"/>\n";
    }
    o += "</g>\n";
  }
  detail::axes(o, {left, top, pw, ph, H, ya, yb}, xt, yt, px, py, opt.x_label, opt.y_label);
  o += "<g font-size=\"12\">\n";
  for (std::size_t k = 0; k < groups.size(); ++k) {
    const double ly = top + 10 + 20.0 * static_cast<double>(k), lx = left + pw + 14;
    o += "<rect x=\"" + fmt(lx) + "\" y=\"" + fmt(ly - 6) + "\" width=\"22\" height=\"12\" fill=\"" + detail::palette(k) +
         "\" fill-opacity=\"0.45\" stroke=\"" + detail::palette(k) + "\"/>\n";
    o += "<text x=\"" + fmt(lx + 28) + "\" y=\"" + fmt(ly + 4) + "\">" + detail::xml_escape(groups[k].label) + "</text>\n";
  }
  o += "</g>\n</svg>\n";
  return o;
}

inline void write_histogram_svg(const std::vector<HistogramGroup>& groups, const HistogramOptions& opt,
                                const std::filesystem::path& path) {
  write_file_atomically(path, render_histogram_svg(groups, opt));
}

}  // namespace otdf::io
