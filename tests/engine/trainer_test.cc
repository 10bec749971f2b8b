#include "rcnav/esn/trainer.h"

#include <gtest/gtest.h>

#include <atomic>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>

#include "rcnav/core/error.h"
#include "rcnav/core/rng.h"
#include "engine/reference_esn.h"

namespace rcnav::esn {
namespace {

using testing::reference_run;

struct Seq {
  std::vector<double> u, y;
  int length = 0;
  SequenceView view() const { return SequenceView{u.data(), y.data(), length}; }
};

Seq make_seq(int length, std::uint64_t seed) {
  Seq s;
  s.length = length;
  RngStream rng(make_key(seed, 3));
  s.u.resize(static_cast<std::size_t>(length) * 2);
  s.y.resize(static_cast<std::size_t>(length) * 2);
  const double phase = rng.uniform(0, 6.28);
  for (int t = 0; t < length; ++t) {
    s.u[2 * t] = rng.uniform(-1, 1);
    s.u[2 * t + 1] = std::sin(0.1 * t + phase);
    s.y[2 * t] = 0.5 * std::sin(0.23 * t + phase) + 0.1 * (t > 0 ? s.u[2 * (t - 1)] : 0.0);
    s.y[2 * t + 1] = 0.4 * std::cos(0.11 * t) + 0.2;
  }
  return s;
}

Reservoir make_reservoir(int n, std::uint64_t seed) {
  ReservoirParams p;
  p.size = n;
  p.inputs = 2;
  p.outputs = 2;
  p.connectivity = 0.3;
  p.spectral_radius = 0.8;
  p.feedback = true;
  p.feedback_weights.scale = 0.2;
  p.bias_scale = 0.1;
  p.state_noise = 0.01;
  p.seed = seed;
  return build_reservoir(p);
}

struct Fixture {
  std::vector<Seq> seqs;
  std::vector<Reservoir> res;
  std::vector<TrainingRun> runs;
  std::vector<const Reservoir*> ptrs() const {
    std::vector<const Reservoir*> p;
    for (const Reservoir& r : res) p.push_back(&r);
    return p;
  }
};

Fixture make_fixture() {
  Fixture f;
  for (int i = 0; i < 4; ++i) f.seqs.push_back(make_seq(60 + 7 * i, 100 + i));
  f.res.push_back(make_reservoir(12, 7));
  f.res.push_back(make_reservoir(15, 8));
  for (int i = 0; i < 4; ++i) {
    TrainingRun r;
    r.seq = f.seqs[i].view();
    r.washout = 5;
    r.fold = i % 2;
    r.run_id = 1000 + i;
    r.t_begin = i == 3 ? 4 : 0;  // one run starts later
    f.runs.push_back(r);
  }
  return f;
}

// the reference of a training run's harvest: teacher-forced, with the state noise
RunSpec ref_spec(const TrainingRun& r) {
  RunSpec s;
  s.seq = r.seq;
  s.run_id = r.run_id;
  s.t_begin = r.t_begin;
  s.t_end = r.t_end;
  s.washout = r.washout;
  s.noise = true;
  return s;
}

// appends the feature rows and targets of a reference run below x and y (2 outputs)
void append_rows(const testing::ReferenceResult& rr, Eigen::MatrixXd& x, Eigen::MatrixXd& y) {
  if (rr.features.empty()) return;
  const Eigen::Index old = x.rows(), add = static_cast<Eigen::Index>(rr.features.size());
  x.conservativeResize(old + add, static_cast<Eigen::Index>(rr.features[0].size()));
  y.conservativeResize(old + add, 2);
  for (Eigen::Index i = 0; i < add; ++i) {
    for (std::size_t j = 0; j < rr.features[i].size(); ++j) x(old + i, static_cast<Eigen::Index>(j)) = rr.features[i][j];
    for (int o = 0; o < 2; ++o) y(old + i, o) = rr.targets[i][o];
  }
}

// the naive pipeline: explicit feature matrices from reference_esn.h
void reference_matrices(const Reservoir& res, const Fixture& f, const FeatureSpec& spec, int fold_filter,
                        bool exclude, Eigen::MatrixXd& x, Eigen::MatrixXd& y) {
  x.resize(0, 0);
  y.resize(0, 2);
  for (const TrainingRun& r : f.runs) {
    if (fold_filter >= 0 && ((r.fold == fold_filter) == exclude)) continue;
    append_rows(reference_run(res, ref_spec(r), spec, true), x, y);
  }
}

Eigen::MatrixXd direct_ridge(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y, double lambda, int unpenalised) {
  Eigen::MatrixXd a = x.transpose() * x;
  for (int i = 0; i < a.rows(); ++i)
    if (i != unpenalised) a(i, i) += lambda;
  return a.colPivHouseholderQr().solve(x.transpose() * y).transpose();
}

double rel(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) { return (a - b).norm() / b.norm(); }

TEST(Trainer, FixedLambdaMatchesNaivePipeline) {
  Fixture f = make_fixture();
  ExecutionContext ctx(2);
  TrainOptions o;
  o.cv.lambdas.clear();
  o.ridge.lambda = 1e-4;
  o.features.output = true;
  o.block_rows = 16;  // several blocks per run
  std::vector<TrainedReadout> tr = train(ctx, f.ptrs(), f.runs, o);
  ASSERT_EQ(tr.size(), 2u);
  for (int k = 0; k < 2; ++k) {
    Eigen::MatrixXd x, y;
    reference_matrices(f.res[k], f, o.features, -1, false, x, y);
    const int bias = static_cast<int>(x.cols()) - 1;
    Eigen::MatrixXd w = direct_ridge(x, y, 1e-4, bias);
    EXPECT_LT(rel(tr[k].readout.w_out, w), 1e-9) << k;
    EXPECT_EQ(tr[k].samples, x.rows());
    EXPECT_FALSE(tr[k].cross_validated);
    // training NMSE from Gram equals the explicit one
    Eigen::MatrixXd pred = x * w.transpose();
    ErrorMetrics e = compute_errors(pred, y);
    EXPECT_NEAR(tr[k].train_nmse, e.nmse_mean, 1e-8 * e.nmse_mean);
  }
}

// free-run training rounds against the naive pipeline: reference runs for the teacher-forced states,
// the free runs from every anchor with the current readout, explicit feature matrices, a direct
// ridge solve per round on all rows so far
TEST(Trainer, FreeRunTrainingRoundsMatchNaivePipeline) {
  Fixture f = make_fixture();
  ExecutionContext ctx(2);
  TrainOptions o;
  o.cv.lambdas.clear();
  o.ridge.lambda = 1e-3;
  o.features.output = true;
  o.block_rows = 16;
  o.free_run_training.rounds = 2;
  o.free_run_training.anchor_every = 9;
  o.free_run_training.horizon = 13;  // longer than anchor_every: the free runs overlap
  std::vector<TrainedReadout> tr = train(ctx, f.ptrs(), f.runs, o);
  for (int k = 0; k < 2; ++k) {
    Eigen::MatrixXd x, y;
    reference_matrices(f.res[k], f, o.features, -1, false, x, y);
    const Eigen::MatrixXd x_tf = x, y_tf = y;
    const int bias = static_cast<int>(x.cols()) - 1;
    Eigen::MatrixXd w = direct_ridge(x, y, o.ridge.lambda, bias);
    std::vector<std::vector<std::vector<double>>> states;  // per run: x(t+1) of every step
    for (const TrainingRun& r : f.runs) states.push_back(reference_run(f.res[k], ref_spec(r), o.features, false).states);
    std::int64_t added = 0;
    for (int round = 1; round <= o.free_run_training.rounds; ++round) {
      Readout current;
      current.features = o.features;
      current.w_out = w;
      const Eigen::Index before = x.rows();
      for (std::size_t ri = 0; ri < f.runs.size(); ++ri) {
        const TrainingRun& r = f.runs[ri];
        const int end = r.seq.length - 1;
        int i = 0;
        for (int a = r.t_begin + r.washout; a < end; a += o.free_run_training.anchor_every, ++i) {
          RunSpec fr;
          fr.seq = r.seq;
          fr.run_id = make_key(kStreamFreeRunTraining, r.run_id, static_cast<std::uint64_t>(round), static_cast<std::uint64_t>(i));
          fr.t_begin = a;
          fr.t_end = std::min(end, a + o.free_run_training.horizon);
          fr.mode = RunMode::kFree;
          fr.x0 = a == r.t_begin ? nullptr : states[ri][a - r.t_begin - 1].data();
          fr.readout = &current;
          append_rows(reference_run(f.res[k], fr, o.features, true), x, y);
        }
      }
      added += x.rows() - before;
      w = direct_ridge(x, y, o.ridge.lambda, bias);
    }
    EXPECT_LT(rel(tr[k].readout.w_out, w), 1e-8) << k;
    EXPECT_EQ(tr[k].samples, x_tf.rows());
    EXPECT_EQ(tr[k].free_run_training_samples, added);
    EXPECT_GT(added, 0);
    // the training NMSE stays the teacher-forced one-step error (of the final readout)
    ErrorMetrics e = compute_errors(x_tf * w.transpose(), y_tf);
    EXPECT_NEAR(tr[k].train_nmse, e.nmse_mean, 1e-7 * e.nmse_mean);
  }
  // the rounds change the readout (so the comparison above is not vacuous), and a λ grid keeps
  // the λ the CV of the teacher-forced fit chose
  TrainOptions none = o;
  none.free_run_training.rounds = 0;
  EXPECT_GT(rel(train(ctx, f.ptrs(), f.runs, none)[0].readout.w_out, tr[0].readout.w_out), 1e-6);
  TrainOptions cv = none;
  cv.cv.lambdas = {1e-6, 1e-3, 1e-1, 10};
  cv.cv.folds = 2;
  TrainOptions cv_loop = cv;
  cv_loop.free_run_training.rounds = 1;
  const std::vector<TrainedReadout> a = train(ctx, f.ptrs(), f.runs, cv), b = train(ctx, f.ptrs(), f.runs, cv_loop);
  for (int k = 0; k < 2; ++k) {
    EXPECT_EQ(b[k].readout.lambda, a[k].readout.lambda);
    EXPECT_EQ(b[k].cv.best, a[k].cv.best);
    EXPECT_GT(b[k].free_run_training_samples, 0);
  }
}

// validate_candidates: the free-run validation error of every (λ, fold) candidate equals that of a
// readout trained on the other folds' runs alone (fixed λ, the same rounds) and run free on the
// held-out run through evaluate() (noise-free, as the validation) — an independent path through
// the public API
TEST(Trainer, FreeRunTrainingValidatesTheTrainedCandidates) {
  Fixture f = make_fixture();
  ExecutionContext ctx(2);
  TrainOptions o;
  o.features.output = true;
  o.cv.lambdas = {1e-3, 1e-1};
  o.cv.folds = 2;
  o.cv.validation = CvOptions::Validation::kFreeRun;
  o.free_run_steps = 20;
  o.free_run_training.rounds = 2;
  o.free_run_training.anchor_every = 9;
  o.free_run_training.horizon = 13;
  o.free_run_training.validate_candidates = true;
  const std::vector<TrainedReadout> tr = train(ctx, f.ptrs(), f.runs, o);
  TrainOptions plain = o;
  plain.free_run_training.validate_candidates = false;
  const std::vector<TrainedReadout> tp = train(ctx, f.ptrs(), f.runs, plain);
  double differs = 0;
  for (int k = 0; k < 2; ++k) {
    for (int l = 0; l < 2; ++l)
      for (int fold = 0; fold < 2; ++fold) {
        std::vector<TrainingRun> train_runs, held;
        for (const TrainingRun& r : f.runs) (r.fold == fold ? held : train_runs).push_back(r);
        TrainOptions fixed = o;
        fixed.cv.lambdas.clear();
        fixed.ridge.lambda = o.cv.lambdas[l];
        fixed.free_run_training.validate_candidates = false;
        const TrainedReadout ref = train(ctx, {&f.res[k]}, train_runs, fixed).at(0);
        std::vector<EvalRun> ev;
        for (const TrainingRun& r : held) {
          EvalRun e;
          e.seq = r.seq;
          e.t_begin = r.t_begin;
          e.warmup = r.washout;
          e.t_end = std::min(r.seq.length - 1, r.t_begin + r.washout + o.free_run_steps);
          e.mode = RunMode::kFree;
          e.run_id = r.run_id;
          ev.push_back(e);
        }
        const EvalResult er = evaluate(ctx, {&f.res[k]}, {&ref.readout}, ev).at(0);
        for (int out = 0; out < 2; ++out) {
          const double want = er.metrics.mse(out), got = tr[k].cv.mse[tr[k].cv.index(l, fold, out)];
          EXPECT_NEAR(got, want, 1e-7 * want) << k << " " << l << " " << fold << " " << out;
          differs = std::max(differs, std::abs(tp[k].cv.mse[tp[k].cv.index(l, fold, out)] - want) / want);
        }
      }
  }
  EXPECT_GT(differs, 1e-6);  // without validate_candidates the candidates are the teacher-forced fits
  // the option needs free-run CV and rounds
  TrainOptions bad = o;
  bad.cv.validation = CvOptions::Validation::kGram;
  try {
    train(ctx, f.ptrs(), f.runs, bad);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.field(), "train.free_run_training.validate_candidates");
  }
}

TEST(Trainer, GramCvMatchesNaivePipeline) {
  Fixture f = make_fixture();
  ExecutionContext ctx(2);
  TrainOptions o;
  o.cv.lambdas = {1e-6, 1e-3, 1e-1, 10.0};
  o.cv.folds = 2;
  std::vector<TrainedReadout> tr = train(ctx, f.ptrs(), f.runs, o);
  for (int k = 0; k < 2; ++k) {
    ASSERT_TRUE(tr[k].cross_validated);
    const CvReport& rep = tr[k].cv;
    std::vector<double> mean(4, 0.0);
    for (int l = 0; l < 4; ++l)
      for (int fold = 0; fold < 2; ++fold) {
        Eigen::MatrixXd xt, yt, xv, yv;
        reference_matrices(f.res[k], f, o.features, fold, true, xt, yt);
        reference_matrices(f.res[k], f, o.features, fold, false, xv, yv);
        Eigen::MatrixXd w = direct_ridge(xt, yt, o.cv.lambdas[l], static_cast<int>(xt.cols()) - 1);
        ErrorMetrics e = compute_errors(xv * w.transpose(), yv);
        for (int out = 0; out < 2; ++out) {
          EXPECT_NEAR(rep.mse[rep.index(l, fold, out)], e.mse(out), 1e-8 * e.mse(out));
          EXPECT_NEAR(rep.nmse[rep.index(l, fold, out)], e.nmse(out), 1e-8 * e.nmse(out));
        }
        mean[l] += e.nmse_mean / 2;
      }
    const int best = static_cast<int>(std::min_element(mean.begin(), mean.end()) - mean.begin());
    EXPECT_EQ(rep.best, best);
    Eigen::MatrixXd x, y;
    reference_matrices(f.res[k], f, o.features, -1, false, x, y);
    EXPECT_LT(rel(tr[k].readout.w_out, direct_ridge(x, y, o.cv.lambdas[best], static_cast<int>(x.cols()) - 1)), 1e-9);
    EXPECT_EQ(tr[k].readout.lambda, o.cv.lambdas[best]);
  }
}

TEST(Trainer, FreeRunCvMatchesNaivePipeline) {
  Fixture f = make_fixture();
  ExecutionContext ctx(2);
  TrainOptions o;
  o.cv.lambdas = {1e-5, 1e-2, 1.0};
  o.cv.folds = 2;
  o.cv.validation = CvOptions::Validation::kFreeRun;
  o.free_run_steps = 20;
  std::vector<TrainedReadout> tr = train(ctx, f.ptrs(), f.runs, o);
  for (int k = 0; k < 2; ++k) {
    const CvReport& rep = tr[k].cv;
    for (int l = 0; l < 3; ++l)
      for (int fold = 0; fold < 2; ++fold) {
        Eigen::MatrixXd xt, yt;
        reference_matrices(f.res[k], f, o.features, fold, true, xt, yt);
        Readout rd;
        rd.features = o.features;
        rd.w_out = direct_ridge(xt, yt, o.cv.lambdas[l], static_cast<int>(xt.cols()) - 1);
        // held-out runs: teacher-forced washout, then 20 free steps from that state
        std::vector<double> se(2, 0.0), sum(2, 0.0), sq(2, 0.0);
        int n = 0;
        for (const TrainingRun& r : f.runs) {
          if (r.fold != fold) continue;
          // a validation is a test: the washout and the free run are noise-free
          RunSpec warm = ref_spec(r);
          warm.t_end = r.t_begin + r.washout;
          warm.noise = false;
          std::vector<double> x0 = reference_run(f.res[k], warm, o.features, false).states.back();
          RunSpec fr = ref_spec(r);
          fr.noise = false;
          fr.t_begin = r.t_begin + r.washout;
          fr.t_end = fr.t_begin + 20;
          fr.washout = 0;
          fr.mode = RunMode::kFree;
          fr.x0 = x0.data();
          fr.readout = &rd;
          testing::ReferenceResult rr = reference_run(f.res[k], fr, o.features, false);
          for (int s = 0; s < 20; ++s)
            for (int out = 0; out < 2; ++out) {
              const double yd = r.seq.y[(fr.t_begin + s + 1) * 2 + out];
              se[out] += (rr.predictions[s][out] - yd) * (rr.predictions[s][out] - yd);
              sum[out] += yd;
              sq[out] += yd * yd;
            }
          n += 20;
        }
        for (int out = 0; out < 2; ++out) {
          const double mse = se[out] / n, var = sq[out] / n - (sum[out] / n) * (sum[out] / n);
          EXPECT_NEAR(rep.mse[rep.index(l, fold, out)], mse, 1e-7 * mse) << k << l << fold << out;
          EXPECT_NEAR(rep.nmse[rep.index(l, fold, out)], mse / var, 1e-7 * mse / var);
        }
      }
  }
}

TEST(Trainer, IdenticalForOneAndTwoThreads) {
  Fixture f = make_fixture();
  for (Precision prec : {Precision::kDouble, Precision::kFloat})
    for (auto v : {CvOptions::Validation::kGram, CvOptions::Validation::kFreeRun}) {
      TrainOptions o;
      o.precision = prec;
      o.cv.folds = 2;
      o.cv.lambdas = {1e-4, 1e-2};
      o.cv.validation = v;
      o.free_run_steps = 10;
      o.keep_final_states = true;
      ExecutionContext one(1), two(2);
      std::vector<TrainedReadout> a = train(one, f.ptrs(), f.runs, o), b = train(two, f.ptrs(), f.runs, o);
      for (int k = 0; k < 2; ++k) {
        EXPECT_EQ(a[k].readout.w_out, b[k].readout.w_out);
        EXPECT_EQ(a[k].cv.mse, b[k].cv.mse);
        ASSERT_EQ(a[k].final_states.size(), 4u);
        for (int r = 0; r < 4; ++r) EXPECT_EQ(a[k].final_states[r], b[k].final_states[r]);
      }
    }
}

TEST(Trainer, OneReservoirsGramOnASecondThreadGivesTheSameBits) {
  // one reservoir on 2 threads: the Gram accumulates beside the harvest (GramPipeline, from 4
  // blocks of rows on); on 1 thread inline. Long runs and small blocks so the queue fills and the
  // producer adds blocks itself too; CV folds and noise on.
  const Seq a = make_seq(3000, 21), b = make_seq(2500, 22);
  const Reservoir res = make_reservoir(30, 23);
  std::vector<TrainingRun> runs(2);
  runs[0].seq = a.view();
  runs[0].washout = 20;
  runs[0].fold = 0;
  runs[0].run_id = 1;
  runs[1].seq = b.view();
  runs[1].washout = 20;
  runs[1].fold = 1;
  runs[1].run_id = 2;
  for (Precision prec : {Precision::kDouble, Precision::kFloat})
    for (int block_rows : {16, 256}) {
      TrainOptions o;
      o.precision = prec;
      o.block_rows = block_rows;
      o.cv.folds = 2;
      o.cv.lambdas = {1e-6, 1e-3};
      o.keep_final_states = true;
      ExecutionContext one(1), two(2);
      const TrainedReadout x = train(one, {&res}, runs, o).at(0), y = train(two, {&res}, runs, o).at(0);
      EXPECT_EQ(x.readout.w_out, y.readout.w_out) << block_rows;
      EXPECT_EQ(x.cv.mse, y.cv.mse);
      EXPECT_EQ(x.train_nmse, y.train_nmse);
      EXPECT_EQ(x.samples, y.samples);
      EXPECT_EQ(x.samples, 3000 - 1 - 20 + 2500 - 1 - 20);
      for (int r = 0; r < 2; ++r) EXPECT_EQ(x.final_states[r], y.final_states[r]);
    }
  // cancelled midway: the error, and no thread left behind (the test would hang or crash)
  std::atomic<bool> cancel{true};
  TrainOptions o;
  o.block_rows = 16;
  o.cancel = &cancel;
  ExecutionContext two(2);
  EXPECT_THROW(train(two, {&res}, runs, o), Error);
}

TEST(Trainer, FloatStatesAreCloseToDouble) {
  Fixture f = make_fixture();
  ExecutionContext ctx(2);
  TrainOptions o;
  o.cv.lambdas.clear();
  o.ridge.lambda = 1e-2;
  std::vector<TrainedReadout> d = train(ctx, f.ptrs(), f.runs, o);
  o.precision = Precision::kFloat;
  std::vector<TrainedReadout> s = train(ctx, f.ptrs(), f.runs, o);
  for (int k = 0; k < 2; ++k) EXPECT_LT(rel(s[k].readout.w_out, d[k].readout.w_out), 1e-3);
}

TEST(Trainer, EvaluateMatchesReferenceRuns) {
  Fixture f = make_fixture();
  ExecutionContext ctx(2);
  TrainOptions o;
  o.cv.lambdas.clear();
  o.ridge.lambda = 1e-3;
  std::vector<TrainedReadout> tr = train(ctx, f.ptrs(), f.runs, o);
  Seq test = make_seq(50, 999);
  EvalRun forced{test.view(), 0, -1, 5, RunMode::kTeacherForced, 77, {}};
  EvalRun free_run{test.view(), 0, 40, 10, RunMode::kFree, 78, {}};
  std::vector<const Readout*> rd{&tr[0].readout, &tr[1].readout};
  std::vector<EvalResult> ev = evaluate(ctx, f.ptrs(), rd, {forced, free_run});
  for (int k = 0; k < 2; ++k) {
    // teacher-forced: one reference run, scored after the warm-up
    RunSpec s;
    s.seq = test.view();
    s.run_id = 77;
    s.readout = &tr[k].readout;
    testing::ReferenceResult rr = reference_run(f.res[k], s, o.features, false);
    ASSERT_EQ(ev[k].predictions[0].rows(), 49 - 5);
    for (int i = 0; i < 44; ++i)
      for (int out = 0; out < 2; ++out) {
        EXPECT_NEAR(ev[k].predictions[0](i, out), rr.predictions[5 + i][out], 1e-10);
        EXPECT_EQ(ev[k].desired[0](i, out), test.y[(5 + i + 1) * 2 + out]);
      }
    // free: warm-up 10 teacher-forced steps, then free to step 40
    RunSpec w;
    w.seq = test.view();
    w.run_id = 78;
    w.t_end = 10;
    std::vector<double> x0 = reference_run(f.res[k], w, o.features, false).states.back();
    RunSpec fr;
    fr.seq = test.view();
    fr.run_id = 78;
    fr.t_begin = 10;
    fr.t_end = 40;
    fr.mode = RunMode::kFree;
    fr.x0 = x0.data();
    fr.readout = &tr[k].readout;
    testing::ReferenceResult rf = reference_run(f.res[k], fr, o.features, false);
    ASSERT_EQ(ev[k].predictions[1].rows(), 30);
    for (int i = 0; i < 30; ++i)
      for (int out = 0; out < 2; ++out) EXPECT_NEAR(ev[k].predictions[1](i, out), rf.predictions[i][out], 1e-9);
    // metrics over both runs
    Eigen::MatrixXd p(74, 2), d(74, 2);
    p << ev[k].predictions[0], ev[k].predictions[1];
    d << ev[k].desired[0], ev[k].desired[1];
    EXPECT_DOUBLE_EQ(ev[k].metrics.nmse_mean, compute_errors(p, d).nmse_mean);
  }
}

// ---- the state noise: training only ------------------------------------------------------------

// r with state noise sigma (the weights do not depend on it)
Reservoir with_noise(const Reservoir& r, double sigma, bool in_free_run) {
  Reservoir c = r;
  c.params.state_noise = sigma;
  c.params.noise_in_free_run = in_free_run;
  return c;
}

// Training gets the noise: the readout is the naive pipeline's on noisy reference harvests, not the
// noise-free model's; the noise is keyed (a second training gives the same bits, other run_ids
// other noise). The final training states a test continues from are the noise-free model's.
TEST(Trainer, HarvestGetsTheKeyedNoise) {
  Fixture f = make_fixture();
  ExecutionContext ctx(2);
  TrainOptions o;
  o.cv.lambdas.clear();
  o.ridge.lambda = 1e-4;
  o.keep_final_states = true;
  const Reservoir& noisy = f.res[0];
  ASSERT_GT(noisy.params.state_noise, 0.0);
  const Reservoir clean = with_noise(noisy, 0.0, false);
  const TrainedReadout a = train(ctx, {&noisy}, f.runs, o).at(0), again = train(ctx, {&noisy}, f.runs, o).at(0);
  const TrainedReadout c = train(ctx, {&clean}, f.runs, o).at(0);
  std::vector<TrainingRun> other_ids = f.runs;
  for (TrainingRun& r : other_ids) r.run_id += 17;
  const TrainedReadout b = train(ctx, {&noisy}, other_ids, o).at(0);
  Eigen::MatrixXd x, y;
  reference_matrices(noisy, f, o.features, -1, false, x, y);  // ref_spec: noisy harvests
  const int bias = static_cast<int>(x.cols()) - 1;
  EXPECT_LT(rel(a.readout.w_out, direct_ridge(x, y, o.ridge.lambda, bias)), 1e-9);
  EXPECT_EQ(a.readout.w_out, again.readout.w_out);
  EXPECT_GT(rel(a.readout.w_out, c.readout.w_out), 1e-3);  // the noise changes the fit
  EXPECT_GT(rel(a.readout.w_out, b.readout.w_out), 1e-3);  // keyed by run_id
  EXPECT_GT(a.train_nmse, c.train_nmse);                   // noisy rows are harder to fit
  ASSERT_EQ(a.final_states.size(), f.runs.size());
  for (std::size_t r = 0; r < f.runs.size(); ++r) EXPECT_EQ(a.final_states[r], c.final_states[r]) << r;
}

// Evaluating a noisy model (teacher-forced with a warm-up, free after one) gives bit for bit the
// predictions of the noise-free model; asked for (EvalRun::noise) the noise is the training's:
// in the teacher-forced steps, in the free steps only with noise_in_free_run (reference runs).
TEST(Trainer, EvaluationIsNoiseFreeUnlessAsked) {
  Fixture f = make_fixture();
  ExecutionContext ctx(2);
  TrainOptions o;
  o.cv.lambdas.clear();
  o.ridge.lambda = 1e-3;
  const TrainedReadout tr = train(ctx, {&f.res[0]}, f.runs, o).at(0);
  const Readout* ro = &tr.readout;
  const Seq test = make_seq(50, 4242);
  const double sigma = f.res[0].params.state_noise;
  const Reservoir clean = with_noise(f.res[0], 0.0, false);
  const Reservoir tf_noise = with_noise(f.res[0], sigma, false), all_noise = with_noise(f.res[0], sigma, true);
  auto eval = [&](const Reservoir& r, bool noise) {
    EvalRun forced{test.view(), 0, -1, 5, RunMode::kTeacherForced, 77, {}};
    EvalRun free_run{test.view(), 0, 40, 10, RunMode::kFree, 78, {}};
    forced.noise = free_run.noise = noise;
    return evaluate(ctx, {&r}, {ro}, {forced, free_run}).at(0);
  };
  const EvalResult want = eval(clean, false);
  for (const Reservoir* r : {&tf_noise, &all_noise}) {
    const EvalResult got = eval(*r, false);
    for (int i = 0; i < 2; ++i) EXPECT_EQ(got.predictions[i], want.predictions[i]) << i;
    EXPECT_EQ(got.metrics.nmse_mean, want.metrics.nmse_mean);
    EXPECT_EQ(eval(*r, true).metrics.nmse_mean, eval(*r, true).metrics.nmse_mean);  // keyed, not random
  }
  // asked for: the reference runs with the noise where training has it
  for (const Reservoir* r : {&tf_noise, &all_noise}) {
    const EvalResult got = eval(*r, true);
    RunSpec s;  // teacher-forced: noisy
    s.seq = test.view();
    s.run_id = 77;
    s.readout = ro;
    s.noise = true;
    const testing::ReferenceResult rt = reference_run(*r, s, o.features, false);
    RunSpec w;  // the free run's warm-up: teacher-forced, noisy
    w.seq = test.view();
    w.run_id = 78;
    w.t_end = 10;
    w.noise = true;
    const std::vector<double> x0 = reference_run(*r, w, o.features, false).states.back();
    RunSpec fr;  // the free steps: noisy only with noise_in_free_run
    fr.seq = test.view();
    fr.run_id = 78;
    fr.t_begin = 10;
    fr.t_end = 40;
    fr.mode = RunMode::kFree;
    fr.x0 = x0.data();
    fr.readout = ro;
    fr.noise = r->params.noise_in_free_run;
    const testing::ReferenceResult rf = reference_run(*r, fr, o.features, false);
    double tf_diff = 0, free_diff = 0;
    for (int out = 0; out < 2; ++out) {
      for (int i = 0; i < 44; ++i) {
        EXPECT_NEAR(got.predictions[0](i, out), rt.predictions[5 + i][out], 1e-10);
        tf_diff = std::max(tf_diff, std::abs(got.predictions[0](i, out) - want.predictions[0](i, out)));
      }
      for (int i = 0; i < 30; ++i) {
        EXPECT_NEAR(got.predictions[1](i, out), rf.predictions[i][out], 1e-9);
        free_diff = std::max(free_diff, std::abs(got.predictions[1](i, out) - want.predictions[1](i, out)));
      }
    }
    // the noise is visible: a one-step prediction moves by about |w_out| sigma
    EXPECT_GT(tf_diff, 0.1 * sigma);
    EXPECT_GT(free_diff, 0.1 * sigma);
  }
}

// train_evaluate() fuses the test runs into the training harvest: the teacher-forced test runs
// and the free runs' warm-ups step beside the training columns, the teacher-forced predictions
// come from the kept states after the fit, a free run sharing a teacher-forced run's start takes
// its warm state from it. The numbers must be train() then evaluate()'s, bit for bit: noisy and
// noise-free test runs, warm-ups shared and not, x0 given, both precisions, 1 and 2 threads, and
// (precisions that differ) the unfused path.
TEST(Trainer, TrainEvaluateGivesTheBitsOfTrainThenEvaluate) {
  Fixture f = make_fixture();
  const Seq test = make_seq(60, 515);
  std::vector<std::vector<double>> x0(2);
  for (int k = 0; k < 2; ++k) {
    x0[k].resize(static_cast<std::size_t>(f.res[k].params.size));
    for (std::size_t j = 0; j < x0[k].size(); ++j) x0[k][j] = 0.05 * std::sin(1.0 + static_cast<double>(j + 7 * k));
  }
  const std::vector<const double*> x0p{x0[0].data(), x0[1].data()};
  for (bool noise : {false, true}) {
    std::vector<EvalRun> ev;
    ev.push_back({test.view(), 0, -1, 5, RunMode::kTeacherForced, 77, {}, noise});   // teacher forced
    ev.push_back({test.view(), 0, 40, 5, RunMode::kFree, 77, {}, noise});            // its warm-up shared
    ev.push_back({test.view(), 0, 45, 8, RunMode::kFree, 78, {}, noise});            // its own warm-up
    ev.push_back({test.view(), 10, 30, 0, RunMode::kFree, 79, x0p, noise});          // no warm-up, x0
    ev.push_back({test.view(), 3, 50, 4, RunMode::kTeacherForced, 80, x0p, noise});  // teacher forced from x0
    ev.push_back({test.view(), 3, 20, 6, RunMode::kFree, 80, x0p, noise});           // shares that one's
    for (Precision prec : {Precision::kDouble, Precision::kFloat})
      for (int threads : {1, 2}) {
        ExecutionContext ctx(threads);
        TrainOptions o;
        o.precision = prec;
        o.cv.folds = 2;
        o.cv.lambdas = {1e-5, 1e-2};
        // a second variant: no bias feature, and the training's noise-free final states kept (the
        // harvest then has the "clean" columns too, beside the fused ones)
        const bool variant = threads == 2;
        o.features.bias = !variant;
        o.keep_final_states = variant;
        const std::vector<TrainedReadout> want_tr = train(ctx, f.ptrs(), f.runs, o);
        const std::vector<const Readout*> rd{&want_tr[0].readout, &want_tr[1].readout};
        const std::vector<EvalResult> want = evaluate(ctx, f.ptrs(), rd, ev, prec);
        for (Precision eval_prec : {prec, prec == Precision::kDouble ? Precision::kFloat : Precision::kDouble}) {
          std::vector<EvalResult> got;
          const std::vector<TrainedReadout> got_tr = train_evaluate(ctx, f.ptrs(), f.runs, o, ev, eval_prec, got);
          ASSERT_EQ(got.size(), 2u);
          const std::vector<EvalResult> ref =
              eval_prec == prec ? want : evaluate(ctx, f.ptrs(), rd, ev, eval_prec);
          for (int k = 0; k < 2; ++k) {
            EXPECT_EQ(got_tr[k].readout.w_out, want_tr[k].readout.w_out);
            EXPECT_EQ(got_tr[k].cv.mse, want_tr[k].cv.mse);
            EXPECT_EQ(got_tr[k].train_mse, want_tr[k].train_mse);
            ASSERT_EQ(got_tr[k].final_states.size(), want_tr[k].final_states.size());
            for (std::size_t r = 0; r < want_tr[k].final_states.size(); ++r)
              EXPECT_EQ(got_tr[k].final_states[r], want_tr[k].final_states[r]);
            ASSERT_EQ(got[k].predictions.size(), ev.size());
            for (std::size_t r = 0; r < ev.size(); ++r) {
              EXPECT_EQ(got[k].predictions[r], ref[k].predictions[r]) << "noise " << noise << " run " << r << " k " << k;
              EXPECT_EQ(got[k].desired[r], ref[k].desired[r]);
            }
            EXPECT_EQ(got[k].metrics.nmse_mean, ref[k].metrics.nmse_mean);
          }
        }
        // the control: with the noise on, a warm-up keyed by another run id is another state, so
        // taking run 2's warm state from run 0 (a different id) would show
        if (noise) {
          std::vector<EvalRun> other = ev;
          other[2].run_id = 77;
          other[2].warmup = 5;
          std::vector<EvalRun> same_warmup = ev;
          same_warmup[2].warmup = 5;
          const std::vector<EvalResult> a = evaluate(ctx, f.ptrs(), rd, other, prec);
          const std::vector<EvalResult> b = evaluate(ctx, f.ptrs(), rd, same_warmup, prec);
          EXPECT_NE(a[0].predictions[2], b[0].predictions[2]);
        }
      }
  }
}

// predict_teacher_forced checks its arguments before it reads anything
TEST(Trainer, PredictFromStatesNamesWhatIsWrong) {
  Fixture f = make_fixture();
  ExecutionContext ctx(1);
  TrainOptions o;
  o.cv.lambdas.clear();
  const TrainedReadout tr = train(ctx, {&f.res[0]}, f.runs, o).at(0);
  const Seq test = make_seq(30, 77);
  std::vector<double> states(static_cast<std::size_t>(29) * f.res[0].params.size, 0.0), pred(29 * 2);
  auto field_of = [&](auto call) {
    try {
      call();
    } catch (const Error& e) {
      return e.field();
    }
    return std::string("no error");
  };
  EXPECT_EQ(field_of([&] { predict_teacher_forced(f.res[0], tr.readout, test.view(), 0, 29, states.data(), Precision::kDouble, pred.data()); }),
            "no error");
  EXPECT_EQ(field_of([&] { predict_teacher_forced(f.res[0], tr.readout, test.view(), 1, 29, states.data(), Precision::kDouble, pred.data()); }),
            "t_begin");
  EXPECT_EQ(field_of([&] { predict_teacher_forced(f.res[0], tr.readout, test.view(), 0, 5, nullptr, Precision::kDouble, pred.data()); }),
            "states");
  EXPECT_EQ(field_of([&] { predict_teacher_forced(f.res[1], tr.readout, test.view(), 0, 5, states.data(), Precision::kDouble, pred.data()); }),
            "readout.w_out");
}

TEST(Trainer, ValidationNamesTheField) {
  Fixture f = make_fixture();
  ExecutionContext ctx(1);
  TrainOptions o;
  o.cv.folds = 3;  // fold 2 is empty
  try {
    train(ctx, f.ptrs(), f.runs, o);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.field(), "train.cv.folds");
  }
  o.cv.folds = 2;
  std::vector<TrainingRun> bad = f.runs;
  bad[1].washout = 1000;
  try {
    train(ctx, f.ptrs(), bad, o);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.field(), "runs[1].washout");
  }
  bad = f.runs;
  bad[2].fold = 5;
  try {
    train(ctx, f.ptrs(), bad, o);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.field(), "runs[2].fold");
  }
  o.ridge.lambda = -1;
  EXPECT_THROW(train(ctx, f.ptrs(), f.runs, o), Error);
}

