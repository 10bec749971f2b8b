// engine/src/esn/run_dispatch.h — the table of a kernel set, by ISA (internal to the runner).
#pragma once

#include "kernels/kernels.h"
#include "rcnav/esn/kernels.h"

namespace rcnav::esn {

// Error naming "kernel_isa" unless kernel_isa_supported(isa)
void require_kernel_isa(KernelIsa isa);

// the set `isa` for state precision S (require_kernel_isa first)
template <class S>
const kernels::KernelSet<S>& kernel_set(KernelIsa isa);

}  // namespace rcnav::esn
