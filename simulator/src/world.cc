// World construction and the batched ray-cast kernel.
#include "rcnav/sim/world.h"

#include <algorithm>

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
  for (std::size_t k = 0; k < n; ++k) {
    ax_[k] = static_cast<float>(walls_[k].a.x);
    ay_[k] = static_cast<float>(walls_[k].a.y);
    ex_[k] = static_cast<float>(walls_[k].b.x - walls_[k].a.x);
    ey_[k] = static_cast<float>(walls_[k].b.y - walls_[k].a.y);
    hue_[k] = static_cast<float>(walls_[k].hue);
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

void World::cast_walls(RayBatch* rays) const {
  const int n = padded_walls();
  const float* __restrict ax = ax_.data();
  const float* __restrict ay = ay_.data();
  const float* __restrict ex = ex_.data();
  const float* __restrict ey = ey_.data();
  const float* __restrict hu = hue_.data();
  float* __restrict t = rays->t;
  float* __restrict h = rays->hue;
  const float* __restrict ox = rays->ox;
  const float* __restrict oy = rays->oy;
  const float* __restrict dx = rays->dx;
  const float* __restrict dy = rays->dy;
  // outer loop over segments, inner over ray lanes: lanes are independent, so the inner loop is
  // a plain element-wise update (vectorised, branch-free selects)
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

void World::cast_objects(std::uint64_t visible, RayBatch* rays) const {
  for (std::size_t k = 0; k < objects_.size(); ++k) {
    const Object& o = objects_[k];
    if (!o.sensed || !((visible >> k) & 1u)) continue;
    for (int j = 0; j < kRayLanes; ++j) {
      if (rays->dx[j] == 0.0f && rays->dy[j] == 0.0f) continue;
      Vec2 org{rays->ox[j], rays->oy[j]}, dir{rays->dx[j], rays->dy[j]};
      double tt = o.shape == Shape::kCircle ? ray_circle(org, dir, o.centre, o.radius)
                                            : ray_box(org, dir, o.lo, o.hi);
      if (tt < rays->t[j]) {
        rays->t[j] = static_cast<float>(tt);
        rays->hue[j] = static_cast<float>(o.hue);
      }
    }
  }
}

double World::clearance(std::uint64_t visible, Vec2 p) const {
  const int n = padded_walls();
  const float px = static_cast<float>(p.x), py = static_cast<float>(p.y);
  float best = kFar * kFar;
  for (int k = 0; k < n; ++k) {
    float wx = px - ax_[k], wy = py - ay_[k];
    float ee = ex_[k] * ex_[k] + ey_[k] * ey_[k];
    float s = (wx * ex_[k] + wy * ey_[k]) / (ee > 0.0f ? ee : 1.0f);
    s = std::clamp(s, 0.0f, 1.0f);
    float qx = wx - s * ex_[k], qy = wy - s * ey_[k];
    best = std::min(best, qx * qx + qy * qy);
  }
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
