#include "rcnav/server/jobs.h"

#include <chrono>
#include <exception>
#include <cstdio>
#include <thread>

#include "rcnav/core/text.h"

namespace rcnav::server {

namespace {

// What a job ran on, in a few words for job lists (the list leaves the request out): the
// experiment preset, or the environment / inline experiment's name, the model and the dataset.
std::string job_subject(const Json& request) {
  if (!request.is_object()) return "";
  auto str = [&](const char* key) -> std::string {
    auto it = request.find(key);
    return it != request.end() && it->is_string() ? it->get<std::string>() : "";
  };
  if (std::string p = str("preset"); !p.empty()) return p;
  std::string out;
  auto add = [&](const std::string& part) {
    if (part.empty()) return;
    if (!out.empty()) out += " on ";
    out += part;
  };
  add(str("environment"));
  if (auto c = request.find("config"); c != request.end() && c->is_object())
    if (auto n = c->find("name"); n != c->end() && n->is_string()) add(n->get<std::string>());
  add(str("model"));
  add(str("dataset"));
  return out;
}

}  // namespace

Json job_json(const JobRecord& j, bool with_request) {
  Json o = {{"id", j.id},
            {"kind", j.kind},
            {"subject", printable(job_subject(j.request))},
            {"state", job_state_name(j.state)},
            {"url", "/v1/jobs/" + j.id},
            {"result_url", "/v1/jobs/" + j.id + "/result"},
            {"attempts", j.attempts},
            {"progress", {{"stage", j.stage}, {"fraction", j.fraction}}}};
  Json t = {{"created_at", j.created_at}};
  if (j.started_at > 0) {
    t["started_at"] = j.started_at;
    t["queued_s"] = j.started_at - j.created_at;
  }
  if (j.finished_at > 0) {
    t["finished_at"] = j.finished_at;
    if (j.started_at > 0) t["run_s"] = j.finished_at - j.started_at;
  } else if (j.started_at > 0) {
    t["run_s"] = now_seconds() - j.started_at;
  }
  o["timings"] = t;
  o["metrics"] = j.metrics;
  o["error"] = j.error;
  o["estimate"] = j.estimate;
  if (with_request) o["request"] = j.request;
  return o;
}

namespace {

// A running job that a shutdown stops: queued again for the next start, its work discarded; an
// operator's stop is not a failed attempt (--max-attempts counts crashes and kills).
JobRecord stopped_by_shutdown(JobRecord rec) {
  rec.state = JobState::kQueued;
  rec.stage = "requeued";
  rec.fraction = 0;
  rec.started_at = rec.finished_at = 0;
  rec.attempts = std::max(0, rec.attempts - 1);
  return rec;
}

}  // namespace

JobManager::JobManager(const ServiceOptions& options, Store& store) : opt_(options), store_(store) {
  buckets_ = {0.1, 0.5, 1, 5, 10, 30, 60, 300, 1800};
  bucket_counts_.assign(buckets_.size() + 1, 0);
}

JobManager::~JobManager() { shutdown(0); }

void JobManager::log(const JobRecord& j, const char* what, const std::string& extra) {
  if (!opt_.log_jobs) return;
  std::fprintf(stderr, "job %s kind=%s %s%s%s\n", j.id.c_str(), j.kind.c_str(), what, extra.empty() ? "" : " ",
               extra.c_str());
}

void JobManager::start() {
  std::lock_guard<std::mutex> lock(mu_);
  if (started_) return;
  started_ = true;
  recover_running();
  recover_queued();
  end_stale_launches(opt_.data_dir);  // sweeps launched by an earlier process (--sweep-launcher)
  if (int n = store_.remove_orphan_files(); n > 0 && opt_.log_jobs)
    std::fprintf(stderr, "store: removed %d temporary or orphan file(s) of interrupted jobs\n", n);
  stop_ = false;
  abandoned_ = 0;
  accepting_ = true;
  int n = std::max(1, opt_.workers);
  for (int w = 0; w < n; ++w) workers_.emplace_back([this, w] { worker_loop(w); });
  monitor_ = std::thread([this] { monitor_loop(); });
}

// Time limits of the running jobs (every 0.2 s) and the finished records the store could not
// take yet (every second).
void JobManager::monitor_loop() {
  std::unique_lock<std::mutex> lock(mu_);
  double last_flush = 0;
  while (!stop_) {
    monitor_cv_.wait_for(lock, std::chrono::milliseconds(200));
    if (stop_) break;
    const double now = now_seconds();
    if (opt_.limits.max_job_seconds > 0)
      for (auto& [id, a] : active_)
        if (a->running && !a->cancel && now - a->running_since > opt_.limits.max_job_seconds) {
          a->timed_out = true;
          a->cancel = true;
          log(a->rec, "time limit", "(stopping it)");
        }
    if (!unsaved_.empty() && now - last_flush >= 1.0) {
      last_flush = now;
      flush_unsaved_locked();
    }
  }
}

// mu_ held
void JobManager::flush_unsaved_locked() {
  for (auto it = unsaved_.begin(); it != unsaved_.end();) {
    try {
      store_.finish_job(it->second, nullptr);
      log(it->second, "stored", "(the store takes writes again)");
      it = unsaved_.erase(it);
    } catch (const std::exception&) {
      return;  // still full: the next round
    }
  }
}

// jobs that were running when the previous process stopped
void JobManager::recover_running() {
  for (JobRecord j : store_.jobs_in_state(JobState::kRunning)) {
    // what the interrupted run stored is incomplete: its datasets and models go
    if (int n = store_.delete_artifacts_of_job(j.id); n > 0) log(j, "cleaned", std::to_string(n) + " artifact(s) of the interrupted run removed");
    if (opt_.interrupted == InterruptedPolicy::kRequeue && j.attempts >= opt_.max_attempts) {
      j.state = JobState::kFailed;
      j.finished_at = now_seconds();
      j.error = {{"code", "too_many_attempts"},
                 {"message", "the server stopped while the job was running, " + std::to_string(j.attempts) +
                                 " time(s); it is not started again (--max-attempts " +
                                 std::to_string(opt_.max_attempts) + ")"},
                 {"field", ""}};
      store_.update_job(j);
      log(j, "failed", "(interrupted " + std::to_string(j.attempts) + " times)");
    } else if (opt_.interrupted == InterruptedPolicy::kFail) {
      j.state = JobState::kFailed;
      j.finished_at = now_seconds();
      j.error = {{"code", "interrupted"}, {"message", "the server stopped while the job was running"}, {"field", ""}};
      store_.update_job(j);
      log(j, "failed", "(interrupted by a server stop)");
    } else {
      j.state = JobState::kQueued;
      j.stage = "requeued";
      j.fraction = 0;
      store_.update_job(j);
      log(j, "requeued", "(interrupted by a server stop)");
    }
  }
}

// every queued job goes back into the queue, oldest first (the capacity applies to new ones),
// its stored canonical request parsed into the typed one again
void JobManager::recover_queued() {
  for (JobRecord j : store_.jobs_in_state(JobState::kQueued)) {
    auto a = std::make_shared<Active>();
    try {
      a->request = parse_job(j.request, JobContext{opt_.limits, store_});
    } catch (const Error& e) {
      j.state = JobState::kFailed;
      j.finished_at = now_seconds();
      j.error = {{"code", error_code_name(e.code())},
                 {"message", "the stored request no longer parses: " + e.message()},
                 {"field", e.field()}};
      store_.finish_job(j, nullptr);
      log(j, "failed", "(stored request: " + e.message() + ")");
      continue;
    }
    a->rec = j;
    active_[j.id] = a;
    queue_.push_back(j.id);
  }
}

JobRecord JobManager::submit(const PreparedJob& job) {
  JobRecord j;
  j.id = new_id("job");
  j.kind = job.request->kind();
  j.state = JobState::kQueued;
  j.request = job.request->to_json();
  j.estimate = job.estimate.to_json();
  j.created_at = now_seconds();
  if (const double free = static_cast<double>(store_.free_bytes()); free < opt_.min_free_bytes)
    throw Error(ErrorCode::kStorageFull, "",
                "the data directory's device has " + format_bytes(free) + " free, less than the " +
                    format_bytes(opt_.min_free_bytes) + " this server keeps for its jobs (--min-free-disk); retry "
                    "when space is freed");
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (!accepting_) throw ShuttingDown();
    if (static_cast<int>(queue_.size()) >= opt_.queue_capacity) throw QueueFull();
    store_.insert_job(j);
    auto a = std::make_shared<Active>();
    a->rec = j;
    a->request = job.request;
    active_[j.id] = a;
    queue_.push_back(j.id);
    log(j, "queued");
  }
  cv_.notify_one();
  return j;
}

