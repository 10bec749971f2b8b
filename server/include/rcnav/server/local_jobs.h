// rcnav/server/local_jobs.h — a job request run in this process against a data directory: what
// `rcnav train`, `rcnav evaluate` and `rcnav dream` do, with the same parsing, limits, work and
// stored artifacts as POST /v1/jobs on a server over that directory.
#pragma once

#include <functional>
#include <string>
#include <string_view>

#include "rcnav/core/context.h"
#include "rcnav/core/json_read.h"
#include "rcnav/server/dataset_import.h"
#include "rcnav/server/options.h"

namespace rcnav::server {

struct LocalJob {
  Json body;                 // the request; its "dataset" is set from `data` when `data` is given
  std::string data;          // a dataset id of the store, or a file (CSV, .npy, .npz) imported first
  DatasetImport import;      // roles of an imported file
};

struct LocalJobResult {
  std::string job_id;        // "cli_<16 hex>": the artifacts' job id (no job row is stored)
  std::string dataset;       // the dataset the job ran on (the imported file's id)
  bool imported = false;     // `data` was a file, newly stored
  Json metrics, result;
};

// Takes the data directory's lock (Error(kIo, "data_dir", "... in use by another rcnav serve ...")
// beside a running server), imports `data` when it is a file, then parses and runs the request.
// Errors name the request field, or "DATA" for a `data` that is neither an id nor a file.
LocalJobResult run_local_job(const std::string& data_dir, LocalJob job, ExecutionContext& ctx,
                             const std::function<void(std::string_view, double)>& progress, const Limits& limits = {});

// Where a stored model's directory is (the engine's model format, rcnav/esn/model_io.h)
std::string local_model_path(const std::string& data_dir, const std::string& model_id);

}  // namespace rcnav::server
