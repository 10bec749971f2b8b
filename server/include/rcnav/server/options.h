// rcnav/server/options.h — configuration of the job service (`rcnav serve`).
//
// ServiceOptions is filled from the command line (server/cli/cmd_serve.cc) or by a test, and
// checked once by validate() before anything starts. Limits are the resource caps that every
// job request is checked against at submission: each size field of a request against its cap,
// and the job's estimated work and memory (job_kinds.h) against max_job_work / max_job_memory
// (a request over a limit is a 422 naming the field; a body over max_body_bytes is a 413).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace rcnav::server {

// Resource caps applied to every submitted job.
struct Limits {
  std::size_t max_body_bytes = 4u << 20;  // largest request body (413 above)
  std::size_t max_dataset_bytes = 256u << 20;  // largest dataset file of POST /v1/datasets (413 above)
  int max_reservoir_size = 5000;          // largest reservoir N in a train/experiment job
  std::int64_t max_steps = 1'000'000;     // largest number of raw simulator / reservoir steps per run
                                          // (simulate, train/evaluate rows, dream, an experiment's simulation.steps)
  std::int64_t max_total_steps = 2'000'000;  // largest robots x steps of a simulate job (~0.9-1.8 KB per row)
  int max_runs = 100;                     // largest "runs" (reservoirs) of an experiment job
  int max_robots = 64;                    // largest number of robots in a simulate job
  int max_free_run_rounds = 50;           // largest readout free_run_training.rounds of a train/experiment job
  int max_list = 200;                     // largest page size of the list routes
  // the estimate of a job (rcnav::Cost from its typed config) must stay within these
  double max_job_work = 1e12;             // estimated floating-point operations (~7-17 min at the
                                          // 1-2.4e9 flop/s measured on 2 busy cores)
  double max_job_memory = 4e9;            // estimated peak bytes of the job's data
  // size fields without a flag of their own
  int max_cv_lambdas = 100;               // λ candidates of readout.cv (train and experiment jobs)
  int max_cv_folds = 20;                  // readout.cv.folds
  int max_channels = 256;                 // names in a train job's inputs / outputs (a memory task: one per delay)
  int max_episodes = 10000;               // episodes of a simulate job, an experiment's simulation.episodes
  // a job running longer fails with code "time_limit" and frees its worker (0: no limit)
  double max_job_seconds = 3600;
};

// Limits as JSON, each field by its name ({"max_reservoir_size": 5000, ...}): what the service
// passes to the sweeps it launches (rcnav sweep --limits FILE). from_json reads an object of
// some of the fields (the rest keep their defaults); Error naming "limits.<field>" otherwise.
}  // namespace rcnav::server
#include "rcnav/core/json_read.h"
namespace rcnav::server {
Json limits_to_json(const Limits& l);
Limits limits_from_json(const Json& j);

// What happens at start-up to a job that was running when the previous process died.
enum class InterruptedPolicy { kRequeue, kFail };

struct ServiceOptions {
  std::string host = "127.0.0.1";  // bind address (loopback by default)
  int port = 8080;                 // 0 = any free port (see Service::port())
  std::string data_dir = "rcnav-data";  // SQLite store, datasets and models live here
  std::string web_dir;             // static files served at / (empty: no web page)
  std::string token;               // bearer token required on every route but /healthz (empty: none)
  int workers = 1;                 // jobs running at once (the bounded worker pool)
  int job_threads = 0;             // threads of each job's ExecutionContext (0: cores / workers)
  int http_threads = 128;          // connections served at once: one thread each, started on demand
                                   // and ended after 30 s idle; more connections wait for one
  int read_timeout_s = 5;          // a client silent this long while sending a request is dropped
  int write_timeout_s = 5;         // a client not reading its answer this long is dropped
  int keep_alive_timeout_s = 5;    // an idle keep-alive connection is closed after this long
  int keep_alive_max_requests = 100;  // requests on one connection before it is closed
  std::vector<std::string> allow_hosts;    // Host names served besides IP literals and localhost
  std::vector<std::string> allow_origins;  // other origins whose pages may call the API (CORS)
  int queue_capacity = 64;         // queued (not yet running) jobs before 429
  int retry_after_s = 5;           // Retry-After of a 429 / 503
  double shutdown_grace_s = 10.0;  // on stop: how long running jobs may finish before being re-queued
  InterruptedPolicy interrupted = InterruptedPolicy::kRequeue;  // jobs found running at start-up
  int max_attempts = 3;            // starts of one job (across restarts) before it fails for good
  double min_free_bytes = 100e6;   // new jobs get 507 while the data directory's device has less free
  bool log_requests = true;        // one line per request on stderr
  bool log_jobs = true;            // one line per job transition on stderr
  Limits limits;
  // a command line that runs `rcnav sweep` over MPI ranks (`mpirun -np 4 --hostfile H`, an
  // `srun` line): sweep jobs are handed to it (docs/scaling.md); empty: they run in the worker
  std::string sweep_launcher;
  std::string self_exe;            // the rcnav program the launcher starts (/proc/self/exe)

  // throws rcnav::Error naming the option ("workers", "limits.max_steps", ...)
  void validate() const;
};

}  // namespace rcnav::server
