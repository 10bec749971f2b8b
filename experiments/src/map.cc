// Experiment kind "map": map learning, Setup (c) of Antonelo et al. 2008, section 5.
//
// Inputs are the robot's (normalised) pose — or a one-hot location vector, optionally plus the 17
// colour sensors — and the outputs are the 17 distance sensors, fed back (Wfb). The recorded
// stream is decimated (1 sample every n), the reservoir is trained teacher-forced on the first
// `train` samples, and the test continues from the training state at sample `train`: the true
// pose (inputs) drives the reservoir while its own sensor predictions are fed back (free run of
// the outputs). The generated map is the predicted readings projected from the true pose; its
// quality (map_quality.h) is measured next to the real (recorded, noisy) and the clean map.
//
//   { "kind": "map", "environment": "e4", "simulation": {"steps": 111000},
//     "preprocessing": {"noise": {...}, "decimate": {"factor": 30}},
//     "inputs": ["x_norm", "y_norm", "heading_norm"],        channel names of preprocess.h
//     "input_timing": "lead" | "same",   lead (default): u(t) = inputs of sample t+1, the pose at
//                                        which the predicted y(t+1) is read; same: u(t) of sample t
//     "split": {"train": 2400, "test": 1300, "washout": 100},
//     "reservoir": {...}, "readout": {...},
//     "map": {"tolerance": 10, "coverage_step": 10, "max_reading": 0.9} }
#include <algorithm>
#include <chrono>
#include <cmath>
#include <set>

#include "rcnav/core/error.h"
#include "rcnav/esn/trainer.h"
#include "rcnav/exp/common.h"
#include "rcnav/exp/experiment.h"
#include "rcnav/exp/map_quality.h"
#include "rcnav/exp/plot.h"
#include "rcnav/exp/report.h"
#include "rcnav/sim/environment.h"
#include "rcnav/sim/preprocess.h"
#include "rcnav/sim/simulation.h"

