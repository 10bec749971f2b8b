// The train job: its typed config (dataset rows, channels, reservoir, readout), the readout block
// reader, and the work (dataset -> stored model). Evaluate and dream: model_eval_jobs.cc.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <optional>

#include "model_data.h"
#include "rcnav/esn/model_io.h"
#include "rcnav/esn/reservoir.h"
#include "rcnav/esn/run.h"
#include "rcnav/esn/trainer.h"
#include "rcnav/server/job_configs.h"

namespace rcnav::server {

namespace fs = std::filesystem;

// ---- the readout block --------------------------------------------------------------------------

esn::TrainOptions readout_from_json(const Json& j, const std::string& prefix) {
  return esn::ReadoutOptions::from_json(j, prefix);  // the engine's one reader and defaults
}

Json readout_to_json(const esn::TrainOptions& o) { return static_cast<const esn::ReadoutOptions&>(o).to_json(); }

namespace {

// The λ grid's size, checked on the request itself: the readout reader builds the grid it names.
void check_cv_grid_size(const Json& readout, const Limits& lim) {
  if (!readout.is_object() || !readout.contains("cv") || !readout["cv"].is_object()) return;
  const Json& cv = readout["cv"];
  if (cv.contains("lambda_count") && cv["lambda_count"].is_number())
    check_limit("readout.cv.lambda_count", cv["lambda_count"].get<double>(), lim.max_cv_lambdas, "λ candidates");
  if (cv.contains("lambdas") && cv["lambdas"].is_array())
    check_limit("readout.cv.lambdas", static_cast<double>(cv["lambdas"].size()), lim.max_cv_lambdas,
                "λ candidates");
}

// the fields a train request had before the readout block: each names its new place
void reject_old_readout_fields(const Json& body) {
  const std::pair<const char*, const char*> moved[] = {
      {"lambda", "readout.ridge.lambda"}, {"cv", "readout.cv"}, {"features", "readout.features"},
      {"free_run_training", "readout.free_run_training"}};
  for (auto [old, now] : moved)
    if (body.contains(old)) throw Error(old, std::string("is not a train field any more: use ") + now);
}

Json reservoir_request_json(const esn::ReservoirParams& p) {
  Json j = p.to_json();
  j.erase("inputs");  // set from the channels
  j.erase("outputs");
  return j;
}

}  // namespace

// ---- train --------------------------------------------------------------------------------------

TrainJob TrainJob::from_json(const Json& body, const JobContext& ctx) {
  const Limits& lim = ctx.limits;
  JsonReader r(body, "");
  r.find("kind");
  reject_old_readout_fields(body);
  TrainJob c;
  c.dataset = r.required<std::string>("dataset");
  const ArtifactRecord ds = need_artifact(ctx.store, "datasets", "dataset", c.dataset);
  c.dataset_rows = ds.meta.at("steps").get<std::int64_t>();
  c.environment = ds.meta.at("environment").get<std::string>();
  c.dataset_row_bytes = loaded_row_bytes(ds);
  c.sequence_starts = sequence_starts_of(ds);
  const bool table = is_table_dataset(ds);
  if (table) {  // a user's dataset: columns by name, the roles given at upload by default
    c.inputs = ds.meta.value("inputs", std::vector<std::string>{});
    c.outputs = ds.meta.value("outputs", std::vector<std::string>{});
  }
  r.get("inputs", c.inputs);
  r.get("outputs", c.outputs);
  check_limit("inputs", static_cast<double>(c.inputs.size()), lim.max_channels, "channels");
  check_limit("outputs", static_cast<double>(c.outputs.size()), lim.max_channels, "channels");
  if (c.outputs.empty())
    throw Error("outputs", table ? "needs at least one column (the dataset names none as outputs)" : "needs at least one channel");
  if (table) {
    c.input_columns = table_columns_of(ds, c.inputs, "inputs");
    c.output_columns = table_columns_of(ds, c.outputs, "outputs");
  } else {
    c.input_columns = channel_columns_of(c.inputs, c.environment, "inputs");
    c.output_columns = channel_columns_of(c.outputs, c.environment, "outputs");
  }

  Json res_json = Json::object();
  if (const Json* p = r.find("reservoir")) {
    if (!p->is_object()) throw Error("reservoir", "expected an object");
    res_json = *p;
  }
  if (res_json.contains("inputs") || res_json.contains("outputs"))
    throw Error(res_json.contains("inputs") ? "reservoir.inputs" : "reservoir.outputs",
                "is set from the channels; do not give it");
  c.reservoir = esn::ReservoirParams::from_json(res_json, "reservoir");
  c.reservoir.inputs = static_cast<int>(c.input_columns.size());
  c.reservoir.outputs = static_cast<int>(c.output_columns.size());
  check_limit("reservoir.size", c.reservoir.size, lim.max_reservoir_size, "units");
  c.reservoir.validate("reservoir");

  if (const Json* ro = r.find("readout")) {
    check_cv_grid_size(*ro, lim);
    c.readout = readout_from_json(*ro, "readout");
  }
  if (!c.readout.cv.lambdas.empty()) check_limit("readout.cv.folds", c.readout.cv.folds, lim.max_cv_folds, "folds");
  check_limit("readout.free_run_steps", c.readout.free_run_steps, static_cast<double>(lim.max_steps), "steps");
  check_free_run_training_limits(c.readout.free_run_training, lim, "readout.free_run_training");

  r.get("washout", c.washout);
  read_row_range(r, c.dataset_rows, c.begin, c.end);
  r.finish();
  const std::int64_t rows = c.end - c.begin;
  if (c.washout < 0 || c.washout >= rows - 1) throw Error("washout", "must be in [0, rows - 1)");
  const std::size_t sequences = sequence_segments(c.sequence_starts, c.begin, c.end).size();
  check_segments(c.sequence_starts, c.begin, c.end, c.washout, "washout");
  if (sequences > 1 && !c.readout.cv.lambdas.empty() && static_cast<std::size_t>(c.readout.cv.folds) > sequences)
    throw Error("readout.cv.folds", "the rows hold " + std::to_string(sequences) + " sequences, fewer than the " +
                                        std::to_string(c.readout.cv.folds) + " folds (a fold takes whole sequences)");
  if (sequences == 1 && !c.readout.cv.lambdas.empty() && rows / c.readout.cv.folds <= c.washout + 1)
    throw Error("readout.cv.folds", "each of the folds (contiguous segments of the rows) must be longer than washout + 1");
  check_limit("end", static_cast<double>(rows), static_cast<double>(lim.max_steps), "rows (end - begin)");
  return c;
}

Json TrainJob::to_json() const {
  return {{"kind", kName},     {"dataset", dataset},
          {"inputs", inputs},  {"outputs", outputs},
          {"reservoir", reservoir_request_json(reservoir)},
          {"readout", readout_to_json(readout)},
          {"washout", washout}, {"begin", begin},
          {"end", end}};
}

bool TrainJob::operator==(const TrainJob& o) const {
  // the engine's option structs compare by their canonical JSON
  return dataset == o.dataset && inputs == o.inputs && outputs == o.outputs &&
         reservoir.to_json() == o.reservoir.to_json() && readout_to_json(readout) == readout_to_json(o.readout) &&
         washout == o.washout && begin == o.begin && end == o.end && environment == o.environment &&
         dataset_rows == o.dataset_rows && dataset_row_bytes == o.dataset_row_bytes && input_columns == o.input_columns &&
         output_columns == o.output_columns && sequence_starts == o.sequence_starts;
}

std::vector<esn::TrainingRun> training_runs(const TrainJob& c, const esn::SequenceView& seq) {
  std::vector<esn::TrainingRun> runs;
  const auto seg = sequence_segments(c.sequence_starts, c.begin, c.end);
  if (seg.size() > 1) {  // one run per sequence; a fold takes a contiguous group of whole sequences
    const bool cv = !c.readout.cv.lambdas.empty();
    const std::size_t S = seg.size(), k = cv ? static_cast<std::size_t>(c.readout.cv.folds) : 1;
    for (std::size_t i = 0; i < S; ++i) {
      esn::TrainingRun run;
      run.seq = seq;
      run.t_begin = seg[i].first;
      run.t_end = seg[i].second - 1;  // the last step predicts the sequence's last row
      run.washout = c.washout;
      run.fold = cv ? static_cast<int>(i * k / S) : 0;
      run.run_id = static_cast<std::uint64_t>(i);
      runs.push_back(run);
    }
    return runs;
  }
  if (c.readout.cv.lambdas.empty()) {
    esn::TrainingRun run;
    run.seq = seq;
    run.washout = c.washout;
    runs.push_back(run);
    return runs;
  }
  const int k = c.readout.cv.folds, T = seq.length;
  for (int f = 0; f < k; ++f) {
    esn::TrainingRun run;
    run.seq = seq;
    run.t_begin = static_cast<int>(static_cast<std::int64_t>(T - 1) * f / k);
    run.t_end = static_cast<int>(static_cast<std::int64_t>(T - 1) * (f + 1) / k);
    run.washout = c.washout;
    run.fold = f;
    run.run_id = static_cast<std::uint64_t>(f);
    runs.push_back(run);
  }
  return runs;
}

Json trained_model_meta(const TrainJob& c, const LoadedRows& l, const esn::ReservoirParams& reservoir, double lambda) {
  return {{"dataset", c.dataset}, {"environment", l.ds.environment}, {"inputs", c.inputs}, {"outputs", c.outputs},
          {"input_columns", l.u.column_names}, {"output_columns", l.y.column_names}, {"pose", l.pose},
          {"reservoir", reservoir.to_json()}, {"features", c.readout.features.to_json()},
          {"readout", readout_to_json(c.readout)}, {"lambda", lambda}, {"washout", c.washout}};
}

JobOutput run(const TrainJob& c, const JobEnv& env) {
  env.report("load", 0.0);
  LoadedRows l = load_rows(*env.store, c.dataset, c.inputs, c.outputs, c.begin, c.end, {});
  env.check_cancel();
  env.report("build", 0.1);
  esn::Reservoir reservoir = esn::build_reservoir(c.reservoir);
  env.check_cancel();
  env.report("train", 0.4);
  const int T = static_cast<int>(l.y.rows);
  esn::TrainOptions opts = c.readout;
  opts.cancel = env.cancel;
  const esn::SequenceView seq{l.u.rows ? l.u.data.data() : nullptr, l.y.data.data(), T};
  esn::TrainedReadout tr = esn::train(*env.ctx, {&reservoir}, training_runs(c, seq), opts).at(0);
  if (env.reservoir_steps) env.reservoir_steps->fetch_add(T - 1, std::memory_order_relaxed);
  env.check_cancel();

  env.report("store", 0.9);
  std::string id = new_id("mdl");
  std::string dir = env.store->model_path(id);
  esn::Model model{std::move(reservoir), std::move(tr.readout), {}, {}};
  env.store->write_file(dir, [&](const std::string& tmp) { esn::save_model(model, tmp); });
  Json metrics = {{"model", id}, {"train_nmse", tr.train_nmse}, {"samples", tr.samples},
                  {"lambda", model.readout.lambda}, {"reservoir_size", c.reservoir.size}, {"jitter", tr.jitter},
                  {"cross_validated", tr.cross_validated}};
  Json meta = trained_model_meta(c, l, c.reservoir, model.readout.lambda);
  meta["train_nmse"] = tr.train_nmse;
  meta["samples"] = tr.samples;
  env.store->insert_artifact("models", {id, env.job_id, now_seconds(), meta});
  JobOutput out;
  out.metrics = metrics;
  out.result = {{"kind", "train"}, {"model", id}, {"metrics", metrics}, {"model_meta", meta}};
  // the validation curve the λ was chosen on (the page plots it with these axes)
  if (tr.cross_validated)
    out.result["arrays"] = {{"cv", {{"x", tr.cv.lambdas}, {"y", tr.cv.mean_nmse}, {"chosen", tr.cv.lambda},
                                    {"title", "validation NMSE against λ"},
                                    {"x_label", "λ"}, {"y_label", "validation NMSE, mean over folds and outputs"},
                                    {"log_x", true}, {"log_y", true}}}};
  return out;
}

}  // namespace rcnav::server
