#include "rcnav/esn/cv.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include "rcnav/core/error.h"
#include "rcnav/core/rng.h"

namespace rcnav::esn {
namespace {

using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Three folds of different sizes; features: 9 random (correlated) + bias; 2 outputs.
struct Data {
  std::vector<RowMat> x, y;
  GramAccumulator acc{10, 2, 3};
};

Data make_data() {
  Data d;
  RngStream rng(make_key(77, 1));
  const int sizes[3] = {40, 55, 33};
  Eigen::MatrixXd w(10, 2);
  for (int j = 0; j < 10; ++j) w(j, 0) = rng.uniform(-1, 1), w(j, 1) = rng.uniform(-1, 1);
  for (int f = 0; f < 3; ++f) {
    RowMat x(sizes[f], 10), y(sizes[f], 2);
    for (int t = 0; t < sizes[f]; ++t) {
      double common = rng.normal();
      for (int j = 0; j < 9; ++j) x(t, j) = common + 0.3 * rng.normal();
      x(t, 9) = 1.0;
      for (int o = 0; o < 2; ++o) y(t, o) = x.row(t).dot(w.col(o)) + 0.5 * rng.normal() + (o ? 1.5 : -0.5);
    }
    d.acc.add(x.data(), 10, y.data(), 2, sizes[f], f);
    d.x.push_back(x);
    d.y.push_back(y);
  }
  d.acc.finish();
  return d;
}

// brute force: explicit training matrix, direct solve, predict the held-out fold
Eigen::MatrixXd fit_direct(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y, double lambda, int unpenalised) {
  Eigen::MatrixXd a = x.transpose() * x;
  for (int i = 0; i < a.rows(); ++i)
    if (i != unpenalised) a(i, i) += lambda;
  return a.ldlt().solve(x.transpose() * y).transpose();
}

void stack_except(const Data& d, int held, Eigen::MatrixXd& x, Eigen::MatrixXd& y) {
  int n = 0;
  for (int f = 0; f < 3; ++f)
    if (f != held) n += static_cast<int>(d.x[f].rows());
  x.resize(n, 10);
  y.resize(n, 2);
  int r = 0;
  for (int f = 0; f < 3; ++f)
    if (f != held) {
      x.middleRows(r, d.x[f].rows()) = d.x[f];
      y.middleRows(r, d.y[f].rows()) = d.y[f];
      r += static_cast<int>(d.x[f].rows());
    }
}

TEST(Cv, GramValidationEqualsBruteForceRefits) {
  Data d = make_data();
  CvOptions cv;
  cv.lambdas = CvOptions::log_grid(1e-6, 1e3, 7);
  RidgeOptions ridge;
  CvResult res = cross_validate(d.acc, cv, ridge, 9);
  const CvReport& rep = res.report;
  ASSERT_EQ(rep.mse.size(), 7u * 3 * 2);
  std::vector<double> mean(7, 0.0);
  for (int l = 0; l < 7; ++l)
    for (int f = 0; f < 3; ++f) {
      Eigen::MatrixXd xt, yt;
      stack_except(d, f, xt, yt);
      Eigen::MatrixXd w = fit_direct(xt, yt, cv.lambdas[l], 9);
      Eigen::MatrixXd pred = d.x[f] * w.transpose();
      for (int o = 0; o < 2; ++o) {
        double mse = (pred.col(o) - d.y[f].col(o)).squaredNorm() / d.x[f].rows();
        double var = (d.y[f].col(o).array() - d.y[f].col(o).mean()).square().mean();
        EXPECT_NEAR(rep.mse[rep.index(l, f, o)], mse, 1e-9 * mse) << l << " " << f << " " << o;
        EXPECT_NEAR(rep.nmse[rep.index(l, f, o)], mse / var, 1e-9 * mse / var);
        mean[l] += mse / var / 6.0;
      }
    }
  int best = static_cast<int>(std::min_element(mean.begin(), mean.end()) - mean.begin());
  EXPECT_EQ(rep.best, best);
  EXPECT_EQ(rep.lambda, cv.lambdas[best]);
  for (int l = 0; l < 7; ++l) EXPECT_NEAR(rep.mean_nmse[l], mean[l], 1e-9 * mean[l]);
  // refit on everything with the chosen λ
  Eigen::MatrixXd xa, ya;
  stack_except(d, -1, xa, ya);
  Eigen::MatrixXd w = fit_direct(xa, ya, rep.lambda, 9);
  EXPECT_LT((res.readout.w_out - w).norm() / w.norm(), 1e-10);
  EXPECT_EQ(res.readout.lambda, rep.lambda);
  // the grid is not degenerate: the ends are worse than the best
  EXPECT_GT(mean[6], mean[best]);
}

TEST(Cv, ParallelFoldsAreBitIdentical) {
  Data d = make_data();
  CvOptions cv;
  RidgeOptions ridge;
  CvResult serial = cross_validate(d.acc, cv, ridge, 9);
  ExecutionContext ctx(2);
  CvResult par = cross_validate(d.acc, cv, ridge, 9, {}, &ctx);
  EXPECT_EQ(serial.report.mse, par.report.mse);
  EXPECT_EQ(serial.report.nmse, par.report.nmse);
  EXPECT_EQ(serial.readout.w_out, par.readout.w_out);
}

TEST(Cv, FreeRunValidatorScoresEveryCandidateOnce) {
  Data d = make_data();
  CvOptions cv;
  cv.lambdas = {1e-4, 1e-1, 1e2};
  cv.validation = CvOptions::Validation::kFreeRun;
  int calls = 0;
  // a stand-in validator: scores output 0 only by how far w_out(0, 0) is from 0.25
  auto validator = [&](const std::vector<CvCandidate>& cands, Eigen::MatrixXd& mse, Eigen::MatrixXd& nmse) {
    ++calls;
    ASSERT_EQ(cands.size(), 9u);
    for (std::size_t c = 0; c < cands.size(); ++c) {
      EXPECT_EQ(cands[c].w_out.rows(), 2);
      EXPECT_EQ(cands[c].w_out.cols(), 10);
      Eigen::MatrixXd xt, yt;
      stack_except(d, cands[c].fold, xt, yt);
      Eigen::MatrixXd w = fit_direct(xt, yt, cv.lambdas[cands[c].lambda_index], 9);
      EXPECT_LT((cands[c].w_out - w).norm() / w.norm(), 1e-10);
      mse(c, 0) = nmse(c, 0) = cands[c].lambda_index == 1 ? 0.1 : 0.5;
      mse(c, 1) = nmse(c, 1) = cands[c].lambda_index == 0 ? std::numeric_limits<double>::quiet_NaN() : 0.2;
    }
  };
  CvResult res = cross_validate(d.acc, cv, RidgeOptions{}, 9, validator);
  EXPECT_EQ(calls, 1);
  EXPECT_EQ(res.report.best, 1);
  EXPECT_TRUE(std::isinf(res.report.mean_nmse[0]));
  EXPECT_DOUBLE_EQ(res.report.mean_nmse[1], 0.15);
  EXPECT_EQ(res.report.nmse[res.report.index(2, 1, 0)], 0.5);
}

TEST(Cv, OptionsAndErrors) {
  CvOptions o = CvOptions::from_json(parse_json(R"({"lambda_min": 1e-4, "lambda_max": 1, "lambda_count": 5, "folds": 4})"));
  ASSERT_EQ(o.lambdas.size(), 5u);
  EXPECT_DOUBLE_EQ(o.lambdas[0], 1e-4);
  EXPECT_NEAR(o.lambdas[1], 1e-3, 1e-18);
  EXPECT_DOUBLE_EQ(o.lambdas[4], 1.0);
  EXPECT_EQ(o.folds, 4);
  EXPECT_EQ(CvOptions::from_json(o.to_json()).to_json(), o.to_json());
  try {
    CvOptions::from_json(parse_json(R"({"lambdas": [1, -2]})"));
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.field(), "cv.lambdas[1]");
  }
  EXPECT_THROW(CvOptions::from_json(parse_json(R"({"folds": 1})")), Error);
  EXPECT_THROW(CvOptions::from_json(parse_json(R"({"validation": "x"})")), Error);
  GramAccumulator one(3, 1, 1);
  one.finish();
  EXPECT_THROW(cross_validate(one, CvOptions{}, RidgeOptions{}, 2), Error);
  Data d = make_data();
  CvOptions fr;
  fr.validation = CvOptions::Validation::kFreeRun;
  EXPECT_THROW(cross_validate(d.acc, fr, RidgeOptions{}, 9), Error);
}

}  // namespace
}  // namespace rcnav::esn
