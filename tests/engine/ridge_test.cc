#include "rcnav/esn/ridge.h"

#include <gtest/gtest.h>

#include <memory>

#include <Eigen/Dense>

#include "rcnav/core/error.h"
#include "rcnav/core/rng.h"

namespace rcnav::esn {
namespace {

using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct Problem {
  RowMat x, y;
  GramStats g;
};

// n samples of f features, the last one a constant 1 (bias), targets = random linear map + noise
Problem make_problem(int n, int f, int m, std::uint64_t seed) {
  RngStream rng(make_key(seed, 21));
  Problem p;
  p.x.resize(n, f);
  p.y.resize(n, m);
  for (int t = 0; t < n; ++t) {
    for (int j = 0; j + 1 < f; ++j) p.x(t, j) = rng.normal();
    p.x(t, f - 1) = 1.0;
  }
  Eigen::MatrixXd w(f, m);
  for (int j = 0; j < f; ++j)
    for (int o = 0; o < m; ++o) w(j, o) = rng.uniform(-1, 1);
  for (int t = 0; t < n; ++t)
    for (int o = 0; o < m; ++o) p.y(t, o) = p.x.row(t).dot(w.col(o)) + 0.1 * rng.normal() + 2.0;
  GramAccumulator acc(f, m, 1);
  acc.add(p.x.data(), f, p.y.data(), m, n, 0);
  acc.finish();
  p.g = acc.group(0);
  return p;
}

// reference 1: the explicit normal equations, dense LDLT
Eigen::MatrixXd ref_normal(const Problem& p, double lambda, int unpenalised) {
  Eigen::MatrixXd x = p.x, y = p.y;
  Eigen::MatrixXd a = x.transpose() * x;
  for (int i = 0; i < a.rows(); ++i)
    if (i != unpenalised) a(i, i) += lambda;
  return a.ldlt().solve(x.transpose() * y).transpose();
}

// reference 2: the augmented least-squares problem [X; sqrt(λ D)] W = [Y; 0], column-pivoted QR
Eigen::MatrixXd ref_augmented(const Problem& p, double lambda, int unpenalised) {
  const Eigen::Index n = p.x.rows(), f = p.x.cols(), m = p.y.cols();
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(n + f, f), b = Eigen::MatrixXd::Zero(n + f, m);
  a.topRows(n) = p.x;
  b.topRows(n) = p.y;
  for (Eigen::Index i = 0; i < f; ++i) a(n + i, i) = (i == unpenalised) ? 0.0 : std::sqrt(lambda);
  return a.colPivHouseholderQr().solve(b).transpose();
}

double rel_diff(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) { return (a - b).norm() / b.norm(); }

class RidgeBackends : public ::testing::TestWithParam<RidgeBackend> {};

TEST_P(RidgeBackends, MatchesDirectSolves) {
  Problem p = make_problem(200, 31, 3, 1);
  RidgeSolver s(31, 3, GetParam());
  for (double lambda : {1e-8, 1e-3, 1.0, 100.0}) {
    RidgeResult r = s.solve(p.g, lambda, -1, 1e-12);
    EXPECT_EQ(r.jitter, 0.0);
    EXPECT_EQ(r.lambda, lambda);
    EXPECT_LT(rel_diff(r.w_out, ref_normal(p, lambda, -1)), 1e-10) << lambda;
    EXPECT_LT(rel_diff(r.w_out, ref_augmented(p, lambda, -1)), 1e-9) << lambda;
  }
}

TEST_P(RidgeBackends, BiasUnpenalisedMatchesReference) {
  Problem p = make_problem(150, 12, 2, 2);
  RidgeOptions o;
  o.lambda = 10.0;
  o.backend = GetParam();
  o.penalise_bias = false;
  RidgeResult r = solve_ridge(p.g, o, 11);
  EXPECT_LT(rel_diff(r.w_out, ref_augmented(p, 10.0, 11)), 1e-9);
  EXPECT_LT(rel_diff(r.w_out, ref_normal(p, 10.0, 11)), 1e-10);
  // with a large λ the penalised bias is pulled to 0, the unpenalised one keeps the target mean
  o.penalise_bias = true;
  o.lambda = 1e6;
  RidgeResult pen = solve_ridge(p.g, o, 11);
  EXPECT_LT(rel_diff(pen.w_out, ref_augmented(p, 1e6, -1)), 1e-9);
  o.penalise_bias = false;
  RidgeResult unpen = solve_ridge(p.g, o, 11);
  EXPECT_NEAR(unpen.w_out(0, 11), p.y.col(0).mean(), 0.05);
  EXPECT_LT(std::abs(pen.w_out(0, 11)), 0.01);
}

TEST_P(RidgeBackends, SingularSystemFallsBackToJitter) {
  // duplicate feature columns and an all-zero column, λ = 0: XᵀX is singular
  Problem p = make_problem(60, 5, 1, 3);
  RowMat x(60, 7);
  x << p.x.leftCols(4), p.x.col(0), Eigen::VectorXd::Zero(60), p.x.col(4);
  GramAccumulator acc(7, 1, 1);
  acc.add(x.data(), 7, p.y.data(), 1, 60, 0);
  acc.finish();
  RidgeSolver s(7, 1, GetParam());
  RidgeResult r = s.solve(acc.group(0), 0.0, 6, 1e-12);
  EXPECT_GT(r.jitter, 0.0);
  EXPECT_TRUE(r.w_out.allFinite());
  // the fit is still (close to) the least-squares optimum: duplicates share the weight
  Eigen::MatrixXd pred = x * r.w_out.transpose();
  Eigen::MatrixXd ls = ref_augmented(p, 0.0, -1);
  Eigen::MatrixXd pred_ls = p.x * ls.transpose();
  EXPECT_LT((pred - pred_ls).norm() / pred_ls.norm(), 1e-6);
}

TEST_P(RidgeBackends, NonFiniteInputIsANumericalError) {
  Problem p = make_problem(30, 4, 1, 4);
  p.g.xtx(1, 1) = std::numeric_limits<double>::quiet_NaN();
  RidgeSolver s(4, 1, GetParam());
  try {
    s.solve(p.g, 1e-3, 3, 1e-12, "reservoirs[2].ridge");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kNumerical);
    EXPECT_EQ(e.field(), "reservoirs[2].ridge");
  }
}

TEST_P(RidgeBackends, IndefiniteMatrixIsANumericalError) {
  Problem p = make_problem(30, 4, 1, 5);
  p.g.xtx = -p.g.xtx;  // negative definite: no jitter can fix it
  RidgeSolver s(4, 1, GetParam());
  try {
    s.solve(p.g, 1e-3, -1, 1e-12);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kNumerical);
    EXPECT_EQ(e.field(), "ridge.lambda");
  }
}

