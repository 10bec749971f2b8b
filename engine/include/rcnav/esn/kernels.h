// rcnav/esn/kernels.h — the step-kernel sets compiled into the engine and which one run_batch uses.
//
// A kernel set is the step product A = W S and the readout prediction sums of run.h. The engine
// carries every set its architecture has, each built in its own translation units with its own
// target flags (engine/src/esn/kernels/, docs/engine-reservoir.md):
//   portable  plain C++ loops, compiled for baseline x86-64 (no AVX, no FMA instruction)
//   avx2      the same loops compiled with AVX2 + FMA (vectorised by the compiler); x86-64 only
//   avx512    hand-written AVX-512 F/DQ/VL kernels (packed columns, chunked batches); x86-64 only
// run_batch runs dispatched_kernel_isa(): the best set the CPU supports (avx512, then avx2, then
// portable), checked once with __builtin_cpu_supports. Every set gives the same bits for every
// run (tested against each other by tests/engine/kernel_crosscheck_test.cc); run_batch_with runs
// one set explicitly, for those tests and for benchmarks.
#pragma once

#include <vector>

#include "rcnav/core/context.h"
#include "rcnav/esn/run.h"

namespace rcnav::esn {

enum class KernelIsa { kPortable, kAvx2, kAvx512 };

inline constexpr KernelIsa kAllKernelIsas[] = {KernelIsa::kPortable, KernelIsa::kAvx2, KernelIsa::kAvx512};

// "portable", "avx2", "avx512"
const char* kernel_isa_name(KernelIsa isa);

// the set is compiled into this build
bool kernel_isa_compiled(KernelIsa isa);

// the set is compiled in and this CPU (and its OS) runs it
bool kernel_isa_supported(KernelIsa isa);

// the set run_batch uses on this CPU
KernelIsa dispatched_kernel_isa();

// run_batch with the kernel set `isa`; Error(kInvalidArgument, "kernel_isa") if it is not supported
void run_batch_with(KernelIsa isa, const std::vector<ReservoirRuns>& batch, const RunOptions& options,
                    ExecutionContext& ctx);

}  // namespace rcnav::esn
