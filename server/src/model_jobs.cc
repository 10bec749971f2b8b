// The model jobs: train (dataset -> stored model), evaluate (model + dataset -> metrics and
// predictions, optionally with broken sensors) and dream (model + dataset prefix -> free run).
#include <algorithm>
#include <filesystem>

#include "rcnav/esn/model_io.h"
#include "rcnav/esn/reservoir.h"
#include "rcnav/esn/run.h"
#include "rcnav/esn/trainer.h"
#include "rcnav/server/job_kinds.h"
#include "rcnav/sim/dataset_io.h"
#include "rcnav/sim/environment.h"
#include "rcnav/sim/preprocess.h"

namespace rcnav::server {

namespace fs = std::filesystem;

namespace {

ArtifactRecord need(const std::optional<ArtifactRecord>& a, const std::string& field, const std::string& what,
                           const std::string& id) {
  if (!a) throw Error(ErrorCode::kNotFound, field, "no " + what + " with id '" + id + "'");
  return *a;
}

// channel_matrix options of an environment: x_norm / y_norm over its box, one-hot widths from it
sim::ChannelMatrixOptions channel_options(const std::string& env_name) {
  sim::Environment e = sim::load_environment(env_name);
  sim::ChannelMatrixOptions o;
  o.pose = sim::PoseTransform::from_box(e.world.lo().x, e.world.hi().x, e.world.lo().y, e.world.hi().y);
  o.num_locations = 0;
  for (const auto& l : e.world.locations()) o.num_locations = std::max(o.num_locations, l.id + 1);
  o.num_targets = static_cast<int>(e.world.objects().size());
  return o;
}

// Number of columns of the channels (validates the names, "field[i]" on an unknown one).
std::vector<std::string> columns_of(const std::vector<std::string>& channels, const sim::ChannelMatrixOptions& o,
                                    const std::string& field) {
  if (channels.empty()) return {};
  sim::Dataset one;
  one.distance.assign(sim::kSensors, 1.0);
  one.colour.assign(sim::kSensors, 0.0);
  one.contact.assign(sim::kSensors, 0.0);
  one.actuator = {0.0};
  one.x = {o.pose->x_min};
  one.y = {o.pose->y_min};
  one.heading = {0.0};
  one.location = {-1};
  one.target = {-1};
  one.episode = {0};
  try {
    return sim::channel_matrix(one, channels, o).column_names;
  } catch (const Error& e) {
    std::string f = e.field();
    if (f.rfind("channels", 0) == 0) f = field + f.substr(8);
    throw Error(e.code(), f, e.message());
  }
}

struct Rows {
  std::int64_t begin = 0, end = -1;
};
Rows read_rows(JsonReader& r, std::int64_t steps) {
  Rows rows;
  rows.begin = r.get_or<std::int64_t>("begin", 0);
  rows.end = r.get_or<std::int64_t>("end", steps);
  if (rows.begin < 0 || rows.begin >= steps) throw Error("begin", "must be in [0, " + std::to_string(steps) + ")");
  if (rows.end <= rows.begin + 1 || rows.end > steps)
    throw Error("end", "must be in (begin + 1, " + std::to_string(steps) + "]");
  return rows;
}

Json columns_json(const Eigen::MatrixXd& m, const std::vector<std::string>& names) {
  Json o = Json::object();
  for (Eigen::Index c = 0; c < m.cols(); ++c) {
    std::vector<double> v(static_cast<std::size_t>(m.rows()));
    for (Eigen::Index i = 0; i < m.rows(); ++i) v[static_cast<std::size_t>(i)] = m(i, c);
    o[names[static_cast<std::size_t>(c)]] = thin(v, 4000);
  }
  return o;
}

// x/y in world units when the outputs hold x_norm and y_norm; null otherwise
Json path_json(const Eigen::MatrixXd& m, const std::vector<std::string>& names, const Json& pose) {
  auto ix = std::find(names.begin(), names.end(), "x_norm");
  auto iy = std::find(names.begin(), names.end(), "y_norm");
  if (ix == names.end() || iy == names.end()) return Json();
  sim::PoseTransform t = sim::pose_transform_from_json(pose, "pose");
  std::vector<double> x, y;
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    x.push_back(t.world_x(m(i, ix - names.begin())));
    y.push_back(t.world_y(m(i, iy - names.begin())));
  }
  return {{"x", thin(x, 4000)}, {"y", thin(y, 4000)}};
}

Json pose_json(const sim::PoseTransform& p) {
  return {{"x_min", p.x_min}, {"x_max", p.x_max}, {"y_min", p.y_min}, {"y_max", p.y_max}};
}

Json metrics_json(const esn::ErrorMetrics& m, const std::vector<std::string>& names) {
  Json per = Json::object();
  for (Eigen::Index c = 0; c < m.nmse.size(); ++c) per[names[static_cast<std::size_t>(c)]] = m.nmse(c);
  return {{"nmse", m.nmse_mean}, {"nrmse", m.nrmse}, {"mse", m.mean_mse}, {"samples", m.samples}, {"nmse_per_output", per}};
}

struct Loaded {
  sim::Dataset ds;
  sim::ChannelMatrix u, y;
  Json pose;
};

Loaded load_matrices(Store& store, const std::string& dataset_id, const Json& inputs, const Json& outputs,
                     std::int64_t begin, std::int64_t end, const std::vector<int>& broken) {
  Loaded l;
  l.ds = sim::read_dataset(store.dataset_path(dataset_id));
  if (!broken.empty()) sim::mask_sensors(l.ds, broken);
  sim::ChannelMatrixOptions o = channel_options(l.ds.environment);
  l.pose = pose_json(*o.pose);
  auto in = inputs.get<std::vector<std::string>>();
  auto out = outputs.get<std::vector<std::string>>();
  if (!in.empty())
    l.u = sim::channel_matrix(l.ds, in, o, static_cast<std::size_t>(begin), static_cast<std::size_t>(end));
  l.y = sim::channel_matrix(l.ds, out, o, static_cast<std::size_t>(begin), static_cast<std::size_t>(end));
  return l;
}

// model id -> (its meta, the dataset id check)
Json model_meta(Store& store, const std::string& id, const std::string& field) {
  return need(store.get_artifact("models", id), field, "model", id).meta;
}

}  // namespace

