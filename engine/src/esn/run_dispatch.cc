// engine/src/esn/run_dispatch.cc — which kernel sets this build has, which the CPU runs, and the
// table of each (rcnav/esn/kernels.h; the sets are in kernels/).
#include "run_dispatch.h"

#include <string>

#include "rcnav/core/error.h"

namespace rcnav::esn {

const char* kernel_isa_name(KernelIsa isa) {
  switch (isa) {
    case KernelIsa::kPortable: return "portable";
    case KernelIsa::kAvx2: return "avx2";
    case KernelIsa::kAvx512: return "avx512";
  }
  return "?";
}

bool kernel_isa_compiled(KernelIsa isa) {
#if defined(RCNAV_KERNELS_X86)
  (void)isa;
  return true;
#else
  return isa == KernelIsa::kPortable;
#endif
}

bool kernel_isa_supported(KernelIsa isa) {
  if (!kernel_isa_compiled(isa)) return false;
#if defined(RCNAV_KERNELS_X86)
  // the builtins also check that the OS saves the vector registers (XCR0)
  switch (isa) {
    case KernelIsa::kPortable: return true;
    case KernelIsa::kAvx2: return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
    case KernelIsa::kAvx512:
      return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
             __builtin_cpu_supports("avx512vl");
  }
#endif
  return isa == KernelIsa::kPortable;
}

KernelIsa dispatched_kernel_isa() {
  static const KernelIsa best = [] {
    for (KernelIsa isa : {KernelIsa::kAvx512, KernelIsa::kAvx2})
      if (kernel_isa_supported(isa)) return isa;
    return KernelIsa::kPortable;
  }();
  return best;
}

void require_kernel_isa(KernelIsa isa) {
  if (!kernel_isa_supported(isa))
    throw Error("kernel_isa", std::string("the ") + kernel_isa_name(isa) + " kernels do not run on this " +
                                  (kernel_isa_compiled(isa) ? "CPU" : "build"));
}

template <class S>
const kernels::KernelSet<S>& kernel_set(KernelIsa isa) {
  require_kernel_isa(isa);
#if defined(RCNAV_KERNELS_X86)
  if (isa == KernelIsa::kAvx512) return kernels::avx512::kernel_set<S>();
  if (isa == KernelIsa::kAvx2) return kernels::avx2::kernel_set<S>();
#endif
  return kernels::portable::kernel_set<S>();
}

template const kernels::KernelSet<float>& kernel_set<float>(KernelIsa);
template const kernels::KernelSet<double>& kernel_set<double>(KernelIsa);

}  // namespace rcnav::esn
