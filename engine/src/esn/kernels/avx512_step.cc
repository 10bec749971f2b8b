// engine/src/esn/kernels/avx512_step.cc — the AVX-512 step kernels and the AVX-512 set's table.
//
// Columns kernel (B >= kColumnsMinB): for each row, acc[0..B) += w * S[col*B + 0..B), 8 rows per
// block, the runs in pairs of vectors; packed form for a few runs (avx512_packed.cc). Rows kernel
// (small B): for each run and slice, acc[0..C) += w[.] * S[col[.]*B + b] over the 16 rows of a
// slice, with 16-bit column offsets and scalar loads assembled into vectors, or gathers when the
// offsets do not fit. The same products added in the same order per (row, run) as the portable
// loops (portable.inc), each with one fused multiply-add, hence the same bits (kernels.h).
#include <cstring>

#include "avx512.h"

namespace rcnav::esn::kernels::avx512 {
namespace {

// R = 1, 4 or 8 rows of one slice (starting at lane l), one or two vectors of runs. The
// accumulators are named variables, not arrays: GCC 12 kept an array of vectors in registers
// and also stored it to the stack on every iteration, which made the kernel store-bound (3x).
// `load(p, chunk)` loads vector `chunk` (0 or 1) of the runs from the state row at p; TWO = true
// does both vectors in one pass (one weight broadcast for both).
template <class S, int R, bool TWO, class Load>
inline void columns_block(const S* __restrict v, const int* __restrict c, int len, int l, const S* __restrict st,
                          const Load& load, typename Simd<S>::V (&acc)[2][8]) {
  static_assert(R == 1 || R == 4 || R == 8);
  using X = Simd<S>;
  using V = typename X::V;
  V a0 = X::zero(), a1 = X::zero(), a2 = X::zero(), a3 = X::zero();
  V a4 = X::zero(), a5 = X::zero(), a6 = X::zero(), a7 = X::zero();
  V b0 = X::zero(), b1 = X::zero(), b2 = X::zero(), b3 = X::zero();
  V b4 = X::zero(), b5 = X::zero(), b6 = X::zero(), b7 = X::zero();
  // row r of the block: a_r (+ b_r for the second vector) += w_r * state row c_r
  auto step = [&](V& a, V& b, S w, int col) {
    const V wv = X::set1(w);
    a = X::madd(a, wv, load(st + col, 0));
    if constexpr (TWO) b = X::madd(b, wv, load(st + col, 1));
  };
  for (int k = 0; k < len; ++k) {
    const S* w = v + k * kSlice + l;
    const int* ck = c + k * kSlice + l;
    step(a0, b0, w[0], ck[0]);
    if constexpr (R >= 4) {
      step(a1, b1, w[1], ck[1]);
      step(a2, b2, w[2], ck[2]);
      step(a3, b3, w[3], ck[3]);
    }
    if constexpr (R == 8) {
      step(a4, b4, w[4], ck[4]);
      step(a5, b5, w[5], ck[5]);
      step(a6, b6, w[6], ck[6]);
      step(a7, b7, w[7], ck[7]);
    }
  }
  acc[0][0] = a0, acc[0][1] = a1, acc[0][2] = a2, acc[0][3] = a3;
  acc[0][4] = a4, acc[0][5] = a5, acc[0][6] = a6, acc[0][7] = a7;
  acc[1][0] = b0, acc[1][1] = b1, acc[1][2] = b2, acc[1][3] = b3;
  acc[1][4] = b4, acc[1][5] = b5, acc[1][6] = b6, acc[1][7] = b7;
}

// R rows of one slice (lanes l ..), all B runs: the runs go in pairs of vectors (the second
// one masked at the end), a single (masked) vector for a last odd one. Every (row, run) gets the
// same products in the same order whatever the grouping.
template <class S, int R>
inline void columns_rows(const S* __restrict v, const int* __restrict c, int len, int l,
                         const S* __restrict st, int batch_b, S* __restrict out, std::size_t out_stride,
                         const int* __restrict row) {
  using X = Simd<S>;
  constexpr int W = X::kW;
  using Mask = std::conditional_t<W == 16, __mmask16, __mmask8>;
  typename X::V acc[2][8];
  int b0 = 0;
  for (; batch_b - b0 > W; b0 += 2 * W) {  // a pair of vectors
    const int rem = imin(W, batch_b - b0 - W);
    const Mask mask = static_cast<Mask>((1u << rem) - 1u);
    auto load = [b0, mask](const S* p, int chunk) {
      return chunk == 0 ? X::load(p + b0) : X::maskload(mask, p + b0 + W);
    };
    columns_block<S, R, true>(v, c, len, l, st, load, acc);
    for (int r = 0; r < R; ++r) {
      S* o = out + static_cast<std::size_t>(row[r]) * out_stride + b0;
      X::store(o, acc[0][r]);
      X::maskstore(o + W, mask, acc[1][r]);
    }
  }
  if (b0 < batch_b) {  // one vector, masked when fewer than W runs are left
    const Mask mask = static_cast<Mask>((1u << (batch_b - b0)) - 1u);
    auto load = [b0, mask](const S* p, int) { return X::maskload(mask, p + b0); };
    columns_block<S, R, false>(v, c, len, l, st, load, acc);
    for (int r = 0; r < R; ++r) X::maskstore(out + static_cast<std::size_t>(row[r]) * out_stride + b0, mask, acc[0][r]);
  }
}

// out row i at out + i * out_stride (out_stride = batch_b unless the batch is done in chunks)
template <class S>
void spmm_columns_simd(const OperatorView<S>& op, const S* __restrict st, int batch_b, S* __restrict out,
                       std::size_t out_stride) {
  for (int s = 0; s < op.slices; ++s) {
    const int len = op.slice_len[s];
    const S* v = op.val + op.slice_ptr[s];
    const int* c = op.col + op.slice_ptr[s];
    const int lmax = imin(kSlice, op.n - s * kSlice);
    int l = 0;
    const int* row = op.row + s * kSlice;
    // 8 rows per block: 8 (16 with a pair of vectors) independent accumulation chains, enough to
    // hide the FMA latency (4 rows left the single-vector case latency-bound)
    for (; l + 8 <= lmax; l += 8) columns_rows<S, 8>(v, c, len, l, st, batch_b, out, out_stride, row + l);
    for (; l + 4 <= lmax; l += 4) columns_rows<S, 4>(v, c, len, l, st, batch_b, out, out_stride, row + l);
    for (; l < lmax; ++l) columns_rows<S, 1>(v, c, len, l, st, batch_b, out, out_stride, row + l);
  }
}

// rows kernel: 16 rows of a slice per vector (float) or two vectors (double), gathers
inline void spmm_rows_simd(const OperatorView<float>& op, const float* __restrict st, int batch_b,
                           float* __restrict out, std::size_t out_stride) {
  for (int b = 0; b < batch_b; ++b) {
    const float* xb = st + b;
    for (int s = 0; s < op.slices; ++s) {
      const int len = op.slice_len[s];
      const float* v = op.val + op.slice_ptr[s];
      const int* c = op.col + op.slice_ptr[s];
      // two 8-lane gathers: faster than one 16-lane gather on the Zen cores measured
      __m256 acc0 = _mm256_setzero_ps(), acc1 = _mm256_setzero_ps();
      for (int k = 0; k < len; ++k) {
        const __m256i i0 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(c + k * kSlice));
        const __m256i i1 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(c + k * kSlice + 8));
        const __m256 x0 = _mm256_i32gather_ps(xb, i0, 4);
        const __m256 x1 = _mm256_i32gather_ps(xb, i1, 4);
        acc0 = _mm256_fmadd_ps(_mm256_loadu_ps(v + k * kSlice), x0, acc0);
        acc1 = _mm256_fmadd_ps(_mm256_loadu_ps(v + k * kSlice + 8), x1, acc1);
      }
      const int lmax = imin(kSlice, op.n - s * kSlice);
      alignas(64) float tmp[kSlice];
      _mm256_store_ps(tmp, acc0);
      _mm256_store_ps(tmp + 8, acc1);
      for (int l = 0; l < lmax; ++l) out[static_cast<std::size_t>(op.row[s * kSlice + l]) * out_stride + b] = tmp[l];
    }
  }
}

