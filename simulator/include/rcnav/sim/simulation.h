// rcnav/sim/simulation.h — many robots at once, deterministic, recorded into Datasets.
//
// A Simulation holds read-only environments (shared by all robots) and the mutable batch state
// of its robots in SoA form: robot r's pose is (x_[r], y_[r], heading_[r]), its object
// visibility mask visible_[r] (bit k = object k shown), its blink timers
// next_blink_[r * kMaxObjects + k], and so on. One raw step of a robot is
//   sense (17 rays, + sensor noise) -> policy -> (+ motor noise, clip) -> record a row ->
//   turn and move (collision) -> protocol (captures, episode end) -> blink timers.
// so row t of a Dataset holds the sensors at pose t, the pose t and the actuator applied at t.
//
// Policy hook: a robot's turn comes from the reactive controller (Policy::kController, the
// default) or from its caller (Policy::kExternal): set_command(r, turn) sets the turn applied at
// each of the robot's following raw steps, clipped to ±max_turn_deg, then the robot's motor noise
// as for the controller. Everything else of the step (sensing and its noise, motion, protocol,
// recording) is the same code for both. A closed loop steps a period, reads the period's rows
// with take_dataset, computes its next command and calls set_command.
//
// Determinism: every random draw comes from RngStream(make_key(seed, stream, robot_id, step[, k]))
// with the robot's own seed and id (RobotSpec) and its own step counter, so a robot's trajectory
// is bit-identical whatever the number of threads or the other robots in the batch. Work is
// split over the ExecutionContext in chunks of robots; each robot is written by one item only.
#pragma once

#include <cstdint>
#include <vector>

#include "rcnav/core/context.h"
#include "rcnav/core/cost.h"
#include "rcnav/data/dataset.h"
#include "rcnav/sim/environment.h"

namespace rcnav::sim {

// robots record into the dataset layer's Dataset (rcnav/data/dataset.h)
using data::Dataset;

// stream ids of make_key(seed, stream, robot_id, step, k)
enum RngStreamId : std::uint64_t {
  kStreamSensorNoise = 1,
  kStreamMotorNoise = 2,
  kStreamSign = 3,    // step slot = block of balance_block episodes
  kStreamTarget = 4,  // step slot = step of the capture
  kStreamBlink = 5,   // k = object index
  kStreamStart = 6,   // step slot = episode
};

// where a robot's turn command comes from
enum class Policy : std::uint8_t {
  kController,  // the reactive controller of the robot's environment (controller.h)
  kExternal,    // the caller, through Simulation::set_command
};

struct RobotSpec {
  int env = 0;                   // index into the simulation's environments
  std::uint64_t seed = 1;        // user seed of this robot's random draws
  std::uint64_t robot_id = 0;    // the robot's own id (keys its draws; not its batch index)
  int max_episodes = 0;          // tmaze: stop after this many completed episodes (0 = never)
  bool record = true;            // append a Dataset row per step
  Policy policy = Policy::kController;  // where the turn command comes from
  int tmaze_side = -1;           // tmaze: sign side of every episode (0 left, 1 right);
                                 // -1 = the seeded balanced schedule (sign_side)
};

// Gap between a robot body of `radius` centred at p and object o (negative when they overlap).
// A target is captured when its gap is <= ProtocolParams::capture_gap.
double object_gap(const Object& o, Vec2 p, double radius);

class Simulation {
 public:
  // Throws rcnav::Error("robots[i].env", ...) for a bad environment index and
  // Error("robots[i].tmaze_side", ...) for a side that is not -1, 0 or 1 or not in a tmaze.
  Simulation(std::vector<Environment> envs, std::vector<RobotSpec> robots);

  // Advances every robot that is not done by up to n raw steps.
  void step(ExecutionContext& ctx, std::int64_t n);
  // Steps until every robot is done (max_episodes reached) or has made max_steps steps.
  void run(ExecutionContext& ctx, std::int64_t max_steps);

