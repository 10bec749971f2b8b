// Sensing and motion of one robot.
#include "rcnav/sim/robot.h"

#include <algorithm>

namespace rcnav::sim {

namespace {
struct SensorTable {
  double c[kSensors], s[kSensors];
  SensorTable() {
    for (int i = 0; i < kSensors; ++i) {
      c[i] = std::cos(sensor_angle(i));
      s[i] = std::sin(sensor_angle(i));
    }
  }
};
const SensorTable& table() {
  static const SensorTable t;
  return t;
}
}  // namespace

void sense(const World& world, const RobotParams& p, std::uint64_t visible, const Pose& pose,
           RayBatch* rays, SensorFrame* out) {
  const SensorTable& tb = table();
  const double ch = std::cos(pose.heading), sh = std::sin(pose.heading);
  for (int j = 0; j < kRayLanes; ++j) {
    if (j < kSensors) {
      // rotate the sensor direction by the heading
      double dx = ch * tb.c[j] - sh * tb.s[j], dy = sh * tb.c[j] + ch * tb.s[j];
      rays->ox[j] = static_cast<float>(pose.x + p.radius * dx);
      rays->oy[j] = static_cast<float>(pose.y + p.radius * dy);
      rays->dx[j] = static_cast<float>(dx);
      rays->dy[j] = static_cast<float>(dy);
    } else {
      rays->ox[j] = rays->oy[j] = rays->dx[j] = rays->dy[j] = 0.0f;
    }
    rays->t[j] = static_cast<float>(p.range);
    rays->hue[j] = 0.0f;
  }
  world.cast_walls(rays);
  world.cast_objects(visible, rays);
  const bool touching = world.clearance(visible, {pose.x, pose.y}) <= p.radius + p.contact_gap;
  const double inv_range = 1.0 / p.range;
  for (int i = 0; i < kSensors; ++i) {
    double t = rays->t[i];
    out->distance[i] = std::min(1.0, t * inv_range);
    out->colour[i] = rays->hue[i] / 360.0;
    out->contact[i] = (t <= p.contact_gap || (touching && t <= p.radius)) ? 1.0 : 0.0;
  }
}

void add_sensor_noise(const RobotParams& p, RngStream& rng, SensorFrame* f) {
  if (p.distance_noise > 0.0)
    for (int i = 0; i < kSensors; ++i)
      f->distance[i] = std::clamp(f->distance[i] + p.distance_noise * rng.normal(), 0.0, 1.0);
  if (p.colour_noise > 0.0)
    for (int i = 0; i < kSensors; ++i)
      f->colour[i] = std::clamp(f->colour[i] + p.colour_noise * rng.normal(), 0.0, 1.0);
}

bool move(const World& world, const RobotParams& p, std::uint64_t visible, double turn_deg, Pose* pose) {
  pose->heading = wrap_angle(pose->heading + deg2rad(turn_deg));
  Vec2 next{pose->x + p.speed * std::cos(pose->heading), pose->y + p.speed * std::sin(pose->heading)};
  if (world.clearance(visible, next) < p.radius) return true;
  pose->x = next.x;
  pose->y = next.y;
  return false;
}

}  // namespace rcnav::sim
