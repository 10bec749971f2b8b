// engine/src/esn/run.cc — the batched runner (see run.h for the model, the layout and the modes).
//
// run_batch validates the whole batch first (run_validate.cc), then runs each reservoir's runs as
// one work item with the kernel set dispatched for this CPU (run_dispatch.cc). Per reservoir
// (ReservoirRun): the weights are packed into the step product's operator (run_step.cc), the
// readouts of the runs into one matrix (run_readout.cc), and the step buffers and per-run feature
// buffers are allocated; then all runs advance together, one step at a time, through the stages
// of ReservoirRun::advance and ReservoirRun::deliver. Nothing is allocated in the step loop.
#include "rcnav/esn/run.h"

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <type_traits>

#ifdef __AVX__
#include <immintrin.h>
#endif

#include "rcnav/core/error.h"
#include "rcnav/core/rng.h"
#include "rcnav/esn/kernels.h"
#include "rcnav/esn/vmath.h"
#include "run_dispatch.h"
#include "run_readout.h"
#include "run_step.h"
#include "run_validate.h"

namespace rcnav::esn {
namespace {

constexpr int kCancelEvery = 64;  // steps between polls of the cancel flag

// what one run does, resolved once
struct RunState {
  int steps = 0;       // t_end - t_begin
  bool noise = false;  // state noise in this run
  bool emit = false;   // delivers feature rows
};

std::vector<RunState> run_states(const ReservoirParams& p, const std::vector<RunSpec>& runs,
                                 const RunOptions& opt) {
  std::vector<RunState> rs(runs.size());
  for (std::size_t b = 0; b < runs.size(); ++b) {
    const RunSpec& r = runs[b];
    rs[b].steps = resolved_end(r) - r.t_begin;
    rs[b].noise = r.noise && p.state_noise > 0.0;
    rs[b].emit = opt.sink && r.emit_features && r.washout < rs[b].steps;
  }
  return rs;
}

// Rows 0 .. n-1 of the four columns of a stacked state of four runs (z[j*4 + b]) into dst[b], n
// values each (null: run b is not wanted): a 4 x 4 transpose per four rows where the build has AVX,
// instead of four strided copies (the same values: copies only)
void transpose4(const double* __restrict z, int n, double* const* dst) {
  double* d[4];
  double sink[4];
  for (int b = 0; b < 4; ++b) d[b] = dst[b];
  int j = 0;
#ifdef __AVX__
  alignas(32) double scratch[4];
  for (; j + 4 <= n; j += 4) {
    const double* zj = z + static_cast<std::size_t>(j) * 4;
    const __m256d r0 = _mm256_loadu_pd(zj), r1 = _mm256_loadu_pd(zj + 4), r2 = _mm256_loadu_pd(zj + 8),
                  r3 = _mm256_loadu_pd(zj + 12);
    const __m256d t0 = _mm256_unpacklo_pd(r0, r1), t1 = _mm256_unpackhi_pd(r0, r1);
    const __m256d t2 = _mm256_unpacklo_pd(r2, r3), t3 = _mm256_unpackhi_pd(r2, r3);
    const __m256d c[4] = {_mm256_permute2f128_pd(t0, t2, 0x20), _mm256_permute2f128_pd(t1, t3, 0x20),
                          _mm256_permute2f128_pd(t0, t2, 0x31), _mm256_permute2f128_pd(t1, t3, 0x31)};
    for (int b = 0; b < 4; ++b) _mm256_storeu_pd(d[b] != nullptr ? d[b] + j : scratch, c[b]);
  }
#endif
  for (; j < n; ++j)
    for (int b = 0; b < 4; ++b) (d[b] != nullptr ? d[b][j] : sink[b]) = z[static_cast<std::size_t>(j) * 4 + b];
}

// The feature rows z(t) (laid out by RunOptions::features) and targets y_d(t+1) of the runs that
// emit them, buffered per run (allocated once) and delivered to the sink in blocks of up to
// block_rows rows, in step order.
template <class S>
class FeatureEmitter {
 public:
  FeatureEmitter(const ReservoirParams& p, const std::vector<RunSpec>& runs, const std::vector<RunState>& rs,
                 const RunOptions& opt, int reservoir_index)
      : runs_(runs), opt_(opt), reservoir_(reservoir_index), nb_(static_cast<int>(runs.size())), no_(p.outputs) {
    const int n = p.size, ni = p.inputs, no = p.outputs;
    const int u_row = n, y_row = n + ni, one_row = n + ni + no;
    cols_ = opt.features.count(n, ni, no);
    if (opt.features.state) for (int j = 0; j < n; ++j) rows_.push_back(j);
    if (opt.features.input) for (int j = 0; j < ni; ++j) rows_.push_back(u_row + j);
    if (opt.features.output) for (int j = 0; j < no; ++j) rows_.push_back(y_row + j);
    if (opt.features.bias) rows_.push_back(one_row);
    // all blocks on and one run: a feature row is the stacked column itself (one memcpy)
    copy_ = nb_ == 1 && cols_ == n + ni + no + 1;
    for (int c = 0; copy_ && c < cols_; ++c) copy_ = rows_[c] == c;
    state_block_ = opt.features.state ? n : 0;
    fbuf_.resize(nb_);
    tbuf_.resize(nb_);
    count_.assign(nb_, 0);
    start_.assign(nb_, 0);
    for (int b = 0; b < nb_; ++b) {
      if (!rs[b].emit) continue;
      const int cap = std::min(opt.block_rows, rs[b].steps - runs[b].washout);
      fbuf_[b].resize(static_cast<std::size_t>(cap) * cols_);
      tbuf_[b].resize(static_cast<std::size_t>(cap) * no);
    }
  }

