// engine/src/esn/kernels/avx2.cc — the AVX2 kernel set, compiled with AVX2 + FMA and without
// AVX-512 (engine/CMakeLists.txt). x86-64 only.
//
// Columns kernel (B >= kColumnsMinB), written with intrinsics: for each block of rows of a slice,
// acc[0..B) += w * S[col*B + 0..B) with the accumulators in registers, 4 rows x 2 vectors of runs
// or 8 rows x 1 vector (8 independent chains hide the FMA latency; 16 ymm registers hold 8
// accumulators, the broadcast weight and the loads), the last vector of runs masked. The loop the
// compiler made of the portable columns loop kept the sums in memory (a load and a store per
// product): 6 GFLOP/s at N = 800, B = 32 (reservoir_bench BM_Step; docs/PERFORMANCE.md).
// The batched prediction sums are written with intrinsics too (readout_sums_avx2). The rows
// kernel (B < kColumnsMinB) and the one-run prediction sums are the portable loops of portable.inc
// compiled with these flags (hand-written AVX2 rows kernels were measured no faster: Zen 3's
// gathers and scalar loads bound them). Same products in the same order per (row, run),
// each one fused multiply-add from 0, as the portable loops: the same bits (kernels.h).
#include <immintrin.h>

#include <type_traits>

#include "kernels.h"

