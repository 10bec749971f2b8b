// `rcnav info`: what this build runs on (threads, OpenBLAS kernel) — handy in bug reports.
#include <cstdio>

#include "command.h"
#include "rcnav/core/context.h"

namespace {
int run_info(rcnav::cli::Args& args) {
  int threads = static_cast<int>(args.integer("threads", 0));
  args.finish();
  rcnav::ExecutionContext ctx(threads);
  std::printf("rcnav %s\nthreads: %d\nopenblas core: %s\nopenblas config: %s\n", RCNAV_VERSION,
              ctx.threads(), rcnav::openblas_core_name().c_str(), rcnav::openblas_config().c_str());
  return 0;
}
}  // namespace

RCNAV_COMMAND(info, "print the build, thread count and OpenBLAS kernel",
              "usage: rcnav info [--threads N]\n\n  --threads N   threads of the execution context (0 = all cores; default 0)",
              run_info);
