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
  if (!c.readout.cv.lambdas.empty() && rows / c.readout.cv.folds <= c.washout + 1)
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
         output_columns == o.output_columns;
}

namespace {

// Without a λ grid: one run over all rows and the fixed λ; with one, the rows are cut into
// cv.folds contiguous segments (one training run each, its own washout) and λ is chosen by CV.
std::vector<esn::TrainingRun> training_runs(const TrainJob& c, const esn::SequenceView& seq) {
  std::vector<esn::TrainingRun> runs;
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

}  // namespace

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
  Json meta = {{"dataset", c.dataset}, {"environment", l.ds.environment},
               {"inputs", c.inputs}, {"outputs", c.outputs},
               {"input_columns", l.u.column_names}, {"output_columns", l.y.column_names},
               {"pose", l.pose}, {"reservoir", c.reservoir.to_json()}, {"features", c.readout.features.to_json()},
               {"readout", readout_to_json(c.readout)},
               {"lambda", model.readout.lambda}, {"washout", c.washout},
               {"train_nmse", tr.train_nmse}, {"samples", tr.samples}};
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

namespace rcnav::server {

// ---- sweep --------------------------------------------------------------------------------------

namespace {

// the reservoir fields a sweep may vary: the field's path in ReservoirParams JSON
const std::vector<std::pair<std::string, std::vector<std::string>>>& sweep_fields() {
  static const std::vector<std::pair<std::string, std::vector<std::string>>> f = {
      {"size", {"size"}},
      {"spectral_radius", {"spectral_radius"}},
      {"leak_rate", {"leak_rate"}},
      {"connectivity", {"connectivity"}},
      {"bias", {"bias"}},
      {"state_noise", {"state_noise"}},
      {"input.scale", {"input", "scale"}},
      {"feedback_weights.scale", {"feedback_weights", "scale"}},
  };
  return f;
}

constexpr int kMaxSweepValues = 50;
constexpr std::int64_t kMaxSweepTrials = 2000;

void set_path(Json& j, const std::vector<std::string>& path, double v) {
  Json* at = &j;
  for (std::size_t i = 0; i + 1 < path.size(); ++i) {
    if (!at->contains(path[i]) || !(*at)[path[i]].is_object()) (*at)[path[i]] = Json::object();
    at = &(*at)[path[i]];
  }
  (*at)[path.back()] = v;
}

const std::vector<std::string>& path_of(const std::string& key) {
  for (const auto& [k, p] : sweep_fields())
    if (k == key) return p;
  std::string list;
  for (const auto& [k, p] : sweep_fields()) list += (list.empty() ? "" : ", ") + k;
  throw Error("grid." + key, "is not a reservoir field a sweep varies (" + list + ")");
}

}  // namespace

std::int64_t SweepJob::points() const {
  std::int64_t n = 1;
  for (const auto& [k, v] : grid) n *= static_cast<std::int64_t>(v.size());
  return n;
}

esn::ReservoirParams SweepJob::params(std::int64_t p, int s, Json* values) const {
  Json j = base.reservoir.to_json();
  Json chosen = Json::object();
  std::int64_t rest = p;
  for (std::size_t i = grid.size(); i-- > 0;) {  // the last key varies fastest
    const auto& [key, vals] = grid[i];
    const double v = vals[static_cast<std::size_t>(rest % static_cast<std::int64_t>(vals.size()))];
    rest /= static_cast<std::int64_t>(vals.size());
    set_path(j, path_of(key), v);
    chosen[key] = v;
  }
  j["seed"] = base.reservoir.seed + static_cast<std::uint64_t>(s);
  if (values) *values = chosen;
  esn::ReservoirParams r = esn::ReservoirParams::from_json(j, "reservoir");
  r.validate("reservoir");
  return r;
}

SweepJob SweepJob::from_json(const Json& body, const JobContext& ctx) {
  if (!body.is_object()) throw Error("body", "expected a JSON object");
  Json train = body;
  SweepJob c;
  const Json grid = train.value("grid", Json());
  if (!grid.is_object() || grid.empty())
    throw Error("grid", "needs an object of reservoir fields, each a list of values, e.g. {\"spectral_radius\": [0.8, 0.9], \"leak_rate\": [0.3, 1]}");
  JsonReader r(body, "");
  c.seeds = r.get_or<int>("seeds", 3);
  const std::string mode = r.get_or<std::string>("mode", "teacher_forced");
  if (mode != "free" && mode != "teacher_forced") throw Error("mode", "must be 'free' or 'teacher_forced'");
  c.free_run = mode == "free";
  c.warmup = r.get_or<int>("warmup", 100);
  for (const char* k : {"grid", "seeds", "mode", "warmup", "test_begin", "test_end"}) train.erase(k);
  train["kind"] = "train";
  c.base = TrainJob::from_json(train, ctx);
  if (c.seeds < 1 || c.seeds > 100) throw Error("seeds", "must be in [1, 100]");
  for (const auto& [key, vals] : grid.items()) {
    path_of(key);
    if (!vals.is_array() || vals.empty()) throw Error("grid." + key, "must be a non-empty list of numbers");
    check_limit("grid." + key, static_cast<double>(vals.size()), kMaxSweepValues, "values");
    std::vector<double> v;
    for (std::size_t i = 0; i < vals.size(); ++i) {
      if (!vals[i].is_number()) throw Error(index_field("grid." + key, i), "must be a number");
      v.push_back(vals[i].get<double>());
    }
    c.grid.emplace_back(key, v);
  }
  std::sort(c.grid.begin(), c.grid.end());  // canonical: key order
  double trials = static_cast<double>(c.seeds);
  for (const auto& [k, v] : c.grid) trials *= static_cast<double>(v.size());
  check_limit("grid", trials, static_cast<double>(kMaxSweepTrials), "trials (points x seeds)");
  check_limit("grid", trials * c.base.reservoir.size, static_cast<double>(ctx.limits.max_runs) * ctx.limits.max_reservoir_size,
              "units over all trials (trials x reservoir size: the server's runs x reservoir limits)");
  // every value must make a valid reservoir (each key's values checked on the base)
  for (const auto& [key, vals] : c.grid)
    for (std::size_t i = 0; i < vals.size(); ++i) {
      Json j = c.base.reservoir.to_json();
      set_path(j, path_of(key), vals[i]);
      try {
        esn::ReservoirParams p = esn::ReservoirParams::from_json(j, "reservoir");
        p.validate("reservoir");
        check_limit("size", p.size, ctx.limits.max_reservoir_size, "units");
      } catch (const Error& e) {
        throw Error(e.code(), index_field("grid." + key, i), e.message());
      }
    }
  c.test_begin = r.get_or<std::int64_t>("test_begin", c.base.end);
  c.test_end = r.get_or<std::int64_t>("test_end", c.base.dataset_rows);
  if (c.test_begin < 0 || c.test_end > c.base.dataset_rows || c.test_end - c.test_begin < c.warmup + 2)
    throw Error("test_end", "the test rows [test_begin, test_end) must lie in the dataset's " +
                                std::to_string(c.base.dataset_rows) + " rows and hold more than warmup + 1 (by default they follow the training rows: give \"end\" below the row count)");
  if (c.warmup < 0) throw Error("warmup", "must be >= 0");
  if (c.free_run && !c.base.reservoir.feedback && !c.base.readout.features.output)
    throw Error(ErrorCode::kUnprocessable, "mode",
                "a free-run sweep needs outputs that reach the next step: \"reservoir\": {\"feedback\": true}");
  return c;
}

Json SweepJob::to_json() const {
  Json j = base.to_json();
  j["kind"] = kName;
  Json g = Json::object();
  for (const auto& [k, v] : grid) g[k] = v;
  j["grid"] = g;
  j["seeds"] = seeds;
  j["test_begin"] = test_begin;
  j["test_end"] = test_end;
  j["mode"] = free_run ? "free" : "teacher_forced";
  j["warmup"] = warmup;
  return j;
}

bool SweepJob::operator==(const SweepJob& o) const {
  return base == o.base && grid == o.grid && seeds == o.seeds && test_begin == o.test_begin && test_end == o.test_end &&
         free_run == o.free_run && warmup == o.warmup;
}

Cost SweepJob::cost() const {
  // every trial is a train job of its size (the largest size value for all: an upper bound) and a
  // test run; the trials run one point at a time, so the memory is one point's seeds
  TrainJob biggest = base;
  for (const auto& [k, v] : grid)
    if (k == "size") biggest.reservoir.size = static_cast<int>(*std::max_element(v.begin(), v.end()));
  const double trials = static_cast<double>(points()) * seeds;
  Cost one = biggest.cost();
  Cost c = one.scaled(trials);
  c.peak_bytes = one.peak_bytes * seeds;
  c.bytes_by_field = one.scaled(seeds).bytes_by_field;
  const double T = static_cast<double>(test_end - test_begin), N = biggest.reservoir.size;
  c.add_reservoir("grid", trials * N * T, trials * T * 2 * N * (N * biggest.reservoir.connectivity + 4));
  return c;
}

JobOutput run(const SweepJob& c, const JobEnv& env) {
  env.report("load", 0.0);
  const TrainJob& b = c.base;
  LoadedRows l = load_rows(*env.store, b.dataset, b.inputs, b.outputs, b.begin, b.end, {});
  LoadedRows t = load_rows(*env.store, b.dataset, b.inputs, b.outputs, c.test_begin, c.test_end, {});
  const esn::SequenceView seq{l.u.rows ? l.u.data.data() : nullptr, l.y.data.data(), static_cast<int>(l.y.rows)};
  const esn::SequenceView test{t.u.rows ? t.u.data.data() : nullptr, t.y.data.data(), static_cast<int>(t.y.rows)};
  const std::vector<esn::TrainingRun> runs = training_runs(b, seq);
  esn::TrainOptions opts = b.readout;
  opts.cancel = env.cancel;
  esn::EvalRun er;
  er.seq = test;
  er.warmup = c.warmup;
  er.mode = c.free_run ? esn::RunMode::kFree : esn::RunMode::kTeacherForced;
  er.run_id = 1;
  Json board = Json::array();
  double best = std::numeric_limits<double>::infinity();
  std::int64_t best_point = -1;
  std::optional<esn::Model> best_model;
  const std::int64_t P = c.points();
  for (std::int64_t p = 0; p < P; ++p) {
    env.check_cancel();
    env.report("trial " + std::to_string(p + 1) + " of " + std::to_string(P), 0.05 + 0.9 * static_cast<double>(p) / P);
    Json values;
    std::vector<esn::Reservoir> res;
    for (int s = 0; s < c.seeds; ++s) res.push_back(esn::build_reservoir(c.params(p, s, &values)));
    std::vector<const esn::Reservoir*> ptrs;
    for (const auto& r : res) ptrs.push_back(&r);
    std::vector<esn::TrainedReadout> tr = esn::train(*env.ctx, ptrs, runs, opts);
    std::vector<const esn::Readout*> ro;
    for (const auto& x : tr) ro.push_back(&x.readout);
    std::vector<esn::EvalResult> ev = esn::evaluate(*env.ctx, ptrs, ro, {er});
    if (env.reservoir_steps)
      env.reservoir_steps->fetch_add(static_cast<std::int64_t>(c.seeds) * (seq.length + test.length));
    std::vector<double> nmse, lambdas;
    for (int s = 0; s < c.seeds; ++s) {
      nmse.push_back(ev[static_cast<std::size_t>(s)].metrics.nmse_mean);
      lambdas.push_back(tr[static_cast<std::size_t>(s)].readout.lambda);
    }
    double mean = 0, var = 0;
    for (double v : nmse) mean += v;
    mean /= c.seeds;
    for (double v : nmse) var += (v - mean) * (v - mean);
    const double sd = c.seeds > 1 ? std::sqrt(var / (c.seeds - 1)) : 0.0;
    board.push_back({{"point", p}, {"params", values}, {"nmse", {{"mean", mean}, {"std", sd}, {"n", c.seeds}}},
                     {"nmse_per_seed", nmse}, {"lambda_per_seed", lambdas}});
    if (std::isfinite(mean) && mean < best) {
      best = mean;
      best_point = p;
      best_model = esn::Model{std::move(res[0]), tr[0].readout, {}, {}};
    }
  }
  // the leaderboard: lowest mean test NMSE first (a non-finite mean last), ties by point
  std::stable_sort(board.begin(), board.end(), [](const Json& a, const Json& b2) {
    const double x = a["nmse"]["mean"].get<double>(), y = b2["nmse"]["mean"].get<double>();
    if (std::isfinite(x) != std::isfinite(y)) return std::isfinite(x);
    return x < y;
  });
  for (std::size_t i = 0; i < board.size(); ++i) board[i]["rank"] = i + 1;
  env.report("store", 0.97);
  JobOutput out;
  Json best_json = Json();
  if (best_model) {
    const std::string id = new_id("mdl");
    env.store->write_file(env.store->model_path(id), [&](const std::string& tmp) { esn::save_model(*best_model, tmp); });
    Json values;
    c.params(best_point, 0, &values);
    Json meta = {{"dataset", b.dataset}, {"environment", l.ds.environment}, {"inputs", b.inputs}, {"outputs", b.outputs},
                 {"input_columns", l.u.column_names}, {"output_columns", l.y.column_names}, {"pose", l.pose},
                 {"reservoir", best_model->reservoir.params.to_json()}, {"features", b.readout.features.to_json()},
                 {"readout", readout_to_json(b.readout)}, {"lambda", best_model->readout.lambda}, {"washout", b.washout},
                 {"sweep", {{"job", env.job_id}, {"params", values}, {"seed", 0}}}};
    env.store->insert_artifact("models", {id, env.job_id, now_seconds(), meta});
    best_json = {{"params", values}, {"nmse", best}, {"model", id}, {"point", best_point}};
  }
  out.metrics = {{"points", P}, {"seeds", c.seeds}, {"trials", P * c.seeds}, {"mode", c.free_run ? "free" : "teacher_forced"},
                 {"best", best_json}};
  // a plot: the test NMSE of each point by rank
  Json ranks = Json::array(), means = Json::array();
  for (const auto& e : board)
    if (std::isfinite(e["nmse"]["mean"].get<double>())) ranks.push_back(e["rank"]), means.push_back(e["nmse"]["mean"]);
  out.result = {{"kind", "sweep"}, {"metrics", out.metrics}, {"leaderboard", board},
                {"arrays", {{"leaderboard", {{"x", ranks}, {"y", means}, {"title", "test NMSE of each point, best first"},
                                              {"x_label", "rank"}, {"y_label", "test NMSE (mean over seeds)"}, {"log_y", true}}}}}};
  return out;
}

}  // namespace rcnav::server
