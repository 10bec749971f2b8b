#include "rcnav/esn/metrics.h"

#include <gtest/gtest.h>

#include <cmath>

#include "rcnav/core/error.h"

namespace rcnav::esn {
namespace {

TEST(Metrics, HandComputedMseNmseNrmse) {
  Eigen::MatrixXd d(4, 2), p(4, 2);
  // output 0: targets 0,1,2,3 (mean 1.5, population variance 1.25); errors 1,0,-1,0 -> MSE 0.5
  // output 1: targets 2,2,4,4 (mean 3, variance 1);                   errors 0,0,0,2 -> MSE 1
  d << 0, 2, 1, 2, 2, 4, 3, 4;
  p << 1, 2, 1, 2, 1, 4, 3, 6;
  ErrorMetrics e = compute_errors(p, d);
  EXPECT_EQ(e.samples, 4);
  EXPECT_DOUBLE_EQ(e.mse(0), 0.5);
  EXPECT_DOUBLE_EQ(e.mse(1), 1.0);
  EXPECT_DOUBLE_EQ(e.variance(0), 1.25);
  EXPECT_DOUBLE_EQ(e.variance(1), 1.0);
  EXPECT_DOUBLE_EQ(e.nmse(0), 0.4);
  EXPECT_DOUBLE_EQ(e.nmse(1), 1.0);
  EXPECT_DOUBLE_EQ(e.mean_mse, 0.75);
  EXPECT_DOUBLE_EQ(e.nmse_mean, 0.7);
  EXPECT_DOUBLE_EQ(e.nrmse, std::sqrt(0.7));
  EXPECT_DOUBLE_EQ(mean_nmse(e.mse, e.variance), 0.7);
}

TEST(Metrics, ConstantTargetAndShapeErrors) {
  EXPECT_EQ(nmse_of(0.0, 0.0), 0.0);
  EXPECT_TRUE(std::isinf(nmse_of(1e-3, 0.0)));
  Eigen::MatrixXd a(3, 1), b(2, 1);
  a << 1, 2, 3;
  b << 1, 2;
  EXPECT_THROW(compute_errors(a, b), Error);
  EXPECT_THROW(compute_errors(Eigen::MatrixXd(0, 1), Eigen::MatrixXd(0, 1)), Error);
}

TEST(Metrics, DivergenceRowIsTheFirstRowFarOutsideTheDesiredRange) {
  Eigen::MatrixXd desired(6, 2), pred(6, 2);
  desired << 0, 10, 1, 11, 2, 12, 3, 13, 4, 14, 5, 15;  // spans 5 and 5: bounds [-50, 55], [-40, 65]
  pred = desired;
  EXPECT_EQ(divergence_row(pred, desired), -1);
  pred(4, 1) = 65.0;  // on the bound: still inside
  EXPECT_EQ(divergence_row(pred, desired), -1);
  pred(4, 1) = 65.001;
  EXPECT_EQ(divergence_row(pred, desired), 4);
  pred(2, 0) = -50.5;
  EXPECT_EQ(divergence_row(pred, desired), 2);
  pred(1, 1) = std::nan("");
  EXPECT_EQ(divergence_row(pred, desired), 1);  // not finite
  EXPECT_EQ(divergence_row(pred, desired, 1e9), 1);
  pred = desired;
  pred(3, 0) = -5.5;
  EXPECT_EQ(divergence_row(pred, desired, 1.0), 3);   // margin 1: [-5, 10]
  EXPECT_EQ(divergence_row(pred, desired, 10.0), -1);
}

TEST(Metrics, SquaredCorrelation) {
  Eigen::VectorXd a(4), b(4), c(4);
  a << 1, 2, 3, 4;
  b << -2, -4, -6, -8;  // perfectly anti-correlated: r^2 = 1
  c << 1, 0, 0, 1;      // symmetric around the mean of a: r = 0
  EXPECT_DOUBLE_EQ(squared_correlation(a, b), 1.0);
  EXPECT_NEAR(squared_correlation(a, c), 0.0, 1e-15);
  Eigen::VectorXd d(4);
  d << 1, 2, 2, 4;  // by hand: r = 4.5 / sqrt(5 * 4.75)
  EXPECT_NEAR(squared_correlation(a, d), 20.25 / 23.75, 1e-15);
  EXPECT_EQ(squared_correlation(a, Eigen::VectorXd::Ones(4)), 0.0);
}

}  // namespace
}  // namespace rcnav::esn
