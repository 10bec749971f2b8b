// Readout training for a batch of reservoirs (harvest -> Gram -> CV/ridge) and evaluation.
#include "rcnav/esn/trainer.h"

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <deque>
#include <exception>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <system_error>
#include <thread>

#include "rcnav/core/error.h"
#include "rcnav/core/rng.h"
#include "rcnav/core/size_check.h"

namespace rcnav::esn {

void FreeRunTrainingOptions::validate(const std::string& prefix) const {
  check_size(join_field(prefix, "rounds"), rounds, 0, kMaxRounds);
  if (anchor_every < 1) throw Error(join_field(prefix, "anchor_every"), "must be >= 1");
  check_size(join_field(prefix, "horizon"), horizon, 1, kMaxHorizon);
}

FreeRunTrainingOptions FreeRunTrainingOptions::from_json(const Json& j, const std::string& prefix) {
  FreeRunTrainingOptions o;
  JsonReader r(j, prefix);
  r.get("rounds", o.rounds);
  r.get("anchor_every", o.anchor_every);
  r.get("horizon", o.horizon);
  r.get("validate_candidates", o.validate_candidates);
  r.finish();
  o.validate(prefix);
  return o;
}

Json FreeRunTrainingOptions::to_json() const {
  return Json{{"rounds", rounds}, {"anchor_every", anchor_every}, {"horizon", horizon}, {"validate_candidates", validate_candidates}};
}

void ReadoutOptions::validate(const std::string& prefix) const {
  free_run_training.validate(join_field(prefix, "free_run_training"));
  if (free_run_training.validate_candidates &&
      (free_run_training.rounds < 1 || cv.lambdas.empty() || cv.validation != CvOptions::Validation::kFreeRun))
    throw Error(join_field(prefix, "free_run_training.validate_candidates"),
                "needs rounds >= 1 and a λ grid validated by free run (cv.validation = \"free_run\")");
  ridge.validate(join_field(prefix, "ridge"));
  if (!cv.lambdas.empty()) cv.validate(join_field(prefix, "cv"));
  check_size(join_field(prefix, "free_run_steps"), free_run_steps, 0, kMaxFreeRunSteps);
}

ReadoutOptions ReadoutOptions::from_json(const Json& j, const std::string& prefix) {
  ReadoutOptions o;
  JsonReader r(j, prefix);
  std::string prec;
  if (r.get("precision", prec)) {
    if (prec == "double") o.precision = Precision::kDouble;
    else if (prec == "float") o.precision = Precision::kFloat;
    else throw Error(r.field("precision"), "must be \"double\" or \"float\", got \"" + prec + "\"");
  }
  if (r.has("features")) o.features = FeatureSpec::from_json(r.require("features"), r.field("features"));
  if (r.has("ridge")) o.ridge = RidgeOptions::from_json(r.require("ridge"), r.field("ridge"));
  if (r.has("cv")) o.cv = CvOptions::from_json(r.require("cv"), r.field("cv"));
  else if (j.contains("cv")) {  // "cv": null -> no λ grid, ridge.lambda is used
    r.find("cv");
    o.cv.lambdas.clear();
  }
  r.get("free_run_steps", o.free_run_steps);
  if (r.has("free_run_training"))
    o.free_run_training = FreeRunTrainingOptions::from_json(r.require("free_run_training"), r.field("free_run_training"));
  r.finish();
  o.validate(prefix);
  return o;
}

Json ReadoutOptions::to_json() const {
  return Json{{"precision", precision == Precision::kFloat ? "float" : "double"},
              {"features", features.to_json()},
              {"ridge", ridge.to_json()},
              {"cv", cv.lambdas.empty() ? Json(nullptr) : cv.to_json()},
              {"free_run_steps", free_run_steps},
              {"free_run_training", free_run_training.to_json()}};
}

void TrainOptions::validate(const std::string& prefix) const {
  ReadoutOptions::validate(prefix);
  if (block_rows < 1 || block_rows > 65536) throw Error(join_field(prefix, "block_rows"), "must be in [1, 65536]");
}

TrainOptions TrainOptions::from_json(const Json& j, const std::string& prefix) {
  if (!j.is_object()) throw Error(prefix, "expected an object");
  // the runtime keys here, the readout's through its one reader
  Json readout = j;
  TrainOptions o;
  for (const char* k : {"block_rows", "keep_final_states"}) readout.erase(k);
  static_cast<ReadoutOptions&>(o) = ReadoutOptions::from_json(readout, prefix);
  JsonReader r(j, prefix);
  r.get("block_rows", o.block_rows);
  r.get("keep_final_states", o.keep_final_states);
  o.validate(prefix);
  return o;
}

Json TrainOptions::to_json() const {
  Json j = ReadoutOptions::to_json();
  j["block_rows"] = block_rows;
  j["keep_final_states"] = keep_final_states;
  return j;
}

namespace {

int resolved_end(const SequenceView& s, int t_end) { return t_end == -1 ? s.length - 1 : t_end; }

void check_reservoirs(const std::vector<const Reservoir*>& reservoirs) {
  if (reservoirs.empty()) throw Error("reservoirs", "at least one reservoir is needed");
  for (std::size_t k = 0; k < reservoirs.size(); ++k) {
    if (reservoirs[k] == nullptr) throw Error(index_field("reservoirs", k), "is null");
    if (reservoirs[k]->params.inputs != reservoirs[0]->params.inputs ||
        reservoirs[k]->params.outputs != reservoirs[0]->params.outputs)
      throw Error(index_field("reservoirs", k), "all reservoirs must have the same inputs and outputs");
  }
}

// running sums of target rows: population variance per output
struct Moments {
  Eigen::VectorXd sum, sq;
  std::int64_t n = 0;
  explicit Moments(int m) : sum(Eigen::VectorXd::Zero(m)), sq(Eigen::VectorXd::Zero(m)) {}
  void add(const double* y, int m) {
    for (int o = 0; o < m; ++o) sum(o) += y[o], sq(o) += y[o] * y[o];
    ++n;
  }
  Eigen::VectorXd variance() const {
    Eigen::VectorXd v(sum.size());
    for (Eigen::Index o = 0; o < v.size(); ++o) {
      double mean = sum(o) / static_cast<double>(n);
      v(o) = std::max(0.0, sq(o) / static_cast<double>(n) - mean * mean);
    }
    return v;
  }
};

// The readout the training options describe, with these weights and λ.
Readout trained_readout(const TrainOptions& o, Eigen::MatrixXd w_out, double lambda) {
  Readout r;
  r.features = o.features;
  r.w_out = std::move(w_out);
  r.lambda = lambda;
  r.bias_penalised = o.ridge.penalise_bias;
  return r;
}

// Adds a feature block's rows to group `group` of acc, in the block's precision.
void add_block(GramAccumulator& acc, const FeatureBlock& b, int group) {
  const int m = acc.outputs();
  if (b.precision == Precision::kFloat) acc.add(b.features_f32, b.stride, b.targets, m, b.rows, group);
  else acc.add(b.features_f64, b.stride, b.targets, m, b.rows, group);
}

// Runner options (precision, features, blocks, cancel flag of the training) whose sink streams
// the feature rows of run b into group group_of(b) of acc.
template <class GroupOf>
RunOptions gram_sink_options(const TrainOptions& o, GramAccumulator& acc, GroupOf group_of) {
  RunOptions ro;
  ro.precision = o.precision;
  ro.features = o.features;
  ro.block_rows = o.block_rows;
  ro.cancel = o.cancel;
  ro.sink = [&acc, group_of](const FeatureBlock& b) { add_block(acc, b, group_of(b.run)); };
  return ro;
}

// The Gram accumulation of one reservoir's harvest on a second thread (train() with a single
// reservoir and an idle worker, e.g. one fit from Python or a train job): the run's sink copies
// each feature block into a bounded queue and returns; the helper thread adds the blocks to the
// accumulator in the order they were made — the same add() calls as the inline sink, so the same
// bits. When the queue is full the producer adds the oldest block itself (waiting at most for the
// helper's block in progress), so the queue stays bounded. The harvest and the Gram then overlap
// instead of following each other.
class GramPipeline {
 public:
  explicit GramPipeline(GramAccumulator& acc) : acc_(acc), helper_([this] { consume(); }) {}
  GramPipeline(const GramPipeline&) = delete;
  GramPipeline& operator=(const GramPipeline&) = delete;
  ~GramPipeline() {  // the harvest threw (cancelled): the blocks left are dropped
    if (!helper_.joinable()) return;
    try {
      stop(/*abandon=*/true);
    } catch (...) {  // the harvest's own error is the one in flight
    }
  }

