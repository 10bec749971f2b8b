// Faulty sensors, Fig. 7 (kind "faulty_sensors"): position detection in E5 when k randomly chosen
// distance sensors read 0 in the test set, Setup 2 (the localisation reservoir) versus Setup 4
// (the same reservoir also predicts the 17 sensors; its predictions replace the broken ones).
//
// Per run r (one reservoir R_r): Setup 2 is trained as in the localisation kind; Setup 4 trains
// the same reservoir on the targets [pose ; sensors] (its 17 extra feedback columns are zero, so
// the teacher-forced states are those of Setup 2). Both readouts are rewritten for the
// substituted reservoir R'_r (localisation.h) and all (k, setup) test runs of a reservoir go
// through the engine's mixed mode in one batched call: working sensors teacher-forced to their
// readings, broken ones taken from the readout (0 for Setup 2, the prediction for Setup 4).
// Broken sets: sim::choose_broken_sensors(k, run_seed(seed, kPurposeBroken, r), k), the same set
// for both setups (a paired comparison).
#include <chrono>
#include <cmath>

#include "rcnav/core/error.h"
#include "rcnav/exp/localisation.h"
#include "rcnav/exp/plot.h"
#include "rcnav/exp/report.h"

namespace rcnav::exp::loc {
namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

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
  c.then(reservoir_cost(reservoir_params(base, pose + sim::kSensors), e.runs, cost_workers(e), base.readout,
                        base.protocol.train_samples, segments,
                        2.0 * static_cast<double>(k.size()) * base.protocol.test_samples, "broken.k"));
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

KindOutput run_faulty(const Experiment&, const FaultyConfig& fc, const RunContext& rc) {
  const Config& cfg = fc.base;
  ExecutionContext& ctx = *rc.ctx;
  KindOutput out;
  auto t0 = std::chrono::steady_clock::now();

  rc.report("simulate", 0.0);
  const Data data = prepare_data(cfg, ctx);
  const int mp = data.outputs, ns = sim::kSensors, m = mp + ns;
  // [pose ; sensors] targets: Setup 4's training targets and every test run's desired outputs
  std::vector<double> y4(static_cast<std::size_t>(data.rows) * m);
  for (int t = 0; t < data.rows; ++t) {
    for (int o = 0; o < mp; ++o) y4[static_cast<std::size_t>(t) * m + o] = data.y[static_cast<std::size_t>(t) * mp + o];
    for (int s = 0; s < ns; ++s) y4[static_cast<std::size_t>(t) * m + mp + s] = data.u[static_cast<std::size_t>(t) * ns + s];
  }
  out.timings["data_s"] = seconds_since(t0);
  rc.check_cancel();

  rc.report("reservoirs", 0.1);
  t0 = std::chrono::steady_clock::now();
  std::vector<esn::Reservoir> r2 = build_reservoirs(reservoir_params(cfg, mp), cfg.runs, cfg.seed, ctx);
  std::vector<esn::Reservoir> r4(r2.size());
  for (std::size_t k = 0; k < r2.size(); ++k) r4[k] = with_sensor_outputs(r2[k]);
  out.timings["reservoirs_s"] = seconds_since(t0);
  rc.check_cancel();

  rc.report("train setup 2", 0.2);
  t0 = std::chrono::steady_clock::now();
  esn::TrainOptions topt = cfg.readout;
  topt.cancel = rc.cancel;
  std::vector<esn::TrainedReadout> t2 = esn::train(ctx, pointers(r2), training_runs(cfg, data, data.y.data(), mp), topt);
  rc.report("train setup 4", 0.4);
  std::vector<esn::TrainedReadout> t4 = esn::train(ctx, pointers(r4), training_runs(cfg, data, y4.data(), m), topt);
  out.timings["train_s"] = seconds_since(t0);
  r4.clear();
  rc.check_cancel();

  rc.report("test", 0.6);
  t0 = std::chrono::steady_clock::now();
  const int nk = static_cast<int>(fc.k.size()), nres = cfg.runs;
  std::vector<esn::Reservoir> sub(nres);
  std::vector<esn::Readout> ro2(nres), ro4(nres);
  std::vector<std::vector<MaskedRun>> runs(nres);
  for (int r = 0; r < nres; ++r) {
    sub[r] = substituted_reservoir(r2[r]);
    ro2[r] = substituted_readout(t2[r].readout, r2[r].size(), mp, mp);
    ro4[r] = substituted_readout(t4[r].readout, r2[r].size(), mp, m);
    const std::uint64_t bseed = run_seed(cfg.seed, kPurposeBroken, static_cast<std::uint64_t>(r));
    for (int i = 0; i < nk; ++i) {
      std::vector<int> broken = sim::choose_broken_sensors(fc.k[i], bseed, static_cast<std::uint64_t>(fc.k[i]));
      for (int setup = 0; setup < 2; ++setup) {
        MaskedRun mr;
        mr.readout = setup == 0 ? &ro2[r] : &ro4[r];
        mr.broken = broken;
        mr.run_id = 1000;
        runs[r].push_back(std::move(mr));
      }
    }
  }
  r2.clear();
  const int t_begin = data.test_begin, t_end = data.test_end - 1, warm = cfg.protocol.warmup;
  run_masked(ctx, pointers(sub), runs, y4.data(), data.rows, t_begin, t_end, warm, mp, cfg.readout.precision,
             rc.cancel);
  out.timings["test_s"] = seconds_since(t0);

  // errors: pose outputs only (the paper's localisation NMSE), and Setup 4's error on the broken
  // sensors it replaces
  const int scored = t_end - (t_begin + warm);
  const double* desired = y4.data() + static_cast<std::size_t>(t_begin + warm + 1) * m;
  std::vector<std::vector<double>> e2(nk), e4(nk), sens(nk);
  for (int r = 0; r < nres; ++r) {
    Json pr = Json::object();
    pr["run"] = r;
    pr["lambda_setup2"] = t2[r].readout.lambda;
    pr["lambda_setup4"] = t4[r].readout.lambda;
    Json n2 = Json::array(), n4 = Json::array(), bl = Json::array();
    for (int i = 0; i < nk; ++i) {
      const MaskedRun& a = runs[r][2 * i];
      const MaskedRun& b = runs[r][2 * i + 1];
      PoseErrors ea = pose_errors(data, a.predictions.data(), desired, scored, m);
      PoseErrors eb = pose_errors(data, b.predictions.data(), desired, scored, m);
      e2[i].push_back(ea.nmse);
      e4[i].push_back(eb.nmse);
      n2.push_back(ea.nmse);
      n4.push_back(eb.nmse);
      bl.push_back(a.broken);
      // NMSE of Setup 4's predictions of its broken sensors (their true readings as targets)
      if (!b.broken.empty()) {
        double acc = 0;
        for (int s : b.broken) {
          double mean = 0, var = 0, mse = 0;
          for (int t = 0; t < scored; ++t) mean += desired[static_cast<std::size_t>(t) * m + mp + s];
          mean /= scored;
          for (int t = 0; t < scored; ++t) {
            const double dv = desired[static_cast<std::size_t>(t) * m + mp + s];
            const double pv = b.predictions[static_cast<std::size_t>(t) * m + mp + s];
            var += (dv - mean) * (dv - mean);
            mse += (pv - dv) * (pv - dv);
          }
          acc += esn::nmse_of(mse / scored, var / scored);
        }
        sens[i].push_back(acc / static_cast<double>(b.broken.size()));
      }
    }
    pr["nmse_setup2"] = n2;
    pr["nmse_setup4"] = n4;
    pr["broken"] = bl;
    out.per_run.push_back(pr);
  }
  Json curve = Json::array();
  std::vector<double> ks, m2, s2, m4, s4;
  for (int i = 0; i < nk; ++i) {
    Json c = Json::object();
    c["k"] = fc.k[i];
    c["setup2"] = summary(e2[i]);
    c["setup4"] = summary(e4[i]);
    if (!sens[i].empty()) c["setup4_broken_sensor_nmse"] = summary(sens[i]);
    curve.push_back(c);
    ks.push_back(fc.k[i]);
    m2.push_back(c["setup2"]["mean"].get<double>());
    s2.push_back(c["setup2"]["std"].get<double>());
    m4.push_back(c["setup4"]["mean"].get<double>());
    s4.push_back(c["setup4"]["std"].get<double>());
  }
  out.metrics["curve"] = curve;
  out.metrics["outputs"] = data.output_names;
  out.metrics["scored_steps"] = scored;
  std::vector<double> l2, l4;
  for (int r = 0; r < nres; ++r) l2.push_back(t2[r].readout.lambda), l4.push_back(t4[r].readout.lambda);
  out.metrics["lambda_setup2"] = summary(l2);
  out.metrics["lambda_setup4"] = summary(l4);
  out.arrays["k"] = compact(ks);
  out.arrays["setup2_mean"] = compact(m2);
  out.arrays["setup2_std"] = compact(s2);
  out.arrays["setup4_mean"] = compact(m4);
  out.arrays["setup4_std"] = compact(s4);
  return out;
}

std::string markdown(const Json& res) {
  const Json& m = res.at("metrics");
  const std::string name = res.at("name").get<std::string>();
  const Json& cfg = res.at("config");
  const Json& paper = res.at("paper");
  std::string md = "### Faulty sensors, Fig. 7, " + cfg.at("environment").get<std::string>() + " (`" + name + "`)\n\n";
  md += "Test NMSE of the pose (free run) with k distance sensors reading 0, mean ± std over " +
        std::to_string(cfg.value("runs", 1)) + " runs (a new reservoir and a new random set of broken sensors each).\n\n";
  md += "| k | Setup 2 (sensors read 0) | Setup 4 (broken sensors predicted) | Setup 4: NMSE of its predictions of the broken sensors |\n|---|---|---|---|\n";
  for (const Json& c : m.at("curve")) {
    md += "| " + std::to_string(c.at("k").get<int>()) + " | " + fmt_mean_std(c.at("setup2")) + " | " +
          fmt_mean_std(c.at("setup4")) + " | " +
          (c.contains("setup4_broken_sensor_nmse") ? fmt_mean_std(c["setup4_broken_sensor_nmse"]) : std::string("–")) +
          " |\n";
  }
  md += "\n";
  if (paper.contains("finding")) md += "Paper (Fig. 7, no numbers in the text): " + paper["finding"].get<std::string>() + "\n\n";
  md += "Setup 4 here is the Setup 2 reservoir with 17 extra trained outputs (the sensors at the next step); at test "
        "time a broken sensor's input is replaced by the readout's own prediction of it (engine mixed mode: working "
        "sensors teacher-forced, broken ones free), both setups share the reservoir, the data and the broken sets.\n";
  return md;
}

std::map<std::string, std::string> figures(const Json& res) {
  std::map<std::string, std::string> f;
  const Json& a = res.at("arrays");
  if (!a.contains("k")) return f;
  auto vec = [](const Json& j) {
    std::vector<double> v;
    for (const Json& x : j) v.push_back(x.is_null() ? NAN : x.get<double>());
    return v;
  };
  Series s2, s4;
  s2.label = "Setup 2 (broken sensors read 0)";
  s2.x = vec(a["k"]);
  s2.y = vec(a["setup2_mean"]);
  s2.err = vec(a["setup2_std"]);
  s2.color = "#d62728";
  s2.markers = true;
  s4.label = "Setup 4 (broken sensors predicted)";
  s4.x = vec(a["k"]);
  s4.y = vec(a["setup4_mean"]);
  s4.err = vec(a["setup4_std"]);
  s4.color = "#1f77b4";
  s4.markers = true;
  PlotOptions o;
  o.title = "Faulty sensors (Fig. 7): localisation NMSE vs broken sensors";
  o.xlabel = "number of broken distance sensors k";
  o.ylabel = "test NMSE (free run)";
  f["curves"] = svg_plot({s2, s4}, o);
  // the same on a log scale: Setup 2's errors grow by orders of magnitude
  for (Series* s : {&s2, &s4}) {
    for (double& v : s->y) v = v > 0 ? std::log10(v) : NAN;
    s->err.clear();
  }
  o.title = "Faulty sensors (Fig. 7), log scale";
  o.ylabel = "log10 test NMSE (free run)";
  f["curves_log"] = svg_plot({s2, s4}, o);
  return f;
}

}  // namespace

ExperimentKind faulty_sensors_kind() {
  return typed_kind<FaultyConfig>(
      "faulty_sensors", "Fig. 7: localisation with k broken distance sensors, Setup 2 vs Setup 4 (predicted sensors)",
      run_faulty, markdown, figures);
}

}  // namespace rcnav::exp::loc