std::optional<JobRecord> JobManager::get(const std::string& id) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = active_.find(id);
    if (it != active_.end()) return it->second->rec;
    auto u = unsaved_.find(id);
    if (u != unsaved_.end()) return u->second;
  }
  return store_.get_job(id);
}

std::optional<std::string> JobManager::partial(const std::string& id) {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = active_.find(id);
  if (it == active_.end() || !it->second->running || !it->second->partial) return std::nullopt;
  return *it->second->partial;
}

JobRecord JobManager::cancel(const std::string& id) {
  std::unique_lock<std::mutex> lock(mu_);
  auto it = active_.find(id);
  if (it == active_.end()) {
    lock.unlock();
    auto j = store_.get_job(id);
    if (!j) throw Error(ErrorCode::kNotFound, "id", "no job with id '" + id + "'");
    throw AlreadyFinished("job " + id + " already " + job_state_name(j->state));
  }
  std::shared_ptr<Active> a = it->second;
  // finished, its worker not yet back for the next job: as finished as one no longer active
  if (is_terminal(a->rec.state)) throw AlreadyFinished("job " + id + " already " + job_state_name(a->rec.state));
  a->user_cancel = true;
  a->cancel = true;
  if (!a->running) {
    // still queued: cancelled at once
    for (auto q = queue_.begin(); q != queue_.end(); ++q)
      if (*q == id) {
        queue_.erase(q);
        break;
      }
    a->rec.state = JobState::kCancelled;
    a->rec.finished_at = now_seconds();
    a->rec.stage = "cancelled";
    store_.finish_job(a->rec, nullptr);
    active_.erase(it);
    log(a->rec, "cancelled", "(while queued)");
  }
  return a->rec;
}

