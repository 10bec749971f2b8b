// Tests of the T-maze kind: the effective-trajectory metric on hand-made actuator sequences
// (closed forms), the closed loop on a silent readout (closed-form straight drive, a goal
// reached mid-period), a reduced run of the presets, determinism over thread counts, validation.
#include "rcnav/exp/tmaze.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "rcnav/core/context.h"
#include "rcnav/core/error.h"
#include "rcnav/core/rng.h"
#include "rcnav/sim/simulation.h"
#include "rcnav/exp/experiment.h"
#include "experiments/experiment_test_util.h"
#include "rcnav/sim/environment.h"

namespace rcnav::exp::tmaze {
namespace {

constexpr double kPi = 3.14159265358979323846;

// E1's nominal start: (525, 75), heading up the stem (+y)
sim::Pose e1_start() { return {525.0, 75.0, kPi / 2}; }

std::vector<double> repeat(double v, int n) { return std::vector<double>(static_cast<std::size_t>(n), v); }
std::vector<double> cat(std::vector<double> a, const std::vector<double>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

TEST(TmazeMetrics, DeadReckonStraightCoversSamplesTimesPeriod) {
  for (double period : {100.0, 2.5, 1.0}) {
    const std::vector<double> a = repeat(0.0, 7);
    Track t = dead_reckon({10.0, -4.0, 0.3}, a.data(), a.size(), period, 2.0);
    ASSERT_EQ(t.x.size(), 8u);
    EXPECT_DOUBLE_EQ(t.x[0], 10.0);
    EXPECT_DOUBLE_EQ(t.y[0], -4.0);
    const double len = 7 * period * 2.0;
    EXPECT_NEAR(t.x.back(), 10.0 + len * std::cos(0.3), 1e-9) << period;
    EXPECT_NEAR(t.y.back(), -4.0 + len * std::sin(0.3), 1e-9) << period;
  }
}

TEST(TmazeMetrics, DeadReckonConstantTurnMatchesTheClosedForm) {
  // m raw steps of heading h_k = h0 + k d, k = 1..m, unit speed:
  //   x = x0 + [sin(h0 + (m + 1/2) d) - sin(h0 + d/2)] / (2 sin(d/2)),
  //   y = y0 - [cos(h0 + (m + 1/2) d) - cos(h0 + d/2)] / (2 sin(d/2))
  const double deg = 0.5, h0 = 0.2, d = deg * kPi / 180.0;
  const int n = 5, period = 100, m = n * period;
  const std::vector<double> a = repeat(deg, n);
  Track t = dead_reckon({1.0, 2.0, h0}, a.data(), a.size(), period, 1.0);
  const double s = 2.0 * std::sin(d / 2);
  EXPECT_NEAR(t.x.back(), 1.0 + (std::sin(h0 + (m + 0.5) * d) - std::sin(h0 + 0.5 * d)) / s, 1e-8);
  EXPECT_NEAR(t.y.back(), 2.0 - (std::cos(h0 + (m + 0.5) * d) - std::cos(h0 + 0.5 * d)) / s, 1e-8);
  // after 250 degrees of turning the heading points the other way: intermediate points too
  const int mk = 2 * period;
  EXPECT_NEAR(t.x[2], 1.0 + (std::sin(h0 + (mk + 0.5) * d) - std::sin(h0 + 0.5 * d)) / s, 1e-8);
}

TEST(TmazeMetrics, MazeFrameOfE1FollowsTheWalls) {
  // E1: stem walls at x = 450 / 600, T-bar floor y = 900, ceiling y = 1050; start (525, 75)
  const MazeFrame f = maze_frame(sim::load_environment("e1"));
  EXPECT_NEAR(f.origin.x, 525.0, 1e-12);
  EXPECT_NEAR(f.origin.y, 75.0, 1e-12);
  EXPECT_NEAR(f.forward.x, 0.0, 1e-12);
  EXPECT_NEAR(f.forward.y, 1.0, 1e-12);
  EXPECT_NEAR(f.left.x, -1.0, 1e-12);
  for (int s = 0; s < 2; ++s) {
    EXPECT_NEAR(f.stem_half_width[s], 75.0, 1e-9);
    EXPECT_NEAR(f.floor[s], 825.0, 1e-9);
    EXPECT_NEAR(f.ceiling[s], 975.0, 1e-9);
  }
  // a non-tmaze environment is refused, naming the field
  try {
    maze_frame(sim::load_environment("e4"));
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_EQ(e.field(), "environment.protocol");
  }
}

TEST(TmazeMetrics, HandMadeActuatorSequencesEndInTheExpectedArm) {
  const MazeFrame f = maze_frame(sim::load_environment("e1"));
  const double period = 100.0;
  auto arm_of = [&](const std::vector<double>& a) {
    return end_arm(f, dead_reckon(e1_start(), a.data(), a.size(), period, 1.0).end());
  };
  // straight up the stem to y = 975: in the bar but not outside the stem -> no arm
  EXPECT_EQ(arm_of(repeat(0.0, 9)), -1);
  // 8 samples straight (y = 875), a 90 degree turn over one sample, 3 samples along the arm
  const auto left = cat(cat(repeat(0.0, 8), repeat(0.9, 1)), repeat(0.0, 3));
  const auto right = cat(cat(repeat(0.0, 8), repeat(-0.9, 1)), repeat(0.0, 3));
  EXPECT_EQ(arm_of(left), 0);
  EXPECT_EQ(arm_of(right), 1);
  Track tl = dead_reckon(e1_start(), left.data(), left.size(), period, 1.0);
  EXPECT_TRUE(effective(f, tl, 0));
  EXPECT_FALSE(effective(f, tl, 1));  // the wrong arm for a right sign
  Track tr = dead_reckon(e1_start(), right.data(), right.size(), period, 1.0);
  EXPECT_TRUE(effective(f, tr, 1));
  EXPECT_FALSE(effective(f, tr, 0));
  // turning left early, in the middle of the stem: beyond the stem wall but below the arm
  EXPECT_EQ(arm_of(cat(cat(repeat(0.0, 2), repeat(0.9, 1)), repeat(0.0, 3))), -1);
  // a half turn: lateral offset of one stem width only -> still within the stem
  EXPECT_EQ(arm_of(cat(cat(repeat(0.0, 8), repeat(0.45, 1)), repeat(0.0, 0))), -1);
  // tolerance: overshooting the ceiling by 100 d.u. counts only with a tolerance >= 100
  sim::Vec2 over = {200.0, 75.0 + 975.0 + 100.0};
  EXPECT_EQ(end_arm(f, over, ArmOptions{75.0}), -1);
  EXPECT_EQ(end_arm(f, over, ArmOptions{100.0}), 0);
}

// ---- the closed loop on a silent readout ---------------------------------------------------------

// A reservoir whose readout weights are all zero: every command is 0, so each robot drives
// straight from its jittered start pose (the simulator's kStreamStart draw, recomputed here).
struct Silent {
  esn::Reservoir reservoir;
  std::vector<esn::Readout> readouts;
  std::vector<const esn::Reservoir*> res;
};
Silent silent_reservoir() {
  Silent s;
  esn::ReservoirParams p;
  p.size = 20;
  p.inputs = 2 * sim::kSensors;
  p.outputs = 1;
  s.reservoir = esn::build_reservoir(p);
  esn::Readout r;
  r.w_out = Eigen::MatrixXd::Zero(1, r.features.count(p.size, p.inputs, p.outputs));
  s.readouts = {r};
  s.res = {&s.reservoir};
  return s;
}

Data maze_data(sim::Environment env) {
  Data d;
  d.frame = maze_frame(env);
  d.env = std::move(env);
  d.period = 100;
  return d;
}

ClosedLoopSetup setup(int episodes, std::int64_t step_limit) {
  ClosedLoopSetup s;
  s.episodes = episodes;
  s.step_limit = step_limit;
  s.paths = episodes;
  s.path_every = 10;
  s.noise = data::SensorNoiseOptions{};  // the presets' noise: it must not matter to a silent readout
  s.seed = 77;
  return s;
}

// robot i's start pose as sim::Simulation draws it
sim::Pose start_pose(const sim::Environment& env, std::uint64_t seed, std::uint64_t id) {
  const sim::ProtocolParams& pp = env.protocol;
  RngStream rng(make_key(seed, sim::kStreamStart, id, 0));
  sim::Pose p;
  p.x = pp.start.x + pp.start_jitter * (2.0 * rng.uniform() - 1.0);
  p.y = pp.start.y + pp.start_jitter * (2.0 * rng.uniform() - 1.0);
  p.heading = sim::wrap_angle(pp.start.heading + sim::deg2rad(pp.heading_jitter_deg * (2.0 * rng.uniform() - 1.0)));
  return p;
}

// two robots (left sign, right sign) of the silent reservoir, for up to `limit` raw steps
ClosedLoop drive_silent(const Data& d, std::int64_t limit, int threads) {
  const Silent sil = silent_reservoir();
  ExecutionContext ctx(threads);
  RunContext rc;
  rc.ctx = &ctx;
  return run_closed_loop(d, setup(2, limit), sil.res, sil.readouts, rc, 0, 1);
}

TEST(TmazeClosedLoop, SilentReadoutDrivesStraightAndTimesOut) {
  // 550 raw steps (5 1/2 periods) stay in E1's stem: 550 sin(5°) + 10 < 60 d.u. sideways
  const Data d = maze_data(sim::load_environment("e1"));
  const ClosedLoop cl = drive_silent(d, 550, 2);
  EXPECT_EQ(cl.timeout, std::vector<int>{2});
  EXPECT_EQ(cl.correct, std::vector<int>{0});
  EXPECT_EQ(cl.wrong, std::vector<int>{0});
  EXPECT_EQ(cl.correct_arm, std::vector<int>{0});
  ASSERT_EQ(cl.paths.size(), 2u);
  for (int i = 0; i < 2; ++i) {
    const Json& p = cl.paths[i];
    EXPECT_EQ(p["side"], i == 0 ? "left" : "right");
    EXPECT_EQ(p["outcome"], "timeout");
    EXPECT_EQ(p["first_arm"], "none");
    EXPECT_EQ(p["steps"].get<int>(), 550);
    // the start, then every 10 raw steps: start + t (cos h, sin h) (paths keep 2 decimals)
    ASSERT_EQ(p["x"].size(), 56u);
    const sim::Pose s = start_pose(d.env, 77, static_cast<std::uint64_t>(i));
    for (std::size_t k = 0; k < p["x"].size(); ++k) {
      const double t = 10.0 * static_cast<double>(k);
      EXPECT_NEAR(p["x"][k].get<double>(), s.x + t * std::cos(s.heading), 0.006) << k;
      EXPECT_NEAR(p["y"][k].get<double>(), s.y + t * std::sin(s.heading), 0.006) << k;
    }
  }
}

TEST(TmazeClosedLoop, AGoalReachedMidPeriodEndsTheEpisodeAtThatStep) {
  // E1 with the left goal moved into the stem, 225 d.u. ahead of the start (the jittered start
  // passes it at most 225 sin(5°) + 10 = 30 d.u. off its centre, within the 45 d.u. of a
  // capture): both robots drive into it; for the left-sign robot that is the correct goal, for
  // the right-sign robot the wrong one (the simulator's protocol does not end its episode there:
  // the closed loop does)
  Json j = read_json_file(std::string(RCNAV_ENV_DIR) + "/e1.json");
  j["objects"][4]["x"] = 525;
  j["objects"][4]["y"] = 300;
  const Data d = maze_data(sim::parse_environment(j, "e1_goal_in_stem"));
  const sim::Object& goal = d.env.world.objects()[4];
  const ClosedLoop cl = drive_silent(d, 2000, 1);
  EXPECT_EQ(cl.correct, std::vector<int>{1});
  EXPECT_EQ(cl.wrong, std::vector<int>{1});
  EXPECT_EQ(cl.timeout, std::vector<int>{0});
  ASSERT_EQ(cl.steps_to_correct.size(), 1u);
  for (int i = 0; i < 2; ++i) {
    // the first step after which the body is within the capture gap of the goal
    const sim::Pose s = start_pose(d.env, 77, static_cast<std::uint64_t>(i));
    double x = s.x, y = s.y;
    int want = 0;
    while (std::hypot(x - goal.centre.x, y - goal.centre.y) - goal.radius - d.env.robot.radius >
               d.env.protocol.capture_gap &&
           want < 2000) {
      x += d.env.robot.speed * std::cos(s.heading);
      y += d.env.robot.speed * std::sin(s.heading);
      ++want;
    }
    ASSERT_GT(want % 100, 0);  // mid-period
    const Json& p = cl.paths[i];
    EXPECT_EQ(p["outcome"], i == 0 ? "correct" : "wrong");
    EXPECT_EQ(p["steps"].get<int>(), want);
    if (i == 0) {
      EXPECT_EQ(cl.steps_to_correct[0], want);
    }
    // the last path point is the pose at the goal
    EXPECT_NEAR(p["x"].back().get<double>(), x, 0.006);
    EXPECT_NEAR(p["y"].back().get<double>(), y, 0.006);
  }
}

// ---- the experiment, reduced -------------------------------------------------------------------

Json reduced(const std::string& preset, int episodes, int runs) {
  Json c = load_experiment(preset);
  c["runs"] = runs;
  c["simulation"]["episodes"] = episodes;
  c.erase("sensitivity");
  c["closed_loop"]["episodes"] = 2;
  c["closed_loop"]["paths"] = 2;
  return c;
}

using test_util::run;

TEST(TmazeExperiment, ReducedE1LearnsTheRoadSignTask) {
  const Json res = run(reduced("tmaze_e1", 30, 3), 2);
  const Json& m = res["metrics"];
  EXPECT_EQ(m["train_episodes"].get<int>(), 20);
  EXPECT_EQ(m["test_episodes"].get<int>(), 10);
  EXPECT_NEAR(m["sample_period"].get<double>(), 100.0, 1e-12);
  // the recorded (desired) tracks all end in their arm: the metric is sound on this maze
  EXPECT_DOUBLE_EQ(m["desired_effective_train"].get<double>(), 20.0);
  EXPECT_DOUBLE_EQ(m["desired_effective_test"].get<double>(), 10.0);
  // the reservoir learns the task: low error, most test tracks effective
  EXPECT_LT(m["test_nmse"]["mean"].get<double>(), 0.1);
  EXPECT_LT(m["train_nmse"]["mean"].get<double>(), m["test_nmse"]["mean"].get<double>());
  EXPECT_GE(m["effective_test"]["mean"].get<double>(), 8.0);
  EXPECT_EQ(res["per_run"].size(), 3u);
  EXPECT_EQ(m["closed_loop"]["correct_rate"]["n"].get<int>(), 3);
  ASSERT_FALSE(res["arrays"]["tracks"].empty());
  const Json& t = res["arrays"]["tracks"][0];
  EXPECT_EQ(t["desired"]["x"].size(), t["predicted"]["x"].size());
  const auto& kind = find_kind("tmaze");
  EXPECT_NE(kind.report_markdown(res).find("paper (Table I)"), std::string::npos);
  auto figs = kind.figures(res);
  EXPECT_TRUE(figs.count("tracks") && figs.count("closed_loop") && figs.count("nmse"));
}

TEST(TmazeExperiment, ReducedE3IsHarderThanE1AndOnlyE1NeedsTheSign) {
  // the paper's finding: error grows with the stem and E3 loses effective trajectories; the
  // sign-removed control says where the result is memory
  Json c1 = reduced("tmaze_e1", 30, 3), c3 = reduced("tmaze_e3", 30, 3);
  for (Json* c : {&c1, &c3}) {
    (*c)["closed_loop"]["enabled"] = false;
    (*c)["controls"] = Json{{"sign_removed", true}, {"causal_resampling", false}, {"runs", 3}};
  }
  const Json m1 = run(c1, 2)["metrics"], m3 = run(c3, 2)["metrics"];
  EXPECT_GT(m3["test_nmse"]["mean"].get<double>(), m1["test_nmse"]["mean"].get<double>());
  EXPECT_LT(m3["effective_test"]["mean"].get<double>(), m1["effective_test"]["mean"].get<double>());
  EXPECT_FALSE(m3.contains("closed_loop"));
  EXPECT_FALSE(m1["controls"].contains("causal_resampling"));
  const Json& k1 = m1["controls"]["sign_removed"]["memory"];
  const Json& k3 = m3["controls"]["sign_removed"]["memory"];
  // the memory test's numbers follow from its parts (closed form of a paired mean)
  for (const Json* k : {&k1, &k3}) {
    EXPECT_NEAR((*k)["difference"].get<double>(),
                (*k)["with_sign"]["mean"].get<double>() - (*k)["sign_removed"]["mean"].get<double>(), 1e-12);
    EXPECT_EQ((*k)["runs"].get<int>(), 3);
  }
  EXPECT_NEAR(k1["with_sign"]["mean"].get<double>(), m1["effective_test"]["mean"].get<double>(), 1e-12);
  EXPECT_NEAR(k1["sign_removed"]["mean"].get<double>(),
              m1["controls"]["sign_removed"]["effective_test"]["mean"].get<double>(), 1e-12);
  // in E1 the sign is worth several tracks of 10; in E3 it is not
  EXPECT_TRUE(k1["clearly_beats"].get<bool>()) << k1.dump();
  EXPECT_GT(k1["difference"].get<double>(), 3.0);
  EXPECT_FALSE(k3["clearly_beats"].get<bool>()) << k3.dump();
}

// the geometry variants against the bundled mazes they must reproduce: E1 with a 1500 stem is E2
TEST(TmazeVariants, StemSignAndRemovalChangeOnlyTheirPart) {
  const sim::Environment e1 = sim::load_environment("e1"), e2 = sim::load_environment("e2");
  const sim::Environment v = with_stem_length(e1, 1500, "f");
  auto key = [](const sim::Wall& w) {
    return std::array<double, 4>{std::min(w.a.x, w.b.x), std::min(w.a.y, w.b.y), std::max(w.a.x, w.b.x),
                                 std::max(w.a.y, w.b.y)};
  };
  std::vector<std::array<double, 4>> a, b;
  for (const auto& w : v.world.walls()) a.push_back(key(w));
  for (const auto& w : e2.world.walls()) b.push_back(key(w));
  std::sort(a.begin(), a.end());
  std::sort(b.begin(), b.end());
  EXPECT_EQ(a, b);
  ASSERT_EQ(v.world.objects().size(), e2.world.objects().size());
  for (std::size_t k = 0; k < e2.world.objects().size(); ++k) {
    EXPECT_NEAR(v.world.objects()[k].centre.x, e2.world.objects()[k].centre.x, 1e-9) << k;
    EXPECT_NEAR(v.world.objects()[k].centre.y, e2.world.objects()[k].centre.y, 1e-9) << k;
  }
  EXPECT_EQ(v.world.hi().y, e2.world.hi().y);
  EXPECT_EQ(sign_length(e1), 100.0);
  const sim::Environment s = with_sign_length(e1, 250, "f");
  EXPECT_EQ(sign_length(s), 250.0);
  const sim::Object& sign = s.world.objects()[s.protocol.sides[1].sign];
  EXPECT_EQ(sign.lo.y, 150.0);
  EXPECT_EQ(sign.hi.y, 400.0);
  const sim::Environment r = without_sign(e1);
  for (const auto& t : r.protocol.sides) EXPECT_FALSE(r.world.objects()[t.sign].sensed);
  EXPECT_TRUE(e1.world.objects()[e1.protocol.sides[0].sign].sensed);
  // bad geometry names the field
  EXPECT_THROW(with_stem_length(e1, 300, "sensitivity.stem_lengths[0]"), Error);
  EXPECT_THROW(with_sign_length(e1, 900, "sensitivity.sign_lengths[0]"), Error);
  auto field_of = [](Json c) -> std::string {
    try {
      validate_experiment(c);
    } catch (const Error& e) {
      return e.field();
    }
    return "<no error>";
  };
  Json c = load_experiment("tmaze_e1");
  c["sensitivity"] = Json{{"stem_lengths", {300}}};
  EXPECT_EQ(field_of(c), "sensitivity.stem_lengths[0]");
  c["sensitivity"] = Json{{"sign_lengths", {100, 0}}};
  EXPECT_EQ(field_of(c), "sensitivity.sign_lengths[1]");
  c["sensitivity"] = Json{{"runs", 2}};
  EXPECT_EQ(field_of(c), "sensitivity");
  c["sensitivity"] = Json{{"q", {100}}};
  c["preprocessing"].erase("resample");
  const Json controls = c["controls"];
  c.erase("controls");
  EXPECT_EQ(field_of(c), "sensitivity.q");
  c.erase("sensitivity");
  c["controls"] = controls;
  EXPECT_EQ(field_of(c), "controls.causal_resampling");
}

TEST(TmazeExperiment, SameNumbersWithOneAndTwoThreads) {
  Json c = reduced("tmaze_e1", 12, 2);
  c["protocol"]["folds"] = 3;
  c["readout"]["cv"]["folds"] = 2;
  c["sensitivity"] = Json{{"environments", {"e1_short"}}, {"stem_lengths", {600}}, {"sign_removed", true}, {"runs", 1}};
  c["controls"] = Json{{"sign_removed", true}, {"causal_resampling", true}, {"runs", 1}};
  const Json a = run(c, 1), b = run(c, 2);
  ASSERT_TRUE(a["metrics"]["controls"].contains("causal_resampling"));
  // with both controls on, the causal pair has its own memory test: the causal run with the sign
  // against the causal run without it
  const Json& cz = a["metrics"]["controls"]["causal_resampling_sign_removed"];
  EXPECT_EQ(cz["memory"]["with_sign"]["mean"].get<double>(),
            a["metrics"]["controls"]["causal_resampling"]["effective_test"]["mean"].get<double>());
  EXPECT_EQ(cz["memory"]["sign_removed"]["mean"].get<double>(), cz["effective_test"]["mean"].get<double>());
  ASSERT_EQ(a["metrics"]["sensitivity"].size(), 3u);
  EXPECT_EQ(a["metrics"].dump(), b["metrics"].dump());
  EXPECT_EQ(a["per_run"].dump(), b["per_run"].dump());
  EXPECT_EQ(a["arrays"].dump(), b["arrays"].dump());
}

TEST(TmazeConfig, ValidationNamesTheField) {
  const Json base = load_experiment("tmaze_e1");
  auto field_of = [&](Json c) -> std::string {
    try {
      validate_experiment(c);
    } catch (const Error& e) {
      return e.field();
    }
    return "<no error>";
  };
  Json c = base;
  c["protocol"]["fold"] = 3;
  EXPECT_EQ(field_of(c), "protocol.fold");
  c = base;
  c["colsed_loop"] = Json::object();
  EXPECT_EQ(field_of(c), "colsed_loop");
  c = base;
  c["closed_loop"]["episodes"] = 0;
  EXPECT_EQ(field_of(c), "closed_loop.episodes");
  c = base;
  c["environment"] = "no_such_maze";
  EXPECT_EQ(field_of(c), "environment");
  c = base;
  c["environment"] = "e4";
  EXPECT_EQ(field_of(c), "environment.protocol");
  c = base;
  c["sensitivity"]["environments"] = {"e1_short", "nope"};
  EXPECT_EQ(field_of(c), "sensitivity.environments[1]");
  c = base;
  c["readout"]["features"]["output"] = true;
  EXPECT_EQ(field_of(c), "readout.features.output");
  c = base;
  c["reservoir"]["inputs"] = 3;
  EXPECT_EQ(field_of(c), "reservoir.inputs");
  c = base;
  c["simulation"] = Json{{"steps", 1000}};
  EXPECT_EQ(field_of(c), "simulation.episodes");
  c = base;
  c["protocol"]["folds"] = 1;
  EXPECT_EQ(field_of(c), "protocol.folds");
  EXPECT_EQ(field_of(base), "<no error>");
}

}  // namespace
}  // namespace rcnav::exp::tmaze
