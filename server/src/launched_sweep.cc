// A sweep job handed to a launcher (`rcnav serve --sweep-launcher 'mpirun -np 4 --hostfile H'`,
// or an `srun` line): the job's request and dataset go into a folder of its own under the data
// directory (launched/<job id>/: config.json and a private store data/), the launcher runs
// `rcnav sweep config.json --data-dir data --out out --limits limits.json` there (rcnav/core/farm.h: the batches over
// its ranks), and the job follows it: its progress and partial leaderboard from out/journal.jsonl,
// cancel and the time limit as SIGTERM to the launcher's process group (SIGKILL 5 s later), a
// failure as the launched run's own error line. On success the result is out/result.json with
// each point's wall seconds from out/run.json, and the best model moves into the service's store.
#include <fcntl.h>
#include <sys/prctl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>
#include <vector>

#include "rcnav/core/error.h"
#include "rcnav/server/job_configs.h"
#include "rcnav/core/file_io.h"

namespace rcnav::server {

namespace fs = std::filesystem;

namespace {

std::string quote(const std::string& s) {
  std::string q = "'";
  for (char ch : s) q += ch == '\'' ? std::string("'\\''") : std::string(1, ch);
  return q + "'";
}

// a file that may be missing (a launch that died early): its bytes, or "" when there is none
std::string slurp(const fs::path& p) {
  try {
    return read_file(p.string(), "sweep_launcher");
  } catch (const Error&) {
    return "";
  }
}

void write_text(const fs::path& p, const std::string& text) { write_file(p.string(), text, "sweep_launcher"); }

// the launched run's own error: its last line starting with "error", else the last line
std::string error_line(const std::string& err) {
  std::istringstream in(err);
  std::string line, last, last_error;
  while (std::getline(in, line)) {
    if (line.empty() || line.find_first_not_of("-") == std::string::npos) continue;
    last = line;
    if (line.rfind("error", 0) == 0) last_error = line;
  }
  return last_error.empty() ? last : last_error;
}

// the journal's finished batches so far: their leaderboard entries (a cut last line is left for later)
struct JournalTail {
  std::size_t units = 0, done = 0;
  Json board = Json::array();
  std::streamoff offset = 0;
  void read(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) return;
    in.seekg(offset);
    std::string line;
    while (std::getline(in, line) && !in.eof()) {
      offset += static_cast<std::streamoff>(line.size() + 1);
      Json j = Json::parse(line, nullptr, false);
      if (j.is_discarded()) continue;
      if (j.contains("header")) units = j["header"].value("units", Json::array()).size();
      if (j.contains("result"))
        for (const Json& e : j["result"]) board.push_back(e), ++done;
    }
  }
};

// a launch of an earlier process of the service (killed, or restarted with the job re-queued):
// its process group ended, its folder removed
void end_stale_launch(const fs::path& work) {
  std::ifstream in(work / "pgid");
  long pgid = 0;
  if (in >> pgid && pgid > 1) {
    // only when that process is still this launch (after a reboot the number may be another's)
    std::string cmdline = slurp(fs::path("/proc") / std::to_string(pgid) / "cmdline");
    std::replace(cmdline.begin(), cmdline.end(), '\0', ' ');
    if (cmdline.find(work.string()) != std::string::npos) kill(static_cast<pid_t>(-pgid), SIGKILL);
  }
  std::error_code ec;
  fs::remove_all(work, ec);
}

// the last lines of a launched run's stderr that say something (mpirun's rules of dashes left out)
std::string tail_lines(const std::string& err, std::size_t keep) {
  std::istringstream in(err);
  std::vector<std::string> lines;
  std::string line;
  while (std::getline(in, line))
    if (!line.empty() && line.find_first_not_of("- ") != std::string::npos) lines.push_back(line);
  std::string out;
  for (std::size_t i = lines.size() > keep ? lines.size() - keep : 0; i < lines.size(); ++i) out += (out.empty() ? "" : " | ") + lines[i];
  return out;
}

}  // namespace

void end_stale_launches(const std::string& data_dir) {
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(fs::path(data_dir) / "launched", ec)) end_stale_launch(e.path());
}

