// Batched runs against the naive reference ESN (reference_esn.h): every mode, batch shapes,
// precisions and several reservoirs per batch; model variants (leak, activation, feedback, noise
// placement, inputs, feature blocks).
#include "rcnav/esn/run.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <string>
#include <tuple>

#include "engine/run_fixtures.h"

namespace rcnav::esn {
namespace {

using namespace testing;  // the fixtures of run_fixtures.h

// ---- every mode, batch shapes and precisions -------------------------------------------------

class RunVsReference : public ::testing::TestWithParam<std::tuple<Precision, int, int>> {};

TEST_P(RunVsReference, AllModesMatch) {
  const auto [precision, nb, nk] = GetParam();
  const int length = 50;
  std::vector<Reservoir> res;
  for (int k = 0; k < nk; ++k) {
    res.push_back(build_reservoir(base_params(100 + k)));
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
      r.noise = (b + k) % 2 == 0;  // noisy and noise-free runs of every mode in one batch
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
        runs[b].noise = true;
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

// ---- the state noise: only in the runs that ask for it -------------------------------------

// In every mode a run has the state noise exactly when it asks (RunSpec::noise; the reservoir's
// noise_in_free_run means nothing to the runner): a run that does not ask is bit for bit the run
// of the same weights with state_noise 0, and one that asks differs at its first step by sigma nu(0),
// nu the keyed normal draws (reference_normal of (seed, run_id, t)), whose mean and standard
// deviation over 400 units are those of N(0, 1); the same run in another column draws the same.
TEST(Run, StateNoiseOnlyInRunsThatAskForIt) {
  ReservoirParams p = base_params(12);
  p.size = 400;
  p.connectivity = 0.05;
  p.state_noise = 0.03;
  p.noise_in_free_run = true;
  const Reservoir noisy = build_reservoir(p);
  Reservoir clean = noisy;
  clean.params.state_noise = 0.0;
  const Seq seq = make_seq(make_key(12), 30, p.inputs, p.outputs);
  const Readout ro = make_readout(make_key(13), FeatureSpec{true, true, true, true}, p);
  const std::uint8_t forced[2] = {1, 0};
  ExecutionContext& ctx = ExecutionContext::default_context();
  for (RunMode mode : {RunMode::kTeacherForced, RunMode::kFree, RunMode::kMixed}) {
    const std::string what = "mode " + std::to_string(static_cast<int>(mode));
    RunSpec r;
    r.seq = seq.view();
    r.run_id = 5;
    r.mode = mode;
    r.readout = &ro;
    if (mode == RunMode::kMixed) r.forced = forced;
    RunSpec on = r, off = r, zero = r, on_second = r;
    on.noise = on_second.noise = zero.noise = true;
    Outputs o_on, o_off, o_zero, o_second, o_other;
    attach_outputs(on, p, o_on);
    attach_outputs(off, p, o_off);
    attach_outputs(zero, p, o_zero);
    attach_outputs(on_second, p, o_second);
    run_reservoir(noisy, {on, off}, {}, ctx);
    run_reservoir(clean, {zero}, {}, ctx);  // asks, but sigma = 0
    expect_identical(o_off, o_zero, what + " without noise");
    run_reservoir(noisy, {off, on_second}, {}, ctx);  // the noisy run in the other column
    expect_identical(o_second, o_on, what + " in another column");
    RunSpec other = on;
    other.run_id = 6;
    attach_outputs(other, p, o_other);
    run_reservoir(noisy, {other}, {}, ctx);
    // step 0 starts from the same x(0), u(0), y(0): the states differ by the noise alone
    const std::uint64_t key = make_key(p.seed, kStreamStateNoise, 5, 0);
    double sum = 0, sq = 0, other_diff = 0;
    for (int j = 0; j < p.size; ++j) {
      const double d = o_on.states[j] - o_off.states[j];
      ASSERT_NEAR(d, p.state_noise * reference_normal(key, j), 1e-12) << what << " unit " << j;
      sum += d / p.state_noise;
      sq += d * d / (p.state_noise * p.state_noise);
      other_diff = std::max(other_diff, std::abs(o_other.states[j] - o_on.states[j]));
    }
    const double mean = sum / p.size, sd = std::sqrt(sq / p.size - mean * mean);
    EXPECT_LT(std::abs(mean), 0.25) << what;  // 5 standard errors (1/sqrt(400) = 0.05)
    EXPECT_NEAR(sd, 1.0, 0.18) << what;       // 5 standard errors (1/sqrt(800) = 0.035)
    EXPECT_GT(other_diff, p.state_noise) << what;  // run_id 6 draws other noise
  }
}

}  // namespace
}  // namespace rcnav::esn
