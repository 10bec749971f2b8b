// engine/src/esn/run_step.cc — packing the weights into the sliced-ELL operator, and the step
// product over it (run_step.h).
#include "run_step.h"

#include <algorithm>
#include <cstring>
#include <utility>

namespace rcnav::esn {

using kernels::kCol16MaxStride;
using kernels::kSlice;

template <class S>
kernels::OperatorView<S> Operator<S>::view() const {
  kernels::OperatorView<S> v;
  v.n = n;
  v.slices = slices;
  v.slice_ptr = slice_ptr.data();
  v.slice_len = slice_len.data();
  v.val = val.data();
  v.col = col.data();
  v.col16 = col16.empty() ? nullptr : col16.data();
  v.row = row.data();
  return v;
}

template <class S>
void pack_operator(const Reservoir& res, int stride, bool with_col16, Operator<S>& op) {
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
  op.col.assign(op.slice_ptr[op.slices], one_row * stride);
  for (int s = 0; s < op.slices; ++s) {
    for (int l = 0; l < kSlice; ++l) {
      const auto& e = rows[op.row[s * kSlice + l]];
      for (std::size_t k = 0; k < e.size(); ++k) {
        const std::size_t at = op.slice_ptr[s] + k * kSlice + l;
        op.val[at] = static_cast<S>(e[k].second);
        op.col[at] = e[k].first * stride;
      }
    }
  }
  op.col16.clear();
  if (with_col16 && stride <= kCol16MaxStride && static_cast<long long>(one_row) * stride < 65536)
    op.col16.assign(op.col.begin(), op.col.end());
}

template <class S>
StepProduct<S>::StepProduct(const kernels::KernelSet<S>& set, const Reservoir& res, int batch)
    : set_(set), nb_(batch) {
  const ReservoirParams& p = res.params;
  rows_ = p.size + p.inputs + p.outputs + 1;
  const int w = set.chunk_lanes;
  if (w > 0 && nb_ > w && nb_ % w != 0 && nb_ % w <= w / 2) chunk_ = w;
  pack_operator(res, chunk_ > 0 ? chunk_ : nb_, set.col16, op_);
  view_ = op_.view();
  if (chunk_ > 0) scratch_.assign(static_cast<std::size_t>((nb_ + chunk_ - 1) / chunk_) * rows_ * chunk_, S(0));
}

template <class S>
void StepProduct<S>::apply(const S* __restrict st, S* __restrict out) {
  if (chunk_ == 0) return set_.product(view_, st, nb_, false, out, static_cast<std::size_t>(nb_));
  for (int b0 = 0, c = 0; b0 < nb_; b0 += chunk_, ++c) {
    const int width = std::min(chunk_, nb_ - b0);
    S* __restrict sc = scratch_.data() + static_cast<std::size_t>(c) * rows_ * chunk_;
    for (int j = 0; j < rows_; ++j)
      std::memcpy(sc + static_cast<std::size_t>(j) * chunk_, st + static_cast<std::size_t>(j) * nb_ + b0,
                  static_cast<std::size_t>(width) * sizeof(S));
    set_.product(view_, sc, width, true, out + b0, static_cast<std::size_t>(nb_));
  }
}

template struct Operator<float>;
template struct Operator<double>;
template void pack_operator(const Reservoir&, int, bool, Operator<float>&);
template void pack_operator(const Reservoir&, int, bool, Operator<double>&);
template class StepProduct<float>;
template class StepProduct<double>;

}  // namespace rcnav::esn