// ---- train --------------------------------------------------------------------------------------

Json prepare_train(JsonReader& r, const Limits& limits, Store& store) {
  Json req = {{"kind", "train"}};
  std::string ds_id = r.required<std::string>("dataset");
  const ArtifactRecord ds = need(store.get_artifact("datasets", ds_id), "dataset", "dataset", ds_id);
  std::int64_t steps = ds.meta.at("steps").get<std::int64_t>();
  auto inputs = r.get_or<std::vector<std::string>>("inputs", {"distance", "colour"});
  auto outputs = r.get_or<std::vector<std::string>>("outputs", {"x_norm", "y_norm"});
  if (outputs.empty()) throw Error("outputs", "needs at least one channel");
  sim::ChannelMatrixOptions o = channel_options(ds.meta.at("environment").get<std::string>());
  auto in_cols = columns_of(inputs, o, "inputs");
  auto out_cols = columns_of(outputs, o, "outputs");
  Json res_json = Json::object();
  if (const Json* p = r.find("reservoir")) {
    if (!p->is_object()) throw Error("reservoir", "expected an object");
    res_json = *p;
  }
  if (res_json.contains("inputs") || res_json.contains("outputs"))
    throw Error(res_json.contains("inputs") ? "reservoir.inputs" : "reservoir.outputs",
                "is set from the channels; do not give it");
  esn::ReservoirParams params = esn::ReservoirParams::from_json(res_json, "reservoir");
  params.inputs = static_cast<int>(in_cols.size());
  params.outputs = static_cast<int>(out_cols.size());
  if (params.size > limits.max_reservoir_size)
    throw Error(ErrorCode::kLimit, "reservoir.size",
                "exceeds the server's limit of " + std::to_string(limits.max_reservoir_size) + " units");
  params.validate("reservoir");
  esn::FeatureSpec features;
  if (const Json* f = r.find("features")) features = esn::FeatureSpec::from_json(*f, "features");
  double lambda = r.get_or<double>("lambda", 1e-6);
  check_range("lambda", lambda, 0.0, 1e12);
  Json cv;  // null: the fixed lambda
  if (const Json* c = r.find("cv")) cv = esn::CvOptions::from_json(*c, "cv").to_json();
  int washout = r.get_or<int>("washout", 100);
  esn::FreeRunTrainingOptions frt;
  if (const Json* f = r.find("free_run_training")) {
    frt = esn::FreeRunTrainingOptions::from_json(*f, "free_run_training");
    check_free_run_training_limits(frt, limits, "free_run_training");
  }
  Rows rows = read_rows(r, steps);
  r.finish();
  if (washout < 0 || washout >= rows.end - rows.begin - 1) throw Error("washout", "must be in [0, rows - 1)");
  if (!cv.is_null()) {
    int folds = cv.at("folds").get<int>();
    if ((rows.end - rows.begin) / folds <= washout + 1)
      throw Error("cv.folds", "each of the folds (contiguous segments of the rows) must be longer than washout + 1");
  }
  if (rows.end - rows.begin > limits.max_steps)
    throw Error(ErrorCode::kLimit, "end", "more rows than the server's limit of " + std::to_string(limits.max_steps));
  req["dataset"] = ds_id;
  req["inputs"] = inputs;
  req["outputs"] = outputs;
  req["reservoir"] = params.to_json();
  req["features"] = features.to_json();
  req["lambda"] = lambda;
  req["cv"] = cv;
  req["free_run_training"] = frt.to_json();
  req["washout"] = washout;
  req["begin"] = rows.begin;
  req["end"] = rows.end;
  return req;
}

