// rcnav/esn/trainer.h — training readouts for a batch of reservoirs, and evaluating them.
//
// train(): K reservoirs (same inputs/outputs, any sizes) x R training runs. One teacher-forced
// harvest through the batched runner (run.h), with the reservoir's state noise (the noise is a
// training regulariser: only the harvest and the free-run training rounds below get it), streams
// the feature rows z(t) with targets
// y_d(t+1) of every run into one GramAccumulator per reservoir, grouped by the run's CV fold; the
// state matrix is never materialised. Then, per reservoir (work items of the ExecutionContext):
//   * no λ grid (options.cv.lambdas empty): ridge with options.ridge.lambda on all samples;
//   * CvOptions::Validation::kGram: λ by k-fold CV on the Gram statistics (cv.h), refit;
//   * CvOptions::Validation::kFreeRun: every (λ, fold) candidate readout runs free on the
//     held-out runs of its fold, all candidates of a reservoir in ONE batched runner call (one
//     column per candidate and held-out run). A held-out run is teacher-forced for its washout
//     steps, noise-free like every validation (the state x(t_begin + washout) comes from a
//     noise-free column of the harvest call; without state noise it is the harvest's own,
//     RunSpec::washout_state), then runs free for free_run_steps steps (0: to the run's end),
//     noise-free; the errors of those free-run predictions, normalised by the variance of their
//     targets, score the candidate.
// The states a test continues from (TrainedReadout::final_states) are noise-free in the same way.
// With folds, run r belongs to fold TrainingRun::fold in [0, cv.folds); every fold needs a run.
//
// Free-run training rounds (FreeRunTrainingOptions; not in Antonelo et al., whose readouts are teacher-forced
// only; rounds = 0 is their training): after that fit, each round runs the current readout FREE
// over the training runs — a free run starts from the teacher-forced state x(a) at every anchor
// step a = t_begin + washout + i * anchor_every of a run and lasts horizon steps (not past the
// run's end), y(a) = y_d(a) — and adds the feature rows of those runs (the states the readout's
// own outputs drive, with the desired targets y_d(t+1)) to the Gram statistics of the run's
// fold; the readout is then solved again on every row gathered so far (teacher-forced and all
// rounds), with the λ the first fit chose (by CV or fixed; with validate_candidates and free-run CV, every
// (λ, fold) candidate is given the rounds on the runs and Gram groups of its training folds before
// its free-run validation, so λ is chosen for the free-run-trained readout). The free runs of a round are one
// batched runner call per reservoir; they get the state noise when ReservoirParams::noise_in_free_run
// (training_noise(), run.h), keyed by run_id = make_key(kStreamFreeRunTraining, run_id of the
// training run, round, anchor index).
//
// evaluate(): teacher-forced or free-run predictions of trained readouts on test runs, with the
// metrics (metrics.h) over the scored steps of all runs of a reservoir. Noise-free (warm-up and
// scored steps) unless a run asks for the training noise (EvalRun::noise).
//
// Determinism: every number depends only on the inputs, never on the thread count (the runner
// and the Gram accumulation are ordered by reservoir, run and step).
#pragma once

#include <atomic>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "rcnav/core/context.h"
#include "rcnav/esn/cv.h"
#include "rcnav/esn/metrics.h"
#include "rcnav/esn/readout.h"
#include "rcnav/esn/reservoir.h"
#include "rcnav/esn/ridge.h"
#include "rcnav/esn/run.h"

namespace rcnav::esn {

// One teacher-forced training run (a sequence, or a segment [t_begin, t_end) of one).
struct TrainingRun {
  SequenceView seq;          // u (T x inputs) and y_d (T x outputs), row-major
  int t_begin = 0;           // first step
  int t_end = -1;            // one past the last step (-1: T-1)
  int washout = 0;           // leading steps whose features are not used
  int fold = 0;              // CV fold in [0, cv.folds) (ignored without a λ grid)
  std::uint64_t run_id = 0;  // keys the state noise (distinct runs should differ)
};

// stream id of the free-run training runs' run_id (see above)
inline constexpr std::uint64_t kStreamFreeRunTraining = 0x636c6f6f70;  // "cloop"

struct FreeRunTrainingOptions {
  // hard caps (Error(kLimit) above them: core/size_check.h; a server applies tighter limits)
  static constexpr int kMaxRounds = 1000;
  static constexpr int kMaxHorizon = 1'000'000;
  int rounds = 0;          // free-run training rounds after the teacher-forced fit (0 ... kMaxRounds; 0 = none)
  int anchor_every = 100;  // steps between the starts of the free runs in a training run (>= 1)
  int horizon = 100;       // steps per free run (1 ... kMaxHorizon)
  bool validate_candidates = false;  // free-run CV: every (λ, fold) candidate gets the rounds on its
                           // training folds before it is validated (about folds x λ count times
                           // the cost); false: λ is validated on the teacher-forced fit