  void push(const FeatureBlock& b, int group) {
    Block blk = spare();
    blk.group = group;
    blk.view = b;  // then pointed at the copies, packed (stride = cols)
    blk.view.stride = b.cols;
    auto copy_rows = [&](const auto* src, auto& dst) {
      dst.resize(static_cast<std::size_t>(b.rows) * static_cast<std::size_t>(b.cols));
      for (int i = 0; i < b.rows; ++i)
        std::copy_n(src + static_cast<std::size_t>(i) * b.stride, b.cols, dst.data() + static_cast<std::size_t>(i) * b.cols);
      return dst.data();
    };
    if (b.precision == Precision::kFloat) blk.view.features_f32 = copy_rows(b.features_f32, blk.f32);
    else blk.view.features_f64 = copy_rows(b.features_f64, blk.f64);
    blk.y.assign(b.targets, b.targets + static_cast<std::size_t>(b.rows) * acc_.outputs());
    blk.view.targets = blk.y.data();
    std::size_t queued = 0;
    {
      std::lock_guard<std::mutex> lock(mu_);
      queue_.push_back(std::move(blk));
      queued = queue_.size();
    }
    cv_.notify_one();
    for (; queued > kMaxQueued; --queued) add_next();
  }

  // Adds what is left, joins the helper; rethrows its exception.
  void finish() { stop(/*abandon=*/false); }

 private:
  static constexpr std::size_t kMaxQueued = 4;
  struct Block {
    std::vector<double> f64, y;  // the copies
    std::vector<float> f32;
    FeatureBlock view;           // the block, pointing at the copies
    int group = 0;
  };

  Block spare() {
    std::lock_guard<std::mutex> lock(mu_);
    if (pool_.empty()) return Block{};
    Block b = std::move(pool_.back());
    pool_.pop_back();
    return b;
  }

  // pops the oldest block and adds it (adds are serialised by add_mu_, so blocks go in in order);
  // false when there was none
  bool add_next() {
    std::lock_guard<std::mutex> adding(add_mu_);
    Block b;
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (queue_.empty()) return false;
      b = std::move(queue_.front());
      queue_.pop_front();
    }
    if (!abandon_.load(std::memory_order_relaxed)) add_block(acc_, b.view, b.group);
    std::lock_guard<std::mutex> lock(mu_);
    pool_.push_back(std::move(b));
    return true;
  }

  void consume() {
    try {
      for (;;) {
        {
          std::unique_lock<std::mutex> lock(mu_);
          cv_.wait(lock, [this] { return !queue_.empty() || closed_; });
          if (queue_.empty() && closed_) return;
        }
        add_next();
      }
    } catch (...) {
      std::lock_guard<std::mutex> lock(mu_);
      error_ = std::current_exception();
      closed_ = true;
    }
  }

  void stop(bool abandon) {
    if (abandon) abandon_ = true;
    {
      std::lock_guard<std::mutex> lock(mu_);
      closed_ = true;
    }
    cv_.notify_all();
    helper_.join();
    while (add_next()) {
    }
    if (error_) std::rethrow_exception(error_);
  }

