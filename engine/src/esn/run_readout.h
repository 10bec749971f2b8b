// engine/src/esn/run_readout.h — the readouts of one reservoir's runs, laid out for the
// prediction sums of the kernel sets (internal to the runner).
//
// Every run of a batch may have its own readout (24 free runs with 24 readouts are one batch).
// They are packed once per call into one matrix in the layout of kernels/kernels.h: for one run
// with up to 8 outputs Wout(o, feature column of stacked row j) at w[j * outputs + o]
// (readout_single; also for several runs that all share one Readout, readout_shared), otherwise at
// chunked_weight(rows, outputs, b, j, o) (readout_batch); the
// stacked rows a readout's feature blocks do not use, and the runs without a readout, have zero
// weights. Predictions are summed in double over the stacked rows in ascending order.
#pragma once

#include <vector>

#include "kernels/kernels.h"
#include "rcnav/esn/run.h"

namespace rcnav::esn {

class ReadoutWeights {
 public:
  ReadoutWeights(const std::vector<RunSpec>& runs, const ReservoirParams& p);

  bool any() const { return any_; }  // some run has a readout

  // yhat[o * nb + b] = Wout_b z_b for all runs, z the stacked state after the update (rows x nb)
  template <class S>
  void predict(const kernels::KernelSet<S>& set, const S* z, double* yhat) const {
    if (!any_) return;
    if (single_) set.readout_single(z, w_.data(), rows_, outputs_, yhat);
    else if (shared_) set.readout_shared(z, w_.data(), rows_, outputs_, nb_, yhat);
    else set.readout_batch(z, w_.data(), rows_, outputs_, nb_, yhat);
  }

 private:
  bool any_ = false;
  bool single_ = false;  // one run with <= 8 outputs
  bool shared_ = false;  // nb > 1 runs, all with the same readout: one copy in the one-run layout
  int rows_ = 0, outputs_ = 0, nb_ = 0;
  std::vector<double> w_;
};

}  // namespace rcnav::esn
