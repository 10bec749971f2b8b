// rcnav/esn/metrics.h — error measures of predicted against desired outputs.
//
// Layout: predicted and desired are (samples x outputs), one row per time step.
// Definitions (Antonelo et al. 2008, eq. 5):
//   MSE_i   = (1/n) Σ_t (y_i(t) - y_d,i(t))²
//   var_i   = (1/n) Σ_t (y_d,i(t) - mean_t y_d,i)²     (population variance of the target over
//                                                        the same n evaluated samples)
//   NMSE_i  = MSE_i / var_i,     NMSE = (1/M) Σ_i NMSE_i,     NRMSE = sqrt(NMSE)
// An output whose target is constant over the samples (var_i = 0) has NMSE_i = +inf unless its
// MSE is 0 too (then NMSE_i = 0); the mean follows.
#pragma once

#include <string>

#include <Eigen/Core>

namespace rcnav::esn {

struct ErrorMetrics {
  Eigen::VectorXd mse;       // per output
  Eigen::VectorXd variance;  // per output, population variance of the target
  Eigen::VectorXd nmse;      // per output
  double mean_mse = 0.0;     // mean over outputs
  double nmse_mean = 0.0;    // NMSE of the paper: mean over outputs of nmse
  double nrmse = 0.0;        // sqrt(nmse_mean)
  long samples = 0;          // n
};

// Errors of predicted against desired (same shape, n >= 1; Error otherwise, naming `field`).
ErrorMetrics compute_errors(const Eigen::Ref<const Eigen::MatrixXd>& predicted,
                            const Eigen::Ref<const Eigen::MatrixXd>& desired, const std::string& field = "predicted");
// NMSE from per-output MSE and target variance (the rule above for var_i = 0)
double nmse_of(double mse, double variance);
// mean over outputs of mse_i / var_i
double mean_nmse(const Eigen::VectorXd& mse, const Eigen::VectorXd& variance);

// The first row (0-based) of a free run whose prediction left the desired outputs' range by more
// than `margin` times its span (per output; a span below 1e-12 counts as 1e-12) or is not finite;
// -1 when no row did: where the run diverged. Reported as "diverged_at" by free evaluations and
// dreams, whose error metrics are then a measure of the blow-up, not of a fit.
long divergence_row(const Eigen::Ref<const Eigen::MatrixXd>& predicted, const Eigen::Ref<const Eigen::MatrixXd>& desired,
                    double margin = 10.0);

// Squared Pearson correlation r² of two equally long series (0 when either is constant).
double squared_correlation(const Eigen::Ref<const Eigen::VectorXd>& a, const Eigen::Ref<const Eigen::VectorXd>& b);

}  // namespace rcnav::esn
