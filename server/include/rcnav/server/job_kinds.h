// rcnav/server/job_kinds.h — what a job of each kind is: its request, its validation, its work.
//
// A job request is a JSON object {"kind": K, ...fields of K}; prepare_job() validates it strictly
// at submission (unknown fields, wrong types, out-of-range values, unknown ids -> rcnav::Error
// naming the field; requests over the service's Limits -> Error(kLimit)) and returns the
// normalised request that is stored with the job and later run by run_job() on a worker.
//
// Kinds (fields; defaults in brackets):
//   experiment  "preset": name | "config": {experiment}, "runs": override [the experiment's]
//   simulate    "environment": name, "seed" [1], "steps" [20000] | "episodes" [0], "robots" [1],
//               "sensor_noise": bool [false]
//               -> one stored dataset per robot; the result holds the trajectories
//   train       "dataset": id, "inputs": [channel] [["distance","colour"]], "outputs": [channel]
//               [["x_norm","y_norm"]], "reservoir": ReservoirParams [size 400], "features":
//               FeatureSpec, "lambda" [1e-6], "cv": CvOptions [none: the fixed lambda; given: the
//               rows are cut into `folds` contiguous runs and lambda is chosen by k-fold CV],
//               "washout" [100], "begin" [0], "end" [all rows]
//               -> a stored model and its training metrics
//   evaluate    "model": id, "dataset": id, "mode": "free" | "teacher_forced" [teacher_forced],
//               "warmup" [100], "begin" [0], "end" [all rows], "broken_sensors": [j] []
//               -> metrics, predictions next to the desired outputs
//   dream       "model": id, "dataset": id, "prefix" [500] teacher-forced rows, "steps" [1000]
//               free-run rows -> the generated outputs (and the generated path when the model
//               predicts x_norm / y_norm) next to the real ones
// Channels are the names of sim::channel_matrix (x_norm / y_norm use the environment's box).
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "rcnav/core/context.h"
#include "rcnav/core/json_read.h"
#include "rcnav/server/options.h"
#include "rcnav/server/store.h"

namespace rcnav::esn {
struct FreeRunTrainingOptions;  // rcnav/esn/trainer.h (not included: Eigen after httplib's resolv.h
                                // breaks on its `_res` macro)
}  // namespace rcnav::esn

namespace rcnav::server {

// What a running job may use.
struct JobEnv {
  Store* store = nullptr;
  ExecutionContext* ctx = nullptr;                // the worker's own threads
  const std::atomic<bool>* cancel = nullptr;      // set by DELETE /v1/jobs/{id} or shutdown
  std::function<void(std::string_view stage, double fraction)> progress;
  std::string job_id;
  std::atomic<std::int64_t>* reservoir_steps = nullptr;  // counter of reservoir steps (x runs)
  std::atomic<std::int64_t>* sim_steps = nullptr;        // counter of robot steps

  void report(std::string_view stage, double f) const {
    if (progress) progress(stage, f);
  }
  void check_cancel() const;  // Error(kCancelled) when the flag is set
};

struct JobOutput {
  Json metrics = Json::object();  // the summary shown by GET /v1/jobs/{id}
  Json result = Json::object();   // the full document of GET /v1/jobs/{id}/result
};

std::vector<std::string> job_kind_names();

// Validates a POST /v1/jobs body and returns the normalised request (see above).
Json prepare_job(const Json& body, const Limits& limits, Store& store);
// Runs a prepared request. Throws rcnav::Error (kCancelled when cancelled).
JobOutput run_job(const Json& request, const JobEnv& env);

// Geometry of an environment for plots: bounds, walls, objects, locations, protocol.
Json environment_json(const std::string& name);

// internal: the model kinds (server/src/model_jobs.cc)
Json prepare_train(JsonReader& r, const Limits& limits, Store& store);
Json prepare_evaluate(JsonReader& r, const Limits& limits, Store& store);
Json prepare_dream(JsonReader& r, const Limits& limits, Store& store);
JobOutput run_train(const Json& request, const JobEnv& env);
JobOutput run_evaluate(const Json& request, const JobEnv& env);
JobOutput run_dream(const Json& request, const JobEnv& env);

// Caps readout free-run training (trainer.h) against the limits: rounds <= max_free_run_rounds (a
// tenth of it with validate_candidates) and horizon <= 10 x anchor_every (a round runs at most 10x
// the training steps). 422 naming the field.
void check_free_run_training_limits(const esn::FreeRunTrainingOptions& o, const Limits& limits,
                                    const std::string& field);

// Thins a series to at most `max_points` points (every k-th, keeping the last) for plots.
std::vector<double> thin(const std::vector<double>& v, std::size_t max_points);

}  // namespace rcnav::server
