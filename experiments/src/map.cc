// Experiment kind "map": map learning, Setup (c) of Antonelo et al. 2008, section 5.
//
// Inputs are the robot's (normalised) pose — or a one-hot location vector, optionally plus the 17
// colour sensors — and the outputs are the 17 distance sensors, fed back (Wfb). The recorded
// stream is decimated (1 sample every n), the reservoir is trained teacher-forced on the first
// `train` samples, and the same trained readouts are tested in two modes over the same `test`
// rows, both continuing from the training state at sample `train` with the true pose (inputs)
// driving the reservoir: free run (its own sensor predictions fed back: the generated map of the
// paper) and one step (teacher-forced: the recorded distances fed back). The generated map of a
// mode is its predicted readings projected from the true pose; its quality (map_quality.h) is
// measured next to the real (recorded, noisy) and the clean map. The result's top-level test
// measures are the free run's; "one_step" and "free_run" hold both modes.
//
//   { "kind": "map", "environment": "e4", "simulation": {"steps": 111000},
//     "preprocessing": {"noise": {...}, "decimate": {"factor": 30}},
//     "inputs": ["x_norm", "y_norm", "heading_norm"],        channel names of preprocess.h
//     "input_timing": "lead" | "same",   lead (default): u(t) = inputs of sample t+1, the pose at
//                                        which the predicted y(t+1) is read; same: u(t) of sample t
//     "split": {"train": 2400, "test": 1300, "washout": 100},
//     "reservoir": {...}, "readout": {...},
//     "map": {"tolerance": 10, "coverage_step": 10, "max_reading": 0.9} }
//
// The paper's finding it checks is in map_findings.cc.
#include <algorithm>
#include <cmath>
#include <set>

#include "rcnav/core/error.h"
#include "rcnav/core/size_check.h"
#include "rcnav/esn/metrics.h"
#include "rcnav/esn/trainer.h"
#include "rcnav/exp/common.h"
#include "rcnav/exp/experiment.h"
#include "rcnav/exp/map_quality.h"
#include "rcnav/exp/plot.h"
#include "rcnav/exp/report.h"
#include "rcnav/exp/stage.h"
#include "rcnav/sim/environment.h"
#include "rcnav/data/channels.h"
#include "rcnav/data/preprocess.h"
#include "rcnav/sim/simulation.h"

namespace rcnav::exp {
namespace {

// An input list may name the registry's normalised channels (rcnav/data/channels.h).
void check_channels(const std::vector<std::string>& ch, const std::string& field) {
  if (ch.empty()) throw Error(field, "give at least one input channel");
  check_cap(field, static_cast<double>(ch.size()), 64);  // names (a name may repeat: each adds its columns)
  for (std::size_t i = 0; i < ch.size(); ++i) {
    const data::Channel* c = data::find_channel(ch[i]);
    if (!c || !c->normalised)
      throw Error(index_field(field, i), "unknown input channel '" + ch[i] + "' (a normalised channel of " +
                                             "rcnav/data/channels.h)");
  }
}

// columns of an input channel (the registry's width; one-hot vectors one per label)
int channel_width(const std::string& name, const sim::Environment& env) {
  int sensor = -1;
  const data::Channel* c = data::find_channel(name, &sensor);
  if (c == nullptr || sensor >= 0) return 1;
  if (c->id == data::ChannelId::kLocationOneHot) return static_cast<int>(env.world.locations().size());
  if (c->id == data::ChannelId::kTargetOneHot) return static_cast<int>(env.world.objects().size());
  return c->width;
}

// The map kind's typed config (experiment.h, TypedConfig).
struct MapConfig {
  std::uint64_t seed = 1;  // the experiment's (common fields)
  int runs = 1;
  std::string environment;
  SimulationConfig simulation;
  PreprocessConfig preprocessing;
  std::vector<std::string> inputs;   // channel names
  int train = 2400;                  // training samples
  int test = 1300;                   // test samples (each test mode scores all of them)
  int washout = 100;                 // leading samples of each training segment not used
  bool input_lead = true;            // u(t) = inputs of sample t + 1 (the pose of the predicted reading)
  esn::ReservoirParams reservoir;
  esn::ReadoutOptions readout;
  ProjectionOptions projection;
  MapQualityOptions quality;

