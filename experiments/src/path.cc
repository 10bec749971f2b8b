// Experiment kind "path": path generation ("dreaming"), Setup (d) of Antonelo et al. 2008, section 6.
//
// No external inputs; the outputs are the 17 distance sensors and the normalised pose
// (x, y, heading — or x, y, sin h, cos h), all fed back. The reservoir is trained teacher-forced
// on the first `train` samples; then, from the training state x(train) and the recorded outputs
// y(train), it runs free ("dreams") for dream.steps samples — longer than the recorded data if
// asked. Besides the dream, the two teacher-forced variants the paper names run from the same state
// over the `test` recorded samples (the runner's mixed mode): force the pose -> predict the sensors,
// and force the sensors -> estimate the pose.
//
// Outputs: the dreamed path and the map generated from it (predicted sensors projected from the
// predicted pose, map_quality.h), how long the dream stays close to the real run (the first dream
// step whose position error exceeds dream.pose_threshold; NMSE over the first dream.windows steps),
// and the visits of the dreamed path to the protocol's targets (a visit = within dream.visit_radius
// of a target; consecutive visits to the same target merged): count, distinct targets and whether
// the visit sequence is periodic (period p = 2 .. number of targets, every visit equal to the one
// p visits later, at least two full periods).
//
//   { "kind": "path", "environment": "e4", "simulation": {"steps": 108100},
//     "preprocessing": {"noise": {...}, "decimate": {"factor": 30}},
//     "heading": "normalised" | "sincos",
//     "split": {"train": 2400, "test": 1200, "washout": 50},
//     "dream": {"steps": 3600, "pose_threshold": 100, "windows": [200, 1200], "visit_radius": 150},
//     "reservoir": {...}, "readout": {...}, "map": {...} }
#include <algorithm>
#include <chrono>
#include <cmath>

#include "rcnav/core/error.h"
#include "rcnav/esn/metrics.h"
#include "rcnav/esn/run.h"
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

// The path kind's typed config (experiment.h, TypedConfig).
struct PathConfig {
  std::uint64_t seed = 1;  // the experiment's (common fields)
  int runs = 1;
  std::string environment;
  SimulationConfig simulation;
  PreprocessConfig preprocessing;
  bool sincos = false;          // heading as (sin, cos) instead of the paper's normalised heading
  int train = 2400;             // training samples
  int test = 1200;              // recorded samples after training, compared with the dream
  int washout = 50;             // per training segment
  int dream_steps = 3600;       // free-run length (>= test; beyond the data nothing is compared)
  double pose_threshold = 100;  // d.u.: the dream is "close" while the position error stays below
  std::vector<int> windows = {200, 1200};  // NMSE over the first w dream steps (w <= test)
  double visit_radius = 150;    // d.u.
  esn::ReservoirParams reservoir;
  esn::ReadoutOptions readout;
  ProjectionOptions projection;
  MapQualityOptions quality;

  static PathConfig parse(JsonReader& r, const Experiment& common) {
    PathConfig c;
    c.seed = common.seed;
    c.runs = common.runs;
    c.environment = r.required<std::string>("environment");
    c.simulation = SimulationConfig::from_json(r.require("simulation"), "simulation");
    if (c.simulation.steps <= 0) throw Error("simulation.steps", "path generation needs \"steps\" (a continuous run)");
    c.preprocessing = PreprocessConfig::from_json(r.require("preprocessing"), "preprocessing");
    std::string h = r.get_or<std::string>("heading", "normalised");
    if (h == "sincos") c.sincos = true;
    else if (h != "normalised") throw Error("heading", "must be \"normalised\" or \"sincos\"");
    read_step_split(r.require("split"), "split", &c.train, &c.test, &c.washout);
    if (const Json* d = r.find("dream")) {
      JsonReader s(*d, "dream");
      s.get("steps", c.dream_steps);
      s.get("pose_threshold", c.pose_threshold);
      s.get("windows", c.windows);
      s.get("visit_radius", c.visit_radius);
      s.finish();
      if (c.dream_steps < c.test || c.dream_steps > 1'000'000)
        throw Error(s.field("steps"), "must be in [split.test, 1000000]");
      if (!(c.pose_threshold > 0)) throw Error(s.field("pose_threshold"), "must be > 0");
      if (!(c.visit_radius > 0)) throw Error(s.field("visit_radius"), "must be > 0");
      for (std::size_t i = 0; i < c.windows.size(); ++i)
        if (c.windows[i] < 2 || c.windows[i] > c.test)
          throw Error(index_field(s.field("windows"), i), "must be in [2, split.test]");
    }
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
                {"heading", sincos ? "sincos" : "normalised"},
                {"split", {{"train", train}, {"test", test}, {"washout", washout}}},
                {"dream",
                 {{"steps", dream_steps},
                  {"pose_threshold", pose_threshold},
                  {"windows", windows},
                  {"visit_radius", visit_radius}}},
                {"reservoir", reservoir_to_json(reservoir)},
                {"readout", readout.to_json()},
                {"map", map_options_to_json(projection, quality)}};
  }

  // the recording, then training on sensors and pose and the dream (free run) of every reservoir
  Cost cost(const Experiment& e) const {
    esn::ReservoirParams p = reservoir;
    p.inputs = 0;
    p.outputs = sim::kSensors + (sincos ? 4 : 3);
    p.feedback = true;
    return recorded_run_cost(e, sim::load_environment(environment), simulation, preprocessing, p, readout, train,
                             dream_steps, "dream.steps");
  }
  bool operator==(const PathConfig&) const = default;
};

