// Experiment kind "path": path generation ("dreaming"), Setup (d) of Antonelo et al. 2008, section 6.
//
// No external inputs; the outputs are the 17 distance sensors and the normalised pose
// (x, y, heading — or x, y, sin h, cos h), all fed back. The reservoir is trained teacher-forced
// on the first `train` samples; then, from the training state x(train) and the recorded outputs
// y(train), it runs free ("dreams") for dream.steps samples — longer than the recorded data if
// asked. Besides the dream, the two teacher-forced variants the paper names run from the same state
// over the `test` recorded samples (the runner's mixed mode): force the pose -> predict the sensors,
// and force the sensors -> estimate the pose; and the one-step (teacher-forced) prediction of all
// outputs, the reference of what the readout does with its outputs fed back correctly.
//
// Outputs: the dreamed path and the map generated from it (predicted sensors projected from the
// predicted pose, map_quality.h), how long the dream stays close to the real run (the first dream
// step whose position error exceeds dream.pose_threshold; NMSE over the first dream.windows steps),
// the same errors of the one-step prediction over the test rows (metrics "one_step"; the dream's
// are at the top and under "free_run"), and the visits of the dreamed path to the protocol's targets (a visit = within dream.visit_radius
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
//
// The report section and figures are in path_report.cc, the paper's findings in path_findings.cc.
#include <algorithm>
#include <cmath>

#include "rcnav/core/error.h"
#include "rcnav/core/size_check.h"
#include "rcnav/esn/metrics.h"
#include "rcnav/esn/run.h"
#include "rcnav/esn/trainer.h"
#include "rcnav/exp/common.h"
#include "rcnav/exp/experiment.h"
#include "rcnav/exp/kind_reports.h"
#include "rcnav/exp/map_quality.h"
#include "rcnav/exp/plot.h"
#include "rcnav/exp/report.h"
#include "rcnav/exp/stage.h"
#include "rcnav/sim/environment.h"
#include "rcnav/data/preprocess.h"
#include "rcnav/sim/simulation.h"

namespace rcnav::exp {

namespace {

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
      if (c.dream_steps < c.test) throw Error(s.field("steps"), "must be in [split.test, 1000000]");
      check_size(s.field("steps"), c.dream_steps, c.test, 1'000'000);
      check_cap(s.field("windows"), static_cast<double>(c.windows.size()), 100);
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

