// The jobs that run a stored model: evaluate (model + dataset -> metrics and predictions,
// optionally with broken sensors) and dream (model + dataset prefix -> free run).
#include "model_data.h"
#include "rcnav/data/dataset.h"
#include "rcnav/server/task_datasets.h"
#include "rcnav/esn/metrics.h"
#include "rcnav/esn/model_io.h"
#include "rcnav/esn/run.h"
#include "rcnav/esn/trainer.h"
#include "rcnav/server/job_configs.h"

namespace rcnav::server {

bool StoredModel::operator==(const StoredModel& o) const {
  return reservoir.to_json() == o.reservoir.to_json() && features.to_json() == o.features.to_json() &&
         inputs == o.inputs && outputs == o.outputs && output_columns == o.output_columns &&
         environment == o.environment && pose == o.pose && dataset_rows == o.dataset_rows &&
         dataset_row_bytes == o.dataset_row_bytes && table_dataset == o.table_dataset && task == o.task;
}

namespace {

// The "model" and "dataset" fields of an evaluate or dream request: both must exist, and the
// dataset must have been recorded in the environment the model was trained in.
StoredModel read_model_and_dataset(JsonReader& r, Store& store, std::string& model, std::string& dataset) {
  model = r.required<std::string>("model");
  const Json meta = need_artifact(store, "models", "model", model).meta;
  dataset = r.required<std::string>("dataset");
  const ArtifactRecord ds = need_artifact(store, "datasets", "dataset", dataset);
  StoredModel m;
  m.reservoir = esn::ReservoirParams::from_json(meta.at("reservoir"), "model.reservoir");
  m.features = esn::FeatureSpec::from_json(meta.at("features"), "model.features");
  m.inputs = meta.at("inputs").get<std::vector<std::string>>();
  m.outputs = meta.at("outputs").get<std::vector<std::string>>();
  m.output_columns = meta.at("output_columns").get<std::vector<std::string>>();
  m.environment = meta.value("environment", "");
  m.pose = meta.at("pose");
  m.dataset_rows = ds.meta.at("steps").get<std::int64_t>();
  m.dataset_row_bytes = loaded_row_bytes(ds);
  const std::string recorded = ds.meta.value("environment", "");
  if (recorded != m.environment)
    throw Error("dataset", "was recorded in environment '" + recorded + "' but the model was trained in '" +
                               m.environment + "'");
  m.table_dataset = is_table_dataset(ds);
  m.task = ds.meta.value("task", Json());
  m.sequence_starts = sequence_starts_of(ds);
  if (m.table_dataset) {  // the model's columns, by name
    table_columns_of(ds, m.inputs, "dataset");
    table_columns_of(ds, m.outputs, "dataset");
  }
  return m;
}

// A free run (a dream, a free evaluate) needs a model whose outputs reach its next step: fed back
// into the reservoir (reservoir.feedback) or read again by the readout (features.output). Without
// either a "free run" is the teacher-forced prediction from the inputs alone, not a generation.
void check_generative(const StoredModel& m, const std::string& field, const char* what) {
  if (m.reservoir.feedback || m.features.output) return;
  throw Error(ErrorCode::kUnprocessable, field,
              std::string("cannot ") + what + ": the model neither feeds its outputs back (reservoir.feedback: false) "
              "nor reads them in its readout (features.output: false), so its outputs never reach its next step; "
              "train it with \"reservoir\": {\"feedback\": true} (the paper's generative setup)");
}

// "diverged_at" of a free run: the row where it diverged (esn::divergence_row), null when it did not
Json diverged_json(long at) { return at < 0 ? Json(nullptr) : Json(at); }

// The optional "state_noise" of an evaluate or dream request: true runs the model with its state
// noise as in training (run.h, training_noise()); absent or false: noise-free.
bool read_state_noise(JsonReader& r) {
  const Json* v = r.find("state_noise");
  if (v == nullptr && !r.is_null("state_noise")) return false;
  if (v == nullptr || !v->is_boolean())
    throw Error("state_noise", "must be true (the model's own state noise, as in its training) or false (the "
                               "default: noise-free)");
  return v->get<bool>();
}

}  // namespace

// ---- evaluate -----------------------------------------------------------------------------------

EvaluateJob EvaluateJob::from_json(const Json& body, const JobContext& ctx) {
  JsonReader r(body, "");
  r.find("kind");
  EvaluateJob c;
  c.stored = read_model_and_dataset(r, ctx.store, c.model, c.dataset);
  std::string mode = r.get_or<std::string>("mode", "teacher_forced");
  if (mode != "free" && mode != "teacher_forced") throw Error("mode", "must be 'free' or 'teacher_forced'");
  c.free_run = mode == "free";
  if (c.free_run) check_generative(c.stored, "mode", "evaluate in free run");
  r.get("warmup", c.warmup);
  r.get("broken_sensors", c.broken_sensors);
  if (c.stored.table_dataset && !c.broken_sensors.empty())
    throw Error("broken_sensors", "applies to a recorded robot dataset; dataset " + c.dataset + " is a table of columns");
  c.state_noise = read_state_noise(r);
  c.full_arrays = read_full_arrays(r);
  read_row_range(r, c.stored.dataset_rows, c.begin, c.end);
  r.finish();
  if (c.warmup < 0 || c.warmup >= c.end - c.begin - 1) throw Error("warmup", "must be in [0, rows - 1)");
  check_segments(c.stored.sequence_starts, c.begin, c.end, c.warmup, "warmup");
  check_limit("broken_sensors", static_cast<double>(c.broken_sensors.size()), data::kSensors, "sensors");
  for (std::size_t i = 0; i < c.broken_sensors.size(); ++i)
    if (c.broken_sensors[i] < 0 || c.broken_sensors[i] >= data::kSensors)
      throw Error(index_field("broken_sensors", i), "must be in [0, 16]");
  check_limit("end", static_cast<double>(c.end - c.begin), static_cast<double>(ctx.limits.max_steps),
              "rows (end - begin)");
  return c;
}

Json EvaluateJob::to_json() const {
  return {{"kind", kName},   {"model", model}, {"dataset", dataset}, {"mode", free_run ? "free" : "teacher_forced"},
          {"warmup", warmup}, {"begin", begin}, {"end", end},         {"broken_sensors", broken_sensors},
          {"state_noise", state_noise}, {"arrays", full_arrays ? "full" : "thinned"}};
}

JobOutput run(const EvaluateJob& c, const JobEnv& env) {
  env.report("load", 0.0);
  esn::Model model = esn::load_model(env.store->model_path(c.model));
  LoadedRows l = load_rows(*env.store, c.dataset, c.stored.inputs, c.stored.outputs, c.begin, c.end, c.broken_sensors);
  env.check_cancel();
  env.report("evaluate", 0.2);
  // one run per sequence of the rows (one run without sequences), the predictions one after the other
  std::vector<esn::EvalRun> runs;
  for (const auto& [a, b] : sequence_segments(c.stored.sequence_starts, c.begin, c.end)) {
    esn::EvalRun run;
    run.seq = {l.u.rows ? l.u.data.data() : nullptr, l.y.data.data(), static_cast<int>(l.y.rows)};
    run.t_begin = a;
    run.t_end = b - 1;
    run.warmup = c.warmup;
    run.mode = c.free_run ? esn::RunMode::kFree : esn::RunMode::kTeacherForced;
    run.run_id = 1 + static_cast<std::uint64_t>(runs.size());
    run.noise = c.state_noise;
    runs.push_back(run);
  }
  esn::EvalResult er = esn::evaluate(*env.ctx, {&model.reservoir}, {&model.readout}, runs).at(0);
  if (runs.size() > 1) {
    er.predictions = {stack_rows(er.predictions, 0, runs.size())};
    er.desired = {stack_rows(er.desired, 0, runs.size())};
  }
  const auto& names = c.stored.output_columns;
  JobOutput out;
  out.metrics = metrics_json(er.metrics, names);
  out.metrics["mode"] = c.free_run ? "free" : "teacher_forced";
  out.metrics["broken_sensors"] = c.broken_sensors;
  out.metrics["state_noise"] = c.state_noise;
  out.metrics["sequences"] = runs.size();
  // free run: the row (after the warm-up) where the prediction diverged, null when it did not
  if (c.free_run) out.metrics["diverged_at"] = diverged_json(esn::divergence_row(er.predictions.at(0), er.desired.at(0)));
  Json arrays = {{"predicted", columns_json(er.predictions.at(0), names)},
                 {"desired", columns_json(er.desired.at(0), names)}};
  Json pp = path_json(er.predictions.at(0), names, c.stored.pose);
  if (!pp.is_null())
    arrays["path"] = {{"predicted", pp}, {"real", path_json(er.desired.at(0), names, c.stored.pose)}};
  const Json tm = task_metrics(c.stored.task, c.free_run, er.predictions.at(0), er.desired.at(0), names, arrays);
  if (tm.is_object()) out.metrics["task"] = tm;
  out.result = {{"kind", "evaluate"}, {"metrics", out.metrics}, {"arrays", arrays}, {"environment", c.stored.environment},
                {"thinning", thinning_json(static_cast<std::size_t>(er.predictions.at(0).rows()))}};
  if (c.full_arrays)
    out.result["full_arrays"] = store_full_arrays(*env.store, env.job_id, "evaluate",
                                                  {{"predicted", &er.predictions.at(0)}, {"desired", &er.desired.at(0)}}, names);
  return out;
}

// ---- dream --------------------------------------------------------------------------------------

DreamJob DreamJob::from_json(const Json& body, const JobContext& ctx) {
  JsonReader r(body, "");
  r.find("kind");
  DreamJob c;
  c.stored = read_model_and_dataset(r, ctx.store, c.model, c.dataset);
  check_generative(c.stored, "model", "dream");
  r.get("prefix", c.prefix);
  r.get("steps", c.steps);
  c.state_noise = read_state_noise(r);
  c.full_arrays = read_full_arrays(r);
  r.finish();
  if (c.prefix < 1) throw Error("prefix", "must be >= 1");
  if (c.steps < 1) throw Error("steps", "must be >= 1");
  check_limit("steps", static_cast<double>(c.steps), static_cast<double>(ctx.limits.max_steps), "steps");
  check_limit("prefix", static_cast<double>(c.prefix), static_cast<double>(ctx.limits.max_steps), "steps");
  const std::int64_t rows = c.stored.dataset_rows;
  if (c.prefix + c.steps > rows - 1)
    throw Error("steps", "prefix + steps must be at most " + std::to_string(rows - 1) + " (the dataset's rows - 1)");
  // a dream continues one sequence: its rows 0 .. prefix + steps must not cross into the next
  for (std::int64_t s : c.stored.sequence_starts)
    if (s > 0 && s <= c.prefix + c.steps)
      throw Error("steps", "the dream's rows 0 .. " + std::to_string(c.prefix + c.steps) + " cross the start of the dataset's next sequence at row " +
                               std::to_string(s) + ": prefix + steps must be below it");
  return c;
}

Json DreamJob::to_json() const {
  return {{"kind", kName}, {"model", model}, {"dataset", dataset}, {"prefix", prefix}, {"steps", steps},
          {"state_noise", state_noise}, {"arrays", full_arrays ? "full" : "thinned"}};
}

namespace {

// teacher-forced through the prefix (keeping x(prefix) and yhat(prefix)), then free for `steps`
// rows with the readout's own outputs fed back; returns the free-run predictions. Noise-free
// unless the request asked for the model's state noise (then as in training: run.h).
Eigen::MatrixXd dream_outputs(const DreamJob& c, const esn::Model& model, const esn::SequenceView& seq, int O,
                              const JobEnv& env) {
  const int N = model.reservoir.size();
  Eigen::VectorXd x(N), y0(O);
  esn::RunOptions ro;
  ro.cancel = env.cancel;
  esn::RunSpec warm;
  warm.seq = seq;
  warm.t_begin = 0;
  warm.t_end = static_cast<int>(c.prefix);
  warm.mode = esn::RunMode::kTeacherForced;
  warm.noise = c.state_noise && esn::training_noise(model.reservoir.params, warm.mode);
  warm.readout = &model.readout;
  warm.emit_features = false;
  warm.final_state = x.data();
  warm.final_output = y0.data();
  env.report("warm-up", 0.1);
  esn::run_reservoir(model.reservoir, {warm}, ro, *env.ctx);
  env.check_cancel();
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> pred(c.steps, O);
  esn::RunSpec dream;
  dream.seq = seq;
  dream.t_begin = static_cast<int>(c.prefix);
  dream.t_end = static_cast<int>(c.prefix + c.steps);
  dream.mode = esn::RunMode::kFree;
  dream.noise = c.state_noise && esn::training_noise(model.reservoir.params, dream.mode);
  dream.x0 = x.data();
  dream.y0 = y0.data();
  dream.readout = &model.readout;
  dream.emit_features = false;
  dream.predictions = pred.data();
  env.report("dream", 0.4);
  esn::run_reservoir(model.reservoir, {dream}, ro, *env.ctx);
  return pred;
}

}  // namespace

JobOutput run(const DreamJob& c, const JobEnv& env) {
  env.report("load", 0.0);
  esn::Model model = esn::load_model(env.store->model_path(c.model));
  LoadedRows l = load_rows(*env.store, c.dataset, c.stored.inputs, c.stored.outputs, 0, c.prefix + c.steps + 1, {});
  env.check_cancel();
  const int O = static_cast<int>(l.y.cols);
  esn::SequenceView seq{l.u.rows ? l.u.data.data() : nullptr, l.y.data.data(), static_cast<int>(l.y.rows)};
  Eigen::MatrixXd generated = dream_outputs(c, model, seq, O, env);
  if (env.reservoir_steps) env.reservoir_steps->fetch_add(c.prefix + c.steps);
  Eigen::MatrixXd real(c.steps, O);
  for (std::int64_t s = 0; s < c.steps; ++s)
    for (int o = 0; o < O; ++o) real(s, o) = l.y.data[static_cast<std::size_t>((c.prefix + 1 + s) * O + o)];
  const auto& names = c.stored.output_columns;
  esn::ErrorMetrics m = esn::compute_errors(generated, real, "dream");
  JobOutput out;
  out.metrics = metrics_json(m, names);
  out.metrics["prefix"] = c.prefix;
  out.metrics["steps"] = c.steps;
  out.metrics["state_noise"] = c.state_noise;
  out.metrics["diverged_at"] = diverged_json(esn::divergence_row(generated, real));  // the dream step, null: did not
  Json arrays = {{"generated", columns_json(generated, names)}, {"real", columns_json(real, names)}};
  Json gp = path_json(generated, names, c.stored.pose);
  if (!gp.is_null()) arrays["path"] = {{"generated", gp}, {"real", path_json(real, names, c.stored.pose)}};
  const Json tm = task_metrics(c.stored.task, true, generated, real, names, arrays);
  if (tm.is_object()) out.metrics["task"] = tm;
  out.result = {{"kind", "dream"}, {"metrics", out.metrics}, {"arrays", arrays}, {"environment", c.stored.environment},
                {"thinning", thinning_json(static_cast<std::size_t>(c.steps))}};
  if (c.full_arrays)
    out.result["full_arrays"] =
        store_full_arrays(*env.store, env.job_id, "dream", {{"generated", &generated}, {"real", &real}}, names);
  return out;
}

}  // namespace rcnav::server
