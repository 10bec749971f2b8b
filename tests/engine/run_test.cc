// Batched runs against the naive reference ESN (reference_esn.h): every mode, continuation,
// washout, leak, activation, feature blocks, feedback, both precisions, batch shapes, thread
// counts, batch composition, validation and cancellation.
#include "rcnav/esn/run.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <map>
#include <mutex>
#include <tuple>

#include "engine/reference_esn.h"
#include "rcnav/core/error.h"
#include "rcnav/core/rng.h"

namespace rcnav::esn {
namespace {

using testing::reference_run;
using testing::ReferenceResult;

ReservoirParams base_params(std::uint64_t seed) {
  ReservoirParams p;
  p.size = 40;
  p.inputs = 3;
  p.outputs = 2;
  p.connectivity = 0.15;
  p.spectral_radius = 0.9;
  p.input = {InputWeights::Kind::kTernary, 0.4, 0.2, 0.2};
  p.feedback = true;
  p.feedback_weights = {InputWeights::Kind::kTernary, 0.3, 0.2, 0.2};
  p.bias = 0.05;
  p.bias_scale = 0.1;
  p.state_noise = 0.01;
  p.seed = seed;
  return p;
}

struct Seq {
  std::vector<double> u, y;
  int length = 0;
  SequenceView view() const { return {u.empty() ? nullptr : u.data(), y.data(), length}; }
};

Seq make_seq(std::uint64_t key, int length, int ni, int no) {
  RngStream rng(key);
  Seq s;
  s.length = length;
  const double ph = rng.uniform(0, 6.28);
  for (int t = 0; t < length; ++t) {
    for (int j = 0; j < ni; ++j) s.u.push_back(0.5 * std::sin(0.2 * t * (j + 1) + ph) + 0.1 * rng.uniform(-1, 1));
    for (int o = 0; o < no; ++o) s.y.push_back(0.4 * std::cos(0.13 * t * (o + 1) + ph) + 0.05 * rng.uniform(-1, 1));
  }
  return s;
}

Readout make_readout(std::uint64_t key, const FeatureSpec& spec, const ReservoirParams& p) {
  RngStream rng(key);
  Readout r;
  r.features = spec;
  const int f = spec.count(p.size, p.inputs, p.outputs);
  r.w_out.resize(p.outputs, f);
  for (int o = 0; o < p.outputs; ++o)
    for (int c = 0; c < f; ++c) r.w_out(o, c) = rng.uniform(-1, 1) * 0.8 / std::sqrt(static_cast<double>(f));
  return r;
}

// everything a run writes, plus the features the sink received
struct Outputs {
  std::vector<double> predictions, states, final_state, final_output;
  std::vector<std::vector<double>> features, targets;
  std::vector<int> feature_steps;
};

struct Collector {
  std::mutex mu;
  std::map<std::pair<int, int>, Outputs*> outs;
  int blocks = 0;
  FeatureSink sink() {
    return [this](const FeatureBlock& fb) {
      std::lock_guard<std::mutex> lock(mu);
      Outputs* o = outs.at({fb.reservoir, fb.run});
      ++blocks;
      for (int i = 0; i < fb.rows; ++i) {
        std::vector<double> row(fb.cols);
        for (int c = 0; c < fb.cols; ++c)
          row[c] = fb.precision == Precision::kDouble ? fb.features_f64[i * fb.stride + c]
                                                      : fb.features_f32[i * fb.stride + c];
        o->features.push_back(row);
        int no = static_cast<int>(o->final_output.size());
        o->targets.emplace_back(fb.targets + i * no, fb.targets + (i + 1) * no);
        o->feature_steps.push_back(fb.t_begin + i);
      }
    };
  }
};

void attach_outputs(RunSpec& r, const ReservoirParams& p, Outputs& o) {
  const int t_end = r.t_end == -1 ? r.seq.length - 1 : r.t_end;
  const int steps = t_end - r.t_begin;
  o.states.assign(static_cast<std::size_t>(steps) * p.size, NAN);
  o.final_state.assign(p.size, NAN);
  o.final_output.assign(p.outputs, NAN);
  r.states = o.states.data();
  r.final_state = o.final_state.data();
  if (r.readout != nullptr) {
    o.predictions.assign(static_cast<std::size_t>(steps) * p.outputs, NAN);
    r.predictions = o.predictions.data();
    r.final_output = o.final_output.data();
  }
}

void expect_close(double got, double want, double tol, const std::string& what) {
  ASSERT_LE(std::abs(got - want), tol * std::max(1.0, std::abs(want))) << what << ": got " << got << " want " << want;
}

void expect_matches_reference(const Reservoir& res, const RunSpec& r, const Outputs& o,
                              const FeatureSpec& emit_spec, bool emit, double tol, const std::string& what) {
  const ReferenceResult ref = reference_run(res, r, emit_spec, emit);
  const int n = res.size(), no = res.params.outputs;
  const std::size_t steps = ref.states.size();
  ASSERT_EQ(o.states.size(), steps * n) << what;
  for (std::size_t s = 0; s < steps; ++s)
    for (int j = 0; j < n; ++j) expect_close(o.states[s * n + j], ref.states[s][j], tol, what + " state");
  for (int j = 0; j < n; ++j) expect_close(o.final_state[j], ref.states.back()[j], tol, what + " final state");
  if (r.readout != nullptr) {
    for (std::size_t s = 0; s < steps; ++s)
      for (int c = 0; c < no; ++c) expect_close(o.predictions[s * no + c], ref.predictions[s][c], tol, what + " prediction");
    for (int c = 0; c < no; ++c) expect_close(o.final_output[c], ref.predictions.back()[c], tol, what + " final output");
  }
  ASSERT_EQ(o.features.size(), ref.features.size()) << what;
  for (std::size_t i = 0; i < ref.features.size(); ++i) {
    ASSERT_EQ(o.feature_steps[i], ref.feature_steps[i]) << what;
    ASSERT_EQ(o.features[i].size(), ref.features[i].size()) << what;
    for (std::size_t c = 0; c < ref.features[i].size(); ++c)
      expect_close(o.features[i][c], ref.features[i][c], tol, what + " feature");
    for (int c = 0; c < no; ++c) ASSERT_EQ(o.targets[i][c], ref.targets[i][c]) << what;
  }
}

double tolerance(Precision p) { return p == Precision::kDouble ? 1e-10 : 2e-4; }

// ---- every mode, batch shapes and precisions -------------------------------------------------

class RunVsReference : public ::testing::TestWithParam<std::tuple<Precision, int, int>> {};

TEST_P(RunVsReference, AllModesMatch) {
  const auto [precision, nb, nk] = GetParam();
  const int length = 50;
  std::vector<Reservoir> res;
  for (int k = 0; k < nk; ++k) {
    ReservoirParams p = base_params(100 + k);
    p.noise_in_free_run = k == 1;
    res.push_back(build_reservoir(p));
  }
  FeatureSpec emit_spec;
  emit_spec.output = true;
  std::vector<Seq> seqs;
  std::vector<Readout> readouts;
  std::vector<std::vector<double>> x0s, y0s;
  const std::uint8_t forced[2] = {1, 0};
  seqs.reserve(nk * nb);
  readouts.reserve(nk * nb);
  x0s.reserve(nk * nb);
  y0s.reserve(nk * nb);
  std::vector<ReservoirRuns> batch(nk);
  std::vector<Outputs> outs(nk * nb);
  Collector col;
  for (int k = 0; k < nk; ++k) {
    const ReservoirParams& p = res[k].params;
    batch[k].reservoir = &res[k];
    for (int b = 0; b < nb; ++b) {
      const int id = k * nb + b;
      seqs.push_back(make_seq(make_key(5, k, b), length, p.inputs, p.outputs));
      FeatureSpec rspec;
      rspec.output = b % 2 == 0;
      readouts.push_back(make_readout(make_key(6, k, b), rspec, p));
      RunSpec r;
      r.seq = seqs.back().view();
      r.run_id = 1000 + id;
      r.mode = static_cast<RunMode>(b % 3);
      r.t_begin = b % 3;
      r.t_end = b % 2 == 0 ? -1 : length - 1 - 4;
      r.washout = (b % 4) * 3;
      if (b % 4 != 3 || r.mode != RunMode::kTeacherForced) r.readout = &readouts.back();
      if (r.mode == RunMode::kMixed) r.forced = forced;
      if (b % 3 == 1 || b % 5 == 2) {
        RngStream rng(make_key(7, k, b));
        x0s.emplace_back(p.size);
        for (double& v : x0s.back()) v = rng.uniform(-0.5, 0.5);
        r.x0 = x0s.back().data();
      }
      if (r.mode != RunMode::kTeacherForced && b % 2 == 1) {
        y0s.push_back({0.3, -0.2});
        r.y0 = y0s.back().data();
      }
      attach_outputs(r, p, outs[id]);
      col.outs[{k, b}] = &outs[id];
      batch[k].runs.push_back(r);
    }
  }
  RunOptions opt;
  opt.precision = precision;
  opt.features = emit_spec;
  opt.sink = col.sink();
  opt.block_rows = 16;
  ExecutionContext ctx(2);
  run_batch(batch, opt, ctx);
  for (int k = 0; k < nk; ++k)
    for (int b = 0; b < nb; ++b)
      expect_matches_reference(res[k], batch[k].runs[b], outs[k * nb + b], emit_spec, true, tolerance(precision),
                               "k=" + std::to_string(k) + " b=" + std::to_string(b));
}

INSTANTIATE_TEST_SUITE_P(Shapes, RunVsReference,
                         ::testing::Combine(::testing::Values(Precision::kDouble, Precision::kFloat),
                                            ::testing::Values(1, 3, 4, 5, 8, 20, 40), ::testing::Values(1, 2)));

// ---- model variants ----------------------------------------------------------------------

struct Variant {
  std::string name;
  std::function<void(ReservoirParams&)> params;
  FeatureSpec emit, readout;
};

TEST(Run, VariantsMatchReference) {
  std::vector<Variant> variants;
  variants.push_back({"leak 0.3", [](ReservoirParams& p) { p.leak_rate = 0.3; }, {}, {}});
  variants.push_back({"identity", [](ReservoirParams& p) {
                        p.activation = Activation::kIdentity;
                        p.spectral_radius = 0.5;
                      }, {}, {}});
  variants.push_back({"no feedback", [](ReservoirParams& p) { p.feedback = false; }, {}, {}});
  variants.push_back({"noise inside the activation, leak 0.5", [](ReservoirParams& p) {
                        p.state_noise_at = NoiseAt::kActivation;
                        p.state_noise = 0.2;
                        p.leak_rate = 0.5;
                      }, {}, {}});
  variants.push_back({"no inputs", [](ReservoirParams& p) { p.inputs = 0; }, {}, {}});
  variants.push_back({"uniform inputs, no bias, no noise", [](ReservoirParams& p) {
                        p.input = {InputWeights::Kind::kUniform, 0.5, 0, 0};
                        p.bias = 0;
                        p.bias_scale = 0;
                        p.state_noise = 0;
                      }, {}, {}});
  for (int block = 0; block < 4; ++block) {
    FeatureSpec s{true, true, true, true};
    bool* flags[4] = {&s.state, &s.input, &s.output, &s.bias};
    *flags[block] = false;
    variants.push_back({"feature block " + std::to_string(block) + " off", [](ReservoirParams&) {}, s, s});
  }
  for (Precision prec : {Precision::kDouble, Precision::kFloat}) {
    for (const Variant& v : variants) {
      ReservoirParams p = base_params(7);
      p.noise_in_free_run = true;
      v.params(p);
      const Reservoir res = build_reservoir(p);
      const std::uint8_t forced[2] = {0, 1};
      std::vector<Seq> seqs;
      std::vector<Readout> ro;
      for (int b = 0; b < 3; ++b) {
        seqs.push_back(make_seq(make_key(9, b), 40, p.inputs, p.outputs));
        ro.push_back(make_readout(make_key(10, b), v.readout, p));
      }
      std::vector<Outputs> outs(3);
      std::vector<RunSpec> runs(3);
      Collector col;
      for (int b = 0; b < 3; ++b) {
        runs[b].seq = seqs[b].view();
        runs[b].run_id = b;
        runs[b].mode = static_cast<RunMode>(b);
        runs[b].readout = &ro[b];
        runs[b].washout = 2;
        if (b == 2) runs[b].forced = forced;
        attach_outputs(runs[b], p, outs[b]);
        col.outs[{0, b}] = &outs[b];
      }
      RunOptions opt;
      opt.precision = prec;
      opt.features = v.emit;
      opt.sink = col.sink();
      run_reservoir(res, runs, opt, ExecutionContext::default_context());
      for (int b = 0; b < 3; ++b)
        expect_matches_reference(res, runs[b], outs[b], v.emit, true, tolerance(prec), v.name + " b=" + std::to_string(b));
    }
  }
}

// ---- continuation ------------------------------------------------------------------------

TEST(Run, DreamFromSavedTeacherForcedState) {
  ReservoirParams p = base_params(3);
  p.inputs = 0;
  const Reservoir res = build_reservoir(p);
  const Seq seq = make_seq(make_key(1), 80, 0, p.outputs);
  const Readout ro = make_readout(make_key(2), FeatureSpec{true, false, true, true}, p);
  const int t1 = 50;
  // teacher-forced 0..t1, keep x(t1)
  RunSpec tf;
  tf.seq = seq.view();
  tf.t_end = t1;
  Outputs o1;
  attach_outputs(tf, p, o1);
  run_reservoir(res, {tf}, {}, ExecutionContext::default_context());
  const ReferenceResult ref_tf = reference_run(res, tf, {}, false);
  for (int j = 0; j < p.size; ++j) EXPECT_NEAR(o1.final_state[j], ref_tf.states.back()[j], 1e-12);
  // free from t1 with x(t1) and y(t1) = y_d(t1)
  RunSpec fr;
  fr.seq = seq.view();
  fr.t_begin = t1;
  fr.mode = RunMode::kFree;
  fr.readout = &ro;
  fr.x0 = o1.final_state.data();
  Outputs o2;
  attach_outputs(fr, p, o2);
  run_reservoir(res, {fr}, {}, ExecutionContext::default_context());
  expect_matches_reference(res, fr, o2, {}, false, 1e-10, "dream");
}

// washout_state of a teacher-forced run with noise is bit for bit the final state of the same run
// stopped after its washout (what free-run CV starts its held-out runs from)
TEST(Run, WashoutStateIsTheStateWhereTheFeaturesStart) {
  for (Precision prec : {Precision::kDouble, Precision::kFloat}) {
    const ReservoirParams p = base_params(5);
    const Reservoir res = build_reservoir(p);
    const Seq seq = make_seq(make_key(5), 60, p.inputs, p.outputs);
    RunOptions opt;
    opt.precision = prec;
    RunSpec whole;
    whole.seq = seq.view();
    whole.t_begin = 4;
    whole.washout = 17;
    whole.run_id = 9;
    std::vector<double> ws(p.size, -1.0), fs(p.size, -2.0);
    whole.washout_state = ws.data();
    RunSpec head = whole;
    head.washout_state = nullptr;
    head.washout = 0;
    head.t_end = whole.t_begin + whole.washout;
    head.final_state = fs.data();
    RunSpec other = whole;  // a wider batch (packed kernel) must give the same bits
    other.washout_state = nullptr;
    other.run_id = 10;
    run_reservoir(res, {whole, head, other}, opt, ExecutionContext::default_context());
    EXPECT_EQ(ws, fs);
    std::vector<double> alone(p.size, -3.0);
    whole.washout_state = alone.data();
    run_reservoir(res, {whole}, opt, ExecutionContext::default_context());
    EXPECT_EQ(alone, fs);
  }
}

TEST(Run, SplitFreeRunEqualsUnsplitBitForBit) {
  for (Precision prec : {Precision::kDouble, Precision::kFloat}) {
    ReservoirParams p = base_params(4);
    p.noise_in_free_run = true;
    const Reservoir res = build_reservoir(p);
    const Seq seq = make_seq(make_key(3), 70, p.inputs, p.outputs);
    const Readout ro = make_readout(make_key(4), FeatureSpec{true, true, true, true}, p);
    RunOptions opt;
    opt.precision = prec;
    RunSpec whole;
    whole.seq = seq.view();
    whole.mode = RunMode::kFree;
    whole.readout = &ro;
    whole.run_id = 77;
    Outputs ow;
    attach_outputs(whole, p, ow);
    run_reservoir(res, {whole}, opt, ExecutionContext::default_context());

    const int t1 = 30;
    RunSpec a = whole;
    a.t_end = t1;
    Outputs oa;
    attach_outputs(a, p, oa);
    run_reservoir(res, {a}, opt, ExecutionContext::default_context());
    RunSpec b = whole;
    b.t_begin = t1;
    b.x0 = oa.final_state.data();
    b.y0 = oa.final_output.data();
    Outputs ob;
    attach_outputs(b, p, ob);
    run_reservoir(res, {b}, opt, ExecutionContext::default_context());
    // the float run stores float states: the split continues from exactly those values
    const int no = p.outputs;
    for (int s = 0; s < t1; ++s)
      for (int c = 0; c < no; ++c) ASSERT_EQ(oa.predictions[s * no + c], ow.predictions[s * no + c]);
    for (int s = t1; s < 69; ++s)
      for (int c = 0; c < no; ++c) ASSERT_EQ(ob.predictions[(s - t1) * no + c], ow.predictions[s * no + c]) << s;
    EXPECT_EQ(ob.final_state, ow.final_state);
  }
}

// ---- determinism -------------------------------------------------------------------------

struct BatchResult {
  std::vector<Outputs> outs;
};

// K reservoirs x B runs, noise on, all modes; returns everything
BatchResult run_fixed_batch(int nk, int nb, Precision prec, ExecutionContext& ctx) {
  constexpr int kMaxRuns = 40;  // runs per reservoir at most
  EXPECT_LE(nb, kMaxRuns);
  static std::vector<Reservoir> res;
  if (res.empty())
    for (int k = 0; k < 3; ++k) {
      ReservoirParams p = base_params(40 + k);
      p.noise_in_free_run = true;
      res.push_back(build_reservoir(p));
    }
  static std::vector<Seq> seqs;
  static std::vector<Readout> ro;
  if (seqs.empty())
    for (int i = 0; i < 3 * kMaxRuns; ++i) {
      seqs.push_back(make_seq(make_key(8, i), 60, 3, 2));
      ro.push_back(make_readout(make_key(9, i), FeatureSpec{true, true, true, true}, res[0].params));
    }
  static const std::uint8_t forced[2] = {1, 0};
  BatchResult br;
  br.outs.resize(nk * nb);
  Collector col;
  std::vector<ReservoirRuns> batch(nk);
  for (int k = 0; k < nk; ++k) {
    batch[k].reservoir = &res[k];
    for (int b = 0; b < nb; ++b) {
      RunSpec r;
      r.seq = seqs[k * kMaxRuns + b].view();
      r.run_id = b;
      r.mode = static_cast<RunMode>(b % 3);
      r.readout = &ro[k * kMaxRuns + b];
      if (r.mode == RunMode::kMixed) r.forced = forced;
      attach_outputs(r, res[k].params, br.outs[k * nb + b]);
      col.outs[{k, b}] = &br.outs[k * nb + b];
      batch[k].runs.push_back(r);
    }
  }
  RunOptions opt;
  opt.precision = prec;
  opt.features = FeatureSpec{true, true, true, true};
  opt.sink = col.sink();
  run_batch(batch, opt, ctx);
  return br;
}

void expect_identical(const Outputs& a, const Outputs& b) {
  EXPECT_EQ(a.predictions, b.predictions);
  EXPECT_EQ(a.states, b.states);
  EXPECT_EQ(a.final_state, b.final_state);
  EXPECT_EQ(a.final_output, b.final_output);
  EXPECT_EQ(a.features, b.features);
  EXPECT_EQ(a.feature_steps, b.feature_steps);
}

TEST(Run, ThreadCountDoesNotChangeTheBits) {
  for (Precision prec : {Precision::kDouble, Precision::kFloat}) {
    ExecutionContext one(1), two(2);
    const BatchResult a = run_fixed_batch(3, 5, prec, one);
    const BatchResult b = run_fixed_batch(3, 5, prec, two);
    for (std::size_t i = 0; i < a.outs.size(); ++i) expect_identical(a.outs[i], b.outs[i]);
  }
}

TEST(Run, RunAloneEqualsRunInsideLargerBatches) {
  // B = 1 and 2 use the rows kernel, B >= 3 the columns kernel, which groups the runs into pairs of
  // vectors plus a last single (masked) one: B = 40 is 16+16 | 8 in float, 8+8 | 8+8 | 8 in double;
  // 20 and 24 are a pair with a masked second vector (float) or a pair and a single (double)
  constexpr int kBig = 40;
  for (Precision prec : {Precision::kDouble, Precision::kFloat}) {
    ExecutionContext ctx(2);
    const BatchResult big = run_fixed_batch(2, kBig, prec, ctx);
    for (int nb : {1, 2, 3, 4, 5, 8, 9, 16, 20, 24}) {
      const BatchResult r = run_fixed_batch(2, nb, prec, ctx);
      for (int k = 0; k < 2; ++k)
        for (int b = 0; b < nb; ++b) expect_identical(r.outs[k * nb + b], big.outs[k * kBig + b]);
    }
  }
}

// ---- feature blocks, validation, cancellation ---------------------------------------------

TEST(Run, FeatureBlocksAreChunkedInStepOrderNeverConcurrentPerReservoir) {
  ReservoirParams p = base_params(5);
  std::vector<Reservoir> res = {build_reservoir(p), build_reservoir(base_params(6))};
  const Seq seq = make_seq(make_key(1), 45, p.inputs, p.outputs);
  std::vector<ReservoirRuns> batch(2);
  for (int k = 0; k < 2; ++k) {
    batch[k].reservoir = &res[k];
    for (int b = 0; b < 4; ++b) {
      RunSpec r;
      r.seq = seq.view();
      r.run_id = b;
      r.washout = 5;
      r.emit_features = b != 2;
      batch[k].runs.push_back(r);
    }
  }
  std::atomic<int> inside[2] = {0, 0};
  std::mutex mu;
  std::map<std::pair<int, int>, std::vector<std::pair<int, int>>> seen;  // (t_begin, rows)
  RunOptions opt;
  opt.block_rows = 7;
  opt.sink = [&](const FeatureBlock& fb) {
    EXPECT_EQ(inside[fb.reservoir].fetch_add(1), 0);
    EXPECT_EQ(fb.cols, p.size + p.inputs + 1);
    EXPECT_EQ(fb.stride, fb.cols);
    EXPECT_NE(fb.features_f64, nullptr);
    EXPECT_EQ(fb.features_f32, nullptr);
    {
      std::lock_guard<std::mutex> lock(mu);
      seen[{fb.reservoir, fb.run}].push_back({fb.t_begin, fb.rows});
    }
    inside[fb.reservoir].fetch_sub(1);
  };
  ExecutionContext ctx(2);
  run_batch(batch, opt, ctx);
  for (int k = 0; k < 2; ++k)
    for (int b = 0; b < 4; ++b) {
      const auto& blocks = seen[{k, b}];
      if (b == 2) {
        EXPECT_TRUE(blocks.empty());
        continue;
      }
      int t = 5, total = 0;
      for (auto [tb, rows] : blocks) {
        EXPECT_EQ(tb, t);
        EXPECT_LE(rows, 7);
        EXPECT_GE(rows, 1);
        t += rows;
        total += rows;
      }
      EXPECT_EQ(total, 44 - 5);
      EXPECT_EQ(blocks.size(), 6u);  // 39 rows = 5 x 7 + 4
    }
}

TEST(Run, BadDescriptionsThrowNamingTheField) {
  const ReservoirParams p = base_params(1);
  const Reservoir res = build_reservoir(p);
  const Seq seq = make_seq(make_key(1), 20, p.inputs, p.outputs);
  const Readout ro = make_readout(make_key(2), {}, p);
  Readout bad_ro = ro;
  bad_ro.w_out.resize(2, 5);
  bad_ro.w_out.setZero();
  const std::uint8_t forced[2] = {1, 0};
  const double y0[2] = {0, 0};
  RunSpec good;
  good.seq = seq.view();
  auto field_of = [&](const std::function<void(RunSpec&)>& mutate) {
    RunSpec r = good;
    mutate(r);
    std::vector<ReservoirRuns> batch(2);
    batch[0].reservoir = &res;
    batch[0].runs = {good};
    batch[1].reservoir = &res;
    batch[1].runs = {good, r};
    RunOptions opt;
    opt.sink = [](const FeatureBlock&) {};
    try {
      run_batch(batch, opt, ExecutionContext::default_context());
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
      return e.field();
    }
    return std::string("(none)");
  };
  EXPECT_EQ(field_of([](RunSpec&) {}), "(none)");
  EXPECT_EQ(field_of([](RunSpec& r) { r.t_end = 20; }), "runs[1][1].t_end");
  EXPECT_EQ(field_of([](RunSpec& r) { r.t_end = -2; }), "runs[1][1].t_end");
  EXPECT_EQ(field_of([](RunSpec& r) { r.t_begin = 19; }), "runs[1][1].t_begin");
  EXPECT_EQ(field_of([](RunSpec& r) { r.t_begin = -1; }), "runs[1][1].t_begin");
  EXPECT_EQ(field_of([](RunSpec& r) { r.seq.length = 1; }), "runs[1][1].seq.length");
  EXPECT_EQ(field_of([](RunSpec& r) { r.washout = -1; }), "runs[1][1].washout");
  std::vector<double> ws(p.size);
  EXPECT_EQ(field_of([&](RunSpec& r) { r.washout_state = ws.data(); }), "runs[1][1].washout_state");
  EXPECT_EQ(field_of([&](RunSpec& r) { r.washout = 20; r.washout_state = ws.data(); }), "runs[1][1].washout_state");
  EXPECT_EQ(field_of([](RunSpec& r) { r.seq.u = nullptr; }), "runs[1][1].seq.u");
  EXPECT_EQ(field_of([](RunSpec& r) { r.seq.y = nullptr; }), "runs[1][1].seq.y");
  EXPECT_EQ(field_of([](RunSpec& r) { r.mode = RunMode::kFree; }), "runs[1][1].readout");
  EXPECT_EQ(field_of([&](RunSpec& r) { r.readout = &bad_ro; }), "runs[1][1].readout.w_out");
  EXPECT_EQ(field_of([&](RunSpec& r) { r.mode = RunMode::kMixed; r.readout = &ro; }), "runs[1][1].forced");
  EXPECT_EQ(field_of([&](RunSpec& r) { r.forced = forced; }), "runs[1][1].forced");
  EXPECT_EQ(field_of([&](RunSpec& r) { r.y0 = y0; }), "runs[1][1].y0");
  EXPECT_EQ(field_of([&](RunSpec& r) { r.predictions = const_cast<double*>(y0); }), "runs[1][1].readout");
  // a free run with y0 and no features needs no desired outputs
  EXPECT_EQ(field_of([&](RunSpec& r) {
              r.mode = RunMode::kFree;
              r.readout = &ro;
              r.y0 = y0;
              r.emit_features = false;
              r.seq.y = nullptr;
            }),
            "(none)");
  std::vector<ReservoirRuns> batch(1);
  batch[0].runs = {good};
  try {
    run_batch(batch, {}, ExecutionContext::default_context());
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_EQ(e.field(), "runs[0].reservoir");
  }
  batch[0].reservoir = &res;
  RunOptions opt;
  opt.block_rows = 0;
  EXPECT_THROW(run_batch(batch, opt, ExecutionContext::default_context()), Error);
}

TEST(Run, CancelFlagStopsTheRun) {
  const ReservoirParams p = base_params(1);
  const Reservoir res = build_reservoir(p);
  const Seq seq = make_seq(make_key(1), 200, p.inputs, p.outputs);
  RunSpec r;
  r.seq = seq.view();
  std::atomic<bool> cancel{true};
  RunOptions opt;
  opt.cancel = &cancel;
  try {
    run_reservoir(res, {r}, opt, ExecutionContext::default_context());
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kCancelled);
  }
  cancel = false;
  EXPECT_NO_THROW(run_reservoir(res, {r}, opt, ExecutionContext::default_context()));
}

}  // namespace
}  // namespace rcnav::esn
