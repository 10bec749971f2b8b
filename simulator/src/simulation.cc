// The batched simulation: one kernel per robot step, robots split over the context's threads.
#include "rcnav/sim/simulation.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "rcnav/core/error.h"
#include "rcnav/core/rng.h"

namespace rcnav::sim {

double object_gap(const Object& o, Vec2 p, double radius) {
  double d = o.shape == Shape::kCircle ? point_circle_distance(p, o.centre, o.radius)
                                       : point_box_distance(p, o.lo, o.hi);
  return d - radius;
}

namespace {
constexpr std::uint64_t bit(int k) { return std::uint64_t{1} << k; }

std::int64_t blink_interval(const ProtocolParams& p, std::uint64_t seed, std::uint64_t id, std::int64_t step, int k) {
  RngStream rng(make_key(seed, kStreamBlink, id, static_cast<std::uint64_t>(step), static_cast<std::uint64_t>(k)));
  return static_cast<std::int64_t>(std::llround(rng.uniform(p.blink_min_steps, p.blink_max_steps)));
}
}  // namespace

Simulation::Simulation(std::vector<Environment> envs, std::vector<RobotSpec> robots)
    : envs_(std::move(envs)), specs_(std::move(robots)) {
  const std::size_t n = specs_.size();
  for (std::size_t r = 0; r < n; ++r) {
    const RobotSpec& s = specs_[r];
    if (s.env < 0 || s.env >= static_cast<int>(envs_.size()))
      throw Error(index_field("robots", r) + ".env", "no environment with index " + std::to_string(s.env));
    if (s.tmaze_side != -1 && (s.tmaze_side < 0 || s.tmaze_side > 1 ||
                               envs_[s.env].protocol.kind != ProtocolKind::kTMaze ||
                               s.tmaze_side >= static_cast<int>(envs_[s.env].protocol.sides.size())))
      throw Error(index_field("robots", r) + ".tmaze_side",
                  "must be -1 (the seeded schedule), or 0 / 1 in a tmaze environment with that side");
  }
  x_.assign(n, 0.0);
  y_.assign(n, 0.0);
  heading_.assign(n, 0.0);
  step_.assign(n, 0);
  episode_.assign(n, 0);
  captures_.assign(n, 0);
  target_.assign(n, -1);
  side_.assign(n, -1);
  phase_.assign(n, 0);
  slot_.assign(n, 0);
  visible_.assign(n, 0);
  blocked_.assign(n, 0);
  done_.assign(n, 0);
  command_.assign(n, 0.0);
  next_blink_.assign(n * kMaxObjects, -1);
  data_.resize(n);
  for (std::size_t r = 0; r < n; ++r) {
    const Environment& env = envs_[specs_[r].env];
    const RobotSpec& s = specs_[r];
    visible_[r] = env.world.initial_visibility();
    for (int k = 0; k < static_cast<int>(env.world.objects().size()); ++k)
      if (env.world.blinking() & bit(k)) next_blink_[r * kMaxObjects + k] = blink_interval(env.protocol, s.seed, s.robot_id, 0, k);
    if (env.protocol.kind == ProtocolKind::kTargets) {
      const auto& t = env.protocol.targets;
      for (int k : t) visible_[r] &= ~bit(k);
      if (env.protocol.order == TargetOrder::kCycle) {
        slot_[r] = 0;  // the listed order from its first entry: no draw
      } else {
        RngStream rng(make_key(s.seed, kStreamTarget, s.robot_id, 0));
        slot_[r] = static_cast<std::int32_t>(rng.below(t.size()));
      }
      target_[r] = t[slot_[r]];
      visible_[r] |= bit(target_[r]);
    }
    Dataset& d = data_[r];
    d.environment = env.name;
    d.seed = s.seed;
    d.robot = static_cast<int>(r);
    d.sample_period = 1.0;
    start_episode(static_cast<int>(r));
  }
}

int Simulation::sign_side(int r, int e) const {
  const RobotSpec& s = specs_[r];
  if (s.tmaze_side >= 0) return s.tmaze_side;
  const int block = envs_[s.env].protocol.balance_block;
  // Fisher-Yates shuffle of block/2 lefts and block/2 rights, one shuffle per block of episodes
  RngStream rng(make_key(s.seed, kStreamSign, s.robot_id, static_cast<std::uint64_t>(e / block)));
  std::uint8_t sides[4096];
  RCNAV_ASSERT(block <= 4096);
  for (int i = 0; i < block; ++i) sides[i] = i < block / 2 ? 0 : 1;
  for (int i = block - 1; i > 0; --i) std::swap(sides[i], sides[rng.below(static_cast<std::uint64_t>(i) + 1)]);
  return sides[e % block];
}

namespace {
void check_robot(int r, int n) {
  if (r < 0 || r >= n) throw Error("robot", "no robot " + std::to_string(r) + " in this batch");
}
}  // namespace

void Simulation::set_command(int r, double turn_deg) {
  check_robot(r, size());
  if (specs_[r].policy != Policy::kExternal)
    throw Error("policy", "robot " + std::to_string(r) + " is driven by its controller, not by set_command");
  if (!std::isfinite(turn_deg)) throw Error("turn_deg", "must be finite");
  command_[r] = turn_deg;
}

void Simulation::finish(int r) {
  check_robot(r, size());
  done_[r] = 1;
}

Dataset Simulation::take_dataset(int r) {
  check_robot(r, size());
  Dataset out = std::move(data_[r]);
  Dataset& d = data_[r];
  d = Dataset{};
  d.environment = out.environment;
  d.seed = out.seed;
  d.robot = out.robot;
  d.sample_period = out.sample_period;
  return out;
}

void Simulation::set_object_visible(int r, int k, bool visible) {
  check_robot(r, size());
  if (k < 0 || k >= static_cast<int>(environment(r).world.objects().size()))
    throw Error("object", "no object " + std::to_string(k) + " in environment '" + environment(r).name + "'");
  visible_[r] = visible ? (visible_[r] | bit(k)) : (visible_[r] & ~bit(k));
}

void Simulation::start_episode(int r) {
  const RobotSpec& s = specs_[r];
  const Environment& env = envs_[s.env];
  const ProtocolParams& p = env.protocol;
  RngStream rng(make_key(s.seed, kStreamStart, s.robot_id, static_cast<std::uint64_t>(episode_[r])));
  x_[r] = p.start.x + p.start_jitter * (2.0 * rng.uniform() - 1.0);
  y_[r] = p.start.y + p.start_jitter * (2.0 * rng.uniform() - 1.0);
  heading_[r] = wrap_angle(p.start.heading + deg2rad(p.heading_jitter_deg * (2.0 * rng.uniform() - 1.0)));
  blocked_[r] = 0;
  if (p.kind == ProtocolKind::kTMaze) {
    for (const TMazeSide& t : p.sides) visible_[r] &= ~(bit(t.sign) | bit(t.cross) | bit(t.goal));
    side_[r] = sign_side(r, episode_[r]);
    const TMazeSide& t = p.sides[side_[r]];
    visible_[r] |= bit(t.sign) | bit(t.cross);
    target_[r] = t.cross;
    phase_[r] = 0;
  }
}

// One piece: the step kernel, one raw step per iteration in the order of the header (sense ->
// policy -> record -> move -> protocol -> blink timers); the parts share the robot's state and
// the step's draws, and the loop is the hot path (no calls through state bundles).
void Simulation::step_robot(int r, std::int64_t n) {
  const RobotSpec& spec = specs_[r];
  const Environment& env = envs_[spec.env];
  const World& world = env.world;
  const RobotParams& rp = env.robot;
  const ProtocolParams& pp = env.protocol;
  const std::vector<Object>& objects = world.objects();
  const int n_objects = static_cast<int>(objects.size());
  const std::uint64_t blink_mask = world.blinking();
  Dataset& ds = data_[r];
  if (spec.record) {
    std::size_t want = ds.x.size() + static_cast<std::size_t>(n);
    if (ds.x.capacity() < want) {
      std::size_t cap = std::max(want, 2 * ds.x.capacity());
      for (auto* v : {&ds.distance, &ds.colour, &ds.contact}) v->reserve(cap * kSensors);
      for (auto* v : {&ds.actuator, &ds.x, &ds.y, &ds.heading}) v->reserve(cap);
      for (auto* v : {&ds.location, &ds.target, &ds.episode}) v->reserve(cap);
    }
  }
  RayBatch rays;
  SensorFrame f;
  for (std::int64_t it = 0; it < n && !done_[r]; ++it) {
    const std::int64_t step = step_[r];
    const std::uint64_t key_step = static_cast<std::uint64_t>(step);
    Pose pose{x_[r], y_[r], heading_[r]};
    const std::uint64_t vis = visible_[r];
    // sense
    sense(world, rp, vis, pose, &rays, &f);
    if (rp.distance_noise > 0.0 || rp.colour_noise > 0.0) {
      RngStream rng(make_key(spec.seed, kStreamSensorNoise, spec.robot_id, key_step));
      add_sensor_noise(rp, rng, &f);
    }
    // policy
    const int tgt = target_[r];
    double u;
    if (spec.policy == Policy::kExternal) {
      u = std::clamp(command_[r], -rp.max_turn_deg, rp.max_turn_deg);
    } else {
      double bearing = 0.0;
      bool perceived = false;
      if (tgt >= 0) {
        Vec2 c = objects[tgt].centre;
        bearing = rad2deg(wrap_angle(std::atan2(c.y - pose.y, c.x - pose.x) - pose.heading));
        perceived = target_perceived(env.controller, world, pose, c, bearing);
      }
      u = controller_turn(env.controller, rp.max_turn_deg, f, perceived, perceived ? bearing : 0.0);
    }
    if (rp.motor_noise_deg > 0.0) {
      RngStream rng(make_key(spec.seed, kStreamMotorNoise, spec.robot_id, key_step));
      u = std::clamp(u + rp.motor_noise_deg * rng.normal(), -rp.max_turn_deg, rp.max_turn_deg);
    }
    // record
    if (spec.record) {
      ds.distance.insert(ds.distance.end(), f.distance, f.distance + kSensors);
      ds.colour.insert(ds.colour.end(), f.colour, f.colour + kSensors);
      ds.contact.insert(ds.contact.end(), f.contact, f.contact + kSensors);
      ds.actuator.push_back(u);
      ds.x.push_back(pose.x);
      ds.y.push_back(pose.y);
      ds.heading.push_back(pose.heading);
      ds.location.push_back(world.nearest_location({pose.x, pose.y}));
      ds.target.push_back(tgt);
      ds.episode.push_back(episode_[r]);
    }
    // move
    blocked_[r] = move(world, rp, vis, u, &pose) ? 1 : 0;
    x_[r] = pose.x;
    y_[r] = pose.y;
    heading_[r] = pose.heading;
    step_[r] = step + 1;
    // protocol
    if (tgt >= 0 && object_gap(objects[tgt], {pose.x, pose.y}, rp.radius) <= pp.capture_gap) {
      ++captures_[r];
      if (pp.kind == ProtocolKind::kTMaze) {
        const TMazeSide& t = pp.sides[side_[r]];
        if (phase_[r] == 0) {
          visible_[r] = (visible_[r] & ~bit(t.cross)) | bit(t.goal);
          target_[r] = t.goal;
          phase_[r] = 1;
        } else {
          ++episode_[r];
          if (spec.max_episodes > 0 && episode_[r] >= spec.max_episodes) {
            done_[r] = 1;
            target_[r] = -1;
          } else {
            start_episode(r);
          }
        }
      } else if (pp.kind == ProtocolKind::kTargets) {
        const auto& ts = pp.targets;
        int pick;
        if (pp.order == TargetOrder::kCycle) {
          // the next entry of the list, wrapping around (entries may repeat, never adjacent)
          pick = (slot_[r] + 1) % static_cast<int>(ts.size());
        } else {
          // a uniformly random other target
          RngStream rng(make_key(spec.seed, kStreamTarget, spec.robot_id, key_step + 1));
          int cur = slot_[r];
          pick = static_cast<int>(rng.below(ts.size() - 1));
          if (pick >= cur) ++pick;
        }
        slot_[r] = pick;
        visible_[r] = (visible_[r] & ~bit(tgt)) | bit(ts[pick]);
        target_[r] = ts[pick];
      }
    }
    // blink timers
    if (blink_mask) {
      for (int k = 0; k < n_objects; ++k) {
        if (!(blink_mask & bit(k))) continue;
        std::int64_t& next = next_blink_[r * kMaxObjects + k];
        if (step + 1 >= next) {
          std::uint64_t toggled = visible_[r] ^ bit(k);
          // never switch a blocking object on on top of the robot: retry next step
          if ((toggled & bit(k)) && objects[k].blocks &&
              object_gap(objects[k], {pose.x, pose.y}, rp.radius) < rp.contact_gap)
            continue;
          visible_[r] = toggled;
          next = step + 1 + blink_interval(pp, spec.seed, spec.robot_id, step + 1, k);
        }
      }
    }
  }
}

void Simulation::step(ExecutionContext& ctx, std::int64_t n) {
  constexpr int kChunk = 4;
  const int nr = size();
  const std::size_t chunks = static_cast<std::size_t>((nr + kChunk - 1) / kChunk);
  ctx.parallel_for(chunks, [&](std::size_t c) {
    const int r0 = static_cast<int>(c) * kChunk, r1 = std::min(nr, r0 + kChunk);
    for (int r = r0; r < r1; ++r) step_robot(r, n);
  });
}

void Simulation::run(ExecutionContext& ctx, std::int64_t max_steps) {
  constexpr std::int64_t kSlice = 20000;
  for (;;) {
    bool all_done = true;
    std::int64_t least = max_steps;
    for (int r = 0; r < size(); ++r)
      if (!done_[r] && step_[r] < max_steps) {
        all_done = false;
        least = std::min(least, step_[r]);
      }
    if (all_done) return;
    step(ctx, std::min(kSlice, max_steps - least));
  }
}

std::vector<Dataset> simulate(const Environment& env, const SimulateOptions& o, ExecutionContext& ctx) {
  if (o.robots < 1) throw Error("robots", "must be at least 1");
  if (o.episodes < 0) throw Error("episodes", "must be >= 0");
  if (o.episodes == 0 && o.steps <= 0) throw Error("steps", "give steps > 0 or episodes > 0");
  if (o.episodes > 0 && env.protocol.kind != ProtocolKind::kTMaze)
    throw Error("episodes", "only tmaze environments have episodes; give steps instead");
  std::vector<RobotSpec> specs(o.robots);
  for (int i = 0; i < o.robots; ++i) {
    specs[i].seed = o.seed;
    specs[i].robot_id = o.first_robot_id + static_cast<std::uint64_t>(i);
    specs[i].max_episodes = o.episodes;
  }
  Simulation sim({env}, std::move(specs));
  if (o.episodes > 0) sim.run(ctx, o.max_steps);
  else sim.step(ctx, o.steps);
  std::vector<Dataset> out;
  for (int i = 0; i < o.robots; ++i) out.push_back(sim.take_dataset(i));
  return out;
}

double estimate_episode_steps(const Environment& env) {
  const ProtocolParams& p = env.protocol;
  const auto& objects = env.world.objects();
  double sum = 0.0;
  int n = 0;
  for (const TMazeSide& side : p.sides) {
    if (side.goal < 0 || side.goal >= static_cast<int>(objects.size())) continue;
    const Vec2 g = objects[side.goal].centre;
    sum += std::abs(g.x - p.start.x) + std::abs(g.y - p.start.y);
    ++n;
  }
  const double speed = env.robot.speed > 0 ? env.robot.speed : 1.0;
  return n == 0 ? 0.0 : 1.5 * sum / n / speed;
}

Cost estimate_simulate(const Environment& env, double robots, double steps, const std::string& field) {
  Cost c;
  const double bodies = static_cast<double>(env.world.walls().size() + env.world.objects().size());
  // per step: 17 rays against every wall and object (~30 flops each), controller and motion
  c.add_robot(field, robots * steps, robots * steps * (kSensors * bodies * 30.0 + 200.0));
  c.add_bytes(field, robots * steps * data::kDatasetBytesPerRow);
  return c;
}

}  // namespace rcnav::sim