  static MapConfig parse(JsonReader& r, const Experiment& common) {
    MapConfig c;
    c.seed = common.seed;
    c.runs = common.runs;
    c.environment = r.required<std::string>("environment");
    c.simulation = SimulationConfig::from_json(r.require("simulation"), "simulation");
    if (c.simulation.steps <= 0) throw Error("simulation.steps", "map learning needs \"steps\" (a continuous run)");
    c.preprocessing = PreprocessConfig::from_json(r.require("preprocessing"), "preprocessing");
    c.inputs = r.required<std::vector<std::string>>("inputs");
    check_channels(c.inputs, "inputs");
    {
      std::string a = r.get_or<std::string>("input_timing", "lead");
      if (a == "lead") c.input_lead = true;
      else if (a == "same") c.input_lead = false;
      else throw Error("input_timing", "must be \"lead\" or \"same\"");
    }
    read_step_split(r.require("split"), "split", &c.train, &c.test, &c.washout);
    c.reservoir = reservoir_from_json(r.require("reservoir"), "reservoir");
    c.readout = esn::ReadoutOptions::from_json(r.require("readout"), "readout");
    read_map_options(r.find("map"), "map", &c.projection, &c.quality);
    check_split(c.simulation, c.preprocessing, c.readout, c.train, c.test, c.washout);
    return c;
  }

  Json to_json() const {
    return Json{{"environment", environment},
                {"simulation", simulation.to_json()},
                {"preprocessing", preprocessing.to_json()},
                {"inputs", inputs},
                {"input_timing", input_lead ? "lead" : "same"},
                {"split", {{"train", train}, {"test", test}, {"washout", washout}}},
                {"reservoir", reservoir_to_json(reservoir)},
                {"readout", readout.to_json()},
                {"map", map_options_to_json(projection, quality)}};
  }

