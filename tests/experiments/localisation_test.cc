// Tests of the position-detection kind (experiments/src/localisation.cc): pose error metrics on
// hand-made cases, the substituted test model (faulty_sensors.h) against a plain stepping loop,
// config validation, and a reduced run of the E4 preset (findings, determinism over thread counts).
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "experiments/experiment_test_util.h"
#include "rcnav/core/error.h"
#include "rcnav/core/rng.h"
#include "rcnav/esn/reservoir.h"
#include "rcnav/esn/trainer.h"
#include "rcnav/exp/common.h"
#include "rcnav/exp/experiment.h"
#include "rcnav/exp/faulty_sensors.h"
#include "rcnav/exp/localisation.h"

namespace rcnav::exp::loc {
namespace {

constexpr double kPi = 3.14159265358979323846;

Data hand_data(HeadingEncoding h) {
  Data d;
  d.pose = data::PoseTransform::from_box(0, 100, 0, 200);
  d.heading = h;
  d.outputs = h == HeadingEncoding::kNormalised ? 3 : 4;
  return d;
}

TEST(LocalisationMetrics, ConstantOffsetGivesClosedFormErrors) {
  Data d = hand_data(HeadingEncoding::kNormalised);
  // desired x_norm = t/10 (t = 0..9), y_norm = 0.5 + 0.04 t, heading_norm = 0.3 + 0.01 t
  const int n = 10;
  std::vector<double> des(n * 3), pred(n * 3);
  for (int t = 0; t < n; ++t) {
    des[t * 3 + 0] = t / 10.0;
    des[t * 3 + 1] = 0.5 + 0.04 * t;
    des[t * 3 + 2] = 0.3 + 0.01 * t;
    pred[t * 3 + 0] = des[t * 3 + 0] + 0.1;  // +10 d.u. in x
    pred[t * 3 + 1] = des[t * 3 + 1];
    pred[t * 3 + 2] = des[t * 3 + 2];
  }
  PoseErrors e = pose_errors(d, pred.data(), des.data(), n, 3);
  // population variance of t/10 over t = 0..9 is 8.25 / 100
  const double nmse_x = 0.01 / 0.0825;
  ASSERT_EQ(e.nmse_per_output.size(), 3u);
  EXPECT_NEAR(e.nmse_per_output[0], nmse_x, 1e-12);
  EXPECT_NEAR(e.nmse_per_output[1], 0.0, 1e-15);
  EXPECT_NEAR(e.nmse, nmse_x / 3.0, 1e-12);
  EXPECT_NEAR(e.position_error, 10.0, 1e-9);
  EXPECT_NEAR(e.heading_error_deg, 0.0, 1e-9);
}

TEST(LocalisationMetrics, HeadingErrorWrapsAroundTheJump) {
  Data d = hand_data(HeadingEncoding::kNormalised);
  // desired just below +pi, predicted just above -pi: 2 degrees apart, not 358
  const double des[3] = {0.5, 0.5, 0.5 + (kPi - 0.01) / (2 * kPi)};
  const double pred[3] = {0.5, 0.5, 0.5 + (-kPi + 0.0249066) / (2 * kPi)};
  const double des2[6] = {des[0], des[1], des[2], 0.6, 0.6, 0.2};
  const double pred2[6] = {pred[0], pred[1], pred[2], 0.6, 0.6, 0.2};
  PoseErrors e = pose_errors(d, pred2, des2, 2, 3);
  const double gap = 2 * kPi - (kPi - 0.01) - (kPi - 0.0249066);  // radians
  EXPECT_NEAR(e.heading_error_deg, gap * 180 / kPi / 2.0, 1e-6);
  EXPECT_LT(e.heading_error_deg, 2.0);

  Data s = hand_data(HeadingEncoding::kSinCos);
  const double a = 0.3, b = 0.5;  // headings in radians
  const double ds[8] = {0.2, 0.2, std::sin(a), std::cos(a), 0.3, 0.3, std::sin(a), std::cos(a)};
  const double ps[8] = {0.2, 0.2, std::sin(b), std::cos(b), 0.3, 0.3, std::sin(b), std::cos(b)};
  PoseErrors es = pose_errors(s, ps, ds, 2, 4);
  EXPECT_NEAR(es.heading_error_deg, 0.2 * 180 / kPi, 1e-9);
  EXPECT_NEAR(es.position_error, 0.0, 1e-12);
}

// ---- the substituted model against a plain loop ------------------------------------------------

// A small random localisation reservoir (inputs 17, outputs 3, feedback) and data.
struct Toy {
  esn::Reservoir r;
  int T = 60, mp = 3, ns = 17;
  std::vector<double> u, yd;  // T x 17, T x (3 + 17) = [pose ; sensors]
};

Toy make_toy() {
  Toy t;
  esn::ReservoirParams p;
  p.size = 30;
  p.inputs = 17;
  p.outputs = 3;
  p.feedback = true;
  p.connectivity = 0.3;
  p.spectral_radius = 0.8;
  p.input = {esn::InputWeights::Kind::kTernary, 0.3, 0.2, 0.2};
  p.feedback_weights = {esn::InputWeights::Kind::kTernary, 0.3, 0.2, 0.2};
  p.bias_scale = 0.1;
  // state noise (also for free runs) that the tests below must not see: tests are noise-free
  p.state_noise = 0.05;
  p.noise_in_free_run = true;
  p.seed = 11;
  t.r = esn::build_reservoir(p);
  const int m = t.mp + t.ns;
  t.u.resize(t.T * t.ns);
  t.yd.resize(t.T * m);
  RngStream rng(make_key(5, 6));
  for (int s = 0; s < t.T; ++s) {
    for (int o = 0; o < t.mp; ++o) t.yd[s * m + o] = 0.5 + 0.4 * std::sin(0.1 * s + o);
    for (int j = 0; j < t.ns; ++j) {
      t.u[s * t.ns + j] = rng.uniform();
      t.yd[s * m + t.mp + j] = t.u[s * t.ns + j];
    }
  }
  return t;
}

esn::Readout random_readout(int n, int outputs, std::uint64_t seed) {
  esn::Readout ro;
  ro.features = esn::FeatureSpec{true, true, true, true};
  ro.w_out.resize(outputs, ro.features.count(n, 17, outputs));
  RngStream rng(make_key(seed, 1));
  for (Eigen::Index i = 0; i < ro.w_out.rows(); ++i)
    for (Eigen::Index j = 0; j < ro.w_out.cols(); ++j) ro.w_out(i, j) = 0.08 * (rng.uniform() - 0.5);
  return ro;
}

// The meaning of Setups 2 and 4, stepped plainly on the original reservoir R: the input of a
// broken sensor is the readout's last prediction of it (0 without sensor outputs, and 0 before
// the first prediction); the fed-back pose is y_d during the warm-up, then the readout's own;
// readout features [x(t+1); u~(t); y(t); 1] with y(t) = [pose ; u~(t)] when it has sensor outputs.
// one_step: the pose stays y_d after the warm-up too (the one-step-ahead test).
std::vector<double> reference(const Toy& t, const esn::Readout& ro, int mt, const std::vector<int>& broken,
                              int t_begin, int t_end, int warmup, bool one_step = false) {
  const int n = t.r.size(), m = t.mp + t.ns;
  Eigen::MatrixXd wres = Eigen::MatrixXd(t.r.w_res);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
  std::vector<double> pose(t.yd.begin() + t_begin * m, t.yd.begin() + t_begin * m + t.mp);
  std::vector<double> shat(t.ns, 0.0);
  std::vector<bool> is_broken(t.ns, false);
  for (int b : broken) is_broken[b] = true;
  std::vector<double> out;
  for (int s = t_begin; s < t_end; ++s) {
    if (s == t_begin + warmup) {
      for (int o = 0; o < t.mp; ++o) pose[o] = t.yd[s * m + o];  // free run starts from y_d
    }
    Eigen::VectorXd ut(t.ns);
    for (int j = 0; j < t.ns; ++j) ut(j) = is_broken[j] ? shat[j] : t.u[s * t.ns + j];
    Eigen::VectorXd pv = Eigen::Map<const Eigen::VectorXd>(pose.data(), t.mp);
    Eigen::VectorXd xn = (wres * x + t.r.w_in * ut + t.r.w_fb * pv + t.r.bias).array().tanh().matrix();
    Eigen::VectorXd z(ro.w_out.cols());
    int c = 0;
    for (int j = 0; j < n; ++j) z(c++) = xn(j);
    for (int j = 0; j < t.ns; ++j) z(c++) = ut(j);
    for (int o = 0; o < t.mp; ++o) z(c++) = pose[o];
    if (mt > t.mp)
      for (int j = 0; j < t.ns; ++j) z(c++) = ut(j);
    z(c++) = 1.0;
    Eigen::VectorXd yh = ro.w_out * z;
    x = xn;
    if (s >= t_begin + warmup) {
      for (int o = 0; o < m; ++o) out.push_back(o < mt ? yh(o) : 0.0);
    }
    for (int o = 0; o < t.mp; ++o) pose[o] = one_step || s + 1 < t_begin + warmup ? t.yd[(s + 1) * m + o] : yh(o);
    for (int j = 0; j < t.ns; ++j) shat[j] = mt > t.mp ? yh(t.mp + j) : 0.0;
  }
  return out;
}

TEST(LocalisationSubstituted, MaskedRunsMatchAPlainLoop) {
  Toy t = make_toy();
  const int n = t.r.size(), m = t.mp + t.ns;
  esn::Readout ro2 = random_readout(n, t.mp, 1), ro4 = random_readout(n, m, 2);
  esn::Readout s2 = substituted_readout(ro2, n, t.mp, t.mp), s4 = substituted_readout(ro4, n, t.mp, m);
  esn::Reservoir sub = substituted_reservoir(t.r);
  const int t_begin = 7, t_end = t.T - 1, warmup = 9;
  const std::vector<std::vector<int>> sets = {{}, {3}, {0, 5, 8, 16}, {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16}};
  std::vector<std::vector<MaskedRun>> runs(1);
  for (const auto& b : sets)
    for (int one_step = 0; one_step < 2; ++one_step)
      for (int setup = 0; setup < 2; ++setup) {
        MaskedRun mr;
        mr.readout = setup == 0 ? &s2 : &s4;
        mr.broken = b;
        mr.run_id = 3;
        mr.one_step = one_step == 1;
        runs[0].push_back(mr);
      }
  ExecutionContext ctx(2);
  run_masked(ctx, {&sub}, runs, t.yd.data(), t.T, t_begin, t_end, warmup, t.mp, esn::Precision::kDouble, nullptr);
  for (std::size_t i = 0; i < runs[0].size(); ++i) {
    const bool s4run = i % 2 == 1;
    std::vector<double> ref =
        reference(t, s4run ? ro4 : ro2, s4run ? m : t.mp, runs[0][i].broken, t_begin, t_end, warmup, runs[0][i].one_step);
    ASSERT_EQ(ref.size(), runs[0][i].predictions.size()) << i;
    double worst = 0;
    for (std::size_t j = 0; j < ref.size(); ++j) worst = std::max(worst, std::abs(ref[j] - runs[0][i].predictions[j]));
    EXPECT_LT(worst, 1e-10) << "run " << i;
  }
  // broken sensors change Setup 2's pose predictions, and the one step differs from the free run
  // (the test is not vacuous); runs are ordered (set, mode, setup)
  double diff = 0, modes = 0;
  for (std::size_t j = 0; j < runs[0][0].predictions.size(); ++j) {
    diff = std::max(diff, std::abs(runs[0][0].predictions[j] - runs[0][8].predictions[j]));
    modes = std::max(modes, std::abs(runs[0][0].predictions[j] - runs[0][2].predictions[j]));
  }
  EXPECT_GT(diff, 1e-4);
  EXPECT_GT(modes, 1e-4);
}

TEST(LocalisationSubstituted, NoBrokenSensorEqualsTheEnginesFreeRun) {
  Toy t = make_toy();
  const int n = t.r.size(), m = t.mp + t.ns;
  esn::Readout ro2 = random_readout(n, t.mp, 4);
  // pose-only targets for the engine's evaluate()
  std::vector<double> yp(t.T * t.mp);
  for (int s = 0; s < t.T; ++s)
    for (int o = 0; o < t.mp; ++o) yp[s * t.mp + o] = t.yd[s * m + o];
  esn::EvalRun er;
  er.seq = esn::SequenceView{t.u.data(), yp.data(), t.T};
  er.t_begin = 5;
  er.t_end = t.T - 1;
  er.warmup = 10;
  er.mode = esn::RunMode::kFree;
  ExecutionContext ctx(1);
  std::vector<esn::EvalResult> ev = esn::evaluate(ctx, {&t.r}, {&ro2}, {er}, esn::Precision::kDouble);
  esn::Reservoir sub = substituted_reservoir(t.r);
  esn::Readout s2 = substituted_readout(ro2, n, t.mp, t.mp);
  std::vector<std::vector<MaskedRun>> runs(1, std::vector<MaskedRun>(1));
  runs[0][0].readout = &s2;
  run_masked(ctx, {&sub}, runs, t.yd.data(), t.T, er.t_begin, er.t_end, er.warmup, t.mp, esn::Precision::kDouble,
             nullptr);
  const Eigen::MatrixXd& p = ev[0].predictions[0];
  ASSERT_EQ(static_cast<std::size_t>(p.rows()) * m, runs[0][0].predictions.size());
  for (Eigen::Index i = 0; i < p.rows(); ++i)
    for (int o = 0; o < t.mp; ++o) EXPECT_NEAR(p(i, o), runs[0][0].predictions[i * m + o], 1e-10);
}

// ---- configuration ----------------------------------------------------------------------------

Json preset() { return load_experiment("localisation_e4"); }

using test_util::error_field;
using test_util::run;

TEST(LocalisationConfig, PresetsValidate) {
  EXPECT_NO_THROW(validate_experiment(load_experiment("localisation_e4")));
  EXPECT_NO_THROW(validate_experiment(load_experiment("localisation_e5")));
  EXPECT_NO_THROW(validate_experiment(load_experiment("localisation_e4_arms")));
  // the periodic-target-order diagnostic: the E4 preset with only the environment changed
  Json cyc = load_experiment("localisation_e4_cycle");
  EXPECT_NO_THROW(validate_experiment(cyc));
  EXPECT_EQ(cyc["environment"], "e4_cycle");
  Json base = load_experiment("localisation_e4");
  for (const char* k : {"name", "description", "environment"}) {
    cyc.erase(k);
    base.erase(k);
  }
  EXPECT_EQ(cyc, base);
  // the beyond-the-paper rows: the presets with free-run training rounds added and nothing else changed
  for (const char* env : {"e4", "e5"}) {
    Json cl = load_experiment(std::string("localisation_") + env + "_free_run_training");
    EXPECT_NO_THROW(validate_experiment(cl));
    EXPECT_EQ(cl["readout"]["free_run_training"]["rounds"], 10);
    Json b = load_experiment(std::string("localisation_") + env);
    for (Json* j : {&cl, &b}) {
      j->erase("name");
      j->erase("description");
      j->erase("runs");  // E5's beyond-the-paper row runs 10 reservoirs
      (*j)["paper"].erase("source");
      (*j)["readout"].erase("free_run_training");
    }
    EXPECT_EQ(cl, b) << env;
  }
}

TEST(LocalisationConfig, ErrorsNameTheField) {
  Json c = preset();
  c["protocol"]["headings"] = "sincos";
  EXPECT_EQ(error_field(c), "protocol.headings");
  c = preset();
  c["protocol"]["heading"] = "degrees";
  EXPECT_EQ(error_field(c), "protocol.heading");
  c = preset();
  c["protocol"]["warmup"] = 5000;
  EXPECT_EQ(error_field(c), "protocol.warmup");
  c = preset();
  c["reservoir"]["inputs"] = 17;
  EXPECT_EQ(error_field(c), "reservoir.inputs");
  c = preset();
  c["simulation"] = Json{{"episodes", 3}};
  EXPECT_EQ(error_field(c), "simulation.episodes");
  c = preset();
  c["extra"] = 1;
  EXPECT_EQ(error_field(c), "extra");
  c = preset();
  c["protocol"]["washout"] = 799;  // 2400 / 3 folds = 800 samples per CV segment
  EXPECT_EQ(error_field(c), "protocol.washout");
  c = preset();
  c.erase("environment");
  EXPECT_EQ(error_field(c), "environment");
  c = preset();
  c["protocol"]["feedback_noise"] = -0.1;
  EXPECT_EQ(error_field(c), "protocol.feedback_noise");
  c = preset();
  c["protocol"]["test_start"] = "last";
  EXPECT_EQ(error_field(c), "protocol.test_start");
  c = preset();
  c["readout"]["free_run_training"] = Json{{"rounds", 2}, {"horizon", 0}};
  EXPECT_EQ(error_field(c), "readout.free_run_training.horizon");
  c = preset();
  c["readout"]["free_run_training"] = Json{{"round", 2}};
  EXPECT_EQ(error_field(c), "readout.free_run_training.round");
  c = load_experiment("faulty_sensors_e5");
  c["protocol"]["test_start"] = "training_state";
  EXPECT_EQ(error_field(c), "protocol.test_start");
}

// ---- reduced experiments ----------------------------------------------------------------------

Json reduced(const std::string& name, int train, int test, int q) {
  Json c = load_experiment(name);
  c["runs"] = 3;
  c["simulation"]["steps"] = (train + test) * q + 100;
  c["protocol"]["train_samples"] = train;
  c["protocol"]["test_samples"] = test;
  c["protocol"]["washout"] = 30;
  c["protocol"]["warmup"] = 30;
  c["readout"]["cv"]["lambda_count"] = 4;
  return c;
}

TEST(LocalisationReduced, E4IsDeterministicOverThreadsAndLearnsThePoseOneStepAhead) {
  Json c = reduced("localisation_e4", 900, 400, 30);
  Json a = run(c, 1);
  Json b = run(c, 2);
  EXPECT_EQ(a["per_run"], b["per_run"]);
  EXPECT_EQ(a["arrays"], b["arrays"]);
  const Json& m = a["metrics"];
  EXPECT_TRUE(std::isfinite(m["nmse"]["mean"].get<double>()));
  EXPECT_EQ(a["per_run"].size(), 3u);
  EXPECT_EQ(a["arrays"]["true"]["x"].size(), a["arrays"]["predicted"]["x"].size());
  // Teacher-forced (one step ahead) the readout localises the robot well: the pipeline (data,
  // normalisation, feedback, readout) is right. The free run is much harder on our simulator
  // (see docs/experiments-localisation.md), so no free-run threshold is asserted here.
  const Json& t = m["one_step"];
  EXPECT_LT(t["nmse_per_output"]["x_norm"]["mean"].get<double>(), 0.05);
  EXPECT_LT(t["nmse_per_output"]["y_norm"]["mean"].get<double>(), 0.05);
  EXPECT_LT(t["position_error"]["mean"].get<double>(), m["free_run"]["position_error"]["mean"].get<double>());
}

// A plain loop over the test rows of one reservoir with its trained readout (dense, double): from
// the zero state at the first test row, teacher-forced for `warmup` steps, then the pose fed back
// is y_d (one_step) or the readout's own; gives the predictions of the scored rows, row-major.
std::vector<double> naive_test(const esn::Reservoir& r, const esn::Readout& ro, const Data& d, int warmup, bool one_step) {
  const int n = r.size(), ni = sim::kSensors, m = d.outputs;
  const Eigen::MatrixXd wres = Eigen::MatrixXd(r.w_res);
  const double a = r.params.leak_rate;
  Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
  Eigen::VectorXd y = Eigen::Map<const Eigen::VectorXd>(d.y.data() + static_cast<std::size_t>(d.test_begin) * m, m);
  std::vector<double> out;
  for (int t = d.test_begin; t < d.test_end - 1; ++t) {
    const Eigen::VectorXd u = Eigen::Map<const Eigen::VectorXd>(d.u.data() + static_cast<std::size_t>(t) * ni, ni);
    x = (1 - a) * x + a * (wres * x + r.w_in * u + r.w_fb * y + r.bias).array().tanh().matrix();
    Eigen::VectorXd z(ro.w_out.cols());
    z << x, u, y, 1.0;
    const Eigen::VectorXd yh = ro.w_out * z;
    if (t >= d.test_begin + warmup) out.insert(out.end(), yh.data(), yh.data() + m);
    const Eigen::VectorXd yd = Eigen::Map<const Eigen::VectorXd>(d.y.data() + static_cast<std::size_t>(t + 1) * m, m);
    y = one_step || t + 1 <= d.test_begin + warmup ? yd : yh;
  }
  return out;
}

// Both test modes come from the same trained readouts: each run's one-step and free-run pose NMSE
// equal a plain loop's over the kind's own data, reservoirs and readouts (rebuilt here through the
// public steps: prepare_data, build_reservoirs, esn::train); the headline follows test_mode.
TEST(LocalisationReduced, BothModesEqualAPlainLoopOverTheSameReadouts) {
  Json c = reduced("localisation_e4", 400, 150, 30);
  c["runs"] = 2;
  c["protocol"]["warmup"] = 20;
  c["readout"]["precision"] = "double";
  const Json res = run(c, 2);
  const Experiment e = Experiment::parse(c);
  const Config& cfg = e.typed<Config>();
  ExecutionContext ctx(2);
  const Data d = prepare_data(cfg, ctx);
  const std::vector<esn::Reservoir> rs = build_reservoirs(reservoir_params(cfg, d.outputs), cfg.runs, cfg.seed, ctx);
  const std::vector<esn::TrainedReadout> tr =
      esn::train(ctx, pointers(rs), training_runs(cfg, d, d.y.data(), d.outputs), esn::TrainOptions(cfg.readout));
  const int rows = d.test_end - 1 - d.test_begin - 20;
  ASSERT_EQ(res["metrics"]["scored_steps"].get<int>(), rows);
  const double* desired = d.y.data() + static_cast<std::size_t>(d.test_begin + 21) * d.outputs;
  double one_mean = 0, free_mean = 0;
  for (int k = 0; k < cfg.runs; ++k) {
    const Json& pr = res["per_run"][k];
    const std::vector<double> os = naive_test(rs[k], tr[k].readout, d, 20, true);
    const std::vector<double> fr = naive_test(rs[k], tr[k].readout, d, 20, false);
    const PoseErrors eo = pose_errors(d, os.data(), desired, rows, d.outputs);
    const PoseErrors ef = pose_errors(d, fr.data(), desired, rows, d.outputs);
    EXPECT_NEAR(pr["one_step"]["nmse"].get<double>(), eo.nmse, 1e-9 * eo.nmse) << k;
    EXPECT_NEAR(pr["one_step"]["position_error"].get<double>(), eo.position_error, 1e-9 * eo.position_error) << k;
    EXPECT_NEAR(pr["free_run"]["nmse"].get<double>(), ef.nmse, 1e-7 * ef.nmse) << k;
    EXPECT_NEAR(pr["nmse"].get<double>(), ef.nmse, 1e-7 * ef.nmse) << k;  // the headline: free run
    EXPECT_GT(ef.nmse, 2 * eo.nmse) << k;  // the two modes really differ here
    one_mean += eo.nmse / cfg.runs;
    free_mean += ef.nmse / cfg.runs;
  }
  const Json& m = res["metrics"];
  EXPECT_NEAR(m["one_step"]["nmse"]["mean"].get<double>(), one_mean, 1e-9 * one_mean);
  EXPECT_NEAR(m["free_run"]["nmse"]["mean"].get<double>(), free_mean, 1e-7 * free_mean);
  EXPECT_EQ(m["nmse"], m["free_run"]["nmse"]);
  EXPECT_EQ(m["test_mode"], "free");
  for (const char* mode : {"one_step", "free_run"})
    for (const char* key : {"nmse_per_output", "position_error", "heading_error_deg"})
      EXPECT_TRUE(m[mode].contains(key)) << mode << " " << key;
  // the one-step headline: the same two modes, only the headline and figures change
  c["protocol"]["test_mode"] = "teacher_forced";
  const Json t = run(c, 2);
  EXPECT_EQ(t["metrics"]["one_step"], m["one_step"]);
  EXPECT_EQ(t["metrics"]["free_run"], m["free_run"]);
  EXPECT_EQ(t["metrics"]["nmse"], m["one_step"]["nmse"]);
  EXPECT_EQ(t["metrics"]["test_mode"], "teacher_forced");
  // the report shows both modes side by side and says how the free run starts
  const std::string md = find_kind("localisation").report_markdown(res);
  EXPECT_NE(md.find("| one step (teacher-forced) | free run | paper (free run) |"), std::string::npos) << md;
  EXPECT_NE(md.find("from the zero state at the first test row"), std::string::npos) << md;
  EXPECT_NE(md.find("20 teacher-forced warm-up steps"), std::string::npos) << md;
  EXPECT_NE(md.find("with the desired pose of test row 20 and"), std::string::npos) << md;
}

TEST(LocalisationReduced, HeadingNoneHasTwoOutputsAndFeedbackNoiseOnlyChangesTraining) {
  Json c = reduced("localisation_e4", 400, 150, 30);
  c["runs"] = 2;
  c["protocol"]["heading"] = "none";
  c["protocol"]["test_mode"] = "teacher_forced";
  Json a = run(c, 2);
  const Json& m = a["metrics"];
  EXPECT_EQ(m["outputs"], Json({"x_norm", "y_norm"}));
  EXPECT_FALSE(m.contains("heading_error_deg"));
  EXPECT_EQ(m["nmse_per_output"].size(), 2u);
  EXPECT_LT(m["nmse_per_output"]["x_norm"]["mean"].get<double>(), 0.05);
  // teacher-forcing noise of std 0.1 on the training targets: the training (one-step) error on
  // the noisy targets is at least the noise variance over the target variance, so it rises;
  // the desired test outputs stay the clean ones
  c["protocol"]["feedback_noise"] = 0.1;
  Json b = run(c, 2);
  EXPECT_GT(b["metrics"]["train_nmse"]["mean"].get<double>(), 5 * m["train_nmse"]["mean"].get<double>());
  EXPECT_EQ(a["arrays"]["desired_outputs"], b["arrays"]["desired_outputs"]);
}

// free-run training rounds (beyond the paper) on a reduced E4: deterministic over threads, and the free
// run clearly better than with the paper's teacher-forced readout (1.5 -> 0.16 at full size)
TEST(LocalisationReduced, FreeRunTrainingRoundsImproveTheFreeRun) {
  Json c = reduced("localisation_e4", 900, 300, 30);
  c["readout"]["cv"] = nullptr;  // a fixed λ
  c["readout"]["ridge"] = Json{{"lambda", 0.1}};
  Json tf = run(c, 2);
  c["readout"]["free_run_training"] = Json{{"rounds", 6}, {"anchor_every", 50}, {"horizon", 100}};
  Json cl = run(c, 2);
  EXPECT_EQ(cl["per_run"], run(c, 1)["per_run"]);
  const double e_tf = tf["metrics"]["position_error"]["mean"].get<double>();
  const double e_cl = cl["metrics"]["position_error"]["mean"].get<double>();
  EXPECT_LT(e_cl, 0.7 * e_tf) << e_tf << " -> " << e_cl;
}

TEST(LocalisationReduced, TestContinuesFromTheTrainingState) {
  Json c = reduced("localisation_e4", 600, 200, 30);
  c["runs"] = 2;
  c["protocol"]["warmup"] = 0;
  c["protocol"]["test_mode"] = "teacher_forced";
  Json zero = run(c, 2);
  c["protocol"]["test_start"] = "training_state";
  Json cont = run(c, 2);
  EXPECT_EQ(cont["per_run"], run(c, 1)["per_run"]);
  // from the zero state the first row predicted is test row 1; continuing, every test row is scored
  EXPECT_EQ(zero["metrics"]["scored_steps"].get<int>(), 199);
  EXPECT_EQ(cont["metrics"]["scored_steps"].get<int>(), 200);
  EXPECT_EQ(cont["arrays"]["test_step"][0].get<double>(), 0.0);
  EXPECT_EQ(zero["arrays"]["test_step"][0].get<double>(), 1.0);
  // the state is carried over: without a warm-up the first one-step predictions are good when the
  // test continues from the training state, and poor from the zero state
  auto early_error = [](const Json& r) {
    const Json& a = r["arrays"];
    double e = 0;
    for (int i = 0; i < 3; ++i)
      e += std::abs(a["predicted_outputs"]["y_norm"][i].get<double>() - a["desired_outputs"]["y_norm"][i].get<double>());
    return e / 3;
  };
  EXPECT_LT(early_error(cont), 0.05);
  EXPECT_LT(early_error(cont), 0.5 * early_error(zero));
}

}  // namespace
}  // namespace rcnav::exp::loc
