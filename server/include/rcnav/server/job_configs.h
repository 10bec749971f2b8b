// rcnav/server/job_configs.h — the typed config of every job kind: fields, defaults, parsing,
// canonical JSON, cost and the work itself.
//
// Each config C has
//   static constexpr const char* kName;                      its "kind"
//   static C from_json(const Json& body, const JobContext&); parse = validation (job_kinds.h)
//   Json to_json() const;                                    canonical; from_json(to_json()) == *this
//   Cost cost() const;                                       estimate from the typed fields
//   bool operator==(const C&) const;
// and a free run(const C&, const JobEnv&). Fields a request gives are listed with their
// defaults; fields marked "from the store" are filled by from_json from the dataset / model the
// request names (so the config alone gives the cost) and are not part of the JSON.
// Not included by files that include httplib.h (Eigen after its resolv.h breaks on `_res`).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "rcnav/data/preprocess.h"
#include "rcnav/esn/reservoir.h"
#include "rcnav/esn/trainer.h"
#include "rcnav/exp/experiment.h"
#include "rcnav/server/job_kinds.h"

namespace rcnav::server {

// simulate: robots in a bundled environment -> one stored dataset per robot.
struct SimulateJob {
  static constexpr const char* kName = "simulate";
  std::string environment;       // a bundled environment name (required)
  std::uint64_t seed = 1;
  std::int64_t steps = 20000;    // steps per robot; with episodes: the cap on steps per robot
                                 // [the server's largest run, within max_total_steps]
  int episodes = 0;              // > 0: run each robot until it finished this many episodes (T-maze)
  int robots = 1;
  bool sensor_noise = false;     // the paper's sensor noise on the stored datasets

  static SimulateJob from_json(const Json& body, const JobContext& ctx);
  Json to_json() const;
  Cost cost() const;
  bool operator==(const SimulateJob&) const = default;
};
JobOutput run(const SimulateJob& c, const JobEnv& env);

// train: a reservoir and a ridge readout on a stored dataset -> a stored model.
struct TrainJob {
  static constexpr const char* kName = "train";
  std::string dataset;                                     // dataset id (required)
  std::vector<std::string> inputs{"distance", "colour"};   // channels (data::channel_names)
  std::vector<std::string> outputs{"x_norm", "y_norm"};
  esn::ReservoirParams reservoir;  // "reservoir" without inputs / outputs (set from the channels' columns)
  // "readout": precision, features, ridge, cv (null: the fixed ridge.lambda; a grid: the rows are
  // cut into cv.folds contiguous runs and λ is chosen by k-fold CV), free_run_steps,
  // free_run_training (esn::ReadoutOptions: read and written only by readout_from_json /
  // readout_to_json in model_jobs.cc)
  esn::TrainOptions readout;
  int washout = 100;            // leading rows of each run whose states are not used
  std::int64_t begin = 0;       // rows [begin, end) of the dataset [all rows]
  std::int64_t end = 0;
  // from the store
  std::string environment;      // the dataset's environment
  std::int64_t dataset_rows = 0;
  double dataset_row_bytes = 0;  // memory a loaded row takes (a robot run's channels, or a table's columns)
  std::vector<std::string> input_columns, output_columns;
  std::vector<std::int64_t> sequence_starts;  // a table's sequences (their first rows; empty: one sequence)

  static TrainJob from_json(const Json& body, const JobContext& ctx);
  Json to_json() const;
  Cost cost() const;
  bool operator==(const TrainJob& o) const;
};
JobOutput run(const TrainJob& c, const JobEnv& env);

// What evaluate and dream know of the model they run (from the store).
struct StoredModel {
  esn::ReservoirParams reservoir;
  esn::FeatureSpec features;
  std::vector<std::string> inputs, outputs;  // channel names
  std::vector<std::string> output_columns;
  std::string environment;
  Json pose;                                 // the x_norm / y_norm box
  std::int64_t dataset_rows = 0;             // rows of the dataset the job runs on
  double dataset_row_bytes = 0;              // memory a loaded row of it takes
  bool table_dataset = false;                // the dataset is a user's table of columns
  Json task;                                 // a task dataset's spec and usual metrics (null otherwise)
  std::vector<std::int64_t> sequence_starts; // the dataset's sequences (their first rows; empty: one)
  bool operator==(const StoredModel& o) const;
};

// evaluate: a stored model on a stored dataset (same environment) -> metrics and predictions.
struct EvaluateJob {
  static constexpr const char* kName = "evaluate";
  std::string model, dataset;          // ids (required)
  bool free_run = false;               // "mode": "free" | "teacher_forced" [teacher_forced]
  int warmup = 100;                    // leading teacher-forced rows that are not scored
  std::int64_t begin = 0, end = 0;     // rows [all]
  std::vector<int> broken_sensors;     // distance sensors set to 0, each in [0, 16]
  bool state_noise = false;            // the model's state noise as in training [false: noise-free]
  bool full_arrays = false;            // "arrays": "thinned" (<= 4000 points, for plots) | "full" (also a table dataset)
  StoredModel stored;                  // from the store

