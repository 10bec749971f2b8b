// The T-maze's open-loop evaluation: outer k-fold CV by episode; per fold every reservoir is
// trained (λ by the trainer's inner CV) and evaluated in one batched call each, and the predicted
// and desired actuator sequences are judged by the effective-trajectory metric (rcnav/exp/tmaze.h).
#include <algorithm>
#include <string>

#include "rcnav/esn/run.h"
#include "rcnav/exp/tmaze.h"

namespace rcnav::exp::tmaze {

namespace {

constexpr std::uint64_t kPurposeFolds = 16;  // run_seed purpose of the fold shuffle

// actuator sequence of a track: y_d(0), then the predictions yhat(1..T-1)
std::vector<double> predicted_actuator(const Episode& e, const Eigen::MatrixXd& pred) {
  std::vector<double> a(static_cast<std::size_t>(e.rows));
  a[0] = e.y[0];
  for (int t = 1; t < e.rows; ++t) a[t] = pred(t - 1, 0);
  return a;
}

Json track_json(const Track& t) { return Json{{"x", compact(t.x, 5)}, {"y", compact(t.y, 5)}}; }

}  // namespace

// One piece: the fold loop keeps the batched train / evaluate calls and the per-fold sums
// together; the repeated parts are the lambdas desired_tracks and count.
Outcome cross_validate(const Data& d, const CvSetup& c, const std::vector<const esn::Reservoir*>& res,
                       const RunContext& rc, double f0, double f1, bool keep_tracks) {
  ExecutionContext& ctx = *rc.ctx;
  const std::size_t nk = res.size();
  Outcome o;
  o.train_nmse.assign(nk, 0);
  o.test_nmse.assign(nk, 0);
  o.eff_train.assign(nk, 0);
  o.eff_test.assign(nk, 0);
  o.lambda.assign(nk, {});
  std::vector<int> ids;
  for (const Episode& e : d.episodes) ids.push_back(e.id);
  const auto splits = data::kfold_by_episode(ids, c.folds, c.shuffle, run_seed(c.seed, kPurposeFolds, 0));
  esn::TrainOptions opts = c.readout;
  opts.cancel = rc.cancel;
  const double speed = d.env.robot.speed;
  const double nf = static_cast<double>(splits.size());
  for (std::size_t f = 0; f < splits.size(); ++f) {
    rc.check_cancel();
    rc.report("train fold " + std::to_string(f + 1), f0 + (f1 - f0) * static_cast<double>(f) / nf);
    const auto& sp = splits[f];
    std::vector<esn::TrainingRun> runs;
    std::vector<esn::EvalRun> train_eval, test_eval;
    for (std::size_t i = 0; i < sp.train.size(); ++i) {
      const Episode& e = d.episodes[d.index.at(sp.train[i])];
      esn::TrainingRun tr;
      tr.seq = e.view();
      tr.fold = static_cast<int>(i % static_cast<std::size_t>(std::max(1, opts.cv.folds)));
      tr.run_id = static_cast<std::uint64_t>(e.id);
      runs.push_back(tr);
      esn::EvalRun er;
      er.seq = e.view();
      er.mode = esn::RunMode::kTeacherForced;
      er.run_id = tr.run_id;
      train_eval.push_back(er);
    }
    for (int id : sp.test) {
      const Episode& e = d.episodes[d.index.at(id)];
      esn::EvalRun er;
      er.seq = e.view();
      er.mode = esn::RunMode::kTeacherForced;
      er.run_id = static_cast<std::uint64_t>(e.id);
      test_eval.push_back(er);
    }
    auto trained = esn::train(ctx, res, runs, opts);
    std::vector<const esn::Readout*> ro(nk);
    for (std::size_t k = 0; k < nk; ++k) ro[k] = &trained[k].readout;
    rc.check_cancel();
    auto ev_test = esn::evaluate(ctx, res, ro, test_eval, opts.precision);
    auto ev_train = esn::evaluate(ctx, res, ro, train_eval, opts.precision);

    // desired tracks (the same for every reservoir)
    auto desired_tracks = [&](const std::vector<int>& list, std::vector<Track>& out) {
      int n = 0;
      for (int id : list) {
        const Episode& e = d.episodes[d.index.at(id)];
        out.push_back(dead_reckon(e.start, e.y.data(), e.y.size(), d.period, speed));
        n += effective(d.frame, out.back(), e.side, c.arm) ? 1 : 0;
      }
      return n;
    };
    std::vector<Track> dtrain, dtest;
    o.desired_eff_train += desired_tracks(sp.train, dtrain) / nf;
    o.desired_eff_test += desired_tracks(sp.test, dtest) / nf;

    // effective predicted tracks of a list of episodes
    auto count = [&](const std::vector<int>& list, const esn::EvalResult& ev) {
      int n = 0;
      for (std::size_t i = 0; i < list.size(); ++i) {
        const Episode& e = d.episodes[d.index.at(list[i])];
        std::vector<double> a = predicted_actuator(e, ev.predictions[i]);
        n += effective(d.frame, dead_reckon(e.start, a.data(), a.size(), d.period, speed), e.side, c.arm) ? 1 : 0;
      }
      return n;
    };
    std::vector<int> eff_tr(nk), eff_te(nk);
    ctx.parallel_for(nk, [&](std::size_t k) {
      eff_tr[k] = count(sp.train, ev_train[k]);
      eff_te[k] = count(sp.test, ev_test[k]);
    });
    if (c.baseline) {
      esn::TrainOptions bo = opts;
      bo.features.state = false;
      const std::vector<const esn::Reservoir*> r0{res[0]};
      auto bt = esn::train(ctx, r0, runs, bo);
      const std::vector<const esn::Readout*> bro{&bt[0].readout};
      auto bte = esn::evaluate(ctx, r0, bro, test_eval, opts.precision);
      auto btr = esn::evaluate(ctx, r0, bro, train_eval, opts.precision);
      o.base_train_nmse += bt[0].train_nmse / nf;
      o.base_test_nmse += bte[0].metrics.nmse_mean / nf;
      o.base_eff_train += count(sp.train, btr[0]) / nf;
      o.base_eff_test += count(sp.test, bte[0]) / nf;
    }
    for (std::size_t k = 0; k < nk; ++k) {
      o.train_nmse[k] += trained[k].train_nmse / nf;
      o.test_nmse[k] += ev_test[k].metrics.nmse_mean / nf;
      o.eff_train[k] += eff_tr[k] / nf;
      o.eff_test[k] += eff_te[k] / nf;
      o.lambda[k].push_back(trained[k].readout.lambda);
    }
    if (f == 0) {
      o.train_episodes = static_cast<int>(sp.train.size());
      o.test_episodes = static_cast<int>(sp.test.size());
      for (std::size_t k = 0; k < nk; ++k) o.readouts0.push_back(trained[k].readout);
      if (keep_tracks) {
        // alternate sides so both arms appear in the figure
        std::vector<std::size_t> pick;
        for (int want = 0; static_cast<int>(pick.size()) < c.tracks && want < 2 * c.tracks; ++want) {
          const int side = want % 2;
          for (std::size_t i = 0; i < sp.test.size(); ++i) {
            const Episode& e = d.episodes[d.index.at(sp.test[i])];
            if (e.side == side && std::find(pick.begin(), pick.end(), i) == pick.end()) {
              pick.push_back(i);
              break;
            }
          }
        }
        for (std::size_t i : pick) {
          const Episode& e = d.episodes[d.index.at(sp.test[i])];
          std::vector<double> a = predicted_actuator(e, ev_test[0].predictions[i]);
          Track pt = dead_reckon(e.start, a.data(), a.size(), d.period, speed);
          o.tracks.push_back(Json{{"episode", e.id},
                                  {"side", e.side == 0 ? "left" : "right"},
                                  {"desired", track_json(dtest[i])},
                                  {"predicted", track_json(pt)},
                                  {"desired_actuator", compact(e.y, 4)},
                                  {"predicted_actuator", compact(a, 4)},
                                  {"effective", effective(d.frame, pt, e.side, c.arm)},
                                  {"desired_effective", effective(d.frame, dtest[i], e.side, c.arm)}});
        }
      }
    }
  }
  return o;
}

}  // namespace rcnav::exp::tmaze
