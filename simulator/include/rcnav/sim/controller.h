// rcnav/sim/controller.h — the reactive motor-schema controller that generates trajectories.
//
// Deterministic given its inputs (noise is added by the simulation, not here). Angles in
// degrees, + = left; d_i are the distance readings in [0, 1], theta_i the sensor angles.
//   u_obs   = -k_obstacle * sum_i (1 - d_i)^2 sin(theta_i)                 side repulsion
//   u_front =  k_front * sum_{|theta| <= front} (1 - d_i)^2 * side         turn to the freer side
//             side = clamp((sum_{theta>0} d_i - sum_{theta<0} d_i + epsilon
//                           + target_bias * clamp(b / 45, -1, 1)) / side_width, -1, 1)
//   u_ctr   =  k_centre * (mean_{theta >= ctr} d - mean_{theta <= -ctr} d)  corridor centring
//   u_tgt   =  k_target * b * min_{|theta| <= front} d_i ^ target_gate_power  gated attraction
// where b is the bearing of the active target in degrees, and the target terms apply only while
// the robot perceives the target (target_perceived below; 0 when there is none).
// Any contact sensor on: turn escape_turn_deg away from the side in contact (to the freer side
// when the contact is symmetric). The sum is clipped to ±max_turn_deg.
#pragma once

#include <limits>

#include "rcnav/sim/robot.h"
#include "rcnav/sim/world.h"

namespace rcnav::sim {

struct ControllerGains {
  double k_obstacle = 20.0;            // side repulsion gain, degrees
  double k_front = 15.0;               // front avoidance gain, degrees
  double front_half_angle_deg = 22.5;  // sensors with |theta| <= this form the front
  double k_centre = 10.0;              // corridor centring gain, degrees
  double centre_min_angle_deg = 45.0;  // side sensors used for centring: |theta| >= this
  double k_target = 0.5;               // attraction gain, degrees per degree of bearing
  double target_gate_power = 1.0;      // exponent on the front clearance that gates attraction
  double target_bias = 0.0;            // pull of the target side into the front-avoidance choice
  double epsilon = 0.01;               // tie-break of the front-avoidance side (+ = left)
  double side_width = 0.5;             // free-space difference that gives a full front turn
  double escape_turn_deg = 15.0;       // turn on contact, degrees
  // Perception of the active target (the target terms above act only while it is perceived).
  // The defaults, unlimited range, a full circle and no occlusion, are the notes' model for
  // E4/E5, whose targets lie far beyond the sensors' range and around corners (the paper's robot
  // is attracted to them across the whole maze). The T-maze files use the distance sensors'
  // range, their -90..+90 degree arc and line of sight instead: the paper's robot senses the
  // cross of the correct arm with its sensors, so it cannot steer toward it from the stem.
  double target_range = std::numeric_limits<double>::infinity();  // centre-to-centre, d.u.
  double target_fov_deg = 360.0;       // full field of view, centred on the heading
  bool target_line_of_sight = false;   // a wall between robot and target hides it
};

// Whether a robot at `pose` perceives a target centred at c, given its bearing in degrees:
// within target_range, |bearing| <= target_fov_deg / 2 and, with target_line_of_sight, no wall
// of `world` crossing the segment from the robot's centre to c.
bool target_perceived(const ControllerGains& g, const World& world, const Pose& pose, Vec2 c,
                      double bearing_deg);

// Heading change in degrees within ±max_turn_deg. bearing_deg is used when has_target.
double controller_turn(const ControllerGains& g, double max_turn_deg, const SensorFrame& f,
                       bool has_target, double bearing_deg);

}  // namespace rcnav::sim
