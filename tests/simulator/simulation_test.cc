// The batched simulation: bit-identical across thread counts and batch compositions, dataset
// rows consistent with the motion model, protocol schedules from the seeded generator; the
// policy hook (external robots) against closed forms and against the controller's own run.
#include "rcnav/sim/simulation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <set>

#include "rcnav/core/rng.h"

namespace rcnav::sim {
namespace {

void expect_identical(const Dataset& a, const Dataset& b, const std::string& what) {
  ASSERT_EQ(a.steps(), b.steps()) << what;
  EXPECT_EQ(a.environment, b.environment) << what;
  EXPECT_EQ(a.seed, b.seed) << what;
  // bit-identical: compare exactly (no tolerance)
  EXPECT_EQ(a.distance, b.distance) << what;
  EXPECT_EQ(a.colour, b.colour) << what;
  EXPECT_EQ(a.contact, b.contact) << what;
  EXPECT_EQ(a.actuator, b.actuator) << what;
  EXPECT_EQ(a.x, b.x) << what;
  EXPECT_EQ(a.y, b.y) << what;
  EXPECT_EQ(a.heading, b.heading) << what;
  EXPECT_EQ(a.location, b.location) << what;
  EXPECT_EQ(a.target, b.target) << what;
  EXPECT_EQ(a.episode, b.episode) << what;
}

struct Mixed {
  std::vector<Environment> envs;
  std::vector<RobotSpec> specs;
};
Mixed mixed_batch() {
  Mixed m;
  for (const char* n : {"e1", "e4_targets", "e5", "e3"}) m.envs.push_back(load_environment(n));
  for (int i = 0; i < 8; ++i) {
    RobotSpec s;
    s.env = i % 4;
    s.seed = 100 + i / 3;
    s.robot_id = 40 + i;
    m.specs.push_back(s);
  }
  // add sensor noise to one environment so that stream is exercised too
  m.envs[2].robot.distance_noise = 0.05;
  return m;
}

TEST(Simulation, BitIdenticalAcrossThreadCounts) {
  Mixed m = mixed_batch();
  Simulation one(m.envs, m.specs), two(m.envs, m.specs);
  ExecutionContext c1(1), c2(2);
  one.step(c1, 3000);
  two.step(c2, 1234);  // stepping in slices must not matter either
  two.step(c2, 3000 - 1234);
  for (int r = 0; r < one.size(); ++r) expect_identical(one.dataset(r), two.dataset(r), "robot " + std::to_string(r));
}

TEST(Simulation, RobotAloneEqualsRobotInABatch) {
  Mixed m = mixed_batch();
  ExecutionContext ctx(2);
  Simulation batch(m.envs, m.specs);
  batch.step(ctx, 3000);
  for (int r : {0, 2, 5}) {
    Simulation alone({m.envs[m.specs[r].env]}, {RobotSpec{0, m.specs[r].seed, m.specs[r].robot_id, 0, true}});
    ExecutionContext c1(1);
    alone.step(c1, 3000);
    expect_identical(alone.dataset(0), batch.dataset(r), "robot " + std::to_string(r));
  }
}

TEST(Simulation, SeedsAndIdsGiveDifferentRuns) {
  Environment env = load_environment("e5");
  ExecutionContext ctx(1);
  Simulation sim({env}, {RobotSpec{0, 1, 0, 0, true}, RobotSpec{0, 1, 1, 0, true}, RobotSpec{0, 2, 0, 0, true}});
  sim.step(ctx, 2000);
  EXPECT_NE(sim.dataset(0).actuator, sim.dataset(1).actuator);
  EXPECT_NE(sim.dataset(0).actuator, sim.dataset(2).actuator);
}

TEST(Simulation, RowsFollowTheMotionModel) {
  Environment env = load_environment("e5");
  ExecutionContext ctx(1);
  Simulation sim({env}, {RobotSpec{}});
  sim.step(ctx, 5000);
  const Dataset& d = sim.dataset(0);
  ASSERT_EQ(d.steps(), 5000u);
  ASSERT_EQ(d.distance.size(), 5000u * kSensors);
  EXPECT_EQ(d.sample_period, 1.0);
  for (std::size_t t = 0; t + 1 < d.steps(); ++t) {
    EXPECT_LE(std::abs(d.actuator[t]), env.robot.max_turn_deg);
    EXPECT_EQ(d.heading[t + 1], wrap_angle(d.heading[t] + deg2rad(d.actuator[t])));
    double step = std::hypot(d.x[t + 1] - d.x[t], d.y[t + 1] - d.y[t]);
    EXPECT_TRUE(step == 0.0 || std::abs(step - env.robot.speed) < 1e-9) << t;
    if (step > 0) {
      EXPECT_NEAR(d.x[t + 1] - d.x[t], env.robot.speed * std::cos(d.heading[t + 1]), 1e-9);
      EXPECT_NEAR(d.y[t + 1] - d.y[t], env.robot.speed * std::sin(d.heading[t + 1]), 1e-9);
    }
  }
  // location = nearest labelled triangle (brute force)
  for (std::size_t t = 0; t < d.steps(); t += 97) {
    double best = 1e300;
    int id = -1;
    for (const Location& l : env.world.locations()) {
      double q = std::hypot(d.x[t] - l.p.x, d.y[t] - l.p.y);
      if (q < best) best = q, id = l.id;
    }
    EXPECT_EQ(d.location[t], id);
  }
  for (double v : d.distance) ASSERT_TRUE(v >= 0.0 && v <= 1.0);
  for (double v : d.colour) ASSERT_TRUE(v >= 0.0 && v < 1.0);
  for (int v : d.target) ASSERT_EQ(v, -1);  // explore: no target
}

TEST(Simulation, BlinkScheduleWithinBounds) {
  Environment env = load_environment("e5");
  ExecutionContext ctx(1);
  RobotSpec spec;
  spec.record = false;
  Simulation sim({env}, {spec});
  const std::uint64_t mask = env.world.blinking();
  ASSERT_NE(mask, 0u);
  std::vector<std::int64_t> toggles[kMaxObjects];
  std::uint64_t prev = sim.visible(0);
  for (int t = 1; t <= 60000; ++t) {
    sim.step(ctx, 1);
    std::uint64_t now = sim.visible(0);
    EXPECT_EQ((now ^ prev) & ~mask, 0u);  // only blinking objects change
    for (int k = 0; k < kMaxObjects; ++k)
      if (((now ^ prev) >> k) & 1u) toggles[k].push_back(t);
    prev = now;
  }
  EXPECT_EQ(sim.dataset(0).steps(), 0u);  // not recording
  for (int k = 0; k < kMaxObjects; ++k) {
    if (!((mask >> k) & 1u)) continue;
    ASSERT_GE(toggles[k].size(), 60000u / 8000 - 1) << k;
    for (std::size_t i = 0; i < toggles[k].size(); ++i) {
      std::int64_t gap = toggles[k][i] - (i ? toggles[k][i - 1] : 0);
      EXPECT_GE(gap, env.protocol.blink_min_steps) << k;
      // retries (the robot under a block being switched on) may delay a toggle a little
      EXPECT_LE(gap, env.protocol.blink_max_steps + 200) << k;
    }
  }
}

TEST(Simulation, TMazeSidesBalancedPerBlockAndEpisodesContinuous) {
  Environment env = load_environment("e1");
  Simulation sim({env}, {RobotSpec{0, 9, 0, 0, true}, RobotSpec{0, 9, 1, 0, true}});
  for (int block = 0; block < 3; ++block) {
    int left = 0;
    for (int e = block * 60; e < (block + 1) * 60; ++e) left += sim.sign_side(0, e) == 0;
    EXPECT_EQ(left, 30);
  }
  bool differ = false;
  for (int e = 0; e < 60; ++e) differ |= sim.sign_side(0, e) != sim.sign_side(1, e);
  EXPECT_TRUE(differ);
  ExecutionContext ctx(1);
  sim.step(ctx, 6000);
  const Dataset& d = sim.dataset(0);
  const Pose start = env.protocol.start;
  for (std::size_t t = 1; t < d.steps(); ++t) {
    int de = d.episode[t] - d.episode[t - 1];
    ASSERT_TRUE(de == 0 || de == 1);
    if (de == 1) {  // re-placed at the jittered start
      EXPECT_LE(std::abs(d.x[t] - start.x), env.protocol.start_jitter);
      EXPECT_LE(std::abs(d.y[t] - start.y), env.protocol.start_jitter);
      EXPECT_LE(std::abs(wrap_angle(d.heading[t] - start.heading)), deg2rad(env.protocol.heading_jitter_deg) + 1e-12);
      // the episode starts with the cross of its sign side active
      int side = sim.sign_side(0, d.episode[t]);
      EXPECT_EQ(d.target[t], env.protocol.sides[side].cross);
    }
  }
  EXPECT_GE(d.episode.back(), 3);
}

TEST(Simulation, HidingAnObjectAtRunTime) {
  // E5 robot 0 with both blocks hidden from the start never sees the blocks, given a marker hue
  // here (30 / 360; in the file they share the walls' obstacle hue)
  Json file = read_json_file(std::string(RCNAV_ENV_DIR) + "/e5.json");
  for (Json& o : file["objects"]) o["hue"] = 30;
  Environment env = parse_environment(file, "e5");
  ExecutionContext ctx(1);
  env.protocol.blink_min_steps = env.protocol.blink_max_steps = 1e9;  // no blinking
  Simulation a({env}, {RobotSpec{}}), b({env}, {RobotSpec{}});
  for (int k = 0; k < 2; ++k) b.set_object_visible(0, k, false);
  EXPECT_EQ(b.visible(0) & 3u, 0u);
  a.step(ctx, 30000);
  b.step(ctx, 30000);
  auto sees_block = [](const Dataset& d) {
    for (double c : d.colour)
      if (std::abs(c - 30.0 / 360.0) < 1e-6) return true;
    return false;
  };
  EXPECT_TRUE(sees_block(a.dataset(0)));
  EXPECT_FALSE(sees_block(b.dataset(0)));
  EXPECT_THROW(b.set_object_visible(0, 5, true), Error);
}

// Colour by class: in E4 (its targets are controller-only) and E5 (walls and blocks are obstacles)
// a colour sensor reads only "nothing in range" (0) or the obstacle hue (240 / 360), never a
// code of which wall it sees; in E1 the sign's hue (60 / 360) appears too.
TEST(Simulation, ColourSensorsSeeTheClassOnly) {
  ExecutionContext ctx(1);
  for (const char* name : {"e4", "e5", "e1"}) {
    Environment env = load_environment(name);
    Simulation sim({env}, {RobotSpec{}});
    sim.step(ctx, 20000);
    std::set<double> seen(sim.dataset(0).colour.begin(), sim.dataset(0).colour.end());
    std::set<double> want = {0.0, 240.0 / 360.0};
    if (std::string(name) == "e1") want.insert(60.0 / 360.0);
    EXPECT_EQ(seen, want) << name;
  }
}

// the active target of every row, consecutive repeats merged, and the rows where it changes
struct TargetRuns {
  std::vector<int> sequence;
  std::vector<std::size_t> change_rows;
};
TargetRuns target_runs(const Dataset& d) {
  TargetRuns t;
  for (std::size_t i = 0; i < d.target.size(); ++i)
    if (t.sequence.empty() || d.target[i] != t.sequence.back()) {
      t.sequence.push_back(d.target[i]);
      if (i > 0) t.change_rows.push_back(i);
    }
  return t;
}

// Golden: the random target order of e4 is what it was before the protocol had an "order"
// (recorded with the build of commit e85e13b, `rcnav simulate --env e4 --seed 1 --steps 20000
// --robots 2`); the full-length datasets are bit-identical too (docs/experiments-localisation.md).
TEST(Simulation, TargetsRandomOrderUnchanged) {
  Environment env = load_environment("e4");
  ASSERT_EQ(env.protocol.order, TargetOrder::kRandom);
  ExecutionContext ctx(1);
  Simulation sim({env}, {RobotSpec{0, 1, 0, 0, true}, RobotSpec{0, 1, 1, 0, true}});
  sim.step(ctx, 20000);
  TargetRuns a = target_runs(sim.dataset(0)), b = target_runs(sim.dataset(1));
  EXPECT_EQ(a.sequence, (std::vector<int>{2, 1, 2, 1, 2, 0, 2, 1}));
  EXPECT_EQ(a.change_rows, (std::vector<std::size_t>{1114, 4160, 7191, 10237, 13268, 16314, 19344}));
  EXPECT_EQ(b.sequence, (std::vector<int>{2, 0, 1, 0, 2, 1, 2, 0, 2}));
  EXPECT_EQ(b.change_rows, (std::vector<std::size_t>{1114, 4160, 5613, 7070, 10101, 13147, 16178, 19224}));
  EXPECT_EQ(sim.captures(0), 7);
  EXPECT_EQ(sim.captures(1), 8);
}

TEST(Simulation, TargetsCycleVisitsTheListInOrder) {
  // e4_cycle: left arm (0) -> stem (2) -> right arm (1) -> stem (2) -> left arm ..., every seed
  Environment env = load_environment("e4_cycle");
  ASSERT_EQ(env.protocol.order, TargetOrder::kCycle);
  ExecutionContext ctx(1);
  Simulation sim({env}, {RobotSpec{0, 1, 0, 0, true}, RobotSpec{0, 77, 5, 0, true}});
  sim.step(ctx, 40000);
  const std::vector<int> cycle = env.protocol.targets;
  for (int r = 0; r < 2; ++r) {
    const Dataset& d = sim.dataset(r);
    TargetRuns t = target_runs(d);
    ASSERT_GE(t.sequence.size(), 9u) << "robot " << r;  // two full cycles and more in 40k steps
    EXPECT_EQ(sim.captures(r), static_cast<int>(t.sequence.size()) - 1);
    for (std::size_t i = 0; i < t.sequence.size(); ++i) EXPECT_EQ(t.sequence[i], cycle[i % cycle.size()]) << i;
    // each change is a capture: the robot is at the target it just left
    for (std::size_t k = 0; k < t.change_rows.size(); ++k) {
      std::size_t row = t.change_rows[k];
      const Object& o = env.world.objects()[static_cast<std::size_t>(t.sequence[k])];
      EXPECT_LE(std::hypot(d.x[row] - o.centre.x, d.y[row] - o.centre.y),
                o.radius + env.robot.radius + env.protocol.capture_gap + 1e-9);
    }
    // one target visible at a time
    int shown = 0;
    for (int k : {0, 1, 2}) shown += (sim.visible(r) >> k) & 1;
    EXPECT_EQ(shown, 1);
  }
  // a cycle need not start with the smallest index, and repeats are optional
  Json j = read_json_file(std::string(RCNAV_ENV_DIR) + "/e4.json");
  j["protocol"]["order"] = "cycle";
  j["protocol"]["targets"] = Json::array({1, 0, 2});
  Simulation s3({parse_environment(j, "e4_102")}, {RobotSpec{}});
  s3.step(ctx, 40000);
  TargetRuns t3 = target_runs(s3.dataset(0));
  ASSERT_GE(t3.sequence.size(), 7u);
  for (std::size_t i = 0; i < t3.sequence.size(); ++i) EXPECT_EQ(t3.sequence[i], (std::vector<int>{1, 0, 2})[i % 3]) << i;
}

TEST(Simulation, SimulateConvenienceAndErrors) {
  Environment env = load_environment("e1");
  ExecutionContext ctx(2);
  SimulateOptions o;
  o.episodes = 3;
  o.robots = 2;
  std::vector<Dataset> ds = simulate(env, o, ctx);
  ASSERT_EQ(ds.size(), 2u);
  EXPECT_EQ(ds[0].episode.back(), 2);
  EXPECT_EQ(ds[1].robot, 1);
  EXPECT_NE(ds[0].actuator, ds[1].actuator);
  SimulateOptions bad;
  EXPECT_THROW(simulate(env, bad, ctx), Error);  // neither steps nor episodes
  bad.episodes = 2;
  EXPECT_THROW(simulate(load_environment("e5"), bad, ctx), Error);
  try {
    Simulation s({env}, {RobotSpec{3}});
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.field(), "robots[0].env");
  }
}

// ---- the policy hook ---------------------------------------------------------------------------

RobotSpec external(std::uint64_t seed, std::uint64_t id) {
  RobotSpec s;
  s.seed = seed;
  s.robot_id = id;
  s.policy = Policy::kExternal;
  return s;
}

std::string field_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.field();
  }
  return "(no error)";
}

