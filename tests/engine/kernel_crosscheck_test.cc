// The kernel sets (rcnav/esn/kernels.h) against each other: every set this CPU runs gives the same
// bits as the portable one — states, predictions, final states and outputs, feature rows — over
// reservoir sizes (odd, not a multiple of any vector width, one past the 16-bit offsets), densities,
// batch sizes (every kernel path: rows, packed, columns, pairs of vectors, chunked), both
// precisions, with and without output feedback, and teacher-forced, free and mixed runs. The
// documentation claims bitwise equality (docs/engine-reservoir.md), so the comparison is bitwise.
// A set the CPU cannot run is skipped, naming it.
#include "rcnav/esn/kernels.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <memory>
#include <string>
#include <tuple>
#include <vector>

#include "engine/run_fixtures.h"
#include "rcnav/core/error.h"
#include "rcnav/core/rng.h"

namespace rcnav::esn {
namespace {

using namespace testing;  // the fixtures of run_fixtures.h

struct Shape {
  int size;
  double connectivity;
  int inputs, outputs;
  bool feedback;
  std::string name() const {
    return "N=" + std::to_string(size) + " c=" + std::to_string(connectivity) + " in=" + std::to_string(inputs) +
           " out=" + std::to_string(outputs) + (feedback ? " feedback" : " no feedback");
  }
};

// sizes around the slice (16 rows) and vector widths (8 double, 16 float lanes), feedback on and
// off, outputs above 8 (the batched prediction sums even for one run), no inputs
const Shape kShapes[] = {
    {1, 1.0, 1, 1, true},    {2, 1.0, 2, 1, false},   {5, 0.4, 3, 2, false},  {17, 0.2, 3, 2, true},
    {31, 0.1, 0, 3, true},   {67, 0.05, 17, 3, true}, {67, 0.5, 2, 9, false}, {130, 0.1, 3, 2, true},
    {257, 0.03, 5, 4, false},
};
const int kBatchSizes[] = {1, 2, 3, 4, 5, 8, 9, 16, 24, 33};

// kSharedReadout: the mixed batch with one Readout shared by every run (the broadcast prediction
// sums, readout_shared); kSharedCopies: the same weights, a copy per run (readout_batch)
enum class Modes { kMixedBatch, kAllFree, kAllTeacherForced, kSharedReadout, kSharedCopies };
const char* modes_name(Modes m) {
  switch (m) {
    case Modes::kMixedBatch: return "teacher-forced/free/mixed";
    case Modes::kAllFree: return "all free";
    case Modes::kAllTeacherForced: return "all teacher-forced";
    case Modes::kSharedReadout: return "mixed, one shared readout";
    case Modes::kSharedCopies: return "mixed, a copy of one readout per run";
  }
  return "";
}

// one reservoir's batch of nb runs and everything it writes
struct Batch {
  std::vector<Seq> seqs;
  std::vector<Readout> readouts;
  std::vector<std::vector<double>> x0s, y0s;
  std::vector<RunSpec> runs;
  std::vector<Outputs> outs;
};

const std::uint8_t kForced[9] = {1, 0, 1, 0, 0, 1, 0, 1, 1};
const double kY0[9] = {0.3, -0.2, 0.1, 0.0, -0.4, 0.25, -0.1, 0.2, 0.05};

// runs with different modes, step ranges, washouts, start states and readouts, so that columns
// finish at different steps and the feature blocks, predictions and fed-back outputs all differ
std::unique_ptr<Batch> make_batch(const Reservoir& res, int nb, Modes modes) {
  const ReservoirParams& p = res.params;
  auto batch = std::make_unique<Batch>();
  Batch& bt = *batch;
  bt.seqs.reserve(nb);
  bt.readouts.reserve(nb);
  bt.x0s.reserve(nb);
  bt.y0s.reserve(nb);
  bt.outs.resize(nb);
  const int length = 24;
  for (int b = 0; b < nb; ++b) {
    bt.seqs.push_back(make_seq(make_key(21, b), length, p.inputs, p.outputs));
    const bool one = modes == Modes::kSharedReadout || modes == Modes::kSharedCopies;
    if (!one) bt.readouts.push_back(make_readout(make_key(22, b), FeatureSpec{true, true, b % 2 == 0, b % 3 != 1}, p));
    else if (modes == Modes::kSharedCopies || b == 0) bt.readouts.push_back(make_readout(make_key(22, 0), FeatureSpec{true, true, true, true}, p));
    RunSpec r;
    r.seq = bt.seqs.back().view();
    r.run_id = 500 + b;
    r.mode = modes == Modes::kAllFree            ? RunMode::kFree
             : modes == Modes::kAllTeacherForced ? RunMode::kTeacherForced
                                                 : static_cast<RunMode>(b % 3);
    r.t_begin = b % 4;
    r.t_end = b % 5 == 3 ? length - 6 : -1;
    r.washout = b % 3;
    r.readout = &bt.readouts.back();
    r.noise = b % 4 != 2;  // noisy and noise-free columns side by side
    if (r.mode == RunMode::kMixed) r.forced = kForced;
    if (b % 3 != 0) {
      RngStream rng(make_key(23, b));
      bt.x0s.emplace_back(p.size);
      for (double& v : bt.x0s.back()) v = rng.uniform(-0.5, 0.5);
      r.x0 = bt.x0s.back().data();
    }
    if (r.mode != RunMode::kTeacherForced && b % 2 == 1) r.y0 = kY0;
    attach_outputs(r, p, bt.outs[b]);
    bt.runs.push_back(r);
  }
  return batch;
}

std::unique_ptr<Batch> run_with(KernelIsa isa, const Reservoir& res, int nb, Modes modes, Precision prec,
                                ExecutionContext& ctx) {
  std::unique_ptr<Batch> bt = make_batch(res, nb, modes);
  Collector col;
  for (int b = 0; b < nb; ++b) col.outs[{0, b}] = &bt->outs[b];
  std::vector<ReservoirRuns> batch(1);
  batch[0].reservoir = &res;
  batch[0].runs = bt->runs;
  RunOptions opt;
  opt.precision = prec;
  opt.features = FeatureSpec{true, true, true, true};
  opt.sink = col.sink();
  opt.block_rows = 7;
  run_batch_with(isa, batch, opt, ctx);
  return bt;
}

void expect_set_matches_portable(KernelIsa isa, const Reservoir& res, const std::vector<int>& batch_sizes,
                                 const std::vector<Modes>& mode_sets, Precision prec, const std::string& shape) {
  ExecutionContext ctx(1);
  for (Modes modes : mode_sets)
    for (int nb : batch_sizes) {
      const std::unique_ptr<Batch> want = run_with(KernelIsa::kPortable, res, nb, modes, prec, ctx);
      const std::unique_ptr<Batch> got = run_with(isa, res, nb, modes, prec, ctx);
      for (int b = 0; b < nb; ++b)
        expect_identical(got->outs[b], want->outs[b],
                         std::string(kernel_isa_name(isa)) + " " + shape + " B=" + std::to_string(nb) + " " +
                             modes_name(modes) + " run " + std::to_string(b));
      if (::testing::Test::HasFailure()) return;  // one report per shape is enough
    }
}

ReservoirParams shape_params(const Shape& s, std::uint64_t seed) {
  ReservoirParams p;
  p.size = s.size;
  p.connectivity = s.connectivity;
  p.inputs = s.inputs;
  p.outputs = s.outputs;
  p.spectral_radius = 0.9;
  p.input = {InputWeights::Kind::kTernary, 0.4, 0.2, 0.2};
  p.feedback = s.feedback;
  p.feedback_weights = {InputWeights::Kind::kTernary, 0.3, 0.2, 0.2};
  p.bias = 0.05;
  p.bias_scale = 0.1;
  p.state_noise = 0.01;
  p.seed = seed;
  return p;
}

// why a set cannot be checked here, or empty
std::string why_not_run(KernelIsa isa) {
  if (!kernel_isa_compiled(isa)) return std::string("the ") + kernel_isa_name(isa) + " kernels are not built on this architecture";
  if (!kernel_isa_supported(isa)) return std::string("this CPU cannot run the ") + kernel_isa_name(isa) + " kernels";
  return "";
}

std::string isa_param_name(const ::testing::TestParamInfo<std::tuple<KernelIsa, Precision>>& info) {
  return std::string(kernel_isa_name(std::get<0>(info.param))) +
         (std::get<1>(info.param) == Precision::kFloat ? "_float" : "_double");
}

class KernelCrossCheck : public ::testing::TestWithParam<std::tuple<KernelIsa, Precision>> {};

TEST_P(KernelCrossCheck, SameBitsAsPortable) {
  const auto [isa, prec] = GetParam();
  if (const std::string why = why_not_run(isa); !why.empty()) GTEST_SKIP() << why;
  const std::vector<int> sizes(std::begin(kBatchSizes), std::end(kBatchSizes));
  for (const Shape& s : kShapes) {
    const Reservoir res = build_reservoir(shape_params(s, 7 + static_cast<std::uint64_t>(s.size)));
    expect_set_matches_portable(isa, res, sizes,
                                {Modes::kMixedBatch, Modes::kAllFree, Modes::kAllTeacherForced, Modes::kSharedReadout},
                                prec, s.name());
    if (HasFailure()) return;
  }
}

// one Readout shared by a batch's runs (broadcast weights) gives the bits of a copy per run
// (the chunked layout), in every set this CPU runs, portable included
TEST(KernelReadout, ASharedReadoutGivesTheBitsOfACopyPerRun) {
  ExecutionContext ctx(1);
  for (KernelIsa isa : kAllKernelIsas) {
    if (!why_not_run(isa).empty()) continue;
    for (Precision prec : {Precision::kDouble, Precision::kFloat})
      for (const Shape& s : kShapes) {
        const Reservoir res = build_reservoir(shape_params(s, 11 + static_cast<std::uint64_t>(s.size)));
        for (int nb : {2, 3, 8, 9, 17}) {
          const std::unique_ptr<Batch> shared = run_with(isa, res, nb, Modes::kSharedReadout, prec, ctx);
          const std::unique_ptr<Batch> copies = run_with(isa, res, nb, Modes::kSharedCopies, prec, ctx);
          ASSERT_EQ(shared->readouts.size(), 1u);
          ASSERT_EQ(copies->readouts.size(), static_cast<std::size_t>(nb));
          for (int b = 0; b < nb; ++b)
            expect_identical(shared->outs[b], copies->outs[b],
                             std::string(kernel_isa_name(isa)) + " " + s.name() + " B=" + std::to_string(nb) + " run " +
                                 std::to_string(b));
          if (HasFailure()) return;
        }
      }
  }
}

// N = 32768 + 3: at B = 2 the stacked offsets (rows x 2) no longer fit 16 bits, so the AVX-512
// rows kernel gathers. Beyond build_reservoir's size limit, so the weights are set by hand
// (sparse, 3 per row, spectral radius not scaled: the states stay bounded by tanh).
TEST_P(KernelCrossCheck, SameBitsAsPortableBeyondSixteenBitOffsets) {
  const auto [isa, prec] = GetParam();
  if (const std::string why = why_not_run(isa); !why.empty()) GTEST_SKIP() << why;
  Reservoir res;
  res.params = shape_params({32768 + 3, 0.0001, 1, 1, true}, 3);
  const int n = res.params.size;
  RngStream rng(make_key(31));
  std::vector<Eigen::Triplet<double>> entries;
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) entries.emplace_back(i, (i * 7919 + k * 104729) % n, rng.uniform(-0.5, 0.5));
  res.w_res.resize(n, n);
  res.w_res.setFromTriplets(entries.begin(), entries.end());
  res.w_in = Eigen::MatrixXd::Constant(n, 1, 0.3);
  res.w_fb = Eigen::MatrixXd::Constant(n, 1, -0.2);
  res.bias = Eigen::VectorXd::Constant(n, 0.05);
  expect_set_matches_portable(isa, res, {1, 2}, {Modes::kMixedBatch}, prec, "N=" + std::to_string(n));
}

INSTANTIATE_TEST_SUITE_P(Sets, KernelCrossCheck,
                         ::testing::Combine(::testing::Values(KernelIsa::kAvx2, KernelIsa::kAvx512),
                                            ::testing::Values(Precision::kDouble, Precision::kFloat)),
                         isa_param_name);

TEST(KernelDispatch, PicksTheBestSupportedSet) {
  const KernelIsa d = dispatched_kernel_isa();
  EXPECT_TRUE(kernel_isa_supported(d));
  EXPECT_TRUE(kernel_isa_supported(KernelIsa::kPortable));
  for (KernelIsa isa : kAllKernelIsas) {
    if (static_cast<int>(isa) > static_cast<int>(d)) {
      EXPECT_FALSE(kernel_isa_supported(isa)) << kernel_isa_name(isa);
    }
  }
  EXPECT_STREQ(kernel_isa_name(KernelIsa::kPortable), "portable");
  EXPECT_STREQ(kernel_isa_name(KernelIsa::kAvx2), "avx2");
  EXPECT_STREQ(kernel_isa_name(KernelIsa::kAvx512), "avx512");
}

TEST(KernelDispatch, AnUnsupportedSetIsAnErrorNamingIt) {
  const Reservoir res = build_reservoir(shape_params(kShapes[2], 1));
  const std::unique_ptr<Batch> bt = make_batch(res, 2, Modes::kAllTeacherForced);
  std::vector<ReservoirRuns> batch(1);
  batch[0].reservoir = &res;
  batch[0].runs = bt->runs;
  ExecutionContext ctx(1);
  int unsupported = 0;
  for (KernelIsa isa : kAllKernelIsas) {
    if (kernel_isa_supported(isa)) continue;
    ++unsupported;
    try {
      run_batch_with(isa, batch, {}, ctx);
      ADD_FAILURE() << kernel_isa_name(isa);
    } catch (const Error& e) {
      EXPECT_EQ(e.field(), "kernel_isa");
      EXPECT_NE(std::string(e.what()).find(kernel_isa_name(isa)), std::string::npos) << e.what();
    }
  }
  if (unsupported == 0) GTEST_SKIP() << "this CPU runs every kernel set";
}

}  // namespace
}  // namespace rcnav::esn