namespace rcnav::exp {
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// channel names an input list may use (preprocess.h), without the per-sensor forms
const std::set<std::string>& known_channels() {
  static const std::set<std::string> k = {"distance",     "colour",       "contact",     "x_norm",
                                          "y_norm",       "heading_norm", "pose_norm",   "heading_sin",
                                          "heading_cos",  "location_onehot", "target_onehot"};
  return k;
}

void check_channels(const std::vector<std::string>& ch, const std::string& field) {
  if (ch.empty()) throw Error(field, "give at least one input channel");
  for (std::size_t i = 0; i < ch.size(); ++i) {
    const std::string& c = ch[i];
    bool ok = known_channels().count(c) > 0;
    for (const char* g : {"distance_", "colour_", "contact_"}) {
      std::string p = g;
      if (c.rfind(p, 0) == 0 && c.size() > p.size()) {
        std::string n = c.substr(p.size());
        ok = std::all_of(n.begin(), n.end(), ::isdigit) && n.size() <= 2 && std::stoi(n) < sim::kSensors;
      }
    }
    if (!ok) throw Error(index_field(field, i), "unknown input channel '" + c + "'");
  }
}

// columns of an input channel (channel_matrix): sensor groups 17, one-hot vectors one per label
int channel_width(const std::string& c, const sim::Environment& env) {
  if (c == "distance" || c == "colour" || c == "contact") return sim::kSensors;
  if (c == "pose_norm") return 3;
  if (c == "location_onehot") return static_cast<int>(env.world.locations().size());
  if (c == "target_onehot") return static_cast<int>(env.world.objects().size());
  return 1;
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
  int test = 1300;                   // test samples (free-running outputs)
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

  // the recording (noisy and clean preprocessed copies), then training and the free-run test
  Cost cost(const Experiment& e) const {
    const sim::Environment env = sim::load_environment(environment);
    esn::ReservoirParams p = reservoir;
    p.inputs = 0;
    for (const std::string& ch : inputs) p.inputs += channel_width(ch, env);
    p.outputs = sim::kSensors;
    p.feedback = true;
    Cost c = recorded_run_cost(e, env, simulation, preprocessing, p, readout, train, test, "split.train");
    c.add_bytes("simulation.steps", simulation.steps / preprocessing.factor() * sim::kDatasetBytesPerRow);  // clean copy
    return c;
  }
  bool operator==(const MapConfig&) const = default;
};

KindOutput run_map(const Experiment&, const MapConfig& c, const RunContext& rc) {
  ExecutionContext& ctx = *rc.ctx;
  KindOutput out;
  auto t0 = Clock::now();

  // ---- data: one recorded run, noisy (for training and the real map) and clean
  rc.report("simulate", 0.02);
  sim::Environment env = sim::load_environment(c.environment);
  std::vector<sim::Dataset> raw = simulate_datasets(env, c.simulation, c.seed, 1, ctx);
  sim::Dataset ds = preprocess(raw[0], c.preprocessing, c.seed, ctx);
  PreprocessConfig clean_pp = c.preprocessing;
  clean_pp.noise = false;
  sim::Dataset clean = preprocess(raw[0], clean_pp, c.seed, ctx);
  raw.clear();
  out.timings["simulate_s"] = seconds_since(t0);
  rc.check_cancel();

  const std::size_t T = ds.steps();
  if (T < static_cast<std::size_t>(c.train + c.test + 1))
    throw Error("simulation.steps", "the preprocessed stream has " + std::to_string(T) + " samples, fewer than split.train + split.test + 1");
  sim::ChannelMatrixOptions cmo;
  cmo.pose = sim::PoseTransform::from_box(env.world.lo().x, env.world.hi().x, env.world.lo().y, env.world.hi().y);
  int max_loc = -1;
  for (const auto& l : env.world.locations()) max_loc = std::max(max_loc, l.id);
  cmo.num_locations = max_loc + 1;
  sim::ChannelMatrix u = sim::channel_matrix(ds, c.inputs, cmo);
  if (c.input_lead) {
    // u(t) := inputs of row t + 1, so the readout's y(t + 1) is predicted for the pose it is read at
    const std::size_t w = u.cols;
    std::copy(u.data.begin() + static_cast<std::ptrdiff_t>(w), u.data.end(), u.data.begin());
  }
  sim::ChannelMatrix y = sim::channel_matrix(ds, {"distance"}, cmo);
  const int inputs = static_cast<int>(u.cols), outputs = sim::kSensors;
  esn::SequenceView seq{u.data.data(), y.data.data(), static_cast<int>(T)};

  // ---- reservoirs and training
  auto t1 = Clock::now();
  rc.report("build reservoirs", 0.08);
  esn::ReservoirParams base = c.reservoir;
  base.inputs = inputs;
  base.outputs = outputs;
  base.feedback = true;
  std::vector<esn::Reservoir> res = build_reservoirs(base, c.runs, c.seed, ctx);
  auto ptrs = pointers(res);
  out.timings["build_s"] = seconds_since(t1);
  rc.check_cancel();

  auto t2 = Clock::now();
  rc.report("train", 0.2);
  const int folds = c.readout.cv.lambdas.empty() ? 1 : c.readout.cv.folds;
  std::vector<esn::TrainingRun> truns = training_segments(seq, c.train, c.washout, folds);
  esn::TrainOptions topt = c.readout;
  topt.keep_final_states = true;
  topt.cancel = rc.cancel;
  std::vector<esn::TrainedReadout> trained = esn::train(ctx, ptrs, truns, topt);
  out.timings["train_s"] = seconds_since(t2);
  rc.check_cancel();

  // ---- test: continue from x(train), true inputs, own sensor predictions fed back
  auto t3 = Clock::now();
  rc.report("test (free run)", 0.7);
  std::vector<const esn::Readout*> readouts;
  esn::EvalRun er;
  er.seq = seq;
  er.t_begin = c.train;
  er.t_end = c.train + c.test;
  er.mode = esn::RunMode::kFree;
  er.run_id = 1000;
  for (const auto& t : trained) {
    readouts.push_back(&t.readout);
    er.x0.push_back(t.final_states.back().data());
  }
  std::vector<esn::EvalResult> ev = esn::evaluate(ctx, ptrs, readouts, {er}, topt.precision);
  out.timings["test_s"] = seconds_since(t3);
  rc.check_cancel();

  // ---- maps: predicted row s is yhat(train + 1 + s), read at the true pose of that row
  auto t4 = Clock::now();
  rc.report("maps", 0.9);
  const std::size_t r0 = static_cast<std::size_t>(c.train) + 1;
  const std::size_t rows = static_cast<std::size_t>(c.test);
  MapGeometry geo = MapGeometry::from_world(env.world);
  ProjectionOptions proj = c.projection;
  proj.radius = env.robot.radius;
  proj.range = env.robot.range;
  MapPoints real = project_readings(ds.distance.data() + r0 * sim::kSensors, ds.x.data() + r0, ds.y.data() + r0,
                                    ds.heading.data() + r0, rows, proj);
  MapPoints real_clean = project_readings(clean.distance.data() + r0 * sim::kSensors, clean.x.data() + r0,
                                          clean.y.data() + r0, clean.heading.data() + r0, rows, proj);
  MapQuality q_real = map_quality(geo, real, c.quality);
  MapQuality q_clean = map_quality(geo, real_clean, c.quality);

  const std::size_t K = res.size();
  std::vector<MapPoints> gen(K);
  std::vector<MapQuality> q_gen(K);
  ctx.parallel_for(K, [&](std::size_t k) {
    // predictions are (rows x 17), column-major Eigen: copy to row-major
    const Eigen::MatrixXd& P = ev[k].predictions[0];
    std::vector<double> pr(rows * sim::kSensors);
    for (std::size_t t = 0; t < rows; ++t)
      for (int j = 0; j < sim::kSensors; ++j) pr[t * sim::kSensors + j] = P(static_cast<Eigen::Index>(t), j);
    gen[k] = project_readings(pr.data(), ds.x.data() + r0, ds.y.data() + r0, ds.heading.data() + r0, rows, proj);
    q_gen[k] = map_quality(geo, gen[k], c.quality);
  });
  out.timings["maps_s"] = seconds_since(t4);

  // ---- metrics (test NMSE also against the noise-free readings of the same rows)
  Eigen::MatrixXd clean_y(static_cast<Eigen::Index>(rows), sim::kSensors);
  for (std::size_t t = 0; t < rows; ++t)
    for (int j = 0; j < sim::kSensors; ++j) clean_y(static_cast<Eigen::Index>(t), j) = clean.distance[(r0 + t) * sim::kSensors + j];
  std::vector<double> test_nmse_clean(K);
  for (std::size_t k = 0; k < K; ++k)
    test_nmse_clean[k] = esn::compute_errors(ev[k].predictions[0], clean_y, "predictions").nmse_mean;
  std::vector<double> test_nmse(K), train_nmse(K), lambdas(K), g_mean(K), g_median(K), g_p90(K), g_within(K),
      g_cov(K), g_points(K);
  for (std::size_t k = 0; k < K; ++k) {
    test_nmse[k] = ev[k].metrics.nmse_mean;
    train_nmse[k] = trained[k].train_nmse;
    lambdas[k] = trained[k].readout.lambda;
    g_mean[k] = q_gen[k].mean;
    g_median[k] = q_gen[k].median;
    g_p90[k] = q_gen[k].p90;
    g_within[k] = q_gen[k].within;
    g_cov[k] = q_gen[k].coverage;
    g_points[k] = static_cast<double>(q_gen[k].points);
    Json pr = Json::object();
    pr["run"] = k;
    pr["seed"] = res[k].params.seed;
    pr["lambda"] = lambdas[k];
    pr["train_nmse"] = train_nmse[k];
    if (trained[k].cross_validated) pr["cv_nmse"] = compact(trained[k].cv.mean_nmse, 4);
    pr["test_nmse"] = std::isfinite(test_nmse[k]) ? Json(test_nmse[k]) : Json(nullptr);
    pr["test_nmse_clean"] = std::isfinite(test_nmse_clean[k]) ? Json(test_nmse_clean[k]) : Json(nullptr);
    pr["test_nmse_per_sensor"] = compact(ev[k].metrics.nmse.data(), static_cast<std::size_t>(ev[k].metrics.nmse.size()), 4);
    pr["map"] = q_gen[k].to_json();
    out.per_run.push_back(pr);
  }
  Json& m = out.metrics;
  m["test_nmse"] = summary_finite(test_nmse);
  m["test_nmse_clean"] = summary_finite(test_nmse_clean);
  m["train_nmse"] = summary_finite(train_nmse);
  m["lambda"] = summary_finite(lambdas);
  m["generated_map"] = Json::object();
  m["generated_map"]["mean"] = summary_finite(g_mean);
  m["generated_map"]["median"] = summary_finite(g_median);
  m["generated_map"]["p90"] = summary_finite(g_p90);
  m["generated_map"]["within"] = summary_finite(g_within);
  m["generated_map"]["coverage"] = summary_finite(g_cov);
  m["generated_map"]["points"] = summary_finite(g_points);
  m["real_map"] = q_real.to_json();
  m["clean_map"] = q_clean.to_json();
  m["tolerance"] = c.quality.tolerance;
  m["inputs"] = static_cast<int>(inputs);
  m["samples"] = Json::object();
  m["samples"]["total"] = T;
  m["samples"]["train"] = c.train;
  m["samples"]["test"] = c.test;
  m["samples"]["sample_period"] = ds.sample_period;

  // ---- arrays: the median run's generated map next to the real one
  std::size_t fig = median_index(test_nmse);
  m["figure_run"] = fig;
  Json& a = out.arrays;
  a["geometry"] = geometry_json(geo);
  a["real_map"] = points_json(real);
  a["generated_map"] = points_json(gen[fig]);
  a["figure_run"] = fig;
  a["trajectory"] = Json::object();
  a["trajectory"]["x"] = compact(ds.x.data() + r0, rows, 5);
  a["trajectory"]["y"] = compact(ds.y.data() + r0, rows, 5);
  {
    // a few sensors of the figure run over time: predicted vs desired (sensors 0, 8, 16)
    const Eigen::MatrixXd& P = ev[fig].predictions[0];
    const Eigen::MatrixXd& D = ev[fig].desired[0];
    Json s = Json::object();
    for (int j : {0, 8, 16}) {
      std::vector<double> p(rows), d(rows);
      for (std::size_t t = 0; t < rows; ++t) {
        p[t] = P(static_cast<Eigen::Index>(t), j);
        d[t] = D(static_cast<Eigen::Index>(t), j);
      }
      s["predicted_" + std::to_string(j)] = compact(p, 4);
      s["desired_" + std::to_string(j)] = compact(d, 4);
    }
    a["sensors"] = s;
  }
  return out;
}


std::string q_cells(const Json& q) {
  auto f = [](const Json& v, int d) { return v.is_number() ? fmt_num(v.get<double>(), d) : std::string("–"); };
  return f(q["mean"], 3) + " | " + f(q["median"], 3) + " | " + f(q["p90"], 3) + " | " + f(q["within"], 3) + " | " +
         f(q["coverage"], 3) + " | " + std::to_string(q["points"].get<long long>());
}

std::string report_map(const Json& r) {
  const Json& m = r["metrics"];
  std::string md;
  md += "Sensor prediction (17 distance sensors, free-running outputs, true pose as input): test NMSE **" +
        fmt_mean_std(m["test_nmse"]) + "** over " + std::to_string(m["test_nmse"].value("n", 0)) +
        " reservoirs (against the noise-free readings of the same steps: " + fmt_mean_std(m["test_nmse_clean"]) +
        "; teacher-forced training NMSE " + fmt_mean_std(m["train_nmse"]) + ").\n\n";
  const double tol = m.value("tolerance", 10.0);
  md += "Map quality: distance (d.u.) of every map point to the nearest true wall; *within* = share of points closer "
        "than " + fmt_num(tol, 3) + " d.u.; *coverage* = share of the wall outline (10 d.u. bins) with a point within "
        "that tolerance.\n\n";
  md += "| map | mean | median | p90 | within | coverage | points |\n|---|---|---|---|---|---|---|\n";
  md += "| real (recorded, noisy) | " + q_cells(m["real_map"]) + " |\n";
  md += "| real (noise-free) | " + q_cells(m["clean_map"]) + " |\n";
  const Json& g = m["generated_map"];
  auto ms = [](const Json& s) { return fmt_mean_std(s, 3); };
  md += "| generated (mean ± std over runs) | " + ms(g["mean"]) + " | " + ms(g["median"]) + " | " + ms(g["p90"]) +
        " | " + ms(g["within"]) + " | " + ms(g["coverage"]) + " | " + fmt_num(g["points"].value("mean", 0.0), 5) +
        " |\n\n";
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
      "map", "Setup (c): map learning — predict the 17 distance sensors from the pose (or location), generated maps",
      run_map, report_map, figures_map);
}

}  // namespace rcnav::exp
