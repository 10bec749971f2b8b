// rcnav/exp/plot.h — small SVG charts for the reproduction report (curves, tracks, map points).
//
// The web page plots the same result arrays with a real plotting library; these are for the
// Markdown report, which must render without JavaScript. A chart has axes with "nice" ticks,
// a legend, and series drawn as polylines and/or markers, optionally with error bars.
#pragma once

#include <string>
#include <vector>

namespace rcnav::exp {

struct Series {
  std::string label;
  std::vector<double> x, y;
  std::vector<double> err;      // optional symmetric error bars (same length as y)
  std::string color;            // CSS colour; empty = from the palette
  bool line = true;             // polyline through the points (NaN breaks the line)
  bool dashed = false;          // the polyline (and its legend swatch) dashed
  bool markers = false;         // a dot at each point
  double marker_radius = 2.5;
  double opacity = 1.0;
};

struct PlotOptions {
  std::string title, xlabel, ylabel;
  int width = 640, height = 440;
  bool equal_aspect = false;     // same scale on both axes (maps, tracks)
  bool has_xrange = false, has_yrange = false;
  double xmin = 0, xmax = 1, ymin = 0, ymax = 1;
  bool legend = true;
};

std::string svg_plot(const std::vector<Series>& series, const PlotOptions& options);

// Escapes &, <, >, " for SVG/XML text.
std::string xml_escape(const std::string& s);

}  // namespace rcnav::exp
