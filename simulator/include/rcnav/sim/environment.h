// rcnav/sim/environment.h — an environment file: geometry, robot, controller and protocol.
//
// Environments live in JSON files (simulator/environments/<name>.json, see docs/simulator.md for
// the format). Loading is strict: unknown keys, wrong types and inconsistent values (a wall of
// zero length, a location outside the world bounds, a protocol object index that does not exist,
// a negative range, a start position inside a wall, ...) throw rcnav::Error naming the field
// path, e.g. "walls[3].x1" or "protocol.targets[2]".
//
// Protocols:
//  * tmaze: episodes from `start`; each episode draws the sign side (left = sides[0], right =
//    sides[1]; balanced within every block of `balance_block` episodes), shows that side's sign
//    and activates its cross; capturing the cross activates that side's goal; capturing the goal
//    ends the episode and the robot is re-placed at the (jittered) start.
//  * targets: one of `targets` is active (shown) at a time; capturing it hides it and shows the
//    next one, forever. `order` "random" (default): the first and every next target are drawn
//    uniformly from the others (never the same twice in a row; each object listed once).
//    "cycle": the targets are visited in the listed order from targets[0], repeating; an object
//    may be listed more than once (e.g. [0, 2, 1, 2]) but never twice in a row, counting the
//    wrap-around from the last entry to the first.
//  * explore: no target; the robot wanders.
// Every protocol toggles the objects flagged `blink` every U(blink.min_steps, blink.max_steps)
// raw steps. A target is captured when the gap between the body and the object is at most
// `capture_gap`.
#pragma once

#include <string>
#include <vector>

#include "rcnav/core/json_read.h"
#include "rcnav/sim/controller.h"
#include "rcnav/sim/robot.h"
#include "rcnav/sim/world.h"

namespace rcnav::sim {

enum class ProtocolKind { kTMaze, kTargets, kExplore };
const char* protocol_name(ProtocolKind k);
enum class TargetOrder { kRandom, kCycle };
const char* target_order_name(TargetOrder o);

struct TMazeSide {
  int sign = -1;   // object index of the sign shown on this side
  int cross = -1;  // object index of the attractive cross at the mouth of this arm
  int goal = -1;   // object index of the goal at the end of this arm
};

struct ProtocolParams {
  ProtocolKind kind = ProtocolKind::kExplore;  // tmaze | targets | explore
  Pose start;                    // start pose (heading in radians)
  double start_jitter = 0.0;     // uniform ± jitter on start x and y, d.u.
  double heading_jitter_deg = 0.0;  // uniform ± jitter on the start heading, degrees
  double capture_gap = 20.0;     // capture when body-to-object gap <= this, d.u.
  std::vector<TMazeSide> sides;  // tmaze: {left, right}
  int balance_block = 60;        // tmaze: sides balanced 50/50 within blocks of this many episodes
  std::vector<int> targets;      // targets: object indices taking turns
  TargetOrder order = TargetOrder::kRandom;  // targets: random other target, or the listed cycle
  double blink_min_steps = 2000; // blink interval, uniform in [min, max] raw steps
  double blink_max_steps = 8000;
};

struct Environment {
  std::string name;         // file stem ("e1")
  std::string description;  // one line for people
  World world;
  RobotParams robot;
  ControllerGains controller;
  ProtocolParams protocol;
};

// Builds an environment from parsed JSON; `name` is used when the file has no "name".
Environment parse_environment(const Json& j, const std::string& name);
// A bundled name ("e1", looked up in $RCNAV_ENV_DIR, else simulator/environments or its
// installed copy: rcnav/core/data_dir.h) or a path to a .json file.
Environment load_environment(const std::string& name_or_path);
// names of the bundled environments, sorted
std::vector<std::string> bundled_environments();

}  // namespace rcnav::sim