inline void spmm_rows_simd(const OperatorView<double>& op, const double* __restrict st, int batch_b,
                           double* __restrict out, std::size_t out_stride) {
  for (int b = 0; b < batch_b; ++b) {
    const double* xb = st + b;
    for (int s = 0; s < op.slices; ++s) {
      const int len = op.slice_len[s];
      const double* v = op.val + op.slice_ptr[s];
      const int* c = op.col + op.slice_ptr[s];
      __m512d acc0 = _mm512_setzero_pd(), acc1 = _mm512_setzero_pd();
      for (int k = 0; k < len; ++k) {
        const __m512i idx = _mm512_loadu_si512(c + k * kSlice);
        const __m512d x0 = _mm512_i32gather_pd(_mm512_castsi512_si256(idx), xb, 8);
        const __m512d x1 = _mm512_i32gather_pd(_mm512_extracti64x4_epi64(idx, 1), xb, 8);
        acc0 = _mm512_fmadd_pd(_mm512_loadu_pd(v + k * kSlice), x0, acc0);
        acc1 = _mm512_fmadd_pd(_mm512_loadu_pd(v + k * kSlice + 8), x1, acc1);
      }
      const int lmax = imin(kSlice, op.n - s * kSlice);
      alignas(64) double tmp[kSlice];
      _mm512_store_pd(tmp, acc0);
      _mm512_store_pd(tmp + 8, acc1);
      for (int l = 0; l < lmax; ++l) out[static_cast<std::size_t>(op.row[s * kSlice + l]) * out_stride + b] = tmp[l];
    }
  }
}

