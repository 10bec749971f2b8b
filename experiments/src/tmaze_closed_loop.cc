// The T-maze closed loop (beyond the paper): the fold-0 readouts drive simulated robots.
//
// Reservoir k drives `episodes` robots of its own (robot i = k * episodes + e, sign side e % 2,
// so sides alternate, left first). All robots live in one sim::Simulation as external robots
// (sim::Policy::kExternal, RobotSpec::tmaze_side fixed, seed ClosedLoopSetup::seed, robot id i):
// the simulator senses, adds its own noise, moves, applies the collision rule and the protocol
// exactly as for a recorded robot, from its own keyed random streams. The loop steps every
// running robot one period (the sample period, e.g. 100 raw steps) at a time; after a period
//   1. the period's recorded rows are read pose by pose: the first arm entered (robot centre
//      inside it, no tolerance), a goal reached (either side's goal within the protocol's capture
//      gap: the episode ends there and its steps are counted up to that pose), the kept path
//      points (every path_every raw steps and the last one);
//   2. the preprocessing's noise is added to the rows by data::add_sensor_noise, the function that
//      noises the recording, keyed by the rows' own step numbers, and the rows' distance and
//      colour channels are averaged (causal: only the period just driven);
//   3. one reservoir step for every running robot, all in one batched esn::run_batch call,
//      continuing from each robot's reservoir state; the prediction is the turn the robot applies
//      at every raw step of the next period (the simulator clips it and adds motor noise).
// The first period drives straight (command 0). An episode that reaches no goal within the step
// limit times out.
#include <algorithm>
#include <cmath>

#include "rcnav/esn/run.h"
#include "rcnav/exp/tmaze.h"
#include "rcnav/sim/simulation.h"

