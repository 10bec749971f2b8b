// Position detection, Setup (b) (kind "localisation"), and the helpers shared with the
// faulty-sensor kind (rcnav/exp/localisation.h; the faulty-sensor test model is in faulty_sensors.cc).
// The paper's findings it checks: localisation_findings.cc.
#include "rcnav/exp/localisation.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "rcnav/core/error.h"
#include "rcnav/core/size_check.h"
#include "rcnav/core/rng.h"
#include "rcnav/esn/metrics.h"
#include "rcnav/esn/run.h"
#include "rcnav/exp/plot.h"
#include "rcnav/exp/report.h"
#include "rcnav/exp/stage.h"
#include "rcnav/sim/environment.h"
#include "rcnav/sim/svg.h"

namespace rcnav::exp::loc {

namespace {
constexpr double kPi = 3.14159265358979323846;
// the two test runs of every reservoir (test_localisation), in evaluate()'s run order
constexpr int kFreeRunTest = 0, kOneStepTest = 1;
}  // namespace

// ---- configuration -----------------------------------------------------------------------------

Protocol Protocol::from_json(const Json& j, const std::string& prefix) {
  JsonReader r(j, prefix);
  Protocol p;
  r.get("train_samples", p.train_samples);
  r.get("test_samples", p.test_samples);
  r.get("offset", p.offset);
  r.get("washout", p.washout);
  r.get("warmup", p.warmup);
  std::string h;
  if (r.get("heading", h)) {
    if (h == "normalised") p.heading = HeadingEncoding::kNormalised;
    else if (h == "sincos") p.heading = HeadingEncoding::kSinCos;
    else if (h == "none") p.heading = HeadingEncoding::kNone;
    else throw Error(r.field("heading"), "must be \"normalised\", \"sincos\" or \"none\", got \"" + h + "\"");
  }
  std::string mode;
  if (r.get("test_mode", mode)) {
    if (mode == "free") p.free_run = true;
    else if (mode == "teacher_forced") p.free_run = false;
    else throw Error(r.field("test_mode"), "must be \"free\" or \"teacher_forced\", got \"" + mode + "\"");
  }
  r.get("feedback_noise", p.feedback_noise);
  std::string start;
  if (r.get("test_start", start)) {
    if (start == "zero") p.continue_from_training = false;
    else if (start == "training_state") p.continue_from_training = true;
    else throw Error(r.field("test_start"), "must be \"zero\" or \"training_state\", got \"" + start + "\"");
  }
  r.finish();
  if (!(p.feedback_noise >= 0.0 && p.feedback_noise <= 10.0)) throw Error(r.field("feedback_noise"), "must be in [0, 10]");
  check_size(r.field("train_samples"), p.train_samples, 10, kMaxSplitSamples);
  check_size(r.field("test_samples"), p.test_samples, 3, kMaxSplitSamples);
  check_size(r.field("offset"), p.offset, 0, kMaxSplitSamples);
  if (p.washout < 0 || p.washout >= p.train_samples - 2) throw Error(r.field("washout"), "must be in [0, train_samples - 2)");
  if (p.warmup < 0 || p.warmup > p.test_samples - 3) throw Error(r.field("warmup"), "must be in [0, test_samples - 3]");
  return p;
}

Json Protocol::to_json() const {
  return Json{{"train_samples", train_samples},
              {"test_samples", test_samples},
              {"offset", offset},
              {"washout", washout},
              {"warmup", warmup},
              {"heading", heading == HeadingEncoding::kSinCos ? "sincos"
                          : heading == HeadingEncoding::kNone ? "none"
                                                               : "normalised"},
              {"test_mode", free_run ? "free" : "teacher_forced"},
              {"feedback_noise", feedback_noise},
              {"test_start", continue_from_training ? "training_state" : "zero"}};
}

Config Config::parse(JsonReader& r, const Experiment& common) {
  Config c;
  c.runs = common.runs;
  c.seed = common.seed;
  c.environment = r.required<std::string>("environment");
  try {
    (void)sim::load_environment(c.environment);
  } catch (const Error& e) {
    throw Error(e.code(), "environment", (e.field().empty() ? "" : e.field() + ": ") + e.message());
  }
  c.simulation = SimulationConfig::from_json(r.require("simulation"), "simulation");
  if (c.simulation.episodes > 0) throw Error("simulation.episodes", "position detection records one run: give \"steps\"");
  const Json* pp = r.find("preprocessing");
  c.preprocessing = PreprocessConfig::from_json(pp ? *pp : Json::object(), "preprocessing");
  const Json* pr = r.find("protocol");
  c.protocol = Protocol::from_json(pr ? *pr : Json::object(), "protocol");
  c.reservoir = reservoir_from_json(r.require("reservoir"), "reservoir");
  const Json* ro = r.find("readout");
  c.readout = esn::ReadoutOptions::from_json(ro ? *ro : Json::object(), "readout");
  if (!c.readout.cv.lambdas.empty()) {
    const int seg = c.protocol.train_samples / c.readout.cv.folds;
    if (seg - c.protocol.washout < 3)
      throw Error("protocol.washout", "every CV segment (train_samples / readout.cv.folds = " + std::to_string(seg) +
                                          " samples) must keep at least 3 samples after the washout");
  }
  return c;
}

Json Config::to_json() const {
  return Json{{"environment", environment},
              {"simulation", simulation.to_json()},
              {"preprocessing", preprocessing.to_json()},
              {"protocol", protocol.to_json()},
              {"reservoir", reservoir_to_json(reservoir)},
              {"readout", readout.to_json()}};
}

Cost Config::cost(const Experiment& e, int outputs) const {
  if (outputs == 0) outputs = protocol.heading == HeadingEncoding::kSinCos ? 4 : protocol.heading == HeadingEncoding::kNone ? 2 : 3;
  // the test runs twice per reservoir: one step and free run
  return recorded_run_cost(e, sim::load_environment(environment), simulation, preprocessing,
                           reservoir_params(*this, outputs), readout, protocol.train_samples,
                           2.0 * protocol.test_samples, "protocol.train_samples");
}

esn::ReservoirParams reservoir_params(const Config& cfg, int outputs) {
  esn::ReservoirParams p = cfg.reservoir;
  p.inputs = sim::kSensors;
  p.outputs = outputs;
  p.feedback = true;
  return p;
}

// ---- data --------------------------------------------------------------------------------------

Data prepare_data(const Config& cfg, ExecutionContext& ctx) {
  const sim::Environment env = sim::load_environment(cfg.environment);
  std::vector<data::Dataset> raw = simulate_datasets(env, cfg.simulation, cfg.seed, 1, ctx);
  const data::Dataset ds = preprocess(raw[0], cfg.preprocessing, cfg.seed, ctx);
  const Protocol& p = cfg.protocol;
  const std::size_t need = static_cast<std::size_t>(p.offset) + p.train_samples + p.test_samples;
  if (ds.steps() < need)
    throw Error("simulation.steps", "the preprocessed stream has " + std::to_string(ds.steps()) +
                                        " samples but offset + train_samples + test_samples = " + std::to_string(need));
  Data d;
  d.raw_steps = static_cast<std::int64_t>(raw[0].steps());
  d.sample_period = ds.sample_period;
  d.heading = p.heading;
  d.pose = data::PoseTransform::from_box(env.world.lo().x, env.world.hi().x, env.world.lo().y, env.world.hi().y);
  switch (p.heading) {
    case HeadingEncoding::kNormalised: d.output_names = {"x_norm", "y_norm", "heading_norm"}; break;
    case HeadingEncoding::kSinCos: d.output_names = {"x_norm", "y_norm", "heading_sin", "heading_cos"}; break;
    case HeadingEncoding::kNone: d.output_names = {"x_norm", "y_norm"}; break;
  }
  d.outputs = static_cast<int>(d.output_names.size());
  const std::size_t b = static_cast<std::size_t>(p.offset), e = b + p.train_samples + p.test_samples;
  data::ChannelMatrixOptions mo;
  mo.pose = d.pose;
  data::ChannelMatrix u = data::channel_matrix(ds, {"distance"}, mo, b, e);
  data::ChannelMatrix y = data::channel_matrix(ds, d.output_names, mo, b, e);
  d.rows = static_cast<int>(e - b);
  d.u = std::move(u.data);
  d.y = std::move(y.data);
  d.train_begin = 0;
  d.train_end = p.train_samples;
  d.test_begin = p.train_samples;
  d.test_end = d.rows;
  return d;
}

std::vector<esn::TrainingRun> training_runs(const Config& cfg, const Data& data, const double* y, int y_cols) {
  (void)y_cols;
  const bool cv = !cfg.readout.cv.lambdas.empty();
  const int segments = cv ? cfg.readout.cv.folds : 1;
  const int n = data.train_end - data.train_begin;
  std::vector<esn::TrainingRun> runs;
  for (int s = 0; s < segments; ++s) {
    const int b = data.train_begin + static_cast<int>(static_cast<std::int64_t>(n) * s / segments);
    const int e = data.train_begin + static_cast<int>(static_cast<std::int64_t>(n) * (s + 1) / segments);
    esn::TrainingRun tr;
    tr.seq.u = data.u.data();
    tr.seq.y = y;
    tr.seq.length = data.rows;
    tr.t_begin = b;
    tr.t_end = e - 1;  // the last step predicts row e - 1, still a training row
    tr.washout = cfg.protocol.washout;
    tr.fold = cv ? s : 0;
    tr.run_id = static_cast<std::uint64_t>(s);
    runs.push_back(tr);
  }
  return runs;
}

WorldPose world_pose(const Data& data, const double* row) {
  WorldPose w;
  w.x = data.pose.world_x(row[0]);
  w.y = data.pose.world_y(row[1]);
  switch (data.heading) {
    case HeadingEncoding::kNormalised: w.heading = data::PoseTransform::world_heading(row[2]); break;
    case HeadingEncoding::kSinCos: w.heading = data::heading_from_sincos(row[2], row[3]); break;
    case HeadingEncoding::kNone: w.heading = std::nan(""); break;  // not predicted
  }
  return w;
}

PoseErrors pose_errors(const Data& data, const double* predicted, const double* desired, int rows, int stride) {
  const int m = data.outputs;
  Eigen::MatrixXd p(rows, m), d(rows, m);
  PoseErrors e;
  double pos = 0, head = 0;
  for (int i = 0; i < rows; ++i) {
    const double* pr = predicted + static_cast<std::size_t>(i) * stride;
    const double* dr = desired + static_cast<std::size_t>(i) * stride;
    for (int o = 0; o < m; ++o) p(i, o) = pr[o], d(i, o) = dr[o];
    WorldPose wp = world_pose(data, pr), wd = world_pose(data, dr);
    pos += std::hypot(wp.x - wd.x, wp.y - wd.y);
    if (data.heading != HeadingEncoding::kNone) head += std::abs(sim::wrap_angle(wp.heading - wd.heading));
  }
  esn::ErrorMetrics em = esn::compute_errors(p, d, "predictions");
  e.nmse = em.nmse_mean;
  e.nmse_per_output.assign(em.nmse.data(), em.nmse.data() + em.nmse.size());
  e.position_error = pos / rows;
  e.heading_error_deg = data.heading == HeadingEncoding::kNone ? std::nan("") : head / rows * 180.0 / kPi;
  return e;
}

// ---- figures -----------------------------------------------------------------------------------

std::string track_figure(const Json& result, const std::string& title) {
  (void)title;
  const Json& a = result.at("arrays");
  if (!a.contains("true") || !a.contains("predicted")) return "";
  sim::Environment env = sim::load_environment(result.at("config").at("environment").get<std::string>());
  auto track = [](const Json& t) {
    data::Dataset d;
    for (std::size_t i = 0; i < t.at("x").size(); ++i) {
      if (t["x"][i].is_null() || t["y"][i].is_null()) continue;
      d.x.push_back(t["x"][i].get<double>());
      d.y.push_back(t["y"][i].get<double>());
      d.heading.push_back(t["heading"][i].is_null() ? 0.0 : t["heading"][i].get<double>());
    }
    return d;
  };
  data::Dataset truth = track(a["true"]), pred = track(a["predicted"]);
  sim::SvgOptions o;
  o.scale = 400.0 / std::max(env.world.hi().x - env.world.lo().x, env.world.hi().y - env.world.lo().y);
  o.locations = false;
  return sim::render_svg(env, {&truth, &pred}, o);
}

// ---- the "localisation" kind -------------------------------------------------------------------

namespace {

// median index of values (the lower middle one)
std::size_t median_index(const std::vector<double>& v) {
  std::vector<std::size_t> idx(v.size());
  std::iota(idx.begin(), idx.end(), 0);
  std::sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) {
    return v[a] < v[b] || (v[a] == v[b] && a < b);
  });
  return idx[(idx.size() - 1) / 2];
}