TEST(SimulationPolicy, ZeroCommandWithoutMotorNoiseDrivesStraight) {
  // E1's stem: 150 d.u. wide, the start ±10 d.u. and ±5° off its centre line; in 400 steps the
  // robot drifts at most 400 sin(5°) = 35 d.u. sideways, so it never reaches a wall
  Environment env = load_environment("e1");
  ASSERT_EQ(env.robot.motor_noise_deg, 0.0);
  ExecutionContext ctx(1);
  Simulation sim({env}, {external(3, 7)});
  sim.step(ctx, 400);
  const Dataset& d = sim.dataset(0);
  ASSERT_EQ(d.steps(), 400u);
  const double x0 = d.x[0], y0 = d.y[0], h0 = d.heading[0];
  for (std::size_t t = 0; t < d.steps(); ++t) {
    EXPECT_EQ(d.actuator[t], 0.0);
    EXPECT_EQ(d.heading[t], h0);
    // x_t = x_0 + t speed cos(h_0), y_t likewise (up to the rounding of t additions)
    const double tt = static_cast<double>(t);
    EXPECT_NEAR(d.x[t], x0 + tt * env.robot.speed * std::cos(h0), 1e-10) << t;
    EXPECT_NEAR(d.y[t], y0 + tt * env.robot.speed * std::sin(h0), 1e-10) << t;
  }
  EXPECT_NEAR(sim.pose(0).y, y0 + 400.0 * std::sin(h0), 1e-10);
}

