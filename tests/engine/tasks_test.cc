// Standard reservoir-computing sanity tasks through the whole engine (build -> harvest ->
// ridge -> evaluate): NARMA-10 and Jaeger's (2001) short-term memory capacity. The figures are
// recorded in docs/engine-readout.md.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "rcnav/core/error.h"
#include "rcnav/core/rng.h"
#include "rcnav/esn/metrics.h"
#include "rcnav/esn/tasks.h"
#include "rcnav/esn/trainer.h"

namespace rcnav::esn {
namespace {

// NARMA-10 (Atiya & Parlos 2000): y(t+1) = 0.3 y(t) + 0.05 y(t) Σ_{i=0..9} y(t-i)
//                                          + 1.5 u(t-9) u(t) + 0.1,   u(t) ~ U(0, 0.5)
// Row t of the sequence holds u(t) and y(t); the readout at step t (state after u(t)) predicts
// y(t+1), exactly the NARMA recursion's next value.
void narma10(int length, std::uint64_t seed, std::vector<double>& u, std::vector<double>& y) {
  RngStream rng(make_key(seed, 10));
  u.assign(length, 0.0);
  y.assign(length, 0.0);
  for (int t = 0; t < length; ++t) u[t] = rng.uniform(0.0, 0.5);
  for (int t = 9; t + 1 < length; ++t) {
    double s = 0.0;
    for (int i = 0; i < 10; ++i) s += y[t - i];
    y[t + 1] = 0.3 * y[t] + 0.05 * y[t] * s + 1.5 * u[t - 9] * u[t] + 0.1;
  }
}

TEST(Tasks, Narma10) {
  ReservoirParams p;
  p.size = 200;
  p.inputs = 1;
  p.outputs = 1;
  p.connectivity = 0.1;
  p.spectral_radius = 0.9;
  p.input = {InputWeights::Kind::kUniform, 0.5, 0.0, 0.0};
  p.bias_scale = 0.2;
  ExecutionContext ctx(2);
  std::vector<double> u, y;
  narma10(4001, 42, u, y);
  TrainOptions o;
  o.cv.lambdas = CvOptions::log_grid(1e-9, 1e-2, 8);
  o.cv.folds = 3;
  // train on steps 0..2999 in three folds (each with its own washout), test on 3000..3999
  std::vector<TrainingRun> runs;
  for (int f = 0; f < 3; ++f)
    runs.push_back(TrainingRun{SequenceView{u.data(), y.data(), 4001}, 1000 * f, 1000 * (f + 1), 100, f,
                               static_cast<std::uint64_t>(f)});
  std::vector<double> nmse;
  for (std::uint64_t seed : {1, 2, 3}) {
    p.seed = seed;
    Reservoir res = build_reservoir(p);
    std::vector<TrainedReadout> tr = train(ctx, {&res}, runs, o);
    EvalRun test{SequenceView{u.data(), y.data(), 4001}, 2900, 4000, 100, RunMode::kTeacherForced, 9, {}};
    std::vector<EvalResult> ev = evaluate(ctx, {&res}, {&tr[0].readout}, {test});
    nmse.push_back(ev[0].metrics.nmse_mean);
    std::printf("NARMA-10 N=200 seed %llu: lambda %.1e train NMSE %.4f test NMSE %.4f\n",
                static_cast<unsigned long long>(seed), tr[0].readout.lambda, tr[0].train_nmse, nmse.back());
    // a working ESN gets ~0.03-0.06 here; the readout without the reservoir state (below) ~0.5+
    EXPECT_LT(nmse.back(), 0.1);
    EXPECT_GT(nmse.back(), 0.0);
  }
  // baseline: the same readout with the state switched off (u(t) and bias only) must fail
  TrainOptions no_state = o;
  no_state.features.state = false;
  Reservoir res = build_reservoir(p);
  std::vector<TrainedReadout> tr = train(ctx, {&res}, runs, no_state);
  EvalRun test{SequenceView{u.data(), y.data(), 4001}, 2900, 4000, 100, RunMode::kTeacherForced, 9, {}};
  const double baseline = evaluate(ctx, {&res}, {&tr[0].readout}, {test})[0].metrics.nmse_mean;
  std::printf("NARMA-10 baseline without state: test NMSE %.4f\n", baseline);
  EXPECT_GT(baseline, 0.3);
}

// Memory capacity (Jaeger 2001): MC = Σ_k r²(u(t-k), y_k(t)), k = 1..2N, i.i.d. input
// u ~ U(-0.5, 0.5), readouts from the state only (plus bias). Row t+1 of the target holds
// u(t-k) in column k-1 (the state after u(t) recalls u(t-k)). Theory: MC <= N.
TEST(Tasks, MemoryCapacity) {
  const int n = 50, delays = 2 * n, length = 4001;
  ReservoirParams p;
  p.size = n;
  p.inputs = 1;
  p.outputs = delays;
  p.connectivity = 0.2;
  p.spectral_radius = 0.95;
  p.input = {InputWeights::Kind::kUniform, 0.05, 0.0, 0.0};  // small: nearly linear units
  p.seed = 5;
  Reservoir res = build_reservoir(p);
  RngStream rng(make_key(17, 1));
  std::vector<double> u(length), y(static_cast<std::size_t>(length) * delays, 0.0);
  for (int t = 0; t < length; ++t) u[t] = rng.uniform(-0.5, 0.5);
  for (int t = 0; t + 1 < length; ++t)
    for (int k = 1; k <= delays; ++k)
      if (t - k >= 0) y[static_cast<std::size_t>(t + 1) * delays + (k - 1)] = u[t - k];
  ExecutionContext ctx(2);
  TrainOptions o;
  o.features.input = false;
  o.cv.lambdas.clear();
  o.ridge.lambda = 1e-9;
  std::vector<TrainedReadout> tr =
      train(ctx, {&res}, {TrainingRun{SequenceView{u.data(), y.data(), length}, 0, 3000, 2 * delays, 0, 1}}, o);
  EvalRun test{SequenceView{u.data(), y.data(), length}, 2800, 4000, 200, RunMode::kTeacherForced, 2, {}};
  std::vector<EvalResult> ev = evaluate(ctx, {&res}, {&tr[0].readout}, {test});
  const Eigen::MatrixXd& pred = ev[0].predictions[0];
  const Eigen::MatrixXd& des = ev[0].desired[0];
  double mc = 0.0, mc10 = 0.0;
  for (int k = 0; k < delays; ++k) {
    const double r2 = squared_correlation(pred.col(k), des.col(k));
    mc += r2;
    if (k < 10) mc10 += r2;
  }
  std::printf("memory capacity N=%d: MC = %.2f (first 10 delays %.2f)\n", n, mc, mc10);
  EXPECT_GT(mc, 0.3 * n);
  EXPECT_LE(mc, n);
  EXPECT_GT(mc10, 9.0);  // the first delays are recalled almost perfectly
}

// The library's generators against their definitions: every seed gives a bounded NARMA-10
// series that follows the recursion from its own input (seed 25 diverged to inf before), and
// the memory-capacity target of row t+1 is u(t-k) for delay k.
TEST(Tasks, GeneratorsFollowTheirDefinitions) {
  int redrawn = 0;
  for (std::uint64_t seed = 0; seed < 200; ++seed) {
    TaskData d = esn::narma10(4000, seed);
    redrawn += d.redraws > 0;
    for (int t = 0; t < 4000; ++t) {
      ASSERT_TRUE(d.u[t] >= 0 && d.u[t] < 0.5);
      ASSERT_TRUE(d.y[t] >= 0 && d.y[t] <= kNarmaBound) << "seed " << seed << " t " << t;
    }
    for (int t = 9; t + 1 < 4000; ++t) {
      double s = 0;
      for (int i = 0; i < 10; ++i) s += d.y[t - i];
      ASSERT_DOUBLE_EQ(d.y[t + 1], 0.3 * d.y[t] + 0.05 * d.y[t] * s + 1.5 * d.u[t - 9] * d.u[t] + 0.1);
    }
  }
  EXPECT_GT(redrawn, 0);   // the divergent seeds exist (5 of these 200) and were redrawn
  EXPECT_LT(redrawn, 20);
  EXPECT_GT(esn::narma10(4000, 25).redraws, 0);
  EXPECT_EQ(esn::narma10(4000, 0).redraws, 0);

  const int T = 500, K = 7;
  TaskData m = memory_capacity_task(T, K, 3);
  double lo = 1, hi = -1;
  for (int t = 0; t < T; ++t) {
    lo = std::min(lo, m.u[t]);
    hi = std::max(hi, m.u[t]);
    for (int k = 1; k <= K; ++k) {
      const double want = t - 1 - k >= 0 ? m.u[t - 1 - k] : 0.0;  // row t = t'+1 holds u(t'-k)
      ASSERT_EQ(m.y[static_cast<std::size_t>(t) * K + (k - 1)], want) << "t " << t << " k " << k;
    }
  }
  EXPECT_GE(lo, -0.5);
  EXPECT_LT(hi, 0.5);
  EXPECT_LT(lo, -0.45);  // the whole range is drawn
  EXPECT_GT(hi, 0.45);
}


// NARMA-30 (the long-window coefficients): every seed bounded and following its recursion
TEST(Tasks, Narma30FollowsItsRecursionAndStaysBounded) {
  int redrawn = 0;
  for (std::uint64_t seed = 0; seed < 50; ++seed) {
    const TaskData d = esn::narma(30, 3000, seed);
    redrawn += d.redraws > 0;
    for (int t = 29; t + 1 < 3000; ++t) {
      double s = 0;
      for (int i = 0; i < 30; ++i) s += d.y[t - i];
      ASSERT_DOUBLE_EQ(d.y[t + 1], 0.2 * d.y[t] + 0.04 * d.y[t] * s + 1.5 * d.u[t - 29] * d.u[t] + 0.001);
      ASSERT_TRUE(d.y[t + 1] >= 0 && d.y[t + 1] <= kNarmaBound);
    }
  }
  EXPECT_LT(redrawn, 50);  // most draws do not diverge with these coefficients
  EXPECT_THROW(esn::narma(1, 100, 0), Error);
  EXPECT_THROW(esn::narma(30, 50, 0), Error);
  // narma(10, ...) is narma10, bit for bit
  EXPECT_EQ(esn::narma(10, 500, 7).y, esn::narma10(500, 7).y);
}

// Mackey-Glass against an independent integration: forward Euler with a 1000x smaller step
// (dt = 1e-4), from the same constant history (row 0 with no transient), over 200 time units.
TEST(Tasks, MackeyGlassMatchesAFineEulerIntegration) {
  const int units = 200;
  const TaskData d = esn::mackey_glass(units + 1, 3, 1, /*transient=*/0);
  const double dt = 1e-4;
  const int delay = 170000, per_unit = 10000;  // τ / dt, steps per time unit
  std::vector<double> x(delay + 1, d.u[0]);
  x.reserve(x.size() + static_cast<std::size_t>(units) * per_unit);
  for (int s = 0; s < units * per_unit; ++s) {
    const double xt = x.back(), xd = x[x.size() - 1 - delay];
    x.push_back(xt + dt * (0.2 * xd / (1.0 + std::pow(xd, 10)) - 0.1 * xt));
  }
  double worst = 0.0;
  for (int t = 0; t <= units; ++t) worst = std::max(worst, std::abs(d.u[t] - x[delay + static_cast<std::size_t>(t) * per_unit]));
  std::printf("Mackey-Glass: RK4 (dt 0.1) vs Euler (dt 1e-4) over %d time units: largest difference %.2e\n", units, worst);
  EXPECT_LT(worst, 5e-4);  // measured 9.4e-5 (the Euler reference's own error dominates)
  // the chaotic attractor's range and mean (MG17: about 0.2 ... 1.35, mean ~0.9)
  const TaskData longer = esn::mackey_glass(5000, 3);
  double lo = 1e9, hi = -1e9, mean = 0;
  for (double v : longer.u) {
    lo = std::min(lo, v);
    hi = std::max(hi, v);
    mean += v / longer.length;
  }
  EXPECT_GT(lo, 0.15);
  EXPECT_LT(hi, 1.5);
  EXPECT_GT(hi - lo, 0.9);  // not a fixed point or a small cycle
  EXPECT_NEAR(mean, 0.9, 0.06);
  EXPECT_NE(esn::mackey_glass(50, 4).u, esn::mackey_glass(50, 3).u);  // the seed matters
  EXPECT_EQ(esn::mackey_glass(50, 3).u, esn::mackey_glass(50, 3).u);
}

// Lorenz-63 against an independent integration (forward Euler, dt = 1e-6, over 2 time units from
// row 0's state) and the attractor's known mean height <z> ≈ 23.5 (Sprott 2003).
TEST(Tasks, Lorenz63MatchesAFineIntegrationAndTheAttractor) {
  const TaskData d = esn::lorenz63(201, 5, 1, /*transient=*/0);
  double s[3] = {d.u[0], d.u[1], d.u[2]};
  const double dt = 1e-6;
  const int per_sample = 10000;  // 0.01 / 1e-6
  double worst = 0.0;
  for (int t = 1; t <= 200; ++t) {
    for (int i = 0; i < per_sample; ++i) {
      const double dx = 10.0 * (s[1] - s[0]), dy = s[0] * (28.0 - s[2]) - s[1], dz = s[0] * s[1] - 8.0 / 3.0 * s[2];
      s[0] += dt * dx;
      s[1] += dt * dy;
      s[2] += dt * dz;
    }
    for (int j = 0; j < 3; ++j) worst = std::max(worst, std::abs(d.u[static_cast<std::size_t>(t) * 3 + j] - s[j]));
  }
  std::printf("Lorenz-63: RK4 (dt 0.01) vs Euler (dt 1e-6) over 2 time units: largest difference %.2e\n", worst);
  EXPECT_LT(worst, 2e-3);  // measured 8.6e-4 (the Euler reference's own error dominates)
  const TaskData a = esn::lorenz63(100000, 5);
  double z = 0.0;
  for (int t = 0; t < a.length; ++t) z += a.u[static_cast<std::size_t>(t) * 3 + 2] / a.length;
  EXPECT_NEAR(z, 23.5, 0.5);
  EXPECT_EQ(a.y, a.u);
}

// valid_time: the first row whose normalised error exceeds the threshold, on a closed form
TEST(Tasks, ValidTimeIsTheFirstRowOverTheThreshold) {
  const int rows = 100;
  std::vector<double> desired(rows * 2), pred(rows * 2);
  for (int t = 0; t < rows; ++t) {
    desired[2 * t] = std::sin(0.3 * t);
    desired[2 * t + 1] = std::cos(0.3 * t);
  }
  double var = 0.0, m0 = 0.0, m1 = 0.0;
  for (int t = 0; t < rows; ++t) m0 += desired[2 * t] / rows, m1 += desired[2 * t + 1] / rows;
  for (int t = 0; t < rows; ++t)
    var += ((desired[2 * t] - m0) * (desired[2 * t] - m0) + (desired[2 * t + 1] - m1) * (desired[2 * t + 1] - m1)) / rows;
  // error e(t) = 0.01 t in the first coordinate: exceeds 0.4 sqrt(var) from t > 40 sqrt(var)
  for (int t = 0; t < rows; ++t) {
    pred[2 * t] = desired[2 * t] + 0.01 * t;
    pred[2 * t + 1] = desired[2 * t + 1];
  }
  const int want = static_cast<int>(std::floor(40.0 * std::sqrt(var))) + 1;
  EXPECT_EQ(esn::valid_time(pred.data(), desired.data(), rows, 2), want);
  EXPECT_EQ(esn::valid_time(desired.data(), desired.data(), rows, 2), rows);  // never exceeds
  pred[0] = std::nan("");
  EXPECT_EQ(esn::valid_time(pred.data(), desired.data(), rows, 2), 0);  // a NaN row is not valid
}

}  // namespace
}  // namespace rcnav::esn