  // the leading columns of a row that are the state block x (rows 0 .. N-1 of z, in order; 0
  // without state features)
  int state_block() const { return state_block_; }

  // where run b's next row goes (a caller may fill its state block before add(..., true))
  S* next_row(int b) { return fbuf_[b].data() + static_cast<std::size_t>(count_[b]) * cols_; }

  // row z(t) of run b from the stacked state z (rows x nb), its state block already in place when
  // state_done; delivers the block when it is full or when this is the run's last step
  void add(int b, int t, const S* z, bool last, bool state_done = false) {
    if (count_[b] == 0) start_[b] = t;
    S* frow = next_row(b);
    if (copy_) std::memcpy(frow, z, static_cast<std::size_t>(cols_) * sizeof(S));
    else
      for (int c = state_done ? state_block_ : 0; c < cols_; ++c)
        frow[c] = z[static_cast<std::size_t>(rows_[c]) * nb_ + b];
    double* trow = tbuf_[b].data() + static_cast<std::size_t>(count_[b]) * no_;
    const SequenceView& seq = runs_[b].seq;
    for (int o = 0; o < no_; ++o) trow[o] = seq.y_at(static_cast<std::size_t>(t + 1), o, no_);
    ++count_[b];
    if (count_[b] * static_cast<std::size_t>(cols_) == fbuf_[b].size() || last) flush(b);
  }

 private:
  void flush(int b) {
    if (count_[b] == 0) return;
    FeatureBlock fb;
    fb.reservoir = reservoir_;
    fb.run = b;
    fb.run_id = runs_[b].run_id;
    fb.t_begin = start_[b];
    fb.rows = count_[b];
    fb.cols = cols_;
    fb.stride = cols_;
    if constexpr (std::is_same_v<S, double>) {
      fb.precision = Precision::kDouble;
      fb.features_f64 = fbuf_[b].data();
    } else {
      fb.precision = Precision::kFloat;
      fb.features_f32 = fbuf_[b].data();
    }
    fb.targets = tbuf_[b].data();
    opt_.sink(fb);
    count_[b] = 0;
  }

  const std::vector<RunSpec>& runs_;
  const RunOptions& opt_;
  int reservoir_, nb_, no_;
  int cols_ = 0;                          // features.count(N, inputs, outputs)
  std::vector<int> rows_;                 // the stacked row of each feature column
  bool copy_ = false;
  int state_block_ = 0;                   // leading columns that are x
  std::vector<std::vector<S>> fbuf_;      // per run: up to block_rows feature rows
  std::vector<std::vector<double>> tbuf_;  // per run: their targets
  std::vector<int> count_, start_;        // per run: rows buffered, step t of the first
};

// One reservoir's runs (one work item): all B runs advance together, one step at a time.
template <class S>
class ReservoirRun {
 public:
  ReservoirRun(const kernels::KernelSet<S>& set, const Reservoir& res, const std::vector<RunSpec>& runs,
               const RunOptions& opt, int reservoir_index)
      : set_(set), p_(res.params), runs_(runs), opt_(opt),
        n_(p_.size), ni_(p_.inputs), no_(p_.outputs), nb_(static_cast<int>(runs.size())),
        rows_(n_ + ni_ + no_ + 1), u_row_(n_), y_row_(n_ + ni_), one_row_(n_ + ni_ + no_),
        block_(static_cast<std::size_t>(rows_) * nb_), nx_(static_cast<std::size_t>(n_) * nb_),
        product_(set, res, nb_), rs_(run_states(p_, runs, opt)), readout_(runs, p_),
        features_(p_, runs, rs_, opt, reservoir_index),
        cur_(block_ + kernels::kPackedSlack, S(0)), next_(block_ + kernels::kPackedSlack, S(0)),
        pre_(nx_), yhat_(static_cast<std::size_t>(no_) * nb_, 0.0) {
    for (const RunState& st : rs_) {
      max_steps_ = std::max(max_steps_, st.steps);
      any_noise_ = any_noise_ || st.noise;
    }
    if (any_noise_) noise_.resize(n_);
  }

