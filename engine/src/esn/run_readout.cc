// engine/src/esn/run_readout.cc — packing the runs' readouts for the prediction sums (run_readout.h).
#include "run_readout.h"

#include <algorithm>

namespace rcnav::esn {

ReadoutWeights::ReadoutWeights(const std::vector<RunSpec>& runs, const ReservoirParams& p) {
  const int n = p.size, ni = p.inputs, no = p.outputs;
  const int u_row = n, y_row = n + ni, one_row = n + ni + no;
  nb_ = static_cast<int>(runs.size());
  rows_ = n + ni + no + 1;
  outputs_ = no;
  for (const RunSpec& r : runs) any_ = any_ || r.readout != nullptr;
  single_ = nb_ == 1 && no <= 8;
  shared_ = nb_ > 1 && runs[0].readout != nullptr &&
            std::all_of(runs.begin(), runs.end(), [&](const RunSpec& r) { return r.readout == runs[0].readout; });
  if (!any_) return;
  const bool one_copy = single_ || shared_;
  const int padded = one_copy ? 1 : (nb_ + 7) / 8 * 8;
  w_.assign(static_cast<std::size_t>(rows_) * no * padded, 0.0);
  for (int b = 0; b < (shared_ ? 1 : nb_); ++b) {
    if (runs[b].readout == nullptr) continue;
    const Readout& rd = *runs[b].readout;
    int fc = 0;
    auto put = [&](int stacked_row) {
      for (int o = 0; o < no; ++o)
        w_[one_copy ? static_cast<std::size_t>(stacked_row) * no + o
                    : kernels::chunked_weight(rows_, no, b, stacked_row, o)] = rd.w_out(o, fc);
      ++fc;
    };
    if (rd.features.state) for (int j = 0; j < n; ++j) put(j);
    if (rd.features.input) for (int j = 0; j < ni; ++j) put(u_row + j);
    if (rd.features.output) for (int j = 0; j < no; ++j) put(y_row + j);
    if (rd.features.bias) put(one_row);
  }
}

}  // namespace rcnav::esn
