// Simulator throughput: robot-steps per second in E5 (17 rays per step) over batch sizes and
// threads, plus the ray kernel alone (ray-segment tests per second).
//
//   build-c/bench/simulator_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include "bench_main.h"
#include "rcnav/core/context.h"
#include "rcnav/sim/robot.h"
#include "rcnav/sim/simulation.h"

namespace {

using namespace rcnav;
using namespace rcnav::sim;

const Environment& e5() {
  static const Environment env = load_environment("e5");
  return env;
}

// args: batch size, threads; each iteration advances every robot by kSteps raw steps
void BM_SimulateE5(benchmark::State& state) {
  constexpr std::int64_t kSteps = 256;
  const int robots = static_cast<int>(state.range(0));
  const int threads = static_cast<int>(state.range(1));
  const bool record = state.range(2) != 0;
  ExecutionContext ctx(threads);
  std::vector<RobotSpec> specs(robots);
  for (int i = 0; i < robots; ++i) {
    specs[i].seed = 1;
    specs[i].robot_id = static_cast<std::uint64_t>(i);
    specs[i].record = record;
  }
  Simulation sim({e5()}, specs);
  sim.step(ctx, 64);  // warm-up
  for (auto _ : state) {
    if (record) {
      state.PauseTiming();
      sim = Simulation({e5()}, specs);  // keep memory bounded
      state.ResumeTiming();
    }
    sim.step(ctx, kSteps);
  }
  double sink = 0;
  for (int r = 0; r < robots; ++r) sink += sim.pose(r).x;
  benchmark::DoNotOptimize(sink);
  state.SetItemsProcessed(state.iterations() * robots * kSteps);
}
BENCHMARK(BM_SimulateE5)
    ->ArgNames({"robots", "threads", "record"})
    ->ArgsProduct({{1, 4, 16, 64, 256, 1024}, {1, 2}, {0}})
    ->Args({1024, 2, 1})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

// the wall kernel alone: 24 ray lanes (17 real) against the padded E5 walls
void BM_CastWallsE5(benchmark::State& state) {
  const World& w = e5().world;
  RobotParams p;
  RayBatch rays;
  SensorFrame f;
  Pose pose{100, 100, 1.0};
  sense(w, p, 0, pose, &rays, &f);  // fills the ray origins and directions
  for (auto _ : state) {
    for (int j = 0; j < kRayLanes; ++j) rays.t[j] = 300.0f;
    w.cast_walls(&rays);
    benchmark::DoNotOptimize(rays.t);
  }
  state.SetItemsProcessed(state.iterations() * w.padded_walls() * kRayLanes);  // ray-segment tests
  state.counters["walls"] = static_cast<double>(w.walls().size());
  state.counters["padded"] = w.padded_walls();
}
BENCHMARK(BM_CastWallsE5);

}  // namespace

int main(int argc, char** argv) { return rcnav::bench::run_benchmarks(argc, argv); }