  int size() const { return static_cast<int>(specs_.size()); }
  const Environment& environment(int r) const { return envs_[specs_[r].env]; }
  bool done(int r) const { return done_[r] != 0; }
  std::int64_t steps(int r) const { return step_[r]; }
  int episodes(int r) const { return episode_[r]; }      // completed tmaze episodes
  int captures(int r) const { return captures_[r]; }     // targets captured (all protocols)
  int target(int r) const { return target_[r]; }         // active target object, -1 if none
  std::uint64_t visible(int r) const { return visible_[r]; }
  Pose pose(int r) const { return {x_[r], y_[r], heading_[r]}; }
  // shows or hides object k for robot r from its next step on (Error for a bad index); the
  // protocol and blink schedule keep acting on it afterwards
  void set_object_visible(int r, int k, bool visible);
  // tmaze: sign side of episode e of robot r (0 = left, 1 = right): RobotSpec::tmaze_side when
  // set, else from the seeded generator
  int sign_side(int r, int e) const;
  Policy policy(int r) const { return specs_[r].policy; }

  // External robots: the turn (degrees, + = left) applied at each of robot r's following raw
  // steps until the next call; it starts at 0. The step clips it to ±max_turn_deg and adds the
  // robot's motor noise (kStreamMotorNoise), as for the controller. Throws Error("robot") for a
  // bad index, Error("policy") for a controller robot, Error("turn_deg") when not finite.
  void set_command(int r, double turn_deg);
  double command(int r) const { return command_[r]; }
  // Stops robot r now: done(r) becomes true and step() leaves it where it is (Error("robot")
  // for a bad index). Its recorded rows stay.
  void finish(int r);

  // the recorded rows (empty when the robot does not record)
  const Dataset& dataset(int r) const { return data_[r]; }
  // Moves robot r's recorded rows out; the robot records its next steps into a fresh Dataset
  // with the same metadata, so a loop can consume a long run period by period (row 0 of the
  // next take is the robot's step steps(r) at the time of this call).
  Dataset take_dataset(int r);

 private:
  void start_episode(int r);
  void step_robot(int r, std::int64_t n);

  std::vector<Environment> envs_;
  std::vector<RobotSpec> specs_;
  // batch state, SoA (index r)
  std::vector<double> x_, y_, heading_;
  std::vector<std::int64_t> step_;
  std::vector<std::int32_t> episode_, captures_, target_, side_, phase_;
  std::vector<std::int32_t> slot_;  // targets, order "cycle": index of the active entry of protocol.targets
  std::vector<std::uint64_t> visible_;
  std::vector<std::uint8_t> blocked_, done_;
  std::vector<double> command_;           // external robots: the turn of the next steps
  std::vector<std::int64_t> next_blink_;  // r * kMaxObjects + k
  std::vector<Dataset> data_;
};

// Convenience: `robots` robots (ids first_robot_id, first_robot_id + 1, ...) in one environment;
// runs `episodes` tmaze episodes (when > 0) or `steps` raw steps. Returns one Dataset per robot.
struct SimulateOptions {
  std::uint64_t seed = 1;           // user seed
  std::int64_t steps = 0;           // raw steps per robot (when episodes == 0)
  int episodes = 0;                 // tmaze episodes per robot (0: use steps)
  int robots = 1;                   // robots in the batch
  std::uint64_t first_robot_id = 0; // id of the first robot
  std::int64_t max_steps = 100'000'000;  // safety cap with episodes
};
std::vector<Dataset> simulate(const Environment& env, const SimulateOptions& opts, ExecutionContext& ctx);

// Raw steps of one T-maze episode, estimated from the protocol's geometry: the start-to-goal
// distance of each side (along the stem, then the arm) over the robot's speed, 1.5 times for the
// turns and the way the controller wanders.
double estimate_episode_steps(const Environment& env);
// What simulate() costs for `robots` robots of `steps` raw steps each: robot-steps, the sensing
// and motion work (17 rays against every wall and object) and the recorded datasets
// (kDatasetBytesPerRow per row), charged to `field` ("simulation.steps").
Cost estimate_simulate(const Environment& env, double robots, double steps, const std::string& field);

}  // namespace rcnav::sim
