// bench/bench_main.h — the one main() of every benchmark binary.
//
// Configures the allocator as the rcnav program does (rcnav/core/memory.h), records the
// allocator mode and the OpenBLAS kernel in the benchmark context, runs `setup` (work kept out of
// the timed region; may be null), then the benchmarks.
#pragma once

#include <benchmark/benchmark.h>

#include "rcnav/core/context.h"
#include "rcnav/core/memory.h"

namespace rcnav::bench {

inline int run_benchmarks(int argc, char** argv, void (*setup)() = nullptr) {
  configure_allocator();
  benchmark::AddCustomContext("allocator", allocator_mode());
  benchmark::AddCustomContext("openblas_core", openblas_core_name());
  benchmark::AddCustomContext("openblas_config", openblas_config());
  if (setup != nullptr) setup();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}

}  // namespace rcnav::bench