// ---- the stages of run_localisation, in its order: data → reservoirs → train → test → metrics →
// ---- arrays

// Takes the prepared data; gives the training targets with the teacher-forcing noise of
// protocol.feedback_noise (N(0, σ²) on the training rows of y_d, fed back and targets; a stream per
// row), or an empty vector without it (train on data.y).
std::vector<double> noisy_targets(const Config& cfg, const Data& data) {
  if (!(cfg.protocol.feedback_noise > 0.0)) return {};
  constexpr std::uint64_t kStreamFeedbackNoise = 0x66626e6f697365;  // "fbnoise"
  std::vector<double> y = data.y;
  for (int t = data.train_begin; t < data.train_end; ++t) {
    RngStream g(make_key(cfg.seed, kStreamFeedbackNoise, static_cast<std::uint64_t>(t)));
    for (int o = 0; o < data.outputs; ++o)
      y[static_cast<std::size_t>(t) * data.outputs + o] += cfg.protocol.feedback_noise * g.normal();
  }
  return y;
}

// Takes the reservoirs; gives their readouts trained teacher-forced on the training rows (on the
// noisy targets with protocol.feedback_noise), with the final training states when the test
// continues from them.
std::vector<esn::TrainedReadout> train_localisation(const Config& cfg, const Data& data,
                                                    const std::vector<esn::Reservoir>& res, const RunContext& rc) {
  esn::TrainOptions topt = cfg.readout;
  topt.cancel = rc.cancel;
  topt.keep_final_states = cfg.protocol.continue_from_training;
  const std::vector<double> y_noisy = noisy_targets(cfg, data);
  const double* y_fit = y_noisy.empty() ? data.y.data() : y_noisy.data();
  return esn::train(*rc.ctx, pointers(res), training_runs(cfg, data, y_fit, data.outputs), topt);
}