TEST(SimulationPolicy, CommandIsClippedThenGetsTheRobotsMotorNoise) {
  // the applied turn of step t is clamp(clamp(c) + sigma * normal of the simulator's motor
  // stream key (seed, kStreamMotorNoise, robot_id, t)), drawn here independently
  Environment env = load_environment("e5");
  env.robot.motor_noise_deg = 4.0;
  ExecutionContext ctx(1);
  Simulation sim({env}, {external(11, 5)});
  const double commands[] = {3.0, -40.0, 40.0, 0.0};
  for (int p = 0; p < 4; ++p) {
    sim.set_command(0, commands[p]);
    EXPECT_EQ(sim.command(0), commands[p]);
    sim.step(ctx, 50);
  }
  const Dataset& d = sim.dataset(0);
  ASSERT_EQ(d.steps(), 200u);
  const double m = env.robot.max_turn_deg;
  for (std::size_t t = 0; t < d.steps(); ++t) {
    RngStream rng(make_key(11, kStreamMotorNoise, 5, t));
    const double want = std::clamp(std::clamp(commands[t / 50], -m, m) + 4.0 * rng.normal(), -m, m);
    ASSERT_EQ(d.actuator[t], want) << t;
    if (t + 1 < d.steps()) {
      ASSERT_EQ(d.heading[t + 1], wrap_angle(d.heading[t] + deg2rad(want))) << t;
    }
  }
}