  // the recording (noisy and clean preprocessed copies), then training and both tests (free run
  // and one step) of every reservoir
  Cost cost(const Experiment& e) const {
    const sim::Environment env = sim::load_environment(environment);
    esn::ReservoirParams p = reservoir;
    p.inputs = 0;
    for (const std::string& ch : inputs) p.inputs += channel_width(ch, env);
    p.outputs = sim::kSensors;
    p.feedback = true;
    Cost c = recorded_run_cost(e, env, simulation, preprocessing, p, readout, train, 2.0 * test, "split.train");
    c.add_bytes("simulation.steps", simulation.steps / preprocessing.factor() * data::kDatasetBytesPerRow);  // clean copy
    return c;
  }
  bool operator==(const MapConfig&) const = default;
};

// ---- the stages of run_map, in its order: simulate → build reservoirs → train → test (free run
// ---- and one step) → maps → metrics → arrays

// the two test runs of every reservoir (test_map), in evaluate()'s run order
constexpr int kFreeRunTest = 0, kOneStepTest = 1, kTestModes = 2;

// One recorded run, noisy (for training and the real map) and clean, with the reservoir's inputs
// and outputs (the 17 distance sensors).
struct MapData {
  sim::Environment env;
  data::Dataset ds, clean;   // the preprocessed run with and without sensor noise, T samples
  data::ChannelMatrix u, y;  // T x inputs, T x 17
  std::size_t T = 0;
  int inputs = 0;
  esn::SequenceView seq() const { return {u.data.data(), y.data.data(), static_cast<int>(T)}; }
};

// Takes the config; gives the simulated run, preprocessed with and without noise, and its input and
// output matrices (Error "simulation.steps" when shorter than split.train + split.test + 1 samples).
MapData simulate_map(const MapConfig& c, ExecutionContext& ctx) {
  MapData d;
  d.env = sim::load_environment(c.environment);
  std::vector<data::Dataset> raw = simulate_datasets(d.env, c.simulation, c.seed, 1, ctx);
  d.ds = preprocess(raw[0], c.preprocessing, c.seed, ctx);
  PreprocessConfig clean_pp = c.preprocessing;
  clean_pp.noise = false;
  d.clean = preprocess(raw[0], clean_pp, c.seed, ctx);
  raw.clear();
  d.T = d.ds.steps();
  if (d.T < static_cast<std::size_t>(c.train + c.test + 1))
    throw Error("simulation.steps", "the preprocessed stream has " + std::to_string(d.T) +
                                        " samples, fewer than split.train + split.test + 1");
  const sim::World& w = d.env.world;
  data::ChannelMatrixOptions cmo;
  cmo.pose = data::PoseTransform::from_box(w.lo().x, w.hi().x, w.lo().y, w.hi().y);
  int max_loc = -1;
  for (const auto& l : w.locations()) max_loc = std::max(max_loc, l.id);
  cmo.num_locations = max_loc + 1;
  d.u = data::channel_matrix(d.ds, c.inputs, cmo);
  if (c.input_lead) {
    // u(t) := inputs of row t + 1, so the readout's y(t + 1) is predicted for the pose it is read at
    std::copy(d.u.data.begin() + static_cast<std::ptrdiff_t>(d.u.cols), d.u.data.end(), d.u.data.begin());
  }
  d.y = data::channel_matrix(d.ds, {"distance"}, cmo);
  d.inputs = static_cast<int>(d.u.cols);
  return d;
}

// Takes the config and the number of inputs; gives the runs' reservoirs (17 outputs, fed back).
std::vector<esn::Reservoir> map_reservoirs(const MapConfig& c, int inputs, ExecutionContext& ctx) {
  esn::ReservoirParams base = c.reservoir;
  base.inputs = inputs;
  base.outputs = sim::kSensors;
  base.feedback = true;
  return build_reservoirs(base, c.runs, c.seed, ctx);
}

// Takes the trained readouts and their final training states; gives the test of every reservoir in
// both modes, from one batched evaluate() call: run kFreeRunTest (its own sensor predictions fed
// back) and run kOneStepTest (teacher-forced: the recorded distances fed back). Both start alike
// (x(train), no warm-up, y(train) = the recorded distances of row train), read the true inputs and
// score the same split.test rows, noise-free.
std::vector<esn::EvalResult> test_map(const MapConfig& c, const MapData& d, const std::vector<esn::Reservoir>& res,
                                      const std::vector<esn::TrainedReadout>& trained, ExecutionContext& ctx) {
  std::vector<const esn::Readout*> readouts;
  esn::EvalRun er;
  er.seq = d.seq();
  er.t_begin = c.train;
  er.t_end = c.train + c.test;
  er.run_id = 1000;
  for (const auto& t : trained) {
    readouts.push_back(&t.readout);
    er.x0.push_back(t.final_states.back().data());
  }
  std::vector<esn::EvalRun> runs(kTestModes, er);
  runs[kFreeRunTest].mode = esn::RunMode::kFree;
  runs[kOneStepTest].mode = esn::RunMode::kTeacherForced;
  return esn::evaluate(ctx, pointers(res), readouts, runs, c.readout.precision);
}

// Takes the tests; gives every run's sensor errors in test mode `mode` (kFreeRunTest or
// kOneStepTest), over that mode's scored rows.
std::vector<esn::ErrorMetrics> mode_errors(const std::vector<esn::EvalResult>& ev, int mode) {
  std::vector<esn::ErrorMetrics> e(ev.size());
  for (std::size_t k = 0; k < ev.size(); ++k)
    e[k] = esn::compute_errors(ev[k].predictions[mode], ev[k].desired[mode], "predictions");
  return e;
}

// The real maps (recorded and noise-free readings) and every run's generated map, with their
// quality. Predicted row s is yhat(train + 1 + s), read at the true pose of that row.
struct Maps {
  MapGeometry geo;
  MapPoints real, real_clean;
  MapQuality q_real, q_clean;
  std::vector<MapPoints> gen;                 // per run: the free run's map (the figure's)
  std::vector<MapQuality> q_gen[kTestModes];  // per test mode, per run
};

// Takes the recorded run and the test predictions; gives the maps of both test modes.
Maps build_maps(const MapConfig& c, const MapData& d, const std::vector<esn::EvalResult>& ev, ExecutionContext& ctx) {
  const std::size_t r0 = static_cast<std::size_t>(c.train) + 1, rows = static_cast<std::size_t>(c.test);
  Maps mp;
  mp.geo = MapGeometry::from_world(d.env.world);
  ProjectionOptions proj = c.projection;
  proj.radius = d.env.robot.radius;
  proj.range = d.env.robot.range;
  auto project = [&](const double* readings, const data::Dataset& at) {
    return project_readings(readings, at.x.data() + r0, at.y.data() + r0, at.heading.data() + r0, rows, proj);
  };
  mp.real = project(d.ds.distance.data() + r0 * sim::kSensors, d.ds);
  mp.real_clean = project(d.clean.distance.data() + r0 * sim::kSensors, d.clean);
  mp.q_real = map_quality(mp.geo, mp.real, c.quality);
  mp.q_clean = map_quality(mp.geo, mp.real_clean, c.quality);
  const std::size_t K = ev.size();
  mp.gen.resize(K);
  for (auto& q : mp.q_gen) q.resize(K);
  ctx.parallel_for(K * kTestModes, [&](std::size_t i) {
    const std::size_t k = i / kTestModes;
    const int mode = static_cast<int>(i % kTestModes);
    // predictions are (rows x 17), column-major Eigen: copy to row-major
    const Eigen::MatrixXd& P = ev[k].predictions[mode];
    std::vector<double> pr(rows * sim::kSensors);
    for (std::size_t t = 0; t < rows; ++t)
      for (int j = 0; j < sim::kSensors; ++j) pr[t * sim::kSensors + j] = P(static_cast<Eigen::Index>(t), j);
    MapPoints pts = project(pr.data(), d.ds);
    mp.q_gen[mode][k] = map_quality(mp.geo, pts, c.quality);
    if (mode == kFreeRunTest) mp.gen[k] = std::move(pts);
  });
  return mp;
}

// Takes the test predictions; gives every run's test NMSE in test mode `mode` against the
// noise-free readings of the same rows.
std::vector<double> clean_test_nmse(const MapConfig& c, const MapData& d, const std::vector<esn::EvalResult>& ev,
                                    int mode) {
  const std::size_t r0 = static_cast<std::size_t>(c.train) + 1, rows = static_cast<std::size_t>(c.test);
  Eigen::MatrixXd clean_y(static_cast<Eigen::Index>(rows), sim::kSensors);
  for (std::size_t t = 0; t < rows; ++t)
    for (int j = 0; j < sim::kSensors; ++j)
      clean_y(static_cast<Eigen::Index>(t), j) = d.clean.distance[(r0 + t) * sim::kSensors + j];
  return per_run_values(ev.size(), [&](std::size_t k) {
    return esn::compute_errors(ev[k].predictions[mode], clean_y, "predictions").nmse_mean;
  });
}

// The test measures of every run in one test mode: sensor errors, NMSE against the noise-free
// readings, the generated map's quality.
struct ModeMeasures {
  std::vector<esn::ErrorMetrics> err;
  std::vector<double> nmse_clean;
  const std::vector<MapQuality>* map = nullptr;