  static EvaluateJob from_json(const Json& body, const JobContext& ctx);
  Json to_json() const;
  Cost cost() const;
  bool operator==(const EvaluateJob&) const = default;
};
JobOutput run(const EvaluateJob& c, const JobEnv& env);

// dream: a stored model teacher-forced through a prefix of a dataset, then free -> generated outputs.
struct DreamJob {
  static constexpr const char* kName = "dream";
  std::string model, dataset;    // ids (required)
  std::int64_t prefix = 500;     // teacher-forced rows
  std::int64_t steps = 1000;     // free-run rows after them
  bool state_noise = false;      // the model's state noise as in training [false: noise-free]
  bool full_arrays = false;      // "arrays": "thinned" | "full", as evaluate
  StoredModel stored;            // from the store

  static DreamJob from_json(const Json& body, const JobContext& ctx);
  Json to_json() const;
  Cost cost() const;
  bool operator==(const DreamJob&) const = default;
};
JobOutput run(const DreamJob& c, const JobEnv& env);

// sweep: trials over a grid of reservoir parameters x replicate seeds on one dataset. Each trial
// trains a readout on the training rows (λ by the readout's CV, the train job's default) and
// scores it on held-out rows; the result is a leaderboard (every point's parameters, the test
// NMSE as mean ± std over the seeds), the best point, and its first seed's model stored.
// One searched field of a sweep: a list of values, or a range {"from", "to", "num", "log"}
// (a grid takes its num values, linear or log-spaced; a random search draws from it: uniformly, or
// log-uniformly with "log": true, or among its num values when num is given).
struct SweepDim {
  std::string key;             // a field of sweep_field_names()
  std::vector<double> values;  // the list, or a range's num values (empty: a continuous range); a
                               // categorical field's values are indices into `labels`
  std::vector<std::string> labels;  // a categorical field's list of names (e.g. "ternary", "uniform")
  bool range = false;
  double from = 0, to = 0;
  int num = 0;
  bool log = false;
  Json to_json() const;        // the list, or the range object
  bool operator==(const SweepDim&) const = default;
};

// The fields a sweep may vary: the reservoir's "size", "spectral_radius", "leak_rate",
// "connectivity", "bias", "bias_scale", "state_noise", "input.scale", "feedback_weights.scale",
// the laws "input.kind", "feedback_weights.kind", "distribution" and "activation" (lists of names),
// and the readout's "readout.ridge.lambda" (with "readout": {"cv": null}).
const std::vector<std::string>& sweep_field_names();

// sweep: trials = points of a search space x replicate seeds, each a train job and a test on
// held-out rows, scored and ranked; the best point's model is stored. Trials run batched: the
// reservoirs of several points in one esn::train / esn::evaluate call (batch_points points at a
// time), each seed's Wres built once per shape (build_reservoir with the cached unscaled radius);
// the dataset is loaded once. Every number is what a train job and an evaluate job of the trial
// give, for any thread count and batch size.
struct SweepJob {
  static constexpr const char* kName = "sweep";
  TrainJob base;  // dataset, inputs, outputs, reservoir (the space's base), readout, washout, begin, end
  std::vector<SweepDim> space;        // "grid": {field: list | range}, in key order
  bool random = false;                // "search": "grid" (every point) | "random" (samples points)
  int samples = 0;                    // random: points drawn
  std::uint64_t search_seed = 1;      // random: the draws' seed
  int seeds = 3;                      // reservoir.seed + 0 .. seeds - 1 per point
  std::int64_t test_begin = 0, test_end = 0;  // held-out rows [the training end, all rows)
  // "scores": what each trial's test measures, the first ranks: "one_step_nmse" (teacher forced),
  // "free_run_nmse" and "free_run_valid_time" (steps before the normalised error exceeds 0.4; higher
  // ranks first). "mode": "teacher_forced" / "free" is the same as ["one_step_nmse"] / ["free_run_nmse"].
  std::vector<std::string> scores{"one_step_nmse"};
  int horizon = 0;                    // free-run steps scored after the warm-up (0: to the test rows' end)
  int warmup = 100;                   // leading teacher-forced test rows that are not scored
  // "batch_points": points per batched call (0, the default: about 40 reservoirs, fewer when their
  // memory would pass half the job memory limit); it changes the memory, never a number
  int batch_points_request = 0;
  // derived (not in the JSON)
  std::vector<std::vector<double>> point_values;  // points x space: each point's values
  int batch_points = 1;               // points per batched call

