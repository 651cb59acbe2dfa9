#pragma once
// A tiny SVG line-plot writer for learning curves (no GUI or plotting library needed).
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

namespace otdf::rl {

struct PlotSeries {
  std::string label;
  std::vector<double> x, y;  // non-finite y values are skipped
  std::string color = "#1f77b4";
};

struct PlotOptions {
  std::string title, xlabel, ylabel;
  int width = 640, height = 400;
  std::vector<double> hlines;  // dashed reference lines (e.g. a target return)
};

namespace detail_plot {
// "Nice" tick step (1, 2 or 5 times a power of ten) giving about `n` ticks over [lo, hi].
inline double tick_step(double lo, double hi, int n) {
  const double raw = (hi - lo) / std::max(1, n);
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * p >= raw) return m * p;
  return 10 * p;
}
inline std::string num(double v) {
  char s[32];
  if (std::abs(v) >= 1e4 && std::abs(v) < 1e9 && std::fmod(v, 1000.0) == 0) std::snprintf(s, sizeof s, "%.0fk", v / 1000);
  else std::snprintf(s, sizeof s, "%g", v);
  return s;
}
inline std::string escape(const std::string& in) {
  std::string out;
  for (char c : in) {
    if (c == '<') out += "&lt;";
    else if (c == '>') out += "&gt;";
    else if (c == '&') out += "&amp;";
    else out += c;
  }
  return out;
}
}  // namespace detail_plot

// Writes an SVG (atomically) with axes, ticks, a legend and one polyline per series.
inline void write_svg_plot(const std::filesystem::path& path, const std::vector<PlotSeries>& series,
                           const PlotOptions& o = {}) {
  using namespace detail_plot;
  double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, y0 = x0, y1 = -x0;
  for (const auto& s : series) {
    otdf::detail::require(s.x.size() == s.y.size(), "write_svg_plot: x and y differ in length");
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.y[i]) || !std::isfinite(s.x[i])) continue;
      x0 = std::min(x0, s.x[i]);
      x1 = std::max(x1, s.x[i]);
      y0 = std::min(y0, s.y[i]);
      y1 = std::max(y1, s.y[i]);
    }
  }
  for (double h : o.hlines) {
    y0 = std::min(y0, h);
    y1 = std::max(y1, h);
  }
  if (!std::isfinite(x0)) x0 = 0, x1 = 1, y0 = 0, y1 = 1;
  if (x1 <= x0) x1 = x0 + 1;
  if (y1 <= y0) y1 = y0 + 1;
  const double xs = tick_step(x0, x1, 6), ys = tick_step(y0, y1, 6);
  y0 = std::floor(y0 / ys) * ys;
  y1 = std::ceil(y1 / ys) * ys;
  const double L = 70, R = 20, T = 40, B = 50;
  const double W = o.width - L - R, H = o.height - T - B;
  auto px = [&](double x) { return L + (x - x0) / (x1 - x0) * W; };
  auto py = [&](double y) { return T + (y1 - y) / (y1 - y0) * H; };

  AtomicFile out(path);
  {
    std::ofstream f(out.temp_path());
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"%d\" height=\"%d\" font-family=\"sans-serif\" "
                  "font-size=\"12\">\n<rect width=\"100%%\" height=\"100%%\" fill=\"white\"/>\n",
                  o.width, o.height);
    f << buf;
    f << "<text x=\"" << o.width / 2 << "\" y=\"22\" text-anchor=\"middle\" font-size=\"14\">" << escape(o.title)
      << "</text>\n";
    for (double x = std::ceil(x0 / xs) * xs; x <= x1 + 1e-9 * xs; x += xs) {
      std::snprintf(buf, sizeof buf,
                    "<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"#ddd\"/>"
                    "<text x=\"%.1f\" y=\"%.1f\" text-anchor=\"middle\">%s</text>\n",
                    px(x), T, px(x), T + H, px(x), T + H + 16, num(x).c_str());
      f << buf;
    }
    for (double y = y0; y <= y1 + 1e-9 * ys; y += ys) {
      std::snprintf(buf, sizeof buf,
                    "<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"#ddd\"/>"
                    "<text x=\"%.1f\" y=\"%.1f\" text-anchor=\"end\">%s</text>\n",
                    L, py(y), L + W, py(y), L - 6, py(y) + 4, num(y).c_str());
      f << buf;
    }
    std::snprintf(buf, sizeof buf, "<rect x=\"%.1f\" y=\"%.1f\" width=\"%.1f\" height=\"%.1f\" fill=\"none\" stroke=\"black\"/>\n",
                  L, T, W, H);
    f << buf;
    for (double h : o.hlines) {
      std::snprintf(buf, sizeof buf,
                    "<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"#888\" stroke-dasharray=\"6,4\"/>\n", L,
                    py(h), L + W, py(h));
      f << buf;
    }
    f << "<text x=\"" << L + W / 2 << "\" y=\"" << o.height - 12 << "\" text-anchor=\"middle\">" << escape(o.xlabel)
      << "</text>\n";
    f << "<text transform=\"translate(16," << T + H / 2 << ") rotate(-90)\" text-anchor=\"middle\">" << escape(o.ylabel)
      << "</text>\n";
    for (std::size_t k = 0; k < series.size(); ++k) {
      const auto& s = series[k];
      f << "<polyline fill=\"none\" stroke=\"" << s.color << "\" stroke-width=\"1.8\" points=\"";
      for (std::size_t i = 0; i < s.x.size(); ++i) {
        if (!std::isfinite(s.y[i])) continue;
        std::snprintf(buf, sizeof buf, "%.1f,%.1f ", px(s.x[i]), py(s.y[i]));
        f << buf;
      }
      f << "\"/>\n";
      const double ly = T + 16 + 16.0 * static_cast<double>(k);
      std::snprintf(buf, sizeof buf,
                    "<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"%s\" stroke-width=\"2\"/>"
                    "<text x=\"%.1f\" y=\"%.1f\">",
                    L + 10, ly - 4, L + 30, ly - 4, s.color.c_str(), L + 36, ly);
      f << buf << escape(s.label) << "</text>\n";
    }
    f << "</svg>\n";
    if (!f) throw IoError("cannot write '" + path.string() + "'");
  }
  out.commit();
}

}  // namespace otdf::rl