  GramAccumulator& acc_;
  std::mutex mu_, add_mu_;
  std::condition_variable cv_;
  std::deque<Block> queue_;
  std::vector<Block> pool_;
  bool closed_ = false;
  std::atomic<bool> abandon_{false};
  std::exception_ptr error_;
  std::thread helper_;  // last: started once the rest is built
};

// The free-run training rounds of one reservoir (trainer.h), from the fitted readout `rr` and the
// teacher-forced Gram statistics `tf` (finished; x(t+1) of every step of run r in tf_states[r]).
// `scratch` accumulates one round's rows. Returns the last solve; adds the rows used to *rows.
// exclude_fold >= 0 (a CV candidate): the runs and Gram groups of that fold take no part.
RidgeResult free_run_training(const Reservoir& res, const std::vector<TrainingRun>& runs, const TrainOptions& options,
                              bool use_cv, int bias_col, const GramAccumulator& tf,
                              const std::vector<std::vector<double>>& tf_states, GramAccumulator& scratch,
                              RidgeResult rr, const std::string& field, ExecutionContext& ctx, std::int64_t* rows,
                              ReadoutWorkspace& ws, int exclude_fold = -1) {
  const FreeRunTrainingOptions& frt = options.free_run_training;
  const int n = res.params.size, m = tf.outputs(), nr = static_cast<int>(runs.size()), f = tf.features();
  // per group: the teacher-forced rows and every round so far (the worker's buffers)
  std::vector<GramStats*> total(tf.groups(), nullptr);
  for (int g = 0; g < tf.groups(); ++g)
    if (g != exclude_fold) *(total[g] = &ws.stats(ReadoutWorkspace::kRoundsGroups + g, f, m)) = tf.group(g);
  GramStats& all = ws.stats(ReadoutWorkspace::kRoundsAll, f, m);
  const double lambda = rr.lambda;
  for (int round = 1; round <= frt.rounds; ++round) {
    const Readout current = trained_readout(options, rr.w_out, lambda);
    // one free run from every anchor of every training run, all in one batch
    std::vector<RunSpec> specs;
    std::vector<int> spec_group;
    for (int r = 0; r < nr; ++r) {
      if (exclude_fold >= 0 && runs[r].fold == exclude_fold) continue;
      const int end = resolved_end(runs[r].seq, runs[r].t_end);
      int i = 0;
      for (int anchor = runs[r].t_begin + runs[r].washout; anchor < end; anchor += frt.anchor_every, ++i) {
        RunSpec s;
        s.seq = runs[r].seq;
        s.run_id = make_key(kStreamFreeRunTraining, runs[r].run_id, static_cast<std::uint64_t>(round),
                            static_cast<std::uint64_t>(i));
        s.t_begin = anchor;
        s.t_end = std::min(end, anchor + frt.horizon);
        s.mode = RunMode::kFree;  // y(anchor) = y_d(anchor), then the readout's own outputs
        s.noise = training_noise(res.params, s.mode);
        s.x0 = anchor == runs[r].t_begin
                   ? nullptr
                   : tf_states[r].data() + static_cast<std::size_t>(anchor - runs[r].t_begin - 1) * n;
        s.readout = &current;
        specs.push_back(s);
        spec_group.push_back(use_cv ? runs[r].fold : 0);
      }
    }
    scratch.reset();
    run_reservoir(res, specs, gram_sink_options(options, scratch, [&](int b) { return spec_group[b]; }), ctx);
    scratch.finish();
    // every row so far, then the same λ
    all.set_zero();
    for (int g = 0; g < scratch.groups(); ++g) {
      if (g == exclude_fold) continue;
      if (!scratch.group(g).xtx.diagonal().allFinite() || !scratch.group(g).xty.allFinite())
        throw Error(ErrorCode::kNumerical, field,
                    "round " + std::to_string(round) +
                        ": a free run diverged (non-finite states or outputs); raise the ridge λ or shorten "
                        "free_run_training.horizon");
      *total[g] += scratch.group(g);
      all += *total[g];
      *rows += scratch.group(g).count;
    }
    rr = ws.solver(f, m, options.ridge.backend).solve(all, lambda, options.ridge.penalise_bias ? -1 : bias_col, options.ridge.jitter,
                      join_field(field, "ridge"));
  }
  return rr;
}

// The end of run f's steps [t_begin, t_end) on seq, checked to be a range of the sequence.
int checked_end(const SequenceView& seq, int t_begin, int t_end, const std::string& f) {
  const int end = resolved_end(seq, t_end);
  if (t_begin < 0 || end <= t_begin || end > seq.length - 1)
    throw Error(join_field(f, "t_end"), "the run needs t_begin < t_end <= T-1");
  return end;
}

// Checks the training runs (ranges, washouts, folds) and that every CV fold has a run.
void check_training_runs(const std::vector<TrainingRun>& runs, bool use_cv, int groups) {
  std::vector<int> runs_per_fold(groups, 0);
  for (int r = 0; r < static_cast<int>(runs.size()); ++r) {
    const TrainingRun& tr = runs[r];
    const std::string f = index_field("runs", r);
    const int end = checked_end(tr.seq, tr.t_begin, tr.t_end, f);
    if (tr.washout < 0 || tr.washout >= end - tr.t_begin)
      throw Error(join_field(f, "washout"), "must be in [0, steps of the run)");
    if (use_cv) {
      if (tr.fold < 0 || tr.fold >= groups)
        throw Error(join_field(f, "fold"), "must be in [0, " + std::to_string(groups) + ")");
      ++runs_per_fold[tr.fold];
    }
  }
  for (int g = 0; use_cv && g < groups; ++g)
    if (runs_per_fold[g] == 0) throw Error("train.cv.folds", "fold " + std::to_string(g) + " has no training run");
}

// The checks of evaluate()'s runs (nk reservoirs).
void check_eval_runs(const std::vector<EvalRun>& runs, int nk) {
  if (runs.empty()) throw Error("runs", "at least one run is needed");
  for (int r = 0; r < static_cast<int>(runs.size()); ++r) {
    const EvalRun& e = runs[r];
    const std::string f = index_field("runs", r);
    const int end = checked_end(e.seq, e.t_begin, e.t_end, f);
    if (e.warmup < 0 || e.warmup >= end - e.t_begin) throw Error(join_field(f, "warmup"), "must be in [0, steps)");
    if (e.mode == RunMode::kMixed) throw Error(join_field(f, "mode"), "must be teacher-forced or free");
    if (!e.x0.empty() && static_cast<int>(e.x0.size()) != nk)
      throw Error(join_field(f, "x0"), "needs one state per reservoir (or none)");
  }
}

// x(t_begin) of test run e on reservoir k (null: zeros)
const double* eval_x0(const EvalRun& e, int k) { return e.x0.empty() ? nullptr : e.x0[k]; }

// The teacher-forced warm-up of test run e on a reservoir with params p: x(t_begin + warmup) into warm.
RunSpec warmup_spec(const EvalRun& e, const ReservoirParams& p, const double* x0, double* warm) {
  RunSpec s;
  s.seq = e.seq;
  s.run_id = e.run_id;
  s.t_begin = e.t_begin;
  s.t_end = e.t_begin + e.warmup;
  s.mode = RunMode::kTeacherForced;
  s.noise = e.noise && training_noise(p, s.mode);
  s.x0 = x0;
  s.emit_features = false;
  s.final_state = warm;
  return s;
}

// The scored part of test run e (after its warm-up) from x0, with readout r.
RunSpec scored_spec(const EvalRun& e, const ReservoirParams& p, const Readout* r, const double* x0) {
  RunSpec s;
  s.seq = e.seq;
  s.run_id = e.run_id;
  s.t_begin = e.t_begin + e.warmup;
  s.t_end = resolved_end(e.seq, e.t_end);
  s.mode = e.mode;
  s.noise = e.noise && training_noise(p, s.mode);
  s.x0 = x0;
  s.readout = r;
  s.emit_features = false;
  return s;
}

// One reservoir's EvalResult from its scored runs and their row-major predictions.
EvalResult eval_result(const std::vector<RunSpec>& scored, const std::vector<std::vector<double>>& pred, int m) {
  const int nr = static_cast<int>(scored.size());
  EvalResult out;
  out.predictions.resize(nr);
  out.desired.resize(nr);
  std::int64_t total = 0;
  for (const RunSpec& s : scored) total += s.t_end - s.t_begin;
  Eigen::MatrixXd all_p(total, m), all_d(total, m);
  Eigen::Index row = 0;
  for (int r = 0; r < nr; ++r) {
    const RunSpec& s = scored[r];
    const int steps = s.t_end - s.t_begin;
    Eigen::MatrixXd& p = out.predictions[r];
    Eigen::MatrixXd& d = out.desired[r];
    p.resize(steps, m);
    d.resize(steps, m);
    for (int i = 0; i < steps; ++i)
      for (int o = 0; o < m; ++o) {
        p(i, o) = pred[r][static_cast<std::size_t>(i) * m + o];
        d(i, o) = s.seq.y_at(static_cast<std::size_t>(s.t_begin + i + 1), o, m);
      }
    all_p.middleRows(row, steps) = p;
    all_d.middleRows(row, steps) = d;
    row += steps;
  }
  out.metrics = compute_errors(all_p, all_d, index_field("runs", 0));
  return out;
}

bool same_sequence(const SequenceView& a, const SequenceView& b) {
  return a.u == b.u && a.y == b.y && a.length == b.length && a.u_f32 == b.u_f32 && a.y_f32 == b.y_f32 &&
         a.y_first == b.y_first;
}

// train_evaluate(): the test runs of one reservoir that ride along its harvest (trainer.h). The
// teacher-forced test runs are whole teacher-forced columns of the harvest whose states are kept;
// a free run's warm-up is a column too, or, when a teacher-forced test run starts the same way
// (the same sequence, start, run id, noise and x0, at least as long), that run's state after as
// many steps. After the fit, the teacher-forced predictions are the readout on the kept states
// (predict_teacher_forced: the runner's sums) and the free runs go from their warm states, all
// of this reservoir's in one batch: the steps and sums evaluate() does, so the same numbers.
class FusedEvaluation {
 public:
  explicit FusedEvaluation(const std::vector<EvalRun>& runs, Precision precision)
      : runs_(runs), precision_(precision), warm_from_(runs.size(), -1) {
    for (std::size_t r = 0; r < runs.size(); ++r) {
      const EvalRun& e = runs[r];
      if (e.mode != RunMode::kFree || e.warmup == 0) continue;
      for (std::size_t q = 0; q < runs.size() && warm_from_[r] < 0; ++q) {
        const EvalRun& f = runs[q];
        if (f.mode == RunMode::kTeacherForced && same_sequence(f.seq, e.seq) && f.t_begin == e.t_begin &&
            f.run_id == e.run_id && f.noise == e.noise && f.x0 == e.x0 &&
            resolved_end(f.seq, f.t_end) - f.t_begin >= e.warmup)
          warm_from_[r] = static_cast<int>(q);
      }
    }
  }

