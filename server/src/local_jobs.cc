// A job request run in this process against a data directory (rcnav/server/local_jobs.h).
#include "rcnav/server/local_jobs.h"

#include <filesystem>

#include "rcnav/core/error.h"
#include "rcnav/server/job_kinds.h"
#include "service_impl.h"

namespace rcnav::server {

LocalJobResult run_local_job(const std::string& data_dir, LocalJob job, ExecutionContext& ctx,
                             const std::function<void(std::string_view, double)>& progress, const Limits& limits) {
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
  PreparedJob p = prepare_job(job.body, limits, store);
  std::atomic<bool> cancel{false};
  JobEnv env;
  env.store = &store;
  env.ctx = &ctx;
  env.cancel = &cancel;
  env.progress = progress;
  env.job_id = new_id("cli");
  JobOutput o = p.request->run(env);
  out.job_id = env.job_id;
  out.metrics = o.metrics;
  out.result = o.result;
  return out;
}

std::string local_model_path(const std::string& data_dir, const std::string& model_id) {
  return (std::filesystem::path(data_dir) / "models" / model_id).string();
}

}  // namespace rcnav::server
