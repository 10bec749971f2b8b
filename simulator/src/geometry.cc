// Exact scalar ray casts and distances (reference implementations, used for objects).
#include "rcnav/sim/geometry.h"

#include <algorithm>

namespace rcnav::sim {

double ray_segment(Vec2 o, Vec2 d, Vec2 a, Vec2 b) {
  Vec2 e = b - a;
  double den = cross(d, e);
  if (den == 0.0) return kInf;
  Vec2 w = a - o;
  double t = cross(w, e) / den;
  double s = cross(w, d) / den;
  if (t < 0.0 || s < 0.0 || s > 1.0) return kInf;
  return t;
}

double ray_circle(Vec2 o, Vec2 d, Vec2 c, double r) {
  Vec2 m = o - c;
  double cc = dot(m, m) - r * r;
  if (cc <= 0.0) return 0.0;
  double b = dot(m, d);
  if (b >= 0.0) return kInf;  // outside and pointing away
  double disc = b * b - cc;
  if (disc < 0.0) return kInf;
  return -b - std::sqrt(disc);
}

double ray_box(Vec2 o, Vec2 d, Vec2 lo, Vec2 hi) {
  double tmin = 0.0, tmax = kInf;
  const double oo[2] = {o.x, o.y}, dd[2] = {d.x, d.y}, l[2] = {lo.x, lo.y}, h[2] = {hi.x, hi.y};
  for (int k = 0; k < 2; ++k) {
    if (dd[k] == 0.0) {
      if (oo[k] < l[k] || oo[k] > h[k]) return kInf;
      continue;
    }
    double t1 = (l[k] - oo[k]) / dd[k], t2 = (h[k] - oo[k]) / dd[k];
    if (t1 > t2) std::swap(t1, t2);
    tmin = std::max(tmin, t1);
    tmax = std::min(tmax, t2);
    if (tmin > tmax) return kInf;
  }
  return tmin;
}

double point_segment_distance(Vec2 p, Vec2 a, Vec2 b) {
  Vec2 e = b - a;
  double ee = dot(e, e);
  double s = ee > 0.0 ? std::clamp(dot(p - a, e) / ee, 0.0, 1.0) : 0.0;
  return norm(p - (a + s * e));
}

double point_circle_distance(Vec2 p, Vec2 c, double r) { return std::max(0.0, norm(p - c) - r); }

double point_box_distance(Vec2 p, Vec2 lo, Vec2 hi) {
  double dx = std::max({lo.x - p.x, 0.0, p.x - hi.x});
  double dy = std::max({lo.y - p.y, 0.0, p.y - hi.y});
  return std::sqrt(dx * dx + dy * dy);
}

}  // namespace rcnav::sim