namespace rcnav::exp::tmaze {

namespace {

constexpr int kInputs = 2 * sim::kSensors;  // 17 distance + 17 colour

struct Bot {
  int side = 0;
  int status = -1;  // -1 running, 0 / 1 reached that goal, 2 timed out
  int arm = -1;     // first arm entered (robot centre inside it), -1 none yet
  std::int64_t steps = 0;  // raw steps driven (up to the goal)
  double pred = 0;
  std::vector<double> x, x_next;  // reservoir state before / after the period's step
  double u[2 * kInputs] = {};     // row 0: the period's averaged inputs (row 1 unused)
  double y[2] = {};
  std::vector<double> px, py;     // kept path points (reservoir 0's first `paths` robots)
};

// Stage 1: walks the poses after each step of the period (row j + 1 holds the pose after row j's
// step; `last` is the pose after the period's last step), from raw step t0 on.
void read_period(const Data& d, const ClosedLoopSetup& s, const data::Dataset& rows, sim::Pose last, std::int64_t t0,
                 Bot& b) {
  const sim::ProtocolParams& pp = d.env.protocol;
  const std::vector<sim::Object>& objects = d.env.world.objects();
  const ArmOptions inside{0.0};
  const bool keep = !b.px.empty();
  const std::size_t n = rows.steps();
  for (std::size_t j = 0; j < n && b.status == -1; ++j) {
    const sim::Vec2 p = j + 1 < n ? sim::Vec2{rows.x[j + 1], rows.y[j + 1]} : sim::Vec2{last.x, last.y};
    b.steps = t0 + static_cast<std::int64_t>(j) + 1;
    if (b.arm == -1) b.arm = end_arm(d.frame, p, inside);
    for (int side = 0; side < 2; ++side)
      if (sim::object_gap(objects[pp.sides[side].goal], p, d.env.robot.radius) <= pp.capture_gap) {
        b.status = side;
        break;
      }
    if (keep && (b.steps % s.path_every == 0 || b.status != -1)) {
      b.px.push_back(p.x);
      b.py.push_back(p.y);
    }
  }
  if (b.status == -1 && b.steps >= s.step_limit) b.status = 2;
}

// Stage 2: the preprocessing's noise on the period's rows (row 0 = raw step t0), then the mean
// of each distance and colour sensor over the rows.
void average_inputs(data::Dataset& rows, const ClosedLoopSetup& s, std::int64_t t0, double* u) {
  if (s.noise) {
    data::SensorNoiseOptions o = *s.noise;
    o.first_step = static_cast<std::uint64_t>(t0);
    data::add_sensor_noise(rows, o);
  }
  const std::size_t n = rows.steps();
  double sum[kInputs] = {};
  for (std::size_t t = 0; t < n; ++t)
    for (int j = 0; j < sim::kSensors; ++j) {
      sum[j] += rows.distance[t * sim::kSensors + j];
      sum[sim::kSensors + j] += rows.colour[t * sim::kSensors + j];
    }
  for (int j = 0; j < kInputs; ++j) u[j] = n > 0 ? sum[j] / static_cast<double>(n) : 0.0;
}

// Stage 3: the batch of one reservoir step for every running robot.
std::vector<esn::ReservoirRuns> reservoir_batch(std::vector<Bot>& bots, const std::vector<const esn::Reservoir*>& res,
                                                const std::vector<esn::Readout>& readouts, int ne) {
  std::vector<esn::ReservoirRuns> batch;
  for (std::size_t k = 0; k < res.size(); ++k) {
    esn::ReservoirRuns rr;
    rr.reservoir = res[k];
    for (int e = 0; e < ne; ++e) {
      const std::size_t i = k * static_cast<std::size_t>(ne) + static_cast<std::size_t>(e);
      Bot& b = bots[i];
      if (b.status != -1) continue;
      esn::RunSpec s;
      s.seq = {b.u, b.y, 2};
      s.run_id = i;
      s.t_begin = 0;
      s.t_end = 1;
      s.mode = esn::RunMode::kTeacherForced;
      s.x0 = b.x.data();
      s.readout = &readouts[k];
      s.emit_features = false;
      s.predictions = &b.pred;
      s.final_state = b.x_next.data();
      rr.runs.push_back(s);
    }
    if (!rr.runs.empty()) batch.push_back(std::move(rr));
  }
  return batch;
}

// outcome counts per reservoir and the kept paths
void tally(const std::vector<Bot>& bots, int ne, ClosedLoop& out) {
  for (std::size_t i = 0; i < bots.size(); ++i) {
    const Bot& b = bots[i];
    const int status = b.status == -1 ? 2 : b.status;
    const std::size_t k = i / static_cast<std::size_t>(ne);
    if (b.arm == b.side) ++out.correct_arm[k];
    if (status == b.side) {
      ++out.correct[k];
      out.steps_to_correct.push_back(static_cast<double>(b.steps));
    } else if (status == 2) {
      ++out.timeout[k];
    } else {
      ++out.wrong[k];
    }
    if (!b.px.empty())
      out.paths.push_back(Json{{"episode", static_cast<int>(i) % ne},
                               {"side", b.side == 0 ? "left" : "right"},
                               {"outcome", status == b.side ? "correct" : status == 2 ? "timeout" : "wrong"},
                               {"steps", b.steps},
                               {"first_arm", b.arm == -1 ? "none" : b.arm == 0 ? "left" : "right"},
                               {"x", compact(b.px, 5)},
                               {"y", compact(b.py, 5)}});
  }
}

}  // namespace

ClosedLoop run_closed_loop(const Data& d, const ClosedLoopSetup& s, const std::vector<const esn::Reservoir*>& res,
                           const std::vector<esn::Readout>& readouts, const RunContext& rc, double f0, double f1) {
  ExecutionContext& ctx = *rc.ctx;
  const int nk = static_cast<int>(res.size()), ne = s.episodes, nr = nk * ne;
  const std::int64_t period = std::max<std::int64_t>(1, std::llround(d.period));
  ClosedLoop out;
  out.step_limit = s.step_limit;
  out.correct.assign(nk, 0);
  out.wrong.assign(nk, 0);
  out.timeout.assign(nk, 0);
  out.correct_arm.assign(nk, 0);

  std::vector<sim::RobotSpec> specs(static_cast<std::size_t>(nr));
  for (int i = 0; i < nr; ++i) {
    specs[i].seed = s.seed;
    specs[i].robot_id = static_cast<std::uint64_t>(i);
    specs[i].max_episodes = 1;  // the protocol stops the robot at its own goal, never re-places it
    specs[i].policy = sim::Policy::kExternal;
    specs[i].tmaze_side = (i % ne) % 2;
  }
  sim::Simulation simulation({d.env}, std::move(specs));
  std::vector<Bot> bots(static_cast<std::size_t>(nr));
  for (int i = 0; i < nr; ++i) {
    Bot& b = bots[i];
    const int k = i / ne, e = i % ne;
    b.side = simulation.sign_side(i, 0);
    b.x.assign(static_cast<std::size_t>(res[k]->size()), 0.0);
    b.x_next = b.x;
    if (k == 0 && e < s.paths) {
      b.px.push_back(simulation.pose(i).x);
      b.py.push_back(simulation.pose(i).y);
    }
  }
  esn::RunOptions ropt;
  ropt.precision = s.precision;
  ropt.features = readouts[0].features;
  ropt.cancel = rc.cancel;
  for (std::int64_t t0 = 0; t0 < out.step_limit; t0 += period) {
    rc.check_cancel();
    rc.report("closed loop", f0 + (f1 - f0) * static_cast<double>(t0) / static_cast<double>(out.step_limit));
    simulation.step(ctx, std::min(period, out.step_limit - t0));
    ctx.parallel_for(static_cast<std::size_t>(nr), [&](std::size_t i) {
      Bot& b = bots[i];
      if (b.status != -1) return;
      const int r = static_cast<int>(i);
      data::Dataset rows = simulation.take_dataset(r);
      read_period(d, s, rows, simulation.pose(r), t0, b);
      if (b.status != -1) {
        simulation.finish(r);
        return;
      }
      average_inputs(rows, s, t0, b.u);
    });
    const std::vector<esn::ReservoirRuns> batch = reservoir_batch(bots, res, readouts, ne);
    if (batch.empty()) break;
    esn::run_batch(batch, ropt, ctx);
    for (int i = 0; i < nr; ++i)
      if (bots[i].status == -1) {
        std::swap(bots[i].x, bots[i].x_next);
        simulation.set_command(i, bots[i].pred);
      }
  }
  tally(bots, ne, out);
  return out;
}

}  // namespace rcnav::exp::tmaze