// decoded pose of one output row (world units): x, y, heading
struct PoseDecoder {
  sim::PoseTransform tf;
  bool sincos = false;
  int first = sim::kSensors;  // column of x_norm
  void decode(const double* row, double* x, double* y, double* h) const {
    *x = tf.world_x(row[first]);
    *y = tf.world_y(row[first + 1]);
    *h = sincos ? sim::heading_from_sincos(row[first + 2], row[first + 3]) : sim::PoseTransform::world_heading(row[first + 2]);
  }
};


KindOutput run_path(const Experiment&, const PathConfig& c, const RunContext& rc) {
  ExecutionContext& ctx = *rc.ctx;
  KindOutput out;
  auto t0 = Clock::now();

  // ---- data
  rc.report("simulate", 0.02);
  sim::Environment env = sim::load_environment(c.environment);
  std::vector<sim::Dataset> raw = simulate_datasets(env, c.simulation, c.seed, 1, ctx);
  sim::Dataset ds = preprocess(raw[0], c.preprocessing, c.seed, ctx);
  raw.clear();
  out.timings["simulate_s"] = seconds_since(t0);
  rc.check_cancel();
  const std::size_t T = ds.steps();
  if (T < static_cast<std::size_t>(c.train + c.test + 1))
    throw Error("simulation.steps", "the preprocessed stream has " + std::to_string(T) +
                                        " samples, fewer than split.train + split.test + 1");
  sim::ChannelMatrixOptions cmo;
  cmo.pose = sim::PoseTransform::from_box(env.world.lo().x, env.world.hi().x, env.world.lo().y, env.world.hi().y);
  std::vector<std::string> channels = {"distance", "x_norm", "y_norm"};
  if (c.sincos) {
    channels.push_back("heading_sin");
    channels.push_back("heading_cos");
  } else {
    channels.push_back("heading_norm");
  }
  sim::ChannelMatrix y = sim::channel_matrix(ds, channels, cmo);
  const int O = static_cast<int>(y.cols);
  const int P = O - sim::kSensors;  // pose outputs
  PoseDecoder dec{*cmo.pose, c.sincos, sim::kSensors};

  // outputs padded to the dream's length (free runs read only y(t_begin); the rest is never used)
  const std::size_t L = static_cast<std::size_t>(c.train) + static_cast<std::size_t>(c.dream_steps) + 1;
  std::vector<double> ypad(std::max(L, T) * static_cast<std::size_t>(O));
  std::copy(y.data.begin(), y.data.end(), ypad.begin());
  for (std::size_t t = T; t < std::max(L, T); ++t)
    std::copy(y.data.end() - O, y.data.end(), ypad.begin() + static_cast<std::ptrdiff_t>(t * O));
  esn::SequenceView seq{nullptr, y.data.data(), static_cast<int>(T)};
  esn::SequenceView seq_long{nullptr, ypad.data(), static_cast<int>(std::max(L, T))};

  // ---- reservoirs and training
  auto t1 = Clock::now();
  rc.report("build reservoirs", 0.08);
  esn::ReservoirParams base = c.reservoir;
  base.inputs = 0;
  base.outputs = O;
  base.feedback = true;
  std::vector<esn::Reservoir> res = build_reservoirs(base, c.runs, c.seed, ctx);
  out.timings["build_s"] = seconds_since(t1);
  rc.check_cancel();

  auto t2 = Clock::now();
  rc.report("train", 0.2);
  const int folds = c.readout.cv.lambdas.empty() ? 1 : c.readout.cv.folds;
  esn::TrainOptions topt = c.readout;
  topt.keep_final_states = true;
  topt.cancel = rc.cancel;
  std::vector<esn::TrainedReadout> trained =
      esn::train(ctx, pointers(res), training_segments(seq, c.train, c.washout, folds), topt);
  out.timings["train_s"] = seconds_since(t2);
  rc.check_cancel();

  // ---- dream + the two mixed variants, one runner call
  auto t3 = Clock::now();
  rc.report("dream", 0.6);
  const std::size_t K = res.size();
  const std::size_t D = static_cast<std::size_t>(c.dream_steps), R = static_cast<std::size_t>(c.test);
  std::vector<std::uint8_t> force_pose(static_cast<std::size_t>(O), 0), force_sensors(static_cast<std::size_t>(O), 0);
  for (int o = 0; o < O; ++o) (o < sim::kSensors ? force_sensors : force_pose)[static_cast<std::size_t>(o)] = 1;
  std::vector<std::vector<double>> dream(K), fpose(K), fsens(K);
  std::vector<esn::ReservoirRuns> batch(K);
  for (std::size_t k = 0; k < K; ++k) {
    dream[k].assign(D * O, 0.0);
    fpose[k].assign(R * O, 0.0);
    fsens[k].assign(R * O, 0.0);
    batch[k].reservoir = &res[k];
    esn::RunSpec s;
    s.run_id = 1000;
    s.t_begin = c.train;
    s.x0 = trained[k].final_states.back().data();
    s.readout = &trained[k].readout;
    s.emit_features = false;
    esn::RunSpec free = s;
    free.seq = seq_long;
    free.t_end = c.train + c.dream_steps;
    free.mode = esn::RunMode::kFree;
    free.predictions = dream[k].data();
    esn::RunSpec mp = s;
    mp.seq = seq;
    mp.t_end = c.train + c.test;
    mp.mode = esn::RunMode::kMixed;
    mp.forced = force_pose.data();
    mp.predictions = fpose[k].data();
    mp.run_id = 1001;
    esn::RunSpec ms = mp;
    ms.forced = force_sensors.data();
    ms.predictions = fsens[k].data();
    ms.run_id = 1002;
    batch[k].runs = {free, mp, ms};
  }
  esn::RunOptions ro;
  ro.precision = topt.precision;
  ro.features = topt.features;
  ro.cancel = rc.cancel;
  esn::run_batch(batch, ro, ctx);
  out.timings["dream_s"] = seconds_since(t3);
  rc.check_cancel();

  // ---- metrics per run
  auto t4 = Clock::now();
  rc.report("metrics", 0.9);
  const std::size_t r0 = static_cast<std::size_t>(c.train) + 1;  // prediction row s <-> data row r0 + s
  using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  // the protocol's target objects, each once, by object index (a visit is labelled by its
  // object's rank); a cyclic protocol order may list an object twice, so its period may be longer
  std::vector<int> target_ids = env.protocol.targets;
  std::sort(target_ids.begin(), target_ids.end());
  target_ids.erase(std::unique(target_ids.begin(), target_ids.end()), target_ids.end());
  std::vector<sim::Vec2> targets;
  for (int ti : target_ids) targets.push_back(env.world.objects()[static_cast<std::size_t>(ti)].centre);
  const std::size_t max_period = env.protocol.targets.size();  // >= the distinct targets
  MapGeometry geo = MapGeometry::from_world(env.world);
  ProjectionOptions proj = c.projection;
  proj.radius = env.robot.radius;
  proj.range = env.robot.range;

  struct RunMetrics {
    std::vector<double> nmse_all, nmse_sensors, nmse_pose;  // per window
    std::vector<double> px, py, ph, err;                    // dream pose (D) and position error (R)
    std::size_t close = 0;
    double mean_err = 0;
    VisitStats visits;
    MapQuality dream_map, fpose_map;
    double fpose_sensor_nmse = 0, fsens_pose_nmse = 0, fsens_mean_err = 0;
    std::vector<double> fsx, fsy;  // pose estimated with the sensors forced (R)
    MapPoints dream_points;
  };
  std::vector<RunMetrics> rm(K);
  const RowMat Yd = Eigen::Map<const RowMat>(y.data.data() + r0 * O, static_cast<Eigen::Index>(R), O);
  ctx.parallel_for(K, [&](std::size_t k) {
    RunMetrics& m = rm[k];
    for (int w : c.windows) {
      const std::size_t n = static_cast<std::size_t>(w);
      RowMat pred = Eigen::Map<const RowMat>(dream[k].data(), static_cast<Eigen::Index>(n), O);
      RowMat des = Yd.topRows(static_cast<Eigen::Index>(n));
      m.nmse_all.push_back(esn::compute_errors(pred, des).nmse_mean);
      m.nmse_sensors.push_back(esn::compute_errors(pred.leftCols(sim::kSensors), des.leftCols(sim::kSensors)).nmse_mean);
      m.nmse_pose.push_back(esn::compute_errors(pred.rightCols(P), des.rightCols(P)).nmse_mean);
    }
    m.px.resize(D);
    m.py.resize(D);
    m.ph.resize(D);
    for (std::size_t s = 0; s < D; ++s) dec.decode(&dream[k][s * O], &m.px[s], &m.py[s], &m.ph[s]);
    m.err.resize(R);
    double se = 0;
    for (std::size_t s = 0; s < R; ++s) {
      m.err[s] = std::hypot(m.px[s] - ds.x[r0 + s], m.py[s] - ds.y[r0 + s]);
      se += m.err[s];
    }
    m.mean_err = se / static_cast<double>(R);
    m.close = first_exceed(m.err.data(), R, c.pose_threshold);
    m.visits = target_visits(m.px.data(), m.py.data(), D, targets, c.visit_radius, max_period);
    // generated map of the dream: predicted sensors from the predicted pose, the whole dream
    std::vector<double> sens(D * sim::kSensors);
    for (std::size_t s = 0; s < D; ++s)
      for (int j = 0; j < sim::kSensors; ++j) sens[s * sim::kSensors + j] = dream[k][s * O + j];
    m.dream_points = project_readings(sens.data(), m.px.data(), m.py.data(), m.ph.data(), D, proj);
    m.dream_map = map_quality(geo, m.dream_points, c.quality);
    // force the pose: sensors predicted along the true path
    {
      RowMat pred = Eigen::Map<const RowMat>(fpose[k].data(), static_cast<Eigen::Index>(R), O);
      m.fpose_sensor_nmse = esn::compute_errors(pred.leftCols(sim::kSensors), Yd.leftCols(sim::kSensors)).nmse_mean;
      std::vector<double> s2(R * sim::kSensors);
      for (std::size_t s = 0; s < R; ++s)
        for (int j = 0; j < sim::kSensors; ++j) s2[s * sim::kSensors + j] = fpose[k][s * O + j];
      m.fpose_map = map_quality(geo, project_readings(s2.data(), ds.x.data() + r0, ds.y.data() + r0,
                                                      ds.heading.data() + r0, R, proj), c.quality);
    }
    // force the sensors: pose estimated from the true sensors
    {
      RowMat pred = Eigen::Map<const RowMat>(fsens[k].data(), static_cast<Eigen::Index>(R), O);
      m.fsens_pose_nmse = esn::compute_errors(pred.rightCols(P), Yd.rightCols(P)).nmse_mean;
      double e = 0;
      m.fsx.resize(R);
      m.fsy.resize(R);
      for (std::size_t s = 0; s < R; ++s) {
        double h;
        dec.decode(&fsens[k][s * O], &m.fsx[s], &m.fsy[s], &h);
        e += std::hypot(m.fsx[s] - ds.x[r0 + s], m.fsy[s] - ds.y[r0 + s]);
      }
      m.fsens_mean_err = e / static_cast<double>(R);
    }
  });

  // real reference: visits of the recorded path after training, and the real map of the test rows
  const std::size_t avail = T - r0;
  VisitStats real_visits = target_visits(ds.x.data() + r0, ds.y.data() + r0, avail, targets, c.visit_radius, max_period);
  MapPoints real_pts = project_readings(ds.distance.data() + r0 * sim::kSensors, ds.x.data() + r0, ds.y.data() + r0,
                                        ds.heading.data() + r0, R, proj);
  MapQuality real_map = map_quality(geo, real_pts, c.quality);

  std::vector<double> close(K), mean_err(K), visits(K), distinct(K), periodic(K), fpose_nmse(K), fsens_nmse(K),
      fsens_err(K), dm_mean(K), dm_p90(K), dm_within(K), dm_cov(K), fp_within(K), lambdas(K), train_nmse(K);
  std::vector<std::vector<double>> w_all(c.windows.size(), std::vector<double>(K)), w_sens = w_all, w_pose = w_all;
  for (std::size_t k = 0; k < K; ++k) {
    const RunMetrics& m = rm[k];
    close[k] = static_cast<double>(m.close);
    mean_err[k] = m.mean_err;
    visits[k] = static_cast<double>(m.visits.sequence.size());
    distinct[k] = m.visits.distinct;
    periodic[k] = m.visits.period > 0 ? 1.0 : 0.0;
    fpose_nmse[k] = m.fpose_sensor_nmse;
    fsens_nmse[k] = m.fsens_pose_nmse;
    fsens_err[k] = m.fsens_mean_err;
    dm_mean[k] = m.dream_map.mean;
    dm_p90[k] = m.dream_map.p90;
    dm_within[k] = m.dream_map.within;
    dm_cov[k] = m.dream_map.coverage;
    fp_within[k] = m.fpose_map.within;
    lambdas[k] = trained[k].readout.lambda;
    train_nmse[k] = trained[k].train_nmse;
    Json pr = Json::object();
    pr["run"] = k;
    pr["seed"] = res[k].params.seed;
    pr["lambda"] = lambdas[k];
    pr["train_nmse"] = train_nmse[k];
    if (trained[k].cross_validated) pr["cv_nmse"] = compact(trained[k].cv.mean_nmse, 4);
    pr["steps_close"] = m.close;
    pr["mean_pose_error"] = m.mean_err;
    Json wn = Json::object();
    for (std::size_t i = 0; i < c.windows.size(); ++i) {
      w_all[i][k] = m.nmse_all[i];
      w_sens[i][k] = m.nmse_sensors[i];
      w_pose[i][k] = m.nmse_pose[i];
      Json e = Json::object();
      auto num = [](double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); };
      e["all"] = num(m.nmse_all[i]);
      e["sensors"] = num(m.nmse_sensors[i]);
      e["pose"] = num(m.nmse_pose[i]);
      wn[std::to_string(c.windows[i])] = e;
    }
    pr["dream_nmse"] = wn;
    pr["visits"] = m.visits.sequence;
    pr["distinct_targets"] = m.visits.distinct;
    pr["period"] = m.visits.period;
    pr["dream_map"] = m.dream_map.to_json();
    pr["force_pose_sensor_nmse"] = std::isfinite(m.fpose_sensor_nmse) ? Json(m.fpose_sensor_nmse) : Json(nullptr);
    pr["force_pose_map"] = m.fpose_map.to_json();
    pr["force_sensors_pose_nmse"] = std::isfinite(m.fsens_pose_nmse) ? Json(m.fsens_pose_nmse) : Json(nullptr);
    pr["force_sensors_mean_pose_error"] = m.fsens_mean_err;
    out.per_run.push_back(pr);
  }
  Json& mt = out.metrics;
  mt["steps_close"] = summary_finite(close);
  mt["pose_threshold"] = c.pose_threshold;
  mt["test_steps"] = c.test;
  mt["dream_steps"] = c.dream_steps;
  mt["mean_pose_error"] = summary_finite(mean_err);
  mt["dream_nmse"] = Json::object();
  for (std::size_t i = 0; i < c.windows.size(); ++i) {
    Json e = Json::object();
    e["all"] = summary_finite(w_all[i]);
    e["sensors"] = summary_finite(w_sens[i]);
    e["pose"] = summary_finite(w_pose[i]);
    mt["dream_nmse"][std::to_string(c.windows[i])] = e;
  }
  mt["visits"] = summary_finite(visits);
  mt["distinct_targets"] = summary_finite(distinct);
  mt["periodic_share"] = summary_finite(periodic)["mean"];
  mt["real_visits"] = real_visits.sequence;
  mt["real_period"] = real_visits.period;
  mt["real_visit_steps"] = avail;
  mt["dream_map"] = Json::object();
  mt["dream_map"]["mean"] = summary_finite(dm_mean);
  mt["dream_map"]["p90"] = summary_finite(dm_p90);
  mt["dream_map"]["within"] = summary_finite(dm_within);
  mt["dream_map"]["coverage"] = summary_finite(dm_cov);
  mt["real_map"] = real_map.to_json();
  mt["force_pose_sensor_nmse"] = summary_finite(fpose_nmse);
  mt["force_pose_map_within"] = summary_finite(fp_within);
  mt["force_sensors_pose_nmse"] = summary_finite(fsens_nmse);
  mt["force_sensors_mean_pose_error"] = summary_finite(fsens_err);
  mt["lambda"] = summary_finite(lambdas);
  mt["train_nmse"] = summary_finite(train_nmse);
  out.timings["metrics_s"] = seconds_since(t4);

  // ---- arrays: the median run (by steps close) next to the real path
  std::size_t fig = median_index(close);
  mt["figure_run"] = fig;
  Json& a = out.arrays;
  a["figure_run"] = fig;
  a["geometry"] = geometry_json(geo);
  a["real_path"] = Json::object();
  a["real_path"]["x"] = compact(ds.x.data() + r0, avail, 5);
  a["real_path"]["y"] = compact(ds.y.data() + r0, avail, 5);
  a["dream_path"] = Json::object();
  a["dream_path"]["x"] = compact(rm[fig].px, 5);
  a["dream_path"]["y"] = compact(rm[fig].py, 5);
  a["force_sensors_path"] = Json::object();
  a["force_sensors_path"]["x"] = compact(rm[fig].fsx, 5);
  a["force_sensors_path"]["y"] = compact(rm[fig].fsy, 5);
  a["dream_map"] = points_json(rm[fig].dream_points);
  a["real_map"] = points_json(real_pts);
  a["pose_error"] = compact(rm[fig].err, 4);
  std::vector<double> mean_curve(R, 0.0);
  for (std::size_t s = 0; s < R; ++s) {
    double sum = 0;
    for (std::size_t k = 0; k < K; ++k) sum += std::min(rm[k].err[s], 1e5);
    mean_curve[s] = sum / static_cast<double>(K);
  }
  a["mean_pose_error"] = compact(mean_curve, 4);
  Json tg = Json::object();
  std::vector<double> tx, ty;
  for (const auto& t : targets) {
    tx.push_back(t.x);
    ty.push_back(t.y);
  }
  tg["x"] = tx;
  tg["y"] = ty;
  a["targets"] = tg;
  return out;
}


