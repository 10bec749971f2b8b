// engine/src/esn/kernels/portable.inc — the portable kernel loops, included inside a set's
// namespace by portable.cc (baseline flags) and avx2.cc (AVX2 + FMA flags): plain C++ the
// compiler vectorises or not, one fused multiply-add per product (the fma builtins, a libm call
// where the target has no FMA instruction), so both units give the same bits. No #include here:
// the including unit brings kernels.h first.

inline float fused(float w, float x, float acc) { return __builtin_fmaf(w, x, acc); }
inline double fused(double w, double x, double acc) { return __builtin_fma(w, x, acc); }

// A = W S, columns kernel: for each row, acc[0..B) += w * S[col*B + 0..B), vectorised over the runs
template <class S>
void spmm_columns(const OperatorView<S>& op, const S* __restrict st, int batch_b, S* __restrict out,
                  std::size_t out_stride) {
  for (int s = 0; s < op.slices; ++s) {
    const int len = op.slice_len[s];
    const S* v = op.val + op.slice_ptr[s];
    const int* c = op.col + op.slice_ptr[s];
    const int lmax = imin(kSlice, op.n - s * kSlice);
    for (int l = 0; l < lmax; ++l) {
      S* __restrict acc = out + static_cast<std::size_t>(op.row[s * kSlice + l]) * out_stride;
      for (int b = 0; b < batch_b; ++b) acc[b] = S(0);
      for (int k = 0; k < len; ++k) {
        const S w = v[k * kSlice + l];
        const S* __restrict x = st + c[k * kSlice + l];
        for (int b = 0; b < batch_b; ++b) acc[b] = fused(w, x[b], acc[b]);
      }
    }
  }
}

// A = W S, rows kernel (small B): for each run and slice, acc[0..C) += w[.] * S[col[.]*B + b],
// vectorised over the C rows of a slice (gathers)
template <class S>
void spmm_rows(const OperatorView<S>& op, const S* __restrict st, int batch_b, S* __restrict out,
               std::size_t out_stride) {
  for (int b = 0; b < batch_b; ++b) {
    const S* __restrict xb = st + b;
    for (int s = 0; s < op.slices; ++s) {
      const int len = op.slice_len[s];
      const S* __restrict v = op.val + op.slice_ptr[s];
      const int* __restrict c = op.col + op.slice_ptr[s];
      S acc[kSlice];
      for (int l = 0; l < kSlice; ++l) acc[l] = S(0);
      for (int k = 0; k < len; ++k) {
        for (int l = 0; l < kSlice; ++l) acc[l] = fused(v[k * kSlice + l], xb[c[k * kSlice + l]], acc[l]);
      }
      const int lmax = imin(kSlice, op.n - s * kSlice);
      for (int l = 0; l < lmax; ++l) out[static_cast<std::size_t>(op.row[s * kSlice + l]) * out_stride + b] = acc[l];
    }
  }
}

// the columns kernel from kColumnsMinB runs on, the rows kernel below (never chunked)
template <class S>
void product(const OperatorView<S>& op, const S* st, int lanes, bool, S* out, std::size_t out_stride) {
  if (lanes >= kColumnsMinB) spmm_columns(op, st, lanes, out, out_stride);
  else spmm_rows(op, st, lanes, out, out_stride);
}

// outputs o0 .. o0 + G - 1 of runs b0 .. min(b0 + 8, nb) - 1 in one pass over the stacked rows,
// each sum in its own accumulator (one sum per pass is a chain of dependent adds; the G chains
// overlap). SHARED: the runs share one readout, w in the one-run layout (w[j * outputs + o], the
// weight the same for every run); otherwise w in the chunked layout (a weight per run).
template <class S, int G, bool SHARED>
void readout_chunk(const S* z, const double* w, int rows, int outputs, int nb, int b0, int o0, double* yhat) {
  const int m = imin(8, nb - b0);
  const double* wc = SHARED ? w + o0 : w + chunked_weight(rows, outputs, b0, 0, o0);
  const std::size_t wstep = static_cast<std::size_t>(outputs) * (SHARED ? 1 : 8);
  double acc[G][8] = {};
  for (int j = 0; j < rows; ++j, wc += wstep) {
    const S* __restrict zj = z + static_cast<std::size_t>(j) * nb + b0;
    for (int g = 0; g < G; ++g)
      for (int i = 0; i < m; ++i) acc[g][i] += (SHARED ? wc[g] : wc[g * 8 + i]) * static_cast<double>(zj[i]);
  }
  for (int g = 0; g < G; ++g)
    for (int i = 0; i < m; ++i) yhat[static_cast<std::size_t>(o0 + g) * nb + b0 + i] = acc[g][i];
}

template <class S>
void readout_batch(const S* z, const double* w, int rows, int outputs, int nb, double* yhat) {
  for_each_readout_group(outputs, nb, [&]<int G>(int b0, int o0) {
    readout_chunk<S, G, false>(z, w, rows, outputs, nb, b0, o0, yhat);
  });
}

template <class S>
void readout_shared(const S* z, const double* w, int rows, int outputs, int nb, double* yhat) {
  for_each_readout_group(outputs, nb, [&]<int G>(int b0, int o0) {
    readout_chunk<S, G, true>(z, w, rows, outputs, nb, b0, o0, yhat);
  });
}

template <class S>
void readout_single(const S* z, const double* w, int rows, int outputs, double* yhat) {
  for (int o = 0; o < outputs; ++o) {
    double acc = 0.0;
    for (int j = 0; j < rows; ++j) acc += w[static_cast<std::size_t>(j) * outputs + o] * static_cast<double>(z[j]);
    yhat[o] = acc;
  }
}

