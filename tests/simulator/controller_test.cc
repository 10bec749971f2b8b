// The motor-schema controller against a plainly written reference, and the behaviour it must
// show in the real environment files (E1-E3 goals, E4 captures, E5 coverage).
#include "rcnav/sim/controller.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <cmath>
#include <map>
#include <memory>
#include <set>

#include "rcnav/core/rng.h"
#include "rcnav/sim/simulation.h"

namespace rcnav::sim {
namespace {

// the formula from controller.h, written out term by term
double reference_turn(const ControllerGains& g, double max_turn, const SensorFrame& f, bool has_t, double b) {
  double th[kSensors];
  for (int i = 0; i < kSensors; ++i) th[i] = -90.0 + 11.25 * i;
  bool contact = false;
  double cside = 0;
  for (int i = 0; i < kSensors; ++i)
    if (f.contact[i] > 0.5) {
      contact = true;
      cside += std::sin(th[i] * kPi / 180);
    }
  double fl = 0, fr = 0;
  for (int i = 0; i < kSensors; ++i) {
    if (th[i] > 0) fl += f.distance[i];
    if (th[i] < 0) fr += f.distance[i];
  }
  double bias = g.epsilon + (has_t ? g.target_bias * std::max(-1.0, std::min(1.0, b / 45.0)) : 0.0);
  double side = std::max(-1.0, std::min(1.0, (fl - fr + bias) / g.side_width));
  if (contact) {
    double dir = cside > 1e-9 ? -1 : cside < -1e-9 ? 1 : (side >= 0 ? 1 : -1);
    return std::max(-max_turn, std::min(max_turn, dir * g.escape_turn_deg));
  }
  double obs = 0, front = 0, fmin = 1, cl = 0, cr = 0;
  int nl = 0, nr = 0;
  for (int i = 0; i < kSensors; ++i) {
    double d = f.distance[i];
    obs += -(1 - d) * (1 - d) * std::sin(th[i] * kPi / 180);
    if (std::abs(th[i]) <= g.front_half_angle_deg) {
      front += (1 - d) * (1 - d);
      fmin = std::min(fmin, d);
    }
    if (th[i] >= g.centre_min_angle_deg) cl += d, ++nl;
    if (th[i] <= -g.centre_min_angle_deg) cr += d, ++nr;
  }
  double u = g.k_obstacle * obs + g.k_front * front * side + g.k_centre * (cl / nl - cr / nr);
  if (has_t) u += g.k_target * b * std::pow(fmin, g.target_gate_power);
  return std::max(-max_turn, std::min(max_turn, u));
}

TEST(Controller, MatchesReferenceOnRandomFrames) {
  ControllerGains g = load_environment("e1").controller;
  RngStream rng(make_key(11, 2));
  for (int trial = 0; trial < 2000; ++trial) {
    SensorFrame f{};
    for (int i = 0; i < kSensors; ++i) {
      f.distance[i] = rng.uniform() < 0.3 ? 1.0 : rng.uniform();
      f.contact[i] = rng.uniform() < 0.02 ? 1.0 : 0.0;
    }
    bool has_t = rng.uniform() < 0.5;
    double b = rng.uniform(-180, 180);
    double max_turn = trial % 2 ? 15.0 : 1000.0;  // also check the unclipped sum
    EXPECT_NEAR(controller_turn(g, max_turn, f, has_t, b), reference_turn(g, max_turn, f, has_t, b), 1e-9) << trial;
  }
}

TEST(Controller, ClipsAndEscapesContact) {
  ControllerGains g;
  SensorFrame f{};
  for (int i = 0; i < kSensors; ++i) f.distance[i] = 1.0, f.contact[i] = 0.0;
  EXPECT_NEAR(controller_turn(g, 15, f, false, 0), 0.0, 1e-12);  // open space: straight on
  EXPECT_EQ(controller_turn(g, 15, f, true, 170), 15.0);         // target behind-left: full left
  EXPECT_EQ(controller_turn(g, 15, f, true, -170), -15.0);
  f.contact[14] = 1.0;  // contact on the left: turn right
  f.distance[14] = 0.0;
  EXPECT_EQ(controller_turn(g, 15, f, true, 90), -g.escape_turn_deg);
  f.contact[14] = 0.0, f.distance[14] = 1.0;
  f.contact[3] = 1.0, f.distance[3] = 0.0;  // on the right: turn left
  EXPECT_EQ(controller_turn(g, 15, f, false, 0), g.escape_turn_deg);
  // wall close on the right only: repulsion turns left
  SensorFrame w{};
  for (int i = 0; i < kSensors; ++i) w.distance[i] = i < 4 ? 0.1 : 1.0;
  EXPECT_GT(controller_turn(g, 15, w, false, 0), 0.0);
}

// target_perceived against the geometry written out: range, field of view, line of sight
TEST(Controller, PerceivesTargetsWithinRangeFieldOfViewAndSight) {
  World world({Wall{{100, -50}, {100, 50}, 30}}, {}, {}, {-500, -500}, {500, 500});
  ControllerGains g;  // defaults: unlimited range, full circle, no occlusion
  const Pose at_origin{0, 0, 0};
  EXPECT_TRUE(target_perceived(g, world, at_origin, {1e6, 0}, 0));
  EXPECT_TRUE(target_perceived(g, world, at_origin, {-50, 0}, 180));
  g.target_range = 300;
  g.target_fov_deg = 180;
  g.target_line_of_sight = true;
  EXPECT_TRUE(target_perceived(g, world, at_origin, {0, 299}, 90));    // edge of the arc, in range
  EXPECT_FALSE(target_perceived(g, world, at_origin, {0, 301}, 90));   // out of range
  EXPECT_FALSE(target_perceived(g, world, at_origin, {-1, 10}, 95.7)); // behind the arc
  EXPECT_FALSE(target_perceived(g, world, at_origin, {150, 0}, 0));    // behind the wall at x = 100
  EXPECT_TRUE(target_perceived(g, world, at_origin, {150, 100}, 33.7)); // past the wall's end
  EXPECT_TRUE(target_perceived(g, world, at_origin, {90, 0}, 0));      // in front of the wall
  g.target_line_of_sight = false;
  EXPECT_TRUE(target_perceived(g, world, at_origin, {150, 0}, 0));
}

// one controller robot recording 60 T-maze episodes of env (on 2 threads)
std::unique_ptr<Simulation> sixty_episodes(const Environment& env, std::uint64_t seed, std::uint64_t robot_id) {
  ExecutionContext ctx(2);
  RobotSpec spec;
  spec.seed = seed;
  spec.robot_id = robot_id;
  spec.max_episodes = 60;
  auto sim = std::make_unique<Simulation>(std::vector<Environment>{env}, std::vector<RobotSpec>{spec});
  sim->run(ctx, 2'000'000);
  return sim;
}

// last row of every episode must lie in the capture zone of the goal of that episode's side
void check_tmaze(const char* name, double calibration) {
  Environment env = load_environment(name);
  const auto run = sixty_episodes(env, 2008, 3);
  const Simulation& sim = *run;
  ASSERT_TRUE(sim.done(0)) << name;
  ASSERT_EQ(sim.episodes(0), 60);
  const Dataset& d = sim.dataset(0);
  std::map<int, std::size_t> last, length;
  for (std::size_t t = 0; t < d.steps(); ++t) last[d.episode[t]] = t, ++length[d.episode[t]];
  ASSERT_EQ(last.size(), 60u);
  int left = 0;
  double mean = 0;
  const auto& obj = env.world.objects();
  for (const auto& [e, t] : last) {
    int side = sim.sign_side(0, e);
    left += side == 0;
    const Object& goal = obj[env.protocol.sides[side].goal];
    const Object& wrong = obj[env.protocol.sides[1 - side].goal];
    double reach = goal.radius + env.robot.radius + env.protocol.capture_gap + env.robot.speed;
    EXPECT_LE(norm(Vec2{d.x[t], d.y[t]} - goal.centre), reach) << name << " episode " << e;
    EXPECT_GT(norm(Vec2{d.x[t], d.y[t]} - wrong.centre), 300.0) << name << " episode " << e;
    mean += length[e] / 60.0;
  }
  EXPECT_EQ(left, 30) << name;  // balanced 30/30
  // near the calibration of the notes (E1 1300, E2 1900, E3 2800 raw steps)
  EXPECT_NEAR(mean, calibration, 0.15 * calibration) << name;
  // no contact: the controller keeps off the walls
  EXPECT_EQ(*std::max_element(d.contact.begin(), d.contact.end()), 0.0) << name;
}

// Stem statistics of the T-maze episodes of one robot: per episode, the mean lateral offset
// from the stem's centre line and the mean heading, over the stem from past the sign to 150 d.u.
// before the T-bar (the robot cannot see into the bar from there); grouped by sign side.
struct StemStats {
  std::vector<double> offset[2], heading[2];
  int correct_first_arm = 0, episodes = 0;
};

StemStats stem_stats(const Environment& env) {
  const auto run = sixty_episodes(env, 77, 1);
  const Simulation& sim = *run;
  EXPECT_TRUE(sim.done(0));
  const Dataset& d = sim.dataset(0);
  const auto& obj = env.world.objects();
  const double centre_x = env.protocol.start.x;
  const double sign_end = obj[env.protocol.sides[0].sign].hi.y;
  const double bar_y = obj[env.protocol.sides[0].cross].centre.y - 75.0;  // the T-bar's floor
  const double lo = sign_end + 50.0, hi = bar_y - 150.0;
  StemStats s;
  std::map<int, std::array<double, 3>> acc;  // episode -> (sum offset, sum heading, n)
  std::map<int, int> first_arm;              // episode -> side of the first arm entered
  for (std::size_t t = 0; t < d.steps(); ++t) {
    const int e = d.episode[t];
    if (d.y[t] >= lo && d.y[t] <= hi) {
      auto& a = acc[e];
      a[0] += d.x[t] - centre_x;
      a[1] += rad2deg(d.heading[t]);
      a[2] += 1;
    }
    if (d.y[t] > bar_y && std::abs(d.x[t] - centre_x) > 100.0 && !first_arm.count(e))
      first_arm[e] = d.x[t] < centre_x ? 0 : 1;
  }
  for (const auto& [e, a] : acc) {
    const int side = sim.sign_side(0, e);
    s.offset[side].push_back(a[0] / a[2]);
    s.heading[side].push_back(a[1] / a[2]);
    ++s.episodes;
    s.correct_first_arm += first_arm.count(e) && first_arm[e] == side;
  }
  return s;
}

double mean_of(const std::vector<double>& v) {
  double m = 0;
  for (double x : v) m += x / v.size();
  return m;
}
// difference of two means and its standard error (Welch)
struct Difference {
  double d, se;
};
Difference difference(const std::vector<double>& a, const std::vector<double>& b) {
  auto var = [](const std::vector<double>& v, double m) {
    double s = 0;
    for (double x : v) s += (x - m) * (x - m);
    return s / (v.size() - 1);
  };
  const double ma = mean_of(a), mb = mean_of(b);
  return {ma - mb, std::sqrt(var(a, ma) / a.size() + var(b, mb) / b.size())};
}

// Item 1 of the T-maze's memory test: along the stem nothing in the robot's motion depends on
// the sign. Per-episode mean lateral offset and heading, sign-left vs sign-right (30 episodes
// each), by an equivalence test: the difference's 3-sigma interval (two-sided ~99.7 %) lies
// within +-0.5 d.u. and +-0.5 degrees. 0.5 d.u. is 0.0017 of the distance sensors' range, under
// 1 % of their noise (sigma 0.2 of the range), so a reservoir cannot read the sign side from
// it. (The episodes do differ by a few hundredths of a d.u.: the sign is a 4-thick box that the
// distance sensors see for 100 d.u., so the robot is pushed by it deterministically and a plain
// t-test on the tiny episode-to-episode spread would call that significant.) The control, the
// same maze with the cross perceived at unlimited range through walls (the controller before
// the fix), must fail the same test: its interval lies wholly beyond 2 d.u.
void check_stem_independent_of_sign(const char* name) {
  Environment env = load_environment(name);
  StemStats s = stem_stats(env);
  ASSERT_EQ(s.episodes, 60) << name;
  EXPECT_EQ(s.correct_first_arm, 60) << name << ": the first arm entered is the sign's";
  const Difference off = difference(s.offset[0], s.offset[1]);
  const Difference head = difference(s.heading[0], s.heading[1]);
  EXPECT_LT(std::abs(off.d) + 3.0 * off.se, 0.5) << name << " offset " << off.d << " +- " << off.se;
  EXPECT_LT(std::abs(head.d) + 3.0 * head.se, 0.5) << name << " heading " << head.d << " +- " << head.se;
  Environment leak = env;
  leak.controller.target_range = kInf;
  leak.controller.target_fov_deg = 360.0;
  leak.controller.target_line_of_sight = false;
  StemStats c = stem_stats(leak);
  const Difference c_off = difference(c.offset[0], c.offset[1]);
  EXPECT_GT(std::abs(c_off.d) - 3.0 * c_off.se, 2.0) << name << " control " << c_off.d << " +- " << c_off.se;
  std::printf("%s: sign-left minus sign-right along the stem: offset %.3f +- %.3f d.u., heading %.3f +- %.3f "
              "deg; control with the cross sensed from the start: offset %.2f +- %.2f d.u.\n",
              name, off.d, off.se, head.d, head.se, c_off.d, c_off.se);
}

TEST(ControllerBehaviour, TMazeE1StemIndependentOfSign) { check_stem_independent_of_sign("e1"); }
TEST(ControllerBehaviour, TMazeE2StemIndependentOfSign) { check_stem_independent_of_sign("e2"); }
TEST(ControllerBehaviour, TMazeE3StemIndependentOfSign) { check_stem_independent_of_sign("e3"); }

TEST(ControllerBehaviour, TMazeE1EveryEpisodeReachesItsGoal) { check_tmaze("e1", 1300); }
TEST(ControllerBehaviour, TMazeE2EveryEpisodeReachesItsGoal) { check_tmaze("e2", 1900); }
TEST(ControllerBehaviour, TMazeE3EveryEpisodeReachesItsGoal) { check_tmaze("e3", 2800); }

// one robot with `seed` in env, stepped `steps` times on one thread
std::unique_ptr<Simulation> run_one_robot(const Environment& env, std::uint64_t seed, int steps) {
  ExecutionContext ctx(1);
  RobotSpec spec;
  spec.seed = seed;
  auto sim = std::make_unique<Simulation>(std::vector<Environment>{env}, std::vector<RobotSpec>{spec});
  sim->step(ctx, steps);
  return sim;
}

void check_targets(const char* name, int min_captures) {
  Environment env = load_environment(name);
  const auto run = run_one_robot(env, 5, 20000);
  const Simulation& sim = *run;
  const Dataset& d = sim.dataset(0);
  // the active target changes only on a capture, never to itself
  std::vector<int> seq{d.target[0]};
  for (std::size_t t = 1; t < d.steps(); ++t)
    if (d.target[t] != d.target[t - 1]) {
      seq.push_back(d.target[t]);
      const Object& prev = env.world.objects()[d.target[t - 1]];
      double gap = norm(Vec2{d.x[t], d.y[t]} - prev.centre) - prev.radius - env.robot.radius;
      EXPECT_LE(gap, env.protocol.capture_gap + 1e-9) << "switched away from target " << d.target[t - 1];
    }
  EXPECT_GE(static_cast<int>(seq.size()) - 1, min_captures) << name;
  EXPECT_EQ(sim.captures(0), static_cast<int>(seq.size()) - 1);
  std::set<int> distinct(seq.begin(), seq.end());
  EXPECT_GE(distinct.size(), 3u) << name;  // both arms and the stem end
  for (std::size_t k = 1; k < seq.size(); ++k) EXPECT_NE(seq[k], seq[k - 1]);
}

TEST(ControllerBehaviour, E4CapturesTargetsContinuously) { check_targets("e4", 5); }
TEST(ControllerBehaviour, E4TargetsCapturesTargetsContinuously) { check_targets("e4_targets", 6); }

// Why e4 has a third target at the stem bottom: with the two arm-corner targets alone (e4_arms)
// the robot leaves the stem once and then shuttles between the arm corners, never driving the
// long corridor again (docs/experiments-localisation.md, geometry sensitivity).
TEST(ControllerBehaviour, E4ArmsOnlyTargetsNeverDriveTheLongCorridorAgain) {
  const auto run = run_one_robot(load_environment("e4_arms"), 5, 20000);
  const Simulation& sim = *run;
  const Dataset& d = sim.dataset(0);
  EXPECT_GE(sim.captures(0), 10);
  std::size_t first_capture = 0;
  while (first_capture + 1 < d.steps() && d.target[first_capture + 1] == d.target[0]) ++first_capture;
  ASSERT_LT(first_capture + 1, d.steps());
  double min_y = 1e9;
  for (std::size_t t = first_capture; t < d.steps(); ++t) min_y = std::min(min_y, d.y[t]);
  EXPECT_GT(min_y, 2200.0);  // the bar is y 2400 ... 2600; the stem below is never re-entered
}

TEST(ControllerBehaviour, E5ExploresTheRoom) {
  Environment env = load_environment("e5");
  const auto run = run_one_robot(env, 1, 320000);
  const Dataset& d = run->dataset(0);
  std::set<int> seen(d.location.begin(), d.location.end());
  EXPECT_GE(seen.size(), static_cast<std::size_t>(std::ceil(0.8 * env.world.locations().size())));
  // never stuck: every 20k-step window visits several locations and the robot keeps moving
  for (std::size_t t0 = 0; t0 + 20000 <= d.steps(); t0 += 20000) {
    std::set<int> w(d.location.begin() + t0, d.location.begin() + t0 + 20000);
    EXPECT_GE(w.size(), 4u) << "window at " << t0;
    double path = 0;
    for (std::size_t t = t0 + 1; t < t0 + 20000; ++t) path += std::hypot(d.x[t] - d.x[t - 1], d.y[t] - d.y[t - 1]);
    EXPECT_GT(path, 0.9 * 20000 * env.robot.speed);
  }
}

}  // namespace
}  // namespace rcnav::sim