JobOutput run_train(const Json& req, const JobEnv& env) {
  env.report("load", 0.0);
  Loaded l = load_matrices(*env.store, req.at("dataset"), req.at("inputs"), req.at("outputs"), req.at("begin"),
                           req.at("end"), {});
  env.check_cancel();
  env.report("build", 0.1);
  esn::ReservoirParams params = esn::ReservoirParams::from_json(req.at("reservoir"), "reservoir");
  esn::Reservoir reservoir = esn::build_reservoir(params);
  env.check_cancel();
  env.report("train", 0.4);
  const int T = static_cast<int>(l.y.rows);
  esn::TrainOptions opts;
  opts.features = esn::FeatureSpec::from_json(req.at("features"), "features");
  opts.ridge.lambda = req.at("lambda").get<double>();
  if (req.contains("free_run_training"))  // absent in requests stored before it existed
    opts.free_run_training = esn::FreeRunTrainingOptions::from_json(req.at("free_run_training"), "free_run_training");
  opts.cancel = env.cancel;
  // without "cv": one run over all rows and the fixed lambda; with it, the rows are cut into
  // `folds` contiguous segments (one training run each, its own washout) and lambda is chosen by CV
  std::vector<esn::TrainingRun> runs;
  const esn::SequenceView seq{l.u.rows ? l.u.data.data() : nullptr, l.y.data.data(), T};
  const Json& cvj = req.contains("cv") ? req.at("cv") : Json();
  if (cvj.is_null()) {
    opts.cv.lambdas.clear();
    esn::TrainingRun run;
    run.seq = seq;
    run.washout = req.at("washout").get<int>();
    runs.push_back(run);
  } else {
    opts.cv = esn::CvOptions::from_json(cvj, "cv");
    const int k = opts.cv.folds;
    for (int f = 0; f < k; ++f) {
      esn::TrainingRun run;
      run.seq = seq;
      run.t_begin = static_cast<int>(static_cast<std::int64_t>(T - 1) * f / k);
      run.t_end = static_cast<int>(static_cast<std::int64_t>(T - 1) * (f + 1) / k);
      run.washout = req.at("washout").get<int>();
      run.fold = f;
      run.run_id = static_cast<std::uint64_t>(f);
      runs.push_back(run);
    }
  }
  esn::TrainedReadout tr = esn::train(*env.ctx, {&reservoir}, runs, opts).at(0);
  if (env.reservoir_steps) env.reservoir_steps->fetch_add(T - 1, std::memory_order_relaxed);
  env.check_cancel();

  env.report("store", 0.9);
  std::string id = new_id("mdl");
  std::string dir = env.store->model_path(id);
  esn::Model model{std::move(reservoir), std::move(tr.readout), {}, {}};
  esn::save_model(model, dir + ".tmp");
  fs::rename(dir + ".tmp", dir);
  Json metrics = {{"model", id}, {"train_nmse", tr.train_nmse}, {"samples", tr.samples},
                  {"lambda", model.readout.lambda}, {"reservoir_size", params.size}, {"jitter", tr.jitter},
                  {"cross_validated", tr.cross_validated}};
  Json meta = {{"dataset", req.at("dataset")}, {"environment", l.ds.environment},
               {"inputs", req.at("inputs")}, {"outputs", req.at("outputs")},
               {"input_columns", l.u.column_names}, {"output_columns", l.y.column_names},
               {"pose", l.pose}, {"reservoir", req.at("reservoir")}, {"features", req.at("features")},
               {"lambda", model.readout.lambda}, {"washout", req.at("washout")},
               {"train_nmse", tr.train_nmse}, {"samples", tr.samples}};
  env.store->insert_artifact("models", {id, env.job_id, now_seconds(), meta});
  JobOutput out;
  out.metrics = metrics;
  out.result = {{"kind", "train"}, {"model", id}, {"metrics", metrics}, {"model_meta", meta}};
  return out;
}

