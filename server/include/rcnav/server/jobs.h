// rcnav/server/jobs.h — the bounded worker pool that runs jobs, separate from the HTTP threads.
//
// States: queued -> running -> succeeded | failed | cancelled; queued -> cancelled.
// Every transition is written to the Store before it is visible, and logged as one line.
// A job that is running when the manager stops (shutdown after the grace period) has its cancel
// flag set and goes back to "queued" in the store, so the next start runs it again; a job found
// "running" at start-up (the process died) loses what it stored and is re-queued or failed per
// InterruptedPolicy, and fails for good once it was started max_attempts times. A job running
// longer than limits.max_job_seconds is stopped and fails with code "time_limit". A failed or
// cancelled job leaves no datasets or models. When the store refuses a job's final state (a full
// device), the job fails with that error and its record is kept in memory, retried every second.
// A submitted job keeps its typed request (job_kinds.h) in memory until it finishes; the stored
// canonical request is parsed again only for the jobs start() recovers from the store (a stored
// request that no longer parses fails its job with that error).
//
// Each worker owns one ExecutionContext (ServiceOptions::job_threads threads) made at start-up;
// the engine parallelises inside a job. The queue holds at most queue_capacity jobs: submit()
// throws QueueFull beyond it (the HTTP layer answers 429 with Retry-After).
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "rcnav/server/job_kinds.h"
#include "rcnav/server/options.h"
#include "rcnav/server/store.h"

namespace rcnav::server {

struct QueueFull : std::runtime_error {
  QueueFull() : std::runtime_error("the job queue is full") {}
};
struct ShuttingDown : std::runtime_error {
  ShuttingDown() : std::runtime_error("the server is shutting down") {}
};
// DELETE of a job that already finished
struct AlreadyFinished : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Counters for /metrics.
struct JobStats {
  std::int64_t queued = 0, running = 0;           // now
  std::map<std::string, std::int64_t> by_state;   // all jobs in the store, by state
  std::vector<double> duration_buckets;           // upper bounds (seconds) of the histogram
  std::vector<std::int64_t> duration_counts;      // cumulative counts per bucket (+Inf last)
  double duration_sum = 0;
  std::int64_t duration_count = 0;
  std::int64_t reservoir_steps = 0, sim_steps = 0;  // totals since start
  double reservoir_steps_per_second = 0;            // of the last job that ran a reservoir
  int workers = 0, queue_capacity = 0;
};

// The folders and process groups of sweeps an earlier process of the service launched
// (launched/<job>/ of the data directory; launched_sweep.cc): ended and removed at start-up.
void end_stale_launches(const std::string& data_dir);

class JobManager {
 public:
  JobManager(const ServiceOptions& options, Store& store);
  ~JobManager();  // shutdown(0) if still running

  // Recovers the store (interrupted jobs, queued jobs) and starts the workers.
  void start();
  // Queues a prepared request (see job_kinds.h); returns the new job. Throws QueueFull, ShuttingDown.
  JobRecord submit(const PreparedJob& job);
  // The job with live progress; nullopt when unknown.
  std::optional<JobRecord> get(const std::string& id);
  // A running job's latest partial result (JobEnv::publish, serialised); nullopt when the job is
  // not running or has published none.
  std::optional<std::string> partial(const std::string& id);
  // Cancels a queued job at once, a running one at its next step (the returned record shows the
  // state at the time of the call). Error(kNotFound) when unknown; AlreadyFinished when terminal.
  JobRecord cancel(const std::string& id);
  // Stops taking jobs, waits up to grace_s for the running ones, then cancels and re-queues them.
  // A job still running one second after the grace period (in a stage that polls no cancel
  // flag) is re-queued in the store and its worker detached: abandoned() > 0 then, and the
  // caller must end the process without running destructors (rcnav serve calls _exit).
  void shutdown(double grace_s);
  int abandoned() const { return abandoned_.load(); }
  bool accepting() const { return accepting_.load(); }
  JobStats stats();
  // The store's state for /healthz: a write refused for want of space (until one succeeds),
  // finished jobs whose final state waits for the store, the device's free bytes.
  struct Health {
    std::string storage_error;
    int unsaved = 0;
    std::uint64_t free_bytes = 0;
    bool low_space = false;  // free_bytes < ServiceOptions::min_free_bytes: new jobs get 507
    bool degraded() const { return !storage_error.empty() || unsaved > 0 || low_space; }
  };
  Health health();

 private:
  struct Active {
    JobRecord rec;
    JobRequestPtr request;     // the typed request that runs
    std::atomic<bool> cancel{false};
    bool running = false;
    double running_since = 0;  // when a worker took it: the time limit's clock (rec.started_at is set later)
    bool user_cancel = false;  // cancel came from DELETE (not from shutdown)
    std::atomic<bool> timed_out{false};  // cancel came from the monitor (--max-job-seconds)
    bool abandoned = false;    // shutdown re-queued it in the store and stopped waiting
    double last_flush = 0;     // last progress write to the store
    std::shared_ptr<const std::string> partial;  // JobEnv::publish's latest document
  };
  void worker_loop(int w);
  void run_one(const std::shared_ptr<Active>& a, ExecutionContext& ctx);
  void log(const JobRecord& j, const char* what, const std::string& extra = "");
  void recover_running();
  void recover_queued();
  // a finished run: the record's final state, stored; false when shutdown re-queued it
  bool finish_run(const std::shared_ptr<Active>& a, std::optional<JobOutput>& out, const Json& error, bool cancelled);
  void count_duration(double seconds, std::int64_t reservoir_steps);
  void monitor_loop();
  void flush_unsaved_locked();
  void fail_unsaved_locked(const std::shared_ptr<Active>& a, const std::exception& e);

  ServiceOptions opt_;
  Store& store_;
  std::mutex mu_;
  std::condition_variable cv_, idle_cv_, monitor_cv_;
  std::thread monitor_;
  std::map<std::string, JobRecord> unsaved_;  // finished, not yet in the store (full device)
  std::atomic<int> abandoned_{0};
  std::deque<std::string> queue_;
  std::map<std::string, std::shared_ptr<Active>> active_;  // queued or running
  std::vector<std::thread> workers_;
  std::atomic<bool> accepting_{false};
  bool stop_ = false;
  int running_ = 0;
  bool started_ = false;
  // metrics
  std::vector<double> buckets_;
  std::vector<std::int64_t> bucket_counts_;
  double duration_sum_ = 0;
  std::int64_t duration_count_ = 0;
  std::atomic<std::int64_t> reservoir_steps_{0}, sim_steps_{0};
  double last_rate_ = 0;
};

// JSON view of a job for the API ({"id", "kind", "state", "url", "progress", "timings", ...}).
Json job_json(const JobRecord& j, bool with_request = true);

}  // namespace rcnav::server
