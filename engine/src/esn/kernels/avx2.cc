// engine/src/esn/kernels/avx2.cc — the AVX2 kernel set: the loops of portable.inc compiled with
// AVX2 + FMA and without AVX-512 (engine/CMakeLists.txt), vectorised by the compiler; on top of
// -march=native it is the code the portable loops compiled to on an AVX2 machine before the sets
// were built side by side. x86-64 only.
#include "kernels.h"

namespace rcnav::esn::kernels::avx2 {
#include "portable.inc"
}  // namespace rcnav::esn::kernels::avx2
