// rcnav/sim/geometry.h — 2D primitives of the simulator: angles, points and exact ray casts.
//
// Conventions (as in dataset.h): positions in distance units (d.u.), angles in radians,
// 0 = +x axis, counter-clockwise positive. A ray is an origin o and a unit direction d; a cast
// returns the distance t >= 0 along d to the first intersection, or +infinity when there is none.
// A ray that starts on or inside a shape hits it at t = 0 (circles, boxes) or at the crossing
// point (segments). These scalar functions are the exact reference; the batched kernel in
// world.h casts many rays at once against SoA wall arrays and is tested against them.
#pragma once

#include <cmath>
#include <limits>

namespace rcnav::sim {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kInf = std::numeric_limits<double>::infinity();

inline constexpr double deg2rad(double deg) { return deg * (kPi / 180.0); }
inline constexpr double rad2deg(double rad) { return rad * (180.0 / kPi); }

// wraps an angle in radians to (-pi, pi]
inline double wrap_angle(double a) {
  a = std::remainder(a, 2.0 * kPi);  // [-pi, pi]
  return a <= -kPi ? a + 2.0 * kPi : a;
}

struct Vec2 {
  double x = 0.0, y = 0.0;
};
inline Vec2 operator+(Vec2 a, Vec2 b) { return {a.x + b.x, a.y + b.y}; }
inline Vec2 operator-(Vec2 a, Vec2 b) { return {a.x - b.x, a.y - b.y}; }
inline Vec2 operator*(double s, Vec2 a) { return {s * a.x, s * a.y}; }
inline double dot(Vec2 a, Vec2 b) { return a.x * b.x + a.y * b.y; }
inline double cross(Vec2 a, Vec2 b) { return a.x * b.y - a.y * b.x; }
inline double norm(Vec2 a) { return std::sqrt(dot(a, a)); }
inline Vec2 unit(double angle) { return {std::cos(angle), std::sin(angle)}; }

// distance along the ray to segment [a, b] (parallel rays never hit)
double ray_segment(Vec2 o, Vec2 d, Vec2 a, Vec2 b);
// distance along the ray to the circle (centre c, radius r); 0 when o is inside
double ray_circle(Vec2 o, Vec2 d, Vec2 c, double r);
// distance along the ray to the axis-aligned box [lo, hi]; 0 when o is inside
double ray_box(Vec2 o, Vec2 d, Vec2 lo, Vec2 hi);

// Euclidean distance from p to the segment / circle boundary (0 inside) / box (0 inside)
double point_segment_distance(Vec2 p, Vec2 a, Vec2 b);
double point_circle_distance(Vec2 p, Vec2 c, double r);
double point_box_distance(Vec2 p, Vec2 lo, Vec2 hi);

}  // namespace rcnav::sim
