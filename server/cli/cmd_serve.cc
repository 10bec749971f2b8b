// `rcnav serve`: the HTTP job service (REST API, durable jobs, web page) until SIGINT / SIGTERM.
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <thread>

#include "command.h"
#include "rcnav/core/data_dir.h"
#include "rcnav/core/error.h"
#include "rcnav/server/service.h"

namespace {

const char* kUsage =
    "usage: rcnav serve [--host 127.0.0.1] [--port 8080] [--data-dir DIR] [--workers N] [--token T] ...\n\n"
    "Runs the job service: POST /v1/jobs (simulate, train, evaluate, dream, experiment), GET /v1/jobs/{id},\n"
    "results, datasets, models, /healthz, /metrics, /v1/openapi.json and the web page at /.\n"
    "Jobs, results, datasets and models are kept in DIR (SQLite) and survive a restart. SIGINT/SIGTERM\n"
    "stops taking jobs, lets running jobs finish for --grace seconds (then re-queues them) and exits.\n\n"
    "  --host H             bind address (default 127.0.0.1; 0.0.0.0 to listen on every interface)\n"
    "  --port P             TCP port (default 8080; 0 = any free port, printed on start)\n"
    "  --data-dir DIR       durable store (default ./rcnav-data)\n"
    "  --web-dir DIR        static web page (default: $RCNAV_WEB_DIR, else the bundled web/ folder or its\n"
    "                       installed copy when present; '' = none)\n"
    "  --workers N          jobs running at once (default 1)\n"
    "  --job-threads N      threads per job (default 0 = cores / workers)\n"
    "  --http-threads N     HTTP handler threads (default 8)\n"
    "  --queue N            queued jobs before 429 (default 64)\n"
    "  --token T            require 'Authorization: Bearer T' on every route but /healthz\n"
    "                       (or set RCNAV_TOKEN)\n"
    "  --grace S            seconds running jobs may finish on shutdown (default 10)\n"
    "  --on-interrupted X   requeue | fail: jobs found running at start-up (default requeue)\n"
    "  --max-body BYTES     largest request body (default 4194304; 413 above)\n"
    "  --max-reservoir N    largest reservoir size (default 5000)\n"
    "  --max-steps N        largest steps per run (default 1000000)\n"
    "  --max-total-steps N  largest robots x steps of a simulate job (default 2000000)\n"
    "  --max-runs N         largest runs of an experiment (default 100)\n"
    "  --max-robots N       largest robots of a simulate job (default 64)\n"
    "  --max-free-run-rounds N  largest free_run_training.rounds of a train/experiment job (default 50)\n"
    "  --max-job-work FLOP  largest estimated work of a job, in floating-point operations (default 1e12,\n"
    "                       7-17 minutes of a worker on 2 busy cores); 422 naming the field that dominates\n"
    "  --max-job-memory B   largest estimated peak memory of a job's data, in bytes (default 4e9)\n"
    "  --quiet              no request / job log lines\n";

int serve_cmd(rcnav::cli::Args& args) {
  using namespace rcnav;
  server::ServiceOptions o;
  o.host = args.str("host", o.host);
  o.port = static_cast<int>(args.integer("port", o.port));
  o.data_dir = args.str("data-dir", o.data_dir);
  std::string default_web = data_dir("RCNAV_WEB_DIR", RCNAV_WEB_DIR, RCNAV_WEB_INSTALL_DIR);
  if (!std::filesystem::is_directory(default_web)) default_web.clear();
  o.web_dir = args.has("web-dir") ? args.str("web-dir", "") : default_web;
  o.workers = static_cast<int>(args.integer("workers", o.workers));
  o.job_threads = static_cast<int>(args.integer("job-threads", o.job_threads));
  o.http_threads = static_cast<int>(args.integer("http-threads", o.http_threads));
  o.queue_capacity = static_cast<int>(args.integer("queue", o.queue_capacity));
  const char* env_token = std::getenv("RCNAV_TOKEN");
  o.token = args.str("token", env_token ? env_token : "");
  o.shutdown_grace_s = args.number("grace", o.shutdown_grace_s);
  std::string policy = args.str("on-interrupted", "requeue");
  if (policy == "requeue") o.interrupted = server::InterruptedPolicy::kRequeue;
  else if (policy == "fail") o.interrupted = server::InterruptedPolicy::kFail;
  else throw Error("--on-interrupted", "must be 'requeue' or 'fail'");
  o.limits.max_body_bytes = static_cast<std::size_t>(args.integer("max-body", static_cast<long long>(o.limits.max_body_bytes)));
  o.limits.max_reservoir_size = static_cast<int>(args.integer("max-reservoir", o.limits.max_reservoir_size));
  o.limits.max_steps = args.integer("max-steps", o.limits.max_steps);
  o.limits.max_total_steps = args.integer("max-total-steps", o.limits.max_total_steps);
  o.limits.max_runs = static_cast<int>(args.integer("max-runs", o.limits.max_runs));
  o.limits.max_robots = static_cast<int>(args.integer("max-robots", o.limits.max_robots));
  o.limits.max_free_run_rounds = static_cast<int>(args.integer("max-free-run-rounds", o.limits.max_free_run_rounds));
  o.limits.max_job_work = args.number("max-job-work", o.limits.max_job_work);
  o.limits.max_job_memory = args.number("max-job-memory", o.limits.max_job_memory);
  bool quiet = args.flag("quiet");
  args.finish();
  if (!args.positional().empty()) throw Error(args.positional()[0], "unexpected argument");
  o.log_requests = o.log_jobs = !quiet;

  // SIGINT / SIGTERM are taken by a waiting thread (not an async handler)
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);  // before any thread starts, so all inherit it

  server::Service service(o);
  int port = service.start();
  std::fprintf(stderr, "rcnav serve: listening on http://%s:%d (data %s, %d worker(s)%s%s)\n", o.host.c_str(), port,
               o.data_dir.c_str(), o.workers, o.token.empty() ? "" : ", token required",
               o.web_dir.empty() ? ", no web page" : "");
  std::printf("port %d\n", port);
  std::fflush(stdout);
  int sig = 0;
  sigwait(&set, &sig);
  std::fprintf(stderr, "rcnav serve: %s, stopping (grace %.1f s)\n", sig == SIGTERM ? "SIGTERM" : "SIGINT",
               o.shutdown_grace_s);
  service.stop();
  std::fprintf(stderr, "rcnav serve: stopped\n");
  return 0;
}

}  // namespace

RCNAV_COMMAND(serve, "run the HTTP job service (REST API, durable jobs, web page)", kUsage, serve_cmd);