namespace {

// The "model" and "dataset" fields of an evaluate or dream request: both must exist.
struct ModelOnDataset {
  std::string model, dataset;
  Json meta;           // the model's metadata
  ArtifactRecord ds;   // the dataset's record
};

ModelOnDataset read_model_and_dataset(JsonReader& r, Store& store) {
  ModelOnDataset md;
  md.model = r.required<std::string>("model");
  md.meta = model_meta(store, md.model, "model");
  md.dataset = r.required<std::string>("dataset");
  md.ds = need(store.get_artifact("datasets", md.dataset), "dataset", "dataset", md.dataset);
  return md;
}

// the dataset must have been recorded in the environment the model was trained in
void check_same_environment(const ModelOnDataset& md) {
  const std::string recorded = md.ds.meta.value("environment", ""), trained = md.meta.value("environment", "");
  if (recorded != trained)
    throw Error("dataset", "was recorded in environment '" + recorded + "' but the model was trained in '" + trained + "'");
}

}  // namespace

// ---- evaluate -----------------------------------------------------------------------------------

Json prepare_evaluate(JsonReader& r, const Limits& limits, Store& store) {
  Json req = {{"kind", "evaluate"}};
  const ModelOnDataset md = read_model_and_dataset(r, store);
  const std::string& model = md.model;
  const std::string& ds_id = md.dataset;
  const ArtifactRecord& ds = md.ds;
  std::int64_t steps = ds.meta.at("steps").get<std::int64_t>();
  std::string mode = r.get_or<std::string>("mode", "teacher_forced");
  if (mode != "free" && mode != "teacher_forced") throw Error("mode", "must be 'free' or 'teacher_forced'");
  int warmup = r.get_or<int>("warmup", 100);
  auto broken = r.get_or<std::vector<int>>("broken_sensors", {});
  Rows rows = read_rows(r, steps);
  r.finish();
  if (warmup < 0 || warmup >= rows.end - rows.begin - 1) throw Error("warmup", "must be in [0, rows - 1)");
  for (std::size_t i = 0; i < broken.size(); ++i)
    if (broken[i] < 0 || broken[i] >= sim::kSensors) throw Error(index_field("broken_sensors", i), "must be in [0, 16]");
  check_same_environment(md);
  if (rows.end - rows.begin > limits.max_steps)
    throw Error(ErrorCode::kLimit, "end", "more rows than the server's limit of " + std::to_string(limits.max_steps));
  req["model"] = model;
  req["dataset"] = ds_id;
  req["mode"] = mode;
  req["warmup"] = warmup;
  req["broken_sensors"] = broken;
  req["begin"] = rows.begin;
  req["end"] = rows.end;
  return req;
}

JobOutput run_evaluate(const Json& req, const JobEnv& env) {
  env.report("load", 0.0);
  Json meta = model_meta(*env.store, req.at("model"), "model");
  esn::Model model = esn::load_model(env.store->model_path(req.at("model")));
  Loaded l = load_matrices(*env.store, req.at("dataset"), meta.at("inputs"), meta.at("outputs"), req.at("begin"),
                           req.at("end"), req.at("broken_sensors").get<std::vector<int>>());
  env.check_cancel();
  env.report("evaluate", 0.2);
  esn::EvalRun run;
  run.seq = {l.u.rows ? l.u.data.data() : nullptr, l.y.data.data(), static_cast<int>(l.y.rows)};
  run.warmup = req.at("warmup").get<int>();
  run.mode = req.at("mode") == "free" ? esn::RunMode::kFree : esn::RunMode::kTeacherForced;
  run.run_id = 1;
  esn::EvalResult er = esn::evaluate(*env.ctx, {&model.reservoir}, {&model.readout}, {run}).at(0);
  if (env.reservoir_steps) env.reservoir_steps->fetch_add(static_cast<std::int64_t>(l.y.rows) - 1);
  auto names = meta.at("output_columns").get<std::vector<std::string>>();
  JobOutput out;
  out.metrics = metrics_json(er.metrics, names);
  out.metrics["mode"] = req.at("mode");
  out.metrics["broken_sensors"] = req.at("broken_sensors");
  Json arrays = {{"predicted", columns_json(er.predictions.at(0), names)},
                 {"desired", columns_json(er.desired.at(0), names)}};
  Json pp = path_json(er.predictions.at(0), names, meta.at("pose"));
  if (!pp.is_null()) arrays["path"] = {{"predicted", pp}, {"real", path_json(er.desired.at(0), names, meta.at("pose"))}};
  out.result = {{"kind", "evaluate"}, {"metrics", out.metrics}, {"arrays", arrays}, {"environment", meta.at("environment")}};
  return out;
}

