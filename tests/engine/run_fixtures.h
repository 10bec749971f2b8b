// tests/engine/run_fixtures.h — what the batched-run tests share: a small reservoir with inputs,
// fed-back outputs and noise, sequences and readouts from keyed streams, the buffers a run writes
// (Outputs) with a sink that collects the features per run, the comparison with the naive
// reference ESN (reference_esn.h), and a fixed K x B batch in every mode.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include "engine/reference_esn.h"
#include "rcnav/core/context.h"
#include "rcnav/core/rng.h"
#include "rcnav/esn/run.h"

namespace rcnav::esn::testing {


inline ReservoirParams base_params(std::uint64_t seed) {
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

inline Seq make_seq(std::uint64_t key, int length, int ni, int no) {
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

inline Readout make_readout(std::uint64_t key, const FeatureSpec& spec, const ReservoirParams& p) {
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

inline void attach_outputs(RunSpec& r, const ReservoirParams& p, Outputs& o) {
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

inline void expect_close(double got, double want, double tol, const std::string& what) {
  ASSERT_LE(std::abs(got - want), tol * std::max(1.0, std::abs(want))) << what << ": got " << got << " want " << want;
}

inline void expect_matches_reference(const Reservoir& res, const RunSpec& r, const Outputs& o,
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

inline double tolerance(Precision p) { return p == Precision::kDouble ? 1e-10 : 2e-4; }

// ---- a fixed batch -----------------------------------------------------------------------

struct BatchResult {
  std::vector<Outputs> outs;
};

// K reservoirs x B runs, noise on, all modes; returns everything
inline BatchResult run_fixed_batch(int nk, int nb, Precision prec, ExecutionContext& ctx) {
  constexpr int kMaxRuns = 40;  // runs per reservoir at most
  EXPECT_LE(nb, kMaxRuns);
  static std::vector<Reservoir> res;
  if (res.empty())
    for (int k = 0; k < 3; ++k) {
      res.push_back(build_reservoir(base_params(40 + k)));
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
      r.noise = true;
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

// bitwise equality, reporting the first differing element and the largest difference
inline void expect_same_bits(const std::vector<double>& got, const std::vector<double>& want,
                             const std::string& what) {
  ASSERT_EQ(got.size(), want.size()) << what;
  std::size_t first = got.size();
  double max_diff = 0.0;
  for (std::size_t i = 0; i < got.size(); ++i)
    if (std::bit_cast<std::uint64_t>(got[i]) != std::bit_cast<std::uint64_t>(want[i])) {
      if (first == got.size()) first = i;
      max_diff = std::max(max_diff, std::abs(got[i] - want[i]));
    }
  EXPECT_EQ(first, got.size()) << what << ": element " << first << " differs (" << got[first] << " vs "
                               << want[first] << "), max |difference| " << max_diff;
}

// everything two runs wrote, bit for bit
inline void expect_identical(const Outputs& got, const Outputs& want, const std::string& what = "run") {
  expect_same_bits(got.states, want.states, what + " states");
  expect_same_bits(got.predictions, want.predictions, what + " predictions");
  expect_same_bits(got.final_state, want.final_state, what + " final state");
  expect_same_bits(got.final_output, want.final_output, what + " final output");
  ASSERT_EQ(got.features.size(), want.features.size()) << what;
  EXPECT_EQ(got.feature_steps, want.feature_steps) << what;
  for (std::size_t i = 0; i < got.features.size(); ++i)
    expect_same_bits(got.features[i], want.features[i], what + " feature row " + std::to_string(i));
}

}  // namespace rcnav::esn::testing
