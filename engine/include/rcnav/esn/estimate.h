// rcnav/esn/estimate.h — what a train() or a batched run will cost, from the shapes and options
// alone (no data), as an rcnav::Cost (core/cost.h). Experiment kinds and the server's jobs add
// these up from their typed configs before any work starts.
//
// Model of the work (flops), per reservoir of N units with F = features.count(N, I, M) features:
//   one step of one run        2·(nnz(Wres) + N·(I + M_fb + 1)) + 20·N     (sparse product, tanh)
//                              + 2·F·M when a readout is applied (free run, evaluation)
//   Gram accumulation          F² + F·M per feature row (upper-triangle rank update, XᵀY)
//   one ridge solve            F³/3 + 2·F²·M (Cholesky and two triangular solves) + F² (fold sums)
//   teacher-forced harvest     rows steps; Gram over the feature rows
//   CV (a λ grid)              λ count × folds solves + one refit; free-run CV also runs every
//                              (λ, fold) candidate free on its held-out runs (λ count × rows steps,
//                              or free_run_steps per run)
//   free-run training rounds   per round rows × horizon / anchor_every free steps, their Gram
//                              rows and one solve; × (λ count × folds + 1) with validate_candidates
// Model of the memory (bytes) held at the peak, for `workers` reservoirs trained at once:
//   per worker  Gram groups (folds or 1) × (F² + F·M) × 8, CV / ridge buffers 3·F² × 8, a feature
//               block block_rows × F × sizeof(state), OpenBLAS's packed panels (512·256 + 256·F)
//               × 8 in builds that use its DSYRK (gram.h), 2 MiB of fixed overhead (stack,
//               arena), the teacher-forced states of every step
//               (rows × N × 8, only with free-run training), a second Gram accumulator and
//               the rounds' sums and solver (rounds), a round's batch: per anchor a state and a
//               feature block of min(horizon, block_rows) × (F + M) × 8 (the horizon field),
//               free-run CV predictions (λ count × rows × M × 8)
//   per reservoir  the packed operator and Wres in CSR: nnz × (8 + sizeof(state) + 8), readouts
//               M × F × 8, saved states (runs × N × 8 for free-run CV or keep_final_states)
// The sequences themselves belong to the caller (a dataset estimate: sim::estimate_simulate).
//
// Every share is charged to a config field (Cost::work_by_field / bytes_by_field): the work of
// the runs to the field giving the steps (`rows_field`), what grows with F² or F³ to
// `size_field`, the CV candidates to "<readout>.cv.lambda_count", the rounds to
// "<readout>.free_run_training.rounds". The caller multiplies nothing: reservoirs and workers
// are part of the shape.
#pragma once

#include <string>

#include "rcnav/core/cost.h"
#include "rcnav/esn/trainer.h"

namespace rcnav::esn {

// The shape of a batch of reservoirs and the data they run on, for the estimates.
struct RunShape {
  int reservoirs = 1;         // K reservoirs of the same shape
  int size = 400;             // N
  double connectivity = 0.1;  // fraction of non-zero Wres entries
  int inputs = 0;             // I
  int outputs = 1;            // M
  bool feedback = false;      // Wfb used
  int workers = 1;            // reservoirs in flight at once (min(threads, K))
  double rows = 0;            // steps of all runs of one reservoir together
  int runs = 1;               // runs (columns) of one reservoir
  std::string size_field = "reservoir.size";  // config field of N
  std::string rows_field = "rows";            // config field of the steps
  std::string reservoirs_field = "runs";      // config field of K (the reservoirs' own memory)

  // from the reservoir parameters (size, connectivity, inputs, outputs, feedback)
  static RunShape of(const ReservoirParams& p, int reservoirs, int workers, double rows, int runs);
};

// flops of one step of one run (without / with a readout applied)
double step_flops(const RunShape& s, int features = 0);

// train(ctx, K reservoirs, runs, options) with every run teacher-forced over its rows; `readout`
// is the config prefix of the options' fields ("readout").
Cost estimate_train(const RunShape& shape, const TrainOptions& options, const std::string& readout = "readout");

// evaluate() or a dream: K reservoirs × runs running `rows` steps in all with a readout of these
// features, predictions kept (rows × M × 8 per reservoir).
Cost estimate_run(const RunShape& shape, const FeatureSpec& features, Precision precision);

// the reservoirs themselves (build_reservoir): Wres in CSR, Win, Wfb, bias; spectral radius by
// power/Arnoldi iterations (charged to size_field)
Cost estimate_build(const RunShape& shape);

}  // namespace rcnav::esn