  // bytes of the states kept for a reservoir of n units (at most kMaxFusedStateBytes to fuse)
  double state_bytes(int n) const {
    double b = 0;
    for (const EvalRun& e : runs_)
      if (e.mode == RunMode::kTeacherForced)
        b += static_cast<double>(resolved_end(e.seq, e.t_end) - e.t_begin) * n * sizeof(double);
    return b;
  }

  // the columns of reservoir k's harvest (after its training columns); the buffers of the
  // previous reservoir are reused (every row of the kept states is written by the run)
  void add_columns(const Reservoir& res, int k, std::vector<RunSpec>& harvest) {
    const ReservoirParams& p = res.params;
    const int n = p.size;
    states_.resize(runs_.size());
    warm_.resize(runs_.size());
    for (std::size_t r = 0; r < runs_.size(); ++r) {
      const EvalRun& e = runs_[r];
      if (e.mode == RunMode::kTeacherForced) {
        const int end = resolved_end(e.seq, e.t_end);
        states_[r].resize(static_cast<std::size_t>(end - e.t_begin) * n);
        RunSpec s = warmup_spec(e, p, eval_x0(e, k), nullptr);
        s.t_end = end;
        s.states = states_[r].data();
        harvest.push_back(s);
      } else if (e.warmup > 0 && warm_from_[r] < 0) {
        warm_[r].assign(static_cast<std::size_t>(n), 0.0);
        harvest.push_back(warmup_spec(e, p, eval_x0(e, k), warm_[r].data()));
      }
    }
  }

