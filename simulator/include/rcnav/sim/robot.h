// rcnav/sim/robot.h — the robot body, its 17 sensor positions and one motion step.
//
// Body: a disc of `radius` moving at constant `speed` d.u. per step. Sensor i (0..16) points at
// theta_i = -90° + 11.25° * i from the heading (0 rightmost, 8 ahead, 16 leftmost). Each
// position has three sensors:
//  * distance: a ray from the body perimeter; d / range in [0, 1], 1 = nothing within range;
//    optional Gaussian noise N(0, distance_noise) on the normalised value, clipped to [0, 1];
//  * colour: hue / 360 of the first wall or sensed object hit within range, 0 = none
//    (optional Gaussian noise N(0, colour_noise), clipped to [0, 1]);
//  * contact: 1 when the gap along the ray is <= contact_gap, or when the body touches an
//    obstacle (clearance <= radius + contact_gap) and the ray hits within one radius.
// Motion: heading += turn (clipped to ±max_turn_deg); the disc moves `speed` along the new
// heading unless that position overlaps a wall or a visible blocking object, in which case it
// stays put (and the step reports `blocked`).
#pragma once

#include <cstdint>

#include "rcnav/core/rng.h"
#include "rcnav/data/dataset.h"
#include "rcnav/sim/world.h"

namespace rcnav::sim {

// the robot's 17 sensors: the dataset layer owns the row layout (rcnav/data/dataset.h)
using data::kSensors;

struct RobotParams {
  double radius = 15.0;          // body radius, d.u.
  double speed = 1.0;            // d.u. per step
  double max_turn_deg = 15.0;    // actuator limit per step, degrees
  double range = 300.0;          // distance sensor range R, d.u.
  double contact_gap = 1.0;      // contact when the gap is at most this, d.u.
  double distance_noise = 0.0;   // sigma of the noise on d / R (0 = none)
  double colour_noise = 0.0;     // sigma of the noise on hue / 360 (0 = none)
  double motor_noise_deg = 0.0;  // sigma of the noise added to the actuator, degrees
};

struct Pose {
  double x = 0.0, y = 0.0;  // d.u.
  double heading = 0.0;     // radians, (-pi, pi]
};

// sensor angle relative to the heading, radians
inline double sensor_angle(int i) { return deg2rad(-90.0 + 11.25 * i); }

struct SensorFrame {
  double distance[kSensors];
  double colour[kSensors];
  double contact[kSensors];
};

// Noise-free readings at `pose` with the objects in `visible` shown. `rays` is scratch space.
void sense(const World& world, const RobotParams& p, std::uint64_t visible, const Pose& pose,
           RayBatch* rays, SensorFrame* out);
// Adds the configured Gaussian noise (draws 17 normals per noisy channel from rng).
void add_sensor_noise(const RobotParams& p, RngStream& rng, SensorFrame* f);
// Turns by turn_deg (already clipped) and moves; returns true when the move was blocked.
bool move(const World& world, const RobotParams& p, std::uint64_t visible, double turn_deg, Pose* pose);

}  // namespace rcnav::sim