  // run k's {"test_nmse", "test_nmse_clean", "test_nmse_per_sensor", "map"}, for its per_run entry
  Json run_json(std::size_t k) const {
    const esn::ErrorMetrics& e = err[k];
    return Json{{"test_nmse", finite_or_null(e.nmse_mean)},
                {"test_nmse_clean", finite_or_null(nmse_clean[k])},
                {"test_nmse_per_sensor", compact(e.nmse.data(), static_cast<std::size_t>(e.nmse.size()), 4)},
                {"map", (*map)[k].to_json()}};
  }
  // {"test_nmse", "test_nmse_clean", "generated_map"}: summaries over the runs
  Json summary() const {
    const std::size_t K = err.size();
    auto over_runs = [&](auto value) { return summary_finite(per_run_values(K, value)); };
    const std::vector<MapQuality>& g = *map;
    return Json{{"test_nmse", over_runs([&](std::size_t k) { return err[k].nmse_mean; })},
                {"test_nmse_clean", summary_finite(nmse_clean)},
                {"generated_map",
                 {{"mean", over_runs([&](std::size_t k) { return g[k].mean; })},
                  {"median", over_runs([&](std::size_t k) { return g[k].median; })},
                  {"p90", over_runs([&](std::size_t k) { return g[k].p90; })},
                  {"within", over_runs([&](std::size_t k) { return g[k].within; })},
                  {"coverage", over_runs([&](std::size_t k) { return g[k].coverage; })},
                  {"points", over_runs([&](std::size_t k) { return static_cast<double>(g[k].points); })}}}};
  }
};

// Takes the tests and maps; gives the measures of both test modes, indexed by kFreeRunTest and
// kOneStepTest.
std::vector<ModeMeasures> mode_measures(const MapConfig& c, const MapData& d, const std::vector<esn::EvalResult>& ev,
                                        const Maps& mp) {
  std::vector<ModeMeasures> mm(kTestModes);
  for (int mode = 0; mode < kTestModes; ++mode)
    mm[mode] = ModeMeasures{mode_errors(ev, mode), clean_test_nmse(c, d, ev, mode), &mp.q_gen[mode]};
  return mm;
}

// Takes one run's reservoir, readout and the test measures; gives its per_run entry (the free
// run's measures at the top, both modes under "one_step" and "free_run").
Json per_run_json(std::size_t k, const esn::Reservoir& res, const esn::TrainedReadout& tr,
                  const std::vector<ModeMeasures>& mm) {
  Json pr = Json::object();
  pr["run"] = k;
  pr["seed"] = res.params.seed;
  pr["lambda"] = tr.readout.lambda;
  pr["train_nmse"] = tr.train_nmse;
  if (tr.cross_validated) pr["cv_nmse"] = compact(tr.cv.mean_nmse, 4);
  const Json fr = mm[kFreeRunTest].run_json(k);
  for (const auto& [key, v] : fr.items()) pr[key] = v;
  pr["one_step"] = mm[kOneStepTest].run_json(k);
  pr["free_run"] = fr;
  return pr;
}

// Takes every run's readout, the test measures and maps; gives the result's metrics (summaries
// over the runs: the free run's at the top, both modes under "one_step" and "free_run"; the real
// and clean maps, the sample counts).
Json summary_json(const MapConfig& c, const MapData& d, const std::vector<esn::TrainedReadout>& trained,
                  const std::vector<ModeMeasures>& mm, const Maps& mp) {
  const std::size_t K = trained.size();
  auto over_runs = [&](auto value) { return summary_finite(per_run_values(K, value)); };
  Json m = mm[kFreeRunTest].summary();
  m["train_nmse"] = over_runs([&](std::size_t k) { return trained[k].train_nmse; });
  m["lambda"] = over_runs([&](std::size_t k) { return trained[k].readout.lambda; });
  m["one_step"] = mm[kOneStepTest].summary();
  m["free_run"] = mm[kFreeRunTest].summary();
  m["real_map"] = mp.q_real.to_json();
  m["clean_map"] = mp.q_clean.to_json();
  m["tolerance"] = c.quality.tolerance;
  m["inputs"] = d.inputs;
  m["samples"] = Json{{"total", d.T}, {"train", c.train}, {"test", c.test}, {"sample_period", d.ds.sample_period}};
  return m;
}

// Takes the maps and the figure run; gives the result's arrays: its generated map next to the real
// one, the trajectory, and sensors 0, 8 and 16 over time, predicted and desired.
Json map_arrays(const MapConfig& c, const MapData& d, const std::vector<esn::EvalResult>& ev, const Maps& mp,
                std::size_t fig) {
  const std::size_t r0 = static_cast<std::size_t>(c.train) + 1, rows = static_cast<std::size_t>(c.test);
  Json a = Json::object();
  a["geometry"] = geometry_json(mp.geo);
  a["real_map"] = points_json(mp.real);
  a["generated_map"] = points_json(mp.gen[fig]);
  a["figure_run"] = fig;
  a["trajectory"] = Json{{"x", compact(d.ds.x.data() + r0, rows, 5)}, {"y", compact(d.ds.y.data() + r0, rows, 5)}};
  const Eigen::MatrixXd& P = ev[fig].predictions[kFreeRunTest];
  const Eigen::MatrixXd& D = ev[fig].desired[kFreeRunTest];
  Json s = Json::object();
  for (int j : {0, 8, 16}) {
    std::vector<double> p(rows), dd(rows);
    for (std::size_t t = 0; t < rows; ++t) {
      p[t] = P(static_cast<Eigen::Index>(t), j);
      dd[t] = D(static_cast<Eigen::Index>(t), j);
    }
    s["predicted_" + std::to_string(j)] = compact(p, 4);
    s["desired_" + std::to_string(j)] = compact(dd, 4);
  }
  a["sensors"] = s;
  return a;
}

KindOutput run_map(const Experiment&, const MapConfig& c, const RunContext& rc) {
  ExecutionContext& ctx = *rc.ctx;
  KindOutput out;

  const MapData d = run_stage(rc, out, "simulate", 0.02, "simulate_s", [&] { return simulate_map(c, ctx); });
  const std::vector<esn::Reservoir> res =
      run_stage(rc, out, "build reservoirs", 0.08, "build_s", [&] { return map_reservoirs(c, d.inputs, ctx); });
  const std::vector<esn::TrainedReadout> trained = run_stage(rc, out, "train", 0.2, "train_s", [&] {
    return train_from_start(c.readout, d.seq(), c.train, c.washout, res, rc);
  });
  const std::vector<esn::EvalResult> ev = run_stage(rc, out, "test (free run and one step)", 0.7, "test_s",
                                                    [&] { return test_map(c, d, res, trained, ctx); });
  const Maps maps = run_stage(rc, out, "maps", 0.9, "maps_s", [&] { return build_maps(c, d, ev, ctx); });
  const std::vector<ModeMeasures> mm = mode_measures(c, d, ev, maps);
  for (std::size_t k = 0; k < res.size(); ++k) out.per_run.push_back(per_run_json(k, res[k], trained[k], mm));
  out.metrics = summary_json(c, d, trained, mm, maps);
  // the figure: the median run by free-run test NMSE
  const std::vector<esn::ErrorMetrics>& fe = mm[kFreeRunTest].err;
  const std::size_t fig = median_index(per_run_values(fe.size(), [&](std::size_t k) { return fe[k].nmse_mean; }));
  out.metrics["figure_run"] = fig;
  out.arrays = map_arrays(c, d, ev, maps, fig);
  return out;
}


std::string q_cells(const Json& q) {
  auto f = [](const Json& v, int d) { return v.is_number() ? fmt_num(v.get<double>(), d) : std::string("–"); };
  return f(q["mean"], 3) + " | " + f(q["median"], 3) + " | " + f(q["p90"], 3) + " | " + f(q["within"], 3) + " | " +
         f(q["coverage"], 3) + " | " + std::to_string(q["points"].get<long long>());
}

// The report's sentence on how the two tests start and what each measures.
std::string test_start_text(const Json& m) {
  const Json& n = m["samples"];
  const int train = n.value("train", 0), test = n.value("test", 0);
  return "How the tests start (both modes alike, the same " + std::to_string(test) +
         " scored rows, the true pose as input): from the training state x(" + std::to_string(train) +
         ") (the end of a noise-free teacher-forced run over the last training segment), no warm-up; the first "
         "step feeds back the recorded distances of row " + std::to_string(train) +
         ". Then the one-step (teacher-forced) test keeps feeding back the recorded distances of each row — it "
         "measures how well the readout maps the pose and the last true readings to the next readings — while the "
         "free run feeds back its own predictions: the generated map of the paper, which must carry the walls from "
         "the pose alone.\n\n";
}

std::string report_map(const Json& r) {
  const Json& m = r["metrics"];
  std::string md;
  const bool both = m.contains("one_step");  // documents from before both modes: the free run only
  const Json none = Json::object();
  const Json& os = both ? m["one_step"] : none;
  auto cell = [&](const Json& block, const char* key) {
    return block.contains(key) ? fmt_mean_std(block[key]) : std::string("–");
  };
  md += "Sensor prediction (17 distance sensors, true pose as input), " + std::to_string(m["test_nmse"].value("n", 0)) +
        " reservoirs:\n\n";
  md += "| measure | one step (teacher-forced) | free run (the generated map) |\n|---|---|---|\n";
  md += "| test NMSE | " + cell(os, "test_nmse") + " | **" + fmt_mean_std(m["test_nmse"]) + "** |\n";
  md += "| test NMSE against the noise-free readings | " + cell(os, "test_nmse_clean") + " | " +
        fmt_mean_std(m["test_nmse_clean"]) + " |\n";
  md += "| training NMSE (teacher-forced) | " + fmt_mean_std(m["train_nmse"]) + " | – |\n\n";
  if (both) md += test_start_text(m);
  const double tol = m.value("tolerance", 10.0);
  md += "Map quality: distance (d.u.) of every map point to the nearest true wall; *within* = share of points closer "
        "than " + fmt_num(tol, 3) + " d.u.; *coverage* = share of the wall outline (10 d.u. bins) with a point within "
        "that tolerance.\n\n";
  md += "| map | mean | median | p90 | within | coverage | points |\n|---|---|---|---|---|---|---|\n";
  md += "| real (recorded, noisy) | " + q_cells(m["real_map"]) + " |\n";
  md += "| real (noise-free) | " + q_cells(m["clean_map"]) + " |\n";
  auto generated = [](const std::string& label, const Json& g) {
    auto ms = [](const Json& s) { return fmt_mean_std(s, 3); };
    return "| " + label + " | " + ms(g["mean"]) + " | " + ms(g["median"]) + " | " + ms(g["p90"]) + " | " +
           ms(g["within"]) + " | " + ms(g["coverage"]) + " | " + fmt_num(g["points"].value("mean", 0.0), 5) + " |\n";
  };
  if (both) md += generated("generated, one step (teacher-forced; mean ± std over runs)", os["generated_map"]);
  md += generated(both ? "generated, free run (mean ± std over runs)" : "generated (mean ± std over runs)",
                  m["generated_map"]);
  md += "\n";
  const Json& p = r["paper"];
  if (p.is_object() && p.contains("finding"))
    md += "Paper: " + p["finding"].get<std::string>() + " (no numbers are published for the maps).\n\n";
  if (p.is_object() && p.contains("comment")) md += p["comment"].get<std::string>() + "\n\n";
  return md;
}

std::map<std::string, std::string> figures_map(const Json& r) {
  std::map<std::string, std::string> f;
  const Json& a = r["arrays"];
  if (!a.contains("geometry")) return f;
  const Series walls = map_walls_series(a["geometry"]);
  Series traj;
  traj.label = "robot (true pose)";
  traj.color = "#bbbbbb";
  xy_from_json(a["trajectory"], &traj.x, &traj.y);
  const std::string name = r["name"].get<std::string>();
  f["real_map"] = svg_plot({walls, traj, map_points_series(a["real_map"], "sensor readings", "#111111")},
                           map_plot_options(name + ": real map (test, recorded readings)"));
  f["generated_map"] =
      svg_plot({walls, traj, map_points_series(a["generated_map"], "predicted readings", "#c0392b")},
               map_plot_options(name + ": generated map (run " + std::to_string(a.value("figure_run", 0)) + ")"));
  return f;
}

}  // namespace

ExperimentKind map_kind() {
  return typed_kind<MapConfig>(
      "map",
      "Setup (c): map learning — predict the 17 distance sensors from the pose (or location), one step and free "
      "run; generated maps",
      run_map, report_map, figures_map);
}

}  // namespace rcnav::exp