std::string fmt_s(const Json& s, int digits = 3) { return fmt_mean_std(s, digits); }

std::string report_path(const Json& r) {
  const Json& m = r["metrics"];
  std::string md;
  const int n = m["steps_close"].value("n", 0);
  md += "Dream (free run of all 20 outputs from the training state, " + std::to_string(n) + " reservoirs):\n\n";
  md += "| measure | ours (mean ± std) |\n|---|---|\n";
  md += "| dream steps until the position error first exceeds " + fmt_num(m["pose_threshold"].get<double>(), 3) +
        " d.u. (of " + std::to_string(m["test_steps"].get<int>()) + ") | " + fmt_s(m["steps_close"], 1) + " |\n";
  md += "| mean position error over the " + std::to_string(m["test_steps"].get<int>()) + " recorded steps (d.u.) | " +
        fmt_s(m["mean_pose_error"], 1) + " |\n";
  for (const auto& [w, e] : m["dream_nmse"].items())
    md += "| dream NMSE, first " + w + " steps: all / sensors / pose | " + fmt_s(e["all"]) + " / " +
          fmt_s(e["sensors"]) + " / " + fmt_s(e["pose"]) + " |\n";
  md += "| target visits in " + std::to_string(m["dream_steps"].get<int>()) + " dream steps | " + fmt_s(m["visits"], 1) +
        " |\n";
  md += "| distinct targets visited | " + fmt_s(m["distinct_targets"], 2) + " |\n";
  md += "| share of dreams with a periodic visit sequence | " + fmt_num(m["periodic_share"].is_number() ? m["periodic_share"].get<double>() : 0.0, 3) + " |\n";
  md += "| dream map: mean / p90 distance to walls (d.u.) | " + fmt_s(m["dream_map"]["mean"], 1) + " / " +
        fmt_s(m["dream_map"]["p90"], 1) + " |\n";
  md += "| dream map: share within tolerance / coverage | " + fmt_s(m["dream_map"]["within"]) + " / " +
        fmt_s(m["dream_map"]["coverage"]) + " |\n";
  const Json& rm = m["real_map"];
  auto num = [](const Json& v) { return v.is_number() ? fmt_num(v.get<double>(), 3) : std::string("–"); };
  md += "| real map (recorded test readings): mean / p90 / within / coverage | " + num(rm["mean"]) + " / " +
        num(rm["p90"]) + " / " + num(rm["within"]) + " / " + num(rm["coverage"]) + " |\n";
  md += "| force the pose → sensor NMSE | " + fmt_s(m["force_pose_sensor_nmse"]) + " |\n";
  md += "| force the sensors → pose NMSE / mean position error (d.u.) | " + fmt_s(m["force_sensors_pose_nmse"]) +
        " / " + fmt_s(m["force_sensors_mean_pose_error"], 1) + " |\n\n";
  std::string seq;
  for (const auto& v : m["real_visits"]) seq += std::to_string(v.get<int>());
  md += "Recorded path after training: target visit sequence `" + (seq.empty() ? std::string("-") : seq) +
        "` (targets numbered by object index), period " + std::to_string(m["real_period"].get<int>()) + ".\n\n";
  const Json& p = r["paper"];
  if (p.is_object() && p.contains("finding")) md += "Paper: " + p["finding"].get<std::string>() + "\n\n";
  if (p.is_object() && p.contains("comment")) md += p["comment"].get<std::string>() + "\n\n";
  return md;
}

