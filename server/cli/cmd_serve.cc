// `rcnav serve`: the HTTP job service (REST API, durable jobs, web page) until SIGINT / SIGTERM.
#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstdlib>
#include <string>
#include <vector>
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
    "  --http-threads N     connections served at once, one thread each, started on demand (default 128;\n"
    "                       more connections wait their turn)\n"
    "  --read-timeout S     drop a client silent for S seconds while sending a request (default 5)\n"
    "  --write-timeout S    drop a client not reading its answer for S seconds (default 5)\n"
    "  --keep-alive-timeout S  close an idle keep-alive connection after S seconds (default 5)\n"
    "  --allow-host NAMES   Host names served besides IP addresses and localhost (comma-separated; other\n"
    "                       names get 403, against DNS rebinding)\n"
    "  --allow-origin LIST  origins (scheme://host:port) whose pages may call the API (CORS); requests\n"
    "                       from any other page's origin get 403\n"
    "  --queue N            queued jobs before 429 (default 64)\n"
    "  --token T            require 'Authorization: Bearer T' on every route but /healthz\n"
    "                       (or set RCNAV_TOKEN)\n"
    "  --grace S            seconds running jobs may finish on shutdown (default 10)\n"
    "  --on-interrupted X   requeue | fail: jobs found running at start-up (default requeue)\n"
    "  --max-body BYTES     largest request body (default 4194304; 413 above)\n"
    "  --max-dataset-bytes BYTES\n"
    "                       largest dataset file POST /v1/datasets takes (default 268435456; 413 above)\n"
    "  --max-reservoir N    largest reservoir size (default 5000)\n"
    "  --max-steps N        largest steps per run (default 1000000)\n"
    "  --max-total-steps N  largest robots x steps of a simulate job (default 2000000)\n"
    "  --max-runs N         largest runs of an experiment (default 100)\n"
    "  --max-robots N       largest robots of a simulate job (default 64)\n"
    "  --max-free-run-rounds N  largest free_run_training.rounds of a train/experiment job (default 50)\n"
    "  --max-job-work FLOP  largest estimated work of a job, in floating-point operations (default 1e12,\n"
    "                       7-17 minutes of a worker on 2 busy cores); 422 naming the field that dominates\n"
    "  --max-job-memory B   largest estimated peak memory of a job's data, in bytes (default 4e9)\n"
    "  --max-job-seconds S  a job running longer fails with code time_limit and frees its worker\n"
    "                       (default 3600; 0 = no limit)\n"
    "  --max-attempts N     starts of one job across restarts (a crash or kill -9 mid-job) before it\n"
    "                       fails for good (default 3)\n"
    "  --min-free-disk B    new jobs get 507 while the data directory's device has fewer free bytes\n"
    "                       (default 1e8)\n"
    "  --sweep-launcher CMD hand sweep jobs to CMD, which starts `rcnav sweep` over MPI ranks, e.g.\n"
    "                       'mpirun -np 4 --hostfile H' or 'srun -N 4 --ntasks-per-node 1' (docs/scaling.md);\n"
    "                       progress, partial results, cancel and the time limit work as in the worker\n"
    "  --quiet              no request / job log lines\n\n"
    "Bodies must be sent as 'Content-Type: application/json' (415 otherwise) with a Content-Length or\n"
    "chunked (411 otherwise). One server per data directory (locked; a second one exits naming the\n"
    "holder's pid) and per port (a taken port is an error). A full disk fails the job that hit it\n"
    "(code storage_full), new jobs get 507 and /healthz says \"degraded\" until space returns.\n";

int g_signal_pipe[2] = {-1, -1};

void on_stop_signal(int sig) {
  const int saved = errno;
  unsigned char b = static_cast<unsigned char>(sig);
  ssize_t n = write(g_signal_pipe[1], &b, 1);
  (void)n;
  errno = saved;
}

// the next signal's number (blocks); 0 when the pipe is gone
int wait_signal() {
  unsigned char b = 0;
  for (;;) {
    ssize_t n = read(g_signal_pipe[0], &b, 1);
    if (n == 1) return b;
    if (n < 0 && errno == EINTR) continue;
    return 0;
  }
}

// "a,b, c" -> {"a", "b", "c"}
std::vector<std::string> split_list(const std::string& s) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : s + ",") {
    if (c == ',') {
      while (!cur.empty() && cur.back() == ' ') cur.pop_back();
      if (!cur.empty()) out.push_back(cur);
      cur.clear();
    } else if (c != ' ' || !cur.empty()) {
      cur += c;
    }
  }
  return out;
}