// ---- dream --------------------------------------------------------------------------------------

Json prepare_dream(JsonReader& r, const Limits& limits, Store& store) {
  Json req = {{"kind", "dream"}};
  const ModelOnDataset md = read_model_and_dataset(r, store);
  const std::string& model = md.model;
  const std::string& ds_id = md.dataset;
  const ArtifactRecord& ds = md.ds;
  std::int64_t rows = ds.meta.at("steps").get<std::int64_t>();
  std::int64_t prefix = r.get_or<std::int64_t>("prefix", 500);
  std::int64_t steps = r.get_or<std::int64_t>("steps", 1000);
  r.finish();
  if (prefix < 1) throw Error("prefix", "must be >= 1");
  if (steps < 1) throw Error("steps", "must be >= 1");
  if (steps > limits.max_steps)
    throw Error(ErrorCode::kLimit, "steps", "exceeds the server's limit of " + std::to_string(limits.max_steps) + " steps");
  if (prefix + steps > rows - 1)
    throw Error("steps", "prefix + steps must be at most " + std::to_string(rows - 1) + " (the dataset's rows - 1)");
  check_same_environment(md);
  req["model"] = model;
  req["dataset"] = ds_id;
  req["prefix"] = prefix;
  req["steps"] = steps;
  return req;
}

JobOutput run_dream(const Json& req, const JobEnv& env) {
  env.report("load", 0.0);
  Json meta = model_meta(*env.store, req.at("model"), "model");
  esn::Model model = esn::load_model(env.store->model_path(req.at("model")));
  const std::int64_t prefix = req.at("prefix"), steps = req.at("steps");
  Loaded l = load_matrices(*env.store, req.at("dataset"), meta.at("inputs"), meta.at("outputs"), 0, prefix + steps + 1, {});
  env.check_cancel();
  const int N = model.reservoir.size();
  const int O = static_cast<int>(l.y.cols);
  esn::SequenceView seq{l.u.rows ? l.u.data.data() : nullptr, l.y.data.data(), static_cast<int>(l.y.rows)};
  Eigen::VectorXd x(N), y0(O);
  esn::RunOptions ro;
  ro.cancel = env.cancel;
  // teacher-forced through the prefix, keeping x(prefix) and yhat(prefix)
  esn::RunSpec warm;
  warm.seq = seq;
  warm.t_begin = 0;
  warm.t_end = static_cast<int>(prefix);
  warm.mode = esn::RunMode::kTeacherForced;
  warm.readout = &model.readout;
  warm.emit_features = false;
  warm.final_state = x.data();
  warm.final_output = y0.data();
  env.report("warm-up", 0.1);
  esn::run_reservoir(model.reservoir, {warm}, ro, *env.ctx);
  env.check_cancel();
  // then free: the readout's own outputs are fed back
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> pred(steps, O);
  esn::RunSpec dream;
  dream.seq = seq;
  dream.t_begin = static_cast<int>(prefix);
  dream.t_end = static_cast<int>(prefix + steps);
  dream.mode = esn::RunMode::kFree;
  dream.x0 = x.data();
  dream.y0 = y0.data();
  dream.readout = &model.readout;
  dream.emit_features = false;
  dream.predictions = pred.data();
  env.report("dream", 0.4);
  esn::run_reservoir(model.reservoir, {dream}, ro, *env.ctx);
  if (env.reservoir_steps) env.reservoir_steps->fetch_add(prefix + steps);
  Eigen::MatrixXd generated = pred;
  Eigen::MatrixXd real(steps, O);
  for (std::int64_t s = 0; s < steps; ++s)
    for (int c = 0; c < O; ++c) real(s, c) = l.y.data[static_cast<std::size_t>((prefix + 1 + s) * O + c)];
  auto names = meta.at("output_columns").get<std::vector<std::string>>();
  esn::ErrorMetrics m = esn::compute_errors(generated, real, "dream");
  JobOutput out;
  out.metrics = metrics_json(m, names);
  out.metrics["prefix"] = prefix;
  out.metrics["steps"] = steps;
  Json arrays = {{"generated", columns_json(generated, names)}, {"real", columns_json(real, names)}};
  Json gp = path_json(generated, names, meta.at("pose"));
  if (!gp.is_null()) arrays["path"] = {{"generated", gp}, {"real", path_json(real, names, meta.at("pose"))}};
  out.result = {{"kind", "dream"}, {"metrics", out.metrics}, {"arrays", arrays}, {"environment", meta.at("environment")}};
  return out;
}

}  // namespace rcnav::server
