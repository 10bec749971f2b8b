// Faulty sensors, Fig. 7 (kind "faulty_sensors"): position detection in E5 when k randomly chosen
// distance sensors read 0 in the test set, Setup 2 (the localisation reservoir) versus Setup 4
// (the same reservoir also predicts the 17 sensors; its predictions replace the broken ones).
//
// Per run r (one reservoir R_r): Setup 2 is trained as in the localisation kind; Setup 4 trains
// the same reservoir on the targets [pose ; sensors] (its 17 extra feedback columns are zero, so
// the teacher-forced states are those of Setup 2). Both readouts are rewritten for the
// substituted reservoir R'_r (faulty_sensors.h) and all (k, setup) test runs of a reservoir go
// through the engine's mixed mode in one batched call: working sensors teacher-forced to their
// readings, broken ones taken from the readout (0 for Setup 2, the prediction for Setup 4).
// Broken sets: data::choose_broken_sensors(k, run_seed(seed, kPurposeBroken, r), k), the same set
// for both setups (a paired comparison). Every (k, setup) is tested in both modes from the same
// readouts: free run (pose fed back from the readout) and one step (pose teacher-forced). The
// paper's finding it checks: faulty_sensors_findings.cc.
#include <algorithm>
#include <cmath>

#include "rcnav/core/error.h"
#include "rcnav/esn/metrics.h"
#include "rcnav/esn/run.h"
#include "rcnav/exp/faulty_sensors.h"
#include "rcnav/exp/localisation.h"
#include "rcnav/exp/plot.h"
#include "rcnav/exp/report.h"
#include "rcnav/exp/stage.h"