void JobManager::worker_loop(int w) {
  int threads = opt_.job_threads;
  if (threads <= 0) {
    int cores = static_cast<int>(std::thread::hardware_concurrency());
    threads = std::max(1, cores / std::max(1, opt_.workers));
  }
  ExecutionContext ctx(threads);
  for (;;) {
    std::shared_ptr<Active> a;
    JobRecord start;
    {
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait(lock, [&] { return stop_ || !queue_.empty(); });
      if (stop_) return;
      std::string id = queue_.front();
      queue_.pop_front();
      a = active_.at(id);
      a->running = true;
      a->running_since = now_seconds();
      start = a->rec;
      ++running_;
    }
    start.state = JobState::kRunning;
    start.started_at = now_seconds();
    start.finished_at = 0;
    start.attempts += 1;
    start.stage = "start";
    start.fraction = 0;
    start.error = Json();
    start.metrics = Json();
    // stored before it is visible (GET shows "queued" until then: a kill -9 in between leaves the
    // attempt uncounted, as the store says); a store that cannot be written must not end the
    // worker thread (and with it the process), nor leave the job "running": the job fails, and
    // its record waits in memory for the store
    std::exception_ptr store_error;
    try {
      store_.update_job(start);
    } catch (...) {
      store_error = std::current_exception();
    }
    const bool started = !store_error;
    {
      std::lock_guard<std::mutex> lock(mu_);
      a->rec = start;
      if (store_error) {
        try {
          std::rethrow_exception(store_error);
        } catch (const std::exception& e) {
          fail_unsaved_locked(a, e);
        }
      }
    }
    if (started) {
      log(a->rec, "running", "worker=" + std::to_string(w) + " threads=" + std::to_string(ctx.threads()));
      run_one(a, ctx);
    }
    {
      std::lock_guard<std::mutex> lock(mu_);
      --running_;
      active_.erase(a->rec.id);
    }
    idle_cv_.notify_all();
  }
}

