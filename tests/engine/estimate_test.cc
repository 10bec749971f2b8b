// Cost estimates of train() (estimate.h): the counts against their closed forms, the field
// charged, and the peak memory against the peak RSS measured in a child process.
#include "rcnav/esn/estimate.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "peak_rss.h"
#include "rcnav/core/rng.h"
#include "rcnav/esn/trainer.h"

namespace rcnav::esn {
namespace {

TEST(Estimate, CountsFollowTheOptions) {
  RunShape s;
  s.reservoirs = 3;
  s.size = 100;
  s.inputs = 2;
  s.outputs = 1;
  s.rows = 5000;
  s.runs = 3;
  TrainOptions o;  // the default 10-λ grid, 3 folds, Gram validation
  const Cost c = estimate_train(s, o);
  EXPECT_DOUBLE_EQ(c.reservoir_unit_steps, 3.0 * 5000 * 100);
  EXPECT_DOUBLE_EQ(c.ridge_solves, 3.0 * (10 * 3 + 1));
  // free-run CV runs every λ over the held-out rows too; rounds add their free runs
  o.cv.validation = CvOptions::Validation::kFreeRun;
  EXPECT_DOUBLE_EQ(estimate_train(s, o).reservoir_unit_steps, 3.0 * 5000 * 100 * (1 + 10));
  o.cv.lambdas.clear();
  o.free_run_training.rounds = 2;
  o.free_run_training.anchor_every = 100;
  o.free_run_training.horizon = 50;
  const Cost r = estimate_train(s, o);
  EXPECT_DOUBLE_EQ(r.ridge_solves, 3.0 * (1 + 2));
  EXPECT_DOUBLE_EQ(r.reservoir_unit_steps, 3.0 * 100 * (5000 + 2 * (5000.0 / 100 + 3) * 50));
  // the fields: a big grid dominates the work, long data with rounds the memory, a big N both
  o = TrainOptions();
  o.cv.lambdas = CvOptions::log_grid(1e-6, 1, 4000);
  EXPECT_EQ(estimate_train(s, o).dominant_work_field(), "readout.cv.lambda_count");
  o = TrainOptions();
  o.free_run_training.rounds = 1;
  o.free_run_training.horizon = 10;  // (at horizon = anchor_every a round's batch holds as much)
  s.rows = 1e6;
  EXPECT_EQ(estimate_train(s, o).dominant_memory_field(), "rows");
  o.free_run_training.horizon = 100;
  EXPECT_EQ(estimate_train(s, o).dominant_memory_field(), "readout.free_run_training.horizon");
  s.rows = 5000;
  s.size = 3000;
  TrainOptions fixed;
  fixed.cv.lambdas.clear();
  EXPECT_EQ(estimate_train(s, fixed).dominant_work_field(), "reservoir.size");
  EXPECT_EQ(estimate_train(s, TrainOptions()).dominant_memory_field(), "reservoir.size");
}

struct Size {
  int n, rows, rounds;
  const char* what;
};

// The estimate of a train() (plus the data and the reservoir, which the caller holds) is within
// 2x of the measured peak, at sizes where the Gram matrices (3 folds) or the teacher-forced states
// of free-run training dominate.
TEST(Estimate, PeakMemoryIsWithinTwiceTheMeasuredPeak) {
  for (const Size& z : {Size{700, 6000, 0, "Gram, N = 700"}, Size{1400, 3000, 0, "Gram, N = 1400"},
                        Size{300, 80000, 1, "free-run training states, 80000 rows"}}) {
    SCOPED_TRACE(z.what);
    ReservoirParams p;
    p.size = z.n;
    p.inputs = 1;
    p.outputs = 1;
    p.feedback = true;
    p.connectivity = 0.05;
    TrainOptions o;
    o.precision = Precision::kFloat;
    if (z.rounds > 0) {
      o.cv.lambdas.clear();
      o.ridge.lambda = 1e-2;
      o.free_run_training.rounds = z.rounds;
      o.free_run_training.anchor_every = 2000;
      o.free_run_training.horizon = 20;
    }
    const int folds = o.cv.lambdas.empty() ? 1 : o.cv.folds;
    RunShape shape = RunShape::of(p, 1, 1, z.rows, folds);
    const double data = 2.0 * z.rows * 8.0;  // u and y_d
    const double estimate = estimate_build(shape).peak_bytes + estimate_train(shape, o).peak_bytes + data;
    const double measured = testing_rss::child_peak_growth([&] {
      ExecutionContext ctx(1);
      std::vector<double> u(z.rows), y(z.rows);
      RngStream rng(make_key(7, 1, 0));
      for (int t = 0; t < z.rows; ++t) u[t] = rng.uniform() - 0.5;
      for (int t = 1; t < z.rows; ++t) y[t] = 0.5 * u[t - 1] + 0.1 * std::sin(t * 0.01);
      const Reservoir res = build_reservoir(p);
      std::vector<TrainingRun> runs;
      for (int f = 0; f < folds; ++f) {
        TrainingRun r;
        r.seq = {u.data(), y.data(), z.rows};
        r.t_begin = z.rows * f / folds;
        r.t_end = z.rows * (f + 1) / folds - 1;
        r.washout = 20;
        r.fold = f;
        r.run_id = static_cast<std::uint64_t>(f);
        runs.push_back(r);
      }
      const std::vector<TrainedReadout> t = train(ctx, {&res}, runs, o);
      if (!std::isfinite(t[0].train_nmse)) _exit(3);
    });
    std::printf("[ estimate ] %s: estimated %.1f MB, measured peak growth %.1f MB\n", z.what, estimate / 1e6,
                measured / 1e6);
    ASSERT_GT(measured, 0);
    EXPECT_LT(estimate, 2.0 * measured);
    EXPECT_GT(estimate, 0.5 * measured);
  }
}

}  // namespace
}  // namespace rcnav::esn
