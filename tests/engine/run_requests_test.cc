// What a run request gets besides its numbers: feature blocks (chunked, in step order, never
// concurrent per reservoir), validation errors naming the field, and cancellation.
#include "rcnav/esn/run.h"

#include <gtest/gtest.h>

#include <atomic>
#include <functional>
#include <map>
#include <mutex>
#include <string>

#include "engine/run_fixtures.h"
#include "rcnav/core/error.h"

namespace rcnav::esn {
namespace {

using namespace testing;  // the fixtures of run_fixtures.h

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

// ---- float32 storage and a separate first row (the Python bindings read numpy arrays in place) ----

TEST(Run, FloatStorageAndASeparateFirstRowGiveTheNumbersOfTheSameValuesInDouble) {
  const ReservoirParams p = base_params(11);
  const Reservoir res = build_reservoir(p);
  Seq seq = make_seq(make_key(3), 50, p.inputs, p.outputs);
  for (double& v : seq.u) v = static_cast<float>(v);  // values a float holds exactly
  for (double& v : seq.y) v = static_cast<float>(v);
  const std::vector<float> u32(seq.u.begin(), seq.u.end());
  const std::vector<float> y32_tail(seq.y.begin() + p.outputs, seq.y.end());  // y_d(1 ..)
  const std::vector<double> y_first(seq.y.begin(), seq.y.begin() + p.outputs);
  const Readout ro = make_readout(make_key(4), FeatureSpec{true, true, true, true}, p);
  static const std::uint8_t forced[2] = {0, 1};
  ExecutionContext ctx(2);
  for (RunMode mode : {RunMode::kTeacherForced, RunMode::kFree, RunMode::kMixed}) {
    Outputs a, b;
    std::vector<float> pred32(static_cast<std::size_t>(49 - 3) * p.outputs, NAN);
    Collector col;
    std::vector<RunSpec> runs(2);
    for (int i = 0; i < 2; ++i) {
      RunSpec& r = runs[i];
      r.run_id = 7;  // the same noise in both
      r.t_begin = 3;
      r.washout = 4;
      r.noise = true;
      r.mode = mode;
      r.readout = &ro;
      if (mode == RunMode::kMixed) r.forced = forced;
      if (i == 0) {
        r.seq = seq.view();
      } else {
        r.seq.u_f32 = u32.data();
        r.seq.y_f32 = y32_tail.data();
        r.seq.y_first = y_first.data();
        r.seq.length = seq.length;
      }
      attach_outputs(r, p, i == 0 ? a : b);
      col.outs[{0, i}] = i == 0 ? &a : &b;
    }
    runs[1].predictions = nullptr;
    runs[1].predictions_f32 = pred32.data();
    RunOptions opt;
    opt.features = FeatureSpec{true, true, true, true};
    opt.sink = col.sink();
    run_reservoir(res, runs, opt, ctx);
    const std::string what = "mode " + std::to_string(static_cast<int>(mode));
    expect_same_bits(b.states, a.states, what + " states");
    expect_same_bits(b.final_output, a.final_output, what + " final output");
    ASSERT_EQ(a.features.size(), b.features.size());
    ASSERT_EQ(a.features.size(), 49u - 3u - 4u);
    for (std::size_t i = 0; i < a.features.size(); ++i) {
      expect_same_bits(b.features[i], a.features[i], what + " features");
      expect_same_bits(b.targets[i], a.targets[i], what + " targets");
    }
    for (std::size_t i = 0; i < pred32.size(); ++i)
      ASSERT_EQ(pred32[i], static_cast<float>(a.predictions[i])) << what << " prediction " << i;
  }
  // the reference ESN agrees with the double run (the storage is what the test is about)
  RunSpec r;
  r.seq = seq.view();
  r.readout = &ro;
  Outputs o;
  attach_outputs(r, p, o);
  run_reservoir(res, {r}, RunOptions{}, ctx);
  expect_matches_reference(res, r, o, FeatureSpec{}, false, 1e-10, "double storage");
  // both storages of one array is a mistake
  RunSpec bad;
  bad.seq = seq.view();
  bad.seq.u_f32 = u32.data();
  EXPECT_THROW(run_reservoir(res, {bad}, RunOptions{}, ctx), Error);
}

}  // namespace
}  // namespace rcnav::esn
