// engine/src/esn/kernels/avx512_readout.cc — the AVX-512 prediction sums yhat = Wout z.
//
// yhat(o, b) = sum over the stacked rows j (ascending) of w(j, o, b) * z(j, b), each term a
// multiply then an add in double (no FMA), as in portable.inc: the same bits for a run in any
// batch and in any set. Weight layouts: kernels.h (chunked_weight).
#include "avx512.h"

namespace rcnav::esn::kernels::avx512 {
namespace {

// outputs o0 .. o0 + G - 1 of runs b0 .. min(b0 + 8, nb) - 1 (chunk b0 / 8) in one pass over the
// stacked rows, each sum in its own register: one sum per pass is a chain of dependent adds,
// which made the pass latency-bound; the G chains overlap. SHARED: the runs share one readout, w
// in the one-run layout, each weight broadcast over the chunk; otherwise the chunked layout.
template <class S, int G, bool SHARED>
inline void readout_chunk(const S* z, const double* w, int rows, int outputs, int nb, int b0, int o0,
                          double* yhat) {
  const int m = imin(8, nb - b0);
  const double* wc = SHARED ? w + o0 : w + chunked_weight(rows, outputs, b0, 0, o0);
  const std::size_t wstep = static_cast<std::size_t>(outputs) * (SHARED ? 1 : 8);
  const __mmask8 mk = static_cast<__mmask8>((1u << m) - 1u);
  __m512d acc[G];
#pragma GCC unroll 8
  for (int g = 0; g < G; ++g) acc[g] = _mm512_setzero_pd();
  for (int j = 0; j < rows; ++j, wc += wstep) {
    const S* zj = z + static_cast<std::size_t>(j) * nb + b0;
    __m512d zv;
    if constexpr (std::is_same_v<S, float>) zv = _mm512_cvtps_pd(_mm256_maskz_loadu_ps(mk, zj));
    else zv = _mm512_maskz_loadu_pd(mk, zj);
#pragma GCC unroll 8
    for (int g = 0; g < G; ++g) {
      const __m512d wv = SHARED ? _mm512_set1_pd(wc[g]) : _mm512_loadu_pd(wc + g * 8);
      acc[g] = _mm512_add_pd(acc[g], _mm512_mul_pd(wv, zv));
    }
  }
#pragma GCC unroll 8
  for (int g = 0; g < G; ++g) _mm512_mask_storeu_pd(yhat + static_cast<std::size_t>(o0 + g) * nb + b0, mk, acc[g]);
}

}  // namespace

template <class S>
void readout_shared(const S* z, const double* w, int rows, int outputs, int nb, double* yhat) {
  for_each_readout_group(outputs, nb, [&]<int G>(int b0, int o0) {
    readout_chunk<S, G, true>(z, w, rows, outputs, nb, b0, o0, yhat);
  });
}

// all outputs of nb > 1 runs (chunked weights): per chunk of 8 runs, up to 8 outputs per pass
template <class S>
void readout_batch(const S* z, const double* w, int rows, int outputs, int nb, double* yhat) {
  for_each_readout_group(outputs, nb, [&]<int G>(int b0, int o0) {
    readout_chunk<S, G, false>(z, w, rows, outputs, nb, b0, o0, yhat);
  });
}

// one run, all outputs (<= 8) in one masked vector: w[j * outputs + o] is contiguous over o
template <class S>
void readout_single(const S* z, const double* w, int rows, int outputs, double* yhat) {
  const __mmask8 mk = static_cast<__mmask8>((1u << outputs) - 1u);
  __m512d acc = _mm512_setzero_pd();
  for (int j = 0; j < rows; ++j)
    acc = _mm512_add_pd(acc, _mm512_mul_pd(_mm512_maskz_loadu_pd(mk, w + static_cast<std::size_t>(j) * outputs),
                                           _mm512_set1_pd(static_cast<double>(z[j]))));
  _mm512_mask_storeu_pd(yhat, mk, acc);
}

template void readout_batch<float>(const float*, const double*, int, int, int, double*);
template void readout_batch<double>(const double*, const double*, int, int, int, double*);
template void readout_shared<float>(const float*, const double*, int, int, int, double*);
template void readout_shared<double>(const double*, const double*, int, int, int, double*);
template void readout_single<float>(const float*, const double*, int, int, double*);
template void readout_single<double>(const double*, const double*, int, int, double*);

}  // namespace rcnav::esn::kernels::avx512
