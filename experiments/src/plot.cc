// plot.cc — svg_plot (plot.h): the frame and its data range, the axes, the series, the legend.
#include "rcnav/exp/plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace rcnav::exp {

std::string xml_escape(const std::string& s) {
  std::string o;
  o.reserve(s.size());
  for (char c : s) {
    switch (c) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      default: o += c;
    }
  }
  return o;
}

namespace {

// the stroke pattern of dashed series and their legend swatches
constexpr const char* kDash = " stroke-dasharray=\"6,3\"";
const char* kPalette[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd",
                          "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"};

std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.2f", v);
  return b;
}

std::string tick_label(double v, double step) {
  char b[32];
  if (std::fabs(v) < step * 1e-6) v = 0;
  int decimals = step >= 1 ? 0 : static_cast<int>(std::ceil(-std::log10(step)));
  if (std::fabs(v) >= 1e5 || (std::fabs(v) < 1e-3 && v != 0))
    std::snprintf(b, sizeof b, "%.1e", v);
  else
    std::snprintf(b, sizeof b, "%.*f", std::min(decimals, 6), v);
  return b;
}

double nice_step(double range, int target) {
  double raw = range / std::max(1, target);
  double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double n = raw / mag;
  double s = n < 1.5 ? 1 : n < 3 ? 2 : n < 7 ? 5 : 10;
  return s * mag;
}

// The plot area in pixels and the data range it shows.
struct Frame {
  double xmin, xmax, ymin, ymax;  // data range
  double left, top, pw, ph;       // plot area: origin (pixels) and size
  double X(double x) const { return left + (x - xmin) / (xmax - xmin) * pw; }
  double Y(double y) const { return top + ph - (y - ymin) / (ymax - ymin) * ph; }
};

// Takes the series and options; gives the frame: the data range (with error bars) padded, or the
// options' ranges, widened to the same scale on both axes with equal_aspect.
Frame plot_frame(const std::vector<Series>& series, const PlotOptions& o) {
  double xmin = std::numeric_limits<double>::infinity(), xmax = -xmin, ymin = xmin, ymax = -xmin;
  for (const auto& s : series) {
    for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      double e = i < s.err.size() && std::isfinite(s.err[i]) ? s.err[i] : 0.0;
      xmin = std::min(xmin, s.x[i]);
      xmax = std::max(xmax, s.x[i]);
      ymin = std::min(ymin, s.y[i] - e);
      ymax = std::max(ymax, s.y[i] + e);
    }
  }
  if (!std::isfinite(xmin)) xmin = 0, xmax = 1;
  if (!std::isfinite(ymin)) ymin = 0, ymax = 1;
  if (o.has_xrange) xmin = o.xmin, xmax = o.xmax;
  if (o.has_yrange) ymin = o.ymin, ymax = o.ymax;
  if (xmax - xmin < 1e-12) xmin -= 0.5, xmax += 0.5;
  if (ymax - ymin < 1e-12) ymin -= 0.5, ymax += 0.5;
  if (!o.has_xrange) { double p = 0.03 * (xmax - xmin); xmin -= p; xmax += p; }
  if (!o.has_yrange) { double p = 0.05 * (ymax - ymin); ymin -= p; ymax += p; }

  const double left = 64, right = 16, top = o.title.empty() ? 16 : 36, bottom = 48;
  double pw = o.width - left - right, ph = o.height - top - bottom;
  if (o.equal_aspect) {
    double sx = pw / (xmax - xmin), sy = ph / (ymax - ymin), s = std::min(sx, sy);
    double cx = (xmin + xmax) / 2, cy = (ymin + ymax) / 2;
    xmin = cx - pw / s / 2, xmax = cx + pw / s / 2;
    ymin = cy - ph / s / 2, ymax = cy + ph / s / 2;
  }
  return Frame{xmin, xmax, ymin, ymax, left, top, pw, ph};
}

// Takes the frame; gives the title, the grid with tick labels, the frame's outline and the axis labels.
std::string axes_svg(const Frame& f, const PlotOptions& o) {
  std::string out;
  if (!o.title.empty())
    out += "<text x=\"" + num(o.width / 2.0) + "\" y=\"20\" text-anchor=\"middle\" font-size=\"14\">" +
           xml_escape(o.title) + "</text>\n";
  const double left = f.left, top = f.top, pw = f.pw, ph = f.ph;
  double xs = nice_step(f.xmax - f.xmin, 8), ys = nice_step(f.ymax - f.ymin, 6);
  for (double t = std::ceil(f.xmin / xs) * xs; t <= f.xmax + 1e-9 * xs; t += xs) {
    out += "<line x1=\"" + num(f.X(t)) + "\" y1=\"" + num(top) + "\" x2=\"" + num(f.X(t)) + "\" y2=\"" +
           num(top + ph) + "\" stroke=\"#e5e5e5\"/>\n";
    out += "<text x=\"" + num(f.X(t)) + "\" y=\"" + num(top + ph + 14) + "\" text-anchor=\"middle\">" +
           tick_label(t, xs) + "</text>\n";
  }
  for (double t = std::ceil(f.ymin / ys) * ys; t <= f.ymax + 1e-9 * ys; t += ys) {
    out += "<line x1=\"" + num(left) + "\" y1=\"" + num(f.Y(t)) + "\" x2=\"" + num(left + pw) + "\" y2=\"" +
           num(f.Y(t)) + "\" stroke=\"#e5e5e5\"/>\n";
    out += "<text x=\"" + num(left - 4) + "\" y=\"" + num(f.Y(t) + 4) + "\" text-anchor=\"end\">" +
           tick_label(t, ys) + "</text>\n";
  }
  out += "<rect x=\"" + num(left) + "\" y=\"" + num(top) + "\" width=\"" + num(pw) + "\" height=\"" + num(ph) +
         "\" fill=\"none\" stroke=\"#333\"/>\n";
  if (!o.xlabel.empty())
    out += "<text x=\"" + num(left + pw / 2) + "\" y=\"" + num(o.height - 10.0) + "\" text-anchor=\"middle\">" +
           xml_escape(o.xlabel) + "</text>\n";
  if (!o.ylabel.empty())
    out += "<text transform=\"translate(14," + num(top + ph / 2) + ") rotate(-90)\" text-anchor=\"middle\">" +
           xml_escape(o.ylabel) + "</text>\n";
  return out;
}