  // after the fit: reservoir k's results with readout r
  EvalResult finish(const Reservoir& res, int k, const Readout& readout, ExecutionContext& ctx) {
    const ReservoirParams& p = res.params;
    const int n = p.size, m = p.outputs, nr = static_cast<int>(runs_.size());
    std::vector<RunSpec> scored(nr), free_runs;
    std::vector<std::vector<double>> pred(nr);
    for (int r = 0; r < nr; ++r) {
      const EvalRun& e = runs_[r];
      const double* x0 = eval_x0(e, k);
      if (e.warmup > 0)
        x0 = warm_from_[r] >= 0 ? states_[warm_from_[r]].data() + static_cast<std::size_t>(e.warmup - 1) * n
                                : e.mode == RunMode::kTeacherForced ? nullptr : warm_[r].data();
      scored[r] = scored_spec(e, p, &readout, x0);
      const int steps = scored[r].t_end - scored[r].t_begin;
      pred[r].resize(static_cast<std::size_t>(steps) * m);
      if (e.mode == RunMode::kTeacherForced) {
        predict_teacher_forced(res, readout, e.seq, scored[r].t_begin, steps,
                               states_[r].data() + static_cast<std::size_t>(e.warmup) * n, precision_, pred[r].data());
      } else {
        free_runs.push_back(scored[r]);
        free_runs.back().predictions = pred[r].data();
      }
    }
    if (!free_runs.empty()) {
      RunOptions ro;
      ro.precision = precision_;
      run_reservoir(res, free_runs, ro, ctx);  // nested inside the work item: serially on this thread
    }
    return eval_result(scored, pred, m);
  }

 private:
  const std::vector<EvalRun>& runs_;
  Precision precision_;
  std::vector<int> warm_from_;                // per run: the teacher-forced run giving its warm state
  std::vector<std::vector<double>> states_;   // per teacher-forced run: x(t+1) of every step
  std::vector<std::vector<double>> warm_;     // per free run with its own warm-up column: its warm state
};

// What the stages of one reservoir's training share (one work item of train()).
struct ReservoirTraining {
  const Reservoir& res;
  const std::vector<TrainingRun>& runs;
  const TrainOptions& options;
  ExecutionContext& ctx;
  int features, m, groups, bias_col;
  bool use_cv, free_run_cv;
  std::string field;                             // "reservoirs[k]"
  GramAccumulator& acc;                          // the teacher-forced Gram statistics
  ReadoutWorkspace& ws;                          // the worker's ridge and statistics buffers
  std::unique_ptr<GramAccumulator>& scratch;     // the worker's accumulator of free-run rounds
  std::vector<Eigen::VectorXd>& warm;            // free-run CV: x where each run's features start
  std::vector<std::vector<double>> tf_states;    // free-run training: x(t+1) of every step, per run
  FusedEvaluation* eval = nullptr;               // train_evaluate(): the test runs riding along
  int index = 0;                                 // k of reservoirs[k]