  static SweepJob from_json(const Json& body, const JobContext& ctx);
  Json to_json() const;
  Cost cost() const;
  bool operator==(const SweepJob& o) const;
  std::int64_t points() const { return static_cast<std::int64_t>(point_values.size()); }
  // the reservoir of point p and seed s ({field: value} of the point in *values)
  esn::ReservoirParams params(std::int64_t p, int s, Json* values = nullptr) const;
  // the readout of point p (the base's, with readout.ridge.lambda when the space varies it)
  esn::TrainOptions readout(std::int64_t p) const;
};
JobOutput run(const SweepJob& c, const JobEnv& env);

// experiment: a bundled preset or an inline experiment document, run by its experiment kind.
struct ExperimentJob {
  static constexpr const char* kName = "experiment";
  // the experiment, parsed once ("preset": name loads it; "config": {...} gives it; "runs"
  // overrides its runs; threads = 0: the worker's context). Canonical form: {"config": the
  // experiment's canonical JSON, "source"}.
  exp::Experiment experiment;
  std::string source;            // "preset:<name>" or "inline" (a label; the config is what runs)

  static ExperimentJob from_json(const Json& body, const JobContext& ctx);
  Json to_json() const;
  Cost cost() const;
  bool operator==(const ExperimentJob&) const = default;
};
JobOutput run(const ExperimentJob& c, const JobEnv& env);

// The cost of an experiment: its kind's estimate from the typed config (exp::Experiment::cost),
// every share charged to "config.<field>".
Cost experiment_cost(const exp::Experiment& e);

// The train job's "readout" block: the one reader and writer (esn::ReadoutOptions::from_json /
// to_json once it exists; TrainOptions until then, without its runner-only keys).
esn::TrainOptions readout_from_json(const Json& j, const std::string& prefix);
Json readout_to_json(const esn::TrainOptions& o);

// Caps readout free-run training (trainer.h) against the limits: rounds <= max_free_run_rounds (a
// tenth of it with validate_candidates) and horizon <= 10 x anchor_every (a round runs at most 10x
// the training steps). Error(kLimit) naming the field.
void check_free_run_training_limits(const esn::FreeRunTrainingOptions& o, const Limits& limits,
                                    const std::string& field);

// The server's limits on an experiment's single options, from its typed config: runs
// (max_runs), simulation.steps / episodes (max_steps / max_episodes), reservoir.size
// (max_reservoir_size), readout.cv λ count and folds (max_cv_lambdas / max_cv_folds),
// readout.free_run_steps (max_steps), readout.free_run_training (check_free_run_training_limits).
// Error(kLimit) naming "config.<field>".
void check_experiment_limits(const exp::Experiment& e, const Limits& limits);

// data::channel_matrix options of a bundled environment: x_norm / y_norm over its box, the
// one-hot widths of its locations and targets
data::ChannelMatrixOptions channel_options(const std::string& environment);
// Columns of the channels (data::channel_columns with the environment's pose box and label
// widths); Error naming "field[i]" on an unknown channel.
std::vector<std::string> channel_columns_of(const std::vector<std::string>& channels, const std::string& environment,
                                            const std::string& field);

// A size field over a limit: Error(kLimit, field, "is V; the server's limit is L <what>").
void check_limit(const std::string& field, double value, double limit, const std::string& what);

}  // namespace rcnav::server