// Takes the frame and series si; gives its polyline (broken at NaN), error bars and markers.
std::string series_svg(const Frame& f, const Series& s, std::size_t si) {
  std::string out;
  std::string color = s.color.empty() ? kPalette[si % 10] : s.color;
  std::string op = s.opacity < 1 ? " opacity=\"" + num(s.opacity) + "\"" : "";
  const std::string dash = s.dashed ? std::string(kDash) : std::string();
  std::size_t n = std::min(s.x.size(), s.y.size());
  if (s.line) {
    std::string pts;
    auto flush = [&] {
      if (!pts.empty())
        out += "<polyline fill=\"none\" stroke=\"" + color + "\" stroke-width=\"1.5\"" + dash + op + " points=\"" +
               pts + "\"/>\n";
      pts.clear();
    };
    for (std::size_t i = 0; i < n; ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) { flush(); continue; }
      pts += num(f.X(s.x[i])) + "," + num(f.Y(s.y[i])) + " ";
    }
    flush();
  }
  for (std::size_t i = 0; i < n && i < s.err.size(); ++i) {
    if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i]) || !std::isfinite(s.err[i])) continue;
    out += "<line x1=\"" + num(f.X(s.x[i])) + "\" y1=\"" + num(f.Y(s.y[i] - s.err[i])) + "\" x2=\"" +
           num(f.X(s.x[i])) + "\" y2=\"" + num(f.Y(s.y[i] + s.err[i])) + "\" stroke=\"" + color + "\"" + op + "/>\n";
  }
  if (s.markers) {
    for (std::size_t i = 0; i < n; ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      out += "<circle cx=\"" + num(f.X(s.x[i])) + "\" cy=\"" + num(f.Y(s.y[i])) + "\" r=\"" + num(s.marker_radius) +
             "\" fill=\"" + color + "\"" + op + "/>\n";
    }
  }
  return out;
}

// Takes the frame and series; gives the legend: a colour box and the label of each labelled series.
std::string legend_svg(const Frame& f, const std::vector<Series>& series) {
  std::string out;
  int row = 0;
  for (std::size_t si = 0; si < series.size(); ++si) {
    if (series[si].label.empty()) continue;
    std::string color = series[si].color.empty() ? kPalette[si % 10] : series[si].color;
    double ly = f.top + 12 + 15 * row++;
    // a filled box, or a dashed line for a dashed series
    if (series[si].dashed)
      out += "<line x1=\"" + num(f.left + 8) + "\" y1=\"" + num(ly - 4) + "\" x2=\"" + num(f.left + 20) + "\" y2=\"" +
             num(ly - 4) + "\" stroke=\"" + color + "\" stroke-width=\"2\"" + kDash + "/>\n";
    else
      out += "<rect x=\"" + num(f.left + 8) + "\" y=\"" + num(ly - 8) + "\" width=\"12\" height=\"8\" fill=\"" +
             color + "\"/>\n";
    out += "<text x=\"" + num(f.left + 24) + "\" y=\"" + num(ly) + "\">" + xml_escape(series[si].label) + "</text>\n";
  }
  return out;
}

}  // namespace

std::string svg_plot(const std::vector<Series>& series, const PlotOptions& o) {
  const Frame f = plot_frame(series, o);
  std::string out;
  out += "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + std::to_string(o.width) + "\" height=\"" +
         std::to_string(o.height) + "\" viewBox=\"0 0 " + std::to_string(o.width) + " " + std::to_string(o.height) +
         "\" font-family=\"sans-serif\" font-size=\"11\">\n";
  out += "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  out += axes_svg(f, o);
  // the series, clipped to the plot area
  out += "<defs><clipPath id=\"plotarea\"><rect x=\"" + num(f.left) + "\" y=\"" + num(f.top) + "\" width=\"" +
         num(f.pw) + "\" height=\"" + num(f.ph) + "\"/></clipPath></defs>\n<g clip-path=\"url(#plotarea)\">\n";
  for (std::size_t si = 0; si < series.size(); ++si) out += series_svg(f, series[si], si);
  out += "</g>\n";
  if (o.legend) out += legend_svg(f, series);
  out += "</svg>\n";
  return out;
}

}  // namespace rcnav::exp