  GramAccumulator& round_scratch() {
    if (!scratch || scratch->features() != features) scratch = std::make_unique<GramAccumulator>(features, m, groups);
    return *scratch;
  }
};

// Stage 1, harvest: the teacher-forced runs with the state noise, main columns first (so
// FeatureBlock::run indexes runs), their feature rows into t.acc grouped by fold. The states a
// test or a validation continues from are noise-free: the final states (keep_final_states) and,
// for free-run CV, the state where a held-out run's features start (zeros without washout). With
// state noise they come from a noise-free teacher-forced column of each run after the main ones
// (to t_end, or only through the washout); without, from the main run itself (the same numbers).
void harvest(ReservoirTraining& t, TrainedReadout& out, bool pipelined) {
  const TrainOptions& options = t.options;
  const int nr = static_cast<int>(t.runs.size());
  const bool rounds = options.free_run_training.rounds > 0;
  std::vector<RunSpec> harvest, clean;
  t.tf_states.assign(rounds ? nr : 0, {});  // x(t+1) of every step: the anchors
  for (int r = 0; r < nr; ++r) {
    const TrainingRun& run = t.runs[r];
    RunSpec s;
    s.seq = run.seq;
    s.run_id = run.run_id;
    s.t_begin = run.t_begin;
    s.t_end = run.t_end;
    s.washout = run.washout;
    s.mode = RunMode::kTeacherForced;
    s.noise = training_noise(t.res.params, s.mode) && t.res.params.state_noise > 0.0;
    RunSpec c = s;  // what a test or a validation starts from
    c.noise = false;
    c.emit_features = false;
    if (options.keep_final_states) c.final_state = out.final_states[r].data();
    if (t.free_run_cv && run.washout > 0) c.washout_state = t.warm[r].data();
    if (rounds) {
      t.tf_states[r].resize(static_cast<std::size_t>(resolved_end(run.seq, run.t_end) - run.t_begin) * t.res.params.size);
      s.states = t.tf_states[r].data();
    }
    if (!s.noise) {
      s.final_state = c.final_state;
      s.washout_state = c.washout_state;
    } else if (c.final_state != nullptr || c.washout_state != nullptr) {
      if (c.final_state == nullptr) c.t_end = run.t_begin + run.washout;  // the washout is enough
      clean.push_back(c);
    }
    harvest.push_back(s);
  }
  harvest.insert(harvest.end(), clean.begin(), clean.end());
  if (t.eval != nullptr) t.eval->add_columns(t.res, t.index, harvest);
  const bool use_cv = t.use_cv;
  const std::vector<TrainingRun>& runs = t.runs;
  auto group_of = [&](int b) { return use_cv ? runs[b].fold : 0; };
  RunOptions ro = gram_sink_options(options, t.acc, group_of);
  std::int64_t rows = 0;  // feature rows the harvest makes
  for (const TrainingRun& run : runs) rows += resolved_end(run.seq, run.t_end) - run.t_begin - run.washout;
  std::optional<GramPipeline> pipe;
  if (pipelined && rows >= 4LL * options.block_rows) {
    try {
      pipe.emplace(t.acc);
    } catch (const std::system_error&) {  // no thread to be had (a process limit): the inline sink
    }
  }
  if (pipe) {
    ro.sink = [&pipe, group_of](const FeatureBlock& b) { pipe->push(b, group_of(b.run)); };
    run_reservoir(t.res, harvest, ro, t.ctx);
    pipe->finish();
    return;
  }
  run_reservoir(t.res, harvest, ro, t.ctx);  // nested inside this item: runs serially on this thread
}

// Free-run CV: the validator that runs every (λ, fold) candidate free on the held-out runs of its
// fold, all in one batched runner call, and scores it by the variance-normalised error (with
// free_run_training.validate_candidates, each candidate first gets the rounds on its training folds).
CandidateValidator free_run_validator(ReservoirTraining& t) {
  return [&t](const std::vector<CvCandidate>& cands_in, Eigen::MatrixXd& mse, Eigen::MatrixXd& nmse) {
    const TrainOptions& options = t.options;
    const FreeRunTrainingOptions& frt = options.free_run_training;
    const std::vector<TrainingRun>& runs = t.runs;
    const int nr = static_cast<int>(runs.size()), m = t.m;
    // free_run_training.validate_candidates: every candidate gets the rounds on its own training folds first
    std::vector<CvCandidate> trained;
    std::vector<char> diverged(cands_in.size(), 0);  // its rounds diverged: scores +inf
    if (frt.rounds > 0 && frt.validate_candidates) {
      trained = cands_in;
      GramAccumulator& scratch = t.round_scratch();
      for (std::size_t ci = 0; ci < trained.size(); ++ci) {
        CvCandidate& c = trained[ci];
        RidgeResult start;
        start.w_out = c.w_out;
        start.lambda = options.cv.lambdas[c.lambda_index];
        std::int64_t unused = 0;
        try {
          c.w_out = free_run_training(t.res, runs, options, t.use_cv, t.bias_col, t.acc, t.tf_states, scratch,
                                      std::move(start), join_field(t.field, "free_run_training"), t.ctx, &unused,
                                      t.ws, c.fold)
                        .w_out;
        } catch (const Error& e) {
          if (e.code() != ErrorCode::kNumerical) throw;
          diverged[ci] = 1;  // keeps the teacher-forced fit for the (discarded) free run
        }
      }
    }
    const std::vector<CvCandidate>& cands = trained.empty() ? cands_in : trained;
    std::vector<Readout> readouts(cands.size());
    std::vector<RunSpec> specs;
    std::vector<std::pair<int, int>> who;  // (candidate, run) of each column
    std::vector<std::vector<double>> pred;
    for (std::size_t c = 0; c < cands.size(); ++c) {
      readouts[c] = trained_readout(options, cands[c].w_out, options.cv.lambdas[cands[c].lambda_index]);
      for (int r = 0; r < nr; ++r) {
        if (runs[r].fold != cands[c].fold) continue;
        RunSpec s;
        s.seq = runs[r].seq;
        s.run_id = runs[r].run_id;
        s.t_begin = runs[r].t_begin + runs[r].washout;
        const int end = resolved_end(runs[r].seq, runs[r].t_end);
        s.t_end = options.free_run_steps > 0 ? std::min(end, s.t_begin + options.free_run_steps) : end;
        s.mode = RunMode::kFree;
        s.x0 = t.warm[r].data();
        s.readout = &readouts[c];
        s.emit_features = false;
        specs.push_back(s);
        who.emplace_back(static_cast<int>(c), r);
      }
    }
    pred.resize(specs.size());
    for (std::size_t i = 0; i < specs.size(); ++i) {
      pred[i].resize(static_cast<std::size_t>(specs[i].t_end - specs[i].t_begin) * m);
      specs[i].predictions = pred[i].data();
    }
    RunOptions fo;
    fo.precision = options.precision;
    fo.cancel = options.cancel;
    run_reservoir(t.res, specs, fo, t.ctx);
    // errors per candidate, variance of the scored targets per fold
    std::vector<Moments> fold_moments(t.groups, Moments(m));
    mse.setZero();
    std::vector<std::int64_t> count(cands.size(), 0);
    std::vector<double> yd(static_cast<std::size_t>(m));
    for (std::size_t i = 0; i < specs.size(); ++i) {
      const int c = who[i].first, fold = cands[c].fold;
      const int steps = specs[i].t_end - specs[i].t_begin;
      for (int s = 0; s < steps; ++s) {
        const std::size_t t = static_cast<std::size_t>(specs[i].t_begin + s + 1);
        for (int o = 0; o < m; ++o) {
          yd[static_cast<std::size_t>(o)] = specs[i].seq.y_at(t, o, m);
          const double d = pred[i][static_cast<std::size_t>(s) * m + o] - yd[static_cast<std::size_t>(o)];
          mse(c, o) += d * d;
        }
        // the scored targets of a fold are the same for every λ: count them once
        if (cands[c].lambda_index == 0) fold_moments[fold].add(yd.data(), m);
      }
      count[c] += steps;
    }
    for (std::size_t c = 0; c < cands.size(); ++c) {
      const Eigen::VectorXd var = fold_moments[cands[c].fold].variance();
      for (int o = 0; o < m; ++o) {
        mse(c, o) = diverged[c] ? std::numeric_limits<double>::infinity() : mse(c, o) / static_cast<double>(count[c]);
        nmse(c, o) = diverged[c] ? std::numeric_limits<double>::infinity() : nmse_of(mse(c, o), var(o));
      }
    }
  };
}

// Stage 2, fit: ridge with the fixed λ, or λ by CV (Gram or free-run validation) and the refit.
RidgeResult fit(ReservoirTraining& t, TrainedReadout& tr) {
  const TrainOptions& options = t.options;
  GramAccumulator& a = t.acc;
  if (!t.use_cv) {
    return t.ws.solver(a.features(), t.m, options.ridge.backend).solve(a.group(0), options.ridge.lambda, options.ridge.penalise_bias ? -1 : t.bias_col,
                        options.ridge.jitter, join_field(t.field, "ridge"));
  }
  CandidateValidator validator;
  if (t.free_run_cv) validator = free_run_validator(t);
  CvOptions cv = options.cv;
  // serial inside this work item: one set of buffers for every fold
  CvResult r = cross_validate(a, cv, options.ridge, t.bias_col, validator, nullptr, t.field, &t.ws);
  tr.cross_validated = true;
  tr.cv = std::move(r.report);
  return std::move(r.readout);
}

// Stage 4, the teacher-forced training error over all groups: the Gram sums are additive, so
// combine per group.
void training_error(const GramAccumulator& a, int m, TrainedReadout& tr) {
  tr.samples = 0;
  tr.train_mse = Eigen::VectorXd::Zero(m);
  Eigen::VectorXd y_sum = Eigen::VectorXd::Zero(m), y_sq = Eigen::VectorXd::Zero(m);
  for (int g = 0; g < a.groups(); ++g) {
    const GramStats& gs = a.group(g);
    tr.samples += gs.count;
    tr.train_mse += gram_mse(gs, tr.readout.w_out) * static_cast<double>(gs.count);
    y_sum += gs.y_sum;
    y_sq += gs.yty.diagonal();
  }
  const double n_all = static_cast<double>(tr.samples);
  tr.train_mse /= n_all;
  Eigen::VectorXd var = (y_sq / n_all - (y_sum / n_all).cwiseAbs2()).cwiseMax(0.0);
  tr.train_nmse = mean_nmse(tr.train_mse, var);
}

}  // namespace