// Takes the reservoirs and their readouts; gives the test of every reservoir in both modes, from
// the same trained readouts and one batched evaluate() call: run kFreeRunTest (own pose fed back
// after the warm-up) and run kOneStepTest (teacher-forced throughout: the one-step-ahead error).
// Both start alike (the zero state or the last training state at the same row, the same
// teacher-forced warm-up) and score the same rows, noise-free like every evaluation (the state
// noise is a training regulariser).
std::vector<esn::EvalResult> test_localisation(const Config& cfg, const Data& data, const std::vector<esn::Reservoir>& res,
                                               const std::vector<esn::TrainedReadout>& trained, ExecutionContext& ctx) {
  std::vector<const esn::Readout*> ro;
  for (const auto& t : trained) ro.push_back(&t.readout);
  esn::EvalRun er;
  er.seq = esn::SequenceView{data.u.data(), data.y.data(), data.rows};
  er.t_begin = data.test_begin;
  er.t_end = data.test_end - 1;
  if (cfg.protocol.continue_from_training) {
    // the last training run (the last CV segment, or the only one) ends at x(train_end - 1), the
    // state its last step used to predict row train_end - 1; one more step from row train_end - 1
    // (y_d fed back) predicts the first test row, so every test row is scored after the warm-up
    er.t_begin = data.train_end - 1;
    for (const auto& t : trained) er.x0.push_back(t.final_states.back().data());
  }
  er.warmup = cfg.protocol.warmup;
  er.run_id = 1000;
  std::vector<esn::EvalRun> runs(2, er);
  runs[kFreeRunTest].mode = esn::RunMode::kFree;
  runs[kOneStepTest].mode = esn::RunMode::kTeacherForced;
  return esn::evaluate(ctx, pointers(res), ro, runs, cfg.readout.precision);
}

