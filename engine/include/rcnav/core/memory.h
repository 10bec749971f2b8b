// rcnav/core/memory.h — process-wide allocator settings.
//
// glibc serves every allocation above its mmap threshold (128 KiB at start, adjusted upward
// dynamically) with a fresh mmap and returns it to the kernel on free, so a workload that
// allocates and frees megabyte buffers (Gram matrices, feature blocks, GEMM packing workspaces
// inside Eigen) pays first-touch page faults on every allocation. On the virtual machines we run
// on a page fault is expensive: it was 9 % of the E4 workload's CPU time, and Eigen's
// selfadjoint rank update, which allocates its packing buffers per call, ran 6x slower because of
// it (docs/PERFORMANCE.md).
//
// configure_allocator() raises the mmap threshold to 64 MiB and the trim threshold to 512 MiB:
// buffers up to 64 MiB come from the heap and freed memory is kept for reuse (the process's
// resident size stays at its peak instead of shrinking). Call it once at the start of main(),
// before any thread starts; the rcnav program and the benchmark binaries do. It never changes
// results, only where memory comes from. Setting the environment variable RCNAV_MALLOC=default
// skips it (to measure the difference). Returns true when the settings were applied.
#pragma once

namespace rcnav {

bool configure_allocator();

// What configure_allocator() did in this process: "tuned", "default" (skipped or not called)
const char* allocator_mode();

}  // namespace rcnav
