// rcnav/exp/localisation.h — position detection, Setup (b) of the paper, and its faulty-sensor
// variant (Fig. 7): the parts shared by the kinds "localisation" and "faulty_sensors".
//
// The task (section 4): the 17 distance sensors are the inputs u(t); the outputs y(t) are the
// normalised pose (x_norm, y_norm, heading_norm) — or (x_norm, y_norm, sin h, cos h) with
// "heading": "sincos", or (x_norm, y_norm) only with "heading": "none" — fed back through Wfb. Training is teacher-forced with state noise and
// ridge (λ by validation); every trained readout is tested in both modes, one step ahead
// (teacher-forced: the desired pose fed back) and in free run (its own pose fed back), after the
// same short teacher-forced warm-up and on the same scored rows.
//
// Data: one recorded run of the environment, noisy sensors, resampled; rows
//   [offset, offset + train_samples)                    training
//   [offset + train_samples, ... + test_samples)        test
// of the matrices U (T x 17) and Y (T x outputs), row-major. With a CV grid the training rows are
// cut into cv.folds contiguous segments (one TrainingRun per fold, each starting from the zero
// state and discarding its first `washout` samples); without one the training rows are a single
// run. The test runs start from the zero state at the first test row (or, with "test_start":
// "training_state", from the last training state), are teacher-forced for `warmup` steps (not
// scored), and then the free run feeds back its own outputs — its first step from the warm-up's
// last state and the desired pose of that row — while the one-step run stays teacher-forced, to
// the last test row.
//
// The experiment JSON (common fields in experiment.h, blocks in common.h):
//   "environment": "e4", "simulation": {"steps": N}, "preprocessing": {...},
//   "protocol": { "train_samples", "test_samples", "offset", "washout", "warmup",
//                 "heading": "normalised" | "sincos" | "none", "test_mode": "free" | "teacher_forced",
//                 "feedback_noise": σ },
//   "reservoir": {...}, "readout": {...}
// plus, for faulty_sensors, "broken": { "k": [0, 1, ..., 17] }.
//
// The faulty-sensor kind's own test model (the substituted reservoir) is in faulty_sensors.h.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "rcnav/core/context.h"
#include "rcnav/core/json_read.h"
#include "rcnav/esn/readout.h"
#include "rcnav/esn/reservoir.h"
#include "rcnav/esn/trainer.h"
#include "rcnav/exp/common.h"
#include "rcnav/exp/experiment.h"
#include "rcnav/data/preprocess.h"

namespace rcnav::exp::loc {

enum class HeadingEncoding { kNormalised, kSinCos, kNone };

// The "protocol" block.
struct Protocol {
  int train_samples = 2400;  // resampled samples used for training (E4: 2400, E5: 5600)
  int test_samples = 1200;   // the following samples, tested in free run (E4: 1200, E5: 800)
  int offset = 0;            // samples skipped at the start of the stream
  int washout = 50;          // leading samples of every training segment whose states are not used
  int warmup = 50;           // leading teacher-forced test steps, not scored (the paper does not say)
  HeadingEncoding heading = HeadingEncoding::kNormalised;  // the paper: normalised heading
  bool free_run = true;      // "test_mode": the headline mode (metrics.nmse, the figures): free run
                             // (the paper); false: the one step. Both modes are always reported.
  double feedback_noise = 0.0;  // std of N(0, σ²) added to the training targets y_d, hence to the
                                // teacher-forced feedback (not in the paper; kind "localisation" only)
  bool continue_from_training = false;  // "test_start": "training_state": the test continues from
                                        // the last training state (rows contiguous, as the paper's test
                                        // set follows its training set); default "zero": zero state
                                        // at the first test row (kind "localisation" only)

  static Protocol from_json(const Json& j, const std::string& prefix = "protocol");
  Json to_json() const;  // canonical: every key
  bool operator==(const Protocol&) const = default;
};

// A localisation experiment's own fields, validated.
struct Config {
  std::string environment;         // bundled name or path
  SimulationConfig simulation;     // raw steps of the one recorded run
  PreprocessConfig preprocessing;  // sensor noise, resampling
  Protocol protocol;
  esn::ReservoirParams reservoir;  // inputs 17, outputs 3 (4 with sincos), feedback on
  esn::ReadoutOptions readout;     // features, ridge, λ grid
  int runs = 30;                   // reservoirs (the experiment's common field)
  std::uint64_t seed = 1;          // master seed (the experiment's common field)

  // Reads the blocks above from the experiment's top-level reader (common fields already read;
  // the caller reads its own extra keys and calls r.finish()).
  static Config parse(JsonReader& r, const Experiment& common);
  Json to_json() const;  // the blocks above, canonical
  // simulation, preprocessing, training and both tests (one step, free run) of every reservoir; `outputs`
  // trained outputs (the pose, or the pose and the sensors)
  Cost cost(const Experiment& e, int outputs = 0) const;
  bool operator==(const Config&) const = default;
};

// The prepared matrices of one experiment.
struct Data {
  data::PoseTransform pose;                 // world box of the environment -> [0, 1]
  HeadingEncoding heading = HeadingEncoding::kNormalised;
  std::vector<std::string> output_names;   // "x_norm", "y_norm", "heading_norm" | "heading_sin", ...
  int rows = 0;                            // T = train_samples + test_samples
  std::vector<double> u;                   // T x 17, the noisy resampled distance sensors
  std::vector<double> y;                   // T x outputs, the normalised pose targets
  int outputs = 0;
  int train_begin = 0, train_end = 0;      // row ranges in U and Y
  int test_begin = 0, test_end = 0;
  double sample_period = 1.0;              // raw steps per row
  std::int64_t raw_steps = 0;              // recorded raw steps
};

// Simulates, preprocesses and splits (Error naming "protocol.*" when the stream is too short).
Data prepare_data(const Config& cfg, ExecutionContext& ctx);

// The training runs of the training rows (segments = cv.folds with a λ grid, else 1).
// y_cols: the target matrix to train on (T x y_cols), u: T x 17.
std::vector<esn::TrainingRun> training_runs(const Config& cfg, const Data& data, const double* y, int y_cols);

// Reservoir parameters of the localisation reservoir (inputs 17, outputs, feedback on).
esn::ReservoirParams reservoir_params(const Config& cfg, int outputs);

// World-frame pose of a predicted output row (inverse of the normalisation; heading in radians).
struct WorldPose {
  double x = 0, y = 0, heading = 0;
};
WorldPose world_pose(const Data& data, const double* out_row);

// Errors of one run's free-run pose predictions (rows x pose outputs, row-major, the first
// `data.outputs` columns of rows with stride `stride`) against the desired rows.
struct PoseErrors {
  double nmse = 0;                 // the paper's NMSE: mean over the pose outputs
  std::vector<double> nmse_per_output;
  double position_error = 0;       // mean Euclidean distance in d.u.
  double heading_error_deg = 0;    // mean |wrapped heading difference|, degrees
};
PoseErrors pose_errors(const Data& data, const double* predicted, const double* desired, int rows, int stride);

// "environment" -> loaded sim::Environment bounds helpers for figures
std::string track_figure(const Json& result, const std::string& title);

}  // namespace rcnav::exp::loc