// Takes the test of one reservoir; gives the pose errors of test run `mode` (kFreeRunTest or
// kOneStepTest).
PoseErrors mode_errors(const Data& data, const esn::EvalResult& ev, int mode) {
  // evaluate() returns column-major Eigen matrices; make them row-major for pose_errors
  const Eigen::MatrixXd& p = ev.predictions[mode];
  const Eigen::MatrixXd& d = ev.desired[mode];
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> pr = p, dr = d;
  return pose_errors(data, pr.data(), dr.data(), static_cast<int>(p.rows()), data.outputs);
}

// The per-run values of one test mode, gathered over the reservoirs.
struct ModeColumns {
  std::vector<double> nmse, pos, head;
  std::vector<std::vector<double>> per_out;

  void add(const PoseErrors& e) {
    nmse.push_back(e.nmse);
    pos.push_back(e.position_error);
    head.push_back(e.heading_error_deg);
    per_out.resize(e.nmse_per_output.size());
    for (std::size_t o = 0; o < e.nmse_per_output.size(); ++o) per_out[o].push_back(e.nmse_per_output[o]);
  }
  // {"nmse", "nmse_per_output", "position_error", "heading_error_deg"} summaries, written into `into`
  void write(const Data& data, Json& into) const {
    into["nmse"] = summary(nmse);
    Json po = Json::object();
    for (int o = 0; o < data.outputs; ++o) po[data.output_names[o]] = summary(per_out[o]);
    into["nmse_per_output"] = po;
    into["position_error"] = summary(pos);
    if (data.heading != HeadingEncoding::kNone) into["heading_error_deg"] = summary(head);
  }
};