  // the recording, then training on sensors and pose, and the runs of every reservoir: the dream
  // (free run), the two mixed runs and the one-step run over the test rows
  Cost cost(const Experiment& e) const {
    esn::ReservoirParams p = reservoir;
    p.inputs = 0;
    p.outputs = sim::kSensors + (sincos ? 4 : 3);
    p.feedback = true;
    return recorded_run_cost(e, sim::load_environment(environment), simulation, preprocessing, p, readout, train,
                             dream_steps + 3.0 * test, "dream.steps");
  }
  bool operator==(const PathConfig&) const = default;
};

// decoded pose of one output row (world units): x, y, heading
struct PoseDecoder {
  data::PoseTransform tf;
  bool sincos = false;
  int first = sim::kSensors;  // column of x_norm
  void decode(const double* row, double* x, double* y, double* h) const {
    *x = tf.world_x(row[first]);
    *y = tf.world_y(row[first + 1]);
    *h = sincos ? data::heading_from_sincos(row[first + 2], row[first + 3]) : data::PoseTransform::world_heading(row[first + 2]);
  }
};

// ---- the stages of run_path, in its order: simulate → build reservoirs → train → dream →
// ---- the scene (targets, walls, real reference) → metrics per run → summary → arrays

using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// The recorded run and the reservoir's outputs: the 17 sensors, then the pose.
struct PathData {
  sim::Environment env;
  data::Dataset ds;           // the preprocessed recorded run, T samples
  data::ChannelMatrix y;      // T x O outputs
  std::vector<double> ypad;  // y padded to the dream's length: its last row repeated
  std::size_t T = 0;
  int O = 0, P = 0;          // outputs, of which pose outputs
  PoseDecoder dec;
  esn::SequenceView seq() const { return {nullptr, y.data.data(), static_cast<int>(T)}; }
  // free runs read only y(t_begin); the padding is never used
  esn::SequenceView seq_long() const { return {nullptr, ypad.data(), static_cast<int>(ypad.size() / O)}; }
};

// Takes the config; gives the simulated, preprocessed run and its outputs (Error
// "simulation.steps" when it is shorter than split.train + split.test + 1 samples).
PathData simulate_path(const PathConfig& c, ExecutionContext& ctx) {
  PathData d;
  d.env = sim::load_environment(c.environment);
  d.ds = preprocess(simulate_datasets(d.env, c.simulation, c.seed, 1, ctx)[0], c.preprocessing, c.seed, ctx);
  d.T = d.ds.steps();
  if (d.T < static_cast<std::size_t>(c.train + c.test + 1))
    throw Error("simulation.steps", "the preprocessed stream has " + std::to_string(d.T) +
                                        " samples, fewer than split.train + split.test + 1");
  const sim::World& w = d.env.world;
  data::ChannelMatrixOptions cmo;
  cmo.pose = data::PoseTransform::from_box(w.lo().x, w.hi().x, w.lo().y, w.hi().y);
  std::vector<std::string> channels = {"distance", "x_norm", "y_norm"};
  if (c.sincos) {
    channels.push_back("heading_sin");
    channels.push_back("heading_cos");
  } else {
    channels.push_back("heading_norm");
  }
  d.y = data::channel_matrix(d.ds, channels, cmo);
  d.O = static_cast<int>(d.y.cols);
  d.P = d.O - sim::kSensors;
  d.dec = PoseDecoder{*cmo.pose, c.sincos, sim::kSensors};
  const std::size_t L = std::max(static_cast<std::size_t>(c.train) + static_cast<std::size_t>(c.dream_steps) + 1, d.T);
  d.ypad.resize(L * static_cast<std::size_t>(d.O));
  std::copy(d.y.data.begin(), d.y.data.end(), d.ypad.begin());
  for (std::size_t t = d.T; t < L; ++t)
    std::copy(d.y.data.end() - d.O, d.y.data.end(), d.ypad.begin() + static_cast<std::ptrdiff_t>(t * d.O));
  return d;
}

// Takes the config and the number of outputs; gives the runs' reservoirs (no inputs, outputs fed back).
std::vector<esn::Reservoir> path_reservoirs(const PathConfig& c, int outputs, ExecutionContext& ctx) {
  esn::ReservoirParams base = c.reservoir;
  base.inputs = 0;
  base.outputs = outputs;
  base.feedback = true;
  return build_reservoirs(base, c.runs, c.seed, ctx);
}

// The free, mixed and teacher-forced runs of every reservoir from x(train): predictions (steps x O)
// row-major.
struct Dreams {
  std::vector<std::vector<double>> dream;     // all outputs free, dream.steps rows
  std::vector<std::vector<double>> fpose;     // pose forced, sensors free: split.test rows
  std::vector<std::vector<double>> fsens;     // sensors forced, pose free: split.test rows
  std::vector<std::vector<double>> one_step;  // all outputs forced (one step ahead): split.test rows
};

// Takes the trained readouts and their final training states; gives the dream, the two mixed
// variants and the one-step run of every reservoir, in one runner call. All four start alike: x(train)
// and y(train) = the recorded outputs of row train, no warm-up, noise-free.
Dreams dream_path(const PathConfig& c, const PathData& d, const std::vector<esn::Reservoir>& res,
                  const std::vector<esn::TrainedReadout>& trained, const RunContext& rc) {
  const std::size_t K = res.size(), O = static_cast<std::size_t>(d.O);
  const std::size_t D = static_cast<std::size_t>(c.dream_steps), R = static_cast<std::size_t>(c.test);
  std::vector<std::uint8_t> force_pose(O, 0), force_sensors(O, 0);
  for (std::size_t o = 0; o < O; ++o) (o < static_cast<std::size_t>(sim::kSensors) ? force_sensors : force_pose)[o] = 1;
  Dreams dr;
  dr.dream.resize(K);
  dr.fpose.resize(K);
  dr.fsens.resize(K);
  dr.one_step.resize(K);
  std::vector<esn::ReservoirRuns> batch(K);
  for (std::size_t k = 0; k < K; ++k) {
    dr.dream[k].assign(D * O, 0.0);
    dr.fpose[k].assign(R * O, 0.0);
    dr.fsens[k].assign(R * O, 0.0);
    dr.one_step[k].assign(R * O, 0.0);
    batch[k].reservoir = &res[k];
    esn::RunSpec s;
    s.run_id = 1000;
    s.t_begin = c.train;
    s.x0 = trained[k].final_states.back().data();
    s.readout = &trained[k].readout;
    s.emit_features = false;
    esn::RunSpec free = s;
    free.seq = d.seq_long();
    free.t_end = c.train + c.dream_steps;
    free.mode = esn::RunMode::kFree;
    free.predictions = dr.dream[k].data();
    esn::RunSpec mp = s;
    mp.seq = d.seq();
    mp.t_end = c.train + c.test;
    mp.mode = esn::RunMode::kMixed;
    mp.forced = force_pose.data();
    mp.predictions = dr.fpose[k].data();
    mp.run_id = 1001;
    esn::RunSpec ms = mp;
    ms.forced = force_sensors.data();
    ms.predictions = dr.fsens[k].data();
    ms.run_id = 1002;
    esn::RunSpec tf = mp;
    tf.mode = esn::RunMode::kTeacherForced;
    tf.forced = nullptr;
    tf.predictions = dr.one_step[k].data();
    tf.run_id = 1003;
    batch[k].runs = {free, mp, ms, tf};
  }
  esn::RunOptions ro;
  ro.precision = c.readout.precision;
  ro.features = c.readout.features;
  ro.cancel = rc.cancel;
  esn::run_batch(batch, ro, *rc.ctx);
  return dr;
}

// What a dream is measured against: the protocol's targets, the walls, the sensor projection, the
// recorded outputs of the test rows, and the recorded path after training (its target visits, the
// real map of the test rows).
struct PathScene {
  std::vector<sim::Vec2> targets;  // each target object once, by object index
  std::size_t max_period = 0;      // the protocol's order may list an object twice: its length
  MapGeometry geo;
  ProjectionOptions proj;
  std::size_t r0 = 0;              // prediction row s <-> data row r0 + s
  RowMat Yd;                       // split.test x O recorded outputs from row r0
  std::size_t avail = 0;           // recorded samples after training
  VisitStats real_visits;
  MapPoints real_points;
  MapQuality real_map;
};

// Takes the config and the recorded run; gives the scene the metrics compare the dreams with.
PathScene path_scene(const PathConfig& c, const PathData& d) {
  PathScene s;
  // a visit is labelled by its object's rank among the target objects
  std::vector<int> target_ids = d.env.protocol.targets;
  std::sort(target_ids.begin(), target_ids.end());
  target_ids.erase(std::unique(target_ids.begin(), target_ids.end()), target_ids.end());
  for (int ti : target_ids) s.targets.push_back(d.env.world.objects()[static_cast<std::size_t>(ti)].centre);
  s.max_period = d.env.protocol.targets.size();
  s.geo = MapGeometry::from_world(d.env.world);
  s.proj = c.projection;
  s.proj.radius = d.env.robot.radius;
  s.proj.range = d.env.robot.range;
  s.r0 = static_cast<std::size_t>(c.train) + 1;
  s.Yd = Eigen::Map<const RowMat>(d.y.data.data() + s.r0 * d.O, c.test, d.O);
  const std::size_t r0 = s.r0;
  s.avail = d.T - r0;
  s.real_visits = target_visits(d.ds.x.data() + r0, d.ds.y.data() + r0, s.avail, s.targets, c.visit_radius,
                                s.max_period);
  s.real_points = project_readings(d.ds.distance.data() + r0 * sim::kSensors, d.ds.x.data() + r0,
                                   d.ds.y.data() + r0, d.ds.heading.data() + r0, static_cast<std::size_t>(c.test), s.proj);
  s.real_map = map_quality(s.geo, s.real_points, c.quality);
  return s;
}

// The errors of one run's predictions of the split.test recorded rows against them.
struct TrackErrors {
  std::vector<double> nmse_all, nmse_sensors, nmse_pose;  // per window: NMSE over its first w rows
  double test_all = 0, test_sensors = 0, test_pose = 0;   // NMSE over all split.test rows
  std::vector<double> err;                                // position error of every row (R)
  std::size_t close = 0;                                  // first row whose error exceeds pose_threshold
  double mean_err = 0;                                    // mean of err