  void run() {
    init_columns();
    for (int s = 0; s < max_steps_; ++s) {
      if (opt_.cancel != nullptr && s % kCancelEvery == 0 && opt_.cancel->load(std::memory_order_relaxed))
        throw Error(ErrorCode::kCancelled, "", "the run was cancelled");
      advance(s);
      deliver(s);
      cur_.swap(next_);
    }
  }

 private:
  S& at(Aligned<S>& state, int j, int b) const { return state[static_cast<std::size_t>(j) * nb_ + b]; }

  // initial stacked columns [x(t_begin); u(t_begin); y(t_begin); 1]
  void init_columns() {
    for (int b = 0; b < nb_; ++b) {
      const RunSpec& r = runs_[b];
      const int t = r.t_begin;
      if (r.x0 != nullptr)
        for (int j = 0; j < n_; ++j) at(cur_, j, b) = static_cast<S>(r.x0[j]);
      for (int j = 0; j < ni_; ++j) at(cur_, u_row_ + j, b) = static_cast<S>(r.seq.u_at(static_cast<std::size_t>(t), j, ni_));
      for (int o = 0; o < no_; ++o) {
        const bool forced = r.mode == RunMode::kTeacherForced ||
                            (r.mode == RunMode::kMixed && r.forced[o] != 0) || r.y0 == nullptr;
        const double v = forced ? r.seq.y_at(static_cast<std::size_t>(t), o, no_) : r.y0[o];
        at(cur_, y_row_ + o, b) = static_cast<S>(v);
      }
      at(cur_, one_row_, b) = S(1);
    }
  }

  // state noise of step s, per run keyed by (seed, run_id, t), added to dst (n x nb)
  void add_noise(int s, S* __restrict dst) {
    for (int b = 0; b < nb_; ++b) {
      if (!rs_[b].noise || s >= rs_[b].steps) continue;
      const int t = runs_[b].t_begin + s;
      vmath::normal(make_key(p_.seed, kStreamStateNoise, runs_[b].run_id, static_cast<std::uint64_t>(t)),
                    noise_.data(), static_cast<std::size_t>(n_));
      const S sigma = static_cast<S>(p_.state_noise);
      for (int j = 0; j < n_; ++j) dst[static_cast<std::size_t>(j) * nb_ + b] += sigma * noise_[j];
    }
  }

  // step s for all runs: next = z(t) = [x(t+1); u(t); y(t); 1] and yhat = yhat(t+1)
  void advance(int s) {
    // 1. pre-activations W s of x(t+1)
    product_.apply(cur_.data(), pre_.data());
    // 2. state noise: into the pre-activations (inside f) or, after step 3, into the new states
    const bool noise_inside = p_.state_noise_at == NoiseAt::kActivation;
    S* __restrict xn = next_.data();
    const S* __restrict xc = cur_.data();
    if (any_noise_ && noise_inside) add_noise(s, pre_.data());
    // 3. activation, leak
    if (p_.activation == Activation::kTanh) vmath::tanh(pre_.data(), xn, nx_);
    else std::memcpy(xn, pre_.data(), nx_ * sizeof(S));
    const double leak = p_.leak_rate;
    if (leak != 1.0) {
      const S a = static_cast<S>(leak), ca = static_cast<S>(1.0 - leak);
      for (std::size_t i = 0; i < nx_; ++i) xn[i] = ca * xc[i] + a * xn[i];
    }
    if (any_noise_ && !noise_inside) add_noise(s, xn);
    // 4. the rest of z(t): u(t), y(t), 1
    std::memcpy(next_.data() + nx_, cur_.data() + nx_, (block_ - nx_) * sizeof(S));
    // 5. predictions yhat(t+1) = Wout_b z(t)
    readout_.predict(set_, next_.data(), yhat_.data());
  }