void JobManager::run_one(const std::shared_ptr<Active>& a, ExecutionContext& ctx) {
  JobEnv env;
  env.store = &store_;
  env.ctx = &ctx;
  env.cancel = &a->cancel;
  env.job_id = a->rec.id;
  env.reservoir_steps = &reservoir_steps_;
  env.sim_steps = &sim_steps_;
  env.sweep_launcher = opt_.sweep_launcher;
  env.self_exe = opt_.self_exe;
  env.limits = limits_to_json(opt_.limits);
  env.progress = [this, a](std::string_view stage, double f) {
    JobRecord snapshot;
    bool flush = false;
    {
      std::lock_guard<std::mutex> lock(mu_);
      a->rec.stage = std::string(stage);
      a->rec.fraction = std::min(1.0, std::max(0.0, f));
      double now = now_seconds();
      if (now - a->last_flush > 1.0) {
        a->last_flush = now;
        snapshot = a->rec;
        flush = true;
      }
    }
    if (flush) {
      try {
        store_.update_job(snapshot);  // so a crash shows how far the job got
      } catch (const std::exception& e) {
        std::fprintf(stderr, "job %s: progress not stored: %s\n", snapshot.id.c_str(), e.what());
      }
    }
  };
  env.partial = [this, a](const Json& doc) {
    auto text = std::make_shared<const std::string>(doc.dump());
    std::lock_guard<std::mutex> lock(mu_);
    a->partial = std::move(text);
  };
  std::int64_t steps0 = reservoir_steps_.load();
  std::optional<JobOutput> out;
  Json error;
  bool cancelled = false;
  try {
    out = a->request->run(env);
  } catch (const Error& e) {
    if (e.code() == ErrorCode::kCancelled) cancelled = true;
    else error = {{"code", error_code_name(e.code())}, {"message", e.message()}, {"field", e.field()}};
  } catch (const std::exception& e) {
    error = {{"code", "internal"}, {"message", e.what()}, {"field", ""}};
  } catch (...) {
    error = {{"code", "internal"}, {"message", "unknown error"}, {"field", ""}};
  }
  if (out && a->cancel.load() && !a->timed_out) cancelled = true;  // finished just as it was cancelled
  if (a->timed_out) {  // stopped by the monitor: its work so far is discarded
    out.reset();
    cancelled = false;
    char buf[160];
    std::snprintf(buf, sizeof buf, "the job ran longer than the server's limit of %g s (--max-job-seconds) and was stopped",
                  opt_.limits.max_job_seconds);
    error = {{"code", "time_limit"}, {"message", buf}, {"field", ""}};
  }
  std::lock_guard<std::mutex> lock(mu_);
  if (a->abandoned) return;  // shutdown gave up waiting and re-queued it in the store already
  try {
    if (finish_run(a, out, error, cancelled))
      count_duration(a->rec.finished_at - a->rec.started_at, reservoir_steps_.load() - steps0);
  } catch (const std::exception& e) {
    fail_unsaved_locked(a, e);
  }
}

// A job whose final state the store refused (a full device): it fails with the store's error,
// its artifacts go (freeing what they took), and the record waits in unsaved_ until the store
// takes it (monitor_loop); GET shows it meanwhile. mu_ held.
void JobManager::fail_unsaved_locked(const std::shared_ptr<Active>& a, const std::exception& e) {
  JobRecord rec = a->rec;
  const Error* err = dynamic_cast<const Error*>(&e);
  rec.state = JobState::kFailed;
  rec.stage = "failed";
  rec.finished_at = now_seconds();
  rec.metrics = Json();
  rec.error = {{"code", err ? error_code_name(err->code()) : "io_error"},
               {"message", std::string("the job's state could not be stored: ") + (err ? err->message() : e.what())},
               {"field", ""}};
  try {
    store_.delete_artifacts_of_job(rec.id);
  } catch (const std::exception&) {
  }
  a->rec = rec;
  try {
    store_.finish_job(rec, nullptr);
    log(rec, "failed", "error=" + dump_json(rec.error));
  } catch (const std::exception& e2) {
    unsaved_[rec.id] = rec;
    log(rec, "failed", std::string("(not stored yet: ") + e2.what() + ")");
  }
}

bool JobManager::finish_run(const std::shared_ptr<Active>& a, std::optional<JobOutput>& out, const Json& error,
                            bool cancelled) {
  JobRecord rec = a->rec;
  rec.finished_at = now_seconds();
  const char* what;
  if (cancelled && !a->user_cancel) {
    // shutdown: back to the queue for the next start (its work so far is discarded)
    rec = stopped_by_shutdown(rec);
    store_.update_job(rec);
    a->rec = rec;
    log(rec, "requeued", "(server shutdown)");
    return false;
  }
  if (cancelled) {
    rec.state = JobState::kCancelled;
    rec.stage = "cancelled";
    store_.delete_artifacts_of_job(rec.id);  // a job that did not finish leaves no datasets or models
    store_.finish_job(rec, nullptr);
    what = "cancelled";
  } else if (out) {
    rec.state = JobState::kSucceeded;
    rec.stage = "done";
    rec.fraction = 1.0;
    rec.metrics = out->metrics;
    Json result = std::move(out->result);
    result["job"] = {{"id", rec.id}, {"kind", rec.kind}};
    store_.finish_job(rec, &result);
    what = "succeeded";
  } else {
    rec.state = JobState::kFailed;
    rec.error = error;
    store_.delete_artifacts_of_job(rec.id);
    store_.finish_job(rec, nullptr);
    what = "failed";
  }
  a->rec = rec;
  char extra[64];
  std::snprintf(extra, sizeof extra, "duration=%.3fs", rec.finished_at - rec.started_at);
  std::string msg = extra;
  if (!rec.error.is_null()) msg += " error=" + dump_json(rec.error);
  log(rec, what, msg);
  return true;
}

