// Batched reservoir runs (see run.h for the model, the layout and the modes).
//
// Per call and reservoir (one work item): the weights are packed into a sliced-ELL operator over
// the stacked column [x; u; y; 1] in the state precision, the readouts of the runs into one
// interleaved matrix, and the step buffers are allocated; then all runs advance step by step.
//
// Sliced ELL (SELL-C-sigma, C = kSlice rows, sigma = all rows): the rows, sorted by length, are
// grouped in slices of C; entry k of the row in lane l of slice s (unit row[s*C + l]) is stored
// at slice_ptr[s] + k*C + l, rows shorter than their slice are padded with weight 0 on the
// constant-1 row. Row i's entries are, in this order: Wres (ascending columns),
// the non-zeros of Win, of Wfb, then the bias. Both step kernels below accumulate exactly these
// products in exactly this order for every column, each as one fused multiply-add
// (acc = fma(w, s, acc)), so their results are bit-identical:
//   * columns kernel (B >= kColumnsMinB): for each row, acc[0..B) += w * S[col*B + 0..B);
//     vectorised over the B runs; with AVX-512 and B <= 4 (float: <= 8) the packed variant puts
//     the runs of several rows into one vector;
//   * rows kernel (small B): for each run b and slice, acc[0..C) += w[.] * S[col[.]*B + b];
//     vectorised over the C rows of a slice (gathers).
#include "rcnav/esn/run.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <type_traits>

#if defined(__AVX512F__)
#include <immintrin.h>
#endif

#include "rcnav/core/error.h"
#include "rcnav/core/rng.h"
#include "rcnav/esn/vmath.h"

