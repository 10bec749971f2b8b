// The T-maze road-sign task, Setup (a) of the paper (kind "tmaze"; presets tmaze_e1/e2/e3).
//
// Pipeline: one robot records `simulation.episodes` T-maze episodes as one continuous stream;
// sensor noise is added and the whole stream is resampled (preprocessing block), then split into
// episodes by the episode channel. Each episode is one sequence (u = 17 distance + 17 colour, y =
// actuator), run from a zero state. Outer k-fold CV by episode (3 folds: 40 train / 20 test);
// inside each training set the ridge λ is chosen by the trainer's CV over episodes. All
// reservoirs of the experiment are trained and evaluated in one batched call per fold.
// Beyond the paper: the fold-0 readouts drive the simulated robot in closed loop, and the same
// protocol runs on variants of the environment (stem length ±30%) for the sensitivity table.
// This file owns the config, the kind's run (the stages in order), the report and the figures;
// the stages (data, CV, closed loop) and the metric have their own files (rcnav/exp/tmaze.h).
#include "rcnav/exp/tmaze.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>

#include "rcnav/core/error.h"
#include "rcnav/core/size_check.h"
#include "rcnav/esn/estimate.h"
#include "rcnav/esn/run.h"
#include "rcnav/esn/trainer.h"
#include "rcnav/exp/common.h"
#include "rcnav/exp/experiment.h"
#include "rcnav/exp/plot.h"
#include "rcnav/exp/kind_reports.h"
#include "rcnav/exp/report.h"
#include "rcnav/data/preprocess.h"
#include "rcnav/sim/simulation.h"

namespace rcnav::exp::tmaze {

// ---- configuration -------------------------------------------------------------------------------

namespace {

constexpr int kInputs = 2 * sim::kSensors;  // 17 distance + 17 colour

struct ClosedLoopConfig {
  bool enabled = false;
  int episodes = 10;               // closed-loop episodes per reservoir (sides alternate, left first)
  double step_limit_factor = 2.0;  // raw-step limit = factor x mean raw length of the recorded episodes
  int paths = 4;                   // paths of reservoir 0 kept for the figure
  int path_every = 10;             // raw steps between kept path points
  bool operator==(const ClosedLoopConfig&) const = default;
};

constexpr int kMaxVariants = 20;  // hard cap of the sensitivity variants, all axes together (Error(kLimit) above)

// The controls: the whole protocol again with the mechanism removed, on the first `runs` reservoirs.
struct ControlsConfig {
  bool sign_removed = false;       // the sign sensed by no sensor: what the maze gives without the cue
  bool causal_resampling = false;  // the causal moving-average filter instead of Matlab's (no future samples)
  int runs = 10;                   // [1, Experiment::kMaxRuns], then at most the experiment's runs
  bool any() const { return sign_removed || causal_resampling; }
  bool operator==(const ControlsConfig&) const = default;
};

struct SensitivityConfig {
  std::vector<std::string> environments;  // bundled variants of the environment (e.g. stem ±30%)
  std::vector<double> stem_lengths;       // the environment with its stem this long (with_stem_length)
  std::vector<double> sign_lengths;       // ... with signs this long (with_sign_length)
  std::vector<int> q;                     // ... resampled by these factors (robot speed in samples)
  bool sign_removed = false;              // every variant also without the sign (the memory control)
  int runs = 10;                          // reservoirs per variant: the first `runs` of the experiment
                                          // ([1, Experiment::kMaxRuns], then at most the experiment's runs)
  std::size_t variants() const { return environments.size() + stem_lengths.size() + sign_lengths.size() + q.size(); }
  bool operator==(const SensitivityConfig&) const = default;
};

sim::Environment load_env(const std::string& name, const std::string& field) {
  try {
    return sim::load_environment(name);
  } catch (const Error& e) {
    throw Error(e.code(), field, e.message());
  }
}

// The tmaze kind's typed config (experiment.h, TypedConfig).
struct Config {
  std::uint64_t seed = 1;   // the experiment's (common fields)
  int runs = 1;
  std::string environment;
  SimulationConfig simulation;
  PreprocessConfig preprocessing;
  esn::ReservoirParams reservoir;
  esn::ReadoutOptions readout;
  int folds = 3;            // outer CV folds by episode
  bool shuffle = false;     // shuffle the episodes before cutting the folds
  ArmOptions arm;           // "ends in the arm" tolerance
  int tracks = 4;           // test tracks (reservoir 0, fold 0) kept for the figure
  bool baseline = false;    // also fit a memoryless readout (inputs and bias only, no reservoir state)
  ClosedLoopConfig closed_loop;
  ControlsConfig controls;
  SensitivityConfig sensitivity;