// {"nmse", "position_error", "heading_error_deg"} of one run in one mode, for its per_run entry
Json run_mode_json(const Data& data, const PoseErrors& e) {
  Json j = {{"nmse", e.nmse}, {"position_error", e.position_error}};
  if (data.heading != HeadingEncoding::kNone) j["heading_error_deg"] = e.heading_error_deg;
  return j;
}

// Takes the tests and readouts; gives the result's per_run entries and metrics (the headline
// measures of the protocol's test_mode at the top level, both modes under "one_step" and
// "free_run"), and returns every run's headline pose NMSE.
std::vector<double> localisation_metrics(const Config& cfg, const Data& data, const std::vector<esn::EvalResult>& ev,
                                         const std::vector<esn::TrainedReadout>& trained, KindOutput* out) {
  const int headline = cfg.protocol.free_run ? kFreeRunTest : kOneStepTest;
  ModeColumns cols[2];
  std::vector<double> lambdas, train_nmse;
  for (int k = 0; k < cfg.runs; ++k) {
    const PoseErrors fr = mode_errors(data, ev[k], kFreeRunTest), os = mode_errors(data, ev[k], kOneStepTest);
    cols[kFreeRunTest].add(fr);
    cols[kOneStepTest].add(os);
    const PoseErrors& e = headline == kFreeRunTest ? fr : os;
    lambdas.push_back(trained[k].readout.lambda);
    train_nmse.push_back(trained[k].train_nmse);
    Json pr_json = Json::object();
    pr_json["run"] = k;
    pr_json["nmse"] = e.nmse;
    pr_json["nmse_per_output"] = e.nmse_per_output;
    pr_json["position_error"] = e.position_error;
    if (data.heading != HeadingEncoding::kNone) pr_json["heading_error_deg"] = e.heading_error_deg;
    pr_json["one_step"] = run_mode_json(data, os);
    pr_json["free_run"] = run_mode_json(data, fr);
    pr_json["train_nmse"] = trained[k].train_nmse;
    pr_json["lambda"] = trained[k].readout.lambda;
    pr_json["jitter"] = trained[k].jitter;
    out->per_run.push_back(pr_json);
  }
  Json& mt = out->metrics;
  cols[headline].write(data, mt);
  mt["test_mode"] = cfg.protocol.free_run ? "free" : "teacher_forced";
  cols[kOneStepTest].write(data, mt["one_step"]);
  cols[kFreeRunTest].write(data, mt["free_run"]);
  mt["train_nmse"] = summary(train_nmse);
  mt["lambda"] = summary(lambdas);
  mt["outputs"] = data.output_names;
  mt["scored_steps"] = ev[0].predictions[0].rows();
  mt["sample_period"] = data.sample_period;
  mt["raw_steps"] = data.raw_steps;
  return cols[headline].nmse;
}