namespace rcnav::esn {
namespace {

// buffers the kernels stream through start on a cache line: unaligned, every 64-byte vector
// load of a state row straddled two lines
template <class T>
using Aligned = std::vector<T, Eigen::aligned_allocator<T>>;

constexpr int kSlice = 16;        // rows per SELL slice
constexpr int kColumnsMinB = 3;   // columns kernel from this many runs per reservoir (measured)
constexpr int kCancelEvery = 64;  // steps between polls of the cancel flag
constexpr int kPackedSlack = 8;   // elements the step buffers hold past the stacked block (packed kernel)

// ---- validation --------------------------------------------------------------------------

std::string run_field(std::size_t k, std::size_t b, const char* name) {
  return index_field(index_field("runs", k), b) + "." + name;
}

int resolved_end(const RunSpec& r) { return r.t_end == -1 ? r.seq.length - 1 : r.t_end; }

void validate_run(const Reservoir& res, const RunSpec& r, const RunOptions& opt, std::size_t k,
                  std::size_t b) {
  const ReservoirParams& p = res.params;
  auto f = [&](const char* name) { return run_field(k, b, name); };
  if (r.seq.length < 2) throw Error(f("seq.length"), "a sequence needs at least 2 samples");
  if (r.t_end < -1) throw Error(f("t_end"), "must be -1 (whole sequence) or a step");
  const int t_end = resolved_end(r);
  if (r.t_begin < 0 || r.t_begin >= t_end)
    throw Error(f("t_begin"), "must satisfy 0 <= t_begin < t_end");
  if (t_end > r.seq.length - 1)
    throw Error(f("t_end"), "must be <= length - 1 (step t predicts y(t+1))");
  if (r.washout < 0) throw Error(f("washout"), "must be >= 0");
  if (r.washout_state != nullptr && (r.washout < 1 || r.washout > t_end - r.t_begin))
    throw Error(f("washout_state"), "needs 1 <= washout <= steps of the run");
  if (p.inputs > 0 && r.seq.u == nullptr) throw Error(f("seq.u"), "the reservoir has inputs but u is null");
  const bool emits = opt.sink && r.emit_features;
  bool needs_y = r.mode != RunMode::kFree || emits || r.y0 == nullptr;
  if (needs_y && r.seq.y == nullptr)
    throw Error(f("seq.y"), "desired outputs are required (teacher forcing, features or y0 == null)");
  if (r.mode == RunMode::kTeacherForced && r.y0 != nullptr)
    throw Error(f("y0"), "teacher-forced runs take y(t_begin) from the data; y0 must be null");
  if (r.mode == RunMode::kMixed && r.forced == nullptr) throw Error(f("forced"), "mixed runs need a mask");
  if (r.mode != RunMode::kMixed && r.forced != nullptr) throw Error(f("forced"), "only mixed runs take a mask");
  const bool needs_readout = r.mode != RunMode::kTeacherForced || r.predictions != nullptr ||
                             r.final_output != nullptr;
  if (needs_readout && r.readout == nullptr)
    throw Error(f("readout"), "free/mixed runs and predictions need a readout");
  if (r.readout != nullptr) {
    const Readout& ro = *r.readout;
    const int cols = ro.features.count(p.size, p.inputs, p.outputs);
    if (ro.w_out.rows() != p.outputs || ro.w_out.cols() != cols)
      throw Error(f("readout.w_out"), "has shape " + std::to_string(ro.w_out.rows()) + "x" +
                                          std::to_string(ro.w_out.cols()) + ", expected " +
                                          std::to_string(p.outputs) + "x" + std::to_string(cols));
    if (!ro.w_out.allFinite()) throw Error(f("readout.w_out"), "must be finite");
  }
}

void validate_batch(const std::vector<ReservoirRuns>& batch, const RunOptions& opt) {
  if (opt.block_rows < 1 || opt.block_rows > 65536)
    throw Error("options.block_rows", "must be in [1, 65536]");
  for (std::size_t k = 0; k < batch.size(); ++k) {
    const Reservoir* res = batch[k].reservoir;
    if (res == nullptr) throw Error(index_field("runs", k) + ".reservoir", "is null");
    const ReservoirParams& p = res->params;
    if (res->w_res.rows() != p.size || res->w_res.cols() != p.size || res->w_in.rows() != p.size ||
        res->w_in.cols() != p.inputs || res->w_fb.rows() != p.size ||
        res->w_fb.cols() != (p.feedback ? p.outputs : 0) || res->bias.size() != p.size)
      throw Error(index_field("runs", k) + ".reservoir", "weights do not match the parameters");
    const double stacked = static_cast<double>(p.size + p.inputs + p.outputs + 1);
    if (stacked * static_cast<double>(batch[k].runs.size()) > 2e9)
      throw Error(ErrorCode::kLimit, index_field("runs", k),
                  "(size + inputs + outputs + 1) x runs must stay below 2e9 (32-bit offsets)");
    if (opt.sink && opt.features.count(p.size, p.inputs, p.outputs) < 1)
      throw Error("options.features", "no feature block is switched on");
    for (std::size_t b = 0; b < batch[k].runs.size(); ++b) validate_run(*res, batch[k].runs[b], opt, k, b);
  }
}

// ---- packed operator -----------------------------------------------------------------------

template <class S>
struct Operator {
  int n = 0;            // units
  int slices = 0;
  std::vector<int> slice_ptr;  // slices + 1 offsets into val/col
  std::vector<int> slice_len;  // entries per row in the slice
  Aligned<S> val;
  Aligned<int> col;            // stacked row index times B (the column offset of the entry)
  std::vector<std::uint16_t> col16;  // col in 16 bits (small-B rows kernel), empty if it does not fit
  std::vector<int> row;        // slices * C: the unit held by lane l of slice s (row[s*C + l]), n.. = padding
};

template <class S>
void pack_operator(const Reservoir& res, int batch_b, Operator<S>& op) {
  const ReservoirParams& p = res.params;
  const int n = p.size, ni = p.inputs, no = p.feedback ? p.outputs : 0;
  const int one_row = n + p.inputs + p.outputs;  // the constant-1 row of the stacked column
  op.n = n;
  op.slices = (n + kSlice - 1) / kSlice;
  // row entries
  std::vector<std::vector<std::pair<int, double>>> rows(static_cast<std::size_t>(op.slices) * kSlice);
  for (int i = 0; i < n; ++i) {
    auto& e = rows[i];
    for (Eigen::SparseMatrix<double, Eigen::RowMajor, int>::InnerIterator it(res.w_res, i); it; ++it)
      e.emplace_back(it.col(), it.value());
    for (int c = 0; c < ni; ++c)
      if (res.w_in(i, c) != 0.0) e.emplace_back(n + c, res.w_in(i, c));
    for (int c = 0; c < no; ++c)
      if (res.w_fb(i, c) != 0.0) e.emplace_back(n + p.inputs + c, res.w_fb(i, c));
    if (res.bias[i] != 0.0) e.emplace_back(one_row, res.bias[i]);
  }
  // SELL-C-sigma with sigma = n: units sorted by entry count (longest first, ties by index), so
  // that the rows of a slice have about the same length and the padding nearly vanishes. A unit's
  // entries keep their order, so the sums are the same whichever slice and lane it lands in.
  op.row.resize(static_cast<std::size_t>(op.slices) * kSlice);
  for (int i = 0; i < op.slices * kSlice; ++i) op.row[i] = i;
  std::stable_sort(op.row.begin(), op.row.begin() + n,
                   [&](int a, int b) { return rows[a].size() > rows[b].size(); });
  op.slice_ptr.assign(op.slices + 1, 0);
  op.slice_len.assign(op.slices, 0);
  for (int s = 0; s < op.slices; ++s) {
    std::size_t len = 0;
    for (int l = 0; l < kSlice; ++l) len = std::max(len, rows[op.row[s * kSlice + l]].size());
    op.slice_len[s] = static_cast<int>(len);
    op.slice_ptr[s + 1] = op.slice_ptr[s] + static_cast<int>(len) * kSlice;
  }
  op.val.assign(op.slice_ptr[op.slices], S(0));
  op.col.assign(op.slice_ptr[op.slices], one_row * batch_b);
  for (int s = 0; s < op.slices; ++s) {
    for (int l = 0; l < kSlice; ++l) {
      const auto& e = rows[op.row[s * kSlice + l]];
      for (std::size_t k = 0; k < e.size(); ++k) {
        const std::size_t at = op.slice_ptr[s] + k * kSlice + l;
        op.val[at] = static_cast<S>(e[k].second);
        op.col[at] = e[k].first * batch_b;
      }
    }
  }
  op.col16.clear();
#if defined(__AVX512F__)  // only the AVX-512 rows kernel reads them
  if (batch_b < kColumnsMinB && static_cast<long long>(one_row) * batch_b < 65536)
    op.col16.assign(op.col.begin(), op.col.end());
#endif
}

// A = W S for B columns, columns kernel: out is n x B row-major
template <class S>
void spmm_columns(const Operator<S>& op, const S* __restrict st, int batch_b, S* __restrict out) {
  for (int s = 0; s < op.slices; ++s) {
    const int len = op.slice_len[s];
    const S* v = op.val.data() + op.slice_ptr[s];
    const int* c = op.col.data() + op.slice_ptr[s];
    const int lmax = std::min(kSlice, op.n - s * kSlice);
    for (int l = 0; l < lmax; ++l) {
      S* __restrict acc = out + static_cast<std::size_t>(op.row[s * kSlice + l]) * batch_b;
      for (int b = 0; b < batch_b; ++b) acc[b] = S(0);
      for (int k = 0; k < len; ++k) {
        const S w = v[k * kSlice + l];
        const S* __restrict x = st + c[k * kSlice + l];
        for (int b = 0; b < batch_b; ++b) acc[b] = std::fma(w, x[b], acc[b]);
      }
    }
  }
}

// A = W S for B columns, rows kernel (gathers over the rows of a slice)
template <class S>
void spmm_rows(const Operator<S>& op, const S* __restrict st, int batch_b, S* __restrict out) {
  for (int b = 0; b < batch_b; ++b) {
    const S* __restrict xb = st + b;
    for (int s = 0; s < op.slices; ++s) {
      const int len = op.slice_len[s];
      const S* __restrict v = op.val.data() + op.slice_ptr[s];
      const int* __restrict c = op.col.data() + op.slice_ptr[s];
      S acc[kSlice];
      for (int l = 0; l < kSlice; ++l) acc[l] = S(0);
      for (int k = 0; k < len; ++k) {
        for (int l = 0; l < kSlice; ++l) acc[l] = std::fma(v[k * kSlice + l], xb[c[k * kSlice + l]], acc[l]);
      }
      const int lmax = std::min(kSlice, op.n - s * kSlice);
      for (int l = 0; l < lmax; ++l) out[static_cast<std::size_t>(op.row[s * kSlice + l]) * batch_b + b] = acc[l];
    }
  }
}

#if defined(__AVX512F__)
// AVX-512 versions of the two kernels: the same products added in the same order per
// (row, run) as the portable loops above, each with one fused multiply-add (std::fma there),
// hence the same bits.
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
    const int rem = std::min(W, batch_b - b0 - W);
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
void spmm_columns_simd(const Operator<S>& op, const S* __restrict st, int batch_b, S* __restrict out,
                       std::size_t out_stride) {
  for (int s = 0; s < op.slices; ++s) {
    const int len = op.slice_len[s];
    const S* v = op.val.data() + op.slice_ptr[s];
    const int* c = op.col.data() + op.slice_ptr[s];
    const int lmax = std::min(kSlice, op.n - s * kSlice);
    int l = 0;
    const int* row = op.row.data() + s * kSlice;
    // 8 rows per block: 8 (16 with a pair of vectors) independent accumulation chains, enough to
    // hide the FMA latency (4 rows left the single-vector case latency-bound)
    for (; l + 8 <= lmax; l += 8) columns_rows<S, 8>(v, c, len, l, st, batch_b, out, out_stride, row + l);
    for (; l + 4 <= lmax; l += 4) columns_rows<S, 4>(v, c, len, l, st, batch_b, out, out_stride, row + l);
    for (; l < lmax; ++l) columns_rows<S, 1>(v, c, len, l, st, batch_b, out, out_stride, row + l);
  }
}

// rows kernel: 16 rows of a slice per vector (float) or two vectors (double), gathers
inline void spmm_rows_simd(const Operator<float>& op, const float* __restrict st, int batch_b,
                           float* __restrict out) {
  for (int b = 0; b < batch_b; ++b) {
    const float* xb = st + b;
    for (int s = 0; s < op.slices; ++s) {
      const int len = op.slice_len[s];
      const float* v = op.val.data() + op.slice_ptr[s];
      const int* c = op.col.data() + op.slice_ptr[s];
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
      const int lmax = std::min(kSlice, op.n - s * kSlice);
      alignas(64) float tmp[kSlice];
      _mm256_store_ps(tmp, acc0);
      _mm256_store_ps(tmp + 8, acc1);
      for (int l = 0; l < lmax; ++l) out[static_cast<std::size_t>(op.row[s * kSlice + l]) * batch_b + b] = tmp[l];
    }
  }
}

inline void spmm_rows_simd(const Operator<double>& op, const double* __restrict st, int batch_b,
                           double* __restrict out) {
  for (int b = 0; b < batch_b; ++b) {
    const double* xb = st + b;
    for (int s = 0; s < op.slices; ++s) {
      const int len = op.slice_len[s];
      const double* v = op.val.data() + op.slice_ptr[s];
      const int* c = op.col.data() + op.slice_ptr[s];
      __m512d acc0 = _mm512_setzero_pd(), acc1 = _mm512_setzero_pd();
      for (int k = 0; k < len; ++k) {
        const __m512i idx = _mm512_loadu_si512(c + k * kSlice);
        const __m512d x0 = _mm512_i32gather_pd(_mm512_castsi512_si256(idx), xb, 8);
        const __m512d x1 = _mm512_i32gather_pd(_mm512_extracti64x4_epi64(idx, 1), xb, 8);
        acc0 = _mm512_fmadd_pd(_mm512_loadu_pd(v + k * kSlice), x0, acc0);
        acc1 = _mm512_fmadd_pd(_mm512_loadu_pd(v + k * kSlice + 8), x1, acc1);
      }
      const int lmax = std::min(kSlice, op.n - s * kSlice);
      alignas(64) double tmp[kSlice];
      _mm512_store_pd(tmp, acc0);
      _mm512_store_pd(tmp + 8, acc1);
      for (int l = 0; l < lmax; ++l) out[static_cast<std::size_t>(op.row[s * kSlice + l]) * batch_b + b] = tmp[l];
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
void spmm_rows_loads(const Operator<S>& op, const S* __restrict st, int batch_b, S* __restrict out) {
  using V = decltype(vload8(static_cast<const S*>(nullptr)));
  for (int b = 0; b < batch_b; ++b) {
    const S* xb = st + b;
    for (int s = 0; s < op.slices; ++s) {
      const int len = op.slice_len[s];
      const S* v = op.val.data() + op.slice_ptr[s];
      const std::uint16_t* c = op.col16.data() + op.slice_ptr[s];
      V acc0{}, acc1{};  // zero
      for (int k = 0; k < len; ++k) {
        std::uint64_t w[4];
        std::memcpy(w, c + k * kSlice, sizeof w);
        acc0 = vmadd8(acc0, vload8(v + k * kSlice), gather8(xb, w[0], w[1]));
        acc1 = vmadd8(acc1, vload8(v + k * kSlice + 8), gather8(xb, w[2], w[3]));
      }
      const int lmax = std::min(kSlice, op.n - s * kSlice);
      alignas(64) S tmp[kSlice];
      vstore8(tmp, acc0);
      vstore8(tmp + 8, acc1);
      for (int l = 0; l < lmax; ++l) out[static_cast<std::size_t>(op.row[s * kSlice + l]) * batch_b + b] = tmp[l];
    }
  }
}
// Packed columns kernel for a few runs (B <= L, L = 4 or 8 lanes per row; B >= 3 for a whole
// batch, any B for the last chunk of a chunked one, see StepProduct): the runs of
// R = W / L rows share one vector, L lanes per row (the lanes past B read the next entries of the
// state, which the step buffers pad, and are never stored). A slice step k loads the 16 weights
// once and spreads each over its row's lanes with a permute, so one FMA does R products instead
// of one: at B = 3 the plain columns kernel used 3 lanes of 16. Same products in the same order
// per (row, run) as the other kernels.
template <class S, int L>
struct Packed;
template <>
struct Packed<float, 4> {  // 4 rows per vector
  static void store(float* out, const float* lanes, __mmask8 m) {
    _mm_mask_storeu_ps(out, m, _mm_load_ps(lanes));
  }
  static __m512 gather(const float* st, const int* c) {
    __m512 v = _mm512_castps128_ps512(_mm_loadu_ps(st + c[0]));
    v = _mm512_insertf32x4(v, _mm_loadu_ps(st + c[1]), 1);
    v = _mm512_insertf32x4(v, _mm_loadu_ps(st + c[2]), 2);
    return _mm512_insertf32x4(v, _mm_loadu_ps(st + c[3]), 3);
  }
};
template <>
struct Packed<float, 8> {  // 2 rows per vector
  static void store(float* out, const float* lanes, __mmask8 m) {
    _mm256_mask_storeu_ps(out, m, _mm256_load_ps(lanes));
  }
  static __m512 gather(const float* st, const int* c) {
    return _mm512_insertf32x8(_mm512_castps256_ps512(_mm256_loadu_ps(st + c[0])), _mm256_loadu_ps(st + c[1]), 1);
  }
};
template <>
struct Packed<double, 4> {  // 2 rows per vector
  static void store(double* out, const double* lanes, __mmask8 m) {
    _mm256_mask_storeu_pd(out, m, _mm256_load_pd(lanes));
  }
  static __m512d gather(const double* st, const int* c) {
    return _mm512_insertf64x4(_mm512_castpd256_pd512(_mm256_loadu_pd(st + c[0])), _mm256_loadu_pd(st + c[1]), 1);
  }
};

template <class S, int L>
void spmm_packed(const Operator<S>& op, const S* __restrict st, int batch_b, S* __restrict out,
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
    const S* v = op.val.data() + op.slice_ptr[s];
    const int* c = op.col.data() + op.slice_ptr[s];
    V acc[Q];
#pragma GCC unroll 8
    for (int q = 0; q < Q; ++q) acc[q] = X::zero();
    for (int k = 0; k < len; ++k) {
      const S* wk = v + k * kSlice;
      const int* ck = c + k * kSlice;
#pragma GCC unroll 8
      for (int q = 0; q < Q; ++q) {
        const V wsrc = X::load(wk + (q * R / W) * W);
        V w;
        if constexpr (std::is_same_v<S, float>) w = _mm512_permutexvar_ps(perm[q], wsrc);
        else w = _mm512_permutexvar_pd(perm[q], wsrc);
        acc[q] = X::madd(acc[q], w, Packed<S, L>::gather(st, ck + q * R));
      }
    }
    alignas(64) S tmp[Q * W];
#pragma GCC unroll 8
    for (int q = 0; q < Q; ++q) X::store(tmp + q * W, acc[q]);
    const int lmax = std::min(kSlice, op.n - s * kSlice);
    const int* row = op.row.data() + s * kSlice;
    for (int l = 0; l < lmax; ++l)
      Packed<S, L>::store(out + static_cast<std::size_t>(row[l]) * out_stride, tmp + l * L, mask);
  }
}
#endif

// The product A = W S of one step, for a batch of nb runs. Dispatch: the columns kernel from
// kColumnsMinB runs on (packed for a few runs), the rows kernel below. With AVX-512 and more runs
// than one vector holds and a few left over (nb = q W + r, 0 < r <= W/2), the runs go in chunks
// of W: each step copies chunk c of the state into its own rows x W block and runs one pass over
// the operator per chunk, so that the last r runs go to the packed kernel instead of a masked
// vector that would be mostly empty. Same products in the same order per (row, run) as every
// other path.
template <class S>
struct StepProduct {
  Operator<S> op;  // col premultiplied by the state stride: nb, or W when chunked
  int nb = 0;
  int rows = 0;       // stacked rows
  int chunk = 0;      // lanes per chunk; 0 = one pass over the rows x nb state
  Aligned<S> scratch;  // chunks x rows x chunk

  StepProduct(const Reservoir& res, int batch) : nb(batch) {
    const ReservoirParams& p = res.params;
    rows = p.size + p.inputs + p.outputs + 1;
#if defined(__AVX512F__)
    constexpr int W = Simd<S>::kW;
    // measured (reservoir_bench BM_Step, N = 400): worth it when the last chunk is a few runs
    // (float B = 17 and 24: 1.24x and 1.14x), not when the runs fill whole vectors (B = 32:
    // the pairs of vectors of one pass are 1.2x faster than two passes)
    if (nb > W && nb % W != 0 && nb % W <= W / 2) chunk = W;
#endif
    pack_operator(res, chunk > 0 ? chunk : nb, op);
    if (chunk > 0) scratch.assign(static_cast<std::size_t>((nb + chunk - 1) / chunk) * rows * chunk, S(0));
  }

  // st: rows x nb (row-major), out: n x nb
  void apply(const S* __restrict st, S* __restrict out) {
#if defined(__AVX512F__)
    if (chunk > 0) {
      for (int b0 = 0, c = 0; b0 < nb; b0 += chunk, ++c) {
        const int width = std::min(chunk, nb - b0);
        S* __restrict sc = scratch.data() + static_cast<std::size_t>(c) * rows * chunk;
        for (int j = 0; j < rows; ++j)
          std::memcpy(sc + static_cast<std::size_t>(j) * chunk, st + static_cast<std::size_t>(j) * nb + b0,
                      static_cast<std::size_t>(width) * sizeof(S));
        kernel(sc, width, out + b0, static_cast<std::size_t>(nb));
      }
      return;
    }
    kernel(st, nb, out, static_cast<std::size_t>(nb));
#else
    if (nb >= kColumnsMinB) spmm_columns(op, st, nb, out);
    else spmm_rows(op, st, nb, out);
#endif
  }

#if defined(__AVX512F__)
  // `lanes` runs of a state whose rows are op's column stride apart; out rows out_stride apart
  void kernel(const S* __restrict st, int lanes, S* __restrict out, std::size_t out_stride) const {
    // the last chunk of a chunked batch goes to the packed kernel however few runs it has
    const int min_packed = chunk > 0 ? 1 : kColumnsMinB;
    if (lanes >= min_packed && lanes <= 4) return spmm_packed<S, 4>(op, st, lanes, out, out_stride);
    if constexpr (std::is_same_v<S, float>)
      if (lanes >= min_packed && lanes <= 8) return spmm_packed<S, 8>(op, st, lanes, out, out_stride);
    if (lanes >= kColumnsMinB) spmm_columns_simd(op, st, lanes, out, out_stride);
    else if (!op.col16.empty()) spmm_rows_loads(op, st, lanes, out);
    else spmm_rows_simd(op, st, lanes, out);
  }
#endif
};

// ---- readout predictions ------------------------------------------------------------------
// yhat(o, b) = sum over the stacked rows j (ascending) of w(j, o, b) * z(j, b), each term a
// multiply then an add in double, whatever the batch size (same bits for a run in any batch).
// z is the stacked state (rows x nb); for one run w[j * outputs + o] is Wout(o, j), for more
// the layout is chunked_weight's.

// Layout of the readout weights for nb > 1 runs: chunks of 8 runs, then stacked rows, then
// outputs, then the 8 runs of the chunk: w[((c * rows + j) * outputs + o) * 8 + i] is
// Wout of run 8c + i at (o, j), zero for the padding runs of the last chunk. A chunk's pass over
// the rows thus reads its weights in one stream.
inline std::size_t chunked_weight(int rows, int outputs, int b, int j, int o) {
  return ((static_cast<std::size_t>(b / 8) * rows + j) * outputs + o) * 8 + b % 8;
}

// outputs o0 .. o0 + G - 1 of runs b0 .. min(b0 + 8, nb) - 1 (chunk b0 / 8) in one pass over the
// stacked rows, each sum in its own register: one sum per pass is a chain of dependent adds,
// which made the pass latency-bound; the G chains overlap
template <class S, int G>
inline void readout_chunk(const S* z, const double* w, int rows, int outputs, int nb, int b0, int o0,
                          double* yhat) {
  const int m = std::min(8, nb - b0);
  const double* wc = w + chunked_weight(rows, outputs, b0, 0, o0);
  const std::size_t wstep = static_cast<std::size_t>(outputs) * 8;
#if defined(__AVX512F__)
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
    for (int g = 0; g < G; ++g) acc[g] = _mm512_add_pd(acc[g], _mm512_mul_pd(_mm512_loadu_pd(wc + g * 8), zv));
  }
#pragma GCC unroll 8
  for (int g = 0; g < G; ++g) _mm512_mask_storeu_pd(yhat + static_cast<std::size_t>(o0 + g) * nb + b0, mk, acc[g]);
#else
  double acc[G][8] = {};
  for (int j = 0; j < rows; ++j, wc += wstep) {
    const S* __restrict zj = z + static_cast<std::size_t>(j) * nb + b0;
    for (int g = 0; g < G; ++g)
      for (int i = 0; i < m; ++i) acc[g][i] += wc[g * 8 + i] * static_cast<double>(zj[i]);
  }
  for (int g = 0; g < G; ++g)
    for (int i = 0; i < m; ++i) yhat[static_cast<std::size_t>(o0 + g) * nb + b0 + i] = acc[g][i];
#endif
}

// all outputs of nb > 1 runs (chunked weights): per chunk of 8 runs, up to 8 outputs per pass
template <class S>
void readout_batch(const S* z, const double* w, int rows, int outputs, int nb, double* yhat) {
  for (int b0 = 0; b0 < nb; b0 += 8)
    for (int o0 = 0; o0 < outputs; o0 += 8) {
      switch (std::min(8, outputs - o0)) {
        case 1: readout_chunk<S, 1>(z, w, rows, outputs, nb, b0, o0, yhat); break;
        case 2: readout_chunk<S, 2>(z, w, rows, outputs, nb, b0, o0, yhat); break;
        case 3: readout_chunk<S, 3>(z, w, rows, outputs, nb, b0, o0, yhat); break;
        case 4: readout_chunk<S, 4>(z, w, rows, outputs, nb, b0, o0, yhat); break;
        case 5: readout_chunk<S, 5>(z, w, rows, outputs, nb, b0, o0, yhat); break;
        case 6: readout_chunk<S, 6>(z, w, rows, outputs, nb, b0, o0, yhat); break;
        case 7: readout_chunk<S, 7>(z, w, rows, outputs, nb, b0, o0, yhat); break;
        default: readout_chunk<S, 8>(z, w, rows, outputs, nb, b0, o0, yhat); break;
      }
    }
}

// one run (nb = 1), up to 8 outputs at once: w[j * outputs + o] is contiguous over o
template <class S>
inline void readout_single(const S* z, const double* w, int rows, int outputs, double* yhat) {
#if defined(__AVX512F__)
  const __mmask8 mk = static_cast<__mmask8>((1u << outputs) - 1u);
  __m512d acc = _mm512_setzero_pd();
  for (int j = 0; j < rows; ++j)
    acc = _mm512_add_pd(acc, _mm512_mul_pd(_mm512_maskz_loadu_pd(mk, w + static_cast<std::size_t>(j) * outputs),
                                           _mm512_set1_pd(static_cast<double>(z[j]))));
  _mm512_mask_storeu_pd(yhat, mk, acc);
#else
  for (int o = 0; o < outputs; ++o) {
    double acc = 0.0;
    for (int j = 0; j < rows; ++j) acc += w[static_cast<std::size_t>(j) * outputs + o] * static_cast<double>(z[j]);
    yhat[o] = acc;
  }
#endif
}

// ---- one reservoir's runs ------------------------------------------------------------------

struct RunState {
  int steps = 0;                 // t_end - t_begin
  bool noise = false;
  bool emit = false;
  bool readout = false;
};

template <class S>
void run_one(const Reservoir& res, const std::vector<RunSpec>& runs, const RunOptions& opt,
             int reservoir_index) {
  const ReservoirParams& p = res.params;
  const int n = p.size, ni = p.inputs, no = p.outputs;
  const int nb = static_cast<int>(runs.size());
  if (nb == 0) return;
  const int rows = n + ni + no + 1;  // stacked column
  const int u_row = n, y_row = n + ni, one_row = n + ni + no;
  const double leak = p.leak_rate;
  const bool tanh_act = p.activation == Activation::kTanh;

  StepProduct<S> product(res, nb);

  // per-run setup
  std::vector<RunState> rs(nb);
  int max_steps = 0;
  bool any_readout = false;
  const int fcols = opt.features.count(n, ni, no);
  for (int b = 0; b < nb; ++b) {
    const RunSpec& r = runs[b];
    RunState& st = rs[b];
    st.steps = resolved_end(r) - r.t_begin;
    max_steps = std::max(max_steps, st.steps);
    st.noise = p.state_noise > 0.0 && (r.mode == RunMode::kTeacherForced || p.noise_in_free_run);
    st.emit = opt.sink && r.emit_features && r.washout < st.steps;
    st.readout = r.readout != nullptr;
    any_readout = any_readout || st.readout;
  }
  std::vector<int> feature_rows;
  if (opt.features.state) for (int j = 0; j < n; ++j) feature_rows.push_back(j);
  if (opt.features.input) for (int j = 0; j < ni; ++j) feature_rows.push_back(u_row + j);
  if (opt.features.output) for (int j = 0; j < no; ++j) feature_rows.push_back(y_row + j);
  if (opt.features.bias) feature_rows.push_back(one_row);
  // all blocks on and one run: a feature row is the stacked column itself (one memcpy)
  bool feature_copy = nb == 1 && fcols == rows;
  for (int c = 0; feature_copy && c < fcols; ++c) feature_copy = feature_rows[c] == c;

  // readouts: Wout_b(o, feature column of stacked row j) at ro[j * no + o] for one run with up
  // to 8 outputs (readout_single), at chunked_weight(rows, no, b, j, o) otherwise (readout_batch)
  const bool single_readout = nb == 1 && no <= 8;
  std::vector<double> ro;
  if (any_readout) {
    const int padded = single_readout ? 1 : (nb + 7) / 8 * 8;
    ro.assign(static_cast<std::size_t>(rows) * no * padded, 0.0);
    for (int b = 0; b < nb; ++b) {
      if (!rs[b].readout) continue;
      const Readout& rd = *runs[b].readout;
      int fc = 0;
      auto put = [&](int stacked_row) {
        for (int o = 0; o < no; ++o)
          ro[single_readout ? static_cast<std::size_t>(stacked_row) * no + o : chunked_weight(rows, no, b, stacked_row, o)] =
              rd.w_out(o, fc);
        ++fc;
      };
      if (rd.features.state) for (int j = 0; j < n; ++j) put(j);
      if (rd.features.input) for (int j = 0; j < ni; ++j) put(u_row + j);
      if (rd.features.output) for (int j = 0; j < no; ++j) put(y_row + j);
      if (rd.features.bias) put(one_row);
    }
  }

  // buffers
  const std::size_t block = static_cast<std::size_t>(rows) * nb;
  Aligned<S> cur(block + kPackedSlack, S(0)), next(block + kPackedSlack, S(0));
  const std::size_t nx = static_cast<std::size_t>(n) * nb;  // the x rows of a stacked block
  Aligned<S> pre(nx);                                    // pre-activations W s
  std::vector<double> yhat(static_cast<std::size_t>(no) * nb, 0.0);
  std::vector<S> noise;
  bool any_noise = false;
  for (const RunState& st : rs) any_noise = any_noise || st.noise;
  if (any_noise) noise.resize(n);
  const bool noise_inside = p.state_noise_at == NoiseAt::kActivation;
  std::vector<std::vector<S>> fbuf(nb);
  std::vector<std::vector<double>> tbuf(nb);
  std::vector<int> fcount(nb, 0), fstart(nb, 0);
  for (int b = 0; b < nb; ++b) {
    if (!rs[b].emit) continue;
    const int cap = std::min(opt.block_rows, rs[b].steps - runs[b].washout);
    fbuf[b].resize(static_cast<std::size_t>(cap) * fcols);
    tbuf[b].resize(static_cast<std::size_t>(cap) * no);
  }
  auto flush = [&](int b) {
    if (fcount[b] == 0) return;
    FeatureBlock fb;
    fb.reservoir = reservoir_index;
    fb.run = b;
    fb.run_id = runs[b].run_id;
    fb.t_begin = fstart[b];
    fb.rows = fcount[b];
    fb.cols = fcols;
    fb.stride = fcols;
    if constexpr (std::is_same_v<S, double>) {
      fb.precision = Precision::kDouble;
      fb.features_f64 = fbuf[b].data();
    } else {
      fb.precision = Precision::kFloat;
      fb.features_f32 = fbuf[b].data();
    }
    fb.targets = tbuf[b].data();
    opt.sink(fb);
    fcount[b] = 0;
  };

  // initial stacked columns [x(t_begin); u(t_begin); y(t_begin); 1]
  for (int b = 0; b < nb; ++b) {
    const RunSpec& r = runs[b];
    const int t = r.t_begin;
    if (r.x0 != nullptr)
      for (int j = 0; j < n; ++j) cur[static_cast<std::size_t>(j) * nb + b] = static_cast<S>(r.x0[j]);
    for (int j = 0; j < ni; ++j)
      cur[static_cast<std::size_t>(u_row + j) * nb + b] = static_cast<S>(r.seq.u[static_cast<std::size_t>(t) * ni + j]);
    for (int o = 0; o < no; ++o) {
      const bool forced = r.mode == RunMode::kTeacherForced ||
                          (r.mode == RunMode::kMixed && r.forced[o] != 0) || r.y0 == nullptr;
      const double v = forced ? r.seq.y[static_cast<std::size_t>(t) * no + o] : r.y0[o];
      cur[static_cast<std::size_t>(y_row + o) * nb + b] = static_cast<S>(v);
    }
    cur[static_cast<std::size_t>(one_row) * nb + b] = S(1);
  }

  for (int s = 0; s < max_steps; ++s) {
    if (opt.cancel != nullptr && s % kCancelEvery == 0 && opt.cancel->load(std::memory_order_relaxed))
      throw Error(ErrorCode::kCancelled, "", "the run was cancelled");
    // 1. pre-activations of x(t+1) for all runs, into next's x rows
    product.apply(cur.data(), pre.data());
    // 2. state noise, per run keyed by (seed, run_id, t): into the pre-activations (inside f) or,
    // after step 3, into the new states
    S* __restrict xn = next.data();
    const S* __restrict xc = cur.data();
    auto add_noise = [&](S* __restrict dst) {
      for (int b = 0; b < nb; ++b) {
        if (!rs[b].noise || s >= rs[b].steps) continue;
        const int t = runs[b].t_begin + s;
        vmath::normal(make_key(p.seed, kStreamStateNoise, runs[b].run_id, static_cast<std::uint64_t>(t)),
                      noise.data(), static_cast<std::size_t>(n));
        const S sigma = static_cast<S>(p.state_noise);
        for (int j = 0; j < n; ++j) dst[static_cast<std::size_t>(j) * nb + b] += sigma * noise[j];
      }
    };
    if (any_noise && noise_inside) add_noise(pre.data());
    // 3. activation, leak
    if (tanh_act) vmath::tanh(pre.data(), xn, nx);
    else std::memcpy(xn, pre.data(), nx * sizeof(S));
    if (leak != 1.0) {
      const S a = static_cast<S>(leak), ca = static_cast<S>(1.0 - leak);
      for (std::size_t i = 0; i < nx; ++i) xn[i] = ca * xc[i] + a * xn[i];
    }
    if (any_noise && !noise_inside) add_noise(xn);
    // 4. next = z(t) = [x(t+1); u(t); y(t); 1]
    std::memcpy(next.data() + nx, cur.data() + nx, (block - nx) * sizeof(S));
    // 5. predictions yhat(t+1) = Wout_b z(t)
    // (per run: y_o = sum over the stacked rows j in ascending order of w(o, j) z(j), whatever B;
    // up to 8 sums of (output, chunk of 8 runs) per pass keep their sums in registers across j)
    if (any_readout && single_readout) {
      readout_single(next.data(), ro.data(), rows, no, yhat.data());
    } else if (any_readout) {
      readout_batch(next.data(), ro.data(), rows, no, nb, yhat.data());
    }
    // 6. per-run outputs, then the next step's u(t+1), y(t+1)
    for (int b = 0; b < nb; ++b) {
      const RunSpec& r = runs[b];
      const RunState& st = rs[b];
      if (s >= st.steps) continue;
      const int t = r.t_begin + s;
      const bool last = s == st.steps - 1;
      auto z = [&](int j) { return next[static_cast<std::size_t>(j) * nb + b]; };
      if (r.states != nullptr) {
        double* out = r.states + static_cast<std::size_t>(s) * n;
        for (int j = 0; j < n; ++j) out[j] = static_cast<double>(z(j));
      }
      if (r.washout_state != nullptr && s == r.washout - 1)
        for (int j = 0; j < n; ++j) r.washout_state[j] = static_cast<double>(z(j));
      if (r.predictions != nullptr)
        for (int o = 0; o < no; ++o) r.predictions[static_cast<std::size_t>(s) * no + o] = yhat[o * nb + b];
      if (st.emit && s >= r.washout) {
        if (fcount[b] == 0) fstart[b] = t;
        S* frow = fbuf[b].data() + static_cast<std::size_t>(fcount[b]) * fcols;
        if (feature_copy) std::memcpy(frow, next.data(), static_cast<std::size_t>(fcols) * sizeof(S));
        else for (int c = 0; c < fcols; ++c) frow[c] = z(feature_rows[c]);
        double* trow = tbuf[b].data() + static_cast<std::size_t>(fcount[b]) * no;
        for (int o = 0; o < no; ++o) trow[o] = r.seq.y[static_cast<std::size_t>(t + 1) * no + o];
        ++fcount[b];
        if (fcount[b] * static_cast<std::size_t>(fcols) == fbuf[b].size() || last) flush(b);
      }
      if (last) {
        if (r.final_state != nullptr)
          for (int j = 0; j < n; ++j) r.final_state[j] = static_cast<double>(z(j));
        if (r.final_output != nullptr)
          for (int o = 0; o < no; ++o) r.final_output[o] = yhat[o * nb + b];
        // park the finished column at zero so it stays finite while the others run on
        for (int j = 0; j < rows; ++j) next[static_cast<std::size_t>(j) * nb + b] = S(0);
        continue;
      }
      for (int j = 0; j < ni; ++j)
        next[static_cast<std::size_t>(u_row + j) * nb + b] =
            static_cast<S>(r.seq.u[static_cast<std::size_t>(t + 1) * ni + j]);
      for (int o = 0; o < no; ++o) {
        const bool forced = r.mode == RunMode::kTeacherForced || (r.mode == RunMode::kMixed && r.forced[o] != 0);
        const double v = forced ? r.seq.y[static_cast<std::size_t>(t + 1) * no + o] : yhat[o * nb + b];
        next[static_cast<std::size_t>(y_row + o) * nb + b] = static_cast<S>(v);
      }
    }
    cur.swap(next);
  }
}

}  // namespace

void run_batch(const std::vector<ReservoirRuns>& batch, const RunOptions& options,
               ExecutionContext& ctx) {
  validate_batch(batch, options);
  ctx.parallel_for(batch.size(), [&](std::size_t k) {
    const Reservoir& res = *batch[k].reservoir;
    if (options.precision == Precision::kFloat)
      run_one<float>(res, batch[k].runs, options, static_cast<int>(k));
    else
      run_one<double>(res, batch[k].runs, options, static_cast<int>(k));
  });
}

void run_reservoir(const Reservoir& reservoir, const std::vector<RunSpec>& runs,
                   const RunOptions& options, ExecutionContext& ctx) {
  std::vector<ReservoirRuns> batch(1);
  batch[0].reservoir = &reservoir;
  batch[0].runs = runs;
  run_batch(batch, options, ctx);
}

}  // namespace rcnav::esn
