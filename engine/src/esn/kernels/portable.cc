// engine/src/esn/kernels/portable.cc — the portable kernel set: the loops of portable.inc compiled
// for baseline x86-64 (SSE2, no FMA instruction: the products call libm's fma) whatever
// RCNAV_MARCH is (engine/CMakeLists.txt), with the project flags on other architectures. The
// reference the other sets are checked against, and the set of CPUs without AVX2 + FMA.
#include "kernels.h"

namespace rcnav::esn::kernels::portable {
#include "portable.inc"

template <class S>
const KernelSet<S>& kernel_set() {
  static constexpr KernelSet<S> kSet{0, false, &product<S>, &readout_single<S>, &readout_batch<S>, &readout_shared<S>};
  return kSet;
}
template const KernelSet<float>& kernel_set<float>();
template const KernelSet<double>& kernel_set<double>();
}  // namespace rcnav::esn::kernels::portable
