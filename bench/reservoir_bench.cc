// Reservoir step throughput (the E4 workload through the trainer is bench/e4_workload_bench.cc).
//   ./build/bench/reservoir_bench --benchmark_counters_tabular=true --benchmark_repetitions=5
//       --benchmark_report_aggregates_only=true   (one command line)
//
//  * BM_Step/N/conn%/B/prec/threads: teacher-forced steps (E4 shape: 17 inputs, 3 fed-back outputs,
//    no readout, no features) of K = 2 x threads reservoirs with B runs each, through run_batch;
//    one iteration = kSteps steps (setup — packing the weights — included, amortised over them).
//    items/s = unit updates per second (K N B per step); GFLOP/s counts 2 flops per stored
//    non-zero of [Wres | Win | Wfb | bias] per run and step (the dense tanh/leak are not counted).
//  * BM_FreeRun24/prec/threads: N = 400, 24 free runs per reservoir, each with its own readout
//    (8 lambdas x 3 folds), K = 2 x threads.
//  * vectorised tanh / normals versus std::tanh and RngStream::normal.
#include <benchmark/benchmark.h>

#include <cmath>
#include <vector>

#include "bench_main.h"
#include "e4_shape.h"
#include "rcnav/core/context.h"
#include "rcnav/core/rng.h"
#include "rcnav/esn/kernels.h"
#include "rcnav/esn/reservoir.h"
#include "rcnav/esn/run.h"
#include "rcnav/esn/vmath.h"