std::map<std::string, std::string> figures_path(const Json& r) {
  std::map<std::string, std::string> f;
  const Json& a = r["arrays"];
  if (!a.contains("geometry")) return f;
  const Series walls = map_walls_series(a["geometry"]);
  Series real;
  real.label = "recorded path";
  real.color = "#7f8c8d";
  xy_from_json(a["real_path"], &real.x, &real.y);
  Series dream;
  dream.label = "dreamed path (run " + std::to_string(a.value("figure_run", 0)) + ")";
  dream.color = "#c0392b";
  xy_from_json(a["dream_path"], &dream.x, &dream.y);
  Series tg;
  tg.label = "targets";
  tg.color = "#27ae60";
  tg.line = false;
  tg.markers = true;
  tg.marker_radius = 6;
  xy_from_json(a["targets"], &tg.x, &tg.y);
  const std::string name = r["name"].get<std::string>();
  f["path"] = svg_plot({walls, real, dream, tg}, map_plot_options(name + ": recorded vs dreamed path"));
  Series dgrey = dream;
  dgrey.color = "#bbbbbb";
  f["dream_map"] =
      svg_plot({walls, dgrey, map_points_series(a["dream_map"], "dreamed sensor readings", "#111111")},
               map_plot_options(name + ": map generated by the dream (predicted sensors at the predicted pose)"));
  // position error over the dream
  Series e1, e2, th;
  e1.label = "run " + std::to_string(a.value("figure_run", 0));
  e2.label = "mean over runs";
  th.label = "threshold";
  th.color = "#999999";
  for (std::size_t s = 0; s < a["pose_error"].size(); ++s) {
    e1.x.push_back(static_cast<double>(s + 1));
    e1.y.push_back(a["pose_error"][s].is_number() ? a["pose_error"][s].get<double>() : NAN);
    e2.x.push_back(static_cast<double>(s + 1));
    e2.y.push_back(a["mean_pose_error"][s].is_number() ? a["mean_pose_error"][s].get<double>() : NAN);
  }
  double thr = r["metrics"].value("pose_threshold", 100.0);
  th.x = {1.0, static_cast<double>(e1.x.size())};
  th.y = {thr, thr};
  PlotOptions eo;
  eo.title = r["name"].get<std::string>() + ": position error of the dream";
  eo.xlabel = "dream step (samples)";
  eo.ylabel = "position error (d.u.)";
  f["pose_error"] = svg_plot({e1, e2, th}, eo);
  return f;
}

}  // namespace

ExperimentKind path_kind() {
  return typed_kind<PathConfig>(
      "path", "Setup (d): path generation — dream sensors and pose in free run; dreamed path, generated map", run_path,
      report_path, figures_path);
}

}  // namespace rcnav::exp
