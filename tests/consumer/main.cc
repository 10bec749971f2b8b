// A program built against an installed rcnav (see CMakeLists.txt): loads a bundled environment
// from the installed data folder, drives two robots for 200 steps, feeds one robot's sensors into
// a small reservoir through the engine's batched runner and checks the states against a direct
// evaluation of the model equation; lists the installed experiment presets. Prints
// "consumer: ok ..." and exits 0 when every check holds.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "rcnav/core/context.h"
#include "rcnav/esn/reservoir.h"
#include "rcnav/esn/run.h"
#include "rcnav/exp/experiment.h"
#include "rcnav/sim/environment.h"
#include "rcnav/sim/simulation.h"

namespace {

int fail(const std::string& what) {
  std::fprintf(stderr, "consumer: FAILED: %s\n", what.c_str());
  return 1;
}

}  // namespace

int main() {
  using namespace rcnav;
  constexpr int kSteps = 200, kN = 30;
  ExecutionContext ctx(2);

  // the installed copy of the bundled environment (RCNAV_ENV_DIR comes from rcnavConfig.cmake)
  sim::Environment env = sim::load_environment(std::string(RCNAV_ENV_DIR) + "/e1.json");
  sim::Simulation simulation({env}, {sim::RobotSpec{0, 7, 0}, sim::RobotSpec{0, 7, 1}});
  simulation.step(ctx, kSteps);
  const data::Dataset& d = simulation.dataset(0);
  if (static_cast<int>(d.x.size()) != kSteps || simulation.steps(1) != kSteps) return fail("rows != steps");
  const sim::Vec2 lo = env.world.lo(), hi = env.world.hi();
  for (int t = 0; t < kSteps; ++t)
    if (!(d.x[t] >= lo.x && d.x[t] <= hi.x && d.y[t] >= lo.y && d.y[t] <= hi.y)) return fail("robot left the world");

  // a reservoir driven by the 17 distance sensors, teacher-forced by the robot's heading
  esn::ReservoirParams p;
  p.size = kN;
  p.inputs = sim::kSensors;
  p.outputs = 1;
  p.feedback = true;
  p.bias = 0.1;
  p.seed = 3;
  const esn::Reservoir r = esn::build_reservoir(p);
  std::vector<double> states(static_cast<std::size_t>(kSteps - 1) * kN);
  esn::RunSpec run;
  run.seq = esn::SequenceView{d.distance.data(), d.heading.data(), kSteps};
  run.states = states.data();
  run.emit_features = false;
  esn::run_reservoir(r, {run}, esn::RunOptions{}, ctx);

  // x(t+1) = tanh(Wres x(t) + Win u(t) + Wfb y(t) + b), evaluated directly
  Eigen::VectorXd x = Eigen::VectorXd::Zero(kN);
  double max_diff = 0.0;
  for (int t = 0; t + 1 < kSteps; ++t) {
    const Eigen::Map<const Eigen::VectorXd> u(d.distance.data() + t * sim::kSensors, sim::kSensors);
    Eigen::VectorXd a = r.w_res * x + r.w_in * u + r.w_fb * Eigen::VectorXd::Constant(1, d.heading[t]) + r.bias;
    x = a.array().tanh().matrix();
    for (int j = 0; j < kN; ++j) max_diff = std::max(max_diff, std::abs(x[j] - states[t * kN + j]));
  }
  if (!(max_diff < 1e-12))
    return fail("reservoir states differ from the model equation by " + std::to_string(max_diff));

  // the installed presets (RCNAV_EXPERIMENTS_DIR comes from rcnavConfig.cmake)
  std::vector<std::string> presets = exp::preset_names(RCNAV_EXPERIMENTS_DIR);
  bool has_e1 = false;
  for (const std::string& n : presets) has_e1 = has_e1 || n == "tmaze_e1";
  if (!has_e1) return fail("tmaze_e1 is not among the installed presets");

  std::printf("consumer: ok, %d robot-steps, %zu presets, |x(%d)| = %.6f, max state difference %.1e\n", 2 * kSteps,
              presets.size(), kSteps - 1, x.norm(), max_diff);
  return 0;
}