TEST(SimulationPolicy, ReplayingTheControllersCommandsReproducesItsRunBitForBit) {
  // the same seed and id, once with the controller and once external with the controller's
  // recorded actuator given step by step: every row is bit-identical (sensor noise included,
  // drawn from the same keyed stream), across T-maze episodes, target captures and blinks
  for (const char* name : {"e1", "e4", "e5"}) {
    Environment env = load_environment(name);
    env.robot.distance_noise = 0.05;
    env.robot.colour_noise = 0.02;
    env.robot.motor_noise_deg = 0.0;  // so the recorded actuator is the controller's command
    ExecutionContext ctx(1);
    RobotSpec ctl;
    ctl.seed = 21;
    ctl.robot_id = 4;
    Simulation a({env}, {ctl}), b({env}, {external(21, 4)});
    const std::int64_t n = 12000;  // E5's blocks blink within 2000..8000 steps
    a.step(ctx, n);
    const Dataset& da = a.dataset(0);
    for (std::int64_t t = 0; t < n; ++t) {
      b.set_command(0, da.actuator[static_cast<std::size_t>(t)]);
      b.step(ctx, 1);
    }
    expect_identical(da, b.dataset(0), name);
    EXPECT_EQ(a.captures(0), b.captures(0)) << name;
    EXPECT_EQ(a.episodes(0), b.episodes(0)) << name;
    EXPECT_EQ(a.visible(0), b.visible(0)) << name;
    if (env.protocol.kind != ProtocolKind::kExplore) {
      EXPECT_GT(a.captures(0), 0) << name;
    }
  }
}

