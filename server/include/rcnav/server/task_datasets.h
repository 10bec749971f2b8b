// rcnav/server/task_datasets.h — the standard reservoir-computing tasks (rcnav/esn/tasks.h) as
// table datasets: POST /v1/datasets/tasks and `rcnav dataset task NAME` generate one from a
// seed and store it content-addressed like an upload, with its roles and the task's usual
// metrics, which evaluate and dream then report.
//
// Spec (JSON object; every field but "task" optional, unknown fields are errors):
//   task             mackey_glass | lorenz63 | narma | memory_capacity | sine
//   length [10000]   rows (<= the server's max_steps)      seed [1]
//   mackey_glass: sample_every [1] time units per row, transient [1000] time units dropped
//   lorenz63:     sample_every [1] steps of dt = 0.01 per row, transient [5000] steps dropped
//   narma:        order [10] (NARMA-n, n in [2, 100])
//   memory_capacity: max_delay [40] (in [1, min(1000, length)), at most the server's max_channels)
//   sine:         period [50] rows
// Columns and roles: mackey_glass x (input and output: one step ahead, or a generator with
// feedback), lorenz63 x, y, z (the same), narma u -> y, memory_capacity u -> y_1 .. y_K (y_k(t+1)
// = u(t-k)), sine y (output only: a generator).
#pragma once

#include <Eigen/Core>

#include "rcnav/core/json_read.h"
#include "rcnav/server/dataset_import.h"
#include "rcnav/server/options.h"

namespace rcnav::server {

struct TaskTable {
  data::Table table;
  DatasetImport roles;
  Json task;  // the canonical spec with "metrics" (the task's usual ones) and "sample_interval"
};

// Error naming the spec's field on a bad spec or one over the limits
TaskTable make_task_table(const Json& spec, const Limits& limits);
ImportedDataset store_task_dataset(Store& store, const Json& spec, const Limits& limits);
// the same into a data directory (the CLI; its lock, so not beside a running server)
ImportedDataset task_dataset_into(const std::string& data_dir, const Json& spec, const Limits& limits = {});

// The task's usual metrics of an evaluate (teacher-forced: the memory capacity of a
// memory_capacity dataset; free: the valid time of a chaotic one) or a dream (the valid time),
// from the dataset's "task" meta, the predictions and the desired rows (rows x outputs named
// `names`: the memory capacity counts the y_k columns, delay k from the name); null when the task
// has none for this run. `arrays` receives a plot
// (the memory curve) when there is one.
Json task_metrics(const Json& task, bool free_run, const Eigen::MatrixXd& predicted, const Eigen::MatrixXd& desired,
                  const std::vector<std::string>& names, Json& arrays);

}  // namespace rcnav::server
