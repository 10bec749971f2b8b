// SVG rendering of environments and trajectories.
#include "rcnav/sim/svg.h"

#include <cstdio>
#include <fstream>

#include "rcnav/core/error.h"

namespace rcnav::sim {

namespace {
std::string fmt(const char* f, double a) {
  char b[64];
  std::snprintf(b, sizeof b, f, a);
  return b;
}
std::string hsl(double hue, int sat, int light) {
  char b[64];
  std::snprintf(b, sizeof b, "hsl(%.0f,%d%%,%d%%)", hue, sat, light);
  return b;
}
std::string esc(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '<') o += "&lt;";
    else if (c == '>') o += "&gt;";
    else if (c == '&') o += "&amp;";
    else if (c == '"') o += "&quot;";
    else o += c;
  }
  return o;
}
}  // namespace

std::string render_svg(const Environment& env, const std::vector<const data::Dataset*>& trajectories,
                       const SvgOptions& o) {
  check_positive("svg.scale", o.scale);
  if (o.hit_every < 1) throw Error("svg.hit_every", "must be at least 1");
  if (o.max_points < 2) throw Error("svg.max_points", "must be at least 2");
  const World& w = env.world;
  const double s = o.scale, margin = 10.0;
  const double width = (w.hi().x - w.lo().x) * s + 2 * margin, height = (w.hi().y - w.lo().y) * s + 2 * margin;
  auto X = [&](double x) { return fmt("%.2f", margin + (x - w.lo().x) * s); };
  auto Y = [&](double y) { return fmt("%.2f", margin + (w.hi().y - y) * s); };
  std::string out;
  out += "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + fmt("%.0f", width) + "\" height=\"" +
         fmt("%.0f", height) + "\" viewBox=\"0 0 " + fmt("%.0f", width) + " " + fmt("%.0f", height) + "\">\n";
  out += "<title>" + esc(env.name) + (env.description.empty() ? "" : ": " + esc(env.description)) + "</title>\n";
  out += "<rect x=\"0\" y=\"0\" width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  out += "<rect x=\"" + X(w.lo().x) + "\" y=\"" + Y(w.hi().y) + "\" width=\"" + fmt("%.2f", (w.hi().x - w.lo().x) * s) +
         "\" height=\"" + fmt("%.2f", (w.hi().y - w.lo().y) * s) + "\" fill=\"none\" stroke=\"#ddd\" stroke-dasharray=\"4 4\"/>\n";
  out += "<g id=\"walls\" stroke-width=\"3\" stroke-linecap=\"round\">\n";
  for (const Wall& wl : w.walls())
    out += "<line x1=\"" + X(wl.a.x) + "\" y1=\"" + Y(wl.a.y) + "\" x2=\"" + X(wl.b.x) + "\" y2=\"" + Y(wl.b.y) +
           "\" stroke=\"" + hsl(wl.hue, 70, 35) + "\"/>\n";
  out += "</g>\n";
  if (o.objects) {
    out += "<g id=\"objects\">\n";
    for (const Object& ob : w.objects()) {
      std::string style = "fill=\"" + hsl(ob.hue, 80, 55) + "\" fill-opacity=\"" + (ob.sensed ? "0.8" : "0.3") +
                          "\" stroke=\"" + hsl(ob.hue, 80, 30) + "\"" +
                          (ob.cls == ObjectClass::kTarget ? " stroke-dasharray=\"3 2\"" : "");
      if (ob.shape == Shape::kCircle)
        out += "<circle cx=\"" + X(ob.centre.x) + "\" cy=\"" + Y(ob.centre.y) + "\" r=\"" +
               fmt("%.2f", std::max(ob.radius * s, 2.0)) + "\" " + style + "><title>" + esc(ob.name) + "</title></circle>\n";
      else
        out += "<rect x=\"" + X(ob.lo.x) + "\" y=\"" + Y(ob.hi.y) + "\" width=\"" + fmt("%.2f", (ob.hi.x - ob.lo.x) * s) +
               "\" height=\"" + fmt("%.2f", (ob.hi.y - ob.lo.y) * s) + "\" " + style + "><title>" + esc(ob.name) +
               "</title></rect>\n";
    }
    out += "</g>\n";
  }
  if (o.locations) {
    out += "<g id=\"locations\" font-family=\"sans-serif\" font-size=\"10\" fill=\"#555\">\n";
    for (const Location& l : w.locations()) {
      double cx = margin + (l.p.x - w.lo().x) * s, cy = margin + (w.hi().y - l.p.y) * s;
      out += "<polygon points=\"" + fmt("%.2f", cx) + "," + fmt("%.2f", cy - 4) + " " + fmt("%.2f", cx - 3.5) + "," +
             fmt("%.2f", cy + 2.5) + " " + fmt("%.2f", cx + 3.5) + "," + fmt("%.2f", cy + 2.5) + "\"/>";
      out += "<text x=\"" + fmt("%.2f", cx + 5) + "\" y=\"" + fmt("%.2f", cy + 3) + "\">" + std::to_string(l.id) + "</text>\n";
    }
    out += "</g>\n";
  }
  static const double kTrajHues[] = {0, 210, 120, 30, 280, 180, 330, 60};
  for (std::size_t k = 0; k < trajectories.size(); ++k) {
    const data::Dataset& d = *trajectories[k];
    const std::size_t n = d.steps();
    if (n == 0) continue;
    const std::size_t stride = (n + o.max_points - 1) / o.max_points;
    std::string colour = hsl(kTrajHues[k % 8], 85, 45);
    out += "<g id=\"trajectory" + std::to_string(k) + "\">\n<polyline fill=\"none\" stroke=\"" + colour +
           "\" stroke-width=\"1\" stroke-opacity=\"0.8\" points=\"";
    for (std::size_t t = 0; t < n; t += stride) out += X(d.x[t]) + "," + Y(d.y[t]) + " ";
    out += X(d.x[n - 1]) + "," + Y(d.y[n - 1]) + "\"/>\n";
    if (o.hits && d.distance.size() == n * kSensors) {
      out += "<g fill=\"black\" fill-opacity=\"0.5\">";
      for (std::size_t t = 0; t < n; t += o.hit_every)
        for (int i = 0; i < kSensors; ++i) {
          double dv = d.distance[t * kSensors + i];
          if (!(dv < 1.0)) continue;
          double a = d.heading[t] + sensor_angle(i), r = env.robot.radius + dv * env.robot.range;
          out += "<circle cx=\"" + X(d.x[t] + r * std::cos(a)) + "\" cy=\"" + Y(d.y[t] + r * std::sin(a)) + "\" r=\"1\"/>";
        }
      out += "</g>\n";
    }
    out += "</g>\n";
  }
  out += "</svg>\n";
  return out;
}

void write_text_file(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  if (!f) throw Error(ErrorCode::kIo, path, "cannot open for writing");
  f << text;
  if (!f) throw Error(ErrorCode::kIo, path, "write failed");
}

}  // namespace rcnav::sim