// Takes the test of the figure run `med`; gives the result's arrays: its test track in world units
// next to the true one, and its normalised outputs over the test steps.
Json localisation_arrays(const Config& cfg, const Data& data, const esn::EvalResult& ev, std::size_t med) {
  const int m = data.outputs;
  const int headline = cfg.protocol.free_run ? kFreeRunTest : kOneStepTest;
  const Eigen::MatrixXd& p = ev.predictions[headline];
  const Eigen::MatrixXd& d = ev.desired[headline];
  Json tr = Json::object(), pd = Json::object(), outs_p = Json::object(), outs_d = Json::object();
  std::vector<double> tx, ty, th, px, py, ph, step;
  for (Eigen::Index i = 0; i < p.rows(); ++i) {
    std::vector<double> prow(m), drow(m);
    for (int o = 0; o < m; ++o) prow[o] = p(i, o), drow[o] = d(i, o);
    WorldPose wp = world_pose(data, prow.data()), wd = world_pose(data, drow.data());
    tx.push_back(wd.x), ty.push_back(wd.y), th.push_back(wd.heading);
    px.push_back(wp.x), py.push_back(wp.y), ph.push_back(wp.heading);
    // row index within the test set (continuing from the training state, step 0 predicts row 0)
    step.push_back(static_cast<double>(cfg.protocol.warmup + (cfg.protocol.continue_from_training ? 0 : 1) + i));
  }
  tr["x"] = compact(tx), tr["y"] = compact(ty), tr["heading"] = compact(th);
  pd["x"] = compact(px), pd["y"] = compact(py), pd["heading"] = compact(ph);
  for (int o = 0; o < m; ++o) {
    std::vector<double> cp(p.rows()), cd(p.rows());
    for (Eigen::Index i = 0; i < p.rows(); ++i) cp[i] = p(i, o), cd[i] = d(i, o);
    outs_p[data.output_names[o]] = compact(cp);
    outs_d[data.output_names[o]] = compact(cd);
  }
  Json a = Json::object();
  a["run"] = med;
  a["test_step"] = compact(step);
  a["true"] = tr;
  a["predicted"] = pd;
  a["desired_outputs"] = outs_d;
  a["predicted_outputs"] = outs_p;
  return a;
}