  static Config parse(JsonReader& r, const Experiment& common);
  Json to_json() const;
  Cost cost(const Experiment& e) const;
  bool operator==(const Config&) const = default;
};

Config Config::parse(JsonReader& r, const Experiment& common) {
  Config c;
  c.seed = common.seed;
  c.runs = common.runs;
  c.environment = r.required<std::string>("environment");
  c.simulation = SimulationConfig::from_json(r.require("simulation"), "simulation");
  if (c.simulation.episodes == 0) throw Error("simulation.episodes", "the tmaze experiment records episodes");
  c.preprocessing = PreprocessConfig::from_json(r.require("preprocessing"), "preprocessing");
  c.reservoir = reservoir_from_json(r.require("reservoir"), "reservoir");
  c.reservoir.inputs = kInputs;
  c.reservoir.outputs = 1;
  c.reservoir.feedback = false;
  c.reservoir.validate("reservoir");
  c.readout = esn::ReadoutOptions::from_json(r.require("readout"), "readout");
  if (c.readout.features.output) throw Error("readout.features.output", "the tmaze readout has no output feedback");
  if (const Json* p = r.find("protocol")) {
    JsonReader pr(*p, "protocol");
    pr.get("folds", c.folds);
    pr.get("shuffle", c.shuffle);
    pr.get("arm_tolerance", c.arm.tolerance);
    pr.get("tracks", c.tracks);
    pr.get("inputs_only_baseline", c.baseline);
    pr.finish();
    if (c.folds < 2 || c.folds > c.simulation.episodes)
      throw Error("protocol.folds", "must be in [2, simulation.episodes]");
    check_nonnegative("protocol.arm_tolerance", c.arm.tolerance);
    check_size("protocol.tracks", c.tracks, 0, 100);
  }
  if (!c.readout.cv.lambdas.empty()) {
    // every inner fold needs a training episode
    const int train_eps = c.simulation.episodes - (c.simulation.episodes + c.folds - 1) / c.folds;
    if (c.readout.cv.folds > train_eps)
      throw Error("readout.cv.folds", "must not exceed the training episodes of a fold (" + std::to_string(train_eps) + ")");
  }
  if (const Json* p = r.find("closed_loop")) {
    JsonReader cr(*p, "closed_loop");
    c.closed_loop.enabled = cr.get_or<bool>("enabled", true);
    cr.get("episodes", c.closed_loop.episodes);
    cr.get("step_limit_factor", c.closed_loop.step_limit_factor);
    cr.get("paths", c.closed_loop.paths);
    cr.get("path_every", c.closed_loop.path_every);
    cr.finish();
    check_size("closed_loop.episodes", c.closed_loop.episodes, 1, 1000);
    check_size("closed_loop.step_limit_factor", c.closed_loop.step_limit_factor, 0.1, 100.0);
    if (c.closed_loop.paths < 0 || c.closed_loop.paths > c.closed_loop.episodes)
      throw Error("closed_loop.paths", "must be in [0, closed_loop.episodes]");
    if (c.closed_loop.path_every < 1) throw Error("closed_loop.path_every", "must be >= 1");
  }
  if (const Json* p = r.find("controls")) {
    JsonReader cr(*p, "controls");
    cr.get("sign_removed", c.controls.sign_removed);
    cr.get("causal_resampling", c.controls.causal_resampling);
    cr.get("runs", c.controls.runs);
    cr.finish();
    check_size("controls.runs", c.controls.runs, 1, Experiment::kMaxRuns);
    c.controls.runs = std::min(c.controls.runs, c.runs);
    if (c.controls.causal_resampling && !c.preprocessing.resample)
      throw Error("controls.causal_resampling", "needs preprocessing.resample (the filter it replaces)");
    if (c.controls.causal_resampling && c.preprocessing.resample_options.p != 1)
      throw Error("controls.causal_resampling", "the causal filter only downsamples (preprocessing.resample.p = 1)");
  }
  if (const Json* p = r.find("sensitivity")) {
    JsonReader sr(*p, "sensitivity");
    SensitivityConfig& sc = c.sensitivity;
    sr.get("environments", sc.environments);
    sr.get("stem_lengths", sc.stem_lengths);
    sr.get("sign_lengths", sc.sign_lengths);
    sr.get("q", sc.q);
    sr.get("sign_removed", sc.sign_removed);
    sr.get("runs", sc.runs);
    sr.finish();
    // each variant repeats the whole protocol: bounded before any environment is loaded
    for (const auto& [key, n] : {std::pair<const char*, std::size_t>{"environments", sc.environments.size()},
                                 {"stem_lengths", sc.stem_lengths.size()},
                                 {"sign_lengths", sc.sign_lengths.size()},
                                 {"q", sc.q.size()}})
      check_cap(sr.field(key), static_cast<double>(n), kMaxVariants);
    check_cap("sensitivity", static_cast<double>(sc.variants()), kMaxVariants);  // all axes together
    if (sc.variants() == 0) throw Error("sensitivity", "give environments, stem_lengths, sign_lengths or q");
    check_size("sensitivity.runs", sc.runs, 1, Experiment::kMaxRuns);
    sc.runs = std::min(sc.runs, c.runs);
    for (std::size_t i = 0; i < sc.q.size(); ++i) {
      if (!c.preprocessing.resample) throw Error("sensitivity.q", "needs preprocessing.resample (the factor it varies)");
      check_size(index_field("sensitivity.q", i), sc.q[i], 1, data::DatasetResampleOptions::kMaxResampleFactor);
    }
  }
  // the environments must be two-sided T-mazes; the geometry variants must fit
  const sim::Environment env = load_env(c.environment, "environment");
  maze_frame(env);
  for (std::size_t i = 0; i < c.sensitivity.environments.size(); ++i)
    maze_frame(load_env(c.sensitivity.environments[i], index_field("sensitivity.environments", i)));
  for (std::size_t i = 0; i < c.sensitivity.stem_lengths.size(); ++i)
    with_stem_length(env, c.sensitivity.stem_lengths[i], index_field("sensitivity.stem_lengths", i));
  for (std::size_t i = 0; i < c.sensitivity.sign_lengths.size(); ++i)
    with_sign_length(env, c.sensitivity.sign_lengths[i], index_field("sensitivity.sign_lengths", i));
  return c;
}

Json Config::to_json() const {
  Json j{{"environment", environment},
         {"simulation", simulation.to_json()},
         {"preprocessing", preprocessing.to_json()},
         {"reservoir", reservoir_to_json(reservoir)},
         {"readout", readout.to_json()},
         {"protocol",
          {{"folds", folds}, {"shuffle", shuffle}, {"arm_tolerance", arm.tolerance}, {"tracks", tracks},
           {"inputs_only_baseline", baseline}}},
         {"closed_loop",
          {{"enabled", closed_loop.enabled},
           {"episodes", closed_loop.episodes},
           {"step_limit_factor", closed_loop.step_limit_factor},
           {"paths", closed_loop.paths},
           {"path_every", closed_loop.path_every}}}};
  if (controls.any())
    j["controls"] = {{"sign_removed", controls.sign_removed},
                     {"causal_resampling", controls.causal_resampling},
                     {"runs", controls.runs}};
  if (sensitivity.variants() > 0)
    j["sensitivity"] = {{"environments", sensitivity.environments}, {"stem_lengths", sensitivity.stem_lengths},
                        {"sign_lengths", sensitivity.sign_lengths}, {"q", sensitivity.q},
                        {"sign_removed", sensitivity.sign_removed}, {"runs", sensitivity.runs}};
  return j;
}

// One environment's recording and its outer-fold CV over `reservoirs` reservoirs (every fold
// trains on the other folds' episodes and tests on its own), fold after fold.
Cost protocol_cost(const Config& c, const PreprocessConfig& pp, const sim::Environment& env, int reservoirs,
                   int workers, const std::string& rows_field = "simulation.episodes") {
  const double raw = c.simulation.episodes * sim::estimate_episode_steps(env);
  Cost cost = data_cost(env, c.simulation, pp, 1, raw);
  const double rows = raw / pp.factor(), share = (c.folds - 1.0) / c.folds;
  const int train_eps = static_cast<int>(c.simulation.episodes * share);
  Cost fold = reservoir_cost(c.reservoir, reservoirs, workers, c.readout, rows * share, train_eps, rows / c.folds,
                             rows_field);
  Cost folds;
  for (int f = 0; f < c.folds; ++f) folds.then(fold);
  cost += folds;  // the recording is held while the folds train one after another
  return cost;
}

// A variant's shares (its reservoirs' rows already charged to "sensitivity.runs"): its recording
// to "sensitivity.environments", its reservoirs' own to "sensitivity.runs" (the readout's fields
// keep their names: they multiply every protocol).
Cost charged_to_sensitivity(Cost c) {
  auto field = [](const std::string& f) -> std::string {
    if (f == "simulation.episodes" || f.rfind("preprocessing", 0) == 0) return "sensitivity.environments";
    if (f == "runs" || f == "reservoir.size") return "sensitivity.runs";
    return f;
  };
  std::map<std::string, double> work, bytes;
  for (const auto& [f, v] : c.work_by_field) work[field(f)] += v;
  for (const auto& [f, v] : c.bytes_by_field) bytes[field(f)] += v;
  c.work_by_field = std::move(work);
  c.bytes_by_field = std::move(bytes);
  return c;
}

// One variant of the protocol: the controls and the sensitivity points.
constexpr int kNoPair = -2, kOwnResult = -1;  // Variant::pair: no memory test / against the experiment's own result
struct Variant {
  std::string axis;       // "control", "environment", "stem_length", "sign_length", "q"
  double value = 0;       // the axis' value (environments: filled in with the stem length)
  std::string label;      // "sign removed", an environment name, ...
  sim::Environment env;
  PreprocessConfig pp;
  std::string key = {};   // controls: the key of metrics.controls
  int pair = kNoPair;     // controls with the sign removed: the with-sign result of their memory test
                          // (kOwnResult, or the index of another control)
};

PreprocessConfig with_causal_filter(PreprocessConfig pp) {
  pp.resample_options.causal = true;
  return pp;
}

std::vector<Variant> control_variants(const Config& c, const sim::Environment& env) {
  std::vector<Variant> v;
  if (c.controls.sign_removed)
    v.push_back({"control", 0, "sign removed", without_sign(env), c.preprocessing, "sign_removed", kOwnResult});
  if (c.controls.causal_resampling) {
    v.push_back({"control", 0, "causal resampling", env, with_causal_filter(c.preprocessing), "causal_resampling"});
    if (c.controls.sign_removed)  // both leaks removed at once, against the causal run with the sign
      v.push_back({"control", 0, "causal resampling, sign removed", without_sign(env),
                   with_causal_filter(c.preprocessing), "causal_resampling_sign_removed",
                   static_cast<int>(v.size()) - 1});
  }
  return v;
}

std::vector<Variant> sensitivity_variants(const Config& c, const sim::Environment& env) {
  const SensitivityConfig& sc = c.sensitivity;
  std::vector<Variant> v;
  for (std::size_t i = 0; i < sc.environments.size(); ++i)
    v.push_back({"environment", 0, sc.environments[i],
                 load_env(sc.environments[i], index_field("sensitivity.environments", i)), c.preprocessing});
  for (std::size_t i = 0; i < sc.stem_lengths.size(); ++i)
    v.push_back({"stem_length", sc.stem_lengths[i], "", with_stem_length(env, sc.stem_lengths[i], "sensitivity"),
                 c.preprocessing});
  for (std::size_t i = 0; i < sc.sign_lengths.size(); ++i)
    v.push_back({"sign_length", sc.sign_lengths[i], "", with_sign_length(env, sc.sign_lengths[i], "sensitivity"),
                 c.preprocessing});
  for (int q : sc.q) {
    PreprocessConfig pp = c.preprocessing;
    pp.resample_options.q = q;
    v.push_back({"q", static_cast<double>(q), "", env, pp});
  }
  for (Variant& x : v)
    if (x.label.empty()) x.label = x.env.name + (x.axis == "q" ? " ÷" + std::to_string(static_cast<int>(x.value)) : "");
  return v;
}

Cost Config::cost(const Experiment& e) const {
  const int workers = cost_workers(e);
  const sim::Environment env = load_env(environment, "environment");
  Cost c = protocol_cost(*this, preprocessing, env, runs, workers);
  if (closed_loop.enabled) {
    // every reservoir drives the robot for up to step_limit_factor x the mean episode length
    const double raw = runs * closed_loop.episodes * closed_loop.step_limit_factor * sim::estimate_episode_steps(env);
    Cost cl = sim::estimate_simulate(env, 1, raw, "closed_loop.episodes");
    cl.peak_bytes = 0;  // the closed loop keeps a few paths, no recording
    cl.bytes_by_field.clear();
    esn::RunShape shape = esn::RunShape::of(reservoir, runs, workers, raw / preprocessing.factor(), 1);
    shape.rows_field = "closed_loop.episodes";
    cl.then(esn::estimate_run(shape, readout.features, readout.precision));
    c.then(cl);
  }
  for (const Variant& v : control_variants(*this, env))
    c.then(protocol_cost(*this, v.pp, v.env, controls.runs, workers, "controls.runs"));
  for (const Variant& v : sensitivity_variants(*this, env)) {
    Cost variant = protocol_cost(*this, v.pp, v.env, sensitivity.runs, workers, "sensitivity.runs");
    c.then(charged_to_sensitivity(variant));
    if (sensitivity.sign_removed)
      c.then(charged_to_sensitivity(
          protocol_cost(*this, v.pp, without_sign(v.env), sensitivity.runs, workers, "sensitivity.runs")));
  }
  if (sensitivity.variants() > 0 && sensitivity.sign_removed)  // the base environment's own control
    c.then(charged_to_sensitivity(
        protocol_cost(*this, preprocessing, without_sign(env), sensitivity.runs, workers, "sensitivity.runs")));
  return c;
}

// ---- the stages, from the config (tmaze_data.cc, tmaze_cv.cc, tmaze_closed_loop.cc) --------------

Data prepare(sim::Environment env, const PreprocessConfig& pp, const Config& c, ExecutionContext& ctx) {
  return prepare_episodes(std::move(env), c.simulation, pp, c.seed, c.folds, ctx);
}

Outcome cross_validate_env(const Data& d, const Config& c, const std::vector<const esn::Reservoir*>& res,
                           const RunContext& rc, double f0, double f1, bool keep) {
  const CvSetup s{c.folds, c.shuffle, c.seed, c.readout, c.arm, c.tracks, c.baseline};
  return cross_validate(d, s, res, rc, f0, f1, keep);
}

ClosedLoop closed_loop(const Data& d, const Config& c, const std::vector<const esn::Reservoir*>& res,
                       const std::vector<esn::Readout>& readouts, const RunContext& rc, double f0, double f1) {
  ClosedLoopSetup s;
  s.episodes = c.closed_loop.episodes;
  s.step_limit = std::llround(c.closed_loop.step_limit_factor * d.mean_raw_steps);
  s.paths = c.closed_loop.paths;
  s.path_every = c.closed_loop.path_every;
  if (c.preprocessing.noise) {
    s.noise = c.preprocessing.noise_options;
    s.noise->seed.reset();  // drawn with the closed-loop robots' own seed (their Dataset::seed)
  }
  s.seed = run_seed(c.seed, kPurposeClosedLoop, 0);
  s.precision = c.readout.precision;
  return run_closed_loop(d, s, res, readouts, rc, f0, f1);
}

// ---- the kind ------------------------------------------------------------------------------------

double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

Json walls_json(const sim::World& w) {
  Json a = Json::array();
  for (const sim::Wall& wall : w.walls()) a.push_back(Json::array({wall.a.x, wall.a.y, wall.b.x, wall.b.y}));
  return a;
}

std::vector<double> head(const std::vector<double>& v, std::size_t n) {
  return {v.begin(), v.begin() + static_cast<std::ptrdiff_t>(std::min(n, v.size()))};
}

Json env_entry(const std::string& name, const Data& d, const Outcome& o, std::size_t runs) {
  return Json{{"environment", name},
              {"stem_length", d.stem_length},
              {"raw_steps_per_episode", d.mean_raw_steps},
              {"runs", runs},
              {"train_nmse", summary(head(o.train_nmse, runs))},
              {"test_nmse", summary(head(o.test_nmse, runs))},
              {"effective_train", summary(head(o.eff_train, runs))},
              {"effective_test", summary(head(o.eff_test, runs))},
              {"desired_effective_test", o.desired_eff_test}};
}

// A memory finding's test: the with-sign result against its sign-removed control, reservoir by
// reservoir (the first n of both). The sign "clearly beats" its removal when the mean paired
// difference of effective test tracks is at least 10 % of the test episodes and more than 3
// standard errors of the paired differences above 0.
constexpr double kClearShare = 0.1, kClearSe = 3.0;

Json memory_test(const std::vector<double>& with_sign, const std::vector<double>& removed, std::size_t n,
                 int test_episodes) {
  n = std::min({n, with_sign.size(), removed.size()});
  std::vector<double> diff(n);
  for (std::size_t k = 0; k < n; ++k) diff[k] = with_sign[k] - removed[k];
  double mean = 0, var = 0;
  for (double d : diff) mean += d / static_cast<double>(n);
  for (double d : diff) var += (d - mean) * (d - mean) / std::max<double>(1.0, static_cast<double>(n) - 1.0);
  const double se = n > 0 ? std::sqrt(var / static_cast<double>(n)) : 0.0;
  const bool clear = n > 1 && mean >= kClearShare * test_episodes && mean - kClearSe * se > 0.0;
  return Json{{"runs", n},
              {"with_sign", summary(head(with_sign, n))},
              {"sign_removed", summary(head(removed, n))},
              {"difference", mean},
              {"difference_se", se},
              {"clearly_beats", clear},
              {"rule", "with sign - sign removed >= " + fmt_num(kClearShare * test_episodes, 3) +
                           " effective test tracks and > " + fmt_num(kClearSe, 2) + " standard errors above 0"}};
}

Json baseline_json(const Outcome& o) {
  return Json{{"train_nmse", o.base_train_nmse},
              {"test_nmse", o.base_test_nmse},
              {"effective_train", o.base_eff_train},
              {"effective_test", o.base_eff_test}};
}

// One piece: the stages in order (data, reservoirs, CV, closed loop, sensitivity; each its own
// function) with their progress fractions and timings, then the result document's fields.

KindOutput run(const Experiment&, const Config& c, const RunContext& rc) {
  ExecutionContext& ctx = *rc.ctx;
  KindOutput out;
  auto t = std::chrono::steady_clock::now();
  const bool sens = c.sensitivity.variants() > 0;
  const double f_cv = c.closed_loop.enabled ? (sens ? 0.5 : 0.7) : (sens ? 0.7 : 0.95);
  const double f_cl = sens ? 0.75 : 0.95;

  rc.report("simulate", 0.0);
  const sim::Environment env = load_env(c.environment, "environment");
  Data d = prepare(env, c.preprocessing, c, ctx);
  out.timings["simulate_s"] = seconds_since(t);
  rc.check_cancel();

  t = std::chrono::steady_clock::now();
  rc.report("build reservoirs", 0.1);
  const std::vector<esn::Reservoir> reservoirs = build_reservoirs(c.reservoir, c.runs, c.seed, ctx);
  const auto ptrs = pointers(reservoirs);
  out.timings["build_s"] = seconds_since(t);

  t = std::chrono::steady_clock::now();
  Outcome o = cross_validate_env(d, c, ptrs, rc, 0.15, f_cv, true);
  out.timings["train_evaluate_s"] = seconds_since(t);

  ClosedLoop cl;
  if (c.closed_loop.enabled) {
    t = std::chrono::steady_clock::now();
    cl = closed_loop(d, c, ptrs, o.readouts0, rc, f_cv, f_cl);
    out.timings["closed_loop_s"] = seconds_since(t);
  }

  // the controls: the whole protocol on data with the mechanism removed
  Json controls = Json::object();
  const std::vector<Variant> cv = control_variants(c, env);
  std::vector<Data> control_data(cv.size());
  std::vector<Outcome> control_outcome(cv.size());
  if (!cv.empty()) {
    t = std::chrono::steady_clock::now();
    const auto sub = std::vector<const esn::Reservoir*>(ptrs.begin(), ptrs.begin() + c.controls.runs);
    ctx.parallel_for(cv.size(), [&](std::size_t v) { control_data[v] = prepare(cv[v].env, cv[v].pp, c, ctx); });
    Config cc = c;
    cc.baseline = true;  // the inputs-only readout on the controls' data too
    for (std::size_t v = 0; v < cv.size(); ++v) {
      rc.report("control: " + cv[v].label, f_cl);
      const Outcome& oc = control_outcome[v] = cross_validate_env(control_data[v], cc, sub, rc, f_cl, f_cl, false);
      Json e = env_entry(cv[v].label, control_data[v], oc, sub.size());
      e["inputs_only_baseline"] = baseline_json(oc);
      if (cv[v].pair != kNoPair) {
        const Outcome& with_sign = cv[v].pair == kOwnResult ? o : control_outcome[cv[v].pair];
        e["memory"] = memory_test(with_sign.eff_test, oc.eff_test, sub.size(), o.test_episodes);
      }
      controls[cv[v].key] = std::move(e);
    }
    out.timings["controls_s"] = seconds_since(t);
  }

  Json sensitivity = Json::array();
  if (sens) {
    t = std::chrono::steady_clock::now();
    const std::size_t n = static_cast<std::size_t>(c.sensitivity.runs);
    const auto sub = std::vector<const esn::Reservoir*>(ptrs.begin(), ptrs.begin() + c.sensitivity.runs);
    std::vector<Variant> vs = sensitivity_variants(c, env);
    vs.insert(vs.begin(), Variant{"base", 0, c.environment, env, c.preprocessing});
    const bool removed = c.sensitivity.sign_removed;
    // every variant's recordings (and its sign-removed twin's) are independent: one work item each.
    // Slot 0 is the experiment's own recording and result; slot vs.size(), the base maze's twin, is
    // the sign-removed control's when that ran on at least these reservoirs (each reservoir's
    // result does not depend on the others of its batch).
    const std::size_t slots = vs.size() * (removed ? 2 : 1);
    std::vector<const Data*> data(slots, nullptr);
    std::vector<const Outcome*> outcome(slots, nullptr);
    data[0] = &d;
    outcome[0] = &o;
    if (removed && !cv.empty() && cv[0].key == "sign_removed" && c.controls.runs >= c.sensitivity.runs) {
      data[vs.size()] = &control_data[0];
      outcome[vs.size()] = &control_outcome[0];
    }
    std::vector<Data> own_data(slots);
    std::vector<Outcome> own_outcome(slots);
    rc.report("sensitivity: simulate", f_cl);
    ctx.parallel_for(slots, [&](std::size_t i) {
      if (data[i]) return;
      const Variant& v = vs[i % vs.size()];
      own_data[i] = prepare(i < vs.size() ? v.env : without_sign(v.env), v.pp, c, ctx);
    });
    const double nv = static_cast<double>(slots);
    for (std::size_t i = 0; i < slots; ++i) {
      const double f0 = f_cl + (1.0 - f_cl) * static_cast<double>(i) / nv, f1 = f_cl + (1.0 - f_cl) * (i + 1) / nv;
      rc.report("sensitivity " + vs[i % vs.size()].label + (i < vs.size() ? "" : " (sign removed)"), f0);
      if (data[i]) continue;
      own_outcome[i] = cross_validate_env(own_data[i], c, sub, rc, f0, f1, false);
      data[i] = &own_data[i];
      outcome[i] = &own_outcome[i];
    }
    for (std::size_t v = 0; v < vs.size(); ++v) {
      const Data& dv = *data[v];
      const Outcome& ov = *outcome[v];
      Json e = env_entry(vs[v].label, dv, ov, n);
      e["axis"] = vs[v].axis;
      e["value"] = vs[v].axis == "base" || vs[v].axis == "environment" ? dv.stem_length : vs[v].value;
      e["samples_per_episode"] = dv.mean_rows;
      e["sign_length"] = sign_length(vs[v].env);
      e["q"] = vs[v].pp.resample ? vs[v].pp.resample_options.q : 1;
      if (removed) {
        const Outcome& orm = *outcome[vs.size() + v];
        e["sign_removed"] = Json{{"test_nmse", summary(head(orm.test_nmse, n))},
                                 {"effective_test", summary(head(orm.eff_test, n))}};
        e["memory"] = memory_test(ov.eff_test, orm.eff_test, n, ov.test_episodes);
      }
      sensitivity.push_back(std::move(e));
    }
    out.timings["sensitivity_s"] = seconds_since(t);
  }

  // metrics
  Json& m = out.metrics;
  m["environment"] = c.environment;
  m["stem_length"] = d.stem_length;
  m["episodes"] = d.episodes.size();
  m["raw_steps_per_episode"] = d.mean_raw_steps;
  m["samples_per_episode"] = d.mean_rows;
  m["sample_period"] = d.period;
  m["train_episodes"] = o.train_episodes;
  m["test_episodes"] = o.test_episodes;
  m["train_nmse"] = summary(o.train_nmse);
  m["test_nmse"] = summary(o.test_nmse);
  m["effective_train"] = summary(o.eff_train);
  m["effective_test"] = summary(o.eff_test);
  m["desired_effective_train"] = o.desired_eff_train;
  m["desired_effective_test"] = o.desired_eff_test;
  std::vector<double> lambdas;
  for (const auto& l : o.lambda) lambdas.insert(lambdas.end(), l.begin(), l.end());
  m["lambda"] = summary(lambdas);
  if (c.baseline) m["inputs_only_baseline"] = baseline_json(o);
  if (c.controls.any()) m["controls"] = controls;
  if (c.closed_loop.enabled) {
    std::vector<double> correct, any, arm;
    for (int k = 0; k < c.runs; ++k) {
      arm.push_back(static_cast<double>(cl.correct_arm[k]) / c.closed_loop.episodes);
      correct.push_back(static_cast<double>(cl.correct[k]) / c.closed_loop.episodes);
      any.push_back(static_cast<double>(cl.correct[k] + cl.wrong[k]) / c.closed_loop.episodes);
    }
    m["closed_loop"] = Json{{"episodes_per_run", c.closed_loop.episodes},
                            {"step_limit", cl.step_limit},
                            {"correct_rate", summary(correct)},
                            {"any_goal_rate", summary(any)},
                            {"correct_arm_rate", summary(arm)},
                            {"steps_to_correct_goal", summary(cl.steps_to_correct)}};
  }
  if (sens) m["sensitivity"] = sensitivity;

  for (int k = 0; k < c.runs; ++k) {
    Json r{{"run", k},
           {"reservoir_seed", run_seed(c.seed, kPurposeReservoir, static_cast<std::uint64_t>(k))},
           {"train_nmse", o.train_nmse[k]},
           {"test_nmse", o.test_nmse[k]},
           {"effective_train", o.eff_train[k]},
           {"effective_test", o.eff_test[k]},
           {"lambda", o.lambda[k]}};
    if (c.closed_loop.enabled)
      r["closed_loop"] = Json{{"correct", cl.correct[k]},
                              {"wrong", cl.wrong[k]},
                              {"timeout", cl.timeout[k]},
                              {"correct_arm", cl.correct_arm[k]}};
    out.per_run.push_back(std::move(r));
  }

  out.arrays["walls"] = walls_json(d.env.world);
  out.arrays["tracks"] = o.tracks;
  if (c.closed_loop.enabled) out.arrays["closed_loop_paths"] = cl.paths;
  return out;
}

}  // namespace

ExperimentKind kind() {
  return typed_kind<Config>("tmaze",
                            "T-maze road-sign task, Setup (a): actuator from distance + colour sensors, effective "
                            "trajectories, closed loop",
                            run, report, figures);
}

}  // namespace rcnav::exp::tmaze