INSTANTIATE_TEST_SUITE_P(Backends, RidgeBackends, ::testing::Values(RidgeBackend::kLapack, RidgeBackend::kCholmod, RidgeBackend::kEigen),
                         [](const auto& info) { return std::string(ridge_backend_name(info.param)); });

// The Eigen backend's own blocked factorisation (ridge.cc: panel solve by rows, Eigen's unblocked
// diagonal blocks and rank updates) at sizes around its block and panel edges: its solve of
// A x = b must leave a residual at rounding level (an independent check that needs no other
// factorisation), and a matrix whose leading minor fails inside a later block must be reported.
TEST(Ridge, EigenBlockedCholeskySolvesAtEverySizeAndFindsALateIndefiniteMinor) {
  for (int n : {1, 2, 31, 32, 47, 48, 49, 63, 130, 257, 402, 1030}) {
    RngStream rng(make_key(77, static_cast<std::uint64_t>(n)));
    Eigen::MatrixXd x(n + 20, n), b(n, 2);
    for (Eigen::Index i = 0; i < x.size(); ++i) x.data()[i] = rng.normal();
    for (Eigen::Index i = 0; i < b.size(); ++i) b.data()[i] = rng.normal();
    const Eigen::MatrixXd a = x.transpose() * x + 1e-3 * Eigen::MatrixXd::Identity(n, n);
    std::unique_ptr<CholeskySolver> chol = make_cholesky_solver(RidgeBackend::kEigen, n);
    Eigen::MatrixXd work = a, sol = b;
    ASSERT_TRUE(chol->factor(work)) << "n=" << n;
    chol->solve(sol);
    const double residual = (a * sol - b).norm() / (a.norm() * sol.norm() + b.norm());
    EXPECT_LT(residual, 1e-14) << "n=" << n;
    if (n >= 130) {  // row and column k := those of k-1, and a_kk 1 less: pivot k is -1
      Eigen::MatrixXd bad = a;
      const Eigen::Index k = n - 4;
      bad.row(k) = bad.row(k - 1);
      bad.col(k) = bad.col(k - 1);
      bad(k, k) = bad(k - 1, k - 1) - 1.0;
      EXPECT_FALSE(chol->factor(bad)) << "n=" << n;
    }
  }
}