KindOutput run_localisation(const Experiment&, const Config& cfg, const RunContext& rc) {
  ExecutionContext& ctx = *rc.ctx;
  KindOutput out;

  const Data data = run_stage(rc, out, "simulate", 0.0, "data_s", [&] { return prepare_data(cfg, ctx); });
  std::vector<esn::Reservoir> res = run_stage(rc, out, "reservoirs", 0.15, "reservoirs_s", [&] {
    return build_reservoirs(reservoir_params(cfg, data.outputs), cfg.runs, cfg.seed, ctx);
  });
  const std::vector<esn::TrainedReadout> trained =
      run_stage(rc, out, "train", 0.3, "train_s", [&] { return train_localisation(cfg, data, res, rc); });
  const std::vector<esn::EvalResult> ev =
      run_stage(rc, out, "test", 0.8, "test_s", [&] { return test_localisation(cfg, data, res, trained, ctx); });
  const std::vector<double> nmse = localisation_metrics(cfg, data, ev, trained, &out);
  // the figure: the median reservoir by NMSE
  const std::size_t med = median_index(nmse);
  out.arrays = localisation_arrays(cfg, data, ev[med], med);
  return out;
}

// The report's sentence on how a test run starts and which rows it scores (both modes start alike).
std::string test_start_text(const Json& cfg, const Json& m) {
  const Json& pr = cfg.value("protocol", Json::object());
  const int warmup = pr.value("warmup", 50), scored = m.value("scored_steps", 0);
  const bool from_training = pr.value("test_start", std::string("zero")) == "training_state";
  std::string md = "How the test starts (both modes alike, the same " + std::to_string(scored) + " scored rows): from ";
  md += from_training ? "the last training state (the state that predicted training row " +
                            std::to_string(pr.value("train_samples", 0) - 1) + "; the test rows follow the training rows)"
                      : "the zero state at the first test row (the paper does not say how its free run starts)";
  md += ", " + std::to_string(warmup) + " teacher-forced warm-up steps (the desired pose fed back, not scored); then ";
  // the row whose desired pose the first free step feeds back: the step after the warm-up (continuing
  // from the training state the runs begin one row earlier, at the last training row)
  const int first_free = from_training ? warmup - 1 : warmup;
  const std::string row = first_free >= 0 ? "test row " + std::to_string(first_free)
                                          : "training row " + std::to_string(pr.value("train_samples", 0) - 1);
  md += "the one-step (teacher-forced) test keeps feeding back the desired pose, while the free run's first step "
        "starts from the warm-up's last state with the desired pose of " + row +
        " and every later step feeds back its own prediction. ";
  md += "The headline mode (`protocol.test_mode`) is " +
        std::string(m.value("test_mode", std::string("free")) == "free" ? "the free run" : "the one step") +
        "; the paper's numbers are free-run. ";
  return md;
}

