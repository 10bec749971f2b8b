// engine/src/esn/kernels/avx512.h — what the units of the AVX-512 kernel set share (internal):
// the vector traits, the packed columns kernel (avx512_packed.cc) and the prediction sums
// (avx512_readout.cc); avx512_step.cc has the other step kernels and the set's table. Included only by the
// avx512_*.cc units, which are compiled with AVX-512 F, DQ and VL (engine/CMakeLists.txt).
#pragma once

#include <immintrin.h>

#include <type_traits>

#include "kernels.h"

namespace rcnav::esn::kernels::avx512 {

template <class S>
struct Simd;
template <>
struct Simd<float> {
  using V = __m512;
  static constexpr int kW = 16;
  static V zero() { return _mm512_setzero_ps(); }
  static V set1(float a) { return _mm512_set1_ps(a); }
  static V load(const float* p) { return _mm512_loadu_ps(p); }
  static V maskload(__mmask16 m, const float* p) { return _mm512_maskz_loadu_ps(m, p); }
  static void store(float* p, V v) { _mm512_storeu_ps(p, v); }
  static void maskstore(float* p, __mmask16 m, V v) { _mm512_mask_storeu_ps(p, m, v); }
  static V madd(V acc, V a, V b) { return _mm512_fmadd_ps(a, b, acc); }
};
template <>
struct Simd<double> {
  using V = __m512d;
  static constexpr int kW = 8;
  static V zero() { return _mm512_setzero_pd(); }
  static V set1(double a) { return _mm512_set1_pd(a); }
  static V load(const double* p) { return _mm512_loadu_pd(p); }
  static V maskload(__mmask8 m, const double* p) { return _mm512_maskz_loadu_pd(m, p); }
  static void store(double* p, V v) { _mm512_storeu_pd(p, v); }
  static void maskstore(double* p, __mmask8 m, V v) { _mm512_mask_storeu_pd(p, m, v); }
  static V madd(V acc, V a, V b) { return _mm512_fmadd_pd(a, b, acc); }
};

// Packed columns kernel for a few runs, L = 4 or 8 lanes per row, batch_b <= L runs
// (avx512_packed.cc; instantiated for <float, 4>, <float, 8>, <double, 4>)
template <class S, int L>
void spmm_packed(const OperatorView<S>& op, const S* __restrict st, int batch_b, S* __restrict out,
                 std::size_t out_stride);

// the prediction sums (KernelSet::readout_single / readout_batch; avx512_readout.cc)
template <class S>
void readout_single(const S* z, const double* w, int rows, int outputs, double* yhat);
template <class S>
void readout_batch(const S* z, const double* w, int rows, int outputs, int nb, double* yhat);
template <class S>
void readout_shared(const S* z, const double* w, int rows, int outputs, int nb, double* yhat);

}  // namespace rcnav::esn::kernels::avx512