// external robots steered from their own recorded rows, a period at a time (a closed loop)
std::vector<Dataset> closed_loop_run(int threads) {
  std::vector<Environment> envs{load_environment("e1"), load_environment("e5")};
  envs[0].robot.motor_noise_deg = 1.0;
  envs[1].robot.distance_noise = 0.05;
  std::vector<RobotSpec> specs;
  for (int i = 0; i < 9; ++i) {
    RobotSpec s = external(50 + i % 2, 30 + i);
    s.env = i % 2;
    specs.push_back(s);
  }
  ExecutionContext ctx(threads);
  Simulation sim(envs, specs);
  std::vector<Dataset> all(specs.size());
  for (int p = 0; p < 30; ++p) {
    sim.step(ctx, 37);
    for (int r = 0; r < sim.size(); ++r) {
      Dataset d = sim.take_dataset(r);
      EXPECT_EQ(d.steps(), 37u);
      EXPECT_EQ(d.robot, r);
      const double* last = d.distance.data() + (d.steps() - 1) * kSensors;
      sim.set_command(r, 20.0 * (last[16] - last[0]));  // turn towards the freer side
      Dataset& a = all[static_cast<std::size_t>(r)];
      if (p == 0) {
        a = d;
        continue;
      }
      for (auto [to, from] : {std::pair{&a.distance, &d.distance}, {&a.colour, &d.colour}, {&a.contact, &d.contact},
                              {&a.actuator, &d.actuator}, {&a.x, &d.x}, {&a.y, &d.y}, {&a.heading, &d.heading}})
        to->insert(to->end(), from->begin(), from->end());
    }
  }
  return all;
}

