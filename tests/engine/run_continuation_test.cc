// Continuing runs: dreaming from a saved teacher-forced state, the washout state, and a free run
// split in two calls reproducing the unsplit one bit for bit.
#include "rcnav/esn/run.h"

#include <gtest/gtest.h>

#include "engine/run_fixtures.h"

namespace rcnav::esn {
namespace {

using namespace testing;  // the fixtures of run_fixtures.h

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
  tf.noise = true;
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
    whole.noise = true;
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
    const ReservoirParams p = base_params(4);
    const Reservoir res = build_reservoir(p);
    const Seq seq = make_seq(make_key(3), 70, p.inputs, p.outputs);
    const Readout ro = make_readout(make_key(4), FeatureSpec{true, true, true, true}, p);
    RunOptions opt;
    opt.precision = prec;
    RunSpec whole;
    whole.seq = seq.view();
    whole.mode = RunMode::kFree;
    whole.noise = true;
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

}  // namespace
}  // namespace rcnav::esn