namespace rcnav::exp::loc {

// ---- the substituted test model (faulty_sensors.h) ------------------------------------------

esn::Reservoir substituted_reservoir(const esn::Reservoir& r) {
  RCNAV_ASSERT(r.params.feedback && r.params.inputs == sim::kSensors);
  const int n = r.size(), p = r.params.outputs;
  esn::Reservoir s;
  s.params = r.params;
  s.params.inputs = 0;
  s.params.outputs = p + sim::kSensors;
  s.params.feedback = true;
  s.w_res = r.w_res;
  s.w_in = Eigen::MatrixXd(n, 0);
  s.w_fb.resize(n, p + sim::kSensors);
  s.w_fb.leftCols(p) = r.w_fb;
  s.w_fb.rightCols(sim::kSensors) = r.w_in;
  s.bias = r.bias;
  s.unscaled_radius = r.unscaled_radius;
  return s;
}

esn::Readout substituted_readout(const esn::Readout& trained, int n, int pose_outputs, int trained_outputs) {
  const esn::FeatureSpec& f = trained.features;
  const int ns = sim::kSensors, mp = pose_outputs, mt = trained_outputs, m = mp + ns;
  RCNAV_ASSERT(trained.w_out.rows() == mt && trained.w_out.cols() == f.count(n, ns, mt));
  // trained column offsets
  const int t_state = 0, t_in = f.state ? n : 0, t_out = t_in + (f.input ? ns : 0), t_bias = t_out + (f.output ? mt : 0);
  esn::Readout s;
  s.features = esn::FeatureSpec{f.state, false, true, f.bias};
  s.lambda = trained.lambda;
  s.bias_penalised = trained.bias_penalised;
  const int c_out = f.state ? n : 0, c_bias = c_out + m;
  s.w_out = Eigen::MatrixXd::Zero(m, s.features.count(n, 0, m));
  for (int o = 0; o < std::min(mt, m); ++o) {
    if (f.state)
      for (int j = 0; j < n; ++j) s.w_out(o, j) = trained.w_out(o, t_state + j);
    if (f.output)
      for (int q = 0; q < mp; ++q) s.w_out(o, c_out + q) = trained.w_out(o, t_out + q);
    for (int j = 0; j < ns; ++j) {
      double w = 0;
      if (f.input) w += trained.w_out(o, t_in + j);
      if (f.output && mt > mp) w += trained.w_out(o, t_out + mp + j);  // duplicate feature y_d = u
      s.w_out(o, c_out + mp + j) = w;
    }
    if (f.bias) s.w_out(o, c_bias) = trained.w_out(o, t_bias);
  }
  return s;
}

namespace {

// The buffers of one masked run, allocated before any run spec points into them.
struct MaskBuffers {
  std::vector<std::uint8_t> forced_warm, forced_free;  // per channel [pose ; sensors]: teacher-forced
  std::vector<double> y0_warm, y0_free, x_warm, yhat_warm;
};

// Takes one masked run of a reservoir of n units; gives its buffers: pose and working sensors
// forced in the warm-up, working sensors only afterwards (and the pose too in a one-step run),
// y(t_begin) with the broken sensors at 0 (nothing is known of a broken sensor at the start).
MaskBuffers mask_buffers(const MaskedRun& run, int n, const double* yd, int t_begin, int mp) {
  const int ns = sim::kSensors, m = mp + ns;
  std::vector<std::uint8_t> broken(ns, 0);
  for (int s : run.broken) broken[s] = 1;
  MaskBuffers B;
  B.forced_warm.assign(m, 1);
  B.forced_free.assign(m, 0);
  for (int o = 0; o < mp; ++o) B.forced_free[o] = run.one_step ? 1 : 0;
  B.y0_warm.assign(yd + static_cast<std::size_t>(t_begin) * m, yd + static_cast<std::size_t>(t_begin + 1) * m);
  for (int s = 0; s < ns; ++s) {
    B.forced_warm[mp + s] = broken[s] ? 0 : 1;
    B.forced_free[mp + s] = broken[s] ? 0 : 1;
    if (broken[s]) B.y0_warm[mp + s] = 0.0;
  }
  B.x_warm.assign(n, 0.0);
  B.yhat_warm.assign(m, 0.0);
  return B;
}

// Takes a masked run; gives its mixed-mode spec over [t_begin, t_end) of yd with the given forced
// channels and y(t_begin).
esn::RunSpec mixed_spec(const MaskedRun& run, const double* yd, int length, int t_begin, int t_end,
                        const std::uint8_t* forced, const double* y0) {
  esn::RunSpec s;
  s.seq = esn::SequenceView{nullptr, yd, length};
  s.run_id = run.run_id;
  s.t_begin = t_begin;
  s.t_end = t_end;
  s.mode = esn::RunMode::kMixed;
  s.forced = forced;
  s.y0 = y0;
  s.readout = run.readout;
  s.emit_features = false;
  return s;
}

// Takes a masked run and its buffers; gives the spec of its warm-up (t_begin .. t_free), which
// leaves the final state and prediction in the buffers.
esn::RunSpec warmup_spec(const MaskedRun& run, MaskBuffers& B, const double* yd, int length, int t_begin,
                         int t_free) {
  esn::RunSpec s = mixed_spec(run, yd, length, t_begin, t_free, B.forced_warm.data(), B.y0_warm.data());
  s.final_state = B.x_warm.data();
  s.final_output = B.yhat_warm.data();
  return s;
}

// Takes a masked run and its buffers after the warm-up (warm: there was one); gives the spec of its
// scored run (t_free .. t_end, predictions into run.predictions): the pose free (teacher-forced in
// a one-step run) from y_d(t_free), as after a teacher-forced warm-up, a broken sensor from the
// warm-up's last prediction.
esn::RunSpec scored_spec(MaskedRun& run, MaskBuffers& B, const double* yd, int length, int t_free, int t_end,
                         int mp, bool warm) {
  const int m = mp + sim::kSensors;
  B.y0_free.assign(yd + static_cast<std::size_t>(t_free) * m, yd + static_cast<std::size_t>(t_free + 1) * m);
  for (int s = 0; s < sim::kSensors; ++s)
    if (!B.forced_free[mp + s]) B.y0_free[mp + s] = warm ? B.yhat_warm[mp + s] : 0.0;
  esn::RunSpec s = mixed_spec(run, yd, length, t_free, t_end, B.forced_free.data(), B.y0_free.data());
  s.x0 = warm ? B.x_warm.data() : nullptr;
  s.predictions = run.predictions.data();
  return s;
}

}  // namespace

void run_masked(ExecutionContext& ctx, const std::vector<const esn::Reservoir*>& substituted,
                std::vector<std::vector<MaskedRun>>& runs, const double* yd, int length, int t_begin, int t_end,
                int warmup, int mp, esn::Precision precision, const std::atomic<bool>* cancel) {
  const int m = mp + sim::kSensors;
  const int nk = static_cast<int>(substituted.size());
  RCNAV_ASSERT(static_cast<int>(runs.size()) == nk);
  const int t_free = t_begin + warmup;
  std::vector<std::vector<MaskBuffers>> buf(nk);
  for (int k = 0; k < nk; ++k) {
    for (MaskedRun& run : runs[k]) {
      buf[k].push_back(mask_buffers(run, substituted[k]->size(), yd, t_begin, mp));
      run.predictions.assign(static_cast<std::size_t>(t_end - t_free) * m, 0.0);
    }
  }
  esn::RunOptions ro;
  ro.precision = precision;
  ro.cancel = cancel;
  // one batched runner call over every reservoir's masked runs, spec(k, b) each
  auto run_all = [&](auto spec) {
    std::vector<esn::ReservoirRuns> batch(nk);
    for (int k = 0; k < nk; ++k) {
      batch[k].reservoir = substituted[k];
      for (std::size_t b = 0; b < runs[k].size(); ++b) batch[k].runs.push_back(spec(k, b));
    }
    esn::run_batch(batch, ro, ctx);
  };
  // 1. warm-up: pose and working sensors teacher-forced, broken sensors from the readout
  if (warmup > 0)
    run_all([&](int k, std::size_t b) { return warmup_spec(runs[k][b], buf[k][b], yd, length, t_begin, t_free); });
  // 2. scored: pose free, working sensors forced, broken sensors from the readout
  run_all([&](int k, std::size_t b) {
    return scored_spec(runs[k][b], buf[k][b], yd, length, t_free, t_end, mp, warmup > 0);
  });
}

double broken_sensor_nmse(const double* predicted, const double* desired, int rows, int stride, int mp,
                          const std::vector<int>& broken) {
  if (broken.empty()) return std::nan("");
  double acc = 0;
  for (int s : broken) {
    double mean = 0, var = 0, mse = 0;
    for (int t = 0; t < rows; ++t) mean += desired[static_cast<std::size_t>(t) * stride + mp + s];
    mean /= rows;
    for (int t = 0; t < rows; ++t) {
      const double dv = desired[static_cast<std::size_t>(t) * stride + mp + s];
      const double pv = predicted[static_cast<std::size_t>(t) * stride + mp + s];
      var += (dv - mean) * (dv - mean);
      mse += (pv - dv) * (pv - dv);
    }
    acc += esn::nmse_of(mse / rows, var / rows);
  }
  return acc / static_cast<double>(broken.size());
}

namespace {

// The faulty_sensors kind's typed config: the localisation blocks and "broken".
struct FaultyConfig {
  Config base;
  std::vector<int> k;  // numbers of broken sensors tested