namespace rcnav::esn::kernels::avx2 {
#include "portable.inc"

namespace {

template <class S>
struct Simd;
template <>
struct Simd<float> {
  using V = __m256;
  using M = __m256i;
  static constexpr int kW = 8;
  static V zero() { return _mm256_setzero_ps(); }
  static V set1(float a) { return _mm256_set1_ps(a); }
  static V load(const float* p) { return _mm256_loadu_ps(p); }
  static V maskload(M m, const float* p) { return _mm256_maskload_ps(p, m); }
  static void store(float* p, V v) { _mm256_storeu_ps(p, v); }
  static void maskstore(float* p, M m, V v) { _mm256_maskstore_ps(p, m, v); }
  static V madd(V acc, V a, V b) { return _mm256_fmadd_ps(a, b, acc); }
  // lanes 0 .. n-1 on (0 <= n <= 8)
  static M mask(int n) { return _mm256_cmpgt_epi32(_mm256_set1_epi32(n), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7)); }
};
template <>
struct Simd<double> {
  using V = __m256d;
  using M = __m256i;
  static constexpr int kW = 4;
  static V zero() { return _mm256_setzero_pd(); }
  static V set1(double a) { return _mm256_set1_pd(a); }
  static V load(const double* p) { return _mm256_loadu_pd(p); }
  static V maskload(M m, const double* p) { return _mm256_maskload_pd(p, m); }
  static void store(double* p, V v) { _mm256_storeu_pd(p, v); }
  static void maskstore(double* p, M m, V v) { _mm256_maskstore_pd(p, m, v); }
  static V madd(V acc, V a, V b) { return _mm256_fmadd_pd(a, b, acc); }
  static M mask(int n) { return _mm256_cmpgt_epi64(_mm256_set1_epi64x(n), _mm256_setr_epi64x(0, 1, 2, 3)); }
};

// R rows of one slice (lanes l .. l+R-1) times NV vectors of runs starting at run b0; the last
// vector loads and stores only the lanes of `tail` (all lanes when it is full). Accumulators are
// named variables: an array of vectors may be kept on the stack (see avx512_step.cc).
template <class S, int R, int NV, bool FULL>
inline void columns_block(const S* __restrict v, const int* __restrict c, int len, int l, const S* __restrict st,
                          int b0, typename Simd<S>::M tail, S* __restrict out, std::size_t out_stride,
                          const int* __restrict row) {
  static_assert((NV == 1 && (R == 1 || R == 4 || R == 8)) || (NV == 2 && (R == 1 || R == 4)));
  using X = Simd<S>;
  using V = typename X::V;
  constexpr int W = X::kW;
  V a0 = X::zero(), a1 = X::zero(), a2 = X::zero(), a3 = X::zero();
  V a4 = X::zero(), a5 = X::zero(), a6 = X::zero(), a7 = X::zero();
  // vector j of the runs from the state row at p (j = NV - 1 is the tail)
  auto load = [&](const S* p, int j) {
    const S* q = p + b0 + j * W;
    return (j == NV - 1 && !FULL) ? X::maskload(tail, q) : X::load(q);
  };
  for (int k = 0; k < len; ++k) {
    const S* w = v + k * kSlice + l;
    const int* ck = c + k * kSlice + l;
    if constexpr (NV == 2) {
      const V w0 = X::set1(w[0]);
      a0 = X::madd(a0, w0, load(st + ck[0], 0));
      a1 = X::madd(a1, w0, load(st + ck[0], 1));
      if constexpr (R == 4) {
        const V w1 = X::set1(w[1]);
        a2 = X::madd(a2, w1, load(st + ck[1], 0));
        a3 = X::madd(a3, w1, load(st + ck[1], 1));
        const V w2 = X::set1(w[2]);
        a4 = X::madd(a4, w2, load(st + ck[2], 0));
        a5 = X::madd(a5, w2, load(st + ck[2], 1));
        const V w3 = X::set1(w[3]);
        a6 = X::madd(a6, w3, load(st + ck[3], 0));
        a7 = X::madd(a7, w3, load(st + ck[3], 1));
      }
    } else {
      a0 = X::madd(a0, X::set1(w[0]), load(st + ck[0], 0));
      if constexpr (R >= 4) {
        a1 = X::madd(a1, X::set1(w[1]), load(st + ck[1], 0));
        a2 = X::madd(a2, X::set1(w[2]), load(st + ck[2], 0));
        a3 = X::madd(a3, X::set1(w[3]), load(st + ck[3], 0));
      }
      if constexpr (R == 8) {
        a4 = X::madd(a4, X::set1(w[4]), load(st + ck[4], 0));
        a5 = X::madd(a5, X::set1(w[5]), load(st + ck[5], 0));
        a6 = X::madd(a6, X::set1(w[6]), load(st + ck[6], 0));
        a7 = X::madd(a7, X::set1(w[7]), load(st + ck[7], 0));
      }
    }
  }
  // the sums of row r, vector j
  auto put = [&](int r, int j, V a) {
    S* o = out + static_cast<std::size_t>(row[r]) * out_stride + b0 + j * W;
    if (j == NV - 1 && !FULL) X::maskstore(o, tail, a);
    else X::store(o, a);
  };
  if constexpr (NV == 2) {
    put(0, 0, a0), put(0, 1, a1);
    if constexpr (R == 4) put(1, 0, a2), put(1, 1, a3), put(2, 0, a4), put(2, 1, a5), put(3, 0, a6), put(3, 1, a7);
  } else {
    put(0, 0, a0);
    if constexpr (R >= 4) put(1, 0, a1), put(2, 0, a2), put(3, 0, a3);
    if constexpr (R == 8) put(4, 0, a4), put(5, 0, a5), put(6, 0, a6), put(7, 0, a7);
  }
}

// R-row blocks over the lanes of one slice: 8 (one vector) or 4 (two vectors), then single rows
template <class S, int NV, bool FULL>
inline void columns_lanes(const S* __restrict v, const int* __restrict c, int len, int lmax, const S* __restrict st,
                          int b0, typename Simd<S>::M tail, S* __restrict out, std::size_t out_stride,
                          const int* __restrict row) {
  int l = 0;
  if constexpr (NV == 1)
    for (; l + 8 <= lmax; l += 8) columns_block<S, 8, 1, FULL>(v, c, len, l, st, b0, tail, out, out_stride, row + l);
  for (; l + 4 <= lmax; l += 4) columns_block<S, 4, NV, FULL>(v, c, len, l, st, b0, tail, out, out_stride, row + l);
  for (; l < lmax; ++l) columns_block<S, 1, NV, FULL>(v, c, len, l, st, b0, tail, out, out_stride, row + l);
}

// out row i at out + i * out_stride
template <class S>
void spmm_columns_avx2(const OperatorView<S>& op, const S* __restrict st, int batch_b, S* __restrict out,
                       std::size_t out_stride) {
  using X = Simd<S>;
  constexpr int W = X::kW;
  for (int s = 0; s < op.slices; ++s) {
    const int len = op.slice_len[s];
    const S* v = op.val + op.slice_ptr[s];
    const int* c = op.col + op.slice_ptr[s];
    const int lmax = imin(kSlice, op.n - s * kSlice);
    const int* row = op.row + s * kSlice;
    int b0 = 0;
    // pairs of vectors while more than one vector of runs is left (the second one masked at the end)
    for (; batch_b - b0 > W; b0 += 2 * W) {
      const int rem = imin(W, batch_b - b0 - W);
      if (rem == W) columns_lanes<S, 2, true>(v, c, len, lmax, st, b0, X::mask(W), out, out_stride, row);
      else columns_lanes<S, 2, false>(v, c, len, lmax, st, b0, X::mask(rem), out, out_stride, row);
    }
    if (b0 < batch_b) {  // one vector, masked when fewer than W runs are left
      const int rem = batch_b - b0;
      if (rem == W) columns_lanes<S, 1, true>(v, c, len, lmax, st, b0, X::mask(W), out, out_stride, row);
      else columns_lanes<S, 1, false>(v, c, len, lmax, st, b0, X::mask(rem), out, out_stride, row);
    }
  }
}

// Prediction sums of nb > 1 runs: outputs o0 .. o0 + G - 1 (G <= 4) of runs b0 .. min(b0 + 8, nb) - 1
// in one pass over the stacked rows, the 8 runs as two vectors of 4 doubles, so the G x 2 sums sit
// in registers (the portable loop compiled here kept them in memory: 27 % of the faulty-sensor
// experiment). Each term a multiply then an add in double, rows ascending: the same bits as
// portable.inc (kernels.h). The last chunk's missing runs are masked on load and store.
// SHARED: the runs share one readout, w in the one-run layout (w[j * outputs + o]), each weight
// broadcast over the 8 runs — a step reads the weights once instead of once per run; otherwise w
// is in the chunked layout (a weight per run).
template <class S, int G, bool SHARED>
inline void readout_chunk4(const S* z, const double* w, int rows, int outputs, int nb, int b0, int o0, double* yhat) {
  const int m = imin(8, nb - b0);
  const double* wc = SHARED ? w + o0 : w + chunked_weight(rows, outputs, b0, 0, o0);
  const std::size_t wstep = static_cast<std::size_t>(outputs) * (SHARED ? 1 : 8);
  const __m256i lo_mask = Simd<double>::mask(imin(4, m)), hi_mask = Simd<double>::mask(imin(4, m - 4 < 0 ? 0 : m - 4));
  __m256d l0 = _mm256_setzero_pd(), h0 = l0, l1 = l0, h1 = l0, l2 = l0, h2 = l0, l3 = l0, h3 = l0;
  // the weights of output o0 + g for the low and the high 4 runs
  auto wlo = [&](int g) { return SHARED ? _mm256_set1_pd(wc[g]) : _mm256_loadu_pd(wc + 8 * g); };
  auto whi = [&](int g) { return SHARED ? _mm256_set1_pd(wc[g]) : _mm256_loadu_pd(wc + 8 * g + 4); };
  for (int j = 0; j < rows; ++j, wc += wstep) {
    const S* zj = z + static_cast<std::size_t>(j) * nb + b0;
    __m256d zl, zh;
    if constexpr (std::is_same_v<S, float>) {
      const __m256 zf = m == 8 ? _mm256_loadu_ps(zj) : _mm256_maskload_ps(zj, Simd<float>::mask(m));
      zl = _mm256_cvtps_pd(_mm256_castps256_ps128(zf));
      zh = _mm256_cvtps_pd(_mm256_extractf128_ps(zf, 1));
    } else if (m == 8) {
      zl = _mm256_loadu_pd(zj), zh = _mm256_loadu_pd(zj + 4);
    } else {
      zl = _mm256_maskload_pd(zj, lo_mask), zh = _mm256_maskload_pd(zj + 4, hi_mask);
    }
    l0 = _mm256_add_pd(l0, _mm256_mul_pd(wlo(0), zl));
    h0 = _mm256_add_pd(h0, _mm256_mul_pd(whi(0), zh));
    if constexpr (G >= 2) {
      l1 = _mm256_add_pd(l1, _mm256_mul_pd(wlo(1), zl));
      h1 = _mm256_add_pd(h1, _mm256_mul_pd(whi(1), zh));
    }
    if constexpr (G >= 3) {
      l2 = _mm256_add_pd(l2, _mm256_mul_pd(wlo(2), zl));
      h2 = _mm256_add_pd(h2, _mm256_mul_pd(whi(2), zh));
    }
    if constexpr (G >= 4) {
      l3 = _mm256_add_pd(l3, _mm256_mul_pd(wlo(3), zl));
      h3 = _mm256_add_pd(h3, _mm256_mul_pd(whi(3), zh));
    }
  }
  auto put = [&](int g, __m256d lo, __m256d hi) {
    double* y = yhat + static_cast<std::size_t>(o0 + g) * nb + b0;
    if (m == 8) {
      _mm256_storeu_pd(y, lo), _mm256_storeu_pd(y + 4, hi);
    } else {
      _mm256_maskstore_pd(y, lo_mask, lo), _mm256_maskstore_pd(y + 4, hi_mask, hi);
    }
  };
  put(0, l0, h0);
  if constexpr (G >= 2) put(1, l1, h1);
  if constexpr (G >= 3) put(2, l2, h2);
  if constexpr (G >= 4) put(3, l3, h3);
}

template <class S, bool SHARED>
void readout_sums_avx2(const S* z, const double* w, int rows, int outputs, int nb, double* yhat) {
  for (int b0 = 0; b0 < nb; b0 += 8)
    for (int o0 = 0; o0 < outputs; o0 += 4) {
      switch (imin(4, outputs - o0)) {
        case 1: readout_chunk4<S, 1, SHARED>(z, w, rows, outputs, nb, b0, o0, yhat); break;
        case 2: readout_chunk4<S, 2, SHARED>(z, w, rows, outputs, nb, b0, o0, yhat); break;
        case 3: readout_chunk4<S, 3, SHARED>(z, w, rows, outputs, nb, b0, o0, yhat); break;
        default: readout_chunk4<S, 4, SHARED>(z, w, rows, outputs, nb, b0, o0, yhat); break;
      }
    }
}

// the columns kernel above from kColumnsMinB runs on, the portable rows loop below
template <class S>
void product_avx2(const OperatorView<S>& op, const S* st, int lanes, bool, S* out, std::size_t out_stride) {
  if (lanes >= kColumnsMinB) spmm_columns_avx2(op, st, lanes, out, out_stride);
  else spmm_rows(op, st, lanes, out, out_stride);
}

}  // namespace

template <class S>
const KernelSet<S>& kernel_set() {
  static constexpr KernelSet<S> kSet{0, false, &product_avx2<S>, &readout_single<S>, &readout_sums_avx2<S, false>,
                                     &readout_sums_avx2<S, true>};
  return kSet;
}
template const KernelSet<float>& kernel_set<float>();
template const KernelSet<double>& kernel_set<double>();
}  // namespace rcnav::esn::kernels::avx2
