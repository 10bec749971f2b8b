// rcnav/exp/common.h — building blocks shared by the experiment kinds.
//
// Every kind reads the same configuration blocks the same way:
//
//   "environment": "e4"                 bundled name or path (simulator/environments/*.json)
//   "simulation":  { "steps": 72000 } | { "episodes": 60 }     raw simulator steps or T-maze episodes
//   "preprocessing": {
//       "noise":    { "distance_sigma": 0.2, "colour_sigma": 0.1, ... }   before resampling (optional)
//       "resample": { "q": 30 }                 Matlab resample of the whole stream (optional)
//       "decimate": { "factor": 30 }            1 sample every n (optional; not with resample) }
//   "reservoir": { ReservoirParams fields except inputs, outputs, feedback and seed — the kind sets
//                  those; each run's seed is run_seed(seed, kPurposeReservoir, run) }
//   "readout":   esn::ReadoutOptions (trainer.h; the one reader and its defaults, shared with the
//                engine and the server: precision "double", the 10-λ CV grid; "cv": null = the
//                fixed λ ridge.lambda; free_run_training not in the paper, rounds 0 = none)
//
// Seeds: the experiment's master seed gives every run its reservoir seed and the data its own
// seeds through run_seed(master, purpose, index), so adding runs never changes earlier ones.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "rcnav/core/context.h"
#include "rcnav/core/cost.h"
#include "rcnav/core/json_read.h"
#include "rcnav/esn/reservoir.h"
#include "rcnav/esn/trainer.h"
#include "rcnav/data/dataset.h"
#include "rcnav/sim/environment.h"
#include "rcnav/data/preprocess.h"

