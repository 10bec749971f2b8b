// rcnav/exp/faulty_sensors.h — the test model of the faulty-sensor kind (Fig. 7 of the paper,
// faulty_sensors.cc), built on the localisation kind's reservoir and data (localisation.h).
//
// Faulty sensors, Setup 2 versus Setup 4 (see docs/experiments-localisation.md): every test
// model is expressed as one "substituted" reservoir R' with no external input whose outputs are
// [pose ; 17 sensors] and whose feedback matrix is [Wfb | Win]. A working sensor's channel is
// teacher-forced to its reading (so Win u(t) enters through the feedback path exactly as
// before); a broken sensor's channel runs free, i.e. takes the readout's own prediction of that
// sensor. For Setup 2 the readout's sensor rows are zero (the broken sensor reads 0); for
// Setup 4 they are the trained sensor predictions. Both run through the engine's mixed mode.
#pragma once

#include <atomic>
#include <cstdint>
#include <vector>

#include "rcnav/core/context.h"
#include "rcnav/esn/readout.h"
#include "rcnav/esn/reservoir.h"
#include "rcnav/esn/run.h"

namespace rcnav::exp::loc {

// R' of a localisation reservoir R (inputs 17, outputs P = pose outputs): no inputs, outputs
// P + 17, feedback [Wfb | Win] (its masked runs are tests: noise-free, run.h).
esn::Reservoir substituted_reservoir(const esn::Reservoir& r);

// The readout of R' equivalent to `trained` (trained on R with `trained_outputs` outputs:
// P for Setup 2, P + 17 for Setup 4, whose extra 17 targets are the sensors at the same step).
// Rows of outputs the trained readout does not have (the sensors for Setup 2) are zero.
esn::Readout substituted_readout(const esn::Readout& trained, int n, int pose_outputs, int trained_outputs);

// A test run of R' with the given broken sensors: teacher-forced pose and working sensors for
// `warmup` steps, then free pose (one_step: the pose stays teacher-forced, the one-step error),
// working sensors forced, broken sensors free throughout.
// yd: T x (P + 17) row-major desired [pose ; sensors]. Predictions of the scored steps
// (t = t_begin + warmup .. t_end - 1), (steps x (P + 17)) row-major, are written to `predictions`.
struct MaskedRun {
  const esn::Readout* readout = nullptr;
  std::vector<int> broken;  // sensor indices 0..16
  std::uint64_t run_id = 0;
  bool one_step = false;  // the pose teacher-forced in the scored steps too (else free)
  std::vector<double> predictions;  // output
};
// Runs, for each substituted reservoir k, all its masked runs in two batched runner calls.
void run_masked(ExecutionContext& ctx, const std::vector<const esn::Reservoir*>& substituted,
                std::vector<std::vector<MaskedRun>>& runs, const double* yd, int length, int t_begin, int t_end,
                int warmup, int pose_outputs, esn::Precision precision, const std::atomic<bool>* cancel);

// NMSE of Setup 4's predictions of its broken sensors against their true readings, averaged over
// the broken sensors: rows x stride row-major predicted and desired, the sensors in the columns
// after the first pose_outputs. Each sensor's NMSE is esn::nmse_of(mse, variance of the desired)
// over the rows; NaN when broken is empty.
double broken_sensor_nmse(const double* predicted, const double* desired, int rows, int stride, int pose_outputs,
                          const std::vector<int>& broken);

}  // namespace rcnav::exp::loc