  // step s, per run: its outputs and features, then the next step's u(t+1), y(t+1)
  void deliver(int s) {
    // four double runs: the state x of each run that keeps it this step (its feature row's state
    // block, else its kept states) in one transposing pass over the stacked state
    std::uint8_t state_done[4] = {0, 0, 0, 0};  // 1: the feature row's block, 2: the kept states
    if constexpr (std::is_same_v<S, double>) {
      if (nb_ == 4) {
        double* dst[4];
        bool any = false;
        for (int b = 0; b < 4; ++b) {
          const RunSpec& r = runs_[b];
          dst[b] = nullptr;
          if (s >= rs_[b].steps) continue;
          if (rs_[b].emit && s >= r.washout && features_.state_block() == n_) {
            dst[b] = features_.next_row(b);
            state_done[b] = 1;
          } else if (r.states != nullptr) {
            dst[b] = r.states + static_cast<std::size_t>(s) * n_;
            state_done[b] = 2;
          }
          any = any || dst[b] != nullptr;
        }
        if (any) transpose4(next_.data(), n_, dst);
      }
    }
    for (int b = 0; b < nb_; ++b) {
      const RunSpec& r = runs_[b];
      const RunState& st = rs_[b];
      if (s >= st.steps) continue;
      const int t = r.t_begin + s;
      const bool last = s == st.steps - 1;
      auto z = [&](int j) { return at(next_, j, b); };
      const std::uint8_t done = nb_ == 4 ? state_done[b] : 0;
      if (r.states != nullptr && done != 2) {
        double* out = r.states + static_cast<std::size_t>(s) * n_;
        for (int j = 0; j < n_; ++j) out[j] = static_cast<double>(z(j));
      }
      if (r.washout_state != nullptr && s == r.washout - 1)
        for (int j = 0; j < n_; ++j) r.washout_state[j] = static_cast<double>(z(j));
      if (r.predictions != nullptr)
        for (int o = 0; o < no_; ++o) r.predictions[static_cast<std::size_t>(s) * no_ + o] = yhat_[o * nb_ + b];
      if (r.predictions_f32 != nullptr)
        for (int o = 0; o < no_; ++o)
          r.predictions_f32[static_cast<std::size_t>(s) * no_ + o] = static_cast<float>(yhat_[o * nb_ + b]);
      if (st.emit && s >= r.washout) features_.add(b, t, next_.data(), last, done == 1);
      if (last) {
        if (r.final_state != nullptr)
          for (int j = 0; j < n_; ++j) r.final_state[j] = static_cast<double>(z(j));
        if (r.final_output != nullptr)
          for (int o = 0; o < no_; ++o) r.final_output[o] = yhat_[o * nb_ + b];
        // park the finished column at zero so it stays finite while the others run on
        for (int j = 0; j < rows_; ++j) at(next_, j, b) = S(0);
        continue;
      }
      for (int j = 0; j < ni_; ++j)
        at(next_, u_row_ + j, b) = static_cast<S>(r.seq.u_at(static_cast<std::size_t>(t + 1), j, ni_));
      for (int o = 0; o < no_; ++o) {
        const bool forced = r.mode == RunMode::kTeacherForced || (r.mode == RunMode::kMixed && r.forced[o] != 0);
        const double v = forced ? r.seq.y_at(static_cast<std::size_t>(t + 1), o, no_) : yhat_[o * nb_ + b];
        at(next_, y_row_ + o, b) = static_cast<S>(v);
      }
    }
  }