int serve_cmd(rcnav::cli::Args& args) {
  using namespace rcnav;
  server::ServiceOptions o;
  o.host = args.str("host", o.host);
  o.port = static_cast<int>(args.integer("port", o.port));
  o.data_dir = args.str("data-dir", o.data_dir);
  std::string default_web = data_dir("RCNAV_WEB_DIR", RCNAV_WEB_DIR, RCNAV_WEB_INSTALL_DIR);
  std::error_code ec;
  if (!std::filesystem::is_directory(default_web, ec)) default_web.clear();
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
  o.limits.max_dataset_bytes = static_cast<std::size_t>(
      args.integer("max-dataset-bytes", static_cast<long long>(o.limits.max_dataset_bytes)));
  o.limits.max_reservoir_size = static_cast<int>(args.integer("max-reservoir", o.limits.max_reservoir_size));
  o.limits.max_steps = args.integer("max-steps", o.limits.max_steps);
  o.limits.max_total_steps = args.integer("max-total-steps", o.limits.max_total_steps);
  o.limits.max_runs = static_cast<int>(args.integer("max-runs", o.limits.max_runs));
  o.limits.max_robots = static_cast<int>(args.integer("max-robots", o.limits.max_robots));
  o.limits.max_free_run_rounds = static_cast<int>(args.integer("max-free-run-rounds", o.limits.max_free_run_rounds));
  o.limits.max_job_work = args.number("max-job-work", o.limits.max_job_work);
  o.limits.max_job_memory = args.number("max-job-memory", o.limits.max_job_memory);
  o.limits.max_job_seconds = args.number("max-job-seconds", o.limits.max_job_seconds);
  o.max_attempts = static_cast<int>(args.integer("max-attempts", o.max_attempts));
  o.min_free_bytes = args.number("min-free-disk", o.min_free_bytes);
  o.read_timeout_s = static_cast<int>(args.integer("read-timeout", o.read_timeout_s));
  o.write_timeout_s = static_cast<int>(args.integer("write-timeout", o.write_timeout_s));
  o.keep_alive_timeout_s = static_cast<int>(args.integer("keep-alive-timeout", o.keep_alive_timeout_s));
  o.allow_hosts = split_list(args.str("allow-host", ""));
  o.allow_origins = split_list(args.str("allow-origin", ""));
  o.sweep_launcher = args.str("sweep-launcher", "");
  {
    std::error_code ec;
    o.self_exe = std::filesystem::read_symlink("/proc/self/exe", ec).string();
    if (ec && !o.sweep_launcher.empty())
      throw Error("--sweep-launcher", "cannot find this program's path (/proc/self/exe) to launch");
  }
  bool quiet = args.flag("quiet");
  args.finish();
  if (!args.positional().empty()) throw Error(args.positional()[0], "unexpected argument");
  o.log_requests = o.log_jobs = !quiet;

  // SIGINT / SIGTERM: a handler that only writes the signal's number to a pipe, so whichever
  // thread the kernel picks (a library may have started threads before main), the process
  // never dies of the default action; the main thread reads the pipe. A second signal while
  // stopping is logged and ignored (SIGKILL remains for an operator in a hurry).
  if (pipe2(g_signal_pipe, O_CLOEXEC) != 0) throw Error(ErrorCode::kIo, "serve", "cannot create the signal pipe");
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  std::signal(SIGPIPE, SIG_IGN);  // a client that hangs up is an error on its socket, not the end

  server::Service service(o);
  int port = service.start();
  std::fprintf(stderr, "rcnav serve: listening on http://%s:%d (data %s, %d worker(s)%s%s)\n", o.host.c_str(), port,
               o.data_dir.c_str(), o.workers, o.token.empty() ? "" : ", token required",
               o.web_dir.empty() ? ", no web page" : "");
  std::printf("port %d\n", port);
  std::fflush(stdout);
  int sig = wait_signal();
  std::fprintf(stderr, "rcnav serve: %s, stopping (grace %.1f s)\n", sig == SIGTERM ? "SIGTERM" : "SIGINT",
               o.shutdown_grace_s);
  std::thread later([] {
    for (int s; (s = wait_signal()) > 0;)
      std::fprintf(stderr, "rcnav serve: %s again; already stopping (SIGKILL ends at once)\n",
                   s == SIGTERM ? "SIGTERM" : "SIGINT");
  });
  later.detach();
  service.stop();
  if (service.abandoned_jobs() > 0) {
    // a job was still in a stage that polls no cancel flag: it is re-queued in the store, and the
    // process ends now, without running destructors under its worker's feet
    std::fprintf(stderr, "rcnav serve: stopped (%d job(s) re-queued after the grace period)\n", service.abandoned_jobs());
    std::fflush(stderr);
    std::fflush(stdout);
    std::_Exit(0);
  }
  std::fprintf(stderr, "rcnav serve: stopped\n");
  return 0;
}

}  // namespace

RCNAV_COMMAND(serve, "run the HTTP job service (REST API, durable jobs, web page)", kUsage, serve_cmd);