// rows kernel with 16-bit column offsets: the x values of a slice step are loaded one by one
// (one 64-bit load holds four offsets) and assembled into vectors. At B = 1 on the Zen cores
// measured this beats the hardware gathers (scalar loads issue in parallel, gathers are
// microcoded); same products in the same order per (row, run) as the kernels above.
inline __m512d gather8(const double* xb, std::uint64_t w0, std::uint64_t w1) {
  return _mm512_set_pd(xb[w1 >> 48], xb[(w1 >> 32) & 0xffff], xb[(w1 >> 16) & 0xffff], xb[w1 & 0xffff],
                       xb[w0 >> 48], xb[(w0 >> 32) & 0xffff], xb[(w0 >> 16) & 0xffff], xb[w0 & 0xffff]);
}
inline __m256 gather8(const float* xb, std::uint64_t w0, std::uint64_t w1) {
  return _mm256_set_ps(xb[w1 >> 48], xb[(w1 >> 32) & 0xffff], xb[(w1 >> 16) & 0xffff], xb[w1 & 0xffff],
                       xb[w0 >> 48], xb[(w0 >> 32) & 0xffff], xb[(w0 >> 16) & 0xffff], xb[w0 & 0xffff]);
}
inline __m512d vload8(const double* p) { return _mm512_loadu_pd(p); }
inline __m256 vload8(const float* p) { return _mm256_loadu_ps(p); }
inline __m512d vmadd8(__m512d acc, __m512d a, __m512d b) { return _mm512_fmadd_pd(a, b, acc); }
inline __m256 vmadd8(__m256 acc, __m256 a, __m256 b) { return _mm256_fmadd_ps(a, b, acc); }
inline void vstore8(double* p, __m512d v) { _mm512_storeu_pd(p, v); }
inline void vstore8(float* p, __m256 v) { _mm256_storeu_ps(p, v); }

template <class S>
void spmm_rows_loads(const OperatorView<S>& op, const S* __restrict st, int batch_b, S* __restrict out,
                     std::size_t out_stride) {
  using V = decltype(vload8(static_cast<const S*>(nullptr)));
  for (int b = 0; b < batch_b; ++b) {
    const S* xb = st + b;
    for (int s = 0; s < op.slices; ++s) {
      const int len = op.slice_len[s];
      const S* v = op.val + op.slice_ptr[s];
      const std::uint16_t* c = op.col16 + op.slice_ptr[s];
      V acc0{}, acc1{};  // zero
      for (int k = 0; k < len; ++k) {
        std::uint64_t w[4];
        std::memcpy(w, c + k * kSlice, sizeof w);
        acc0 = vmadd8(acc0, vload8(v + k * kSlice), gather8(xb, w[0], w[1]));
        acc1 = vmadd8(acc1, vload8(v + k * kSlice + 8), gather8(xb, w[2], w[3]));
      }
      const int lmax = imin(kSlice, op.n - s * kSlice);
      alignas(64) S tmp[kSlice];
      vstore8(tmp, acc0);
      vstore8(tmp + 8, acc1);
      for (int l = 0; l < lmax; ++l) out[static_cast<std::size_t>(op.row[s * kSlice + l]) * out_stride + b] = tmp[l];
    }
  }
}

// the packed kernel for a few runs (from kColumnsMinB on; any number for a chunk of a chunked
// batch), the columns kernel for more, the rows kernel below kColumnsMinB
template <class S>
void product(const OperatorView<S>& op, const S* st, int lanes, bool chunked, S* out, std::size_t out_stride) {
  const int min_packed = chunked ? 1 : kColumnsMinB;
  if (lanes >= min_packed && lanes <= 4) return spmm_packed<S, 4>(op, st, lanes, out, out_stride);
  if constexpr (std::is_same_v<S, float>)
    if (lanes >= min_packed && lanes <= 8) return spmm_packed<S, 8>(op, st, lanes, out, out_stride);
  if (lanes >= kColumnsMinB) spmm_columns_simd(op, st, lanes, out, out_stride);
  else if (op.col16 != nullptr) spmm_rows_loads(op, st, lanes, out, out_stride);
  else spmm_rows_simd(op, st, lanes, out, out_stride);
}

}  // namespace

// chunks of one vector of runs: measured (reservoir_bench BM_Step, N = 400), worth it when the
// last chunk is a few runs (float B = 17 and 24: 1.24x and 1.14x), not when the runs fill whole
// vectors (B = 32: the pairs of vectors of one pass are 1.2x faster than two passes)
template <class S>
const KernelSet<S>& kernel_set() {
  static constexpr KernelSet<S> kSet{Simd<S>::kW, true, &product<S>, &readout_single<S>, &readout_batch<S>, &readout_shared<S>};
  return kSet;
}
template const KernelSet<float>& kernel_set<float>();
template const KernelSet<double>& kernel_set<double>();

}  // namespace rcnav::esn::kernels::avx512