TEST(SimulationPolicy, ExternalRobotsAreBitIdenticalAcrossThreadCounts) {
  std::vector<Dataset> one = closed_loop_run(1), three = closed_loop_run(3);
  for (std::size_t r = 0; r < one.size(); ++r) {
    ASSERT_EQ(one[r].steps(), 30u * 37u);
    EXPECT_EQ(one[r].distance, three[r].distance) << r;
    EXPECT_EQ(one[r].colour, three[r].colour) << r;
    EXPECT_EQ(one[r].actuator, three[r].actuator) << r;
    EXPECT_EQ(one[r].x, three[r].x) << r;
    EXPECT_EQ(one[r].y, three[r].y) << r;
    EXPECT_EQ(one[r].heading, three[r].heading) << r;
  }
}

TEST(SimulationPolicy, TakenRowsContinueTheRecording) {
  // taking the rows every period gives the rows of one recording in one piece
  Environment env = load_environment("e1");
  ExecutionContext ctx(1);
  RobotSpec spec;
  spec.seed = 5;
  Simulation whole({env}, {spec}), parts({env}, {spec});
  whole.step(ctx, 3000);
  std::vector<double> x, act;
  for (int p = 0; p < 3; ++p) {
    parts.step(ctx, 1000);
    Dataset d = parts.take_dataset(0);
    EXPECT_EQ(d.environment, "e1");
    EXPECT_EQ(d.seed, 5u);
    x.insert(x.end(), d.x.begin(), d.x.end());
    act.insert(act.end(), d.actuator.begin(), d.actuator.end());
  }
  EXPECT_EQ(parts.dataset(0).steps(), 0u);
  EXPECT_EQ(x, whole.dataset(0).x);
  EXPECT_EQ(act, whole.dataset(0).actuator);
}