  static FaultyConfig parse(JsonReader& r, const Experiment& common);
  Json to_json() const;
  Cost cost(const Experiment& e) const;
  bool operator==(const FaultyConfig&) const = default;
};

FaultyConfig FaultyConfig::parse(JsonReader& r, const Experiment& common) {
  FaultyConfig c;
  c.base = Config::parse(r, common);
  if (c.base.protocol.continue_from_training)
    throw Error("protocol.test_start", "kind faulty_sensors tests from the zero state only (\"zero\")");
  if (const Json* b = r.find("broken")) {
    JsonReader br(*b, "broken");
    c.k = br.required<std::vector<int>>("k");
    br.finish();
    if (c.k.empty()) throw Error("broken.k", "give at least one number of broken sensors");
    for (std::size_t i = 0; i < c.k.size(); ++i) {
      if (c.k[i] < 0 || c.k[i] > sim::kSensors) throw Error(index_field("broken.k", i), "must be in [0, 17]");
      if (i > 0 && c.k[i] <= c.k[i - 1]) throw Error(index_field("broken.k", i), "must be increasing");
    }
  } else {
    for (int k = 0; k <= sim::kSensors; ++k) c.k.push_back(k);
  }
  return c;
}

Json FaultyConfig::to_json() const {
  Json j = base.to_json();
  j["broken"] = {{"k", k}};
  return j;
}

Cost FaultyConfig::cost(const Experiment& e) const {
  // Setup 2 as the localisation kind (its test aside), then Setup 4 (pose and sensors), then
  // every (k, setup) test run of every reservoir
  Cost c = base.cost(e);
  const int pose = base.protocol.heading == HeadingEncoding::kSinCos ? 4 : base.protocol.heading == HeadingEncoding::kNone ? 2 : 3;
  const int segments = base.readout.cv.lambdas.empty() ? 1 : base.readout.cv.folds;
  // the test: 2 setups x 2 modes (free run, one step) per k
  c.then(reservoir_cost(reservoir_params(base, pose + sim::kSensors), e.runs, cost_workers(e), base.readout,
                        base.protocol.train_samples, segments,
                        4.0 * static_cast<double>(k.size()) * base.protocol.test_samples, "broken.k"));
  return c;
}

// R with 17 extra, zero feedback columns: outputs [pose ; sensors]
esn::Reservoir with_sensor_outputs(const esn::Reservoir& r) {
  esn::Reservoir s = r;
  const int p = r.params.outputs;
  s.params.outputs = p + sim::kSensors;
  s.w_fb = Eigen::MatrixXd::Zero(r.size(), p + sim::kSensors);
  s.w_fb.leftCols(p) = r.w_fb;
  return s;
}

// ---- the stages of run_faulty, in its order: data → reservoirs → train Setups 2 and 4 → the
// ---- masked test runs → errors → the curve

// Takes the prepared data; gives the [pose ; sensors] targets (T x (P + 17) row-major): Setup 4's
// training targets and every test run's desired outputs.
std::vector<double> pose_and_sensors(const Data& data) {
  const int mp = data.outputs, ns = sim::kSensors, m = mp + ns;
  std::vector<double> y4(static_cast<std::size_t>(data.rows) * m);
  for (int t = 0; t < data.rows; ++t) {
    for (int o = 0; o < mp; ++o) y4[static_cast<std::size_t>(t) * m + o] = data.y[static_cast<std::size_t>(t) * mp + o];
    for (int s = 0; s < ns; ++s) y4[static_cast<std::size_t>(t) * m + mp + s] = data.u[static_cast<std::size_t>(t) * ns + s];
  }
  return y4;
}

// The trained readouts of both setups, one per reservoir.
struct SetupReadouts {
  std::vector<esn::TrainedReadout> t2, t4;
};

// Takes the Setup 2 reservoirs; gives both setups' readouts (Setup 4: the same reservoirs with 17
// more outputs, the sensors, whose feedback columns are zero).
SetupReadouts train_setups(const Config& cfg, const Data& data, const std::vector<double>& y4,
                           const std::vector<esn::Reservoir>& r2, const RunContext& rc) {
  const int mp = data.outputs, m = mp + sim::kSensors;
  std::vector<esn::Reservoir> r4(r2.size());
  for (std::size_t k = 0; k < r2.size(); ++k) r4[k] = with_sensor_outputs(r2[k]);
  esn::TrainOptions topt = cfg.readout;
  topt.cancel = rc.cancel;
  SetupReadouts t;
  t.t2 = esn::train(*rc.ctx, pointers(r2), training_runs(cfg, data, data.y.data(), mp), topt);
  rc.report("train setup 4", 0.4);
  t.t4 = esn::train(*rc.ctx, pointers(r4), training_runs(cfg, data, y4.data(), m), topt);
  return t;
}

// Index of the masked test run of broken.k[i], mode (0 free run, 1 one step) and setup (0: Setup 2,
// 1: Setup 4) among a reservoir's runs.
constexpr int masked_index(int i, int one_step, int setup) { return 4 * i + 2 * one_step + setup; }

// Takes the Setup 2 reservoirs (freed once substituted) and both readouts; gives, per reservoir, the
// masked test runs of every k (masked_index): free run and one step, Setup 2 and Setup 4, all on
// the same broken set, predictions filled. Both modes come from the same readouts.
std::vector<std::vector<MaskedRun>> test_setups(const FaultyConfig& fc, const Data& data, const std::vector<double>& y4,
                                                std::vector<esn::Reservoir> r2, const SetupReadouts& t,
                                                const RunContext& rc) {
  const Config& cfg = fc.base;
  const int mp = data.outputs, m = mp + sim::kSensors, nk = static_cast<int>(fc.k.size()), nres = cfg.runs;
  std::vector<esn::Reservoir> sub(nres);
  std::vector<esn::Readout> ro2(nres), ro4(nres);
  std::vector<std::vector<MaskedRun>> runs(nres);
  for (int r = 0; r < nres; ++r) {
    sub[r] = substituted_reservoir(r2[r]);
    ro2[r] = substituted_readout(t.t2[r].readout, r2[r].size(), mp, mp);
    ro4[r] = substituted_readout(t.t4[r].readout, r2[r].size(), mp, m);
    const std::uint64_t bseed = run_seed(cfg.seed, kPurposeBroken, static_cast<std::uint64_t>(r));
    for (int i = 0; i < nk; ++i) {
      std::vector<int> broken = data::choose_broken_sensors(fc.k[i], bseed, static_cast<std::uint64_t>(fc.k[i]));
      for (int one_step = 0; one_step < 2; ++one_step)
        for (int setup = 0; setup < 2; ++setup) {
          MaskedRun mr;
          mr.readout = setup == 0 ? &ro2[r] : &ro4[r];
          mr.broken = broken;
          mr.run_id = 1000;
          mr.one_step = one_step == 1;
          runs[r].push_back(std::move(mr));
        }
    }
  }
  r2.clear();
  run_masked(*rc.ctx, pointers(sub), runs, y4.data(), data.rows, data.test_begin, data.test_end - 1,
             cfg.protocol.warmup, mp, cfg.readout.precision, rc.cancel);
  for (auto& rs : runs)
    for (MaskedRun& mr : rs) mr.readout = nullptr;  // the substituted readouts end here
  return runs;
}

// The errors of one test mode per k (index into broken.k) and run: the pose NMSE of both setups
// (the paper's localisation NMSE) and Setup 4's NMSE on the broken sensors it replaces (k > 0).
struct ModeErrors {
  std::vector<std::vector<double>> e2, e4, sens;
};

// Both modes' errors (index 0 free run, 1 one step, as masked_index).
struct FaultyErrors {
  ModeErrors mode[2];
  int scored = 0;  // scored test steps
};

// Takes the masked test runs; gives the errors, and appends each run's per_run entry.
FaultyErrors faulty_errors(const FaultyConfig& fc, const Data& data, const std::vector<double>& y4,
                           const std::vector<std::vector<MaskedRun>>& runs, const SetupReadouts& t, Json* per_run) {
  const int mp = data.outputs, m = mp + sim::kSensors, nk = static_cast<int>(fc.k.size());
  const int t_begin = data.test_begin + fc.base.protocol.warmup;
  FaultyErrors e;
  e.scored = data.test_end - 1 - t_begin;
  for (ModeErrors& me : e.mode) me.e2 = me.e4 = me.sens = std::vector<std::vector<double>>(nk);
  const double* desired = y4.data() + static_cast<std::size_t>(t_begin + 1) * m;
  for (int r = 0; r < static_cast<int>(runs.size()); ++r) {
    Json pr = Json::object();
    pr["run"] = r;
    pr["lambda_setup2"] = t.t2[r].readout.lambda;
    pr["lambda_setup4"] = t.t4[r].readout.lambda;
    Json n[2][2] = {{Json::array(), Json::array()}, {Json::array(), Json::array()}}, bl = Json::array();
    for (int i = 0; i < nk; ++i) {
      for (int mode = 0; mode < 2; ++mode) {
        const MaskedRun& a = runs[r][masked_index(i, mode, 0)];
        const MaskedRun& b = runs[r][masked_index(i, mode, 1)];
        const double ea = pose_errors(data, a.predictions.data(), desired, e.scored, m).nmse;
        const double eb = pose_errors(data, b.predictions.data(), desired, e.scored, m).nmse;
        e.mode[mode].e2[i].push_back(ea);
        e.mode[mode].e4[i].push_back(eb);
        n[mode][0].push_back(ea);
        n[mode][1].push_back(eb);
        if (!b.broken.empty())
          e.mode[mode].sens[i].push_back(broken_sensor_nmse(b.predictions.data(), desired, e.scored, m, mp, b.broken));
      }
      bl.push_back(runs[r][masked_index(i, 0, 0)].broken);
    }
    pr["nmse_setup2"] = n[0][0];
    pr["nmse_setup4"] = n[0][1];
    pr["nmse_setup2_one_step"] = n[1][0];
    pr["nmse_setup4_one_step"] = n[1][1];
    pr["broken"] = bl;
    per_run->push_back(pr);
  }
  return e;
}

// Takes the errors; gives the result's metrics (the curve over k in both modes — "setup2",
// "setup4" free run, "*_one_step" one step — and the λs) and arrays (the curves).
void faulty_summary(const FaultyConfig& fc, const Data& data, const SetupReadouts& t, const FaultyErrors& e,
                    KindOutput* out) {
  Json curve = Json::array();
  std::vector<double> ks;
  std::vector<double> mean[2][2], sd[2][2];  // [mode][setup]
  const char* suffix[2] = {"", "_one_step"};
  for (std::size_t i = 0; i < fc.k.size(); ++i) {
    Json c = Json::object();
    c["k"] = fc.k[i];
    for (int mode = 0; mode < 2; ++mode) {
      const ModeErrors& me = e.mode[mode];
      const std::string sfx = suffix[mode];
      c["setup2" + sfx] = summary(me.e2[i]);
      c["setup4" + sfx] = summary(me.e4[i]);
      if (!me.sens[i].empty()) c["setup4_broken_sensor_nmse" + sfx] = summary(me.sens[i]);
      for (int setup = 0; setup < 2; ++setup) {
        const Json& sm = c[(setup == 0 ? "setup2" : "setup4") + sfx];
        mean[mode][setup].push_back(sm["mean"].get<double>());
        sd[mode][setup].push_back(sm["std"].get<double>());
      }
    }
    curve.push_back(c);
    ks.push_back(fc.k[i]);
  }
  out->metrics["curve"] = curve;
  out->metrics["outputs"] = data.output_names;
  out->metrics["scored_steps"] = e.scored;
  std::vector<double> l2, l4;
  for (std::size_t r = 0; r < t.t2.size(); ++r) l2.push_back(t.t2[r].readout.lambda), l4.push_back(t.t4[r].readout.lambda);
  out->metrics["lambda_setup2"] = summary(l2);
  out->metrics["lambda_setup4"] = summary(l4);
  out->arrays["k"] = compact(ks);
  for (int mode = 0; mode < 2; ++mode)
    for (int setup = 0; setup < 2; ++setup) {
      const std::string name = std::string(setup == 0 ? "setup2" : "setup4") + suffix[mode];
      out->arrays[name + "_mean"] = compact(mean[mode][setup]);
      out->arrays[name + "_std"] = compact(sd[mode][setup]);
    }
}

KindOutput run_faulty(const Experiment&, const FaultyConfig& fc, const RunContext& rc) {
  const Config& cfg = fc.base;
  ExecutionContext& ctx = *rc.ctx;
  KindOutput out;

  const Data data = run_stage(rc, out, "simulate", 0.0, "data_s", [&] { return prepare_data(cfg, ctx); });
  const std::vector<double> y4 = pose_and_sensors(data);
  std::vector<esn::Reservoir> r2 = run_stage(rc, out, "reservoirs", 0.1, "reservoirs_s", [&] {
    return build_reservoirs(reservoir_params(cfg, data.outputs), cfg.runs, cfg.seed, ctx);
  });
  const SetupReadouts trained =
      run_stage(rc, out, "train setup 2", 0.2, "train_s", [&] { return train_setups(cfg, data, y4, r2, rc); });
  const std::vector<std::vector<MaskedRun>> runs = run_stage(rc, out, "test", 0.6, "test_s", [&] {
    return test_setups(fc, data, y4, std::move(r2), trained, rc);
  });
  const FaultyErrors errors = faulty_errors(fc, data, y4, runs, trained, &out.per_run);
  faulty_summary(fc, data, trained, errors, &out);
  return out;
}

std::string markdown(const Json& res) {
  const Json& m = res.at("metrics");
  const std::string name = res.at("name").get<std::string>();
  const Json& cfg = res.at("config");
  const Json& paper = res.at("paper");
  const int warmup = cfg.value("protocol", Json::object()).value("warmup", 50);
  std::string md = "### Faulty sensors, Fig. 7, " + cfg.at("environment").get<std::string>() + " (`" + name + "`)\n\n";
  md += "Test NMSE of the pose with k distance sensors reading 0, one step (teacher-forced: the desired pose fed "
        "back) and free run (the readout's own pose fed back), mean ± std over " +
        std::to_string(cfg.value("runs", 1)) +
        " runs (a new reservoir and a new random set of broken sensors each; both modes from the same readouts).\n\n";
  auto cell = [](const Json& c, const std::string& key) {
    return c.contains(key) ? fmt_mean_std(c[key]) : std::string("–");
  };
  md += "| k | Setup 2, one step | Setup 2, free run | Setup 4, one step | Setup 4, free run | Setup 4: NMSE of its "
        "predictions of the broken sensors, one step / free run |\n|---|---|---|---|---|---|\n";
  for (const Json& c : m.at("curve")) {
    md += "| " + std::to_string(c.at("k").get<int>()) + " | " + cell(c, "setup2_one_step") + " | " + cell(c, "setup2") +
          " | " + cell(c, "setup4_one_step") + " | " + cell(c, "setup4") + " | " +
          cell(c, "setup4_broken_sensor_nmse_one_step") + " / " + cell(c, "setup4_broken_sensor_nmse") + " |\n";
  }
  md += "\n";
  if (paper.contains("finding")) md += "Paper (Fig. 7, no numbers in the text): " + paper["finding"].get<std::string>() + "\n\n";
  md += "Setup 4 here is the Setup 2 reservoir with 17 extra trained outputs (the sensors at the next step); at test "
        "time a broken sensor's input is replaced by the readout's own prediction of it (engine mixed mode: working "
        "sensors teacher-forced, broken ones free), both setups share the reservoir, the data and the broken sets. "
        "How the test starts (both modes alike, the same " +
        std::to_string(m.value("scored_steps", 0)) + " scored rows): from the zero state at the first test row, " +
        std::to_string(warmup) +
        " warm-up steps with the pose and the working sensors teacher-forced and the broken sensors already broken "
        "(not scored); then the free run feeds back its own pose, its first step from the warm-up's last state with "
        "the desired pose of test row " +
        std::to_string(warmup) +
        ", while the one-step run keeps the desired pose; broken sensors take the readout's prediction (Setup 4) or "
        "0 (Setup 2) throughout.\n";
  return md;
}

std::map<std::string, std::string> figures(const Json& res) {
  std::map<std::string, std::string> f;
  const Json& a = res.at("arrays");
  if (!a.contains("k")) return f;
  auto vec = [&](const std::string& key) {
    std::vector<double> v;
    if (a.contains(key))
      for (const Json& x : a[key]) v.push_back(x.is_null() ? NAN : x.get<double>());
    return v;
  };
  // Setup 2 red, Setup 4 blue; free run solid, one step dashed
  std::vector<Series> s;
  for (int one_step = 0; one_step < 2; ++one_step)
    for (int setup = 0; setup < 2; ++setup) {
      const std::string key = std::string(setup == 0 ? "setup2" : "setup4") + (one_step ? "_one_step" : "");
      if (!a.contains(key + "_mean")) continue;
      Series c;
      c.label = std::string(setup == 0 ? "Setup 2 (broken sensors read 0)" : "Setup 4 (broken sensors predicted)") +
                (one_step ? ", one step" : ", free run");
      c.x = vec("k");
      c.y = vec(key + "_mean");
      c.err = vec(key + "_std");
      c.color = setup == 0 ? "#d62728" : "#1f77b4";
      c.dashed = one_step == 1;
      c.markers = true;
      s.push_back(c);
    }
  PlotOptions o;
  o.title = "Faulty sensors (Fig. 7): localisation NMSE vs broken sensors";
  o.xlabel = "number of broken distance sensors k";
  o.ylabel = "test NMSE (solid: free run, dashed: one step)";
  f["curves"] = svg_plot(s, o);
  // the same on a log scale: Setup 2's errors grow by orders of magnitude
  for (Series& c : s) {
    for (double& v : c.y) v = v > 0 ? std::log10(v) : NAN;
    c.err.clear();
  }
  o.title = "Faulty sensors (Fig. 7), log scale";
  o.ylabel = "log10 test NMSE (solid: free run, dashed: one step)";
  f["curves_log"] = svg_plot(s, o);
  return f;
}

}  // namespace

ExperimentKind faulty_sensors_kind() {
  return typed_kind<FaultyConfig>(
      "faulty_sensors", "Fig. 7: localisation with k broken distance sensors, Setup 2 vs Setup 4 (predicted sensors), one step "
      "and free run",
      run_faulty, markdown, figures);
}

}  // namespace rcnav::exp::loc