  const kernels::KernelSet<S>& set_;
  const ReservoirParams& p_;
  const std::vector<RunSpec>& runs_;
  const RunOptions& opt_;
  const int n_, ni_, no_, nb_;
  const int rows_, u_row_, y_row_, one_row_;  // the stacked column and where its blocks start
  const std::size_t block_, nx_;             // elements of a stacked state and of its x rows
  StepProduct<S> product_;
  const std::vector<RunState> rs_;
  const ReadoutWeights readout_;
  FeatureEmitter<S> features_;
  Aligned<S> cur_, next_;  // stacked states before and after the step (+ slack for the packed kernel)
  Aligned<S> pre_;         // pre-activations W s (n x nb)
  std::vector<double> yhat_;  // predictions (outputs x nb)
  std::vector<S> noise_;      // one run's draws
  int max_steps_ = 0;
  bool any_noise_ = false;
};

template <class S>
void run_reservoir_runs(KernelIsa isa, const Reservoir& res, const std::vector<RunSpec>& runs,
                        const RunOptions& opt, int reservoir_index) {
  if (runs.empty()) return;
  ReservoirRun<S>(kernel_set<S>(isa), res, runs, opt, reservoir_index).run();
}

}  // namespace

void run_batch_with(KernelIsa isa, const std::vector<ReservoirRuns>& batch, const RunOptions& options,
                    ExecutionContext& ctx) {
  require_kernel_isa(isa);
  validate_batch(batch, options);
  ctx.parallel_for(batch.size(), [&](std::size_t k) {
    const Reservoir& res = *batch[k].reservoir;
    if (options.precision == Precision::kFloat)
      run_reservoir_runs<float>(isa, res, batch[k].runs, options, static_cast<int>(k));
    else
      run_reservoir_runs<double>(isa, res, batch[k].runs, options, static_cast<int>(k));
  });
}

void run_batch(const std::vector<ReservoirRuns>& batch, const RunOptions& options,
               ExecutionContext& ctx) {
  run_batch_with(dispatched_kernel_isa(), batch, options, ctx);
}

void run_reservoir(const Reservoir& reservoir, const std::vector<RunSpec>& runs,
                   const RunOptions& options, ExecutionContext& ctx) {
  std::vector<ReservoirRuns> batch(1);
  batch[0].reservoir = &reservoir;
  batch[0].runs = runs;
  run_batch(batch, options, ctx);
}

namespace {

template <class S>
void predict_from_states(const Reservoir& res, const Readout& readout, const SequenceView& seq, int t_begin,
                         int steps, const double* states, double* predictions) {
  const ReservoirParams& p = res.params;
  const int n = p.size, ni = p.inputs, no = p.outputs, rows = n + ni + no + 1;
  std::vector<RunSpec> one(1);
  one[0].readout = &readout;
  const ReadoutWeights w(one, p);
  const kernels::KernelSet<S>& set = kernel_set<S>(dispatched_kernel_isa());
  std::vector<S> z(static_cast<std::size_t>(rows) + kernels::kPackedSlack, S(0));
  std::vector<double> yhat(static_cast<std::size_t>(no));
  for (int s = 0; s < steps; ++s) {
    const std::size_t t = static_cast<std::size_t>(t_begin + s);
    const double* x = states + static_cast<std::size_t>(s) * n;
    for (int j = 0; j < n; ++j) z[j] = static_cast<S>(x[j]);
    for (int j = 0; j < ni; ++j) z[n + j] = static_cast<S>(seq.u_at(t, j, ni));
    for (int o = 0; o < no; ++o) z[n + ni + o] = static_cast<S>(seq.y_at(t, o, no));
    z[rows - 1] = S(1);
    w.predict(set, z.data(), yhat.data());
    std::copy(yhat.begin(), yhat.end(), predictions + static_cast<std::size_t>(s) * no);
  }
}

}  // namespace

void predict_teacher_forced(const Reservoir& reservoir, const Readout& readout, const SequenceView& seq, int t_begin,
                            int steps, const double* states, Precision precision, double* predictions) {
  const ReservoirParams& p = reservoir.params;
  const int f = readout.features.count(p.size, p.inputs, p.outputs);
  if (readout.w_out.rows() != p.outputs || readout.w_out.cols() != f)
    throw Error("readout.w_out", "shape does not match the reservoir and features");
  if (steps < 0 || t_begin < 0 || static_cast<long long>(t_begin) + steps > seq.length - 1)
    throw Error("t_begin", "the steps need 0 <= t_begin and t_begin + steps <= T-1");
  if (steps > 0 && (states == nullptr || predictions == nullptr || !seq.has_y() || (p.inputs > 0 && !seq.has_u())))
    throw Error("states", "the states, the predictions and the sequence's arrays are needed");
  if (precision == Precision::kFloat)
    predict_from_states<float>(reservoir, readout, seq, t_begin, steps, states, predictions);
  else
    predict_from_states<double>(reservoir, readout, seq, t_begin, steps, states, predictions);
}

}  // namespace rcnav::esn
