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
//   "readout":   { "features": {...}, "ridge": {...}, "cv": {...} | absent (fixed λ),
//                  "precision": "float" | "double", "free_run_steps": 0,
//                  "free_run_training": { "rounds": 0, "anchor_every": 100, "horizon": 100 } (optional,
//                  not in the paper: esn::FreeRunTrainingOptions, rounds 0 = teacher forcing only) }
//
// Seeds: the experiment's master seed gives every run its reservoir seed and the data its own
// seeds through run_seed(master, purpose, index), so adding runs never changes earlier ones.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "rcnav/core/context.h"
#include "rcnav/core/json_read.h"
#include "rcnav/esn/reservoir.h"
#include "rcnav/esn/trainer.h"
#include "rcnav/sim/dataset.h"
#include "rcnav/sim/environment.h"
#include "rcnav/sim/preprocess.h"

namespace rcnav::exp {

// purposes of run_seed(master, purpose, index)
enum SeedPurpose : std::uint64_t {
  kPurposeReservoir = 1,  // index = run
  kPurposeSimulation = 2, // index = dataset (robot) number
  kPurposeNoise = 3,      // index = dataset number
  kPurposeBroken = 4,     // index = run (faulty-sensor draws)
  kPurposeClosedLoop = 5, // index = run
};

// ---- simulation ----------------------------------------------------------------------------------
struct SimulationConfig {
  std::int64_t steps = 0;  // raw steps (used when episodes == 0)
  int episodes = 0;        // T-maze episodes
  static SimulationConfig from_json(const Json& j, const std::string& prefix = "simulation");
};

// ---- preprocessing -------------------------------------------------------------------------------
struct PreprocessConfig {
  bool noise = false;
  sim::SensorNoiseOptions noise_options;
  bool resample = false;
  sim::DatasetResampleOptions resample_options;
  bool decimate = false;
  sim::DecimateOptions decimate_options;
  static PreprocessConfig from_json(const Json& j, const std::string& prefix = "preprocessing");
};

// Simulates `count` recorded runs of the environment (robot ids 0..count-1, seeds from the
// master seed), in one batch over the context.
std::vector<sim::Dataset> simulate_datasets(const sim::Environment& env, const SimulationConfig& sim,
                                            std::uint64_t master_seed, int count, ExecutionContext& ctx);
// noise (seeded from the master seed and the dataset's robot id), then resample or decimate
sim::Dataset preprocess(const sim::Dataset& raw, const PreprocessConfig& pp, std::uint64_t master_seed,
                        ExecutionContext& ctx);

// ---- reservoirs and readouts ---------------------------------------------------------------------
// The "reservoir" block; rejects "inputs", "outputs", "feedback" and "seed" (the kind sets them).
esn::ReservoirParams reservoir_from_json(const Json& j, const std::string& prefix = "reservoir");
// Builds runs reservoirs from base, seeds run_seed(master, kPurposeReservoir, r), in parallel.
std::vector<esn::Reservoir> build_reservoirs(const esn::ReservoirParams& base, int runs, std::uint64_t master_seed,
                                             ExecutionContext& ctx);
std::vector<const esn::Reservoir*> pointers(const std::vector<esn::Reservoir>& rs);

// The "readout" block as trainer options.
esn::TrainOptions readout_from_json(const Json& j, const std::string& prefix = "readout");

// Reads a "split" block {"train", "test", "washout"} (each optional, keeping the given values):
// train in [10, 1e7], test in [1, 1e7], washout >= 0; errors name field + ".key".
void read_step_split(const Json& j, const std::string& field, int* train, int* test, int* washout);

// Checks that a step split fits: each of the readout's CV segments (1 without a λ grid) is longer
// than washout + 10 samples (Error "split.washout"), and the simulated stream, after resampling
// or decimation, holds train + test + 1 samples (Error "simulation.steps").
void check_split(const SimulationConfig& sim, const PreprocessConfig& pp, const esn::TrainOptions& readout,
                 int train, int test, int washout);

// ---- results -------------------------------------------------------------------------------------
// rounds to `digits` significant digits, to keep result arrays small (NaN/inf become null)
Json compact(const std::vector<double>& v, int digits = 5);
Json compact(const double* v, std::size_t n, int digits = 5);
// column c of a row-major rows x cols block
std::vector<double> column(const double* data, std::size_t rows, std::size_t cols, std::size_t c);

}  // namespace rcnav::exp
