// Reservoir construction: determinism, connectivity and weight laws, spectral radius against a
// dense eigensolver, validation and JSON.
#include "rcnav/esn/reservoir.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Eigenvalues>

#include "rcnav/core/error.h"
#include "rcnav/core/rng.h"

extern "C" void dgeev_(const char* jobvl, const char* jobvr, const int* n, double* a, const int* lda, double* wr,
                       double* wi, double* vl, const int* ldvl, double* vr, const int* ldvr, double* work,
                       const int* lwork, int* info);

namespace rcnav::esn {
namespace {

ReservoirParams small_params() {
  ReservoirParams p;
  p.size = 60;
  p.inputs = 5;
  p.outputs = 2;
  p.connectivity = 0.1;
  p.feedback = true;
  p.bias = 0.1;
  p.bias_scale = 0.05;
  p.seed = 11;
  return p;
}

double dense_radius(const Eigen::SparseMatrix<double, Eigen::RowMajor, int>& w) {
  Eigen::EigenSolver<Eigen::MatrixXd> es(Eigen::MatrixXd(w), false);
  return es.eigenvalues().cwiseAbs().maxCoeff();
}

bool same_weights(const Reservoir& a, const Reservoir& b) {
  return Eigen::MatrixXd(a.w_res) == Eigen::MatrixXd(b.w_res) && a.w_in == b.w_in &&
         a.w_fb == b.w_fb && a.bias == b.bias;
}

TEST(Reservoir, DeterministicForASeedDifferentAcrossSeeds) {
  ReservoirParams p = small_params();
  Reservoir a = build_reservoir(p), b = build_reservoir(p);
  EXPECT_TRUE(same_weights(a, b));
  p.seed = 12;
  Reservoir c = build_reservoir(p);
  EXPECT_FALSE(Eigen::MatrixXd(a.w_res) == Eigen::MatrixXd(c.w_res));
  EXPECT_FALSE(a.w_in == c.w_in);
  EXPECT_FALSE(a.w_fb == c.w_fb);
  EXPECT_FALSE(a.bias == c.bias);
}

// The unscaled radius of an earlier build with the same UnscaledKey gives the same weights bit for
// bit at another spectral radius, leak rate or scale; a key field changed changes the radius.
TEST(Reservoir, KnownUnscaledRadiusGivesTheSameWeights) {
  ReservoirParams p = small_params();
  p.size = 300;
  const Reservoir first = build_reservoir(p);
  ASSERT_GT(first.unscaled_radius, 0.0);
  for (double rho : {0.5, 1.3}) {
    ReservoirParams q = p;
    q.spectral_radius = rho;
    q.leak_rate = 0.3;
    q.input.scale = 2.0;
    ASSERT_FALSE(UnscaledKey(q) < UnscaledKey(p) || UnscaledKey(p) < UnscaledKey(q));
    const Reservoir full = build_reservoir(q), cached = build_reservoir(q, first.unscaled_radius);
    EXPECT_TRUE(same_weights(full, cached)) << rho;
    EXPECT_EQ(full.unscaled_radius, cached.unscaled_radius);
  }
  ReservoirParams other = p;
  other.seed += 1;
  EXPECT_TRUE(UnscaledKey(p) < UnscaledKey(other) || UnscaledKey(other) < UnscaledKey(p));
  EXPECT_NE(build_reservoir(other).unscaled_radius, first.unscaled_radius);
  // a wrong radius shows: the scaled weights differ
  EXPECT_FALSE(same_weights(build_reservoir(p, first.unscaled_radius * 1.01), first));
}

TEST(Reservoir, MatricesIndependentOfEachOthersSizes) {
  ReservoirParams p = small_params();
  Reservoir a = build_reservoir(p);
  p.inputs = 9;
  p.outputs = 4;
  Reservoir b = build_reservoir(p);
  EXPECT_TRUE(Eigen::MatrixXd(a.w_res) == Eigen::MatrixXd(b.w_res));
  EXPECT_TRUE(a.bias == b.bias);
  // a row of Win keeps its first entries when more inputs are added
  EXPECT_TRUE(a.w_in == b.w_in.leftCols(5));
}

TEST(Reservoir, ConnectivityIsExactPerRow) {
  ReservoirParams p = small_params();
  p.size = 200;
  p.connectivity = 0.05;
  Reservoir r = build_reservoir(p);
  EXPECT_EQ(r.w_res.nonZeros(), 200 * 10);
  for (int i = 0; i < 200; ++i) {
    EXPECT_EQ(r.w_res.outerIndexPtr()[i + 1] - r.w_res.outerIndexPtr()[i], 10);
    for (Eigen::SparseMatrix<double, Eigen::RowMajor, int>::InnerIterator it(r.w_res, i); it; ++it)
      EXPECT_NE(it.value(), 0.0);
  }
  // columns are spread uniformly: every column is hit about 10 times (Poisson-ish spread)
  Eigen::VectorXd per_col = Eigen::VectorXd::Zero(200);
  for (int k = 0; k < r.w_res.nonZeros(); ++k) per_col[r.w_res.innerIndexPtr()[k]] += 1;
  EXPECT_NEAR(per_col.mean(), 10.0, 1e-12);
  EXPECT_LT(per_col.maxCoeff(), 30);
}

TEST(Reservoir, TernaryProbabilitiesWithinTolerance) {
  ReservoirParams p = small_params();
  p.size = 500;
  p.inputs = 40;
  p.input = {InputWeights::Kind::kTernary, 0.2, 0.15, 0.15};
  p.feedback_weights = {InputWeights::Kind::kTernary, 0.4, 0.2, 0.3};
  p.outputs = 20;
  Reservoir r = build_reservoir(p);
  auto frac = [](const Eigen::MatrixXd& m, double v) {
    return static_cast<double>((m.array() == v).count()) / static_cast<double>(m.size());
  };
  // n = 20000 / 10000 draws: 4 standard deviations of a binomial fraction
  const double n_in = 500.0 * 40, n_fb = 500.0 * 20;
  EXPECT_NEAR(frac(r.w_in, -0.2), 0.15, 4 * std::sqrt(0.15 * 0.85 / n_in));
  EXPECT_NEAR(frac(r.w_in, 0.2), 0.15, 4 * std::sqrt(0.15 * 0.85 / n_in));
  EXPECT_NEAR(frac(r.w_in, 0.0), 0.70, 4 * std::sqrt(0.7 * 0.3 / n_in));
  EXPECT_NEAR(frac(r.w_fb, -0.4), 0.2, 4 * std::sqrt(0.2 * 0.8 / n_fb));
  EXPECT_NEAR(frac(r.w_fb, 0.4), 0.3, 4 * std::sqrt(0.3 * 0.7 / n_fb));
  // uniform law: U(-a, a), mean 0 and variance a^2 / 3
  p.input = {InputWeights::Kind::kUniform, 0.6, 0, 0};
  Reservoir u = build_reservoir(p);
  EXPECT_LE(u.w_in.cwiseAbs().maxCoeff(), 0.6);
  EXPECT_NEAR(u.w_in.mean(), 0.0, 4 * 0.6 / std::sqrt(3.0 * n_in));
  EXPECT_NEAR(u.w_in.array().square().mean(), 0.12, 0.01);
  // bias: constant plus U(-bias_scale, bias_scale)
  EXPECT_NEAR(r.bias.mean(), 0.1, 4 * 0.05 / std::sqrt(3.0 * 500));
  EXPECT_LE((r.bias.array() - 0.1).abs().maxCoeff(), 0.05);
  EXPECT_GT((r.bias.array() - 0.1).abs().maxCoeff(), 0.04);
}

TEST(Reservoir, SpectralRadiusMatchesDenseSolver) {
  for (int n : {10, 50, 200}) {
    for (auto dist : {ReservoirParams::Distribution::kUniform, ReservoirParams::Distribution::kNormal,
                      ReservoirParams::Distribution::kTernary}) {
      ReservoirParams p = small_params();
      p.size = n;
      p.connectivity = n == 10 ? 0.3 : 0.1;
      p.distribution = dist;
      p.spectral_radius = 0;  // unscaled
      Reservoir r = build_reservoir(p);
      const double dense = dense_radius(r.w_res);
      EXPECT_NEAR(spectral_radius(r.w_res), dense, 1e-8 * dense) << "n=" << n;
      EXPECT_NEAR(r.unscaled_radius, dense, 1e-8 * dense);
      // scaled to the target
      p.spectral_radius = 0.9;
      Reservoir s = build_reservoir(p);
      EXPECT_NEAR(dense_radius(s.w_res), 0.9, 1e-8) << "n=" << n;
    }
  }
}

// every eigenvalue of the dense matrix by LAPACK (OpenBLAS's dgeev): the independent reference
// at sizes where Eigen's dense solver would take too long for a test
double lapack_radius(const Eigen::SparseMatrix<double, Eigen::RowMajor, int>& w) {
  Eigen::MatrixXd a(w);
  int n = static_cast<int>(a.rows()), lwork = -1, info = 0, one = 1;
  std::vector<double> wr(n), wi(n);
  double query = 0.0, dummy = 0.0;
  dgeev_("N", "N", &n, a.data(), &n, wr.data(), wi.data(), &dummy, &one, &dummy, &one, &query, &lwork, &info);
  lwork = static_cast<int>(query);
  std::vector<double> work(lwork);
  dgeev_("N", "N", &n, a.data(), &n, wr.data(), wi.data(), &dummy, &one, &dummy, &one, work.data(), &lwork, &info);
  EXPECT_EQ(info, 0);
  double r = 0.0;
  for (int i = 0; i < n; ++i) r = std::max(r, std::hypot(wr[i], wi[i]));
  return r;
}

TEST(Reservoir, ArnoldiSpectralRadiusMatchesLapackAtLargeSizes) {
  // Sizes past the dense cut-off (kDenseRadiusMax), where the radius comes from Arnoldi. N = 2000
  // seed 110 (40 non-zeros per row) is the reservoir whose radius the former setting (3 tracked
  // eigenvalues, 30 vectors, 1e-12) got 0.84 % low: it settled on an inner eigenvalue.
  struct Case { int n; double connectivity; std::uint64_t seed; ReservoirParams::Distribution dist; };
  const Case cases[] = {{101, 0.3, 3, ReservoirParams::Distribution::kUniform},
                        {400, 0.1, 100, ReservoirParams::Distribution::kUniform},
                        {700, 0.1, 5, ReservoirParams::Distribution::kNormal},
                        {900, 0.05, 6, ReservoirParams::Distribution::kTernary},
                        {2000, 0.02, 110, ReservoirParams::Distribution::kUniform}};
  for (const Case& c : cases) {
    ReservoirParams p = small_params();
    p.size = c.n;
    p.connectivity = c.connectivity;
    p.distribution = c.dist;
    p.seed = c.seed;
    p.spectral_radius = 0;  // unscaled
    const Reservoir r = build_reservoir(p);
    const double dense = lapack_radius(r.w_res);
    EXPECT_NEAR(r.unscaled_radius, dense, 1e-10 * dense) << "n=" << c.n << " seed=" << c.seed;
  }
}

TEST(Reservoir, SpectralRadiusTinyAndDegenerateMatrices) {
  using Sp = Eigen::SparseMatrix<double, Eigen::RowMajor, int>;
  Eigen::MatrixXd d1(1, 1);
  d1 << -0.7;
  EXPECT_DOUBLE_EQ(spectral_radius(Sp(d1.sparseView())), 0.7);
  Eigen::MatrixXd d2(2, 2);
  d2 << 0.0, 2.0, -0.5, 0.0;  // eigenvalues +-i
  EXPECT_NEAR(spectral_radius(Sp(d2.sparseView())), 1.0, 1e-15);
  d2 << 1.0, 2.0, 3.0, 4.0;
  EXPECT_NEAR(spectral_radius(Sp(d2.sparseView())), dense_radius(Sp(d2.sparseView())), 1e-12);
  Sp zero(40, 40);
  EXPECT_EQ(spectral_radius(zero), 0.0);
  Eigen::MatrixXd d3 = Eigen::MatrixXd::Zero(3, 3);
  d3(0, 1) = 1.0;
  d3(1, 2) = 2.0;
  d3(2, 0) = 0.5;  // a 3-cycle: |lambda| = 1
  EXPECT_NEAR(spectral_radius(Sp(d3.sparseView())), 1.0, 1e-10);
  // a size-1 or size-2 reservoir is built without Arnoldi
  ReservoirParams p = small_params();
  p.size = 2;
  p.connectivity = 1.0;
  Reservoir r = build_reservoir(p);
  EXPECT_NEAR(dense_radius(r.w_res), 0.9, 1e-9);
}

TEST(Reservoir, ValidationNamesTheField) {
  auto field_of = [](ReservoirParams p) {
    try {
      p.validate();
    } catch (const Error& e) {
      return e.field();
    }
    return std::string("(none)");
  };
  ReservoirParams p = small_params();
  EXPECT_EQ(field_of(p), "(none)");
  ReservoirParams q = p;
  q.connectivity = 0;
  EXPECT_EQ(field_of(q), "reservoir.connectivity");
  q = p;
  q.connectivity = 1.5;
  EXPECT_EQ(field_of(q), "reservoir.connectivity");
  q = p;
  q.size = 0;
  EXPECT_EQ(field_of(q), "reservoir.size");
  q = p;
  q.leak_rate = 0;
  EXPECT_EQ(field_of(q), "reservoir.leak_rate");
  q = p;
  q.spectral_radius = -1;
  EXPECT_EQ(field_of(q), "reservoir.spectral_radius");
  q = p;
  q.state_noise = -0.1;
  EXPECT_EQ(field_of(q), "reservoir.state_noise");
  q = p;
  q.input.p_minus = 0.7;
  q.input.p_plus = 0.7;
  EXPECT_EQ(field_of(q), "reservoir.input.p_plus");
  q = p;
  q.feedback_weights.scale = -1;
  EXPECT_EQ(field_of(q), "reservoir.feedback_weights.scale");
  q = p;
  q.bias_scale = -1;
  EXPECT_EQ(field_of(q), "reservoir.bias_scale");
  q = p;
  q.outputs = 0;
  EXPECT_EQ(field_of(q), "reservoir.outputs");
  q = p;
  q.size = 20000;
  q.connectivity = 1.0;
  try {
    q.validate();
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kLimit);
  }
  EXPECT_THROW(build_reservoir(q), Error);
}

TEST(Reservoir, JsonRoundTripAndStrictKeys) {
  ReservoirParams p = small_params();
  p.distribution = ReservoirParams::Distribution::kTernary;
  p.activation = Activation::kIdentity;
  p.input = {InputWeights::Kind::kUniform, 0.3, 0.1, 0.2};
  p.leak_rate = 0.5;
  p.state_noise = 0.01;
  p.noise_in_free_run = true;
  p.state_noise_at = NoiseAt::kActivation;
  p.seed = 123456789012345ull;
  const Json j = p.to_json();
  const ReservoirParams q = ReservoirParams::from_json(j);
  EXPECT_EQ(q.to_json(), j);
  EXPECT_TRUE(same_weights(build_reservoir(p), build_reservoir(q)));
  EXPECT_EQ(j["distribution"], "ternary");
  EXPECT_EQ(j["activation"], "identity");
  EXPECT_EQ(j["state_noise_at"], "activation");
  EXPECT_EQ(j["input"]["kind"], "uniform");

  // partial objects keep the defaults
  const ReservoirParams d = ReservoirParams::from_json(parse_json(R"({"size": 50, "input": {"scale": 0.4}})"));
  EXPECT_EQ(d.size, 50);
  EXPECT_EQ(d.input.scale, 0.4);
  EXPECT_EQ(d.input.p_minus, ReservoirParams{}.input.p_minus);

  auto field_of = [](const char* text) {
    try {
      ReservoirParams::from_json(parse_json(text));
    } catch (const Error& e) {
      return e.field();
    }
    return std::string("(none)");
  };
  EXPECT_EQ(field_of(R"({"sizee": 3})"), "reservoir.sizee");
  EXPECT_EQ(field_of(R"({"input": {"kind": "ternary", "skale": 1}})"), "reservoir.input.skale");
  EXPECT_EQ(field_of(R"({"distribution": "cauchy"})"), "reservoir.distribution");
  EXPECT_EQ(field_of(R"({"activation": "relu"})"), "reservoir.activation");
  EXPECT_EQ(field_of(R"({"state_noise_at": "input"})"), "reservoir.state_noise_at");
  EXPECT_EQ(field_of(R"({"input": {"kind": "dense"}})"), "reservoir.input.kind");
  EXPECT_EQ(field_of(R"({"connectivity": 2})"), "reservoir.connectivity");
  EXPECT_EQ(field_of(R"({"size": "big"})"), "reservoir.size");
}

}  // namespace
}  // namespace rcnav::esn