  void validate(const std::string& prefix) const;
  // strict JSON {"rounds", "anchor_every", "horizon", "validate_candidates"}
  static FreeRunTrainingOptions from_json(const Json& j, const std::string& prefix);
  Json to_json() const;
  bool operator==(const FreeRunTrainingOptions&) const = default;
};

// What a readout is and how it is fitted: the options a config states (experiments' and train
// jobs' "readout" block). One reader, one set of defaults (docs/engine-readout.md, "Readout
// options"); JSON and C++ defaults are the same:
//   "precision"          "double" (default) | "float": state precision of the runs
//   "features"           FeatureSpec (state, input, bias on; output off)
//   "ridge"              RidgeOptions (lambda 1e-6, bias unpenalised, backend auto)
//   "cv"                 CvOptions (default: 10 λ log-spaced over [1e-8, 10], 3 folds, Gram
//                        validation); "cv": null = no grid, the fixed λ ridge.lambda
//   "free_run_steps"     0: free steps scored per held-out run by free-run CV (0: to its end)
//   "free_run_training"  FreeRunTrainingOptions (rounds 0 = teacher forcing only)
struct ReadoutOptions {
  static constexpr int kMaxFreeRunSteps = 100'000'000;  // hard cap of free_run_steps (Error(kLimit) above)
  Precision precision = Precision::kDouble;  // state precision of the runs
  FeatureSpec features;                      // what the readout reads
  RidgeOptions ridge;                        // λ (without grid), bias penalty, backend
  CvOptions cv;                              // λ grid and folds; lambdas empty = fixed λ
  int free_run_steps = 0;   // kFreeRun: free steps scored per held-out run (0: to its end; <= kMaxFreeRunSteps)
  FreeRunTrainingOptions free_run_training;   // free-run training rounds after the fit (default none)

  // throws Error naming prefix + "." + the field; a size over its hard cap (cv's λ count and
  // folds, free_run_steps, free_run_training's rounds and horizon) is Error(kLimit)
  void validate(const std::string& prefix = "readout") const;
  // strict JSON, the keys above (all optional; unknown keys are errors naming the field); every
  // size is checked against its hard cap before anything is built from it (the λ grid)
  static ReadoutOptions from_json(const Json& j, const std::string& prefix = "readout");
  // canonical JSON: every key, "cv": null without a grid; from_json(to_json()) == *this
  Json to_json() const;
  bool operator==(const ReadoutOptions&) const = default;
};

// ReadoutOptions plus what only a running training needs (never in a config).
struct TrainOptions : ReadoutOptions {
  int block_rows = 256;     // rows per feature block of the harvest
  bool keep_final_states = false;  // return x(t_end) of every training run, noise-free (to continue from)
  const std::atomic<bool>* cancel = nullptr;  // polled by the runner

  TrainOptions() = default;
  TrainOptions(const ReadoutOptions& r) : ReadoutOptions(r) {}  // NOLINT: a readout trains as stated

  void validate(const std::string& prefix = "train") const;
  // the ReadoutOptions keys plus "block_rows" and "keep_final_states"
  static TrainOptions from_json(const Json& j, const std::string& prefix = "train");
  Json to_json() const;
};

struct TrainedReadout {
  Readout readout;             // w_out, λ, features, bias penalty
  double jitter = 0.0;         // diagonal jitter the ridge fallback added (0: none)
  bool cross_validated = false;
  CvReport cv;                 // valid when cross_validated
  double train_nmse = 0.0;     // teacher-forced one-step NMSE on the teacher-forced training rows (from Gram)
  Eigen::VectorXd train_mse;   // per output
  std::int64_t samples = 0;    // teacher-forced training rows used
  std::int64_t free_run_training_samples = 0;  // rows the free-run training rounds added (0 without them)
  std::vector<Eigen::VectorXd> final_states;  // per training run, when keep_final_states: x(t_end) of
                                              // the run teacher-forced without state noise
};

// Trains one readout per reservoir. Errors (rcnav::Error) name "runs[r].field" or the option.
std::vector<TrainedReadout> train(ExecutionContext& ctx, const std::vector<const Reservoir*>& reservoirs,
                                  const std::vector<TrainingRun>& runs, const TrainOptions& options);

// One test run.
struct EvalRun {
  SequenceView seq;
  int t_begin = 0;
  int t_end = -1;          // -1: T-1
  int warmup = 0;          // leading teacher-forced steps that are not scored
  RunMode mode = RunMode::kFree;  // after the warm-up: kFree (own outputs fed back) or kTeacherForced
  std::uint64_t run_id = 0;       // keys the state noise when `noise`
  // optional x(t_begin) per reservoir (empty, or one pointer of N values per reservoir)
  std::vector<const double*> x0;
  bool noise = false;  // the state noise as in training (training_noise(), run.h): in the warm-up and
                       // teacher-forced steps, in free steps when params.noise_in_free_run; false: none
};

struct EvalResult {
  std::vector<Eigen::MatrixXd> predictions;  // per run: scored steps x outputs, yhat(t+1)
  std::vector<Eigen::MatrixXd> desired;      // per run: the matching y_d(t+1)
  ErrorMetrics metrics;                      // over the scored rows of all runs
};

// Predictions of readouts[k] on reservoir k for every run (all runs of a reservoir in one batch).
std::vector<EvalResult> evaluate(ExecutionContext& ctx, const std::vector<const Reservoir*>& reservoirs,
                                 const std::vector<const Readout*>& readouts, const std::vector<EvalRun>& runs,
                                 Precision precision = Precision::kDouble);

// the states train_evaluate() keeps per reservoir at most (bytes)
inline constexpr double kMaxFusedStateBytes = 16.0 * 1024 * 1024;

// train() and then evaluate() of each reservoir with its trained readout on eval_runs (results[k]),
// the same numbers as the two calls, in one pass: when the test runs step in the training's
// precision and their kept states fit (at most kMaxFusedStateBytes per reservoir: a teacher-forced
// test run of T steps keeps T x N doubles), the teacher-forced test runs and the free runs' warm-ups are
// columns of the training harvest, the teacher-forced predictions are made from their states
// after the fit, and only the free runs step after the training (a free run's warm-up is taken
// from a teacher-forced test run that starts the same way); otherwise the two calls.
std::vector<TrainedReadout> train_evaluate(ExecutionContext& ctx, const std::vector<const Reservoir*>& reservoirs,
                                           const std::vector<TrainingRun>& runs, const TrainOptions& options,
                                           const std::vector<EvalRun>& eval_runs, Precision eval_precision,
                                           std::vector<EvalResult>& results);

}  // namespace rcnav::esn
