// `rcnav demo`: trains and tests a batch of reservoirs on generated tasks and prints the metrics.
//  1. NARMA-10 (input-driven, no feedback): λ chosen by 4-fold CV on Gram matrices.
//  2. A sine generator (no input, output feedback, state noise): trained teacher-forced, then
//     tested in free run — the network produces the signal from its own outputs ("dreaming").
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <vector>

#include "command.h"
#include "rcnav/core/context.h"
#include "rcnav/core/error.h"
#include "rcnav/esn/reservoir.h"
#include "rcnav/esn/tasks.h"
#include "rcnav/esn/trainer.h"

namespace {

using namespace rcnav;
using Clock = std::chrono::steady_clock;

const char* kUsage =
    "usage: rcnav demo [--reservoirs K] [--size N] [--seed S] [--threads T] [--precision float|double]\n\n"
    "Trains K reservoirs (different seeds) on two generated tasks and prints train/test NMSE:\n"
    "NARMA-10 (λ by 4-fold cross-validation) and a free-running sine generator with output feedback.\n\n"
    "  --reservoirs K   reservoirs in the batch (default 10)\n"
    "  --size N         units per reservoir (default 200)\n"
    "  --seed S         master seed (default 1)\n"
    "  --threads T      threads (0 = all cores, the default; results do not depend on it)\n"
    "  --precision P    state precision (default float)\n";

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

void print_stats(const char* what, const std::vector<double>& v) {
  double m = 0, s = 0;
  for (double x : v) m += x;
  m /= static_cast<double>(v.size());
  for (double x : v) s += (x - m) * (x - m);
  s = v.size() > 1 ? std::sqrt(s / static_cast<double>(v.size() - 1)) : 0.0;
  std::printf("  %-22s %.4g ± %.2g  (min %.4g, max %.4g)\n", what, m, s, *std::min_element(v.begin(), v.end()),
              *std::max_element(v.begin(), v.end()));
}

std::vector<esn::Reservoir> make(esn::ReservoirParams p, int k, std::uint64_t seed, ExecutionContext& ctx) {
  std::vector<esn::Reservoir> rs(static_cast<std::size_t>(k));
  ctx.parallel_for(rs.size(), [&](std::size_t i) {
    esn::ReservoirParams q = p;
    q.seed = seed * 1000 + i;
    rs[i] = esn::build_reservoir(q);
  });
  return rs;
}

int demo(cli::Args& args) {
  int k = static_cast<int>(args.integer("reservoirs", 10));
  int n = static_cast<int>(args.integer("size", 200));
  auto seed = static_cast<std::uint64_t>(args.integer("seed", 1));
  int threads = static_cast<int>(args.integer("threads", 0));
  std::string prec = args.str("precision", "float");
  args.finish();
  if (k < 1 || k > 1000) throw Error("--reservoirs", "must be in [1, 1000]");
  if (n < 10 || n > 5000) throw Error("--size", "must be in [10, 5000]");
  if (threads < 0) throw Error("--threads", "must be >= 0");
  if (prec != "float" && prec != "double") throw Error("--precision", "must be float or double");
  esn::Precision precision = prec == "float" ? esn::Precision::kFloat : esn::Precision::kDouble;
  ExecutionContext ctx(threads);
  std::printf("rcnav demo: %d reservoirs of %d units, %s states, %d threads\n\n", k, n, prec.c_str(), ctx.threads());

  // ---- 1. NARMA-10 -------------------------------------------------------------------------------
  {
    auto t0 = Clock::now();
    const int train_len = 4000, test_len = 2000, washout = 100, folds = 4;
    esn::TaskData train = esn::narma10(train_len, seed), test = esn::narma10(test_len, seed + 1);
    esn::ReservoirParams p;
    p.size = n;
    p.inputs = 1;
    p.outputs = 1;
    p.connectivity = std::min(1.0, 10.0 / n);
    p.spectral_radius = 0.9;
    p.input = {esn::InputWeights::Kind::kUniform, 0.5, 0, 0};
    p.bias_scale = 0.2;
    auto rs = make(p, k, seed, ctx);
    std::vector<const esn::Reservoir*> ptr;
    for (auto& r : rs) ptr.push_back(&r);
    std::vector<esn::TrainingRun> runs;
    for (int f = 0; f < folds; ++f) {
      esn::TrainingRun tr;
      tr.seq = {train.u.data(), train.y.data(), train.length};
      tr.t_begin = f * train_len / folds;
      tr.t_end = std::min((f + 1) * train_len / folds, train_len - 1);
      tr.washout = washout;
      tr.fold = f;
      tr.run_id = static_cast<std::uint64_t>(f);
      runs.push_back(tr);
    }
    esn::TrainOptions opt;
    opt.precision = precision;
    opt.cv.folds = folds;
    opt.cv.lambdas = esn::CvOptions::log_grid(1e-9, 1e-1, 9);
    auto trained = esn::train(ctx, ptr, runs, opt);
    std::vector<const esn::Readout*> ro;
    for (auto& t : trained) ro.push_back(&t.readout);
    esn::EvalRun er;
    er.seq = {test.u.data(), test.y.data(), test.length};
    er.warmup = washout;
    er.mode = esn::RunMode::kTeacherForced;
    auto eval = esn::evaluate(ctx, ptr, ro, {er}, precision);
    std::vector<double> tr_nmse, te_nmse, lambdas;
    for (int i = 0; i < k; ++i) {
      tr_nmse.push_back(trained[i].train_nmse);
      te_nmse.push_back(eval[i].metrics.nmse_mean);
      lambdas.push_back(std::log10(trained[i].readout.lambda));
    }
    std::printf("NARMA-10 (train %d, test %d steps, washout %d, λ by %d-fold CV)\n", train_len, test_len, washout,
                folds);
    print_stats("train NMSE", tr_nmse);
    print_stats("test NMSE", te_nmse);
    print_stats("log10 λ chosen", lambdas);
    std::printf("  %-22s %.3f s\n\n", "time", seconds_since(t0));
  }

  // ---- 2. sine generator in free run ---------------------------------------------------------------
  {
    auto t0 = Clock::now();
    const int len = 1500, train_len = 1000, washout = 100;
    esn::TaskData sine = esn::sine_task(len, 37.0);
    esn::ReservoirParams p;
    p.size = n;
    p.inputs = 0;
    p.outputs = 1;
    p.connectivity = std::min(1.0, 10.0 / n);
    p.spectral_radius = 0.9;
    p.feedback = true;
    p.feedback_weights = {esn::InputWeights::Kind::kUniform, 1.0, 0, 0};
    p.state_noise = 1e-4;
    auto rs = make(p, k, seed + 7, ctx);
    std::vector<const esn::Reservoir*> ptr;
    for (auto& r : rs) ptr.push_back(&r);
    esn::TrainingRun tr;
    tr.seq = {nullptr, sine.y.data(), len};
    tr.t_end = train_len;
    tr.washout = washout;
    esn::TrainOptions opt;
    opt.precision = precision;
    opt.cv.lambdas.clear();
    opt.ridge.lambda = 1e-7;
    opt.keep_final_states = true;
    auto trained = esn::train(ctx, ptr, {tr}, opt);
    std::vector<const esn::Readout*> ro;
    for (auto& t : trained) ro.push_back(&t.readout);
    // free run from the training state at step train_len, over the remaining steps
    esn::EvalRun er;
    er.seq = {nullptr, sine.y.data(), len};
    er.t_begin = train_len;
    er.mode = esn::RunMode::kFree;
    for (auto& t : trained) er.x0.push_back(t.final_states[0].data());
    auto eval = esn::evaluate(ctx, ptr, ro, {er}, precision);
    std::vector<double> tr_nmse, te_nmse;
    for (int i = 0; i < k; ++i) {
      tr_nmse.push_back(trained[i].train_nmse);
      te_nmse.push_back(eval[i].metrics.nmse_mean);
    }
    std::printf("sine generator (feedback, state noise 1e-4; train %d teacher-forced, then %d free-run steps)\n",
                train_len, len - train_len - 1);
    print_stats("train NMSE", tr_nmse);
    print_stats("free-run NMSE", te_nmse);
    std::printf("  %-22s %.3f s\n", "time", seconds_since(t0));
  }
  return 0;
}

}  // namespace

RCNAV_COMMAND(demo, "train and test reservoirs on NARMA-10 and a free-running sine generator", kUsage, demo);