// the duration histogram and the reservoir step rate (mu_ held)
void JobManager::count_duration(double dur, std::int64_t steps) {
  duration_sum_ += dur;
  ++duration_count_;
  for (std::size_t b = 0; b < buckets_.size(); ++b)
    if (dur <= buckets_[b]) ++bucket_counts_[b];
  ++bucket_counts_.back();
  if (steps > 0 && dur > 0) last_rate_ = static_cast<double>(steps) / dur;
}

void JobManager::shutdown(double grace_s) {
  {
    std::unique_lock<std::mutex> lock(mu_);
    if (!started_) return;
    accepting_ = false;
    // let the running jobs finish within the grace period; queued ones stay queued in the store
    queue_.clear();
    idle_cv_.wait_for(lock, std::chrono::duration<double>(std::max(0.0, grace_s)), [&] { return running_ == 0; });
    // the rest: cancel (they go back to "queued" in the store)
    for (auto& [id, a] : active_)
      if (a->running) a->cancel = true;
    // a stage that polls no cancel flag (a dataset being compressed) gets one more second; then
    // the job is re-queued in the store here and its worker abandoned (the process is ending)
    idle_cv_.wait_for(lock, std::chrono::seconds(1), [&] { return running_ == 0; });
    for (auto& [id, a] : active_)
      if (a->running && !a->abandoned) {
        a->abandoned = true;
        ++abandoned_;
        JobRecord rec = stopped_by_shutdown(a->rec);
        try {
          store_.update_job(rec);
          log(rec, "requeued", "(server shutdown; the grace period is over)");
        } catch (const std::exception& e) {
          log(rec, "not requeued", e.what());  // found "running" at the next start: re-queued then
        }
      }
    flush_unsaved_locked();
    stop_ = true;
  }
  cv_.notify_all();
  monitor_cv_.notify_all();
  if (monitor_.joinable()) monitor_.join();
  std::vector<std::thread> left;
  {
    std::lock_guard<std::mutex> lock(mu_);
    for (auto& t : workers_) left.push_back(std::move(t));
    workers_.clear();
  }
  for (auto& t : left) {
    if (abandoned_ > 0) t.detach();  // the caller ends the process (rcnav serve: _exit)
    else t.join();
  }
  std::lock_guard<std::mutex> lock(mu_);
  if (abandoned_ == 0) active_.clear();
  started_ = false;
}

JobManager::Health JobManager::health() {
  Health h;
  h.storage_error = store_.storage_error();
  h.free_bytes = store_.free_bytes();
  h.low_space = static_cast<double>(h.free_bytes) < opt_.min_free_bytes;
  std::lock_guard<std::mutex> lock(mu_);
  h.unsaved = static_cast<int>(unsaved_.size());
  return h;
}

JobStats JobManager::stats() {
  JobStats s;
  for (JobState st : {JobState::kQueued, JobState::kRunning, JobState::kSucceeded, JobState::kFailed,
                      JobState::kCancelled})
    s.by_state[job_state_name(st)] = store_.count_jobs(st);
  std::lock_guard<std::mutex> lock(mu_);
  s.queued = static_cast<std::int64_t>(queue_.size());
  s.running = running_;
  s.duration_buckets = buckets_;
  s.duration_counts = bucket_counts_;
  s.duration_sum = duration_sum_;
  s.duration_count = duration_count_;
  s.reservoir_steps = reservoir_steps_.load();
  s.sim_steps = sim_steps_.load();
  s.reservoir_steps_per_second = last_rate_;
  s.workers = std::max(1, opt_.workers);
  s.queue_capacity = opt_.queue_capacity;
  return s;
}

}  // namespace rcnav::server