namespace {

using namespace rcnav;
using namespace rcnav::esn;

constexpr int kSteps = 200;

using bench::e4_params;

struct Seq {
  std::vector<double> u, y;
  int length;
  SequenceView view() const { return {u.data(), y.data(), length}; }
};

Seq make_seq(int length, int ni, int no, std::uint64_t key) {
  RngStream rng(key);
  Seq s{{}, {}, length};
  for (int t = 0; t < length; ++t) {
    for (int j = 0; j < ni; ++j) s.u.push_back(0.5 + 0.4 * std::sin(0.05 * t * (j + 1)) + 0.05 * rng.uniform());
    for (int o = 0; o < no; ++o) s.y.push_back(0.5 + 0.3 * std::cos(0.03 * t * (o + 1)));
  }
  return s;
}

std::int64_t operator_nonzeros(const Reservoir& r) {
  return r.w_res.nonZeros() + (r.w_in.array() != 0).count() + (r.w_fb.array() != 0).count() +
         (r.bias.array() != 0).count();
}

void BM_Step(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const double conn = state.range(1) / 100.0;
  const int nb = static_cast<int>(state.range(2));
  const Precision prec = state.range(3) == 0 ? Precision::kDouble : Precision::kFloat;
  const int threads = static_cast<int>(state.range(4));
  const int nk = 2 * threads;
  ExecutionContext ctx(threads);
  std::vector<Reservoir> res;
  std::int64_t nnz = 0;
  for (int k = 0; k < nk; ++k) {
    ReservoirParams p = e4_params(n, conn, 1 + k);
    p.state_noise = 0;
    res.push_back(build_reservoir(p));
    nnz += operator_nonzeros(res.back());
  }
  const Seq seq = make_seq(kSteps + 1, 17, 3, make_key(1));
  std::vector<ReservoirRuns> batch(nk);
  for (int k = 0; k < nk; ++k) {
    batch[k].reservoir = &res[k];
    for (int b = 0; b < nb; ++b) {
      RunSpec r;
      r.seq = seq.view();
      r.run_id = b;
      batch[k].runs.push_back(r);
    }
  }
  RunOptions opt;
  opt.precision = prec;
  run_batch(batch, opt, ctx);  // warm-up
  for (auto _ : state) {
    run_batch(batch, opt, ctx);
    benchmark::ClobberMemory();
  }
  const double steps = static_cast<double>(state.iterations()) * kSteps;
  state.SetItemsProcessed(static_cast<std::int64_t>(steps * nk * n * nb));
  state.counters["GFLOP/s"] = benchmark::Counter(steps * 2.0 * nnz * nb * 1e-9, benchmark::Counter::kIsRate);
  state.counters["us/step"] =
      benchmark::Counter(steps / 1e6, benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

void step_args(benchmark::internal::Benchmark* b) {
  for (int n : {100, 400, 800})
    for (int c : {5, 10, 20})
      for (int nb : {1, 8, 32})
        for (int prec : {0, 1})
          for (int threads : {1, 2}) b->Args({n, c, nb, prec, threads});
  // E4 shape: rows kernel (B = 2), columns kernel with a few runs (B = 3, 4: harvest of 3 folds)
  // and 24 runs (free-run validation of 8 λ x 3 folds)
  for (int nb : {2, 3, 4, 16, 17, 24})
    for (int prec : {0, 1}) b->Args({400, 10, nb, prec, 1});
}
BENCHMARK(BM_Step)->Apply(step_args)->ArgNames({"N", "conn%", "B", "f32", "thr"})->UseRealTime()->Unit(benchmark::kMicrosecond);

Readout random_readout(const ReservoirParams& p, const FeatureSpec& spec, std::uint64_t key) {
  RngStream rng(key);
  Readout r;
  r.features = spec;
  const int f = spec.count(p.size, p.inputs, p.outputs);
  r.w_out.resize(p.outputs, f);
  for (int o = 0; o < p.outputs; ++o)
    for (int c = 0; c < f; ++c) r.w_out(o, c) = rng.uniform(-1, 1) * 0.5 / std::sqrt(1.0 * f);
  return r;
}

void BM_FreeRun24(benchmark::State& state) {
  const Precision prec = state.range(0) == 0 ? Precision::kDouble : Precision::kFloat;
  const int threads = static_cast<int>(state.range(1));
  const int nk = 2 * threads, nb = 24, n = 400;
  ExecutionContext ctx(threads);
  std::vector<Reservoir> res;
  std::vector<Readout> ro;
  for (int k = 0; k < nk; ++k) res.push_back(build_reservoir(e4_params(n, 0.1, 1 + k)));
  for (int b = 0; b < nb; ++b) ro.push_back(random_readout(res[0].params, FeatureSpec{}, make_key(2, b)));
  const Seq seq = make_seq(kSteps + 1, 17, 3, make_key(1));
  std::vector<double> pred(static_cast<std::size_t>(nk) * nb * kSteps * 3);
  std::vector<ReservoirRuns> batch(nk);
  for (int k = 0; k < nk; ++k) {
    batch[k].reservoir = &res[k];
    for (int b = 0; b < nb; ++b) {
      RunSpec r;
      r.seq = seq.view();
      r.run_id = b;
      r.mode = RunMode::kFree;
      r.readout = &ro[b];
      r.predictions = pred.data() + (static_cast<std::size_t>(k) * nb + b) * kSteps * 3;
      batch[k].runs.push_back(r);
    }
  }
  RunOptions opt;
  opt.precision = prec;
  run_batch(batch, opt, ctx);
  for (auto _ : state) {
    run_batch(batch, opt, ctx);
    benchmark::DoNotOptimize(pred.data());
    benchmark::ClobberMemory();
  }
  const double steps = static_cast<double>(state.iterations()) * kSteps;
  state.SetItemsProcessed(static_cast<std::int64_t>(steps * nk * n * nb));
  state.counters["us/step"] =
      benchmark::Counter(steps / 1e6, benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_FreeRun24)->ArgsProduct({{0, 1}, {1, 2}})->ArgNames({"f32", "thr"})->UseRealTime()->Unit(benchmark::kMillisecond);

// 4096 arguments evenly spread over [-4, 4): the tanh benchmarks' input
template <class T>
std::vector<T> tanh_arguments() {
  std::vector<T> x(4096);
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = static_cast<T>(-4.0 + 8.0 * i / x.size());
  return x;
}

template <class T>
void BM_TanhVmath(benchmark::State& state) {
  const std::vector<T> x = tanh_arguments<T>();
  std::vector<T> y(x.size());
  for (auto _ : state) {
    vmath::tanh(x.data(), y.data(), x.size());
    benchmark::DoNotOptimize(y.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * x.size());
}
BENCHMARK_TEMPLATE(BM_TanhVmath, float);
BENCHMARK_TEMPLATE(BM_TanhVmath, double);

template <class T>
void BM_StdTanh(benchmark::State& state) {
  const std::vector<T> x = tanh_arguments<T>();
  std::vector<T> y(x.size());
  for (auto _ : state) {
    for (std::size_t i = 0; i < x.size(); ++i) y[i] = std::tanh(x[i]);
    benchmark::DoNotOptimize(y.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * x.size());
}
BENCHMARK_TEMPLATE(BM_StdTanh, float);
BENCHMARK_TEMPLATE(BM_StdTanh, double);

template <class T>
void BM_NormalVmath(benchmark::State& state) {
  std::vector<T> z(4096);
  std::uint64_t step = 0;
  for (auto _ : state) {
    vmath::normal(make_key(1, step++), z.data(), z.size());
    benchmark::DoNotOptimize(z.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * z.size());
}
BENCHMARK_TEMPLATE(BM_NormalVmath, float);
BENCHMARK_TEMPLATE(BM_NormalVmath, double);

void BM_RngStreamNormal(benchmark::State& state) {
  std::vector<double> z(4096);
  std::uint64_t step = 0;
  for (auto _ : state) {
    RngStream rng(make_key(1, step++));
    for (double& v : z) v = rng.normal();
    benchmark::DoNotOptimize(z.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * z.size());
}
BENCHMARK(BM_RngStreamNormal);

}  // namespace

int main(int argc, char** argv) { return rcnav::bench::run_benchmarks(argc, argv); }

namespace {
// The step of one N = 400, 10 % reservoir with B runs on each kernel set this CPU runs, side by
// side (the shape of the reference sweep: 3 fold runs and a test run; 1 free run)
void BM_StepByIsa(benchmark::State& state) {
  const KernelIsa isa = static_cast<KernelIsa>(state.range(0));
  const int nb = static_cast<int>(state.range(1));
  if (!kernel_isa_supported(isa)) {
    state.SkipWithError("kernel set not supported here");
    return;
  }
  ExecutionContext ctx(1);
  ReservoirParams p = e4_params(400, 0.1, 3);
  p.state_noise = 0;
  const Reservoir res = build_reservoir(p);
  const Seq seq = make_seq(kSteps + 1, 17, 3, make_key(1));
  std::vector<ReservoirRuns> batch(1);
  batch[0].reservoir = &res;
  for (int b = 0; b < nb; ++b) {
    RunSpec r;
    r.seq = seq.view();
    r.run_id = b;
    batch[0].runs.push_back(r);
  }
  RunOptions opt;
  run_batch_with(isa, batch, opt, ctx);
  for (auto _ : state) {
    run_batch_with(isa, batch, opt, ctx);
    benchmark::ClobberMemory();
  }
  state.counters["us/step"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * kSteps / 1e6, benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_StepByIsa)->ArgsProduct({{static_cast<int>(KernelIsa::kPortable), static_cast<int>(KernelIsa::kAvx2), static_cast<int>(KernelIsa::kAvx512)}, {1, 2, 3, 4, 8}})->ArgNames({"isa", "B"})->UseRealTime();
}  // namespace
