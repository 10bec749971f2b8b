// engine/src/esn/kernels/avx512_packed.cc — the AVX-512 packed columns kernel for a few runs.
//
// B <= L runs (L = 4 or 8 lanes per row; B >= 3 for a whole batch, any B for the last chunk of a
// chunked one, see StepProduct in run_step.h): the runs of R = W / L rows share one vector, L
// lanes per row (the lanes past B read the next entries of the state, which the step buffers pad
// by kPackedSlack, and are never stored). A slice step k loads the 16 weights once and spreads
// each over its row's lanes with a permute, so one FMA does R products instead of one: at B = 3
// the plain columns kernel used 3 lanes of 16. Same products in the same order per (row, run) as
// the other kernels (kernels.h).
#include <cstring>

#include "avx512.h"

namespace rcnav::esn::kernels::avx512 {
namespace {

template <class S, int L>
struct Packed;
template <>
struct Packed<float, 4> {  // 4 rows per vector
  static void store(float* out, const float* lanes, __mmask8 m) {
    _mm_mask_storeu_ps(out, m, _mm_load_ps(lanes));
  }
  template <class C>
  static __m512 gather(const float* st, C c) {
    __m512 v = _mm512_castps128_ps512(_mm_loadu_ps(st + c(0)));
    v = _mm512_insertf32x4(v, _mm_loadu_ps(st + c(1)), 1);
    v = _mm512_insertf32x4(v, _mm_loadu_ps(st + c(2)), 2);
    return _mm512_insertf32x4(v, _mm_loadu_ps(st + c(3)), 3);
  }
};
template <>
struct Packed<float, 8> {  // 2 rows per vector
  static void store(float* out, const float* lanes, __mmask8 m) {
    _mm256_mask_storeu_ps(out, m, _mm256_load_ps(lanes));
  }
  template <class C>
  static __m512 gather(const float* st, C c) {
    return _mm512_insertf32x8(_mm512_castps256_ps512(_mm256_loadu_ps(st + c(0))), _mm256_loadu_ps(st + c(1)), 1);
  }
};
template <>
struct Packed<double, 4> {  // 2 rows per vector
  static void store(double* out, const double* lanes, __mmask8 m) {
    _mm256_mask_storeu_pd(out, m, _mm256_load_pd(lanes));
  }
  template <class C>
  static __m512d gather(const double* st, C c) {
    return _mm512_insertf64x4(_mm512_castpd256_pd512(_mm256_loadu_pd(st + c(0))), _mm256_loadu_pd(st + c(1)), 1);
  }
};

}  // namespace

// one slice's len steps into acc: the 16 weights of a step (one or two vectors) are spread over
// their rows' lanes; the offsets come from col, or from col16 four to a 64-bit load (the loads,
// not the shuffles, bound this loop: fewer of them is faster)
template <class S, int L, bool kCol16>
inline void slice_steps(const S* __restrict v, const int* __restrict c, const std::uint16_t* __restrict c16, int len,
                        const S* __restrict st, const __m512i* perm, typename Simd<S>::V* acc) {
  using X = Simd<S>;
  using V = typename X::V;
  constexpr int W = X::kW, R = W / L, Q = kSlice / R, NV = kSlice / W;
  for (int k = 0; k < len; ++k) {
    V wv[NV];
#pragma GCC unroll 2
    for (int i = 0; i < NV; ++i) wv[i] = X::load(v + k * kSlice + i * W);
    std::uint64_t w16[kSlice / 4];
    const int* ck = nullptr;
    if constexpr (kCol16) std::memcpy(w16, c16 + k * kSlice, sizeof w16);
    else ck = c + k * kSlice;
#pragma GCC unroll 8
    for (int q = 0; q < Q; ++q) {
      auto off = [&](int r) -> std::size_t {
        const int i = q * R + r;
        if constexpr (kCol16) return (w16[i >> 2] >> (16 * (i & 3))) & 0xffffu;
        else return static_cast<std::size_t>(ck[i]);
      };
      V w;
      if constexpr (std::is_same_v<S, float>) w = _mm512_permutexvar_ps(perm[q], wv[q * R / W]);
      else w = _mm512_permutexvar_pd(perm[q], wv[q * R / W]);
      acc[q] = X::madd(acc[q], w, Packed<S, L>::gather(st, off));
    }
  }
}

template <class S, int L>
void spmm_packed(const OperatorView<S>& op, const S* __restrict st, int batch_b, S* __restrict out,
                 std::size_t out_stride) {
  using X = Simd<S>;
  using V = typename X::V;
  constexpr int W = X::kW, R = W / L, Q = kSlice / R;  // rows per vector, vectors per slice
  // perm[q]: lane j of vector q takes weight q*R + j/L of the slice step (within its 8 or 16)
  // (32-bit lane indices for float, 64-bit for double: one 64-byte vector each)
  using Index = std::conditional_t<std::is_same_v<S, float>, std::int32_t, std::int64_t>;
  alignas(64) Index perm_lanes[Q][W];
  for (int q = 0; q < Q; ++q)
    for (int j = 0; j < W; ++j) perm_lanes[q][j] = (q * R + j / L) % W;
  __m512i perm[Q];
#pragma GCC unroll 8
  for (int q = 0; q < Q; ++q) perm[q] = _mm512_load_si512(perm_lanes[q]);
  const __mmask8 mask = static_cast<__mmask8>((1u << batch_b) - 1u);
  for (int s = 0; s < op.slices; ++s) {
    const int len = op.slice_len[s];
    const S* v = op.val + op.slice_ptr[s];
    V acc[Q];
#pragma GCC unroll 8
    for (int q = 0; q < Q; ++q) acc[q] = X::zero();
    if (op.col16 != nullptr) slice_steps<S, L, true>(v, nullptr, op.col16 + op.slice_ptr[s], len, st, perm, acc);
    else slice_steps<S, L, false>(v, op.col + op.slice_ptr[s], nullptr, len, st, perm, acc);
    alignas(64) S tmp[Q * W];
#pragma GCC unroll 8
    for (int q = 0; q < Q; ++q) X::store(tmp + q * W, acc[q]);
    const int lmax = imin(kSlice, op.n - s * kSlice);
    const int* row = op.row + s * kSlice;
    for (int l = 0; l < lmax; ++l)
      Packed<S, L>::store(out + static_cast<std::size_t>(row[l]) * out_stride, tmp + l * L, mask);
  }
}

template void spmm_packed<float, 4>(const OperatorView<float>&, const float*, int, float*, std::size_t);
template void spmm_packed<float, 8>(const OperatorView<float>&, const float*, int, float*, std::size_t);
template void spmm_packed<double, 4>(const OperatorView<double>&, const double*, int, double*, std::size_t);

}  // namespace rcnav::esn::kernels::avx512
