// rcnav/server/local_jobs.h — a job request run in this process against a data directory: what
// `rcnav train`, `rcnav evaluate` and `rcnav dream` do, with the same parsing, limits, work and
// stored artifacts as POST /v1/jobs on a server over that directory.
#pragma once

#include <functional>
#include <string>
#include <string_view>

#include "rcnav/core/context.h"
#include "rcnav/core/farm.h"
#include "rcnav/core/json_read.h"
#include "rcnav/server/dataset_import.h"
#include "rcnav/server/options.h"

namespace rcnav::server {

struct LocalJob {
  Json body;                 // the request; its "dataset" is set from `data` when `data` is given
  std::string data;          // a dataset id of the store, or a file (CSV, .npy, .npz) imported first
  DatasetImport import;      // roles of an imported file
  // an MPI run (rcnav/core/farm.h): the coordinator gives the request and its dataset to the
  // other ranks (serve_local_job), the sweep's units go over all of them; null: this process
  Farm* farm = nullptr;
  std::string journal;       // a sweep's journal of finished units (rcnav sweep --out DIR)
  bool resume = false;       // take the journal's finished units (rcnav sweep --resume DIR)
};

struct LocalJobResult {
  std::string job_id;        // "cli_<16 hex>": the artifacts' job id (no job row is stored)
  std::string dataset;       // the dataset the job ran on (the imported file's id)
  bool imported = false;     // `data` was a file, newly stored
  Json metrics, result;
  std::vector<UnitRecord> units;  // a sweep's batches: where and how long each ran (Farm::records)
};

// Takes the data directory's lock (Error(kIo, "data_dir", "... in use by another rcnav serve ...")
// beside a running server), imports `data` when it is a file, then parses and runs the request.
// Errors name the request field, or "DATA" for a `data` that is neither an id nor a file.
// `on_request`, when given, sees the request as it will run (the dataset by id) before it starts.
LocalJobResult run_local_job(const std::string& data_dir, LocalJob job, ExecutionContext& ctx,
                             const std::function<void(std::string_view, double)>& progress, const Limits& limits = {},
                             const std::function<void(const Json&)>& on_request = nullptr);

// A rank other than the coordinator of an MPI run: receives the coordinator's request, limits
// and dataset (run_local_job above, with the same farm), keeps the dataset in a private
// temporary data directory ($TMPDIR/rcnav-rank-<pid>-*, removed on return, by
// remove_rank_folder() before an abort, or by a later rank when its process is gone) and
// computes its share of the units; stores nothing.
void serve_local_job(Farm& farm, ExecutionContext& ctx);
void remove_rank_folder();

// Where a stored model's directory is (the engine's model format, rcnav/esn/model_io.h)
std::string local_model_path(const std::string& data_dir, const std::string& model_id);

}  // namespace rcnav::server