TEST(Ridge, BackendsAgreeOnLargerSystem) {
  Problem p = make_problem(600, 257, 3, 6);
  RidgeSolver a(257, 3, RidgeBackend::kLapack), b(257, 3, RidgeBackend::kCholmod), c(257, 3, RidgeBackend::kEigen);
  for (double lambda : {1e-6, 1e-2}) {
    RidgeResult ra = a.solve(p.g, lambda, 256, 1e-12), rb = b.solve(p.g, lambda, 256, 1e-12),
                rc = c.solve(p.g, lambda, 256, 1e-12);
    EXPECT_EQ(ra.backend, RidgeBackend::kLapack);
    EXPECT_EQ(rb.backend, RidgeBackend::kCholmod);
    EXPECT_EQ(rc.backend, RidgeBackend::kEigen);
    EXPECT_LT(rel_diff(ra.w_out, rb.w_out), 1e-11);
    EXPECT_LT(rel_diff(ra.w_out, rc.w_out), 1e-11);
  }
}

TEST(Ridge, WorkspaceReusedAcrossShapesAndBackendsGivesTheFreshSolversBits) {
  // one worker's workspace serves reservoirs of different sizes and backends in turn: every
  // solve must equal a fresh solver's bit for bit (no state leaks from the previous shape), and
  // the workspace keeps its buffers while the shape stays
  const Problem small = make_problem(300, 41, 2, 7), big = make_problem(400, 97, 3, 8);
  ReadoutWorkspace ws;
  struct Case { const Problem* p; RidgeBackend backend; double lambda; };
  const Case cases[] = {{&small, RidgeBackend::kEigen, 1e-3}, {&small, RidgeBackend::kEigen, 1e-1},
                        {&big, RidgeBackend::kEigen, 1e-4},   {&big, RidgeBackend::kLapack, 1e-4},
                        {&small, RidgeBackend::kAuto, 1e-3},  {&big, RidgeBackend::kCholmod, 1e-2}};
  for (const Case& c : cases) {
    const int f = c.p->g.features(), m = c.p->g.outputs();
    RidgeSolver fresh(f, m, c.backend);
    const RidgeResult want = fresh.solve(c.p->g, c.lambda, f - 1, 1e-12);
    const RidgeResult got = ws.solver(f, m, c.backend).solve(c.p->g, c.lambda, f - 1, 1e-12);
    EXPECT_EQ(got.backend, want.backend);
    EXPECT_TRUE(got.w_out == want.w_out) << f << " " << ridge_backend_name(c.backend);
    EXPECT_LT(rel_diff(got.w_out, ref_normal(*c.p, c.lambda, f - 1)), 1e-9);
  }
  RidgeSolver* a = &ws.solver(97, 3, RidgeBackend::kEigen);
  EXPECT_EQ(a, &ws.solver(97, 3, RidgeBackend::kAuto));  // kAuto is Eigen: the same solver
  GramStats* s = &ws.stats(ReadoutWorkspace::kCvTrain, 97, 3);
  EXPECT_EQ(s, &ws.stats(ReadoutWorkspace::kCvTrain, 97, 3));
  EXPECT_NE(s, &ws.stats(ReadoutWorkspace::kRoundsAll, 97, 3));
  EXPECT_EQ(ws.stats(ReadoutWorkspace::kCvTrain, 41, 2).features(), 41);  // remade for a new shape
}

TEST(Ridge, OptionsJsonAndValidation) {
  RidgeOptions o = RidgeOptions::from_json(parse_json(R"({"lambda": 0.5, "backend": "cholmod", "penalise_bias": true})"));
  EXPECT_EQ(o.lambda, 0.5);
  EXPECT_EQ(o.backend, RidgeBackend::kCholmod);
  EXPECT_TRUE(o.penalise_bias);
  RidgeOptions back = RidgeOptions::from_json(o.to_json());
  EXPECT_EQ(back.to_json(), o.to_json());
  try {
    RidgeOptions::from_json(parse_json(R"({"lambda": -1})"));
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.field(), "ridge.lambda");
  }
  try {
    RidgeOptions::from_json(parse_json(R"({"lamda": 1})"));
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.field(), "ridge.lamda");
  }
  EXPECT_THROW(RidgeOptions::from_json(parse_json(R"({"backend": "mkl"})")), Error);
  EXPECT_EQ(RidgeOptions::from_json(parse_json(R"({"backend": "eigen"})")).backend, RidgeBackend::kEigen);
  FeatureSpec spec;
  EXPECT_EQ(bias_column(spec, 10, 3, 2), 13);
  spec.bias = false;
  EXPECT_EQ(bias_column(spec, 10, 3, 2), -1);
}

}  // namespace
}  // namespace rcnav::esn