  // {"nmse": {window: {"all", "sensors", "pose"}}, "test_nmse": {...}, "steps_close", "mean_pose_error"}
  // of one run, or (summaries over runs) of all with value(k, field) giving run k's
  template <class V>
  static Json to_json(const std::vector<int>& windows, V value) {
    Json wn = Json::object();
    for (std::size_t i = 0; i < windows.size(); ++i)
      wn[std::to_string(windows[i])] = Json{{"all", value([&](const TrackErrors& t) { return t.nmse_all[i]; })},
                                            {"sensors", value([&](const TrackErrors& t) { return t.nmse_sensors[i]; })},
                                            {"pose", value([&](const TrackErrors& t) { return t.nmse_pose[i]; })}};
    return Json{{"nmse", wn},
                {"test_nmse",
                 {{"all", value([](const TrackErrors& t) { return t.test_all; })},
                  {"sensors", value([](const TrackErrors& t) { return t.test_sensors; })},
                  {"pose", value([](const TrackErrors& t) { return t.test_pose; })}}},
                {"steps_close", value([](const TrackErrors& t) { return static_cast<double>(t.close); })},
                {"mean_pose_error", value([](const TrackErrors& t) { return t.mean_err; })}};
  }
};

// The measures of one run.
struct RunMetrics {
  TrackErrors dream_err;                // the dream's first split.test rows
  TrackErrors one_step;                 // the one-step (teacher-forced) run
  std::vector<double> px, py, ph;       // dream pose (D)
  VisitStats visits;
  MapQuality dream_map, fpose_map;
  double fpose_sensor_nmse = 0, fsens_pose_nmse = 0, fsens_mean_err = 0;
  std::vector<double> fsx, fsy;  // pose estimated with the sensors forced (R)
  MapPoints dream_points;
};

// the first 17 columns (the sensors) of n rows of width O
std::vector<double> sensor_columns(const std::vector<double>& rows, std::size_t n, int O) {
  std::vector<double> s(n * sim::kSensors);
  for (std::size_t t = 0; t < n; ++t)
    for (int j = 0; j < sim::kSensors; ++j) s[t * sim::kSensors + j] = rows[t * O + j];
  return s;
}

// Takes predictions of (at least) the split.test recorded rows, row-major, and their decoded
// positions px, py; gives their errors against the recorded rows.
TrackErrors track_errors(const PathConfig& c, const PathData& d, const PathScene& sc, const double* pred,
                         const double* px, const double* py) {
  const std::size_t R = static_cast<std::size_t>(c.test);
  TrackErrors e;
  auto nmse = [&](int w, double* all, double* sensors, double* pose) {
    RowMat p = Eigen::Map<const RowMat>(pred, w, d.O);
    RowMat des = sc.Yd.topRows(w);
    *all = esn::compute_errors(p, des).nmse_mean;
    *sensors = esn::compute_errors(p.leftCols(sim::kSensors), des.leftCols(sim::kSensors)).nmse_mean;
    *pose = esn::compute_errors(p.rightCols(d.P), des.rightCols(d.P)).nmse_mean;
  };
  for (int w : c.windows) {
    double a, s, p;
    nmse(w, &a, &s, &p);
    e.nmse_all.push_back(a);
    e.nmse_sensors.push_back(s);
    e.nmse_pose.push_back(p);
  }
  nmse(c.test, &e.test_all, &e.test_sensors, &e.test_pose);
  e.err.resize(R);
  double se = 0;
  for (std::size_t s = 0; s < R; ++s) {
    e.err[s] = std::hypot(px[s] - d.ds.x[sc.r0 + s], py[s] - d.ds.y[sc.r0 + s]);
    se += e.err[s];
  }
  e.mean_err = se / static_cast<double>(R);
  e.close = first_exceed(e.err.data(), R, c.pose_threshold);
  return e;
}

// Takes one run's dream; gives its errors over the test rows (track_errors), decoded pose, target
// visits and generated map (the predicted sensors projected from the predicted pose).
void measure_dream(const PathConfig& c, const PathData& d, const PathScene& sc, const std::vector<double>& dream,
                   RunMetrics* m) {
  const std::size_t D = static_cast<std::size_t>(c.dream_steps);
  m->px.resize(D);
  m->py.resize(D);
  m->ph.resize(D);
  for (std::size_t s = 0; s < D; ++s) d.dec.decode(&dream[s * d.O], &m->px[s], &m->py[s], &m->ph[s]);
  m->dream_err = track_errors(c, d, sc, dream.data(), m->px.data(), m->py.data());
  m->visits = target_visits(m->px.data(), m->py.data(), D, sc.targets, c.visit_radius, sc.max_period);
  const std::vector<double> sens = sensor_columns(dream, D, d.O);
  m->dream_points = project_readings(sens.data(), m->px.data(), m->py.data(), m->ph.data(), D, sc.proj);
  m->dream_map = map_quality(sc.geo, m->dream_points, c.quality);
}

// Takes one run's mixed runs; gives the sensor NMSE and map with the pose forced (sensors predicted
// along the true path) and the pose NMSE, error and path with the sensors forced.
void measure_mixed(const PathConfig& c, const PathData& d, const PathScene& sc, const std::vector<double>& fpose,
                   const std::vector<double>& fsens, RunMetrics* m) {
  const std::size_t R = static_cast<std::size_t>(c.test), r0 = sc.r0;
  RowMat pp = Eigen::Map<const RowMat>(fpose.data(), c.test, d.O);
  m->fpose_sensor_nmse = esn::compute_errors(pp.leftCols(sim::kSensors), sc.Yd.leftCols(sim::kSensors)).nmse_mean;
  const std::vector<double> s2 = sensor_columns(fpose, R, d.O);
  m->fpose_map = map_quality(sc.geo, project_readings(s2.data(), d.ds.x.data() + r0, d.ds.y.data() + r0,
                                                      d.ds.heading.data() + r0, R, sc.proj), c.quality);
  RowMat ps = Eigen::Map<const RowMat>(fsens.data(), c.test, d.O);
  m->fsens_pose_nmse = esn::compute_errors(ps.rightCols(d.P), sc.Yd.rightCols(d.P)).nmse_mean;
  double e = 0;
  m->fsx.resize(R);
  m->fsy.resize(R);
  for (std::size_t s = 0; s < R; ++s) {
    double h;
    d.dec.decode(&fsens[s * d.O], &m->fsx[s], &m->fsy[s], &h);
    e += std::hypot(m->fsx[s] - d.ds.x[r0 + s], m->fsy[s] - d.ds.y[r0 + s]);
  }
  m->fsens_mean_err = e / static_cast<double>(R);
}

// Takes one run's one-step run; gives its errors over the test rows (track_errors).
TrackErrors measure_one_step(const PathConfig& c, const PathData& d, const PathScene& sc,
                             const std::vector<double>& one_step) {
  const std::size_t R = static_cast<std::size_t>(c.test);
  std::vector<double> px(R), py(R);
  for (std::size_t s = 0; s < R; ++s) {
    double h;
    d.dec.decode(&one_step[s * d.O], &px[s], &py[s], &h);
  }
  return track_errors(c, d, sc, one_step.data(), px.data(), py.data());
}

// Takes every run's dream, mixed and one-step runs; gives their metrics.
std::vector<RunMetrics> measure_runs(const PathConfig& c, const PathData& d, const PathScene& sc, const Dreams& dr,
                                     ExecutionContext& ctx) {
  std::vector<RunMetrics> rm(dr.dream.size());
  ctx.parallel_for(rm.size(), [&](std::size_t k) {
    measure_dream(c, d, sc, dr.dream[k], &rm[k]);
    measure_mixed(c, d, sc, dr.fpose[k], dr.fsens[k], &rm[k]);
    rm[k].one_step = measure_one_step(c, d, sc, dr.one_step[k]);
  });
  return rm;
}

// Takes one run's reservoir, readout and metrics; gives its per_run entry.
Json per_run_json(const PathConfig& c, std::size_t k, const esn::Reservoir& res, const esn::TrainedReadout& tr,
                  const RunMetrics& m) {
  Json pr = Json::object();
  pr["run"] = k;
  pr["seed"] = res.params.seed;
  pr["lambda"] = tr.readout.lambda;
  pr["train_nmse"] = tr.train_nmse;
  if (tr.cross_validated) pr["cv_nmse"] = compact(tr.cv.mean_nmse, 4);
  const TrackErrors& de = m.dream_err;
  pr["steps_close"] = de.close;
  pr["mean_pose_error"] = de.mean_err;
  Json wn = Json::object();
  for (std::size_t i = 0; i < c.windows.size(); ++i)
    wn[std::to_string(c.windows[i])] = Json{{"all", finite_or_null(de.nmse_all[i])},
                                            {"sensors", finite_or_null(de.nmse_sensors[i])},
                                            {"pose", finite_or_null(de.nmse_pose[i])}};
  pr["dream_nmse"] = wn;
  auto run_json = [&](const TrackErrors& t) {
    return TrackErrors::to_json(c.windows, [&](auto field) { return finite_or_null(field(t)); });
  };
  pr["one_step"] = run_json(m.one_step);
  pr["free_run"] = run_json(de);
  pr["visits"] = m.visits.sequence;
  pr["distinct_targets"] = m.visits.distinct;
  pr["period"] = m.visits.period;
  pr["dream_map"] = m.dream_map.to_json();
  pr["force_pose_sensor_nmse"] = finite_or_null(m.fpose_sensor_nmse);
  pr["force_pose_map"] = m.fpose_map.to_json();
  pr["force_sensors_pose_nmse"] = finite_or_null(m.fsens_pose_nmse);
  pr["force_sensors_mean_pose_error"] = m.fsens_mean_err;
  return pr;
}

// Takes every run's readout and metrics and the scene; gives the result's metrics (summaries over
// the runs, the real reference).
Json summary_json(const PathConfig& c, const std::vector<esn::TrainedReadout>& trained,
                  const std::vector<RunMetrics>& rm, const PathScene& sc) {
  const std::size_t K = rm.size();
  auto over_runs = [&](auto value) { return summary_finite(per_run_values(K, value)); };
  Json mt = Json::object();
  mt["steps_close"] = over_runs([&](std::size_t k) { return static_cast<double>(rm[k].dream_err.close); });
  mt["pose_threshold"] = c.pose_threshold;
  mt["test_steps"] = c.test;
  mt["dream_steps"] = c.dream_steps;
  mt["mean_pose_error"] = over_runs([&](std::size_t k) { return rm[k].dream_err.mean_err; });
  mt["dream_nmse"] = Json::object();
  for (std::size_t i = 0; i < c.windows.size(); ++i)
    mt["dream_nmse"][std::to_string(c.windows[i])] =
        Json{{"all", over_runs([&](std::size_t k) { return rm[k].dream_err.nmse_all[i]; })},
             {"sensors", over_runs([&](std::size_t k) { return rm[k].dream_err.nmse_sensors[i]; })},
             {"pose", over_runs([&](std::size_t k) { return rm[k].dream_err.nmse_pose[i]; })}};
  // both modes over the same test rows: the one step (teacher-forced) and the dream (free run)
  auto mode_json = [&](TrackErrors RunMetrics::*mode) {
    return TrackErrors::to_json(c.windows, [&](auto field) {
      return over_runs([&](std::size_t k) { return field(rm[k].*mode); });
    });
  };
  mt["one_step"] = mode_json(&RunMetrics::one_step);
  mt["free_run"] = mode_json(&RunMetrics::dream_err);
  mt["visits"] = over_runs([&](std::size_t k) { return static_cast<double>(rm[k].visits.sequence.size()); });
  mt["distinct_targets"] = over_runs([&](std::size_t k) { return rm[k].visits.distinct; });
  mt["periodic_share"] = over_runs([&](std::size_t k) { return rm[k].visits.period > 0 ? 1.0 : 0.0; })["mean"];
  mt["real_visits"] = sc.real_visits.sequence;
  mt["real_period"] = sc.real_visits.period;
  mt["real_visit_steps"] = sc.avail;
  mt["dream_map"] = Json{{"mean", over_runs([&](std::size_t k) { return rm[k].dream_map.mean; })},
                         {"p90", over_runs([&](std::size_t k) { return rm[k].dream_map.p90; })},
                         {"within", over_runs([&](std::size_t k) { return rm[k].dream_map.within; })},
                         {"coverage", over_runs([&](std::size_t k) { return rm[k].dream_map.coverage; })}};
  mt["real_map"] = sc.real_map.to_json();
  mt["force_pose_sensor_nmse"] = over_runs([&](std::size_t k) { return rm[k].fpose_sensor_nmse; });
  mt["force_pose_map_within"] = over_runs([&](std::size_t k) { return rm[k].fpose_map.within; });
  mt["force_sensors_pose_nmse"] = over_runs([&](std::size_t k) { return rm[k].fsens_pose_nmse; });
  mt["force_sensors_mean_pose_error"] = over_runs([&](std::size_t k) { return rm[k].fsens_mean_err; });
  mt["lambda"] = over_runs([&](std::size_t k) { return trained[k].readout.lambda; });
  mt["train_nmse"] = over_runs([&](std::size_t k) { return trained[k].train_nmse; });
  return mt;
}

// Takes the metrics of every run and the figure run; gives the result's arrays: the figure run's
// dream next to the recorded path, both maps, the position errors and the targets.
Json path_arrays(const PathConfig& c, const PathData& d, const PathScene& sc, const std::vector<RunMetrics>& rm,
                 std::size_t fig) {
  const std::size_t r0 = sc.r0, R = static_cast<std::size_t>(c.test), K = rm.size();
  Json a = Json::object();
  a["figure_run"] = fig;
  a["geometry"] = geometry_json(sc.geo);
  a["real_path"] = Json{{"x", compact(d.ds.x.data() + r0, sc.avail, 5)}, {"y", compact(d.ds.y.data() + r0, sc.avail, 5)}};
  a["dream_path"] = Json{{"x", compact(rm[fig].px, 5)}, {"y", compact(rm[fig].py, 5)}};
  a["force_sensors_path"] = Json{{"x", compact(rm[fig].fsx, 5)}, {"y", compact(rm[fig].fsy, 5)}};
  a["dream_map"] = points_json(rm[fig].dream_points);
  a["real_map"] = points_json(sc.real_points);
  a["pose_error"] = compact(rm[fig].dream_err.err, 4);
  std::vector<double> mean_curve(R, 0.0);
  for (std::size_t s = 0; s < R; ++s) {
    double sum = 0;
    for (std::size_t k = 0; k < K; ++k) sum += std::min(rm[k].dream_err.err[s], 1e5);
    mean_curve[s] = sum / static_cast<double>(K);
  }
  a["mean_pose_error"] = compact(mean_curve, 4);
  std::vector<double> tx, ty;
  for (const auto& t : sc.targets) {
    tx.push_back(t.x);
    ty.push_back(t.y);
  }
  a["targets"] = Json{{"x", tx}, {"y", ty}};
  return a;
}

KindOutput run_path(const Experiment&, const PathConfig& c, const RunContext& rc) {
  ExecutionContext& ctx = *rc.ctx;
  KindOutput out;

  const PathData d = run_stage(rc, out, "simulate", 0.02, "simulate_s", [&] { return simulate_path(c, ctx); });
  const std::vector<esn::Reservoir> res =
      run_stage(rc, out, "build reservoirs", 0.08, "build_s", [&] { return path_reservoirs(c, d.O, ctx); });
  const std::vector<esn::TrainedReadout> trained = run_stage(rc, out, "train", 0.2, "train_s", [&] {
    return train_from_start(c.readout, d.seq(), c.train, c.washout, res, rc);
  });
  const Dreams dreams = run_stage(rc, out, "dream", 0.6, "dream_s", [&] { return dream_path(c, d, res, trained, rc); });
  const PathScene scene = path_scene(c, d);
  const std::vector<RunMetrics> rm =
      run_stage(rc, out, "metrics", 0.9, "metrics_s", [&] { return measure_runs(c, d, scene, dreams, ctx); });
  for (std::size_t k = 0; k < res.size(); ++k) out.per_run.push_back(per_run_json(c, k, res[k], trained[k], rm[k]));
  out.metrics = summary_json(c, trained, rm, scene);
  // the figure: the median run by steps close
  const std::size_t fig =
      median_index(per_run_values(rm.size(), [&](std::size_t k) { return static_cast<double>(rm[k].dream_err.close); }));
  out.metrics["figure_run"] = fig;
  out.arrays = path_arrays(c, d, scene, rm, fig);
  return out;
}


}  // namespace

ExperimentKind path_kind() {
  return typed_kind<PathConfig>(
      "path",
      "Setup (d): path generation — dream sensors and pose in free run, beside their one-step prediction; dreamed "
      "path, generated map",
      run_path, report_path, figures_path);
}

}  // namespace rcnav::exp