namespace rcnav::exp {

struct Experiment;

// purposes of run_seed(master, purpose, index)
enum SeedPurpose : std::uint64_t {
  kPurposeReservoir = 1,  // index = run
  kPurposeSimulation = 2, // index = dataset (robot) number
  kPurposeNoise = 3,      // index = dataset number
  kPurposeBroken = 4,     // index = run (faulty-sensor draws)
  kPurposeClosedLoop = 5, // index = run
};

// ---- hard caps -----------------------------------------------------------------------------------
// The readers of these blocks refuse a size above its cap with Error(kLimit) (core/size_check.h),
// before anything is allocated from it; a server applies its own, tighter limits on top.
inline constexpr double kMaxSteps = 50'000'000;        // simulation.steps
inline constexpr int kMaxEpisodes = 10000;              // simulation.episodes
inline constexpr int kMaxDecimateFactor = 100000;       // preprocessing.decimate.factor
inline constexpr int kMaxSplitSamples = 10'000'000;     // split.train, split.test (and the kinds' sample counts)

// ---- simulation ----------------------------------------------------------------------------------
struct SimulationConfig {
  std::int64_t steps = 0;  // raw steps (used when episodes == 0; <= kMaxSteps)
  int episodes = 0;        // T-maze episodes (<= kMaxEpisodes)
  static SimulationConfig from_json(const Json& j, const std::string& prefix = "simulation");
  Json to_json() const;  // {"steps"} or {"episodes"}: the one given
  bool operator==(const SimulationConfig&) const = default;
};

// ---- preprocessing -------------------------------------------------------------------------------
struct PreprocessConfig {
  bool noise = false;
  data::SensorNoiseOptions noise_options;
  bool resample = false;
  data::DatasetResampleOptions resample_options;
  bool decimate = false;
  data::DecimateOptions decimate_options;
  static PreprocessConfig from_json(const Json& j, const std::string& prefix = "preprocessing");
  Json to_json() const;  // the blocks switched on, every key explicit
  bool operator==(const PreprocessConfig&) const = default;
  // raw steps per sample after resampling or decimation (1 without either)
  double factor() const;
};

// Simulates `count` recorded runs of the environment (robot ids 0..count-1, seeds from the
// master seed), in one batch over the context.
std::vector<data::Dataset> simulate_datasets(const sim::Environment& env, const SimulationConfig& sim,
                                            std::uint64_t master_seed, int count, ExecutionContext& ctx);
// noise (seeded from the master seed and the dataset's robot id), then resample or decimate
data::Dataset preprocess(const data::Dataset& raw, const PreprocessConfig& pp, std::uint64_t master_seed,
                        ExecutionContext& ctx);

// ---- reservoirs and readouts ---------------------------------------------------------------------
// The "reservoir" block; rejects "inputs", "outputs", "feedback" and "seed" (the kind sets them).
esn::ReservoirParams reservoir_from_json(const Json& j, const std::string& prefix = "reservoir");
// Builds runs reservoirs from base, seeds run_seed(master, kPurposeReservoir, r), in parallel.
std::vector<esn::Reservoir> build_reservoirs(const esn::ReservoirParams& base, int runs, std::uint64_t master_seed,
                                             ExecutionContext& ctx);
std::vector<const esn::Reservoir*> pointers(const std::vector<esn::Reservoir>& rs);

// The "reservoir" block of a typed config: ReservoirParams::to_json without the fields the kind sets.
Json reservoir_to_json(const esn::ReservoirParams& p);
// The "readout" block is esn::ReadoutOptions::from_json(j, "readout") (one reader, one set of
// defaults: docs/engine-readout.md).

// Reads a "split" block {"train", "test", "washout"} (each optional, keeping the given values):
// train in [10, kMaxSplitSamples], test in [1, kMaxSplitSamples] (above: Error(kLimit)),
// washout >= 0; errors name field + ".key".
void read_step_split(const Json& j, const std::string& field, int* train, int* test, int* washout);

// Checks that a step split fits: each of the readout's CV segments (1 without a λ grid) is longer
// than washout + 10 samples (Error "split.washout"), and the simulated stream, after resampling
// or decimation, holds train + test + 1 samples (Error "simulation.steps").
void check_split(const SimulationConfig& sim, const PreprocessConfig& pp, const esn::ReadoutOptions& readout,
                 int train, int test, int washout);

// ---- cost ----------------------------------------------------------------------------------------
// Reservoirs trained at once by an experiment: its "threads", or the machine's cores for 0.
int cost_workers(const Experiment& e);
// Simulating `robots` recordings of `steps` raw steps each (charged to "simulation.steps" or
// "simulation.episodes"), then the preprocessing: noise, resampling ("preprocessing.resample.q")
// or decimation. Memory: the raw recordings, the noisy copy and the preprocessed datasets held
// together (per robot, robots at once), with resampling its filter and the channel columns it
// works on.
Cost data_cost(const sim::Environment& env, const SimulationConfig& sim, const PreprocessConfig& pp, double robots,
               double steps_per_robot);
// The usual reservoir work of a kind: `reservoirs` reservoirs built from `p` (inputs, outputs and
// feedback as the kind sets them), trained on `train_rows` teacher-forced rows in `train_runs`
// runs, then run for `test_rows` steps with the trained readout; workers = the reservoirs trained
// at once. Fields: "reservoir.size", "runs", rows_field.
Cost reservoir_cost(const esn::ReservoirParams& p, int reservoirs, int workers, const esn::ReadoutOptions& readout,
                    double train_rows, int train_runs, double test_rows, const std::string& rows_field);
// The kinds that record one continuous run (localisation, map, path): data_cost of that run, then
// e.runs reservoirs `p` trained on its first train_rows samples (one segment per CV fold) and run
// for test_rows steps; the data is held while they train.
Cost recorded_run_cost(const Experiment& e, const sim::Environment& env, const SimulationConfig& sim,
                       const PreprocessConfig& pp, const esn::ReservoirParams& p, const esn::ReadoutOptions& readout,
                       double train_rows, double test_rows, const std::string& rows_field);

// ---- results -------------------------------------------------------------------------------------
// rounds to `digits` significant digits, to keep result arrays small (NaN/inf become null)
Json compact(const std::vector<double>& v, int digits = 5);
Json compact(const double* v, std::size_t n, int digits = 5);
// column c of a row-major rows x cols block
std::vector<double> column(const double* data, std::size_t rows, std::size_t cols, std::size_t c);

}  // namespace rcnav::exp