TEST(Trainer, OptionsJson) {
  TrainOptions o = TrainOptions::from_json(parse_json(
      R"({"precision": "float", "features": {"output": true}, "ridge": {"lambda": 0.01},
          "cv": {"lambdas": [1e-3, 1e-1], "folds": 4, "validation": "free_run"}, "free_run_steps": 50})"));
  EXPECT_EQ(o.precision, Precision::kFloat);
  EXPECT_TRUE(o.features.output);
  EXPECT_EQ(o.ridge.lambda, 0.01);
  EXPECT_EQ(o.cv.lambdas, (std::vector<double>{1e-3, 1e-1}));
  EXPECT_EQ(o.cv.folds, 4);
  EXPECT_EQ(o.cv.validation, CvOptions::Validation::kFreeRun);
  EXPECT_EQ(o.free_run_steps, 50);
  EXPECT_EQ(o.free_run_training.rounds, 0);
  EXPECT_EQ(TrainOptions::from_json(o.to_json()).to_json(), o.to_json());
  const TrainOptions loop = TrainOptions::from_json(parse_json(R"({"free_run_training": {"rounds": 3, "horizon": 40}})"));
  EXPECT_EQ(loop.free_run_training.rounds, 3);
  EXPECT_EQ(loop.free_run_training.horizon, 40);
  EXPECT_EQ(loop.free_run_training.anchor_every, 100);
  EXPECT_EQ(TrainOptions::from_json(loop.to_json()).to_json(), loop.to_json());
  for (const char* bad : {R"({"free_run_training": {"rounds": -1}})", R"({"free_run_training": {"horizon": 0}})",
                          R"({"free_run_training": {"anchor_every": 0}})", R"({"free_run_training": {"round": 2}})"}) {
    try {
      TrainOptions::from_json(parse_json(bad));
      ADD_FAILURE() << bad;
    } catch (const Error& e) {
      EXPECT_EQ(e.field().rfind("train.free_run_training.", 0), 0u) << e.field();
    }
  }
  TrainOptions fixed = TrainOptions::from_json(parse_json(R"({"cv": null})"));
  EXPECT_TRUE(fixed.cv.lambdas.empty());
  EXPECT_EQ(TrainOptions::from_json(fixed.to_json()).to_json(), fixed.to_json());
  EXPECT_FALSE(TrainOptions::from_json(parse_json("{}")).cv.lambdas.empty());
  try {
    TrainOptions::from_json(parse_json(R"({"ridge": {"lambda": -2}})"));
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.field(), "train.ridge.lambda");
  }
  try {
    TrainOptions::from_json(parse_json(R"({"precision": "half"})"));
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.field(), "train.precision");
  }
  EXPECT_THROW(TrainOptions::from_json(parse_json(R"({"folds": 3})")), Error);
}

}  // namespace
}  // namespace rcnav::esn