JobOutput run_launched_sweep(const SweepJob& c, const JobEnv& env, const std::vector<std::string>& scores,
                             const std::function<void(Json&)>& sort) {
  const fs::path work = fs::absolute(fs::path(env.store->data_dir()) / "launched" / env.job_id);
  std::error_code ec;
  end_stale_launch(work);
  fs::create_directories(work / "data", ec);
  if (ec) throw Error(ErrorCode::kIo, "sweep_launcher", "cannot create " + work.string() + ": " + ec.message());
  struct Cleanup {
    fs::path dir;
    ~Cleanup() {
      std::error_code e;
      fs::remove_all(dir, e);
    }
  } cleanup{work};
  env.report("launch", 0.01);
  {  // the dataset, row and file, in the launched run's own store
    Store sub((work / "data").string());
    const std::string id = c.base.dataset;
    auto rec = env.store->get_artifact("datasets", id);
    if (!rec) throw Error(ErrorCode::kNotFound, "dataset", "no dataset " + id);
    fs::copy_file(env.store->dataset_path(id), sub.dataset_path(id), ec);
    if (ec) throw Error(ErrorCode::kIo, "sweep_launcher", "cannot copy the dataset: " + ec.message());
    sub.insert_artifact("datasets", *rec);
  }
  write_text(work / "config.json", dump_json(c.to_json()) + "\n");
  write_text(work / "limits.json", dump_json(env.limits) + "\n");  // the service's limits, not the defaults
  const std::string cmd = "exec " + env.sweep_launcher + " " + quote(env.self_exe) + " sweep " + quote((work / "config.json").string()) +
                          " --data-dir " + quote((work / "data").string()) + " --out " + quote((work / "out").string()) +
                          " --limits " + quote((work / "limits.json").string()) + " --quiet --top 0 --threads " +
                          std::to_string(env.ctx->threads());
  // everything the child needs, made before fork (the child of a threaded process may not allocate)
  const std::string out_log = (work / "stdout.log").string(), err_log = (work / "stderr.log").string(), dir = work.string();
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid < 0) throw Error(ErrorCode::kIo, "sweep_launcher", "cannot start the launcher (fork failed)");
  if (pid == 0) {
    setpgid(0, 0);  // its own process group: cancel reaches the launcher and what it starts there
    prctl(PR_SET_PDEATHSIG, SIGTERM);  // the service dying ends the launch
    if (getppid() != parent) _exit(125);
    const int out = open(out_log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int err = open(err_log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int in = open("/dev/null", O_RDONLY);
    if (out < 0 || err < 0 || in < 0 || chdir(dir.c_str()) != 0) _exit(126);
    dup2(in, 0), dup2(out, 1), dup2(err, 2);
    for (int fd = 3; fd < 1024; ++fd) close(fd);
    execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  setpgid(pid, pid);  // (also here: a cancel right after fork must reach the group)
  write_text(work / "pgid", std::to_string(pid) + "\n");
  JournalTail tail;
  int status = 0;
  for (;;) {
    const pid_t w = waitpid(pid, &status, WNOHANG);
    if (w == pid) break;
    if (env.cancel && env.cancel->load()) {
      // SIGTERM (mpirun passes it to its ranks), then SIGKILL: within a second, before the
      // service's shutdown stops waiting for this worker
      kill(-pid, SIGTERM);
      for (int i = 0; i < 8 && waitpid(pid, &status, WNOHANG) == 0; ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
      kill(-pid, SIGKILL);
      waitpid(pid, &status, 0);
      env.check_cancel();
    }
    const std::size_t before = tail.done;
    tail.read(work / "out" / "journal.jsonl");
    if (tail.done != before && tail.units > 0) {
      const std::int64_t trials = c.points() * c.seeds;
      const std::int64_t done = static_cast<std::int64_t>(tail.done) * c.seeds;
      env.report("trials: " + std::to_string(done) + " of " + std::to_string(trials) + " done (launched)",
                 0.02 + 0.93 * static_cast<double>(done) / static_cast<double>(trials));
      Json partial = tail.board;
      sort(partial);
      env.publish({{"kind", "sweep"}, {"partial", true}, {"trials_done", done}, {"trials", trials}, {"scores", scores},
                   {"leaderboard", partial}});
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  const int code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  if (code != 0 || !fs::exists(work / "out" / "result.json")) {
    const std::string err = slurp(work / "stderr.log");
    const std::string why = error_line(err), tail = tail_lines(err, 12);
    throw Error(ErrorCode::kIo, "sweep_launcher",
                code == 0 ? "the launcher exited 0 without a result (out/result.json); its stderr: " + tail
                          : "the launched sweep failed (exit code " + std::to_string(code) + ")" +
                                (why.empty() ? "" : ": " + why) + (tail.empty() || tail == why ? "" : "; its stderr ends: " + tail));
  }
  env.report("store", 0.97);
  Json result = parse_json(slurp(work / "out" / "result.json"), "result.json");
  const Json run = parse_json(slurp(work / "out" / "run.json"), "run.json");
  for (Json& e : result["leaderboard"])
    e["cost"]["wall_seconds"] = run["point_wall_seconds"].value(std::to_string(e["point"].get<long long>()), 0.0);
  if (run.contains("model")) {  // the launched run's best model, moved into this store
    Store sub((work / "data").string());
    const std::string from = run["model"].get<std::string>();
    auto rec = sub.get_artifact("models", from);
    if (!rec) throw Error(ErrorCode::kIo, "sweep_launcher", "the launched sweep stored no model " + from);
    const std::string id = new_id("mdl");
    env.store->write_file(env.store->model_path(id), [&](const std::string& tmp) {
      fs::copy(sub.model_path(from), tmp, fs::copy_options::recursive);
    });
    Json meta = rec->meta;
    meta["sweep"]["job"] = env.job_id;
    env.store->insert_artifact("models", {id, env.job_id, now_seconds(), meta});
    result["metrics"]["best"]["model"] = id;
  }
  JobOutput out;
  out.metrics = result["metrics"];
  out.metrics["launched"] = {{"ranks", run.value("ranks", 1)}, {"wall_seconds", run.value("wall_seconds", 0.0)}};
  out.result = std::move(result);
  out.result["metrics"] = out.metrics;
  return out;
}

}  // namespace rcnav::server
