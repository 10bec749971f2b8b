// Private to server/src: what the model jobs (train, evaluate, dream) share — looking up stored
// artifacts, loading a dataset's channel matrices, and the JSON of their metrics and arrays.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "rcnav/esn/metrics.h"
#include "rcnav/esn/trainer.h"
#include "rcnav/server/job_configs.h"
#include "rcnav/server/store.h"
#include "rcnav/data/dataset.h"
#include "rcnav/data/preprocess.h"

namespace rcnav::server {

// the artifact, or Error(kNotFound, field, "no <what> with id '<id>'")
ArtifactRecord need_artifact(Store& store, const std::string& table, const std::string& field, const std::string& id);

// a user's dataset (POST /v1/datasets: named columns), not a recorded robot run
bool is_table_dataset(const ArtifactRecord& dataset);
// The memory one row of a stored dataset takes while a job loads it: a robot run's channels as
// read and converted (2 x data::kDatasetBytesPerRow), or a table's columns (the file's bytes, the
// parsed array, its doubles and the table: 4 x 8 bytes per column)
double loaded_row_bytes(const ArtifactRecord& dataset);
// `names` checked against a table dataset's columns (Error naming field[i]); returns them
std::vector<std::string> table_columns_of(const ArtifactRecord& dataset, const std::vector<std::string>& names,
                                          const std::string& field);

Json pose_json(const data::PoseTransform& p);

// A stored dataset and its input / output matrices over rows [begin, end). A table dataset's
// columns are taken by name (no environment: ds.environment is empty, pose null).
struct LoadedRows {
  data::Dataset ds;
  data::ChannelMatrix u, y;
  Json pose;
};
LoadedRows load_rows(Store& store, const std::string& dataset_id, const std::vector<std::string>& inputs,
                     const std::vector<std::string>& outputs, std::int64_t begin, std::int64_t end,
                     const std::vector<int>& broken_sensors);

// {name: thinned column} of a matrix (at most kPlotPoints points: every k-th row, the last kept)
inline constexpr std::size_t kPlotPoints = 4000;
Json columns_json(const Eigen::MatrixXd& m, const std::vector<std::string>& names);
// how columns_json thinned `rows` rows: {"rows", "points", "every"}
Json thinning_json(std::size_t rows);
// The request's "arrays": "thinned" (the default) or "full" -> true; Error naming the field otherwise.
bool read_full_arrays(JsonReader& r);
// With "arrays": "full": the unthinned series as a table dataset of the job (columns
// <role>_<output>, e.g. predicted_y and desired_y), stored and returned as
// {"dataset", "url" (its .npz download), "columns", "rows"}.
Json store_full_arrays(Store& store, const std::string& job_id, const std::string& source,
                       const std::vector<std::pair<std::string, const Eigen::MatrixXd*>>& roles,
                       const std::vector<std::string>& names);
// x/y in world units when the columns hold x_norm and y_norm; null otherwise
Json path_json(const Eigen::MatrixXd& m, const std::vector<std::string>& names, const Json& pose);
Json metrics_json(const esn::ErrorMetrics& m, const std::vector<std::string>& names);

// rows [begin, end) of a request: "begin" [0], "end" [all rows]; Error naming the field
void read_row_range(JsonReader& r, std::int64_t rows, std::int64_t& begin, std::int64_t& end);

// The first rows of a table dataset's sequences (meta "sequence_starts"; empty without a sequence column).
std::vector<std::int64_t> sequence_starts_of(const ArtifactRecord& dataset);
// Rows [a, b), relative to `begin`, of each sequence within the rows [begin, end): one segment of all
// of them without sequences.
std::vector<std::pair<int, int>> sequence_segments(const std::vector<std::int64_t>& starts, std::int64_t begin,
                                                   std::int64_t end);
// Error(field) unless each segment of [begin, end) has more than `leading` + 1 rows (`what`: the
// leading rows' name, e.g. "washout").
void check_segments(const std::vector<std::int64_t>& starts, std::int64_t begin, std::int64_t end, int leading,
                    const std::string& field);
// The rows of several matrices one after the other (the predictions of a job's runs).
Eigen::MatrixXd stack_rows(const std::vector<Eigen::MatrixXd>& parts, std::size_t first, std::size_t count);

// A train job's training runs over seq: without a λ grid one run over all rows and the fixed λ;
// with one, the rows cut into cv.folds contiguous segments (one run each, its own washout). A table
// with sequences: one run per sequence (each its own washout), whole sequences per fold (contiguous
// groups; Error naming readout.cv.folds when there are fewer sequences than folds).
std::vector<esn::TrainingRun> training_runs(const TrainJob& c, const esn::SequenceView& seq);
// The stored meta of a model trained as c says on the rows l with the chosen λ (a train job's
// model; a sweep's best model adds its point)
Json trained_model_meta(const TrainJob& c, const LoadedRows& l, const esn::ReservoirParams& reservoir, double lambda);

}  // namespace rcnav::server
