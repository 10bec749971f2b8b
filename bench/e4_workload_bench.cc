// The paper's E4 localisation workload (Antonelo et al. 2008, section 4) on synthetic data of the
// same shape: 30 reservoirs, N = 400 (10% connectivity, radius 0.9), 17 inputs, 3 outputs fed
// back (Win, Wfb ternary ±0.4 with p = 0.2/0.2), 2400 teacher-forced training steps with state
// noise of variance 0.001, ridge with a fixed λ, then 1200 free-run test steps continuing from
// x(2400). Variant "cv": 8 λ x 3 folds (the 2400 steps split into three 800-step runs), every
// candidate validated by free run on its held-out run, refit, then the same test.
//
//   build-b/bench/e4_workload_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <vector>

#include "bench_main.h"
#include "e4_shape.h"
#include "rcnav/core/context.h"
#include "rcnav/core/error.h"
#include "rcnav/esn/trainer.h"

namespace rcnav::esn {
namespace {

constexpr int kReservoirs = 30, kInputs = 17, kOutputs = 3, kTrain = 2400, kTest = 1200;
constexpr int kLength = kTrain + kTest + 1;

// the synthetic robot-like loop of bench::E4Sequence (e4_shape.h), sequence 0
const bench::E4Sequence& data() {
  static const bench::E4Sequence d(kLength, kInputs, kOutputs);
  return d;
}

ReservoirParams e4_params(std::uint64_t seed) {
  ReservoirParams p = bench::e4_params(400, 0.1, seed);
  RCNAV_ASSERT(p.inputs == kInputs && p.outputs == kOutputs);
  return p;
}

const std::vector<Reservoir>& reservoirs() {
  static const std::vector<Reservoir> r = [] {
    std::vector<Reservoir> v;
    for (int k = 0; k < kReservoirs; ++k) v.push_back(build_reservoir(e4_params(100 + k)));
    return v;
  }();
  return r;
}

void BM_E4(benchmark::State& state) {
  const Precision precision = state.range(0) ? Precision::kFloat : Precision::kDouble;
  const int threads = static_cast<int>(state.range(1));
  const bool cv = state.range(2) != 0;
  std::vector<const Reservoir*> res;
  for (const Reservoir& r : reservoirs()) res.push_back(&r);
  ExecutionContext ctx(threads);
  const SequenceView seq = data().view();

  TrainOptions o;
  o.precision = precision;
  o.features.output = true;  // z = [x; u; y; 1] as in the paper
  o.keep_final_states = true;
  std::vector<TrainingRun> runs;
  if (!cv) {
    o.cv.lambdas.clear();
    o.ridge.lambda = 1e-4;
    runs.push_back(TrainingRun{seq, 0, kTrain, 100, 0, 1});
  } else {
    o.cv.lambdas = CvOptions::log_grid(1e-7, 1e0, 8);
    o.cv.folds = 3;
    o.cv.validation = CvOptions::Validation::kFreeRun;
    o.free_run_steps = static_cast<int>(state.range(3));
    for (int f = 0; f < 3; ++f) runs.push_back(TrainingRun{seq, 800 * f, 800 * (f + 1), 50, f, 1u + f});
  }
  double nmse = 0.0;
  for (auto _ : state) {
    std::vector<TrainedReadout> tr = train(ctx, res, runs, o);
    // free-run test from x(2400), the last training run's final state
    EvalRun test;
    test.seq = seq;
    test.t_begin = kTrain;
    test.t_end = kTrain + kTest;
    test.mode = RunMode::kFree;
    test.run_id = 99;
    std::vector<const Readout*> rd;
    for (int k = 0; k < kReservoirs; ++k) {
      test.x0.push_back(tr[k].final_states.back().data());
      rd.push_back(&tr[k].readout);
    }
    std::vector<EvalResult> ev = evaluate(ctx, res, rd, {test}, precision);
    nmse = 0.0;
    for (const EvalResult& e : ev) nmse += e.metrics.nmse_mean / kReservoirs;
    benchmark::DoNotOptimize(nmse);
  }
  state.counters["test_nmse"] = nmse;
  state.counters["reservoir_steps/s"] = benchmark::Counter(
      static_cast<double>(state.iterations()) * kReservoirs * (kTrain + kTest), benchmark::Counter::kIsRate);
}
// args: float?, threads, cv?, free-run validation steps per held-out run (cv only; 0 = all 750)
BENCHMARK(BM_E4)
    ->ArgNames({"float", "threads", "cv", "cv_steps"})
    ->Args({0, 1, 0, 0})
    ->Args({0, 2, 0, 0})
    ->Args({1, 1, 0, 0})
    ->Args({1, 2, 0, 0})
    ->Args({0, 2, 1, 0})
    ->Args({1, 2, 1, 0})
    ->Args({1, 2, 1, 200})
    ->Args({1, 2, 1, 300})  // the localisation presets' free_run_steps
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(1);

// building the 30 reservoirs (weights + spectral radius), for reference; not part of the target
void BM_E4Build(benchmark::State& state) {
  for (auto _ : state) {
    for (int k = 0; k < kReservoirs; ++k) benchmark::DoNotOptimize(build_reservoir(e4_params(500 + k)).w_res.nonZeros());
  }
}
BENCHMARK(BM_E4Build)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace
}  // namespace rcnav::esn

int main(int argc, char** argv) {
  return rcnav::bench::run_benchmarks(argc, argv, [] { rcnav::esn::reservoirs(); });  // setup outside the timed region
}