namespace {

// train(), and with `eval` (train_evaluate()'s fused path) each reservoir's test results into *eval_out
std::vector<TrainedReadout> train_impl(ExecutionContext& ctx, const std::vector<const Reservoir*>& reservoirs,
                                       const std::vector<TrainingRun>& runs, const TrainOptions& options,
                                       const std::vector<EvalRun>* eval, std::vector<EvalResult>* eval_out) {
  options.validate("train");
  check_reservoirs(reservoirs);
  if (runs.empty()) throw Error("runs", "at least one training run is needed");
  const int nk = static_cast<int>(reservoirs.size()), nr = static_cast<int>(runs.size());
  const int m = reservoirs[0]->params.outputs, ni = reservoirs[0]->params.inputs;
  const bool use_cv = !options.cv.lambdas.empty();
  const bool free_run_cv = use_cv && options.cv.validation == CvOptions::Validation::kFreeRun;
  const int groups = use_cv ? options.cv.folds : 1;
  check_training_runs(runs, use_cv, groups);

  // warm states (free-run CV), final states
  std::vector<TrainedReadout> out(nk);
  std::vector<std::vector<Eigen::VectorXd>> warm(nk);
  for (int k = 0; k < nk; ++k) {
    const int n = reservoirs[k]->params.size;
    if (free_run_cv) warm[k].assign(nr, Eigen::VectorXd::Zero(n));
    if (options.keep_final_states) out[k].final_states.assign(nr, Eigen::VectorXd::Zero(n));
  }

  // One work item per reservoir does all of its training: harvest -> Gram -> CV/ridge -> rounds.
  // The Gram accumulator (F x F per fold) belongs to the worker and is reused by its next
  // reservoir, so its memory stays hot instead of nk accumulators being first touched at once.
  // Likewise the ridge solver and the F x F statistics of CV and free-run training (ReadoutWorkspace).
  std::vector<std::unique_ptr<GramAccumulator>> workspace(ctx.threads()), frt_workspace(ctx.threads());
  std::vector<ReadoutWorkspace> readout_ws(ctx.threads());
  std::vector<std::unique_ptr<FusedEvaluation>> fused_ws(ctx.threads());  // train_evaluate(): the kept states
  // one reservoir and an idle worker: its harvest and its Gram run side by side (GramPipeline)
  const bool pipelined = nk == 1 && ctx.threads() >= 2;
  ctx.parallel_for(nk, [&](std::size_t ki, int worker) {
    const int k = static_cast<int>(ki);
    const Reservoir& res = *reservoirs[k];
    const int features = options.features.count(res.params.size, ni, m);
    std::unique_ptr<GramAccumulator>& acc = workspace[worker];
    if (!acc || acc->features() != features) acc = std::make_unique<GramAccumulator>(features, m, groups);
    else acc->reset();
    ReservoirTraining t{res, runs, options, ctx, features, m, groups, bias_column(options.features, res.params.size, ni, m),
                        use_cv, free_run_cv, index_field("reservoirs", k), *acc, readout_ws[worker], frt_workspace[worker], warm[k], {}};
    std::unique_ptr<FusedEvaluation>& fused = fused_ws[worker];  // its buffers reused by the worker's next reservoir
    if (eval != nullptr && !fused) fused = std::make_unique<FusedEvaluation>(*eval, options.precision);
    t.eval = fused.get();
    t.index = k;
    TrainedReadout& tr = out[k];

    harvest(t, tr, pipelined);     // 1. teacher-forced harvest into the Gram statistics
    acc->finish();
    RidgeResult rr = fit(t, tr);   // 2. CV and ridge
    // 3. free-run training rounds (trainer.h)
    tr.free_run_training_samples = 0;
    if (options.free_run_training.rounds > 0)
      rr = free_run_training(res, runs, options, use_cv, t.bias_col, *acc, t.tf_states, t.round_scratch(),
                             std::move(rr), join_field(t.field, "free_run_training"), ctx,
                             &tr.free_run_training_samples, t.ws);
    tr.readout = trained_readout(options, std::move(rr.w_out), rr.lambda);
    tr.jitter = rr.jitter;
    training_error(*acc, m, tr);   // 4. teacher-forced training error
    if (fused) (*eval_out)[k] = fused->finish(res, k, tr.readout, ctx);  // 5. the fused test runs
  });
  return out;
}

}  // namespace

