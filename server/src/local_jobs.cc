// A job request run in this process against a data directory (rcnav/server/local_jobs.h).
#include "rcnav/server/local_jobs.h"

#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "rcnav/core/error.h"
#include "rcnav/server/job_kinds.h"
#include "service_impl.h"

namespace rcnav::server {

namespace fs = std::filesystem;

namespace {

std::vector<std::uint8_t> read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(ErrorCode::kIo, "dataset", "cannot read " + path);
  return std::vector<std::uint8_t>((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

}  // namespace

LocalJobResult run_local_job(const std::string& data_dir, LocalJob job, ExecutionContext& ctx,
                             const std::function<void(std::string_view, double)>& progress, const Limits& limits,
                             const std::function<void(const Json&)>& on_request) {
  DataDirLock lock(data_dir);
  Store store(data_dir);
  LocalJobResult out;
  if (!job.data.empty()) {
    std::error_code ec;
    if (store.get_artifact("datasets", job.data)) {
      out.dataset = job.data;
    } else if (std::filesystem::is_regular_file(job.data, ec)) {
      const std::string bytes = read_file_capped(job.data, limits.max_dataset_bytes, "DATA");
      data::TableReadOptions caps;
      caps.max_values = std::max<std::size_t>(1, limits.max_dataset_bytes / 2);
      ImportedDataset d = import_dataset(store, bytes, job.import, caps);
      out.dataset = d.artifact.id;
      out.imported = d.created;
    } else {
      throw Error(ErrorCode::kNotFound, "DATA",
                  "'" + job.data + "' is neither a dataset id in " + data_dir + " nor a file");
    }
    job.body["dataset"] = out.dataset;
  }
  if (job.farm && job.farm->ranks() > 1) {
    // the request and its dataset (row and file) for the other ranks (serve_local_job)
    Json doc = {{"request", job.body}, {"limits", limits_to_json(limits)}};
    const std::string id = job.body.value("dataset", "");
    if (auto rec = store.get_artifact("datasets", id)) {
      doc["dataset"] = {{"id", rec->id}, {"job_id", rec->job_id}, {"created_at", rec->created_at}, {"meta", rec->meta},
                        {"file", Json::binary(read_bytes(store.dataset_path(id)))}};
    }
    job.farm->share(doc);
  }
  PreparedJob p = prepare_job(job.body, limits, store);
  if (on_request) on_request(job.body);
  std::atomic<bool> cancel{false};
  Farm here;
  JobEnv env;
  env.store = &store;
  env.ctx = &ctx;
  env.cancel = &cancel;
  env.progress = progress;
  env.job_id = new_id("cli");
  env.farm = job.farm ? job.farm : &here;
  env.journal = job.journal;
  env.resume = job.resume;
  JobOutput o = p.request->run(env);
  out.job_id = env.job_id;
  out.units = env.farm->records();
  out.metrics = o.metrics;
  out.result = o.result;
  return out;
}

static std::string& rank_folder() {
  static std::string dir;
  return dir;
}

void remove_rank_folder() {
  if (rank_folder().empty()) return;
  std::error_code e;
  fs::remove_all(rank_folder(), e);
  rank_folder().clear();
}

void serve_local_job(Farm& farm, ExecutionContext& ctx) {
  Json doc;
  farm.share(doc);
  const Limits limits = limits_from_json(doc["limits"]);  // the coordinator's
  std::error_code ec;
  const fs::path base = ec ? fs::path("/tmp") : fs::temp_directory_path(ec);
  // folders of ranks that died without removing theirs (killed: no destructor ran)
  for (const auto& e : fs::directory_iterator(base, ec)) {
    const std::string name = e.path().filename().string();
    long pid = 0;
    if (name.rfind("rcnav-rank-", 0) == 0 && std::sscanf(name.c_str() + 11, "%ld-", &pid) == 1 && pid > 0 &&
        kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH) {
      std::error_code e2;
      fs::remove_all(e.path(), e2);
    }
  }
  std::string tmpl = (base / ("rcnav-rank-" + std::to_string(getpid()) + "-XXXXXX")).string();
  if (!mkdtemp(tmpl.data()))
    throw Error(ErrorCode::kIo, "TMPDIR", "rank " + std::to_string(farm.rank()) + " cannot make a temporary folder " + tmpl);
  rank_folder() = tmpl;  // removed by remove_rank_folder() when an error ends the run
  struct Remove {
    ~Remove() { remove_rank_folder(); }
  } remove;
  Store store(tmpl);
  if (doc.contains("dataset")) {
    const Json& d = doc["dataset"];
    const std::string id = d["id"].get<std::string>();
    const auto& bytes = d["file"].get_binary();
    store.write_file(store.dataset_path(id), [&](const std::string& tmp) {
      std::ofstream out(tmp, std::ios::binary);
      out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
      if (!out) throw Error(ErrorCode::kIo, "TMPDIR", "rank " + std::to_string(farm.rank()) + " cannot write " + tmp);
    });
    store.insert_artifact("datasets", {id, d["job_id"].get<std::string>(), d["created_at"].get<double>(), d["meta"]});
  }
  PreparedJob p = prepare_job(doc["request"], limits, store);
  std::atomic<bool> cancel{false};
  JobEnv env;
  env.store = &store;
  env.ctx = &ctx;
  env.cancel = &cancel;
  env.job_id = "rank";
  env.farm = &farm;
  p.request->run(env);
}

std::string local_model_path(const std::string& data_dir, const std::string& model_id) {
  return (std::filesystem::path(data_dir) / "models" / model_id).string();
}

}  // namespace rcnav::server