std::string markdown(const Json& res) {
  const Json& m = res.at("metrics");
  const Json& paper = res.at("paper");
  const std::string name = res.at("name").get<std::string>();
  const Json& cfg = res.at("config");
  std::string env = cfg.at("environment").get<std::string>();
  std::string md = "### Position detection, Setup (b), " + env + " (`" + name + "`)\n\n";
  std::string paper_nmse = "–";
  if (paper.contains("nmse") && paper["nmse"].is_object())
    paper_nmse = fmt_num(paper["nmse"].value("mean", 0.0), 3) + " ± " + fmt_num(paper["nmse"].value("std", 0.0), 3);
  const Json& os = m.at("one_step");
  const Json& fr = m.at("free_run");
  md += "| measure (" + std::to_string(m.at("nmse").value("n", 0)) +
        " reservoirs) | one step (teacher-forced) | free run | paper (free run) |\n|---|---|---|---|\n";
  md += "| test NMSE (mean over " + std::to_string(m.at("outputs").size()) + " outputs) | " + fmt_mean_std(os.at("nmse")) +
        " | " + fmt_mean_std(fr.at("nmse")) + " | " + paper_nmse + " |\n";
  for (const auto& [k, v] : fr.at("nmse_per_output").items())
    md += "| NMSE " + k + " | " + fmt_mean_std(os.at("nmse_per_output").at(k)) + " | " + fmt_mean_std(v) + " | – |\n";
  md += "| position error (d.u.) | " + fmt_mean_std(os.at("position_error"), 1) + " | " +
        fmt_mean_std(fr.at("position_error"), 1) + " | – |\n";
  if (fr.contains("heading_error_deg"))
    md += "| heading error (degrees) | " + fmt_mean_std(os.at("heading_error_deg"), 1) + " | " +
          fmt_mean_std(fr.at("heading_error_deg"), 1) + " | – |\n";
  md += "| training NMSE (teacher-forced, one step) | " + fmt_mean_std(m.at("train_nmse")) + " | – | – |\n";
  md += "| ridge λ chosen by validation | " + fmt_num(m.at("lambda").value("mean", 0.0), 3) +
        " (mean; range " + fmt_num(m.at("lambda").value("min", 0.0), 2) + " … " +
        fmt_num(m.at("lambda").value("max", 0.0), 2) + ") | the same readout | not given |\n\n";
  md += test_start_text(cfg, m);
  if (cfg.value("protocol", Json::object()).value("heading", std::string("normalised")) == "normalised")
    md += "The normalised heading (h + π)/2π jumps between 0 and 1 whenever the robot's heading crosses ±180°; "
          "a smooth free-running readout cannot follow the jump, so the heading output dominates the mean NMSE "
          "(compare its column with x and y); `\"protocol\": {\"heading\": \"sincos\"}` trains on (sin h, cos h) "
          "instead. ";
  md += "Figures: the median reservoir's test track (headline mode) on the map (the true track is drawn first, the "
        "prediction second) and its outputs over time (like the paper's Fig. 8).\n";
  return md;
}

std::map<std::string, std::string> figures(const Json& res) {
  std::map<std::string, std::string> f;
  std::string svg = track_figure(res, "");
  if (!svg.empty()) f["tracks"] = svg;
  // the outputs over time, like the paper's Fig. 8
  const Json& a = res.at("arrays");
  if (a.contains("test_step")) {
    std::vector<Series> s;
    const char* colours[] = {"#1f77b4", "#2ca02c", "#d62728", "#9467bd"};
    int c = 0;
    for (const auto& [k, v] : a.at("desired_outputs").items()) {
      Series d, p;
      d.label = k + " target";
      p.label = k + " predicted";
      d.color = p.color = colours[c++ % 4];
      d.opacity = 0.45;
      for (std::size_t i = 0; i < v.size(); ++i) {
        double t = a["test_step"][i].get<double>();
        d.x.push_back(t);
        d.y.push_back(v[i].is_null() ? NAN : v[i].get<double>());
        const Json& pv = a["predicted_outputs"][k][i];
        p.x.push_back(t);
        p.y.push_back(pv.is_null() ? NAN : pv.get<double>());
      }
      s.push_back(d);
      s.push_back(p);
    }
    PlotOptions o;
    o.title = "Position detection on test data, " + res["config"]["environment"].get<std::string>() + " (median run)";
    o.xlabel = "test step";
    o.ylabel = "normalised output";
    o.width = 760;
    f["outputs"] = svg_plot(s, o);
  }
  return f;
}

}  // namespace

ExperimentKind localisation_kind() {
  return typed_kind<Config>(
      "localisation",
      "Position detection, Setup (b): distance sensors in, normalised pose out and fed back; one-step and free-run "
      "test NMSE",
      run_localisation, markdown, figures);
}

}  // namespace rcnav::exp::loc
