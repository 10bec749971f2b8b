// The motor-schema controller.
#include "rcnav/sim/controller.h"

#include <algorithm>
#include <cmath>

namespace rcnav::sim {

namespace {
struct AngleTable {
  double deg[kSensors], sin[kSensors];
  AngleTable() {
    for (int i = 0; i < kSensors; ++i) {
      deg[i] = -90.0 + 11.25 * i;
      sin[i] = std::sin(deg2rad(deg[i]));
    }
  }
};
const AngleTable kAngles;
}  // namespace

double controller_turn(const ControllerGains& g, double max_turn_deg, const SensorFrame& f,
                       bool has_target, double bearing_deg) {
  double u_obs = 0.0, front = 0.0, front_min = 1.0, free_left = 0.0, free_right = 0.0;
  double ctr_left = 0.0, ctr_right = 0.0, contact_side = 0.0;
  int n_left = 0, n_right = 0;
  bool contact = false;
  for (int i = 0; i < kSensors; ++i) {
    const double th_deg = kAngles.deg[i];
    const double s = kAngles.sin[i];
    const double d = f.distance[i];
    u_obs -= (1.0 - d) * (1.0 - d) * s;
    if (std::abs(th_deg) <= g.front_half_angle_deg) {
      front += (1.0 - d) * (1.0 - d);
      front_min = std::min(front_min, d);
    }
    if (th_deg > 0.0) free_left += d;
    if (th_deg < 0.0) free_right += d;
    if (th_deg >= g.centre_min_angle_deg) {
      ctr_left += d;
      ++n_left;
    }
    if (th_deg <= -g.centre_min_angle_deg) {
      ctr_right += d;
      ++n_right;
    }
    if (f.contact[i] > 0.5) {
      contact = true;
      contact_side += s;
    }
  }
  double bias = g.epsilon;
  if (has_target) bias += g.target_bias * std::clamp(bearing_deg / 45.0, -1.0, 1.0);
  // a soft sign: full turn once one side is clearly freer, a gentle one when it is a close call
  const double side = std::clamp((free_left - free_right + bias) / g.side_width, -1.0, 1.0);
  if (contact) {
    double dir = contact_side > 1e-9 ? -1.0 : contact_side < -1e-9 ? 1.0 : (side >= 0.0 ? 1.0 : -1.0);
    return std::clamp(dir * g.escape_turn_deg, -max_turn_deg, max_turn_deg);
  }
  double u = g.k_obstacle * u_obs + g.k_front * front * side;
  if (n_left > 0 && n_right > 0) u += g.k_centre * (ctr_left / n_left - ctr_right / n_right);
  if (has_target) {
    const double gate = g.target_gate_power == 1.0 ? front_min : std::pow(front_min, g.target_gate_power);
    u += g.k_target * bearing_deg * gate;
  }
  return std::clamp(u, -max_turn_deg, max_turn_deg);
}

bool target_perceived(const ControllerGains& g, const World& world, const Pose& pose, Vec2 c,
                      double bearing_deg) {
  if (std::abs(bearing_deg) > 0.5 * g.target_fov_deg) return false;
  const Vec2 p{pose.x, pose.y};
  if (norm(c - p) > g.target_range) return false;
  return !g.target_line_of_sight || world.segment_clear(p, c);
}

}  // namespace rcnav::sim
