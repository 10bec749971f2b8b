// engine/src/esn/kernels/kernels.h — what the runner and the per-ISA kernel sets share (internal):
// the operator layout the step kernels read, the readout weight layout the prediction sums read,
// and the table of one kernel set.
//
// Sliced ELL (SELL-C-sigma, C = kSlice rows, sigma = all rows): the rows, sorted by length, are
// grouped in slices of C; entry k of the row in lane l of slice s (unit row[s*C + l]) is stored
// at slice_ptr[s] + k*C + l, rows shorter than their slice are padded with weight 0 on the
// constant-1 row. Row i's entries are, in this order: Wres (ascending columns), the non-zeros of
// Win, of Wfb, then the bias. col[.] is the stacked row of the entry times the state stride (the
// number of runs the state rows hold), so state value (entry, run b) is st[col[.] + b].
//
// Every kernel of every set accumulates exactly these products in exactly this order for every
// (row, run), each as one fused multiply-add (acc = fma(w, s, acc)), starting from 0; every
// prediction sum adds w(j) * z(j) over the stacked rows j in ascending order (a multiply, then an
// add, in double). So all sets give the same bits (tests/engine/kernel_crosscheck_test.cc).
//
// A set lives in its own translation unit(s), compiled with its own target flags
// (engine/CMakeLists.txt), inside its own namespace. These files include no library headers
// with inline functions or static objects and call no inline library function (the builtins
// below instead of std::fma / std::min): an inline function emitted by two units compiled for
// different ISAs is merged by the linker into one copy, which could then be the AVX-512 one; the
// helpers of this header have internal linkage (unnamed namespace) for the same reason.
#pragma once

#include <cstddef>
#include <cstdint>

namespace rcnav::esn::kernels {

inline constexpr int kSlice = 16;        // rows per SELL slice
inline constexpr int kColumnsMinB = 3;   // columns kernel from this many runs per reservoir (measured)
inline constexpr int kPackedSlack = 8;   // elements the step buffers hold past the stacked block (packed kernel)
inline constexpr int kCol16MaxStride = 16;  // 16-bit offsets up to this state stride (rows and packed kernels)

// the packed operator, read-only (owned by the runner's Operator, run_step.h)
template <class S>
struct OperatorView {
  int n = 0;                     // units
  int slices = 0;
  const int* slice_ptr = nullptr;  // slices + 1 offsets into val/col
  const int* slice_len = nullptr;  // entries per row in the slice
  const S* val = nullptr;
  const int* col = nullptr;        // stacked row index times the state stride
  const std::uint16_t* col16 = nullptr;  // col in 16 bits (rows and packed kernels), null if not built
  const int* row = nullptr;        // slices * C: the unit of lane l of slice s (row[s*C + l]), n.. = padding
};

// One kernel set: the step product and the prediction sums for state precision S.
template <class S>
struct KernelSet {
  // a batch of nb = q W + r runs with W = chunk_lanes and 0 < r <= W/2 goes in chunks of W runs,
  // each on its own copy of the state (StepProduct, run_step.h); 0 = never chunk
  int chunk_lanes = 0;
  // the rows and packed kernels read 16-bit offsets (OperatorView::col16) when they fit
  bool col16 = false;
  // A = W S for `lanes` runs: st holds the stacked state (row j at st + j * stride, the stride op.col
  // was premultiplied by), out row i at out + i * out_stride; `chunked`: the runs are one chunk of
  // a chunked batch
  void (*product)(const OperatorView<S>& op, const S* st, int lanes, bool chunked, S* out,
                  std::size_t out_stride) = nullptr;
  // yhat[o] (o < outputs <= 8) for one run: z is its stacked column (rows), w laid out for one run
  void (*readout_single)(const S* z, const double* w, int rows, int outputs, double* yhat) = nullptr;
  // yhat[o * nb + b] for nb > 1 runs: z is rows x nb, w in the chunked layout
  void (*readout_batch)(const S* z, const double* w, int rows, int outputs, int nb, double* yhat) = nullptr;
  // the same for nb > 1 runs that share one readout: w in the one-run layout (w[j * outputs + o]),
  // each weight broadcast over the runs (a batch's weights are read once per step, not once per run)
  void (*readout_shared)(const S* z, const double* w, int rows, int outputs, int nb, double* yhat) = nullptr;
};

namespace {  // internal linkage: each unit keeps its own copy (see the top)

// Readout weights of nb > 1 runs: chunks of 8 runs, then stacked rows, then outputs, then the 8
// runs of the chunk: w[((c * rows + j) * outputs + o) * 8 + i] is Wout of run 8c + i at (o, j),
// zero for the padding runs of the last chunk (a chunk's pass over the rows reads its weights in
// one stream). For one run (readout_single) w[j * outputs + o] is Wout(o, j).
inline std::size_t chunked_weight(int rows, int outputs, int b, int j, int o) {
  return ((static_cast<std::size_t>(b / 8) * rows + j) * outputs + o) * 8 + b % 8;
}

inline int imin(int a, int b) { return a < b ? a : b; }

// Runs f.template operator()<G>(b0, o0) over the chunks of 8 runs and the groups of G <= 8
// outputs of a batched prediction (every set's readout_batch: one pass over the rows per group,
// the G sums of a group in registers)
template <class F>
inline void for_each_readout_group(int outputs, int nb, const F& f) {
  for (int b0 = 0; b0 < nb; b0 += 8)
    for (int o0 = 0; o0 < outputs; o0 += 8) {
      switch (imin(8, outputs - o0)) {
        case 1: f.template operator()<1>(b0, o0); break;
        case 2: f.template operator()<2>(b0, o0); break;
        case 3: f.template operator()<3>(b0, o0); break;
        case 4: f.template operator()<4>(b0, o0); break;
        case 5: f.template operator()<5>(b0, o0); break;
        case 6: f.template operator()<6>(b0, o0); break;
        case 7: f.template operator()<7>(b0, o0); break;
        default: f.template operator()<8>(b0, o0); break;
      }
    }
}

}  // namespace

// The sets compiled into this build (portable always; avx2 and avx512 on x86-64, see
// RCNAV_KERNELS_X86 in engine/CMakeLists.txt). Each returns a table with static storage.
namespace portable {
template <class S> const KernelSet<S>& kernel_set();
}
namespace avx2 {
template <class S> const KernelSet<S>& kernel_set();
}
namespace avx512 {
template <class S> const KernelSet<S>& kernel_set();
}

}  // namespace rcnav::esn::kernels
