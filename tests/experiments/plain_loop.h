// Independent references for the tests of the kinds that record one continuous run (map, path):
// the recorded run rebuilt from a config through the public data steps, and a plain dense loop
// that continues a trained reservoir over its rows — no runner, no batch, no sparse kernel.
#pragma once

#include <vector>

#include <Eigen/Dense>

#include "rcnav/core/context.h"
#include "rcnav/core/json_read.h"
#include "rcnav/data/preprocess.h"
#include "rcnav/esn/readout.h"
#include "rcnav/esn/reservoir.h"
#include "rcnav/esn/trainer.h"
#include "rcnav/exp/common.h"
#include "rcnav/exp/experiment.h"
#include "rcnav/exp/map_quality.h"
#include "rcnav/sim/environment.h"

namespace rcnav::exp::test_util {

// The recorded run of a map or path config ("environment", "simulation", "preprocessing",
// "seed"), preprocessed with its sensor noise (or without, noise = false), and the pose
// normalisation of its world box.
struct RecordedRun {
  sim::Environment env;
  data::Dataset ds;
  data::ChannelMatrixOptions cmo;
};

inline RecordedRun recorded_run(const Json& c, ExecutionContext& ctx, bool noise = true) {
  RecordedRun r;
  r.env = sim::load_environment(c["environment"].get<std::string>());
  const std::uint64_t seed = c["seed"].get<std::uint64_t>();
  PreprocessConfig pp = PreprocessConfig::from_json(c["preprocessing"]);
  pp.noise = noise;
  r.ds = preprocess(simulate_datasets(r.env, SimulationConfig::from_json(c["simulation"]), seed, 1, ctx)[0], pp, seed,
                    ctx);
  const sim::World& w = r.env.world;
  r.cmo.pose = data::PoseTransform::from_box(w.lo().x, w.hi().x, w.lo().y, w.hi().y);
  return r;
}

// The c["runs"] reservoirs of c["reservoir"] with `inputs` inputs and `outputs` outputs fed back,
// trained as the map and path kinds train them (train_from_start, c["readout"]) on the first
// c["split"]["train"] rows of seq, washout c["split"]["washout"].
struct TrainedReservoirs {
  std::vector<esn::Reservoir> res;
  std::vector<esn::TrainedReadout> trained;
};

inline TrainedReservoirs train_like_the_kind(const Json& c, int inputs, int outputs, const esn::SequenceView& seq,
                                             ExecutionContext& ctx) {
  esn::ReservoirParams p = reservoir_from_json(c["reservoir"]);
  p.inputs = inputs;
  p.outputs = outputs;
  p.feedback = true;
  TrainedReservoirs t;
  t.res = build_reservoirs(p, c["runs"].get<int>(), c["seed"].get<std::uint64_t>(), ctx);
  RunContext rc;
  rc.ctx = &ctx;
  t.trained = train_from_start(esn::ReadoutOptions::from_json(c["readout"]), seq, c["split"]["train"].get<int>(),
                               c["split"]["washout"].get<int>(), t.res, rc);
  return t;
}

// Continues reservoir r with readout ro over steps t = t_begin .. t_end-1 of a sequence (u: T x
// inputs row-major, null without inputs; yd: T x outputs row-major), from x(t_begin) = x0 and
// y(t_begin) = yd(t_begin): step t computes x(t+1) = (1-a) x(t) + a tanh(Wres x + Win u(t) + Wfb
// y(t) + b) and yhat(t+1) = Wout [x(t+1); u(t); y(t); 1] (the features ro asks for); then y(t+1) =
// yd(t+1) (one_step) or yhat(t+1) (free run). Gives the predictions yhat(t+1), row-major.
inline std::vector<double> plain_continuation(const esn::Reservoir& r, const esn::Readout& ro, const double* u,
                                              const double* yd, int t_begin, int t_end, const Eigen::VectorXd& x0,
                                              bool one_step) {
  const int ni = r.params.inputs, m = r.params.outputs;
  const Eigen::MatrixXd wres = Eigen::MatrixXd(r.w_res);
  const double a = r.params.leak_rate;
  Eigen::VectorXd x = x0;
  Eigen::VectorXd y = Eigen::Map<const Eigen::VectorXd>(yd + static_cast<std::size_t>(t_begin) * m, m);
  std::vector<double> out;
  for (int t = t_begin; t < t_end; ++t) {
    Eigen::VectorXd ut = Eigen::VectorXd::Zero(ni);
    if (ni > 0) ut = Eigen::Map<const Eigen::VectorXd>(u + static_cast<std::size_t>(t) * ni, ni);
    Eigen::VectorXd net = wres * x + r.w_fb * y + r.bias;
    if (ni > 0) net += r.w_in * ut;
    x = (1 - a) * x + a * net.array().tanh().matrix();
    std::vector<double> z;
    if (ro.features.state) z.insert(z.end(), x.data(), x.data() + x.size());
    if (ro.features.input) z.insert(z.end(), ut.data(), ut.data() + ni);
    if (ro.features.output) z.insert(z.end(), y.data(), y.data() + m);
    if (ro.features.bias) z.push_back(1.0);
    const Eigen::VectorXd yh = ro.w_out * Eigen::Map<const Eigen::VectorXd>(z.data(), static_cast<Eigen::Index>(z.size()));
    out.insert(out.end(), yh.data(), yh.data() + m);
    y = one_step ? Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(yd + static_cast<std::size_t>(t + 1) * m, m)) : yh;
  }
  return out;
}

}  // namespace rcnav::exp::test_util
