// Preprocessing throughput: Matlab resample of E5's raw stream (320k steps x 55 real channels)
// by 50 and by 100, as one T x 55 block and as a whole Dataset; sensor noise; decimation.
//   ./build/bench/preprocess_bench --benchmark_counters_tabular=true
// items/s = raw input rows (time steps) per second.
#include <benchmark/benchmark.h>

#include <cmath>
#include <vector>

#include "bench_main.h"
#include "rcnav/core/context.h"
#include "rcnav/core/rng.h"
#include "rcnav/data/preprocess.h"
#include "rcnav/data/resample.h"

namespace {

using namespace rcnav;
using namespace rcnav::data;

constexpr std::size_t kRawSteps = 320000;  // E5: 320k raw steps -> 6400 samples at /50
constexpr std::size_t kChannels = 55;      // 17 distance + 17 colour + 17 contact + actuator, x, y, heading

std::vector<double> random_block(std::size_t rows, std::size_t cols) {
  std::vector<double> x(rows * cols);
  RngStream rng(make_key(1));
  for (double& v : x) v = rng.uniform();
  return x;
}

Dataset random_dataset(std::size_t n) {
  Dataset d;
  d.environment = "bench";
  RngStream rng(make_key(2));
  d.distance.resize(n * kSensors);
  d.colour.resize(n * kSensors);
  d.contact.resize(n * kSensors);
  for (auto* g : {&d.distance, &d.colour, &d.contact})
    for (double& v : *g) v = rng.uniform();
  for (std::size_t t = 0; t < n; ++t) {
    d.actuator.push_back(rng.uniform(-15, 15));
    d.x.push_back(t * 0.5);
    d.y.push_back(t * 0.25);
    d.heading.push_back(std::remainder(0.001 * t, 2 * M_PI));
    d.location.push_back(static_cast<int>(t / 1000 % 30));
    d.target.push_back(-1);
    d.episode.push_back(0);
  }
  return d;
}

// args: q, threads (0 = no context)
void BM_ResampleBlock(benchmark::State& state) {
  const int q = static_cast<int>(state.range(0));
  const int threads = static_cast<int>(state.range(1));
  const std::vector<double> x = random_block(kRawSteps, kChannels);
  const Resampler r(1, q);
  std::vector<double> out(r.output_length(kRawSteps) * kChannels);
  ExecutionContext ctx(threads > 0 ? threads : 1);
  for (auto _ : state) {
    r.apply(x.data(), kRawSteps, kChannels, out.data(), threads > 0 ? &ctx : nullptr);
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * kRawSteps);
  state.counters["out_rows"] = static_cast<double>(r.output_length(kRawSteps));
  state.counters["taps"] = static_cast<double>(r.taps().size());
  // multiply-adds per second: every output value sums ~taps inputs
  state.counters["madd/s"] = benchmark::Counter(
      static_cast<double>(r.output_length(kRawSteps)) * r.taps().size() * kChannels, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_ResampleBlock)->Args({50, 0})->Args({100, 0})->Args({30, 0})->Unit(benchmark::kMillisecond);
// with a 2-worker context: wall-clock rates (CPU time would count the calling thread only)
BENCHMARK(BM_ResampleBlock)->Args({50, 2})->Args({100, 2})->UseRealTime()->Unit(benchmark::kMillisecond);

void BM_ResampleDataset(benchmark::State& state) {
  const int q = static_cast<int>(state.range(0));
  const Dataset d = random_dataset(kRawSteps);
  DatasetResampleOptions o;
  o.q = q;
  for (auto _ : state) {
    Dataset r = resample_dataset(d, o);
    benchmark::DoNotOptimize(r.distance.data());
  }
  state.SetItemsProcessed(state.iterations() * kRawSteps);
}
BENCHMARK(BM_ResampleDataset)->Arg(50)->Arg(100)->Unit(benchmark::kMillisecond);

void BM_SensorNoise(benchmark::State& state) {
  Dataset d = random_dataset(kRawSteps);
  SensorNoiseOptions o;
  for (auto _ : state) {
    add_sensor_noise(d, o);
    benchmark::DoNotOptimize(d.distance.data());
  }
  state.SetItemsProcessed(state.iterations() * kRawSteps);
}
BENCHMARK(BM_SensorNoise)->Unit(benchmark::kMillisecond);

void BM_Decimate(benchmark::State& state) {
  const Dataset d = random_dataset(kRawSteps);
  for (auto _ : state) {
    Dataset r = decimate(d, {.factor = 50});
    benchmark::DoNotOptimize(r.distance.data());
  }
  state.SetItemsProcessed(state.iterations() * kRawSteps);
}
BENCHMARK(BM_Decimate)->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) { return rcnav::bench::run_benchmarks(argc, argv); }