TEST(SimulationPolicy, FixedTMazeSideAndFinish) {
  Environment env = load_environment("e1");
  ExecutionContext ctx(1);
  RobotSpec right;
  right.seed = 9;
  right.tmaze_side = 1;
  RobotSpec left = right;
  left.tmaze_side = 0;
  Simulation sim({env}, {right, left, external(9, 2)});
  for (int e = 0; e < 60; ++e) {
    EXPECT_EQ(sim.sign_side(0, e), 1);
    EXPECT_EQ(sim.sign_side(1, e), 0);
  }
  const std::uint64_t sign_r = std::uint64_t{1} << env.protocol.sides[1].sign;
  const std::uint64_t sign_l = std::uint64_t{1} << env.protocol.sides[0].sign;
  EXPECT_TRUE(sim.visible(0) & sign_r);
  EXPECT_FALSE(sim.visible(0) & sign_l);
  EXPECT_EQ(sim.target(1), env.protocol.sides[0].cross);
  sim.step(ctx, 5000);
  ASSERT_GE(sim.episodes(0), 2);
  for (int v : sim.dataset(0).target)
    EXPECT_TRUE(v == env.protocol.sides[1].cross || v == env.protocol.sides[1].goal) << v;
  // a finished robot stays where it is
  sim.finish(2);
  const Pose p = sim.pose(2);
  const std::int64_t s = sim.steps(2);
  sim.step(ctx, 100);
  EXPECT_TRUE(sim.done(2));
  EXPECT_EQ(sim.steps(2), s);
  EXPECT_EQ(sim.pose(2).x, p.x);
  EXPECT_EQ(sim.steps(0), 5100);
}

TEST(SimulationPolicy, BadArgumentsNameTheField) {
  Environment e1 = load_environment("e1"), e4 = load_environment("e4");
  Simulation sim({e1}, {RobotSpec{}, external(1, 1)});
  EXPECT_EQ(field_of([&] { sim.set_command(2, 0.0); }), "robot");
  EXPECT_EQ(field_of([&] { sim.set_command(-1, 0.0); }), "robot");
  EXPECT_EQ(field_of([&] { sim.set_command(0, 1.0); }), "policy");
  EXPECT_EQ(field_of([&] { sim.set_command(1, std::nan("")); }), "turn_deg");
  EXPECT_EQ(field_of([&] { sim.finish(5); }), "robot");
  EXPECT_EQ(field_of([&] { sim.take_dataset(-3); }), "robot");
  EXPECT_EQ(field_of([&] { sim.set_command(1, 2.5); }), "(no error)");
  RobotSpec bad;
  bad.tmaze_side = 2;
  EXPECT_EQ(field_of([&] { Simulation s({e1}, {RobotSpec{}, bad}); }), "robots[1].tmaze_side");
  bad.tmaze_side = 0;  // no sign sides outside a tmaze
  EXPECT_EQ(field_of([&] { Simulation s({e1, e4}, {RobotSpec{}, RobotSpec{}, RobotSpec{1, 1, 0, 0, true, Policy::kController, 0}}); }),
            "robots[2].tmaze_side");
}

}  // namespace
}  // namespace rcnav::sim
