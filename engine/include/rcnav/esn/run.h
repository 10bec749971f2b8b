// rcnav/esn/run.h — batched reservoir runs: harvesting, free run, mixed runs, continuation.
//
// One call runs a batch: K reservoirs (same inputs/outputs, any sizes and seeds) x B_k runs of
// reservoir k. All runs of one reservoir advance together, one time step at a time, through ONE
// step kernel (teacher forcing, free run, mixed runs and B = 1 all use it); reservoirs are work
// items of the ExecutionContext (one reservoir per item, BLAS single-threaded).
//
// Memory layout (state precision S = float or double, RunOptions::precision):
//
//   stacked column of run b:   s = [ x (N) ; u (inputs) ; y (outputs) ; 1 ]      (N + I + O + 1)
//   batch state of reservoir k: S_k, (N + I + O + 1) x B row-major: entry j of run b at j*B + b
//
// so unit j of run b is at j*B + b. Wres, Win, Wfb and the bias are packed once per call into one
// sparse operator W = [Wres | Win | Wfb | bias] over the stacked column (converted to S), and a
// step is one sparse-times-dense product A = W S (all B runs at once; for small B the kernel
// vectorises over rows instead), followed by x(t+1) = (1-a) x(t) + a f(A) + noise. The stacked
// column after the update, [x(t+1); u(t); y(t); 1], is exactly the feature vector z(t) of
// readout.h. Every column is computed with the same operations in the same order whatever B is,
// so a run's numbers do not depend on what else is in its batch, nor on the thread count.
//
// A run (one column) covers steps t = t_begin .. t_end-1 of its sequence (T samples): step t
// reads x(t), u(t), y(t), writes x(t+1) and the prediction yhat(t+1) = Wout z(t). Then
//   teacher-forced: y(t+1) := y_d(t+1)
//   free:           y(t+1) := yhat(t+1)
//   mixed:          y(t+1)[c] := forced[c] ? y_d(t+1)[c] : yhat(t+1)[c]
// Initial values at t_begin: x(t_begin) = x0 (zero when x0 is null); y(t_begin) = y_d(t_begin) in
// teacher-forced mode and for forced channels, otherwise y0 when given, else y_d(t_begin).
//
// Continuing from a saved state (the paper dreams from step 2400): run t = 0..2400 teacher-forced
// with final_state set -> x(2400). Then a second run with t_begin = 2400, x0 = that state, mode
// free. Its first step uses x(2400) and y(2400) = y_d(2400) (y0 null: what teacher forcing would
// have fed at step 2400), or y0 = final_output of the first run (its prediction yhat(2400)) to
// continue from the readout's own output. Splitting a free run at any step t1 into two calls with
// x0 = final_state and y0 = final_output of the first reproduces the unsplit run exactly (without
// state noise; with it too, since the noise is keyed by (run_id, step)).
//
// State noise nu(t) ~ N(0, state_noise^2) per unit is added to x(t+1) (or inside f, state_noise_at)
// in the runs that ask for it (RunSpec::noise) when params.state_noise > 0; every other run is
// noise-free, whatever its mode. The noise is a training regulariser: the trainer asks for it in
// the runs that harvest training rows (training_noise() below), evaluations, warm-ups and dreams
// leave it off unless their caller asks. It is keyed by (reservoir seed, run_id, step t), never by
// the column position, so a run's noise does not depend on what else is in its batch.
//
// Features for training (RunOptions::sink): for each run with emit_features, the rows
// z(t) (laid out by RunOptions::features) for t = t_begin + washout .. t_end-1, with targets
// y_d(t+1), are delivered in blocks of up to RunOptions::block_rows rows, in step order. The sink
// is called from worker threads, concurrently for different reservoirs but never for the same one.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <vector>

#include "rcnav/core/context.h"
#include "rcnav/esn/readout.h"
#include "rcnav/esn/reservoir.h"

namespace rcnav::esn {

// stream id of the state noise: nu(t) of run r is RngStream-independent draws keyed by
// make_key(params.seed, kStreamStateNoise, run_id, t), counter j = unit
inline constexpr std::uint64_t kStreamStateNoise = 0x6e6f697365;  // "noise"

enum class RunMode { kTeacherForced, kFree, kMixed };
enum class Precision { kDouble, kFloat };

// Whether a training run in `mode` gets the state noise (RunSpec::noise): teacher-forced runs
// always, free and mixed runs (free-run training rounds) when params.noise_in_free_run. There is
// noise only when params.state_noise > 0 as well.
inline bool training_noise(const ReservoirParams& p, RunMode mode) {
  return mode == RunMode::kTeacherForced || p.noise_in_free_run;
}

// A read-only view of one sequence. Its arrays are float64 (u, y) or float32 (u_f32, y_f32: at
// most one of each pair), read in place and converted to double one value at a time; a caller
// whose y_d(0) is not stored in front of the others (Python's Y[t] = y_d(t+1)) gives it as
// y_first, and y / y_f32 then hold the rows y_d(1) .. y_d(T-1).
struct SequenceView {
  const double* u = nullptr;  // T x inputs, row-major (null allowed when inputs == 0)
  const double* y = nullptr;  // T x outputs, row-major, the desired outputs y_d (null allowed only
                              // for free runs with y0 and no features)
  int length = 0;             // T
  const float* u_f32 = nullptr;      // instead of u
  const float* y_f32 = nullptr;      // instead of y
  const double* y_first = nullptr;   // outputs: y_d(0); y / y_f32 start at y_d(1)

