// engine/src/esn/run_step.h — the product A = W S of one reservoir step (internal to the runner):
// the weights packed into the sliced-ELL operator of kernels/kernels.h, and the step product that
// runs one kernel set's product over it, in chunks of runs where the set asks for them.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "kernels/kernels.h"
#include "rcnav/esn/reservoir.h"

namespace rcnav::esn {

// buffers the kernels stream through start on a cache line: unaligned, every 64-byte vector
// load of a state row straddled two lines
template <class T>
using Aligned = std::vector<T, Eigen::aligned_allocator<T>>;

// The sliced-ELL operator W = [Wres | Win | Wfb | bias] over the stacked column, in the state
// precision S (layout: kernels/kernels.h), its column offsets premultiplied by a state stride.
template <class S>
struct Operator {
  int n = 0;            // units
  int slices = 0;
  std::vector<int> slice_ptr;  // slices + 1 offsets into val/col
  std::vector<int> slice_len;  // entries per row in the slice
  Aligned<S> val;
  Aligned<int> col;            // stacked row index times the state stride
  std::vector<std::uint16_t> col16;  // col in 16 bits (rows and packed kernels), empty if not wanted or too wide
  std::vector<int> row;        // slices * C: the unit held by lane l of slice s (row[s*C + l]), n.. = padding

  kernels::OperatorView<S> view() const;
};

// Packs the reservoir's weights for a state stride of `stride` runs; with_col16: also the 16-bit
// offsets, when the rows or the packed kernel may run (stride <= kCol16MaxStride) and they fit
template <class S>
void pack_operator(const Reservoir& res, int stride, bool with_col16, Operator<S>& op);

// The product of one step, for a batch of nb runs. When the kernel set has a chunk width W
// (AVX-512) and nb = q W + r with 0 < r <= W/2 (float B = 17 ... 24, 33 ... 40), the runs go in
// chunks of W: each step copies chunk c of the state into its own rows x W block and runs one
// pass over the operator per chunk, so that the last r runs go to the packed kernel instead of a
// masked vector that would be mostly empty. Same products in the same order per (row, run) as
// one pass.
template <class S>
class StepProduct {
 public:
  StepProduct(const kernels::KernelSet<S>& set, const Reservoir& res, int batch);

  // st: rows x nb (row-major), out: n x nb
  void apply(const S* __restrict st, S* __restrict out);

 private:
  const kernels::KernelSet<S>& set_;
  Operator<S> op_;            // col premultiplied by the state stride: nb, or the chunk width
  kernels::OperatorView<S> view_;
  int nb_ = 0;
  int rows_ = 0;              // stacked rows
  int chunk_ = 0;             // runs per chunk; 0 = one pass over the rows x nb state
  Aligned<S> scratch_;        // chunks x rows x chunk
};

}  // namespace rcnav::esn
