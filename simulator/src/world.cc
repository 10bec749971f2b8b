// World construction and the batched ray-cast kernel.
#include "rcnav/sim/world.h"

#include <algorithm>
#include <cmath>

#include "rcnav/core/error.h"

namespace rcnav::sim {

namespace {
constexpr float kFar = 1.0e6f;  // padding segments sit here, with zero length
}

World::World(std::vector<Wall> walls, std::vector<Object> objects, std::vector<Location> locations,
             Vec2 lo, Vec2 hi)
    : walls_(std::move(walls)), objects_(std::move(objects)), locations_(std::move(locations)), lo_(lo), hi_(hi) {
  RCNAV_ASSERT(objects_.size() <= static_cast<std::size_t>(kMaxObjects));
  for (std::size_t k = 0; k < objects_.size(); ++k) {
    Object& o = objects_[k];
    if (o.shape == Shape::kBox) o.centre = 0.5 * (o.lo + o.hi);
    if (o.visible) initial_mask_ |= std::uint64_t{1} << k;
    if (o.blinks) blink_mask_ |= std::uint64_t{1} << k;
  }
  std::size_t n = walls_.size();
  std::size_t padded = (n + kWallPad - 1) / kWallPad * kWallPad;
  if (padded == 0) padded = kWallPad;
  ax_.assign(padded, kFar);
  ay_.assign(padded, kFar);
  ex_.assign(padded, 0.0f);
  ey_.assign(padded, 0.0f);
  hue_.assign(padded, 0.0f);
  inv_len2_.assign(padded, 0.0f);
  for (std::size_t k = 0; k < n; ++k) {
    ax_[k] = static_cast<float>(walls_[k].a.x);
    ay_[k] = static_cast<float>(walls_[k].a.y);
    ex_[k] = static_cast<float>(walls_[k].b.x - walls_[k].a.x);
    ey_[k] = static_cast<float>(walls_[k].b.y - walls_[k].a.y);
    hue_[k] = static_cast<float>(walls_[k].hue);
    inv_len2_[k] = 1.0f / (ex_[k] * ex_[k] + ey_[k] * ey_[k]);
  }
  // box edges, four per object slot (unused for circles), same SoA layout as the walls
  bx_.assign(4 * objects_.size(), kFar);
  by_.assign(4 * objects_.size(), kFar);
  bex_.assign(4 * objects_.size(), 0.0f);
  bey_.assign(4 * objects_.size(), 0.0f);
  bhue_.assign(4 * objects_.size(), 0.0f);
  for (std::size_t k = 0; k < objects_.size(); ++k) {
    const Object& o = objects_[k];
    if (o.shape != Shape::kBox) continue;
    const Vec2 c[5] = {o.lo, {o.hi.x, o.lo.y}, o.hi, {o.lo.x, o.hi.y}, o.lo};
    for (int e = 0; e < 4; ++e) {
      bx_[4 * k + e] = static_cast<float>(c[e].x);
      by_[4 * k + e] = static_cast<float>(c[e].y);
      bex_[4 * k + e] = static_cast<float>(c[e + 1].x - c[e].x);
      bey_[4 * k + e] = static_cast<float>(c[e + 1].y - c[e].y);
      bhue_[4 * k + e] = static_cast<float>(o.hue);
    }
  }
}

int World::nearest_location(Vec2 p) const {
  int best = -1;
  double bd = kInf;
  for (const Location& l : locations_) {
    Vec2 q = p - l.p;
    double d = dot(q, q);
    if (d < bd) {
      bd = d;
      best = l.id;
    }
  }
  return best;
}

namespace {
// rays x segments: outer loop over segments, inner over ray lanes. Lanes are independent, so the
// inner loop is a plain element-wise update (vectorised, branch-free selects).
inline void cast_segments(const float* __restrict ax, const float* __restrict ay, const float* __restrict ex,
                          const float* __restrict ey, const float* __restrict hu, int n, RayBatch* rays) {
  float* __restrict t = rays->t;
  float* __restrict h = rays->hue;
  const float* __restrict ox = rays->ox;
  const float* __restrict oy = rays->oy;
  const float* __restrict dx = rays->dx;
  const float* __restrict dy = rays->dy;
  for (int k = 0; k < n; ++k) {
    const float sax = ax[k], say = ay[k], sex = ex[k], sey = ey[k], shu = hu[k];
    for (int j = 0; j < kRayLanes; ++j) {
      float wx = sax - ox[j], wy = say - oy[j];
      float den = dx[j] * sey - dy[j] * sex;
      float inv = 1.0f / den;  // inf when parallel: t, s become inf/nan and fail the tests
      float tt = (wx * sey - wy * sex) * inv;
      float s = (wx * dy[j] - wy * dx[j]) * inv;
      bool hit = (tt >= 0.0f) & (s >= 0.0f) & (s <= 1.0f) & (tt < t[j]);
      t[j] = hit ? tt : t[j];
      h[j] = hit ? shu : h[j];
    }
  }
}

// rays x one circle, vectorised over lanes; a ray starting inside hits at t = 0
inline void cast_circle(float cx, float cy, float r, float hue, RayBatch* rays) {
  float* __restrict t = rays->t;
  float* __restrict h = rays->hue;
  for (int j = 0; j < kRayLanes; ++j) {
    float mx = rays->ox[j] - cx, my = rays->oy[j] - cy;
    float cc = mx * mx + my * my - r * r;
    float b = mx * rays->dx[j] + my * rays->dy[j];
    float disc = b * b - cc;
    float tt = cc <= 0.0f ? 0.0f : -b - std::sqrt(std::max(disc, 0.0f));
    bool live = (rays->dx[j] != 0.0f) | (rays->dy[j] != 0.0f);
    bool hit = live & ((cc <= 0.0f) | ((b < 0.0f) & (disc >= 0.0f))) & (tt < t[j]);
    t[j] = hit ? tt : t[j];
    h[j] = hit ? hue : h[j];
  }
}
}  // namespace

void World::cast_walls(RayBatch* rays) const {
  cast_segments(ax_.data(), ay_.data(), ex_.data(), ey_.data(), hue_.data(), padded_walls(), rays);
}

void World::cast_objects(std::uint64_t visible, RayBatch* rays) const {
  for (std::size_t k = 0; k < objects_.size(); ++k) {
    const Object& o = objects_[k];
    if (!o.sensed || !((visible >> k) & 1u)) continue;
    if (o.shape == Shape::kCircle) {
      cast_circle(static_cast<float>(o.centre.x), static_cast<float>(o.centre.y), static_cast<float>(o.radius),
                  static_cast<float>(o.hue), rays);
    } else {
      const std::size_t b = 4 * k;  // the box's four edges
      cast_segments(&bx_[b], &by_[b], &bex_[b], &bey_[b], &bhue_[b], 4, rays);
    }
  }
}

bool World::segment_clear(Vec2 a, Vec2 b) const {
  const Vec2 d = b - a;
  for (const Wall& w : walls_) {
    // ray_segment measures t in units of |d| when d is not a unit vector: t <= 1 is a crossing
    if (ray_segment(a, d, w.a, w.b) <= 1.0) return false;
  }
  return true;
}

double World::clearance(std::uint64_t visible, Vec2 p) const {
  const int n = padded_walls();  // a multiple of kWallPad
  const float px = static_cast<float>(p.x), py = static_cast<float>(p.y);
  const float* __restrict ax = ax_.data();
  const float* __restrict ay = ay_.data();
  const float* __restrict ex = ex_.data();
  const float* __restrict ey = ey_.data();
  const float* __restrict iee = inv_len2_.data();
  // kWallPad running minima (an element-wise update the compiler vectorises), reduced at the end
  float m[kWallPad];
  for (int l = 0; l < kWallPad; ++l) m[l] = kFar * kFar;
  for (int k0 = 0; k0 < n; k0 += kWallPad) {
    for (int l = 0; l < kWallPad; ++l) {
      const int k = k0 + l;
      float wx = px - ax[k], wy = py - ay[k];
      float s = std::min(1.0f, std::max(0.0f, (wx * ex[k] + wy * ey[k]) * iee[k]));
      float qx = wx - s * ex[k], qy = wy - s * ey[k];
      float d2 = qx * qx + qy * qy;
      m[l] = d2 < m[l] ? d2 : m[l];
    }
  }
  float best = m[0];
  for (int l = 1; l < kWallPad; ++l) best = std::min(best, m[l]);
  double c = std::sqrt(static_cast<double>(best));
  for (std::size_t k = 0; k < objects_.size(); ++k) {
    const Object& o = objects_[k];
    if (!o.blocks || !((visible >> k) & 1u)) continue;
    double d = o.shape == Shape::kCircle ? point_circle_distance(p, o.centre, o.radius)
                                         : point_box_distance(p, o.lo, o.hi);
    c = std::min(c, d);
  }
  return c;
}

}  // namespace rcnav::sim
