#pragma once
// Learning curves as a standalone SVG (no GUI or plotting library): one line per series
// with markers at its points and an optional shaded band, axes with "nice" ticks labelled in
// one style (tick_label), grid, labelled reference lines, and a legend. Also histograms of
// several groups on shared bins (render_histogram_svg). The canvas grows to fit the legend
// and tick labels: text widths are measured with DejaVu Sans metrics (the widest common
// sans-serif font, what most Linux renderers pick for "sans-serif"), so no label is clipped.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "otdf/core/utf8.hpp"
#include "otdf/core/atomic_file.hpp"
#include "otdf/core/error.hpp"

namespace otdf::io {

struct Series {
  std::string label;
  std::vector<double> x, y;
  std::vector<double> lo, hi;  // band around y (both empty = no band)
};

// A dashed horizontal reference line, labelled on the plot (e.g. "D4RL medium level").
struct RefLine {
  double y = 0;
  std::string label;
};

struct PlotOptions {
  std::string title = "Learning curves";
  std::string x_label = "gradient step";
  std::string y_label = "normalized target score";
  int width = 860, height = 520;  // at least; grown to fit the legend and labels
  std::vector<RefLine> hlines;
  std::optional<double> y_min, y_max;  // fixed y range (--ylim); unset: the data's, padded by 5 %
  bool markers = true;                 // a dot at every point of a series (its evaluations)
};

namespace detail {

// Text as XML 1.0 character data: markup characters escaped; what XML cannot hold (control
// characters other than tab, newline and return; U+FFFE, U+FFFF) and bytes that are not UTF-8
// (a Latin-1 title) become U+FFFD, so the file always parses.
inline std::string xml_escape(const std::string& s) {
  static constexpr const char* replacement = "\xEF\xBF\xBD";
  std::string out;
  for (std::size_t i = 0; i < s.size();) {
    const auto seq = utf8_sequence_at(s, i);
    const std::uint32_t cp = seq.code_point;
    const bool allowed = seq.length > 0 && (cp >= 0x20 || cp == '\t' || cp == '\n' || cp == '\r') && cp != 0xFFFE &&
                         cp != 0xFFFF;
    if (!allowed) {
      out += replacement;
      i += seq.length > 0 ? seq.length : 1;
      continue;
    }
    switch (cp) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&apos;"; break;
      default: out.append(s, i, seq.length);
    }
    i += seq.length;
  }
  return out;
}

inline std::string fmt(double v, int digits = 6) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

// Width of `s` in pixels at `font_size`: DejaVu Sans advance widths (1/1000 em) for printable
// ASCII, a full em for anything else (each UTF-8 sequence counted once).
inline double text_width(const std::string& s, double font_size) {
  static constexpr std::array<short, 95> ascii{
      317, 400, 459, 837, 636, 950, 779, 274, 390, 390, 500, 837, 317, 360, 317, 336, 636, 636, 636, 636,
      636, 636, 636, 636, 636, 636, 336, 336, 837, 837, 837, 530, 1000, 684, 686, 698, 770, 631, 575, 774,
      751, 294, 294, 655, 557, 862, 748, 787, 603, 787, 694, 634, 610, 731, 684, 988, 685, 610, 685, 390,
      336, 390, 837, 500, 500, 612, 634, 549, 634, 615, 352, 634, 633, 277, 277, 579, 277, 974, 633, 611,
      634, 634, 411, 520, 392, 633, 591, 817, 591, 591, 524, 636, 336, 636, 837};
  double units = 0;
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (c >= 32 && c < 127) units += ascii[c - 32];
    else if ((c & 0xC0) != 0x80) units += 1000;  // not a UTF-8 continuation byte
  }
  return units * font_size / 1000.0;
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

// The one tick-label style of every plot: fixed-point with as many decimals as the tick step
// needs, and a k / M suffix once the ticks reach 10^4 / 10^7 ("0, 20k, 40k", "0.5, 1, 1.5").
inline std::string tick_label(double v, const std::vector<double>& ticks) {
  if (v == 0) return "0";
  double top = 0;
  for (double t : ticks) top = std::max(top, std::fabs(t));
  const double step = ticks.size() > 1 ? std::fabs(ticks[1] - ticks[0]) : std::max(std::fabs(v), 1.0);
  const double unit = top >= 1e7 ? 1e6 : top >= 1e4 ? 1e3 : 1.0;
  const char* suffix = unit == 1e6 ? "M" : unit == 1e3 ? "k" : "";
  const double s = step / unit;
  const int decimals = s >= 1 ? 0 : std::min(12, static_cast<int>(std::ceil(-std::log10(s) - 1e-9)));
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f%s", decimals, v / unit, suffix);
  std::string out = buf;
  return out;
}

inline const char* palette(std::size_t i) {
  static const char* colors[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd",
                                 "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"};
  return colors[i % 10];
}

constexpr double title_size = 15, text_size = 12;

// Canvas and plot area, grown from the requested size so that the title, the y tick labels
// and the legend (one row per label, right of the plot) fit inside the canvas.
struct Layout {
  double W, H, left, top, right, bottom, pw, ph, title_x;
};

inline Layout layout(double width, double height, const std::string& title, const std::vector<std::string>& y_ticks,
                     const std::vector<std::string>& legend) {
  Layout l{};
  l.top = 44;
  l.bottom = 60;
  double tick_w = 0, legend_w = 0;
  for (const auto& t : y_ticks) tick_w = std::max(tick_w, text_width(t, text_size));
  for (const auto& s : legend) legend_w = std::max(legend_w, text_width(s, text_size));
  l.left = std::max(78.0, 30 + tick_w + 12);
  const double legend_margin = legend.empty() ? 40.0 : 14 + 28 + legend_w + 14;
  l.pw = std::max(200.0, width - 78 - 220);
  l.right = std::max(40.0, legend_margin);
  l.W = l.left + l.pw + l.right;
  const double title_w = text_width(title, title_size) + 20;
  l.W = std::max(l.W, title_w);
  l.ph = std::max(150.0, height - l.top - l.bottom);
  l.H = std::max(l.top + l.ph + l.bottom, l.top + 10 + 20.0 * static_cast<double>(legend.size()) + 10);
  l.ph = l.H - l.top - l.bottom;
  l.title_x = std::clamp(l.left + l.pw / 2, title_w / 2, l.W - title_w / 2);
  return l;
}

// The XML declaration, the <svg> element, a white background and the title.
inline std::string svg_open(const Layout& l, const std::string& title) {
  std::string o = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  o += "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + fmt(l.W) + "\" height=\"" + fmt(l.H) +
       "\" viewBox=\"0 0 " + fmt(l.W) + " " + fmt(l.H) + "\" font-family=\"sans-serif\" font-size=\"12\">\n";
  o += "<rect x=\"0\" y=\"0\" width=\"" + fmt(l.W) + "\" height=\"" + fmt(l.H) + "\" fill=\"white\"/>\n";
  o += "<text x=\"" + fmt(l.title_x) + "\" y=\"24\" text-anchor=\"middle\" font-size=\"15\">" + xml_escape(title) +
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
         xml_escape(tick_label(t, xt)) + "</text>\n";
  for (double t : yt)
    if (t >= f.y_lo && t <= f.y_hi)
      o += "<text x=\"" + fmt(f.left - 8) + "\" y=\"" + fmt(py(t) + 4) + "\" text-anchor=\"end\">" +
           xml_escape(tick_label(t, yt)) + "</text>\n";
  o += "</g>\n";
  o += "<rect x=\"" + fmt(f.left) + "\" y=\"" + fmt(f.top) + "\" width=\"" + fmt(f.width) + "\" height=\"" +
       fmt(f.height) + "\" fill=\"none\" stroke=\"#333\"/>\n";
  o += "<text x=\"" + fmt(f.left + f.width / 2) + "\" y=\"" + fmt(f.figure_height - 16) + "\" text-anchor=\"middle\">" +
       xml_escape(x_label) + "</text>\n";
  o += "<text x=\"18\" y=\"" + fmt(f.top + f.height / 2) + "\" text-anchor=\"middle\" transform=\"rotate(-90 18 " +
       fmt(f.top + f.height / 2) + ")\">" + xml_escape(y_label) + "</text>\n";
}

// The y tick labels drawn for ticks `yt` on the range [lo, hi] (for the layout's left margin).
inline std::vector<std::string> y_tick_labels(const std::vector<double>& yt, double lo, double hi) {
  std::vector<std::string> out;
  for (double t : yt)
    if (t >= lo && t <= hi) out.push_back(tick_label(t, yt));
  return out;
}

// The legend right of the plot: per entry a swatch drawn by `swatch(k, x, y)` and its label.
template <class Swatch>
void legend(std::string& o, const Layout& l, const std::vector<std::string>& labels, Swatch swatch) {
  o += "<g font-size=\"12\">\n";
  for (std::size_t k = 0; k < labels.size(); ++k) {
    const double ly = l.top + 10 + 20.0 * static_cast<double>(k), lx = l.left + l.pw + 14;
    o += swatch(k, lx, ly);
    o += "<text x=\"" + fmt(lx + 28) + "\" y=\"" + fmt(ly + 4) + "\">" + xml_escape(labels[k]) + "</text>\n";
  }
  o += "</g>\n";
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
  for (const auto& h : opt.hlines) widen(h.y, y0, y1);
  if (!std::isfinite(x0)) x0 = 0, x1 = 1, y0 = 0, y1 = 1;
  if (opt.y_min && opt.y_max && !(*opt.y_max > *opt.y_min && std::isfinite(*opt.y_min) && std::isfinite(*opt.y_max)))
    throw InvalidArgument("plot y range: the lower limit " + fmt(*opt.y_min) + " must be below the upper " +
                          fmt(*opt.y_max) + " and both finite");
  // 5 % padding so no curve runs along the frame; a fixed limit is taken as given.
  const double pad = y1 > y0 ? 0.05 * (y1 - y0) : std::max(1.0, 0.05 * std::fabs(y0));
  const double ya = opt.y_min.value_or(y0 - pad), yb = opt.y_max.value_or(std::max(y1 + pad, ya + pad));
  const auto xt = detail::nice_ticks(x0, x1), yt = detail::nice_ticks(ya, yb);
  const double xa = std::min(x0, xt.front()), xb = std::max(x1, xt.back());

  std::vector<std::string> labels;
  for (const auto& s : series) labels.push_back(s.label);
  const auto l = detail::layout(opt.width, opt.height, opt.title, detail::y_tick_labels(yt, ya, yb), labels);
  const double left = l.left, top = l.top, pw = l.pw, ph = l.ph;
  auto px = [&](double x) { return left + (xb > xa ? (x - xa) / (xb - xa) : 0.5) * pw; };
  auto py = [&](double y) { return top + ph - (y - ya) / (yb - ya) * ph; };

  std::string o = detail::svg_open(l, opt.title);
  // Curves are clipped to the plot area (a --ylim narrower than the data), with room for a
  // whole marker at the frame.
  o += "<defs><clipPath id=\"plot-area\"><rect x=\"" + fmt(left - 4) + "\" y=\"" + fmt(top - 4) + "\" width=\"" +
       fmt(pw + 8) + "\" height=\"" + fmt(ph + 8) + "\"/></clipPath></defs>\n";
  // grid and ticks
  o += "<g stroke=\"#e0e0e0\" stroke-width=\"1\">\n";
  for (double t : xt) o += "<line x1=\"" + fmt(px(t)) + "\" y1=\"" + fmt(top) + "\" x2=\"" + fmt(px(t)) + "\" y2=\"" + fmt(top + ph) + "\"/>\n";
  for (double t : yt)
    if (t >= ya && t <= yb)
      o += "<line x1=\"" + fmt(left) + "\" y1=\"" + fmt(py(t)) + "\" x2=\"" + fmt(left + pw) + "\" y2=\"" + fmt(py(t)) + "\"/>\n";
  o += "</g>\n";
  detail::axes(o, {left, top, pw, ph, l.H, ya, yb}, xt, yt, px, py, opt.x_label, opt.y_label);
  o += "<g clip-path=\"url(#plot-area)\">\n";
  for (const auto& h : opt.hlines) {
    if (!std::isfinite(h.y)) continue;
    o += "<line x1=\"" + fmt(left) + "\" y1=\"" + fmt(py(h.y)) + "\" x2=\"" + fmt(left + pw) + "\" y2=\"" +
         fmt(py(h.y)) + "\" stroke=\"#777\" stroke-dasharray=\"6,4\"/>\n";
    if (!h.label.empty())
      o += "<text class=\"reference\" x=\"" + fmt(left + pw - 6) + "\" y=\"" + fmt(py(h.y) - 5) +
           "\" text-anchor=\"end\" fill=\"#555\">" + detail::xml_escape(h.label) + "</text>\n";
  }
  // bands first, then lines and markers on top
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
    std::string pts, dots;
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.y[i])) continue;
      pts += fmt(px(s.x[i])) + "," + fmt(py(s.y[i])) + " ";
      if (opt.markers || s.x.size() == 1)
        dots += "<circle cx=\"" + fmt(px(s.x[i])) + "\" cy=\"" + fmt(py(s.y[i])) + "\" r=\"2.5\"/>\n";
    }
    o += "<polyline points=\"" + pts + "\" fill=\"none\" stroke=\"" + detail::palette(k) + "\" stroke-width=\"2\"/>\n";
    if (!dots.empty()) o += "<g class=\"markers\" fill=\"" + std::string(detail::palette(k)) + "\">\n" + dots + "</g>\n";
  }
  o += "</g>\n";
  detail::legend(o, l, labels, [](std::size_t k, double lx, double ly) {
    return "<line x1=\"" + fmt(lx) + "\" y1=\"" + fmt(ly) + "\" x2=\"" + fmt(lx + 22) + "\" y2=\"" + fmt(ly) +
           "\" stroke=\"" + detail::palette(k) + "\" stroke-width=\"3\"/>\n";
  });
  o += "</svg>\n";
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
  int width = 860, height = 520;  // at least; grown to fit the legend and labels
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

  std::vector<std::string> labels;
  for (const auto& g : groups) labels.push_back(g.label);
  const auto l = detail::layout(opt.width, opt.height, opt.title, detail::y_tick_labels(yt, ya, yb), labels);
  const double left = l.left, top = l.top, pw = l.pw, ph = l.ph;
  auto px = [&](double x) { return left + (x - xa) / (xb - xa) * pw; };
  auto py = [&](double y) { return top + ph - (y - ya) / (yb - ya) * ph; };

  std::string o = detail::svg_open(l, opt.title);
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
  detail::axes(o, {left, top, pw, ph, l.H, ya, yb}, xt, yt, px, py, opt.x_label, opt.y_label);
  detail::legend(o, l, labels, [](std::size_t k, double lx, double ly) {
    return "<rect x=\"" + fmt(lx) + "\" y=\"" + fmt(ly - 6) + "\" width=\"22\" height=\"12\" fill=\"" +
           detail::palette(k) + "\" fill-opacity=\"0.45\" stroke=\"" + detail::palette(k) + "\"/>\n";
  });
  o += "</svg>\n";
  return o;
}

inline void write_histogram_svg(const std::vector<HistogramGroup>& groups, const HistogramOptions& opt,
                                const std::filesystem::path& path) {
  write_file_atomically(path, render_histogram_svg(groups, opt));
}

}  // namespace otdf::io