std::vector<TrainedReadout> train(ExecutionContext& ctx, const std::vector<const Reservoir*>& reservoirs,
                                  const std::vector<TrainingRun>& runs, const TrainOptions& options) {
  return train_impl(ctx, reservoirs, runs, options, nullptr, nullptr);
}

std::vector<TrainedReadout> train_evaluate(ExecutionContext& ctx, const std::vector<const Reservoir*>& reservoirs,
                                           const std::vector<TrainingRun>& runs, const TrainOptions& options,
                                           const std::vector<EvalRun>& eval_runs, Precision eval_precision,
                                           std::vector<EvalResult>& results) {
  options.validate("train");
  check_reservoirs(reservoirs);
  check_eval_runs(eval_runs, static_cast<int>(reservoirs.size()));
  results.assign(reservoirs.size(), EvalResult{});
  // fused when the test runs step in the training's precision and their kept states are small;
  // otherwise the two calls (the same numbers)
  bool fuse = eval_precision == options.precision;
  const FusedEvaluation plan(eval_runs, eval_precision);
  for (const Reservoir* r : reservoirs) fuse = fuse && plan.state_bytes(r->params.size) <= kMaxFusedStateBytes;
  if (fuse) return train_impl(ctx, reservoirs, runs, options, &eval_runs, &results);
  std::vector<TrainedReadout> tr = train(ctx, reservoirs, runs, options);
  std::vector<const Readout*> ro;
  for (const TrainedReadout& t : tr) ro.push_back(&t.readout);
  results = evaluate(ctx, reservoirs, ro, eval_runs, eval_precision);
  return tr;
}

std::vector<EvalResult> evaluate(ExecutionContext& ctx, const std::vector<const Reservoir*>& reservoirs,
                                 const std::vector<const Readout*>& readouts, const std::vector<EvalRun>& runs,
                                 Precision precision) {
  check_reservoirs(reservoirs);
  const int nk = static_cast<int>(reservoirs.size()), nr = static_cast<int>(runs.size());
  if (static_cast<int>(readouts.size()) != nk) throw Error("readouts", "needs one readout per reservoir");
  check_eval_runs(runs, nk);
  const int m = reservoirs[0]->params.outputs;
  for (int k = 0; k < nk; ++k) {
    if (readouts[k] == nullptr) throw Error(index_field("readouts", k), "is null");
    const int f = readouts[k]->features.count(reservoirs[k]->params.size, reservoirs[k]->params.inputs, m);
    if (readouts[k]->w_out.rows() != m || readouts[k]->w_out.cols() != f)
      throw Error(join_field(index_field("readouts", k), "w_out"), "shape does not match the reservoir and features");
  }

  // 1. teacher-forced warm-up columns give x(t_begin + warmup)
  std::vector<std::vector<Eigen::VectorXd>> warm(nk);
  bool any_warm = false;
  std::vector<ReservoirRuns> wb(nk);
  for (int k = 0; k < nk; ++k) {
    wb[k].reservoir = reservoirs[k];
    warm[k].assign(nr, Eigen::VectorXd());
    for (int r = 0; r < nr; ++r) {
      if (runs[r].warmup == 0) continue;
      any_warm = true;
      warm[k][r] = Eigen::VectorXd::Zero(reservoirs[k]->params.size);
      wb[k].runs.push_back(warmup_spec(runs[r], reservoirs[k]->params, eval_x0(runs[r], k), warm[k][r].data()));
    }
  }
  RunOptions ro;
  ro.precision = precision;
  if (any_warm) run_batch(wb, ro, ctx);

  // 2. scored runs, predictions row-major into pred
  std::vector<ReservoirRuns> batch(nk);
  std::vector<std::vector<std::vector<double>>> pred(nk, std::vector<std::vector<double>>(nr));
  for (int k = 0; k < nk; ++k) {
    batch[k].reservoir = reservoirs[k];
    for (int r = 0; r < nr; ++r) {
      const EvalRun& e = runs[r];
      RunSpec s = scored_spec(e, reservoirs[k]->params, readouts[k], e.warmup > 0 ? warm[k][r].data() : eval_x0(e, k));
      pred[k][r].resize(static_cast<std::size_t>(s.t_end - s.t_begin) * m);
      s.predictions = pred[k][r].data();
      batch[k].runs.push_back(s);
    }
  }
  run_batch(batch, ro, ctx);

  std::vector<EvalResult> out(nk);
  for (int k = 0; k < nk; ++k) out[k] = eval_result(batch[k].runs, pred[k], m);
  return out;
}

}  // namespace rcnav::esn