  bool has_u() const { return u != nullptr || u_f32 != nullptr; }
  bool has_y() const { return y != nullptr || y_f32 != nullptr; }
  // u(t)[j] of a sequence with `inputs` columns
  double u_at(std::size_t t, int j, int inputs) const {
    const std::size_t i = t * static_cast<std::size_t>(inputs) + static_cast<std::size_t>(j);
    return u_f32 != nullptr ? static_cast<double>(u_f32[i]) : u[i];
  }
  // y_d(t)[o] of a sequence with `outputs` columns
  double y_at(std::size_t t, int o, int outputs) const {
    if (y_first != nullptr) {
      if (t == 0) return y_first[o];
      --t;
    }
    const std::size_t i = t * static_cast<std::size_t>(outputs) + static_cast<std::size_t>(o);
    return y_f32 != nullptr ? static_cast<double>(y_f32[i]) : y[i];
  }
};

// One run = one column of a reservoir's batch.
struct RunSpec {
  SequenceView seq;
  std::uint64_t run_id = 0;  // stable id of the run; keys the state noise
  int t_begin = 0;           // first step
  int t_end = -1;            // one past the last step, <= T-1; -1 means T-1 (the whole sequence)
  int washout = 0;           // the first `washout` steps emit no features (everything else is kept)
  RunMode mode = RunMode::kTeacherForced;
  const double* x0 = nullptr;       // N: x(t_begin); null = zeros
  const double* y0 = nullptr;       // outputs: y(t_begin) for free/mixed runs; null = y_d(t_begin)
  const Readout* readout = nullptr;  // required for free/mixed runs and for predictions
  const std::uint8_t* forced = nullptr;  // mixed: outputs flags, non-zero = channel teacher-forced
  bool emit_features = true;        // deliver this run's feature rows to RunOptions::sink
  bool noise = false;               // add the reservoir's state noise (params.state_noise; none when 0)

  // outputs (caller-owned; null = not wanted). Row s is step t_begin + s.
  double* predictions = nullptr;   // (t_end - t_begin) x outputs: yhat(t+1); needs readout
  float* predictions_f32 = nullptr;  // the same rounded to float (instead of predictions)
  double* states = nullptr;        // (t_end - t_begin) x N: x(t+1)
  double* final_state = nullptr;   // N: x(t_end)
  double* washout_state = nullptr;  // N: x(t_begin + washout), where the features start; washout >= 1
  double* final_output = nullptr;  // outputs: yhat(t_end), the prediction of the last step; needs readout
};

// All runs of one reservoir.
struct ReservoirRuns {
  const Reservoir* reservoir = nullptr;
  std::vector<RunSpec> runs;
};

// A block of consecutive feature rows of one run.
struct FeatureBlock {
  int reservoir = 0;           // index in the batch
  int run = 0;                 // index in ReservoirRuns::runs
  std::uint64_t run_id = 0;    // RunSpec::run_id
  int t_begin = 0;             // step t of the first row: row i is z(t_begin + i)
  int rows = 0;
  int cols = 0;                // features.count(N, inputs, outputs)
  Precision precision = Precision::kDouble;
  const double* features_f64 = nullptr;  // rows x cols, row stride `stride` (precision kDouble)
  const float* features_f32 = nullptr;   // rows x cols, row stride `stride` (precision kFloat)
  int stride = 0;
  const double* targets = nullptr;  // rows x outputs, row-major (stride outputs): y_d(t+1)
};

using FeatureSink = std::function<void(const FeatureBlock&)>;

struct RunOptions {
  Precision precision = Precision::kDouble;  // precision of the states and of the step kernel
  FeatureSpec features;                      // layout of the emitted feature rows
  FeatureSink sink;                          // null = no features emitted
  int block_rows = 256;                      // rows per FeatureBlock (1 ... 65536)
  const std::atomic<bool>* cancel = nullptr;  // polled every 64 steps; true -> Error(kCancelled)
};

// Runs the batch. Validates everything first (Error naming "runs[k][b].field"), then runs.
void run_batch(const std::vector<ReservoirRuns>& batch, const RunOptions& options,
               ExecutionContext& ctx);

// Convenience for one reservoir.
void run_reservoir(const Reservoir& reservoir, const std::vector<RunSpec>& runs,
                   const RunOptions& options, ExecutionContext& ctx);

// The predictions yhat(t+1) = Wout z(t) of a teacher-forced run from the states it stored
// (RunSpec::states): for steps t = t_begin .. t_begin + steps - 1, z(t) = [x(t+1); u(t); y_d(t); 1]
// is rebuilt from states (row s = x(t_begin + s + 1)) and the sequence, in `precision`, and summed
// as the runner sums it, so the numbers are the bits a teacher-forced run of these steps with this
// readout gives (its `predictions`). This lets a run's readout be fitted after the run.
void predict_teacher_forced(const Reservoir& reservoir, const Readout& readout, const SequenceView& seq, int t_begin,
                            int steps, const double* states, Precision precision, double* predictions);

}  // namespace rcnav::esn
